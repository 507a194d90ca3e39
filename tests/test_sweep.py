"""Sweeps from a grid file: the same records in this process and on a local Dask cluster,
resumed without re-running what is done, bad grids refused in one line."""

from __future__ import annotations

import csv
import fcntl
import json
import os
import signal
import stat
import threading
import time

import psutil
import pytest

from bpfps.cli import main
from bpfps.errors import ModelFileError, OptionError, UnknownNameError
from bpfps.experiments import sweep
from bpfps.experiments.sweep import Grid, Task, load_grid, run_sweep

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
    results.write_text("\n".join(lines[:-3]) + "\n" + lines[-3][:20])  # no newline: cut
    again, ran = run_sweep(grid, tmp_path / "dask", workers=0, progress=False)
    assert ran == 3 and _outcome(again) == _outcome(inline)
    # the cut line is gone, not glued to the next: every line is one whole record
    keys = [json.loads(line)["key"] for line in results.read_text().splitlines()]
    assert sorted(keys) == sorted(t.key for t in grid.tasks)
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


BASE = 'problems = ["arms-swap-sides:main"]\n[planners.RRT-Connect]\n'


@pytest.mark.parametrize(
    "head, says",
    [
        ('name = "x"\nruns = 1e11\n', "runs must be an integer >= 1, got 100000000000.0"),
        ('name = "x"\nruns = true\n', "runs must be an integer >= 1, got True"),
        ('name = "x"\nruns = "3"\n', "runs must be an integer >= 1, got '3'"),
        ('name = "x"\nruns = -2\n', "runs must be an integer >= 1, got -2"),
        ('name = "x"\nseed = 1.5\n', "seed must be an integer >= 0, got 1.5"),
        ('name = "x"\nseed = false\n', "seed must be an integer >= 0, got False"),
        ('name = "x"\ntime_s = true\n', "time_s must be a finite number > 0, got True"),
        ('name = "x"\ntime_s = inf\n', "time_s must be a finite number > 0, got inf"),
        ('name = "x"\ntime_s = "5"\n', "time_s must be a finite number > 0, got '5'"),
        ("name = 3\n", "name = 3 is not allowed"),
        ('name = ""\n', "name = '' is not allowed"),
        ('name = "."\n', "name = '.' is not allowed"),
        ('name = ".."\n', "name = '..' is not allowed"),
        ('name = "a/b"\n', "name = 'a/b' is not allowed"),
        ('name = "..\\\\x"\n', "is not allowed"),
        ('name = "/tmp"\n', "name = '/tmp' is not allowed"),
        ('name = ".hidden"\n', "name = '.hidden' is not allowed"),
        ("", "name = None is not allowed"),
    ],
)
def test_every_field_of_a_grid_is_type_checked(tmp_path, head, says):
    path = tmp_path / "g.toml"
    path.write_text(head + BASE)
    with pytest.raises(ModelFileError) as info:
        load_grid(path)
    assert says in str(info.value) and str(path) in str(info.value)


@pytest.mark.parametrize(
    "text, says",
    [
        ("problems = [1]\n[planners.RRT-Connect]\n", "problems: 1 is not a string"),
        ('problems = [":main"]\n[planners.RRT-Connect]\n', "is not a string 'scenario'"),
        ('problems = "shelf:main"\n[planners.RRT-Connect]\n', "problems must be a non-empty"),
        (
            'problems = ["shelf:main", "shelf:main"]\n[planners.RRT-Connect]\n',
            "problems: 'shelf:main' is listed twice",
        ),
        (BASE + "step_size = [1.0, 1.0]\n", "RRT-Connect.step_size: '1.0' is listed twice"),
        (BASE + "step_size = [true]\n", "RRT-Connect.step_size: True is not allowed"),
        (BASE + "optimize = [1]\n", "RRT-Connect.optimize: 1 is not allowed (true or false)"),
        (BASE + "step_size = [[1.0]]\n", "is not a number, string or boolean"),
        (BASE + "step_size = [{a = 1}]\n", "is not a number, string or boolean"),
        (BASE + "step_size = 1.0\n", "RRT-Connect.step_size must be a non-empty list"),
        ('problems = ["shelf:main"]\nplanners = 3\n', "[planners.NAME] tables are required"),
        ('problems = ["shelf:main"]\nplanners = {RRT-Connect = 1}\n', "must be a table"),
    ],
)
def test_the_lists_of_a_grid_are_type_checked(tmp_path, text, says):
    path = tmp_path / "g.toml"
    path.write_text('name = "x"\n' + text)
    with pytest.raises(ModelFileError) as info:
        load_grid(path)
    assert says in str(info.value)


