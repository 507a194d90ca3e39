"""What fitted spheres cost and give on the shipped mesh scenarios (``load_robot(...,
spheres=N)``): run ``python scripts/fitted_spheres.py [--counts 8,16] [--seeds 5]``.

For each scenario and sphere count it prints, beside the scenario as shipped (convex
hulls, bounded Coal): the robot's load time; whether the scenario's start and goal stay
valid; the share of 1000 seeded random configurations free on the shipped bodies that
stay free on the spheres; how many are free on the spheres but not on the shipped bodies
(containment: must be 0); the largest bulge of a sphere beyond its body (m); and the whole
``plan_arm`` call (solved, median ms; every path re-checked on the spheres at 0.01 rad).
"""

from __future__ import annotations

import argparse
import re
import tempfile
import time
from pathlib import Path

import coal
import numpy as np

import bpfps
from bpfps.collision.spheres import bulge
from bpfps.jointspace import plan_arm
from bpfps.scenario import load_scenario

SCENARIOS = ("panda-shelf", "panda-window", "ur5-crates")


def largest_bulge(shipped, fitted) -> float:
    """The largest distance (m) of a point of a body's spheres' outer surface from the
    shipped body (Coal, a point against the body in the joint's frame)."""
    point, request = coal.Sphere(0.0), coal.DistanceRequest()
    worst = 0.0
    for body in shipped.collision_model.geometryObjects:
        if body.parentJoint == 0:
            continue
        mine = [
            g for g in fitted.collision_model.geometryObjects if g.name.startswith(body.name + "_s")
        ]
        if not mine:
            continue
        where = coal.Transform3s(body.placement.rotation, body.placement.translation)

        def distance(points, body=body, where=where):
            return np.array(
                [
                    coal.distance(
                        point,
                        coal.Transform3s(np.eye(3), p),
                        body.geometry,
                        where,
                        request,
                        coal.DistanceResult(),
                    )
                    for p in points
                ]
            )

        centres = np.array([g.placement.translation for g in mine])
        radii = np.array([g.geometry.radius for g in mine])
        worst = max(worst, bulge(centres, radii, distance, samples=100))
    return worst


def _edited(folder: Path, name: str, tmp: str, spheres: int | None):
    """The scenario with meshes in place of hulls, and ``spheres`` fitted (None: none)."""
    text = re.sub(r"convex = true\n", "", (folder / f"{name}.toml").read_text())
    if spheres is not None:
        text = text.replace("[robot]\n", f"[robot]\nspheres = {spheres}\n", 1)
    path = Path(tmp) / f"{name}-{spheres}.toml"
    path.write_text(text.replace('name = "', f'name = "edited-{spheres}-', 1))
    return load_scenario(str(path))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--counts", default="8,16")
    ap.add_argument("--seeds", type=int, default=5)
    args = ap.parse_args()
    counts = [int(c) for c in args.counts.split(",")]
    folder = Path(bpfps.__file__).parent / "scenarios"
    print(
        "| scenario | bodies | load s | start, goal valid | free kept | free only on spheres "
        "| largest bulge mm | solved | median ms |"
    )
    print("|---|---|---|---|---|---|---|---|---|")
    tmp = tempfile.mkdtemp()
    for name in SCENARIOS:
        shipped = load_scenario(name)
        meshes = _edited(folder, name, tmp, None)
        group = shipped.group
        start, goal, fixed = shipped.endpoints(group)
        for label, scenario in (
            (f"{name} as shipped (hulls)", shipped),
            (f"{name}, meshes", meshes),
        ):
            checker = scenario.scene.checker(group, fixed)
            plans = [
                plan_arm(scenario.scene, group, start, goal, rng=k, fixed=fixed)
                for k in range(args.seeds)
            ]
            print(
                f"| {label} | {len(scenario.robot.collision_model.geometryObjects)} | – "
                f"| {checker.is_valid(start)}, {checker.is_valid(goal)} | – | – | – "
                f"| {sum(p.success for p in plans)}/{args.seeds} "
                f"| {np.median([p.wall_time_s for p in plans]) * 1e3:.1f} |"
            )
        reference = meshes.scene.checker(group, fixed)
        gen = np.random.default_rng(0)
        lower, upper = reference.group.lower, reference.group.upper
        samples = lower + gen.random((1000, lower.size)) * (upper - lower)
        free = np.array([reference.is_valid(q) for q in samples])
        for count in counts:
            t0 = time.perf_counter()
            try:
                fitted = _edited(folder, name, tmp, count)
            except bpfps.errors.BpfpsError as exc:
                print(f"| {name}, {count} a body | refused: {exc} |")
                continue
            load = time.perf_counter() - t0
            checker = fitted.scene.checker(group, fixed)
            on_spheres = np.array([checker.is_valid(q) for q in samples])
            plans = [
                plan_arm(
                    fitted.scene, group, start, goal, rng=k, fixed=fixed, recheck_resolution=0.01
                )
                for k in range(args.seeds)
            ]
            solved = [p for p in plans if p.success]
            median = f"{np.median([p.wall_time_s for p in plans]) * 1e3:.1f}"
            print(
                f"| {name}, {count} a body | {len(fitted.robot.collision_model.geometryObjects)} "
                f"| {load:.2f} | {checker.is_valid(start)}, {checker.is_valid(goal)} "
                f"| {on_spheres[free].mean():.3f} | {int((on_spheres & ~free).sum())} "
                f"| {largest_bulge(meshes.robot, fitted.robot) * 1e3:.1f} "
                f"| {len(solved)}/{args.seeds} | {median} |"
            )


if __name__ == "__main__":
    main()
