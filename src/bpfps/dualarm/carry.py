"""Two hands on one object: a closed chain, planned on the leading arm's joints.

An object held by both flanges fixes their relative pose. :class:`ClosedChain` makes that
constraint a space a planner can search: the *leader*'s joints are free, and the
*follower*'s configuration is a function of them, the inverse kinematics of the fixed
relative pose. On the PUMA560 that is the closed form with its branch kept (the branch, and
the 2π alias of each joint, that the follower holds at the start); elsewhere damped least
squares from the follower's start configuration. A leader state is valid when the follower
has a solution within its limits and both arms (and the object, attached to the leader) are
free. A leader motion is checked in sub-steps of at most ``step_rad``: at each the follower
is solved again, the follower may not jump (at most :data:`JUMP_RATIO` times the leader's
sub-step, plus :data:`JUMP_SLACK_RAD`), and the straight 12-joint motion between two
sub-steps is certified by the scene's checker of both arms.

Between two solved states the arms move along a straight line in joint space, and there the
relative pose is not exactly kept. :meth:`ClosedChain.refine` splits the planned path until
that error is *proven* below the tolerance (1 mm and 0.01 rad by default): each piece is
sampled by forward kinematics at points close enough that the error, which changes at most
as fast as the two frames move (a bound from each joint's lever arm, as in
:mod:`bpfps.cartesian`), cannot exceed it in between. The refined path is certified again
piece by piece, time-parameterised (rest to rest along the pieces, which it follows
exactly) and replayed finely; :attr:`CarryResult.relative_error_bound` is the proven bound.
"""

from __future__ import annotations

import itertools
import math
import time
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from bpfps.collision.frames import FrameTable, frame_poses
from bpfps.errors import OptionError
from bpfps.planner.core import BoxSpace, Capabilities, Problem
from bpfps.scene import Scene

__all__ = ["CarryResult", "ClosedChain", "carry_segment", "plan_carry"]

#: The follower may move at most this many times the leader's sub-step (max-norm) ...
JUMP_RATIO = 8.0
#: ... plus this, rad.
JUMP_SLACK_RAD = 0.05
#: Leader sub-step of a checked motion, rad.
STEP_RAD = 0.05
#: Proven relative-pose tolerance of a refined path: m, rad.
TOLERANCE_M = 1e-3
TOLERANCE_RAD = 1e-2
#: Goals of the leader's goal set tried, nearest first.
GOALS = 4


