"""Plan a joint group of a scene (one arm, the other held still; or both arms).

This is where the robot meets the planners: the group's joint ranges become a
:class:`~bpfps.planner.core.BoxSpace` and the scene's :class:`~bpfps.checker.GroupChecker`
is the validity checker (certified motions). :func:`plan_arm` is the call users make:

* ``options=None`` plans with :func:`default_options` -- BPFPS-RRT as the toolkit ships it,
  chosen by the sweep in ``docs/planners.md`` ("Joint-space defaults");
* ``recheck_resolution`` (rad) adds an independent re-check of the returned path
  (:mod:`bpfps.recheck`: Coal's collision query on the full model, every pair, batched).
  It is off by default: the certified motions already prove the path, and the test suite
  re-checks many seeded plans at 0.005 rad to keep that claim honest;
* the flange path length is computed when it is first read (``plan.flange_length_m``), in
  one batched forward-kinematics pass.

Two configurations of every planner: :func:`joint_space_planners` gives the toolkit's
defaults (long steps, certified, greedy CONNECT, adaptive steps, shortcutting);
:func:`paper_planners` gives the paper's (a fixed step δ = 0.1 rad), for its Table 6.

Example::

    from bpfps.jointspace import plan_arm
    from bpfps.scenario import load_scenario

    scenario = load_scenario("paper-table5")
    plan = plan_arm(scenario.scene, "main", scenario.starts["main"], scenario.goals["main"],
                    rng=1, fixed=scenario.full_configuration("start"))
    plan.result.status, plan.result.path_length, plan.flange_length_m
"""

from __future__ import annotations

import time
import weakref
from collections.abc import Callable
from dataclasses import dataclass, field
from functools import cached_property, lru_cache, partial

import numpy as np
import pinocchio as pin

from bpfps.checker import Backend, Closest, GroupChecker
from bpfps.collision.kernel import batch_frames, path_frames_length
from bpfps.collision.validators import check_resolution, densify
from bpfps.errors import OptionError
from bpfps.field import WitnessRepulsion
from bpfps.model import RobotModel
from bpfps.planner import (
    BoxSpace,
    BPFPSOptions,
    GBIRRTOptions,
    GRRTOptions,
    PlannerOptions,
    PlanResult,
    PlanStatus,
    Problem,
    RngLike,
    RRTConnectOptions,
    VTRRTOptions,
    plan,
)
from bpfps.planner.staged import plan_staged
from bpfps.recheck import PathRecheck, Recheck
from bpfps.scene import Scene

__all__ = [
    "PAPER_STEP_RAD",
    "RECHECK_RESOLUTION_RAD",
    "ArmPlan",
    "arm_problem",
    "default_options",
    "densify",
    "flange_frames",
    "flange_path_length",
    "flange_positions",
    "joint_space",
    "joint_space_planners",
    "member_blocks",
    "paper_planners",
    "plan_arm",
    "recheck_path",
]

#: Resolution of the independent re-check that tests and benchmarks use, rad.
RECHECK_RESOLUTION_RAD = 0.005

#: The paper's step δ in joint space (its "0.1 cm" read as 0.1 rad, SPEC §6), rad.
PAPER_STEP_RAD = 0.1

#: Resolution at which the flange path is sampled for its length, rad.
FLANGE_RESOLUTION_RAD = 0.01


@dataclass(frozen=True)
class ArmPlan:
    """A joint-space plan with its robot-side figures.

    Attributes:
        result: the planner's result (path in rad, shape (n, group size)).
        group: the planned group's name.
        recheck: the independent re-check of the returned path (None when not asked for,
            or when unsolved).
        flange: the flange length (m), or a function that computes it (called once, when
            :attr:`flange_length_m` is first read).
        wall_time_s: the whole call: planning, optimisation and re-check, s (the flange
            length is computed when first read: about 0.2 ms of a 1 ms PUMA plan).
    """

    result: PlanResult
    group: str
    recheck: Recheck | None
    flange: float | Callable[[], float] = field(repr=False, compare=False)
    wall_time_s: float = 0.0

    @cached_property
    def flange_length_m(self) -> float:
        """Length of the path swept by the group's flange(s), m (0 if unsolved)."""
        return float(self.flange() if callable(self.flange) else self.flange)

    @property
    def success(self) -> bool:
        return self.result.success

    @property
    def path(self) -> np.ndarray:
        return self.result.path


