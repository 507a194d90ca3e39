"""What a planner sees: a state space, a validity/motion checker, a problem and a result.

This is the OMPL split. A planner never touches geometry: it samples, measures and
interpolates through a :class:`BoxSpace` and asks a :class:`ValidityChecker` whether a
state or a straight motion is free. The same planner code therefore serves a 3-D point
among spheres, one 6-DOF arm and the 12-DOF pair.
"""

from __future__ import annotations

import enum
import math
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import NamedTuple, Protocol, runtime_checkable

import numpy as np

from bpfps.errors import OptionError, OutOfBoundsError, as_configuration, within

RngLike = np.random.Generator | int | None


def make_rng(rng: RngLike) -> np.random.Generator:
    """Normalise a seed or generator to a ``numpy.random.Generator`` (never global state)."""
    if isinstance(rng, np.random.Generator):
        return rng
    if rng is not None and (not isinstance(rng, int | np.integer) or isinstance(rng, bool)):
        raise OptionError("rng", rng, "a numpy.random.Generator, an int seed >= 0 or None")
    if rng is not None and rng < 0:
        raise OptionError("rng", rng, "a seed >= 0 (numpy's seeds are non-negative)")
    return np.random.default_rng(rng)


class BoxSpace:
    """A Euclidean box: joint space of revolute joints with limits, or a point space.

    Args:
        lower: lower bound of each coordinate (radians for joints, any unit for points).
        upper: upper bound of each coordinate, same unit.
        names: optional coordinate names, used in error messages.

    Raises:
        OptionError: if the bounds are not finite, of equal length, with lower < upper.
    """

    def __init__(
        self,
        lower: np.ndarray,
        upper: np.ndarray,
        names: list[str] | None = None,
    ) -> None:
        lo = np.asarray(lower, dtype=np.float64).ravel()
        hi = np.asarray(upper, dtype=np.float64).ravel()
        if lo.shape != hi.shape or lo.size == 0:
            raise OptionError("bounds", (lo.shape, hi.shape), "lower and upper of equal length")
        if not (np.isfinite(lo).all() and np.isfinite(hi).all() and (lo < hi).all()):
            raise OptionError("bounds", (lo.tolist(), hi.tolist()), "finite with lower < upper")
        self.lower = lo
        self.upper = hi
        self.dim = lo.size
        self.names = list(names) if names is not None else [str(i) for i in range(self.dim)]
        span = hi - lo
        self.extent = math.sqrt(float(span @ span))

    def sample(self, rng: np.random.Generator) -> np.ndarray:
        """A uniform sample in the box."""
        return rng.uniform(self.lower, self.upper)

    @staticmethod
    def distance(a: np.ndarray, b: np.ndarray) -> float:
        """Euclidean distance between two states."""
        return float(np.linalg.norm(b - a))

    @staticmethod
    def interpolate(a: np.ndarray, b: np.ndarray, t: float) -> np.ndarray:
        """The state at fraction ``t`` of the straight motion from ``a`` to ``b``."""
        return a + t * (b - a)

    def contains(self, q: np.ndarray) -> bool:
        """True when every coordinate of ``q`` lies within the bounds (inclusive)."""
        return bool((q >= self.lower).all() and (q <= self.upper).all())

    def check_state(self, q: object, what: str = "state") -> np.ndarray:
        """Return ``q`` as a vector of this space, or raise.

        Raises:
            ConfigurationShapeError, NonFiniteConfigurationError: wrong shape or NaN/inf.
            OutOfBoundsError: a coordinate outside the bounds (which one, value, bounds).
        """
        fast = within(q, self.dim, self.lower, self.upper)
        if fast is not None:
            return fast
        arr = as_configuration(q, self.dim, what)
        out = (arr < self.lower) | (arr > self.upper)
        if out.any():
            i = int(np.flatnonzero(out)[0])
            raise OutOfBoundsError(
                f"{what} ({self.names[i]})", i, float(arr[i]), self.lower[i], self.upper[i]
            )
        return arr


