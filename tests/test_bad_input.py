"""The bad-input catalogue: every case gets its error class from the API and, through the
command line, a clear one-line message and its exit code -- never a traceback, a hang or a
partial output file.

Each case builds its input in a fresh folder and gives (the ``bpfps`` arguments, the exit
code, a fragment of the message, an API call and the error class it raises). The API call
is the library function the command runs, so that both surfaces are pinned.
"""

from __future__ import annotations

import json
import os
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


def _scenario_case(body: str, fragment: str, error=errors.ModelFileError) -> Case:
    """``bpfps plan`` of a scenario file with ``body``; the API: loading it."""

    def build(tmp):
        path = _scenario(tmp, body)
        return ["plan", str(path), "--out", str(tmp / "out")], _load(path)

    return Case(build, 2, fragment, error)


def _robot_case(urdf_text: str, fragment: str, srdf_text=None, error=errors.ModelFileError):
    """``bpfps plan`` of a scenario whose robot is ``urdf_text`` (and ``srdf_text``)."""

    def build(tmp):
        path = _robot_scenario(tmp, urdf_text, srdf_text)
        return ["plan", str(path), "--out", str(tmp / "out")], _load(path)

    return Case(build, 2, fragment, error)


def _file_cases() -> dict[str, Case]:
    cases = {}
    scen, robot = _scenario_case, _robot_case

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
        "bench compare --groups of no robot": cli(
            ["bench", "compare", "--groups", "main,left_hand"], "left_hand"
        ),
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
        "plan --out D where D/joints.png is a folder": Case(
            lambda tmp: (
                (tmp / "out" / "joints.png").mkdir(parents=True),
                ["plan", "paper-table5", "--out", str(tmp / "out")],
                None,
            )[1:],
            2,
            "joints.png",
            None,
        ),
        "replay --out an existing folder": Case(
            lambda tmp: (
                (tmp / "r.html").mkdir(),
                ["replay", "PLAN", "--out", str(tmp / "r.html")],
                None,
            )[1:],
            2,
            "r.html",
            None,
        ),
        "unwritable --out (replay)": Case(
            lambda tmp: (["replay", "PLAN", "--out", "/proc/bpfps/r.html"], None),
            2,
            "--out",
            None,
        ),
    }


def _fifo(path: Path) -> Path:
    os.mkfifo(path)
    return path


def _dev_zero(path: Path) -> Path:
    path.symlink_to("/dev/zero")
    return path


