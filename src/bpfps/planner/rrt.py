"""The planners: G-RRT, VT-RRT, GBI-RRT, RRT-Connect (Kuffner) and BPFPS-RRT.

Every planner is a plain function ``plan_xxx(problem, options, rng) -> PlanResult``;
:func:`plan` dispatches on the options' type. They see only the problem's
:class:`~bpfps.planner.core.BoxSpace` (Euclidean: sampling, distance and interpolation are
done with array arithmetic on its bounds) and its
:class:`~bpfps.planner.core.ValidityChecker`; every edge is checked as a segment (never only
at its new end), in the direction of the path from the start to the goal.

Common rules:

* start and goal are checked first; an invalid one ends the run at once with
  ``INVALID_START`` / ``INVALID_GOAL`` (no search). Out-of-bounds start/goal raise when the
  :class:`~bpfps.planner.core.Problem` is built.
* every run stops at ``max_iterations`` (``ITERATION_CAP``) or ``max_time_s``
  (``TIME_CAP``); the clock is read every iteration and inside the greedy CONNECT loop, and
  the path optimisation stops at the same deadline (it then returns the path shortened so
  far, which is as valid as the raw one);
* ``rng`` is a ``numpy.random.Generator``, an int seed or None; same seed, same result;
* ``wall_time_s`` covers everything from the endpoint checks to the end of the optional
  greedy optimisation; ``collision_queries`` is the checker's query count over the run;
* path nodes are waypoints, start and goal included; ``raw_path`` is the tree path before
  optimisation (``path`` is ``raw_path`` when optimisation is off).

Building blocks, each written once: :func:`steer` (the point at most a given length toward a
target), :class:`_Extend` (one extension under a step rule: ``"fixed"`` checks the whole step,
``"certified"`` goes as far as ``checker.advance`` proves free), :func:`_connect` (Kuffner's
greedy CONNECT) and :func:`_joined` (the path through two trees).
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import NamedTuple

import numpy as np

from bpfps.errors import OptionError
from bpfps.planner._arraytree import ArrayTree
from bpfps.planner._compiled import bpfps_proposal, distance
from bpfps.planner.core import (
    GOAL_SAMPLE_EVERY,
    MAX_GOALS,
    PlanResult,
    PlanStatus,
    Problem,
    RngLike,
    Search,
    make_rng,
)
from bpfps.planner.optimize import PARTIAL_CANDIDATES, shorten_path
from bpfps.planner.options import (
    BPFPSOptions,
    GBIRRTOptions,
    GRRTOptions,
    PlannerOptions,
    RRTConnectOptions,
    StepRule,
    VTRRTOptions,
)
from bpfps.planner.sampled import sampled_motion

_INITIAL_CAPACITY = 256
_DRAW_BATCH = 64

ADAPT_SHARE = 0.5
#: CONNECT takes its nodes' step factors only once the two trees hold more nodes than
#: this: early on a refused CONNECT says little about the room there, and short CONNECT
#: steps fill the trees with nodes by the obstacles (docs/planners.md, the sweep).
CONNECT_ADAPT_NODES = 30
#: A tree is stuck (its extensions take their node's step factor, half of them) when the other
#: tree holds more than this many nodes ...
STUCK_MIN = 100
#: A lazy tree is stuck only past this many nodes in the other tree: lazy trees grow several
#: times more nodes in the same time, and short steps in a pocket cost them more than they
#: give (Baxter's shelf: 467 → 289 ms at 1500, the Panda's 50 → 45 ms; docs/planners.md).
LAZY_STUCK_MIN = 1000
#: ... and this many times the stuck tree's nodes (20 until 2026-12-20; 5 halved the
#: Panda's window, 1832 -> 979 ms, and left the other problems as they were: docs/planners.md).
STUCK_RATIO = 5

#: A certified extension shorter than this share of its segment is not worth a node.
MIN_PROGRESS = 1e-3

#: Balanced trees (``balance``): after this many forced extensions of the smaller tree in a
#: row were refused ...
BALANCE_PATIENCE = 200
#: ... the trees take turns again for this many iterations: a tree that cannot grow (the
#: mouth of a narrow passage) does not hold the other back for ever (docs/planners.md, the
#: sweep: without it the narrow passage solved 1 of 30).
BALANCE_PAUSE = 100


class _Draws:
    """Per-iteration random numbers drawn in batches of rows (γ, uniform state).

    One row per iteration, consumed in order, so a run is a pure function of the seed.
    """

    __slots__ = ("batch", "extent", "gammas", "gen", "k", "lower", "states")

    def __init__(self, gen: np.random.Generator, lower: np.ndarray, upper: np.ndarray) -> None:
        self.gen = gen
        self.lower = lower
        self.extent = upper - lower
        self.batch = _DRAW_BATCH
        self.k = self.batch
        self.gammas: list[float] = []
        self.states = np.empty((0, lower.shape[0]))

    def next(self) -> tuple[float, np.ndarray]:
        """γ ~ U(0, 1) and a uniform state in the box (a read-only row view)."""
        k = self.k
        if k == self.batch:
            u = self.gen.random((self.batch, self.lower.shape[0] + 1))
            self.gammas = u[:, 0].tolist()
            self.states = self.lower + u[:, 1:] * self.extent
            self.states.flags.writeable = False
            k = 0
        self.k = k + 1
        return self.gammas[k], self.states[k]


class _Balance:
    """Which tree an iteration extends: the trees in turn, or, with a ``ratio``, the
    smaller one while the other holds at least ``ratio`` times its nodes (VAMP's balanced
    RRT-Connect), until :data:`BALANCE_PATIENCE` of those forced extensions in a row are
    refused: then the trees take turns for :data:`BALANCE_PAUSE` iterations."""

    __slots__ = ("forced", "pause", "ratio", "refused")

    def __init__(self, ratio: float | None) -> None:
        self.ratio = ratio
        self.forced = False
        self.pause = 0
        self.refused = 0

    def side(self, trees: list[ArrayTree], side: int) -> int:
        """The tree to extend now, ``side`` being the one whose turn it is."""
        self.forced = False
        if self.ratio is None:
            return side
        if self.pause > 0:
            self.pause -= 1
            return side
        if trees[side].n >= self.ratio * trees[1 - side].n:
            self.forced = True
            return 1 - side
        return side

    def extended(self, ok: bool) -> None:
        """The outcome of this iteration's extension (True: a node was added)."""
        if self.forced:
            self.refused = 0 if ok else self.refused + 1
            if self.refused >= BALANCE_PATIENCE:
                self.refused, self.pause = 0, BALANCE_PAUSE


