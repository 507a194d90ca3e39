"""E3, the paper's Table 6: both arms, prioritised, every planner, N seeded runs.

Per planner and arm: planning time, successes, joint-space path length and the flange's
Cartesian path length; and the whole job's time (both arms planned, time-parameterised and
replayed). Run i of every planner uses seed ``seed + i``; the planners take turns seed by
seed, so load drifts on a shared machine hit them alike.

Two configurations (``config``):

* ``"paper"`` -- the paper's step δ = 0.1 rad for both arms (``bpfps.jointspace.
  paper_planners``: BPFPS-RRT with its obstacle repulsion, the control groups as in the
  point-space tables, joining within 3 rad); the slave plans in space-time with the same
  planner (every planner keeps its own rules; BPFPS-RRT drops part C there, whose
  straight-line field a rest-to-rest edge cannot follow);
* ``"default"`` -- the toolkit's joint-space configuration of every planner
  (``joint_space_planners``: 3 rad certified steps, the same optimisation for all).

The paper's means (MATLAB, seconds; its lengths in "cm", most likely the flange path in m)
are printed beside ours, with the relative changes in the paper's form.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Literal

import numpy as np

from bpfps.dualarm import DualArmOptions, plan_dual
from bpfps.errors import OptionError
from bpfps.files import save_figure, write_text_atomically
from bpfps.jointspace import flange_path_length, joint_space_planners, paper_planners
from bpfps.planner import BPFPSOptions
from bpfps.progress import bar as progress_bar
from bpfps.scenario import load_scenario

#: The planners of Table 6, in its order, and RRT-Connect as users know it.
TABLE6_PLANNERS = ("G-RRT", "VT-RRT", "GBI-RRT", "BPFPS-RRT", "RRT-Connect")

#: The paper's Table 6 means: (main, slave) runtime s, path length ("cm"), successes of 20.
PAPER_TABLE6: dict[str, dict[str, tuple[float, float, int]]] = {
    "G-RRT": {"main": (2.72, 1.55, 19), "slave": (2.83, 1.66, 18)},
    "VT-RRT": {"main": (2.46, 1.54, 20), "slave": (2.68, 1.65, 20)},
    "GBI-RRT": {"main": (3.70, 1.59, 19), "slave": (4.97, 1.68, 19)},
    "BPFPS-RRT": {"main": (2.08, 1.25, 20), "slave": (2.64, 1.33, 20)},
}


def table6_options(planner: str, config: Literal["paper", "default"]) -> DualArmOptions:
    """The dual-arm options of one planner in one configuration.

    Raises:
        OptionError: unknown planner or configuration.
    """
    if config == "paper":
        table = paper_planners()
        table["RRT-Connect"] = table["RRT-Connect (Kuffner)"]
    elif config == "default":
        table = joint_space_planners()
    else:
        raise OptionError("config", config, "'paper' or 'default'")
    if planner not in TABLE6_PLANNERS:
        raise OptionError("planner", planner, "one of " + ", ".join(TABLE6_PLANNERS))
    main = table[planner]
    if hasattr(main, "corner_rounds"):
        main = replace(main, corner_rounds=0)
    slave = replace(main, max_time_s=2.0)
    if isinstance(slave, BPFPSOptions):
        slave = replace(slave, potential_field=False, repulsion_gain=0.0)
    return DualArmOptions(main=main, slave=slave)


@dataclass
class Table6Result:
    """Every run of every planner, and where it came from."""

    scenario: str
    config: str
    runs: int
    seed: int
    records: dict[str, list[dict[str, object]]]

    def summary(self) -> dict[str, dict[str, object]]:
        """Per planner: medians, p10/p90, means and successes of each figure, per arm."""
        out = {}
        for planner, rows in self.records.items():
            entry: dict[str, object] = {}
            for arm in ("main", "slave"):
                ok = [r for r in rows if r[f"{arm}_success"]]
                entry[f"{arm}_successes"] = len(ok)
                for metric in ("time_s", "length_rad", "flange_m"):
                    values = np.array([r[f"{arm}_{metric}"] for r in ok], dtype=float)
                    entry[f"{arm}_{metric}"] = _stats(values)
            jobs = np.array([r["job_s"] for r in rows if r["solved"]], dtype=float)
            entry["job_s"] = _stats(jobs)
            entry["solved"] = int(sum(r["solved"] for r in rows))
            out[planner] = entry
        return out


def _stats(values: np.ndarray) -> dict[str, float]:
    if not values.size:
        return {"mean": math.nan, "median": math.nan, "p10": math.nan, "p90": math.nan}
    return {
        "mean": float(values.mean()),
        "median": float(np.median(values)),
        "p10": float(np.percentile(values, 10)),
        "p90": float(np.percentile(values, 90)),
    }


def run_table6(
    scenario: str = "paper-table5",
    config: Literal["paper", "default"] = "paper",
    runs: int = 20,
    seed: int = 0,
    planners: tuple[str, ...] = TABLE6_PLANNERS,
    out_dir: Path | None = None,
    progress: bool | None = None,
) -> Table6Result:
    """Run E3 (see the module docstring); write JSON, markdown and box plots to ``out_dir``.

    Raises:
        OptionError: bad runs, planner or configuration.
        UnknownNameError: unknown scenario.
    """
    if isinstance(runs, bool) or not isinstance(runs, int) or runs < 1:
        raise OptionError("runs", runs, "an int >= 1")
    options = {p: table6_options(p, config) for p in planners}
    loaded = load_scenario(scenario)
    fixed = loaded.full_configuration("start")
    checkers = {a: loaded.scene.checker(a, fixed=fixed) for a in ("main", "slave")}
    records: dict[str, list[dict[str, object]]] = {p: [] for p in planners}
    bar = progress_bar(runs * len(planners), f"table6 {scenario}", progress)
    for i in range(runs):
        for planner in planners:
            plan = plan_dual(loaded.scene, loaded.starts, loaded.goals, options[planner], seed + i)
            records[planner].append(_record(plan, seed + i, checkers))
            bar.update()
    bar.close()
    result = Table6Result(scenario, config, runs, seed, records)
    if out_dir is not None:
        write_table6(result, Path(out_dir))
    return result


def _record(plan, seed: int, checkers) -> dict[str, object]:
    main = plan.arms.get("main")
    slave = plan.arms.get("slave")
    main_ok = main is not None and main.success
    slave_ok = slave is not None and slave.success and plan.success
    row: dict[str, object] = {"seed": seed, "status": plan.status.value, "solved": plan.success}
    row["main_success"] = bool(main_ok)
    row["main_time_s"] = main.result.wall_time_s if main is not None else math.nan
    row["main_length_rad"] = main.result.path_length if main_ok else math.nan
    row["main_flange_m"] = main.flange_length_m if main_ok else math.nan
    row["slave_success"] = bool(slave_ok)
    slave_time = plan.timings_s["planning"] - (main.result.wall_time_s if main else 0.0)
    row["slave_time_s"] = slave_time if slave is not None else math.nan
    if slave_ok:
        waypoints = plan.waypoints("slave")
        row["slave_length_rad"] = float(np.linalg.norm(np.diff(waypoints, axis=0), axis=1).sum())
        row["slave_flange_m"] = flange_path_length(checkers["slave"], waypoints)
    else:
        row["slave_length_rad"] = row["slave_flange_m"] = math.nan
    row["job_s"] = plan.timings_s["total"]
    row["motion_s"] = plan.duration_s
    return row


def _relative(control: float, proposed: float) -> float:
    return (
        (control - proposed) / control * 100.0 if control and math.isfinite(control) else math.nan
    )


def format_table6(result: Table6Result) -> str:
    """Markdown: our medians (p10–p90), the paper's means, and the relative changes."""
    s = result.summary()
    head = (
        f"E3 (paper Table 6) on `{result.scenario}`, configuration `{result.config}`, "
        f"{result.runs} seeds from {result.seed}, prioritised (slave in space-time against the "
        "moving main arm); times are planning seconds of each arm (ours: ms shown as s/1000 "
        "below), lengths the joint path (rad) and the flange path (m)."
    )
    lines = [
        head,
        "",
        "| planner | arm | solved | time ms, median (p10–p90) | joint path rad | flange path m "
        "| paper: time s / length / solved |",
        "|---|---|---|---|---|---|---|",
    ]
    for planner, entry in s.items():
        for arm in ("main", "slave"):
            t = entry[f"{arm}_time_s"]
            paper = PAPER_TABLE6.get(planner, {}).get(arm)
            ref = f"{paper[0]:.2f} / {paper[1]:.2f} / {paper[2]}/20" if paper else "–"
            lines.append(
                f"| {planner} | {arm} | {entry[f'{arm}_successes']}/{result.runs} | "
                f"{t['median'] * 1e3:.1f} ({t['p10'] * 1e3:.1f}–{t['p90'] * 1e3:.1f}) | "
                f"{entry[f'{arm}_length_rad']['median']:.2f} | "
                f"{entry[f'{arm}_flange_m']['median']:.2f} | {ref} |"
            )
    lines += [
        "",
        "| planner | both arms solved | whole job ms, median (p10–p90) |",
        "|---|---|---|",
    ]
    for planner, entry in s.items():
        j = entry["job_s"]
        lines.append(
            f"| {planner} | {entry['solved']}/{result.runs} | "
            f"{j['median'] * 1e3:.1f} ({j['p10'] * 1e3:.1f}–{j['p90'] * 1e3:.1f}) |"
        )
    if "BPFPS-RRT" in s:
        lines += [
            "",
            "BPFPS-RRT against each control group (means, the paper's form; ours | paper):",
            "",
        ]
        for planner in s:
            if planner == "BPFPS-RRT":
                continue
            for arm in ("main", "slave"):
                parts = []
                for metric, index, word in (
                    ("time_s", 0, "runtime"),
                    ("flange_m", 1, "path length"),
                ):
                    ours = _relative(
                        s[planner][f"{arm}_{metric}"]["mean"],
                        s["BPFPS-RRT"][f"{arm}_{metric}"]["mean"],
                    )
                    paper = PAPER_TABLE6.get(planner, {}).get(arm)
                    theirs = (
                        _relative(paper[index], PAPER_TABLE6["BPFPS-RRT"][arm][index])
                        if paper
                        else math.nan
                    )
                    verdict = _verdict(ours, theirs)
                    parts.append(f"{word} {_words(ours)} | paper {_words(theirs)} ({verdict})")
                lines.append(f"- vs {planner}, {arm} arm: " + "; ".join(parts))
    return "\n".join(lines)


