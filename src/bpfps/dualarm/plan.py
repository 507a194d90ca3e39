"""Plan two arms that move at the same time: prioritised (the paper's) or composite.

Prioritised, as in the paper's §6:

1. the main arm is planned among the static obstacles (the slave is left out: it will get
   out of the way), with any planner of the toolkit;
2. its path is time-parameterised (toppra, :func:`bpfps.trajectory.parameterize`);
3. the slave is planned in space-time (:mod:`bpfps.dualarm.spacetime`) among the obstacles
   *and the main arm moving along that trajectory*, to arrive at its goal at a horizon
   ``T`` (tried in turn: ``horizons × max(T_main, T_direct)``, T_direct the slave's fastest
   straight motion), with any planner; waiting is allowed, time only runs forward, every
   edge is certified against the moving main arm;
4. the slave's plan becomes its trajectory (each edge in its own time window), and the
   executed motion of both arms is replayed at fine time steps (:func:`bpfps.dualarm.
   replay.replay`). A motion that the replay finds in contact is never returned as solved.

Composite: both arms as one 12-DOF group (``plan_arm(scene, "both", ...)``), one path, one
time parameterisation for both.

:func:`plan_dual` returns a :class:`DualPlan`: the status (which arm failed and why), the
arms' plans and trajectories, the replay, and the time spent on planning, time
parameterisation and validation.
"""

from __future__ import annotations

import enum
import functools
import itertools
import time
from collections.abc import Mapping
from dataclasses import dataclass, field, replace
from typing import Literal

import numpy as np

from bpfps.dualarm.replay import Motion, Replay, replay
from bpfps.dualarm.replay import prepare as prepare_replay
from bpfps.dualarm.spacetime import SpaceTimeChecker
from bpfps.errors import OptionError, UnknownNameError
from bpfps.jointspace import ArmPlan, default_options, in_collision, plan_arm
from bpfps.planner import PlannerOptions, PlanResult, Problem, RngLike, make_rng, plan
from bpfps.scene import Scene
from bpfps.trajectory import (
    PUMA560_ACCELERATION_LIMITS,
    PUMA560_VELOCITY_LIMITS,
    Trajectory,
    from_timed_edges,
    load_toppra,
    minimum_duration,
    parameterize,
)

Mode = Literal["prioritised", "composite"]


class DualStatus(enum.Enum):
    """How a dual-arm plan ended."""

    SOLVED = "solved"
    INVALID_START = "start in collision"
    INVALID_GOAL = "goal in collision"
    MAIN_FAILED = "main arm not planned"
    SLAVE_FAILED = "slave arm not planned"
    COMPOSITE_FAILED = "both arms not planned"
    GROUP_FAILED = "group not planned"
    REPLAY_FAILED = "replay found a contact"

    @property
    def solved(self) -> bool:
        return self is DualStatus.SOLVED


@functools.cache
def _main_defaults(joints: int | None = None) -> PlannerOptions:
    # one frozen object a process (a job asks every time); no corner cutting: every
    # waypoint is a stop of the executed motion
    return replace(default_options(joints=joints), corner_rounds=0)


@functools.cache
def _slave_defaults() -> PlannerOptions:
    # no potential field: it steers along straight (q, τ) lines, which a rest-to-rest edge
    # with acceleration limits cannot follow (measured: it failed most tight horizons);
    # 2 s per horizon; never lazy: space-time motions are the checker's own (its extend
    # gives each new state a time), not straight lines between sampled states
    return replace(
        default_options(max_time_s=2.0),
        potential_field=False,
        corner_rounds=0,
        lazy_resolution=None,
    )


