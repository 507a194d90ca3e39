"""The certified march: conservative advancement along a segment, written once.

A segment is parameterised by s ∈ [0, 1]. Its checked pairs fall into C classes (one pair
per class in the compiled kernel; "external" and "internal" with Coal). A query at s gives
each class its clearance d and a *proven radius* r: the distance of that class cannot fall
to zero for ``|s' − s| < r``. With a constant bound ``rate`` on how fast the distance changes
(metres per unit of s, from the reach bounds of :mod:`bpfps.collision.pairs` and, in
space-time, from how fast the other arm moves), r = d / rate; the kernel also uses the
lever arms of the current configuration, which prove more (see
:mod:`bpfps.collision.kernel`). :func:`certify` marches every class from both ends until its proven
intervals meet; :func:`advance` marches forward only and reports how far it got (OMPL's
``checkMotion`` with the last valid state). Neither accepts anything it has not proven:
a clearance at or below ``least``, or one that is not a number, ends the march (refused:
it fails closed), and so does ``max_queries``.

The geometry comes in through a context ``ctx`` and two functions of this module, so that
one source serves both back-ends:

* :func:`query` ``(ctx, s, mask, d, r)`` writes the clearance (m) and the proven radius
  (in s) of every class ``c`` with ``mask[c]`` at parameter s into ``d[c]`` and ``r[c]``;
* :func:`probe` ``(ctx, s, mask)`` is True when the configuration at s is in collision
  (distance within the margin for some pair): such a configuration proves the segment is
  not free. ``mask`` holds the classes not yet proven free over the whole segment: a probe
  may look at those alone (the others cannot be in contact anywhere on it), or at all.

In plain Python they call the context's own ``query``/``probe`` methods (the Coal back-end).
The kernel (:mod:`bpfps.collision.kernel`) overloads them for its tuple contexts and
compiles :func:`certify` and :func:`advance` with numba, so the same march runs in
compiled code. Only constructs numba compiles are used here.
"""

from __future__ import annotations

import math
import warnings

import numpy as np

with warnings.catch_warnings():
    warnings.simplefilter("ignore")
    from numba.extending import register_jitable


#: A class is measured again once the front is within this share of the radius it last
#: proved of its own proof's end (see :func:`certify`).
DUE = 0.5


def query(ctx, s, mask, d, r):
    """Clearance and proven radius of every masked class at s (plain Python: ``ctx.query``)."""
    ctx.query(s, mask, d, r)


def probe(ctx, s, mask):
    """True when the configuration at s is in collision (plain Python: ``ctx.probe``, which
    looks at every class)."""
    return ctx.probe(s)


