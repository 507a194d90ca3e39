"""The whole dual-arm job (both arms planned, timed with toppra, replay-validated every
millisecond over every pair), BPFPS-RRT at the defaults:
``python scripts/dual_job.py [--seeds 20] [--scenarios paper-table5,...] [--mode M]``.

Prints, per scenario, solved seeds and the medians (ms) of ``plan_dual(...).timings_s``:
the whole call and its stages, after one warm-up call per scenario that is not counted,
and the share of replay samples measured (the rest proven by the motion since); then the
stages of the process's first call (the first scenario's warm-up: numba's cache loaded).
"""

from __future__ import annotations

import argparse

import numpy as np

from bpfps.dualarm.plan import DualArmOptions, plan_dual
from bpfps.scenario import load_scenario

SCENARIOS = "paper-table5,arms-swap-sides,shared-shelf,narrow-gap"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=20)
    ap.add_argument("--scenarios", default=SCENARIOS)
    ap.add_argument("--mode", choices=("prioritised", "composite"), default="prioritised")
    args = ap.parse_args()
    options = DualArmOptions(mode=args.mode)
    print(
        "| scenario | solved | total ms | set-up | planning | parameterisation | validation "
        "| measured |"
    )
    print("|---|---|---|---|---|---|---|---|")
    first = None
    for name in args.scenarios.split(","):
        scenario = load_scenario(name)
        warm_up = plan_dual(scenario.scene, scenario.starts, scenario.goals, options, rng=10_000)
        first = first or (name, warm_up.timings_s)
        stages: dict[str, list[float]] = {}
        solved, shares = 0, []
        for seed in range(args.seeds):
            plan = plan_dual(scenario.scene, scenario.starts, scenario.goals, options, rng=seed)
            solved += plan.success
            for stage, seconds in plan.timings_s.items():
                stages.setdefault(stage, []).append(seconds * 1e3)
            if plan.replay is not None:
                shares.append(plan.replay.measured / plan.replay.samples)
        med = {k: float(np.median(v)) for k, v in stages.items()}
        print(
            f"| {name} | {solved}/{args.seeds} | {med['total']:.1f} | {med['setup']:.1f} | "
            f"{med['planning']:.1f} | "
            f"{med['parameterization']:.1f} | {med['validation']:.1f} | "
            f"{np.median(shares) * 100:.0f} % |"
        )
    stages = ", ".join(f"{k} {v * 1e3:.1f}" for k, v in first[1].items())
    print(f"\nthe first call in this process ({first[0]}, ms): {stages}")


if __name__ == "__main__":
    main()
