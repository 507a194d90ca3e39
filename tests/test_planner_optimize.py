"""Greedy shortening (part D) and random shortcuts: never longer, every segment free."""

from __future__ import annotations

import itertools

import numpy as np
import pytest
from test_planner_scenes import path_collides_sampled

from bpfps.errors import OptionError
from bpfps.planner import (
    TABLE4_SPHERES,
    PointSphereChecker,
    RRTConnectOptions,
    path_length,
    plan,
    shorten_greedy,
    shorten_partial,
    shorten_shortcut,
    table4_problem,
)


@pytest.fixture(scope="module")
def raw_paths() -> list[np.ndarray]:
    problem = table4_problem()
    return [plan(problem, RRTConnectOptions(), seed).raw_path for seed in range(15)]


@pytest.mark.parametrize("rule", ["farthest", "forward"])
def test_shorten_greedy_never_longer_and_valid(raw_paths, rule: str) -> None:
    centres, radii = TABLE4_SPHERES
    checker = PointSphereChecker(centres, radii)
    for raw in raw_paths:
        short = shorten_greedy(raw, checker, rule=rule)
        assert path_length(short) <= path_length(raw) + 1e-9
        np.testing.assert_array_equal(short[0], raw[0])
        np.testing.assert_array_equal(short[-1], raw[-1])
        assert all(checker.check_motion(a, b) for a, b in itertools.pairwise(short))
        assert not path_collides_sampled(short, centres, radii, 0.1)


def test_shorten_greedy_farthest_reaches_goal_directly_when_visible() -> None:
    checker = PointSphereChecker(np.array([[500.0, 500.0, 500.0]]), np.array([1.0]))
    zigzag = np.array([[0.0, 0, 0], [1, 1, 0], [2, 0, 0], [3, 1, 0], [4, 0, 0]])
    np.testing.assert_array_equal(shorten_greedy(zigzag, checker), zigzag[[0, -1]])
    assert checker.queries == 1


def test_shorten_shortcut_never_longer_than_greedy_and_valid(raw_paths) -> None:
    centres, radii = TABLE4_SPHERES
    checker = PointSphereChecker(centres, radii)
    for seed, raw in enumerate(raw_paths):
        greedy = shorten_greedy(raw, checker)
        short = shorten_shortcut(raw, checker, seed)
        assert path_length(short) <= path_length(greedy) + 1e-9
        assert not path_collides_sampled(short, centres, radii, 0.1)
        np.testing.assert_array_equal(short, shorten_shortcut(raw, checker, seed))


def test_shorten_greedy_raises_option_error_if_rule_unknown(raw_paths) -> None:
    checker = PointSphereChecker(*TABLE4_SPHERES)
    with pytest.raises(OptionError, match="'best'"):
        shorten_greedy(raw_paths[0], checker, rule="best")  # type: ignore[arg-type]


def test_the_stages_refuse_a_path_that_is_not_two_dimensional(raw_paths) -> None:
    """A path of one point per row is asked for; a flat vector is named in the error, not
    met by an IndexError from reading its shape."""
    from bpfps.planner.optimize import shorten_path

    checker = PointSphereChecker(*TABLE4_SPHERES)
    for call in (
        lambda p: shorten_path(p, checker, None, None, 1),
        lambda p: shorten_greedy(p, checker),
    ):
        with pytest.raises(OptionError, match="shape"):
            call(raw_paths[0].ravel())


def test_shorten_shortcut_raises_option_error_if_attempts_negative(raw_paths) -> None:
    with pytest.raises(OptionError, match="attempts = -1"):
        shorten_shortcut(raw_paths[0], PointSphereChecker(*TABLE4_SPHERES), 0, attempts=-1)


def test_shorten_partial_never_longer_than_its_input_and_valid(raw_paths) -> None:
    centres, radii = TABLE4_SPHERES
    checker = PointSphereChecker(centres, radii)
    shorter = 0
    for seed, raw in enumerate(raw_paths):
        short = shorten_shortcut(raw, checker, seed)
        partial = shorten_partial(short, checker, seed)
        assert path_length(partial) <= path_length(short) + 1e-9
        np.testing.assert_array_equal(partial[[0, -1]], raw[[0, -1]])
        assert not path_collides_sampled(partial, centres, radii, 0.1)
        np.testing.assert_array_equal(partial, shorten_partial(short, checker, seed))
        shorter += path_length(partial) < path_length(short) - 1e-6
    assert shorter >= len(raw_paths) // 2


def test_shorten_partial_straightens_one_joint_where_full_shortcuts_are_blocked() -> None:
    """Around a sphere on the straight line, straightening z alone is free (the path then
    stays 0.89 from the centre) while most full shortcuts cut through the sphere: with the
    same number of attempts the partial ones find the shorter path, on every seed."""
    checker = PointSphereChecker(np.array([[2.0, 0.0, 0.0]]), np.array([0.8]))
    bend = np.array([[0.0, 0, 0], [2, 1, 1], [4, 0, 0]])
    for seed in range(5):
        partial = shorten_partial(bend, checker, seed, attempts=20)
        full = shorten_shortcut(bend, checker, seed, attempts=20)
        assert path_length(partial) < path_length(full) < path_length(bend)
        assert not path_collides_sampled(partial, checker.centres, checker.radii, 0.01)


