"""Path shortening stages, usable after any planner (each takes the motion checker).

:func:`shorten_greedy` is the paper's part D (§4.1.3, eqs. 18-22): from the start, jump to
the farthest path node that is directly reachable without collision, and repeat from there
until the goal. It only removes waypoints, so the result's nodes are a subsequence of the
input's. :func:`shorten_shortcut` is a stronger, randomised stage (OMPL-style shortcuts
between points *on* segments), followed by the greedy pass; :func:`cut_corners` then
replaces each corner by a chord between its two segments where that chord is free, and
:func:`shorten_partial` straightens one joint at a time between two points of the path
(Geraerts and Overmars' partial shortcut), which finds shortcuts where every full one is
blocked: near obstacles, a full shortcut moves all joints off the path at once.

Every input path is assumed valid segment by segment (it comes from a planner that checked
its edges); every segment a stage adds is checked with ``checker.check_motion`` (on a lazy
checker first screened by sampled states, :func:`bpfps.planner.sampled.screened`: the same
decisions, cheaper refusals). A part of a
free segment is free in a static space; a checker for which that does not hold (space-time:
a shorter edge is a different motion in time) says so in its capabilities
(``Capabilities.subsegments_inherit`` False),
and the stages then check the parts they keep too.

The stages are written once, over five functions of a *context* (:func:`free`,
:func:`certified`, :func:`valid`, :func:`inherits`, :func:`now`), as
:mod:`bpfps.collision.march` is: in plain Python the context is a :class:`Motions` (a
checker's own methods), and
:mod:`bpfps.collision.kernel_shorten` overloads them for the kernel's context and compiles
the same source (:func:`shorten_stages`) into one call. Only constructs numba compiles are
used in the stages; :func:`norm` sums in order in both, so both give the same path.
"""

from __future__ import annotations

import math
import time
import warnings
from collections.abc import Callable
from typing import Literal, NamedTuple

import numpy as np

from bpfps.errors import OptionError
from bpfps.planner.core import RngLike, ValidityChecker, make_rng
from bpfps.planner.options import _check_count
from bpfps.planner.sampled import screened

with warnings.catch_warnings():
    warnings.simplefilter("ignore")
    from numba.extending import register_jitable

GreedyRule = Literal["farthest", "forward"]

#: Candidates drawn per partial-shortcut attempt, checked best first (most shortening)
#: until one is free; swept in docs/planners.md (1, 4 or 8, checking the best 1, 2, 4 or all).
PARTIAL_CANDIDATES = 8

#: Where a corner's chord starts and ends, as fractions of its two segments, tried in order.
CORNER_FRACTIONS = (0.5, 0.25)


class Motions(NamedTuple):
    """The plain-Python context of the stages: a checker's motion checks.

    Attributes:
        free: ``free(a, b)``, the check of a new segment (``check_motion``, screened by
            sampled states where the checker is lazy: :func:`bpfps.planner.sampled.screened`).
        certified: ``certified(a, b)``, the checker's ``check_motion`` itself.
        valid: ``valid(q)``, the checker's ``is_valid``.
        inherit: ``Capabilities.subsegments_inherit`` (False: the parts kept are checked too).
    """

    free: Callable[[np.ndarray, np.ndarray], bool]
    certified: Callable[[np.ndarray, np.ndarray], bool]
    valid: Callable[[np.ndarray], bool]
    inherit: bool


def motions(checker: ValidityChecker) -> Motions:
    """The :class:`Motions` of ``checker``."""
    return Motions(
        screened(checker),
        checker.check_motion,
        checker.is_valid,
        checker.capabilities.subsegments_inherit,
    )


# --------------------------------------------------------------------------------------
# What a context supplies (plain Python here; :mod:`bpfps.collision.kernel_shorten`
# overloads each for the kernel's context in compiled code)


def free(ctx, a, b):
    """True when the new segment a → b is free (plain Python: ``ctx.free``)."""
    return ctx.free(a, b)


def certified(ctx, a, b):
    """True when a → b is certified free (plain Python: ``ctx.certified``)."""
    return ctx.certified(a, b)


def valid(ctx, q):
    """True when the state ``q`` is valid (plain Python: ``ctx.valid``): a motion through an
    invalid state is not free, so a stage may look at a candidate's new states first."""
    return ctx.valid(q)


