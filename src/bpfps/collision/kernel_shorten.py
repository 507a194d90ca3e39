"""The path-shortening stages of :mod:`bpfps.planner.optimize`, compiled on the kernel.

On the paper's problem a plan finds its path in about 1 ms and then spends three times that
shortening it: some 130 certified motion checks, each a Python call into the kernel, inside
Python loops. Here the same stages run in one compiled call, with the kernel's certified
check (:func:`bpfps.collision.kernel.certify_segment`) called directly:

1. the greedy pass ("farthest": from each kept node, the farthest node with a free motion);
2. random shortcuts between points on two segments, from the caller's draws (the same
   ``(attempts, 4)`` uniform numbers the Python stage draws, so the generator advances the
   same way), stopping after ``patience`` idle attempts when ``patience`` >= 1;
3. the duplicate points dropped and the greedy pass again;
4. ``corner_rounds`` rounds of corner cutting (fractions 0.5, then 0.25), and the greedy
   pass;
5. partial shortcuts from the caller's ``(attempts, 3 c)`` draws (c candidates an attempt,
   each one joint straightened between two points of the path, checked best first), and
   the greedy pass.

Each stage is the Python one step for step (:mod:`bpfps.planner.optimize` documents the
rules; the tests compare the two). The deadline is a ``time.perf_counter`` value, and the
clock is read from compiled code (``clock_gettime(CLOCK_MONOTONIC)``, perf_counter's own
clock on Linux, about 30 ns) before every check, as in Python; what is left when it passes
is kept as it is (every segment of it already checked).
"""

from __future__ import annotations

import math
import time
import warnings
from typing import NamedTuple

import numpy as np

from bpfps import jit  # noqa: F401  (numba's cache folder, chosen before any decoration)
from bpfps.collision.kernel import certify_segment

with warnings.catch_warnings():
    warnings.simplefilter("ignore")
    import numba as nb
    from llvmlite import ir
    from numba import types
    from numba.core import cgutils
    from numba.extending import intrinsic


@intrinsic
def _monotonic(typingctx):  # pragma: no cover - compiled
    """``clock_gettime(CLOCK_MONOTONIC)`` in seconds, called by its symbol from compiled
    code (no object mode, so the shortening stays cacheable and a reading costs ~30 ns):
    on Linux the clock of ``time.perf_counter``, so the deadline compares with it."""

    def codegen(context, builder, signature, args):
        i64, i32, f64 = ir.IntType(64), ir.IntType(32), ir.DoubleType()
        timespec = ir.LiteralStructType([i64, i64])
        fnty = ir.FunctionType(i32, [i32, timespec.as_pointer()])
        clock = cgutils.get_or_insert_function(builder.module, fnty, "clock_gettime")
        out = cgutils.alloca_once(builder, timespec)
        builder.call(clock, [ir.Constant(i32, CLOCK_MONOTONIC), out])
        sec = builder.sitofp(builder.load(cgutils.gep_inbounds(builder, out, 0, 0)), f64)
        nsec = builder.sitofp(builder.load(cgutils.gep_inbounds(builder, out, 0, 1)), f64)
        return builder.fadd(sec, builder.fmul(nsec, ir.Constant(f64, 1e-9)))

    return types.float64(), codegen


#: ``CLOCK_MONOTONIC`` of Linux's ``<time.h>``.
CLOCK_MONOTONIC = 1
if time.get_clock_info("perf_counter").implementation != "clock_gettime(CLOCK_MONOTONIC)":
    raise ImportError(  # the deadline and the compiled clock would not compare
        "bpfps.collision.kernel_shorten needs time.perf_counter on CLOCK_MONOTONIC (Linux), "
        f"not {time.get_clock_info('perf_counter').implementation}"
    )


@nb.njit(cache=True)
def _now():  # pragma: no cover - compiled
    """``time.perf_counter()``, read in compiled code."""
    return _monotonic()


