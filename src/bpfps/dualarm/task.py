"""Tasks: an object picked, carried, handed over and placed, planned as one timed motion.

A task file (TOML) names a scenario, an object and the steps that move it::

    name = "puma-handover"
    description = "..."
    scenario = "paper-table5"          # a shipped scenario, or a .toml path (relative to
                                       # this file); the arms start at its starts
    [object]
    name = "bar"
    box = { centre = [0, 0, 0], size = [0.03, 0.03, 0.12] }   # or sphere / capsule, in
    pose = { position = [0.0, -0.4, 0.2], rpy_deg = [0, 0, 0] }  # its own frame; its pose
                                                                # in the world
    [[steps]]
    kind = "pick"                      # free move to the pre-grasp pose, straight approach,
    arm = "main"                       # attach
    grasp = { position = [0, 0, 0.12], rpy_deg = [0, 0, 0] }  # the object in the flange's
    approach_m = 0.05                                          # frame; approach along its z
    allowed = ["main_link6"]           # links that may touch the object while held
    [[steps]]
    kind = "carry"                     # the holding arm moves the object to a pose
    arm = "main"
    to = { position = [...], rpy_deg = [...] }
    [[steps]]
    kind = "handover"                  # the other hand approaches and takes hold, then the
    arm = "slave"                      # giver lets go and retreats along its approach
    grasp = { ... }
    allowed = ["slave_link6"]
    [[steps]]
    kind = "place"                     # free move to ``approach_m`` above the place (world
    arm = "slave"                      # z), straight down, detach, straight retreat
    to = { position = [...], rpy_deg = [...] }
    [[steps]]
    kind = "home"                      # an arm (or "both") back to its start
    arm = "main"

Two hands can also hold at once: ``grasp`` (the second hand takes hold, nobody lets go),
``carry`` with ``arm = "both"`` (a closed chain: :mod:`bpfps.dualarm.carry`), and
``release`` (one hand lets go and retreats).

Without an object (no ``[object]``) a task chains motions: ``move`` (a free motion of the
arm's frame to a pose, ``to = { position, rpy_deg }``, or of the arm to joint angles,
``to_deg = [...]``) and ``line`` (the frame straight by ``by = [dx, dy, dz]`` m in the world,
its orientation kept); both work with an object in hand too. An approach pose, then a
straight insert::

    [[steps]]
    kind = "move"
    arm = "main"
    to = { position = [0.4, 0.1, 0.1], rpy_deg = [180, 0, 0] }
    [[steps]]
    kind = "line"
    arm = "main"
    by = [0.0, 0.0, -0.08]

:func:`plan_task` plans the steps in order, one segment at a time: free motions by
:func:`~bpfps.dualarm.plan.plan_group` to pose goals (the closed form on the PUMA), straight
approaches and retreats by :func:`~bpfps.cartesian.cartesian_move`. The object is a body of
the scene all along: resting, it is fixed in the world and checked against every robot body;
held, it is attached to the holding flange (:meth:`~bpfps.scene.Scene.attach`) and checked
against everything but the holder's ``allowed`` links. During an approach or a retreat the
moving hand's allowed links are exempt too (that hand is touching it). Every segment is
time-parameterised, certified while planned and replayed finely in the scene as it is then,
and the segments follow each other on one clock. A segment that cannot be planned ends the
task: :attr:`TaskPlan.message` names it and says why.
"""

from __future__ import annotations

import math
import time
import tomllib
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pinocchio as pin

from bpfps.cartesian import cartesian_move
from bpfps.dualarm.plan import plan_group
from bpfps.dualarm.replay import REPLAY_MAX_STEP_RAD, REPLAY_STEP_S, Motion, Replay, replay
from bpfps.errors import BpfpsError, ModelFileError, OptionError
from bpfps.files import read_text
from bpfps.ik import DISTINCT_RAD, PoseTarget, solve_ik
from bpfps.planner.core import RngLike, make_rng
from bpfps.scenario import Scenario, load_scenario
from bpfps.scene import Obstacle, Scene
from bpfps.trajectory import group_limits, parameterize

__all__ = [
    "Hold",
    "Step",
    "Task",
    "TaskEvent",
    "TaskMotion",
    "TaskPlan",
    "TaskSegment",
    "load_task",
    "plan_task",
    "shipped_tasks",
]

#: The kinds of step a task has.
STEP_KINDS = ("pick", "carry", "handover", "grasp", "release", "place", "home", "move", "line")
#: The kinds that need an object.
OBJECT_KINDS = ("pick", "carry", "handover", "grasp", "release", "place")
#: Default approach and retreat distance, m.
APPROACH_M = 0.05
#: Largest task file read, bytes.
MAX_TASK_BYTES = 1_000_000
#: Most steps in a task.
MAX_STEPS = 100
#: A pose goal's configurations that root a free motion's goal tree, nearest first.
GOAL_SET = 8
#: Configurations this far (rad) inside every joint range are tried first.
LIMIT_MARGIN_RAD = 0.1
#: Configurations of a pick's or a place's end pose tried for its straight line.
VIA_GOALS = 6
#: Fresh goal sets an approach tries when none of the first goals has a straight line.
VIA_ROUNDS = 2
#: The world frame, which holds a resting object.
WORLD = "universe"


