"""Joint-space planning: solved, reproducible, and free under an independent re-check."""

from __future__ import annotations

import numpy as np
import pytest
from dh_reference import clearance_of, dh_frames, translation

from bpfps.errors import JointLimitError, OptionError, UnknownNameError
from bpfps.jointspace import (
    RECHECK_RESOLUTION_RAD,
    densify,
    flange_path_length,
    member_blocks,
    paper_planners,
    plan_arm,
)
from bpfps.planner import PlanStatus
from bpfps.scenario import load_scenario


def independent_clearance(scenario, path, group="main", resolution=0.005) -> float:
    """The smallest clearance along the path, from the test's own FK and Coal shapes."""
    slave = scenario.starts["slave"]
    main = scenario.starts["main"]
    obstacles = list(scenario.scene.obstacles.values())
    margin = scenario.scene.safety_margin_m
    worst = np.inf
    for q in densify(path, resolution):
        if group == "main":
            worst = min(worst, clearance_of(q, slave, obstacles, margin, ("main",)))
        elif group == "slave":
            worst = min(worst, clearance_of(main, q, obstacles, margin, ("slave",)))
        else:
            worst = min(worst, clearance_of(q[:6], q[6:], obstacles, margin))
    return worst


def test_plan_arm_with_defaults_solves_the_papers_main_arm_and_every_path_is_free(table5):
    fixed = table5.full_configuration("start")
    start, goal = table5.starts["main"], table5.goals["main"]
    statuses = []
    for seed in range(10):
        plan = plan_arm(
            table5.scene,
            "main",
            start,
            goal,
            rng=seed,
            fixed=fixed,
            recheck_resolution=RECHECK_RESOLUTION_RAD,
        )
        statuses.append(plan.result.status)
        if plan.success:
            np.testing.assert_array_equal(plan.path[0], start)
            np.testing.assert_array_equal(plan.path[-1], goal)
            assert plan.recheck.free and plan.recheck.samples > plan.path.shape[0]
            assert independent_clearance(table5, plan.path) > 0.0
            assert 0.5 < plan.flange_length_m < 10.0
            assert np.all(plan.path >= table5.robot.group("main").lower)
            assert np.all(plan.path <= table5.robot.group("main").upper)
    assert PlanStatus.REJECTED_PATH not in statuses
    assert statuses.count(PlanStatus.SOLVED) == 10


@pytest.mark.parametrize("planner", ["BPFPS-RRT", "RRT-Connect (Kuffner) + D"])
def test_paper_configuration_solves_the_main_arm_with_independently_free_paths(table5, planner):
    fixed = table5.full_configuration("start")
    start, goal = table5.starts["main"], table5.goals["main"]
    options = paper_planners()[planner]
    statuses = []
    for seed in range(4):
        plan = plan_arm(table5.scene, "main", start, goal, options, seed, fixed)
        statuses.append(plan.result.status)
        if plan.success:
            assert independent_clearance(table5, plan.path) > 0.0
    assert statuses.count(PlanStatus.SOLVED) >= 3 and PlanStatus.REJECTED_PATH not in statuses


def test_plan_arm_is_reproducible_under_a_seed(table5):
    fixed = table5.full_configuration("start")
    args = (table5.scene, "main", table5.starts["main"], table5.goals["main"], None)
    first = plan_arm(*args, 3, fixed)
    again = plan_arm(*args, 3, fixed)
    other = plan_arm(*args, 4, fixed)
    np.testing.assert_array_equal(first.path, again.path)
    assert first.result.tree_nodes == again.result.tree_nodes
    assert first.result.collision_queries == again.result.collision_queries
    assert not np.array_equal(first.result.trees[0].nodes, other.result.trees[0].nodes) or (
        not np.array_equal(first.path, other.path)
    )


def test_plan_arm_gives_the_same_plan_on_the_kernel_and_on_coal_checkers_it_proves_free(table5):
    fixed = table5.full_configuration("start")
    args = (table5.scene, "main", table5.starts["main"], table5.goals["main"])
    for backend in ("kernel", "coal"):
        plan = plan_arm(*args, rng=5, fixed=fixed, backend=backend)
        assert plan.success, backend
        assert independent_clearance(table5, plan.path) > 0.0, backend
    checker = table5.scene.checker("main", fixed=fixed, backend="coal")
    assert checker.backend_name == "coal"
    assert table5.scene.checker("main", fixed=fixed).backend_name == "kernel"


