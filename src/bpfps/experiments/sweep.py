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

At the edges: the grid file is read only if it is a regular file, at most
``MAX_GRID_BYTES``; every field is type-checked (``runs = 1e11`` is a float, refused) and
the count of tasks is checked against ``MAX_TASKS`` before a task is built. ``name`` is the
folder ``<out>/<name>``: letters, digits, ``_``, ``-`` and ``.``, never ``.``, ``..`` or a
path. ``results.jsonl`` is append-only, one whole line per record, locked while a sweep
writes it; on resuming, a last line cut short is dropped (its task runs again) and any
other line that is not a record is refused, naming the file and the line. A worker that
dies mid-sweep loses nothing: its tasks run again and every task's record is written
exactly once. ``results.csv`` and ``summary.md`` are replaced atomically.
"""

from __future__ import annotations

import contextlib
import csv
import io
import itertools
import json
import math
import os
import re
import stat
import tomllib
import uuid
from collections.abc import Callable
from dataclasses import dataclass, fields, replace
from pathlib import Path

import numpy as np

from bpfps.errors import ModelFileError, OptionError, UnknownNameError
from bpfps.files import read_text, write_atomically

_KEYS = {"name", "runs", "seed", "time_s", "problems", "planners"}

#: At most this many tasks (problems × option combinations × runs) in one grid: the count
#: is checked before a single task is built.
MAX_TASKS = 1_000_000
#: A grid file is a few lines; at most this many bytes are read.
MAX_GRID_BYTES = 1_000_000
#: ``results.jsonl`` is read up to this many bytes, each line up to ``MAX_LINE_BYTES``.
MAX_RESULTS_BYTES = 1 << 30
MAX_LINE_BYTES = 1 << 16
#: A sweep's name is its folder under ``--out``: never ``.``, ``..`` or a path.
_NAME = re.compile(r"[A-Za-z0-9_][A-Za-z0-9._-]{0,99}")
_NAME_RULE = (
    "1 to 100 ASCII letters, digits, '_', '-' or '.', not starting with '.' "
    "(it names the folder <out>/<name>)"
)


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


def _is_int(value: object) -> bool:
    return isinstance(value, int) and not isinstance(value, bool)


def _is_number(value: object) -> bool:
    return isinstance(value, int | float) and not isinstance(value, bool)


def load_grid(path: Path | str) -> Grid:
    """Read and validate a grid file.

    The file must be a regular file of at most ``MAX_GRID_BYTES``; every field is
    type-checked, and the number of tasks is checked against ``MAX_TASKS`` before any is
    built.

    Raises:
        ModelFileError: unreadable, not a regular file, too long or malformed (unknown
            keys, values of the wrong type, a name that is not a plain folder name, too
            many tasks, duplicated problems or option values).
        UnknownNameError: an unknown scenario, group, planner or option.
        OptionError: an option value its planner refuses.
    """
    from bpfps.jointspace import joint_space_planners
    from bpfps.scenario import load_scenario

    where = str(path)
    text = read_text(path, MAX_GRID_BYTES)  # regular files only, the read itself capped
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ModelFileError(where, f"not valid TOML: {exc}") from None
    unknown = set(data) - _KEYS
    if unknown:
        raise ModelFileError(where, f"unknown keys {sorted(unknown)}; allowed: {sorted(_KEYS)}")
    name = data.get("name")
    if not isinstance(name, str) or not _NAME.fullmatch(name):
        raise ModelFileError(where, f"name = {name!r} is not allowed: {_NAME_RULE}")
    runs, seed, time_s = data.get("runs", 20), data.get("seed", 0), data.get("time_s", 5.0)
    if not _is_int(runs) or runs < 1:
        raise ModelFileError(where, f"runs must be an integer >= 1, got {runs!r}")
    if not _is_int(seed) or seed < 0:
        raise ModelFileError(where, f"seed must be an integer >= 0, got {seed!r}")
    if not _is_number(time_s) or not (0 < time_s < math.inf):
        raise ModelFileError(where, f"time_s must be a finite number > 0, got {time_s!r}")
    problems = data.get("problems", [])
    if not isinstance(problems, list) or not problems:
        raise ModelFileError(where, "problems must be a non-empty list of 'scenario:group'")
    for problem in problems:
        if not isinstance(problem, str) or not problem.partition(":")[0]:
            raise ModelFileError(
                where, f"problems: {problem!r} is not a string 'scenario' or 'scenario:group'"
            )
    _no_duplicates(where, "problems", problems)
    planners = data.get("planners", {})
    if not isinstance(planners, dict) or not planners:
        raise ModelFileError(where, "[planners.NAME] tables are required")
    shipped = joint_space_planners()
    axes: dict[str, dict[str, list]] = {}
    for planner, grid in planners.items():
        if planner not in shipped:
            raise UnknownNameError("planner", planner, shipped)
        if not isinstance(grid, dict):
            raise ModelFileError(where, f"[planners.{planner}] must be a table")
        defaults = {f.name: getattr(shipped[planner], f.name) for f in fields(shipped[planner])}
        for key, values in grid.items():
            if key not in defaults:
                raise UnknownNameError(f"option of {planner}", key, sorted(defaults))
            if not isinstance(values, list) or not values:
                raise ModelFileError(where, f"{planner}.{key} must be a non-empty list")
            for value in values:
                _check_value(where, f"{planner}.{key}", value, defaults[key])
            _no_duplicates(where, f"{planner}.{key}", [f"{v}" for v in values])
        axes[planner] = grid
    # the size first: nothing is built for a grid over the cap
    cells = sum(math.prod(len(v) for v in grid.values()) for grid in axes.values())
    count = len(problems) * cells * runs
    if count > MAX_TASKS:
        raise ModelFileError(
            where,
            f"the grid has {count:,} tasks ({len(problems)} problem(s) × {cells:,} option "
            f"cell(s) × {runs:,} runs); at most {MAX_TASKS:,} allowed",
        )
    scenarios: dict[str, object] = {}
    for problem in problems:
        scenario_name, _, group = problem.partition(":")
        if scenario_name not in scenarios:
            scenarios[scenario_name] = load_scenario(scenario_name)
        scenario = scenarios[scenario_name]
        scenario.endpoints(group or scenario.group)  # raises for an unknown group
    timed = joint_space_planners(max_time_s=time_s)
    combos = []
    for planner, grid in axes.items():
        keys = sorted(grid)
        for combo in itertools.product(*(grid[k] for k in keys)):
            options = tuple(zip(keys, combo, strict=True))
            _options(planner, options, time_s, timed)  # validates the values now
            combos.append((planner, options))
    tasks = tuple(
        Task(problem, planner, options, seed + i, float(time_s))
        for problem in problems
        for planner, options in combos
        for i in range(runs)
    )
    return Grid(name, tasks)


def _check_value(where: str, what: str, value: object, default: object) -> None:
    """An option value is a TOML scalar; true/false only for on/off options (and only
    there: ``step_size = [true]`` is not 1.0)."""
    if not isinstance(value, bool | int | float | str):
        raise ModelFileError(where, f"{what}: {value!r} is not a number, string or boolean")
    if isinstance(default, bool) != isinstance(value, bool) and default is not None:
        kind = "true or false" if isinstance(default, bool) else "not a boolean"
        raise ModelFileError(where, f"{what}: {value!r} is not allowed ({kind})")


def _no_duplicates(where: str, what: str, values: list[str]) -> None:
    seen: set[str] = set()
    for value in values:
        if value in seen:
            raise ModelFileError(where, f"{what}: {value!r} is listed twice")
        seen.add(value)


def check_name(name: object) -> str:
    """``name`` if it is a plain folder name (never ``.``, ``..``, empty or a path).

    Raises:
        OptionError: any other name.
    """
    if not isinstance(name, str) or not _NAME.fullmatch(name):
        raise OptionError("sweep name", name, _NAME_RULE)
    return name


def _options(planner: str, options, time_s: float, planners: dict | None = None):
    """The planner's options with ``options`` set (``planners``: ``joint_space_planners(
    max_time_s=time_s)``, when the caller already has it)."""
    if planners is None:
        from bpfps.jointspace import joint_space_planners

        planners = joint_space_planners(max_time_s=time_s)
    try:
        return replace(planners[planner], **dict(options))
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
    tasks run now). Records are appended as they finish, one whole line each, so an
    interruption loses at most the tasks in flight (and a line cut short, dropped when the
    sweep resumes). Each task's record is written exactly once, whatever the workers do.
    ``results.csv`` and ``summary.md`` are replaced atomically at the end.

    Raises:
        OptionError: ``workers`` < 0, or a grid name that is not a plain folder name.
        ModelFileError: ``results.jsonl`` is not a regular file, is locked by another
            sweep, is too long, or holds a complete line that is not one of this module's
            records (the message names the line).
    """
    from bpfps.progress import bar as progress_bar

    if isinstance(workers, bool) or not isinstance(workers, int) or workers < 0:
        raise OptionError("workers", workers, "an integer >= 0 (0: this process)")
    folder = Path(out_dir) / check_name(grid.name)
    folder.mkdir(parents=True, exist_ok=True)
    if not stat.S_ISDIR(os.lstat(folder).st_mode):  # a symbolic link would lead elsewhere
        raise ModelFileError(str(folder), "is not a folder (a link?); results stay in --out")
    results = folder / "results.jsonl"
    fd = _open_results(results)
    try:
        tasks = {t.key: t for t in grid.tasks}
        done = _read_results(fd, str(results), tasks)
        todo = [t for t in grid.tasks if t.key not in done]
        bar = progress_bar(len(todo), f"sweep {grid.name}", progress, unit="plan")

        def keep(record: dict) -> None:
            key = record["key"]
            if key in done:  # a task that ran twice (a worker lost after it finished)
                return
            _write_all(fd, (json.dumps(record) + "\n").encode("utf-8"))
            done[key] = record
            bar.update()

        try:
            if todo and (workers > 0 or scheduler):
                _run_dask(todo, keep, workers, scheduler)
            else:
                for task in todo:
                    keep(run_task(task))
        finally:
            bar.close()
            os.fsync(fd)
        records = [done[t.key] for t in grid.tasks]
        write_csv(records, folder / "results.csv")
        write_atomically(folder / "summary.md", summary_table(grid, records).encode("utf-8"))
    finally:
        os.close(fd)  # and with it the lock
    return records, len(todo)


