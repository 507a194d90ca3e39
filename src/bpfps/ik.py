"""Inverse kinematics: pose targets and the goal sets that reach them.

A :class:`PoseTarget` is the pose of one frame of a joint group: a position, an orientation,
and a tolerance per axis, with the rotation about one of the frame's axes left free if asked
(a tool that may spin about its own axis). :func:`solve_ik` finds configurations of the group
that put the frame there, by Pinocchio damped least squares from many seeds (the first is
the start configuration, the others are drawn from the given generator), within the joint
limits, and keeps those the scene's checker finds free. It returns a :class:`GoalSet`:
distinct solutions ranked by joint distance from the start, each with its pose error. When
none is kept, the goal set says why: ``"unreachable"`` (no seed converged; the best residual
is given), ``"outside the limits"`` (the closed form finds solutions only beyond the joint
ranges) or ``"in collision"`` (every solution is, and the closest pair of the first is
named).
"""

from __future__ import annotations

import itertools
import math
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
#: Whether plans to a pose follow its Cartesian field by default (docs/planners.md).
CARTESIAN_FIELD = False
#: Solutions closer than this (rad, max-norm) are the same one.
DISTINCT_RAD = 1e-3
#: A seed is dropped when its error has not fallen below this share of what it was this
#: many steps before (damped Gauss-Newton near a solution divides it by far more); when
#: every seed is dropped so, they are run again with their whole budget. Measured on 30
#: random reachable poses (``scripts/ik_bench.py``, Panda and UR5): 30/30 each, as
#: without the exit, at about a third of the time a solution (29/30 on the UR5 with the
#: exit alone, without the second run). Compiled since: 1.3 ms a solution on the Panda,
#: 0.86 on the UR5 (docs/dual-arm.md).
STALL_WINDOW = 10
STALL_RATIO = 0.8
#: When no seed reaches the target, the :data:`POLISHED` nearest go on for :data:`POLISH`
#: times the iterations.
POLISHED = 4
POLISH = 5
#: Rounds of fresh seeds when no free solution is found.
RETRIES = 3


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
        relative_to: a frame of another group (e.g. ``main_flange``): ``position`` and
            ``rotation`` are then in that frame, and the target moves with it (the slave's
            flange held in the main's: :meth:`in_world` places it). None: the world.
    """

    frame: str
    position: np.ndarray
    rotation: np.ndarray | None = None
    position_tolerance_m: float | np.ndarray = 1e-6
    rotation_tolerance_rad: float | np.ndarray = 1e-6
    free_axis: str | None = None
    relative_to: str | None = None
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
        if self.relative_to is not None and not isinstance(self.relative_to, str):
            raise OptionError("relative_to", self.relative_to, "a frame name or None")
        weights = np.ones(6)
        if self.rotation is None:
            weights[3:] = 0.0
        elif self.free_axis is not None:
            weights[3 + "xyz".index(self.free_axis)] = 0.0
        object.__setattr__(self, "_weights", weights)

    def in_world(self, reference: pin.SE3) -> PoseTarget:
        """The target in the world, ``relative_to``'s frame being at ``reference`` (the
        target itself when it is in the world already)."""
        if self.relative_to is None:
            return self
        rotation = None if self.rotation is None else reference.rotation @ self.rotation
        return PoseTarget(
            self.frame,
            reference.rotation @ self.position + reference.translation,
            rotation,
            self.position_tolerance_m,
            self.rotation_tolerance_rad,
            self.free_axis,
        )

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
        return bool(self.within(self.error(placement)))

    def within(self, error: np.ndarray) -> bool | np.ndarray:
        """True when ``error`` (from :meth:`error`) is within the tolerances; for
        (n, 6) errors, (n,) booleans."""
        err = np.abs(error)
        return (err[..., :3] <= self.position_tolerance_m).all(axis=-1) & (
            err[..., 3:] <= self.rotation_tolerance_rad
        ).all(axis=-1)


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
    collision: bool = True,
) -> GoalSet:
    """The goal set of ``target`` for ``group`` (see the module docstring).

    Args:
        scene: the scene whose checker rejects configurations in collision.
        group: the joint group that moves (the other joints stay at ``fixed``).
        target: the pose to reach.
        start: the group's start configuration (first seed; ranking), default: ``fixed``'s.
        fixed: full configuration giving the other joints (default: the neutral one); a
            target ``relative_to`` a frame is placed where ``fixed`` puts that frame.
        seeds: how many starting points (the start, then random ones within the limits).
        rng: generator or seed of the random seeds.
        max_iterations: damped least-squares steps per seed.
        collision: reject solutions in collision (False: the caller checks them, as a
            closed chain does with the other arm moving too).

    Raises:
        UnknownNameError: no such group or frame.
        OptionError: ``seeds`` or ``max_iterations`` below 1; a target relative to a frame
            that the group itself moves.
    """
    robot = scene.robot
    g = robot.group(group)
    for name in (target.frame, target.relative_to):
        if name is not None and not robot.model.existFrame(name):
            frames = [f.name for f in robot.model.frames]
            raise UnknownNameError("frame", name, frames)
    for name, value in (("seeds", seeds), ("max_iterations", max_iterations)):
        if not isinstance(value, int) or isinstance(value, bool) or value < 1:
            raise OptionError(name, value, "an int >= 1")
    gen = make_rng(rng)
    _, _, full, data, target = _in_world(scene, group, target, fixed)
    q0 = full[g.q_indices] if start is None else as_configuration(start, g.size, "start")
    model = robot.model
    frame_id = model.getFrameId(target.frame)
    # the group's checker: the one its planning and its Cartesian moves use in this scene
    # (the whole robot's, one per scene, cost a task 30 ms more in checkers built)
    checker = scene.checker(group, fixed=full) if collision else None

    analytic = _puma_candidates(robot, data, g, target, full)
    if analytic is not None:  # the closed form: every branch, no seeds
        inits = list(analytic)
        found = [_placed(model, data, frame_id, full, g, q) for q in inits]
    else:
        descend = _descender(robot, data, frame_id, full, g, target)
        inits = [q0, *gen.uniform(g.lower, g.upper, size=(seeds - 1, g.size))]
        found = [descend(init, max_iterations, True) for init in inits]
        if not any(target.reached(placement) for _, placement in found):
            # every seed stalled or failed: give each its whole budget before saying why
            found = [descend(init, max_iterations, False) for init in inits]
        if not any(target.reached(placement) for _, placement in found):
            # none converged: the nearest few go on (slow convergence near a joint limit
            # or a singularity, e.g. a Panda deep in a bin: 5 of 10 seeds came within
            # 2e-5..6e-3 and stopped; polished, all 5 reached)
            nearest = np.argsort([np.abs(target.error(p)).max() for _, p in found])
            found = found + [
                descend(found[k][0], POLISH * max_iterations, False) for k in nearest[:POLISHED]
            ]
    solutions, errors, outside, collided, best = [], [], [], [], np.inf

    def sort(found) -> None:
        nonlocal best
        if not found:
            return
        qs = np.array([q for q, _ in found])
        errs = np.array([target.error(placement) for _, placement in found])
        best = min(best, float(np.abs(errs).max(axis=1).min()))
        inside = ((qs >= g.lower) & (qs <= g.upper)).all(axis=1)
        for k in np.flatnonzero(target.within(errs)):
            q = qs[k]
            if not inside[k]:
                outside.append(q)
                continue
            if solutions and np.abs(np.asarray(solutions) - q).max(axis=1).min() < DISTINCT_RAD:
                continue  # a solution already kept (checked before the costlier collision)
            if collision and not checker.is_valid(q):
                collided.append(q)
                continue
            solutions.append(q)
            errors.append(errs[k])

    sort(found)
    rounds = 0
    while analytic is None and not solutions and rounds < RETRIES:
        # none free (every one found in collision, or none converged): fresh seeds (a
        # UR5 among crates: 3 of 10 seed sets found only colliding branches)
        rounds += 1
        fresh = gen.uniform(g.lower, g.upper, size=(seeds, g.size))
        inits.extend(fresh)
        sort([descend(init, max_iterations, True) for init in fresh])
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
    elif analytic is not None:
        result.reason = "unreachable"
        result.detail = "the closed form has no branch there: the pose is beyond the arm's reach"
    else:
        result.reason = "unreachable"
        result.detail = (
            f"no seed of {len(inits)} converged; the best came within {best:.3g} (m or rad)"
        )
    return result


def _reference(robot, data, group, frame: str, full: np.ndarray) -> pin.SE3:
    """Where ``full`` puts ``frame``, which ``group`` must not move (a relative target)."""
    model = robot.model
    frame_id = model.getFrameId(frame)
    moved = model.supports[model.frames[frame_id].parentJoint]
    if set(moved) & set(group.joint_ids):
        raise OptionError("relative_to", frame, f"a frame that group {group.name!r} does not move")
    pin.framesForwardKinematics(model, data, full)
    return pin.SE3(data.oMf[frame_id])


def _placed(model, data, frame_id, full, group, q):
    """(q, the frame's placement at q)."""
    x = full.copy()
    x[group.q_indices] = q
    pin.framesForwardKinematics(model, data, x)
    return q, data.oMf[frame_id].copy()


def _descender(robot, data, frame_id, full, group, target):
    """A function (seed, iterations, stall) → (q, placement) of the damped least-squares
    descent: compiled (:func:`bpfps.collision.frames.descend`, the same steps) where the
    kernel models the robot's joints, :func:`_descend` otherwise. The placement is
    Pinocchio's, so what is accepted is measured outside the compiled code."""
    from bpfps.collision.frames import descend
    from bpfps.collision.kernel import KernelUnsupported, joint_rows

    model = robot.model
    try:
        jt = joint_rows(model)
    except KernelUnsupported:
        jt = None

    if jt is None:

        def python(q, iterations, stall):
            return _descend(model, data, frame_id, full, group, target, q, iterations, stall)

        return python
    frame = model.frames[frame_id]
    placement = np.ascontiguousarray(frame.placement.homogeneous)
    rows = np.array([j - 1 for j in group.joint_ids], dtype=np.int64)
    idx = np.asarray(group.q_indices, dtype=np.int64)
    rotation = np.ascontiguousarray(
        np.eye(3) if target.rotation is None else np.asarray(target.rotation, float)
    )
    tol = np.concatenate(
        [
            np.minimum(target.position_tolerance_m, CONVERGED),
            np.minimum(target.rotation_tolerance_rad, CONVERGED),
        ]
    )
    base = np.ascontiguousarray(full, dtype=np.float64)
    position = np.asarray(target.position, dtype=np.float64)

    def compiled(q, iterations, stall):
        q = descend(
            jt,
            base,
            idx,
            rows,
            frame.parentJoint - 1,
            placement,
            rotation,
            position,
            target._weights,
            tol,
            group.lower,
            group.upper,
            np.asarray(q, dtype=np.float64),
            int(iterations),
            STALL_WINDOW if stall else 0,
            STALL_RATIO,
            DAMPING,
        )
        return _placed(model, data, frame_id, full, group, q)

    return compiled


def _descend(model, data, frame_id, full, group, target, q, iterations, stall=False):
    """Damped least squares on the weighted frame error from ``q``; steps that leave the
    joint box are projected back onto it, so what it returns is always within the limits
    (only the closed form finds solutions beyond them). With ``stall`` a seed whose error
    does not fall to :data:`STALL_RATIO` of what it was :data:`STALL_WINDOW` steps before
    is given up (near a solution the steps divide it by far more)."""
    q = np.array(q, dtype=np.float64)
    x = full.copy()
    weights = target._weights
    columns = [model.joints[j].idx_v for j in group.joint_ids]
    history: list[float] = []
    for k in range(iterations):
        x[group.q_indices] = q
        pin.framesForwardKinematics(model, data, x)
        placement = data.oMf[frame_id]
        err = target.error(placement)
        if np.all(np.abs(err[:3]) <= np.minimum(target.position_tolerance_m, CONVERGED)) and (
            np.all(np.abs(err[3:]) <= np.minimum(target.rotation_tolerance_rad, CONVERGED))
        ):
            break
        norm = float(np.abs(err).max())
        history.append(norm)
        if stall and k >= STALL_WINDOW and norm > STALL_RATIO * history[k - STALL_WINDOW]:
            break  # not converging (a limit, a singularity, a far basin): the next seed
        pin.computeJointJacobians(model, data, x)
        jac = pin.getFrameJacobian(model, data, frame_id, pin.LOCAL_WORLD_ALIGNED)
        jac = jac[:, columns].copy()
        if target.rotation is not None:  # the rotation error is in the frame's axes
            jac[3:] = placement.rotation.T @ jac[3:]
            jac[3:] = pin.Jlog3(target.rotation.T @ placement.rotation) @ jac[3:]
        jac *= weights[:, None]
        step = -jac.T @ np.linalg.solve(jac @ jac.T + DAMPING * np.eye(6), err)
        q = np.clip(q + step, group.lower, group.upper)
    return _placed(model, data, frame_id, full, group, q)


# --------------------------------------------------------------------------- the PUMA560

_TAU = 2.0 * math.pi
#: A closed-form angle this close beyond a joint's range (rad) is taken as on it.
_ON_LIMIT = 1e-9


def _puma_lengths() -> tuple[float, float, float, float]:
    from bpfps.urdf.dh import PUMA560_DH

    return PUMA560_DH[1].a, PUMA560_DH[2].a, PUMA560_DH[2].d, PUMA560_DH[3].d


#: The DH lengths the closed form takes: a2, a3, d3, d4 (m).
_PUMA_LENGTHS = _puma_lengths()


def puma560_ik(pose: np.ndarray) -> np.ndarray:
    """Every branch of the PUMA560's inverse kinematics, closed form, from its DH table.

    Args:
        pose: (4, 4) the flange (DH frame 6) in the arm's base frame (DH frame 0).

    Returns:
        (8, 6) joint angles in [−π, π]: shoulder left/right × elbow up/down × wrist
        flip/no flip (Paul and Zhang's solution, as in Corke's ``ikine6s``). A branch the
        pose lies beyond (out of reach) is a row of NaN.
    """
    from bpfps.collision.frames import puma560_branches

    pose = np.asarray(pose, dtype=float)
    if pose.shape != (4, 4):
        raise ValueError(f"puma560_ik takes a (4, 4) pose, not shape {pose.shape}")
    out = np.empty((8, 6))
    puma560_branches(pose, *_PUMA_LENGTHS, out)
    return out


#: The reflection across the world's y = 0 plane: the slave PUMA is the main one mirrored.
_MIRROR = np.diag([1.0, -1.0, 1.0, 1.0])


def _puma_flange(robot, group) -> str | None:
    """The flange frame the closed form solves for ``group`` (None: not a generated PUMA560
    arm)."""
    from bpfps.urdf.generate import DUAL_ARM_NAME, SINGLE_ARM_NAME

    frames = {DUAL_ARM_NAME: {"main": "main_flange", "slave": "slave_flange"}}
    frames[SINGLE_ARM_NAME] = {"arm": "flange"}
    return frames.get(robot.name, {}).get(group.name)


def puma_base(robot, group, full: np.ndarray, data=None) -> np.ndarray | None:
    """Where ``full`` puts the base (DH frame 0) of ``group``'s arm, (4, 4), in the
    (mirrored, for the slave) frame the closed form works in; None where the closed form
    does not apply (not the generated PUMA560 or its dual)."""
    frame = _puma_flange(robot, group)
    if frame is None:
        return None
    data = robot.model.createData() if data is None else data
    frame_id = robot.model.getFrameId(frame)
    at_zero = _placed(robot.model, data, frame_id, full, group, np.zeros(group.size))[1]
    at_zero = at_zero.homogeneous
    if group.name == "slave":
        at_zero = _MIRROR @ at_zero @ _MIRROR
    return at_zero @ _PUMA_ZERO_INVERSE


def _puma_zero_inverse() -> np.ndarray:
    """The inverse of the DH chain's flange at zero angles (frame 6 in frame 0)."""
    from bpfps.urdf.dh import PUMA560_DH, dh_transform

    chain = np.eye(4)
    for row in PUMA560_DH:
        chain = chain @ dh_transform(0.0, row)
    return np.linalg.inv(chain)


_PUMA_ZERO_INVERSE = _puma_zero_inverse()


def puma_branches(
    robot, group, pose: pin.SE3, full: np.ndarray, base: np.ndarray | None = None
) -> np.ndarray | None:
    """The eight closed-form branches (8, 6) of ``group``'s flange at the world ``pose``
    (rows of NaN beyond reach; angles in [−π, π], not yet within the limits), or None
    where the closed form does not apply. ``base``: :func:`puma_base`'s, when known."""
    if base is None:
        base = puma_base(robot, group, full)
        if base is None:
            return None
    target = pose.homogeneous
    if group.name == "slave":
        target = _MIRROR @ target @ _MIRROR
    return puma560_ik(np.linalg.inv(base) @ target)


def _closed_form_solves(robot, group, target: PoseTarget) -> bool:
    """True when the PUMA560's closed form gives every solution of ``target``: the flange
    of a generated PUMA560 arm, with a whole orientation."""
    return (
        _puma_flange(robot, group) == target.frame
        and target.rotation is not None
        and target.free_axis is None
    )


def _puma_candidates(robot, data, group, target, full) -> list[np.ndarray] | None:
    """The PUMA560's closed-form solutions of ``target`` (every branch, and every 2π alias
    within the joint ranges), or None where the closed form does not apply (another robot
    or frame, or a target with a free or unconstrained orientation)."""
    if not _closed_form_solves(robot, group, target):
        return None
    pose = pin.SE3(target.rotation, np.asarray(target.position, dtype=np.float64))
    base = puma_base(robot, group, full, data)
    rows = puma_branches(robot, group, pose, full, base)
    rows = rows[~np.isnan(rows).any(axis=1)]
    # each angle and its 2π aliases, (branches, dof, 3); a value a rounding error beyond
    # its range is at the range's end
    values = rows[:, :, None] + _TAU * np.array([-1.0, 0.0, 1.0])
    lo, hi = group.lower[None, :, None], group.upper[None, :, None]
    inside = (values >= lo - _ON_LIMIT) & (values <= hi + _ON_LIMIT)
    values = np.clip(values, lo, hi).tolist()
    combos = []
    for q, v, ok in zip(rows.tolist(), values, inside.tolist(), strict=True):
        choices = [
            [a for a, keep in zip(vj, okj, strict=True) if keep] or [qj]
            for qj, vj, okj in zip(q, v, ok, strict=True)
        ]
        combos.extend(itertools.product(*choices))
    return list(np.array(combos).reshape(-1, group.size))


def _in_world(scene: Scene, group: str, target: PoseTarget, fixed: object):
    """(robot, group, full configuration, model data, the target in the world) of a pose
    goal of ``group`` with the other joints at ``fixed``."""
    robot = scene.robot
    g = robot.group(group)
    full = robot.neutral() if fixed is None else scene.check_full(fixed, "fixed")
    data = robot.model.createData()
    if target.relative_to is not None:
        target = target.in_world(_reference(robot, data, g, target.relative_to, full))
    return robot, g, full, data, target


def goal_sampler(
    scene: Scene, group: str, target: PoseTarget, fixed: object = None, max_iterations: int = 300
):
    """Goals of ``target`` sampled lazily while a planner plans (OMPL's
    ``GoalLazySamples``): a function of the planner's generator that runs one damped
    least-squares descent from a seed drawn in the joint limits and returns the
    configuration when it reaches the target (the planner checks that it is free), else
    None. For a target the closed form solves there is nothing to sample: None."""
    robot, g, full, data, target = _in_world(scene, group, target, fixed)
    model = robot.model
    if _closed_form_solves(robot, g, target):
        return None
    descend = _descender(robot, data, model.getFrameId(target.frame), full, g, target)

    def sample(gen: np.random.Generator) -> np.ndarray | None:
        q, placement = descend(gen.uniform(g.lower, g.upper), max_iterations, False)
        return q if target.reached(placement) else None

    return sample


def pose_attraction(scene: Scene, group: str, target: PoseTarget, fixed: object = None):
    """The Cartesian field of a pose goal: a function of ``group``'s configuration that
    returns the unit joint direction of one damped least-squares step toward ``target``
    (the frame pulled toward its pose through the Jacobian, each axis weighed as the
    target's tolerances weigh it: a free spin pulls nothing), or zeros at the target."""
    robot, g, full, data, target = _in_world(scene, group, target, fixed)
    model = robot.model
    frame_id = model.getFrameId(target.frame)
    columns = [model.joints[j].idx_v for j in g.joint_ids]
    goal = pin.SE3(
        target.rotation if target.rotation is not None else np.eye(3),
        np.asarray(target.position, dtype=np.float64),
    )
    weights = target._weights
    x = full.copy()

    def pull(q: np.ndarray) -> np.ndarray:
        x[g.q_indices] = q
        pin.computeJointJacobians(model, data, x)
        pin.updateFramePlacements(model, data)
        here = data.oMf[frame_id]
        error = goal.inverse() * here
        e = weights * pin.log6(error).vector
        jac = weights[:, None] * (
            pin.Jlog6(error) @ pin.getFrameJacobian(model, data, frame_id, pin.LOCAL)[:, columns]
        )
        step = -jac.T @ np.linalg.solve(jac @ jac.T + DAMPING * np.eye(6), e)
        norm = float(np.linalg.norm(step))
        return step / norm if norm > 0.0 else step

    return pull


# --------------------------------------------------------------------------- planning to a pose


@dataclass
class PosePlan:
    """A plan of one group to a pose target.

    Attributes:
        plan: the :class:`~bpfps.jointspace.ArmPlan` (None: the goal set was empty).
        goals: the goal set the target gave.
        goal_index: which of ``goals.configurations`` the plan reaches (-1: none, or a
            goal sampled while planning).
        pose_error: (6,) the reached goal's pose error (see :meth:`PoseTarget.error`).
        tried: how many goals rooted the goal tree.
        sampled: the plan reached a goal sampled while it planned.
    """

    plan: object
    goals: GoalSet
    goal_index: int = -1
    pose_error: np.ndarray | None = None
    tried: int = 0

    sampled: bool = False

    @property
    def success(self) -> bool:
        return self.goal_index >= 0 or self.sampled


def plan_to_pose(
    scene: Scene,
    group: str,
    start: object,
    target: PoseTarget,
    fixed: object = None,
    rng: RngLike = None,
    options=None,
    max_goals: int = 4,
    seeds: int = 32,
    recheck_resolution: float | None = None,
    field: bool = CARTESIAN_FIELD,
) -> PosePlan:
    """Plan ``group`` from ``start`` to any configuration that puts ``target.frame`` at the
    target: one :func:`~bpfps.jointspace.plan_arm` call whose goal tree is rooted at the
    ``max_goals`` solutions of :func:`solve_ik` nearest the start (the goal set), and, where
    the solutions are numeric and fewer than ``max_goals``, more sampled while it plans
    (:func:`goal_sampler`); with ``field``, BPFPS-RRT's start tree follows the pose's
    Cartesian field (:func:`pose_attraction`; the default by the sweep in
    docs/planners.md, "The Cartesian field"); the path
    ends at the goal it reaches, which ``goal_index`` names among the goal set (-1 with
    ``success`` still true: a sampled goal, ``pose_error`` then measured at it).

    Raises:
        OptionError: ``max_goals`` below 1; see :func:`solve_ik` and ``plan_arm``.
    """
    from bpfps.jointspace import plan_arm

    if not isinstance(max_goals, int) or isinstance(max_goals, bool) or max_goals < 1:
        raise OptionError("max_goals", max_goals, "an int >= 1")
    gen = make_rng(rng)
    goals = solve_ik(scene, group, target, start=start, fixed=fixed, seeds=seeds, rng=gen)
    result = PosePlan(plan=None, goals=goals)
    if not goals:
        return result
    chosen = goals.configurations[:max_goals]
    result.plan = plan_arm(
        scene,
        group,
        start,
        chosen,
        options,
        rng=gen,
        fixed=fixed,
        recheck_resolution=recheck_resolution,
        # few solutions found: more sampled while planning (a full set needs none)
        goal_sampler=goal_sampler(scene, group, target, fixed) if len(goals) < max_goals else None,
        attraction=pose_attraction(scene, group, target, fixed) if field else None,
    )
    result.tried = len(chosen)
    if result.plan.result.success:
        end = result.plan.result.path[-1]
        gaps = np.abs(chosen - end).max(axis=1)
        k = int(np.argmin(gaps))
        if gaps[k] < DISTINCT_RAD:
            result.goal_index = k
            result.pose_error = goals.errors[k]
        else:  # a goal sampled while planning
            robot, g, full, data, placed = _in_world(scene, group, target, fixed)
            model = robot.model
            _, placement = _placed(model, data, model.getFrameId(target.frame), full, g, end)
            result.sampled = True
            result.pose_error = placed.error(placement)
    return result