class Search(NamedTuple):
    """The settings of one two-tree search as a checker's compiled search reads them
    (``Capabilities.grow``; BPFPS-RRT's options, :class:`bpfps.planner.options.BPFPSOptions`):
    plain numbers, so compiled code takes them as they are.

    Attributes:
        delta: the step δ.
        goal_probability: part A's Pa (< 0: part A off).
        angle: part B on.
        field: part C on.
        field_for_uniform: part C on uniform samples too (``completeness`` not "uniform").
        fallback: a refused field step is followed by a plain one (``completeness``
            "fallback").
        kr, kg: the random and goal gains.
        fade: the repulsion's fade distance (no repulsion here: the field's own setting).
        node_failures: heuristic steps a node may fail before its steps are plain (0: off).
        stall_iterations, fallback_iterations: the stall fallback (0: off).
        balance: the balance ratio (≤ 0: the trees in turn).
        max_iterations: the iteration cap.
        deadline: a ``time.perf_counter()`` value: the time cap.
        certified: the step rule "certified" (as far as proven; else all or nothing).
        adaptive: per-node step factors (``adaptive_step``), halved on a refusal down to
            ``min_step_fraction``.
        min_step_fraction: the least factor.
        stuck_min, stuck_ratio, adapt_share: a tree is stuck when the other holds more
            than ``stuck_min`` nodes and ``stuck_ratio`` times its own; then a share
            ``adapt_share`` of its extensions take their node's factor.
        connect_adapt_nodes: CONNECT takes its nodes' factors once the trees hold more.
        draw_batch: rows of uniforms drawn at once.
        balance_patience, balance_pause: the balance's patience and pause.
        single_draws: one uniform state drawn an iteration (``generator.random(dim)``, no
            γ: RRT-Connect's), not rows of (γ, state) in batches.
    """

    delta: float
    goal_probability: float
    angle: bool
    field: bool
    field_for_uniform: bool
    fallback: bool
    kr: float
    kg: float
    fade: float
    node_failures: int
    stall_iterations: int
    fallback_iterations: int
    balance: float
    max_iterations: int
    deadline: float
    certified: bool
    adaptive: bool
    min_step_fraction: float
    stuck_min: int
    stuck_ratio: float
    adapt_share: float
    connect_adapt_nodes: int
    draw_batch: int
    balance_patience: int
    balance_pause: int
    single_draws: bool


@dataclass(frozen=True)
class Capabilities:
    """What a checker offers beyond :class:`ValidityChecker`'s methods, declared once
    (planners read it; they do not probe for methods).

    Attributes:
        extend: ``extend(near, toward, length, forward, certified)`` → (state or None,
            whole): one extension steered and checked in one call; None: the planner
            steers and calls ``check_motion`` / ``advance``.
        shorten_path: ``shorten_path(path, draws, patience, corner_rounds, deadline,
            partial)``: the stages of :mod:`bpfps.planner.optimize` in one call (the
            shortcut and partial-shortcut draws given); None: the Python stages.
        check_states: ``check_states(a, b, ts)``: the states ``a + t(b − a)`` checked in
            one call; None: one ``is_valid`` each.
        lazy_resolution: rad between the sampled states of a lazy planner's motions when
            it asks the checker (``lazy_resolution="auto"``); None: certify every motion.
        subsegments_inherit: False where a part of a free motion is not itself free
            (space-time: a shorter edge is another motion in time); the shortening stages
            then check both parts.
        grow: ``grow(start, goals, lower, upper, gen, search, capacity)``: BPFPS-RRT's
            two-tree search in one compiled call (:class:`Search` its settings, ``gen`` the
            run's generator), returning ``(status, iterations, j, i_b, side, nodes,
            parents, count, nodes, parents, count)`` for the start and goal trees (status 0:
            solved through node ``j`` of tree ``side`` and ``i_b`` of the other; 1: the
            iteration cap; 2: the time cap); None: the planner's own loop.
    """

    extend: Callable | None = None
    shorten_path: Callable | None = None
    check_states: Callable | None = None
    lazy_resolution: float | None = None
    subsegments_inherit: bool = True
    grow: Callable | None = None


