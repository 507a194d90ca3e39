"""Numeric IK on random reachable poses: ``python scripts/ik_bench.py [ROBOT GROUP [POSES]]``
(default: panda arm 30; e.g. ``ur5 all 30``, or a scenario's robot: ``baxter-shelf left_arm``).
``python scripts/ik_bench.py puma560 [POSES]`` times the PUMA560's closed form instead: all
eight branches of a pose, and the worst pose error of the branches reached (the tests' own
DH product).

Each pose is the tip frame's, by forward kinematics of a seeded random valid configuration
(full orientation). Prints how many poses have a solution, how many solutions were found,
and the time per solution and per call of :func:`bpfps.ik.solve_ik` (32 seeds).
"""

from __future__ import annotations

import sys
import time

import numpy as np
import pinocchio as pin

from bpfps.ik import PoseTarget, solve_ik
from bpfps.model import load_example_robot
from bpfps.scenario import load_scenario, shipped_scenarios
from bpfps.scene import Scene


def puma(poses: int) -> None:
    """The closed form: median µs for all branches of a pose, worst error of a branch."""
    from bpfps.ik import puma560_ik
    from bpfps.urdf.dh import PUMA560_DH, dh_transform

    def fk(q):
        pose = np.eye(4)
        for theta, row in zip(q, PUMA560_DH, strict=True):
            pose = pose @ dh_transform(theta, row)
        return pose

    rng = np.random.default_rng(0)
    targets = [fk(rng.uniform(-np.pi, np.pi, 6)) for _ in range(poses)]
    puma560_ik(targets[0])  # the compiled branches load once
    spent, position, rotation = [], 0.0, 0.0
    for pose in targets:
        t0 = time.perf_counter()
        branches = puma560_ik(pose)
        spent.append(time.perf_counter() - t0)
        for q in branches[~np.isnan(branches).any(axis=1)]:
            reached = fk(q)
            position = max(position, float(np.linalg.norm(reached[:3, 3] - pose[:3, 3])))
            turned = pin.log3(reached[:3, :3].T @ pose[:3, :3])
            rotation = max(rotation, float(np.linalg.norm(turned)))
    print(
        f"puma560 closed form: {np.median(spent) * 1e6:.1f} µs for all branches of a pose "
        f"(median of {poses}); worst branch error {position:.1e} m, {rotation:.1e} rad"
    )


def main() -> None:
    name = sys.argv[1] if len(sys.argv) > 1 else "panda"
    if name == "puma560":
        puma(int(sys.argv[2]) if len(sys.argv) > 2 else 200)
        return
    group = sys.argv[2] if len(sys.argv) > 2 else "arm"
    poses = int(sys.argv[3]) if len(sys.argv) > 3 else 30
    if name in shipped_scenarios():  # a scenario's robot, with its groups (baxter-shelf)
        robot = load_scenario(name).robot
    else:
        robot = load_example_robot(name, convex=True)
    scene = Scene(robot, 0.0)
    g = robot.group(group)
    model = robot.model
    full = np.clip(robot.neutral(), model.lowerPositionLimit, model.upperPositionLimit)
    checker = scene.checker(group, fixed=full)
    frame = robot.tip_frames(group)[0][1]
    data, frame_id = model.createData(), model.getFrameId(frame)
    rng = np.random.default_rng(0)
    solved = solutions = 0
    spent = 0.0
    for k in range(poses):
        while True:
            q = rng.uniform(g.lower, g.upper)
            if checker.is_valid(q):
                break
        x = full.copy()
        x[g.q_indices] = q
        pin.framesForwardKinematics(model, data, x)
        placement = data.oMf[frame_id]
        target = PoseTarget(frame, placement.translation, placement.rotation)
        t0 = time.perf_counter()
        goals = solve_ik(scene, group, target, fixed=full, rng=k)
        spent += time.perf_counter() - t0
        solved += bool(goals)
        solutions += len(goals)
    print(
        f"{name} {group}: {solved}/{poses} poses solved, {solutions} solutions, "
        f"{spent / max(solutions, 1) * 1e3:.2f} ms a solution, {spent / poses * 1e3:.1f} ms a call"
    )


if __name__ == "__main__":
    main()