@register_jitable
def certify(ctx, n_cls, least, max_queries, probe_count, first_level):
    """Prove the whole segment s ∈ [0, 1] free, or refuse.

    Args:
        ctx: the geometry (see the module docstring).
        n_cls: the number of classes C.
        least: the smallest clearance (m) accepted as progress.
        max_queries: query budget; the segment is refused when it runs out.
        probe_count: the number of coarse collision probes run when the segment is long
            compared with what its ends prove (0: none), the caller's included.
        first_level: the coarse probes are at odd multiples of 1/level, level 2, 4, 8, ...
            from this one on: 2 (the middle first), or 4 when the caller has checked the
            middle for contact itself (it counts as one of the ``probe_count``).

    Returns:
        (free, queries used, s_valid): ``s_valid`` is the largest s the march queried from
        the low end with every clearance above ``least`` -- the state there is valid and the
        motion up to it proven free (0.0 when the march never advanced from s = 0).
    """
    lo = np.zeros(n_cls)
    hi = np.ones(n_cls)
    d = np.empty(n_cls)
    r = np.empty(n_cls)
    mask = np.ones(n_cls, dtype=np.bool_)
    s_valid = 0.0
    # the end first: most refused extensions end inside an obstacle
    query(ctx, 1.0, mask, d, r)
    used = 1
    # [0, lo[c]) and (hi[c], 1] are proven for class c (open: the bound is strict)
    open_classes = 0
    for c in range(n_cls):
        if not d[c] > least:  # within reach of contact, or not a number
            return False, used, s_valid
        hi[c] = 1.0 - r[c]
        mask[c] = hi[c] >= 0.0  # proven intervals are open: (hi, 1] must cover 0
        open_classes += mask[c]
    if open_classes == 0:
        return True, used, 1.0
    query(ctx, 0.0, mask, d, r)
    used += 1
    open_classes = 0
    r_lo = math.inf
    r_hi = math.inf
    for c in range(n_cls):
        if mask[c]:
            if not d[c] > least:  # within reach of contact, or not a number
                return False, used, s_valid
            lo[c] = r[c]
            r_lo = min(r_lo, lo[c])
            r_hi = min(r_hi, 1.0 - hi[c])
            mask[c] = lo[c] <= hi[c]
            open_classes += mask[c]
    if open_classes == 0:
        return True, used, 1.0
    front_lo, front_hi = _fronts(lo, hi, mask)
    # a long way to prove: look for a configuration in collision at coarse points first
    if probe_count > 1 and (front_hi - front_lo) > 8.0 * min(r_lo, r_hi):
        level = first_level
        tried = first_level // 2 - 1  # the probes of the levels before, the caller's
        while tried < probe_count - 1 and level <= 4 * probe_count:
            for k in range(1, level, 2):
                t = k / level
                if front_lo < t < front_hi:
                    tried += 1
                    used += 1
                    if probe(ctx, t, mask):
                        return False, used, s_valid
            level *= 2
    # march from both ends in turn; when the proven radius shrinks fast, the segment is
    # heading for contact: test the extrapolated contact point once. A query measures only
    # the classes that are *due* on its side: those whose proof ends within DUE of their
    # last proven radius ahead of s (the front's own class always is). The others are
    # proven at s already, and measuring them again would move their proof on by little.
    r_last_lo = lo.copy()  # the radius each class last proved from below (lo[c] = s + r)
    r_last_hi = 1.0 - hi  # ... and from above
    due = np.zeros(n_cls, dtype=np.bool_)
    prev_s = np.array([0.0, 1.0])
    prev_r = np.array([r_lo, r_hi])
    low_side = True
    while True:
        if used >= max_queries:
            return False, used, s_valid
        front_lo, front_hi = _fronts(lo, hi, mask)
        s = front_lo if low_side else front_hi
        for c in range(n_cls):
            if low_side:
                due[c] = mask[c] and lo[c] - s <= DUE * r_last_lo[c]
            else:
                due[c] = mask[c] and s - hi[c] <= DUE * r_last_hi[c]
        query(ctx, s, due, d, r)
        used += 1
        radius = math.inf
        open_classes = 0
        for c in range(n_cls):
            if due[c]:
                if not d[c] > least:  # within reach of contact, or not a number
                    return False, used, s_valid
                radius = min(radius, r[c])
                if low_side:
                    lo[c] = max(lo[c], s + r[c])
                    r_last_lo[c] = r[c]
                else:
                    hi[c] = min(hi[c], s - r[c])
                    r_last_hi[c] = r[c]
                mask[c] = lo[c] <= hi[c]
            open_classes += mask[c]
        if open_classes == 0:
            return True, used, 1.0
        if low_side:
            s_valid = s
        side = 0 if low_side else 1
        if radius < 0.5 * prev_r[side]:
            gap = abs(s - prev_s[side]) * radius / (prev_r[side] - radius)
            t = s + gap if low_side else s - gap
            front_lo, front_hi = _fronts(lo, hi, mask)
            if front_lo < t < front_hi:
                used += 1
                if probe(ctx, t, mask):
                    return False, used, s_valid
        prev_s[side] = s
        prev_r[side] = radius
        low_side = not low_side


@register_jitable
def _fronts(lo, hi, mask):
    """The lowest proven-from-below and highest proven-from-above points of open classes."""
    front_lo = math.inf
    front_hi = -math.inf
    for c in range(lo.shape[0]):
        if mask[c]:
            front_lo = min(front_lo, lo[c])
            front_hi = max(front_hi, hi[c])
    return front_lo, front_hi


def advance(ctx, n_cls, least, max_queries, probe_count, max_steps, min_radius):
    """Prove as much of the motion from s = 0 toward s = 1 as the certificate allows.

    First the whole segment is certified (:func:`certify`): when that succeeds the answer is
    1.0; when it fails after marching from the low end, the answer is the last valid state
    it reached from there. When it failed before (the far end is in collision), a forward
    march from s = 0 takes over: each step queries the state at s and jumps to s + (proven
    radius); it stops after ``max_steps`` queries, when the radius falls below
    ``min_radius`` (heading for contact), or at a clearance at or below ``least``, and
    returns the last queried s whose clearance exceeds ``least`` (0.0 if none).

    Returns:
        (s reached, queries used).
    """
    free, used, s_valid = certify(ctx, n_cls, least, max_queries, probe_count, 2)
    if free:
        return 1.0, used
    if s_valid > 0.0:
        return s_valid, used
    d = np.empty(n_cls)
    r = np.empty(n_cls)
    mask = np.ones(n_cls, dtype=np.bool_)
    s = 0.0
    last_valid = 0.0
    for _step in range(max_steps):
        query(ctx, s, mask, d, r)
        used += 1
        radius = math.inf
        for c in range(n_cls):
            if not d[c] > least:  # within reach of contact, or not a number
                return last_valid, used
            radius = min(radius, r[c])
        last_valid = s
        if s + radius > 1.0:
            return 1.0, used
        if radius < min_radius:
            return s, used
        s += radius
    return last_valid, used
