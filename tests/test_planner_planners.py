"""Every planner: determinism, success on E2 with independently checked paths, caps, statuses."""

from __future__ import annotations

import time
from dataclasses import replace

import numpy as np
import pytest
from test_planner_scenes import path_collides_sampled

from bpfps.errors import OptionError
from bpfps.planner import (
    TABLE4_SPHERES,
    BPFPSOptions,
    GBIRRTOptions,
    GRRTOptions,
    PlanStatus,
    PointSphereChecker,
    RRTConnectOptions,
    VTRRTOptions,
    ablation_options,
    cup_trap_problem,
    enclosed_goal_problem,
    plan,
    sphere_problem,
    table4_problem,
)

PLANNERS = {
    "G-RRT": GRRTOptions(),
    "VT-RRT": VTRRTOptions(),
    "GBI-RRT": GBIRRTOptions(),
    "RRT-Connect": RRTConnectOptions(),
    "RRT-Connect+D": RRTConnectOptions(optimize=True),
    **ablation_options(),
}


@pytest.fixture(scope="module")
def e2():
    return table4_problem()


@pytest.mark.parametrize("name", list(PLANNERS))
def test_planner_same_seed_gives_identical_result(e2, name: str) -> None:
    first = plan(e2, PLANNERS[name], 7)
    second = plan(e2, PLANNERS[name], np.random.default_rng(7))
    assert first.success
    np.testing.assert_array_equal(first.path, second.path)
    assert first.tree_nodes == second.tree_nodes
    for t1, t2 in zip(first.trees, second.trees, strict=True):
        np.testing.assert_array_equal(t1.nodes, t2.nodes)


@pytest.mark.parametrize("name", list(PLANNERS))
def test_planner_different_seeds_give_different_trees(e2, name: str) -> None:
    a = plan(e2, PLANNERS[name], 1)
    b = plan(e2, PLANNERS[name], 2)
    assert a.trees[0].size != b.trees[0].size or not np.array_equal(
        a.trees[0].nodes, b.trees[0].nodes
    )


@pytest.mark.parametrize("name", list(PLANNERS))
def test_planner_solves_e2_and_paths_pass_independent_check(e2, name: str) -> None:
    centres, radii = TABLE4_SPHERES
    options = PLANNERS[name]
    statuses = []
    for seed in range(20):
        t = time.perf_counter()
        result = plan(e2, options, seed)
        outside = time.perf_counter() - t
        statuses.append(result.status)
        # every outcome counts: an unsolved run ends at a cap, within the cap (outside clock)
        assert result.wall_time_s <= outside and outside <= options.max_time_s * 1.1 + 0.05
        if not result.success:
            assert result.status in (PlanStatus.TIME_CAP, PlanStatus.ITERATION_CAP)
            continue
        np.testing.assert_array_equal(result.path[0], e2.start)
        np.testing.assert_array_equal(result.path[-1], e2.goal)
        assert not path_collides_sampled(result.path, centres, radii, 0.1)
        assert not path_collides_sampled(result.raw_path, centres, radii, 0.1)
        segments = np.linalg.norm(np.diff(result.path, axis=0), axis=1)
        raw = np.linalg.norm(np.diff(result.raw_path, axis=0), axis=1).sum()
        assert result.path_length == pytest.approx(segments.sum(), rel=1e-12)
        assert result.path_length <= raw + 1e-9  # optimising never lengthens
        assert result.path_length >= np.linalg.norm(e2.goal - e2.start)
        assert result.path_nodes == result.path.shape[0]
        assert result.collision_queries >= result.path_nodes - 1  # each edge was checked
    assert statuses.count(PlanStatus.SOLVED) >= 19


@pytest.mark.parametrize("name", ["G-RRT", "VT-RRT", "GBI-RRT", "RRT-Connect", "A+B+C+D"])
def test_planner_returns_time_cap_within_cap_if_goal_enclosed(name: str) -> None:
    problem = enclosed_goal_problem()
    options = PLANNERS[name]
    options = replace(options, max_time_s=0.2, max_iterations=10**9)
    result = plan(problem, options, 0)
    assert result.status is PlanStatus.TIME_CAP
    assert result.wall_time_s <= 0.2 * 1.1
    assert result.path.shape == (0, 3)
    assert result.path_length == 0.0


@pytest.mark.parametrize("name", ["G-RRT", "RRT-Connect", "A+B+C+D"])
def test_planner_returns_iteration_cap_if_iterations_run_out(name: str) -> None:
    options = PLANNERS[name]
    options = replace(options, max_iterations=3)
    result = plan(table4_problem(), options, 0)
    assert result.status is PlanStatus.ITERATION_CAP
    assert result.iterations == 3


@pytest.mark.parametrize("name", list(PLANNERS))
def test_planner_returns_invalid_start_without_search_if_start_in_obstacle(name: str) -> None:
    problem = sphere_problem(*TABLE4_SPHERES, start=np.array([100.0, 100.0, 100.0]))
    result = plan(problem, PLANNERS[name], 0)
    assert result.status is PlanStatus.INVALID_START
    assert result.iterations == 0
    assert result.collision_queries == 1


