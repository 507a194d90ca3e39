"""BPFPS-RRT's switchable parts do what they claim, observed through ExtensionTrace."""

from __future__ import annotations

import math

import numpy as np
import pytest

from bpfps.planner import BPFPSOptions, ExtensionTrace, plan_bpfps, table4_problem


def _trace(options: BPFPSOptions, seeds: range = range(5)) -> list:
    problem = table4_problem()
    records = []
    for seed in seeds:
        trace = ExtensionTrace()
        plan_bpfps(problem, options, seed, recorder=trace)
        records.extend(trace.records)
    return records


def _is_goal_of(record) -> bool:
    problem = table4_problem()
    goal = problem.goal if record.tree == 0 else problem.start
    return bool(np.array_equal(record.sample, goal))


def test_part_a_off_never_samples_the_goal() -> None:
    records = _trace(BPFPSOptions(goal_bias=False))
    assert records
    assert not any(r.goal_sample or _is_goal_of(r) for r in records)


def test_part_a_on_samples_the_goal_at_about_pa() -> None:
    records = _trace(BPFPSOptions(goal_probability=0.3), range(40))
    share = np.mean([r.goal_sample for r in records])
    assert all(_is_goal_of(r) for r in records if r.goal_sample)
    assert 0.2 < share < 0.4
    assert all(r.gamma < 0.3 for r in records if r.goal_sample)


def test_part_b_off_keeps_step_constant() -> None:
    records = _trace(BPFPSOptions(angle_selection=False))
    assert {r.step for r in records} == {10.0}


def test_part_b_on_grows_toward_goal_and_shrinks_away() -> None:
    records = _trace(BPFPSOptions(potential_field=False))
    toward = [r for r in records if r.theta <= math.pi / 2]
    away = [r for r in records if r.theta > math.pi / 2]
    assert toward and away
    for r in toward:
        assert r.step == pytest.approx(10.0 * (2.0 - r.gamma))
    for r in away:
        assert r.step == pytest.approx(10.0 * r.gamma)


def test_part_c_field_step_lies_within_42_degrees_of_goal() -> None:
    records = _trace(BPFPSOptions(completeness="none"))
    problem = table4_problem()
    limit = math.asin(1.0 / 1.5) + 1e-9
    field = [r for r in records if r.field_step]
    assert field
    for r in field:
        goal = problem.goal if r.tree == 0 else problem.start
        step = r.new - r.near
        to_goal = goal - r.near
        cos = step @ to_goal / (np.linalg.norm(step) * np.linalg.norm(to_goal))
        assert math.acos(min(1.0, cos)) <= limit
        assert np.linalg.norm(step) <= np.linalg.norm(to_goal) + 1e-9  # capped at the goal


def test_part_c_off_steps_plainly_toward_the_sample() -> None:
    records = _trace(BPFPSOptions(potential_field=False))
    for r in records:
        step = r.new - r.near
        to_sample = r.sample - r.near
        assert not r.field_step
        assert np.linalg.norm(step) == pytest.approx(min(r.step, np.linalg.norm(to_sample)))
        assert np.allclose(np.cross(step, to_sample), 0.0, atol=1e-6)


def test_part_d_off_returns_the_raw_tree_path() -> None:
    problem = table4_problem()
    result = plan_bpfps(problem, BPFPSOptions(optimize=False), 3)
    assert result.success
    np.testing.assert_array_equal(result.path, result.raw_path)
    edges = set()
    for tree in result.trees:
        for parent, child in tree.edges():
            edges.add((tuple(parent), tuple(child)))
            edges.add((tuple(child), tuple(parent)))
    off_tree = [
        (a, b)
        for a, b in zip(result.path[:-1], result.path[1:], strict=True)
        if (tuple(a), tuple(b)) not in edges
    ]
    assert len(off_tree) <= 1  # only the joining segment, checked by check_motion
    if off_tree:
        a, b = off_tree[0]
        assert np.linalg.norm(b - a) <= 10.0