class _Counting(PointSphereChecker):
    """Counts certified motion checks; ``states=False``: every state passes (a candidate
    is then decided by its segments alone)."""

    def __init__(self, centres, radii, states: bool = True) -> None:
        super().__init__(centres, radii)
        self.states, self.motions = states, 0

    def is_valid(self, q: np.ndarray) -> bool:
        return super().is_valid(q) if self.states else True

    def check_motion(self, a: np.ndarray, b: np.ndarray) -> bool:
        self.motions += 1
        return super().check_motion(a, b)


def test_a_partial_candidates_waypoints_are_checked_before_its_segments(raw_paths) -> None:
    """A candidate with a new waypoint in contact is refused before any of its segments is
    certified: the same paths as deciding by the segments alone, with fewer motion checks."""
    centres, radii = TABLE4_SPHERES
    with_states = without = 0
    for seed, raw in enumerate(raw_paths):
        a, b = _Counting(centres, radii), _Counting(centres, radii, states=False)
        np.testing.assert_array_equal(
            shorten_partial(raw, a, seed, attempts=30), shorten_partial(raw, b, seed, attempts=30)
        )
        assert a.motions <= b.motions
        with_states, without = with_states + a.motions, without + b.motions
    assert with_states < without


def test_shorten_partial_raises_option_error_if_attempts_negative(raw_paths) -> None:
    with pytest.raises(OptionError, match="attempts = -1"):
        shorten_partial(raw_paths[0], PointSphereChecker(*TABLE4_SPHERES), 0, attempts=-1)
    with pytest.raises(OptionError, match="partial_attempts = -2"):
        RRTConnectOptions(partial_attempts=-2)
    for bad in ("joints", 1.5, True):
        with pytest.raises(OptionError, match="partial_attempts"):
            RRTConnectOptions(partial_attempts=bad)


def test_one_partial_attempt_per_joint_is_the_number_of_joints() -> None:
    """``partial_attempts="dof"`` (the default) makes as many attempts as the space has
    joints: 6 on one PUMA arm, 12 on both; the same plans as the explicit counts."""
    from dataclasses import replace

    from bpfps.jointspace import default_options, plan_arm
    from bpfps.scenario import load_scenario

    scenario = load_scenario("paper-table5")
    assert default_options().partial_attempts == "dof"
    for group, dof in (("main", 6), ("both", 12)):
        start, goal, fixed = scenario.endpoints(group)
        for seed in range(2):
            a = plan_arm(scenario.scene, group, start, goal, rng=seed, fixed=fixed)
            b = plan_arm(
                scenario.scene,
                group,
                start,
                goal,
                replace(default_options(), partial_attempts=dof),
                rng=seed,
                fixed=fixed,
            )
            np.testing.assert_array_equal(a.result.path, b.result.path)


def test_the_partial_shortcuts_only_ever_shorten_a_default_plan() -> None:
    """The partial stage runs last, on draws taken after every other stage's: with it, the
    default plan's path is never longer than without it (same seed), and shorter on most."""
    from dataclasses import replace

    from bpfps.jointspace import default_options, plan_arm
    from bpfps.scenario import load_scenario

    scenario = load_scenario("shelf")
    start, goal, fixed = scenario.endpoints("main")
    options = default_options()
    assert options.partial_attempts != 0
    without = replace(options, partial_attempts=0)
    shorter = 0
    for seed in range(6):
        a = plan_arm(scenario.scene, "main", start, goal, options, rng=seed, fixed=fixed)
        b = plan_arm(scenario.scene, "main", start, goal, without, rng=seed, fixed=fixed)
        np.testing.assert_array_equal(a.result.raw_path, b.result.raw_path)
        assert a.result.path_length <= b.result.path_length + 1e-9
        shorter += a.result.path_length < b.result.path_length - 1e-6
    assert shorter >= 4


@pytest.mark.parametrize("name", ["shelf", "ur5-crates"])
def test_a_default_path_has_no_waypoint_that_a_free_motion_could_skip(name) -> None:
    """A trajectory stops at every waypoint (rest to rest), so waypoints cost time: the
    default's last stage is the greedy pass, after which no waypoint can be dropped (for
    consecutive waypoints i, i + 1, the motion i -> i + 2 is not free). Kernel and bounded
    Coal (the Python stages)."""
    from bpfps.jointspace import plan_arm
    from bpfps.scenario import load_scenario

    scenario = load_scenario(name)
    group = scenario.group
    start, goal, fixed = scenario.endpoints(group)
    checker = scenario.scene.checker(group, fixed=fixed)
    for seed in range(4):
        plan = plan_arm(scenario.scene, group, start, goal, rng=seed, fixed=fixed)
        path = plan.result.path
        assert plan.result.success and path.shape[0] >= 2
        for i in range(path.shape[0] - 2):
            assert not checker.check_motion(path[i], path[i + 2]), (seed, i)


