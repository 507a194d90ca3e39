"""Parameter sweeps that scale out: a grid in a TOML file, run locally or on a Dask cluster,
resumable.

A grid file::

    name = "steps"                     # the results go to <out>/steps/
    runs = 20                          # seeds per cell: seed .. seed + runs - 1
    seed = 0
    time_s = 5.0                       # each plan's cap
    problems = ["shelf:main", "paper-table5:both"]
    [planners.BPFPS-RRT]               # a planner of joint_space_planners() ...
    step_size = [1.0, 3.0]             # ... and option values: every combination is a cell
    shortcut_attempts = [0, 40]
    [planners.RRT-Connect]             # no options: the planner as shipped

Every (problem, planner, options, seed) is one task: a whole ``plan_arm`` call, recorded
as one JSON line in ``results.jsonl`` (time, success, lengths, queries) as soon as it
finishes, and, when the sweep ends, as one row of ``results.csv`` (the same records as a
table, in the grid's order, for pandas or a spreadsheet). A task already in ``results.jsonl``
is not run again, so an interrupted sweep resumes where it stopped. Tasks carry
only names and numbers; each worker loads its scenarios once. ``workers=0`` runs them in
this process; ``workers=N`` on a local Dask cluster of N single-threaded processes;
``scheduler="tcp://host:8786"`` on an existing cluster (every worker needs bpfps).
"""

from __future__ import annotations

import csv
import itertools
import json
import math
import tomllib
from dataclasses import dataclass, fields, replace
from pathlib import Path

import numpy as np

from bpfps.errors import ModelFileError, OptionError

_KEYS = {"name", "runs", "seed", "time_s", "problems", "planners"}


@dataclass(frozen=True)
class Task:
    """One plan: a problem (``scenario:group``), a planner, option values and a seed."""

    problem: str
    planner: str
    options: tuple[tuple[str, object], ...]
    seed: int
    time_s: float

    @property
    def cell(self) -> str:
        opts = ", ".join(f"{k}={v}" for k, v in self.options)
        return f"{self.problem} | {self.planner}" + (f" ({opts})" if opts else "")

    @property
    def key(self) -> str:
        return f"{self.cell} | seed {self.seed}"


@dataclass(frozen=True)
class Grid:
    name: str
    tasks: tuple[Task, ...]


def load_grid(path: Path | str) -> Grid:
    """Read and validate a grid file.

    Raises:
        ModelFileError: unreadable or malformed (unknown keys, bad values).
        UnknownNameError: an unknown scenario, group, planner or option.
    """
    from bpfps.jointspace import joint_space_planners
    from bpfps.scenario import load_scenario

    path = Path(path)
    where = str(path)
    try:
        data = tomllib.loads(path.read_text(encoding="utf-8"))
    except OSError as exc:
        raise ModelFileError(where, f"cannot read file ({exc.strerror})") from None
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as exc:
        raise ModelFileError(where, f"not valid TOML: {exc}") from None
    unknown = set(data) - _KEYS
    if unknown:
        raise ModelFileError(where, f"unknown keys {sorted(unknown)}; allowed: {sorted(_KEYS)}")
    name = data.get("name")
    if not isinstance(name, str) or not name or "/" in name:
        raise ModelFileError(where, "name must be a non-empty string without '/'")
    runs, seed, time_s = data.get("runs", 20), data.get("seed", 0), data.get("time_s", 5.0)
    if isinstance(runs, bool) or not isinstance(runs, int) or runs < 1:
        raise ModelFileError(where, f"runs must be an integer >= 1, got {runs!r}")
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        raise ModelFileError(where, f"seed must be an integer >= 0, got {seed!r}")
    if not isinstance(time_s, int | float) or not (0 < time_s < math.inf):
        raise ModelFileError(where, f"time_s must be a number > 0, got {time_s!r}")
    problems = data.get("problems", [])
    if not isinstance(problems, list) or not problems:
        raise ModelFileError(where, "problems must be a list of 'scenario:group'")
    for problem in problems:
        scenario_name, _, group = str(problem).partition(":")
        scenario = load_scenario(scenario_name)
        scenario.endpoints(group or scenario.group)  # raises for an unknown group
    planners = data.get("planners", {})
    if not isinstance(planners, dict) or not planners:
        raise ModelFileError(where, "[planners.NAME] tables are required")
    shipped = joint_space_planners()
    cells = []
    for planner, grid in planners.items():
        if planner not in shipped:
            from bpfps.errors import UnknownNameError

            raise UnknownNameError("planner", planner, shipped)
        if not isinstance(grid, dict):
            raise ModelFileError(where, f"[planners.{planner}] must be a table")
        allowed = {f.name for f in fields(shipped[planner])}
        for key, values in grid.items():
            if key not in allowed:
                from bpfps.errors import UnknownNameError

                raise UnknownNameError(f"option of {planner}", key, sorted(allowed))
            if not isinstance(values, list) or not values:
                raise ModelFileError(where, f"{planner}.{key} must be a non-empty list")
        keys = sorted(grid)
        for combo in itertools.product(*(grid[k] for k in keys)):
            options = tuple(zip(keys, combo, strict=True))
            _options(planner, options, time_s)  # validates the values now
            cells.append((planner, options))
    tasks = tuple(
        Task(str(problem), planner, options, seed + i, float(time_s))
        for problem in problems
        for planner, options in cells
        for i in range(runs)
    )
    return Grid(name, tasks)


