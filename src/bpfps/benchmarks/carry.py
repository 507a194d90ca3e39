"""``bpfps bench carry``: the two-handed carry beside OMPL's constrained planning.

The problem is a task's first two-handed carry (default ``puma-box-carry``): the task's
steps before it are planned once (seed 0), which leaves both hands on the object; then
both planners move the object to the carry's target pose, seed after seed, interleaved:

* **ours**: :func:`bpfps.dualarm.carry.plan_carry`, the whole call (the leader's goal set,
  BPFPS-RRT on the leader's joints with the follower solved from them, the refinement
  that proves the relative pose within 1 mm and 0.01 rad, every piece certified again);
* **OMPL**: ``ProjectedStateSpace`` + RRT-Connect + simplification on the 12 joints, the
  constraint the relative pose of the two flanges (``log6`` of its error, with its
  analytic Jacobian), the same goal configuration, the same validity function (the scene's
  checker of both arms, the object attached), motions checked along the manifold every
  ``delta`` = 0.05 (OMPL's default).

Both paths are then checked the same way: the largest relative-pose error along them
(forward kinematics at points 1 mm of flange travel apart, here every 0.002 rad) and the
certified check of every straight piece (ours are certified by construction; OMPL's
discrete checks are not a proof: the count of pieces that fail is reported).
"""

from __future__ import annotations

import itertools
import statistics
import time
from dataclasses import replace

import numpy as np
import pinocchio as pin

from bpfps.benchmarks.baselines import ompl_available, plan_ompl_projected
from bpfps.errors import OptionError

#: Joint spacing (max-norm, rad) of the points where the paths' relative pose is measured.
MEASURE_RAD = 0.002


def _problem(task_name: str):
    """The scene, configuration, holders and target of the task's first two-handed carry."""
    from bpfps.dualarm.task import load_task, plan_task

    task = load_task(task_name)
    carries = [
        k
        for k, s in enumerate(task.steps)
        if s.kind == "carry" and not s.frame  # a group of two hands
    ]
    if not carries:
        raise OptionError("task", task_name, "a task with a two-handed carry")
    k = carries[0]
    before = replace(task, steps=task.steps[:k])
    plan = plan_task(before, rng=0)
    if not plan.solved or len(plan.holders) != 2:
        raise OptionError("task", task_name, f"steps before the carry that plan: {plan.message}")
    return task, plan, task.steps[k]


def _relative_error(chain, path: np.ndarray) -> tuple[float, float]:
    """Largest relative-pose error (m, rad) at points ``MEASURE_RAD`` apart along ``path``
    (``both`` configurations)."""
    worst_m = worst_rad = 0.0
    for a, b in itertools.pairwise(path):
        n = max(1, int(np.ceil(np.abs(b - a).max() / MEASURE_RAD)))
        errors = chain.errors(a + np.linspace(0.0, 1.0, n + 1)[:, None] * (b - a))
        worst_m = max(worst_m, float(errors[:, 0].max()))
        worst_rad = max(worst_rad, float(errors[:, 1].max()))
    return worst_m, worst_rad


def relative_pose_constraint(robot, group: str, frames: tuple[str, str], relative, fixed):
    """(F, J): the constraint that ``frames[1]`` stays at ``relative`` in ``frames[0]``, as
    a function of ``group``'s configuration: ``F(x) = log6(E)``, E the error (the pose
    the second frame should have, inverted, times the one it has), and its Jacobian
    ``Jlog6(E) · [−Ad(E⁻¹)·Ad(relative⁻¹)·J₀ | J₁]`` (the frames' local Jacobians in the
    columns of the joints that move them)."""
    model, data = robot.model, robot.model.createData()
    g = robot.group(group)
    f0, f1 = (model.getFrameId(f) for f in frames)
    columns = [model.joints[j].idx_v for j in g.joint_ids]
    fixed = np.array(fixed, dtype=np.float64)
    back = relative.inverse().action

    def full(x: np.ndarray) -> np.ndarray:
        y = fixed.copy()
        y[g.q_indices] = x
        return y

    def constraint(x: np.ndarray) -> np.ndarray:
        pin.framesForwardKinematics(model, data, full(x))
        return pin.log6((data.oMf[f0] * relative).inverse() * data.oMf[f1]).vector

    def jacobian(x: np.ndarray) -> np.ndarray:
        pin.computeJointJacobians(model, data, full(x))
        pin.updateFramePlacements(model, data)
        e = (data.oMf[f0] * relative).inverse() * data.oMf[f1]
        j0 = pin.getFrameJacobian(model, data, f0, pin.LOCAL)[:, columns]
        j1 = pin.getFrameJacobian(model, data, f1, pin.LOCAL)[:, columns]
        return pin.Jlog6(e) @ (j1 - e.inverse().action @ back @ j0)

    return constraint, jacobian


