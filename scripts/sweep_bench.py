"""The swept certificate against the march on a scenario's own segments:
``python scripts/sweep_bench.py SCENARIO [--problems 10] [--plans 30]``.

Records the segments the shortening certifies on ``--problems`` plans (their stages run in
plain Python on the checker, each certification recorded) and the segments the search's
extensions check (``kernel.motion_from`` in the Python loop, steered as it steers them),
then certifies each set with the swept certificate (``kernel.sweep_certify``) and with the
march (``march.certify`` compiled on the kernel), the extensions as ``extend_segment``
checks them (the far end's contact check first), interleaved in compiled loops in one process:
the verdicts, the queries, and the medians of five timed passes. With ``--plans N``, whole
``plan_arm`` calls at the defaults too (problem p with seed p, the two certificates in turn
in one process): the march forced by giving one moving sphere a half length of 1e-300 m,
so that ``kernel.sweeps`` is False (a staged plan's one-arm checkers keep the sweep).
"""

from __future__ import annotations

import argparse
import math
import time
from dataclasses import replace

import numba as nb
import numpy as np
from kernel_parts import record, segments

from bpfps.collision import kernel as K
from bpfps.jointspace import default_options, plan_arm
from bpfps.planner import optimize as stages
from bpfps.scenario import load_scenario


def shortening_segments(name: str, problems: int) -> tuple[np.ndarray, np.ndarray]:
    """Every segment the shortening stages certify on the raw paths of ``problems`` plans
    (whole configurations)."""
    scenario = load_scenario(name)
    group = scenario.group
    count = len(scenario.problems)
    starts, ends = [], []
    for seed in range(problems):
        start, goal, fixed = scenario.endpoints(group, seed % count if count else None)
        options = replace(default_options(joints=start.size), optimize=False)
        raw = plan_arm(scenario.scene, group, start, goal, options, seed, fixed).result.raw_path
        checker = scenario.scene.checker(group, fixed=fixed)
        backend = checker.backend
        original = backend.certify

        def spy(a, b, *rest, original=original):
            starts.append(a.copy())
            ends.append(b.copy())
            return original(a, b, *rest)

        backend.certify = spy
        try:
            ctx = stages.motions(checker)
            pts = stages.greedy(ctx, stages._points(raw), False, np.inf)
            pts = stages.corners(ctx, pts, 1, np.array(stages.CORNER_FRACTIONS), np.inf)
            draws = np.random.default_rng(seed).random(
                (raw.shape[1], 3 * stages.PARTIAL_CANDIDATES)
            )
            stages.greedy(ctx, stages.partials(ctx, pts, draws, 0, np.inf), False, np.inf)
        finally:
            del backend.certify
    return np.array(starts), np.array(ends)


@nb.njit
def _certify_all(geo, a, b, probes, swept, far_first, out):  # pragma: no cover - compiled
    """Each segment certified; ``out[i]`` = (free, queries). Returns the queries in all.
    ``far_first``: as ``kernel.extend_segment`` checks an extension, the far end's contact
    check first (one query), the certificate only where it finds none."""
    total = 0
    nothing = np.empty(0, dtype=np.bool_)
    for i in range(a.shape[0]):
        ctx = K.segment_context(geo, a[i], b[i])
        if far_first and K._segment_probe(ctx, 1.0, nothing):
            out[i, 0], out[i, 1] = 0, 1
            total += 1
            continue
        if swept:  # as kernel.certify_segment calls it: the middle checked first
            middle = 1 if probes[i] > 1 else 0
            if middle and K._segment_probe(ctx, 0.5, nothing):
                free, used = False, 0
            else:
                free, used, _ = K.sweep_certify(ctx, 1e-4, 500 - middle, probes[i])
            used += middle
        else:
            free, used, _ = K._certify(ctx, geo.cls.shape[0], 1e-4, 500, probes[i], 2)
        used += far_first
        out[i, 0], out[i, 1] = free, used
        total += used
    return total


def whole_plans(name: str, n: int) -> None:
    """Median ``plan_arm`` times of ``n`` problems with each certificate, interleaved."""
    scenario = load_scenario(name)
    group, count = scenario.group, len(scenario.problems)
    fixed = scenario.endpoints(group, 0 if count else None)[2]
    checker = scenario.scene.checker(group, fixed=fixed)
    swept = checker.backend.geo
    bd = swept.bd.copy()
    bd[int(np.flatnonzero(bd[:, 0] >= 0)[0]), 9] = 1e-300
    geos = {"swept": swept, "marched": swept._replace(bd=bd)}
    options = default_options(joints=checker.group.size)
    times: dict[str, list[float]] = {k: [] for k in geos}
    lengths: dict[str, list[float]] = {k: [] for k in geos}
    for p in range(-1, n):  # -1: a warm-up plan of each
        start, goal, fixed = scenario.endpoints(group, p % count if count else None)
        for label in geos if p % 2 == 0 else reversed(geos):
            checker.backend.geo = geos[label]
            plan = plan_arm(scenario.scene, group, start, goal, options, max(p, 0), fixed)
            if p >= 0:
                times[label].append(plan.wall_time_s * 1e3)
                lengths[label].append(plan.result.path_length if plan.result.success else np.nan)
    checker.backend.geo = swept
    for label in geos:
        print(
            f"plan_arm, {label}: median {np.median(times[label]):.2f} ms, "
            f"{np.sum(np.isfinite(lengths[label]))}/{n} solved, "
            f"path {np.nanmedian(lengths[label]):.2f} rad"
        )


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("scenario")
    ap.add_argument("--problems", type=int, default=10)
    ap.add_argument("--plans", type=int, default=0)
    args = ap.parse_args()
    scenario = load_scenario(args.scenario)
    geo = scenario.scene.checker(scenario.group).backend.geo
    sets = {"shortening": shortening_segments(args.scenario, args.problems)}
    _, calls = record(args.scenario, min(args.problems, 5))
    sets["search"] = segments(calls)
    print(f"{args.scenario}: robot of spheres {K.sweeps(geo)}")
    print("| segments | n | free, swept / marched | queries | time |")
    print("|---|---|---|---|---|")
    for label, (a, b) in sets.items():
        probes = np.array(
            [math.ceil(np.linalg.norm(e - s) / 0.4) for s, e in zip(a, b, strict=True)],
            dtype=np.int64,
        )
        out = np.zeros((2, a.shape[0], 2), dtype=np.int64)
        times = np.zeros((2, 5))
        far_first = label == "search"  # as the extensions are checked
        for which in (0, 1):  # compiled first
            _certify_all(geo, a[:1], b[:1], probes[:1], which == 0, far_first, out[which, :1])
        for rep in range(5):
            for which in (0, 1) if rep % 2 == 0 else (1, 0):
                t = time.perf_counter()
                _certify_all(geo, a, b, probes, which == 0, far_first, out[which])
                times[which, rep] = time.perf_counter() - t
        t_s, t_m = np.median(times, axis=1)
        print(
            f"| {label} | {a.shape[0]} | {out[0, :, 0].sum()} / {out[1, :, 0].sum()} | "
            f"{out[0, :, 1].sum()} / {out[1, :, 1].sum()} | {t_s * 1e3:.1f} / {t_m * 1e3:.1f} ms "
            f"({t_s / t_m:.2f}) |"
        )
    if args.plans:
        whole_plans(args.scenario, args.plans)


if __name__ == "__main__":
    main()
