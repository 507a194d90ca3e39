"""BPFPS-RRT's two-tree search compiled on the kernel (``collision.kernel_grow``).

The compiled search is the Python loop's twin for the kernel's checkers: these tests hold
the two side by side on the same problems and seeds (a recorder keeps a run in the Python
loop, which compiled code cannot call) and ask for the same trees, path and query count.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from bpfps.errors import StaleCheckerError
from bpfps.jointspace import RECHECK_RESOLUTION_RAD, arm_problem, default_options, plan_arm
from bpfps.planner import PlanStatus
from bpfps.planner.core import Problem
from bpfps.planner.options import RRTConnectOptions
from bpfps.planner.rrt import ExtensionTrace, plan_bpfps, plan_rrt_connect
from bpfps.planner.staged import pinned_space
from bpfps.recheck import PathRecheck
from bpfps.scenario import load_scenario


@pytest.fixture(scope="module")
def scenarios():
    return {
        name: load_scenario(name)
        for name in ("paper-table5", "panda-spheres-bin", "baxter-spheres-bookshelf")
    }


def _problem(scenario, k):
    start, goal, fixed = scenario.endpoints(scenario.group, k if scenario.problems else None)
    return arm_problem(scenario.scene, scenario.group, start, goal, fixed)


def _left_arm_stage(problem, robot):
    """The first stage of Baxter's staged plan: the left arm moves in the whole group's
    space, the right one pinned at its start (the group's coordinates are not the model's
    order, so the compiled code places them)."""
    both = robot.group("both_arms").q_indices.tolist()
    left = [both.index(i) for i in robot.group("left_arm").q_indices]
    target = problem.start.copy()
    target[left] = problem.goal[left]
    space = pinned_space(problem.space, left, problem.start)
    return Problem(space, problem.checker, problem.start, target)


def _assert_twins(problem, options, seed):
    caps = problem.checker.capabilities
    grow, calls = caps.grow, []

    def counted(*args):
        calls.append(args)
        return grow(*args)

    object.__setattr__(caps, "grow", counted)  # the checker's own, counted
    try:
        compiled = plan_bpfps(problem, options, seed)
        assert len(calls) == 1  # the whole search in one compiled call
        python = plan_bpfps(problem, options, seed, recorder=ExtensionTrace())
        assert len(calls) == 1  # a recorder keeps the Python loop
    finally:
        object.__setattr__(caps, "grow", grow)
    assert compiled.status == python.status
    assert compiled.iterations == python.iterations
    assert compiled.collision_queries == python.collision_queries
    np.testing.assert_array_equal(compiled.raw_path, python.raw_path)
    np.testing.assert_array_equal(compiled.path, python.path)
    for a, b in zip(compiled.trees, python.trees, strict=True):
        np.testing.assert_array_equal(a.nodes, b.nodes)
        np.testing.assert_array_equal(a.parents, b.parents)
    return compiled


VARIANTS = {
    "defaults": {},
    "certified steps": {"step_rule": "certified", "lazy_resolution": None},
    "no balance, no failures, no stall": {
        "balance": None,
        "node_failures": 0,
        "stall_iterations": 0,
    },
    "adaptive steps": {"adaptive_step": True},
    "uniform completeness, no parts B": {"completeness": "uniform", "angle_selection": False},
}


@pytest.mark.parametrize("variant", list(VARIANTS))
@pytest.mark.parametrize("name", ["paper-table5", "panda-spheres-bin"])
def test_the_compiled_search_is_the_python_loop_draw_for_draw(scenarios, name, variant):
    scenario = scenarios[name]
    options = default_options(joints=scenario.robot.group(scenario.group).size)
    options = dataclasses.replace(options, **VARIANTS[variant])
    for k in range(3):
        problem = _problem(scenario, k)
        assert problem.checker.capabilities.grow is not None
        result = _assert_twins(problem, options, k)
        assert result.success, (name, variant, k, result.status)


@pytest.mark.parametrize("adaptive", [False, True])
def test_the_compiled_search_of_a_group_in_its_own_coordinates_is_the_python_loop(
    scenarios, adaptive
):
    scenario = scenarios["baxter-spheres-bookshelf"]
    options = dataclasses.replace(default_options(joints=14), adaptive_step=adaptive)
    for k in (0, 2):
        stage = _left_arm_stage(_problem(scenario, k), scenario.robot)
        result = _assert_twins(stage, options, k)
        assert result.success, (k, result.status)


def test_a_compiled_search_keeps_its_caps_and_its_path_passes_the_recheck(scenarios):
    scenario = scenarios["panda-spheres-bin"]
    problem = _problem(scenario, 1)
    options = default_options(joints=7)
    capped = _assert_twins(problem, dataclasses.replace(options, max_iterations=1), 1)
    assert capped.status == PlanStatus.ITERATION_CAP and capped.iterations == 1
    assert len(capped.trees) == 2 and capped.trees[0].nodes.shape[1] == 7
    timed = plan_bpfps(problem, dataclasses.replace(options, max_time_s=1e-9), 1)
    assert timed.status == PlanStatus.TIME_CAP
    start, goal, fixed = scenario.endpoints(scenario.group, 1)
    plan = plan_arm(
        scenario.scene, scenario.group, start, goal, options, 1, fixed, RECHECK_RESOLUTION_RAD
    )
    assert plan.success and plan.recheck.free
    assert PathRecheck(scenario.scene, scenario.group, fixed).path(plan.result.path, 0.002).free


def test_only_the_kernels_checkers_declare_a_compiled_search_and_a_stale_one_raises(scenarios):
    scenario = scenarios["panda-spheres-bin"]
    start, goal, fixed = scenario.endpoints(scenario.group, 0)
    coal = arm_problem(scenario.scene, scenario.group, start, goal, fixed, backend="coal")
    assert coal.checker.capabilities.grow is None
    assert plan_bpfps(coal, default_options(joints=7), 0).success  # the Python loop
    problem = arm_problem(scenario.scene, scenario.group, start, goal, fixed)
    scenario.scene.add_box("crate", [2.0, 2.0, 0.5], [0.1, 0.1, 0.1])
    try:
        with pytest.raises(StaleCheckerError):
            plan_bpfps(problem, default_options(joints=7), 0)
    finally:
        scenario.scene.remove_obstacle("crate")


@pytest.mark.parametrize("name", ["paper-table5", "panda-spheres-bin", "baxter-spheres-bookshelf"])
def test_rrt_connect_runs_the_compiled_search_with_its_own_draws_and_the_same_result(
    scenarios, name
):
    scenario = scenarios[name]
    options = RRTConnectOptions(step_size=1.0, balance=2.0)
    for k in range(3):
        problem = _problem(scenario, k)
        if name == "baxter-spheres-bookshelf":
            problem = _left_arm_stage(problem, scenario.robot)
        caps = problem.checker.capabilities
        grow = caps.grow
        compiled = plan_rrt_connect(problem, options, k)
        object.__setattr__(caps, "grow", None)  # the Python loop
        try:
            python = plan_rrt_connect(problem, options, k)
        finally:
            object.__setattr__(caps, "grow", grow)
        assert compiled.success, (name, k, compiled.status)
        assert (compiled.iterations, compiled.collision_queries) == (
            python.iterations,
            python.collision_queries,
        )
        np.testing.assert_array_equal(compiled.path, python.path)
        for a, b in zip(compiled.trees, python.trees, strict=True):
            np.testing.assert_array_equal(a.nodes, b.nodes)


def test_a_pinned_arms_still_classes_leave_its_search_only_when_that_is_the_same_answer(
    scenarios,
):
    """A staged arm's search runs without the classes that cannot move in its box (the
    pinned arm against the shelves, itself and the torso), and only when the start's
    clearance of each of them is above the certificate's least: then the same trees and
    queries as the Python loop on the whole geometry (above); else the whole geometry."""
    scenario = scenarios["baxter-spheres-bookshelf"]
    stage = _left_arm_stage(_problem(scenario, 0), scenario.robot)
    checker, space = stage.checker, stage.space
    backend = checker.backend
    columns, base = checker._idx, checker._q
    lower, upper = space.lower, space.upper
    goals = stage.goal[None]
    geo = backend.search_geometry(stage.start, goals, lower, upper, columns, base, 1e-4)
    whole = backend.geo
    assert 0 < geo.cls.shape[0] < whole.cls.shape[0]
    # every class left out is one whose bodies no free joint moves
    moving = columns[np.flatnonzero(lower < upper)]
    moves = (whole.reach[:, moving] > 0).any(axis=1)
    kept = {tuple(row) for row in geo.cls.tolist()}
    for row in whole.cls.tolist():
        assert (tuple(row) in kept) == bool(moves[row[0]] or moves[row[1]])
    # a still class at or within the least clearance, or not a number: the whole geometry
    full = base.copy()
    full[columns] = stage.start
    still = ~(moves[whole.cls[:, 0]] | moves[whole.cls[:, 1]])
    measured = backend.kernel_clearances(full).copy()
    assert (measured[still] > 1e-4).all()
    for value in (1e-4, 0.0, -0.01, np.nan):
        changed = measured.copy()
        changed[np.flatnonzero(still)[-1]] = value
        backend.kernel_clearances = lambda q, changed=changed: changed
        try:
            at = backend.search_geometry(stage.start, goals, lower, upper, columns, base, 1e-4)
        finally:
            del backend.kernel_clearances
        assert at is whole, value
    # a least above the coarse bounds' floor: the whole geometry
    assert backend.search_geometry(stage.start, goals, lower, upper, columns, base, 0.1) is whole
    # a start or goal off the pinned values, or nothing pinned: the whole geometry
    off = stage.start.copy()
    off[np.flatnonzero(lower == upper)[0]] += 1e-9
    assert backend.search_geometry(off, goals, lower, upper, columns, base, 1e-4) is whole
    assert (
        backend.search_geometry(stage.start, off[None], lower, upper, columns, base, 1e-4) is whole
    )
    # the group's whole box: only the classes no joint moves at all are left out (Baxter's
    # two spheres on its left shoulder's axis against the pedestal: a turn about the axis
    # leaves them where they are); a search in whole configurations on the bin, which has
    # none, keeps the whole geometry
    box = checker.group
    every = (whole.reach[:, columns] > 0).any(axis=1)
    either = every[whole.cls[:, 0]] | every[whole.cls[:, 1]]
    free_box = backend.search_geometry(
        stage.start, goals, box.lower, box.upper, columns, base, 1e-4
    )
    assert free_box.cls.shape[0] == either.sum() < whole.cls.shape[0]
    bin_problem = _problem(scenarios["panda-spheres-bin"], 0)
    bin_backend = bin_problem.checker.backend
    none = np.empty(0, dtype=np.int64)
    assert (
        bin_backend.search_geometry(
            bin_problem.start,
            bin_problem.goal[None],
            bin_problem.space.lower,
            bin_problem.space.upper,
            none,
            np.empty(0),
            1e-4,
        )
        is bin_backend.geo
    )


def test_the_compiled_search_draws_the_generators_own_stream_and_leaves_it_going_on():
    """The compiled search draws through the generator's C bit generator (its address, not
    the object numba would unbox on every call): the floats ``gen.random`` gives, in order,
    for every bit generator numpy has, and the generator goes on from there."""
    import numba as nb

    from bpfps.collision.kernel_grow import _uniforms, bit_generator

    draw = nb.njit(lambda bitgen, rows, columns: _uniforms(bitgen, rows, columns))
    for kind in (np.random.PCG64, np.random.PCG64DXSM, np.random.Philox, np.random.MT19937):
        ours, theirs = np.random.Generator(kind(3)), np.random.Generator(kind(3))
        assert np.array_equal(draw(bit_generator(ours), 4, 5), theirs.random((4, 5)))
        assert np.array_equal(ours.random(3), theirs.random(3))
