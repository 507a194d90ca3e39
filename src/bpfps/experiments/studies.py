"""Studies behind the planner defaults: the Pa sweep, the completeness rule, shortening.

Each function runs seeded plans, prints a markdown table to stdout and returns a
:class:`StudyResult` (rows + markdown). docs/planners.md quotes their output.
"""

from __future__ import annotations

import sys
import time
from collections.abc import Sequence
from dataclasses import dataclass, replace

import numpy as np

from bpfps.errors import OptionError
from bpfps.planner import (
    BPFPSOptions,
    GRRTOptions,
    PlannerOptions,
    PlanResult,
    Problem,
    RRTConnectOptions,
    VTRRTOptions,
    cup_trap_problem,
    path_length,
    plan,
    shorten_greedy,
    shorten_shortcut,
    table3_problem,
    table4_problem,
)
from bpfps.progress import enabled as show_progress


@dataclass
class StudyResult:
    """Rows (one dict per configuration) and the markdown table that was printed."""

    rows: list[dict[str, object]]
    markdown: str


def _check_runs(runs: int) -> None:
    if isinstance(runs, bool) or not isinstance(runs, int) or runs < 1:
        raise OptionError("runs", runs, "an int >= 1")


def _summary(results: list[PlanResult]) -> dict[str, float]:
    ok = [r for r in results if r.success]

    def med(values: list[float]) -> float:
        return float(np.median(values)) if values else float("nan")

    return {
        "successes": len(ok),
        "runs": len(results),
        "time_ms": med([r.wall_time_s * 1e3 for r in ok]),
        "length": med([r.path_length for r in ok]),
        "tree_nodes": med([r.tree_nodes for r in ok]),
        "path_nodes": med([r.path_nodes for r in ok]),
        "queries": med([r.collision_queries for r in results]),
    }


def _interleaved(
    problem: Problem, configs: dict[str, PlannerOptions], runs: int, seed: int
) -> dict[str, dict[str, float]]:
    """Run every configuration once per seed, seed by seed, so that load drifts on a shared
    machine spread over all configurations alike; medians per configuration."""
    results: dict[str, list[PlanResult]] = {name: [] for name in configs}
    for i in range(runs):
        for name, options in configs.items():
            results[name].append(plan(problem, options, seed + i))
    return {name: _summary(rs) for name, rs in results.items()}


def _table(header: Sequence[str], rows: list[list[str]]) -> str:
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(r) + " |" for r in rows]
    return "\n".join(lines) + "\n"


def sweep_goal_probability(
    values: Sequence[float] = (0.05, 0.1, 0.15, 0.2, 0.25, 0.3, 0.4, 0.5),
    runs: int = 100,
    seed: int = 0,
    progress: bool | None = None,
) -> StudyResult:
    """Sweep Pa of BPFPS-RRT (A+B+C+D, other options default) on E2 and E1.

    Args:
        values: the Pa values, each in [0, 1].
        runs: seeded runs per value and scene (seeds ``seed .. seed + runs - 1``).
        seed: first seed.
        progress: one line per value on stderr.

    Returns:
        Rows with the medians of time (ms), length (mm), tree and path nodes, per scene.
    """
    _check_runs(runs)
    scenes = {"E2": table4_problem(), "E1": table3_problem()}
    configs = {str(pa): BPFPSOptions(goal_probability=pa) for pa in values}
    per_scene = {}
    for scene, problem in scenes.items():
        per_scene[scene] = _interleaved(problem, configs, runs, seed)
        if show_progress(progress):
            print(f"[pa-sweep] {scene}: done", file=sys.stderr)
    rows = [
        {"goal_probability": pa, **{scene: per_scene[scene][str(pa)] for scene in scenes}}
        for pa in values
    ]
    md_rows = []
    for row in rows:
        cells = [f"{row['goal_probability']:.2f}"]
        for scene in scenes:
            s = row[scene]  # type: ignore[index]
            cells += [
                f"{s['successes']}/{s['runs']}",
                f"{s['length']:.1f}",
                f"{s['tree_nodes']:.0f}",
                f"{s['path_nodes']:.0f}",
                f"{s['queries']:.0f}",
                f"{s['time_ms']:.2f}",
            ]
        md_rows.append(cells)
    header = ["Pa"]
    for scene in scenes:
        header += [
            f"{scene} ok",
            f"{scene} length mm",
            f"{scene} tree",
            f"{scene} path",
            f"{scene} queries",
            f"{scene} ms",
        ]
    md = f"Pa sweep, BPFPS-RRT (A+B+C+D), medians over {runs} seeds ({seed}..):\n\n" + _table(
        header, md_rows
    )
    print(md)
    return StudyResult(rows, md)