#: Groups of more joints than this take the long-arm step rule (:func:`default_step`).
MANY_JOINTS = 12

#: The joint-space step (rad) of :func:`default_options`: up to :data:`MANY_JOINTS`
#: joints, and beyond (docs/planners.md, "Step size and joints").
STEP_RAD = 3.0
MANY_JOINTS_STEP_RAD = 1.0


def default_step(joints: int | None) -> tuple[float, bool]:
    """(step, adaptive steps) of the defaults for a group of ``joints`` joints (None: up to
    :data:`MANY_JOINTS`): 3 rad with per-node adaptive steps up to 12 joints (every PUMA
    problem, one arm or both, the Panda, the UR5); 1 rad without them beyond (Baxter's 14
    joints: 21 of 30 spherized bookshelf problems in 2 s against 5 of 10 at 3 rad, and
    the mesh shelf in 390 ms against 963 ms; the sweep in docs/planners.md)."""
    if joints is not None and (
        isinstance(joints, bool) or not isinstance(joints, int) or joints < 1
    ):
        raise OptionError("joints", joints, "None or an int >= 1 (the group's size)")
    if joints is not None and joints > MANY_JOINTS:
        return MANY_JOINTS_STEP_RAD, False
    return STEP_RAD, True


#: The toolkit's planners balance their trees at this ratio (VAMP's; docs/planners.md,
#: Balanced trees): BPFPS-RRT's defaults and the toolkit's RRT-Connect alike.
BALANCE_RATIO = 2.0


@lru_cache(maxsize=16)  # frozen options: validating them costs ~40 µs of a ~1.3 ms plan
def default_options(
    max_time_s: float = 5.0, max_iterations: int = 200_000, joints: int | None = None
) -> BPFPSOptions:
    """BPFPS-RRT in joint space as the toolkit ships it (see ``docs/planners.md``).

    All four parts stay on (A, B, C with the paper's gains kg = 1.5, kr = 1, D); beyond the
    paper, chosen by the sweeps over every shipped scenario (one arm and both, the other
    robots too): a goal bias Pa = 0.1 (the paper's 0.2 held Baxter's 14 joints back); a 3 rad
    step (OMPL's range is 0.2 × the joint-space extent, 2.9 rad here), each motion certified
    whole; Kuffner's greedy CONNECT to join the trees; per-node adaptive steps down to 5 % of
    the step (narrow passages); the stall fallback to uniform RRT-Connect after 20
    iterations without the trees closing in; and, after the greedy pass, one round of corner
    cutting and one attempt at a partial shortcut per joint (each straightens one joint),
    then the greedy pass again; they replace the random shortcuts, which cost more for
    longer paths. No obstacle repulsion (it held trees out of shelves). Balanced trees
    (``balance=2.0``: the smaller tree is extended while the other holds twice its nodes;
    the Panda's bin 3.8 → 2.7 ms, its worst problem's tail 0.6 s → 0.1 s, Baxter's bookshelf
    67 → 42 ms, the narrow passage 25 → 34 ms: docs/planners.md).
    Lazy checking where the checker asks for it (``lazy_resolution="auto"``: meshes on
    bounded Coal grow their trees on sampled motions and certify a joined path edge by
    edge; the kernel certifies every motion as it is added). ``joints``: the group's size,
    for the step rule of :func:`default_step` (more than 12 joints: a 1 rad step without
    adaptive steps).
    """
    step, adaptive = default_step(joints)
    return BPFPSOptions(
        step_size=step,
        goal_probability=0.1,
        connect="greedy",
        adaptive_step=adaptive,
        min_step_fraction=0.05,
        stall_iterations=20,
        node_failures=3,
        shortcut_attempts=0,
        corner_rounds=1,
        partial_attempts="dof",
        lazy_resolution="auto",
        balance=BALANCE_RATIO,
        max_time_s=max_time_s,
        max_iterations=max_iterations,
    )


