"""The compiled shortening alone, on the calls whole plans make: ``python
scripts/shorten_bench.py [--scenarios paper-table5,panda-spheres-bin]``.

Records every ``kernel_shorten.shorten`` call of 30 plans a scenario (seed = problem, the
defaults), then replays them without a deadline seven times and prints the fastest pass a
plan (ms) with the certified queries a plan. The same work each pass: compare versions of
the source in alternating processes (``PYTHONPATH=<copy of src>``).
"""

from __future__ import annotations

import argparse
import math
import time

import numpy as np

from bpfps.collision import kernel_shorten
from bpfps.jointspace import default_options, plan_arm
from bpfps.scenario import load_scenario

#: Where ``shorten`` takes its deadline (a perf_counter value).
DEADLINE_ARG = 9


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenarios", default="paper-table5,panda-spheres-bin")
    args = ap.parse_args()
    compiled = kernel_shorten.shorten
    calls: list[tuple] = []

    def recorded(*a):
        call = [x.copy() if isinstance(x, np.ndarray) else x for x in a]
        call[DEADLINE_ARG] = math.inf
        calls.append(tuple(call))
        return compiled(*a)

    kernel_shorten.shorten = recorded
    out = []
    for name in args.scenarios.split(","):
        scenario = load_scenario(name)
        group = scenario.group
        count = len(scenario.problems)
        options = default_options(joints=scenario.robot.group(group).size)
        calls.clear()
        for seed in range(30):
            a, b, f = scenario.endpoints(group, seed % count if count else None)
            plan_arm(scenario.scene, group, a, b, options, seed, f)
        best = math.inf
        for _ in range(7):
            t0 = time.perf_counter()
            for call in calls:
                compiled(*call)
            best = min(best, time.perf_counter() - t0)
        queries = sum(int(compiled(*call)[1]) for call in calls) / 30
        out.append(f"{name}: {best / 30 * 1e3:.3f} ms a plan, {queries:.0f} queries")
    kernel_shorten.shorten = compiled
    print(" | ".join(out))


if __name__ == "__main__":
    main()
