"""Lazy checking: trees grown on sampled motions, solutions certified edge by edge, edges
that fail cut off with their subtrees. Paths are re-checked here independently."""

from __future__ import annotations

import numpy as np
import pytest
from test_planner_scenes import path_collides_sampled

from bpfps.checker import LAZY_RESOLUTION_RAD
from bpfps.errors import OptionError
from bpfps.planner import BPFPSOptions, RRTConnectOptions, plan, sphere_problem
from bpfps.planner._arraytree import ArrayTree
from bpfps.planner.sampled import bisection_order, sample_parameters, sampled_motion, screened
from bpfps.scenario import load_scenario


def _wall_problem():
    """A wall of 4 mm balls across x = 100 mm (spacing 6 mm: no gap a point fits through)
    with one window; start and goal on either side. Sampled motions 60 mm apart jump it."""
    ys, zs = np.meshgrid(np.arange(0.0, 201.0, 6.0), np.arange(0.0, 201.0, 6.0))
    keep = ~((np.abs(ys - 150.0) < 20.0) & (np.abs(zs - 150.0) < 20.0))  # the window
    centres = np.column_stack([np.full(keep.sum(), 100.0), ys[keep], zs[keep]])
    radii = np.full(len(centres), 4.0)
    start, goal = np.array([30.0, 40.0, 40.0]), np.array([170.0, 40.0, 40.0])
    return sphere_problem(centres, radii, start, goal), centres, radii


def test_tree_prune_cuts_the_subtree_and_nearest_never_returns_it() -> None:
    tree = ArrayTree(np.zeros(2), capacity=2)
    a = tree.add(np.array([1.0, 0.0]), 0)
    b = tree.add(np.array([2.0, 0.0]), a, proven=False)
    c = tree.add(np.array([3.0, 0.0]), b)
    d = tree.add(np.array([0.0, 1.0]), 0)
    e = tree.add(np.array([0.0, 2.0]), d, proven=False)
    assert tree.unproven(c) == [b]
    assert tree.unproven(e) == [e]
    assert tree.prune(b) == 2  # b and c
    i, d2 = tree.nearest(np.array([3.0, 0.0]))
    assert i == a and d2 == pytest.approx(4.0)
    frozen = tree.freeze()
    assert frozen.size == 4
    np.testing.assert_array_equal(frozen.parents, [-1, 0, 0, 2])
    np.testing.assert_array_equal(frozen.nodes[3], [0.0, 2.0])
    with pytest.raises(ValueError, match="root"):
        tree.prune(0)


@pytest.mark.parametrize("n", [2, 3, 7, 8, 33])
def test_bisection_order_visits_each_interior_point_once_middle_first(n: int) -> None:
    order = bisection_order(n)
    assert sorted(order) == [k / n for k in range(1, n)]
    assert order[0] == (n // 2) / n


def test_sampled_motion_checks_the_end_and_every_spacing() -> None:
    seen: list[np.ndarray] = []

    def valid(q):
        seen.append(q.copy())
        return True

    a, b = np.zeros(2), np.array([1.0, 0.0])
    assert sampled_motion(valid, a, b, 0.25)
    xs = sorted(q[0] for q in seen)
    np.testing.assert_allclose(xs, [0.25, 0.5, 0.75, 1.0])
    np.testing.assert_array_equal(seen[0], b)  # the end first
    assert not sampled_motion(lambda q: q[0] < 0.6, a, b, 0.25)
    assert sampled_motion(lambda q: q[0] < 0.6 or q[0] > 0.7, a, b, 0.25)  # not a proof


@pytest.mark.parametrize(
    "options",
    [
        RRTConnectOptions(step_size=40.0, lazy_resolution=60.0, max_time_s=5.0),
        BPFPSOptions(step_size=40.0, connect="greedy", lazy_resolution=60.0, max_time_s=5.0),
    ],
    ids=["RRT-Connect", "BPFPS-RRT"],
)
def test_lazy_paths_are_certified_where_sampled_motions_jump_the_wall(monkeypatch, options) -> None:
    problem, centres, radii = _wall_problem()
    cuts = []
    prune = ArrayTree.prune
    monkeypatch.setattr(ArrayTree, "prune", lambda self, i: cuts.append(i) or prune(self, i))
    solved = 0
    for seed in range(10):
        result = plan(problem, options, seed)
        if not result.success:
            continue
        solved += 1
        assert not path_collides_sampled(result.path, centres, radii, 0.1)
        assert not path_collides_sampled(result.raw_path, centres, radii, 0.1)
        again = plan(problem, options, seed)
        np.testing.assert_array_equal(result.path, again.path)
    assert solved >= 9
    assert cuts  # some edge through the wall was found and cut off


@pytest.mark.parametrize("bad", [0.0, -1.0, float("inf"), float("nan"), True, "0.4"])
def test_lazy_resolution_must_be_a_positive_number(bad) -> None:
    with pytest.raises(OptionError, match="lazy_resolution"):
        RRTConnectOptions(lazy_resolution=bad)
    with pytest.raises(OptionError, match="lazy_resolution"):
        BPFPSOptions(lazy_resolution=bad)


def test_lazy_needs_the_fixed_step_rule() -> None:
    with pytest.raises(OptionError, match="certified"):
        BPFPSOptions(lazy_resolution=0.4, step_rule="certified")


@pytest.fixture(scope="module")
def ur5():
    """The UR5 among crates: meshes as hulls, bounded Coal (a lazy checker)."""
    scenario = load_scenario("ur5-crates")
    _, _, fixed = scenario.endpoints(scenario.group)
    return scenario.scene.checker(scenario.group, fixed=fixed)


def _valid_states(checker, rng, count):
    lo, hi = checker.group.lower, checker.group.upper
    out = []
    while len(out) < count:
        q = rng.uniform(lo, hi)
        if checker.is_valid(q):
            out.append(q)
    return out


def test_bounded_checker_is_lazy_and_the_kernel_is_not(ur5, table5) -> None:
    assert ur5.backend_name == "coal-bounded" and ur5.lazy_resolution == LAZY_RESOLUTION_RAD
    _start, _, fixed = table5.endpoints("main")
    assert table5.scene.checker("main", fixed=fixed).lazy_resolution is None


def test_check_states_in_one_call_agrees_with_is_valid(ur5) -> None:
    rng = np.random.default_rng(0)
    lo, hi = ur5.group.lower, ur5.group.upper
    ts = sample_parameters(8)
    verdicts = []
    for a in _valid_states(ur5, rng, 60):
        b = rng.uniform(lo, hi)
        expect = all(ur5.is_valid(a + (b - a) * t) for t in ts)
        assert ur5.check_states(a, b, ts) == expect
        verdicts.append(expect)
    assert any(verdicts) and not all(verdicts)


def test_screened_motion_check_decides_as_the_certificate(ur5) -> None:
    check = screened(ur5)
    assert check is not ur5.check_motion
    states = _valid_states(ur5, np.random.default_rng(1), 80)
    verdicts = [ur5.check_motion(a, b) for a, b in zip(states[::2], states[1::2], strict=True)]
    for (a, b), expect in zip(zip(states[::2], states[1::2], strict=True), verdicts, strict=True):
        assert check(a, b) == expect
    assert any(verdicts) and not all(verdicts)