def steer(near: np.ndarray, toward: np.ndarray, length: float) -> tuple[np.ndarray, float]:
    """The point at most ``length`` from ``near`` toward ``toward``, and its distance.

    Returns ``toward`` itself when it is within ``length``.
    """
    d = toward - near
    dist = math.sqrt(float(d @ d))
    if dist <= length:
        return toward, dist
    return near + d * (length / dist), length


class _Extend:
    """One extension under a step rule, checked in the direction of the path.

    ``forward`` is True on the start tree (the path runs near → new) and False on the goal
    tree (new → near). Calling returns the new state (or None) and whether it is the target.
    A checker with an ``extend`` method (the group checkers: steer and certify in one
    compiled call) does the work itself; otherwise the extension is steered here and
    checked with ``check_motion`` / ``advance``.

    With ``lazy`` (a resolution) the motion is not certified: its end state and states at
    most ``lazy`` apart along it must be valid (:func:`sampled_motion`), and the planner
    certifies the edges of a solution before it accepts it (:func:`_proven`).
    """

    __slots__ = ("advance", "certified", "check", "compiled", "fast", "lazy", "states", "valid")

    def __init__(self, checker, rule: StepRule, lazy: float | None = None) -> None:
        caps = checker.capabilities
        self.check = checker.check_motion
        self.advance = checker.advance
        self.compiled = caps.extend
        self.fast = self.compiled if lazy is None else None
        self.certified = rule == "certified"
        self.lazy = lazy
        self.valid = checker.is_valid
        self.states = caps.check_states
        if self.certified and lazy is not None:
            raise OptionError("lazy_resolution", lazy, "None with step_rule='certified'")

    def to(
        self, near: np.ndarray, target: np.ndarray, forward: bool, careful: bool = False
    ) -> np.ndarray | None:
        """The extension all the way to ``target`` (which differs from ``near``): the state
        reached (``target`` itself when the rule checks the whole step), or None."""
        if careful and self.compiled is not None:
            return self.compiled(near, target, math.inf, forward, False)[0]
        if self.fast is not None:
            return self.fast(near, target, math.inf, forward, self.certified)[0]
        if not self.certified:
            return target if self._whole(near, target, forward, careful) else None
        return self._advance(near, target, target, forward)[0]

    def __call__(
        self,
        near: np.ndarray,
        toward: np.ndarray,
        length: float,
        forward: bool,
        careful: bool = False,
    ) -> tuple[np.ndarray | None, bool]:
        """``careful``: certify the motion even when lazy (from a careful node)."""
        if careful and self.compiled is not None:
            return self.compiled(near, toward, length, forward, False)
        if self.fast is not None:
            return self.fast(near, toward, length, forward, self.certified)
        target, dist = steer(near, toward, length)
        if dist == 0.0:
            return None, True  # already there: nothing to add
        if not self.certified:
            ok = self._whole(near, target, forward, careful)
            return (target, target is toward) if ok else (None, False)
        return self._advance(near, target, toward, forward)

    def _whole(self, near, target, forward, careful: bool = False) -> bool:
        """The fixed rule: the whole motion, checked in the direction of the path."""
        if self.lazy is not None and not careful:
            return sampled_motion(self.valid, near, target, self.lazy, self.states)
        return self.check(near, target) if forward else self.check(target, near)

    def _advance(self, near, target, toward, forward) -> tuple[np.ndarray | None, bool]:
        s = self.advance(near, target, forward)
        if s >= 1.0:
            return target, target is toward
        if s < MIN_PROGRESS:
            return None, False
        return near + (target - near) * s, False


def _lazy(option, checker) -> float | None:
    """The lazy resolution an option asks for: ``"auto"`` takes the checker's own (None for
    a checker without one: every motion certified)."""
    return checker.capabilities.lazy_resolution if option == "auto" else option


def _proven(checker, trees: list[ArrayTree], leaves: tuple[int, int]) -> bool:
    """Certify the unproven edges of the path root(start tree) → leaves → root(goal tree),
    each tree's root side first, checked in the direction of the path. An edge that fails
    is cut off with its subtree (the rest of that branch goes with it), and its parent
    becomes careful: sampled motions missed an obstacle there, so the motions from it (and
    from the nodes it grows) are certified from then on. False then."""
    ok = True
    for t, (tree, leaf) in enumerate(zip(trees, leaves, strict=True)):
        for i in tree.unproven(leaf):
            a, b = tree.nodes[int(tree.parents[i])], tree.nodes[i]
            if checker.check_motion(a, b) if t == 0 else checker.check_motion(b, a):
                tree.proven[i] = True
            else:
                tree.prune(i)
                tree.careful[int(tree.parents[i])] = True
                ok = False
                break
    return ok


