"""BPFPS-RRT's two-tree search compiled on the kernel: every extension and CONNECT in one call.

On a robot of many spheres (Baxter's 14 joints among shelves) a plan makes thousands of
extensions, nine in ten refused. Replayed back to back, a refused extension costs 4 µs;
called from the Python loop it cost about 25 µs (docs/profile.md). Here the loop
of :func:`bpfps.planner.rrt._plan_bidirectional` runs in compiled code for the cases the
kernel's checkers meet at the defaults: both trees, their nearest nodes, the draws (the
planner's own ``numpy.random.Generator``, in the same batches of rows), the balance of the
trees, parts A-C, the completeness fallback, the stall fallback, the per-node failure count
and the greedy CONNECT.

With BPFPS-RRT's parts switched off and one uniform state drawn an iteration
(``Search.single_draws``) it is RRT-Connect's loop (:func:`bpfps.planner.rrt.plan_rrt_connect`)
too.

It is the Python loop's twin for those cases, draw for draw: same seed, same trees, same
path, same query count (``tests/test_grow.py`` holds the two side by side). The Python loop
keeps what compiled code cannot call (a recorder, a goal sampler, a Cartesian field, a
clearance field) and what the kernel's checkers do not need (lazy trees, a non-greedy
join); :func:`bpfps.planner.rrt._plan_bidirectional` says when the twin runs.

Every extension is the kernel's own (:func:`bpfps.collision.kernel.extend_segment`, what
:func:`~bpfps.collision.kernel.motion_from` runs for the Python loop), so every edge is
certified exactly as there.
"""

from __future__ import annotations

import ctypes
import math
import warnings
from typing import NamedTuple

import numpy as np

from bpfps import jit  # noqa: F401  (numba's cache folder, chosen before any decoration)
from bpfps.collision.kernel import extend_segment
from bpfps.collision.kernel_shorten import _monotonic
from bpfps.collision.validators import MIN_PROGRESS
from bpfps.planner._arraytree import _nearest
from bpfps.planner._compiled import bpfps_proposal, distance
from bpfps.planner.core import Search

with warnings.catch_warnings():
    warnings.simplefilter("ignore")
    import numba as nb
    from llvmlite import ir
    from numba import types
    from numba.extending import intrinsic

__all__ = ["ITERATION_CAP", "SOLVED", "TIME_CAP", "Certificate", "bit_generator", "grow", "warm_up"]

#: How :func:`grow` ended.
SOLVED, ITERATION_CAP, TIME_CAP = 0, 1, 2

_capsule_pointer = ctypes.pythonapi.PyCapsule_GetPointer
_capsule_pointer.restype = ctypes.c_void_p
_capsule_pointer.argtypes = [ctypes.py_object, ctypes.c_char_p]


def bit_generator(gen: np.random.Generator) -> int:
    """The address of ``gen``'s C bit generator (numpy's ``bitgen_t``, from its documented
    ``capsule``), which :func:`grow` draws from as ``gen.random`` does: ``next_double``
    called once a float, in order, so the stream goes on in ``gen`` after the call.

    A generator passed to compiled code is typed and unboxed by numba on every call
    (≈ 11 µs, ctypes objects made each time); an address is an integer. The caller keeps
    ``gen`` alive and holds its lock for the call (:meth:`KernelBackend.grow`).
    """
    return _capsule_pointer(gen.bit_generator.capsule, b"BitGenerator")


@intrinsic
def _next_double(typingctx, bitgen):  # pragma: no cover - compiled
    """``bitgen->next_double(bitgen->state)`` for the ``bitgen_t`` at address ``bitgen``:
    ``{void *state; next_uint64; next_uint32; double (*next_double)(void *); next_raw}``
    (numpy/random/bitgen.h), the call ``Generator.random`` makes for every float64."""

    def codegen(context, builder, signature, args):
        i8p = ir.IntType(8).as_pointer()
        fnty = ir.FunctionType(ir.DoubleType(), [i8p])
        slots = builder.inttoptr(args[0], i8p.as_pointer())  # the struct as pointer slots
        state = builder.load(slots)
        fn = builder.load(builder.gep(slots, [ir.Constant(ir.IntType(32), 3)]))
        return builder.call(builder.bitcast(fn, fnty.as_pointer()), [state])

    return types.float64(types.int64), codegen


@nb.njit(cache=True, inline="always")
def _uniforms(bitgen, rows, columns):  # pragma: no cover - compiled
    """``gen.random((rows, columns))`` of the generator at ``bitgen`` (C order)."""
    out = np.empty((rows, columns))
    for i in range(rows):
        for k in range(columns):
            out[i, k] = _next_double(bitgen)
    return out


class Certificate(NamedTuple):
    """How the checker certifies an extension (its motion validator's settings) and where a
    group's vectors sit in the kernel's configuration (``columns`` empty: whole
    configurations)."""

    fixed_valid: bool
    least: float
    max_queries: int
    probe_resolution: float
    max_steps: int
    min_radius: float
    columns: np.ndarray
    base: np.ndarray