def inherits(ctx):
    """True when a part of a free segment is free (plain Python: ``ctx.inherit``)."""
    return ctx.inherit


def now():
    """``time.perf_counter()`` (the compiled overload reads the same clock)."""
    return time.perf_counter()


def norm(d):
    """The Euclidean norm of a 1-D array summed in order (the compiled overload sums in the
    same order; a BLAS dot product may not, and round differently)."""
    total = 0.0
    for x in d.tolist():
        total += x * x
    return math.sqrt(total)


# --------------------------------------------------------------------------------------
# The stages, written once


@register_jitable
def greedy(ctx, pts, forward, deadline):
    """The greedy pass over the waypoints ``pts`` (n, dim): from the start, jump to the
    farthest node with a free segment (``forward``: walk on while the segment stays free);
    past ``deadline`` the rest is kept as it is."""
    n = pts.shape[0]
    if n <= 2:
        return pts.copy()
    keep = np.empty(n, dtype=np.int64)
    keep[0] = 0
    m = 1
    i = 0
    while i < n - 1:
        if now() > deadline:
            for k in range(i + 1, n):
                keep[m] = k
                m += 1
            break
        if forward:
            j = i + 1
            while j + 1 < n and free(ctx, pts[i], pts[j + 1]):
                j += 1
        else:
            j = n - 1
            while j > i + 1 and not free(ctx, pts[i], pts[j]):
                j -= 1
        keep[m] = j
        m += 1
        i = j
    return pts[keep[:m]]


@register_jitable
def norms(pts):
    """The lengths of the segments of ``pts``."""
    seg = np.empty(pts.shape[0] - 1)
    for i in range(pts.shape[0] - 1):
        seg[i] = norm(pts[i + 1] - pts[i])
    return seg


@register_jitable
def dedupe(pts):
    """``pts`` without a point equal to the one before it (a shortcut at a segment's end)."""
    keep = np.ones(pts.shape[0], dtype=np.bool_)
    for i in range(1, pts.shape[0]):
        keep[i] = (pts[i] != pts[i - 1]).any()
    return pts[keep]


@register_jitable
def segment_at(cum, s):
    """The segment holding ``s`` of the increasing breakpoints ``cum`` (``bisect_right``
    − 1, clipped to the segments): an arc length on a path, a time among phases."""
    lo, hi = 0, cum.shape[0]
    while lo < hi:
        mid = (lo + hi) // 2
        if s < cum[mid]:
            hi = mid
        else:
            lo = mid + 1
    return min(max(lo - 1, 0), cum.shape[0] - 2)


@register_jitable
def shortcuts(ctx, pts, draws, patience, deadline):
    """The random shortcuts of :func:`shorten_shortcut` from ``draws`` ((attempts, 4)
    uniforms), stopping after ``patience`` idle attempts (< 1: never)."""
    seg = norms(pts)
    idle = 0
    for row in range(draws.shape[0]):
        n = pts.shape[0]
        if n < 3 or now() > deadline or (patience >= 1 and idle >= patience):
            break
        idle += 1
        u_i, u_j, ti, tj = draws[row, 0], draws[row, 1], draws[row, 2], draws[row, 3]
        m = n - 1  # segments; two different ones, uniformly
        i = min(int(u_i * m), m - 1)
        j = min(int(u_j * (m - 1)), m - 2)
        if j >= i:
            j += 1
        if i > j:
            i, j = j, i
        a = pts[i] + ti * (pts[i + 1] - pts[i])
        b = pts[j] + tj * (pts[j + 1] - pts[j])
        middle = 0.0
        for k in range(i + 1, j):
            middle += seg[k]
        old = (1.0 - ti) * seg[i] + tj * seg[j] + middle
        new = norm(b - a)
        if new >= old - 1e-12:
            continue
        if free(ctx, a, b) and (
            inherits(ctx) or (certified(ctx, pts[i], a) and certified(ctx, b, pts[j + 1]))
        ):
            pts = np.concatenate((pts[: i + 1], a.reshape(1, -1), b.reshape(1, -1), pts[j + 1 :]))
            seg = np.concatenate(
                (seg[:i], np.array([ti * seg[i], new, (1.0 - tj) * seg[j]]), seg[j + 1 :])
            )
            idle = 0
    return pts