def test_a_huge_grid_is_refused_before_a_task_is_built(tmp_path, monkeypatch, capsys):
    def no_tasks(*args, **kwargs):
        raise AssertionError("a task was built")

    monkeypatch.setattr(sweep, "Task", no_tasks)
    monkeypatch.setattr(sweep, "_options", no_tasks)
    monkeypatch.setattr("bpfps.scenario.load_scenario", no_tasks)
    path = tmp_path / "g.toml"
    path.write_text('name = "x"\nruns = 100000000000\n' + BASE)
    with pytest.raises(ModelFileError) as info:
        load_grid(path)
    assert "100,000,000,000 tasks" in str(info.value) and "1,000,000" in str(info.value)
    # a grid large by its axes, not its runs: 1 problem × 10**6 cells × 2 runs
    axis = "[" + ", ".join(f"{1 + i / 1000}" for i in range(1000)) + "]"
    path.write_text(
        'name = "x"\nruns = 2\n'
        + BASE.replace("[planners.RRT-Connect]\n", "[planners.BPFPS-RRT]\n")
        + f"step_size = {axis}\nattraction_gain = {axis}\n"
    )
    with pytest.raises(ModelFileError, match="2,000,000 tasks"):
        load_grid(path)
    # on the command line: exit 2 and one line
    assert main(["bench", "sweep", str(path), "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "at most 1,000,000 allowed" in err
    assert not (tmp_path / "o").exists()


def test_the_grid_file_must_be_a_regular_file_read_with_a_cap(tmp_path, capsys):
    fifo = tmp_path / "grid.fifo"
    os.mkfifo(fifo)
    started = time.monotonic()
    with pytest.raises(ModelFileError, match="FIFO"):  # refused at once, never blocks
        load_grid(fifo)
    assert time.monotonic() - started < 5
    with pytest.raises(ModelFileError, match="not a regular file"):
        load_grid(tmp_path)
    with pytest.raises(ModelFileError, match="not a regular file"):
        load_grid("/dev/zero")  # st_size 0, endless: the cap is on the read itself
    big = tmp_path / "big.toml"
    big.write_text('name = "x"\n' + "#" * sweep.MAX_GRID_BYTES + "\n" + BASE)
    with pytest.raises(ModelFileError, match="bytes"):
        load_grid(big)
    latin = tmp_path / "latin.toml"
    latin.write_bytes(b'name = "gr\xfc\xdfe"\n' + BASE.encode())
    with pytest.raises(ModelFileError, match="not UTF-8"):
        load_grid(latin)
    with pytest.raises(ModelFileError, match="cannot read"):
        load_grid(tmp_path / "missing.toml")
    assert main(["bench", "sweep", str(fifo), "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and str(fifo) in err


@pytest.mark.parametrize("name", ["..", ".", "", "a/b", "../escape", "/abs", "x\x00y"])
def test_a_sweep_never_writes_outside_its_out_folder(tmp_path, name):
    out = tmp_path / "out"
    out.mkdir()
    task = Task("arms-swap-sides:main", "RRT-Connect", (), 0, 1.0)
    before = sorted(p.name for p in tmp_path.iterdir())
    with pytest.raises(OptionError, match="sweep name"):
        run_sweep(Grid(name, (task,)), out, progress=False)
    assert sorted(p.name for p in tmp_path.iterdir()) == before
    assert list(out.iterdir()) == []


def test_a_sweep_folder_that_is_a_link_is_refused(tmp_path):
    (tmp_path / "elsewhere").mkdir()
    (tmp_path / "out").mkdir()
    (tmp_path / "out" / "tiny").symlink_to(tmp_path / "elsewhere")
    task = Task("arms-swap-sides:main", "RRT-Connect", (), 0, 1.0)
    with pytest.raises(ModelFileError, match="results stay in --out"):
        run_sweep(Grid("tiny", (task,)), tmp_path / "out", progress=False)
    assert list((tmp_path / "elsewhere").iterdir()) == []


SMALL = """
name = "small"
runs = 3
time_s = 1.0
problems = ["arms-swap-sides:main"]
[planners.RRT-Connect]
"""


@pytest.fixture(scope="module")
def finished(tmp_path_factory):
    """A grid file and the results.jsonl of its finished sweep."""
    root = tmp_path_factory.mktemp("small")
    path = root / "grid.toml"
    path.write_text(SMALL)
    run_sweep(load_grid(path), root / "o", progress=False)
    return path, (root / "o" / "small" / "results.jsonl").read_bytes()


def _record_line(lines: list[bytes], **change) -> bytes:
    record = json.loads(lines[1])
    record.update(change)
    for key in [k for k, v in change.items() if v is ...]:
        del record[key]
    return json.dumps(record).encode()


@pytest.mark.parametrize(
    "bad, says",
    [
        (lambda lines: b"[1, 2, 3]", "line 2: a JSON list where a record (an object) belongs"),
        (lambda lines: b'"text"', "line 2: a JSON str where a record"),
        (lambda lines: b"{not json", "line 2: not valid JSON"),
        (lambda lines: b"[" * 50_000, "line 2: not a record (nested too deeply)"),
        (lambda lines: b'{"key": "caf\xe9"}', "line 2: not UTF-8 text"),
        (lambda lines: _record_line(lines, success=..., seed=...), "without ['seed', 'success']"),
        (lambda lines: _record_line(lines, seed="1"), "line 2: seed = '1' is of the wrong type"),
        (lambda lines: _record_line(lines, seed=1.0), "line 2: seed = 1.0 is of the wrong type"),
        (lambda lines: _record_line(lines, success=1), "success = 1 is of the wrong type"),
        (lambda lines: _record_line(lines, time_ms=True), "time_ms = True is of the wrong"),
        (lambda lines: _record_line(lines, time_ms=float("nan")), "time_ms = nan is not a"),
        (lambda lines: _record_line(lines, options=[]), "options = [] is of the wrong type"),
        (lambda lines: _record_line(lines, path_rad=None), "a solved run without its path"),
        (lambda lines: _record_line(lines, seed=2), "does not match its fields"),
        (lambda lines: b"x" * (sweep.MAX_LINE_BYTES + 10), "line 2: longer than"),
    ],
)
def test_a_bad_line_in_the_results_is_refused_naming_the_file_and_line(
    tmp_path, capsys, finished, bad, says
):
    grid, good = finished
    lines = good.splitlines()
    results = tmp_path / "o" / "small" / "results.jsonl"
    results.parent.mkdir(parents=True)
    results.write_bytes(b"\n".join([lines[0], bad(lines), lines[2]]) + b"\n")
    assert main(["bench", "sweep", str(grid), "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith(f"bpfps: error: {results}: ")
    assert says in err
    assert results.read_bytes() == b"\n".join([lines[0], bad(lines), lines[2]]) + b"\n"


def test_the_results_file_must_be_a_regular_unlocked_file(tmp_path, finished, capsys, monkeypatch):
    grid_path, good = finished
    grid = load_grid(grid_path)
    folder = tmp_path / "o" / "small"
    folder.mkdir(parents=True)
    results = folder / "results.jsonl"
    os.mkfifo(results)
    with pytest.raises(ModelFileError, match="not a regular file"):  # and never blocks
        run_sweep(grid, tmp_path / "o", progress=False)
    results.unlink()
    results.mkdir()
    assert main(["bench", "sweep", str(grid_path), "--out", str(tmp_path / "o")]) == 2
    assert str(results) in capsys.readouterr().err
    results.rmdir()
    (tmp_path / "real.jsonl").write_bytes(good)
    results.symlink_to(tmp_path / "real.jsonl")
    with pytest.raises(ModelFileError, match="is a symbolic link"):
        run_sweep(grid, tmp_path / "o", progress=False)
    results.unlink()
    # a second sweep into the same folder while one writes it
    results.write_bytes(good)
    with results.open("rb") as held:
        fcntl.flock(held, fcntl.LOCK_EX)
        with pytest.raises(ModelFileError, match="another sweep is writing to it"):
            run_sweep(grid, tmp_path / "o", progress=False)
    records, ran = run_sweep(grid, tmp_path / "o", progress=False)
    assert ran == 0 and len(records) == 3
    # over the byte cap: refused, not read into memory
    monkeypatch.setattr(sweep, "MAX_RESULTS_BYTES", len(good) - 1)
    with pytest.raises(ModelFileError, match=f"longer than {len(good) - 1:,} bytes"):
        run_sweep(grid, tmp_path / "o", progress=False)
    monkeypatch.undo()
    with results.open("r+b") as handle:
        handle.truncate(sweep.MAX_RESULTS_BYTES + 1)  # a sparse file of NUL bytes
    with pytest.raises(ModelFileError, match="line 4: longer than"):
        run_sweep(grid, tmp_path / "o", progress=False)


def test_results_are_written_whole_and_resume_exactly_once(tmp_path, finished):
    grid_path, good = finished
    grid = load_grid(grid_path)
    folder = tmp_path / "o" / "small"
    folder.mkdir(parents=True)
    results = folder / "results.jsonl"
    lines = good.splitlines(keepends=True)
    # one record twice (an earlier run's duplicate), a blank line, and a cut last line
    results.write_bytes(lines[0] + lines[0] + b"\n" + lines[1][:25])
    (folder / "results.csv").write_text("old")
    records, ran = run_sweep(grid, tmp_path / "o", progress=False)
    assert ran == 2 and [r["seed"] for r in records] == [0, 1, 2]
    written = results.read_bytes()
    assert written.startswith(lines[0] + lines[0] + b"\n") and written.endswith(b"\n")
    keys = [json.loads(line)["key"] for line in written.splitlines() if line.strip()]
    assert sorted(set(keys)) == sorted(t.key for t in grid.tasks) and len(keys) == 4
    with (folder / "results.csv").open(newline="") as handle:
        assert [r["seed"] for r in csv.DictReader(handle)] == ["0", "1", "2"]
    assert sorted(p.name for p in folder.iterdir()) == [
        "results.csv",
        "results.jsonl",
        "summary.md",
    ]  # no temporary file left behind
    mode = stat.S_IMODE((folder / "results.csv").stat().st_mode)
    assert mode & 0o044  # not mkstemp's private 0600


FAULT = """
name = "fault"
runs = 12
time_s = 0.25
problems = ["narrow-passage:main"]
[planners.RRT-Connect]
"""


def _descendants() -> set[int]:
    """This process's live descendants, but multiprocessing's resource tracker (one per
    interpreter, started with the first cluster, meant to outlive it)."""
    alive = set()
    for process in psutil.Process().children(recursive=True):
        try:
            if process.status() == psutil.STATUS_ZOMBIE:
                continue
            if "multiprocessing.resource_tracker" in " ".join(process.cmdline()):
                continue
        except psutil.NoSuchProcess:
            continue
        alive.add(process.pid)
    return alive


def test_a_worker_killed_mid_sweep_loses_no_row_and_repeats_none(tmp_path):
    """Each task runs into its 0.25 s cap (narrow-passage), so a worker is always busy when
    it is killed; the nanny restarts it and the scheduler runs its tasks again."""
    from distributed import default_client

    path = tmp_path / "grid.toml"
    path.write_text(FAULT)
    grid = load_grid(path)
    results = tmp_path / "o" / "fault" / "results.jsonl"
    before = _descendants()
    killed: dict[str, object] = {}

    def kill_a_busy_worker() -> None:
        deadline = time.monotonic() + 120
        while time.monotonic() < deadline and not killed:
            if results.exists() and results.read_bytes().count(b"\n") >= 1:
                client = default_client()
                pids = client.run(os.getpid)
                busy = [w for w, keys in client.processing().items() if keys and w in pids]
                worker = busy[0] if busy else next(iter(pids))
                killed["rows"] = results.read_bytes().count(b"\n")
                killed["pid"] = pids[worker]
                os.kill(pids[worker], signal.SIGKILL)
            time.sleep(0.02)

    killer = threading.Thread(target=kill_a_busy_worker, daemon=True)
    killer.start()
    records, ran = run_sweep(grid, tmp_path / "o", workers=2, progress=False)
    killer.join(timeout=10)
    assert killed, "no worker was killed"
    assert killed["rows"] < len(grid.tasks)  # the kill came mid-sweep
    keys = [json.loads(line)["key"] for line in results.read_text().splitlines()]
    assert sorted(keys) == sorted(t.key for t in grid.tasks)  # every task exactly once
    assert ran == len(grid.tasks) and [r["key"] for r in records] == [t.key for t in grid.tasks]
    # the cluster is gone: no process of it (the killed worker, its restart, the others)
    deadline = time.monotonic() + 20
    while (_descendants() - before) and time.monotonic() < deadline:
        time.sleep(0.2)
    assert not (_descendants() - before)
    assert killed["pid"] not in _descendants()
