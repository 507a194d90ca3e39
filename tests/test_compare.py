"""`bpfps bench compare`: OMPL and pyroboplan plan on our scene through our validity
function, their paths are re-checked independently, and the files are written."""

from __future__ import annotations

import json

import numpy as np
import pytest

from bpfps.benchmarks import baselines
from bpfps.benchmarks.compare import run_compare, shipped_problems
from bpfps.recheck import PathRecheck
from bpfps.scenario import load_scenario

needs_ompl = pytest.mark.skipif(not baselines.ompl_available(), reason="OMPL not installed")
needs_pyroboplan = pytest.mark.skipif(
    not baselines.pyroboplan_available(), reason="pip install --no-deps pyroboplan==1.3.1"
)


def _problem():
    scenario = load_scenario("paper-table5")
    start, goal, fixed = scenario.endpoints("main")
    checker = scenario.scene.checker("main", fixed=fixed)
    return scenario, start, goal, fixed, checker


@pytest.mark.parametrize(
    "which",
    [pytest.param("ompl", marks=needs_ompl), pytest.param("pyroboplan", marks=needs_pyroboplan)],
)
def test_a_baseline_plans_through_our_validity_function_between_the_asked_ends(which):
    scenario, start, goal, fixed, checker = _problem()
    g = checker.group
    seen = []

    def is_valid(q):
        seen.append(np.array(q, copy=True))
        return checker.is_valid(q)

    if which == "ompl":
        r = baselines.plan_ompl(g.lower, g.upper, is_valid, start, goal, "RRTConnect", 5.0)
    else:
        r = baselines.plan_pyroboplan(g.lower, g.upper, is_valid, start, goal, 5.0)
    assert r.solved and r.validity_calls == len(seen) > 10
    assert np.allclose(r.path[0], start) and np.allclose(r.path[-1], goal)
    assert np.all(r.path >= g.lower - 1e-9) and np.all(r.path <= g.upper + 1e-9)
    # the sampled planners' states were the ones we were asked about, within the box
    asked = np.array(seen)
    assert np.all(asked >= g.lower - 1e-9) and np.all(asked <= g.upper + 1e-9)
    # a coarse re-check: at the planners' own 0.05 rad their simplified paths are free
    assert PathRecheck(scenario.scene, "main", fixed).path(r.path, 0.05).free


@needs_pyroboplan
def test_the_same_seed_gives_pyroboplan_the_same_path():
    _, start, goal, _, checker = _problem()
    g = checker.group
    a = baselines.plan_pyroboplan(g.lower, g.upper, checker.is_valid, start, goal, 5.0, seed=3)
    b = baselines.plan_pyroboplan(g.lower, g.upper, checker.is_valid, start, goal, 5.0, seed=3)
    assert np.array_equal(a.path, b.path)


def test_each_scenario_is_compared_on_the_groups_its_robot_has():
    # Baxter's group asked beside the PUMA's main arm: the PUMA scenarios plan "main" only
    # (before, "paper-table5:both_arms" failed minutes into the run), Baxter plans its own
    problems = shipped_problems(("main", "both_arms"))
    assert ("paper-table5", "main") in problems
    assert ("paper-table5", "both_arms") not in problems
    assert ("baxter-spheres-bookshelf", "both_arms") in problems
    assert ("panda-spheres-bin", "panda_arm") in problems


@needs_ompl
def test_bench_compare_writes_its_table_json_and_planner_arena_logs(tmp_path):
    planners = ["BPFPS-RRT", "OMPL RRTConnect"]
    if baselines.pyroboplan_available():
        planners.append("pyroboplan RRT-Connect")
    runs = run_compare(
        [("paper-table5", "main")], tuple(planners), runs=2, out_dir=tmp_path, progress=False
    )
    assert len(runs) == 2 * len(planners)
    assert {r.planner for r in runs} == set(planners)
    ours = [r for r in runs if r.planner == "BPFPS-RRT"]
    assert all(r.solved and r.recheck_free for r in ours)  # every path of ours re-checked
    table = (tmp_path / "compare.md").read_text()
    assert "| paper-table5:main | BPFPS-RRT | 2/2 |" in table
    assert len(json.loads((tmp_path / "compare.json").read_text())["runs"]) == len(runs)
    log = (tmp_path / "paper-table5-main.log").read_text()
    assert "BPFPS-RRT" in log and "OMPL RRTConnect" in log  # OMPL's benchmark log format


def test_the_carry_constraint_jacobian_is_the_derivative_of_its_function():
    import pinocchio as pin

    from bpfps.benchmarks.carry import relative_pose_constraint
    from bpfps.scenario import load_scenario

    scenario = load_scenario("paper-table5")
    robot = scenario.robot
    relative = pin.SE3(pin.rpy.rpyToMatrix(0.3, -0.2, 0.1), np.array([0.1, -0.5, 0.05]))
    fixed = scenario.full_configuration("start")
    constraint, jacobian = relative_pose_constraint(
        robot, "both", ("main_flange", "slave_flange"), relative, fixed
    )
    x = fixed[robot.group("both").q_indices] + 0.1
    h = 1e-6
    numeric = np.stack(
        [(constraint(x + h * e) - constraint(x - h * e)) / (2 * h) for e in np.eye(12)], axis=1
    )
    np.testing.assert_allclose(jacobian(x), numeric, atol=1e-7)


@needs_ompl
def test_bench_carry_puts_ompl_projected_beside_the_closed_chain():
    from bpfps.benchmarks.carry import main

    report = main(runs=1, time_s=20.0)
    ours, theirs = report.splitlines()[-2:]
    assert ours.startswith("| ours") and "| 1/1 |" in ours
    assert theirs.startswith("| OMPL ProjectedStateSpace")


@needs_ompl
def test_a_pose_problem_times_the_inverse_kinematics_and_ends_at_the_pose():
    """``main+pose``: the goal is the flange's pose at the goal configuration (the tests'
    own forward kinematics); every planner solves it and its path passes the independent
    re-check."""
    import pinocchio as pin

    from bpfps.benchmarks.compare import pose_of_goal

    runs = run_compare([("paper-table5", "main+pose")], ("BPFPS-RRT", "OMPL RRTConnect"), runs=2)
    assert {r.planner for r in runs} == {"BPFPS-RRT", "OMPL RRTConnect"}
    assert all(r.solved and r.recheck_free for r in runs)
    scenario = load_scenario("paper-table5")
    _, goal, fixed = scenario.endpoints("main")
    target = pose_of_goal(scenario, "main", goal, fixed)
    data = scenario.robot.model.createData()
    pin.framesForwardKinematics(scenario.robot.model, data, scenario.full_configuration("goal"))
    flange = data.oMf[scenario.robot.model.getFrameId("main_flange")]
    np.testing.assert_allclose(target.position, flange.translation, atol=1e-12)