class Work(NamedTuple):
    """What every stage passes on to :func:`_free`: the queries used so far (``used[0]``),
    and how a path's points sit in the kernel's configurations: ``columns`` (the group's
    configuration columns; empty when the points are whole configurations) and two
    scratch configurations holding the other joints' values."""

    used: np.ndarray
    columns: np.ndarray
    full_a: np.ndarray
    full_b: np.ndarray


@nb.njit(cache=True)
def _free(geo, a, b, least, max_queries, probe_resolution, work):  # pragma: no cover
    """Certified check of a → b (probes every ``probe_resolution``; the points placed in
    whole configurations where ``work.columns`` says so); adds its queries to
    ``work.used[0]``."""
    length2 = 0.0
    for k in range(a.shape[0]):
        length2 += (b[k] - a[k]) ** 2
    length = math.sqrt(length2)
    probes = int(math.ceil(length / probe_resolution)) if length > 0.0 else 0  # noqa: RUF046
    columns = work.columns
    if columns.shape[0] > 0:
        for k in range(columns.shape[0]):
            work.full_a[columns[k]] = a[k]
            work.full_b[columns[k]] = b[k]
        free, n = certify_segment(geo, work.full_a, work.full_b, least, max_queries, probes)
    else:
        free, n = certify_segment(geo, a, b, least, max_queries, probes)
    work.used[0] += n
    return free


@nb.njit(cache=True)
def _greedy(geo, pts, least, max_queries, probe_resolution, deadline, work):  # pragma: no cover
    n = pts.shape[0]
    if n <= 2:
        return pts.copy()
    keep = np.empty(n, dtype=np.int64)
    keep[0] = 0
    m = 1
    i = 0
    while i < n - 1:
        if _now() > deadline:
            for k in range(i + 1, n):
                keep[m] = k
                m += 1
            break
        j = n - 1
        while j > i + 1 and not _free(
            geo, pts[i], pts[j], least, max_queries, probe_resolution, work
        ):
            j -= 1
        keep[m] = j
        m += 1
        i = j
    return pts[keep[:m]]


@nb.njit(cache=True)
def _norms(pts):  # pragma: no cover - compiled
    seg = np.empty(pts.shape[0] - 1)
    for i in range(pts.shape[0] - 1):
        s2 = 0.0
        for k in range(pts.shape[1]):
            s2 += (pts[i + 1, k] - pts[i, k]) ** 2
        seg[i] = math.sqrt(s2)
    return seg


@nb.njit(cache=True)
def _dedupe(pts):  # pragma: no cover - compiled
    keep = np.ones(pts.shape[0], dtype=np.bool_)
    for i in range(1, pts.shape[0]):
        same = True
        for k in range(pts.shape[1]):
            if pts[i, k] != pts[i - 1, k]:
                same = False
                break
        keep[i] = not same
    return pts[keep]


@nb.njit(cache=True)
def segment_at(cum, s):  # pragma: no cover - compiled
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


@nb.njit(cache=True)
def _candidate(pts, seg, cum, u_a, u_b, u_k):  # pragma: no cover - compiled
    """:func:`bpfps.planner.optimize._partial_candidate`: (gain, i, j, stretch); gain −1
    when both points lie on one segment."""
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
        s2 = 0.0
        for c in range(dim):
            s2 += (stretch[m + 1, c] - stretch[m, c]) ** 2
        new += math.sqrt(s2)
    return (s_b - s_a) - new, i, j, stretch