def _options(planner: str, options, time_s: float):
    from bpfps.jointspace import joint_space_planners

    try:
        return replace(joint_space_planners(max_time_s=time_s)[planner], **dict(options))
    except TypeError as exc:
        raise OptionError(f"options of {planner}", dict(options), str(exc)) from None


_SCENARIOS: dict[str, object] = {}


def run_task(task: Task) -> dict[str, object]:
    """Run one task (in any process) and return its record."""
    from bpfps.jointspace import plan_arm
    from bpfps.scenario import load_scenario

    scenario_name, _, group = task.problem.partition(":")
    fresh = scenario_name not in _SCENARIOS
    if fresh:  # once per worker process
        _SCENARIOS[scenario_name] = load_scenario(scenario_name)
    scenario = _SCENARIOS[scenario_name]
    group = group or scenario.group
    start, goal, fixed = scenario.endpoints(group)
    options = _options(task.planner, task.options, task.time_s)
    if fresh:  # untimed warm-up: compiled code and caches, not the task's time
        plan_arm(scenario.scene, group, start, goal, options, rng=task.seed, fixed=fixed)
    arm = plan_arm(scenario.scene, group, start, goal, options, rng=task.seed, fixed=fixed)
    r = arm.result
    return {
        "key": task.key,
        "cell": task.cell,
        "problem": task.problem,
        "planner": task.planner,
        "options": dict(task.options),
        "seed": task.seed,
        "status": r.status.value,
        "success": r.success,
        "time_ms": arm.wall_time_s * 1e3,
        "path_rad": r.path_length if r.success else None,
        "flange_m": arm.flange_length_m if r.success else None,
        "tree_nodes": r.tree_nodes,
        "queries": r.collision_queries,
    }