@dataclass(frozen=True)
class DualArmOptions:
    """Options of :func:`plan_dual`.

    Attributes:
        mode: ``"prioritised"`` (the paper's) or ``"composite"``. Default "prioritised".
        main: the main arm's planner options (composite: the 12-DOF planner's); None: the
            joint-space defaults without corner cutting (every waypoint is a stop).
        slave: the slave's planner options in space-time (their time cap applies to each
            horizon); None: the joint-space BPFPS-RRT defaults without the potential field
            (part C steers along straight space-time lines that rest-to-rest edges cannot
            follow) and without corner cutting, 2 s per horizon.
        velocity_limits: per-joint velocity limits of one arm, rad/s (both arms alike).
            Default :data:`~bpfps.trajectory.PUMA560_VELOCITY_LIMITS`.
        acceleration_limits: per-joint acceleration limits, rad/s². Default
            :data:`~bpfps.trajectory.PUMA560_ACCELERATION_LIMITS`.
        horizons: the slave's arrival times tried, as multiples of max(T_main, T_direct),
            each >= 1; a plan found is then compressed in time as far as it stays certified.
            Default (4.0, 8.0).
        rounds: the horizons are tried in rounds; round k gives each horizon this share of
            the slave's time cap (increasing, the last 1.0). A short first round over every
            horizon keeps one hard horizon from holding the plan up while an easier one
            would solve at once. Default (0.05, 1.0).
        time_scale: rad of space-time per second. Default 1.0.
        parameterization: ``"toppra"`` or ``"analytic"`` (the same time-optimal profile in
            closed form). Default "toppra".
        replay_step_s: replay at most this far apart, s. Default 0.001.
        replay_max_step_rad: and no joint more than this between samples. Default 0.005.
    """

    mode: Mode = "prioritised"
    main: PlannerOptions | None = None
    slave: PlannerOptions | None = None
    velocity_limits: np.ndarray = field(default_factory=lambda: PUMA560_VELOCITY_LIMITS.copy())
    acceleration_limits: np.ndarray = field(
        default_factory=lambda: PUMA560_ACCELERATION_LIMITS.copy()
    )
    horizons: tuple[float, ...] = (4.0, 8.0)
    rounds: tuple[float, ...] = (0.05, 1.0)
    time_scale: float = 1.0
    parameterization: Literal["toppra", "analytic"] = "toppra"
    replay_step_s: float = 0.001
    replay_max_step_rad: float = 0.005

    def __post_init__(self) -> None:
        if self.mode not in ("prioritised", "composite"):
            raise OptionError("mode", self.mode, "'prioritised' or 'composite'")
        for name in ("velocity_limits", "acceleration_limits"):
            value = np.asarray(getattr(self, name), dtype=float)
            if value.ndim != 1 or not np.all(np.isfinite(value)) or not np.all(value > 0):
                raise OptionError(name, getattr(self, name), "finite per-joint limits > 0")
            object.__setattr__(self, name, value)
        if not self.horizons or any(
            not isinstance(h, int | float) or not (1.0 <= h < np.inf) for h in self.horizons
        ):
            raise OptionError("horizons", self.horizons, "factors >= 1")
        rounds = self.rounds
        if (
            not rounds
            or any(not isinstance(r, int | float) or not (0.0 < r <= 1.0) for r in rounds)
            or list(rounds) != sorted(rounds)
            or rounds[-1] != 1.0
        ):
            raise OptionError("rounds", rounds, "increasing shares in (0, 1], the last 1.0")
        if self.parameterization not in ("toppra", "analytic"):
            raise OptionError("parameterization", self.parameterization, "'toppra', 'analytic'")
        for name in ("time_scale", "replay_step_s", "replay_max_step_rad"):
            value = getattr(self, name)
            if not (isinstance(value, int | float) and 0 < value < np.inf):
                raise OptionError(name, value, "a finite number > 0")


@dataclass
class DualPlan:
    """A dual-arm plan.

    Attributes:
        status: how it ended; ``message`` says which arm failed and why.
        mode: ``"prioritised"`` or ``"composite"``.
        arms: the arms' planning results: ``main`` (an :class:`~bpfps.jointspace.ArmPlan`)
            and ``slave`` (the space-time :class:`~bpfps.planner.PlanResult`, states
            ``[q, τ]``) -- or ``both`` for composite.
        trajectories: group → trajectory of the executed motion.
        motion: both arms over time (None unless both arms were planned).
        replay: the replay of ``motion`` (None unless run).
        timings_s: seconds spent on ``setup`` (the checkers: the scene's, cached by it,
            and the slave's space-time one; the replay's tables; and, once a process, the
            compiled code they run, loaded from numba's cache), ``planning``,
            ``parameterization``, ``validation`` and ``total`` (all of it).
        horizon_s: the slave's arrival time (prioritised), s.
        options: the options used.
        goals: for arms given a pose goal (:class:`~bpfps.ik.PoseTarget`), what was
            reached: arm → ``{"frame", "relative_to", "configuration_rad", "pose_error",
            "rank", "candidates"}`` (``rank``: which of the goal set's solutions, nearest
            the start first; the pose error in m and rad, see ``PoseTarget.error``).
    """

    status: DualStatus
    message: str
    mode: str
    arms: dict[str, ArmPlan | PlanResult] = field(default_factory=dict)
    trajectories: dict[str, Trajectory] = field(default_factory=dict)
    motion: Motion | None = None
    replay: Replay | None = None
    timings_s: dict[str, float] = field(default_factory=dict)
    horizon_s: float = float("nan")
    options: DualArmOptions | None = None
    goals: dict[str, dict] = field(default_factory=dict)

    @property
    def success(self) -> bool:
        return self.status.solved

    @property
    def duration_s(self) -> float:
        """When both arms are at rest at their goals, s (nan when unsolved)."""
        return self.motion.duration if self.motion is not None else float("nan")

    def waypoints(self, arm: str) -> np.ndarray:
        """An arm's path waypoints, rad (``main``, ``slave``; composite: its half of both)."""
        if arm in self.trajectories:
            return self.trajectories[arm].waypoints
        both = self.trajectories["both"].waypoints
        return both[:, :6] if arm == "main" else both[:, 6:]