def _edge_cases() -> dict[str, Case]:
    """Scenario fields of the wrong type, magnitudes out of bounds, special files."""
    cases = {}
    scen = _scenario_case

    def special(make, fragment, name="s.toml"):
        def build(tmp):
            path = make(tmp / name)
            return ["plan", str(path), "--out", str(tmp / "out")], _load(path)

        return Case(build, 2, fragment, errors.ModelFileError)

    cases["scenario: groups is a number"] = scen(
        'name = "x"\ngroups = 5\n', "groups must be a table"
    )
    cases["scenario: limits_deg is a list"] = scen(
        'name = "x"\nlimits_deg = [1, 2]\n', "limits_deg must be a table"
    )
    cases["scenario: step_rad is a string"] = scen('name = "x"\nstep_rad = "big"\n', "step_rad")
    cases["scenario: step_rad negative"] = scen('name = "x"\nstep_rad = -1.0\n', "step_rad")
    cases["scenario: step_rad a bool"] = scen('name = "x"\nstep_rad = true\n', "step_rad")
    cases["scenario: margin is a string"] = scen(
        'name = "x"\nsafety_margin_m = "5 mm"\n', "safety_margin_m"
    )
    cases["scenario: margin of 5 m"] = scen(
        'name = "x"\nsafety_margin_m = 5.0\n', "safety_margin_m", errors.OptionError
    )
    cases["scenario: name is a number"] = scen("name = 5\n", "name must be a string")
    cases["scenario: obstacles is a number"] = scen('name = "x"\nobstacles = 5\n', "obstacles")
    cases["scenario: sphere is a number"] = scen(
        'name = "x"\n[[obstacles]]\nname = "s"\nsphere = 5\n', "must be a table"
    )
    cases["scenario: obstacle name is a number"] = scen(
        'name = "x"\n[[obstacles]]\nname = 3\nsphere = { centre = [0, 0, 0], radius = 0.1 }\n',
        "obstacle name",
    )
    cases["scenario: a sphere of 1e300 m enclosing the robot"] = scen(
        'name = "x"\n[[obstacles]]\nname = "s"\n'
        "sphere = { centre = [1e300, 0, 0], radius = 1.1e300 }\n",
        "±1000 m",
        errors.OptionError,
    )
    cases["scenario: a capsule from -1e300 to 1e300"] = scen(
        'name = "x"\n[[obstacles]]\nname = "c"\n'
        "capsule = { start = [-1e300, 0, 0], end = [1e300, 0, 0], radius = 0.1 }\n",
        "±1000 m",
        errors.OptionError,
    )
    cases["scenario: a sphere radius of 1e9 m"] = scen(
        'name = "x"\n[[obstacles]]\nname = "s"\nsphere = { centre = [0, 0, 9], radius = 1e9 }\n',
        "≤ 1000",
        errors.OptionError,
    )
    cases["scenario: a box centre of strings"] = scen(
        'name = "x"\n[[obstacles]]\nname = "b"\nbox = { centre = ["a", 0, 0], size = [1, 1, 1] }\n',
        "box centre",
        errors.OptionError,
    )
    cases["scenario: a box rotation that is not one"] = scen(
        'name = "x"\n[[obstacles]]\nname = "b"\n'
        'box = { centre = [0, 0, 9], size = [1, 1, 1], rotation = [[1, 0], ["x"]] }\n',
        "rotation",
        errors.OptionError,
    )
    cases["scenario: 1001 obstacles"] = scen(
        'name = "x"\n'
        + "".join(
            f'[[obstacles]]\nname = "o{i}"\nsphere = {{ centre = [{i}, 0, 20], radius = 0.1 }}\n'
            for i in range(1001)
        ),
        "at most 1000",
        errors.OptionError,
    )
    cases["scenario: a start as a nested list"] = scen(
        GOOD_HEAD + "[groups.main]\nstart_deg = [[0, 0], 0, 0, 0, 0]\n", "list of numbers"
    )
    cases["scenario: problems is a table"] = scen(
        'name = "x"\n[problems]\na = 1\n', "problems must be an array"
    )
    cases["scenario: limits lower > upper"] = scen(
        'name = "x"\n[limits_deg]\nmain_joint2 = [45, -230]\n', "lower < upper", errors.OptionError
    )
    cases["scenario: limits of 1e300 deg"] = scen(
        'name = "x"\n[limits_deg]\nmain_joint2 = [-1e300, 1e300]\n', "±1000", errors.OptionError
    )
    cases["scenario: limits that are bools"] = scen(
        'name = "x"\n[limits_deg]\nmain_joint2 = [true, false]\n', "two numbers"
    )
    cases["scenario: a FIFO"] = special(_fifo, "FIFO")
    cases["scenario: a symlink to /dev/zero"] = special(_dev_zero, "a device")
    cases["scenario: a folder"] = special(lambda p: (p.mkdir(), p)[1], "a folder")
    return cases


