"""Pose goals against the equivalent joint goals on every shipped dual-arm scenario:
``python scripts/pose_goals.py [--seeds 20] [--mode prioritised|composite]``.

Each scenario's goal configurations become pose targets: the main flange's pose in the
world, the slave flange's held in the main flange's frame (``relative_to``), both from
forward kinematics of the joint goals. Then, seed by seed and interleaved, the whole
:func:`~bpfps.dualarm.plan.plan_dual` call (goal sets solved, planned, timed, replayed)
with the pose goals and with the joint goals. Prints solved counts and median times (ms),
and the ratio of the medians. A warm-up call of each kind per scenario is not counted.
"""

from __future__ import annotations

import argparse
import time

import numpy as np
import pinocchio as pin

from bpfps.dualarm.plan import DualArmOptions, plan_dual
from bpfps.ik import PoseTarget
from bpfps.scenario import load_scenario, shipped_scenarios


def pose_goals(scenario) -> dict[str, PoseTarget]:
    model = scenario.robot.model
    data = model.createData()
    pin.framesForwardKinematics(model, data, scenario.full_configuration("goal"))
    main = pin.SE3(data.oMf[model.getFrameId("main_flange")])
    slave = pin.SE3(data.oMf[model.getFrameId("slave_flange")])
    relative = main.inverse() * slave
    return {
        "main": PoseTarget("main_flange", main.translation, main.rotation),
        "slave": PoseTarget(
            "slave_flange", relative.translation, relative.rotation, relative_to="main_flange"
        ),
    }


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=20)
    ap.add_argument("--mode", choices=("prioritised", "composite"), default="prioritised")
    args = ap.parse_args()
    options = DualArmOptions(mode=args.mode)
    print("| scenario | joint goals: solved, median ms | pose goals: solved, median ms | × |")
    print("|---|---|---|---|")
    for name in shipped_scenarios():
        scenario = load_scenario(name)
        if not all(a in scenario.starts and a in scenario.goals for a in ("main", "slave")):
            continue
        poses = pose_goals(scenario)
        kinds = {"joint": scenario.goals, "pose": poses}
        runs: dict[str, list[tuple[bool, float]]] = {k: [] for k in kinds}
        for goals in kinds.values():  # warm-up: checkers and compiled code
            plan_dual(scenario.scene, scenario.starts, goals, options, rng=10_000)
        for seed in range(args.seeds):
            for kind, goals in kinds.items():
                t0 = time.perf_counter()
                plan = plan_dual(scenario.scene, scenario.starts, goals, options, rng=seed)
                runs[kind].append((plan.success, time.perf_counter() - t0))
        cells = []
        for kind in kinds:
            solved = sum(ok for ok, _ in runs[kind])
            median = float(np.median([t for _, t in runs[kind]])) * 1e3
            cells.append((solved, median))
        ratio = cells[1][1] / cells[0][1]
        print(
            f"| {name} | {cells[0][0]}/{args.seeds}, {cells[0][1]:.1f} "
            f"| {cells[1][0]}/{args.seeds}, {cells[1][1]:.1f} | {ratio:.2f} |"
        )


if __name__ == "__main__":
    main()
