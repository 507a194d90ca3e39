"""Signals, a full disk and the C++ loggers, tested on the real command in a child process.

Each test runs ``bpfps`` as a subprocess and reads its file descriptor 2 (pytest's capsys
never sees what C++ writes there). What a user depends on: SIGINT and SIGTERM end the
command with 130 or 143 and one line, with no partial file and no child process left (the
meshcat server included); a full disk is a clear error with nothing half-written.
"""

from __future__ import annotations

import json
import resource
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

BPFPS = [sys.executable, "-m", "bpfps.cli"]


def _children(pid: int) -> set[int]:
    """Every live descendant of ``pid`` (from /proc)."""
    parents: dict[int, int] = {}
    for entry in Path("/proc").iterdir():
        if entry.name.isdigit():
            try:
                fields = (entry / "stat").read_text().rsplit(")", 1)[1].split()
            except OSError:
                continue
            parents[int(entry.name)] = int(fields[1])
    found, frontier = set(), {pid}
    while frontier:
        frontier = {child for child, parent in parents.items() if parent in frontier} - found
        found |= frontier
    return found


def _alive(pid: int) -> bool:
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except OSError:
        return False
    return state != "Z"


def _leftovers(folder: Path) -> list[Path]:
    """Hidden staging files and folders the toolkit writes before moving into place."""
    return [p for p in folder.rglob(".*") if p.name.startswith((".bpfps-", ".plan.json", ".r"))]