@register_jitable
def corners(ctx, pts, rounds, fractions, deadline):
    """``rounds`` rounds of corner cutting (:func:`cut_corners`), then the greedy pass."""
    for _ in range(rounds):
        i = 1
        while i < pts.shape[0] - 1:
            if now() > deadline:
                break
            for f in fractions:
                a = pts[i] + f * (pts[i - 1] - pts[i])
                b = pts[i] + f * (pts[i + 1] - pts[i])
                if free(ctx, a, b) and (
                    inherits(ctx)
                    or (certified(ctx, pts[i - 1], a) and certified(ctx, b, pts[i + 1]))
                ):
                    pts = np.concatenate(
                        (pts[:i], a.reshape(1, -1), b.reshape(1, -1), pts[i + 1 :])
                    )
                    i += 1
                    break
            i += 1
    return greedy(ctx, pts, False, deadline)


@register_jitable
def partial_candidate(pts, seg, cum, u_a, u_b, u_k):
    """(gain, i, j, stretch) of one partial shortcut: the points at arc lengths u_a L and
    u_b L (on segments i <= j) and joint k = ⌊u_k dim⌋ straightened between them; gain −1
    when both lie on one segment (nothing to straighten)."""
    n, dim = pts.shape
    s_a, s_b = u_a * cum[n - 1], u_b * cum[n - 1]
    if s_a > s_b:
        s_a, s_b = s_b, s_a
    i, j = segment_at(cum, s_a), segment_at(cum, s_b)
    if i == j:
        return -1.0, i, j, np.empty((0, dim))
    k = min(int(u_k * dim), dim - 1)
    a = pts[i] + ((s_a - cum[i]) / seg[i]) * (pts[i + 1] - pts[i])
    b = pts[j] + ((s_b - cum[j]) / seg[j]) * (pts[j + 1] - pts[j])
    stretch = np.empty((j - i + 2, dim))
    stretch[0] = a
    stretch[1 : j - i + 1] = pts[i + 1 : j + 1]
    stretch[j - i + 1] = b
    for m in range(1, stretch.shape[0] - 1):
        stretch[m, k] = a[k] + ((cum[i + m] - s_a) / (s_b - s_a)) * (b[k] - a[k])
    new = 0.0
    for m in range(stretch.shape[0] - 1):
        new += norm(stretch[m + 1] - stretch[m])
    return (s_b - s_a) - new, i, j, stretch


@register_jitable
def partials(ctx, pts, draws, patience, deadline):
    """The attempts of :func:`shorten_partial` from ``draws`` ((attempts, 3 c) uniforms: c
    candidates an attempt), duplicate points dropped, without the final greedy pass."""
    pts = dedupe(pts)
    idle = 0
    count = draws.shape[1] // 3
    for row in range(draws.shape[0]):
        n = pts.shape[0]
        if n < 3 or now() > deadline or (patience >= 1 and idle >= patience):
            break
        idle += 1
        seg = norms(pts)
        cum = np.zeros(n)
        for m in range(n - 1):
            cum[m + 1] = cum[m] + seg[m]
        gains = np.full(count, -1.0)
        spans = np.zeros((count, 2), dtype=np.int64)
        stretches = []
        for c in range(count):
            g, i, j, stretch = partial_candidate(
                pts, seg, cum, draws[row, 3 * c], draws[row, 3 * c + 1], draws[row, 3 * c + 2]
            )
            gains[c] = g
            spans[c, 0], spans[c, 1] = i, j
            stretches.append(stretch)
        # the candidates that shorten, best first (ties: the first drawn); the first free wins
        for _ in range(count):
            c = -1
            for e in range(count):
                if gains[e] > 1e-12 and (c < 0 or gains[e] > gains[c]):
                    c = e
            if c < 0:
                break
            gains[c] = -1.0
            best = stretches[c]
            # its new waypoints first (a state check each, the first in contact ends it),
            # then its segments: the same decision, but most blocked candidates are refused
            # by a waypoint before any segment is certified (docs/profile.md). The waypoint
            # moved farthest off the path is looked at first: it is the likeliest in contact
            ok = True
            i, j = spans[c, 0], spans[c, 1]
            inner = best.shape[0] - 2
            moved = np.empty(inner)
            for m in range(inner):
                moved[m] = np.abs(best[m + 1] - pts[i + 1 + m]).max()
            for m in np.argsort(-moved, kind="mergesort"):
                if not valid(ctx, best[m + 1]):
                    ok = False
                    break
            if ok:
                for m in range(best.shape[0] - 1):
                    if not free(ctx, best[m], best[m + 1]):
                        ok = False
                        break
            if ok and (
                inherits(ctx)
                or (
                    certified(ctx, pts[i], best[0])
                    and certified(ctx, best[best.shape[0] - 1], pts[j + 1])
                )
            ):
                pts = dedupe(np.concatenate((pts[: i + 1], best, pts[j + 1 :])))
                idle = 0
                break
    return pts


