"""Sweeps from a grid file: the same records in this process and on a local Dask cluster,
resumed without re-running what is done, bad grids refused in one line."""

from __future__ import annotations

import csv
import json

import pytest

from bpfps.cli import main
from bpfps.errors import ModelFileError, UnknownNameError
from bpfps.experiments.sweep import load_grid, run_sweep

GRID = """
name = "tiny"
runs = 2
time_s = 2.0
problems = ["paper-table5:main", "arms-swap-sides:main"]
[planners.BPFPS-RRT]
step_size = [1.0, 3.0]
[planners.RRT-Connect]
"""


def _outcome(records):
    return {r["key"]: (r["success"], r["path_rad"], r["tree_nodes"]) for r in records}


def test_a_sweep_runs_the_same_inline_and_on_a_local_dask_cluster_and_resumes(tmp_path):
    path = tmp_path / "grid.toml"
    path.write_text(GRID)
    grid = load_grid(path)
    assert len(grid.tasks) == 2 * 3 * 2  # problems × cells × seeds
    inline, ran = run_sweep(grid, tmp_path / "inline", workers=0, progress=False)
    assert ran == 12 and all(r["success"] for r in inline)
    distributed, ran = run_sweep(grid, tmp_path / "dask", workers=2, progress=False)
    assert ran == 12
    assert _outcome(distributed) == _outcome(inline)  # same seeds, same plans, any process
    # resume: an interrupted file (its last line cut) runs only what is missing
    results = tmp_path / "dask" / "tiny" / "results.jsonl"
    lines = results.read_text().splitlines()
    results.write_text("\n".join(lines[:-3]) + "\n" + lines[-3][:20] + "\n")
    again, ran = run_sweep(grid, tmp_path / "dask", workers=0, progress=False)
    assert ran == 3 and _outcome(again) == _outcome(inline)
    assert (
        "| paper-table5:main | BPFPS-RRT (step_size=3.0) | 2/2 |"
        in (tmp_path / "dask" / "tiny" / "summary.md").read_text()
    )


def test_bench_sweep_on_the_command_line(tmp_path, capsys):
    path = tmp_path / "grid.toml"
    path.write_text(GRID.replace("runs = 2", "runs = 1"))
    assert main(["bench", "sweep", str(path), "--out", str(tmp_path / "o")]) == 0
    assert "6 plans run now, 0 resumed" in capsys.readouterr().out
    assert main(["bench", "sweep", str(path), "--out", str(tmp_path / "o")]) == 0
    assert "0 plans run now, 6 resumed" in capsys.readouterr().out
    records = (tmp_path / "o" / "tiny" / "results.jsonl").read_text().splitlines()
    assert len(records) == 6 and json.loads(records[0])["time_ms"] > 0
    with (tmp_path / "o" / "tiny" / "results.csv").open(newline="") as handle:
        rows = list(csv.DictReader(handle))
    assert [r["seed"] for r in rows] == ["0"] * 6  # the grid's order, one row per run
    assert {r["planner"] for r in rows} == {"BPFPS-RRT", "RRT-Connect"}
    assert {r["options"] for r in rows} >= {"step_size=3.0", ""}
    assert all(r["status"] == "solved" and float(r["path_rad"]) > 0 for r in rows)
    # on a local cluster from the command line: the same rows
    out = tmp_path / "cluster"
    assert main(["bench", "sweep", str(path), "--out", str(out), "--local-cluster", "2"]) == 0
    with (out / "tiny" / "results.csv").open(newline="") as handle:
        again = list(csv.DictReader(handle))
    same = ("problem", "planner", "options", "seed", "status", "path_rad", "tree_nodes")
    assert [tuple(r[k] for k in same) for r in again] == [tuple(r[k] for k in same) for r in rows]


@pytest.mark.parametrize(
    "text, error",
    [
        ('name = "x"\nproblems = ["shelf:main"]\n', ModelFileError),  # no planners
        ('name = "x"\nproblems = ["shelf:main"]\n[planners.PRM]\n', UnknownNameError),
        ('name = "x"\nproblems = ["nowhere:main"]\n[planners.RRT-Connect]\n', UnknownNameError),
        (
            'name = "x"\nproblems = ["shelf:main"]\n[planners.RRT-Connect]\nwings = [1]\n',
            UnknownNameError,
        ),
        (
            'name = "x"\nruns = 0\nproblems = ["shelf:main"]\n[planners.RRT-Connect]\n',
            ModelFileError,
        ),
        ('name = "x"\nproblem = 1\n', ModelFileError),
    ],
)
def test_bad_grids_are_refused(tmp_path, text, error):
    path = tmp_path / "g.toml"
    path.write_text(text)
    with pytest.raises(error):
        load_grid(path)