def joint_space_planners(
    max_time_s: float = 5.0, step_rad: float | None = None, joints: int | None = None
) -> dict[str, PlannerOptions]:
    """Every planner in the toolkit's joint-space configuration, by name.

    All get the same long step ``step_rad`` (each motion certified whole; None: the step
    :func:`default_step` gives ``joints`` joints), the same caps and the same optimisation
    as :func:`default_options` (greedy pass, one round of corner cutting, a
    partial-shortcut attempt per joint and the greedy pass). "BPFPS-RRT" is
    :func:`default_options`; "RRT-Connect" balances its trees as it does (the control
    groups GBI-RRT, G-RRT and VT-RRT stay as published).
    """
    if step_rad is None:
        step_rad = default_step(joints)[0]
    caps = {"max_time_s": max_time_s, "max_iterations": 200_000}
    d = {"optimize": True, "shortcut_attempts": 0, "corner_rounds": 1, "partial_attempts": "dof"}
    vt = {"step_min": step_rad / 20, "step_max": step_rad, "clearance_gain": step_rad / 0.1}
    return {
        "BPFPS-RRT": default_options(max_time_s, joints=joints),
        "RRT-Connect": RRTConnectOptions(
            step_size=step_rad, lazy_resolution="auto", balance=BALANCE_RATIO, **d, **caps
        ),
        "GBI-RRT": GBIRRTOptions(step_size=step_rad, connect_distance=step_rad, **d, **caps),
        "G-RRT": GRRTOptions(step_size=step_rad, connect_distance=step_rad, **d, **caps),
        "VT-RRT": VTRRTOptions(connect_distance=step_rad, **vt, **d, **caps),
    }


#: BPFPS-RRT's obstacle repulsion in the paper configuration (gain, distance in m of
#: clearance), chosen by the repulsion sweep of the previous release (docs/planners.md).
REPULSION_GAIN = 2.0
REPULSION_DISTANCE_M = 0.1


def paper_planners(
    step_rad: float = PAPER_STEP_RAD, connect_rad: float = 3.0, max_time_s: float = 5.0
) -> dict[str, PlannerOptions]:
    """Every planner in the paper's configuration: fixed step δ (rad), by name.

    This is what ``bpfps bench arm`` and Table 6 run. All get the same step δ and caps; the
    nearest-node planners (GBI-RRT, BPFPS-RRT) and the one-tree planners' goal connection
    join from up to ``connect_rad`` (with δ = 0.1 rad in 6-D two trees rarely pass within δ
    of each other). VT-RRT's step runs from δ/2 near obstacles to 2δ from 0.1 m clearance
    on. "BPFPS-RRT" adds the obstacle repulsion; "BPFPS-RRT (paper field)" is the field as
    printed. "+ D" variants add the greedy pass to the control groups.
    """
    caps = {"max_time_s": max_time_s, "max_iterations": 20000}
    vt = {
        "step_min": step_rad / 2,
        "step_max": 2 * step_rad,
        "clearance_gain": 2 * step_rad / 0.1,  # the full step from 0.1 m clearance on
        "connect_distance": connect_rad,
    }
    return {
        "G-RRT": GRRTOptions(step_size=step_rad, connect_distance=connect_rad, **caps),
        "VT-RRT": VTRRTOptions(**vt, **caps),
        "GBI-RRT": GBIRRTOptions(step_size=step_rad, connect_distance=connect_rad, **caps),
        "BPFPS-RRT (paper field)": BPFPSOptions(
            step_size=step_rad, connect_distance=connect_rad, **caps
        ),
        "BPFPS-RRT": BPFPSOptions(
            step_size=step_rad,
            connect_distance=connect_rad,
            repulsion_gain=REPULSION_GAIN,
            repulsion_distance=REPULSION_DISTANCE_M,
            **caps,
        ),
        "RRT-Connect (Kuffner)": RRTConnectOptions(step_size=step_rad, **caps),
        "G-RRT + D": GRRTOptions(
            step_size=step_rad, connect_distance=connect_rad, optimize=True, **caps
        ),
        "VT-RRT + D": VTRRTOptions(**vt, optimize=True, **caps),
        "GBI-RRT + D": GBIRRTOptions(
            step_size=step_rad, connect_distance=connect_rad, optimize=True, **caps
        ),
        "RRT-Connect (Kuffner) + D": RRTConnectOptions(step_size=step_rad, optimize=True, **caps),
    }