def _connect(
    tree: ArrayTree,
    start: int,
    target: np.ndarray,
    extend: _Extend,
    step: float,
    forward: bool,
    deadline: float,
    steps: _NodeSteps | None = None,
    scaled: bool = True,
    proven: bool = True,
) -> tuple[bool, int]:
    """Kuffner's CONNECT: grow ``tree`` from node ``start`` toward ``target`` until it gets
    there (True) or an extension is refused or the deadline passes (False); the last node.

    With ``steps`` the per-node step factors are kept up to date (a refusal halves the
    node's, a new node gets its own) and, when ``scaled``, each extension takes its node's
    share of ``step``. ``proven`` is False for a lazy planner's unproven edges.
    """
    i = start
    while True:
        length = step * steps.factor[i] if steps is not None and scaled else step
        careful = bool(tree.careful[i])
        new, reached = extend(tree.nodes[i], target, length, forward, careful)
        if new is None:
            if steps is not None and not reached:
                steps.refused(i)
            return reached, i  # reached: the node already is the target
        parent = i
        i = tree.add(new, i, proven or careful)
        if steps is not None:
            steps.added(parent)
        if reached:
            return True, i
        if time.perf_counter() > deadline:
            return False, i


class _NodeSteps:
    """Per-node step factors (BPFPS-RRT's ``adaptive_step``): a node whose extension is
    refused halves its factor (down to ``least``); a new node starts at 1. Nodes at the
    mouth of a narrow passage then also try short steps, and the nodes those reach try long
    ones again."""

    __slots__ = ("factor", "least")

    def __init__(self, least: float, roots: int = 1) -> None:
        self.factor = [1.0] * roots  # one per root (a goal set roots a tree at each)
        self.least = least

    def refused(self, i: int) -> None:
        self.factor[i] = max(self.least, self.factor[i] * 0.5)

    def added(self, parent: int) -> None:
        self.factor.append(1.0)


def _leaves(j: int, i_b: int, forward: bool) -> tuple[int, int]:
    """The joined nodes as (start tree's, goal tree's): ``j`` is on the tree that grew."""
    return (j, i_b) if forward else (i_b, j)


def _joined(a: ArrayTree, i_a: int, b: ArrayTree, i_b: int, a_is_start: bool) -> np.ndarray:
    """The path root(a) → node i_a = node i_b → root(b), turned to run start → goal."""
    raw = np.concatenate([a.branch(i_a), b.branch(i_b)[::-1]])
    return raw if a_is_start else raw[::-1]


@dataclass(frozen=True)
class ExtensionRecord:
    """One BPFPS-RRT extension, as seen by an :class:`ExtensionTrace`.

    Attributes:
        tree: 0 for the start tree, 1 for the goal tree.
        gamma: the extension's γ ~ U(0, 1) (goal-bias draw and step factor).
        sample: Qrand, shape (dim,).
        goal_sample: True when Qrand is the tree's goal (part A fired).
        near: Qnear, shape (dim,).
        theta: angle between Qrand - Qnear and Qgoal - Qnear, radians (nan if undefined).
        step: the step S after part B (δ when B is off), space unit.
        new: the proposed Qnew, shape (dim,) (after the fallback, when it was taken); for a
            certified step the state the certificate reached (Qnear when none).
        field_step: True when Qnew came from the potential-field step (part C).
        fallback: True when the completeness fallback replaced a refused field step.
        accepted: True when Qnew was added to the tree.
        heuristics: False while the heuristics are faded out (a stall fallback, or a node
            whose heuristic steps failed too often): a plain uniform extension.
    """

    tree: int
    gamma: float
    sample: np.ndarray
    goal_sample: bool
    near: np.ndarray
    theta: float
    step: float
    new: np.ndarray
    field_step: bool
    fallback: bool
    accepted: bool
    heuristics: bool = True


@dataclass
class ExtensionTrace:
    """Opt-in instrumentation of BPFPS-RRT: pass one as ``recorder=`` to record every
    extension, and the iterations at which the heuristics were faded out and back in.
    Planning without a recorder pays nothing for it."""

    records: list[ExtensionRecord] = field(default_factory=list)
    #: (iteration, "fade" | "resume") events of the stall fallback.
    events: list[tuple[int, str]] = field(default_factory=list)

    def __call__(self, record: ExtensionRecord) -> None:
        self.records.append(record)

    def event(self, iteration: int, what: str) -> None:
        self.events.append((iteration, what))


class _Shortening(NamedTuple):
    """The optimisation settings of a planner's options (part D and the stages after it)."""

    shortcuts: int = 0
    corners: int = 0
    patience: int | None = None
    partial: int | str = 0  # "dof": one attempt per joint

    @classmethod
    def of(cls, options: object) -> _Shortening:
        return cls(
            options.shortcut_attempts,  # type: ignore[attr-defined]
            options.corner_rounds,  # type: ignore[attr-defined]
            options.shortcut_patience,  # type: ignore[attr-defined]
            options.partial_attempts,  # type: ignore[attr-defined]
        )


_NO_SHORTENING = _Shortening()