def main(task: str = "puma-box-carry", runs: int = 10, seed: int = 0, time_s: float = 10.0) -> str:
    """Run the comparison; return the report (a Markdown table and the call)."""
    from bpfps.dualarm.carry import ClosedChain, plan_carry

    if not ompl_available():
        raise OptionError("OMPL", "not installed", "pip install 'bpfps[bench]' (the ompl wheel)")
    loaded, before, step = _problem(task)
    scene, q = loaded.scenario.scene, before.final
    leader, follower = before.holders
    frames = (leader.frame, follower.frame)
    robot = scene.robot
    model, data = robot.model, robot.model.createData()
    pin.framesForwardKinematics(model, data, q)
    lf, ff = (model.getFrameId(f) for f in frames)
    relative = data.oMf[lf].inverse() * data.oMf[ff]
    chain = ClosedChain(scene, leader.arm, follower.arm, frames, step.arm, relative, q)
    both = robot.group(step.arm)
    checker = chain.checker
    constraint, jacobian = relative_pose_constraint(robot, step.arm, frames, relative, q)

    ours, theirs = [], []
    for k in range(runs):
        gen = np.random.default_rng(seed + k)
        t0 = time.perf_counter()
        result = plan_carry(
            scene, leader.arm, follower.arm, frames, step.arm, q, step.to, leader.grasp, gen
        )
        ours.append((time.perf_counter() - t0, result))
        if not result.success:
            theirs.append(None)
            continue
        goal = result.path[-1]
        baseline = plan_ompl_projected(
            both.lower,
            both.upper,
            checker.is_valid,
            q[both.q_indices],
            goal,
            constraint,
            jacobian,
            6,
            time_s=time_s,
            seed=seed + k,
        )
        theirs.append(baseline)
    lines = [
        f"`bpfps bench carry --task {task} --runs {runs} --seed {seed} --time {time_s:g}`: the "
        f"carry of step {loaded.steps.index(step)} ({step.arm}), from where the steps before "
        "it leave both hands",
        "",
        "| planner | solved | median ms | path pieces | relative error mm, rad (largest) "
        "| pieces not certified |",
        "|---|---|---|---|---|---|",
    ]
    solved = [(t, r) for t, r in ours if r.success]
    if solved:
        errors = [_relative_error(chain, r.path) for _, r in solved]
        lines.append(
            f"| ours (closed chain, BPFPS-RRT) | {len(solved)}/{runs} | "
            f"{1e3 * statistics.median(t for t, _ in solved):.0f} | "
            f"{statistics.median(len(r.path) - 1 for _, r in solved):.0f} | "
            f"{1e3 * max(e[0] for e in errors):.3f}, {max(e[1] for e in errors):.1e} | 0 |"
        )
    done = [b for b in theirs if b is not None and b.solved]
    if done:
        errors, uncertified = [], 0
        for b in done:
            path = b.extra["interpolated"]
            errors.append(_relative_error(chain, path))
            uncertified += sum(not checker.check_motion(a, c) for a, c in itertools.pairwise(path))
        tried = sum(b is not None for b in theirs)
        lines.append(
            f"| OMPL ProjectedStateSpace + RRTConnect + simplify | {len(done)}/{tried} | "
            f"{1e3 * statistics.median(b.total_time_s for b in done):.0f} | "
            f"{statistics.median(len(b.extra['interpolated']) - 1 for b in done):.0f} | "
            f"{1e3 * max(e[0] for e in errors):.3f}, {max(e[1] for e in errors):.1e} | "
            f"{uncertified} |"
        )
    else:
        lines.append("| OMPL ProjectedStateSpace + RRTConnect + simplify | 0 | – | – | – | – |")
    return "\n".join(lines)
