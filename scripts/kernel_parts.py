"""Where a certified extension's time goes in the compiled kernel, on a scenario's plans:
``python scripts/kernel_parts.py SCENARIO [--problems 10]``.

The motion checks Python asks of the kernel (``kernel.motion_from``) are recorded during
``plan_arm`` calls at the defaults (problem s with seed s, after one warm-up plan), then
replayed: the cost of a call and of a certified query. Then the parts of the first query
of each recorded extension, timed in compiled loops over the steered end states: the
segment's context (its scratch arrays), forward kinematics with the bodies placed, the
class scan that ends at the first contact, the segment's rates and lever growth, and the
whole first query. Last, what the class scan does: the share of end states in contact, the
position of the first class in contact, and the classes and pair gaps a full scan refines.
Medians of three timed passes; compare within one run.
"""

from __future__ import annotations

import argparse
import math
import time

import numba as nb
import numpy as np

from bpfps.collision import kernel as K
from bpfps.jointspace import default_options, plan_arm
from bpfps.scenario import load_scenario


def record(name: str, problems: int):
    """The geometry and the recorded ``motion_from`` calls (their arguments after the
    geometry's) of ``problems`` plans, their searches in the Python loop (the compiled
    search's extensions make no call to record; the loops' paths are the same)."""
    scenario = load_scenario(name)
    group = scenario.group
    count = len(scenario.problems)
    start, goal, fixed = scenario.endpoints(group, 0 if count else None)
    checker = scenario.scene.checker(group, fixed=fixed)
    options = default_options(joints=checker.group.size)
    plan_arm(scenario.scene, group, start, goal, options, 0, fixed)
    calls = []
    original = K.motion_from

    def spy(*args):
        calls.append(tuple(a.copy() if isinstance(a, np.ndarray) else a for a in args[9:]))
        return original(*args)

    K.motion_from = spy
    try:
        for seed in range(problems):
            start, goal, fixed = scenario.endpoints(group, seed % count if count else None)
            caps = scenario.scene.checker(group, fixed=fixed).capabilities
            grow = caps.grow  # withheld: the Python loop's extensions are the ones recorded
            object.__setattr__(caps, "grow", None)
            try:
                plan_arm(scenario.scene, group, start, goal, options, seed, fixed)
            finally:
                object.__setattr__(caps, "grow", grow)
    finally:
        K.motion_from = original
    return checker.backend.geo, calls


def segments(calls) -> tuple[np.ndarray, np.ndarray]:
    """Each call's straight motion in whole configurations, steered as ``extend_segment``
    steers it (its length at most the call's)."""
    starts, ends = [], []
    for near, toward, _kind, length, *_rest, columns, base in calls:
        a, b = (near, toward) if columns.shape[0] == 0 else (base.copy(), base.copy())
        if columns.shape[0]:
            a[columns], b[columns] = near, toward
        dist = float(np.linalg.norm(b - a))
        if dist == 0.0:
            continue
        starts.append(a)
        ends.append(b if dist <= length else a + (b - a) * (length / dist))
    return np.array(starts), np.array(ends)


@nb.njit
def _contexts(geo, a, b):  # pragma: no cover - compiled
    total = 0.0
    for i in range(a.shape[0]):
        total += K.segment_context(geo, a[i], b[i]).delta[0]
    return total


@nb.njit
def _placed(geo, a, b):  # pragma: no cover - compiled
    ctx = K.segment_context(geo, a[0], b[0])
    total = 0.0
    for i in range(a.shape[0]):
        K.forward(geo.jt, b[i], ctx.rot, ctx.pos)
        K.place_bodies(geo.bd, ctx.rot, ctx.pos, ctx.world)
        total += ctx.world[0, 0]
    return total


@nb.njit
def _scans(geo, a, b):  # pragma: no cover - compiled
    """The first class in contact at each end state (-1: none)."""
    ctx = K.segment_context(geo, a[0], b[0])
    d = np.empty(geo.cls.shape[0])
    mask = np.ones(geo.cls.shape[0], dtype=np.bool_)
    hits = np.empty(a.shape[0], dtype=np.int64)
    for i in range(a.shape[0]):
        K.forward(geo.jt, b[i], ctx.rot, ctx.pos)
        K.place_bodies(geo.bd, ctx.rot, ctx.pos, ctx.world)
        hits[i] = K.class_distances(geo, ctx.world, mask, d, 0.0, 0, K.COARSE_M)
    return hits


