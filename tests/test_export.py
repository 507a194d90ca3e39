"""A timed plan as ROS 2 JointTrajectory messages: read back, they are plan.json's motion."""

from __future__ import annotations

import json

import numpy as np
import pytest
import yaml

from bpfps.cli import main
from bpfps.dualarm.export import export_plan, read_ros2_bag
from bpfps.errors import OptionError


@pytest.fixture(scope="module")
def planned(tmp_path_factory):
    out = tmp_path_factory.mktemp("plan")
    assert main(["plan", "paper-table5", "--out", str(out)]) == 0
    return out


def test_the_bag_holds_one_trajectory_per_arm_on_one_clock(planned, tmp_path, capsys):
    assert (
        main(["export", str(planned / "plan.json"), "--format", "ros2-bag", "--out", str(tmp_path)])
        == 0
    )
    assert "ros2_bag" in capsys.readouterr().out
    data = json.loads((planned / "plan.json").read_text())
    bag = read_ros2_bag(tmp_path / "ros2_bag")
    assert set(bag) == {"/main/joint_trajectory", "/slave/joint_trajectory"}
    times = np.array(data["sampled"]["times_s"])
    for arm in ("main", "slave"):
        t = bag[f"/{arm}/joint_trajectory"]
        assert t["joint_names"] == [f"{arm}_joint{k}" for k in range(1, 7)]
        np.testing.assert_allclose(t["time_s"], times, atol=1e-9)
        np.testing.assert_allclose(t["positions"], data["sampled"][f"{arm}_rad"], atol=1e-12)
        # the velocities are the motion's: they integrate to its positions
        moved = np.trapezoid(t["velocities"], t["time_s"], axis=0)
        np.testing.assert_allclose(moved, t["positions"][-1] - t["positions"][0], atol=2e-3)
        assert np.abs(t["velocities"][[0, -1]]).max() < 1e-9  # rest to rest
    with pytest.raises(OptionError, match="ros2_bag"):  # never over an existing bag
        export_plan(planned / "plan.json", "ros2-bag", tmp_path)


def test_the_yaml_is_what_ros2_topic_echo_prints(planned, tmp_path):
    path = export_plan(planned / "plan.json", "yaml", tmp_path, rate_hz=10.0)
    doc = yaml.safe_load(path.read_text())
    bag_like = doc["/slave/joint_trajectory"]
    assert set(bag_like) == {"header", "joint_names", "points"}
    points = bag_like["points"]
    assert set(points[0]) == {
        "positions",
        "velocities",
        "accelerations",
        "effort",
        "time_from_start",
    }
    stamps = [p["time_from_start"]["sec"] + p["time_from_start"]["nanosec"] * 1e-9 for p in points]
    assert np.allclose(np.diff(stamps)[:-1], 0.1)
    assert len(doc["/main/joint_trajectory"]["points"]) == len(points)


def test_bad_exports_are_refused(planned, tmp_path):
    with pytest.raises(OptionError, match="format"):
        export_plan(planned / "plan.json", "csv", tmp_path)
    with pytest.raises(OptionError, match="rate"):
        export_plan(planned / "plan.json", "yaml", tmp_path, rate_hz=0.0)
    assert main(["export", str(planned / "plan.json"), "--format", "csv"]) == 2