def compare_completeness(
    runs: int = 100, seed: int = 0, progress: bool | None = None
) -> StudyResult:
    """BPFPS-RRT's completeness rules on E1, E2 and the cup trap.

    ``"none"`` is the paper as printed; ``"fallback"`` (default) and ``"uniform"`` are the
    two complete variants. The trap runs are capped at 5000 iterations.

    Returns:
        Rows: scene, rule, successes, medians of time, length, tree nodes, queries.
    """
    _check_runs(runs)
    scenes = {"E1": table3_problem(), "E2": table4_problem(), "cup trap": cup_trap_problem()}
    rows = []
    for scene, problem in scenes.items():
        configs: dict[str, PlannerOptions] = {}
        for rule in ("none", "fallback", "uniform"):
            options = BPFPSOptions(completeness=rule)  # type: ignore[arg-type]
            if scene == "cup trap":
                options = replace(options, max_iterations=5000)
            configs[rule] = options
        for rule, stats in _interleaved(problem, configs, runs, seed).items():
            rows.append({"scene": scene, "rule": rule, **stats})
        if show_progress(progress):
            print(f"[completeness] {scene}: done", file=sys.stderr)
    md = f"BPFPS-RRT completeness rules, medians over {runs} seeds ({seed}..):\n\n" + _table(
        ["scene", "rule", "solved", "time ms", "length mm", "tree nodes", "path nodes", "queries"],
        [
            [
                str(r["scene"]),
                str(r["rule"]),
                f"{r['successes']}/{r['runs']}",
                f"{r['time_ms']:.2f}",
                f"{r['length']:.1f}",
                f"{r['tree_nodes']:.0f}",
                f"{r['path_nodes']:.0f}",
                f"{r['queries']:.0f}",
            ]
            for r in rows
        ],
    )
    print(md)
    return StudyResult(rows, md)


def compare_shortening(runs: int = 100, seed: int = 0, progress: bool | None = None) -> StudyResult:
    """Greedy rules and random shortcuts on raw paths of several planners (E1 and E2).

    For each raw path: ``greedy farthest`` (the default part D), ``greedy forward`` (the
    paper's retention-point walk) and ``shortcut`` (:func:`shorten_shortcut`, 30 attempts,
    seeded). Reported: median length, path nodes, motion checks and time per path.
    """
    _check_runs(runs)
    scenes = {"E1": table3_problem(), "E2": table4_problem()}
    sources: dict[str, PlannerOptions] = {
        "G-RRT": GRRTOptions(),
        "VT-RRT": VTRRTOptions(),
        "RRT-Connect": RRTConnectOptions(),
        "BPFPS A+B+C": BPFPSOptions(optimize=False),
    }
    stages = {
        "none": lambda p, c, s: p,
        "greedy farthest": lambda p, c, s: shorten_greedy(p, c, "farthest"),
        "greedy forward": lambda p, c, s: shorten_greedy(p, c, "forward"),
        "shortcut": lambda p, c, s: shorten_shortcut(p, c, s),
    }
    rows = []
    for scene, problem in scenes.items():
        checker = problem.checker
        for src, options in sources.items():
            raws = [plan(problem, options, seed + i) for i in range(runs)]
            raws = [(i, r.raw_path) for i, r in enumerate(raws) if r.success]
            for stage, fn in stages.items():
                lengths, nodes, checks, times = [], [], [], []
                for i, raw in raws:
                    q0 = checker.queries
                    t0 = time.perf_counter()
                    out = fn(raw, checker, seed + i)
                    times.append((time.perf_counter() - t0) * 1e6)
                    checks.append(checker.queries - q0)
                    lengths.append(path_length(out))
                    nodes.append(out.shape[0])
                rows.append(
                    {
                        "scene": scene,
                        "planner": src,
                        "stage": stage,
                        "paths": len(raws),
                        "length": float(np.median(lengths)),
                        "path_nodes": float(np.median(nodes)),
                        "checks": float(np.median(checks)),
                        "time_us": float(np.median(times)),
                    }
                )
            if show_progress(progress):
                print(f"[shortening] {scene} / {src}: done", file=sys.stderr)
    md = f"Path shortening, medians over {runs} seeds ({seed}..):\n\n" + _table(
        ["scene", "raw paths from", "stage", "length mm", "path nodes", "checks", "time µs"],
        [
            [
                str(r["scene"]),
                str(r["planner"]),
                str(r["stage"]),
                f"{r['length']:.1f}",
                f"{r['path_nodes']:.0f}",
                f"{r['checks']:.0f}",
                f"{r['time_us']:.0f}",
            ]
            for r in rows
        ],
    )
    print(md)
    return StudyResult(rows, md)


