"""The bad-input catalogue: every case gets its error class from the API and, through the
command line, a clear one-line message and its exit code -- never a traceback, a hang or a
partial output file.

Each case builds its input in a fresh folder and gives (the ``bpfps`` arguments, the exit
code, a fragment of the message, an API call and the error class it raises). The API call
is the library function the command runs, so that both surfaces are pinned.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import pytest

from bpfps import errors
from bpfps.cli import main

GOOD_HEAD = """name = "bad"
[limits_deg]
main_joint2 = [-230, 45]
main_joint4 = [-110, 180]
main_joint5 = [-100, 150]
slave_joint2 = [-230, 45]
slave_joint4 = [-110, 180]
slave_joint5 = [-100, 150]
"""
GROUPS = """
[groups.main]
start_deg = [30, -225, 0, 180, 135, 150]
goal_deg = [135, -230, 15, 180, 150, 45]
[groups.slave]
start_deg = [-45, -225, 15, 180, 140, 135]
goal_deg = [-150, -225, 0, 180, 135, -30]
"""
MINIMAL_URDF = (
    "<robot name='r'><link name='a'/><link name='b'/><joint name='j' type='revolute'>"
    "<parent link='a'/><child link='b'/><axis xyz='0 0 1'/>"
    "<limit lower='-1' upper='1' effort='1' velocity='1'/></joint></robot>"
)
BOMB = (
    '<?xml version="1.0"?><!DOCTYPE r [<!ENTITY a "aaaaaaaaaa">'
    '<!ENTITY b "&a;&a;&a;&a;&a;&a;&a;&a;&a;&a;"><!ENTITY c "&b;&b;&b;&b;&b;&b;&b;&b;&b;&b;">]>'
    "<robot name='r'>&c;</robot>"
)


def _scenario(tmp: Path, body: str, name: str = "s.toml") -> Path:
    path = tmp / name
    path.write_text(body, encoding="utf-8")
    return path


def _robot_scenario(tmp: Path, urdf_text: str, srdf_text: str | None = None) -> Path:
    (tmp / "r.urdf").write_text(urdf_text, encoding="utf-8")
    lines = ['name = "bad"', "[robot]", 'urdf = "r.urdf"']
    if srdf_text is not None:
        (tmp / "r.srdf").write_text(srdf_text, encoding="utf-8")
        lines.append('srdf = "r.srdf"')
    return _scenario(tmp, "\n".join(lines) + "\n")


def _load(path):
    from bpfps.scenario import load_scenario

    return lambda: load_scenario(path)


def _plan(path, **kw):
    from bpfps.dualarm.command import run

    return lambda: run(str(path), out=str(path.parent / "out"), **kw)


@dataclass
class Case:
    """argv builder (tmp → (argv, api call)), exit code, message fragment, error class."""

    build: Callable[[Path], tuple[list[str], Callable[[], object] | None]]
    exit_code: int
    fragment: str
    error: type[Exception] | None


def _file_cases() -> dict[str, Case]:
    cases = {}

    def scen(body, fragment, error=errors.ModelFileError):
        def build(tmp):
            path = _scenario(tmp, body)
            return ["plan", str(path), "--out", str(tmp / "out")], _load(path)

        return Case(build, 2, fragment, error)

    def robot(urdf_text, fragment, srdf_text=None, error=errors.ModelFileError):
        def build(tmp):
            path = _robot_scenario(tmp, urdf_text, srdf_text)
            return ["plan", str(path), "--out", str(tmp / "out")], _load(path)

        return Case(build, 2, fragment, error)

    cases["scenario: malformed TOML"] = scen('name = "x\n', "not valid TOML")
    cases["scenario: huge file"] = scen("# " + "x" * 1_100_000 + "\nname = 'x'\n", "bytes")

    def not_utf8(tmp):
        path = tmp / "s.toml"
        path.write_bytes(b"name = '\xff\xfe'\n")
        return ["plan", str(path), "--out", str(tmp / "out")], _load(path)

    cases["scenario: not UTF-8"] = Case(not_utf8, 2, "UTF-8", errors.ModelFileError)
    cases["scenario: unknown top key"] = scen('name = "x"\nobstacle = []\n', "unknown keys")
    cases["scenario: missing name"] = scen("description = 'x'\n", "missing key 'name'")
    cases["scenario: group the robot lacks"] = scen(
        'name = "x"\n[groups.left_arm]\nstart_deg = [0]\n', "left_arm", errors.UnknownNameError
    )
    cases["scenario: limits not numbers"] = scen(
        'name = "x"\n[limits_deg]\nmain_joint2 = ["a", 3]\n', "two numbers"
    )
    cases["scenario: start not numbers"] = scen(
        GOOD_HEAD + '[groups.main]\nstart_deg = ["a", 0, 0, 0, 0, 0]\n', "list of numbers"
    )
    cases["scenario: start with 5 values"] = scen(
        GOOD_HEAD + "[groups.main]\nstart_deg = [0, 0, 0, 0, 0]\n",
        "5",
        errors.ConfigurationShapeError,
    )
    cases["scenario: NaN in a start"] = scen(
        GOOD_HEAD + "[groups.main]\nstart_deg = [nan, 0, 0, 0, 0, 0]\n",
        "finite",
        errors.NonFiniteConfigurationError,
    )
    cases["scenario: inf in a goal"] = scen(
        GOOD_HEAD + "[groups.main]\ngoal_deg = [inf, 0, 0, 0, 0, 0]\n",
        "finite",
        errors.NonFiniteConfigurationError,
    )
    cases["scenario: joint out of range"] = scen(
        GOOD_HEAD + "[groups.main]\nstart_deg = [0, 0, 0, 0, 170, 0]\n",
        "main_joint5",
        errors.JointLimitError,
    )
    cases["scenario: zero sphere radius"] = scen(
        'name = "x"\n[[obstacles]]\nname = "s"\nsphere = { centre = [0, 0, 0], radius = 0 }\n',
        "radius",
        errors.OptionError,
    )
    cases["scenario: negative box size"] = scen(
        'name = "x"\n[[obstacles]]\nname = "b"\nbox = { centre = [0, 0, 0], size = [1, -1, 1] }\n',
        "size",
        errors.OptionError,
    )
    cases["scenario: zero capsule radius"] = scen(
        'name = "x"\n[[obstacles]]\nname = "c"\n'
        "capsule = { start = [0, 0, 0], end = [0, 0, 1], radius = 0.0 }\n",
        "radius",
        errors.OptionError,
    )
    cases["scenario: duplicate obstacle names"] = scen(
        'name = "x"\n[[obstacles]]\nname = "s"\nsphere = { centre = [0, 0, 0], radius = 0.1 }\n'
        '[[obstacles]]\nname = "s"\nsphere = { centre = [1, 0, 0], radius = 0.1 }\n',
        "'s'",
        errors.DuplicateNameError,
    )
    cases["scenario: obstacle with two shapes"] = scen(
        'name = "x"\n[[obstacles]]\nname = "s"\nsphere = { centre = [0, 0, 0], radius = 0.1 }\n'
        "box = { centre = [0, 0, 0], size = [1, 1, 1] }\n",
        "exactly one of",
    )
    cases["scenario: unknown generated robot"] = scen(
        'name = "x"\n[robot]\ngenerated = "puma999"\n', "puma999", errors.UnknownNameError
    )
    cases["urdf: malformed"] = robot("<robot name='r'><link", "not well-formed")
    cases["urdf: entity expansion"] = robot(BOMB, "DOCTYPE")
    cases["urdf: huge"] = robot("<robot name='r'>" + " " * 5_100_000 + "</robot>", "bytes")
    cases["urdf: wrong root"] = robot("<model name='r'/>", "expected <robot>")
    cases["urdf: missing mesh"] = robot(
        MINIMAL_URDF.replace(
            "<link name='b'/>",
            "<link name='b'><collision><geometry><mesh filename='package://nowhere/m.stl'/>"
            "</geometry></collision></link>",
        ),
        "package_dirs",
    )
    cases["urdf: planar joint"] = robot(
        MINIMAL_URDF.replace("type='revolute'", "type='planar'"), "cannot be planned"
    )
    cases["srdf: malformed"] = robot(MINIMAL_URDF, "not well-formed", "<robot name='r'><group")
    cases["srdf: entity expansion"] = robot(MINIMAL_URDF, "DOCTYPE", BOMB)
    cases["srdf: huge"] = robot(
        MINIMAL_URDF, "bytes", "<robot name='r'>" + " " * 5_100_000 + "</robot>"
    )
    cases["urdf: the file is missing"] = Case(
        lambda tmp: (
            ["plan", str(_scenario(tmp, 'name = "x"\n[robot]\nurdf = "gone.urdf"\n'))],
            _load(tmp / "s.toml"),
        ),
        2,
        "cannot read",
        errors.ModelFileError,
    )
    return cases


def _scene_cases() -> dict[str, Case]:
    cases = {}

    def plan_case(extra_toml, exit_code, fragment, error=None, argv_extra=(), **run_kw):
        def build(tmp):
            path = _scenario(tmp, GOOD_HEAD + extra_toml + GROUPS)
            argv = ["plan", str(path), "--out", str(tmp / "out"), *argv_extra]
            return argv, (_plan(path, **run_kw) if error else None)

        return Case(build, exit_code, fragment, error)

    cases["an obstacle enclosing the start"] = plan_case(
        '[[obstacles]]\nname = "blob"\n'
        "sphere = { centre = [-0.466, 0.058, 0.014], radius = 0.03 }\n",
        2,
        "start",
    )
    cases["an obstacle enclosing the goal"] = plan_case(
        '[[obstacles]]\nname = "blob"\n'
        "sphere = { centre = [0.489, 0.223, -0.011], radius = 0.03 }\n",
        2,
        "goal",
    )

    def self_collision(tmp):
        path = _scenario(
            tmp,
            'name = "fold"\n[robot]\nexample = "panda"\nconvex = true\ngroup = "arm"\n'
            "[groups.arm]\nstart_deg = [-112.7, 94.9, 5.3, -156.1, 41.0, 166.8, 37.5]\n"
            "goal_deg = [0, -45, 0, -135, 0, 90, 45]\n",
        )
        return ["plan", str(path), "--out", str(tmp / "out")], None

    cases["a start in self-collision (Panda link 6 in its base)"] = Case(
        self_collision, 2, "panda_link0_0–panda_link6_0", None
    )
    cases["a time cap of 0"] = plan_case(
        "", 2, "--time", errors.OptionError, ("--time", "0"), max_time_s=0.0
    )
    cases["no plan within a tiny cap: exit 3 with the status"] = Case(
        lambda tmp: (["plan", "paper-table5", "--time", "0.0005", "--out", str(tmp / "o")], None),
        3,
        "time cap",
        None,
    )
    return cases


def _cli_cases() -> dict[str, Case]:
    def cli(argv, fragment, exit_code=2):
        return Case(
            lambda tmp: ([a.replace("TMP", str(tmp)) for a in argv], None),
            exit_code,
            fragment,
            None,
        )

    return {
        "unknown scenario": Case(
            lambda tmp: (["plan", "nowhere"], _load("nowhere")),
            2,
            "nowhere",
            errors.UnknownNameError,
        ),
        "unknown planner": Case(
            lambda tmp: (
                ["plan", "paper-table5", "--planner", "Dijkstra", "--out", str(tmp / "o")],
                lambda: __import__("bpfps.dualarm.command", fromlist=["x"]).options_for(
                    "Dijkstra", "prioritised"
                ),
            ),
            2,
            "Dijkstra",
            errors.UnknownNameError,
        ),
        "--seed -1 (plan)": cli(["plan", "paper-table5", "--seed", "-1"], "--seed"),
        "--seed -1 (bench table4)": cli(["bench", "table4", "--seed", "-1"], "--seed"),
        "--seed x (demo)": cli(["demo", "--seed", "x"], "--seed"),
        "bench checks --samples 0": cli(["bench", "checks", "--samples", "0"], "--samples"),
        "bench checks --repeat 0": cli(["bench", "checks", "--repeat", "0"], "--repeat"),
        "bench arm --step 0": cli(["bench", "arm", "--step", "0"], "--step"),
        "bench arm --connect -1": cli(["bench", "arm", "--connect", "-1"], "--connect"),
        "bench compare --time nan": cli(["bench", "compare", "--time", "nan"], "--time"),
        "replay --fps 0": cli(["replay", "TMP/plan.json", "--fps", "0"], "--fps"),
        "replay a file that is not a plan": Case(
            lambda tmp: (
                ["replay", str(_scenario(tmp, '{"schema": "other"}', "p.json"))],
                lambda: __import__("bpfps.dualarm.io", fromlist=["x"]).load_plan(tmp / "p.json"),
            ),
            2,
            "not a bpfps.plan",
            errors.ModelFileError,
        ),
        "unwritable --out (plan)": cli(
            ["plan", "paper-table5", "--out", "/proc/bpfps/out"], "--out"
        ),
        "unwritable --out (bench table4)": cli(
            ["bench", "table4", "--runs", "1", "--out", "/proc/bpfps/t4", "--quiet"], "/proc"
        ),
        "unwritable --out (replay)": Case(
            lambda tmp: (["replay", "PLAN", "--out", "/proc/bpfps/r.html"], None),
            2,
            "--out",
            None,
        ),
    }


CATALOGUE = {**_file_cases(), **_scene_cases(), **_cli_cases()}


def test_the_catalogue_has_at_least_30_cases():
    assert len(CATALOGUE) >= 30


@pytest.fixture(scope="module")
def saved_plan(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("saved")
    assert main(["plan", "paper-table5", "--out", str(out)]) == 0
    return out / "plan.json"


@pytest.mark.parametrize("name", list(CATALOGUE))
def test_bad_input(name, tmp_path, capsys, saved_plan):
    case = CATALOGUE[name]
    argv, api = case.build(tmp_path)
    argv = [a.replace("PLAN", str(saved_plan)) for a in argv]
    before = set(tmp_path.rglob("*"))
    start = time.perf_counter()
    try:
        code = main(argv)
    except SystemExit as exc:  # argparse's own exit, after its one line
        code = exc.code
    elapsed = time.perf_counter() - start
    captured = capsys.readouterr()
    err = captured.err.strip()
    assert code == case.exit_code, (name, code, err)
    assert "Traceback" not in captured.err + captured.out
    assert elapsed < 60, elapsed
    if code == 2:
        assert len(err.splitlines()) == 1, err
        assert "error" in err and case.fragment in err, err
        # nothing new but the inputs themselves: no partial output
        after = set(tmp_path.rglob("*"))
        assert not {p for p in after - before if "out" in p.parts or p.suffix == ".html"}
    else:
        assert case.fragment in err
    if case.error is not None:
        with pytest.raises(case.error):
            api()


def test_an_unreachable_goal_ends_at_the_cap_with_its_status():
    """A goal sealed inside a shell of spheres: every planner gives up at its time cap."""
    from bpfps.planner import BPFPSOptions, PlanStatus, RRTConnectOptions, plan
    from bpfps.planner.pointspace import enclosed_goal_problem

    problem = enclosed_goal_problem()
    for options in (BPFPSOptions(max_time_s=0.5), RRTConnectOptions(max_time_s=0.5)):
        t = time.perf_counter()
        result = plan(problem, options, rng=0)
        assert result.status is PlanStatus.TIME_CAP
        assert time.perf_counter() - t < 0.5 * 1.1 + 0.05


def test_repulsion_of_a_stale_checker_raises(table5):
    from bpfps.field import WitnessRepulsion

    checker = table5.scene.checker("main", fixed=table5.full_configuration("start"))
    field = WitnessRepulsion(checker)
    q = table5.starts["main"]
    field.repulsion(q)
    table5.scene.add_sphere("new", [0.3, 0.3, 0.3], 0.05)
    with pytest.raises(errors.StaleCheckerError):
        field.repulsion(q)
    with pytest.raises(errors.StaleCheckerError):
        field.clearance(q)