def plan_dual(
    scene: Scene,
    starts: dict[str, object],
    goals: dict[str, object],
    options: DualArmOptions | None = None,
    rng: RngLike = None,
) -> DualPlan:
    """Plan both arms from ``starts`` to ``goals`` (group → configuration, rad).

    Args:
        scene: the scene (robot with groups ``main``, ``slave``, ``both``).
        starts, goals: ``{"main": q, "slave": q}`` (6 values each, rad). A goal may be a
            :class:`~bpfps.ik.PoseTarget` instead (a pose of the arm's flange, in the world
            or ``relative_to`` the other arm's frame): each arm's goal set is solved
            (:func:`~bpfps.ik.solve_ik`, the arm a target is relative to first, the other
            then with the first at its goal) and the pairs of goals are planned nearest
            first, up to :data:`POSE_GOALS` of each; ``DualPlan.goals`` says which was
            reached.
        options: :class:`DualArmOptions` (default: prioritised, the toolkit's defaults).
        rng: generator, seed or None; the arms' planners draw from it in turn.

    Returns:
        A :class:`DualPlan`; failure is a status, never an exception.

    Raises:
        UnknownNameError: a robot without the groups, or unknown arms in starts/goals.
        ConfigurationShapeError, NonFiniteConfigurationError, JointLimitError: bad input.
    """
    o = options if options is not None else DualArmOptions()
    load_toppra()  # once per process, not inside the timings
    t_start = time.perf_counter()
    gen = make_rng(rng)
    if isinstance(goals, Mapping) and any(_is_pose(g) for g in goals.values()):
        return _plan_to_poses(scene, starts, goals, o, gen, t_start)
    robot = scene.robot
    full = {}
    for which, table in (("start", starts), ("goal", goals)):
        if not isinstance(table, Mapping):
            raise OptionError(f"{which}s", table, "a mapping {'main': q, 'slave': q} (rad)")
        unknown = set(table) - {"main", "slave"}
        if unknown:
            raise UnknownNameError(
                f"arm in the {which}s", sorted(map(str, unknown))[0], ("main", "slave")
            )
        q = robot.neutral()
        for arm in ("main", "slave"):
            group = robot.group(arm)
            if arm not in table:
                raise OptionError(f"{which}s", sorted(table), "configurations of main and slave")
            q[group.q_indices] = group.check(table[arm], f"{arm} {which}")
        full[which] = q
    return _plan_full(scene, full, o, gen, t_start)


def _plan_full(scene, full, o: DualArmOptions, gen, t_start: float, goal_set=None) -> DualPlan:
    """:func:`plan_dual` from full start and goal configurations. ``goal_set`` (composite):
    more full goal configurations, the goal tree rooted at each valid one."""
    timings = {"setup": 0.0, "planning": 0.0, "parameterization": 0.0, "validation": 0.0}
    result = DualPlan(DualStatus.SOLVED, "", o.mode, timings_s=timings, options=o)
    _timed(result, "setup", _prepare, scene, full, o)
    everything = scene.checker("all")
    if goal_set is not None:  # the valid ones, the first of them the goal
        valid = [q for q in goal_set if everything.is_valid(q)]
        full = {**full, "goal": valid[0] if valid else goal_set[0], "goals": valid}
    for which, status in (("start", DualStatus.INVALID_START), ("goal", DualStatus.INVALID_GOAL)):
        if everything.is_valid(full[which]):  # the nearest pair only for the message
            continue
        closest = everything.closest(full[which])
        if closest.clearance_m <= 0.0:
            result.status = status
            result.message = in_collision(f"{which} of both arms", closest, scene.safety_margin_m)
            return _finish(result, t_start)
    if o.mode == "composite":
        _composite(scene, full, o, gen, result)
    else:
        _prioritised(scene, full, o, gen, result)
    if result.motion is not None:
        t0 = time.perf_counter()
        result.replay = replay(result.motion, o.replay_step_s, o.replay_max_step_rad)
        timings["validation"] += time.perf_counter() - t0
        if not result.replay.free:
            result.status = DualStatus.REPLAY_FAILED
            result.message = f"the replay found a contact: {result.replay.summary()}"
    return _finish(result, t_start)


