"""One group planned at the defaults on a scenario's problems, the whole ``plan_arm`` call:
``python scripts/plan_arm_bench.py SCENARIO [--group G] [--seeds 30]``.

Seed s plans problem s (a scenario with ``[[problems]]``; else its one problem with seed
s), after one warm-up plan that is not counted. Prints the solved count and the medians of
the call's time (ms), its certified queries and the path's joint length (rad).
"""

from __future__ import annotations

import argparse

import numpy as np

from bpfps.jointspace import default_options, plan_arm
from bpfps.scenario import load_scenario


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("scenario")
    ap.add_argument("--group", default=None)
    ap.add_argument("--seeds", type=int, default=30)
    args = ap.parse_args()
    scenario = load_scenario(args.scenario)
    group = args.group or scenario.group
    count = len(scenario.problems) if group == scenario.group else 0

    def endpoints(seed: int):
        return scenario.endpoints(group, seed % count if count else None)

    start, goal, fixed = endpoints(0)
    checker = scenario.scene.checker(group, fixed=fixed)
    options = default_options(joints=checker.group.size)
    plan_arm(scenario.scene, group, start, goal, options, 0, fixed)  # warm-up
    times, queries, lengths, solved = [], [], [], 0
    for seed in range(args.seeds):
        start, goal, fixed = endpoints(seed)
        plan = plan_arm(scenario.scene, group, start, goal, options, seed, fixed)
        solved += plan.success
        if plan.success:
            times.append(plan.wall_time_s * 1e3)
            queries.append(plan.result.collision_queries)
            lengths.append(plan.result.path_length)
    print(
        f"{args.scenario} {group}: {solved}/{args.seeds} solved, median {np.median(times):.2f} ms, "
        f"{np.median(queries):.0f} queries, path {np.median(lengths):.2f} rad"
    )


if __name__ == "__main__":
    main()
