"""BPFPS-RRT's search compiled on the kernel against the Python loop, whole ``plan_arm``
calls: ``python scripts/grow_bench.py SCENARIO [--seeds 30]``.

Each problem (seed = problem) is planned at the defaults twice, interleaved in one process
(the order alternating): with the checker's compiled search (``Capabilities.grow``) and with
it withheld, so that the Python loop runs. Both give the same path (tests/test_grow.py);
prints the medians and means of the call's time (ms) and the median query count of each.
"""

from __future__ import annotations

import argparse

import numpy as np

from bpfps.jointspace import default_options, plan_arm
from bpfps.scenario import load_scenario


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("scenario")
    ap.add_argument("--seeds", type=int, default=30)
    args = ap.parse_args()
    scenario = load_scenario(args.scenario)
    group = scenario.group
    count = len(scenario.problems)
    options = default_options(joints=scenario.robot.group(group).size)

    def endpoints(p: int):
        return scenario.endpoints(group, p % count if count else None)

    start, goal, fixed = endpoints(0)
    plan_arm(scenario.scene, group, start, goal, options, 0, fixed)  # warm-up
    runs: dict[bool, list[tuple[float, int]]] = {True: [], False: []}
    for p in range(args.seeds):
        start, goal, fixed = endpoints(p)
        caps = scenario.scene.checker(group, fixed=fixed).capabilities
        grow = caps.grow
        for compiled in (True, False) if p % 2 else (False, True):
            object.__setattr__(caps, "grow", grow if compiled else None)
            plan = plan_arm(scenario.scene, group, start, goal, options, p, fixed)
            runs[compiled].append((plan.wall_time_s * 1e3, plan.result.collision_queries))
        object.__setattr__(caps, "grow", grow)
    for compiled in (True, False):
        ms = np.array([t for t, _ in runs[compiled]])
        queries = np.median([q for _, q in runs[compiled]])
        print(
            f"{args.scenario}:{group} {'compiled search' if compiled else 'Python loop    '}: "
            f"median {np.median(ms):.2f} ms, mean {ms.mean():.2f} ms, {queries:.0f} queries"
        )


if __name__ == "__main__":
    main()
