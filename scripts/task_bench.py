"""Shipped tasks, seed after seed: how many are solved, and the whole call's time (every
segment planned, timed and replayed every millisecond), median over the seeds: planning
one loaded task again and again (its scene reset by each call), and loading it afresh for
every seed (a new robot object, whose robot-side checker set-up is shared with the robots
of the process that have the same joints and bodies: docs/robots.md). The first call of
the process (compiled kernels loaded) is reported apart and left out of the medians.

Usage: python scripts/task_bench.py [--seeds 20] [--tasks puma-handover,puma-box-carry]
"""

from __future__ import annotations

import argparse
import statistics
import time

from bpfps.dualarm.task import load_task, plan_task, shipped_tasks


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=20)
    parser.add_argument("--tasks", default=",".join(shipped_tasks()))
    args = parser.parse_args()
    names = args.tasks.split(",")
    first = {}
    for name in names:  # the first call of each task, apart
        task = load_task(name)
        t0 = time.perf_counter()
        plan_task(task, rng=10_000)
        first[name] = time.perf_counter() - t0
    print(
        "| task | solved | median ms (same task) | slowest ms | median ms (loaded afresh) "
        "| motion s (median) | first call ms |"
    )
    print("|---|---|---|---|---|---|---|")
    for name in names:
        same, fresh, motions, solved = [], [], [], 0
        loaded = load_task(name)
        for seed in range(args.seeds):  # interleaved: the machine's noise hits both alike
            for times, task in ((same, loaded), (fresh, load_task(name))):
                t0 = time.perf_counter()
                plan = plan_task(task, rng=seed)
                times.append(time.perf_counter() - t0)
            solved += plan.solved
            if plan.solved:
                motions.append(plan.duration_s)
        motion = statistics.median(motions) if motions else float("nan")
        print(
            f"| {name} | {solved}/{args.seeds} | {1e3 * statistics.median(same):.0f} | "
            f"{1e3 * max(same):.0f} | {1e3 * statistics.median(fresh):.0f} | {motion:.1f} | "
            f"{1e3 * first[name]:.0f} |"
        )


if __name__ == "__main__":
    main()