@nb.njit
def _bounds(geo, a, b):  # pragma: no cover - compiled
    total = 0.0
    for i in range(a.shape[0]):
        ctx = K.segment_context(geo, a[i], b[i])
        K.ensure_bounds(geo, ctx.delta, ctx.rates, ctx.growth, ctx.ready)
        total += ctx.rates[0]
    return total


@nb.njit
def _first_queries(geo, a, b):  # pragma: no cover - compiled
    d = np.empty(geo.cls.shape[0])
    r = np.empty(geo.cls.shape[0])
    mask = np.ones(geo.cls.shape[0], dtype=np.bool_)
    total = 0
    for i in range(a.shape[0]):
        c = K.segment_context(geo, a[i], b[i])
        rot, pos, world, delta, rates, growth = c.rot, c.pos, c.world, c.delta, c.rates, c.growth
        ready, lever, terms, rows, seen = c.ready, c.lever, c.terms, c.rows, c.seen
        total += K._radii(
            geo,
            c.b,
            rot,
            pos,
            world,
            delta,
            rates,
            growth,
            ready,
            lever,
            terms,
            rows,
            seen,
            mask,
            d,
            r,
        )
    return total


@nb.njit
def _refined(geo, b):  # pragma: no cover - compiled
    """Per class: how often a full scan refines it (its balls within COARSE_M), and the
    pair gaps that costs."""
    ctx = K.segment_context(geo, b[0], b[0])
    cls = geo.cls
    times = np.zeros(cls.shape[0])
    gaps = np.zeros(cls.shape[0])
    for i in range(b.shape[0]):
        K.forward(geo.jt, b[i], ctx.rot, ctx.pos)
        K.place_bodies(geo.bd, ctx.rot, ctx.pos, ctx.world)
        for c in range(cls.shape[0]):
            gap = K.ball_gap(geo.bd, ctx.world, cls[c, 0], cls[c, 1]) - geo.margin
            if not gap > K.COARSE_M:
                times[c] += 1
                gaps[c] += cls[c, 3] - cls[c, 2]
    return times, gaps


def timed(fn, *args) -> float:
    """Median seconds of three passes (after one short one that compiles)."""
    fn(*(x[:4] if isinstance(x, np.ndarray) else x for x in args))
    runs = []
    for _ in range(3):
        t0 = time.perf_counter()
        fn(*args)
        runs.append(time.perf_counter() - t0)
    return float(np.median(runs))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("scenario")
    ap.add_argument("--problems", type=int, default=10)
    args = ap.parse_args()
    geo, calls = record(args.scenario, args.problems)
    sizes = geo.cls[:, 3] - geo.cls[:, 2]
    print(
        f"{args.scenario}: {geo.jt.shape[0]} joints, {geo.bd.shape[0]} body rows, "
        f"{geo.cls.shape[0]} classes, {geo.pr.shape[0]} pairs (largest class {sizes.max()})"
    )

    def replay() -> int:
        return sum(K.motion_from(*geo, *call)[1] for call in calls)

    queries = replay()
    seconds = timed(lambda _: replay(), np.zeros(4))
    print(
        f"{len(calls)} calls, {queries} queries: {seconds / len(calls) * 1e6:.1f} µs a call, "
        f"{seconds / max(queries, 1) * 1e6:.2f} µs a query"
    )
    a, b = segments(calls)
    n = a.shape[0]
    for label, fn in (
        ("segment context", _contexts),
        ("forward kinematics + bodies placed", _placed),
        ("+ class scan to the first contact", _scans),
        ("context + rates and lever growth", _bounds),
        ("a whole first query (context, scan, bounds, levers, radii)", _first_queries),
    ):
        print(f"  {label}: {timed(fn, geo, a, b) / n * 1e6:.2f} µs an extension")
    hits = _scans(geo, a, b)
    hit = hits[hits >= 0]
    print(
        f"end states in contact: {hit.size} of {n} ({hit.size / n:.0%}); first class in "
        f"contact at position {np.median(hit) if hit.size else math.nan:.0f} of "
        f"{geo.cls.shape[0]} (median)"
    )
    if hit.size:
        _, counts = np.unique(hit, return_counts=True)
        top = np.sort(counts)[::-1]
        print(f"  the 20 classes most often in contact: {top[:20].sum() / hit.size:.0%} of them")
    times, gaps = _refined(geo, b)
    worst = int(np.argmax(gaps))
    print(
        f"a full scan refines {times.sum() / n:.1f} classes, {gaps.sum() / n:.0f} pair gaps an "
        f"end state; the costliest class ({sizes[worst]} pairs) {gaps[worst] / n:.0f} of them"
    )


if __name__ == "__main__":
    main()