def plan_group(
    scene: Scene,
    group: str,
    start: object,
    goal: object,
    fixed: object = None,
    options: PlannerOptions | None = None,
    rng: RngLike = None,
    replay_step_s: float = 0.001,
    replay_max_step_rad: float = 0.005,
) -> DualPlan:
    """One joint group of any robot planned, time-parameterised and replay-validated, as
    :func:`plan_dual` does for two arms (mode ``"single"``; limits from
    :func:`bpfps.trajectory.group_limits`). ``goal`` may be a goal set (k, dof): one goal
    tree rooted at each valid one, the path ending at the one reached; or a
    :class:`~bpfps.ik.PoseTarget`: its goal set (the :data:`GOAL_SET` solutions nearest the
    start) planned so, ``DualPlan.goals`` saying which was reached.

    Returns:
        A :class:`DualPlan` whose ``arms`` and ``trajectories`` hold ``group``.
    """
    from bpfps.trajectory import group_limits

    load_toppra()  # once per process, not inside the timings
    t_start = time.perf_counter()
    robot = scene.robot
    g = robot.group(group)
    base = robot.neutral() if fixed is None else scene.check_full(fixed, "fixed")
    if _is_pose(goal):
        from bpfps.ik import solve_ik

        gen = make_rng(rng)
        q0 = g.check(start, f"{group} start")
        found = solve_ik(scene, group, goal, start=q0, fixed=base, seeds=POSE_SEEDS, rng=gen)
        if not found:
            why = f"no goal for {group}: {found.reason} ({found.detail})"
            result = DualPlan(DualStatus.INVALID_GOAL, why, "single")
            return _finish(result, t_start)
        chosen = found.configurations[:GOAL_SET]
        result = plan_group(
            scene, group, q0, chosen, base, options, gen, replay_step_s, replay_max_step_rad
        )
        if result.arms.get(group) is not None and result.arms[group].success:
            end = result.arms[group].path[-1]
            k = int(np.argmin(np.abs(chosen - end).max(axis=1)))
            result.goals[group] = _reached(goal, chosen[k], found.errors[k], k, len(found))
        result.timings_s["total"] = time.perf_counter() - t_start
        return result
    goal_rows = np.asarray(goal, dtype=np.float64)
    if goal_rows.ndim == 2:  # a goal set: one search rooted at every valid one
        goals = [g.check(row, f"{group} goal {k}") for k, row in enumerate(goal_rows)]
        if not goals:
            raise OptionError("goal", "an empty goal set", "at least one configuration")
        goal = goals[0]
    else:
        goals = None
    full = {}
    for which, q in (("start", start), ("goal", goal)):
        f = base.copy()
        f[g.q_indices] = g.check(q, f"{group} {which}")
        full[which] = f
    timings = {"setup": 0.0, "planning": 0.0, "parameterization": 0.0, "validation": 0.0}
    result = DualPlan(DualStatus.SOLVED, "", "single", timings_s=timings)
    # the checker first (cached by the scene): pair classes, culling, bounding bodies and
    # compiled warm-up are set-up, not planning (0.5 s for Baxter's 679 pairs). It checks
    # every pair the group moves and, once, those it cannot: the whole robot's validity
    checker = _timed(result, "setup", scene.checker, group, fixed=base)
    if goals is not None:  # the valid goals of the set; the first one's reason otherwise
        valid = [q for q in goals if checker.is_valid(q)]
        if valid:
            goals = valid
            full["goal"][g.q_indices] = valid[0]
    for which, status in (("start", DualStatus.INVALID_START), ("goal", DualStatus.INVALID_GOAL)):
        if checker.is_valid(full[which][g.q_indices]):  # the kernel's answer
            continue
        closest = scene.checker("all").closest(full[which])  # Coal, to name the pair
        if closest.clearance_m <= 0.0:
            result.status = status
            result.message = in_collision(f"{which} of {group}", closest, scene.safety_margin_m)
            return _finish(result, t_start)
    if options is None:
        options = _main_defaults(scene.robot.group(group).size)
    arm = _timed(
        result,
        "planning",
        plan_arm,
        scene,
        group,
        full["start"][g.q_indices],
        full["goal"][g.q_indices] if goals is None else np.array(goals),
        options,
        rng,
        base,
    )
    result.arms[group] = arm
    if not arm.success:
        result.status = DualStatus.GROUP_FAILED
        result.message = f"{group}: {arm.result.status.value}"
        return _finish(result, t_start)
    vmax, amax = group_limits(robot, group)
    trajectory = _timed(result, "parameterization", parameterize, arm.path, vmax, amax)
    result.trajectories[group] = trajectory
    result.motion = Motion(scene, {group: trajectory}, base)
    t0 = time.perf_counter()
    result.replay = replay(result.motion, replay_step_s, replay_max_step_rad)
    timings["validation"] += time.perf_counter() - t0
    if not result.replay.free:
        result.status = DualStatus.REPLAY_FAILED
        result.message = f"the replay found a contact: {result.replay.summary()}"
    return _finish(result, t_start)