#: Relative differences below this (%) read as "unchanged": no sign to reproduce.
UNCHANGED_PCT = 0.05


def _words(pct: float) -> str:
    if not math.isfinite(pct):
        return "n/a"
    if abs(pct) < UNCHANGED_PCT:
        return "unchanged"
    return f"{'reduced' if pct >= 0 else 'increased'} by {abs(pct):.1f} %"


def _verdict(ours: float, paper: float) -> str:
    if not (math.isfinite(ours) and math.isfinite(paper)):
        return "no paper figure"
    same_ours, same_paper = abs(ours) < UNCHANGED_PCT, abs(paper) < UNCHANGED_PCT
    if same_ours or same_paper:
        return "reproduces" if same_ours and same_paper else "does not reproduce"
    if (ours >= 0) == (paper >= 0):
        return "reproduces in sign"
    return "does not reproduce"


def write_table6(result: Table6Result, out_dir: Path) -> list[Path]:
    """``<name>.json``, ``<name>.md`` and ``<name>_boxplots.png`` in ``out_dir``."""
    out_dir.mkdir(parents=True, exist_ok=True)
    name = f"table6-{result.scenario}-{result.config}"
    paths = [out_dir / f"{name}.json", out_dir / f"{name}.md", out_dir / f"{name}_boxplots.png"]
    write_text_atomically(
        paths[0],
        json.dumps(
            {
                "scenario": result.scenario,
                "config": result.config,
                "runs": result.runs,
                "seed": result.seed,
                "summary": result.summary(),
                "records": result.records,
            },
            indent=1,
            default=float,
        ),
    )
    write_text_atomically(paths[1], format_table6(result) + "\n")
    _boxplots(result, paths[2])
    return paths


def _boxplots(result: Table6Result, path: Path) -> None:
    from matplotlib.figure import Figure

    fig = Figure(figsize=(10, 6), dpi=80, constrained_layout=True)
    axes = fig.subplots(2, 2)
    planners = list(result.records)
    for row, arm in enumerate(("main", "slave")):
        for col, (metric, label, scale) in enumerate(
            (("time_s", "planning time (ms)", 1e3), ("flange_m", "flange path (m)", 1.0))
        ):
            data = [
                [r[f"{arm}_{metric}"] * scale for r in result.records[p] if r[f"{arm}_success"]]
                for p in planners
            ]
            ax = axes[row, col]
            ax.boxplot([d if d else [math.nan] for d in data], tick_labels=planners)
            ax.set_title(f"{arm} arm: {label}")
            ax.tick_params(axis="x", labelrotation=20)
    fig.suptitle(
        f"E3 (Table 6), {result.scenario}, {result.config} configuration, {result.runs} seeds"
    )
    save_figure(fig, path)
