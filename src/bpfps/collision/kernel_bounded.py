"""The certified march on *bounding* bodies, compiled, with Coal for the pairs near contact.

The bounded Coal back-end (:class:`bpfps.collision.backends.BoundedCoalBackend`) gives the
kernel a bounding body for every real one (a capsule, or a box for a fixed body, that
contains it). This module runs :func:`bpfps.collision.march.certify` and
:func:`~bpfps.collision.march.advance` compiled on those bodies, one class per pair as the
kernel does, and asks Coal (from compiled code, through numba's object mode) only for the
pairs whose bounding clearance falls below ``exact_below``:

* a query computes every masked pair's bounding clearance — a lower bound on the real
  clearance of separated bodies — and its proven radius from the lever arms of the bounding
  bodies (every real point lies inside them, so their lever arms bound the real ones; the
  growth terms use the real bodies' reach); pairs below ``exact_below`` get Coal's distance
  and the radius for it;
* a probe is free when every bounding clearance is positive, else Coal's collision call on
  the pairs that are not decides.

A refusal (a clearance at or below the march's ``least``, which is far below
``exact_below``) is therefore always on Coal's own distance, and the state checks are
exactly Coal's. Coal is reached through a registry of back-ends by token: compiled code
carries an integer, the Python callbacks look the back-end up.
"""

from __future__ import annotations

import itertools
import math
import warnings
import weakref
from typing import NamedTuple

import numpy as np

from bpfps import jit  # noqa: F401  (numba's cache folder, chosen before any decoration)
from bpfps.collision import kernel, march

with warnings.catch_warnings():
    warnings.simplefilter("ignore")
    import numba as nb
    from numba.extending import overload

#: Back-ends that answer exact questions for compiled code, by token.
_BACKENDS: weakref.WeakValueDictionary = weakref.WeakValueDictionary()
_TOKENS = itertools.count(1)


class Bounded(NamedTuple):
    """The march's context of a straight motion on bounding bodies: the kernel's
    :class:`~bpfps.collision.kernel.Segment` (one class per pair) and what reaches Coal."""

    seg: kernel.Segment
    token: int
    exact_below: float
    out: np.ndarray
    least: float
    inner: np.ndarray
    placed: np.ndarray
    hulls: tuple


def register(backend) -> int:
    """A token by which compiled code reaches ``backend`` (held weakly)."""
    token = next(_TOKENS)
    _BACKENDS[token] = backend
    return token


def _exact_distances(token: int, q: np.ndarray, rows: np.ndarray, stop: float) -> np.ndarray:
    """Coal's distances (m, without the margin) of pair rows ``rows`` at ``q``, in order,
    up to the first whose clearance is at most ``stop`` (a prefix of ``rows``)."""
    return _BACKENDS[token].exact_distances(q, rows, stop)


def _exact_collides(token: int, q: np.ndarray, rows: np.ndarray) -> bool:
    """Coal's collision call (the margin as security margin) on pair rows ``rows`` at q."""
    return _BACKENDS[token].exact_collides(q, rows)


@nb.njit(cache=True)
def _rows_at_most(values, mask, limit):  # pragma: no cover - compiled
    """Indices p with ``mask[p]`` and ``values[p] <= limit``."""
    count = 0
    for p in range(values.shape[0]):
        if mask[p] and values[p] <= limit:
            count += 1
    rows = np.empty(count, dtype=np.int64)
    count = 0
    for p in range(values.shape[0]):
        if mask[p] and values[p] <= limit:
            rows[count] = p
            count += 1
    return rows


@nb.njit(cache=True)
def _bounded_query(ctx, s, mask, d, r):  # pragma: no cover - compiled
    # the kernel's query on the bounding bodies, then Coal for the pairs near contact
    seg = ctx.seg
    geo, a, b, q, rot, pos, world = seg.geo, seg.a, seg.b, seg.q, seg.rot, seg.pos, seg.world
    bd, pr, margin = geo.bd, geo.pr, geo.margin
    for k in range(q.shape[0]):
        q[k] = a[k] + s * (b[k] - a[k])
    kernel.forward(geo.jt, q, rot, pos)
    kernel.place_bodies(bd, rot, pos, world)
    if _inner_contact(bd, world, pr, margin, mask, d, rot, pos, ctx.inner, ctx.placed) >= 0:
        return  # d holds the contact's inner clearance: the march refuses here
    kernel.ensure_bounds(geo, seg.delta, seg.rates, seg.growth, seg.ready)
    n = kernel.needed_rows(pr, mask, seg.seen, seg.rows)
    kernel.levers(geo.jt, bd, geo.reach, rot, pos, world, seg.delta, seg.lever, seg.rows, n)
    below = ctx.exact_below
    _, rows = _face_rows(
        _rows_at_most(d, mask, below), bd, pr, rot, pos, ctx.hulls, margin, d, below
    )
    kernel.pair_radii(
        pr, seg.delta, seg.rates, geo.owner, seg.growth, seg.lever, seg.terms, mask, d, r
    )
    if rows.shape[0] > 0:
        _exact_rows(ctx, rows[np.argsort(d[rows], kind="mergesort")], d, r)