def test_part_d_on_keeps_a_subsequence_of_the_raw_path() -> None:
    result = plan_bpfps(table4_problem(), BPFPSOptions(), 3)
    raw = [tuple(p) for p in result.raw_path]
    positions = [raw.index(tuple(p)) for p in result.path]
    assert positions == sorted(positions)
    assert result.path_nodes < result.raw_path.shape[0]
    assert result.path_length <= float(
        np.linalg.norm(np.diff(result.raw_path, axis=0), axis=1).sum()
    )


def test_recorder_does_not_change_the_result() -> None:
    problem = table4_problem()
    plain = plan_bpfps(problem, BPFPSOptions(), 11)
    traced = plan_bpfps(problem, BPFPSOptions(), 11, recorder=ExtensionTrace())
    np.testing.assert_array_equal(plain.path, traced.path)


def _proposal_reference(q_near, q_rand, goal, gamma, delta, angle, kr, kg, rep, k_rep, fade):
    """Parts B and C written out with numpy, as the paper states them."""
    d1, dg = q_rand - q_near, goal - q_near
    ng = float(np.linalg.norm(dg))
    step = (delta * (2.0 - gamma) if d1 @ dg >= 0.0 else delta * gamma) if angle else delta
    weight = step * k_rep * (min(1.0, ng / fade) if fade > 0.0 else 1.0)
    force = step * kr * d1 / np.linalg.norm(d1) + weight * rep
    if ng > 0.0:
        force = force + step * kg * dg / ng
    nf = float(np.linalg.norm(force))
    scale = ng / nf if nf > ng > 0.0 else 1.0
    return step, q_near + force * scale, nf


def test_the_compiled_field_proposal_is_the_papers_parts_b_and_c() -> None:
    """bpfps_proposal (one compiled call per BPFPS-RRT iteration) against the formulas:
    the step S, the field target (capped at the goal), |F| and whether the target is
    usable (a move, inside the box), with and without repulsion and its fade."""
    from bpfps.planner._compiled import bpfps_proposal

    rng = np.random.default_rng(4)
    lower, upper = np.zeros(3), np.full(3, 10.0)
    outside = 0
    for n in range(400):
        q_near, q_rand, goal = (rng.uniform(0.0, 10.0, 3) for _ in range(3))
        rep = rng.normal(size=3) if n % 2 else np.zeros(3)
        gamma, delta = rng.uniform(), rng.uniform(0.1, 4.0)
        k_rep, fade = (2.0, 3.0) if n % 4 == 1 else (0.0, 0.0)
        angle = n % 3 != 0
        d2 = float((q_rand - q_near) @ (q_rand - q_near))

        head = (q_near, q_rand, goal, d2, gamma, delta, angle)
        tail = (1.0, 1.5, rep, k_rep, fade, lower, upper)
        step, dot, ng, target, nf, usable = bpfps_proposal(*head, True, *tail)
        ref_step, ref_target, ref_nf = _proposal_reference(
            q_near, q_rand, goal, gamma, delta, angle, 1.0, 1.5, rep, k_rep, fade
        )
        assert step == pytest.approx(ref_step, rel=1e-12)
        assert dot == pytest.approx(float((q_rand - q_near) @ (goal - q_near)), rel=1e-9, abs=1e-12)
        assert ng == pytest.approx(float(np.linalg.norm(goal - q_near)), rel=1e-12)
        assert np.allclose(target, ref_target, rtol=1e-12, atol=1e-12)
        assert nf == pytest.approx(ref_nf, rel=1e-12)
        inside = bool(np.all((ref_target >= lower) & (ref_target <= upper)))
        assert usable == (inside and ref_nf > 0.0)
        outside += not inside
        # part C off: only S, and no usable target
        off = bpfps_proposal(*head, False, *tail)
        assert off[0] == step and not off[5]
    assert outside > 0  # some targets leave the box and are refused