class ClosedChain:
    """A leader arm's joints as a planning space, the follower solved from them (module
    docstring). It meets :class:`~bpfps.planner.core.ValidityChecker`.

    Args:
        scene: the scene (the object attached to the leader's flange, with both hands'
            links allowed).
        leader, follower: the arms' groups (``main``, ``slave``).
        frames: the leader's and the follower's held frames (their flanges).
        both: the group of both arms' joints (``both``).
        relative: the follower's frame in the leader's.
        fixed: full configuration (the follower's part is its reference: the branch kept).
        step_rad: leader sub-step of a checked motion, rad.
    """

    def __init__(
        self,
        scene: Scene,
        leader: str,
        follower: str,
        frames: tuple[str, str],
        both: str,
        relative: pin.SE3,
        fixed: np.ndarray,
        step_rad: float = STEP_RAD,
    ) -> None:
        if not (isinstance(step_rad, int | float) and 0 < step_rad <= 1.0):
            raise OptionError("step_rad", step_rad, "a number in (0, 1] rad")
        robot = scene.robot
        self.scene, self.robot = scene, robot
        self.leader, self.follower = robot.group(leader), robot.group(follower)
        self.relative = pin.SE3(relative)
        self.fixed = scene.check_full(fixed, "fixed").copy()
        self.reference = self.fixed[self.follower.q_indices].copy()
        self.step = float(step_rad)
        self.model, self.data = robot.model, robot.model.createData()
        self.leader_frame, self.follower_frame = frames
        self.lf = self.model.getFrameId(self.leader_frame)
        self.ff = self.model.getFrameId(self.follower_frame)
        self.both = robot.group(both)
        self.checker = scene.checker(both, fixed=self.fixed)
        self.queries = 0
        self.capabilities = Capabilities()
        # the leader's flange ∘ the relative pose (where the follower's must be), and the
        # follower's flange, each with its own arm's lever arms
        self._frames = FrameTable(
            self.model,
            [self.leader_frame, self.follower_frame],
            [self.relative, None],
            [self.leader.joint_ids, self.follower.joint_ids],
        )
        from bpfps.ik import puma_base

        self._base = puma_base(robot, self.follower, self.fixed)
        self.branch = self._branch_of(self.reference)

    # -- the follower ----------------------------------------------------------------------

    def _target(self, q_leader: np.ndarray) -> pin.SE3:
        x = self.fixed.copy()
        x[self.leader.q_indices] = q_leader
        pin.framesForwardKinematics(self.model, self.data, x)
        return self.data.oMf[self.lf] * self.relative

    def _branches(self, target: pin.SE3) -> np.ndarray | None:
        """The follower's closed-form branches (8, 6) at ``target`` (None: not a PUMA)."""
        from bpfps.ik import puma_branches

        if self._base is None:
            return None
        return puma_branches(self.robot, self.follower, target, self.fixed, self._base)

    def _branch_of(self, reference: np.ndarray) -> int | None:
        rows = self._branches(self._target(self.fixed[self.leader.q_indices]))
        if rows is None:
            return None
        gaps = [
            np.inf if np.isnan(r).any() else float(np.abs(self._alias(r) - reference).max())
            for r in rows
        ]
        return int(np.argmin(gaps))

    def _alias(self, row: np.ndarray) -> np.ndarray:
        """Each joint's 2π alias nearest the reference (kept within the limits if one is)."""
        q = row + 2 * np.pi * np.round((self.reference - row) / (2 * np.pi))
        for k in range(len(q)):
            lo, hi = self.follower.lower[k], self.follower.upper[k]
            if q[k] < lo and q[k] + 2 * np.pi <= hi:
                q[k] += 2 * np.pi
            elif q[k] > hi and q[k] - 2 * np.pi >= lo:
                q[k] -= 2 * np.pi
        return q

    def follow(self, q_leader: np.ndarray) -> np.ndarray | None:
        """The follower's configuration for the leader's, or None (no solution in range)."""
        target = self._target(q_leader)
        if self.branch is not None:
            rows = self._branches(target)
            q = rows[self.branch]
            if np.isnan(q).any():
                return None
            q = self._alias(q)
        else:
            from bpfps.ik import PoseTarget, _descend

            goal = PoseTarget(self.follower_frame, target.translation, target.rotation)
            q, placement = _descend(
                self.model,
                self.data,
                self.ff,
                self.fixed,
                self.follower,
                goal,
                self.reference,
                100,
            )
            if not goal.reached(placement):
                return None
        if np.any(q < self.follower.lower) or np.any(q > self.follower.upper):
            return None
        return q

    def full(self, q_leader: np.ndarray, q_follower: np.ndarray) -> np.ndarray:
        """The configuration of ``both`` for a leader and a follower configuration."""
        x = self.fixed.copy()
        x[self.leader.q_indices] = q_leader
        x[self.follower.q_indices] = q_follower
        return x[self.both.q_indices]

    # -- the validity checker --------------------------------------------------------------

    def is_valid(self, q: np.ndarray) -> bool:
        self.queries += 1
        f = self.follow(q)
        return f is not None and self.checker.is_valid(self.full(q, f))

    def _walk(self, a: np.ndarray, b: np.ndarray) -> float:
        """How far (fraction) the leader's motion a → b is proven free, follower solved."""
        n = max(1, math.ceil(float(np.abs(b - a).max()) / self.step))
        prev_l, prev_f = a, self.follow(a)
        if prev_f is None:
            return 0.0
        for i in range(1, n + 1):
            self.queries += 1
            q_l = a + (i / n) * (b - a)
            q_f = self.follow(q_l)
            if q_f is None:
                return (i - 1) / n
            jump = float(np.abs(q_f - prev_f).max())
            if jump > JUMP_RATIO * float(np.abs(q_l - prev_l).max()) + JUMP_SLACK_RAD:
                return (i - 1) / n
            if not self.checker.check_motion(self.full(prev_l, prev_f), self.full(q_l, q_f)):
                return (i - 1) / n
            prev_l, prev_f = q_l, q_f
        return 1.0

    def check_motion(self, a: np.ndarray, b: np.ndarray) -> bool:
        return self._walk(np.asarray(a, float), np.asarray(b, float)) >= 1.0

    def advance(self, a: np.ndarray, b: np.ndarray, forward: bool = True) -> float:
        return self._walk(np.asarray(a, float), np.asarray(b, float))

    def clearance(self, q: np.ndarray) -> float:
        f = self.follow(q)
        return -1.0 if f is None else self.checker.clearance(self.full(q, f))

    # -- the refined path ------------------------------------------------------------------

    def errors(self, cs: np.ndarray) -> np.ndarray:
        """(n, 3): at each ``both`` configuration the relative-pose error (m, rad) and the
        sum of the two frames' lever arms to their arms' joints (m a radian of every joint
        at once: how fast the error can change)."""
        cs = np.atleast_2d(np.asarray(cs, dtype=np.float64))
        qs = np.repeat(self.fixed[None], len(cs), axis=0)
        qs[:, self.both.q_indices] = cs
        pos, rot, lever = frame_poses(self._frames, qs)
        gap = np.linalg.norm(pos[:, 0] - pos[:, 1], axis=1)
        # ‖R₀ − R₁‖_F = 2√2 sin(θ/2), θ the angle of R₀ᵀR₁
        frob = np.sqrt(((rot[:, 0] - rot[:, 1]) ** 2).sum(axis=(1, 2)))
        angle = 2.0 * np.arcsin(np.minimum(1.0, frob / (2.0 * math.sqrt(2.0))))
        return np.stack([gap, angle, lever.sum(axis=1)], axis=1)

    def piece_error(self, c0: np.ndarray, c1: np.ndarray) -> tuple[float, float]:
        """Proven bounds (m, rad) on the relative-pose error along the straight ``both``
        motion c0 → c1 (module docstring): the largest error at points at most ``spacing``
        apart (max-norm), plus half a spacing times how fast it can change: the lever sum
        (grown by how far the joints can move in between) for the position, one radian a
        radian of every joint for the rotation."""
        span = float(np.abs(c1 - c0).max())
        joints = len(c0)
        ends = self.errors(np.stack([c0, c1]))
        speed = 1.5 * float(ends[:, 2].max())
        turn = float(joints)
        while True:
            count = max(2, math.ceil(span * speed / TOLERANCE_M) + 1)
            count = max(count, math.ceil(span * turn / TOLERANCE_RAD) + 1)
            spacing = span / (count - 1)
            found = self.errors(c0 + np.linspace(0.0, 1.0, count)[:, None] * (c1 - c0))
            pos, rot, fastest = found.max(axis=0)
            proven = float(fastest) * (1.0 + 4.0 * joints * spacing)
            if proven <= speed:
                return float(pos) + 0.5 * spacing * proven, float(rot) + 0.5 * spacing * turn
            speed = 1.5 * proven

    def refine(self, path: np.ndarray, depth: int = 12) -> tuple[np.ndarray, float, float]:
        """The leader's path as a ``both`` path whose every piece keeps the relative pose
        within the tolerance (proven), with the worst bounds (m, rad).

        Raises:
            OptionError: a piece cannot be brought within the tolerance (the follower has no
                solution or jumps there): the path was not checked by this chain.
        """
        out = [self.full(path[0], self.follow(path[0]))]
        worst_m = worst_rad = 0.0
        for a, b in itertools.pairwise(path):
            n = max(1, math.ceil(float(np.abs(b - a).max()) / self.step))
            stack = [
                (a + (i / n) * (b - a), a + ((i + 1) / n) * (b - a), 0) for i in reversed(range(n))
            ]
            while stack:
                qa, qb, level = stack.pop()
                fa, fb = self.follow(qa), self.follow(qb)
                if fa is None or fb is None:
                    raise OptionError("path", "a state", "states the follower can reach")
                m, r = self.piece_error(self.full(qa, fa), self.full(qb, fb))
                if m <= TOLERANCE_M and r <= TOLERANCE_RAD:
                    out.append(self.full(qb, fb))
                    worst_m, worst_rad = max(worst_m, m), max(worst_rad, r)
                    continue
                if level >= depth:
                    raise OptionError(
                        "path", f"{m:.2e} m, {r:.2e} rad off", "pieces within the tolerance"
                    )
                mid = 0.5 * (qa + qb)
                stack += [(mid, qb, level + 1), (qa, mid, level + 1)]
        return np.array(out), worst_m, worst_rad


