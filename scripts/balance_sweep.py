"""Balanced trees against trees in turn: ``python scripts/balance_sweep.py [--problems 20]
[--scenarios a,b:group,...] [--ratios none,2]``.

Plans each scenario's problems (problem p with seed p; a scenario without a list of
problems: its one problem, seed p) with the defaults at each ``balance`` ratio, interleaved
in one process, and prints per ratio the problems solved and the median, 90th percentile
and largest time of the whole ``plan_arm`` call (ms), and the median joint path (rad).
"""

from __future__ import annotations

import argparse
from dataclasses import replace

import numpy as np

from bpfps.jointspace import default_options, plan_arm
from bpfps.scenario import load_scenario

#: Every kind of scene and robot shipped: the PUMA's (one arm and both), the spherized
#: Panda and Baxter, the mesh robots on bounded Coal.
SCENARIOS = (
    "paper-table5:main,paper-table5:both,shelf:main,shelf:both,cluttered:main,"
    "narrow-passage:main,narrow-passage:both,arms-swap-sides:both,narrow-gap:both,"
    "puma-gap:main,slave-reaching-across:both,shared-shelf:both,panda-spheres-shelf,"
    "panda-spheres-bin,baxter-spheres-bookshelf,ur5-crates,panda-shelf,panda-window,"
    "baxter-shelf"
)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--problems", type=int, default=20)
    ap.add_argument("--scenarios", default=SCENARIOS)
    ap.add_argument("--ratios", default="none,2")
    args = ap.parse_args()
    ratios = [None if r == "none" else float(r) for r in args.ratios.split(",")]
    print("| problem | balance | solved | median ms | p90 ms | max ms | path rad |")
    print("|---|---|---|---|---|---|---|")
    for case in args.scenarios.split(","):
        name, _, group = case.partition(":")
        scenario = load_scenario(name)
        group = group or scenario.group
        count = len(scenario.problems) if group == scenario.group else 0
        d = default_options(joints=scenario.robot.group(group).size)
        variants = {r: replace(d, balance=r) for r in ratios}
        start, goal, fixed = scenario.endpoints(group, 0 if count else None)
        plan_arm(scenario.scene, group, start, goal, d, rng=10_000, fixed=fixed)  # warm-up
        times = {r: [] for r in ratios}
        lengths = {r: [] for r in ratios}
        for p in range(args.problems):
            start, goal, fixed = scenario.endpoints(group, p % count if count else None)
            for r, options in variants.items():
                plan = plan_arm(scenario.scene, group, start, goal, options, rng=p, fixed=fixed)
                times[r].append(plan.wall_time_s * 1e3)
                if plan.result.success:
                    lengths[r].append(plan.result.path_length)
        for r in ratios:
            t = np.array(times[r])
            length = f"{np.median(lengths[r]):.2f}" if lengths[r] else "-"
            print(
                f"| {name}:{group} | {r} | {len(lengths[r])}/{len(t)} | {np.median(t):.1f} | "
                f"{np.percentile(t, 90):.1f} | {t.max():.0f} | {length} |",
                flush=True,
            )


if __name__ == "__main__":
    main()
