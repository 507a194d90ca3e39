"""A timed plan for a real controller: ROS 2 ``trajectory_msgs/JointTrajectory``, one per arm.

:func:`export_plan` reads a ``plan.json`` (:func:`bpfps.dualarm.io.load_plan`: validated and
replayed again), samples its motion at the file's own rate (or another), and writes one
``JointTrajectory`` per arm -- its joint names, and per point the positions, velocities and
accelerations of the exact motion and the time from the start -- all on one clock: every
message has the same header stamp, so the arms start together. Two formats:

* ``"yaml"``: ``joint_trajectories.yaml``, topic → message, as ``ros2 topic echo`` prints
  them (``header``, ``joint_names``, ``points``);
* ``"ros2-bag"``: a ROS 2 bag folder ``ros2_bag`` (sqlite3, written with ``rosbags``: pure
  Python, no ROS install), one message per arm on ``/<arm>/joint_trajectory``.

Files are written whole or not at all (a temporary file or folder moved into place).
"""

from __future__ import annotations

import os
import shutil
import tempfile
from pathlib import Path

import numpy as np

from bpfps.errors import OptionError
from bpfps.files import signals_deferred, write_text_atomically

__all__ = ["FORMATS", "export_plan", "joint_trajectories", "read_ros2_bag"]

#: What :func:`export_plan` writes.
FORMATS = ("ros2-bag", "yaml")


def joint_trajectories(data: dict, scenario, motion, rate_hz: float | None = None) -> dict:
    """Per arm (or the planned group), the sampled motion: ``{"joint_names", "time_s",
    "positions", "velocities", "accelerations"}`` (rad, rad/s, rad/s², s from the start).

    ``rate_hz``: None takes the plan's own sampling (``data["sampled"]``)."""
    robot = scenario.robot
    sampled = data.get("sampled") or {}
    if rate_hz is None:
        times = np.asarray(sampled.get("times_s", [0.0]), dtype=np.float64)
    else:
        if (
            isinstance(rate_hz, bool)
            or not isinstance(rate_hz, int | float)
            or not (0.1 <= rate_hz <= 10_000)
        ):
            raise OptionError("rate_hz", rate_hz, "a rate from 0.1 to 10000 Hz")
        steps = np.arange(0.0, motion.duration, 1.0 / rate_hz)
        ends = steps.size == 0 or steps[-1] < motion.duration
        times = np.r_[steps, motion.duration] if ends else steps
    q, qd, qdd = motion.states(times)
    mode = data.get("mode")
    arms = ("main", "slave") if mode != "single" else motion.groups
    out = {}
    for arm in arms:
        group = robot.group(arm)
        idx = group.q_indices
        out[arm] = {
            "joint_names": list(group.joints),
            "time_s": times,
            "positions": q[:, idx],
            "velocities": qd[:, idx],
            "accelerations": qdd[:, idx],
        }
    return out