def _urdf_cases() -> dict[str, Case]:
    """URDF content that urdfdom accepts wrongly or refuses only in C++ log lines."""
    robot = _robot_case

    def joint(
        attrs="", inner="<axis xyz='0 0 1'/><limit lower='-1' upper='1' effort='1' velocity='1'/>"
    ):
        return (
            "<robot name='r'><link name='a'/><link name='b'/>"
            f"<joint name='j' type='revolute' {attrs}><parent link='a'/><child link='b'/>"
            f"{inner}</joint></robot>"
        )

    def shape(geometry):
        return MINIMAL_URDF.replace(
            "<link name='b'/>",
            f"<link name='b'><collision><geometry>{geometry}</geometry></collision></link>",
        )

    def special_file(make, fragment, which):
        def build(tmp):
            if which == "urdf":
                path = _robot_scenario(tmp, MINIMAL_URDF)
                (tmp / "r.urdf").unlink()
                make(tmp / "r.urdf")
            elif which == "srdf":
                path = _robot_scenario(tmp, MINIMAL_URDF, "<robot name='r'/>")
                (tmp / "r.srdf").unlink()
                make(tmp / "r.srdf")
            else:  # a mesh
                make(tmp / "m.stl")
                path = _robot_scenario(tmp, shape(f"<mesh filename='file://{tmp / 'm.stl'}'/>"))
            return ["plan", str(path), "--out", str(tmp / "out")], _load(path)

        return Case(build, 2, fragment, errors.ModelFileError)

    chain = "".join(f"<link name='l{i}'/>" for i in range(1001)) + "".join(
        f"<joint name='j{i}' type='revolute'><parent link='l{i}'/><child link='l{i + 1}'/>"
        "<axis xyz='0 0 1'/><limit lower='-1' upper='1' effort='1' velocity='1'/></joint>"
        for i in range(1000)
    )
    return {
        "urdf: lower > upper": robot(
            joint(inner="<axis xyz='0 0 1'/><limit lower='1' upper='-1' effort='1' velocity='1'/>"),
            "lower 1.0 > upper -1.0",
        ),
        "urdf: a zero joint axis": robot(
            joint(inner="<axis xyz='0 0 0'/><limit lower='-1' upper='1' effort='1' velocity='1'/>"),
            "zero length",
        ),
        "urdf: a NaN axis": robot(
            joint(
                inner="<axis xyz='nan 0 1'/><limit lower='-1' upper='1' effort='1' velocity='1'/>"
            ),
            "finite",
        ),
        "urdf: a joint limit of 1e300": robot(
            joint(
                inner="<axis xyz='0 0 1'/><limit lower='-1e300' upper='1' effort='1' velocity='1'/>"
            ),
            "±1000",
        ),
        "urdf: an origin at inf": robot(
            joint(inner="<origin xyz='inf 0 0'/><axis xyz='0 0 1'/>"), "finite"
        ),
        "urdf: an origin of 1e300 m": robot(
            joint(inner="<origin xyz='1e300 0 0'/><axis xyz='0 0 1'/>"), "±1000"
        ),
        "urdf: a NaN box size": robot(shape("<box size='nan 1 1'/>"), "finite"),
        "urdf: a negative sphere radius": robot(shape("<sphere radius='-0.1'/>"), "must be > 0"),
        "urdf: a zero cylinder length": robot(
            shape("<cylinder radius='0.1' length='0'/>"), "must be > 0"
        ),
        "urdf: a box of 1e9 m": robot(shape("<box size='1e9 1 1'/>"), "≤ 1000"),
        "urdf: two shapes in one geometry": robot(
            shape("<box size='1 1 1'/><sphere radius='1'/>"), "exactly one shape"
        ),
        "urdf: zero links": robot("<robot name='r'/>", "no <link>"),
        "urdf: a loop": robot(
            "<robot name='r'><link name='a'/><link name='b'/>"
            "<joint name='j1' type='fixed'><parent link='a'/><child link='b'/></joint>"
            "<joint name='j2' type='fixed'><parent link='b'/><child link='a'/></joint></robot>",
            "one tree",
        ),
        "urdf: a duplicate joint": robot(
            "<robot name='r'><link name='a'/><link name='b'/><link name='c'/>"
            "<joint name='j' type='fixed'><parent link='a'/><child link='b'/></joint>"
            "<joint name='j' type='fixed'><parent link='b'/><child link='c'/></joint></robot>",
            "used twice",
        ),
        "urdf: a duplicate link": robot(
            "<robot name='r'><link name='a'/><link name='a'/></robot>", "link name 'a'"
        ),
        "urdf: a joint to a missing link": robot(
            "<robot name='r'><link name='a'/><joint name='j' type='fixed'><parent link='a'/>"
            "<child link='ghost'/></joint></robot>",
            "'ghost'",
        ),
        "urdf: a link with two parents": robot(
            "<robot name='r'><link name='a'/><link name='b'/><link name='c'/>"
            "<joint name='j1' type='fixed'><parent link='a'/><child link='c'/></joint>"
            "<joint name='j2' type='fixed'><parent link='b'/><child link='c'/></joint></robot>",
            "child of two joints",
        ),
        "urdf: a 1000-joint chain": robot(f"<robot name='c'>{chain}</robot>", "at most 100"),
        "urdf: a FIFO": special_file(_fifo, "FIFO", "urdf"),
        "urdf: a symlink to /dev/zero": special_file(_dev_zero, "a device", "urdf"),
        "srdf: a FIFO": special_file(_fifo, "FIFO", "srdf"),
        "mesh: a FIFO": special_file(_fifo, "FIFO", "mesh"),
        "mesh: a symlink to /dev/zero": special_file(_dev_zero, "a device", "mesh"),
        "mesh: garbage bytes": special_file(
            lambda p: (p.write_bytes(b"not a mesh\n"), p)[1], "Could not load resource", "mesh"
        ),
    }


#: The saved plan of the module's fixture (the plan-file cases edit a copy of it).
_SAVED: dict[str, Path] = {}


