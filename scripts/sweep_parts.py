"""Where a measure of the swept certificate goes, on the segments a scenario's shortening
certifies: ``python scripts/sweep_parts.py SCENARIO [--problems 10]``.

The segments are recorded from the shortening stages in plain Python on the kernel's
certificate (problem s with seed s, the raw paths of ``plan_arm`` at the defaults without
the shortening, each problem's own draws). Then, in compiled loops over them (medians of
five passes; compare within one run): the segment's context, and the parts of measuring
its far end one after the other (forward kinematics with the bodies placed, the clearance
of every class, the levers of their bound rows, the proven radii), then the whole
certificate (``kernel.certify_segment``) with its queries. The first run compiles the
loops (about a minute).
"""

from __future__ import annotations

import argparse
import math
import time
from dataclasses import replace

import numba as nb
import numpy as np

from bpfps.collision import kernel as K
from bpfps.jointspace import default_options, plan_arm
from bpfps.planner import optimize as stages
from bpfps.scenario import load_scenario

PARTS = ("the context", "+ kinematics, bodies placed", "+ every class's clearance", "+ levers")


def record(name: str, problems: int):
    scenario = load_scenario(name)
    group = scenario.group
    count = len(scenario.problems)
    options = default_options(joints=scenario.robot.group(group).size)
    segments = []
    checker = None
    for p in range(problems):
        start, goal, fixed = scenario.endpoints(group, p % count if count else None)
        bare = replace(options, optimize=False)
        plan = plan_arm(scenario.scene, group, start, goal, bare, p, fixed=fixed)
        checker = scenario.scene.checker(group, fixed=fixed)

        def recorded(a, b, checker=checker):
            segments.append((checker.full(a).copy(), checker.full(b).copy()))
            return checker.check_motion(a, b)

        ctx = stages.Motions(recorded, recorded, checker.is_valid, True)
        raw = plan.result.raw_path
        draws = np.random.default_rng(p).random((raw.shape[1], 3 * stages.PARTIAL_CANDIDATES))
        stages.shorten_stages(ctx, stages._points(raw), np.empty((0, 4)), 0, 1, draws, np.inf)
    a = np.array([s[0] for s in segments])
    b = np.array([s[1] for s in segments])
    return checker.backend.geo, a, b


@nb.njit
def parts(geo, a, b, upto):  # pragma: no cover - compiled
    """The first ``upto`` + 1 parts of measuring each segment's far end."""
    n_cls = geo.cls.shape[0]
    mask = np.ones(n_cls, dtype=np.bool_)
    d = np.empty(n_cls)
    r = np.empty(n_cls)
    total = 0.0
    for i in range(a.shape[0]):
        ctx = K.segment_context(geo, a[i], b[i])
        if upto >= 1:
            K._placed(ctx, 1.0, ctx.world)
        if upto >= 2:
            K._clear(ctx, mask, ctx.world, d, 1e-4)
        if upto >= 3:
            K._levered(ctx, mask, ctx.world, ctx.lever)
        if upto >= 4:
            K._proven_radii(ctx, mask, ctx.lever, d, r)
            total += r[0]
    return total


@nb.njit
def certified(geo, a, b, probe_resolution):  # pragma: no cover - compiled
    queries = 0
    for i in range(a.shape[0]):
        length = 0.0
        for k in range(a.shape[1]):
            length += (b[i, k] - a[i, k]) ** 2
        probes = int(math.ceil(math.sqrt(length) / probe_resolution))  # noqa: RUF046 - numba: a float
        _free, used = K.certify_segment(geo, a[i], b[i], 1e-4, 10_000, probes)
        queries += used
    return queries


def median_us(fn, n: int) -> float:
    times = []
    for _ in range(5):
        t = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t)
    return float(np.median(times)) / n * 1e6


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("scenario")
    ap.add_argument("--problems", type=int, default=10)
    args = ap.parse_args()
    geo, a, b = record(args.scenario, args.problems)
    n = a.shape[0]
    for upto in range(len(PARTS) + 1):  # compiled here
        parts(geo, a[:2], b[:2], upto)
    certified(geo, a[:2], b[:2], 0.4)
    print(f"{args.scenario}: {n} segments, {geo.cls.shape[0]} classes, {geo.bd.shape[0]} body rows")
    before = 0.0
    for upto, name in enumerate((*PARTS, "+ proven radii")):
        us = median_us(lambda upto=upto: parts(geo, a, b, upto), n)
        print(f"  {name:30s} {us:6.2f} µs a segment ({us - before:+.2f})")
        before = us
    queries = certified(geo, a, b, 0.4)
    us = median_us(lambda: certified(geo, a, b, 0.4), n)
    print(
        f"  the certificate: {us:.2f} µs a segment, {queries / n:.2f} queries a segment, "
        f"{us * n / queries:.2f} µs a query"
    )


if __name__ == "__main__":
    main()
