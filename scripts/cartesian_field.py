"""The Cartesian field in BPFPS-RRT, on and off, over pose goals and joint goals.

``python scripts/cartesian_field.py [--seeds 10] [--problems 3] [--scenarios a,b]``

For every shipped scenario with one planned arm (the PUMA's main arm with the slave held;
the other robots' own group; groups with two tips are left out), the first ``--problems``
of its problems, each as

* a *pose goal*: where the goal configuration puts the group's tip frame, planned by
  :func:`bpfps.ik.plan_to_pose` (the goal set, one goal tree), field off and on;
* a *joint goal*: the goal configuration, planned by :func:`bpfps.jointspace.plan_arm`,
  field off and on (on: the start tree pulled toward the goal configuration's tip pose).

Seed by seed, interleaved, at the defaults (BPFPS-RRT, 5 s cap). Prints per scenario and
kind: solved, median ms of the whole call and median joint path length, off → on.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from bpfps.benchmarks.compare import pose_of_goal
from bpfps.ik import plan_to_pose, pose_attraction
from bpfps.jointspace import plan_arm
from bpfps.scenario import load_scenario, shipped_scenarios


def _problems(scenario, count: int):
    group = scenario.group if "main" not in scenario.robot.groups else "main"
    if len(scenario.robot.tip_frames(group)) != 1:
        return group, []
    if group == scenario.group and scenario.problems:
        picks = range(min(count, len(scenario.problems)))
        return group, [scenario.endpoints(group, k) for k in picks]
    if group in scenario.starts and group in scenario.goals:
        return group, [scenario.endpoints(group)]
    return group, []


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=10)
    ap.add_argument("--problems", type=int, default=3)
    ap.add_argument("--scenarios", default="")
    args = ap.parse_args()
    names = [n for n in args.scenarios.split(",") if n] or shipped_scenarios()
    print("| scenario | goal | solved off → on | median ms off → on | × | length rad off → on |")
    print("|---|---|---|---|---|---|")
    totals = {"pose": [[], []], "joint": [[], []]}
    for name in names:
        scenario = load_scenario(name)
        group, problems = _problems(scenario, args.problems)
        if not problems:
            continue
        scene = scenario.scene
        runs = {("pose", f): [] for f in (False, True)} | {("joint", f): [] for f in (0, 1)}
        for start, goal, fixed in problems:
            target = pose_of_goal(scenario, group, goal, fixed)
            field = pose_attraction(scene, group, target, fixed)
            plan_to_pose(scene, group, start, target, fixed, rng=10_000)  # warm-up
            for seed in range(args.seeds):
                for on in (False, True):
                    t0 = time.perf_counter()
                    r = plan_to_pose(scene, group, start, target, fixed, rng=seed, field=on)
                    ok = r.success
                    length = r.plan.result.path_length if ok else np.nan
                    runs[("pose", on)].append((ok, time.perf_counter() - t0, length))
                    t0 = time.perf_counter()
                    a = plan_arm(
                        scene,
                        group,
                        start,
                        goal,
                        rng=seed,
                        fixed=fixed,
                        attraction=field if on else None,
                    )
                    length = a.result.path_length if a.success else np.nan
                    runs[("joint", int(on))].append((a.success, time.perf_counter() - t0, length))
        for kind in ("pose", "joint"):
            cells = []
            for on in (False, True):
                sample = runs[(kind, on if kind == "pose" else int(on))]
                totals[kind][int(on)] += sample
                solved = sum(ok for ok, _, _ in sample)
                median = 1e3 * float(np.median([t for _, t, _ in sample]))
                length = float(np.nanmedian([x for _, _, x in sample]))
                cells.append((solved, len(sample), median, length))
            (s0, n, m0, l0), (s1, _, m1, l1) = cells
            print(
                f"| {name} | {kind} | {s0}/{n} → {s1}/{n} | {m0:.1f} → {m1:.1f} | "
                f"{m1 / m0:.2f} | {l0:.2f} → {l1:.2f} |"
            )
    for kind, (off, on) in totals.items():
        if off:
            ratio = np.median([t for _, t, _ in on]) / np.median([t for _, t, _ in off])
            print(
                f"| all | {kind} | {sum(o for o, _, _ in off)}/{len(off)} → "
                f"{sum(o for o, _, _ in on)}/{len(on)} | "
                f"{1e3 * np.median([t for _, t, _ in off]):.1f} → "
                f"{1e3 * np.median([t for _, t, _ in on]):.1f} | {ratio:.2f} | |"
            )


if __name__ == "__main__":
    main()