def test_plan_arm_reports_an_invalid_goal_without_searching(table5):
    fixed = table5.full_configuration("start")
    checker = table5.scene.checker("main", fixed=fixed)
    rng = np.random.default_rng(0)
    goal = rng.uniform(checker.group.lower, checker.group.upper)
    while checker.is_valid(goal):  # a seeded configuration in collision
        goal = rng.uniform(checker.group.lower, checker.group.upper)
    plan = plan_arm(table5.scene, "main", table5.starts["main"], goal, rng=0, fixed=fixed)
    assert plan.result.status is PlanStatus.INVALID_GOAL
    assert plan.result.iterations == 0 and plan.recheck is None and plan.flange_length_m == 0


def test_plan_arm_raises_JointLimitError_if_start_is_out_of_range(table5):
    start = table5.starts["main"].copy()
    start[4] = np.radians(170.0)  # widened range of joint 5 ends at 150 deg
    with pytest.raises(JointLimitError) as info:
        plan_arm(table5.scene, "main", start, table5.goals["main"])
    assert info.value.joint == "main_joint5"


def test_plan_arm_raises_UnknownNameError_if_group_is_unknown(table5):
    with pytest.raises(UnknownNameError):
        plan_arm(table5.scene, "left", np.zeros(6), np.zeros(6))


@pytest.mark.parametrize("bad", [0.0, -0.01, float("nan"), "fine"])
def test_plan_arm_raises_OptionError_if_recheck_resolution_is_bad(table5, bad):
    with pytest.raises(OptionError, match="recheck_resolution"):
        plan_arm(
            table5.scene,
            "main",
            table5.starts["main"],
            table5.goals["main"],
            recheck_resolution=bad,
        )


@pytest.mark.parametrize("backend", ["kernel", "coal"])
def test_flange_path_length_is_at_least_the_straight_flange_distance(table5, backend):
    checker = table5.scene.checker(
        "main", fixed=table5.full_configuration("start"), backend=backend
    )
    start, goal = table5.starts["main"], table5.goals["main"]
    ends = [dh_frames(q, translation(0, 0.5, 0))[6][:3, 3] for q in (start, goal)]
    straight = float(np.linalg.norm(ends[1] - ends[0]))
    length = flange_path_length(checker, np.stack([start, goal]))
    assert straight <= length < 3.0 * straight
    # a path through a midpoint is at least as long as the straight joint motion's image
    via = np.stack([start, (start + goal) / 2 + 0.3, goal])
    assert flange_path_length(checker, via) >= straight


@pytest.mark.parametrize("group", ["main", "both"])
def test_flange_path_length_agrees_between_kernel_and_pinocchio(table5, group):
    """The kernel's one compiled pass (FK per sample, all flanges) and Pinocchio's frames
    on the densified path give the same length, on several segments and two flanges."""
    fixed = table5.full_configuration("start")
    g = table5.scene.robot.group(group)
    rng = np.random.default_rng(5)
    path = np.clip(rng.uniform(g.lower, g.upper, size=(5, g.size)), g.lower, g.upper)
    kernel = flange_path_length(table5.scene.checker(group, fixed, "kernel"), path)
    coal = flange_path_length(table5.scene.checker(group, fixed, "coal"), path)
    assert kernel == pytest.approx(coal, abs=1e-9)
    assert kernel > 0.5  # random ends metres apart: a real length, not an empty pass


def test_plan_arm_solves_the_slave_reaching_across_scene_with_independently_free_paths():
    scenario = load_scenario("slave-reaching-across")
    fixed = scenario.full_configuration("start")
    start, goal = scenario.starts["main"], scenario.goals["main"]
    checker = scenario.scene.checker("main", fixed=fixed)
    assert checker.is_valid(start) and checker.is_valid(goal)
    assert not checker.sample_segment(start, goal, 0.01).free
    statuses = []
    for seed in range(6):
        plan = plan_arm(scenario.scene, "main", start, goal, rng=seed, fixed=fixed)
        statuses.append(plan.result.status)
        if plan.success:
            assert independent_clearance(scenario, plan.path) > 0.0
    assert statuses.count(PlanStatus.SOLVED) == 6


def test_plan_arm_plans_both_arms_as_one_12_dof_group_with_independently_free_paths(table5):
    both = table5.robot.group("both").q_indices
    start = table5.full_configuration("start")[both]
    goal = table5.full_configuration("goal")[both]
    for seed in range(3):
        plan = plan_arm(table5.scene, "both", start, goal, rng=seed)
        assert plan.success and plan.path.shape[1] == 12
        assert independent_clearance(table5, plan.path, group="both", resolution=0.01) > 0.0


