"""Every misuse raises the project's error, carrying the offending data."""

from __future__ import annotations

import time

import numpy as np
import pytest

from bpfps.errors import (
    ConfigurationShapeError,
    DuplicateNameError,
    JointLimitError,
    ModelFileError,
    NonFiniteConfigurationError,
    OptionError,
    UnknownNameError,
)
from bpfps.model import MAX_XML_BYTES, load_robot
from bpfps.scenario import load_scenario
from bpfps.scene import Scene


def test_group_check_raises_ConfigurationShapeError_if_length_is_wrong(dual_arm):
    with pytest.raises(ConfigurationShapeError) as info:
        dual_arm.group("main").check(np.zeros(5))
    assert info.value.expected == 6 and info.value.got == (5,)


def test_group_check_raises_ConfigurationShapeError_if_not_one_dimensional(dual_arm):
    with pytest.raises(ConfigurationShapeError) as info:
        dual_arm.group("both").check(np.zeros((2, 6)))
    assert info.value.got == (2, 6)


def test_group_check_raises_NonFiniteConfigurationError_if_nan_or_inf(dual_arm):
    q = np.zeros(6)
    q[2], q[4] = np.nan, np.inf
    with pytest.raises(NonFiniteConfigurationError) as info:
        dual_arm.group("main").check(q)
    assert info.value.indices == [2, 4]


def test_group_check_raises_JointLimitError_if_outside_range_naming_arm_joint_value_range(dual_arm):
    q = np.zeros(6)
    q[3] = np.radians(180.0)  # joint 4 range is [-110, 170] deg
    with pytest.raises(JointLimitError) as info:
        dual_arm.group("slave").check(q)
    err = info.value
    assert (err.arm, err.joint) == ("slave", "slave_joint4")
    assert err.value == pytest.approx(np.radians(180.0))
    assert (err.lower, err.upper) == pytest.approx((np.radians(-110.0), np.radians(170.0)))
    assert "slave_joint4" in str(err) and "170" in str(err)


def test_robot_group_raises_UnknownNameError_if_group_is_unknown_listing_valid_names(dual_arm):
    with pytest.raises(UnknownNameError) as info:
        dual_arm.group("left")
    assert {"main", "slave", "both"} <= set(info.value.valid)
    assert "main" in str(info.value)


def test_robot_frame_id_raises_UnknownNameError_if_frame_is_unknown(dual_arm):
    with pytest.raises(UnknownNameError) as info:
        dual_arm.frame_id("main_gripper")
    assert "main_flange" in info.value.valid


def test_scene_remove_obstacle_raises_UnknownNameError_if_obstacle_is_unknown(dual_arm):
    scene = Scene(dual_arm)
    scene.add_sphere("ball", [1, 1, 1], 0.1)
    with pytest.raises(UnknownNameError) as info:
        scene.remove_obstacle("bal")
    assert info.value.valid == ["ball"]


def test_scene_add_obstacle_raises_DuplicateNameError_if_name_is_taken(dual_arm):
    scene = Scene(dual_arm)
    scene.add_sphere("ball", [1, 1, 1], 0.1)
    with pytest.raises(DuplicateNameError):
        scene.add_sphere("ball", [2, 2, 2], 0.1)
    with pytest.raises(DuplicateNameError):
        scene.add_sphere("main_link2_0", [2, 2, 2], 0.1)


@pytest.mark.parametrize(
    ("kwargs", "name"),
    [
        ({"centre": [0, 0], "radius": 0.1}, "sphere centre"),
        ({"centre": [0, 0, np.nan], "radius": 0.1}, "sphere centre"),
        ({"centre": [0, 0, 0], "radius": -0.1}, "sphere radius"),
        ({"centre": [0, 0, 0], "radius": float("inf")}, "sphere radius"),
    ],
)
def test_scene_add_sphere_raises_OptionError_if_geometry_is_bad(dual_arm, kwargs, name):
    with pytest.raises(OptionError) as info:
        Scene(dual_arm).add_sphere("ball", **kwargs)
    assert info.value.name == name


def test_scene_raises_OptionError_if_safety_margin_is_negative(dual_arm):
    with pytest.raises(OptionError) as info:
        Scene(dual_arm, safety_margin_m=-0.01)
    assert info.value.value == -0.01


def test_sample_segment_raises_OptionError_if_resolution_is_not_positive(dual_arm):
    checker = Scene(dual_arm).checker("main")
    with pytest.raises(OptionError):
        checker.sample_segment(np.zeros(6), np.ones(6) * 0.1, 0.0)


def test_certify_segment_raises_JointLimitError_if_an_end_is_out_of_range(dual_arm):
    checker = Scene(dual_arm).checker("main")
    with pytest.raises(JointLimitError):
        checker.certify_segment(np.zeros(6), np.full(6, 4.0))


def test_load_robot_raises_ModelFileError_if_file_is_missing(tmp_path):
    with pytest.raises(ModelFileError) as info:
        load_robot(tmp_path / "nope.urdf")
    assert "nope.urdf" in str(info.value)


def test_load_robot_raises_ModelFileError_if_xml_is_malformed(tmp_path):
    path = tmp_path / "bad.urdf"
    path.write_text("<robot name='x'><link name='a'></robot>")
    with pytest.raises(ModelFileError) as info:
        load_robot(path)
    assert "well-formed" in info.value.reason