@runtime_checkable
class ValidityChecker(Protocol):
    """State and motion validity, and the clearance that VT-RRT uses (OMPL's
    StateValidityChecker and MotionValidator in one object).

    ``queries`` counts the collision/distance queries made so far (each a call into
    the geometry back-end); planners report the difference over a run.

    Motions are *directed*: planners call ``check_motion(a, b)`` with ``a`` before ``b``
    along the path from the start to the goal (the goal tree checks its edges child →
    parent, as OMPL's RRTConnect does), so that a space where motions only run one way (time
    in space-time planning) works with every planner.

    What a checker can do beyond these methods (a compiled extension, compiled shortening,
    batched states, lazy checking) it declares in :attr:`capabilities`.
    """

    queries: int
    capabilities: Capabilities

    def is_valid(self, q: np.ndarray) -> bool:
        """True when ``q`` is free (every checked pair farther apart than the margin)."""
        ...

    def check_motion(self, a: np.ndarray, b: np.ndarray) -> bool:
        """True when the straight motion from ``a`` to ``b`` is free (``a`` assumed valid)."""
        ...

    def advance(self, a: np.ndarray, b: np.ndarray, forward: bool = True) -> float:
        """How far (fraction s of ``b − a``) the motion from ``a`` toward ``b`` is proven
        free; ``a + s(b − a)`` is a valid state. ``forward``: the path runs a → b (False: it
        runs b → a, as on the goal tree)."""
        ...

    def clearance(self, q: np.ndarray) -> float:
        """Distance to the nearest obstacle minus the safety margin (negative in contact)."""
        ...


@runtime_checkable
class ClearanceField(Protocol):
    """What BPFPS-RRT's optional obstacle repulsion needs (a planner heuristic)."""

    def clearance(self, q: np.ndarray) -> float:
        """Distance to the nearest obstacle minus the safety margin."""
        ...

    def repulsion(self, q: np.ndarray) -> np.ndarray:
        """Unit direction in the space that increases clearance fastest (zero if unknown)."""
        ...


#: The members that make a checker a :class:`ClearanceField`.
_FIELD_MEMBERS = ("clearance", "repulsion")

#: Iterations between two calls of a problem's goal sampler.
GOAL_SAMPLE_EVERY = 25
#: The most goals a problem's goal sampler brings it to.
MAX_GOALS = 32


@dataclass(frozen=True)
class Problem:
    """A planning query: the space, the checker, a start and a goal state.

    ``field`` is the clearance field of BPFPS-RRT's optional obstacle repulsion (None: the
    checker itself when it has ``repulsion``, else none).

    ``more_goals`` (k, dim): further goal states (a goal *set*, e.g. the inverse
    kinematics solutions of a pose): reaching any goal solves the query. Bidirectional
    planners root their goal tree at every valid goal (each a root), one-tree planners
    bias toward and connect to each; the path ends at the goal reached.

    ``goal_sampler``: goals sampled lazily while planning (OMPL's ``GoalLazySamples``): a
    function of the planner's generator that returns a goal state or None (e.g. one
    inverse kinematics descent from a random seed). Every :data:`GOAL_SAMPLE_EVERY`
    iterations, until the problem holds :data:`MAX_GOALS` goals, the planner asks it for
    one; a valid state joins the goals (a new root of the goal tree).

    ``attraction``: the Cartesian field of a pose goal: a function of a state returning the
    unit direction in the space that moves the goal's frame toward its pose (through the
    Jacobian). BPFPS-RRT's part C then pulls its start tree along it instead of toward the
    goal configuration (a goal set has many; the pose has one), and part B measures its
    angle against it.
    """

    space: BoxSpace
    checker: ValidityChecker
    start: np.ndarray
    goal: np.ndarray
    field: ClearanceField | None = None
    more_goals: np.ndarray | None = None
    goal_sampler: Callable[[np.random.Generator], np.ndarray | None] | None = None
    attraction: Callable[[np.ndarray], np.ndarray] | None = None

    def __post_init__(self) -> None:
        object.__setattr__(self, "start", self.space.check_state(self.start, "start"))
        object.__setattr__(self, "goal", self.space.check_state(self.goal, "goal"))
        more = () if self.more_goals is None else self.more_goals
        rows = [self.space.check_state(g, f"goal {k + 1}") for k, g in enumerate(more)]
        value = np.array(rows).reshape(-1, self.space.dim)
        object.__setattr__(self, "more_goals", value)
        # ``isinstance(checker, ClearanceField)`` asked by hand (each member there and not
        # None, as the runtime protocol check asks), without its ≈ 25 µs: a dual-arm job
        # makes a problem per round
        members = (getattr(self.checker, m, None) for m in _FIELD_MEMBERS)
        if self.field is None and all(m is not None for m in members):
            object.__setattr__(self, "field", self.checker)

    @property
    def goals(self) -> np.ndarray:
        """Every goal state, (1 + len(more_goals), dim): ``goal`` first (a new array)."""
        if self.more_goals.shape[0] == 0:
            return self.goal[None].copy()
        return np.vstack([self.goal[None], self.more_goals])


