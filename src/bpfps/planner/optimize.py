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
"""

from __future__ import annotations

import bisect
import math
import time
from typing import Literal

import numpy as np

from bpfps.errors import OptionError
from bpfps.planner.core import RngLike, ValidityChecker, make_rng
from bpfps.planner.options import _check_count
from bpfps.planner.sampled import screened

GreedyRule = Literal["farthest", "forward"]

#: Candidates drawn per partial-shortcut attempt, checked best first (most shortening)
#: until one is free; swept in docs/planners.md (1, 4 or 8, checking the best 1, 2, 4 or all).
PARTIAL_CANDIDATES = 8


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

    Returns:
        A new array of waypoints, start and goal kept; never longer than ``path``
        (triangle inequality), with every new segment checked free.

    Raises:
        OptionError: if ``rule`` is unknown or ``path`` is not 2-D.
    """
    pts = np.asarray(path, dtype=np.float64)
    if pts.ndim != 2:
        raise OptionError("path", pts.shape, "an array of shape (n, dim)")
    n = pts.shape[0]
    if n <= 2:
        return pts.copy()
    if rule not in ("farthest", "forward"):
        raise OptionError("rule", rule, "'farthest' or 'forward'")
    check = screened(checker)
    keep = [0]
    i = 0
    while i < n - 1:
        if time.perf_counter() > deadline:
            keep.extend(range(i + 1, n))
            break
        if rule == "farthest":
            j = n - 1
            while j > i + 1 and not check(pts[i], pts[j]):
                j -= 1
        else:
            j = i + 1
            while j + 1 < n and check(pts[i], pts[j + 1]):
                j += 1
        keep.append(j)
        i = j
    return pts[keep]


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
    gen = make_rng(rng)
    inherit = checker.capabilities.subsegments_inherit
    pts = shorten_greedy(path, checker, deadline=deadline)
    check = screened(checker)
    draws = gen.random((attempts, 4)).tolist()
    seg = np.linalg.norm(np.diff(pts, axis=0), axis=1).tolist()
    idle = 0
    for u_i, u_j, ti, tj in draws:
        n = pts.shape[0]
        if n < 3 or time.perf_counter() > deadline or (patience is not None and idle >= patience):
            break
        idle += 1
        m = n - 1  # segments; two different ones, uniformly
        i = min(int(u_i * m), m - 1)
        j = min(int(u_j * (m - 1)), m - 2)
        if j >= i:
            j += 1
        if i > j:
            i, j = j, i
        a = pts[i] + ti * (pts[i + 1] - pts[i])
        b = pts[j] + tj * (pts[j + 1] - pts[j])
        old = (1.0 - ti) * seg[i] + tj * seg[j] + sum(seg[i + 1 : j])
        ab = b - a
        new = math.sqrt(float(ab @ ab))
        if new >= old - 1e-12:
            continue
        if check(a, b) and (
            inherit or (checker.check_motion(pts[i], a) and checker.check_motion(b, pts[j + 1]))
        ):
            pts = np.concatenate([pts[: i + 1], a[None], b[None], pts[j + 1 :]])
            seg = [*seg[:i], ti * seg[i], new, (1.0 - tj) * seg[j], *seg[j + 1 :]]
            idle = 0
    return shorten_greedy(_dedupe(pts), checker, deadline=deadline)


def _dedupe(pts: np.ndarray) -> np.ndarray:
    """Drop duplicate consecutive points (a shortcut at a segment's end)."""
    keep = np.ones(pts.shape[0], dtype=bool)
    keep[1:] = np.any(np.diff(pts, axis=0) != 0.0, axis=1)
    return pts[keep]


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
    best first, until one has every new segment free; that one replaces its stretch (near
    obstacles the best one is often blocked, and the next often is not). Deterministic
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
    return shorten_greedy(
        partial_shortcuts(path, checker, draws, deadline, patience), checker, deadline=deadline
    )