@dataclass(frozen=True)
class Hold:
    """A hand holding the object: ``frame`` (the arm's flange), ``grasp`` (the object's
    frame in the flange's), ``allowed`` (links that may touch it)."""

    arm: str
    frame: str
    grasp: pin.SE3
    allowed: tuple[str, ...]


@dataclass(frozen=True)
class Step:
    """One step of a task (module docstring). ``grasp`` and ``to`` are poses
    (``pinocchio.SE3``): the object in the flange's frame, the object in the world."""

    kind: str
    arm: str
    frame: str = ""
    grasp: pin.SE3 | None = None
    to: pin.SE3 | None = None
    approach_m: float = APPROACH_M
    allowed: tuple[str, ...] = ()
    joints: np.ndarray | None = None
    by: np.ndarray | None = None


@dataclass
class Task:
    """A loaded task: its scenario, the object (shape in its own frame, pose in the world;
    None for a task of motions alone) and the steps."""

    name: str
    description: str
    scenario: Scenario
    object_name: str | None
    shape: Obstacle | None
    pose: pin.SE3 | None
    steps: list[Step]
    path: Path | None = None


@dataclass(frozen=True)
class TaskEvent:
    """Something that happens to the object: ``kind`` ``"attach"`` (a hand takes it),
    ``"handover"`` (a second hand takes hold: both hold), ``"release"`` (a hand lets go,
    another still holds) or ``"detach"`` (put down), at ``time_s`` by ``arm``."""

    time_s: float
    kind: str
    arm: str
    object: str


@dataclass
class TaskSegment:
    """One planned motion of a task.

    Attributes:
        name: which step and what (e.g. ``"2 handover slave: approach"``).
        step: the step's index.
        kind: ``"free"`` (planned), ``"straight"`` (a Cartesian move) or ``"carry"``
            (both hands, a closed chain).
        group: the joint group that moves.
        motion: the motion, from its own time 0.
        t0: when it starts on the task's clock, s.
        holders: the hands holding the object meanwhile (none: it rests at ``rest``).
        rest: the object's pose in the world while nobody holds it.
        allowed: the links exempt from the object's pairs meanwhile.
        replay: the fine replay in the scene as it was then.
        figures: what the segment's planner or move reported (seconds, deviation).
    """

    name: str
    step: int
    kind: str
    group: str
    motion: Motion
    t0: float
    holders: tuple[Hold, ...]
    rest: pin.SE3 | None
    allowed: tuple[str, ...]
    replay: Replay
    figures: dict[str, float] = field(default_factory=dict)

    @property
    def duration(self) -> float:
        return self.motion.duration