def _duration(t: float) -> dict[str, int]:
    nanoseconds = round(t * 1e9)
    return {"sec": nanoseconds // 1_000_000_000, "nanosec": nanoseconds % 1_000_000_000}


def _yaml(trajectories: dict) -> str:
    import yaml

    doc = {}
    for arm, t in trajectories.items():
        doc[f"/{arm}/joint_trajectory"] = {
            "header": {"stamp": {"sec": 0, "nanosec": 0}, "frame_id": ""},
            "joint_names": t["joint_names"],
            "points": [
                {
                    "positions": p.tolist(),
                    "velocities": v.tolist(),
                    "accelerations": a.tolist(),
                    "effort": [],
                    "time_from_start": _duration(float(s)),
                }
                for s, p, v, a in zip(
                    t["time_s"], t["positions"], t["velocities"], t["accelerations"], strict=True
                )
            ],
        }
    return yaml.safe_dump(doc, sort_keys=False, default_flow_style=None)


def _write_bag(folder: Path, trajectories: dict) -> None:
    from rosbags.rosbag2 import Writer
    from rosbags.typesys import Stores, get_typestore

    store = get_typestore(Stores.ROS2_HUMBLE)
    types = store.types
    Header, Time = types["std_msgs/msg/Header"], types["builtin_interfaces/msg/Time"]
    Duration = types["builtin_interfaces/msg/Duration"]
    Trajectory = types["trajectory_msgs/msg/JointTrajectory"]
    Point = types["trajectory_msgs/msg/JointTrajectoryPoint"]
    with Writer(folder, version=8) as writer:
        for arm, t in trajectories.items():
            message = Trajectory(
                header=Header(stamp=Time(sec=0, nanosec=0), frame_id=""),
                joint_names=t["joint_names"],
                points=[
                    Point(
                        positions=np.ascontiguousarray(p, dtype=np.float64),
                        velocities=np.ascontiguousarray(v, dtype=np.float64),
                        accelerations=np.ascontiguousarray(a, dtype=np.float64),
                        effort=np.zeros(0, dtype=np.float64),
                        time_from_start=Duration(**_duration(float(s))),
                    )
                    for s, p, v, a in zip(
                        t["time_s"],
                        t["positions"],
                        t["velocities"],
                        t["accelerations"],
                        strict=True,
                    )
                ],
            )
            connection = writer.add_connection(
                f"/{arm}/joint_trajectory", Trajectory.__msgtype__, typestore=store
            )
            writer.write(connection, 0, store.serialize_cdr(message, Trajectory.__msgtype__))


def read_ros2_bag(folder: Path | str) -> dict:
    """The trajectories of a bag written by :func:`export_plan` (topic → ``{"joint_names",
    "time_s", "positions", "velocities", "accelerations"}``), read back with ``rosbags``."""
    from rosbags.rosbag2 import Reader
    from rosbags.typesys import Stores, get_typestore

    store = get_typestore(Stores.ROS2_HUMBLE)
    out = {}
    with Reader(Path(folder)) as reader:
        for connection, _, raw in reader.messages():
            message = store.deserialize_cdr(raw, connection.msgtype)
            points = message.points
            out[connection.topic] = {
                "joint_names": list(message.joint_names),
                "time_s": np.array(
                    [p.time_from_start.sec + p.time_from_start.nanosec * 1e-9 for p in points]
                ),
                "positions": np.array([p.positions for p in points]),
                "velocities": np.array([p.velocities for p in points]),
                "accelerations": np.array([p.accelerations for p in points]),
            }
    return out


def export_plan(
    plan_path: Path | str, fmt: str, out: Path | str, rate_hz: float | None = None
) -> Path:
    """Write the plan's motion for a controller (module docstring); returns what it wrote
    (``out/joint_trajectories.yaml`` or the bag folder ``out/ros2_bag``).

    Raises:
        OptionError: an unknown format, a bad rate, a plan without a motion, or a bag
            folder already there.
        ModelFileError: the plan file is not a valid plan.
    """
    from bpfps.dualarm.io import load_plan

    if fmt not in FORMATS:
        raise OptionError("format", fmt, f"one of {list(FORMATS)}")
    data, scenario, motion = load_plan(plan_path)
    if motion is None:
        raise OptionError("plan", str(plan_path), "a solved plan with a motion to export")
    trajectories = joint_trajectories(data, scenario, motion, rate_hz)
    out_dir = Path(out)
    out_dir.mkdir(parents=True, exist_ok=True)
    if fmt == "yaml":
        return write_text_atomically(out_dir / "joint_trajectories.yaml", _yaml(trajectories))
    target = out_dir / "ros2_bag"
    if os.path.lexists(target):
        raise OptionError("--out", str(target), "a folder without a ros2_bag in it")
    staging = Path(tempfile.mkdtemp(prefix=".ros2_bag-", dir=out_dir))
    try:
        with signals_deferred():
            _write_bag(staging / "bag", trajectories)
            os.replace(staging / "bag", target)
    finally:
        shutil.rmtree(staging, ignore_errors=True)
    return target
