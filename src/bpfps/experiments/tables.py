"""E1 / E2: the paper's point-space experiments (Tables 3 and 4, Figures 7-9).

:func:`run_table` runs N seeded runs of every planner on one scene and reports mean,
median, p10/p90 and success count of search time, path length, tree nodes and path nodes,
the relative change of BPFPS-RRT against each control group in the paper's words, and the
paper's own means side by side. Run ``i`` of every planner uses seed ``seed + i``.

Counting, as in :class:`~bpfps.planner.core.PlanResult`: time is wall time of the whole
run including the greedy optimisation (ms here; the paper's MATLAB times are seconds);
tree nodes are the nodes of all trees, roots included; path nodes are the waypoints of the
returned path, start and goal included.
"""

from __future__ import annotations

import contextlib
import csv
import io
import json
import math
import sys
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Literal

import numpy as np

from bpfps.errors import UnknownNameError
from bpfps.files import write_text_atomically
from bpfps.planner import (
    BPFPSOptions,
    GBIRRTOptions,
    GRRTOptions,
    PlannerOptions,
    PlanResult,
    Problem,
    RRTConnectOptions,
    VTRRTOptions,
    ablation_options,
    plan,
    table3_problem,
    table4_problem,
)
from bpfps.planner.options import describe
from bpfps.progress import bar as progress_bar
from bpfps.progress import enabled as show_progress

TableName = Literal["table3", "table4"]
METRICS = ("time_ms", "length", "tree_nodes", "path_nodes")
"""The four figures of Tables 3-4 (time in ms; length in mm)."""
METRIC_WORDS = {
    "time_ms": "search time",
    "length": "path length",
    "tree_nodes": "tree nodes",
    "path_nodes": "path nodes",
}

PAPER_TABLE3: dict[str, tuple[float, float, float, float]] = {
    "G-RRT": (5.51, 315.36, 44, 31),
    "VT-RRT": (4.46, 314.11, 41, 23),
    "GBI-RRT": (6.54, 334.68, 68, 34),
    "BPFPS-RRT": (4.16, 273.16, 35, 13),
}
"""Paper Table 3 means: search time (s, MATLAB), path length (mm), tree nodes, path nodes."""

PAPER_TABLE4: dict[str, tuple[float, float, float, float]] = {
    "RRT-Connect (paper base)": (7.42, 360.88, 88, 38),
    "A": (6.88, 348.79, 85, 36),
    "A+B": (5.27, 320.18, 64, 33),
    "A+B+C": (3.28, 273.81, 38, 17),
    "A+B+C+D": (3.19, 254.70, 35, 10),
}
"""Paper Table 4 means (same units); "RRT-Connect" is the paper's bidirectional base."""


@dataclass(frozen=True)
class TableSpec:
    """One experiment: its problem, planners (name → options), reference row and paper data."""

    name: str
    title: str
    make_problem: Callable[[], Problem]
    planners: dict[str, PlannerOptions]
    proposed: str
    controls: tuple[str, ...]
    paper: dict[str, tuple[float, float, float, float]]
    length_unit: str = "mm"
    extra_metrics: Callable[[Problem, PlanResult], dict[str, float]] | None = None
    """Further figures per solved run (e.g. the flange path length of an arm), by name."""
    to_points: Callable[[Problem, np.ndarray], np.ndarray] | None = None
    """Maps states (n, dim) to 3-D points for the trees figure; None: states are points."""
    spheres: Callable[[Problem], tuple[np.ndarray, np.ndarray]] | None = None
    """Sphere obstacles (centres, radii) to draw, in the units of ``to_points``."""
    paper_note: str = "the paper's column is its MATLAB mean in s"


def table_spec(name: TableName) -> TableSpec:
    """The planners and references of E1 (``"table3"``) or E2 (``"table4"``).

    Raises:
        UnknownNameError: for any other name.
    """
    if name == "table3":
        planners: dict[str, PlannerOptions] = {
            "G-RRT": GRRTOptions(),
            "VT-RRT": VTRRTOptions(),
            "GBI-RRT": GBIRRTOptions(),
            "BPFPS-RRT": BPFPSOptions(),
            "RRT-Connect (Kuffner)": RRTConnectOptions(),
            "G-RRT + D": GRRTOptions(optimize=True),
            "VT-RRT + D": VTRRTOptions(optimize=True),
            "GBI-RRT + D": GBIRRTOptions(optimize=True),
            "RRT-Connect (Kuffner) + D": RRTConnectOptions(optimize=True),
        }
        return TableSpec(
            "table3",
            "E1 (paper Table 3): point among five spheres",
            table3_problem,
            planners,
            "BPFPS-RRT",
            tuple(n for n in planners if n != "BPFPS-RRT"),
            PAPER_TABLE3,
        )
    if name == "table4":
        planners = dict(ablation_options())
        planners["RRT-Connect (Kuffner)"] = RRTConnectOptions()
        planners["RRT-Connect (Kuffner) + D"] = RRTConnectOptions(optimize=True)
        return TableSpec(
            "table4",
            "E2 (paper Table 4): ablation among four spheres",
            table4_problem,
            planners,
            "A+B+C+D",
            tuple(n for n in planners if n != "A+B+C+D"),
            PAPER_TABLE4,
        )
    raise UnknownNameError("experiment", str(name), ["table3", "table4"])