@dataclass
class CarryResult:
    """A two-handed carry.

    Attributes:
        path: (n, 12) ``both`` waypoints, rad, every piece certified and within tolerance.
        relative_error_bound: proven bounds on the relative-pose error, (m, rad).
        goal: the leader's goal reached (None: none).
        planning_s: seconds spent planning (the leader's planner and the refinement).
        message: why it failed ("" when solved).
    """

    path: np.ndarray | None
    relative_error_bound: tuple[float, float]
    goal: np.ndarray | None
    planning_s: float
    message: str = ""

    @property
    def success(self) -> bool:
        return self.path is not None


def plan_carry(
    scene: Scene,
    leader: str,
    follower: str,
    frames: tuple[str, str],
    both: str,
    start: np.ndarray,
    target: pin.SE3,
    grasp: pin.SE3,
    rng: np.random.Generator,
    max_time_s: float = 5.0,
) -> CarryResult:
    """Carry the object held by both hands to the world pose ``target``.

    Args:
        scene: the scene, the object attached to the leader's flange.
        leader, follower: the holding arms.
        frames: the frames that hold it (the leader's, the follower's).
        both: the group of both arms' joints.
        start: full configuration, both holding.
        target: the object's goal pose in the world.
        grasp: the object in the leader's flange frame.
        rng: the planner's generator.
        max_time_s: the planner's cap per goal.
    """
    from bpfps.ik import PoseTarget, solve_ik
    from bpfps.jointspace import default_options
    from bpfps.planner.rrt import plan

    t0 = time.perf_counter()
    robot = scene.robot
    model, data = robot.model, robot.model.createData()
    pin.framesForwardKinematics(model, data, start)
    lf, ff = frames
    relative = data.oMf[model.getFrameId(lf)].inverse() * data.oMf[model.getFrameId(ff)]
    chain = ClosedChain(scene, leader, follower, frames, both, relative, start)
    g = chain.leader
    q0 = start[g.q_indices]
    if not chain.is_valid(q0):
        return CarryResult(
            None, (0.0, 0.0), None, time.perf_counter() - t0, "the start of the carry is not free"
        )
    flange = target * grasp.inverse()
    goal = PoseTarget(lf, flange.translation.copy(), flange.rotation.copy())
    found = solve_ik(scene, leader, goal, start=q0, fixed=start, rng=rng, collision=False)
    goals = [q for q in found.configurations if chain.is_valid(q)][:GOALS]
    if not goals:
        why = found.reason if not found else "the follower cannot hold on at any of them"
        return CarryResult(
            None, (0.0, 0.0), None, time.perf_counter() - t0, f"no goal for the carry: {why}"
        )
    options = default_options(max_time_s=max_time_s, joints=g.size)
    space = BoxSpace(g.lower, g.upper)
    message = ""
    for q_goal in goals:
        result = plan(Problem(space, chain, q0, q_goal), options, rng)
        if not result.success:
            message = f"the closed chain was not planned: {result.status.value}"
            continue
        both, err_m, err_rad = chain.refine(result.path)
        for c0, c1 in itertools.pairwise(both):  # the refined pieces, again
            if not chain.checker.check_motion(c0, c1):
                raise AssertionError("a refined piece of a certified motion is not free")
        return CarryResult(both, (err_m, err_rad), q_goal, time.perf_counter() - t0)
    return CarryResult(None, (0.0, 0.0), None, time.perf_counter() - t0, message)


def carry_segment(run, name: str, group: str, to: pin.SE3) -> None:
    """The two-handed carry step of a task (:mod:`bpfps.dualarm.task`): ``group`` holds
    exactly the two holding arms' joints."""
    from bpfps.dualarm.task import _Failed

    leader, follower = run.holders[0], run.holders[1]
    robot = run.robot
    joints = set(robot.group(leader.arm).joint_ids) | set(robot.group(follower.arm).joint_ids)
    if set(robot.group(group).joint_ids) != joints:
        raise _Failed(
            f"{name}: group {group!r} is not made of {leader.arm} and {follower.arm}, the "
            "arms that hold the object"
        )
    result = plan_carry(
        run.scene,
        leader.arm,
        follower.arm,
        (leader.frame, follower.frame),
        group,
        run.q,
        to,
        leader.grasp,
        run.gen,
    )
    if not result.success:
        raise _Failed(f"{name}: {result.message}")
    figures = {
        "relative_error_bound_m": result.relative_error_bound[0],
        "relative_error_bound_rad": result.relative_error_bound[1],
    }
    run.timed(name, "carry", group, result.path, figures, result.planning_s)