@nb.njit(cache=True)
def _extend(geo, cert, certified, near, toward, length):  # pragma: no cover - compiled
    """One extension as :meth:`CertifiedMotionValidator.extend` makes it: (state, added,
    reached, queries) -- ``added`` False: nothing to add (``reached`` then says whether
    ``near`` already is ``toward``)."""
    if not cert.fixed_valid:
        return near, False, False, 0
    a, b = near, toward
    columns = cert.columns
    if columns.shape[0] > 0:  # a group's vectors placed in the configuration
        a = cert.base.copy()
        b = cert.base.copy()
        for k in range(columns.shape[0]):
            a[columns[k]] = near[k]
            b[columns[k]] = toward[k]
    s, used, target, whole = extend_segment(
        geo,
        a,
        b,
        length,
        certified,
        cert.least,
        cert.max_queries,
        cert.probe_resolution,
        cert.max_steps,
        cert.min_radius,
    )
    if s < 0.0:
        return near, False, True, used
    if s >= 1.0 and whole:
        return toward, True, True, used
    if s < MIN_PROGRESS:  # refused (most extensions end here)
        return near, False, False, used
    if columns.shape[0] > 0:  # the steered target taken back in the group's coordinates
        out = np.empty(columns.shape[0])
        for k in range(columns.shape[0]):
            out[k] = target[columns[k]]
        target = out
    if s >= 1.0:
        return target, True, False, used
    out = np.empty(near.shape[0])
    for k in range(near.shape[0]):
        out[k] = near[k] + (target[k] - near[k]) * s
    return out, True, False, used


@nb.njit(cache=True)
def _add(nodes, parents, fails, factor, n, side, q, parent):  # pragma: no cover - compiled
    """Append ``q`` (parent ``parent``) to tree ``side`` (no failures yet, step factor 1),
    doubling its arrays when full; its index."""
    i = n[side]
    if i == nodes[side].shape[0]:
        grown = np.empty((2 * i, nodes[side].shape[1]))
        grown[:i] = nodes[side]
        nodes[side] = grown
        up = np.empty(2 * i, dtype=np.int64)
        up[:i] = parents[side]
        parents[side] = up
        more = np.zeros(2 * i, dtype=np.int64)
        more[:i] = fails[side]
        fails[side] = more
        ones = np.ones(2 * i)
        ones[:i] = factor[side]
        factor[side] = ones
    nodes[side][i] = q
    parents[side][i] = parent
    n[side] = i + 1
    return i