def run_sweep(
    grid: Grid,
    out_dir: Path | str,
    workers: int = 0,
    scheduler: str | None = None,
    progress: bool | None = None,
) -> tuple[list[dict[str, object]], int]:
    """Run every task not yet in ``<out_dir>/<name>/results.jsonl``; return (all records,
    tasks run now). Records are appended as they finish, so an interruption loses at most
    the tasks in flight.

    Raises:
        OptionError: ``workers`` < 0.
    """
    from bpfps.progress import bar as progress_bar

    if isinstance(workers, bool) or not isinstance(workers, int) or workers < 0:
        raise OptionError("workers", workers, "an integer >= 0 (0: this process)")
    folder = Path(out_dir) / grid.name
    folder.mkdir(parents=True, exist_ok=True)
    results = folder / "results.jsonl"
    done: dict[str, dict] = {}
    if results.exists():
        for line in results.read_text(encoding="utf-8").splitlines():
            try:
                record = json.loads(line)
                done[record["key"]] = record
            except (json.JSONDecodeError, KeyError):
                continue  # a line cut short by an interruption: that task runs again
    todo = [t for t in grid.tasks if t.key not in done]
    bar = progress_bar(len(todo), f"sweep {grid.name}", progress, unit="plan")
    with results.open("a", encoding="utf-8") as handle:

        def keep(record: dict) -> None:
            handle.write(json.dumps(record) + "\n")
            handle.flush()
            done[record["key"]] = record
            bar.update()

        if todo and (workers > 0 or scheduler):
            _run_dask(todo, keep, workers, scheduler)
        else:
            for task in todo:
                keep(run_task(task))
    bar.close()
    records = [done[t.key] for t in grid.tasks]
    write_csv(records, folder / "results.csv")
    (folder / "summary.md").write_text(summary_table(grid, records), encoding="utf-8")
    return records, len(todo)


def _run_dask(tasks: list[Task], keep, workers: int, scheduler: str | None) -> None:
    try:
        from dask.distributed import Client, LocalCluster, as_completed
    except ImportError:
        raise OptionError(
            "workers", workers, "0 without Dask (pip install 'bpfps[sweep]' for more)"
        ) from None

    cluster = None
    if scheduler:
        client = Client(scheduler)
    else:
        cluster = LocalCluster(
            n_workers=workers,
            threads_per_worker=1,
            processes=True,
            dashboard_address=None,
            host="127.0.0.1",
        )
        client = Client(cluster)
    try:
        futures = client.map(run_task, tasks, pure=False)
        for future in as_completed(futures):
            keep(future.result())
    finally:
        client.close()
        if cluster is not None:
            cluster.close()


#: The columns of ``results.csv``: one row per run; ``options`` as ``name=value;...``.
CSV_COLUMNS = (
    "problem",
    "planner",
    "options",
    "seed",
    "status",
    "success",
    "time_ms",
    "path_rad",
    "flange_m",
    "tree_nodes",
    "queries",
)


def write_csv(records: list[dict[str, object]], path: Path) -> None:
    """The records as a CSV table (written to a temporary file, then renamed)."""
    tmp = path.with_suffix(".csv.tmp")
    with tmp.open("w", newline="", encoding="utf-8") as handle:
        writer = csv.DictWriter(handle, CSV_COLUMNS, extrasaction="ignore")
        writer.writeheader()
        for record in records:
            options = ";".join(f"{k}={v}" for k, v in dict(record["options"]).items())
            writer.writerow({**record, "options": options})
    tmp.replace(path)


def summary_table(grid: Grid, records: list[dict[str, object]]) -> str:
    """Per cell: solved, median time (p10–p90), median joint and flange path."""
    cells: dict[str, list[dict]] = {}
    for record in records:
        cells.setdefault(str(record["cell"]), []).append(record)
    lines = [
        f"sweep {grid.name}: {len(records)} plans",
        "",
        "| cell | solved | median ms (p10–p90) | joint path rad | flange m |",
        "|---|---|---|---|---|",
    ]
    for cell, rows in cells.items():
        ok = [r for r in rows if r["success"]]
        t = [float(r["time_ms"]) for r in ok]
        if ok:
            stats = (
                f"{np.median(t):.1f} ({np.percentile(t, 10):.1f}–{np.percentile(t, 90):.1f}) | "
                f"{np.median([r['path_rad'] for r in ok]):.2f} | "
                f"{np.median([r['flange_m'] for r in ok]):.2f}"
            )
        else:
            stats = "– | – | –"
        lines.append(f"| {cell} | {len(ok)}/{len(rows)} | {stats} |")
    return "\n".join(lines) + "\n"