#: Goals of each arm's goal set tried by :func:`plan_dual` for pose goals, nearest first.
POSE_GOALS = 3
#: Goals of a pose's goal set (nearest the start first) that root one goal tree
#: (:func:`plan_group`).
GOAL_SET = 8
#: Pairs of the arms' goals (nearest the start first) that root the composite goal tree.
GOAL_PAIRS = 3
#: IK seeds of a numeric goal set (the PUMA's closed form needs none).
POSE_SEEDS = 32


def _is_pose(goal: object) -> bool:
    from bpfps.ik import PoseTarget

    return isinstance(goal, PoseTarget)


def _reached(goal, q, err, rank: int, count: int) -> dict:
    """What ``DualPlan.goals`` (and ``plan.json``) keep of a pose goal reached."""
    return {
        "frame": goal.frame,
        "relative_to": goal.relative_to,
        "configuration_rad": np.asarray(q).tolist(),
        "pose_error": np.asarray(err).tolist(),
        "rank": rank,
        "candidates": count,
    }


def _plan_to_poses(scene, starts, goals, o, gen, t_start) -> DualPlan:
    """:func:`plan_dual` with pose goals (see its docstring)."""
    from bpfps.ik import solve_ik

    robot = scene.robot
    if not isinstance(starts, Mapping) or set(starts) != {"main", "slave"}:
        raise OptionError("starts", starts, "configurations of main and slave (rad)")
    if set(goals) != {"main", "slave"}:
        raise OptionError("goals", sorted(map(str, goals)), "goals of main and slave")
    full = robot.neutral()
    for arm in ("main", "slave"):
        full[robot.group(arm).q_indices] = robot.group(arm).check(starts[arm], f"{arm} start")
    first, second = "main", "slave"
    main_goal = goals["main"]
    if _is_pose(main_goal) and main_goal.relative_to is not None:
        moved = robot.model.frames[robot.model.getFrameId(main_goal.relative_to)].parentJoint
        if set(robot.model.supports[moved]) & set(robot.group("slave").joint_ids):
            first, second = "slave", "main"  # main's target moves with the slave

    def goal_set(arm: str, fixed: np.ndarray, collision: bool = True):
        goal = goals[arm]
        group = robot.group(arm)
        if not _is_pose(goal):
            q = group.check(goal, f"{arm} goal")
            return [(q, None, 0)], 1, ""
        found = solve_ik(
            scene,
            arm,
            goal,
            start=full[group.q_indices],
            fixed=fixed,
            seeds=POSE_SEEDS,
            rng=gen,
            collision=collision,
        )
        if not found:
            return [], found.seeds, f"no goal for {arm}: {found.reason} ({found.detail})"
        chosen = zip(found.configurations[:POSE_GOALS], found.errors, strict=False)
        return [(q, e, k) for k, (q, e) in enumerate(chosen)], len(found), ""

    last: DualPlan | None = None
    why = ""
    firsts, count1, why1 = goal_set(first, full)
    if o.mode == "composite":  # one goal tree rooted at every pair of goals
        arms = (scene, goal_set, goals[second], first, second, firsts, count1, full)
        pairs, why = _goal_pairs(*arms, shared=True)
        if not pairs:  # none free so: each first goal's own goal set, collisions rejected
            pairs, why = _goal_pairs(*arms, shared=False)
        if pairs:  # the nearest the start (both arms' joints, max-norm) root the tree
            pairs.sort(key=lambda p: float(np.abs(p[0] - full).max()))
            pairs = pairs[:GOAL_PAIRS]
            full_start = {"start": full, "goal": pairs[0][0]}
            plan = _plan_full(scene, full_start, o, gen, t_start, [p[0] for p in pairs])
            if plan.arms.get("both") is not None and plan.arms["both"].success:
                reached = plan.arms["both"].path[-1]
                both = robot.group("both").q_indices
                k = int(np.argmin([np.abs(p[0][both] - reached).max() for p in pairs]))
                for arm, (q, err, rank, n) in ((first, pairs[k][1]), (second, pairs[k][2])):
                    if err is not None:
                        plan.goals[arm] = _reached(goals[arm], q, err, rank, n)
            plan.timings_s["total"] = time.perf_counter() - t_start
            return plan
        result = DualPlan(DualStatus.INVALID_GOAL, why1 or why, o.mode, options=o)
        return _finish(result, t_start)
    # prioritised: the pairs nearest first, one plan each (a goal tree rooted at the main's
    # goal set reached farther goals, and the slave then had longer to go: 1.85× the joint
    # goals' time on arms-swap-sides against 1.21× so, scripts/pose_goals.py --seeds 10)
    for q1, err1, k1 in firsts:
        fixed = full.copy()
        fixed[robot.group(first).q_indices] = q1
        seconds, count2, why = goal_set(second, fixed)
        for q2, err2, k2 in seconds:
            plan = plan_dual(scene, starts, {first: q1, second: q2}, o, gen)
            for arm, q, err, k, n in (
                (first, q1, err1, k1, count1),
                (second, q2, err2, k2, count2),
            ):
                if err is not None:
                    plan.goals[arm] = _reached(goals[arm], q, err, k, n)
            last = plan
            if plan.success:
                plan.timings_s["total"] = time.perf_counter() - t_start
                return plan
    if last is not None:
        last.timings_s["total"] = time.perf_counter() - t_start
        return last
    result = DualPlan(DualStatus.INVALID_GOAL, why1 or why, o.mode, options=o)
    return _finish(result, t_start)