@register_jitable
def shorten_stages(ctx, path, draws, patience, corner_rounds, partial, deadline):
    """Every stage a planner's options ask for, in order: the greedy pass; the shortcuts
    from ``draws`` ((attempts, 4); none: skipped) and the greedy pass; ``corner_rounds`` of
    corner cutting and the greedy pass; the partial shortcuts from ``partial`` ((attempts,
    3 c); none: skipped) and the greedy pass. ``patience`` < 1: every attempt is made."""
    pts = greedy(ctx, path, False, deadline)
    if draws.shape[0] > 0:
        pts = greedy(ctx, dedupe(shortcuts(ctx, pts, draws, patience, deadline)), False, deadline)
    if corner_rounds > 0:
        pts = corners(ctx, pts, corner_rounds, np.array(CORNER_FRACTIONS), deadline)
    if partial.shape[0] > 0:
        pts = greedy(ctx, partials(ctx, pts, partial, patience, deadline), False, deadline)
    return pts


# --------------------------------------------------------------------------------------
# The stages for a checker (plain Python)


def shorten_path(
    path: np.ndarray,
    checker: ValidityChecker,
    draws: np.ndarray | None,
    patience: int | None,
    corner_rounds: int,
    deadline: float = math.inf,
    partial: np.ndarray | None = None,
) -> np.ndarray:
    """:func:`shorten_stages` on ``checker``'s motion checks, with the draws given (None:
    that stage skipped; ``patience`` None: every attempt), as a checker's compiled
    ``Capabilities.shorten_path`` does them."""
    pts = _points(path)  # validated before its shape is read
    return shorten_stages(
        motions(checker),
        pts,
        np.empty((0, 4)) if draws is None else np.asarray(draws, dtype=np.float64),
        _patience(patience),
        corner_rounds,
        np.empty((0, 3 * pts.shape[1]))
        if partial is None
        else np.asarray(partial, dtype=np.float64),
        deadline,
    )


def _points(path: np.ndarray) -> np.ndarray:
    pts = np.ascontiguousarray(path, dtype=np.float64)
    if pts.ndim != 2:
        raise OptionError("path", pts.shape, "an array of shape (n, dim)")
    return pts


def _patience(patience: int | None) -> int:
    return 0 if patience is None else int(patience)


def shorten_greedy(
    path: np.ndarray,
    checker: ValidityChecker,
    rule: GreedyRule = "farthest",
    deadline: float = math.inf,
) -> np.ndarray:
    """Remove redundant waypoints greedily (the paper's eqs. 18-22).

    Args:
        path: waypoints, shape (n, dim), each segment free.
        checker: the motion checker (``check_motion`` is called for each tried jump).
        rule: ``"farthest"`` -- from the current node scan back from the goal and jump to
            the farthest node with a free segment (the SPEC's wording; never worse than
            ``"forward"`` at the first jump); ``"forward"`` -- walk forward from the current
            node while the segment stays free and keep the last free node (the paper's
            eq. 19-20 "retention point"; fewer checks on long paths). Default "farthest".
        deadline: a ``time.perf_counter()`` value past which the rest is kept as it is.

    Returns:
        A new array of waypoints, start and goal kept; never longer than ``path``
        (triangle inequality), with every new segment checked free.

    Raises:
        OptionError: if ``rule`` is unknown or ``path`` is not 2-D.
    """
    pts = _points(path)
    if pts.shape[0] <= 2:
        return pts.copy()
    if rule not in ("farthest", "forward"):
        raise OptionError("rule", rule, "'farthest' or 'forward'")
    return greedy(motions(checker), pts, rule == "forward", deadline)