def _open_results(path: Path) -> int:
    """``results.jsonl`` opened for reading and appending (created if missing): a regular
    file, not a link, locked against a second sweep writing into it."""
    flags = os.O_RDWR | os.O_CREAT | os.O_APPEND | getattr(os, "O_NONBLOCK", 0)
    flags |= getattr(os, "O_NOFOLLOW", 0) | getattr(os, "O_CLOEXEC", 0)
    try:
        fd = os.open(path, flags, 0o644)
    except OSError as exc:
        if path.is_symlink():
            raise ModelFileError(str(path), "is a symbolic link; results stay in --out") from None
        raise ModelFileError(str(path), f"cannot open results ({exc.strerror})") from None
    try:
        mode = os.fstat(fd).st_mode
        if not stat.S_ISREG(mode):
            raise ModelFileError(str(path), "is not a regular file")
        os.set_blocking(fd, True)
        try:
            import fcntl
        except ImportError:  # pragma: no cover - not POSIX: no lock
            return fd
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            raise ModelFileError(
                str(path), "another sweep is writing to it; wait for it or choose another --out"
            ) from None
    except BaseException:
        os.close(fd)
        raise
    return fd


def _read_results(fd: int, where: str, tasks: dict[str, Task]) -> dict[str, dict]:
    """The records of ``tasks`` already in the results file (the first of each key).

    A last line without its newline was cut short by an interruption: it is cut off the
    file and its task runs again. Any complete line must be a record.
    """
    done: dict[str, dict] = {}
    total = complete = 0
    with open(fd, "rb", buffering=1 << 20, closefd=False) as handle:
        for number in itertools.count(1):
            line = handle.readline(MAX_LINE_BYTES + 1)
            if not line:
                break
            total += len(line)
            if total > MAX_RESULTS_BYTES:
                raise ModelFileError(
                    where, f"longer than {MAX_RESULTS_BYTES:,} bytes; at most that is read"
                )
            if not line.endswith(b"\n"):
                if len(line) > MAX_LINE_BYTES:
                    raise ModelFileError(
                        where, f"line {number}: longer than {MAX_LINE_BYTES:,} bytes"
                    )
                break  # the last line, cut short
            complete = total
            if not line.strip():
                continue
            record = _record(line, f"line {number}", where, tasks)
            if record is not None:
                done.setdefault(str(record["key"]), record)
    if complete < total:
        os.ftruncate(fd, complete)
    return done