def joint_space(checker: GroupChecker) -> BoxSpace:
    """The box of the checker's group joint ranges (rad), named by joint: one per checker
    (its bounds are the group's own arrays, validated when the robot was loaded)."""
    space = _SPACES.get(checker)
    if space is None:
        group = checker.group
        space = _SPACES[checker] = BoxSpace(group.lower, group.upper, names=list(group.joints))
    return space


_SPACES: weakref.WeakKeyDictionary[GroupChecker, BoxSpace] = weakref.WeakKeyDictionary()


def arm_problem(
    scene: Scene,
    group: str,
    start: object,
    goal: object,
    fixed: object = None,
    backend: Backend = "auto",
    ignore: tuple[str, ...] = (),
    goal_sampler=None,
    attraction=None,
) -> Problem:
    """The planning problem of moving ``group`` from ``start`` to ``goal`` (rad); ``goal``
    may be a goal set, shape (k, dof): reaching any of them solves it; ``goal_sampler``
    adds goals while planning, ``attraction`` is a pose goal's Cartesian field
    (:class:`~bpfps.planner.core.Problem`).

    Raises:
        UnknownNameError: unknown group.
        ConfigurationShapeError, NonFiniteConfigurationError, JointLimitError: bad start,
            goal or ``fixed`` (the error names the arm, the joint, the value and the range).
    """
    checker = scene.checker(group, fixed=fixed, backend=backend, ignore=ignore)
    start = checker.group.check(start, "start")
    goals = _goal_rows(goal)
    first = checker.group.check(goals[0], "goal")
    more = [checker.group.check(g, f"goal {k + 1}") for k, g in enumerate(goals[1:], 1)]
    return Problem(
        joint_space(checker),
        checker,
        start,
        first,
        field=WitnessRepulsion(checker),
        more_goals=np.array(more).reshape(-1, checker.group.size),
        goal_sampler=goal_sampler,
        attraction=attraction,
    )


def _goal_rows(goal: object) -> list:
    """A goal (dof,) or a goal set (k, dof) as a list of rows (checked by the caller)."""
    array = goal if isinstance(goal, np.ndarray) else np.asarray(goal, dtype=object)
    if array.ndim == 2 and array.shape[0] >= 1:
        return list(np.asarray(goal, dtype=np.float64))
    return [goal]


def member_blocks(robot: RobotModel, group: str) -> list[np.ndarray] | None:
    """The coordinates (indices into ``group``'s configuration) of the robot's groups that
    make up ``group`` -- two or more disjoint groups covering it, such as ``left_arm`` and
    ``right_arm`` of ``both_arms``, or ``main`` and ``slave`` of ``both`` -- or None.

    The largest member groups are taken first; ``all`` is never a member."""
    own = robot.group(group).q_indices.tolist()
    members = sorted(
        (
            g
            for name, g in robot.groups.items()
            if name not in (group, "all") and set(g.q_indices.tolist()) < set(own)
        ),
        key=lambda g: (-g.size, g.name),
    )
    taken: set[int] = set()
    blocks = []
    for g in members:
        indices = set(g.q_indices.tolist())
        if not indices & taken:
            taken |= indices
            blocks.append(np.array([own.index(i) for i in g.q_indices], dtype=np.intp))
    return blocks if len(blocks) >= 2 and taken == set(own) else None


def recheck_path(
    scene: Scene,
    group: str,
    path: np.ndarray,
    resolution: float,
    fixed: object = None,
    ignore: tuple[str, ...] = (),
) -> Recheck:
    """The independent re-check (:class:`bpfps.recheck.PathRecheck`) of a group path."""
    return PathRecheck(scene, group, fixed, ignore).path(path, resolution)