class _Run:
    """Bookkeeping shared by all planners: clock, query counter, endpoint checks, result."""

    __slots__ = (
        "checker",
        "deadline",
        "gen",
        "goals",
        "name",
        "problem",
        "q0",
        "shortening",
        "t0",
    )

    def __init__(
        self,
        problem: Problem,
        name: str,
        max_time_s: float,
        rng: RngLike,
        shortening: _Shortening = _NO_SHORTENING,
    ) -> None:
        self.problem = problem
        self.checker = problem.checker
        self.name = name
        self.t0 = time.perf_counter()
        self.deadline = self.t0 + max_time_s
        self.q0 = self.checker.queries
        self.gen = make_rng(rng)
        self.shortening = shortening
        self.goals = problem.goals

    def endpoints(self) -> PlanResult | None:
        """The start and the goals checked (the valid goals kept in :attr:`goals`); a
        result when the start, or every goal, is invalid."""
        if not self.checker.is_valid(self.problem.start):
            return self.finish(PlanStatus.INVALID_START, None, [], 0, optimize=False)
        valid = [g for g in self.problem.goals if self.checker.is_valid(g)]
        if not valid:
            return self.finish(PlanStatus.INVALID_GOAL, None, [], 0, optimize=False)
        self.goals = np.array(valid)
        return None

    def goal_tree(self, capacity: int) -> ArrayTree:
        """A tree rooted at every valid goal (each root's parent is -1)."""
        tree = ArrayTree(self.goals[0], capacity)
        for goal in self.goals[1:]:
            tree.add(goal, -1)
        return tree

    def sampled_goal(self, it: int) -> np.ndarray | None:
        """A goal from the problem's goal sampler at the first iteration and every
        :data:`GOAL_SAMPLE_EVERY` after it, until there are :data:`MAX_GOALS` (a valid
        state, kept in :attr:`goals`), or None."""
        sampler = self.problem.goal_sampler
        if sampler is None or (it - 1) % GOAL_SAMPLE_EVERY or len(self.goals) >= MAX_GOALS:
            return None
        q = sampler(self.gen)
        if q is None:
            return None
        q = np.asarray(q, dtype=np.float64)
        space = self.problem.space
        if q.shape != (space.dim,) or not space.contains(q) or not self.checker.is_valid(q):
            return None
        self.goals = np.vstack([self.goals, q[None]])
        return q

    def finish(
        self,
        status: PlanStatus,
        raw_path: np.ndarray | None,
        trees: list[ArrayTree],
        iterations: int,
        optimize: bool,
    ) -> PlanResult:
        dim = self.problem.space.dim
        if raw_path is None:
            raw = np.empty((0, dim))
            path = raw
        else:
            raw = _dedupe(raw_path)
            path = raw
            if optimize:
                o = self.shortening
                attempts = dim if o.partial == "dof" else int(o.partial)
                draws = self.gen.random((o.shortcuts, 4)) if o.shortcuts else None
                partial = self.gen.random((attempts, 3 * PARTIAL_CANDIDATES)) if attempts else None
                compiled = self.checker.capabilities.shorten_path
                if compiled is not None:  # the same stages in one compiled call
                    path = compiled(raw, draws, o.patience, o.corners, self.deadline, partial)
                else:
                    path = shorten_path(
                        raw, self.checker, draws, o.patience, o.corners, self.deadline, partial
                    )
        wall = time.perf_counter() - self.t0
        return PlanResult(
            status=status,
            path=path,
            raw_path=raw,
            wall_time_s=wall,
            iterations=iterations,
            trees=[t.freeze() for t in trees],
            collision_queries=self.checker.queries - self.q0,
            planner=self.name,
        )


def _dedupe(path: np.ndarray) -> np.ndarray:
    """Drop consecutive duplicate waypoints (a join at distance 0)."""
    if path.shape[0] < 2:
        return path
    moved = (path[1:] != path[:-1]).any(axis=1)
    return path if moved.all() else path[np.concatenate(([True], moved))]


def _capacity(max_iterations: int) -> int:
    return min(max_iterations + 2, _INITIAL_CAPACITY)


# --------------------------------------------------------------------------- one tree


def _plan_single_tree(
    problem: Problem,
    name: str,
    rng: RngLike,
    goal_probability: float,
    connect_distance: float,
    max_iterations: int,
    max_time_s: float,
    optimize: bool,
    step_rule: StepRule,
    step_of: Callable[[np.ndarray], float] | None,
    step_size: float,
    shortening: _Shortening,
) -> PlanResult:
    """G-RRT (a constant step) or VT-RRT (``step_of``: the step from a node, by clearance)."""
    run = _Run(problem, name, max_time_s, rng, shortening)
    early = run.endpoints()
    if early is not None:
        return early
    draws = _Draws(run.gen, problem.space.lower, problem.space.upper)
    extend = _Extend(problem.checker, step_rule)
    goals = run.goals
    tree = ArrayTree(problem.start, _capacity(max_iterations))
    steps = [step_of(problem.start)] if step_of is not None else []
    conn2 = connect_distance * connect_distance
    status = PlanStatus.ITERATION_CAP
    it = 0
    while it < max_iterations:
        if time.perf_counter() > run.deadline:
            status = PlanStatus.TIME_CAP
            break
        it += 1
        if run.sampled_goal(it) is not None:
            goals = run.goals
        gamma, uniform = draws.next()
        q_rand = goals[it % len(goals)] if gamma < goal_probability else uniform  # in turn
        i, d2 = tree.nearest(q_rand)
        if d2 == 0.0:
            continue
        step = steps[i] if step_of is not None else step_size
        q_new, _ = extend(tree.nodes[i], q_rand, step, True)
        if q_new is None:
            continue
        j = tree.add(q_new, i)
        if step_of is not None:
            steps.append(step_of(q_new))
        gaps = goals - q_new
        dg2s = np.einsum("ij,ij->i", gaps, gaps)
        nearest = int(np.argmin(dg2s))
        goal, dg2 = goals[nearest], float(dg2s[nearest])
        if dg2 == 0.0:
            return run.finish(PlanStatus.SOLVED, tree.branch(j), [tree], it, optimize)
        if dg2 <= conn2 and problem.checker.check_motion(q_new, goal):
            k = tree.add(goal, j)
            return run.finish(PlanStatus.SOLVED, tree.branch(k), [tree], it, optimize)
    return run.finish(status, None, [tree], it, optimize)


def plan_grrt(
    problem: Problem, options: GRRTOptions | None = None, rng: RngLike = None
) -> PlanResult:
    """G-RRT (Shao et al.): one tree from the start, ordinary goal bias, fixed step δ.

    Each iteration samples the goal with probability ``goal_probability`` (else uniform),
    steps δ from the nearest node toward it, and adds the node when the segment is free. The
    goal is reached when a new node is within ``connect_distance`` of it with a free segment.

    Args:
        problem: the query.
        options: :class:`GRRTOptions` (default ``GRRTOptions()``).
        rng: generator, seed or None.

    Returns:
        The :class:`~bpfps.planner.core.PlanResult` (one tree).
    """
    o = options if options is not None else GRRTOptions()
    return _plan_single_tree(
        problem,
        "G-RRT",
        rng,
        o.goal_probability,
        o.connect_distance if o.connect_distance is not None else o.step_size,
        o.max_iterations,
        o.max_time_s,
        o.optimize,
        o.step_rule,
        None,
        o.step_size,
        _Shortening.of(o),
    )


