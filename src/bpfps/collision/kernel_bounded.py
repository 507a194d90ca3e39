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
import warnings
import weakref

import numpy as np

from bpfps.collision import kernel, march

with warnings.catch_warnings():
    warnings.simplefilter("ignore")
    import numba as nb
    from numba.extending import overload

#: Back-ends that answer exact questions for compiled code, by token.
_BACKENDS: weakref.WeakValueDictionary = weakref.WeakValueDictionary()
_TOKENS = itertools.count(1)

#: Number of entries of a bounded segment context (see :func:`_bounded_context`).
_BOUNDED_CTX = 24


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
    jt, bd, pr, margin, a, b, q, rot, pos, world = ctx[:10]
    delta, rates, owner, reach, growth, lever, terms = ctx[10:17]
    for k in range(q.shape[0]):
        q[k] = a[k] + s * (b[k] - a[k])
    kernel.forward(jt, q, rot, pos)
    kernel.place_bodies(bd, rot, pos, world)
    first = 0
    while True:  # bounding bodies within the margin: do the inner ones prove contact?
        p = kernel.pair_distances(bd, world, pr, margin, mask, d, 0.0, first, kernel.COARSE_M)
        if p < 0:
            break
        inner = _inner_clearance(pr, margin, rot, pos, ctx[22], ctx[23], p)
        if inner <= 0.0:
            d[p] = inner  # the march refuses here, whatever the other pairs measure
            return
        first = p + 1
    kernel.levers(jt, bd, reach, rot, pos, world, delta, lever)
    kernel.pair_radii(pr, delta, rates, owner, growth, lever, terms, mask, d, r)
    rows = _rows_at_most(d, mask, ctx[18])
    if rows.shape[0] > 0:
        _exact_rows(ctx, rows[np.argsort(d[rows], kind="mergesort")], d, r)


@nb.njit(cache=True, inline="always")
def _inner_clearance(pr, margin, rot, pos, inner, placed, p):  # pragma: no cover - compiled
    """Clearance of pair ``p`` on the ``inner`` bodies (inside the real ones: an upper
    bound on the real clearance; +inf where a body has none) at the joint placements
    ``rot``, ``pos``; ``placed`` is their scratch table."""
    i, k = pr[p, 0], pr[p, 1]
    kernel.place_body(inner, rot, pos, placed, i)
    kernel.place_body(inner, rot, pos, placed, k)
    return kernel.pair_distance(inner, placed, i, k) - margin


@nb.njit(cache=True)
def _exact_rows(ctx, rows, d, r):  # pragma: no cover - compiled
    """Coal's distance and its proven radius for pair ``rows``, closest bounding bodies
    first, up to the first at or below the march's least clearance: that pair refuses the
    segment whatever the others measure, and they keep their bounding clearance (a lower
    bound). The object-mode call is kept out of the inlined query (numba compiles a
    function with one differently)."""
    margin, q, rates, terms, token, least = ctx[3], ctx[6], ctx[11], ctx[16], ctx[17], ctx[21]
    with nb.objmode(exact="float64[:]"):
        exact = _exact_distances(token, q, rows, least)
    for n in range(exact.shape[0]):
        p = rows[n]
        dist = exact[n] - margin
        d[p] = dist
        r[p] = kernel.radius_of(dist, rates[p], terms[p, 0], terms[p, 1])


@nb.njit(cache=True)
def _bounded_probe(ctx, s):  # pragma: no cover - compiled
    q, a, b = ctx[6], ctx[4], ctx[5]
    for k in range(q.shape[0]):
        q[k] = a[k] + s * (b[k] - a[k])
    jt, bd, pr, margin, rot, pos, world = ctx[0], ctx[1], ctx[2], ctx[3], ctx[7], ctx[8], ctx[9]
    hit, rows = _state(jt, bd, pr, margin, q, rot, pos, world, ctx[19], ctx[20], ctx[22], ctx[23])
    return hit or (rows.shape[0] > 0 and _collides(ctx[17], q, rows))