@nb.njit(cache=True)
def _partial(
    geo, pts, draws, patience, least, max_queries, probe_resolution, deadline, work
):  # pragma: no cover - compiled
    """:func:`bpfps.planner.optimize.partial_shortcuts`, step for step."""
    pts = _dedupe(pts)
    idle = 0
    for row in range(draws.shape[0]):
        n = pts.shape[0]
        if n < 3 or _now() > deadline or (patience >= 1 and idle >= patience):
            break
        idle += 1
        seg = _norms(pts)
        cum = np.zeros(n)
        for m in range(n - 1):
            cum[m + 1] = cum[m] + seg[m]
        count = (draws.shape[1]) // 3
        gains = np.full(count, -1.0)
        spans = np.zeros((count, 2), dtype=np.int64)
        stretches = []
        for c in range(count):
            g, i, j, stretch = _candidate(
                pts, seg, cum, draws[row, 3 * c], draws[row, 3 * c + 1], draws[row, 3 * c + 2]
            )
            gains[c] = g
            spans[c, 0], spans[c, 1] = i, j
            stretches.append(stretch)
        for _ in range(count):
            c = -1  # the best candidate left (ties: the first drawn)
            for d in range(count):
                if gains[d] > 1e-12 and (c < 0 or gains[d] > gains[c]):
                    c = d
            if c < 0:
                break
            gains[c] = -1.0
            best = stretches[c]
            free = True
            for m in range(best.shape[0] - 1):
                if not _free(geo, best[m], best[m + 1], least, max_queries, probe_resolution, work):
                    free = False
                    break
            if free:
                pts = _dedupe(
                    np.concatenate((pts[: spans[c, 0] + 1], best, pts[spans[c, 1] + 1 :]))
                )
                idle = 0
                break
    return pts


@nb.njit(cache=True)
def shorten(
    geo,
    path,
    draws,
    patience,
    corner_rounds,
    partial,
    least,
    max_queries,
    probe_resolution,
    deadline,
    columns,
    base,
):  # pragma: no cover - compiled
    """Greedy pass, shortcuts from ``draws`` (none: the greedy pass only), corner rounds,
    partial shortcuts from ``partial`` (none: no such stage). ``path`` is in a group's
    coordinates: ``columns`` (int64) are their columns of the kernel's configuration and
    ``base`` a whole configuration with the other joints' values (``columns`` empty: the
    path's points are whole configurations).

    Returns:
        (path, queries used).
    """
    work = Work(np.zeros(1, dtype=np.int64), columns, base.copy(), base.copy())
    pts = _greedy(geo, path, least, max_queries, probe_resolution, deadline, work)
    if draws.shape[0] > 0:
        seg = _norms(pts)
        idle = 0
        for row in range(draws.shape[0]):
            n = pts.shape[0]
            if n < 3 or _now() > deadline or (patience >= 1 and idle >= patience):
                break
            idle += 1
            u_i, u_j, ti, tj = draws[row, 0], draws[row, 1], draws[row, 2], draws[row, 3]
            m = n - 1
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
            new = math.sqrt(np.sum((b - a) ** 2))
            if new >= old - 1e-12:
                continue
            if _free(geo, a, b, least, max_queries, probe_resolution, work):
                pts = np.concatenate(
                    (pts[: i + 1], a.reshape(1, -1), b.reshape(1, -1), pts[j + 1 :])
                )
                seg = np.concatenate(
                    (
                        seg[:i],
                        np.array([ti * seg[i], new, (1.0 - tj) * seg[j]]),
                        seg[j + 1 :],
                    )
                )
                idle = 0
        pts = _greedy(geo, _dedupe(pts), least, max_queries, probe_resolution, deadline, work)
    if corner_rounds > 0:
        for _ in range(corner_rounds):
            i = 1
            while i < pts.shape[0] - 1:
                if _now() > deadline:
                    break
                for f in (0.5, 0.25):
                    a = pts[i] + f * (pts[i - 1] - pts[i])
                    b = pts[i] + f * (pts[i + 1] - pts[i])
                    if _free(geo, a, b, least, max_queries, probe_resolution, work):
                        pts = np.concatenate(
                            (pts[:i], a.reshape(1, -1), b.reshape(1, -1), pts[i + 1 :])
                        )
                        i += 1
                        break
                i += 1
        pts = _greedy(geo, pts, least, max_queries, probe_resolution, deadline, work)
    if partial.shape[0] > 0:
        pts = _partial(
            geo, pts, partial, patience, least, max_queries, probe_resolution, deadline, work
        )
        pts = _greedy(geo, pts, least, max_queries, probe_resolution, deadline, work)
    return pts, work.used[0]