def plan_vtrrt(
    problem: Problem, options: VTRRTOptions | None = None, rng: RngLike = None
) -> PlanResult:
    """VT-RRT (after Li et al.): one tree, goal bias, step adapted to clearance.

    The step from a node is ``clip(clearance_gain * clearance(node), step_min, step_max)``,
    with each node's clearance queried once when it is added (one extra query per node).

    Args:
        problem: the query.
        options: :class:`VTRRTOptions` (default ``VTRRTOptions()``).
        rng: generator, seed or None.

    Returns:
        The :class:`~bpfps.planner.core.PlanResult` (one tree).
    """
    o = options if options is not None else VTRRTOptions()
    clearance = problem.checker.clearance

    def step_of(q: np.ndarray) -> float:
        return min(o.step_max, max(o.step_min, o.clearance_gain * clearance(q)))

    return _plan_single_tree(
        problem,
        "VT-RRT",
        rng,
        o.goal_probability,
        o.connect_distance if o.connect_distance is not None else o.step_max,
        o.max_iterations,
        o.max_time_s,
        o.optimize,
        "fixed",
        step_of,
        o.step_max,
        _Shortening.of(o),
    )


# --------------------------------------------------------------------------- two trees


class _Stall:
    """The stall fallback of BPFPS-RRT: fades the heuristics out when the trees stop
    closing in on each other, for a while, then lets them back in."""

    __slots__ = ("best", "fallback", "left", "patience", "since")

    def __init__(self, patience: int, fallback: int) -> None:
        self.patience = patience
        self.fallback = fallback
        self.best = math.inf
        self.since = 0
        self.left = 0

    def heuristics_on(self) -> bool:
        return self.left == 0

    def update(self, gap: float | None, it: int, recorder) -> None:
        """``gap``: distance between the trees after this iteration (None: no new node)."""
        if self.patience == 0:
            return
        if self.left > 0:
            self.left -= 1
            if self.left == 0:
                self.since = 0
                self.best = math.inf
                if recorder is not None and hasattr(recorder, "event"):
                    recorder.event(it, "resume")
            return
        if gap is not None and gap < self.best * (1.0 - 1e-3):
            self.best = gap
            self.since = 0
            return
        self.since += 1
        if self.since >= self.patience:
            self.left = self.fallback
            if recorder is not None and hasattr(recorder, "event"):
                recorder.event(it, "fade")


