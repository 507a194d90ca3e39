"""A plan after other work, against one straight after another plan: ``python
scripts/cold_plans.py [SCENARIO] [--problems 40]``.

For each problem (seed = problem, the defaults, a 10 s cap as in ``bench compare``) the
whole ``plan_arm`` call is timed five ways, in turn: straight after the previous plan; after
re-checking that plan's path every 0.005 rad with Pinocchio and Coal (what ``bench
compare`` does between runs); after ``gc.collect()``; after a pass over 64 MB of memory;
after allocating and freeing 32 MB. Prints each way's median (ms) and the minor page faults
a plan. ``bench compare`` times our plans the third way or so: this is how much of its
figure is the caches the work between runs left cold.
"""

from __future__ import annotations

import argparse
import gc
import resource

import numpy as np

from bpfps.jointspace import default_options, plan_arm
from bpfps.recheck import PathRecheck
from bpfps.scenario import load_scenario


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("scenario", nargs="?", default="panda-spheres-bin")
    ap.add_argument("--problems", type=int, default=40)
    args = ap.parse_args()
    scenario = load_scenario(args.scenario)
    group = scenario.group
    count = len(scenario.problems)

    def endpoints(seed):
        return scenario.endpoints(group, seed % count if count else None)

    fixed = endpoints(0)[2]
    options = default_options(max_time_s=10.0, joints=scenario.robot.group(group).size)
    recheck = PathRecheck(scenario.scene, group, fixed)
    memory = np.zeros(8_000_000)

    def before(way, plan):
        if way == "after a re-check":
            recheck.path(plan.result.path, 0.005)
        elif way == "after gc.collect()":
            gc.collect()
        elif way == "after 64 MB read and written":
            memory[:] += 1.0
        elif way == "after 32 MB allocated":
            block = np.ones(4_000_000)
            del block

    ways = (
        "straight after a plan",
        "after a re-check",
        "after gc.collect()",
        "after 64 MB read and written",
        "after 32 MB allocated",
    )
    times = {w: [] for w in ways}
    faults = {w: [] for w in ways}
    for seed in range(3):
        plan_arm(scenario.scene, group, *endpoints(seed)[:2], options, seed, endpoints(seed)[2])
    last = None
    for seed in range(args.problems):
        start, goal, f = endpoints(seed)
        for way in ways:
            if last is not None:
                before(way, last)
            minor = resource.getrusage(resource.RUSAGE_SELF).ru_minflt
            last = plan_arm(scenario.scene, group, start, goal, options, seed, f)
            faults[way].append(resource.getrusage(resource.RUSAGE_SELF).ru_minflt - minor)
            times[way].append(last.wall_time_s * 1e3)
    for way in ways:
        print(
            f"{args.scenario} {way}: {np.median(times[way]):.2f} ms, "
            f"{np.mean(faults[way]):.1f} page faults a plan"
        )


if __name__ == "__main__":
    main()