def flange_frames(checker: GroupChecker) -> list[str]:
    """The end frame of each arm in the checker's group (``<arm>_flange`` on the generated
    robots; see :meth:`bpfps.model.RobotModel.tip_frames`)."""
    frames = [frame for _, frame in checker.scene.robot.tip_frames(checker.group.name)]
    return [f for f in frames if checker.model.existFrame(f)]


def _compiled_kinematics(checker: GroupChecker) -> bool:
    """Whether the checker's back-end carries the kernel's joint tables (``jt``)."""
    return checker.backend.jt is not None


def flange_positions(checker: GroupChecker, states: np.ndarray) -> np.ndarray:
    """World positions (m) of the group's flange(s) at each state: shape (n, flanges, 3).

    One compiled forward-kinematics pass over all states when the checker's back-end has
    the kernel's joint tables (the kernel and bounded Coal), Pinocchio otherwise.
    """
    model = checker.model
    ids = [model.getFrameId(name) for name in flange_frames(checker)]
    states = np.asarray(states, dtype=np.float64)
    out = np.empty((len(states), len(ids), 3))
    if _compiled_kinematics(checker):
        full = checker.full_batch(states)
        for k, fid in enumerate(ids):
            frame = model.frames[fid]
            out[:, k] = batch_frames(
                checker.backend.jt,
                full,
                frame.parentJoint - 1,
                np.ascontiguousarray(frame.placement.rotation),
                np.ascontiguousarray(frame.placement.translation),
            )
        return out
    data = model.createData()
    for i, q in enumerate(states):
        pin.framesForwardKinematics(model, data, checker.full(q))
        for k, fid in enumerate(ids):
            out[i, k] = data.oMf[fid].translation
    return out


def flange_path_length(
    checker: GroupChecker, path: np.ndarray, resolution: float = FLANGE_RESOLUTION_RAD
) -> float:
    """Cartesian length swept by the group's flange(s) along ``path``, in metres.

    Each segment is sampled every ``resolution`` rad; with two arms, their lengths add.
    With the kernel's joint tables (the kernel, bounded Coal), one compiled pass over the
    path for every flange at once (no sample array is built).
    """
    check_resolution(resolution)
    path = np.asarray(path, dtype=np.float64)
    if _compiled_kinematics(checker) and len(path) >= 2:
        model = checker.model
        frames = [model.frames[model.getFrameId(name)] for name in flange_frames(checker)]
        return float(
            path_frames_length(
                checker.backend.jt,
                checker.full_batch(path),
                np.array([f.parentJoint - 1 for f in frames], dtype=np.int64),
                np.array([f.placement.rotation for f in frames], dtype=np.float64),
                np.array([f.placement.translation for f in frames], dtype=np.float64),
                float(resolution),
            )
        )
    points = flange_positions(checker, densify(path, resolution))
    if len(points) < 2:
        return 0.0
    return float(np.linalg.norm(np.diff(points, axis=0), axis=2).sum())


def in_collision(what: str, closest: Closest, margin: float) -> str:
    """ "the ``what`` is in collision: A–B at d mm (margin m)", for people."""
    return (
        f"the {what} is in collision: {closest.pair[0]}–{closest.pair[1]} at "
        f"{closest.distance_m * 1e3:.1f} mm (margin {margin} m)"
    )


def invalid_end_detail(checker: GroupChecker, status: PlanStatus, problem: Problem) -> str:
    """Why the start or goal of ``problem`` is invalid, naming the pair: a pair the group
    cannot move in contact (so that no configuration is valid), or the end's nearest pair
    (Coal)."""
    which = "start" if status == PlanStatus.INVALID_START else "goal"
    if not checker.fixed_valid and checker.fixed_pair is not None:
        a, b = checker.fixed_pair
        return (
            f"{a}–{b} is within the margin ({checker.margin} m) at "
            f"{checker.fixed_clearance_m * 1e3:.1f} mm of clearance, and the group moves "
            "neither: no configuration of it is valid"
        )
    closest = checker.closest(problem.start if which == "start" else problem.goal)
    return in_collision(which, closest, checker.margin)


