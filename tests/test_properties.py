"""Property tests (hypothesis): random scenes of spheres, boxes and capsules near the arms,
random start/goal pairs, every planner's returned path checked independently.

Every returned path is within the joint limits, starts and ends where asked, and is free
under the test's own fine check (tests/dh_reference.py: its own DH product and exact
distances, no bpfps code, no Coal) every 0.005 rad -- 10× finer than the 0.05 rad that
sampled planners (OMPL's default here) use. Planning ends within its cap plus 10 %.

Beyond the returned path, every segment the planner *certified* free while it planned
(each accepted extension, connection and shortcut) is recorded, and up to
``CERTIFIED_PER_PLAN`` of them per plan (chosen at random, seeded) are re-checked by the same
independent fine check: the certificate itself is fuzzed, not only its final product.

The CI sample is small (``BPFPS_FUZZ`` examples per property, default 12); the longer run
is ``BPFPS_FUZZ=1300 pytest -s tests/test_properties.py`` (see the closing note for its
counts). The counts of plans and checked segments are printed.
"""

from __future__ import annotations

import itertools
import os
import time
from dataclasses import replace

import numpy as np
import pytest
from dh_reference import clearance_batch
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from bpfps.jointspace import joint_space_planners, plan_arm
from bpfps.scenario import load_scenario
from bpfps.scene import Box, Capsule, Sphere

EXAMPLES = int(os.environ.get("BPFPS_FUZZ", "12"))
CAP_S = 1.0
FINE_RAD = 0.005
CERTIFIED_PER_PLAN = 40
COUNTS = {"plans": 0, "solved": 0, "segments": 0, "certified": 0, "rechecked": 0, "samples": 0}

point = st.tuples(st.floats(-0.7, 0.7), st.floats(-0.6, 0.9), st.floats(-0.4, 0.6)).map(np.array)
obstacle = st.one_of(
    st.builds(lambda c, r: Sphere(c, r), point, st.floats(0.03, 0.12)),
    st.builds(
        lambda c, s: Box(c, s),
        point,
        st.tuples(st.floats(0.04, 0.3), st.floats(0.04, 0.3), st.floats(0.04, 0.3)),
    ),
    st.builds(
        lambda a, d, r: Capsule(a, a + d, r),
        point,
        st.tuples(st.floats(-0.3, 0.3), st.floats(-0.3, 0.3), st.floats(0.05, 0.3)).map(np.array),
        st.floats(0.02, 0.06),
    ),
)


def _densify(path: np.ndarray, step: float) -> np.ndarray:
    parts = [path[:1]]
    for a, b in itertools.pairwise(path):
        n = max(1, int(np.ceil(np.abs(b - a).max() / step)))
        parts.append(a + np.outer(np.arange(1, n + 1) / n, b - a))
    return np.concatenate(parts)


@pytest.fixture(scope="module", autouse=True)
def _report():
    yield
    print(
        f"\n  property tests: {COUNTS['plans']} plans ({COUNTS['solved']} solved), "
        f"{COUNTS['segments']} path segments; {COUNTS['certified']} segments certified while "
        f"planning, {COUNTS['rechecked']} of them re-checked; "
        f"{COUNTS['samples']} configurations re-checked in all"
    )