def sweep_repulsion(
    gains: Sequence[float] = (0.0, 1.0, 2.0, 4.0),
    distances_m: Sequence[float] = (0.1, 0.2),
    runs: int = 20,
    seed: int = 0,
    progress: bool | None = None,
    step_rad: float = 0.1,
    connect_rad: float = 3.0,
) -> StudyResult:
    """Sweep BPFPS-RRT's obstacle repulsion on the paper's main-arm problem (joint space).

    Gain 0 is the paper's potential field as printed; RRT-Connect (Kuffner) + D runs beside
    it in the same seeds as the reference.

    Returns:
        Rows with the medians of time (ms), length (rad), tree nodes and queries.
    """
    from bpfps.experiments.arm import main_arm_problem

    _check_runs(runs)
    base = BPFPSOptions(step_size=step_rad, connect_distance=connect_rad, max_time_s=5.0)
    configs: dict[str, PlannerOptions] = {
        "RRT-Connect (Kuffner) + D": RRTConnectOptions(
            step_size=step_rad, optimize=True, max_time_s=5.0
        )
    }
    for gain in gains:
        for distance in distances_m if gain > 0 else distances_m[:1]:
            name = "paper field" if gain == 0 else f"gain {gain:g}, {distance:g} m"
            configs[name] = replace(base, repulsion_gain=gain, repulsion_distance=distance)
    summary = _interleaved(main_arm_problem(), configs, runs, seed)
    if show_progress(progress):
        print("[repulsion-sweep] done", file=sys.stderr)
    rows = [{"config": name, **s} for name, s in summary.items()]
    md_rows = [
        [
            str(r["config"]),
            f"{r['successes']}/{r['runs']}",
            f"{r['time_ms']:.1f}",
            f"{r['length']:.2f}",
            f"{r['tree_nodes']:.0f}",
            f"{r['queries']:.0f}",
        ]
        for r in rows
    ]
    md = (
        f"BPFPS-RRT obstacle repulsion on the main-arm problem (step {step_rad:g} rad, "
        f"joining {connect_rad:g} rad), medians over {runs} seeds ({seed}..):\n\n"
        + _table(["configuration", "ok", "time ms", "length rad", "tree nodes", "queries"], md_rows)
    )
    print(md)
    return StudyResult(rows, md)


#: Problems of the joint-space defaults sweep: shelves, a narrow passage, clutter, the
#: paper's scene with the slave reaching across, and both arms as one group.
DEFAULTS_PROBLEMS = (
    ("paper-table5", "main"),
    ("slave-reaching-across", "main"),
    ("shelf", "main"),
    ("cluttered", "main"),
    ("narrow-passage", "main"),
    ("paper-table5", "both"),
    ("shared-shelf", "both"),
)


def joint_default_candidates() -> dict[str, PlannerOptions]:
    """The shipped default and its one-change variants that the sweep compares."""
    from bpfps.jointspace import default_options

    d = default_options()
    return {
        "default": d,
        "step 1 rad": replace(d, step_size=1.0),
        "step 0.5 rad": replace(d, step_size=0.5),
        "nearest CONNECT": replace(d, connect="nearest", connect_distance=3.0),
        "no adaptive steps": replace(d, adaptive_step=False),
        "no stall fallback": replace(d, stall_iterations=0),
        "trees in turn": replace(d, balance=None),
        "repulsion gain 2": replace(d, repulsion_gain=2.0, repulsion_distance=0.1),
        "20 shortcuts": replace(d, shortcut_attempts=20),
        "no shortcuts": replace(d, shortcut_attempts=0),
        "no corner cutting": replace(d, corner_rounds=0),
        "20 shortcuts, 1 corner round": replace(d, shortcut_attempts=20, corner_rounds=1),
        "step 1 rad, 20 shortcuts": replace(d, step_size=1.0, shortcut_attempts=20),
        "step 1 rad, no shortcuts": replace(d, step_size=1.0, shortcut_attempts=0),
        "step 1.5 rad, 20 shortcuts, 1 corner round": replace(
            d, step_size=1.5, shortcut_attempts=20, corner_rounds=1
        ),
    }


