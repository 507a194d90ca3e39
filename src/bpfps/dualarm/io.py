"""``plan.json``: a dual-arm plan on disk, and back (schema ``bpfps.plan``, version 1).

The file holds everything needed to replay, check and draw the plan without planning again:

* ``schema``, ``version``, ``bpfps`` (the package version that wrote it);
* ``scenario``: its name and, for a scenario file of the user's, its path;
* ``mode``, ``planner``, ``seed``, ``status``, ``message``;
* ``arms``: per arm (``main``, ``slave``; ``both`` for composite) its path waypoints (rad),
  planner figures (iterations, tree nodes, path nodes, joint-space length), the raw path
  before optimisation, the search trees (``nodes_rad`` in the arm's joints, ``parents``,
  ``size``; at most :data:`MAX_SAVED_TREE_NODES` nodes each) and, for the slave in
  space-time, the time of each waypoint;
* ``trajectories``: per joint group the exact trajectory (its lines and constant-acceleration
  phases, :class:`bpfps.trajectory.Trajectory`), from which any time can be evaluated;
* ``sampled``: the motion of both arms sampled at ``rate_hz`` (times, and per arm the joint
  angles in rad): what a controller would be sent;
* ``figures``: motion duration, flange path lengths, time spent per stage, the slave's
  horizon;
* ``validation``: the replay (free, smallest clearance, when and which pair, samples, step);
* ``no_planning``: the straight motion of both arms (Figure 10) and its first contact;
* ``options``: the options the plan was made with.

:func:`load_plan` rebuilds the scenario and the :class:`~bpfps.dualarm.replay.Motion`.
Files with another schema name or a newer version are refused with a clear error.
"""

from __future__ import annotations

import functools
import json
import math
from dataclasses import asdict, fields
from importlib import metadata, resources
from pathlib import Path

import numpy as np

from bpfps.dualarm.plan import DualArmOptions, DualPlan
from bpfps.dualarm.replay import Motion, Replay, replay
from bpfps.errors import ModelFileError
from bpfps.files import read_text, write_atomically
from bpfps.jointspace import ArmPlan
from bpfps.planner import PlanResult
from bpfps.planner.options import describe
from bpfps.scenario import Scenario, load_scenario, shipped_scenarios
from bpfps.trajectory import Trajectory

SCHEMA = "bpfps.plan"
#: Version 2 added ``task`` (a task plan's segments, events and object) and
#: ``sampled.object_pose``; version 1 files are read as before.
VERSION = 2
#: Rate of the sampled motion in plan.json, Hz.
SAMPLE_RATE_HZ = 100.0
#: Nodes saved per search tree (a tree's first nodes form a tree: parents come first).
MAX_SAVED_TREE_NODES = 2000

_TRAJECTORY_FIELDS = (
    "waypoints",
    "waypoint_times",
    "line_start",
    "line_delta",
    "t0",
    "dt",
    "line_of_phase",
    "s0",
    "v0",
    "u",
)


def _version() -> str:
    try:
        return metadata.version("bpfps")
    except metadata.PackageNotFoundError:  # pragma: no cover - running from a checkout
        return "unknown"


def _number(x: float) -> float | None:
    return None if x is None or (isinstance(x, float) and not math.isfinite(x)) else float(x)


def trajectory_to_dict(trajectory: Trajectory) -> dict[str, object]:
    """A trajectory as plain lists (exact: every array it is made of)."""
    return {name: np.asarray(getattr(trajectory, name)).tolist() for name in _TRAJECTORY_FIELDS}


def trajectory_from_dict(data: dict) -> Trajectory:
    """The inverse of :func:`trajectory_to_dict`."""
    arrays = {name: np.asarray(data[name], dtype=float) for name in _TRAJECTORY_FIELDS}
    dof = arrays["waypoints"].shape[1]
    arrays["line_start"] = arrays["line_start"].reshape(-1, dof)
    arrays["line_delta"] = arrays["line_delta"].reshape(-1, dof)
    arrays["line_of_phase"] = arrays["line_of_phase"].astype(np.int64)
    return Trajectory(**arrays)