def _plan_file_cases() -> dict[str, Case]:
    """``plan.json`` files that are not what ``bpfps replay`` may trust."""
    from bpfps.dualarm.io import load_plan

    def edited(edit, fragment):
        def build(tmp):
            data = json.loads(_SAVED["plan"].read_text())
            edit(data)
            path = tmp / "plan.json"
            path.write_text(json.dumps(data))
            return ["replay", str(path), "--out", str(tmp / "r.html")], lambda: load_plan(path)

        return Case(build, 2, fragment, errors.ModelFileError)

    def special(make, fragment):
        def build(tmp):
            path = make(tmp / "plan.json")
            return ["replay", str(path), "--out", str(tmp / "r.html")], lambda: load_plan(path)

        return Case(build, 2, fragment, errors.ModelFileError)

    def traj(field, value):
        def edit(data):
            data["trajectories"]["main"][field] = value

        return edit

    def put(key, value):
        def edit(data):
            data[key] = value

        return edit

    def main_arm(key, value):
        def edit(data):
            data["arms"]["main"][key] = value

        return edit

    return {
        "plan.json: version true": edited(put("version", True), "version True"),
        "plan.json: version -7": edited(put("version", -7), "version -7"),
        "plan.json: waypoints of 5 columns": edited(
            traj("waypoints", [[0.0] * 5, [0.0] * 5]), "6 columns"
        ),
        "plan.json: a line index out of range": edited(
            traj("line_of_phase", [99] * 10), "line_of_phase"
        ),
        "plan.json: a phase of 1e12 s": edited(traj("dt", [1e12] * 10), "follow each other"),
        "plan.json: a trajectory with a NaN": edited(traj("u", [float("nan")] * 10), "u"),
        "plan.json: a string for an array": edited(traj("t0", "soon"), "t0"),
        "plan.json: trees that are strings": edited(main_arm("trees", "many"), "trees"),
        "plan.json: a tree parent after its node": edited(
            main_arm(
                "trees", [{"nodes_rad": [[0.0] * 6, [0.0] * 6], "parents": [1, 0], "size": 2}]
            ),
            "parent must come before",
        ),
        "plan.json: raw waypoints of the wrong width": edited(
            main_arm("raw_waypoints_rad", [[0.0, 1.0]]), "raw_waypoints_rad"
        ),
        "plan.json: a trajectory of a group the robot lacks": edited(
            lambda d: d["trajectories"].update(left=d["trajectories"]["main"]), "no group 'left'"
        ),
        "plan.json: a joint far outside its range": edited(
            traj("line_start", [[9.0] * 6] * 5), "outside"
        ),
        "plan.json: nested 100,000 deep": special(
            lambda p: (p.write_text("[" * 100_000 + "]" * 100_000), p)[1], "nested"
        ),
        "plan.json: a FIFO": special(_fifo, "FIFO"),
        "plan.json: a symlink to /dev/zero": special(_dev_zero, "a device"),
    }


CATALOGUE = {
    **_file_cases(),
    **_scene_cases(),
    **_cli_cases(),
    **_edge_cases(),
    **_urdf_cases(),
    **_plan_file_cases(),
}


def test_the_catalogue_has_at_least_90_cases():
    assert len(CATALOGUE) >= 90


@pytest.fixture(scope="module")
def saved_plan(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("saved")
    assert main(["plan", "paper-table5", "--out", str(out)]) == 0
    _SAVED["plan"] = out / "plan.json"
    return out / "plan.json"


@pytest.mark.parametrize("name", list(CATALOGUE))
def test_bad_input(name, tmp_path, capfd, saved_plan):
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
    captured = capfd.readouterr()  # file descriptors 1 and 2: C++ output too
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
        assert not [p for p in after - before if p.name.startswith(".")]  # no staging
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


def test_replay_does_not_trust_the_files_verdict(saved_plan, tmp_path):
    """A plan.json whose motion was swapped for the straight one through the obstacles and
    whose validation still says "free": the replay checks the motion again."""
    from bpfps.dualarm.io import load_plan, trajectory_to_dict
    from bpfps.dualarm.plan import straight_motion
    from bpfps.scenario import load_scenario

    scenario = load_scenario("paper-table5")
    straight = straight_motion(scenario.scene, scenario.starts, scenario.goals)
    data = json.loads(saved_plan.read_text())
    assert data["validation"]["free"] is True
    data["trajectories"] = {k: trajectory_to_dict(t) for k, t in straight.trajectories.items()}
    data["arms"] = {}
    path = tmp_path / "plan.json"
    path.write_text(json.dumps(data))
    loaded, _, _ = load_plan(path)
    assert loaded["validation_in_file"]["free"] is True
    assert loaded["validation"]["free"] is False
    assert loaded["validation"]["first_contact"] is not None


def test_a_problem_a_scenario_does_not_define_names_what_it_does():
    """A problem index out of range names the valid ones, and None (the scenario's own
    start and goal) where it defines none, not a reversed range such as "0..-1"."""
    from bpfps.scenario import load_scenario

    paper = load_scenario("paper-table5")
    assert not paper.problems
    with pytest.raises(errors.UnknownNameError) as caught:
        paper.endpoints("main", 0)
    assert "0..-1" not in str(caught.value)
    assert "None (the scenario's own start and goal)" in str(caught.value)
    shelf = load_scenario("panda-spheres-bin")
    with pytest.raises(errors.UnknownNameError, match=r"0\.\.29, None"):
        shelf.endpoints(shelf.group, 30)