#: What a record holds: its fields and their JSON types.
_RECORD = {
    "key": str,
    "cell": str,
    "problem": str,
    "planner": str,
    "options": dict,
    "seed": int,
    "status": str,
    "success": bool,
    "time_ms": float,
    "path_rad": float | None,
    "flange_m": float | None,
    "tree_nodes": int,
    "queries": int,
}


def _record(line: bytes, at: str, where: str, tasks: dict[str, Task]) -> dict | None:
    """One line of the results file as a record (None: a task of another grid)."""
    try:
        text = line.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise ModelFileError(where, f"{at}: not UTF-8 text (byte {exc.start})") from None
    try:
        record = json.loads(text)
    except RecursionError:
        raise ModelFileError(where, f"{at}: not a record (nested too deeply)") from None
    except ValueError as exc:
        msg = getattr(exc, "msg", str(exc))
        raise ModelFileError(where, f"{at}: not valid JSON ({msg})") from None
    if not isinstance(record, dict):
        raise ModelFileError(
            where, f"{at}: a JSON {type(record).__name__} where a record (an object) belongs"
        )
    missing = [k for k in _RECORD if k not in record]
    if missing:
        raise ModelFileError(where, f"{at}: a record without {missing}")
    for field, kind in _RECORD.items():
        value = record[field]
        if kind is float:
            ok = _is_number(value)
        elif kind == float | None:
            ok = value is None or _is_number(value)
        elif kind is int:
            ok = _is_int(value)
        else:
            ok = isinstance(value, kind)
        if not ok:
            raise ModelFileError(where, f"{at}: {field} = {value!r} is of the wrong type")
    if not (math.isfinite(record["time_ms"]) and record["time_ms"] >= 0):
        raise ModelFileError(where, f"{at}: time_ms = {record['time_ms']!r} is not a time")
    if record["success"] and (record["path_rad"] is None or record["flange_m"] is None):
        raise ModelFileError(where, f"{at}: a solved run without its path lengths")
    task = tasks.get(record["key"])
    if task is None:
        return None
    if (record["cell"], record["problem"], record["planner"], record["seed"]) != (
        task.cell,
        task.problem,
        task.planner,
        task.seed,
    ):
        raise ModelFileError(where, f"{at}: key {record['key']!r} does not match its fields")
    return record