@nb.njit(cache=True)
def grow(geo, cert, o, bitgen, start, goals, lower, upper, capacity):  # pragma: no cover
    """``o``: the :class:`bpfps.planner.core.Search` settings. The loop of
    :func:`bpfps.planner.rrt._plan_bidirectional` (no recorder, goal sampler, Cartesian or
    clearance field or lazy trees; greedy CONNECT): the start tree rooted at ``start``, the
    goal tree at every row of ``goals`` (all valid), uniforms drawn from the generator at
    ``bitgen`` (:func:`bit_generator`) in rows of (γ, state) as the Python loop draws them.

    Returns:
        (status, iterations, queries, j, i_b, side, start tree's nodes, parents, count,
        goal tree's nodes, parents, count): on :data:`SOLVED` the path runs through node
        ``j`` of tree ``side`` (the one that grew) and node ``i_b`` of the other.
    """
    dim = start.shape[0]
    extent = upper - lower
    nodes = [np.empty((capacity, dim)), np.empty((capacity, dim))]
    parents = [np.empty(capacity, dtype=np.int64), np.empty(capacity, dtype=np.int64)]
    fails = [np.zeros(capacity, dtype=np.int64), np.zeros(capacity, dtype=np.int64)]
    factor = [np.ones(capacity), np.ones(capacity)]  # per-node step factors (_NodeSteps)
    n = np.zeros(2, dtype=np.int64)
    _add(nodes, parents, fails, factor, n, 0, start, -1)
    for g in range(goals.shape[0]):
        _add(nodes, parents, fails, factor, n, 1, goals[g], -1)
    roots = goals.shape[0]
    no_rep = np.zeros(dim)
    # the balance (rrt._Balance), the stall fallback (rrt._Stall), the draws (rrt._Draws)
    forced, pause, refused = False, 0, 0
    best, since, left = math.inf, 0, 0
    u = np.empty((0, dim + 1))
    k_draw = o.draw_batch
    used = 0
    status = ITERATION_CAP
    it = 0
    side = 0
    while it < o.max_iterations:
        if _monotonic() > o.deadline:
            status = TIME_CAP
            break
        it += 1
        forced = False
        if o.balance > 0.0:
            if pause > 0:
                pause -= 1
            elif n[side] >= o.balance * n[1 - side]:
                forced = True
                side = 1 - side
        other = 1 - side
        forward = side == 0
        goal = nodes[1][it % roots].copy() if forward else nodes[0][0].copy()
        uniform = np.empty(dim)
        if o.single_draws:  # RRT-Connect's: one state, no γ
            row = _uniforms(bitgen, 1, dim)[0]
            gamma = 1.0
            for k in range(dim):
                uniform[k] = lower[k] + row[k] * extent[k]
        else:
            if k_draw == o.draw_batch:
                u = _uniforms(bitgen, o.draw_batch, dim + 1)
                k_draw = 0
            gamma = u[k_draw, 0]
            for k in range(dim):
                uniform[k] = lower[k] + u[k_draw, 1 + k] * extent[k]
            k_draw += 1
        heuristics = left == 0
        goal_sample = heuristics and gamma < o.goal_probability
        q_rand = goal if goal_sample else uniform
        i_near, d2 = _nearest(nodes[side], n[side], q_rand)
        if o.node_failures > 0 and heuristics and fails[side][i_near] >= o.node_failures:
            heuristics = False
            goal_sample = False
            q_rand = uniform
            i_near, d2 = _nearest(nodes[side], n[side], q_rand)
        if d2 == 0.0:
            side = other
            continue
        q_near = nodes[side][i_near].copy()
        # a stuck tree: every other extension takes its node's share of δ
        delta_a = o.delta
        if (
            o.adaptive
            and n[other] > o.stuck_min
            and n[side] * o.stuck_ratio < n[other]
            and (gamma * 1024.0) % 1.0 < o.adapt_share
        ):
            delta_a = o.delta * factor[side][i_near]
        field_step = heuristics and o.field and (goal_sample or o.field_for_uniform)
        step, _dot, _ng, proposed, _nf, usable = bpfps_proposal(
            q_near,
            q_rand,
            goal,
            d2,
            gamma,
            delta_a,
            o.angle and heuristics,
            field_step,
            o.kr,
            o.kg,
            no_rep,
            0.0,
            o.fade,
            lower,
            upper,
        )
        ok = False
        q_new = q_near
        if field_step:
            if usable:
                q_new, ok, _r, m = _extend(geo, cert, o.certified, q_near, proposed, math.inf)
                used += m
            if not ok and o.fallback:
                q_new, ok, _r, m = _extend(geo, cert, o.certified, q_near, q_rand, delta_a)
                used += m
        else:
            q_new, ok, _r, m = _extend(geo, cert, o.certified, q_near, q_rand, step)
            used += m
        if forced:
            refused = 0 if ok else refused + 1
            if refused >= o.balance_patience:
                refused, pause = 0, o.balance_pause
        if o.adaptive and not ok and not goal_sample:  # a blocked goal says nothing here
            factor[side][i_near] = max(o.min_step_fraction, factor[side][i_near] * 0.5)
        gap = -1.0  # none: no new node
        if ok:
            j = _add(nodes, parents, fails, factor, n, side, q_new, i_near)
            q_new = nodes[side][j].copy()
            i_b, _d2b = _nearest(nodes[other], n[other], q_new)
            # Kuffner's CONNECT of the other tree toward q_new (rrt._connect)
            scaled = o.adaptive and n[0] + n[1] > o.connect_adapt_nodes
            reached = False
            while True:
                length = o.delta * factor[other][i_b] if scaled else o.delta
                near_b = nodes[other][i_b].copy()
                new, added, hit, m = _extend(geo, cert, o.certified, near_b, q_new, length)
                used += m
                if not added:
                    if o.adaptive and not hit:
                        factor[other][i_b] = max(o.min_step_fraction, factor[other][i_b] * 0.5)
                    reached = hit
                    break
                i_b = _add(nodes, parents, fails, factor, n, other, new, i_b)
                if hit:
                    reached = True
                    break
                if _monotonic() > o.deadline:
                    break
            if reached:
                return (SOLVED, it, used, j, i_b, side, nodes[0], parents[0], n[0],
                        nodes[1], parents[1], n[1])  # fmt: skip
            gap = distance(nodes[other][i_b], q_new)
        elif o.node_failures > 0 and (goal_sample or field_step):
            fails[side][i_near] += 1
        # the stall fallback (rrt._Stall.update)
        if o.stall_iterations > 0:
            if left > 0:
                left -= 1
                if left == 0:
                    since = 0
                    best = math.inf
            elif gap >= 0.0 and gap < best * (1.0 - 1e-3):
                best = gap
                since = 0
            else:
                since += 1
                if since >= o.stall_iterations:
                    left = o.fallback_iterations
        side = 1 - side
    return status, it, used, -1, -1, side, nodes[0], parents[0], n[0], nodes[1], parents[1], n[1]


def warm_up(geo, nq: int) -> None:
    """Run :func:`grow` once on throwaway input (two iterations), so that numba loads it
    from its cache (or compiles it) when a checker is made, never inside a time cap."""
    q = np.zeros(nq)
    search = Search(
        *(0.5, 0.1, True, True, True, True, 1.0, 1.5, 0.0, 3, 20, 50, 2.0, 2, math.inf),
        *(False, True, 0.05, 100, 5.0, 0.5, 30, 64, 200, 100, False),
    )
    columns = np.empty(0, dtype=np.int64)
    certificate = Certificate(True, 1e-4, 4, 0.2, 2, 0.02, columns, np.empty(0))
    gen = np.random.default_rng(0)
    grow(geo, certificate, search, bit_generator(gen), q, q[None] + 0.5, q - 1.0, q + 1.0, 4)
