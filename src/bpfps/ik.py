"""Inverse kinematics: pose targets and the goal sets that reach them.

A :class:`PoseTarget` is the pose of one frame of a joint group: a position, an orientation,
and a tolerance per axis, with the rotation about one of the frame's axes left free if asked
(a tool that may spin about its own axis). :func:`solve_ik` finds configurations of the group
that put the frame there, by Pinocchio damped least squares from many seeds (the first is
the start configuration, the others are drawn from the given generator), within the joint
limits, and keeps those the scene's checker finds free. It returns a :class:`GoalSet`:
distinct solutions ranked by joint distance from the start, each with its pose error. When
none is kept, the goal set says why: ``"unreachable"`` (no seed converged; the best residual
is given), ``"outside the limits"`` (solutions exist only beyond the joint ranges) or
``"in collision"`` (every solution is, and the closest pair of the first is named).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import pinocchio as pin

from bpfps.errors import OptionError, UnknownNameError, as_configuration
from bpfps.planner.core import RngLike, make_rng
from bpfps.scene import Scene

#: Damping of the least-squares step (the Levenberg–Marquardt term, in m² and rad²).
DAMPING = 1e-6
#: A solution's pose error may not exceed this (m or rad) on a constrained axis unless the
#: target asks for more.
CONVERGED = 1e-9
#: Solutions closer than this (rad, max-norm) are the same one.
DISTINCT_RAD = 1e-3


@dataclass(frozen=True)
class PoseTarget:
    """Where a frame must be.

    Attributes:
        frame: a frame of the robot (e.g. ``main_flange``).
        position: (3,) in the world frame, m.
        rotation: (3, 3) orientation in the world frame (default: any orientation).
        position_tolerance_m: per world axis, m (a scalar for all three).
        rotation_tolerance_rad: per axis of the frame, rad (a scalar for all three).
        free_axis: ``"x"``, ``"y"`` or ``"z"``: the rotation about this axis of the frame
            is free (a tool's spin), or None.
    """

    frame: str
    position: np.ndarray
    rotation: np.ndarray | None = None
    position_tolerance_m: float | np.ndarray = 1e-6
    rotation_tolerance_rad: float | np.ndarray = 1e-6
    free_axis: str | None = None
    _weights: np.ndarray = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        position = np.asarray(self.position, dtype=np.float64)
        if position.shape != (3,) or not np.all(np.isfinite(position)):
            raise OptionError("position", self.position, "three finite numbers, m")
        object.__setattr__(self, "position", position)
        if self.rotation is not None:
            rotation = np.asarray(self.rotation, dtype=np.float64)
            if rotation.shape != (3, 3) or not np.allclose(rotation @ rotation.T, np.eye(3)):
                raise OptionError("rotation", self.rotation, "a 3×3 rotation matrix")
            if np.linalg.det(rotation) < 0:
                raise OptionError("rotation", self.rotation, "a rotation (det +1)")
            object.__setattr__(self, "rotation", rotation)
        for name in ("position_tolerance_m", "rotation_tolerance_rad"):
            value = np.broadcast_to(np.asarray(getattr(self, name), dtype=np.float64), (3,))
            if not np.all((value > 0) & np.isfinite(value)):
                raise OptionError(name, getattr(self, name), "finite numbers > 0")
            object.__setattr__(self, name, value.copy())
        if self.free_axis not in (None, "x", "y", "z"):
            raise OptionError("free_axis", self.free_axis, "'x', 'y', 'z' or None")
        weights = np.ones(6)
        if self.rotation is None:
            weights[3:] = 0.0
        elif self.free_axis is not None:
            weights[3 + "xyz".index(self.free_axis)] = 0.0
        object.__setattr__(self, "_weights", weights)

    def error(self, placement: pin.SE3) -> np.ndarray:
        """(6,) the frame's error: position (world axes, m), then rotation (the frame's
        axes, rad: the log of ``placement.rotation.T @ rotation``); free axes are zero."""
        err = np.zeros(6)
        err[:3] = placement.translation - self.position
        if self.rotation is not None:
            err[3:] = pin.log3(self.rotation.T @ placement.rotation)
        return err * self._weights

    def reached(self, placement: pin.SE3) -> bool:
        """True when the frame at ``placement`` is within the tolerances."""
        err = np.abs(self.error(placement))
        return bool(
            np.all(err[:3] <= self.position_tolerance_m)
            and np.all(err[3:] <= self.rotation_tolerance_rad)
        )


@dataclass
class GoalSet:
    """Configurations of a group that reach a target, best first.

    Attributes:
        group: the joint group.
        target: what was asked.
        configurations: (n, dof), ranked by joint distance (Euclidean, rad) from the
            start; free in the scene.
        errors: (n, 6) the pose error of each (see :meth:`PoseTarget.error`).
        reason: empty when ``configurations`` holds any; else ``"unreachable"``,
            ``"outside the limits"`` or ``"in collision"``, with ``detail``.
        detail: a sentence on the reason (the best residual, the joint, the pair).
        seeds: how many seeds were tried.
    """

    group: str
    target: PoseTarget
    configurations: np.ndarray
    errors: np.ndarray
    reason: str = ""
    detail: str = ""
    seeds: int = 0

    def __bool__(self) -> bool:
        return len(self.configurations) > 0

    def __len__(self) -> int:
        return len(self.configurations)


def solve_ik(
    scene: Scene,
    group: str,
    target: PoseTarget,
    start: object = None,
    fixed: object = None,
    seeds: int = 32,
    rng: RngLike = None,
    max_iterations: int = 100,
) -> GoalSet:
    """The goal set of ``target`` for ``group`` (see the module docstring).

    Args:
        scene: the scene whose checker rejects configurations in collision.
        group: the joint group that moves (the other joints stay at ``fixed``).
        target: the pose to reach.
        start: the group's start configuration (first seed; ranking), default: ``fixed``'s.
        fixed: full configuration giving the other joints (default: the neutral one).
        seeds: how many starting points (the start, then random ones within the limits).
        rng: generator or seed of the random seeds.
        max_iterations: damped least-squares steps per seed.

    Raises:
        UnknownNameError: no such group or frame.
        OptionError: ``seeds`` or ``max_iterations`` below 1.
    """
    robot = scene.robot
    g = robot.group(group)
    if not robot.model.existFrame(target.frame):
        frames = [f.name for f in robot.model.frames]
        raise UnknownNameError("frame", target.frame, frames)
    for name, value in (("seeds", seeds), ("max_iterations", max_iterations)):
        if not isinstance(value, int) or isinstance(value, bool) or value < 1:
            raise OptionError(name, value, "an int >= 1")
    gen = make_rng(rng)
    full = robot.neutral() if fixed is None else scene.check_full(fixed, "fixed")
    q0 = full[g.q_indices] if start is None else as_configuration(start, g.size, "start")
    model, data = robot.model, robot.model.createData()
    frame_id = model.getFrameId(target.frame)
    checker = scene.checker(group, fixed=full)
    inits = [q0, *gen.uniform(g.lower, g.upper, size=(seeds - 1, g.size))]
    solutions, errors, outside, collided, best = [], [], [], [], np.inf
    for init in inits:
        q, placement = _descend(model, data, frame_id, full, g, target, init, max_iterations)
        err = target.error(placement)
        best = min(best, float(np.abs(err).max()))
        if not target.reached(placement):
            continue
        if np.any(q < g.lower) or np.any(q > g.upper):
            outside.append(q)
            continue
        if not checker.is_valid(q):
            collided.append(q)
            continue
        if any(np.max(np.abs(q - s)) < DISTINCT_RAD for s in solutions):
            continue
        solutions.append(q)
        errors.append(err)
    result = GoalSet(group, target, np.zeros((0, g.size)), np.zeros((0, 6)), seeds=len(inits))
    if solutions:
        order = np.argsort([np.linalg.norm(s - q0) for s in solutions], kind="stable")
        result.configurations = np.array(solutions)[order]
        result.errors = np.array(errors)[order]
    elif collided:
        closest = checker.closest(collided[0])
        result.reason = "in collision"
        result.detail = (
            f"{len(collided)} solution(s), all in collision; the first: "
            f"{closest.pair[0]}–{closest.pair[1]} at {closest.distance_m * 1e3:.1f} mm"
        )
    elif outside:
        q = outside[0]
        k = int(np.argmax(np.maximum(g.lower - q, q - g.upper)))
        result.reason = "outside the limits"
        result.detail = (
            f"{len(outside)} solution(s), all beyond a joint range; the first puts "
            f"{g.joints[k]} at {q[k]:.4g} rad, range [{g.lower[k]:.4g}, {g.upper[k]:.4g}]"
        )
    else:
        result.reason = "unreachable"
        result.detail = (
            f"no seed of {len(inits)} converged; the best came within {best:.3g} (m or rad)"
        )
    return result


def _descend(model, data, frame_id, full, group, target, q, iterations):
    """Damped least squares on the weighted frame error from ``q``; steps that leave the
    joint box are projected back onto it (a solution beyond it is reported as such only
    where the box itself holds none near)."""
    q = np.array(q, dtype=np.float64)
    x = full.copy()
    weights = target._weights
    columns = [model.joints[j].idx_v for j in group.joint_ids]
    placement = None
    for _ in range(iterations):
        x[group.q_indices] = q
        pin.framesForwardKinematics(model, data, x)
        placement = data.oMf[frame_id]
        err = target.error(placement)
        if np.all(np.abs(err[:3]) <= np.minimum(target.position_tolerance_m, CONVERGED)) and (
            np.all(np.abs(err[3:]) <= np.minimum(target.rotation_tolerance_rad, CONVERGED))
        ):
            break
        pin.computeJointJacobians(model, data, x)
        jac = pin.getFrameJacobian(model, data, frame_id, pin.LOCAL_WORLD_ALIGNED)
        jac = jac[:, columns].copy()
        if target.rotation is not None:  # the rotation error is in the frame's axes
            jac[3:] = placement.rotation.T @ jac[3:]
            jac[3:] = pin.Jlog3(target.rotation.T @ placement.rotation) @ jac[3:]
        jac *= weights[:, None]
        step = -jac.T @ np.linalg.solve(jac @ jac.T + DAMPING * np.eye(6), err)
        q = np.clip(q + step, group.lower, group.upper)
    x[group.q_indices] = q
    pin.framesForwardKinematics(model, data, x)
    return q, data.oMf[frame_id].copy()