def _write_all(fd: int, data: bytes) -> None:
    view = memoryview(data)
    while view:
        view = view[os.write(fd, view) :]


#: A task lost with the client's connection (cancelled) is submitted again up to this many
#: times; a task lost with its worker is re-run by the scheduler itself (up to Dask's
#: ``distributed.scheduler.allowed-failures``, then ``KilledWorker`` is raised).
_SUBMISSIONS = 3


def _run_dask(
    tasks: list[Task], keep: Callable[[dict], None], workers: int, scheduler: str | None
) -> None:
    try:
        from dask.distributed import Client, LocalCluster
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
        _drain(client, tasks, keep)
    finally:
        client.close()
        if cluster is not None:
            cluster.close()


def _drain(client, tasks: list[Task], keep: Callable[[dict], None]) -> None:
    """Run ``tasks`` on ``client``'s cluster, a bounded number in flight, and ``keep``
    each record once, keyed by its task (a future's Dask key names its task and attempt).

    A worker that dies takes its running tasks and the results it holds with it; the
    scheduler runs those tasks again elsewhere and ``result()`` waits for the new run. A
    future cancelled under us (the connection to the scheduler lost) is submitted again.
    """
    from concurrent.futures import CancelledError

    from dask.distributed import as_completed

    run = uuid.uuid4().hex[:12]
    live: dict[str, tuple[Task, object]] = {}  # Dask key -> (task, future)
    submitted = dict.fromkeys((t.key for t in tasks), 0)
    index = {t.key: i for i, t in enumerate(tasks)}

    def submit(task: Task):
        submitted[task.key] += 1
        key = f"bpfps-sweep-{run}-{index[task.key]}-{submitted[task.key]}"
        future = client.submit(run_task, task, key=key, pure=False)
        live[key] = (task, future)
        return future

    window = max(256, 4 * sum(client.nthreads().values()))
    waiting = iter(tasks)
    flight = as_completed([submit(t) for t in itertools.islice(waiting, window)])
    kept: set[str] = set()
    try:
        for future in flight:
            task, _ = live.pop(future.key)
            try:
                record = future.result()
            except CancelledError:
                if submitted[task.key] >= _SUBMISSIONS:
                    raise
                flight.add(submit(task))
                continue
            finally:
                future.release()
            if record.get("key") != task.key:  # pragma: no cover - a worker of another bpfps
                got = record.get("key")
                raise RuntimeError(f"task {task.key!r} returned the record of {got!r}")
            if task.key not in kept:
                kept.add(task.key)
                keep(record)
            for more in itertools.islice(waiting, 1):
                flight.add(submit(more))
    finally:
        if live:  # an error or an interruption: nothing keeps running for nobody
            with contextlib.suppress(Exception):  # the error that got us here matters
                client.cancel([future for _, future in live.values()])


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
    text = io.StringIO(newline="")
    writer = csv.DictWriter(text, CSV_COLUMNS, extrasaction="ignore")
    writer.writeheader()
    for record in records:
        options = ";".join(f"{k}={v}" for k, v in dict(record["options"]).items())
        writer.writerow({**record, "options": options})
    write_atomically(Path(path), text.getvalue().encode("utf-8"))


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