class PlanStatus(enum.Enum):
    """How a planning run ended."""

    SOLVED = "solved"
    TIME_CAP = "time cap"
    ITERATION_CAP = "iteration cap"
    INVALID_START = "invalid start"
    INVALID_GOAL = "invalid goal"
    #: the planner returned a path that failed the caller's independent finer re-check
    REJECTED_PATH = "path failed the fine re-check"

    @property
    def solved(self) -> bool:
        return self is PlanStatus.SOLVED


@dataclass
class Tree:
    """A search tree as plain arrays: ``nodes[i]`` has parent ``parents[i]`` (root: -1)."""

    nodes: np.ndarray
    parents: np.ndarray

    @property
    def size(self) -> int:
        return int(self.nodes.shape[0])

    def edges(self) -> np.ndarray:
        """Array of shape (n_edges, 2, dim): each edge from parent to child."""
        child = np.flatnonzero(self.parents >= 0)
        return np.stack([self.nodes[self.parents[child]], self.nodes[child]], axis=1)


def path_length(path: np.ndarray) -> float:
    """Sum of the Euclidean lengths of a polyline's segments."""
    if path.shape[0] < 2:
        return 0.0
    return float(np.linalg.norm(np.diff(path, axis=0), axis=1).sum())


@dataclass
class PlanResult:
    """Everything a planning run reports.

    Attributes:
        status: how the run ended.
        path: waypoints, shape (n, dim), start first and goal last; empty when unsolved.
        raw_path: the tree path before any optimisation (equal to ``path`` without D).
        wall_time_s: wall-clock time of the whole run, including optimisation, in seconds.
        iterations: planner iterations (samples drawn).
        trees: the search trees (one or two), for plots.
        collision_queries: geometry queries made during the run (planning + optimisation).
        planner: the planner's name.
        detail: what the status alone does not say, for people ("" when nothing): for an
            invalid start or goal, the pair in contact (set by
            :func:`bpfps.jointspace.plan_arm`, which knows the geometry).
    """

    status: PlanStatus
    path: np.ndarray
    raw_path: np.ndarray
    wall_time_s: float
    iterations: int
    trees: list[Tree] = field(default_factory=list)
    collision_queries: int = 0
    planner: str = ""
    detail: str = ""

    @property
    def success(self) -> bool:
        return self.status.solved

    @property
    def tree_nodes(self) -> int:
        """Nodes of all trees together, roots included."""
        return sum(t.size for t in self.trees)

    @property
    def path_nodes(self) -> int:
        """Waypoints of the returned path, start and goal included (0 when unsolved)."""
        return int(self.path.shape[0])

    @property
    def path_length(self) -> float:
        """Length of the returned path in the space's unit (0 when unsolved)."""
        return path_length(self.path)