def _plan_bidirectional(
    problem: Problem,
    o: BPFPSOptions,
    rng: RngLike,
    name: str,
    recorder: ExtensionTrace | None,
) -> PlanResult:
    """The paper's bidirectional base with switchable parts A-D (see :class:`BPFPSOptions`)."""
    run = _Run(problem, name, o.max_time_s, rng, _Shortening.of(o))
    early = run.endpoints()
    if early is not None:
        return early
    space = problem.space
    draws = _Draws(run.gen, space.lower, space.upper)
    checker = problem.checker
    lazy = _lazy(o.lazy_resolution, checker)
    extend = _Extend(checker, o.step_rule, lazy)
    cap = _capacity(o.max_iterations)
    delta = o.step_size
    conn = o.connect_distance if o.connect_distance is not None else delta
    conn2 = conn * conn
    greedy = o.connect == "greedy"
    pa = o.goal_probability if o.goal_bias else -1.0
    use_b = o.angle_selection
    use_c = o.potential_field
    field_for_uniform = o.completeness != "uniform"
    fallback = o.completeness == "fallback"
    kg, kr = o.attraction_gain, o.random_gain
    k_rep = o.repulsion_gain
    use_rep = use_c and k_rep > 0.0
    if use_rep and problem.field is None:
        raise OptionError("repulsion_gain", k_rep, "0 for a problem without a clearance field")
    # lazy trees: stuck later, and CONNECT at full steps (a refused lazy step costs a few
    # state checks, a short one a node and more CONNECT targets)
    stuck_min = STUCK_MIN if lazy is None else LAZY_STUCK_MIN
    grow = checker.capabilities.grow
    if (
        grow is not None
        and lazy is None
        and recorder is None
        and greedy
        and not use_rep
        and problem.goal_sampler is None
        and problem.attraction is None
    ):
        # this loop, compiled on the checker's kernel, draw for draw (kernel_grow)
        search = _search(
            o,
            delta,
            run.deadline,
            pa=pa,
            angle=use_b,
            field=use_c,
            field_for_uniform=field_for_uniform,
            fallback=fallback,
            kr=kr,
            kg=kg,
            fade=o.repulsion_fade,
            node_failures=o.node_failures,
            stall=(o.stall_iterations, o.fallback_iterations),
            adaptive=(o.adaptive_step, o.min_step_fraction, stuck_min),
        )
        return _grown(run, grow, search, cap, o.optimize)
    trees = [ArrayTree(problem.start, cap), run.goal_tree(cap)]
    roots = list(range(len(run.goals)))  # the goal tree's roots
    # per-node repulsion vectors (weight applied), computed the first time a node is the
    # nearest node of a field step (most nodes never are); NaN rows: not computed yet
    reps: list[np.ndarray] = []
    if use_rep:
        reps = [np.full_like(t.nodes, np.nan) for t in trees]
    no_rep = np.zeros(space.dim)
    failures = [np.zeros(cap, dtype=np.int64) for _ in trees] if o.node_failures else []
    stall = _Stall(o.stall_iterations, o.fallback_iterations)
    # adaptive step: each node's share of δ (see _NodeSteps)
    steps = [_NodeSteps(o.min_step_fraction, t.n) for t in trees] if o.adaptive_step else None
    balance = _Balance(o.balance)
    status = PlanStatus.ITERATION_CAP
    it = 0
    side = 0
    while it < o.max_iterations:
        if time.perf_counter() > run.deadline:
            status = PlanStatus.TIME_CAP
            break
        it += 1
        side = balance.side(trees, side)
        a = trees[side]
        b = trees[1 - side]
        forward = side == 0
        sampled = run.sampled_goal(it)
        if sampled is not None:  # a new root of the goal tree
            roots.append(trees[1].add(sampled, -1))
            if steps is not None:
                steps[1].added(-1)
        goal = b.nodes[roots[it % len(roots)]] if forward else b.nodes[0]  # goals in turn
        gamma, uniform = draws.next()
        if use_rep:
            reps[side] = _fit(reps[side], a.nodes.shape[0], np.nan)
        if failures:
            failures[side] = _fit(failures[side], a.nodes.shape[0], 0)
        heuristics = stall.heuristics_on()
        goal_sample = heuristics and gamma < pa
        q_rand = goal if goal_sample else uniform
        i_near, d2 = a.nearest(q_rand)
        if failures and heuristics and failures[side][i_near] >= o.node_failures:
            # heuristic steps keep failing from this node: a plain uniform step instead
            heuristics = goal_sample = False
            q_rand = uniform
            i_near, d2 = a.nearest(q_rand)
        if d2 == 0.0:
            side = 1 - side
            continue
        q_near = a.nodes[i_near]
        n1 = math.sqrt(d2)
        # adaptive steps: every other extension (by a bit of γ below its first ten, which is
        # independent of the comparisons with Pa) takes the node's factor, the rest the full δ
        delta_a = delta
        if (
            steps is not None
            and b.n > stuck_min
            and a.n * STUCK_RATIO < b.n
            and (gamma * 1024.0) % 1.0 < ADAPT_SHARE
        ):
            delta_a = delta * steps[side].factor[i_near]
        field_step = heuristics and use_c and (goal_sample or field_for_uniform)
        rep = no_rep
        if field_step and use_rep:
            rep = reps[side][i_near]
            if rep[0] != rep[0]:  # NaN: first use of this node
                rep[:] = _repulsion_vector(problem.field, q_near, o.repulsion_distance)
        target = goal
        if field_step and forward and problem.attraction is not None:
            # the Cartesian field: the goal's direction is where the frame's pose pulls
            pull = problem.attraction(q_near)
            if np.all(np.isfinite(pull)) and pull @ pull > 0.0:
                gap = goal - q_near
                target = q_near + pull * math.sqrt(float(gap @ gap))
        # parts B and C in one compiled call: S, the field's target and whether it is usable
        step, dot, ng, proposed, _nf, usable = bpfps_proposal(
            q_near,
            q_rand,
            target,
            d2,
            gamma,
            delta_a,
            use_b and heuristics,
            field_step,
            kr,
            kg,
            rep,
            k_rep,
            o.repulsion_fade,
            space.lower,
            space.upper,
        )
        took_fallback = False
        careful = bool(a.careful[i_near])
        if field_step:
            q_new = None
            if usable:
                q_new = extend.to(q_near, proposed, forward, careful)
            if q_new is None and fallback:
                took_fallback = True
                proposed = None
                q_new, _ = extend(q_near, q_rand, delta_a, forward, careful)
        else:
            proposed = None
            q_new, _ = extend(q_near, q_rand, step, forward, careful)
        ok = q_new is not None
        balance.extended(ok)
        if recorder is not None:
            recorder(
                ExtensionRecord(
                    side,
                    gamma,
                    q_rand.copy(),
                    goal_sample,
                    q_near.copy(),
                    math.acos(max(-1.0, min(1.0, dot / (n1 * ng)))) if ng > 0.0 else math.nan,
                    step,
                    _proposal(q_new, proposed, q_near, q_rand, delta_a if took_fallback else step),
                    field_step and not took_fallback,
                    took_fallback,
                    ok,
                    heuristics,
                )
            )
        gap = None
        if steps is not None:
            if ok:
                steps[side].added(i_near)
            elif not goal_sample:  # a blocked goal direction says nothing of the room here
                steps[side].refused(i_near)
        if ok:
            j = a.add(q_new, i_near, lazy is None or careful)
            q_new = a.nodes[j]
            i_b, d2b = b.nearest(q_new)
            if greedy:
                reached, i_b = _connect(
                    b,
                    i_b,
                    q_new,
                    extend,
                    delta,
                    not forward,
                    run.deadline,
                    None if steps is None else steps[1 - side],
                    lazy is None and a.n + b.n > CONNECT_ADAPT_NODES,
                    lazy is None,
                )
            else:
                # the joining segment itself is certified, lazy or not
                reached = d2b <= conn2 and (
                    d2b == 0.0
                    or (
                        checker.check_motion(q_new, b.nodes[i_b])
                        if forward
                        else checker.check_motion(b.nodes[i_b], q_new)
                    )
                )
            if reached and (lazy is None or _proven(checker, trees, _leaves(j, i_b, forward))):
                return run.finish(
                    PlanStatus.SOLVED, _joined(a, j, b, i_b, forward), trees, it, o.optimize
                )
            if not reached:
                gap = distance(b.nodes[i_b], q_new)
        elif failures and (goal_sample or field_step):
            failures[side][i_near] += 1
        stall.update(gap, it, recorder)
        side = 1 - side
    return run.finish(status, None, trees, it, o.optimize)