@nb.njit(cache=True, inline="always")
def _inner_contact(bd, world, pr, margin, mask, out, rot, pos, inner, placed):  # pragma: no cover
    """Every masked pair's bounding clearance into ``out`` (bodies placed in ``world``), up
    to the first pair whose bounding bodies are within the margin and whose inner bodies
    are too: its row, with its inner clearance (<= 0) in ``out`` and the pairs after it
    left unmeasured; −1 when there is none."""
    first = 0
    while True:
        p = kernel.pair_distances(bd, world, pr, margin, mask, out, 0.0, first, kernel.COARSE_M)
        if p < 0:
            return -1
        inner_clearance = _inner_clearance(pr, margin, rot, pos, inner, placed, p)
        if inner_clearance <= 0.0:
            out[p] = inner_clearance
            return p
        first = p + 1


@nb.njit(cache=True, inline="always")
def _face_rows(rows, bd, pr, rot, pos, hulls, margin, out, limit):  # pragma: no cover
    """``rows`` (clearances in ``out``) after the hull bounds of those that are a hull near
    a box (:func:`_face_gap`): an exact one replaces the row's clearance and leaves the
    rows, a lower bound raises it and the row leaves once it is above ``limit``. Returns
    (whether an exact one is within the margin, the rows left for Coal; ``rows`` is
    reused)."""
    points, span, face = hulls
    contact = False
    keep = 0
    for n in range(rows.shape[0]):
        p = rows[n]
        if face[p] != 0:
            gap, exact = _face_gap(bd, pr, rot, pos, points, span, face, p)
            if exact:  # the distance itself: no Coal call
                out[p] = gap - margin
                contact = contact or out[p] <= 0.0
                continue
            out[p] = max(out[p], gap - margin)
            if out[p] > limit:
                continue
        rows[keep] = p
        keep += 1
    return contact, rows[:keep]


@nb.njit(cache=True, inline="always")
def _face_gap(bd, pr, rot, pos, points, span, face, p):  # pragma: no cover - compiled
    """A lower bound on the distance of pair ``p``, a moving body given by points whose
    hull contains it and a fixed box: the distance from the box to the points' bounding
    box in the box's own frame; and whether it is the distance itself.

    It is when the points clear the box along one axis only and the point nearest that
    face lies over the face (within the box's extent along the other two axes): that
    point, a point of the body (``span[i, 2]``: the points are the body's own vertices),
    is then that far from the box. So a hull resting on a board or the table gets its
    exact distance. ``face[p]`` is 1 when the pair's first body has the points, 2 when
    its second does."""
    i, k = (pr[p, 0], pr[p, 1]) if face[p] == 1 else (pr[p, 1], pr[p, 0])
    j = int(bd[i, 0])
    gap = 0.0
    clear_axis = -1
    clear_count = 0
    nearest = -1
    for axis in range(3):  # box axis in the world: column ``axis`` of its rotation
        ux, uy, uz = bd[k, 9 + axis], bd[k, 12 + axis], bd[k, 15 + axis]
        # the axis in the joint frame, and the joint origin's coordinate along it
        mx = rot[j, 0, 0] * ux + rot[j, 1, 0] * uy + rot[j, 2, 0] * uz
        my = rot[j, 0, 1] * ux + rot[j, 1, 1] * uy + rot[j, 2, 1] * uz
        mz = rot[j, 0, 2] * ux + rot[j, 1, 2] * uy + rot[j, 2, 2] * uz
        t = (pos[j, 0] - bd[k, 3]) * ux + (pos[j, 1] - bd[k, 4]) * uy + (pos[j, 2] - bd[k, 5]) * uz
        low, high = math.inf, -math.inf
        v_low = v_high = -1
        for v in range(span[i, 0], span[i, 1]):
            x = mx * points[v, 0] + my * points[v, 1] + mz * points[v, 2]
            if x < low:
                low, v_low = x, v
            if x > high:
                high, v_high = x, v
        half = bd[k, 6 + axis]
        above, below = low + t - half, -half - (high + t)
        if above > 0.0 or below > 0.0:
            clear_count += 1
            clear_axis = axis
            nearest = v_low if above > 0.0 else v_high
            out = max(above, below)
            gap += out * out
    gap = kernel.finite_distance(math.sqrt(gap))
    if clear_count != 1 or span[i, 2] == 0:
        return gap, False
    # is the nearest point over the face: within the box along the other two axes?
    x, y, z = points[nearest, 0], points[nearest, 1], points[nearest, 2]
    wx = pos[j, 0] + rot[j, 0, 0] * x + rot[j, 0, 1] * y + rot[j, 0, 2] * z - bd[k, 3]
    wy = pos[j, 1] + rot[j, 1, 0] * x + rot[j, 1, 1] * y + rot[j, 1, 2] * z - bd[k, 4]
    wz = pos[j, 2] + rot[j, 2, 0] * x + rot[j, 2, 1] * y + rot[j, 2, 2] * z - bd[k, 5]
    for axis in range(3):
        if axis != clear_axis:
            local = bd[k, 9 + axis] * wx + bd[k, 12 + axis] * wy + bd[k, 15 + axis] * wz
            if abs(local) > bd[k, 6 + axis]:
                return gap, False
    return gap, True


