"""The spherized Panda's bin problems with N small obstacles added around it:
``python scripts/clutter_bench.py N [--seeds 15]``.

N boxes and spheres (1–5 cm) are placed 0.9–1.6 m from the robot's base (seeded), so the
problems stay about as hard while the scene grows. Prints the number of classes the
kernel measures, the checker's set-up (ms: the scene's geometry, its pairs classified and
culled, the kernel's tables; the compiled code is loaded before, on the bare scene's
checker, so that it is not counted), the solved count, the medians of the whole
``plan_arm`` call (ms) and its certified queries, the cost of a state check (µs), and how
many paths fail the independent fine re-check.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from bpfps.jointspace import default_options, plan_arm
from bpfps.recheck import PathRecheck
from bpfps.scenario import load_scenario


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("obstacles", type=int)
    ap.add_argument("--seeds", type=int, default=15)
    args = ap.parse_args()
    scenario = load_scenario("panda-spheres-bin")
    scene, group = scenario.scene, scenario.group
    scene.checker(group, fixed=scenario.endpoints(group, 0)[2])  # numba's cache loaded
    rng = np.random.default_rng(0)
    for i in range(args.obstacles):
        r, a = rng.uniform(0.9, 1.6), rng.uniform(-np.pi, np.pi)
        centre = np.array([r * np.cos(a), r * np.sin(a), rng.uniform(0.0, 1.4)])
        if i % 2:
            scene.add_sphere(f"pebble{i}", centre, rng.uniform(0.01, 0.03))
        else:
            scene.add_box(f"chip{i}", centre, rng.uniform(0.01, 0.05, 3))
    t0 = time.perf_counter()
    start, goal, fixed = scenario.endpoints(group, 0)
    checker = scene.checker(group, fixed=fixed)
    setup_ms = (time.perf_counter() - t0) * 1e3
    options = default_options(joints=checker.group.size)
    problems = [
        s
        for s in range(len(scenario.problems))
        if all(checker.is_valid(q) for q in scenario.endpoints(group, s)[:2])
    ][: args.seeds]
    plan_arm(scene, group, *scenario.endpoints(group, problems[0])[:2], options, 0, fixed)
    times, queries, fails = [], [], 0
    for s in problems:
        start, goal, fixed = scenario.endpoints(group, s)
        plan = plan_arm(scene, group, start, goal, options, s, fixed)
        if plan.success:
            times.append(plan.wall_time_s * 1e3)
            queries.append(plan.result.collision_queries)
            fails += not PathRecheck(scene, group, fixed).path(plan.path, 0.005).free
    states = np.random.default_rng(1).uniform(
        checker.group.lower, checker.group.upper, size=(3000, checker.group.size)
    )
    t0 = time.perf_counter()
    for q in states:
        checker.is_valid(q)
    check_us = (time.perf_counter() - t0) / len(states) * 1e6
    classes = checker.backend.geo.cls.shape[0] if checker.backend_name == "kernel" else "-"
    print(
        f"{args.obstacles} added ({len(scene.obstacles)} obstacles, {classes} classes): "
        f"checker {setup_ms:.0f} ms, {len(times)}/{len(problems)} solved, median "
        f"{np.median(times):.1f} ms, {np.median(queries):.0f} queries, state check "
        f"{check_us:.1f} us, re-check fails {fails}"
    )


if __name__ == "__main__":
    main()