def test_shorten_greedy_keeps_two_point_paths() -> None:
    checker = PointSphereChecker(*TABLE4_SPHERES)
    path = np.array([[10.0, 10, 10], [20.0, 10, 10]])
    np.testing.assert_array_equal(shorten_greedy(path, checker), path)


def _compiled_and_python(scenario, group, start, goal, options, seed, fixed):
    """The same plan shortened by the compiled stages, then by the Python ones."""
    from dataclasses import replace

    from bpfps.jointspace import plan_arm

    checker = scenario.scene.checker(group, fixed=fixed)
    compiled = checker.capabilities
    fast = plan_arm(scenario.scene, group, start, goal, options, rng=seed, fixed=fixed)
    checker.capabilities = replace(compiled, shorten_path=None)  # the Python stages
    try:
        slow = plan_arm(scenario.scene, group, start, goal, options, rng=seed, fixed=fixed)
    finally:
        checker.capabilities = compiled
    return fast, slow


@pytest.mark.parametrize(
    "name, group",
    [
        ("paper-table5", "main"),
        ("paper-table5", "both"),
        ("shelf", "main"),
    ],
)
def test_the_compiled_stages_give_the_python_stages_path_bit_for_bit(name, group):
    """On the kernel the greedy pass, the shortcuts and the corner cutting run in one
    compiled call; with the shortcut draws the Python stage would make, the path and the
    query count are the Python stages' exactly."""
    from dataclasses import replace

    from bpfps.jointspace import joint_space_planners
    from bpfps.scenario import load_scenario

    scenario = load_scenario(name)
    start, goal, fixed = scenario.endpoints(group)
    checker = scenario.scene.checker(group, fixed=fixed)
    compiled = checker.capabilities  # the kernel's shortening: declared by a kernel checker
    assert compiled.shorten_path is not None
    planners = joint_space_planners(joints=checker.group.size)
    for options in (
        planners["BPFPS-RRT"],
        replace(planners["RRT-Connect"], shortcut_attempts=40, shortcut_patience=3),
        replace(planners["GBI-RRT"], shortcut_attempts=10, corner_rounds=2, partial_attempts=0),
    ):
        for seed in range(4):
            fast, slow = _compiled_and_python(scenario, group, start, goal, options, seed, fixed)
            assert fast.result.success and slow.result.success
            assert np.array_equal(fast.result.path, slow.result.path)
            assert fast.result.collision_queries == slow.result.collision_queries
            assert path_length(fast.result.path) < path_length(fast.result.raw_path)


def test_the_compiled_stages_place_a_groups_joints_in_the_models_order():
    """Baxter's two arms are a group whose joints are not in the model's order: its plans
    are shortened by the compiled stages too (the points placed in the model's
    configuration there), with the Python stages' path and query count exactly."""
    from bpfps.jointspace import default_options
    from bpfps.scenario import load_scenario

    scenario = load_scenario("baxter-spheres-bookshelf")
    group = scenario.group
    solved = 0
    for seed in range(4):
        start, goal, fixed = scenario.endpoints(group, seed)
        checker = scenario.scene.checker(group, fixed=fixed)
        assert not np.array_equal(checker._idx, np.arange(checker.model.nq))
        assert checker.capabilities.shorten_path is not None
        options = default_options(max_time_s=10.0, joints=checker.group.size)
        fast, slow = _compiled_and_python(scenario, group, start, goal, options, seed, fixed)
        assert fast.result.success == slow.result.success
        if fast.result.success:
            solved += 1
            assert np.array_equal(fast.result.path, slow.result.path)
            assert fast.result.collision_queries == slow.result.collision_queries
    assert solved >= 3


def test_the_compiled_stages_stop_at_the_deadline_with_the_path_as_it_is():
    from bpfps.scenario import load_scenario

    scenario = load_scenario("paper-table5")
    start, goal, fixed = scenario.endpoints("main")
    checker = scenario.scene.checker("main", fixed=fixed)
    rng = np.random.default_rng(0)
    zigzag = np.stack([start, (start + goal) / 2 + 0.05, (start + goal) / 2 - 0.05, goal])
    draws = rng.random((40, 4))
    # a deadline already past: nothing is checked, nothing is removed
    shorten = checker.capabilities.shorten_path
    assert np.array_equal(shorten(zigzag, draws, None, 2, deadline=0.0), zigzag)
    done = shorten(zigzag, draws, None, 2, deadline=float("inf"))
    assert len(done) <= len(zigzag) and np.array_equal(done[[0, -1]], zigzag[[0, -1]])


def test_the_compiled_clock_reads_time_perf_counter():
    import time

    from bpfps.collision.kernel_shorten import _now

    for _ in range(3):
        before = time.perf_counter()
        now = _now()
        after = time.perf_counter()
        assert before <= now <= after
    # a deadline a moment ahead is passed by the compiled clock when it is past
    deadline = time.perf_counter() + 0.01
    while time.perf_counter() < deadline:
        pass
    assert _now() > deadline