@nb.njit(cache=True, inline="always")
def _inner_clearance(pr, margin, rot, pos, inner, placed, p):  # pragma: no cover - compiled
    """Clearance of pair ``p`` on the ``inner`` bodies (inside the real ones: an upper
    bound on the real clearance; +inf where a body has none) at the joint placements
    ``rot``, ``pos``; ``placed`` is their scratch table."""
    i, k = pr[p, 0], pr[p, 1]
    if inner[i, 2] == -math.inf or inner[k, 2] == -math.inf:
        return math.inf  # a body without an inner body proves nothing
    kernel.place_body(inner, rot, pos, placed, i)
    kernel.place_body(inner, rot, pos, placed, k)
    clearance = kernel.body_distance(inner, placed, i, k) - margin
    return clearance if clearance == clearance else -math.inf  # not a number: contact


@nb.njit(cache=True)
def _exact_rows(ctx, rows, d, r):  # pragma: no cover - compiled
    """Coal's distance and its proven radius for pair ``rows``, closest bounding bodies
    first, up to the first at or below the march's least clearance: that pair refuses the
    segment whatever the others measure, and they keep their bounding clearance (a lower
    bound). The object-mode call is kept out of the inlined query (numba compiles a
    function with one differently)."""
    seg = ctx.seg
    margin, q, rates, terms, token, least = (
        seg.geo.margin,
        seg.q,
        seg.rates,
        seg.terms,
        ctx.token,
        ctx.least,
    )
    with nb.objmode(exact="float64[:]"):
        exact = _exact_distances(token, q, rows, least)
    for n in range(exact.shape[0]):
        p = rows[n]
        dist = exact[n] - margin
        d[p] = dist
        r[p] = kernel.radius_of(dist, rates[p], terms[p, 0], terms[p, 1])


@nb.njit(cache=True)
def _bounded_probe(ctx, s, mask):  # pragma: no cover - compiled
    # the pairs of ``mask`` alone: the others are proven free over the whole segment
    seg = ctx.seg
    q, a, b = seg.q, seg.a, seg.b
    for k in range(q.shape[0]):
        q[k] = a[k] + s * (b[k] - a[k])
    geo = seg.geo
    hit, rows = _state(
        geo.jt,
        geo.bd,
        geo.pr,
        geo.margin,
        q,
        seg.rot,
        seg.pos,
        seg.world,
        mask,
        ctx.out,
        ctx.inner,
        ctx.placed,
        ctx.hulls,
    )
    return hit or (rows.shape[0] > 0 and _collides(ctx.token, q, rows))


