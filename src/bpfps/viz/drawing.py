"""What a replay shows, as plain data: the robot over time, obstacles, traces, trees, markers.

A :class:`Drawing` knows nothing about meshcat; :mod:`bpfps.viz.render` draws it into a live
viewer or a self-contained HTML recording. The builders here make one from what the toolkit
produces:

* :func:`motion_drawing` -- a timed :class:`~bpfps.dualarm.replay.Motion` of both arms, with
  each flange's trace;
* :func:`plan_drawing` -- a saved ``plan.json`` (:func:`bpfps.dualarm.io.load_plan`), with the
  raw and the optimised paths as flange traces and the search trees drawn at the flange;
* :func:`dual_plan_drawing` -- the same for a :class:`~bpfps.dualarm.plan.DualPlan` in hand;
* :func:`arm_plan_drawing` -- a single-group :class:`~bpfps.jointspace.ArmPlan` (one arm
  planned with the other held), parameterised in time so that it plays;
* :func:`still_drawing` -- one configuration.

Trees are drawn at the flange: each node at its flange position, each edge as the straight
line between the flange positions of its two configurations (the flange itself moves along a
curve between them).
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass, field

import numpy as np
import pinocchio as pin

from bpfps.errors import OptionError
from bpfps.scene import Scene

#: Samples per second of the recorded animation (three.js interpolates between them).
DEFAULT_FPS = 30.0
#: Trees with more nodes are drawn with their first this many (a tree's first nodes form a
#: tree: a parent always precedes its children).
MAX_TREE_NODES = 4000

#: Colours (0xRRGGBB). Arms, traces and trees are kept apart in hue so that pixel tests can
#: tell them apart (main orange ~25°, slave blue ~205°, obstacles red ~2°).
ARM_COLORS = (0xF57C00, 0x1E88E5, 0x7CB342, 0x8E24AA)
OBSTACLE_COLOR = 0xE53935
TRACE_COLORS = {"main": 0x43A047, "slave": 0x8E24AA}
RAW_TRACE_COLORS = {"main": 0xA5D6A7, "slave": 0xCE93D8}
TREE_COLORS = (0x00897B, 0xC0CA33)
CONTACT_COLOR = 0x212121


@dataclass(frozen=True)
class Trace:
    """A polyline in the workspace, m: ``points`` shape (n, 3)."""

    name: str
    points: np.ndarray
    color: int


@dataclass(frozen=True)
class TreeDrawing:
    """A search tree in the workspace: node positions (n, 3), parent indices (root -1)."""

    name: str
    points: np.ndarray
    parents: np.ndarray
    color: int


@dataclass(frozen=True)
class Marker:
    """A small sphere, e.g. where a motion first touches: position (3,), radius, m."""

    name: str
    position: np.ndarray
    radius: float
    color: int


@dataclass(frozen=True)
class MovingBody:
    """A body that moves on its own (an object in hand): ``shape`` (a Sphere, Box or
    Capsule in the body's frame) and its pose in the world at each of the drawing's times,
    ``poses`` (T, 4, 4)."""

    name: str
    shape: object
    poses: np.ndarray
    color: int


@dataclass
class Drawing:
    """A robot moving among obstacles, with what to draw beside it.

    Attributes:
        scene: the scene (its robot and obstacles are drawn).
        times: sample times, s, shape (T,), from 0, non-decreasing.
        configurations: full robot configurations at those times, shape (T, nq), rad.
        traces, trees, markers: drawn still, in the workspace.
        bodies: bodies that move on their own (objects in hand), a pose per time.
        title: the page title.
        caption: lines shown over the view (what was planned, how it was checked).
    """

    scene: Scene
    times: np.ndarray
    configurations: np.ndarray
    traces: list[Trace] = field(default_factory=list)
    trees: list[TreeDrawing] = field(default_factory=list)
    markers: list[Marker] = field(default_factory=list)
    bodies: list[MovingBody] = field(default_factory=list)
    title: str = "bpfps"
    caption: list[str] = field(default_factory=list)

    def __post_init__(self) -> None:
        self.times = np.asarray(self.times, dtype=np.float64)
        self.configurations = np.asarray(self.configurations, dtype=np.float64)
        nq = self.scene.robot.model.nq
        if self.configurations.ndim != 2 or self.configurations.shape[1] != nq:
            raise OptionError("configurations", self.configurations.shape, f"shape (T, {nq})")
        if self.times.shape != (len(self.configurations),) or len(self.times) == 0:
            raise OptionError("times", self.times.shape, f"shape ({len(self.configurations)},)")
        if not (np.all(np.isfinite(self.times)) and np.all(np.isfinite(self.configurations))):
            raise OptionError("drawing", "NaN or inf", "finite times and configurations")
        if np.any(np.diff(self.times) < 0):
            raise OptionError("times", "decreasing", "non-decreasing times")
        for body in self.bodies:
            if np.shape(body.poses) != (len(self.times), 4, 4):
                raise OptionError(
                    f"poses of {body.name!r}",
                    np.shape(body.poses),
                    f"shape ({len(self.times)}, 4, 4)",
                )

    @property
    def duration(self) -> float:
        return float(self.times[-1] - self.times[0])


def arms_of_bodies(robot) -> dict[str, str]:
    """Collision body name → its arm: the name prefix of the chain's first joint."""
    model = robot.model
    out = {}
    for gobj in robot.collision_model.geometryObjects:
        j = gobj.parentJoint
        while j > 0 and model.parents[j] != 0:
            j = model.parents[j]
        name = model.names[j] if j > 0 else "base"
        out[gobj.name] = name.split("_", 1)[0] if "_" in name else name
    return out


def _flange_frames(robot) -> dict[str, int]:
    """Arm → frame id of each chain's end (:meth:`bpfps.model.RobotModel.tip_frames`)."""
    return {arm: robot.model.getFrameId(frame) for arm, frame in robot.tip_frames("all")}


def flange_points(robot, configurations: np.ndarray) -> dict[str, np.ndarray]:
    """Each arm's flange position at each full configuration: arm → (n, 3), m."""
    model = robot.model
    data = model.createData()
    frames = _flange_frames(robot)
    out = {arm: np.empty((len(configurations), 3)) for arm in frames}
    for i, q in enumerate(np.asarray(configurations, dtype=np.float64)):
        pin.framesForwardKinematics(model, data, q)
        for arm, fid in frames.items():
            out[arm][i] = data.oMf[fid].translation
    return out


def _densify(path: np.ndarray, step: float = 0.02) -> np.ndarray:
    if len(path) < 2:
        return path
    parts = [path[:1]]
    for a, b in itertools.pairwise(path):
        n = max(1, int(np.ceil(np.abs(b - a).max() / step)))
        parts.append(a + np.outer(np.arange(1, n + 1) / n, b - a))
    return np.concatenate(parts)


def _full(scene: Scene, group: str, states: np.ndarray, fixed: np.ndarray) -> np.ndarray:
    index = scene.robot.group(group).q_indices
    out = np.repeat(fixed[None], len(states), axis=0)
    out[:, index] = np.asarray(states)[:, : len(index)]
    return out


def path_traces(
    scene: Scene, group: str, path: np.ndarray, fixed: np.ndarray, name: str, colors: dict
) -> list[Trace]:
    """The flange trace of each arm of ``group`` along a joint-space path (straight segments)."""
    path = np.asarray(path, dtype=np.float64)
    if len(path) == 0:
        return []
    points = flange_points(scene.robot, _full(scene, group, _densify(path), fixed))
    arms = set(scene.robot.group(group).arms)
    return [
        Trace(f"{name} {arm}", pts, colors.get(arm, 0x616161))
        for arm, pts in points.items()
        if arm in arms or len(points) == 1
    ]


def tree_drawings(
    scene: Scene, group: str, trees, fixed: np.ndarray, name: str = ""
) -> list[TreeDrawing]:
    """Search trees drawn at each arm's flange: planner trees (``nodes``, ``parents``) or
    saved ones (``nodes_rad``, ``parents``); nodes in the group's coordinates, any extra
    trailing coordinate (a space-time τ) is ignored."""
    out = []
    arms = set(scene.robot.group(group).arms)
    for k, tree in enumerate(trees):
        nodes = np.asarray(tree.nodes if hasattr(tree, "nodes") else tree["nodes_rad"], float)
        parents = np.asarray(tree.parents if hasattr(tree, "parents") else tree["parents"], int)
        nodes, parents = nodes[:MAX_TREE_NODES], parents[:MAX_TREE_NODES]
        if len(nodes) == 0:
            continue
        points = flange_points(scene.robot, _full(scene, group, nodes, fixed))
        for arm, pts in points.items():
            if arm in arms or len(points) == 1:
                color = TREE_COLORS[k % len(TREE_COLORS)]
                out.append(TreeDrawing(f"{name}tree {k} {arm}".strip(), pts, parents, color))
    return out


def sample_motion(motion, fps: float = DEFAULT_FPS) -> tuple[np.ndarray, np.ndarray]:
    """Times at ``fps`` from 0 to the end (the end included) and the full configurations."""
    if not (isinstance(fps, int | float) and 1.0 <= fps <= 240.0):
        raise OptionError("fps", fps, "a number in [1, 240]")
    end = motion.duration
    times = np.arange(0.0, end, 1.0 / fps)
    times = np.append(times, end) if len(times) == 0 or times[-1] < end else times
    return times, motion.configurations(times)


def motion_drawing(
    motion,
    title: str = "bpfps",
    caption: list[str] | None = None,
    fps: float = DEFAULT_FPS,
    traces: bool = True,
) -> Drawing:
    """A timed motion of the robot, with the trace of every flange along it."""
    times, qs = sample_motion(motion, fps)
    drawing = Drawing(motion.scene, times, qs, title=title, caption=list(caption or []))
    if traces:
        fine_t = motion.sample_times(step_s=0.01, max_step_rad=0.02)
        for arm, pts in flange_points(motion.scene.robot, motion.configurations(fine_t)).items():
            drawing.traces.append(Trace(f"motion {arm}", pts, TRACE_COLORS.get(arm, 0x616161)))
    return drawing


def plan_drawing(
    data: dict, scenario, motion, fps: float = DEFAULT_FPS, trees: bool = True
) -> Drawing:
    """The drawing of a saved plan (``load_plan``'s three values).

    Raises:
        OptionError: the plan has no motion (it was not solved).
    """
    if motion is None:
        raise OptionError("plan", data.get("status"), "a solved plan with a motion to replay")
    if data.get("task") is not None:
        return task_drawing(data, scenario, motion, fps)
    validation = data.get("validation") or {}
    caption = [
        f"{scenario.name}: {data.get('planner')}, {data.get('mode')}, seed {data.get('seed')}",
        f"{data.get('status')}; motion {motion.duration:.2f} s",
    ]
    if validation:
        caption.append(_replay_line("replay", validation))
    drawing = motion_drawing(motion, f"bpfps: {scenario.name}", caption, fps)
    fixed = scenario.full_configuration("start")
    for arm, info in (data.get("arms") or {}).items():
        raw = np.asarray(info.get("raw_waypoints_rad") or [], dtype=np.float64)
        if raw.ndim == 2 and len(raw) and arm in scenario.robot.groups:
            drawing.traces += path_traces(scenario.scene, arm, raw, fixed, "raw", RAW_TRACE_COLORS)
        if trees and info.get("trees") and arm in scenario.robot.groups:
            drawing.trees += tree_drawings(scenario.scene, arm, info["trees"], fixed, f"{arm} ")
    for arm, goal in (data.get("goals") or {}).items():  # pose goals: the frames reached
        drawing.traces += target_traces(scenario, arm, goal, fixed)
    return drawing


def _replay_line(what: str, validation: dict) -> str:
    """The caption line of a plan's replay (``plan.json``'s ``validation``)."""
    state = "free" if validation.get("free") else "COLLIDES"
    return (
        f"{what} every {1e3 * (validation.get('step_s') or 0):.2f} ms: {state}, smallest "
        f"clearance {1e3 * (validation.get('min_clearance_m') or 0):.1f} mm"
    )


#: Colour of an object in hand (amber: apart from the arms' hues and the obstacles' red).
OBJECT_COLOR = 0xFFC107


def task_drawing(data: dict, scenario, motion, fps: float = DEFAULT_FPS) -> Drawing:
    """The drawing of a task plan (``plan.json`` of ``bpfps task``, or
    :func:`~bpfps.dualarm.io.task_plan_to_dict`'s content with its
    :class:`~bpfps.dualarm.task.TaskMotion`): the arms, the object moving with the hand
    that holds it, and the events in the caption."""
    from bpfps.scenario import _obstacle

    task = data["task"]
    validation = data.get("validation") or {}
    caption = [
        f"{task['name']} ({scenario.name}), seed {data.get('seed')}: {data.get('status')}; "
        f"motion {motion.duration:.2f} s",
        "; ".join(f"{e['time_s']:.1f} s {e['kind']} ({e['arm']})" for e in task.get("events", [])),
    ]
    if validation:
        caption.append(_replay_line("every segment replayed", validation))
    drawing = motion_drawing(motion, f"bpfps: {task['name']}", caption, fps)
    body = task["object"]
    if body is not None:  # a task of motions alone has none
        _, shape = _obstacle({"name": body["name"], **body["shape"]}, "plan.json")
        poses = motion.object_poses(drawing.times)
        drawing.bodies.append(MovingBody(body["name"], shape, poses, OBJECT_COLOR))
    return drawing


def task_plan_drawing(plan, seed: int | None = None, fps: float = DEFAULT_FPS) -> Drawing:
    """The drawing of a :class:`~bpfps.dualarm.task.TaskPlan` just made (as if saved and
    loaded: :func:`task_drawing` of its ``plan.json`` content)."""
    from bpfps.dualarm.io import task_plan_to_dict

    data = task_plan_to_dict(plan, seed)
    return task_drawing(data, plan.task.scenario, plan.motion, fps)


#: Colours and length (m) of a target frame's axes: x red, y green, z blue.
TARGET_AXIS_COLORS = (0xE03030, 0x30B030, 0x3050E0)
TARGET_AXIS_M = 0.08


def target_traces(scenario, arm: str, goal: dict, fixed: np.ndarray) -> list[Trace]:
    """A pose goal's frame as three short axes where the goal reached puts it (``goal`` as
    ``plan.json`` records it: frame, configuration; its pose error is at most 1e-6)."""
    model = scenario.robot.model
    if arm not in scenario.robot.groups or not model.existFrame(goal.get("frame", "")):
        return []
    q = np.array(fixed, dtype=np.float64)
    q[scenario.robot.group(arm).q_indices] = goal["configuration_rad"]
    data = model.createData()
    pin.framesForwardKinematics(model, data, q)
    pose = data.oMf[model.getFrameId(goal["frame"])]
    origin = pose.translation
    return [
        Trace(
            f"{arm} target {axis}",
            np.stack([origin, origin + TARGET_AXIS_M * pose.rotation[:, k]]),
            color,
        )
        for k, (axis, color) in enumerate(zip("xyz", TARGET_AXIS_COLORS, strict=True))
    ]


def dual_plan_drawing(
    plan, scenario, planner: str = "", seed: int | None = None, fps: float = DEFAULT_FPS
) -> Drawing:
    """The drawing of a :class:`~bpfps.dualarm.plan.DualPlan` just made (as if saved and
    loaded: :func:`plan_drawing` of its ``plan.json`` content)."""
    from bpfps.dualarm.io import plan_to_dict

    return plan_drawing(plan_to_dict(plan, scenario, planner, seed), scenario, plan.motion, fps)


def arm_plan_drawing(
    scene: Scene,
    group: str,
    plan,
    fixed: object = None,
    fps: float = DEFAULT_FPS,
    trees: bool = True,
    title: str | None = None,
) -> Drawing:
    """A one-group plan (:class:`~bpfps.jointspace.ArmPlan`), parameterised with the group's
    default limits (:func:`bpfps.trajectory.group_limits`) so that it plays; trees, raw and
    optimised paths at the flange.

    Raises:
        OptionError: the plan was not solved.
    """
    from bpfps.dualarm.replay import Motion
    from bpfps.trajectory import group_limits, parameterize

    result = getattr(plan, "result", plan)
    if not result.success:
        raise OptionError("plan", result.status.value, "a solved plan")
    full = scene.robot.neutral() if fixed is None else scene.check_full(fixed, "fixed")
    vmax, amax = group_limits(scene.robot, group)
    motion = Motion(scene, {group: parameterize(result.path, vmax, amax)}, full)
    caption = [
        f"{group}: {result.planner}, {result.status.value} in {1e3 * result.wall_time_s:.1f} ms",
        f"{result.tree_nodes} tree nodes, {result.path_length:.2f} rad; motion "
        f"{motion.duration:.2f} s",
    ]
    drawing = motion_drawing(motion, title or f"bpfps: {group}", caption, fps, traces=False)
    drawing.traces += path_traces(scene, group, result.raw_path, full, "raw", RAW_TRACE_COLORS)
    drawing.traces += path_traces(scene, group, result.path, full, "path", TRACE_COLORS)
    if trees:
        drawing.trees += tree_drawings(scene, group, result.trees, full)
    return drawing


def still_drawing(scene: Scene, configuration: object = None, title: str = "bpfps") -> Drawing:
    """The robot at one full configuration (default: the neutral one)."""
    q = scene.robot.neutral() if configuration is None else scene.check_full(configuration)
    return Drawing(scene, np.zeros(1), q[None], title=title)


def contact_marker(scene: Scene, configuration: np.ndarray, pair: tuple[str, str]) -> Marker:
    """A marker midway between the witness points of ``pair`` at ``configuration``."""
    import coal

    robot = scene.robot
    gm = scene.geometry_model
    names = [g.name for g in gm.geometryObjects]
    for name in pair:
        if name not in names:
            raise OptionError("pair", pair, "names of the scene's bodies")
    model = robot.model
    data, gdata = model.createData(), pin.GeometryData(gm)
    pin.updateGeometryPlacements(model, data, gm, gdata, np.asarray(configuration, float))
    a, b = (names.index(n) for n in pair)
    request, result = coal.DistanceRequest(), coal.DistanceResult()
    request.enable_signed_distance = True
    coal.distance(
        gm.geometryObjects[a].geometry,
        gdata.oMg[a],
        gm.geometryObjects[b].geometry,
        gdata.oMg[b],
        request,
        result,
    )
    middle = 0.5 * (np.asarray(result.getNearestPoint1()) + np.asarray(result.getNearestPoint2()))
    return Marker(f"contact {pair[0]}-{pair[1]}", middle, 0.025, CONTACT_COLOR)