@nb.njit(cache=True, inline="always")
def _state(
    jt, bd, pr, margin, q, rot, pos, world, everything, out, inner, placed
):  # pragma: no cover
    """At ``q``: (True, -) when inner bodies are within the margin (in collision), else
    (False, the pair rows whose bounding bodies are: Coal's collision call decides those)."""
    kernel.forward(jt, q, rot, pos)
    kernel.place_bodies(bd, rot, pos, world)
    first = 0
    while True:
        p = kernel.pair_distances(
            bd, world, pr, margin, everything, out, 0.0, first, kernel.COARSE_M
        )
        if p < 0:
            break
        if _inner_clearance(pr, margin, rot, pos, inner, placed, p) <= 0.0:
            return True, np.empty(0, dtype=np.int64)
        first = p + 1
    return False, _rows_at_most(out, everything, 0.0)


@nb.njit(cache=True)
def state_rows(
    jt, bd, pr, margin, q, rot, pos, world, everything, out, inner, placed
):  # pragma: no cover
    """The bounded back-end's state check, compiled: (in collision by the inner bodies,
    the pair rows left for Coal's collision call)."""
    return _state(jt, bd, pr, margin, q, rot, pos, world, everything, out, inner, placed)


@nb.njit(cache=True)
def _collides(token, q, rows):  # pragma: no cover - compiled
    """Coal's collision call on pair ``rows`` (object mode, out of the inlined probe)."""
    with nb.objmode(hit="boolean"):
        hit = _exact_collides(token, q, rows)
    return hit


@overload(march.query, jit_options={"cache": True})
def _query_overload(ctx, s, mask, d, r):  # pragma: no cover - compiled
    if len(ctx) == _BOUNDED_CTX:
        return lambda ctx, s, mask, d, r: _bounded_query(ctx, s, mask, d, r)
    return None


@overload(march.probe, jit_options={"cache": True})
def _probe_overload(ctx, s):  # pragma: no cover - compiled
    if len(ctx) == _BOUNDED_CTX:
        return lambda ctx, s: _bounded_probe(ctx, s)
    return None


@nb.njit(cache=True)
def _bounded_context(
    jt, bd, pr, coef, owner, reach, margin, a, b, token, exact_below, least, inner
):  # pragma: no cover
    base = kernel._segment_context(jt, bd, pr, coef, owner, reach, margin, a, b)
    everything = np.ones(pr.shape[0], dtype=np.bool_)
    out = np.empty(pr.shape[0])
    placed = np.empty((inner.shape[0], 6))
    return (*base, token, exact_below, everything, out, least, inner, placed)


@nb.njit(cache=True)
def certify_bounded(
    jt,
    bd,
    pr,
    coef,
    owner,
    reach,
    margin,
    a,
    b,
    least,
    max_queries,
    probe_count,
    token,
    below,
    inner,
):  # pragma: no cover
    """:func:`bpfps.collision.march.certify` of a → b on bounding bodies, Coal near contact."""
    ctx = _bounded_context(jt, bd, pr, coef, owner, reach, margin, a, b, token, below, least, inner)
    free, used, _ = kernel._certify(ctx, pr.shape[0], least, max_queries, probe_count)
    return free, used


@nb.njit(cache=True)
def advance_bounded(
    jt,
    bd,
    pr,
    coef,
    owner,
    reach,
    margin,
    a,
    b,
    least,
    max_queries,
    probe_count,
    max_steps,
    min_radius,
    token,
    below,
    inner,
):  # pragma: no cover
    """:func:`bpfps.collision.march.advance` along a → b on bounding bodies, Coal near
    contact."""
    ctx = _bounded_context(jt, bd, pr, coef, owner, reach, margin, a, b, token, below, least, inner)
    return kernel._advance(ctx, pr.shape[0], least, max_queries, probe_count, max_steps, min_radius)
