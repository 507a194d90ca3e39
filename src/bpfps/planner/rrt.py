"""The planners: G-RRT, VT-RRT, GBI-RRT, RRT-Connect (Kuffner) and BPFPS-RRT.

Every planner is a plain function ``plan_xxx(problem, options, rng) -> PlanResult``;
:func:`plan` dispatches on the options' type. They see only the problem's
:class:`~bpfps.planner.core.BoxSpace` (Euclidean: sampling, distance and interpolation are
done with array arithmetic on its bounds) and its
:class:`~bpfps.planner.core.ValidityChecker`; every edge is checked as a segment with
``checker.check_motion`` (never only its new end).

Common rules:

* start and goal are checked first; an invalid one ends the run at once with
  ``INVALID_START`` / ``INVALID_GOAL`` (no search). Out-of-bounds start/goal raise when the
  :class:`~bpfps.planner.core.Problem` is built.
* every run stops at ``max_iterations`` (``ITERATION_CAP``) or ``max_time_s``
  (``TIME_CAP``, checked once per iteration);
* ``rng`` is a ``numpy.random.Generator``, an int seed or None; same seed, same result;
* ``wall_time_s`` covers everything from the endpoint checks to the end of the optional
  greedy optimisation; ``collision_queries`` is the checker's query count over the run;
* path nodes are waypoints, start and goal included; ``raw_path`` is the tree path before
  optimisation (``path`` is ``raw_path`` when optimisation is off).

The bidirectional planners (GBI-RRT, BPFPS-RRT) join the trees by the nearest-node rule:
after each extension the new node is joined to the *nearest* node of the other tree when it
is within ``connect_distance`` and the joining segment is free (SPEC §4).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np

from bpfps.errors import OptionError
from bpfps.planner._arraytree import ArrayTree
from bpfps.planner.core import PlanResult, PlanStatus, Problem, RngLike, make_rng
from bpfps.planner.optimize import shorten_greedy
from bpfps.planner.options import (
    BPFPSOptions,
    GBIRRTOptions,
    GRRTOptions,
    PlannerOptions,
    RRTConnectOptions,
    VTRRTOptions,
)

_INITIAL_CAPACITY = 256
_DRAW_BATCH = 64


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


def _inside(q: np.ndarray, lower: list[float], upper: list[float]) -> bool:
    return all(lo <= v <= hi for lo, v, hi in zip(lower, q.tolist(), upper, strict=True))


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
        new: the proposed Qnew, shape (dim,) (after the fallback, when it was taken).
        field_step: True when Qnew came from the potential-field step (part C).
        fallback: True when the completeness fallback replaced a refused field step.
        accepted: True when Qnew was added to the tree.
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


@dataclass
class ExtensionTrace:
    """Opt-in instrumentation of BPFPS-RRT: pass one as ``recorder=`` to record every
    extension. Planning without a recorder pays nothing for it."""

    records: list[ExtensionRecord] = field(default_factory=list)

    def __call__(self, record: ExtensionRecord) -> None:
        self.records.append(record)


class _Run:
    """Bookkeeping shared by all planners: clock, query counter, endpoint checks, result."""

    __slots__ = ("checker", "name", "problem", "q0", "t0")

    def __init__(self, problem: Problem, name: str) -> None:
        self.problem = problem
        self.checker = problem.checker
        self.name = name
        self.t0 = time.perf_counter()
        self.q0 = self.checker.queries

    def endpoints(self) -> PlanResult | None:
        if not self.checker.is_valid(self.problem.start):
            return self.finish(PlanStatus.INVALID_START, None, [], 0, optimize=False)
        if not self.checker.is_valid(self.problem.goal):
            return self.finish(PlanStatus.INVALID_GOAL, None, [], 0, optimize=False)
        return None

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
            path = shorten_greedy(raw, self.checker) if optimize else raw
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
    keep = np.ones(path.shape[0], dtype=bool)
    keep[1:] = np.any(path[1:] != path[:-1], axis=1)
    return path[keep] if not keep.all() else path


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
    fixed_step: float | None,
    step_min: float = 0.0,
    step_max: float = 0.0,
    clearance_gain: float = 0.0,
) -> PlanResult:
    """G-RRT (``fixed_step``) or VT-RRT (clearance-adapted step) from the start."""
    run = _Run(problem, name)
    early = run.endpoints()
    if early is not None:
        return early
    draws = _Draws(make_rng(rng), problem.space.lower, problem.space.upper)
    checker = problem.checker
    goal = problem.goal
    tree = ArrayTree(problem.start, _capacity(max_iterations))
    variable = fixed_step is None
    steps = np.empty(tree.nodes.shape[0]) if variable else np.empty(0)
    if variable:
        steps[0] = _vt_step(checker.clearance(problem.start), step_min, step_max, clearance_gain)
    conn2 = connect_distance * connect_distance
    deadline = run.t0 + max_time_s
    status = PlanStatus.ITERATION_CAP
    it = 0
    while it < max_iterations:
        if time.perf_counter() > deadline:
            status = PlanStatus.TIME_CAP
            break
        it += 1
        gamma, uniform = draws.next()
        q_rand = goal if gamma < goal_probability else uniform
        i, d2 = tree.nearest(q_rand)
        if d2 == 0.0:
            continue
        q_near = tree.nodes[i]
        step = steps[i] if variable else fixed_step
        dist = math.sqrt(d2)
        q_new = q_rand if dist <= step else q_near + (q_rand - q_near) * (step / dist)
        if not checker.check_motion(q_near, q_new):
            continue
        j = tree.add(q_new, i)
        if variable:
            if steps.shape[0] < tree.nodes.shape[0]:
                steps = np.concatenate([steps, np.empty(tree.nodes.shape[0] - steps.shape[0])])
            steps[j] = _vt_step(checker.clearance(q_new), step_min, step_max, clearance_gain)
        dg = goal - q_new
        dg2 = float(dg @ dg)
        if dg2 == 0.0:
            return run.finish(PlanStatus.SOLVED, tree.branch(j), [tree], it, optimize)
        if dg2 <= conn2 and checker.check_motion(q_new, goal):
            k = tree.add(goal, j)
            return run.finish(PlanStatus.SOLVED, tree.branch(k), [tree], it, optimize)
    return run.finish(status, None, [tree], it, optimize)


def _vt_step(clearance: float, step_min: float, step_max: float, gain: float) -> float:
    return min(step_max, max(step_min, gain * clearance))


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
        fixed_step=o.step_size,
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
    return _plan_single_tree(
        problem,
        "VT-RRT",
        rng,
        o.goal_probability,
        o.connect_distance if o.connect_distance is not None else o.step_max,
        o.max_iterations,
        o.max_time_s,
        o.optimize,
        fixed_step=None,
        step_min=o.step_min,
        step_max=o.step_max,
        clearance_gain=o.clearance_gain,
    )


# --------------------------------------------------------------------------- two trees


def _plan_bidirectional(
    problem: Problem,
    o: BPFPSOptions,
    rng: RngLike,
    name: str,
    recorder: ExtensionTrace | None,
) -> PlanResult:
    """The paper's bidirectional base with switchable parts A-D (see :class:`BPFPSOptions`)."""
    run = _Run(problem, name)
    early = run.endpoints()
    if early is not None:
        return early
    space = problem.space
    draws = _Draws(make_rng(rng), space.lower, space.upper)
    checker = problem.checker
    lower, upper = space.lower.tolist(), space.upper.tolist()
    cap = _capacity(o.max_iterations)
    trees = [ArrayTree(problem.start, cap), ArrayTree(problem.goal, cap)]
    delta = o.step_size
    conn = o.connect_distance if o.connect_distance is not None else delta
    conn2 = conn * conn
    pa = o.goal_probability if o.goal_bias else -1.0
    use_b = o.angle_selection
    use_c = o.potential_field
    field_for_uniform = o.completeness != "uniform"
    fallback = o.completeness == "fallback"
    kg, kr = o.attraction_gain, o.random_gain
    k_rep = o.repulsion_gain
    use_rep = use_c and k_rep > 0.0
    # per-node repulsion vectors (weight applied), computed the first time a node is the
    # nearest node of a field step (most nodes never are); NaN rows: not computed yet
    reps: list[np.ndarray] = []
    if use_rep:
        reps = [np.full_like(t.nodes, np.nan) for t in trees]
    deadline = run.t0 + o.max_time_s
    status = PlanStatus.ITERATION_CAP
    it = 0
    side = 0
    while it < o.max_iterations:
        if time.perf_counter() > deadline:
            status = PlanStatus.TIME_CAP
            break
        it += 1
        a = trees[side]
        b = trees[1 - side]
        goal = b.nodes[0]
        gamma, uniform = draws.next()
        goal_sample = gamma < pa
        q_rand = goal if goal_sample else uniform
        i_near, d2 = a.nearest(q_rand)
        if d2 == 0.0:
            side = 1 - side
            continue
        q_near = a.nodes[i_near]
        d1 = q_rand - q_near
        n1 = math.sqrt(d2)
        dg = goal - q_near
        ng2 = float(dg @ dg)
        ng = math.sqrt(ng2)
        dot = float(d1 @ dg)
        if use_b:
            # θ <= π/2  <=>  D1·D2 >= 0 (θ = 0 when Qnear is the goal itself)
            step = delta * (2.0 - gamma) if dot >= 0.0 else delta * gamma
        else:
            step = delta
        field_step = use_c and (goal_sample or field_for_uniform)
        took_fallback = False
        if field_step:
            # F = α·D1 + β·D2 with α = S·kr/|D1|, β = S·kg/|D2|; |F| from the dot products
            alpha = step * kr / n1
            beta = step * kg / ng if ng > 0.0 else 0.0
            if use_rep:
                rep = reps[side][i_near]
                if rep[0] != rep[0]:  # NaN: first use of this node
                    rep[:] = _repulsion_vector(checker, q_near, o.repulsion_distance)
                force = d1 * alpha + dg * beta + (step * k_rep) * rep
                nf = math.sqrt(float(force @ force))
            else:
                nf2 = alpha * alpha * d2 + beta * beta * ng2 + 2.0 * alpha * beta * dot
                nf = math.sqrt(max(nf2, 0.0))
                force = None
            scale = ng / nf if nf > ng > 0.0 else 1.0
            if force is None:
                q_new = q_near + d1 * (alpha * scale) + dg * (beta * scale)
            else:
                q_new = q_near + force * scale
            ok = nf > 0.0 and _inside(q_new, lower, upper) and checker.check_motion(q_near, q_new)
            if not ok and fallback:
                took_fallback = True
                q_new = q_rand if n1 <= delta else q_near + d1 * (delta / n1)
                ok = checker.check_motion(q_near, q_new)
        else:
            q_new = q_rand if n1 <= step else q_near + d1 * (step / n1)
            ok = checker.check_motion(q_near, q_new)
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
                    q_new.copy(),
                    field_step and not took_fallback,
                    took_fallback,
                    ok,
                )
            )
        if ok:
            j = a.add(q_new, i_near)
            if use_rep and reps[side].shape[0] < a.nodes.shape[0]:
                grown = np.full_like(a.nodes, np.nan)
                grown[: reps[side].shape[0]] = reps[side]
                reps[side] = grown
            i_b, d2b = b.nearest(q_new)
            if d2b <= conn2 and (d2b == 0.0 or checker.check_motion(q_new, b.nodes[i_b])):
                first = a.branch(j)
                second = b.branch(i_b)[::-1]
                raw = np.concatenate([first, second])
                if side == 1:
                    raw = raw[::-1]
                return run.finish(PlanStatus.SOLVED, raw, trees, it, o.optimize)
        side = 1 - side
    return run.finish(status, None, trees, it, o.optimize)


