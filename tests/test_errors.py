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
    within,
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


@pytest.mark.parametrize(
    ("value", "passes"),
    [
        ([0.0, 1.0, -1.0], True),  # a list, converted
        ([1.0, 1.0, -1.0], True),  # a bound itself is in range
        ([1.0 + 1e-12, 0.0, 0.0], False),
        ([np.nan, 0.0, 0.0], False),
        ([0.0, np.inf, 0.0], False),
        ([0.0, 0.0, -np.inf], False),
        ([0.0, 0.0], False),  # the wrong length
        ([[0.0, 0.0, 0.0]], False),  # not 1-D
        (["a", 0.0, 0.0], False),  # not numbers
    ],
)
def test_within_passes_only_finite_vectors_in_range(value, passes):
    lower, upper = -np.ones(3), np.ones(3)
    out = within(value, 3, lower, upper)
    assert (out is not None) == passes
    if passes:
        assert out.dtype == np.float64 and np.array_equal(out, np.asarray(value, dtype=float))
    # infinite bounds do not let an infinity through
    assert within([np.inf, 0.0, 0.0], 3, np.full(3, -np.inf), np.full(3, np.inf)) is None


def test_group_check_returns_the_array_itself_and_raises_as_before_on_every_bad_value(dual_arm):
    group = dual_arm.group("main")
    q = np.zeros(6)
    assert group.check(q) is q  # the fast path: no copy
    bad = q.copy()
    bad[3] = group.upper[3] + 1e-9
    with pytest.raises(JointLimitError) as info:
        group.check(bad)
    assert info.value.joint == group.joints[3]
    bad[3] = np.nan
    with pytest.raises(NonFiniteConfigurationError):
        group.check(bad)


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
    assert "plan_prismatic names the prismatic ones to plan" in info.value.reason
    slider = load_robot(path, plan_prismatic=["j"])  # a linear axis alone: planned in m
    assert slider.group("all").joints == ("j",) and slider.group("all").unit(0) == "m"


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


def test_checker_queries_take_lists_and_refuse_wrong_lengths_with_the_projects_error(dual_arm):
    scene = Scene(dual_arm)
    checker = scene.checker("main")
    assert checker.is_valid([0.0] * 6) == checker.is_valid(np.zeros(6))
    assert checker.is_valid(np.zeros(6, dtype=int)) == checker.is_valid(np.zeros(6))
    with pytest.raises(ConfigurationShapeError):
        checker.is_valid([0.0] * 5)
    with pytest.raises(ConfigurationShapeError):
        checker.check_motion(np.zeros(6), np.zeros(7))
    with pytest.raises(NonFiniteConfigurationError):
        checker.is_valid([np.nan] + [0.0] * 5)
    assert not checker.is_valid(np.full(6, np.nan))  # an array with NaN: simply not valid


@pytest.mark.parametrize(
    ("call", "fragment"),
    [
        (lambda s: s.add_sphere(5, [0, 0, 0], 0.1), "obstacle name"),
        (lambda s: s.add_sphere("s", "here", 0.1), "sphere centre"),
        (lambda s: s.add_sphere("s", [1e300, 0, 0], 1.1e300), "±1000 m"),
        (lambda s: s.add_sphere("s", [0, 0, 0], True), "sphere radius"),
        (lambda s: s.add_box("b", [0, 0, 0], [1, 1, 1], rotation="up"), "rotation"),
        (lambda s: s.add_capsule("c", [-1e300, 0, 0], [1e300, 0, 0], 0.1), "±1000 m"),
    ],
)
def test_scene_refuses_obstacles_it_could_not_check(dual_arm, call, fragment):
    scene = Scene(dual_arm)
    with pytest.raises(OptionError, match=fragment):
        call(scene)
    assert scene.obstacles == {}
    scene.checker("main")  # the scene still works


def test_plan_arm_and_plan_dual_refuse_bad_seeds_tables_and_arm_names(table5):
    from bpfps.dualarm import plan_dual
    from bpfps.jointspace import plan_arm

    scene = table5.scene
    start, goal = table5.starts["main"], table5.goals["main"]
    for bad in (-1, True, 1.5, "0"):
        with pytest.raises(OptionError, match="rng"):
            plan_arm(scene, "main", start, goal, rng=bad)
    with pytest.raises(OptionError, match="starts"):
        plan_dual(scene, [start, table5.starts["slave"]], table5.goals)
    with pytest.raises(UnknownNameError, match="left"):
        plan_dual(scene, {**table5.starts, "left": start}, table5.goals)


def test_a_prismatic_joints_range_error_is_in_metres(tmp_path):
    urdf = tmp_path / "r.urdf"
    urdf.write_text(
        "<robot name='r'><link name='a'/><link name='b'/><link name='c'/>"
        "<joint name='r1' type='revolute'><parent link='a'/><child link='b'/><axis xyz='0 0 1'/>"
        "<limit lower='-1' upper='1' effort='1' velocity='1'/></joint>"
        "<joint name='p1' type='prismatic'><parent link='b'/><child link='c'/><axis xyz='1 0 0'/>"
        "<limit lower='0' upper='0.04' effort='1' velocity='1'/></joint></robot>"
    )
    with pytest.raises(JointLimitError) as info:
        load_robot(urdf, locked={"p1": 0.5})
    assert info.value.unit == "m"
    assert "0.5 m" in str(info.value) and "rad" not in str(info.value)