@pytest.mark.parametrize("name", list(PLANNERS))
def test_planner_returns_invalid_goal_without_search_if_goal_in_obstacle(name: str) -> None:
    problem = sphere_problem(*TABLE4_SPHERES, goal=np.array([50.0, 60.0, 60.0]))
    result = plan(problem, PLANNERS[name], 0)
    assert result.status is PlanStatus.INVALID_GOAL
    assert result.iterations == 0


def test_bpfps_default_solves_cup_trap_in_19_of_20_runs() -> None:
    problem = cup_trap_problem()
    centres, radii = problem.checker.centres, problem.checker.radii
    results = [plan(problem, BPFPSOptions(), seed) for seed in range(20)]
    assert sum(r.success for r in results) >= 19
    for r in results:
        if r.success:
            assert not path_collides_sampled(r.path, centres, radii, 0.1)


def test_bpfps_uniform_completeness_rule_also_solves_cup_trap() -> None:
    problem = cup_trap_problem()
    options = BPFPSOptions(completeness="uniform")
    assert sum(plan(problem, options, seed).success for seed in range(20)) >= 19


def test_bpfps_as_printed_is_trapped_by_cup() -> None:
    # documents the trap: without the completeness rule the field step never leaves the cup
    options = BPFPSOptions(completeness="none", max_iterations=3000)
    results = [plan(cup_trap_problem(), options, seed) for seed in range(3)]
    assert not any(r.success for r in results)


def test_bpfps_with_obstacle_repulsion_solves_e2(e2) -> None:
    options = BPFPSOptions(repulsion_gain=0.5)
    centres, radii = TABLE4_SPHERES
    results = [plan(e2, options, seed) for seed in range(20)]
    assert sum(r.success for r in results) >= 19
    for r in results:
        assert not path_collides_sampled(r.path, centres, radii, 0.1)


@pytest.mark.parametrize("name", ["BPFPS-RRT", "RRT-Connect", "G-RRT", "GBI-RRT", "VT-RRT"])
def test_every_planner_reaches_one_goal_of_a_goal_set(name):
    """A goal set: the first goal walled in (unreachable), the others free; every planner
    ends at one of the free ones, and an invalid goal of the set is dropped, not fatal."""
    from bpfps.jointspace import arm_problem, joint_space_planners
    from bpfps.planner import plan
    from bpfps.scenario import load_scenario

    scenario = load_scenario("paper-table5")
    scene = scenario.scene
    start, _, fixed = scenario.endpoints("main")
    checker = scene.checker("main", fixed=fixed)
    rng = np.random.default_rng(3)
    free = []
    while len(free) < 3:
        q = rng.uniform(checker.group.lower, checker.group.upper)
        if checker.is_valid(q):
            free.append(q)
    blocked = None
    while blocked is None:  # a configuration in contact: invalid
        q = rng.uniform(checker.group.lower, checker.group.upper)
        if not checker.is_valid(q):
            blocked = q
    goals = np.array([blocked, *free])
    problem = arm_problem(scene, "main", start, goals, fixed)
    assert len(problem.goals) == 4
    options = joint_space_planners(max_time_s=5.0)[name]
    result = plan(problem, options, rng=0)
    assert result.success, result.status
    end = result.path[-1]
    assert min(np.abs(end - g).max() for g in free) < 1e-12
    for a, b in zip(result.path[:-1], result.path[1:], strict=True):
        assert checker.check_motion(a, b)


@pytest.mark.parametrize("name", ["BPFPS-RRT", "RRT-Connect", "G-RRT"])
def test_goals_sampled_while_planning_join_the_goal_set(name):
    """A goal sampler (OMPL's GoalLazySamples): its goals become roots of the goal tree
    (or targets of the one tree); an invalid sample is refused; the path ends at a goal
    the problem had or the sampler gave, free all the way."""
    from bpfps.jointspace import arm_problem, joint_space_planners
    from bpfps.planner import plan
    from bpfps.scenario import load_scenario

    scenario = load_scenario("paper-table5")
    start, goal, fixed = scenario.endpoints("main")
    checker = scenario.scene.checker("main", fixed=fixed)
    near = start.copy()
    near[0] += 0.05  # a goal next to the start: easy to reach once sampled
    given: list[np.ndarray] = []

    def sampler(gen):
        q = near if len(given) % 2 == 0 else np.full(6, 100.0)  # every other: out of bounds
        given.append(q)
        return q

    problem = arm_problem(scenario.scene, "main", start, goal, fixed, goal_sampler=sampler)
    result = plan(problem, joint_space_planners(max_time_s=5.0)[name], rng=0)
    assert result.success
    assert given, "the sampler was asked"
    end = result.path[-1]
    assert np.abs(end - goal).max() < 1e-12 or np.abs(end - near).max() < 1e-12
    for a, b in zip(result.path[:-1], result.path[1:], strict=True):
        assert checker.check_motion(a, b)