def sweep_joint_defaults(
    runs: int = 20,
    seed: int = 0,
    progress: bool | None = None,
    problems: Sequence[tuple[str, str]] = DEFAULTS_PROBLEMS,
    candidates: dict[str, PlannerOptions] | None = None,
) -> StudyResult:
    """The sweep behind :func:`bpfps.jointspace.default_options`: each candidate on every
    problem, timed as the user's whole ``plan_arm`` call, seeds interleaved.

    A candidate is better when it solves at least as often everywhere and its geometric
    mean time (ratio to the default, over the problems) is lower without a longer geometric
    mean path.

    Returns:
        Rows per candidate: successes (worst problem), geometric-mean time and length ratios
        to the default, and per-problem medians.
    """
    from bpfps.jointspace import plan_arm
    from bpfps.progress import bar as progress_bar
    from bpfps.scenario import load_scenario

    _check_runs(runs)
    configs = candidates or joint_default_candidates()
    per: dict[str, dict[str, list]] = {name: {} for name in configs}
    bar = progress_bar(len(problems) * runs * len(configs), "defaults sweep", progress)
    for scenario_name, group in problems:
        scenario = load_scenario(scenario_name)
        start, goal, fixed = scenario.endpoints(group)
        label = f"{scenario_name}:{group}"
        for options in configs.values():  # warm-up (compiled code), untimed
            plan_arm(scenario.scene, group, start, goal, options, rng=seed, fixed=fixed)
        for i in range(runs):
            for name, options in configs.items():
                arm = plan_arm(
                    scenario.scene, group, start, goal, options, rng=seed + i, fixed=fixed
                )
                per[name].setdefault(label, []).append(arm)
                bar.update()
    bar.close()
    labels = [f"{s}:{g}" for s, g in problems]

    def medians(name: str, label: str) -> tuple[int, float, float]:
        arms = per[name][label]
        ok = [a for a in arms if a.result.success]
        t = float(np.median([a.wall_time_s * 1e3 for a in ok])) if ok else float("nan")
        n = float(np.median([a.result.path_length for a in ok])) if ok else float("nan")
        return len(ok), t, n

    base = {label: medians("default", label) for label in labels}
    rows = []
    for name in configs:
        cells = {label: medians(name, label) for label in labels}
        time_ratio = float(np.exp(np.mean([np.log(cells[k][1] / base[k][1]) for k in labels])))
        length_ratio = float(np.exp(np.mean([np.log(cells[k][2] / base[k][2]) for k in labels])))
        rows.append(
            {
                "config": name,
                "worst_successes": min(c[0] for c in cells.values()),
                "runs": runs,
                "time_ratio": time_ratio,
                "length_ratio": length_ratio,
                **{f"{k} ms": cells[k][1] for k in labels},
                **{f"{k} rad": cells[k][2] for k in labels},
                **{f"{k} solved": cells[k][0] for k in labels},
            }
        )
    header = ["candidate", "worst solved", "time / default", "length / default"] + [
        f"{k} ms, rad" for k in labels
    ]
    md_rows = [
        [
            str(r["config"]),
            f"{r['worst_successes']}/{runs}",
            f"{r['time_ratio']:.2f}",
            f"{r['length_ratio']:.3f}",
        ]
        + [
            f"{r[f'{k} ms']:.1f}, {r[f'{k} rad']:.2f}"
            + ("" if r[f"{k} solved"] == runs else f" ({r[f'{k} solved']}/{runs})")
            for k in labels
        ]
        for r in rows
    ]
    md = (
        f"bpfps bench defaults: {runs} seeds from {seed}, interleaved; the whole plan_arm "
        "call (planning, optimisation, flange length), medians over solved runs\n\n"
    ) + _table(header, md_rows)
    print(md)
    return StudyResult(rows, md)