def _goal_pairs(
    scene, goal_set, second_goal, first, second, firsts, count1, full, shared: bool
) -> tuple[list, str]:
    """The pairs of the arms' goals (full configuration, first's, second's) and why the
    last of the second arm's goal sets was empty. ``shared``: the second arm's goal set is
    solved once for every first goal that puts its target at the same place (a target
    relative to the first's flange, which every first goal puts at the same pose), its
    collisions not rejected but each pair checked whole; else solved for each first goal,
    its collisions rejected there (the pairs are checked where they are planned)."""
    from bpfps.ik import _reference

    robot = scene.robot
    g1, g2 = robot.group(first), robot.group(second)
    data = robot.model.createData()
    everything = scene.checker("all") if shared else None
    solved: list[tuple[np.ndarray | None, tuple]] = []  # (reference placement, goal set)
    pairs, why = [], ""
    for q1, err1, k1 in firsts:
        fixed = full.copy()
        fixed[g1.q_indices] = q1
        found = None
        if shared:
            reference = None
            if _is_pose(second_goal) and second_goal.relative_to is not None:
                reference = _reference(robot, data, g2, second_goal.relative_to, fixed).homogeneous
            for where, known in solved:  # the same place to 1e-12: the same goal set
                if (where is None) == (reference is None) and (
                    where is None or np.abs(where - reference).max() < 1e-12
                ):
                    found = known
                    break
            if found is None:
                found = goal_set(second, fixed, collision=False)
                solved.append((reference, found))
        else:
            found = goal_set(second, fixed)
        seconds, count2, why = found
        for q2, err2, k2 in seconds:
            end = fixed.copy()
            end[g2.q_indices] = q2
            if everything is None or everything.is_valid(end):
                pairs.append((end, (q1, err1, k1, count1), (q2, err2, k2, count2)))
    return pairs, why