def _arm(result: ArmPlan | PlanResult) -> dict[str, object]:
    r = result.result if isinstance(result, ArmPlan) else result
    out: dict[str, object] = {
        "status": r.status.value,
        "planner": r.planner,
        "iterations": r.iterations,
        "tree_nodes": r.tree_nodes,
        "path_nodes": r.path_nodes,
        "collision_queries": r.collision_queries,
        "planning_time_s": r.wall_time_s,
    }
    dof = r.path.shape[1] if isinstance(result, ArmPlan) else r.path.shape[1] - 1
    if isinstance(result, ArmPlan):
        out["waypoints_rad"] = r.path.tolist()
        out["path_length_rad"] = r.path_length
        out["flange_length_m"] = result.flange_length_m
    else:  # space-time states [q, τ]
        out["waypoints_rad"] = r.path[:, :-1].tolist()
        out["state_path_length"] = r.path_length
    out["raw_waypoints_rad"] = r.raw_path[:, :dof].tolist() if r.raw_path.size else []
    out["trees"] = [
        {
            "nodes_rad": t.nodes[:MAX_SAVED_TREE_NODES, :dof].round(6).tolist(),
            "parents": t.parents[:MAX_SAVED_TREE_NODES].tolist(),
            "size": t.size,
        }
        for t in r.trees
    ]
    return out


def _replay(result: Replay | None) -> dict[str, object] | None:
    if result is None:
        return None
    out = {k: v for k, v in asdict(result).items() if k != "first_contact"}
    out["min_pair"] = list(result.min_pair)
    out["first_contact"] = (
        None
        if result.first_contact is None
        else {
            "time_s": result.first_contact.time_s,
            "pair": list(result.first_contact.pair),
            "depth_m": result.first_contact.depth_m,
        }
    )
    return out


def _options(options: DualArmOptions | None) -> dict[str, object]:
    if options is None:
        return {}
    out: dict[str, object] = {}
    for f in fields(options):
        value = getattr(options, f.name)
        if f.name in ("main", "slave"):
            out[f.name] = (
                None if value is None else {"type": type(value).__name__, **describe(value)}
            )
        elif isinstance(value, np.ndarray):
            out[f.name] = value.tolist()
        elif isinstance(value, tuple):
            out[f.name] = list(value)
        else:
            out[f.name] = value
    return out


def plan_to_dict(
    plan: DualPlan,
    scenario: Scenario,
    planner: str,
    seed: int | None,
    no_planning: Replay | None = None,
    flange_lengths_m: dict[str, float] | None = None,
) -> dict[str, object]:
    """The ``plan.json`` content of a plan (see the module docstring)."""
    shipped = (
        scenario.name in shipped_scenarios()
        and scenario.path is not None
        and (scenario.path.parent.name == "scenarios")
    )
    data: dict[str, object] = {
        "schema": SCHEMA,
        "version": VERSION,
        "bpfps": _version(),
        "scenario": {"name": scenario.name, "path": None if shipped else str(scenario.path)},
        "mode": plan.mode,
        "planner": planner,
        "seed": seed,
        "status": plan.status.value,
        "solved": plan.success,
        "message": plan.message,
        "arms": {name: _arm(result) for name, result in plan.arms.items() if result is not None},
        "trajectories": {name: trajectory_to_dict(t) for name, t in plan.trajectories.items()},
        "figures": {
            "duration_s": _number(plan.duration_s),
            "horizon_s": _number(plan.horizon_s),
            "timings_s": dict(plan.timings_s),
            "flange_length_m": flange_lengths_m or {},
        },
        "validation": _replay(plan.replay),
        "no_planning": _replay(no_planning),
        "options": _options(plan.options),
    }
    if plan.goals:  # pose goals: the goal each arm reached, and its pose error
        data["goals"] = plan.goals
    slave = plan.arms.get("slave")
    if isinstance(slave, PlanResult) and slave.success and plan.options is not None:
        data["arms"]["slave"]["waypoint_times_s"] = (
            slave.path[:, -1] / plan.options.time_scale
        ).tolist()
    if plan.motion is not None:
        times = np.arange(0.0, plan.motion.duration + 0.5 / SAMPLE_RATE_HZ, 1.0 / SAMPLE_RATE_HZ)
        times = np.minimum(times, plan.motion.duration)
        q = plan.motion.configurations(times)
        robot = scenario.robot
        arms = ("main", "slave") if plan.mode != "single" else tuple(plan.trajectories)
        data["sampled"] = {
            "rate_hz": SAMPLE_RATE_HZ,
            "times_s": times.tolist(),
            **{f"{arm}_rad": q[:, robot.group(arm).q_indices].tolist() for arm in arms},
        }
    return data