def _search(
    o,
    delta: float,
    deadline: float,
    pa: float = -1.0,
    angle: bool = False,
    field: bool = False,
    field_for_uniform: bool = False,
    fallback: bool = False,
    kr: float = 0.0,
    kg: float = 0.0,
    fade: float = 0.0,
    node_failures: int = 0,
    stall: tuple[int, int] = (0, 0),
    adaptive: tuple[bool, float, int] = (False, 1.0, STUCK_MIN),
    single_draws: bool = False,
) -> Search:
    """The :class:`~bpfps.planner.core.Search` of a run (``o``: its options, for the balance,
    the iteration cap and the step rule), each value of the type its one compiled version
    takes; the defaults are the parts switched off (RRT-Connect's search)."""
    return Search(
        float(delta),
        float(pa),
        bool(angle),
        bool(field),
        bool(field_for_uniform),
        bool(fallback),
        float(kr),
        float(kg),
        float(fade),
        int(node_failures),
        int(stall[0]),
        int(stall[1]),
        0.0 if o.balance is None else float(o.balance),
        int(o.max_iterations),
        float(deadline),
        o.step_rule == "certified",
        bool(adaptive[0]),
        float(adaptive[1]),
        int(adaptive[2]),
        float(STUCK_RATIO),
        float(ADAPT_SHARE),
        int(CONNECT_ADAPT_NODES),
        int(_DRAW_BATCH),
        int(BALANCE_PATIENCE),
        int(BALANCE_PAUSE),
        bool(single_draws),
    )


def _grown(run: _Run, grow: Callable, search: Search, capacity: int, optimize: bool) -> PlanResult:
    """The two-tree search of :func:`_plan_bidirectional` in the checker's one compiled call
    (``Capabilities.grow``), and its result as the loop's."""
    space = run.problem.space
    status, it, j, i_b, side, n0, p0, c0, n1, p1, c1 = grow(
        run.problem.start, run.goals, space.lower, space.upper, run.gen, search, capacity
    )
    trees = [ArrayTree.of(n0, p0, c0), ArrayTree.of(n1, p1, c1)]
    if status == 0:
        a, b = trees[side], trees[1 - side]
        path = _joined(a, j, b, i_b, side == 0)
        return run.finish(PlanStatus.SOLVED, path, trees, it, optimize)
    capped = PlanStatus.TIME_CAP if status == 2 else PlanStatus.ITERATION_CAP
    return run.finish(capped, None, trees, it, optimize)


def _fit(values: np.ndarray, rows: int, fill) -> np.ndarray:
    """``values`` grown to ``rows`` rows (new rows ``fill``): per-node data keep up with a
    tree that CONNECT grew meanwhile."""
    if values.shape[0] >= rows:
        return values
    grown = np.full((rows, *values.shape[1:]), fill, dtype=values.dtype)
    grown[: values.shape[0]] = values
    return grown


def _proposal(q_new, proposed, q_near, q_rand, step) -> np.ndarray:
    """What an extension tried to reach: the state it reached, else the field target, else
    the plain step toward the sample (for the trace)."""
    if q_new is not None:
        return q_new.copy()
    if proposed is not None:
        return proposed.copy()
    return steer(q_near, q_rand, step)[0].copy()


def _repulsion_vector(field, q: np.ndarray, distance: float) -> np.ndarray:
    """w·repulsion(q) with w = max(0, 1 - clearance(q)/distance) (two queries)."""
    c = field.clearance(q)
    w = 1.0 - c / distance
    if w <= 0.0:
        return np.zeros_like(q)
    return min(w, 1.0) * np.asarray(field.repulsion(q), dtype=np.float64)


def plan_gbirrt(
    problem: Problem, options: GBIRRTOptions | None = None, rng: RngLike = None
) -> PlanResult:
    """GBI-RRT (after Liu et al.): two trees, alternating, ordinary goal bias, fixed step.

    Each tree samples the other tree's root with probability ``goal_probability`` (a few
    per cent), else uniformly, and steps δ toward the sample; the new node joins the nearest
    node of the other tree when within ``connect_distance`` with a free segment. This is the
    BPFPS base with part A at a low probability and B, C off.

    Args:
        problem: the query.
        options: :class:`GBIRRTOptions` (default ``GBIRRTOptions()``).
        rng: generator, seed or None.

    Returns:
        The :class:`~bpfps.planner.core.PlanResult` (two trees: start tree first).
    """
    o = options if options is not None else GBIRRTOptions()
    inner = BPFPSOptions(
        step_size=o.step_size,
        goal_bias=True,
        goal_probability=o.goal_probability,
        angle_selection=False,
        potential_field=False,
        optimize=o.optimize,
        connect_distance=o.connect_distance,
        max_iterations=o.max_iterations,
        max_time_s=o.max_time_s,
        step_rule=o.step_rule,
        shortcut_attempts=o.shortcut_attempts,
        corner_rounds=o.corner_rounds,
        shortcut_patience=o.shortcut_patience,
        partial_attempts=o.partial_attempts,
    )
    return _plan_bidirectional(problem, inner, rng, "GBI-RRT", None)