def _finish(result: DualPlan, t_start: float) -> DualPlan:
    result.timings_s["total"] = time.perf_counter() - t_start
    if result.status.solved and not result.message:
        what = "both arms" if result.mode != "single" else ", ".join(result.arms)
        result.message = f"{what} planned ({result.mode}), motion {result.duration_s:.2f} s"
    return result


def _timed(result: DualPlan, stage: str, function, *args, **kwargs):
    t0 = time.perf_counter()
    value = function(*args, **kwargs)
    result.timings_s[stage] += time.perf_counter() - t0
    return value


def _parameterize(path: np.ndarray, vmax: np.ndarray, amax: np.ndarray, o: DualArmOptions):
    return parameterize(path, vmax, amax, method=o.parameterization)


def _prepare(scene, full, o: DualArmOptions) -> None:
    """The set-up a job would otherwise do inside its planning and validation: the scene's
    checkers it asks for (the whole robot's, which judges the start and goal, and the one
    :func:`_prioritised` or :func:`_composite` plans the first arm on; cached by the scene)
    and the replay's tables and code."""
    scene.checker("all")
    if o.mode == "composite":
        scene.checker("both")
    else:
        scene.checker("main", fixed=full["start"], **_MAIN_AMONG_OBSTACLES)
    prepare_replay(scene)


#: How :func:`_prioritised` plans the main arm: among the static obstacles, the slave left
#: out (its checker's arguments, which :func:`_prepare` builds ahead).
_MAIN_AMONG_OBSTACLES = {"backend": "auto", "ignore": ("slave",)}


def _composite(scene, full, o: DualArmOptions, gen, result: DualPlan) -> None:
    both = scene.robot.group("both").q_indices
    options = o.main if o.main is not None else _main_defaults()
    goal = np.array([q[both] for q in full["goals"]]) if full.get("goals") else full["goal"][both]
    arm = _timed(
        result,
        "planning",
        plan_arm,
        scene,
        "both",
        full["start"][both],
        goal,
        options,
        gen,
    )
    result.arms["both"] = arm
    if not arm.success:
        result.status = DualStatus.COMPOSITE_FAILED
        result.message = f"both arms as one group: {arm.result.status.value}"
        return
    vmax, amax = np.tile(o.velocity_limits, 2), np.tile(o.acceleration_limits, 2)
    trajectory = _timed(result, "parameterization", _parameterize, arm.path, vmax, amax, o)
    result.trajectories["both"] = trajectory
    result.motion = Motion(scene, {"both": trajectory}, full["start"])


def _prioritised(scene, full, o: DualArmOptions, gen, result: DualPlan) -> None:
    robot = scene.robot
    main_idx = robot.group("main").q_indices
    slave_idx = robot.group("slave").q_indices
    # 1-2: the main arm among the static obstacles (the slave left out), then timed
    options = o.main if o.main is not None else _main_defaults()
    main = _timed(
        result,
        "planning",
        plan_arm,
        scene,
        "main",
        full["start"][main_idx],
        full["goal"][main_idx],
        options,
        gen,
        full["start"],
        **_MAIN_AMONG_OBSTACLES,
    )
    result.arms["main"] = main
    if not main.success:
        result.status = DualStatus.MAIN_FAILED
        result.message = f"main arm: {main.result.status.value}"
        return
    main_traj = _timed(
        result,
        "parameterization",
        _parameterize,
        main.path,
        o.velocity_limits,
        o.acceleration_limits,
        o,
    )
    result.trajectories["main"] = main_traj
    # 3: the slave in space-time against the moving main arm
    start, goal = full["start"][slave_idx], full["goal"][slave_idx]
    direct = minimum_duration(goal - start, o.velocity_limits, o.acceleration_limits)
    base = max(main_traj.duration, direct, 1e-3)
    slave_options = o.slave if o.slave is not None else _slave_defaults()
    last = None
    t0 = time.perf_counter()
    checker = SpaceTimeChecker(
        scene,
        "slave",
        "main",
        main_traj,
        (o.velocity_limits, o.acceleration_limits),
        base * max(o.horizons),
        full["start"],
        o.time_scale,
    )
    result.timings_s["setup"] += time.perf_counter() - t0  # its tables, the compiled code
    cap = slave_options.max_time_s
    for share, factor in itertools.product(o.rounds, o.horizons):
        horizon = base * factor
        t0 = time.perf_counter()
        checker.set_horizon(horizon)
        problem = Problem(
            checker.space(), checker, checker.state(start, 0.0), checker.state(goal, horizon)
        )
        last = plan(problem, replace(slave_options, max_time_s=cap * share), gen)
        result.timings_s["planning"] += time.perf_counter() - t0
        if last.success:
            result.horizon_s = horizon
            break
    result.arms["slave"] = last
    if not last.success:
        result.status = DualStatus.SLAVE_FAILED
        result.message = (
            f"slave arm: {last.status.value} at every horizon "
            f"({', '.join(f'{base * f:.2f}' for f in o.horizons)} s) against the moving main arm"
        )
        return
    # 4: the slave's trajectory is its plan, each edge in its own time window -- compressed in
    # time as far as the edges stay feasible and certified (a generous horizon plans easily)
    t0 = time.perf_counter()
    states = _compress(checker, last.path, main_traj.duration)
    result.timings_s["planning"] += time.perf_counter() - t0
    result.horizon_s = checker.time_of(states[-1])
    slave_traj = _timed(
        result,
        "parameterization",
        from_timed_edges,
        states[:, :-1],
        states[:, -1] / o.time_scale,
        o.velocity_limits,
        o.acceleration_limits,
    )
    result.trajectories["slave"] = slave_traj
    result.motion = Motion(scene, {"main": main_traj, "slave": slave_traj}, full["start"])