def _shape(shape) -> dict[str, object]:
    """A Sphere, Box or Capsule as a scenario file's obstacle table ({kind: {...}})."""
    from dataclasses import fields as shape_fields

    values = {f.name: np.asarray(getattr(shape, f.name)).tolist() for f in shape_fields(shape)}
    return {type(shape).__name__.lower(): values}


def task_plan_to_dict(plan, seed: int | None) -> dict[str, object]:
    """The ``plan.json`` content of a :class:`~bpfps.dualarm.task.TaskPlan` (version 2):
    the usual keys (``mode`` ``"task"``), and ``task``: the task file, the object, the
    segments (each with its group, start time, start configuration, exact trajectory, who
    holds the object and which links are exempt, its figures and its replay) and the
    events; ``sampled`` adds the object's pose (x, y, z, qx, qy, qz, qw) at each time."""
    import pinocchio as pin

    task = plan.task
    scenario = task.scenario
    shipped = task.path is not None and task.path.parent.name in ("tasks", "scenarios")
    segments = []
    for segment in plan.segments:
        ((group, trajectory),) = segment.motion.trajectories.items()
        segments.append(
            {
                "name": segment.name,
                "step": segment.step,
                "kind": segment.kind,
                "group": group,
                "t0_s": segment.t0,
                "fixed_rad": segment.motion.fixed.tolist(),
                "trajectory": trajectory_to_dict(trajectory),
                "holders": [
                    {
                        "arm": h.arm,
                        "frame": h.frame,
                        "grasp": h.grasp.homogeneous.tolist(),
                        "allowed": list(h.allowed),
                    }
                    for h in segment.holders
                ],
                "rest": None if segment.rest is None else segment.rest.homogeneous.tolist(),
                "allowed": list(segment.allowed),
                "figures": dict(segment.figures),
                "validation": _replay(segment.replay),
            }
        )
    least = min(plan.segments, key=lambda s: s.replay.min_clearance_m, default=None)
    validation = None if least is None else _replay(least.replay)
    if validation is not None:  # the closest segment's, free only when every one is
        validation["free"] = all(segment.replay.free for segment in plan.segments)
    data: dict[str, object] = {
        "schema": SCHEMA,
        "version": VERSION,
        "bpfps": _version(),
        "scenario": {
            "name": scenario.name,
            "path": None if scenario.name in shipped_scenarios() else str(scenario.path),
        },
        "mode": "task",
        "planner": "BPFPS-RRT",
        "seed": seed,
        "status": "solved" if plan.solved else "failed",
        "solved": plan.solved,
        "message": plan.message,
        "arms": {},
        "trajectories": {},
        "figures": {"duration_s": _number(plan.duration_s), "timings_s": dict(plan.timings_s)},
        "validation": validation,
        "no_planning": None,
        "options": None,
        "task": {
            "name": task.name,
            "path": None if shipped else str(task.path),
            "object": None
            if task.object_name is None
            else {
                "name": task.object_name,
                "shape": _shape(task.shape),
                "pose": task.pose.homogeneous.tolist(),
            },
            "segments": segments,
            "events": [
                {"time_s": e.time_s, "kind": e.kind, "arm": e.arm, "object": e.object}
                for e in plan.events
            ],
        },
    }
    if plan.segments:
        motion = plan.motion
        times = np.arange(0.0, motion.duration + 0.5 / SAMPLE_RATE_HZ, 1.0 / SAMPLE_RATE_HZ)
        times = np.minimum(times, motion.duration)
        q = motion.configurations(times)
        robot = scenario.robot
        data["sampled"] = {
            "rate_hz": SAMPLE_RATE_HZ,
            "times_s": times.tolist(),
            **{
                f"{arm}_rad": q[:, robot.group(arm).q_indices].tolist()
                for arm in ("main", "slave")
                if arm in robot.groups
            },
        }
        if task.object_name is not None:
            data["sampled"]["object_pose"] = [
                pin.SE3ToXYZQUAT(pin.SE3(T)).tolist() for T in motion.object_poses(times)
            ]
    return data


