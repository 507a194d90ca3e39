"""OMPL's benchmark log format, so that Planner Arena (plannerarena.org) can plot our runs.

This is the format ``ompl::tools::Benchmark::saveResultsToStream`` writes and
``ompl_benchmark_statistics`` (shipped in the ompl wheel) turns into an SQLite database:
a header (library, experiment, host, limits, seed), one enum type (the planner status),
then per planner its settings, the sorted list of run properties (``"words TYPE"``, TYPE one
of BOOLEAN, INTEGER, REAL, ENUM; the words joined by ``_`` become a column) and one line per
run, every value followed by ``"; "``. A property must not be called ``total time``: the
statistics views define that name themselves.
"""

from __future__ import annotations

import datetime
import math
import platform
import socket
from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np

from bpfps.errors import OptionError
from bpfps.files import write_text_atomically

#: Values of the "status ENUM" property (OMPL's ``PlannerStatus`` strings).
STATUS_NAMES = (
    "Unknown status",
    "Invalid start",
    "Invalid goal",
    "Unrecognized goal type",
    "Timeout",
    "Approximate solution",
    "Exact solution",
    "Crash",
    "Unknown status",
    "Unknown status",
)
_TYPES = ("BOOLEAN", "INTEGER", "REAL", "ENUM")


def _format(value: object) -> str:
    if value is None:
        return ""
    if isinstance(value, bool | np.bool_):
        return "1" if value else "0"
    if isinstance(value, int | np.integer):
        return str(int(value))
    if isinstance(value, float | np.floating):
        v = float(value)
        return "nan" if math.isnan(v) else ("inf" if math.isinf(v) else repr(v))
    return str(value)


def _check_property(name: str) -> None:
    words = name.split()
    if len(words) < 2 or words[-1] not in _TYPES:
        raise OptionError("run property", name, f"'words TYPE' with TYPE in {_TYPES}")
    column = "_".join(words[:-1])
    if not column.replace("_", "").isalnum() or column[0].isdigit() or column == "total_time":
        raise OptionError("run property", name, "plain words that make an SQL column name")


def _cpu() -> str:
    try:
        with open("/proc/cpuinfo", encoding="utf-8") as f:
            models = [line.split(":", 1)[1].strip() for line in f if line.startswith("model name")]
        return f"{len(models)} x {models[0]}" if models else platform.processor()
    except OSError:
        return platform.processor()


def write_log(
    path: Path | str,
    experiment: str,
    planners: Mapping[str, Sequence[Mapping[str, object]]],
    time_limit_s: float,
    seed: int = 0,
    settings: Mapping[str, Mapping[str, object]] | None = None,
    setup: str = "",
    memory_limit_mb: float = 4096.0,
) -> Path:
    """Write one experiment's runs in OMPL's benchmark log format.

    Args:
        path: the ``.log`` file to write.
        experiment: the experiment's name.
        planners: planner name → runs; a run maps ``"words TYPE"`` property names to
            values (a missing one is written empty: NULL in the database).
        time_limit_s: the time cap of each run, s.
        seed: the first seed.
        settings: planner name → its settings (the log's "common properties").
        setup: free text describing the experiment.
        memory_limit_mb: memory limit to state.

    Raises:
        OptionError: a property name the statistics script cannot turn into a column.
    """
    lines = [
        "OMPL version 2.0.1",
        f"Experiment {experiment}",
        "0 experiment properties",
        f"Running on {socket.gethostname()}",
        f"Starting at {datetime.datetime.now():%Y-%m-%d %H:%M:%S}",
        "<<<|",
        *(setup.strip().splitlines() or ["bpfps bench compare"]),
        "|>>>",
        "<<<|",
        _cpu(),
        "|>>>",
        f"{int(seed)} is the random seed",
        f"{_format(float(time_limit_s))} seconds per run",
        f"{_format(float(memory_limit_mb))} MB per run",
    ]
    counts = {len(runs) for runs in planners.values()}
    lines.append(f"{counts.pop() if len(counts) == 1 else -1} runs per planner")
    total = sum(float(r.get("time REAL") or 0.0) for runs in planners.values() for r in runs)
    lines.append(f"{_format(total)} seconds spent to collect the data")
    lines += ["1 enum type", "status|" + "|".join(STATUS_NAMES), f"{len(planners)} planners"]
    for name, runs in planners.items():
        if "\n" in name or not name.strip():
            raise OptionError("planner name", name, "one non-empty line")
        lines.append(name)
        common = dict((settings or {}).get(name, {}))
        lines.append(f"{len(common)} common properties")
        lines += [f"{key} = {_format(common[key])}" for key in sorted(common)]
        properties = sorted({key for run in runs for key in run})
        for prop in properties:
            _check_property(prop)
        lines.append(f"{len(properties)} properties for each run")
        lines += properties
        lines.append(f"{len(runs)} runs")
        lines += ["".join(f"{_format(run.get(p))}; " for p in properties) for run in runs]
        lines.append(".")
    path = Path(path)
    write_text_atomically(path, "\n".join(lines) + "\n")
    return path
