"""Joint-space planning of the paper's main arm: solved, reproducible, independently free."""

from __future__ import annotations

import numpy as np
import pytest
from dh_reference import dh_frames, main_arm_clearance, translation

from bpfps.errors import JointLimitError, UnknownNameError
from bpfps.jointspace import densify, flange_path_length, joint_space_planners, plan_arm
from bpfps.planner import PlanStatus

PLANNERS = joint_space_planners(step_rad=0.1, connect_rad=3.0, max_time_s=5.0)


def _spheres(scenario):
    return [(o.centre, o.radius) for o in scenario.scene.obstacles.values()]


def _independently_free(scenario, path, resolution=0.005):
    """Every configuration along the path, re-checked with the test's own DH + geometry."""
    slave = scenario.starts["slave"]
    spheres = _spheres(scenario)
    margin = scenario.scene.safety_margin_m
    return min(main_arm_clearance(q, slave, spheres, margin) for q in densify(path, resolution))


@pytest.mark.parametrize("planner", ["BPFPS-RRT", "RRT-Connect (Kuffner) + D"])
def test_plan_arm_solves_the_papers_main_arm_problem_with_independently_free_paths(table5, planner):
    fixed = table5.full_configuration("start")
    start, goal = table5.starts["main"], table5.goals["main"]
    solved = 0
    for seed in range(8):
        plan = plan_arm(table5.scene, "main", start, goal, PLANNERS[planner], seed, fixed)
        if not plan.success:
            continue
        solved += 1
        np.testing.assert_array_equal(plan.path[0], start)
        np.testing.assert_array_equal(plan.path[-1], goal)
        assert plan.recheck is not None and plan.recheck.free
        assert _independently_free(table5, plan.path) > 0.0
        assert plan.flange_length_m > 0.0
    assert solved >= 7


def test_plan_arm_is_reproducible_under_a_seed(table5):
    fixed = table5.full_configuration("start")
    args = (table5.scene, "main", table5.starts["main"], table5.goals["main"])
    first = plan_arm(*args, PLANNERS["BPFPS-RRT"], 3, fixed)
    again = plan_arm(*args, PLANNERS["BPFPS-RRT"], 3, fixed)
    other = plan_arm(*args, PLANNERS["BPFPS-RRT"], 4, fixed)
    np.testing.assert_array_equal(first.path, again.path)
    assert first.result.tree_nodes == again.result.tree_nodes
    assert first.result.trees[0].size != other.result.trees[0].size or not np.array_equal(
        first.result.trees[0].nodes, other.result.trees[0].nodes
    )


def test_plan_arm_reports_an_invalid_goal_without_searching(table5):
    fixed = table5.full_configuration("start")
    checker = table5.scene.checker("main", fixed=fixed)
    rng = np.random.default_rng(0)
    goal = rng.uniform(checker.group.lower, checker.group.upper)
    while checker.is_valid(goal):  # a seeded configuration in collision
        goal = rng.uniform(checker.group.lower, checker.group.upper)
    start = table5.starts["main"]
    plan = plan_arm(table5.scene, "main", start, goal, PLANNERS["BPFPS-RRT"], 0, fixed)
    assert plan.result.status is PlanStatus.INVALID_GOAL
    assert plan.result.iterations == 0 and plan.recheck is None


def test_plan_arm_raises_JointLimitError_if_start_is_out_of_range(table5):
    start = table5.starts["main"].copy()
    start[4] = np.radians(170.0)  # widened range of joint 5 ends at 150 deg
    with pytest.raises(JointLimitError) as info:
        plan_arm(table5.scene, "main", start, table5.goals["main"], PLANNERS["BPFPS-RRT"])
    assert info.value.joint == "main_joint5"


def test_plan_arm_raises_UnknownNameError_if_group_is_unknown(table5):
    with pytest.raises(UnknownNameError):
        plan_arm(table5.scene, "left", np.zeros(6), np.zeros(6), PLANNERS["BPFPS-RRT"])


def test_flange_path_length_is_at_least_the_straight_flange_distance(table5):
    checker = table5.scene.checker("main", fixed=table5.full_configuration("start"))
    start, goal = table5.starts["main"], table5.goals["main"]
    ends = [dh_frames(q, translation(0, 0.5, 0))[6][:3, 3] for q in (start, goal)]
    straight = float(np.linalg.norm(ends[1] - ends[0]))
    length = flange_path_length(checker, np.stack([start, goal]))
    assert straight <= length < 3.0 * straight
    # a path through a midpoint is at least as long as the straight joint motion's image
    via = np.stack([start, (start + goal) / 2 + 0.3, goal])
    assert flange_path_length(checker, via) >= straight


def test_bpfps_solves_the_slave_reaching_across_scene_with_independently_free_paths():
    from bpfps.scenario import load_scenario

    scenario = load_scenario("slave-reaching-across")
    fixed = scenario.full_configuration("start")
    start, goal = scenario.starts["main"], scenario.goals["main"]
    checker = scenario.scene.checker("main", fixed=fixed)
    assert checker.is_valid(start) and checker.is_valid(goal)
    assert not checker.sample_segment(start, goal, 0.01).free
    solved = 0
    for seed in range(6):
        plan = plan_arm(scenario.scene, "main", start, goal, PLANNERS["BPFPS-RRT"], seed, fixed)
        if plan.success:
            solved += 1
            assert _independently_free(scenario, plan.path) > 0.0
    assert solved >= 5


def test_plan_arm_plans_both_arms_as_one_12_dof_group_with_independently_free_paths(table5):
    from dh_reference import dual_arm_clearance

    both = table5.robot.group("both").q_indices
    start = table5.full_configuration("start")[both]
    goal = table5.full_configuration("goal")[both]
    spheres = _spheres(table5)
    margin = table5.scene.safety_margin_m
    plan = plan_arm(table5.scene, "both", start, goal, PLANNERS["BPFPS-RRT"], 0)
    assert plan.success and plan.recheck.free
    assert plan.path.shape[1] == 12
    worst = min(dual_arm_clearance(q[:6], q[6:], spheres, margin) for q in densify(plan.path, 0.01))
    assert worst > 0.0