def partial_shortcuts(
    path: np.ndarray,
    checker: ValidityChecker,
    draws: np.ndarray,
    deadline: float = math.inf,
    patience: int | None = None,
) -> np.ndarray:
    """The attempts of :func:`shorten_partial` from given ``draws`` ((attempts, 3 c)
    uniforms: c candidates an attempt), duplicate points dropped, without the final greedy
    pass (the compiled twin's reference)."""
    pts = _dedupe(np.asarray(path, dtype=np.float64))
    inherit = checker.capabilities.subsegments_inherit
    check = screened(checker)
    idle = 0
    for row in np.asarray(draws, dtype=np.float64).tolist():
        n = pts.shape[0]
        if n < 3 or time.perf_counter() > deadline or (patience is not None and idle >= patience):
            break
        idle += 1
        seg = [_norm(d) for d in np.diff(pts, axis=0)]
        cum = [0.0]
        for s in seg:
            cum.append(cum[-1] + s)
        cands = [_partial_candidate(pts, seg, cum, *row[c : c + 3]) for c in range(0, len(row), 3)]
        # the candidates that shorten, best first (ties: the first drawn); the first free wins
        for _, i, j, stretch in sorted(
            (c for c in cands if c is not None and c[0] > 1e-12), key=lambda c: -c[0]
        ):
            if all(check(stretch[m], stretch[m + 1]) for m in range(stretch.shape[0] - 1)) and (
                inherit
                or (
                    checker.check_motion(pts[i], stretch[0])
                    and checker.check_motion(stretch[-1], pts[j + 1])
                )
            ):
                pts = _dedupe(np.concatenate([pts[: i + 1], stretch, pts[j + 1 :]]))
                idle = 0
                break
    return pts


def _norm(d: np.ndarray) -> float:
    """The Euclidean norm summed in order, as the compiled twin sums it (a BLAS dot product
    may sum in another order, and round differently)."""
    total = 0.0
    for x in d.tolist():
        total += x * x
    return math.sqrt(total)


def _partial_candidate(
    pts: np.ndarray, seg: list[float], cum: list[float], u_a: float, u_b: float, u_k: float
) -> tuple[float, int, int, np.ndarray] | None:
    """(gain, i, j, stretch) of one partial shortcut: the points at arc lengths u_a L and
    u_b L (on segments i <= j) and joint k = ⌊u_k dim⌋ straightened between them; None
    when both lie on one segment (nothing to straighten)."""
    s_a, s_b = u_a * cum[-1], u_b * cum[-1]
    if s_a > s_b:
        s_a, s_b = s_b, s_a
    i, j = _segment_at(cum, s_a), _segment_at(cum, s_b)
    if i == j:
        return None
    k = min(int(u_k * pts.shape[1]), pts.shape[1] - 1)
    a = pts[i] + ((s_a - cum[i]) / seg[i]) * (pts[i + 1] - pts[i])
    b = pts[j] + ((s_b - cum[j]) / seg[j]) * (pts[j + 1] - pts[j])
    stretch = np.concatenate([a[None], pts[i + 1 : j + 1], b[None]])
    for m in range(1, stretch.shape[0] - 1):
        stretch[m, k] = a[k] + ((cum[i + m] - s_a) / (s_b - s_a)) * (b[k] - a[k])
    new = 0.0
    for m in range(stretch.shape[0] - 1):
        d = stretch[m + 1] - stretch[m]
        new += _norm(d)
    return (s_b - s_a) - new, i, j, stretch


def _segment_at(cum: list[float], s: float) -> int:
    """The segment holding arc length ``s`` (the last one for the path's end)."""
    i = bisect.bisect_right(cum, s) - 1
    return min(max(i, 0), len(cum) - 2)


def cut_corners(
    path: np.ndarray,
    checker: ValidityChecker,
    rounds: int = 2,
    deadline: float = math.inf,
    fractions: tuple[float, ...] = (0.5, 0.25),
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
    pts = [p for p in np.asarray(path, dtype=np.float64)]
    inherit = checker.capabilities.subsegments_inherit
    check = screened(checker)
    for _ in range(rounds):
        i = 1
        while i < len(pts) - 1:
            if time.perf_counter() > deadline:
                break
            for f in fractions:
                a = pts[i] + f * (pts[i - 1] - pts[i])
                b = pts[i] + f * (pts[i + 1] - pts[i])
                if check(a, b) and (
                    inherit
                    or (checker.check_motion(pts[i - 1], a) and checker.check_motion(b, pts[i + 1]))
                ):
                    pts[i : i + 1] = [a, b]
                    i += 1
                    break
            i += 1
    return shorten_greedy(np.array(pts), checker, deadline=deadline)