class TaskMotion:
    """The segments of a task on one clock: the robot's configuration and the object's
    pose at any time (what :class:`~bpfps.dualarm.replay.Motion` offers, for drawing)."""

    def __init__(self, scene: Scene, segments: list[TaskSegment], start: np.ndarray) -> None:
        self.scene = scene
        self.segments = list(segments)
        self.start = np.array(start, dtype=np.float64)
        self.starts = np.array([s.t0 for s in self.segments])

    @property
    def groups(self) -> tuple[str, ...]:
        """The joint groups that move in some segment."""
        return tuple(dict.fromkeys(g for s in self.segments for g in s.motion.groups))

    @property
    def duration(self) -> float:
        last = self.segments[-1] if self.segments else None
        return 0.0 if last is None else last.t0 + last.duration

    def _segment_of(self, times: np.ndarray) -> np.ndarray:
        return np.clip(np.searchsorted(self.starts, times, side="right") - 1, 0, None)

    def configurations(self, times: np.ndarray) -> np.ndarray:
        """Full configurations at each time, shape (len(times), nq)."""
        times = np.asarray(times, dtype=np.float64)
        if not self.segments:
            return np.repeat(self.start[None], len(times), axis=0)
        out = np.empty((len(times), len(self.start)))
        which = self._segment_of(times)
        for k in np.unique(which):
            at = which == k
            segment = self.segments[k]
            out[at] = segment.motion.configurations(times[at] - segment.t0)
        return out

    def states(self, times: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Full configurations, velocities and accelerations at each time (rad, rad/s,
        rad/s²), each segment's from its own motion."""
        times = np.asarray(times, dtype=np.float64)
        n = len(self.start)
        out = [np.repeat(self.start[None], len(times), axis=0), *np.zeros((2, len(times), n))]
        if not self.segments:
            return out[0], out[1], out[2]
        which = self._segment_of(times)
        for k in np.unique(which):
            at = which == k
            segment = self.segments[k]
            for array, part in zip(out, segment.motion.states(times[at] - segment.t0), strict=True):
                array[at] = part
        return out[0], out[1], out[2]

    def object_poses(self, times: np.ndarray) -> np.ndarray:
        """The object's pose in the world at each time, shape (len(times), 4, 4) (NaN for a
        task without an object)."""
        times = np.asarray(times, dtype=np.float64)
        if self.segments and self.segments[0].rest is None and not self.segments[0].holders:
            return np.full((len(times), 4, 4), np.nan)
        model = self.scene.robot.model
        data = model.createData()
        qs = self.configurations(times)
        which = self._segment_of(times)
        out = np.empty((len(times), 4, 4))
        for i, (k, q) in enumerate(zip(which, qs, strict=True)):
            segment = self.segments[k]
            if segment.holders:
                hold = segment.holders[0]
                pin.framesForwardKinematics(model, data, q)
                out[i] = (data.oMf[model.getFrameId(hold.frame)] * hold.grasp).homogeneous
            else:
                out[i] = segment.rest.homogeneous
        return out

    def peak_speed(self) -> float:
        return max((s.motion.peak_speed() for s in self.segments), default=0.0)

    def sample_times(
        self, step_s: float = REPLAY_STEP_S, max_step_rad: float = REPLAY_MAX_STEP_RAD
    ) -> np.ndarray:
        """Times from 0 to the end at most ``step_s`` apart, no joint moving more than
        ``max_step_rad`` between two (the end included)."""
        speed = self.peak_speed()
        dt = min(step_s, max_step_rad / speed) if speed > 0 else step_s
        n = max(1, math.ceil(self.duration / dt))
        return np.linspace(0.0, self.duration, n + 1)


@dataclass
class TaskPlan:
    """A planned task.

    Attributes:
        task: the task.
        solved: every step planned and every segment replayed free.
        message: what was done, or which segment failed and why.
        segments: the motions, in order, on one clock.
        events: attach, handover, release and detach, with their times.
        timings_s: ``total``: the whole call, s.
        final: the configuration the task ends in (where it stopped, when it failed).
        holders: the hands that hold the object at the end.
    """

    task: Task
    solved: bool
    message: str
    segments: list[TaskSegment] = field(default_factory=list)
    events: list[TaskEvent] = field(default_factory=list)
    timings_s: dict[str, float] = field(default_factory=dict)
    final: np.ndarray | None = None
    holders: tuple[Hold, ...] = ()

    @property
    def motion(self) -> TaskMotion:
        scene = self.task.scenario.scene
        return TaskMotion(scene, self.segments, self.task.scenario.full_configuration("start"))

    @property
    def duration_s(self) -> float:
        return self.motion.duration

    @property
    def min_clearance_m(self) -> float:
        return min((s.replay.min_clearance_m for s in self.segments), default=math.inf)


def place_object(
    scene: Scene,
    name: str,
    shape: Obstacle,
    holders: tuple[Hold, ...],
    rest: pin.SE3 | None,
    allowed: tuple[str, ...],
    configuration: np.ndarray,
) -> None:
    """Make the object ``name`` a body of ``scene`` as a segment has it: attached to the
    first holder's flange with its grasp, or fixed in the world at ``rest``; checked
    against everything but ``allowed``. No name: no object (nothing to do)."""
    if name is None:
        return
    if name in scene.attached:
        scene.detach(name, configuration)
        scene.remove_obstacle(name)
    if holders:
        scene.attach(name, shape, holders[0].frame, holders[0].grasp, allowed)
    else:
        scene.attach(name, shape, WORLD, rest, allowed)


def replay_task(
    motion: TaskMotion, name: str, shape: Obstacle, step_s: float = REPLAY_STEP_S
) -> list[Replay]:
    """Every segment of a task replayed finely (:func:`~bpfps.dualarm.replay.replay`) in
    the scene as that segment has it (the object placed as :func:`place_object` does).
    The scene is left as the last segment has it."""
    out = []
    for segment in motion.segments:
        start = segment.motion.configurations(np.zeros(1))[0]
        place_object(
            motion.scene, name, shape, segment.holders, segment.rest, segment.allowed, start
        )
        out.append(replay(segment.motion, step_s))
    return out


# --------------------------------------------------------------------------- task files


def shipped_tasks() -> list[str]:
    """Names of the task files shipped with bpfps."""
    from importlib import resources

    folder = resources.files("bpfps") / "tasks"
    return sorted(p.name[: -len(".toml")] for p in folder.iterdir() if p.name.endswith(".toml"))


def load_task(name_or_path: str | Path) -> Task:
    """Load a shipped task by name or a task file by path (module docstring); a scenario
    file with ``[[steps]]`` (shipped, by name, or a path) is a task of its own scene.

    Raises:
        UnknownNameError: no shipped task of that name.
        ModelFileError: the file is malformed (naming the key and what is allowed).
    """
    from importlib import resources

    from bpfps.errors import UnknownNameError
    from bpfps.scenario import _obstacle, shipped_scenarios

    path = Path(name_or_path)
    if path.suffix != ".toml":
        name = str(name_or_path)
        if name in shipped_tasks():
            path = Path(str(resources.files("bpfps") / "tasks" / f"{name}.toml"))
        elif name in shipped_scenarios():  # a shipped scenario with [[steps]]
            path = Path(str(resources.files("bpfps") / "scenarios" / f"{name}.toml"))
        else:
            raise UnknownNameError("task", name, shipped_tasks())
    where = str(path)
    try:
        data = tomllib.loads(read_text(path, MAX_TASK_BYTES))
    except tomllib.TOMLDecodeError as exc:
        raise ModelFileError(where, f"not valid TOML: {exc}") from None
    if "scenario" not in data and "steps" in data:  # a scenario file with its own steps
        scenario = load_scenario(path)
        listed = data["steps"] if isinstance(data["steps"], list) else []
        if any(isinstance(e, dict) and e.get("kind") in OBJECT_KINDS for e in listed):
            raise ModelFileError(where, "a scenario's steps are move, line and home steps")
        data = {
            "name": data.get("name"),
            "description": data.get("description", ""),
            "steps": data["steps"],
        }
    else:
        extra = set(data) - {"name", "description", "scenario", "object", "steps"}
        if extra:
            raise ModelFileError(
                where,
                f"unknown keys {sorted(extra)}; allowed: name, description, scenario, object, "
                "steps",
            )
        if not isinstance(data.get("scenario"), str) or not data["scenario"]:
            raise ModelFileError(where, "scenario must be a non-empty string")
        source = data["scenario"]
        if source.endswith(".toml"):
            source = str((path.parent / source).resolve())
        scenario = load_scenario(source)
    if not isinstance(data.get("name"), str) or not data["name"]:
        raise ModelFileError(where, "name must be a non-empty string")
    robot = scenario.robot
    body = data.get("object")
    name = shape = pose = None
    if body is not None:
        if not isinstance(body, dict):
            raise ModelFileError(where, "[object] must be a table: name, a shape, pose")
        if "pose" not in body:
            raise ModelFileError(
                where, "object.pose is required: { position = [x, y, z], rpy_deg }"
            )
        name, shape = _obstacle({k: v for k, v in body.items() if k != "pose"}, where)
        pose = _pose(body["pose"], where, "object.pose")
    steps = data.get("steps")
    if not isinstance(steps, list) or not steps or len(steps) > MAX_STEPS:
        raise ModelFileError(where, f"steps must be 1 to {MAX_STEPS} [[steps]] tables")
    parsed = [_step(entry, k, robot, where) for k, entry in enumerate(steps)]
    for k, step in enumerate(parsed):
        if step.kind in OBJECT_KINDS and name is None:
            raise ModelFileError(
                where,
                f"steps[{k}] ({step.kind}) needs an [object]; this "
                "task has none (move and line steps do without)",
            )
    description = data.get("description", "")
    if not isinstance(description, str):
        raise ModelFileError(where, "description must be a string")
    return Task(data["name"], description, scenario, name, shape, pose, parsed, path)


#: Per kind of step: the keys it needs, and those it may have (besides kind and arm).
_HAND = {"approach_m", "allowed", "frame"}
_STEP_KEYS: dict[str, tuple[set[str], set[str]]] = {
    "pick": ({"grasp"}, _HAND),
    "carry": ({"to"}, set()),
    "handover": ({"grasp"}, _HAND),
    "grasp": ({"grasp"}, _HAND),
    "release": (set(), {"approach_m"}),
    "place": ({"to"}, {"approach_m"}),
    "home": (set(), set()),
    "move": (set(), {"to", "to_deg", "frame"}),
    "line": ({"by"}, {"frame"}),
}


def _step(entry: object, k: int, robot, where: str) -> Step:
    from bpfps.scenario import _is_number

    what = f"steps[{k}]"
    if not isinstance(entry, dict):
        raise ModelFileError(where, f"{what} must be a table")
    kind = entry.get("kind")
    if kind not in STEP_KINDS:
        raise ModelFileError(where, f"{what}.kind is {kind!r}; allowed: {', '.join(STEP_KINDS)}")
    required, optional = _STEP_KEYS[kind]
    extra = set(entry) - {"kind", "arm"} - required - optional
    if extra:
        allowed = sorted({"kind", "arm"} | required | optional)
        raise ModelFileError(
            where, f"{what} ({kind}): unknown keys {sorted(extra)}; allowed: {', '.join(allowed)}"
        )
    missing = required - set(entry)
    if missing:
        raise ModelFileError(where, f"{what} ({kind}) needs {', '.join(sorted(missing))}")
    if kind == "move" and ("to" in entry) == ("to_deg" in entry):
        raise ModelFileError(where, f"{what} (move) needs to (a pose) or to_deg (angles)")
    arm = entry.get("arm")
    if not isinstance(arm, str) or arm not in robot.groups:
        groups = ", ".join(g for g in robot.groups if g != "all")
        raise ModelFileError(where, f"{what}.arm is {arm!r}; the robot's groups: {groups}")
    group = robot.group(arm)
    tips = robot.tip_frames(arm)
    hand = kind in ("pick", "handover", "grasp", "line") or (kind == "move" and "to" in entry)
    hand = hand or (kind == "carry" and len(tips) == 1)
    frame = entry.get("frame")
    if frame is None and hand:
        if len(tips) != 1:
            raise ModelFileError(
                where, f"{what} ({kind}): group {arm!r} has {len(tips)} tips; name the frame"
            )
        frame = tips[0][1]
    if frame is not None:
        model = robot.model
        if not isinstance(frame, str) or not model.existFrame(frame):
            raise ModelFileError(where, f"{what}.frame: no frame {frame!r} on the robot")
        moved = model.supports[model.frames[model.getFrameId(frame)].parentJoint]
        if not set(moved) & set(group.joint_ids):
            raise ModelFileError(where, f"{what}.frame: group {arm!r} does not move {frame!r}")
    approach = entry.get("approach_m", APPROACH_M)
    if (
        isinstance(approach, bool)
        or not isinstance(approach, int | float)
        or not (0.0 < approach <= 1.0)
    ):
        raise ModelFileError(
            where,
            f"{what}.approach_m is {approach!r}; a number in (0, 1] m (the hand approaches "
            "and leaves the object along its flange's z axis, a place from above)",
        )
    allowed = entry.get("allowed")
    if allowed is None:
        allowed = _hand_links(robot, frame) if frame and kind in _PICKING else ()
    if not isinstance(allowed, list | tuple) or not all(isinstance(a, str) for a in allowed):
        raise ModelFileError(where, f"{what}.allowed must be a list of link names")
    links = {f.name for f in robot.model.frames}
    for link in allowed:
        if link not in links:
            raise ModelFileError(where, f"{what}.allowed: no link {link!r} on the robot")
    joints = None
    if "to_deg" in entry:
        values = entry["to_deg"]
        if not (
            isinstance(values, list) and len(values) == group.size and all(map(_is_number, values))
        ):
            raise ModelFileError(
                where, f"{what}.to_deg must be {group.size} numbers (deg, {arm}'s joints)"
            )
        try:
            joints = group.check(np.radians(np.asarray(values, dtype=np.float64)), what)
        except BpfpsError as exc:
            raise ModelFileError(where, f"{what}.to_deg: {exc}") from None
    by = None
    if "by" in entry:
        values = entry["by"]
        if not (isinstance(values, list) and len(values) == 3 and all(map(_is_number, values))):
            raise ModelFileError(where, f"{what}.by must be three numbers (m, world axes)")
        by = np.asarray(values, dtype=np.float64)
        if not 0.0 < float(np.linalg.norm(by)) <= 10.0:
            raise ModelFileError(
                where, f"{what}.by: a displacement of more than 0 and at most 10 m"
            )
    return Step(
        kind,
        arm,
        frame or "",
        grasp=_pose(entry["grasp"], where, f"{what}.grasp") if "grasp" in entry else None,
        to=_pose(entry["to"], where, f"{what}.to") if "to" in entry else None,
        approach_m=float(approach),
        allowed=tuple(allowed),
        joints=joints,
        by=by,
    )


#: The kinds of step whose hand takes hold (their default ``allowed``: the hand's links).
_PICKING = ("pick", "handover", "grasp")


def _pose(entry: object, where: str, what: str) -> pin.SE3:
    """``{ position = [x, y, z], rpy_deg = [r, p, y] }`` as a pose (rpy optional)."""
    from bpfps.scenario import _is_number

    if not isinstance(entry, dict) or not set(entry) <= {"position", "rpy_deg"}:
        raise ModelFileError(
            where, f"{what} must be {{ position = [x, y, z], rpy_deg = [r, p, y] }}}}"
        )
    position = entry.get("position")
    if not (isinstance(position, list) and len(position) == 3 and all(map(_is_number, position))):
        raise ModelFileError(where, f"{what}.position must be three numbers (m), got {position!r}")
    if any(abs(v) > 1_000.0 for v in position):
        raise ModelFileError(where, f"{what}.position must lie within ±1000 m")
    rpy = entry.get("rpy_deg", [0.0, 0.0, 0.0])
    if not (isinstance(rpy, list) and len(rpy) == 3 and all(map(_is_number, rpy))):
        raise ModelFileError(where, f"{what}.rpy_deg must be three numbers (deg), got {rpy!r}")
    rotation = pin.rpy.rpyToMatrix(*np.radians(np.asarray(rpy, dtype=np.float64)))
    return pin.SE3(rotation, np.asarray(position, dtype=np.float64))


def _hand_links(robot, frame: str) -> tuple[str, ...]:
    """The links on the joint that carries ``frame`` (the hand's)."""
    model = robot.model
    joint = model.frames[model.getFrameId(frame)].parentJoint
    names = {
        model.frames[g.parentFrame].name
        for g in robot.collision_model.geometryObjects
        if g.parentJoint == joint
    }
    return tuple(sorted(names))


# --------------------------------------------------------------------------- planning


class _Failed(Exception):
    """A segment that cannot be planned (its name and why)."""


class _Run:
    """The state of a task while it is planned: the configuration, who holds the object,
    the segments and events so far."""

    def __init__(self, task: Task, gen: np.random.Generator, replay_step_s: float) -> None:
        self.task = task
        self.scene = task.scenario.scene
        self.robot = self.scene.robot
        self.gen = gen
        self.q = task.scenario.full_configuration("start")
        self.holders: tuple[Hold, ...] = ()
        self.rest: pin.SE3 | None = task.pose
        self.segments: list[TaskSegment] = []
        self.events: list[TaskEvent] = []
        self.clock = 0.0
        self.step = 0
        self.replay_step_s = replay_step_s
        self.data = self.robot.model.createData()
        self.place(())

    def pose_of(self, frame: str, q: np.ndarray | None = None) -> pin.SE3:
        model = self.robot.model
        pin.framesForwardKinematics(model, self.data, self.q if q is None else q)
        return pin.SE3(self.data.oMf[model.getFrameId(frame)])

    def object_pose(self) -> pin.SE3:
        if self.holders:
            hold = self.holders[0]
            return self.pose_of(hold.frame) * hold.grasp
        return self.rest

    def place(self, extra: tuple[str, ...]) -> None:
        """Put the object in the scene as it now is: held by the first holder (or resting
        in the world), exempt from the holders' allowed links and ``extra``."""
        allowed = tuple(dict.fromkeys([a for h in self.holders for a in h.allowed] + list(extra)))
        place_object(
            self.scene,
            self.task.object_name,
            self.task.shape,
            self.holders,
            self.rest,
            allowed,
            self.q,
        )
        self.allowed = allowed

    def record(
        self, name: str, kind: str, group: str, motion: Motion, result: Replay, figures: dict
    ) -> None:
        if not result.free:
            raise _Failed(f"{name}: the replay found a contact: {result.summary()}")
        if motion.duration == 0.0:  # already there: no segment
            return
        self.segments.append(
            TaskSegment(
                name,
                self.step,
                kind,
                group,
                motion,
                self.clock,
                self.holders,
                self.rest,
                self.allowed,
                result,
                figures,
            )
        )
        self.clock += motion.duration
        self.q = motion.configurations(np.array([motion.duration]))[0]

    def event(self, kind: str, arm: str) -> None:
        self.events.append(TaskEvent(self.clock, kind, arm, self.task.object_name))

    def free(self, name: str, arm: str, goal) -> None:
        """A planned motion of ``arm`` (or a group) to a frame's pose (a
        :class:`~bpfps.ik.PoseTarget`) or a configuration. A pose's goal set roots one
        goal tree: the solutions at least :data:`LIMIT_MARGIN_RAD` inside every joint
        range where there are any (what comes next, a retreat or a handover, needs room
        to move), else all of them; nearest the start first, up to :data:`GOAL_SET`."""
        g = self.robot.group(arm)
        t0 = time.perf_counter()
        start = self.q[g.q_indices]
        if isinstance(goal, PoseTarget):
            found = solve_ik(self.scene, arm, goal, start=start, fixed=self.q, rng=self.gen)
            if not found:
                raise _Failed(f"{name}: no goal for {arm}: {found.reason} ({found.detail})")
            roomy = [
                q
                for q in found.configurations
                if np.all(np.minimum(q - g.lower, g.upper - q) >= LIMIT_MARGIN_RAD)
            ]
            goal = np.array(roomy or list(found.configurations))[:GOAL_SET]
        result = plan_group(
            self.scene,
            arm,
            start,
            goal,
            fixed=self.q,
            rng=self.gen,
            replay_step_s=self.replay_step_s,
        )
        if not result.success:
            raise _Failed(f"{name}: {result.message}")
        figures = {"seconds": time.perf_counter() - t0}
        self.record(name, "free", arm, result.motion, result.replay, figures)

    def straight(self, name: str, arm: str, frame: str, end: pin.SE3) -> None:
        """A straight move of ``arm``'s ``frame`` to ``end`` (certified, deviation bounded)."""
        t0 = time.perf_counter()
        g = self.robot.group(arm)
        move = cartesian_move(self.scene, arm, self.q[g.q_indices], {frame: end}, fixed=self.q)
        if not move.complete:
            raise _Failed(
                f"{name}: the straight move stopped at {100 * move.fraction:.0f} % "
                f"({move.reason}: {move.detail})"
            )
        figures = {"deviation_bound_m": move.deviation_bound_m}
        self.timed(name, "straight", arm, move.path, figures, time.perf_counter() - t0)

    def timed(
        self, name: str, kind: str, group: str, path: np.ndarray, figures: dict, seconds: float
    ) -> None:
        """A joint path found (a straight move, a closed chain) timed along its lines,
        replayed and recorded; ``figures["seconds"]``: ``seconds`` spent finding it and
        the time to time and replay it."""
        t0 = time.perf_counter()
        vmax, amax = group_limits(self.robot, group)
        motion = Motion(self.scene, {group: parameterize(path, vmax, amax)}, self.q)
        check = replay(motion, self.replay_step_s)
        figures = {"seconds": seconds + time.perf_counter() - t0, **figures}
        self.record(name, kind, group, motion, check, figures)

    @staticmethod
    def target(frame: str, pose: pin.SE3) -> PoseTarget:
        return PoseTarget(frame, pose.translation.copy(), pose.rotation.copy())


def _back(pose: pin.SE3, distance: float) -> pin.SE3:
    """``pose`` moved ``distance`` back along its own z axis."""
    return pose * pin.SE3(np.eye(3), np.array([0.0, 0.0, -distance]))


def _up(pose: pin.SE3, distance: float) -> pin.SE3:
    """``pose`` moved ``distance`` up the world's z axis."""
    return pin.SE3(pose.rotation, pose.translation + np.array([0.0, 0.0, distance]))


def _via(
    run: _Run,
    free_name: str,
    line_name: str,
    arm: str,
    frame: str,
    end: pin.SE3,
    before: pin.SE3,
    allowed: tuple[str, ...],
) -> None:
    """A free motion to ``before``, then a straight one to ``end`` (``frame``'s poses),
    with ``allowed`` links exempt from the object's pairs on the straight part.

    The straight part is found first, backwards: from each configuration that puts the
    flange at ``end`` (nearest the arm's configuration first) the flange moves straight
    to ``before``; the first that gets there, and is free with nobody exempt, is the goal
    of the free motion, and its line run forwards is the approach.
    """
    g = run.robot.group(arm)
    run.place(allowed)

    def solve():
        target = run.target(frame, end)
        return solve_ik(run.scene, arm, target, start=run.q[g.q_indices], fixed=run.q, rng=run.gen)

    goals = solve()
    if not goals:
        raise _Failed(
            f"{free_name}: no configuration reaches the pose: {goals.reason} ({goals.detail})"
        )
    why = ""
    tried = 0
    for q_end in _via_goals(goals, solve):
        tried += 1
        fixed = run.q.copy()
        fixed[g.q_indices] = q_end
        t0 = time.perf_counter()
        back = cartesian_move(run.scene, arm, q_end, {frame: before}, fixed=fixed, whole=True)
        line_s = time.perf_counter() - t0
        if not back.complete:
            why = (
                f"the straight move got {100 * back.fraction:.0f} % of the way "
                f"({back.reason}: {back.detail})"
            )
            continue
        run.place(())
        start = back.path[-1]
        fixed[g.q_indices] = start
        if not run.scene.checker(arm, fixed=fixed).is_valid(start):
            why = "its start is in contact with the object"
            run.place(allowed)
            continue
        run.free(free_name, arm, start)
        run.place(allowed)
        figures = {"deviation_bound_m": back.deviation_bound_m}
        run.timed(line_name, "straight", arm, back.path[::-1], figures, line_s)
        return
    raise _Failed(
        f"{line_name}: no straight line from any of the {tried} configurations tried "
        f"(the {VIA_GOALS} nearest, then {VIA_ROUNDS} round(s) of fresh seeds): {why}"
    )


def _via_goals(goals, solve):
    """The configurations a straight approach is tried from: the :data:`VIA_GOALS` of
    ``goals`` nearest the arm's configuration, then, while none has served, the nearest of
    :data:`VIA_ROUNDS` fresh goal sets from ``solve()`` (other seeds: a 7-joint arm's goals
    near a wrist limit have lines that leave the range, and others exist), each one not
    tried before."""
    seen = list(goals.configurations[:VIA_GOALS])
    yield from seen
    for _ in range(VIA_ROUNDS):
        for q in solve().configurations[:VIA_GOALS]:
            if all(np.abs(q - s).max() >= DISTINCT_RAD for s in seen):
                seen.append(q)
                yield q


def _holder(run: _Run, arm: str) -> Hold:
    for hold in run.holders:
        if hold.arm == arm:
            return hold
    held = ", ".join(h.arm for h in run.holders) or "nobody"
    raise _Failed(f"{run.step} {arm}: {arm} does not hold {run.task.object_name} (held by {held})")


def _take(run: _Run, step: Step, name: str, kind: str) -> None:
    """A hand goes to its grasp of the object (where it now is) and takes hold."""
    if any(h.arm == step.arm for h in run.holders):
        raise _Failed(f"{name}: {step.arm} already holds {run.task.object_name}")
    if kind == "attach" and run.holders:
        raise _Failed(
            f"{name}: {run.task.object_name} is held by {run.holders[0].arm}; "
            "take it with a handover or a grasp"
        )
    if kind != "attach" and not run.holders:
        raise _Failed(f"{name}: nobody holds {run.task.object_name}; pick it")
    flange = run.object_pose() * step.grasp.inverse()
    _via(
        run,
        f"{name}: to the pre-grasp pose",
        f"{name}: approach",
        step.arm,
        step.frame,
        flange,
        _back(flange, step.approach_m),
        step.allowed,
    )  # the approaching hand may touch it
    run.holders = (*run.holders, Hold(step.arm, step.frame, step.grasp, step.allowed))
    run.rest = None
    run.event(kind, step.arm)
    run.place(())


def _let_go(run: _Run, arm: str, name: str, retreat: float) -> None:
    """A hand lets go (another holds on) and retreats along its approach."""
    hold = _holder(run, arm)
    if len(run.holders) < 2:
        raise _Failed(f"{name}: {arm} is the only hand holding; place the object instead")
    run.holders = tuple(h for h in run.holders if h.arm != arm)
    run.event("release", arm)
    run.place(hold.allowed)  # it leaves the object's surface
    back = _back(run.pose_of(hold.frame), retreat)
    run.straight(f"{name}: {arm} retreats", arm, hold.frame, back)
    run.place(())


def _run_step(run: _Run, step: Step) -> None:
    name = f"{run.step} {step.kind} {step.arm}"
    if step.kind == "pick":
        _take(run, step, name, "attach")
    elif step.kind in ("handover", "grasp"):
        giver = run.holders[0].arm if run.holders else None
        _take(run, step, name, "handover")
        if step.kind == "handover":
            # the taker's grasp becomes the one that carries it; the giver lets go
            taker = run.holders[-1]
            run.holders = (taker, *run.holders[:-1])
            _let_go(run, giver, name, step.approach_m)
    elif step.kind == "release":
        _let_go(run, step.arm, name, step.approach_m)
    elif step.kind == "carry":
        if not step.frame:  # a group of two hands: both hold
            from bpfps.dualarm.carry import carry_segment

            if len(run.holders) != 2:
                raise _Failed(f"{name}: a two-handed carry needs both hands holding")
            carry_segment(run, name, step.arm, step.to)
        else:
            hold = _holder(run, step.arm)
            if len(run.holders) > 1:
                raise _Failed(f"{name}: both hands hold; carry with the group of both")
            run.free(
                f"{name}: to the pose",
                step.arm,
                run.target(hold.frame, step.to * hold.grasp.inverse()),
            )
    elif step.kind == "place":
        hold = _holder(run, step.arm)
        if len(run.holders) > 1:
            raise _Failed(f"{name}: both hands hold; release one first")
        flange = step.to * hold.grasp.inverse()
        _via(
            run,
            f"{name}: above the place",
            f"{name}: down",
            step.arm,
            hold.frame,
            flange,
            _up(flange, step.approach_m),
            (),
        )
        run.holders, run.rest = (), run.object_pose()
        run.event("detach", step.arm)
        run.place(hold.allowed)
        back = _back(run.pose_of(hold.frame), step.approach_m)
        run.straight(f"{name}: retreat", step.arm, hold.frame, back)
        run.place(())
    elif step.kind == "move":
        goal = step.joints if step.joints is not None else run.target(step.frame, step.to)
        run.free(
            f"{name}: to the {'pose' if step.joints is None else 'configuration'}", step.arm, goal
        )
    elif step.kind == "line":
        here = run.pose_of(step.frame)
        end = pin.SE3(here.rotation, here.translation + step.by)
        run.straight(f"{name}: a straight line", step.arm, step.frame, end)
    elif step.kind == "home":
        start = run.task.scenario.full_configuration("start")
        goal = start[run.robot.group(step.arm).q_indices]
        run.free(f"{name}: to its start", step.arm, goal)


def plan_task(task: Task, rng: RngLike = None, replay_step_s: float = REPLAY_STEP_S) -> TaskPlan:
    """Plan every step of ``task`` in order (module docstring).

    The scenario's scene is used and left as the task leaves it (the object where it was
    put, or still attached to the hand that holds it).

    Args:
        task: a :class:`Task` (:func:`load_task`).
        rng: generator, seed or None: every planner draws from it in turn.
        replay_step_s: the replay's sampling step, s.

    Returns:
        A :class:`TaskPlan`; a segment that cannot be planned is a message, not an
        exception.
    """
    if not (isinstance(replay_step_s, int | float) and 0 < replay_step_s < math.inf):
        raise OptionError("replay_step_s", replay_step_s, "a finite number > 0 (s)")
    t_start = time.perf_counter()
    run = _Run(task, make_rng(rng), replay_step_s)
    solved, message = True, ""
    try:
        for k, step in enumerate(task.steps):
            run.step = k
            _run_step(run, step)
    except _Failed as exc:
        solved, message = False, str(exc)
    total = time.perf_counter() - t_start
    plan = TaskPlan(
        task, solved, message, run.segments, run.events, {"total": total}, run.q, run.holders
    )
    if solved:
        plan.message = (
            f"{len(task.steps)} steps, {len(run.segments)} segments, motion "
            f"{plan.duration_s:.2f} s, replayed free (smallest clearance "
            f"{plan.min_clearance_m * 1e3:.1f} mm)"
        )
    return plan