def plan_bpfps(
    problem: Problem,
    options: BPFPSOptions | None = None,
    rng: RngLike = None,
    *,
    recorder: ExtensionTrace | None = None,
) -> PlanResult:
    """BPFPS-RRT (Liu et al. 2023, Algorithms 1-2) with switchable parts A-D.

    Two trees, alternating, one extension per iteration. An extension draws γ ~ U(0, 1):

    * A (``goal_bias``): γ < Pa → Qrand is the tree's goal (the other tree's root), else
      uniform;
    * B (``angle_selection``): θ = angle(Qrand - Qnear, Qgoal - Qnear);
      S = δ(2 - γ) if θ <= π/2, else S = δγ (SPEC §4 reading of the paper's "δ·2γ");
    * C (``potential_field``): Qnew = Qnear + S·kg·unit(Qgoal - Qnear)
      + S·kr·unit(Qrand - Qnear) [+ optional obstacle repulsion], the step length capped
      at ``|Qgoal - Qnear|``; without C a plain step of S toward Qrand;
    * completeness (``completeness="fallback"``, default): a refused field step is replaced
      by a plain step of δ toward Qrand, which keeps the planner probabilistically complete;
      beyond the paper, ``stall_iterations`` and ``node_failures`` fade the heuristics out
      where they hold the search back (see :class:`~bpfps.planner.options.BPFPSOptions`);
    * joining: ``connect="nearest"`` (the paper): the new node joins the nearest node of the
      other tree when within ``connect_distance`` and the joining segment is free;
      ``"greedy"``: the other tree grows toward the new node (Kuffner's CONNECT);
    * steps: ``step_rule="fixed"`` (the paper) or ``"certified"`` (as far as proven free);
    * D (``optimize``): :func:`~bpfps.planner.optimize.shorten_greedy` on the joined path.

    Args:
        problem: the query.
        options: :class:`BPFPSOptions` (default: all four parts on).
        rng: generator, seed or None.
        recorder: optional :class:`ExtensionTrace` (or any callable taking an
            :class:`ExtensionRecord`) called once per extension; None costs nothing.

    Returns:
        The :class:`~bpfps.planner.core.PlanResult` (two trees: start tree first).
    """
    o = options if options is not None else BPFPSOptions()
    base = not (o.goal_bias or o.angle_selection or o.potential_field or o.optimize)
    return _plan_bidirectional(
        problem, o, rng, "RRT-Connect (paper base)" if base else "BPFPS-RRT", recorder
    )


# --------------------------------------------------------------------------- RRT-Connect


def plan_rrt_connect(
    problem: Problem, options: RRTConnectOptions | None = None, rng: RngLike = None
) -> PlanResult:
    """RRT-Connect (Kuffner & LaValle 2000) as in OMPL's ``RRTConnect``.

    Each iteration draws a uniform sample, EXTENDs the current tree one step (at most
    ``step_size``) toward it and, when that step is free, CONNECTs the other tree toward the
    new node: repeated steps of ``step_size`` from its nearest node, each checked and added,
    until the new node is reached (solved) or a step collides. Then the trees swap roles
    (with ``balance``, the smaller tree keeps its turn while the other holds ``balance``
    times its nodes). No goal bias. ``iterations`` counts samples.

    Args:
        problem: the query.
        options: :class:`RRTConnectOptions` (default ``RRTConnectOptions()``).
        rng: generator, seed or None.

    Returns:
        The :class:`~bpfps.planner.core.PlanResult` (two trees: start tree first).
    """
    o = options if options is not None else RRTConnectOptions()
    run = _Run(problem, "RRT-Connect", o.max_time_s, rng, _Shortening.of(o))
    early = run.endpoints()
    if early is not None:
        return early
    gen = run.gen
    lazy = _lazy(o.lazy_resolution, problem.checker)
    extend = _Extend(problem.checker, o.step_rule, lazy)
    space = problem.space
    lower, extent, dim = space.lower, space.upper - space.lower, space.dim
    cap = _capacity(o.max_iterations)
    delta = o.step_size
    grow = problem.checker.capabilities.grow
    if grow is not None and lazy is None and problem.goal_sampler is None:
        # this loop, compiled on the checker's kernel, draw for draw: BPFPS-RRT's search with
        # its parts off and one uniform state drawn an iteration (kernel_grow)
        search = _search(o, delta, run.deadline, single_draws=True)
        return _grown(run, grow, search, cap, o.optimize)
    trees = [ArrayTree(problem.start, cap), run.goal_tree(cap)]
    balance = _Balance(o.balance)
    status = PlanStatus.ITERATION_CAP
    it = 0
    side = 0
    while it < o.max_iterations:
        if time.perf_counter() > run.deadline:
            status = PlanStatus.TIME_CAP
            break
        it += 1
        side = balance.side(trees, side)
        a = trees[side]
        b = trees[1 - side]
        forward = side == 0
        sampled = run.sampled_goal(it)
        if sampled is not None:  # a new root of the goal tree
            trees[1].add(sampled, -1)
        q_rand = lower + gen.random(dim) * extent
        i_near, d2 = a.nearest(q_rand)
        if d2 > 0.0:
            careful = bool(a.careful[i_near])
            q_new, _ = extend(a.nodes[i_near], q_rand, delta, forward, careful)
            balance.extended(q_new is not None)
            if q_new is not None:
                j = a.add(q_new, i_near, lazy is None or careful)
                i_b, _ = b.nearest(a.nodes[j])
                reached, i_b = _connect(
                    b,
                    i_b,
                    a.nodes[j],
                    extend,
                    delta,
                    not forward,
                    run.deadline,
                    proven=lazy is None,
                )
                if reached and (
                    lazy is None or _proven(problem.checker, trees, _leaves(j, i_b, forward))
                ):
                    return run.finish(
                        PlanStatus.SOLVED, _joined(a, j, b, i_b, forward), trees, it, o.optimize
                    )
        side = 1 - side
    return run.finish(status, None, trees, it, o.optimize)


# --------------------------------------------------------------------------- dispatch


def plan(problem: Problem, options: PlannerOptions, rng: RngLike = None) -> PlanResult:
    """Run the planner that ``options`` belongs to.

    Raises:
        OptionError: if ``options`` is not one of the planners' option classes.
    """
    if isinstance(options, BPFPSOptions):
        return plan_bpfps(problem, options, rng)
    if isinstance(options, RRTConnectOptions):
        return plan_rrt_connect(problem, options, rng)
    if isinstance(options, GBIRRTOptions):
        return plan_gbirrt(problem, options, rng)
    if isinstance(options, VTRRTOptions):
        return plan_vtrrt(problem, options, rng)
    if isinstance(options, GRRTOptions):
        return plan_grrt(problem, options, rng)
    raise OptionError("options", type(options).__name__, "one of the planners' option classes")