def _repulsion_vector(checker: object, q: np.ndarray, distance: float) -> np.ndarray:
    """w·repulsion(q) with w = max(0, 1 - clearance(q)/distance) (two queries)."""
    c = checker.clearance(q)  # type: ignore[attr-defined]
    w = 1.0 - c / distance
    if w <= 0.0:
        return np.zeros_like(q)
    return min(w, 1.0) * np.asarray(checker.repulsion(q), dtype=np.float64)  # type: ignore[attr-defined]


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
      at |Qgoal - Qnear|; without C a plain step of S toward Qrand;
    * completeness (``completeness="fallback"``, default): a refused field step is replaced
      by a plain step of δ toward Qrand, which keeps the planner probabilistically complete;
    * joining: the new node joins the nearest node of the other tree when within
      ``connect_distance`` (δ) and the joining segment is free;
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
    until the new node is reached (solved) or a step collides. Then the trees swap roles.
    No goal bias. ``iterations`` counts samples.

    Args:
        problem: the query.
        options: :class:`RRTConnectOptions` (default ``RRTConnectOptions()``).
        rng: generator, seed or None.

    Returns:
        The :class:`~bpfps.planner.core.PlanResult` (two trees: start tree first).
    """
    o = options if options is not None else RRTConnectOptions()
    run = _Run(problem, "RRT-Connect")
    early = run.endpoints()
    if early is not None:
        return early
    gen = make_rng(rng)
    checker = problem.checker
    space = problem.space
    lower, extent, dim = space.lower, space.upper - space.lower, space.dim
    cap = _capacity(o.max_iterations)
    trees = [ArrayTree(problem.start, cap), ArrayTree(problem.goal, cap)]
    delta = o.step_size
    deadline = run.t0 + o.max_time_s
    status = PlanStatus.ITERATION_CAP
    it = 0
    side = 0
    while it < o.max_iterations:
        if time.perf_counter() > deadline:
            status = PlanStatus.TIME_CAP
            break
        it += 1
        a = trees[side]
        b = trees[1 - side]
        q_rand = lower + gen.random(dim) * extent
        i_near, d2 = a.nearest(q_rand)
        if d2 > 0.0:
            q_near = a.nodes[i_near]
            dist = math.sqrt(d2)
            q_new = q_rand if dist <= delta else q_near + (q_rand - q_near) * (delta / dist)
            if checker.check_motion(q_near, q_new):
                j = a.add(q_new, i_near)
                q_new = a.nodes[j]
                i_b, _ = b.nearest(q_new)
                while True:
                    q_b = b.nodes[i_b]
                    d = q_new - q_b
                    nd = math.sqrt(float(d @ d))
                    reached = nd <= delta
                    target = q_new if reached else q_b + d * (delta / nd)
                    if nd > 0.0 and not checker.check_motion(q_b, target):
                        break
                    if reached:
                        raw = np.concatenate([a.branch(j), b.branch(i_b)[::-1]])
                        if side == 1:
                            raw = raw[::-1]
                        return run.finish(PlanStatus.SOLVED, raw, trees, it, o.optimize)
                    i_b = b.add(target, i_b)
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
