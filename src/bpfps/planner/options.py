"""Planner options: frozen dataclasses, every field with its unit and default, ranges checked.

Lengths are in the planning space's unit: millimetres in the paper's point space, radians in
joint space. Derive variants with :func:`dataclasses.replace`; it re-runs the checks.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields, replace
from typing import Literal

from bpfps.errors import OptionError

Completeness = Literal["fallback", "uniform", "none"]
"""How BPFPS-RRT stays probabilistically complete (see :class:`BPFPSOptions`)."""

StepRule = Literal["fixed", "certified"]
"""How far an extension goes: ``"fixed"`` -- exactly the step (the paper's δ), accepted only
when the whole segment is free; ``"certified"`` -- toward the sample as far as the checker's
certificate proves free, up to the step (``checker.advance``; a "bur" of free space,
Lacevic et al. 2016), so one extension crosses free space in one go."""

Connect = Literal["nearest", "greedy"]
"""How the two trees are joined: ``"nearest"`` -- the new node joins the other tree's
nearest node when within ``connect_distance`` and the segment is free (the paper);
``"greedy"`` -- the other tree grows toward the new node step by step until it reaches it
or is blocked (Kuffner's CONNECT): a failed join still grows the tree."""


def _check_lazy(resolution: object, step_rule: str) -> None:
    if resolution is None or (resolution == "auto" and step_rule == "fixed"):
        return
    if isinstance(resolution, bool) or not isinstance(resolution, int | float):
        raise OptionError("lazy_resolution", resolution, "None, 'auto' or a resolution > 0")
    if not (0.0 < resolution < math.inf):
        raise OptionError("lazy_resolution", resolution, "None, 'auto' or a finite value > 0")
    if step_rule != "fixed":
        raise OptionError("lazy_resolution", resolution, "None with step_rule='certified'")


def _check_balance(value: object) -> None:
    if value is not None and (
        isinstance(value, bool)
        or not isinstance(value, int | float)
        or not math.isfinite(value)
        or value <= 1.0
    ):
        raise OptionError("balance", value, "None or a finite ratio > 1 (2.0: VAMP's)")


def _check_positive(name: str, value: float) -> None:
    if not (isinstance(value, int | float) and math.isfinite(value) and value > 0):
        raise OptionError(name, value, "a finite number > 0")


def _check_nonnegative(name: str, value: float) -> None:
    if not (isinstance(value, int | float) and math.isfinite(value) and value >= 0):
        raise OptionError(name, value, "a finite number >= 0")


def _check_probability(name: str, value: float) -> None:
    if not (isinstance(value, int | float) and math.isfinite(value) and 0.0 <= value <= 1.0):
        raise OptionError(name, value, "a probability in [0, 1]")


def _check_caps(max_iterations: int, max_time_s: float) -> None:
    if isinstance(max_iterations, bool) or not isinstance(max_iterations, int):
        raise OptionError("max_iterations", max_iterations, "an int >= 1")
    if max_iterations < 1:
        raise OptionError("max_iterations", max_iterations, "an int >= 1")
    _check_positive("max_time_s", max_time_s)


def _check_bool(name: str, value: object) -> None:
    if not isinstance(value, bool):
        raise OptionError(name, value, "True or False")


def _check_connect(connect_distance: float | None) -> None:
    if connect_distance is not None:
        _check_positive("connect_distance", connect_distance)


def _check_choice(name: str, value: object, allowed: tuple[str, ...]) -> None:
    if value not in allowed:
        raise OptionError(name, value, "one of " + ", ".join(repr(a) for a in allowed))


def _check_partial(value: object) -> None:
    if isinstance(value, str) and value == "dof":
        return
    if isinstance(value, bool) or not isinstance(value, int) or value < 0:
        raise OptionError("partial_attempts", value, 'an int >= 0 or "dof"')


def _check_count(name: str, value: object, least: int = 0) -> None:
    if isinstance(value, bool) or not isinstance(value, int) or value < least:
        raise OptionError(name, value, f"an int >= {least}")


@dataclass(frozen=True)
class GRRTOptions:
    """G-RRT: one tree from the start, ordinary goal bias, fixed step.

    Attributes:
        step_size: step δ toward the sample, space unit (mm / rad). Default 10.0.
        goal_probability: probability that the sample is the goal, in [0, 1]. Default 0.05.
        connect_distance: the tree reaches the goal when a new node is within this distance
            of it and the segment is free; space unit; None means ``step_size``. Default None.
        max_iterations: cap on samples drawn, >= 1. Default 20000.
        max_time_s: cap on wall time, seconds, > 0. Default 10.0.
        optimize: apply :func:`~bpfps.planner.optimize.shorten_greedy` (part D) to the path
            inside the timed run. Default False.
        step_rule: ``"fixed"`` or ``"certified"`` (see :data:`StepRule`). Default "fixed".
        shortcut_attempts: with ``optimize``, random shortcuts tried after the greedy pass
            (:func:`~bpfps.planner.optimize.shorten_shortcut`), >= 0. Default 0.
        corner_rounds: with ``optimize``, rounds of corner cutting after that
            (:func:`~bpfps.planner.optimize.cut_corners`), >= 0. Default 0.
        shortcut_patience: stop the shortcuts (and the partial ones) after this many
            attempts in a row that shortened nothing, >= 1 (None: make every attempt).
            Default None.
        partial_attempts: with ``optimize``, partial shortcuts (one joint straightened
            between two points of the path; :func:`~bpfps.planner.optimize.shorten_partial`)
            tried last: an int >= 0, or ``"dof"`` (one attempt per joint of the space: each
            attempt straightens one joint). Default 0.

    Raises:
        OptionError: for a value outside its range (carries the value).
    """

    step_size: float = 10.0
    goal_probability: float = 0.05
    connect_distance: float | None = None
    max_iterations: int = 20000
    max_time_s: float = 10.0
    optimize: bool = False
    step_rule: StepRule = "fixed"
    shortcut_attempts: int = 0
    corner_rounds: int = 0
    shortcut_patience: int | None = None
    partial_attempts: int | Literal["dof"] = 0

    def __post_init__(self) -> None:
        _check_count("shortcut_attempts", self.shortcut_attempts)
        _check_count("corner_rounds", self.corner_rounds)
        _check_partial(self.partial_attempts)
        if self.shortcut_patience is not None:
            _check_count("shortcut_patience", self.shortcut_patience, 1)
        _check_positive("step_size", self.step_size)
        _check_probability("goal_probability", self.goal_probability)
        _check_connect(self.connect_distance)
        _check_caps(self.max_iterations, self.max_time_s)
        _check_bool("optimize", self.optimize)
        _check_choice("step_rule", self.step_rule, ("fixed", "certified"))


@dataclass(frozen=True)
class VTRRTOptions:
    """VT-RRT: one tree, goal bias, step adapted to the clearance of the nearest node.

    The step from node q is ``clip(clearance_gain * clearance(q), step_min, step_max)``:
    small near obstacles, up to ``step_max`` in free space. Each node's clearance is
    queried once, when the node is added.

    Attributes:
        step_min: smallest step, space unit, > 0. Default 5.0.
        step_max: largest step, space unit, >= step_min. Default 20.0.
        clearance_gain: step per unit of clearance, > 0. Default 1.0.
        goal_probability: probability that the sample is the goal, in [0, 1]. Default 0.05.
        connect_distance: goal reached when a new node is within it and the segment is
            free; space unit; None means ``step_max``. Default None.
        max_iterations: cap on samples drawn, >= 1. Default 20000.
        max_time_s: cap on wall time, seconds, > 0. Default 10.0.
        optimize: apply the greedy shortening (part D) inside the timed run. Default False.
        shortcut_attempts: with ``optimize``, random shortcuts tried after the greedy pass
            (:func:`~bpfps.planner.optimize.shorten_shortcut`), >= 0. Default 0.
        corner_rounds: with ``optimize``, rounds of corner cutting after that
            (:func:`~bpfps.planner.optimize.cut_corners`), >= 0. Default 0.
        shortcut_patience: stop the shortcuts (and the partial ones) after this many
            attempts in a row that shortened nothing, >= 1 (None: make every attempt).
            Default None.
        partial_attempts: with ``optimize``, partial shortcuts (one joint straightened
            between two points of the path; :func:`~bpfps.planner.optimize.shorten_partial`)
            tried last: an int >= 0, or ``"dof"`` (one attempt per joint of the space: each
            attempt straightens one joint). Default 0.

    Raises:
        OptionError: for a value outside its range (carries the value).
    """

    step_min: float = 5.0
    step_max: float = 20.0
    clearance_gain: float = 1.0
    goal_probability: float = 0.05
    connect_distance: float | None = None
    max_iterations: int = 20000
    max_time_s: float = 10.0
    optimize: bool = False
    shortcut_attempts: int = 0
    corner_rounds: int = 0
    shortcut_patience: int | None = None
    partial_attempts: int | Literal["dof"] = 0

    def __post_init__(self) -> None:
        _check_count("shortcut_attempts", self.shortcut_attempts)
        _check_count("corner_rounds", self.corner_rounds)
        _check_partial(self.partial_attempts)
        if self.shortcut_patience is not None:
            _check_count("shortcut_patience", self.shortcut_patience, 1)
        _check_positive("step_min", self.step_min)
        _check_positive("step_max", self.step_max)
        if self.step_max < self.step_min:
            raise OptionError("step_max", self.step_max, f">= step_min = {self.step_min}")
        _check_positive("clearance_gain", self.clearance_gain)
        _check_probability("goal_probability", self.goal_probability)
        _check_connect(self.connect_distance)
        _check_caps(self.max_iterations, self.max_time_s)
        _check_bool("optimize", self.optimize)


@dataclass(frozen=True)
class GBIRRTOptions:
    """GBI-RRT: two trees, alternating, each with an ordinary goal bias toward the other's root.

    Attributes:
        step_size: fixed step δ, space unit, > 0. Default 10.0.
        goal_probability: probability that a tree's sample is the other tree's root, in
            [0, 1] ("a few per cent"). Default 0.05.
        connect_distance: a new node joins the nearest node of the other tree when within
            this distance and the joining segment is free; None means ``step_size``.
        max_iterations: cap on extensions (one per iteration), >= 1. Default 20000.
        max_time_s: cap on wall time, seconds, > 0. Default 10.0.
        optimize: apply the greedy shortening (part D) inside the timed run. Default False.
        step_rule: ``"fixed"`` or ``"certified"`` (see :data:`StepRule`). Default "fixed".
        shortcut_attempts: with ``optimize``, random shortcuts tried after the greedy pass
            (:func:`~bpfps.planner.optimize.shorten_shortcut`), >= 0. Default 0.
        corner_rounds: with ``optimize``, rounds of corner cutting after that
            (:func:`~bpfps.planner.optimize.cut_corners`), >= 0. Default 0.
        shortcut_patience: stop the shortcuts (and the partial ones) after this many
            attempts in a row that shortened nothing, >= 1 (None: make every attempt).
            Default None.
        partial_attempts: with ``optimize``, partial shortcuts (one joint straightened
            between two points of the path; :func:`~bpfps.planner.optimize.shorten_partial`)
            tried last: an int >= 0, or ``"dof"`` (one attempt per joint of the space: each
            attempt straightens one joint). Default 0.

    Raises:
        OptionError: for a value outside its range (carries the value).
    """

    step_size: float = 10.0
    goal_probability: float = 0.05
    connect_distance: float | None = None
    max_iterations: int = 20000
    max_time_s: float = 10.0
    optimize: bool = False
    step_rule: StepRule = "fixed"
    shortcut_attempts: int = 0
    corner_rounds: int = 0
    shortcut_patience: int | None = None
    partial_attempts: int | Literal["dof"] = 0

    def __post_init__(self) -> None:
        _check_count("shortcut_attempts", self.shortcut_attempts)
        _check_count("corner_rounds", self.corner_rounds)
        _check_partial(self.partial_attempts)
        if self.shortcut_patience is not None:
            _check_count("shortcut_patience", self.shortcut_patience, 1)
        _check_positive("step_size", self.step_size)
        _check_probability("goal_probability", self.goal_probability)
        _check_connect(self.connect_distance)
        _check_caps(self.max_iterations, self.max_time_s)
        _check_bool("optimize", self.optimize)
        _check_choice("step_rule", self.step_rule, ("fixed", "certified"))


@dataclass(frozen=True)
class RRTConnectOptions:
    """RRT-Connect as users know it (Kuffner & LaValle 2000, OMPL's ``RRTConnect``).

    Each iteration: a uniform sample, EXTEND the current tree one step toward it, then
    CONNECT the other tree greedily toward the new node (repeated steps until it is reached
    or a step collides), then swap the trees (or, with ``balance``, extend the smaller tree
    again). No goal bias.

    Attributes:
        step_size: step length (OMPL's "range"), space unit, > 0. Default 10.0.
        max_iterations: cap on samples drawn, >= 1. Default 20000.
        max_time_s: cap on wall time, seconds, > 0. Default 10.0.
        optimize: apply the greedy shortening (part D) inside the timed run. Default False.
        step_rule: ``"fixed"`` or ``"certified"`` (see :data:`StepRule`). Default "fixed".
        shortcut_attempts: with ``optimize``, random shortcuts tried after the greedy pass
            (:func:`~bpfps.planner.optimize.shorten_shortcut`), >= 0. Default 0.
        corner_rounds: with ``optimize``, rounds of corner cutting after that
            (:func:`~bpfps.planner.optimize.cut_corners`), >= 0. Default 0.
        shortcut_patience: stop the shortcuts (and the partial ones) after this many
            attempts in a row that shortened nothing, >= 1 (None: make every attempt).
            Default None.
        partial_attempts: with ``optimize``, partial shortcuts (one joint straightened
            between two points of the path; :func:`~bpfps.planner.optimize.shorten_partial`)
            tried last: an int >= 0, or ``"dof"`` (one attempt per joint of the space: each
            attempt straightens one joint). Default 0.
        lazy_resolution: lazy checking, a resolution in the space unit, > 0: the trees
            grow on sampled motions (the end state and states at most this far apart must
            be valid, :func:`~bpfps.planner.rrt.sampled_motion`), and a path joining them is
            accepted only once each of its edges is certified by ``check_motion``; an edge
            that fails is cut off with its subtree and the search goes on. Only with
            ``step_rule="fixed"``. ``"auto"``: the checker's own ``lazy_resolution`` (the
            group checkers give one where certifying a motion costs many state checks:
            meshes on bounded Coal; None elsewhere). None (default): every motion certified
            as it is added.
        balance: beyond OMPL: balanced trees, a ratio > 1: while one tree holds at least
            this many times the other's nodes, the smaller one is extended on every
            iteration (VAMP's rule), except for a pause of 100 iterations after 200 of its
            extensions in a row were refused. None (default): the trees take turns.

    Raises:
        OptionError: for a value outside its range (carries the value).
    """

    step_size: float = 10.0
    max_iterations: int = 20000
    max_time_s: float = 10.0
    optimize: bool = False
    step_rule: StepRule = "fixed"
    shortcut_attempts: int = 0
    corner_rounds: int = 0
    shortcut_patience: int | None = None
    partial_attempts: int | Literal["dof"] = 0
    lazy_resolution: float | Literal["auto"] | None = None
    balance: float | None = None

    def __post_init__(self) -> None:
        _check_count("shortcut_attempts", self.shortcut_attempts)
        _check_count("corner_rounds", self.corner_rounds)
        _check_partial(self.partial_attempts)
        _check_balance(self.balance)
        if self.shortcut_patience is not None:
            _check_count("shortcut_patience", self.shortcut_patience, 1)
        _check_positive("step_size", self.step_size)
        _check_caps(self.max_iterations, self.max_time_s)
        _check_bool("optimize", self.optimize)
        _check_choice("step_rule", self.step_rule, ("fixed", "certified"))
        _check_lazy(self.lazy_resolution, self.step_rule)


@dataclass(frozen=True)
class BPFPSOptions:
    """BPFPS-RRT: a bidirectional base plus the paper's four switchable parts A-D.

    Base (paper §4.1.1, the ablation's "RRT-Connect"): two trees, alternating, one extension
    per iteration; after each extension the new node joins the nearest node of the other
    tree when within ``connect_distance`` and the joining segment is free.

    Every extension draws one γ ~ U(0, 1) and uses it for both A and B, as Algorithm 2 does.
    The "goal" of a tree is the other tree's root (the start for the goal tree).

    Attributes:
        step_size: base step δ, space unit (mm / rad), > 0. Default 10.0.
        goal_bias: part A, high-probability goal bias: the sample is the tree's goal when
            γ < ``goal_probability``, else uniform. Default True.
        goal_probability: Pa, in [0, 1]; only used when ``goal_bias``. Default 0.2
            (chosen by the sweep in docs/planners.md).
        angle_selection: part B: θ = angle(Qrand - Qnear, Qgoal - Qnear); step
            S = δ(2 - γ) when θ <= π/2, S = δγ otherwise. Off: S = δ. Default True.
        potential_field: part C: Qnew = Qnear + S·kg·unit(Qgoal - Qnear)
            + S·kr·unit(Qrand - Qnear), the step capped at ``|Qgoal - Qnear|``. Off: a plain step
            of S toward the sample. Default True.
        optimize: part D, greedy path optimisation (eqs. 18-22) inside the timed run.
            Default True.
        attraction_gain: kg, >= 0. Default 1.5.
        random_gain: kr (the paper's "repulsive" term toward the sample), >= 0. Default 1.0.
        repulsion_gain: k_rep >= 0, beyond the paper: adds S·k_rep·w·repulsion(Qnear) to the
            field step, w = max(0, 1 - clearance/repulsion_distance). 0 disables it (and its
            clearance/repulsion queries). Default 0.0.
        repulsion_distance: distance of influence of the obstacle repulsion, space unit,
            > 0. Default 20.0.
        completeness: how the planner stays probabilistically complete when C is on:
            ``"fallback"`` -- when the field step is refused (collides or leaves the
            bounds), take a plain step of δ toward the sample instead (one more motion
            check); ``"uniform"`` -- field step only for goal samples, plain step of S toward
            uniform samples; ``"none"`` -- the paper as printed (not complete: every field
            step stays within asin(kr/kg) of the goal direction). Default ``"fallback"``.
        connect_distance: joining distance for ``connect="nearest"``, space unit; None
            means ``step_size``.
        max_iterations: cap on extensions, >= 1. Default 20000.
        max_time_s: cap on wall time, seconds, > 0. Default 10.0.
        step_rule: ``"fixed"`` (the paper) or ``"certified"`` (see :data:`StepRule`).
            Default "fixed".
        connect: ``"nearest"`` (the paper) or ``"greedy"`` (see :data:`Connect`).
            Default "nearest".
        stall_iterations: beyond the paper: when the gap between the trees has not
            shrunk for this many iterations, the heuristics (A, B, C, repulsion) are faded
            out and the planner takes uniform RRT-Connect extensions for
            ``fallback_iterations`` iterations, then tries them again. 0: never. Default 0.
        fallback_iterations: length of such a fallback, iterations, >= 1. Default 50.
        node_failures: beyond the paper: a node from which this many goal or field steps
            failed takes only uniform, plain steps from then on. 0: never. Default 0.
        repulsion_fade: the repulsion fades linearly to zero within this distance of the
            tree's goal (the goal may lie close to obstacles), space unit, >= 0; 0: no
            fade. Default 0.0.
        adaptive_step: beyond the paper: each node keeps a step factor that halves (down
            to ``min_step_fraction``) when an extension from it is refused; a new node
            starts at 1. A stuck tree (the other one holds over 100 nodes and 5× as many)
            takes its node's factor on half of its extensions, and CONNECT takes it once
            the trees hold over 30 nodes together, so a tree at the mouth of a narrow
            passage also tries short steps. Default False.
        min_step_fraction: the smallest factor of ``adaptive_step``, in (0, 1]. Default 0.1.
        shortcut_attempts: with ``optimize`` (part D), random shortcuts tried after the
            greedy pass (:func:`~bpfps.planner.optimize.shorten_shortcut`), >= 0.
            Default 0 (the paper's D).
        corner_rounds: with ``optimize``, rounds of corner cutting after that
            (:func:`~bpfps.planner.optimize.cut_corners`), >= 0. Default 0.
        shortcut_patience: stop the shortcuts (and the partial ones) after this many
            attempts in a row that shortened nothing, >= 1 (None: make every attempt).
            Default None.
        partial_attempts: with ``optimize``, partial shortcuts (one joint straightened
            between two points of the path; :func:`~bpfps.planner.optimize.shorten_partial`)
            tried last: an int >= 0, or ``"dof"`` (one attempt per joint of the space: each
            attempt straightens one joint). Default 0.
        lazy_resolution: lazy checking, a resolution in the space unit, > 0: the trees
            grow on sampled motions (the end state and states at most this far apart must
            be valid, :func:`~bpfps.planner.rrt.sampled_motion`), and a path joining them is
            accepted only once each of its edges is certified by ``check_motion``; an edge
            that fails is cut off with its subtree and the search goes on. Only with
            ``step_rule="fixed"``. ``"auto"``: the checker's own ``lazy_resolution`` (the
            group checkers give one where certifying a motion costs many state checks:
            meshes on bounded Coal; None elsewhere). None (default): every motion certified
            as it is added.
        balance: beyond the paper: balanced trees, a ratio > 1: while one tree holds at
            least this many times the other's nodes, the smaller one is extended on every
            iteration (VAMP's rule), except for a pause of 100 iterations after 200 of its
            extensions in a row were refused. None (default, the paper): the trees take
            turns.

    Raises:
        OptionError: for a value outside its range (carries the value).
    """

    step_size: float = 10.0
    goal_bias: bool = True
    goal_probability: float = 0.2
    angle_selection: bool = True
    potential_field: bool = True
    optimize: bool = True
    attraction_gain: float = 1.5
    random_gain: float = 1.0
    repulsion_gain: float = 0.0
    repulsion_distance: float = 20.0
    completeness: Completeness = "fallback"
    connect_distance: float | None = None
    max_iterations: int = 20000
    max_time_s: float = 10.0
    step_rule: StepRule = "fixed"
    connect: Connect = "nearest"
    stall_iterations: int = 0
    fallback_iterations: int = 50
    node_failures: int = 0
    repulsion_fade: float = 0.0
    adaptive_step: bool = False
    min_step_fraction: float = 0.1
    shortcut_attempts: int = 0
    corner_rounds: int = 0
    shortcut_patience: int | None = None
    partial_attempts: int | Literal["dof"] = 0
    lazy_resolution: float | Literal["auto"] | None = None
    balance: float | None = None

    def __post_init__(self) -> None:
        _check_count("shortcut_attempts", self.shortcut_attempts)
        _check_count("corner_rounds", self.corner_rounds)
        _check_partial(self.partial_attempts)
        _check_balance(self.balance)
        if self.shortcut_patience is not None:
            _check_count("shortcut_patience", self.shortcut_patience, 1)
        _check_positive("step_size", self.step_size)
        _check_choice("step_rule", self.step_rule, ("fixed", "certified"))
        _check_choice("connect", self.connect, ("nearest", "greedy"))
        _check_count("stall_iterations", self.stall_iterations)
        _check_count("fallback_iterations", self.fallback_iterations, 1)
        _check_count("node_failures", self.node_failures)
        _check_nonnegative("repulsion_fade", self.repulsion_fade)
        _check_bool("adaptive_step", self.adaptive_step)
        _check_probability("min_step_fraction", self.min_step_fraction)
        if self.min_step_fraction <= 0.0:
            raise OptionError("min_step_fraction", self.min_step_fraction, "a share in (0, 1]")
        for name in ("goal_bias", "angle_selection", "potential_field", "optimize"):
            _check_bool(name, getattr(self, name))
        _check_probability("goal_probability", self.goal_probability)
        _check_nonnegative("attraction_gain", self.attraction_gain)
        _check_nonnegative("random_gain", self.random_gain)
        if self.attraction_gain + self.random_gain <= 0:
            raise OptionError(
                "attraction_gain + random_gain",
                self.attraction_gain + self.random_gain,
                "> 0 (the field step would be zero)",
            )
        _check_nonnegative("repulsion_gain", self.repulsion_gain)
        _check_positive("repulsion_distance", self.repulsion_distance)
        if self.completeness not in ("fallback", "uniform", "none"):
            raise OptionError("completeness", self.completeness, "'fallback', 'uniform', 'none'")
        _check_connect(self.connect_distance)
        _check_caps(self.max_iterations, self.max_time_s)
        _check_lazy(self.lazy_resolution, self.step_rule)


PlannerOptions = GRRTOptions | VTRRTOptions | GBIRRTOptions | RRTConnectOptions | BPFPSOptions
"""Any planner's options; :func:`bpfps.planner.plan` dispatches on the type."""


def ablation_options(base: BPFPSOptions | None = None) -> dict[str, BPFPSOptions]:
    """The paper's Table 4 ablation as five option sets of one BPFPS-RRT implementation.

    Args:
        base: options whose other fields (step, gains, caps, Pa, completeness) are kept;
            default ``BPFPSOptions()``.

    Returns:
        ``{"RRT-Connect (paper base)": ..., "A": ..., "A+B": ..., "A+B+C": ...,
        "A+B+C+D": ...}`` in that order; the last is BPFPS-RRT.
    """
    b = base if base is not None else BPFPSOptions()
    flags = {
        "RRT-Connect (paper base)": (False, False, False, False),
        "A": (True, False, False, False),
        "A+B": (True, True, False, False),
        "A+B+C": (True, True, True, False),
        "A+B+C+D": (True, True, True, True),
    }
    return {
        name: replace(b, goal_bias=a, angle_selection=bb, potential_field=c, optimize=d)
        for name, (a, bb, c, d) in flags.items()
    }


def describe(options: PlannerOptions) -> dict[str, object]:
    """Options as a plain dict (for JSON records)."""
    return {f.name: getattr(options, f.name) for f in fields(options)}
