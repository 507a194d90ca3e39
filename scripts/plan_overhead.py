"""What a plan costs besides its geometry: ``python scripts/plan_overhead.py
[--scenarios paper-table5,panda-spheres-bin,...]``.

Per scenario (its first problem, the defaults), the whole ``plan_arm`` call for a trivial
move (every joint 1 mrad from the start: one iteration, a handful of queries), the minimum
over five timings of 300 calls, then the median whole call of its 30 problems (seed =
problem) after that, as ``plan_arm_bench.py`` times them. Compare two versions of the
source in alternating processes (``PYTHONPATH=<copy of src>``): the machine's speed swings
by tens of per cent from one minute to the next.
"""

from __future__ import annotations

import argparse
import timeit

import numpy as np

from bpfps.jointspace import default_options, plan_arm
from bpfps.scenario import load_scenario


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenarios", default="paper-table5,panda-spheres-bin,panda-spheres-shelf")
    args = ap.parse_args()
    out = []
    for name in args.scenarios.split(","):
        scenario = load_scenario(name)
        group = scenario.group
        count = len(scenario.problems)
        start, _, fixed = scenario.endpoints(group, 0 if count else None)
        upper = scenario.scene.checker(group, fixed=fixed).group.upper
        near = start + np.where(start + 1e-3 <= upper, 1e-3, -1e-3)
        options = default_options(joints=start.size)
        for seed in range(30):  # warm: compiled code loaded, caches filled
            plan_arm(scenario.scene, group, start, near, options, seed, fixed)

        def trivial(s=scenario, g=group, a=start, b=near, o=options, f=fixed):
            return plan_arm(s.scene, g, a, b, o, 1, f)

        best = min(min(timeit.repeat(trivial, number=300, repeat=3)) / 300 for _ in range(5))
        whole = []
        for seed in range(30):
            a, b, f = scenario.endpoints(group, seed % count if count else None)
            whole.append(plan_arm(scenario.scene, group, a, b, options, seed, f).wall_time_s)
        out.append(f"{name}: trivial {best * 1e6:.0f} us, plans {np.median(whole) * 1e3:.2f} ms")
    print(" | ".join(out))


if __name__ == "__main__":
    main()
