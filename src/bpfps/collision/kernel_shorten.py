"""The path-shortening stages of :mod:`bpfps.planner.optimize`, compiled on the kernel.

On the paper's problem a plan finds its path in about 1 ms and then spends as long again
shortening it: hundreds of certified motion checks. Here the stages run in one compiled
call: :func:`bpfps.planner.optimize.shorten_stages`, the one source of the stages, compiled
with its context's functions overloaded for :class:`Shortening` (the kernel's certified
check, :func:`bpfps.collision.kernel.certify_segment`, called directly). The draws are the
caller's, so the path is the plain-Python stages' on the same checker (tested).

The deadline is a ``time.perf_counter`` value, and the clock is read from compiled code
(``clock_gettime(CLOCK_MONOTONIC)``, perf_counter's own clock on Linux, about 30 ns) before
every check, as in Python; what is left when it passes is kept as it is (every segment of
it already checked).
"""

from __future__ import annotations

import math
import time
import warnings
from typing import NamedTuple

import numpy as np

from bpfps import jit  # noqa: F401  (numba's cache folder, chosen before any decoration)
from bpfps.collision.kernel import WORLD_COLUMNS, certify_segment, context_of, is_free
from bpfps.planner.optimize import certified, free, inherits, norm, now, shorten_stages, valid

with warnings.catch_warnings():
    warnings.simplefilter("ignore")
    import numba as nb
    from llvmlite import ir
    from numba import types
    from numba.core import cgutils
    from numba.extending import intrinsic, overload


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


class Shortening(NamedTuple):
    """The kernel's context of the stages: the geometry and the certificate's settings,
    the queries used so far (``used[0]``), and how a path's points sit in the kernel's
    configurations: ``columns`` (the group's configuration columns; empty when the points
    are whole configurations) and two scratch configurations holding the other joints'
    values; the scratch of a state check (``rot``, ``pos``, ``world``)."""

    geo: object
    least: float
    max_queries: int
    probe_resolution: float
    used: np.ndarray
    columns: np.ndarray
    full_a: np.ndarray
    full_b: np.ndarray
    rot: np.ndarray
    pos: np.ndarray
    world: np.ndarray


@nb.njit(cache=True)
def _free(ctx, a, b):  # pragma: no cover - compiled
    """Certified check of a → b (probes every ``probe_resolution``; the points placed in
    whole configurations where ``ctx.columns`` says so); adds its queries to
    ``ctx.used[0]``."""
    length2 = 0.0
    for k in range(a.shape[0]):
        length2 += (b[k] - a[k]) ** 2
    length = math.sqrt(length2)
    probes = int(math.ceil(length / ctx.probe_resolution)) if length > 0.0 else 0  # noqa: RUF046
    columns = ctx.columns
    if columns.shape[0] > 0:
        for k in range(columns.shape[0]):
            ctx.full_a[columns[k]] = a[k]
            ctx.full_b[columns[k]] = b[k]
        free, n = certify_segment(
            ctx.geo, ctx.full_a, ctx.full_b, ctx.least, ctx.max_queries, probes
        )
    else:
        free, n = certify_segment(ctx.geo, a, b, ctx.least, ctx.max_queries, probes)
    ctx.used[0] += n
    return free


@overload(free, jit_options={"cache": True})
def _free_overload(ctx, a, b):  # pragma: no cover - compiled
    if context_of(ctx, Shortening):
        return lambda ctx, a, b: _free(ctx, a, b)
    return None


@overload(certified, jit_options={"cache": True})
def _certified_overload(ctx, a, b):  # pragma: no cover - compiled
    if context_of(ctx, Shortening):
        return lambda ctx, a, b: _free(ctx, a, b)
    return None


@nb.njit(cache=True)
def _valid(ctx, q):  # pragma: no cover - compiled
    """The kernel's state check of ``q`` (placed in a whole configuration where
    ``ctx.columns`` says so), one query; fails closed like every kernel check."""
    ctx.used[0] += 1
    columns = ctx.columns
    if columns.shape[0] > 0:
        for k in range(columns.shape[0]):
            ctx.full_a[columns[k]] = q[k]
        return is_free(ctx.geo, ctx.full_a, ctx.rot, ctx.pos, ctx.world)
    return is_free(ctx.geo, q, ctx.rot, ctx.pos, ctx.world)


@overload(valid, jit_options={"cache": True})
def _valid_overload(ctx, q):  # pragma: no cover - compiled
    if context_of(ctx, Shortening):
        return lambda ctx, q: _valid(ctx, q)
    return None


@overload(inherits, jit_options={"cache": True})
def _inherits_overload(ctx):  # pragma: no cover - compiled
    if context_of(ctx, Shortening):  # a static scene: a part of a free segment is free
        return lambda ctx: True
    return None


@overload(now, jit_options={"cache": True})
def _now_overload():  # pragma: no cover - compiled
    return lambda: _monotonic()


@overload(norm, jit_options={"cache": True})
def _norm_overload(d):  # pragma: no cover - compiled
    if not (isinstance(d, types.Array) and d.ndim == 1):
        return None

    def impl(d):
        total = 0.0
        for k in range(d.shape[0]):
            total += d[k] * d[k]
        return math.sqrt(total)

    return impl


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
    """:func:`bpfps.planner.optimize.shorten_stages` on the kernel's certificate. ``path``
    is in a group's coordinates: ``columns`` (int64) are their columns of the kernel's
    configuration and ``base`` a whole configuration with the other joints' values
    (``columns`` empty: the path's points are whole configurations).

    Returns:
        (path, queries used).
    """
    ctx = Shortening(
        geo,
        least,
        max_queries,
        probe_resolution,
        np.zeros(1, dtype=np.int64),
        columns,
        base.copy(),
        base.copy(),
        np.empty((geo.jt.shape[0], 3, 3)),
        np.empty((geo.jt.shape[0], 3)),
        np.empty((geo.bd.shape[0], WORLD_COLUMNS)),
    )
    pts = shorten_stages(ctx, path, draws, patience, corner_rounds, partial, deadline)
    return pts, ctx.used[0]