@nb.njit(cache=True, inline="always")
def _state(
    jt, bd, pr, margin, q, rot, pos, world, everything, out, inner, placed, hulls
):  # pragma: no cover
    """At ``q``: (True, -) when inner bodies, or a hull's own vertex over a box face, are
    within the margin (in collision), else (False, the pair rows whose bounding bodies are
    and whose hull bound, where there is one, does not clear them: Coal's collision call
    decides those)."""
    kernel.forward(jt, q, rot, pos)
    kernel.place_bodies(bd, rot, pos, world)
    if _inner_contact(bd, world, pr, margin, everything, out, rot, pos, inner, placed) >= 0:
        return True, np.empty(0, dtype=np.int64)
    rows = _rows_at_most(out, everything, 0.0)
    return _face_rows(rows, bd, pr, rot, pos, hulls, margin, out, 0.0)


@nb.njit(cache=True)
def state_rows(
    jt, bd, pr, margin, q, rot, pos, world, everything, out, inner, placed, hulls
):  # pragma: no cover
    """The bounded back-end's state check, compiled: (in collision by the inner bodies,
    the pair rows left for Coal's collision call)."""
    return _state(jt, bd, pr, margin, q, rot, pos, world, everything, out, inner, placed, hulls)


@nb.njit(cache=True)
def sampled_rows(
    jt, bd, pr, margin, a, b, ts, q, rot, pos, world, everything, out, inner, placed, hulls, token
):  # pragma: no cover
    """The bounded back-end's state check at ``a + t(b − a)`` for each t of ``ts`` in
    order, up to the first state in collision: (all free, states checked). A lazy
    planner's sampled motion in one call (Coal through object mode where bounding bodies
    touch, as in :func:`state_rows`)."""
    for n in range(ts.shape[0]):
        t = ts[n]
        for k in range(q.shape[0]):
            q[k] = a[k] + t * (b[k] - a[k])
        hit, rows = _state(
            jt, bd, pr, margin, q, rot, pos, world, everything, out, inner, placed, hulls
        )
        if hit or (rows.shape[0] > 0 and _collides(token, q, rows)):
            return False, n + 1
    return True, ts.shape[0]


@nb.njit(cache=True)
def _collides(token, q, rows):  # pragma: no cover - compiled
    """Coal's collision call on pair ``rows`` (object mode, out of the inlined probe)."""
    with nb.objmode(hit="boolean"):
        hit = _exact_collides(token, q, rows)
    return hit


@overload(march.query, jit_options={"cache": True})
def _query_overload(ctx, s, mask, d, r):  # pragma: no cover - compiled
    if kernel.context_of(ctx, Bounded):
        return lambda ctx, s, mask, d, r: _bounded_query(ctx, s, mask, d, r)
    return None


@overload(march.probe, jit_options={"cache": True})
def _probe_overload(ctx, s, mask):  # pragma: no cover - compiled
    if kernel.context_of(ctx, Bounded):
        return lambda ctx, s, mask: _bounded_probe(ctx, s, mask)
    return None


@nb.njit(cache=True)
def _bounded_context(geo, a, b, token, exact_below, least, inner, hulls):  # pragma: no cover
    n = geo.pr.shape[0]
    return Bounded(
        kernel.segment_context(geo, a, b),
        token,
        exact_below,
        np.empty(n),
        least,
        inner,
        np.empty((inner.shape[0], kernel.WORLD_COLUMNS)),
        hulls,
    )


@nb.njit(cache=True)
def certify_bounded(
    geo, a, b, least, max_queries, probe_count, token, below, inner, hulls
):  # pragma: no cover
    """:func:`bpfps.collision.march.certify` of a → b on bounding bodies, Coal near contact
    (``geo`` has one class per pair)."""
    ctx = _bounded_context(geo, a, b, token, below, least, inner, hulls)
    free, used, _ = kernel._certify(ctx, geo.pr.shape[0], least, max_queries, probe_count, 2)
    return free, used


@nb.njit(cache=True)
def advance_bounded(
    geo, a, b, least, max_queries, probe_count, max_steps, min_radius, token, below, inner, hulls
):  # pragma: no cover
    """:func:`bpfps.collision.march.advance` along a → b on bounding bodies, Coal near
    contact (``geo`` has one class per pair)."""
    ctx = _bounded_context(geo, a, b, token, below, least, inner, hulls)
    n = geo.pr.shape[0]
    return kernel._advance(ctx, n, least, max_queries, probe_count, max_steps, min_radius)