def test_a_plan_to_a_pose_samples_goals_where_the_solutions_are_numeric():
    from bpfps.ik import PoseTarget, goal_sampler, plan_to_pose
    from bpfps.scenario import load_scenario

    table5 = load_scenario("paper-table5")
    fixed = table5.full_configuration("start")
    closed = goal_sampler(
        table5.scene, "main", PoseTarget("main_flange", [0.4, 0.3, 0.2], np.eye(3)), fixed
    )
    assert closed is None  # the PUMA's closed form gives every solution
    from bpfps.benchmarks.compare import pose_of_goal

    panda = load_scenario("panda-spheres-shelf")
    start, goal, fixed = panda.endpoints("panda_arm", 0)
    target = pose_of_goal(panda, "panda_arm", goal, fixed)
    sample = goal_sampler(panda.scene, "panda_arm", target, fixed)
    found = [sample(np.random.default_rng(k)) for k in range(30)]
    assert any(f is not None for f in found)
    result = plan_to_pose(panda.scene, "panda_arm", start, target, fixed, rng=0)
    assert result.success
    assert np.abs(result.pose_error).max() < 1e-5


class _GoalWalledIn(PointSphereChecker):
    """No motion within 30 mm of the goal is free: the goal tree can never grow."""

    def __init__(self, goal: np.ndarray) -> None:
        super().__init__(np.array([[500.0, 500.0, 500.0]]), np.array([1.0]))
        self.goal = goal

    def check_motion(self, a: np.ndarray, b: np.ndarray) -> bool:
        near = min(np.linalg.norm(a - self.goal), np.linalg.norm(b - self.goal)) < 30.0
        return not near and super().check_motion(a, b)


@pytest.mark.parametrize("cls", [BPFPSOptions, RRTConnectOptions])
def test_balanced_trees_extend_the_smaller_tree_but_never_freeze_the_other(cls) -> None:
    """With ``balance`` the smaller tree (here the goal tree, which cannot grow) takes most
    extensions, and after 200 of them in a row are refused the trees take turns for a while:
    the start tree keeps growing, as it does with the trees in turn."""
    from bpfps.planner.core import Problem
    from bpfps.planner.pointspace import PAPER_GOAL_MM, PAPER_START_MM, point_space
    from bpfps.planner.rrt import ExtensionTrace, plan_bpfps

    goal = np.asarray(PAPER_GOAL_MM, dtype=float)
    sizes = {}
    for balance in (None, 2.0):
        problem = Problem(point_space(), _GoalWalledIn(goal), np.asarray(PAPER_START_MM), goal)
        options = cls(balance=balance, max_iterations=3000, optimize=False)
        trace = ExtensionTrace()
        if cls is BPFPSOptions:
            result = plan_bpfps(problem, options, 0, recorder=trace)
        else:
            result = plan(problem, options, 0)
        assert result.status == PlanStatus.ITERATION_CAP
        start_tree, goal_tree = (t.nodes.shape[0] for t in result.trees)
        assert goal_tree == 1
        sizes[balance] = start_tree
        if trace.records:  # BPFPS-RRT: which tree each extension grew
            goal_share = np.mean([r.tree == 1 for r in trace.records])
            if balance is None:
                assert goal_share == pytest.approx(0.5, abs=0.01)
            else:
                assert goal_share > 0.75
    assert sizes[2.0] > 100  # about one extension in six is the start tree's
    assert sizes[None] > sizes[2.0]


@pytest.mark.parametrize("bad", [1.0, 0.5, -2.0, True, "2", float("nan"), float("inf")])
def test_balance_is_none_or_a_ratio_above_one(bad) -> None:
    for cls in (BPFPSOptions, RRTConnectOptions):
        with pytest.raises(OptionError, match="balance"):
            cls(balance=bad)


def test_a_problem_takes_its_checker_as_the_clearance_field_when_it_is_one() -> None:
    """A checker with ``clearance`` and ``repulsion`` (a :class:`ClearanceField`) is the
    problem's field unless one is given; one with ``clearance`` alone (the space-time
    checker) is not."""
    from bpfps.planner import BoxSpace, Problem

    class Free:
        def is_valid(self, q):
            return True

        def check_motion(self, a, b):
            return True

    class Clearance(Free):
        def clearance(self, q):
            return 1.0

    class Field(Clearance):
        def repulsion(self, q):
            return np.zeros_like(q)

    space = BoxSpace(np.zeros(2), np.ones(2))
    ends = (np.full(2, 0.1), np.full(2, 0.9))
    assert Problem(space, Free(), *ends).field is None
    assert Problem(space, Clearance(), *ends).field is None
    field = Field()
    assert Problem(space, field, *ends).field is field
    blocked = Field()
    blocked.repulsion = None  # a member set to None is not there (as for the protocol)
    assert Problem(space, blocked, *ends).field is None
    other = Field()
    assert Problem(space, field, *ends, field=other).field is other