@pytest.fixture(scope="module")
def plan_file(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("plan")
    subprocess.run(
        [*BPFPS, "plan", "paper-table5", "--out", str(out)], check=True, capture_output=True
    )
    return out / "plan.json"


@pytest.mark.parametrize(("sig", "code"), [(signal.SIGTERM, 143), (signal.SIGINT, 130)])
def test_a_signal_stops_the_live_replay_and_its_server(plan_file, sig, code):
    proc = subprocess.Popen(
        [*BPFPS, "replay", str(plan_file), "--live", "--no-trees"],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    deadline = time.monotonic() + 120
    line = ""
    while "meshcat serves" not in line and time.monotonic() < deadline:
        line = proc.stdout.readline()
        assert line or proc.poll() is None, proc.stderr.read()
    assert "meshcat serves" in line
    servers = _children(proc.pid)
    assert servers, "the live replay runs its server in a child process"
    proc.send_signal(sig)
    assert proc.wait(timeout=30) == code
    err = proc.stderr.read().strip()
    assert len(err.splitlines()) == 1 and "bpfps:" in err, err
    time.sleep(0.5)
    assert not [pid for pid in servers if _alive(pid)], "the meshcat server outlived the command"


def test_sigkill_of_the_command_takes_the_server_down(plan_file):
    """Even SIGKILL, which runs no cleanup, leaves no server: it dies with its parent."""
    proc = subprocess.Popen(
        [*BPFPS, "replay", str(plan_file), "--live", "--no-trees"],
        stdout=subprocess.PIPE,
        stderr=subprocess.DEVNULL,
        text=True,
    )
    line = ""
    while "meshcat serves" not in line:
        line = proc.stdout.readline()
        assert line, "the replay ended before serving"
    servers = _children(proc.pid)
    proc.kill()
    proc.wait(timeout=30)
    deadline = time.monotonic() + 10
    while any(_alive(p) for p in servers) and time.monotonic() < deadline:
        time.sleep(0.2)
    assert not [pid for pid in servers if _alive(pid)]


@pytest.mark.parametrize("delay_s", [0.8, 1.6, 2.2, 2.4, 2.6, 2.8, 3.2])
def test_sigterm_during_plan_leaves_whole_files_or_none(tmp_path, delay_s):
    """SIGTERM at several moments of ``bpfps plan --out``: exit 143 (or 0 when it was done)
    and the folder holds either nothing or a whole plan (plan.json reads), never a part."""
    out = tmp_path / "out"
    proc = subprocess.Popen(
        [*BPFPS, "plan", "paper-table5", "--out", str(out)],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
        text=True,
    )
    time.sleep(delay_s)
    proc.send_signal(signal.SIGTERM)
    code = proc.wait(timeout=60)
    err = proc.stderr.read().strip()
    assert code in (0, 143), (code, err)
    if code == 143:
        assert len(err.splitlines()) == 1 and "SIGTERM" in err, err
    files = sorted(p.name for p in out.iterdir()) if out.exists() else []
    assert files in ([], ["joints.png", "plan.json"]), files
    if files:
        assert json.loads((out / "plan.json").read_text())["schema"] == "bpfps.plan"
    assert not _leftovers(tmp_path)


def _with_a_small_disk(argv: list[str], limit: int) -> str:
    """Run ``bpfps`` with files capped at ``limit`` bytes (RLIMIT_FSIZE: writes past it
    fail as on a full disk); its exit must be 2 with one line, returned."""

    def set_limit() -> None:
        resource.setrlimit(resource.RLIMIT_FSIZE, (limit, limit))

    proc = subprocess.run(
        [*BPFPS, *argv], capture_output=True, text=True, preexec_fn=set_limit, timeout=300
    )
    err = proc.stderr.strip()
    assert proc.returncode == 2, err
    assert len(err.splitlines()) == 1, err
    return err


def test_a_sigterm_inside_llvms_callbacks_is_taken_again_once_out_of_them():
    """numba loads a kernel through LLVM, which calls back into Python by ctypes; an
    exception raised in such a callback is dropped and LLVM crashes on what it left (a
    segfault where exit 143 was due, seen at one moment of a plan's start). Inside
    llvmlite's code the handler raises nothing and the signal comes again a moment later."""
    import os
    import threading

    import llvmlite

    from bpfps import cli

    # a function whose code is llvmlite's, as its object cache's callbacks are
    stand_in = os.path.join(os.path.dirname(llvmlite.__file__), "callback_stand_in.py")
    space = {"sys": sys}
    exec(compile("def callback(f):\n    return f(sys._getframe())\n", stand_in, "exec"), space)
    assert space["callback"](cli._in_llvm_callback) is True
    assert cli._in_llvm_callback(sys._getframe()) is False
    again = threading.Event()
    previous = signal.signal(signal.SIGTERM, lambda *_: again.set())
    try:
        # inside: no Terminated, the signal raised again (to the handler of that time)
        space["callback"](lambda frame: cli._on_sigterm(signal.SIGTERM, frame))
        deadline = time.monotonic() + 5.0
        while not again.is_set() and time.monotonic() < deadline:
            time.sleep(0.01)  # the main thread runs the handler between bytecodes
        assert again.is_set()
        with pytest.raises(cli.Terminated):  # outside: at once
            cli._on_sigterm(signal.SIGTERM, sys._getframe())
    finally:
        signal.signal(signal.SIGTERM, previous)


def test_a_full_disk_is_a_clear_error_and_nothing_half_written(tmp_path):
    out = tmp_path / "out"  # plan.json is about 340 kB
    err = _with_a_small_disk(["plan", "paper-table5", "--out", str(out)], 50_000)
    assert "File too large" in err, err
    assert not out.exists() or not list(out.iterdir())
    assert not _leftovers(tmp_path)


def test_a_full_disk_during_replay_export_leaves_no_staging_file(plan_file, tmp_path):
    _with_a_small_disk(["replay", str(plan_file), "--out", str(tmp_path / "r.html")], 200_000)
    assert list(tmp_path.iterdir()) == []


URDF_ERRORS = {
    "zero links": ("<robot name='r'/>", "no <link>"),
    "a loop": (
        "<robot name='r'><link name='a'/><link name='b'/>"
        "<joint name='j1' type='fixed'><parent link='a'/><child link='b'/></joint>"
        "<joint name='j2' type='fixed'><parent link='b'/><child link='a'/></joint></robot>",
        "one tree",
    ),
    "a duplicate joint": (
        "<robot name='r'><link name='a'/><link name='b'/><link name='c'/>"
        "<joint name='j' type='fixed'><parent link='a'/><child link='b'/></joint>"
        "<joint name='j' type='fixed'><parent link='b'/><child link='c'/></joint></robot>",
        "used twice",
    ),
    "a NaN box": (
        "<robot name='r'><link name='a'><collision><geometry><box size='nan 1 1'/>"
        "</geometry></collision></link></robot>",
        "finite",
    ),
}


@pytest.mark.parametrize("name", list(URDF_ERRORS))
def test_a_bad_urdf_says_one_line_on_fd_2(tmp_path, name):
    """urdfdom's C++ lines never reach the terminal: one line of ours, naming the file."""
    text, fragment = URDF_ERRORS[name]
    urdf = tmp_path / "r.urdf"
    urdf.write_text(text)
    proc = subprocess.run([*BPFPS, "robot", str(urdf)], capture_output=True, text=True, timeout=120)
    err = proc.stderr.strip()
    assert proc.returncode == 2, err
    assert len(err.splitlines()) == 1, err
    assert str(urdf) in err and fragment in err, err


def test_a_garbage_mesh_is_named_with_what_was_wrong(tmp_path):
    mesh = tmp_path / "m.stl"
    mesh.write_bytes(b"this is not a mesh\n")
    urdf = tmp_path / "r.urdf"
    urdf.write_text(
        "<robot name='r'><link name='a'/><link name='b'><collision><geometry>"
        f"<mesh filename='file://{mesh}'/></geometry></collision></link>"
        "<joint name='j' type='revolute'><parent link='a'/><child link='b'/>"
        "<axis xyz='0 0 1'/><limit lower='-1' upper='1' effort='1' velocity='1'/></joint></robot>"
    )
    proc = subprocess.run([*BPFPS, "robot", str(urdf)], capture_output=True, text=True, timeout=120)
    err = proc.stderr.strip()
    assert proc.returncode == 2, err
    assert len(err.splitlines()) == 1, err
    assert str(mesh) in err and "assimp.cpp" not in err, err


def test_the_cli_runs_as_a_module():
    proc = subprocess.run([*BPFPS, "--help"], capture_output=True, text=True, timeout=60)
    assert proc.returncode == 0 and "plan" in proc.stdout


_ENTRY = "import sys; sys.argv = ['bpfps', *sys.argv[1:]]; from bpfps.cli import entry; entry()"


def test_the_command_ends_without_the_teardown_yet_flushes_and_runs_its_exit_handlers():
    """The console command skips the interpreter's teardown (``os._exit``): what it printed
    into a pipe still arrives, the exit handlers still run, and the status is the command's."""
    handler = "import atexit; atexit.register(lambda: print('exit handler ran')); "
    proc = subprocess.run(
        [sys.executable, "-c", handler + _ENTRY, "scenarios"],
        capture_output=True,
        text=True,
        timeout=120,
    )
    lines = proc.stdout.splitlines()
    assert proc.returncode == 0, proc.stderr
    assert any(line.startswith("paper-table5: ") for line in lines), lines
    assert lines[-1] == "exit handler ran", lines
    bad = subprocess.run(
        [sys.executable, "-c", _ENTRY, "plan", "no-such-scenario"],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert bad.returncode == 2 and "unknown scenario 'no-such-scenario'" in bad.stderr


def test_the_command_waits_for_a_thread_that_is_not_a_daemon():
    thread = (
        "import threading, time; threading.Thread("
        "target=lambda: (time.sleep(0.3), print('thread done', flush=True))).start(); "
    )
    proc = subprocess.run(
        [sys.executable, "-c", thread + _ENTRY, "--help"],
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert proc.returncode == 0 and "thread done" in proc.stdout, proc.stderr