def _compress(
    checker: SpaceTimeChecker, states: np.ndarray, not_before: float, steps: int = 6
) -> np.ndarray:
    """The space-time path with its times scaled by a factor c <= 1, as small as a bisection
    of ``steps`` halvings finds with every edge still feasible and certified against the
    moving arm, and the arrival not before ``not_before`` (after that the other arm is at
    rest). Certification is not monotone in c: bisection finds a good c, not the best."""
    end = checker.time_of(states[-1])
    if end <= 0.0:
        return states
    low = not_before / end
    for a, b in itertools.pairwise(states):
        window = checker.time_of(b) - checker.time_of(a)
        if window > 0.0:
            need = minimum_duration(b[:-1] - a[:-1], checker.vmax, checker.amax)
            low = max(low, need / window * (1.0 + 1e-9))
    if low >= 1.0:
        return states

    def scaled(c: float) -> np.ndarray:
        trial = states.copy()
        trial[:, -1] *= c
        return trial

    def certified(trial: np.ndarray) -> bool:
        return all(checker.check_motion(a, b) for a, b in itertools.pairwise(trial))

    if certified(scaled(low)):
        return scaled(low)
    bad, good = low, 1.0
    for _ in range(steps):
        mid = 0.5 * (bad + good)
        if certified(scaled(mid)):
            good = mid
        else:
            bad = mid
    return scaled(good)


def straight_group_motion(
    scene: Scene, group: str, start: object, goal: object, fixed: object = None
) -> Motion:
    """One group straight from start to goal (the "no planning" motion of one robot),
    time-parameterised with :func:`bpfps.trajectory.group_limits`."""
    from bpfps.trajectory import group_limits

    g = scene.robot.group(group)
    base = scene.robot.neutral() if fixed is None else scene.check_full(fixed, "fixed")
    a, b = g.check(start, f"{group} start"), g.check(goal, f"{group} goal")
    vmax, amax = group_limits(scene.robot, group)
    trajectory = parameterize(np.stack([a, b]), vmax, amax)
    base = base.copy()
    base[g.q_indices] = a
    return Motion(scene, {group: trajectory}, base)


def straight_motion(
    scene: Scene, starts: dict, goals: dict, options: DualArmOptions | None = None
) -> Motion:
    """ "No planning" (the paper's Figure 10): both arms straight from start to goal at once,
    as one 12-DOF segment, time-parameterised like a plan."""
    o = options if options is not None else DualArmOptions()
    robot = scene.robot
    start, goal = robot.neutral(), robot.neutral()
    for arm in ("main", "slave"):
        group = robot.group(arm)
        start[group.q_indices] = group.check(starts[arm], f"{arm} start")
        goal[group.q_indices] = group.check(goals[arm], f"{arm} goal")
    both = robot.group("both").q_indices
    trajectory = parameterize(
        np.stack([start[both], goal[both]]),
        np.tile(o.velocity_limits, 2),
        np.tile(o.acceleration_limits, 2),
        method=o.parameterization,
    )
    return Motion(scene, {"both": trajectory}, start)
