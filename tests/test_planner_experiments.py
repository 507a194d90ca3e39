"""The E1/E2 experiment runner writes its tables and figures (tiny run counts)."""

from __future__ import annotations

import csv
import json
from pathlib import Path

import pytest

from bpfps.errors import OptionError, UnknownNameError
from bpfps.experiments import PAPER_TABLE4, run_table, sweep_goal_probability


def test_run_table_writes_json_csv_markdown_and_figures(tmp_path: Path, capsys) -> None:
    result = run_table("table4", runs=2, seed=5, out_dir=tmp_path, progress=False)
    names = {p.name for p in result.files}
    assert names == {
        "table4.json",
        "table4_runs.csv",
        "table4_summary.csv",
        "table4.md",
        "table4_boxplots.png",
        "table4_trees.png",
    }
    data = json.loads((tmp_path / "table4.json").read_text())
    assert set(PAPER_TABLE4) <= set(data["summary"])
    assert data["summary"]["A+B+C+D"]["successes"] == 2
    with (tmp_path / "table4_runs.csv").open() as fh:
        rows = list(csv.DictReader(fh))
    assert len(rows) == 2 * len(data["summary"])
    assert {r["seed"] for r in rows} == {"5", "6"}
    out = capsys.readouterr().out
    assert "| A+B+C+D | 2/2 |" in out
    assert "search time" in out and "paper" in out
    controls = [e["control"] for e in result.relative]
    assert "RRT-Connect (Kuffner) + D" in controls


def test_run_table_table3_without_files(capsys) -> None:
    result = run_table("table3", runs=1, out_dir=None, progress=False)
    assert result.files == []
    assert {"G-RRT", "VT-RRT", "GBI-RRT", "BPFPS-RRT"} <= set(result.summary)


def test_run_table_raises_unknown_name_error_if_table_unknown() -> None:
    with pytest.raises(UnknownNameError, match="table5"):
        run_table("table5", runs=1, progress=False)  # type: ignore[arg-type]


def test_run_table_raises_option_error_if_runs_zero() -> None:
    with pytest.raises(OptionError, match="runs = 0"):
        run_table("table4", runs=0, progress=False)


def test_sweep_goal_probability_reports_each_value(capsys) -> None:
    result = sweep_goal_probability(values=(0.1, 0.3), runs=2, progress=False)
    assert [r["goal_probability"] for r in result.rows] == [0.1, 0.3]
    assert "| 0.30 |" in result.markdown