def shorten_shortcut(
    path: np.ndarray,
    checker: ValidityChecker,
    rng: RngLike = None,
    attempts: int = 30,
    deadline: float = math.inf,
    patience: int | None = None,
) -> np.ndarray:
    """Greedy pass, then random shortcuts between points on two segments, then greedy again.

    Each attempt picks two different segments at random and a uniform point on each; if the
    straight motion between the points is shorter than the path between them and free, it
    replaces that stretch. Deterministic under a seed.

    Args:
        path: waypoints, shape (n, dim), each segment free.
        checker: the motion checker.
        rng: generator or seed (``numpy.random.Generator | int | None``).
        attempts: number of shortcut attempts (one motion check each), >= 0. Default 30.
        deadline: a ``time.perf_counter()`` value past which no further attempt is made.
        patience: stop after this many attempts in a row that shortened nothing (None:
            make every attempt).

    Returns:
        A path never longer than the input, every new segment checked free.

    Raises:
        OptionError: if ``attempts`` is negative.
    """
    _check_count("attempts", attempts)
    draws = make_rng(rng).random((attempts, 4))
    return shorten_path(path, checker, draws if attempts else None, patience, 0, deadline)


def shorten_partial(
    path: np.ndarray,
    checker: ValidityChecker,
    rng: RngLike = None,
    attempts: int = 5,
    deadline: float = math.inf,
    patience: int | None = None,
) -> np.ndarray:
    """Partial shortcuts (Geraerts and Overmars, 2007), then the greedy pass.

    A candidate is two points a, b on the path (uniform in arc length) and one joint k.
    Between a and b every waypoint keeps its other joints, and joint k moves linearly in the
    arc length from a[k] to b[k]; the candidate's gain is how much shorter that stretch is.
    Each attempt draws :data:`PARTIAL_CANDIDATES` candidates and checks those that shorten,
    best first, until one has every new waypoint valid and every new segment free (the
    waypoints are looked at first: most blocked candidates have one in contact); that one
    replaces its stretch (near obstacles the best one is often blocked, and the next often
    is not). Deterministic
    under a seed: the draws are one ``(attempts, 3 * PARTIAL_CANDIDATES)`` block of uniforms
    (a, b, joint per candidate), taken whether used or not.

    Args:
        path: waypoints, shape (n, dim), each segment free.
        checker: the motion checker.
        rng: generator or seed (``numpy.random.Generator | int | None``).
        attempts: number of attempts, >= 0. Default 5.
        deadline: a ``time.perf_counter()`` value past which no further attempt is made.
        patience: stop after this many attempts in a row that shortened nothing (None:
            make every attempt).

    Returns:
        A path never longer than the input, every new segment checked free.

    Raises:
        OptionError: if ``attempts`` is negative.
    """
    _check_count("attempts", attempts)
    draws = make_rng(rng).random((attempts, 3 * PARTIAL_CANDIDATES))
    ctx = motions(checker)
    pts = partials(ctx, _points(path), draws, _patience(patience), deadline)
    return greedy(ctx, pts, False, deadline)


def cut_corners(
    path: np.ndarray,
    checker: ValidityChecker,
    rounds: int = 2,
    deadline: float = math.inf,
    fractions: tuple[float, ...] = CORNER_FRACTIONS,
) -> np.ndarray:
    """Cut every corner of the path by a chord, then a greedy pass; ``rounds`` times over.

    At an interior waypoint w with neighbours u and v, the chord from w + f(u − w) to
    w + f(v − w) replaces the corner when it is free (f tried in ``fractions`` order); the
    chord is shorter than the two half-segments it replaces (triangle inequality), and both
    its ends lie on segments already checked. Deterministic.

    Raises:
        OptionError: if ``rounds`` is negative.
    """
    _check_count("rounds", rounds)
    return corners(
        motions(checker), _points(path), rounds, np.asarray(fractions, dtype=np.float64), deadline
    )
