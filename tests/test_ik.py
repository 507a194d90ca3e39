"""Inverse kinematics: goal sets that reach a pose, ranked, free, and reasons when empty.

Poses are made by forward kinematics of random valid configurations (the tests' own DH
product for the PUMA, tests/dh_reference.py, and Pinocchio's for the Panda), so every target
is reachable; each returned configuration is checked by that forward kinematics, in range,
and free in the scene.
"""

from __future__ import annotations

import numpy as np
import pytest
from dh_reference import dh_frames, translation

from bpfps import errors
from bpfps.ik import PoseTarget, solve_ik
from bpfps.scenario import load_scenario


@pytest.fixture(scope="module")
def table5():
    return load_scenario("paper-table5")


def _main_flange(q):
    """The main flange's pose from the tests' own DH product (base at y = +0.5)."""
    return dh_frames(q, translation(0.0, 0.5, 0.0))[-1]


def test_a_reachable_pose_is_reached_and_ranked_by_joint_distance(table5):
    scene, fixed = table5.scene, table5.full_configuration("start")
    checker = scene.checker("main", fixed=fixed)
    rng = np.random.default_rng(3)
    group = checker.group
    solved = 0
    for _ in range(10):
        while True:
            q = rng.uniform(group.lower, group.upper)
            if checker.is_valid(q):
                break
        pose = _main_flange(q)
        target = PoseTarget("main_flange", pose[:3, 3], pose[:3, :3])
        start = table5.starts["main"]
        goals = solve_ik(scene, "main", target, start=start, fixed=fixed, rng=1)
        if not goals:
            continue
        solved += 1
        distances = [np.linalg.norm(c - start) for c in goals.configurations]
        assert distances == sorted(distances)
        for c in goals.configurations:
            reached = _main_flange(c)
            assert np.allclose(reached[:3, 3], pose[:3, 3], atol=1e-6)
            assert np.allclose(reached[:3, :3], pose[:3, :3], atol=1e-6)
            assert np.all(c >= group.lower) and np.all(c <= group.upper)
            assert checker.is_valid(c)
    assert solved >= 9