def plan_arm(
    scene: Scene,
    group: str,
    start: object,
    goal: object,
    options: PlannerOptions | None = None,
    rng: RngLike = None,
    fixed: object = None,
    recheck_resolution: float | None = None,
    backend: Backend = "auto",
    ignore: tuple[str, ...] = (),
    staged: bool | str = "auto",
    goal_sampler=None,
    attraction=None,
) -> ArmPlan:
    """Plan ``group`` of ``scene`` from ``start`` to ``goal`` with any planner.

    Args:
        scene: the scene (obstacles, margin).
        group: joint group name (``main``, ``slave``, ``both``).
        start, goal: group configurations, rad; ``goal`` may be a goal set (k, dof), e.g.
            a pose's inverse kinematics solutions: the goal tree is rooted at each of them
            and the path ends at the one reached (``result.path[-1]``).
        options: the planner's options (their type picks the planner; lengths in rad);
            None: :func:`default_options`.
        rng: ``numpy.random.Generator``, seed or None.
        fixed: full configuration for the joints outside the group (the other arm held
            still), rad; default: zeros clipped into range.
        recheck_resolution: when given, re-check the solved path independently at this
            resolution (rad, e.g. :data:`RECHECK_RESOLUTION_RAD`); a path that fails is
            reported with status ``REJECTED_PATH``. None (default): no re-check.
        backend: the checker's geometry back-end (``"auto"``, ``"kernel"``, ``"coal"``).
        ignore: joint groups whose bodies are left out (the other arm, "not there").
        staged: plan the arms of a group made of several (Baxter's ``both_arms``) one at a
            time first (:func:`bpfps.planner.staged.plan_staged`; the whole group with the
            time left when that fails). ``"auto"``: for groups of more than
            :data:`MANY_JOINTS` joints made of member groups (docs/planners.md, "Staged
            arms"); True: whenever the group is made of member groups; False: never.
        goal_sampler: goals sampled while planning, e.g. :func:`bpfps.ik.goal_sampler`
            (a function of the planner's generator returning a configuration or None).
        attraction: a pose goal's Cartesian field (:func:`bpfps.ik.pose_attraction`),
            which BPFPS-RRT's part C follows on the start tree.

    Returns:
        An :class:`ArmPlan`.

    Raises:
        UnknownNameError, ConfigurationShapeError, NonFiniteConfigurationError,
        JointLimitError: bad group, start, goal or fixed configuration.
        OptionError: bad ``recheck_resolution``, back-end or ``staged``.
    """

    t0 = time.perf_counter()
    if recheck_resolution is not None and not (
        isinstance(recheck_resolution, int | float) and 0 < recheck_resolution < np.inf
    ):
        raise OptionError("recheck_resolution", recheck_resolution, "None or a step > 0 rad")
    if staged not in ("auto", True, False):
        raise OptionError("staged", staged, "'auto', True or False")
    problem = arm_problem(
        scene, group, start, goal, fixed, backend, ignore, goal_sampler, attraction
    )
    checker = problem.checker
    assert isinstance(checker, GroupChecker)
    size = checker.group.size
    if options is None:
        options = default_options(joints=size)
    blocks = member_blocks(scene.robot, checker.group.name)
    # a goal set: one search rooted at all of them
    many = len(problem.more_goals) > 0 or goal_sampler is not None
    if (
        blocks is not None
        and not many
        and (staged is True or (staged == "auto" and size > MANY_JOINTS))
    ):
        result = plan_staged(problem, options, blocks, rng)
    else:
        result = plan(problem, options, rng)
    if result.status in (PlanStatus.INVALID_START, PlanStatus.INVALID_GOAL):
        result.detail = invalid_end_detail(checker, result.status, problem)
    recheck = None
    length: float | Callable[[], float] = 0.0
    if result.success:
        if recheck_resolution is not None:
            recheck = recheck_path(scene, group, result.path, recheck_resolution, fixed, ignore)
            if not recheck.free:
                result.status = PlanStatus.REJECTED_PATH
        if result.success:
            length = partial(flange_path_length, checker, result.path.copy())
    return ArmPlan(result, group, recheck, length, time.perf_counter() - t0)
