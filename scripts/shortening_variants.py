"""What the shortening costs and buys: ``python scripts/shortening_variants.py SCENARIO
[--group G] [--problems 30] [--partials 10,7,3] [--stages]``.

Plans each problem (seed = problem) with the defaults and with the shortening's stages
switched off one at a time (with ``--partials``: with those numbers of partial-shortcut
attempts instead), interleaved in one process (the order alternating), and prints per
variant the median time of the whole ``plan_arm`` call (ms), of the path's joint length
(rad), and the summed length of the paths both solved against the defaults'. With
``--stages``, the shortening of each problem's raw path is also run stage by stage in plain
Python on the same kernel certificate (its own draws, seeded by the problem), and the
certified queries each stage spends are printed, with how many the accepted partial
shortcuts would save under a least gain (a share of the path's length).
"""

from __future__ import annotations

import argparse
from dataclasses import replace

import numpy as np

from bpfps.jointspace import default_options, plan_arm
from bpfps.planner import optimize as stages
from bpfps.scenario import load_scenario


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("scenario")
    ap.add_argument("--group", default=None)
    ap.add_argument("--problems", type=int, default=30)
    ap.add_argument("--partials", default="", help="partial_attempts values, e.g. 10,7,3")
    ap.add_argument("--stages", action="store_true")
    args = ap.parse_args()
    scenario = load_scenario(args.scenario)
    group = args.group or scenario.group
    count = len(scenario.problems) if group == scenario.group else 0
    d = default_options(joints=scenario.robot.group(group).size)
    variants = {
        "the defaults": d,
        "partial_attempts=3": replace(d, partial_attempts=3),
        "partial_attempts=0": replace(d, partial_attempts=0),
        "corner_rounds=0": replace(d, corner_rounds=0),
        "optimize=False": replace(d, optimize=False),
    }
    if args.partials:
        variants = {"the defaults": d} | {
            f"partial_attempts={v}": replace(d, partial_attempts=int(v))
            for v in args.partials.split(",")
        }

    def endpoints(p: int):
        return scenario.endpoints(group, p % count if count else None)

    start, goal, fixed = endpoints(0)
    plan_arm(scenario.scene, group, start, goal, d, rng=10_000, fixed=fixed)  # warm-up
    times = {k: [] for k in variants}
    lengths = {k: [] for k in variants}
    for p in range(args.problems):
        start, goal, fixed = endpoints(p)
        for name in list(variants) if p % 2 == 0 else list(reversed(variants)):
            plan = plan_arm(scenario.scene, group, start, goal, variants[name], rng=p, fixed=fixed)
            times[name].append(plan.wall_time_s * 1e3)
            lengths[name].append(plan.result.path_length if plan.result.success else np.nan)
    print(f"{args.scenario}:{group}, {args.problems} problems")
    print("| variant | ms | path rad | summed length |\n|---|---|---|---|")
    base = np.array(lengths["the defaults"])
    for name in variants:
        ls = np.array(lengths[name])
        both = np.isfinite(ls) & np.isfinite(base)
        print(
            f"| {name} | {np.median(times[name]):.2f} | {np.nanmedian(ls):.2f} | "
            f"{ls[both].sum() / base[both].sum():.3f}× |"
        )
    if args.stages:
        stage_queries(scenario, group, endpoints, d, args.problems)


def stage_queries(scenario, group, endpoints, options, problems: int) -> None:
    spent = dict.fromkeys(
        ("greedy", "corners", "partial accepted", "partial refused", "greedy again"), 0
    )
    accepted = []  # (gain / length, queries) of each accepted partial shortcut
    for p in range(problems):
        start, goal, fixed = endpoints(p)
        raw = plan_arm(
            scenario.scene, group, start, goal, replace(options, optimize=False), p, fixed
        ).result.raw_path
        checker = scenario.scene.checker(group, fixed=fixed)
        ctx = stages.motions(checker)

        def timed(stage, fn, *a, checker=checker):
            q0 = checker.queries
            out = fn(*a)
            spent[stage] += checker.queries - q0
            return out

        pts = timed("greedy", stages.greedy, ctx, stages._points(raw), False, np.inf)
        corner_fractions = np.array(stages.CORNER_FRACTIONS)
        pts = timed("corners", stages.corners, ctx, pts, 1, corner_fractions, np.inf)
        pts = stages.dedupe(pts)
        candidates = stages.PARTIAL_CANDIDATES
        draws = np.random.default_rng(p).random((raw.shape[1], 3 * candidates))
        for row in draws:  # stages.partials, with the queries of each candidate counted
            if pts.shape[0] < 3:
                break
            seg = stages.norms(pts)
            cum = np.concatenate(([0.0], np.cumsum(seg)))
            drawn = [
                stages.partial_candidate(pts, seg, cum, *row[3 * c : 3 * c + 3])
                for c in range(candidates)
            ]
            for c in sorted(
                (c for c in range(candidates) if drawn[c][0] > 1e-12), key=lambda c: -drawn[c][0]
            ):
                gain, i, j, stretch = drawn[c]
                q0 = checker.queries
                free = all(
                    stages.free(ctx, stretch[m], stretch[m + 1])
                    for m in range(stretch.shape[0] - 1)
                )
                used = checker.queries - q0
                if free:
                    spent["partial accepted"] += used
                    accepted.append((gain / cum[-1], used))
                    pts = stages.dedupe(np.concatenate((pts[: i + 1], stretch, pts[j + 1 :])))
                    break
                spent["partial refused"] += used
        timed("greedy again", stages.greedy, ctx, pts, False, np.inf)
    total = sum(spent.values())
    print(f"\ncertified queries of the shortening, {problems} plans: {total}")
    for stage, queries in spent.items():
        print(f"  {stage}: {queries}")
    a = np.array(accepted)
    print(f"accepted partial shortcuts: {len(a)}, median gain {np.median(a[:, 0]) * 100:.2f} %")
    for least in (0.002, 0.005, 0.01, 0.02):
        below = a[:, 0] < least
        print(
            f"  a least gain of {least * 100:.1f} %: {below.sum()} skipped, "
            f"{a[below, 1].sum():.0f} of {a[:, 1].sum():.0f} queries saved, "
            f"{a[below, 0].sum():.3f} of {a[:, 0].sum():.3f} summed relative gain lost"
        )


if __name__ == "__main__":
    main()