def run_record(
    result: PlanResult, seed: int, extra: dict[str, float] | None = None
) -> dict[str, object]:
    """One run as a flat row (for CSV/JSON); ``extra`` adds figures of the spec's own."""
    return {
        **(extra or {}),
        "seed": seed,
        "status": result.status.value,
        "success": result.success,
        "time_ms": result.wall_time_s * 1e3,
        "length": result.path_length,
        "tree_nodes": result.tree_nodes,
        "path_nodes": result.path_nodes,
        "raw_length": float(np.linalg.norm(np.diff(result.raw_path, axis=0), axis=1).sum())
        if result.raw_path.shape[0] > 1
        else 0.0,
        "raw_path_nodes": int(result.raw_path.shape[0]),
        "iterations": result.iterations,
        "collision_queries": result.collision_queries,
    }


def summarise(rows: list[dict[str, object]]) -> dict[str, object]:
    """Mean, median, p10, p90 of each metric over the successful runs, and the counts."""
    ok = [r for r in rows if r["success"]]
    out: dict[str, object] = {"runs": len(rows), "successes": len(ok)}
    numeric = (
        [k for k, v in rows[0].items() if k not in ("seed", "success", "status")] if rows else []
    )
    for m in dict.fromkeys((*METRICS, *numeric)):
        values = np.array([float(r[m]) for r in ok if m in r])  # type: ignore[arg-type]
        if values.size:
            out[m] = {
                "mean": float(values.mean()),
                "median": float(np.median(values)),
                "p10": float(np.percentile(values, 10)),
                "p90": float(np.percentile(values, 90)),
            }
        else:
            out[m] = {"mean": math.nan, "median": math.nan, "p10": math.nan, "p90": math.nan}
    return out


def relative_change(control: float, proposed: float) -> float:
    """Percent by which ``proposed`` is below ``control`` (positive = reduced)."""
    if not math.isfinite(control) or control == 0:
        return math.nan
    return (control - proposed) / control * 100.0


def _words(metric: str, pct: float) -> str:
    if not math.isfinite(pct):
        return f"{METRIC_WORDS[metric]}: n/a"
    verb = "reduced" if pct >= 0 else "increased"
    return f"{METRIC_WORDS[metric]} {verb} by {abs(pct):.2f} %"


@dataclass
class TableResult:
    """What :func:`run_table` returns.

    Attributes:
        name: ``"table3"`` or ``"table4"``.
        runs: runs per planner; seed: first seed.
        records: planner → one row per run (see :func:`run_record`).
        summary: planner → statistics (see :func:`summarise`).
        relative: one entry per control group: BPFPS-RRT's change against it, ours (means
            and medians) and the paper's, in percent and in words.
        markdown: the tables printed to stdout.
        files: the files written.
        example_results: planner → the PlanResult of the first seed (for pictures).
    """

    name: str
    runs: int
    seed: int
    records: dict[str, list[dict[str, object]]]
    summary: dict[str, dict[str, object]]
    relative: list[dict[str, object]]
    markdown: str
    files: list[Path] = field(default_factory=list)
    example_results: dict[str, PlanResult] = field(default_factory=dict)


def _relative(spec: TableSpec, summary: dict[str, dict[str, object]]) -> list[dict[str, object]]:
    out = []
    prop = summary[spec.proposed]
    paper_prop = spec.paper.get(spec.proposed) or spec.paper.get("BPFPS-RRT")
    for control in spec.controls:
        ctl = summary[control]
        entry: dict[str, object] = {"control": control}
        for k, m in enumerate(METRICS):
            mean = relative_change(ctl[m]["mean"], prop[m]["mean"])  # type: ignore[index]
            median = relative_change(ctl[m]["median"], prop[m]["median"])  # type: ignore[index]
            entry[m] = {"mean_pct": mean, "median_pct": median, "words": _words(m, mean)}
            if control in spec.paper and paper_prop is not None:
                entry[m]["paper_pct"] = relative_change(spec.paper[control][k], paper_prop[k])  # type: ignore[index]
        out.append(entry)
    return out