def write_plan(path: Path | str, data: dict[str, object]) -> Path:
    """Write ``plan.json`` (strict JSON: non-finite numbers become null)."""
    return write_atomically(path, (json.dumps(_finite(data), indent=1) + "\n").encode("utf-8"))


def _finite(value):
    if isinstance(value, dict):
        return {k: _finite(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_finite(v) for v in value]
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value


def plan_schema() -> dict:
    """The JSON Schema of ``plan.json`` (draft 2020-12), shipped as ``plan.schema.json``."""
    return json.loads((resources.files("bpfps") / "dualarm" / "plan.schema.json").read_text())


def _load_task(data: dict, where: str):
    """A task plan's scenario and :class:`~bpfps.dualarm.task.TaskMotion`, every segment
    checked like a plan's trajectory and replayed again in the scene as it had it."""
    import pinocchio as pin

    from bpfps.dualarm.task import Hold, TaskMotion, TaskSegment, load_task, replay_task
    from bpfps.scenario import _obstacle

    info = data["task"]
    task = load_task(info["path"] or info["name"])
    scenario = task.scenario
    robot = scenario.robot
    body = info["object"]
    if (body and body["name"]) != task.object_name:
        raise ModelFileError(
            where,
            f"task/object: {body and body['name']!r} is not the task's object {task.object_name!r}",
        )
    shape = None if body is None else _obstacle({"name": body["name"], **body["shape"]}, where)[1]

    def pose(value, what: str) -> pin.SE3:
        m = np.asarray(value, dtype=np.float64)
        if m.shape != (4, 4) or not np.all(np.isfinite(m)):
            raise ModelFileError(where, f"{what}: a 4×4 matrix of finite numbers")
        rotation = m[:3, :3]
        if np.abs(rotation.T @ rotation - np.eye(3)).max() > 1e-6 or np.linalg.det(rotation) < 0:
            raise ModelFileError(where, f"{what}: its rotation is not a rotation")
        return pin.SE3(m)

    segments = []
    clock = 0.0
    for k, entry in enumerate(info["segments"]):
        what = f"task/segments/{k}"
        group = entry["group"]
        if group not in robot.groups:
            raise ModelFileError(where, f"{what}: the robot has no group {group!r}")
        trajectory = _checked_trajectory(entry["trajectory"], robot.group(group), where)
        if abs(entry["t0_s"] - clock) > _TOLERANCE:
            raise ModelFileError(
                where,
                f"{what}: starts at {entry['t0_s']:.6g} s, the one before ends at {clock:.6g} s",
            )
        holders = tuple(
            Hold(h["arm"], h["frame"], pose(h["grasp"], f"{what}/holders"), tuple(h["allowed"]))
            for h in entry["holders"]
        )
        for h in holders:
            if not robot.model.existFrame(h.frame):
                raise ModelFileError(where, f"{what}/holders: no frame {h.frame!r}")
        rest = None if entry["rest"] is None else pose(entry["rest"], f"{what}/rest")
        if rest is None and not holders and shape is not None:
            raise ModelFileError(where, f"{what}: the object neither rests nor is held")
        fixed = scenario.scene.check_full(entry["fixed_rad"], f"{what}/fixed_rad")
        motion = Motion(scenario.scene, {group: trajectory}, fixed)
        segments.append(
            TaskSegment(
                entry["name"],
                entry["step"],
                entry["kind"],
                group,
                motion,
                clock,
                holders,
                rest,
                tuple(entry["allowed"]),
                None,
                dict(entry["figures"]),
            )
        )
        clock += motion.duration
    motion = TaskMotion(scenario.scene, segments, scenario.full_configuration("start"))
    replays = replay_task(motion, task.object_name, shape)
    for segment, result in zip(segments, replays, strict=True):
        segment.replay = result
    data["validation_in_file"] = data.get("validation")
    least = min(replays, key=lambda r: r.min_clearance_m, default=None)
    data["validation"] = _replay(least)
    if least is not None:
        data["validation"]["free"] = all(r.free for r in replays)
    return scenario, motion


def load_plan(path: Path | str) -> tuple[dict, Scenario, Motion | None]:
    """Read ``plan.json``: the data, its scenario (loaded again) and the motion.

    Nothing in the file is trusted: it must be a regular file of at most
    :data:`MAX_PLAN_BYTES`, valid against :func:`plan_schema`, and every trajectory must
    fit its joint group (shapes, finite values, phase times, line indices, joint ranges,
    a duration of at most :data:`MAX_DURATION_S`). The motion is replayed again: the
    returned ``data["validation"]`` is this replay's, the file's own is kept as
    ``data["validation_in_file"]``.

    Raises:
        ModelFileError: not a bpfps plan, a newer version, or malformed (naming the field).
    """
    path = Path(path)
    where = str(path)
    try:
        data = json.loads(read_text(path, MAX_PLAN_BYTES))
    except json.JSONDecodeError as exc:
        raise ModelFileError(where, f"not valid JSON: {exc}") from None
    except RecursionError:
        raise ModelFileError(where, "not a plan: nested too deeply") from None
    if not isinstance(data, dict) or data.get("schema") != SCHEMA:
        raise ModelFileError(where, f"not a {SCHEMA} file")
    version = data.get("version")
    if not isinstance(version, int) or isinstance(version, bool) or not 1 <= version <= VERSION:
        raise ModelFileError(
            where, f"version {version!r}; this bpfps reads versions 1 to {VERSION}"
        )
    from jsonschema.exceptions import best_match

    error = best_match(_validator().iter_errors(data))
    if error is not None:
        field = "/".join(str(p) for p in error.absolute_path) or "(top)"
        raise ModelFileError(where, f"malformed plan at {field}: {_short(error.message)}")
    if data.get("task") is not None:
        scenario, motion = _load_task(data, where)
        return data, scenario, motion
    where_from = data["scenario"]["path"] or data["scenario"]["name"]
    scenario = load_scenario(where_from)
    motion = None
    if data.get("trajectories"):
        trajectories = {}
        for name, entry in data["trajectories"].items():
            if name not in scenario.robot.groups:
                raise ModelFileError(
                    where, f"trajectories/{name}: the scenario's robot has no group {name!r}"
                )
            trajectories[name] = _checked_trajectory(entry, scenario.robot.group(name), where)
        if ("main" in trajectories) == ("slave" in trajectories) or "both" in trajectories:
            motion = Motion(scenario.scene, trajectories, scenario.full_configuration("start"))
    if motion is not None:  # the file's verdict is not trusted: the motion is replayed
        data["validation_in_file"] = data.get("validation")
        data["validation"] = _replay(replay(motion))
    for arm, info in (data.get("arms") or {}).items():
        _check_arm(arm, info, scenario, where)
    return data, scenario, motion


#: Largest ``plan.json`` read, bytes.
MAX_PLAN_BYTES = 50_000_000
#: Longest motion a ``plan.json`` may hold, s.
MAX_DURATION_S = 3_600.0
#: Tolerance on a trajectory's joint ranges and phase times as read back.
_TOLERANCE = 1e-6


@functools.cache
def _validator():
    from jsonschema import Draft202012Validator

    return Draft202012Validator(plan_schema())


def _short(text: str) -> str:
    text = " ".join(text.split())
    return text if len(text) <= 160 else text[:157] + "..."


def _checked_trajectory(entry: dict, group, where: str) -> Trajectory:
    """A trajectory read back, refused unless it is one the group could follow."""
    what = f"trajectories/{group.name}"

    def bad(reason: str) -> ModelFileError:
        return ModelFileError(where, f"{what}: {reason}")

    try:
        arrays = {name: np.asarray(entry[name], dtype=np.float64) for name in _TRAJECTORY_FIELDS}
    except ValueError:
        raise bad("arrays of unequal rows") from None
    dof = group.size
    for name in ("waypoints", "line_start", "line_delta"):
        a = arrays[name]
        if a.size == 0 and name != "waypoints":
            arrays[name] = a = a.reshape(0, dof)
        if a.ndim != 2 or a.shape[1] != dof:
            raise bad(f"{name} must have {dof} columns (the group's joints), got {a.shape}")
    phases = len(arrays["t0"])
    for name in ("dt", "line_of_phase", "s0", "v0", "u"):
        if arrays[name].shape != (phases,):
            raise bad(f"{name} has {arrays[name].shape[0]} values, t0 has {phases}")
    if arrays["waypoint_times"].shape != (len(arrays["waypoints"]),):
        raise bad("waypoint_times must give one time per waypoint")
    if arrays["line_start"].shape != arrays["line_delta"].shape:
        raise bad("line_start and line_delta differ in shape")
    for name, a in arrays.items():
        if not np.all(np.isfinite(a)):
            raise bad(f"{name} holds a value that is not finite")
    lines = arrays["line_of_phase"]
    if phases and (
        np.any(lines != np.round(lines))
        or lines.min() < 0
        or lines.max() >= len(arrays["line_start"])
    ):
        raise bad(f"line_of_phase must index the {len(arrays['line_start'])} lines")
    t0, dt = arrays["t0"], arrays["dt"]
    if phases:
        if abs(t0[0]) > _TOLERANCE or np.any(np.abs(t0[1:] - (t0[:-1] + dt[:-1])) > _TOLERANCE):
            raise bad("phases must start at 0 s and follow each other")
        if t0[-1] + dt[-1] > MAX_DURATION_S:
            raise bad(f"lasts {t0[-1] + dt[-1]:.6g} s; at most {MAX_DURATION_S:g} s")
        ends = (arrays["s0"], arrays["s0"] + arrays["v0"] * dt + 0.5 * arrays["u"] * dt * dt)
        if any(np.any((s < -_TOLERANCE) | (s > 1 + _TOLERANCE)) for s in ends):
            raise bad("a phase leaves its line (path position outside [0, 1])")
    for name, q in (
        ("waypoints", arrays["waypoints"]),
        ("line_start", arrays["line_start"]),
        ("line ends", arrays["line_start"] + arrays["line_delta"]),
    ):
        outside = (q < group.lower - _TOLERANCE) | (q > group.upper + _TOLERANCE)
        if np.any(outside):
            row, col = (int(i) for i in np.argwhere(outside)[0])
            raise bad(
                f"{name}[{row}] puts joint {group.joints[col]!r} at {q[row, col]:.6g} rad, "
                f"outside [{group.lower[col]:.6g}, {group.upper[col]:.6g}]"
            )
    arrays["line_of_phase"] = lines.astype(np.int64)
    return Trajectory(**arrays)


def _check_arm(arm: str, info: dict, scenario: Scenario, where: str) -> None:
    """Waypoints and trees drawn by the replay: shapes, finite values, parent indices."""
    if arm not in scenario.robot.groups:
        raise ModelFileError(where, f"arms/{arm}: the scenario's robot has no group {arm!r}")
    dof = scenario.robot.group(arm).size
    for key in ("waypoints_rad", "raw_waypoints_rad"):
        rows = info.get(key) or []
        if any(len(row) != dof for row in rows):
            raise ModelFileError(where, f"arms/{arm}/{key}: every row needs {dof} values")
    for n, tree in enumerate(info.get("trees") or []):
        nodes, parents = tree["nodes_rad"], tree["parents"]
        if len(nodes) != len(parents) or any(len(row) != dof for row in nodes):
            raise ModelFileError(
                where, f"arms/{arm}/trees/{n}: one parent per node, {dof} values per node"
            )
        if any(not -1 <= p < k for k, p in enumerate(parents)):
            raise ModelFileError(
                where, f"arms/{arm}/trees/{n}/parents: each parent must come before its node"
            )