def test_a_free_tool_axis_leaves_the_spin_free(table5):
    scene, fixed = table5.scene, table5.full_configuration("start")
    q = table5.goals["main"]
    pose = _main_flange(q)
    spun = pose[:3, :3] @ np.array([[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])
    strict = PoseTarget("main_flange", pose[:3, 3], spun)
    free = PoseTarget("main_flange", pose[:3, 3], spun, free_axis="z")
    goals = solve_ik(scene, "main", free, start=q, fixed=fixed, rng=0)
    assert goals
    reached = _main_flange(goals.configurations[0])
    assert np.allclose(reached[:3, 3], pose[:3, 3], atol=1e-6)
    assert np.allclose(reached[:3, 2], spun[:, 2], atol=1e-6)  # the tool axis is kept
    assert strict.error(pin_se3(reached)).any()  # the spin differs from the strict target


def pin_se3(matrix):
    import pinocchio as pin

    return pin.SE3(matrix[:3, :3].copy(), matrix[:3, 3].copy())


def test_an_empty_goal_set_says_why(table5):
    scene, fixed = table5.scene, table5.full_configuration("start")
    far = solve_ik(scene, "main", PoseTarget("main_flange", [5.0, 0.5, 0.0]), fixed=fixed, rng=0)
    assert not far and far.reason == "unreachable" and "converged" in far.detail
    # the centre of one of the paper's spheres: reachable by the flange, always in contact
    sphere = scene.obstacles["sphere1"]
    inside = solve_ik(
        scene, "main", PoseTarget("main_flange", sphere.centre), fixed=fixed, rng=0, seeds=16
    )
    assert not inside and inside.reason == "in collision" and "sphere1" in inside.detail


def test_the_same_seed_gives_the_same_goal_set(table5):
    scene, fixed = table5.scene, table5.full_configuration("start")
    pose = _main_flange(table5.goals["main"])
    target = PoseTarget("main_flange", pose[:3, 3], pose[:3, :3])
    a = solve_ik(scene, "main", target, fixed=fixed, rng=5, seeds=8)
    b = solve_ik(scene, "main", target, fixed=fixed, rng=5, seeds=8)
    assert np.array_equal(a.configurations, b.configurations)


def test_bad_targets_raise_the_projects_errors(table5):
    with pytest.raises(errors.OptionError):
        PoseTarget("main_flange", [0, 0])
    with pytest.raises(errors.OptionError):
        PoseTarget("main_flange", [0, 0, 0], np.eye(3) * 2)
    with pytest.raises(errors.OptionError):
        PoseTarget("main_flange", [0, 0, 0], free_axis="w")
    with pytest.raises(errors.UnknownNameError):
        solve_ik(table5.scene, "main", PoseTarget("nowhere", [0, 0, 0]))
    with pytest.raises(errors.OptionError):
        solve_ik(table5.scene, "main", PoseTarget("main_flange", [0, 0, 0]), seeds=0)


def test_the_puma_closed_form_gives_every_branch_exactly():
    """Random angles → the tests' own DH product → puma560_ik: every branch reproduces the
    pose to 1e-9, and one of them is the angles themselves."""
    from bpfps.ik import puma560_ik

    rng = np.random.default_rng(7)
    for _ in range(200):
        q = rng.uniform(-np.pi, np.pi, 6)
        pose = dh_frames(q, np.eye(4))[-1]
        branches = [b for b in puma560_ik(pose) if not np.isnan(b).any()]
        assert len(branches) >= 2
        for b in branches:
            assert np.abs(dh_frames(b, np.eye(4))[-1] - pose).max() < 1e-9
        wrapped = [np.abs(np.angle(np.exp(1j * (b - q)))).max() for b in branches]
        assert min(wrapped) < 1e-7


@pytest.mark.parametrize("arm", ["main", "slave"])
def test_both_pumas_solve_in_closed_form_through_solve_ik(table5, arm):
    import pinocchio as pin

    scene, fixed = table5.scene, table5.full_configuration("start")
    robot = scene.robot
    checker = scene.checker(arm, fixed=fixed)
    rng = np.random.default_rng(11)
    data = robot.model.createData()
    frame = robot.model.getFrameId(f"{arm}_flange")
    for _ in range(10):
        while True:
            q = rng.uniform(checker.group.lower, checker.group.upper)
            if checker.is_valid(q):
                break
        x = fixed.copy()
        x[checker.group.q_indices] = q
        pin.framesForwardKinematics(robot.model, data, x)
        placement = data.oMf[frame]
        target = PoseTarget(f"{arm}_flange", placement.translation, placement.rotation)
        goals = solve_ik(scene, arm, target, start=q, fixed=fixed)
        assert goals, goals.detail
        assert np.abs(goals.configurations[0] - q).max() < 1e-7  # the start itself, first
        assert np.abs(goals.errors).max() < 1e-9


def test_the_ik_command_prints_the_goal_set_or_why_there_is_none(capsys):
    from bpfps.cli import main

    position = ["--position", "0.4892", "0.2229", "-0.0113", "--rpy", "-3.54", "-3.533", "0.109"]
    assert main(["ik", "paper-table5", "--group", "main", *position]) == 0
    out = capsys.readouterr().out
    assert "solutions" in out and "main_joint6" in out
    assert main(["ik", "paper-table5", "--group", "main", "--position", "5", "0.5", "0"]) == 3
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "unreachable" in err
    assert main(["ik", "paper-table5", "--position", "nan", "0", "0"]) == 2


def test_a_plan_to_a_pose_ends_at_the_pose_and_passes_the_recheck(table5):
    """The main arm to the pose of its scenario goal's flange (not the goal itself): the
    path ends where the tests' own DH product puts the flange at that pose."""
    from bpfps.ik import plan_to_pose
    from bpfps.jointspace import RECHECK_RESOLUTION_RAD

    scene, fixed = table5.scene, table5.full_configuration("start")
    pose = _main_flange(table5.goals["main"])
    target = PoseTarget("main_flange", pose[:3, 3], pose[:3, :3])
    result = plan_to_pose(
        scene,
        "main",
        table5.starts["main"],
        target,
        fixed=fixed,
        rng=0,
        recheck_resolution=RECHECK_RESOLUTION_RAD,
    )
    assert result.success and result.plan.recheck.free
    end = _main_flange(result.plan.result.path[-1])
    assert np.allclose(end, pose, atol=1e-6)
    assert np.abs(result.pose_error).max() < 1e-9


def _slave_flange(q):
    """The slave flange's pose from the tests' own DH product (base at y = −0.5, mirrored)."""
    return dh_frames(q, translation(0.0, -0.5, 0.0), mirror=True)[-1]


@pytest.fixture(scope="module")
def poses():
    return load_scenario("paper-table5-poses")


def test_a_target_relative_to_the_other_flange_is_placed_where_that_flange_is(poses):
    from bpfps.errors import OptionError

    target = poses.goal_poses["slave"]
    assert target.relative_to == "main_flange" and "slave" not in poses.goals
    fixed = poses.full_configuration("start")
    main_goal = load_scenario("paper-table5").goals["main"]
    fixed[poses.robot.group("main").q_indices] = main_goal
    goals = solve_ik(poses.scene, "slave", target, fixed=fixed)
    assert goals, goals.detail
    reference = _main_flange(main_goal)
    for q in goals.configurations:
        relative = np.linalg.inv(reference) @ _slave_flange(q)
        assert np.allclose(relative[:3, 3], target.position, atol=1e-6)
        assert np.allclose(relative[:3, :3], target.rotation, atol=1e-6)
    with pytest.raises(OptionError, match="relative_to"):  # a frame the slave itself moves
        solve_ik(
            poses.scene, "slave", PoseTarget("slave_flange", [0, 0, 0.1], relative_to="slave_link3")
        )


@pytest.mark.parametrize("mode", ["prioritised", "composite"])
def test_both_arms_planned_to_pose_goals_end_at_them_and_record_them(poses, tmp_path, mode):
    """Prioritised: the pairs of goals nearest first; composite: one goal tree rooted at
    every pair. Either way the arms end at the poses, and the goals reached are recorded."""
    from bpfps.dualarm.io import plan_schema, plan_to_dict
    from bpfps.dualarm.plan import DualArmOptions, plan_dual

    goals = {"main": poses.goal_poses["main"], "slave": poses.goal_poses["slave"]}
    for seed in range(3):
        plan = plan_dual(poses.scene, poses.starts, goals, DualArmOptions(mode=mode), rng=seed)
        assert plan.success, plan.message
        assert plan.replay.free
        end = plan.motion.configurations(np.array([plan.duration_s]))[0]
        q_main = end[poses.robot.group("main").q_indices]
        q_slave = end[poses.robot.group("slave").q_indices]
        main, slave = _main_flange(q_main), _slave_flange(q_slave)
        assert np.allclose(main[:3, 3], goals["main"].position, atol=1e-6)
        assert np.allclose(main[:3, :3], goals["main"].rotation, atol=1e-6)
        relative = np.linalg.inv(main) @ slave
        assert np.allclose(relative[:3, 3], goals["slave"].position, atol=1e-6)
        assert np.allclose(relative[:3, :3], goals["slave"].rotation, atol=1e-6)
        assert set(plan.goals) == {"main", "slave"}
        for arm, q in (("main", q_main), ("slave", q_slave)):
            assert np.allclose(plan.goals[arm]["configuration_rad"], q, atol=1e-9)
            assert np.abs(plan.goals[arm]["pose_error"]).max() < 1e-9
        data = plan_to_dict(plan, poses, "BPFPS-RRT", seed)
        import jsonschema

        jsonschema.validate(data, plan_schema())
        assert data["goals"]["slave"]["relative_to"] == "main_flange"


def test_composite_pose_goals_fall_back_to_each_first_goals_own_goal_set(poses, monkeypatch):
    """When no pair of the once-solved goal sets is free, each first goal's goal set is
    solved with collisions rejected, and the plan still ends at the poses."""
    from bpfps.dualarm import plan as dual
    from bpfps.dualarm.plan import DualArmOptions, plan_dual

    real = dual._goal_pairs

    def none_shared(*args, shared):
        return ([], "") if shared else real(*args, shared=shared)

    monkeypatch.setattr(dual, "_goal_pairs", none_shared)
    goals = {"main": poses.goal_poses["main"], "slave": poses.goal_poses["slave"]}
    plan = plan_dual(poses.scene, poses.starts, goals, DualArmOptions(mode="composite"), rng=0)
    assert plan.success, plan.message
    end = plan.motion.configurations(np.array([plan.duration_s]))[0]
    main = _main_flange(end[poses.robot.group("main").q_indices])
    assert np.allclose(main[:3, 3], goals["main"].position, atol=1e-6)


def test_bpfps_plan_runs_a_scenario_with_pose_goals(tmp_path, capsys):
    import json

    from bpfps.cli import main

    assert main(["plan", "paper-table5-poses", "--out", str(tmp_path / "p")]) == 0
    out = capsys.readouterr().out
    assert "slave pose goal (slave_flange in main_flange): solution" in out
    data = json.loads((tmp_path / "p" / "plan.json").read_text())
    assert data["solved"] and set(data["goals"]) == {"main", "slave"}


def test_a_goal_pose_in_a_scenario_is_checked(tmp_path):
    text = load_scenario("paper-table5-poses").path.read_text()
    for bad, match in (
        ("position = [0.489215, 0.222917, -0.011288]", "position = [0.4, 0.2]"),
        ('relative_to = "main_flange"', 'relative_to = "no_such_frame"'),
        ("rpy_deg = [-3.540025, -3.533287, 0.109222] }", "rpy_deg = [1, 2, 3], colour = 1 }"),
    ):
        path = tmp_path / "bad.toml"
        path.write_text(text.replace(bad, match, 1))
        with pytest.raises(errors.ModelFileError, match="goal_pose"):
            load_scenario(str(path))
    path.write_text(
        text.replace(
            "goal_pose = { position", "goal_deg = [0, 0, 0, 0, 0, 0]\ngoal_pose = { position", 1
        )
    )
    with pytest.raises(errors.ModelFileError, match="not both"):
        load_scenario(str(path))


def test_the_ik_command_takes_a_pose_relative_to_another_frame(capsys):
    from bpfps.cli import main

    rel = ["--relative-to", "main_flange", "--position", "-0.0235", "-1.1647", "-0.0449"]
    assert main(["ik", "paper-table5", "--group", "slave", *rel]) == 0
    assert "slave_flange" in capsys.readouterr().out
    wrong = ["--relative-to", "slave_link3", "--position", "0", "0", "0.1"]
    assert main(["ik", "paper-table5", "--group", "slave", *wrong]) == 2
    assert "does not move" in capsys.readouterr().err


def test_the_replay_draws_the_target_frames_of_pose_goals(poses):
    from bpfps.dualarm.plan import plan_dual
    from bpfps.viz import dual_plan_drawing

    goals = {"main": poses.goal_poses["main"], "slave": poses.goal_poses["slave"]}
    plan = plan_dual(poses.scene, poses.starts, goals, rng=0)
    drawing = dual_plan_drawing(plan, poses, "BPFPS-RRT", 0)
    axes = {t.name: t.points for t in drawing.traces if " target " in t.name}
    assert set(axes) == {f"{arm} target {a}" for arm in ("main", "slave") for a in "xyz"}
    np.testing.assert_allclose(axes["main target z"][0], goals["main"].position, atol=1e-6)
    main = _main_flange(np.array(plan.goals["main"]["configuration_rad"]))
    np.testing.assert_allclose(
        axes["main target z"][1] - axes["main target z"][0], 0.08 * main[:3, 2], atol=1e-6
    )


def test_a_slowly_converging_pose_is_polished_to_a_solution():
    """The spherized Panda deep in MotionBenchMaker's bin (problem 1's goal pose): with
    these seeds no descent converges within its budget (the nearest stop 2e-5 to 6e-3
    away); the nearest few go on and reach it."""
    from bpfps.benchmarks.compare import pose_of_goal

    bin_ = load_scenario("panda-spheres-bin")
    start, goal, fixed = bin_.endpoints("panda_arm", 1)
    target = pose_of_goal(bin_, "panda_arm", goal, fixed)
    for seed in (2, 3):
        found = solve_ik(bin_.scene, "panda_arm", target, start=start, fixed=fixed, rng=seed)
        assert found, found.detail
        assert np.abs(found.errors).max() <= 1e-6


def test_fresh_seeds_are_tried_when_every_solution_found_collides():
    """The UR5 among its crates: with these seed sets every solution found is in collision
    (or none converges); fresh rounds of seeds find a free one."""
    from bpfps.benchmarks.compare import pose_of_goal

    crates = load_scenario("ur5-crates")
    start, goal, fixed = crates.endpoints(crates.group)
    target = pose_of_goal(crates, crates.group, goal, fixed)
    for seed in (2, 3, 5):
        found = solve_ik(crates.scene, crates.group, target, start=start, fixed=fixed, rng=seed)
        assert found, found.detail
        assert crates.scene.checker(crates.group, fixed=fixed).is_valid(found.configurations[0])
