"""Cartesian moves: tool frames along straight lines, one arm or both on one parameter.

:func:`cartesian_move` moves each given frame from where the start configuration puts it
to its end pose: the origin along the straight segment, the orientation along the shortest
rotation (``pin.exp3(s·log3(R0ᵀR1))``), every frame on the same parameter s ∈ [0, 1], so two
arms start and end together. ``together=True`` instead applies one rigid displacement to
every frame (a screw motion about the world): their relative pose stays exactly what it was,
as for an object held with both hands.

The move is built by damped least squares from the previous waypoint (one step in s at a
time, the step halved where the solution jumps or leaves the path), and every joint segment
between waypoints is

* **bounded** off the path (the frame's origin; its orientation is exact at the waypoints
  only): the frame is placed by forward kinematics at points along the
  joint segment no further apart than ``deviation_m / (2 L)`` in the max-norm of the joints,
  where ``L`` bounds how fast a frame moves per radian of every joint at once: the sum over
  the group's joints of the frame's distance from the joint's origin (a revolute joint moves
  it at most that fast; 1 m/m for a prismatic one), taken at every point and grown by how
  much the points can move apart in between. Between two points a frame then moves at most
  half the tolerance, so it strays at most a quarter beyond what the points show, and each
  point must show at most half: :attr:`CartesianMove.deviation_m` is the largest distance
  seen, :attr:`CartesianMove.deviation_bound_m` that plus the proven remainder;
* **certified** free by the scene's checker (``check_motion``), like any planned motion.

When the line cannot be followed the move stops at the last certified waypoint and says
why: ``"unreachable"`` (the least-squares step does not converge: out of reach or at a
singularity), ``"deviation"`` (the joint motion leaves the tolerance even at the smallest
step: a wrist flip), ``"joint limits"`` or ``"collision"`` (with the pair), and
:attr:`CartesianMove.fraction` is how much of the line was achieved (MoveIt's
``computeCartesianPath`` contract, certified and for two arms).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from bpfps.collision.frames import FrameTable, frame_poses
from bpfps.errors import OptionError, UnknownNameError
from bpfps.scene import Scene

__all__ = ["CartesianMove", "cartesian_move", "path_deviation"]

#: Damping of the least-squares step (m², rad²).
DAMPING = 1e-8
#: Least-squares iterations per waypoint.
ITERATIONS = 50
#: A waypoint's pose error must be below this (m, rad).
CONVERGED = 1e-7
#: The smallest step in s before a move gives up (a share of the whole line).
MIN_STEP = 1e-4
#: Rotation (rad) weighed like this many metres in the step size.
ROTATION_SCALE_M = 0.1
#: A line shorter than this (m, rotation weighed as above) is no move at all.
STILL_M = 1e-12


@dataclass
class CartesianMove:
    """A Cartesian move and how far it got.

    Attributes:
        group: the joint group that moved.
        frames: the frames that followed their lines.
        path: (n, dof) joint waypoints, rad, the first the start; every segment certified.
        fraction: the share of the line achieved (1.0: all of it).
        reason: ``"done"``, or why it stopped (module docstring), with ``detail``.
        detail: a sentence on the reason (the pair, the joint, the residual).
        deviation_m: the largest distance of a frame from its line at the checked points
            (module docstring), m.
        deviation_bound_m: a bound on it everywhere along the joint path, m (at most the
            tolerance asked for).
    """

    group: str
    frames: tuple[str, ...]
    path: np.ndarray
    fraction: float
    reason: str
    detail: str = ""
    deviation_m: float = 0.0
    deviation_bound_m: float = 0.0

    @property
    def complete(self) -> bool:
        return self.reason == "done"


def _interpolate(start: pin.SE3, end: pin.SE3, s: float, together: pin.SE3 | None) -> pin.SE3:
    if together is not None:  # one rigid displacement D of every frame: D(s) ∘ start
        return pin.exp6(s * pin.log6(together)) * start
    rotation = start.rotation @ pin.exp3(s * pin.log3(start.rotation.T @ end.rotation))
    return pin.SE3(rotation, start.translation + s * (end.translation - start.translation))


#: Points on each frame's desired path that its deviation is measured against (a screw
#: motion's helix as a polyline: 200 chords of a turn are within 1.2e-4 of its radius).
PATH_POINTS = 401


def path_deviation(point: np.ndarray, polyline: np.ndarray) -> float:
    """Distance (m) of ``point`` from the polyline (k, 3) (a straight line: its two ends)."""
    return float(_distances(np.asarray(point, dtype=np.float64)[None], polyline)[0])


def cartesian_move(
    scene: Scene,
    group: str,
    start: object,
    ends: dict[str, pin.SE3],
    fixed: object = None,
    deviation_m: float = 0.001,
    step_m: float = 0.01,
    together: bool = False,
    whole: bool = False,
) -> CartesianMove:
    """Move ``group``'s frames along straight lines to ``ends`` (module docstring).

    Args:
        scene: the scene whose checker certifies every segment.
        group: the joint group that moves (``main``, ``slave``, ``both``, any robot's).
        start: the group's start configuration, rad.
        ends: frame → its end pose in the world (``pinocchio.SE3``). With ``together`` the
            first frame's end gives the displacement, and every frame moves by it.
        fixed: full configuration for the other joints (default: the neutral one).
        deviation_m: the largest distance a frame may stray from its line, m (> 0).
        step_m: the longest step along a line between waypoints, m (rotation counts
            :data:`ROTATION_SCALE_M` m a radian).
        together: move every frame by one rigid displacement (their relative pose kept).
        whole: only the whole line is of use (a task's approach): a step beyond a joint's
            range stops the move at once instead of being halved toward the range's end,
            so ``fraction`` is then only a lower bound of what can be achieved.

    Raises:
        UnknownNameError: unknown group or frame.
        OptionError: bad tolerances, ``ends`` or configurations.
    """
    robot = scene.robot
    g = robot.group(group)
    model = robot.model
    for name, value in (("deviation_m", deviation_m), ("step_m", step_m)):
        if isinstance(value, bool) or not isinstance(value, int | float) or not 0 < value < 1:
            raise OptionError(name, value, "a number in (0, 1) m")
    if not isinstance(ends, dict) or not ends:
        raise OptionError("ends", ends, "a mapping frame → pinocchio.SE3 (at least one)")
    for frame, pose in ends.items():
        if not model.existFrame(frame):
            raise UnknownNameError("frame", frame, [f.name for f in model.frames])
        if not isinstance(pose, pin.SE3) or not np.all(np.isfinite(pose.homogeneous)):
            raise OptionError(f"ends[{frame!r}]", pose, "a finite pinocchio.SE3")
    full = robot.neutral() if fixed is None else scene.check_full(fixed, "fixed")
    q0 = g.check(start, f"{group} start")
    checker = scene.checker(group, fixed=full)
    data = model.createData()
    frames = list(ends)
    ids = [model.getFrameId(f) for f in frames]
    columns = [model.joints[j].idx_v for j in g.joint_ids]

    def placements(q: np.ndarray) -> list[pin.SE3]:
        x = full.copy()
        x[g.q_indices] = q
        pin.framesForwardKinematics(model, data, x)
        return [pin.SE3(data.oMf[i]) for i in ids]

    first = placements(q0)
    displacement = ends[frames[0]] * first[0].inverse() if together else None
    finals = [displacement * p for p in first] if together else [ends[f] for f in frames]
    for frame, final in zip(frames, finals, strict=True):
        if together and not np.allclose(ends[frame].homogeneous, final.homogeneous, atol=1e-6):
            raise OptionError(
                f"ends[{frame!r}]",
                ends[frame].translation.tolist(),
                f"{final.translation.tolist()}: with together=True every frame moves by the "
                f"first one's displacement",
            )
    length = max(
        float(np.linalg.norm(b.translation - a.translation))
        + ROTATION_SCALE_M * float(np.linalg.norm(pin.log3(a.rotation.T @ b.rotation)))
        for a, b in zip(first, finals, strict=True)
    )

    def desired(s: float) -> list[pin.SE3]:
        return [_interpolate(a, b, s, displacement) for a, b in zip(first, finals, strict=True)]

    if together:
        grid = np.linspace(0.0, 1.0, PATH_POINTS)
        poses = [desired(t) for t in grid]
        lines = [np.array([pose[k].translation for pose in poses]) for k in range(len(ids))]
    else:
        lines = [
            np.stack([a.translation, b.translation]) for a, b in zip(first, finals, strict=True)
        ]
    prismatic = sum(1 for j in g.joint_ids if "Prismatic" in model.joints[j].shortname())

    table = FrameTable(model, frames, None, [g.joint_ids] * len(frames))

    def sample(qs: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The frames' positions (m, K, 3) at the group configurations qs (m, dof), and the
        largest speed bound (m a radian) of any frame at each (m,)."""
        x = np.repeat(full[None], len(qs), axis=0)
        x[:, g.q_indices] = qs
        points, _, lever = frame_poses(table, x)
        return points, lever.max(axis=1) + prismatic

    def solve(q: np.ndarray, targets: list[pin.SE3]) -> tuple[np.ndarray, float]:
        q = q.copy()
        residual = math.inf
        for _ in range(ITERATIONS):
            x = full.copy()
            x[g.q_indices] = q
            pin.framesForwardKinematics(model, data, x)
            errors, jacobians = [], []
            pin.computeJointJacobians(model, data, x)
            for i, target in zip(ids, targets, strict=True):
                err = pin.log6(target.inverse() * data.oMf[i]).vector  # in the frame
                errors.append(err)
                jac = pin.getFrameJacobian(model, data, i, pin.LOCAL)[:, columns]
                jacobians.append(pin.Jlog6(target.inverse() * data.oMf[i]) @ jac)
            err = np.concatenate(errors)
            residual = float(np.abs(err).max())
            if residual <= CONVERGED:
                break
            jac = np.vstack(jacobians)
            step = -jac.T @ np.linalg.solve(jac @ jac.T + DAMPING * np.eye(len(err)), err)
            q = q + step
        return q, residual

    path = [q0]
    still = length <= STILL_M  # already there (to rounding)
    s, ds = 0.0, 1.0 if still else min(1.0, step_m / length)
    worst = bound = 0.0
    reason, detail = "done", ""
    q = q0
    while s < 1.0 and not still:
        if ds < MIN_STEP:
            break
        s_next = min(1.0, s + ds)
        q_next, residual = solve(q, desired(s_next))
        if residual > CONVERGED:
            reason, detail = (
                "unreachable",
                f"the pose at s = {s_next:.4f} not reached ({residual:.2e})",
            )
            ds *= 0.5
            continue
        if np.any(q_next < g.lower) or np.any(q_next > g.upper):
            k = int(np.argmax(np.maximum(g.lower - q_next, q_next - g.upper)))
            reason = "joint limits"
            detail = (
                f"at s = {s_next:.4f} {g.joints[k]} would be {q_next[k]:.4g} rad, "
                f"range [{g.lower[k]:.4g}, {g.upper[k]:.4g}]"
            )
            if whole:
                break
            ds *= 0.5  # a shorter step may stay in range; at a limit none does
            continue
        off, beyond = _segment_deviation(sample, q, q_next, lines, deviation_m, len(g.joint_ids))
        if off > 0.5 * deviation_m or off + beyond > deviation_m:
            reason, detail = "deviation", f"{off * 1e3:.2f} mm off the line near s = {s_next:.4f}"
            ds *= 0.5
            continue
        if not checker.check_motion(q, q_next):
            closest = checker.closest(q_next) if not checker.is_valid(q_next) else None
            pair = f": {closest.pair[0]}–{closest.pair[1]}" if closest is not None else ""
            reason, detail = "collision", f"the motion to s = {s_next:.4f} is not free{pair}"
            break
        worst, bound = max(worst, off), max(bound, off + beyond)
        path.append(q_next)
        q, s = q_next, s_next
        reason, detail = "done", ""
        ds = min(ds * 2.0, step_m / length)
    if s >= 1.0 or still:
        reason, detail = "done", ""
    fraction = 1.0 if still else s
    return CartesianMove(
        group, tuple(frames), np.array(path), fraction, reason, detail, worst, bound
    )


def _segment_deviation(sample, qa, qb, lines, tolerance, joints) -> tuple[float, float]:
    """(the largest distance of a frame from its line at points along qa → qb, a bound on
    how much further it can stray between them), m (module docstring)."""
    span = float(np.abs(qb - qa).max())
    _, ends = sample(np.stack([qa, qb]))
    speed = 1.5 * float(ends.max())
    while True:
        count = max(2, math.ceil(span * 2.0 * speed / tolerance) + 1)
        spacing = span / (count - 1)
        points, speeds = sample(qa + np.linspace(0.0, 1.0, count)[:, None] * (qb - qa))
        worst = max(float(_distances(points[:, k], line).max()) for k, line in enumerate(lines))
        fastest = float(speeds.max())
        # between points a frame's distance from each joint's origin changes by at most
        # how far both move (the frame at most fastest·δ, an origin at most twice that)
        proven = fastest * (1.0 + 4.0 * joints * spacing)
        if proven <= speed:
            return worst, 0.5 * spacing * proven
        speed = 1.5 * proven


def _distances(points: np.ndarray, polyline: np.ndarray) -> np.ndarray:
    """Distance (m) of each of ``points`` (m, 3) from the polyline (k, 3)."""
    a, d = polyline[:-1], polyline[1:] - polyline[:-1]
    length2 = np.einsum("ij,ij->i", d, d)
    rel = points[:, None, :] - a[None]
    t = np.einsum("mij,ij->mi", rel, d) / np.where(length2 > 0.0, length2, 1.0)
    t = np.clip(np.where(length2 > 0.0, t, 0.0), 0.0, 1.0)
    gap = rel - t[:, :, None] * d[None]
    return np.sqrt((gap**2).sum(axis=2)).min(axis=1)