def test_load_robot_raises_ModelFileError_if_root_is_not_robot(tmp_path):
    path = tmp_path / "bad.urdf"
    path.write_text("<sdf version='1.6'/>")
    with pytest.raises(ModelFileError) as info:
        load_robot(path)
    assert "<sdf>" in info.value.reason


def test_load_robot_raises_ModelFileError_quickly_if_xml_declares_entities(tmp_path):
    bomb = (
        '<?xml version="1.0"?>\n<!DOCTYPE robot [\n<!ENTITY e0 "lol">\n'
        + "\n".join(f'<!ENTITY e{i} "{("&e" + str(i - 1) + ";") * 10}">' for i in range(1, 12))
        + "\n]>\n<robot name='&e11;'/>"
    )
    # the classic "billion laughs": 10^11 expansions if a parser expanded it
    path = tmp_path / "bomb.urdf"
    path.write_text(bomb)
    t0 = time.perf_counter()
    with pytest.raises(ModelFileError) as info:
        load_robot(path)
    assert time.perf_counter() - t0 < 1.0
    assert "ENTITY" in info.value.reason


def test_load_robot_raises_ModelFileError_if_file_is_huge(tmp_path):
    path = tmp_path / "huge.urdf"
    with path.open("w") as f:
        f.write("<robot name='x'>")
        f.write("<!-- padding -->" * (MAX_XML_BYTES // 16 + 1))
        f.write("</robot>")
    with pytest.raises(ModelFileError) as info:
        load_robot(path)
    assert "bytes" in info.value.reason


def test_load_robot_locks_prismatic_joints_and_refuses_a_robot_with_nothing_to_plan(tmp_path):
    path = tmp_path / "slider.urdf"
    path.write_text(
        "<robot name='s'><link name='a'/><link name='b'/>"
        "<joint name='j' type='prismatic'><parent link='a'/><child link='b'/>"
        "<axis xyz='1 0 0'/><limit lower='0' upper='1' effort='1' velocity='1'/></joint></robot>"
    )
    with pytest.raises(ModelFileError) as info:
        load_robot(path)
    assert "no revolute joint" in info.value.reason and "'j'" in info.value.reason


def test_load_robot_plans_a_continuous_joint_within_its_range_and_refuses_a_planar_one(
    tmp_path,
):
    path = tmp_path / "wheel.urdf"
    path.write_text(
        "<robot name='w'><link name='a'/><link name='b'/>"
        "<joint name='spin' type='continuous'><parent link='a'/><child link='b'/>"
        "<axis xyz='0 0 1'/></joint></robot>"
    )
    wheel = load_robot(path)
    assert wheel.continuous_joints == ("spin",)
    assert wheel.group("all").lower[0] == -np.pi and wheel.group("all").upper[0] == np.pi
    path.write_text(path.read_text().replace("continuous", "planar"))
    with pytest.raises(ModelFileError) as info:
        load_robot(path)
    assert "'spin'" in info.value.reason and "cannot be planned" in info.value.reason


def test_load_scenario_raises_UnknownNameError_if_name_is_not_shipped():
    with pytest.raises(UnknownNameError) as info:
        load_scenario("paper-table6")
    assert "paper-table5" in info.value.valid


def test_load_scenario_raises_ModelFileError_if_a_key_is_unknown(tmp_path):
    path = tmp_path / "s.toml"
    path.write_text('name = "s"\nobstacle = []\n')
    with pytest.raises(ModelFileError) as info:
        load_scenario(path)
    assert "obstacle" in info.value.reason


def test_load_scenario_raises_JointLimitError_if_a_start_is_out_of_range(tmp_path):
    path = tmp_path / "s.toml"
    path.write_text(
        'name = "s"\n[groups.main]\n'
        "start_deg = [0, 0, 0, 180, 0, 0]\ngoal_deg = [0, 0, 0, 0, 0, 0]\n"
    )
    with pytest.raises(JointLimitError) as info:
        load_scenario(path)
    assert info.value.joint == "main_joint4"


def test_cli_reports_errors_without_traceback(capsys):
    from bpfps.cli import main

    assert main(["demo", "--scenario", "nowhere"]) == 2
    err = capsys.readouterr().err
    assert "unknown scenario 'nowhere'" in err and "Traceback" not in err


def test_group_checker_raises_StaleCheckerError_if_scene_changed_since(dual_arm):
    from bpfps.errors import StaleCheckerError

    scene = Scene(dual_arm)
    checker = scene.checker("main")
    q = np.zeros(6)
    assert checker.is_valid(q)
    scene.add_sphere("new", [1.0, 1.0, 1.0], 0.1)
    for call in (
        lambda: checker.is_valid(q),
        lambda: checker.clearance(q),
        lambda: checker.check_motion(q, q + 0.1),
        lambda: checker.closest(q),
    ):
        with pytest.raises(StaleCheckerError) as info:
            call()
        assert info.value.group == "main"
    assert scene.checker("main").is_valid(q)  # a new checker sees the new scene


def test_scene_is_valid_accepts_lists_and_raises_ConfigurationShapeError_if_length_is_wrong(
    dual_arm,
):
    scene = Scene(dual_arm)
    assert scene.is_valid([0.0] * 12) == scene.is_valid(np.zeros(12))
    with pytest.raises(ConfigurationShapeError):
        scene.is_valid([0.0] * 6)
    with pytest.raises(NonFiniteConfigurationError):
        scene.is_valid([np.nan] * 12)