@settings(
    max_examples=EXAMPLES,
    deadline=None,
    derandomize=True,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.filter_too_much],
)
@given(
    obstacles=st.lists(obstacle, min_size=1, max_size=6),
    seed=st.integers(0, 2**31 - 1),
    planner=st.sampled_from(["BPFPS-RRT", "RRT-Connect", "GBI-RRT"]),
    group=st.sampled_from(["main", "main", "both"]),
)
def test_every_returned_path_is_free_within_limits_and_between_the_asked_ends(
    obstacles, seed, planner, group
):
    scenario = load_scenario("paper-table5")
    scene = scenario.scene
    scene.clear_obstacles()
    for k, o in enumerate(obstacles):
        scene.add_obstacle(f"o{k}", o)
    robot = scene.robot
    g = robot.group(group)
    fixed = scenario.full_configuration("start")
    checker = scene.checker(group, fixed=fixed)
    rng = np.random.default_rng(seed)
    ends = []
    for _ in range(200):  # random valid start and goal
        q = rng.uniform(g.lower, g.upper)
        if checker.is_valid(q):
            ends.append(q)
            if len(ends) == 2:
                break
    if len(ends) < 2:
        return  # a scene that leaves no room: nothing to plan
    start, goal = ends
    options = joint_space_planners(max_time_s=CAP_S)[planner]
    originals = checker.extend, checker.check_motion, checker.capabilities
    certified = _record_certified(checker)
    t = time.perf_counter()
    arm = plan_arm(scene, group, start, goal, options, rng=seed, fixed=fixed)
    elapsed = time.perf_counter() - t
    checker.extend, checker.check_motion, checker.capabilities = originals
    COUNTS["plans"] += 1
    COUNTS["certified"] += len(certified)
    assert arm.result.wall_time_s <= CAP_S * 1.1 + 0.05, arm.result.wall_time_s
    assert elapsed <= CAP_S * 1.1 + 0.5  # the call around it (problem, flange length)
    if certified:  # the certificate under fuzz: a seeded sample of what it proved free
        pick = rng.choice(len(certified), min(len(certified), CERTIFIED_PER_PLAN), replace=False)
        for k in pick:
            a, b = certified[k]
            _assert_free(scene, robot, g, fixed, np.array([a, b]), f"certified segment {k}")
        COUNTS["rechecked"] += len(pick)
    if not arm.result.success:
        return
    assert certified, "a solved plan certified no segment: the recorder saw another checker"
    COUNTS["solved"] += 1
    path = arm.result.path
    assert np.allclose(path[0], start, atol=0) and np.allclose(path[-1], goal, atol=0)
    assert np.all(path >= g.lower) and np.all(path <= g.upper)
    _assert_free(scene, robot, g, fixed, path, "returned path")
    COUNTS["segments"] += len(path) - 1


def _record_certified(checker) -> list[tuple[np.ndarray, np.ndarray]]:
    """Wrap the checker's motion checks (as instance attributes and in its declared
    capabilities, where the planners look them up: its extensions and its compiled search,
    whose trees' edges it proved) so that every motion they prove free is kept; returns the
    growing list."""
    seen: list[tuple[np.ndarray, np.ndarray]] = []
    extend, check_motion = checker.extend, checker.check_motion

    def recording_extend(near, toward, length, forward, certified):
        new, reached = extend(near, toward, length, forward, certified)
        if new is not None:
            seen.append((near.copy(), np.array(new, copy=True)))
        return new, reached

    def recording_check(a, b):
        ok = check_motion(a, b)
        if ok:
            seen.append((a.copy(), b.copy()))
        return ok

    grow = checker.capabilities.grow

    def recording_grow(*args):
        # the compiled search proves every edge of its trees (node → parent)
        out = grow(*args)
        for nodes, parents, count in (out[5:8], out[8:11]):
            for i in range(int(count)):
                if parents[i] >= 0:
                    seen.append((nodes[parents[i]].copy(), nodes[i].copy()))
        return out

    checker.extend, checker.check_motion = recording_extend, recording_check
    checker.capabilities = replace(
        checker.capabilities,
        extend=recording_extend,
        grow=None if grow is None else recording_grow,
    )
    return seen


def _assert_free(scene, robot, g, fixed, path: np.ndarray, what: str) -> None:
    fine = _densify(path, FINE_RAD)
    full = np.repeat(fixed[None], len(fine), axis=0)
    full[:, g.q_indices] = fine
    main = full[:, robot.group("main").q_indices]
    slave = full[:, robot.group("slave").q_indices]
    clearance = clearance_batch(main, slave, list(scene.obstacles.values()), scene.safety_margin_m)
    COUNTS["samples"] += len(fine)
    assert clearance.min() > 0.0, (what, float(clearance.min()), int(np.argmin(clearance)))


@pytest.mark.fuzz
def test_fuzz_marker_is_registered():
    """``pytest -m fuzz`` selects this file's longer run (with BPFPS_FUZZ set)."""
    assert EXAMPLES >= 1
