"""Shipped and user scenarios: TOML files naming obstacles, limits and start/goal pairs.

A scenario file documents itself (comments explain every deviation from the source it
reproduces). Format::

    name = "..."                 # required
    description = "..."
    safety_margin_m = 0.002      # optional, default 0
    step_rad = 0.1               # optional: the scenario's planning step
    [limits_deg]                 # optional: joint ranges widened for this scenario only
    main_joint4 = [-110, 180]
    [[obstacles]]                # sphere / box / capsule, metres
    name = "sphere1"
    sphere = { centre = [0, 0, 0], radius = 0.1 }
    # box = { centre = [...], size = [...] }   capsule = { start = [...], end = [...], radius = r }
    [groups.main]                # start and goal per joint group, degrees (a planned
                                 # prismatic joint's entry: metres)
    start_deg = [...]
    goal_deg = [...]
    [groups.slave]               # or a pose goal: where the group's flange must be
    start_deg = [...]
    goal_pose = { position = [0.4, 0.1, 0.3], rpy_deg = [180, 0, 0] }
    # goal_pose keys: position (m), rpy_deg (optional: any orientation without it),
    # frame (default: the group's tip frame), free_axis ("x", "y" or "z": free spin),
    # relative_to (a frame of another group: position and rotation in it, e.g.
    # "main_flange"), position_tolerance_m, rotation_tolerance_deg
    [[problems]]                 # optional: more start/goal pairs of the planned group,
    start_deg = [...]            # degrees (a benchmark's problem set; the first is the
    goal_deg = [...]             # group's start and goal when [groups] gives none)
    [[steps]]                    # optional: motions chained on one clock from the starts,
    kind = "move"                # which `bpfps plan` runs instead of the goals: a task's
    arm = "main"                 # move, line and home steps (bpfps.dualarm.task), e.g. an
    to = { position = [0.4, 0.1, 0.1], rpy_deg = [180, 0, 0] }   # approach pose, then
    [[steps]]                    # a straight insert
    kind = "line"
    arm = "main"
    by = [0.0, 0.0, -0.08]

The robot is the generated dual PUMA560 unless a ``[robot]`` section says otherwise::

    [robot]
    generated = "dual_puma560"   # or "puma560"; or:
    example = "panda"            # an example-robot-data robot (meshes resolved); or:
    spherized = "panda"          # a shipped spherized robot (panda, baxter: VAMP's spheres); or:
    urdf = "my_robot.urdf"       # paths relative to the scenario file
    srdf = "my_robot.srdf"
    package_dirs = ["meshes"]    # where package:// URIs resolve
    convex = true                # convex hulls for mesh bodies (faster, conservative)
    capsules = true              # or: a capsule around every body (kernel speed; not with convex)
    spheres = 16                 # or: about 16 spheres containing each body (kernel speed)
    locked = { head_pan = 0.0 }  # joints held at fixed values (prismatic ones: at 0)
    plan_prismatic = ["rail"]    # prismatic joints planned (metres) instead of locked
    self_collisions = "auto"     # or "srdf": only the SRDF's disabled pairs (see RobotModel)
    group = "arm"                # the group to plan (default: main, or the only one)
    [robot.groups]               # extra joint groups
    left_arm = ["left_s0", "left_s1", ...]
"""

from __future__ import annotations

import math
import tomllib
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path

import numpy as np

from bpfps.errors import BpfpsError, ModelFileError, OptionError, UnknownNameError
from bpfps.files import read_text
from bpfps.ik import PoseTarget
from bpfps.model import AUTO_LOCKED_TYPES, JointGroup, RobotModel, load_dual_arm
from bpfps.scene import MAX_EXTENT_M, Box, Capsule, Obstacle, Scene, Sphere