def test_both_arms_planned_one_at_a_time_are_free_reproducible_and_end_at_the_goal(table5):
    both = table5.robot.group("both").q_indices
    start = table5.full_configuration("start")[both]
    goal = table5.full_configuration("goal")[both]
    for seed in range(3):
        plan = plan_arm(table5.scene, "both", start, goal, rng=seed, staged=True)
        assert plan.success and plan.result.planner == "BPFPS-RRT (staged)"
        np.testing.assert_array_equal(plan.path[0], start)
        np.testing.assert_array_equal(plan.path[-1], goal)
        assert independent_clearance(table5, plan.path, group="both", resolution=0.01) > 0.0
        again = plan_arm(table5.scene, "both", start, goal, rng=seed, staged=True)
        np.testing.assert_array_equal(again.path, plan.path)
    # the 12-joint pair is planned whole unless asked (a tie in the sweep, docs/planners.md)
    assert plan_arm(table5.scene, "both", start, goal, rng=0).result.planner == "BPFPS-RRT"


def test_member_blocks_are_the_groups_that_make_up_a_group(table5):
    main, slave = member_blocks(table5.robot, "both")
    assert main.tolist() == list(range(6)) and slave.tolist() == list(range(6, 12))
    assert member_blocks(table5.robot, "main") is None


def test_staged_planning_falls_back_to_the_whole_group_when_no_stage_order_solves(table5):
    from bpfps.jointspace import arm_problem, default_options
    from bpfps.planner.staged import plan_staged

    fixed = table5.full_configuration("start")
    both = table5.robot.group("both").q_indices
    problem = arm_problem(
        table5.scene, "both", fixed[both], table5.full_configuration("goal")[both]
    )
    options = default_options(joints=12)
    blocks = member_blocks(table5.robot, "both")
    # stages of a billionth of the cap end at once: the whole group is planned instead
    result = plan_staged(problem, options, blocks, 0, share=1e-9)
    assert result.success and result.planner == "BPFPS-RRT"
    assert result.iterations >= 1 and result.collision_queries > 0
    with pytest.raises(OptionError, match="blocks"):
        plan_staged(problem, options, [blocks[0], blocks[0]], 0)
    with pytest.raises(OptionError, match="share"):
        plan_staged(problem, options, blocks, 0, share=0.0)
    with pytest.raises(OptionError, match="staged"):
        plan_arm(table5.scene, "both", problem.start, problem.goal, staged="yes")


def test_a_plans_flange_length_is_computed_when_read_and_survives_a_scene_change(
    table5, monkeypatch
):
    """plan_arm does not spend its time on the flange length (a figure many callers never
    read); read later, even after the scene has changed, it is the path's length."""
    import bpfps.jointspace as jointspace

    fixed = table5.full_configuration("start")
    calls = []
    real = jointspace.flange_path_length
    monkeypatch.setattr(
        jointspace, "flange_path_length", lambda *a, **k: calls.append(1) or real(*a, **k)
    )
    plan = plan_arm(
        table5.scene, "main", table5.starts["main"], table5.goals["main"], rng=2, fixed=fixed
    )
    assert plan.success and calls == []
    table5.scene.add_box("late", [3.0, 3.0, 3.0], [0.1, 0.1, 0.1])  # the checker goes stale
    expected = real(table5.scene.checker("main", fixed=fixed), plan.path)
    assert plan.flange_length_m == expected and len(calls) == 1
    assert plan.flange_length_m == expected and len(calls) == 1  # computed once


def test_an_invalid_start_or_goal_names_the_pair_in_contact():
    """``plan_arm``'s ``result.detail`` says why an end is invalid: the goal's pair in
    contact (Coal's), or a pair the group cannot move (a slab through the robot's base),
    in which case no configuration of the group is valid at all."""
    scenario = load_scenario("panda-spheres-bin")
    scene, group = scenario.scene, scenario.group
    start, goal, fixed = scenario.endpoints(group, 0)
    bent = goal.copy()
    bent[1], bent[3] = 1.7, -0.1  # the hand down into the bin's side
    plan = plan_arm(scene, group, start, bent, rng=0, fixed=fixed)
    assert plan.result.status == PlanStatus.INVALID_GOAL
    assert plan.result.detail.startswith("the goal is in collision: ")
    assert "side_cap" in plan.result.detail and " mm (margin " in plan.result.detail
    assert plan_arm(scene, group, start, goal, rng=0, fixed=fixed).result.detail == ""
    scene.add_box("slab", [0.0, 0.0, 0.0], [0.3, 0.3, 0.1])
    plan = plan_arm(scene, group, start, goal, rng=0, fixed=fixed)
    assert plan.result.status == PlanStatus.INVALID_START
    assert "slab" in plan.result.detail
    assert plan.result.detail.endswith("no configuration of it is valid")