def _fmt(stat: dict[str, float], digits: int) -> str:
    if not math.isfinite(stat["median"]):
        return "–"
    return (
        f"{stat['median']:.{digits}f} ({stat['mean']:.{digits}f}) "
        f"[{stat['p10']:.{digits}f}–{stat['p90']:.{digits}f}]"
    )


def _extra_names(spec: TableSpec, summary: dict) -> list[str]:
    """Names of the spec's extra figures present in the summary."""
    if spec.extra_metrics is None:
        return []
    known = {*METRICS, "raw_length", "raw_path_nodes", "iterations", "collision_queries"}
    first = next(iter(summary.values()), {})
    return [k for k, v in first.items() if isinstance(v, dict) and k not in known]


def markdown_table(spec: TableSpec, summary: dict, relative: list, runs: int, seed: int) -> str:
    """The summary and relative-change tables as markdown."""
    extras = _extra_names(spec, summary)
    unit = spec.length_unit
    lines = [
        f"### {spec.title}",
        "",
        f"{runs} runs per planner, seeds {seed}..{seed + runs - 1}. Cells: median (mean) "
        "[p10–p90] over successful runs. Time in ms on this machine, including the greedy "
        f"optimisation; {spec.paper_note}.",
        "",
        f"| planner | success | time ms | length {unit} | tree nodes | path nodes "
        + "".join(f"| {e} " for e in extras)
        + f"| paper: time s / length {unit} / tree / path |",
        "|---|---|---|---|---|---|" + "---|" * len(extras) + "---|",
    ]
    for name, s in summary.items():
        paper = spec.paper.get(name)
        paper_txt = (
            " / ".join(
                "–" if not math.isfinite(v) else f"{v:.2f}" if i < 2 else f"{v:g}"
                for i, v in enumerate(paper)
            )
            if paper
            else ""
        )
        lines.append(
            f"| {name} | {s['successes']}/{s['runs']} | {_fmt(s['time_ms'], 2)} "
            f"| {_fmt(s['length'], 2 if unit == 'rad' else 1)} | {_fmt(s['tree_nodes'], 1)} "
            f"| {_fmt(s['path_nodes'], 1)} "
            + "".join(f"| {_fmt(s[e], 3)} " for e in extras)
            + f"| {paper_txt} |"
        )
    lines += [
        "",
        f"{spec.proposed} against each control group (means, the paper's form; "
        "median-based change in brackets; the paper's own figure after 'paper').",
        "",
        "| control | search time | path length | tree nodes | path nodes |",
        "|---|---|---|---|---|",
    ]
    for entry in relative:
        cells = []
        for m in METRICS:
            e = entry[m]
            txt = f"{e['words']} [{e['median_pct']:+.1f} %]"
            if "paper_pct" in e and math.isfinite(e["paper_pct"]):
                txt += f"; paper {e['paper_pct']:.2f} %"
            cells.append(txt)
        lines.append(f"| {entry['control']} | " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def run_table(
    problem_name: TableName | TableSpec,
    runs: int = 20,
    seed: int = 0,
    out_dir: Path | str | None = None,
    progress: bool | None = None,
    plots: bool = True,
) -> TableResult:
    """Run E1 (``"table3"``) or E2 (``"table4"``) and write its tables and figures.

    Args:
        problem_name: ``"table3"`` (E1: G-RRT, VT-RRT, GBI-RRT, BPFPS-RRT, plus RRT-Connect
            and every control with the same greedy pass "+ D") or ``"table4"`` (E2: the five
            ablation sets, plus Kuffner's RRT-Connect with and without the greedy pass).
        runs: seeded runs per planner (the paper: 20), >= 1.
        seed: seed of the first run; run i uses ``seed + i`` for every planner.
        out_dir: folder for ``<name>.json``, ``<name>_runs.csv``, ``<name>_summary.csv``,
            ``<name>.md``, ``<name>_boxplots.png`` (Figures 8-9) and ``<name>_trees.png``
            (Figure 7); created if missing; None writes nothing.
        progress: a progress bar and one line per planner on stderr (None: when stderr is
            a terminal).
        plots: draw the PNG figures (needs matplotlib) when ``out_dir`` is given.

    Returns:
        A :class:`TableResult`; its ``markdown`` is also printed to stdout.

    Raises:
        UnknownNameError: for an unknown ``problem_name``.
        OptionError: if ``runs`` < 1.
    """
    from bpfps.errors import OptionError

    if isinstance(runs, bool) or not isinstance(runs, int) or runs < 1:
        raise OptionError("runs", runs, "an int >= 1")
    spec = problem_name if isinstance(problem_name, TableSpec) else table_spec(problem_name)
    problem = spec.make_problem()
    records: dict[str, list[dict[str, object]]] = {name: [] for name in spec.planners}
    examples: dict[str, PlanResult] = {}
    # seed by seed, every planner once: load drifts on a shared machine hit all alike
    bar = progress_bar(runs * len(spec.planners), spec.name, progress)
    for i in range(runs):
        for name, options in spec.planners.items():
            result = plan(problem, options, seed + i)
            extra = spec.extra_metrics(problem, result) if spec.extra_metrics else None
            records[name].append(run_record(result, seed + i, extra))
            if i == 0:
                examples[name] = result
            bar.update()
    bar.close()
    progress = show_progress(progress)
    if progress:
        for name, rows in records.items():
            ok = sum(bool(r["success"]) for r in rows)
            med = np.median([float(r["time_ms"]) for r in rows])  # type: ignore[arg-type]
            print(f"[{spec.name}] {name}: {ok}/{runs} solved, median {med:.2f} ms", file=sys.stderr)
    summary = {name: summarise(rows) for name, rows in records.items()}
    relative = _relative(spec, summary)
    md = markdown_table(spec, summary, relative, runs, seed)
    print(md)
    result = TableResult(spec.name, runs, seed, records, summary, relative, md, [], examples)
    if out_dir is not None:
        result.files = _write(spec, result, Path(out_dir), plots)
        if progress:
            print(f"[{spec.name}] wrote {', '.join(str(f) for f in result.files)}", file=sys.stderr)
    return result


@contextlib.contextmanager
def _csv_file(path: Path):
    """A text buffer written to ``path`` whole when the block ends without an error."""
    buffer = io.StringIO(newline="")
    yield buffer
    write_text_atomically(path, buffer.getvalue())


def _write(spec: TableSpec, result: TableResult, out: Path, plots: bool) -> list[Path]:
    out.mkdir(parents=True, exist_ok=True)
    files = []
    payload = {
        "experiment": spec.name,
        "title": spec.title,
        "runs": result.runs,
        "seed": result.seed,
        "options": {n: {"type": type(o).__name__, **describe(o)} for n, o in spec.planners.items()},
        "summary": result.summary,
        "relative": result.relative,
        "paper": {k: dict(zip(METRICS, v, strict=True)) for k, v in spec.paper.items()},
        "paper_units": {"time_ms": "s (MATLAB, i7-12700H)", "length": "mm"},
        "records": result.records,
    }
    p = out / f"{spec.name}.json"
    write_text_atomically(
        p, json.dumps(_finite(payload), indent=1, default=_json_default, allow_nan=False)
    )
    files.append(p)
    p = out / f"{spec.name}_runs.csv"
    with _csv_file(p) as fh:
        first = next(iter(result.records.values()))[0]
        writer = csv.DictWriter(fh, fieldnames=["planner", *first.keys()])
        writer.writeheader()
        for name, rows in result.records.items():
            for row in rows:
                writer.writerow({"planner": name, **row})
    files.append(p)
    p = out / f"{spec.name}_summary.csv"
    with _csv_file(p) as fh:
        writer = csv.writer(fh)
        writer.writerow(["planner", "successes", "runs", "metric", "mean", "median", "p10", "p90"])
        for name, s in result.summary.items():
            for m in METRICS:
                st = s[m]
                writer.writerow(
                    [
                        name,
                        s["successes"],
                        s["runs"],
                        m,
                        st["mean"],
                        st["median"],
                        st["p10"],
                        st["p90"],
                    ]  # type: ignore[index]
                )
    files.append(p)
    p = out / f"{spec.name}.md"
    write_text_atomically(p, result.markdown)
    files.append(p)
    if plots:
        from bpfps.experiments.plots import plot_boxplots, plot_trees

        files.append(plot_boxplots(result, out / f"{spec.name}_boxplots.png", spec.length_unit))
        files.append(
            plot_trees(
                spec.make_problem(),
                result.example_results,
                out / f"{spec.name}_trees.png",
                to_points=spec.to_points,
                spheres=spec.spheres,
            )
        )
    return files


def _finite(obj: object) -> object:
    """NaN/inf → None, recursively (strict JSON)."""
    if isinstance(obj, float) and not math.isfinite(obj):
        return None
    if isinstance(obj, dict):
        return {k: _finite(v) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        return [_finite(v) for v in obj]
    return obj


def _json_default(obj: object) -> object:
    if isinstance(obj, np.generic):
        return obj.item()
    if isinstance(obj, np.ndarray):
        return obj.tolist()
    return str(obj)