_TOP_KEYS = {
    "robot",
    "name",
    "description",
    "safety_margin_m",
    "step_rad",
    "limits_deg",
    "obstacles",
    "groups",
    "problems",
    "steps",
}
_ROBOT_KEYS = {
    "generated",
    "example",
    "spherized",
    "urdf",
    "srdf",
    "package_dirs",
    "convex",
    "capsules",
    "spheres",
    "locked",
    "self_collisions",
    "group",
    "groups",
    "plan_prismatic",
}
#: Largest scenario file accepted, bytes.
MAX_SCENARIO_BYTES = 1_000_000
#: Largest planning step a scenario may give, rad.
MAX_STEP_RAD = 2 * np.pi
_SHAPES = {
    "sphere": (Sphere, {"centre", "radius"}),
    "box": (Box, {"centre", "size"}),
    "capsule": (Capsule, {"start", "end", "radius"}),
}


@dataclass
class Scenario:
    """A loaded scenario.

    Attributes:
        name, description: from the file.
        scene: the scene (robot with the scenario's limits, obstacles, margin).
        starts, goals: group name → configuration, rad.
        goal_poses: group name → :class:`~bpfps.ik.PoseTarget` (``goal_pose``), for
            groups given a pose instead of a goal configuration.
        step_rad: the scenario's planning step, rad (None when not given).
        limits_deg: joints whose range the scenario widened, degrees.
        path: the file it came from.
        group: the group to plan (``[robot] group``; default ``main``, or the only group
            with a start and a goal).
        problems: the ``[[problems]]``: (start, goal) pairs of ``group``, rad.
        has_steps: the file has ``[[steps]]`` (motions chained from the starts, which
            :func:`bpfps.dualarm.task.load_task` reads and ``bpfps plan`` runs).
    """

    name: str
    description: str
    scene: Scene
    starts: dict[str, np.ndarray] = field(default_factory=dict)
    goals: dict[str, np.ndarray] = field(default_factory=dict)
    goal_poses: dict[str, PoseTarget] = field(default_factory=dict)
    step_rad: float | None = None
    limits_deg: dict[str, tuple[float, float]] = field(default_factory=dict)
    path: Path | None = None
    group: str = "main"
    problems: list[tuple[np.ndarray, np.ndarray]] = field(default_factory=list)
    has_steps: bool = False

    @property
    def robot(self) -> RobotModel:
        return self.scene.robot

    def endpoints(
        self, group: str, problem: int | None = None
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(start, goal, fixed) of planning ``group`` in this scenario, rad.

        A group made of others (``both``) takes their starts and goals; a member group
        without a goal (an arm held still) keeps its start as its goal. ``fixed`` is the
        full start configuration (it gives the joints outside the group). ``problem``:
        the index of one of :attr:`problems` (its start and goal for :attr:`group`).

        Raises:
            UnknownNameError: no such group, or no start for it.
        """
        indices = self.robot.group(group).q_indices
        start_full = self.full_configuration("start")
        goal_full = start_full.copy()
        for name, values in self.goals.items():
            goal_full[self.robot.group(name).q_indices] = values
        covered = set()
        for name in self.starts:
            covered.update(self.robot.group(name).q_indices.tolist())
        if not set(indices.tolist()) <= covered:
            raise UnknownNameError(f"start of group {group!r} in {self.name}", group, self.starts)
        if problem is not None:
            if not 0 <= problem < len(self.problems):
                valid = [f"0..{len(self.problems) - 1}"] if self.problems else []
                valid.append("None (the scenario's own start and goal)")
                raise UnknownNameError(f"problem of {self.name}", str(problem), valid)
            own = self.robot.group(self.group).q_indices
            start_full[own], goal_full[own] = self.problems[problem]
        return start_full[indices], goal_full[indices], start_full

    def full_configuration(self, which: str = "start") -> np.ndarray:
        """Full configuration with every group at its ``start`` or ``goal`` (rad)."""
        table = self.starts if which == "start" else self.goals
        q = self.robot.neutral()
        for group, values in table.items():
            q[self.robot.group(group).q_indices] = values
        return q


def shipped_scenarios() -> list[str]:
    """Names of the scenarios shipped with bpfps."""
    folder = resources.files("bpfps") / "scenarios"
    return sorted(p.name[: -len(".toml")] for p in folder.iterdir() if p.name.endswith(".toml"))


def load_scenario(name_or_path: str | Path, robot: RobotModel | None = None) -> Scenario:
    """Load a shipped scenario by name, or a scenario file by path.

    Args:
        name_or_path: a shipped name (see :func:`shipped_scenarios`) or a ``.toml`` path.
        robot: the robot to use (default: a fresh dual-PUMA560). Its joint ranges are
            changed in place by the scenario's ``[limits_deg]``.

    Raises:
        UnknownNameError: no shipped scenario of that name.
        ModelFileError: the file is malformed (unknown keys, wrong types, bad values).
        JointLimitError: a start or goal outside the (scenario's) joint ranges.
    """
    path = Path(name_or_path)
    if path.suffix != ".toml":
        if str(name_or_path) not in shipped_scenarios():
            raise UnknownNameError("scenario", str(name_or_path), shipped_scenarios())
        path = Path(str(resources.files("bpfps") / "scenarios" / f"{name_or_path}.toml"))
    try:
        data = tomllib.loads(read_text(path, MAX_SCENARIO_BYTES))
    except tomllib.TOMLDecodeError as exc:
        raise ModelFileError(str(path), f"not valid TOML: {exc}") from None
    if robot is None:
        robot = _robot(data.get("robot", {}), path)
    return _build(data, path, robot)


def _robot(section: object, path: Path) -> RobotModel:
    """The robot a scenario's ``[robot]`` section names (default: the dual PUMA560)."""
    from bpfps.model import load_example_robot, load_robot, load_single_arm, load_spherized_robot

    where = str(path)
    if not isinstance(section, dict):
        raise ModelFileError(where, "[robot] must be a table")
    unknown = set(section) - _ROBOT_KEYS
    if unknown:
        raise ModelFileError(
            where, f"[robot]: unknown keys {sorted(unknown)}; allowed: {sorted(_ROBOT_KEYS)}"
        )
    sources = [k for k in ("generated", "example", "spherized", "urdf") if k in section]
    if len(sources) > 1:
        raise ModelFileError(
            where, f"[robot]: give one of generated, example, spherized, urdf, not {sources}"
        )
    options: dict[str, object] = {}
    for key in ("convex", "capsules"):
        if key in section:
            if not isinstance(section[key], bool):
                raise ModelFileError(where, f"[robot] {key} must be true or false")
            options[key] = section[key]
    if options.get("convex") and options.get("capsules"):
        raise ModelFileError(where, "[robot]: convex and capsules exclude each other")
    if "spheres" in section:
        count = section["spheres"]
        if isinstance(count, bool) or not isinstance(count, int) or not 1 <= count <= 64:
            raise ModelFileError(where, f"[robot] spheres must be an int in 1..64, not {count!r}")
        if options.get("capsules"):
            raise ModelFileError(where, "[robot]: capsules and spheres exclude each other")
        options["spheres"] = count
    if "self_collisions" in section:
        from bpfps.model import SELF_COLLISION_RULES

        if section["self_collisions"] not in SELF_COLLISION_RULES:
            raise ModelFileError(
                where, f"[robot] self_collisions must be one of {list(SELF_COLLISION_RULES)}"
            )
        options["self_collisions"] = section["self_collisions"]
    if "locked" in section:
        locked = section["locked"]
        if not isinstance(locked, dict) or not all(
            isinstance(v, int | float) and not isinstance(v, bool) for v in locked.values()
        ):
            raise ModelFileError(where, "[robot] locked must map joint names to numbers")
        options["locked"] = {str(k): float(v) for k, v in locked.items()}
    if "plan_prismatic" in section:
        planned = section["plan_prismatic"]
        if not isinstance(planned, list) or not all(isinstance(j, str) for j in planned):
            raise ModelFileError(where, "[robot] plan_prismatic must be a list of joint names")
        options["plan_prismatic"] = tuple(planned)
    if "groups" in section:
        groups = section["groups"]
        if not isinstance(groups, dict) or not all(
            isinstance(v, list) and all(isinstance(j, str) for j in v) for v in groups.values()
        ):
            raise ModelFileError(where, "[robot.groups] must map group names to joint-name lists")
        options["groups"] = groups
    if "package_dirs" in section:
        dirs = section["package_dirs"]
        if not isinstance(dirs, list) or not all(isinstance(d, str) for d in dirs):
            raise ModelFileError(where, "[robot] package_dirs must be a list of folders")
        options["package_dirs"] = [path.parent / d for d in dirs]
    source = sources[0] if sources else "generated"
    if source == "generated":
        name = section.get("generated", "dual_puma560")
        loaders = {"dual_puma560": load_dual_arm, "puma560": load_single_arm}
        if name not in loaders:
            raise UnknownNameError("generated robot", name, loaders)
        if options:
            raise ModelFileError(where, f"[robot] {sorted(options)} apply to urdf/example robots")
        return loaders[name]()
    if source == "example":
        return load_example_robot(str(section["example"]), **options)
    if source == "spherized":
        return load_spherized_robot(str(section["spherized"]), **options)
    urdf = path.parent / str(section["urdf"])
    srdf = path.parent / str(section["srdf"]) if "srdf" in section else None
    return load_robot(urdf, srdf, **options)


def _build(data: dict, path: Path, robot: RobotModel) -> Scenario:
    where = str(path)
    unknown = set(data) - _TOP_KEYS
    if unknown:
        raise ModelFileError(where, f"unknown keys {sorted(unknown)}; allowed: {sorted(_TOP_KEYS)}")
    if "name" not in data:
        raise ModelFileError(where, "missing key 'name'")
    for key in ("name", "description"):
        if key in data and not isinstance(data[key], str):
            raise ModelFileError(where, f"{key} must be a string, got {data[key]!r}")
    limits: dict[str, tuple[float, float]] = {}
    for joint, pair in _table(data, "limits_deg", where).items():
        if not (isinstance(pair, list) and len(pair) == 2):
            raise ModelFileError(where, f"limits_deg.{joint} must be [lower, upper] in degrees")
        if not all(_is_number(v) for v in pair):
            raise ModelFileError(where, f"limits_deg.{joint} must be two numbers, got {pair!r}")
        lower, upper = (float(v) for v in pair)
        model = robot.model
        if (
            model.existJointName(joint)
            and model.joints[model.getJointId(joint)].shortname() in AUTO_LOCKED_TYPES
        ):
            raise ModelFileError(
                where, f"limits_deg.{joint}: a prismatic joint keeps its URDF range (metres)"
            )
        robot.with_limits(joint, np.radians(lower), np.radians(upper))
        limits[joint] = (lower, upper)
    margin = data.get("safety_margin_m", 0.0)
    if not _is_number(margin):
        raise ModelFileError(where, f"safety_margin_m must be a number (m), got {margin!r}")
    step = data.get("step_rad")
    if step is not None and not (_is_number(step) and 0.0 < step <= MAX_STEP_RAD):
        raise ModelFileError(
            where, f"step_rad must be a number > 0 and ≤ {MAX_STEP_RAD:g} (rad), got {step!r}"
        )
    obstacles = data.get("obstacles", [])
    if not isinstance(obstacles, list):
        raise ModelFileError(where, "obstacles must be an array of tables ([[obstacles]])")
    try:
        scene = Scene(robot, float(margin))
        for entry in obstacles:
            name, obstacle = _obstacle(entry, where)
            scene.add_obstacle(name, obstacle)
    except BpfpsError:
        raise
    except (TypeError, ValueError) as exc:
        raise ModelFileError(where, str(exc)) from None
    scenario = Scenario(
        name=data["name"],
        description=data.get("description", ""),
        scene=scene,
        step_rad=None if step is None else float(step),
        limits_deg=limits,
        path=path,
        has_steps="steps" in data,
    )
    section = data.get("robot", {})
    for group_name, entry in _table(data, "groups", where).items():
        group = robot.group(group_name)
        if not isinstance(entry, dict):
            raise ModelFileError(where, f"groups.{group_name} must be a table")
        extra = set(entry) - {"start_deg", "goal_deg", "goal_pose"}
        if extra:
            raise ModelFileError(where, f"groups.{group_name}: unknown keys {sorted(extra)}")
        if "goal_deg" in entry and "goal_pose" in entry:
            raise ModelFileError(where, f"groups.{group_name}: goal_deg or goal_pose, not both")
        for key, table in (("start_deg", scenario.starts), ("goal_deg", scenario.goals)):
            if key in entry:
                q = _degrees(entry[key], where, f"groups.{group_name}.{key}", group)
                table[group_name] = group.check(q, f"{scenario.name} {group_name} {key[:-4]}")
        if "goal_pose" in entry:
            scenario.goal_poses[group_name] = _goal_pose(
                entry["goal_pose"], robot, group_name, where
            )
    planned = [g for g in scenario.starts if g in scenario.goals or g in scenario.goal_poses]
    if isinstance(section, dict) and "group" in section:
        scenario.group = robot.group(str(section["group"])).name
    elif "main" not in planned and len(planned) == 1:
        scenario.group = planned[0]
    problems = data.get("problems", [])
    if not isinstance(problems, list):
        raise ModelFileError(where, "problems must be an array of tables ([[problems]])")
    group = robot.group(scenario.group) if problems else None
    for n, entry in enumerate(problems):
        if not isinstance(entry, dict) or set(entry) != {"start_deg", "goal_deg"}:
            raise ModelFileError(where, f"problems[{n}] needs exactly start_deg and goal_deg")
        ends = [
            group.check(
                _degrees(entry[key], where, f"problems[{n}].{key}", group),
                f"{scenario.name} problem {n} {key[:-4]}",
            )
            for key in ("start_deg", "goal_deg")
        ]
        scenario.problems.append((ends[0], ends[1]))
    if scenario.problems and scenario.group not in scenario.starts:
        scenario.starts[scenario.group] = scenario.problems[0][0]
        scenario.goals[scenario.group] = scenario.problems[0][1]
    return scenario


_POSE_KEYS = {
    "frame",
    "position",
    "rpy_deg",
    "free_axis",
    "relative_to",
    "position_tolerance_m",
    "rotation_tolerance_deg",
}


def _goal_pose(entry: object, robot: RobotModel, group: str, where: str) -> PoseTarget:
    """A ``goal_pose`` table as a :class:`~bpfps.ik.PoseTarget`."""
    import pinocchio as pin

    what = f"groups.{group}.goal_pose"
    if not isinstance(entry, dict):
        raise ModelFileError(where, f"{what} must be a table {{ position = [x, y, z], ... }}")
    extra = set(entry) - _POSE_KEYS
    if extra:
        raise ModelFileError(
            where, f"{what}: unknown keys {sorted(extra)}; allowed: {sorted(_POSE_KEYS)}"
        )
    position = entry.get("position")
    if not (isinstance(position, list) and len(position) == 3 and all(map(_is_number, position))):
        raise ModelFileError(where, f"{what}.position must be three numbers (m), got {position!r}")
    if any(abs(v) > MAX_EXTENT_M for v in position):
        raise ModelFileError(where, f"{what}.position must lie within ±{MAX_EXTENT_M:g} m")
    rotation = None
    if "rpy_deg" in entry:
        rpy = entry["rpy_deg"]
        if not (isinstance(rpy, list) and len(rpy) == 3 and all(map(_is_number, rpy))):
            raise ModelFileError(where, f"{what}.rpy_deg must be three numbers (deg), got {rpy!r}")
        rotation = pin.rpy.rpyToMatrix(*np.radians(np.asarray(rpy, dtype=np.float64)))
    frame = entry.get("frame")
    if frame is None:
        frame = robot.tip_frames(group)[0][1]
    for key in ("frame", "relative_to"):
        value = frame if key == "frame" else entry.get(key)
        if value is not None and (not isinstance(value, str) or not robot.model.existFrame(value)):
            raise ModelFileError(where, f"{what}.{key}: no frame {value!r} on the robot")
    tolerances = {}
    for key, scale in (("position_tolerance_m", 1.0), ("rotation_tolerance_deg", math.pi / 180)):
        if key in entry:
            value = entry[key]
            if not (_is_number(value) and value > 0):
                raise ModelFileError(where, f"{what}.{key} must be a number > 0, got {value!r}")
            tolerances[key.replace("_deg", "_rad")] = float(value) * scale
    try:
        return PoseTarget(
            frame,
            np.asarray(position, dtype=np.float64),
            rotation,
            free_axis=entry.get("free_axis"),
            relative_to=entry.get("relative_to"),
            **tolerances,
        )
    except OptionError as exc:
        raise ModelFileError(where, f"{what}: {exc}") from None


def _is_number(value: object) -> bool:
    """A finite int or float (not a bool)."""
    return isinstance(value, int | float) and not isinstance(value, bool) and np.isfinite(value)


def _table(data: dict, key: str, where: str) -> dict:
    """``data[key]`` when it is a table (default: empty)."""
    value = data.get(key, {})
    if not isinstance(value, dict):
        raise ModelFileError(where, f"{key} must be a table ([{key}]), got {value!r}")
    return value


def _degrees(values: object, where: str, what: str, group: JointGroup | None = None) -> np.ndarray:
    """A list of numbers in degrees as radians, a prismatic joint's entry of ``group`` as
    metres, kept (raises ModelFileError)."""
    if not (isinstance(values, list) and all(_is_number(v) or _non_finite(v) for v in values)):
        raise ModelFileError(where, f"{what} must be a list of numbers (degrees)")
    q = np.asarray(values, dtype=np.float64)
    out = np.radians(q)
    if group is not None and len(q) == group.size:
        out[group.metres] = q[group.metres]
    return out


def _non_finite(value: object) -> bool:
    """NaN or inf: a number, refused later with the joint it is for."""
    return isinstance(value, float) and not np.isfinite(value)


def _obstacle(entry: object, where: str) -> tuple[str, Obstacle]:
    if not isinstance(entry, dict):
        raise ModelFileError(where, f"an obstacle must be a table, got {entry!r}")
    if "name" not in entry:
        raise ModelFileError(where, f"obstacle without a name: {entry}")
    if not isinstance(entry["name"], str):
        raise ModelFileError(where, f"obstacle name must be a string, got {entry['name']!r}")
    kinds = [k for k in entry if k != "name"]
    if len(kinds) != 1 or kinds[0] not in _SHAPES:
        raise ModelFileError(
            where, f"obstacle {entry['name']!r} needs exactly one of {sorted(_SHAPES)}"
        )
    cls, keys = _SHAPES[kinds[0]]
    params = entry[kinds[0]]
    if not isinstance(params, dict):
        raise ModelFileError(where, f"{kinds[0]} {entry['name']!r} must be a table")
    allowed = keys | ({"rotation"} if cls is Box else set())
    if not keys <= set(params) <= allowed:
        raise ModelFileError(
            where, f"{kinds[0]} {entry['name']!r} needs keys {sorted(keys)}, got {sorted(params)}"
        )
    return str(entry["name"]), cls(**params)
