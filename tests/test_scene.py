"""The collision scene: distances against analytic geometry, certified segments, Table 5."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest
from dh_reference import dh_frames, point_segment, segment_segment, translation

from bpfps.scene import Scene, interpolate_at

RADII = {2: 0.05, 3: 0.05, 4: 0.05}


def capsule_segments(q_main, q_slave):
    """World segments of every link capsule, from the independent DH product."""
    segments = {}
    for arm, q, y, mirror in (("main", q_main, 0.5, False), ("slave", q_slave, -0.5, True)):
        frames = dh_frames(q, translation(0, y, 0), mirror)
        for link in (2, 3, 4):
            segments[f"{arm}_link{link}_0"] = (
                frames[link - 1][:3, 3],
                frames[link][:3, 3],
                RADII[link],
            )
    return segments


def test_scene_capsule_capsule_distances_equal_segment_segment_distances(dual_arm):
    scene = Scene(dual_arm)
    checker = scene.checker("both")
    rng = np.random.default_rng(5)
    group = dual_arm.group("both")
    compared = 0
    for _ in range(60):
        q = rng.uniform(group.lower, group.upper)
        distances = checker.pair_distances(q)
        segments = capsule_segments(q[:6], q[6:])
        for (name_a, name_b), got in distances.items():
            if name_a in segments and name_b in segments:
                a0, a1, ra = segments[name_a]
                b0, b1, rb = segments[name_b]
                expected = segment_segment(a0, a1, b0, b1) - ra - rb
                if expected > 0:  # penetration depth is not a segment distance
                    assert got == pytest.approx(expected, abs=1e-6), (name_a, name_b)
                    compared += 1
    assert compared > 300


def test_scene_capsule_sphere_distances_equal_point_segment_distances(dual_arm):
    scene = Scene(dual_arm)
    rng = np.random.default_rng(6)
    centres = rng.uniform([-0.6, -0.6, -0.4], [0.6, 0.6, 0.6], size=(5, 3))
    for i, c in enumerate(centres):
        scene.add_sphere(f"ball{i}", c, 0.04 + 0.02 * i)
    checker = scene.checker("both")
    group = dual_arm.group("both")
    compared = 0
    for _ in range(60):
        q = rng.uniform(group.lower, group.upper)
        distances = checker.pair_distances(q)
        segments = capsule_segments(q[:6], q[6:])
        for (name_a, name_b), got in distances.items():
            if name_a in segments and name_b.startswith("ball"):
                i = int(name_b[4:])
                a0, a1, ra = segments[name_a]
                expected = point_segment(centres[i], a0, a1) - ra - (0.04 + 0.02 * i)
                if expected > 0:
                    assert got == pytest.approx(expected, abs=1e-6)
                    compared += 1
    assert compared > 500


def _near_obstacle_segments(checker, rng, n, length_range):
    group = checker.group
    segments = []
    while len(segments) < n:
        a = rng.uniform(group.lower, group.upper)
        if not checker.is_valid(a) or checker.clearances(a)[0] > 0.03:
            continue
        direction = rng.normal(size=a.size)
        b = a + rng.uniform(*length_range) * direction / np.linalg.norm(direction)
        segments.append((a, np.clip(b, group.lower, group.upper)))
    return segments


@pytest.mark.parametrize("backend", ["kernel", "coal"])
@pytest.mark.parametrize("group", ["main", "both"])
def test_certified_segment_is_free_under_an_independent_fine_check(group, backend):
    """Near spheres, rotated boxes and capsules: every certified segment is free when sampled
    every 3 mrad with the test's own kinematics and Coal shapes (no bpfps code)."""
    from dh_reference import clearance_of

    from bpfps.scenario import load_scenario

    scenario = load_scenario("paper-table5")
    scene = scenario.scene
    scene.add_box("box", [0.35, 0.3, -0.2], [0.3, 0.1, 0.2], pin.rpy.rpyToMatrix(0.4, 0.2, 0.3))
    scene.add_capsule("rod", [-0.3, 0.7, 0.3], [0.1, 0.9, 0.5], 0.04)
    scene.add_box("slab", [0.1, -0.5, -0.45], [0.6, 0.5, 0.05])
    fixed = scenario.full_configuration("start")
    checker = scene.checker(group, fixed=fixed, backend=backend)
    obstacles = list(scene.obstacles.values())
    rng = np.random.default_rng(7)
    accepted = refused = 0
    for a, b in _near_obstacle_segments(checker, rng, 40, (0.05, 0.6)):
        certified = checker.certify_segment(a, b)
        if not certified.free:
            refused += 1
            continue
        accepted += 1
        for q in interpolate_at(a, b, 0.003):
            main, slave = (q, fixed[6:]) if group == "main" else (q[:6], q[6:])
            arms = ("main",) if group == "main" else ("main", "slave")
            assert clearance_of(main, slave, obstacles, scene.safety_margin_m, arms) > 0.0
    # the property is only meaningful if both kinds of segment occur
    assert accepted > 8 and refused > 8


def test_certified_segment_in_free_space_needs_at_most_three_queries(table5):
    checker = table5.scene.checker("main", fixed=table5.full_configuration("start"))
    rng = np.random.default_rng(8)
    group = checker.group
    queries = []
    while len(queries) < 30:
        a = rng.uniform(group.lower, group.upper)
        if checker.clearances(a)[0] < 0.10 or not checker.is_valid(a):
            continue
        direction = rng.normal(size=6)
        b = a + 0.1 * direction / np.linalg.norm(direction)
        if not (np.all(b >= group.lower) and np.all(b <= group.upper)):
            continue
        result = checker.certify_segment(a, b)
        assert result.free
        queries.append(result.queries)
    assert np.median(queries) <= 3


def test_paper_table5_starts_and_goals_are_free_and_main_straight_motion_collides(table5):
    start = table5.full_configuration("start")
    for group in ("main", "slave"):
        checker = table5.scene.checker(group, fixed=start)
        assert checker.is_valid(table5.starts[group])
        assert checker.is_valid(table5.goals[group])
    main = table5.scene.checker("main", fixed=start)
    a, b = table5.starts["main"], table5.goals["main"]
    assert not main.sample_segment(a, b, 0.001).free
    assert not main.certify_segment(a, b).free
    closest = main.closest(a)
    assert closest.clearance_m > 0
    # what the SPEC measured: forearm 0.069 m from sphere2 at the start
    distances = main.pair_distances(a)
    assert distances[("main_link4_0", "sphere2")] == pytest.approx(0.069, abs=0.001)


def test_paper_table5_keeps_the_papers_values_recognisable(table5):
    # each resolved value is the paper's value or differs from it by a multiple of 360 deg
    paper = {
        ("main", "start"): [30, 135, 0, 180, 135, 150],
        ("main", "goal"): [135, 130, 15, 180, 150, 45],
        ("slave", "start"): [315, 135, 15, 180, 140, 135],
        ("slave", "goal"): [210, 135, 0, 180, 135, -30],
    }
    for (group, which), values in paper.items():
        q = (table5.starts if which == "start" else table5.goals)[group]
        delta = (np.degrees(q) - np.array(values)) / 360.0
        np.testing.assert_allclose(delta, np.round(delta), atol=1e-9)


def test_scene_obstacles_are_added_and_removed_by_name(dual_arm):
    scene = Scene(dual_arm)
    q = dual_arm.neutral()
    assert scene.is_valid(q)
    data = dual_arm.model.createData()
    pin.framesForwardKinematics(dual_arm.model, data, q)
    elbow = data.oMf[dual_arm.model.getFrameId("main_link4")].translation
    scene.add_sphere("on_elbow", elbow, 0.05)
    scene.add_box("far_box", [3, 3, 3], [0.1, 0.1, 0.1])
    scene.add_capsule("far_capsule", [3, 0, 0], [3, 1, 0], 0.1)
    assert not scene.is_valid(q)
    assert ("main_link4_0", "on_elbow") in scene.pairs
    scene.remove_obstacle("on_elbow")
    assert scene.is_valid(q)
    assert set(scene.obstacles) == {"far_box", "far_capsule"}


def test_scene_safety_margin_makes_near_configurations_invalid(table5, dual_arm):
    start = table5.full_configuration("start")
    q = table5.starts["main"]
    tight = Scene(table5.robot, safety_margin_m=0.0)
    for name, obstacle in table5.scene.obstacles.items():
        tight.add_obstacle(name, obstacle)
    wide = Scene(table5.robot, safety_margin_m=0.06)
    for name, obstacle in table5.scene.obstacles.items():
        wide.add_obstacle(name, obstacle)
    assert tight.checker("main", fixed=start).is_valid(q)
    # the closest pair (upper arm-forearm, 0.051 m) is inside a 0.06 m margin
    assert not wide.checker("main", fixed=start).is_valid(q)


def test_group_checker_with_fixed_arm_in_collision_rejects_every_configuration(dual_arm):
    scene = Scene(dual_arm)
    q = dual_arm.neutral()
    data = dual_arm.model.createData()
    pin.framesForwardKinematics(dual_arm.model, data, q)
    scene.add_sphere(
        "on_slave", data.oMf[dual_arm.model.getFrameId("slave_link4")].translation, 0.05
    )
    checker = scene.checker("main", fixed=q)
    assert not checker.fixed_valid
    assert not checker.is_valid(q[:6])
    assert checker.clearance(q[:6]) < 0


def test_repulsion_direction_increases_clearance(table5):
    from bpfps.field import WitnessRepulsion

    checker = table5.scene.checker("main", fixed=table5.full_configuration("start"))
    field = WitnessRepulsion(checker)
    rng = np.random.default_rng(9)
    group = checker.group
    improved = tried = 0
    while tried < 40:
        q = rng.uniform(group.lower, group.upper)
        external, internal = checker.clearances(q)
        if not (0.0 < external < 0.05 and external < internal):
            continue
        tried += 1
        step = q + 1e-3 * field.repulsion(q)
        improved += checker.clearances(step)[0] > external
    assert improved >= 38


@pytest.mark.parametrize("group", ["main", "both"])
def test_motion_bounds_cover_every_pairs_distance_change_along_random_segments(table5, group):
    """|d(t) − d(0)| ≤ rate·t for every pair: what the certificate relies on, measured."""
    checker = table5.scene.checker(group, fixed=table5.full_configuration("start"))
    lower, upper = checker.group.lower, checker.group.upper
    rng = np.random.default_rng(11)
    internal = {
        name
        for name, inside in zip(checker.pairs.names, checker.pairs.internal, strict=True)
        if inside
    }
    worst = 0.0
    for _ in range(40):
        a = rng.uniform(lower, upper)
        b = np.clip(a + rng.normal(scale=0.6, size=a.size), lower, upper)
        delta = np.abs(b - a)
        rate_ext, rate_int = float(checker.reach @ delta), float(checker.internal_reach @ delta)
        d0 = checker.pair_distances(a)
        for t in np.linspace(0.05, 1.0, 20):
            for pair, distance in checker.pair_distances(a + t * (b - a)).items():
                rate = rate_int if pair in internal else rate_ext
                change = abs(distance - d0[pair])
                assert change <= rate * t + 1e-9, (pair, change, rate * t)
                worst = max(worst, change / (rate * t))
    assert worst > 0.2  # the bound is not vacuous: some pair's distance comes near it


def test_interpolate_at_ends_exactly_and_stays_in_the_box_of_its_ends():
    from bpfps.scene import interpolate_at

    a = np.array([0.1, np.pi, -0.3])
    b = np.array([0.7, np.nextafter(np.pi, 0.0), 2.9])  # a joint sitting at a limit
    points = list(interpolate_at(a, b, 0.01))
    assert points[0] is a and points[-1] is b
    low, high = np.minimum(a, b), np.maximum(a, b)
    assert all(np.all(p >= low) and np.all(p <= high) for p in points)
    steps = np.linalg.norm(np.diff(np.array(points), axis=0), axis=1)
    assert steps.max() <= 0.01 + 1e-12


def test_range_check_accepts_the_bounds_exactly_and_rejects_one_ulp_beyond(dual_arm):
    from bpfps.collision.validators import range_check as _range_check

    group = dual_arm.group("both")
    in_range = _range_check(group.lower, group.upper)
    assert in_range(group.lower.copy()) and in_range(group.upper.copy())
    for i in range(group.size):
        for bound, direction in ((group.lower, -np.inf), (group.upper, np.inf)):
            q = (group.lower + group.upper) / 2
            q[i] = np.nextafter(bound[i], direction)
            assert not in_range(q), (i, q[i])
    q = (group.lower + group.upper) / 2
    q[3] = np.nan
    assert not in_range(q)


def test_a_scene_of_many_obstacles_lists_its_pairs_in_order_and_culls_as_each_pair_would():
    """A scene's pairs come from one collision map (Pinocchio's addCollisionPair made a
    thousand obstacles take seconds): ``pair_bodies`` is ``collisionPairs`` in order, every
    robot body meets every obstacle once, an object in hand keeps its allowed links out, and
    the checker's culling (vectorised) is each moving–fixed pair's own ball bound."""
    from bpfps.collision.pairs import CULL_DISTANCE_M, ball_lower_bound, classify_pairs
    from bpfps.scenario import load_scenario

    scenario = load_scenario("panda-spheres-bin")
    scene, group = scenario.scene, scenario.group
    rng = np.random.default_rng(5)
    for i in range(120):  # near and far, boxes and spheres
        centre = rng.uniform([-1.6, -1.6, -0.2], [1.6, 1.6, 1.6])
        if i % 2:
            scene.add_sphere(f"pebble{i}", centre, rng.uniform(0.01, 0.05))
        else:
            scene.add_box(f"chip{i}", centre, rng.uniform(0.01, 0.08, 3))
    from bpfps.scene import Sphere

    scene.attach("held", Sphere(np.zeros(3), 0.03), "panda_hand", allowed=("panda_hand",))
    gm = scene.geometry_model
    listed = np.array([(p.first, p.second) for p in gm.collisionPairs], dtype=np.int64)
    assert np.array_equal(listed, scene.pair_bodies)
    assert (listed[:, 0] < listed[:, 1]).all()
    n_robot = scene.robot.collision_model.ngeoms
    held = n_robot  # the object in hand: the first body after the robot's
    obstacle_pairs = listed[listed[:, 1] > held]
    assert len(obstacle_pairs) == (n_robot + 1) * (gm.ngeoms - n_robot - 1)
    assert len({tuple(p) for p in obstacle_pairs.tolist()}) == len(obstacle_pairs)
    own = {(p.first, p.second) for p in scene.robot.collision_model.collisionPairs}
    assert own == {tuple(p) for p in listed[listed[:, 1] < n_robot].tolist()}
    model = scene.robot.model
    links = [model.frames[g.parentFrame].name for g in gm.geometryObjects]
    with_held = listed[listed[:, 1] == held, 0]
    assert set(with_held.tolist()) == {i for i in range(n_robot) if links[i] != "panda_hand"}

    fixed = scenario.endpoints(group, 0)[2]
    checker = scene.checker(group, fixed=fixed)
    model, reduced = checker.model, checker.geometry_model
    classified = classify_pairs(model, reduced, scene.safety_margin_m, scene.pair_bodies)
    read = classify_pairs(model, reduced, scene.safety_margin_m)  # the pairs read from Pinocchio
    assert classified.names == read.names and classified.culled == read.culled
    objects = reduced.geometryObjects
    names = [g.name for g in objects]
    expected, least = [], np.inf
    for a, b in listed.tolist():
        if (objects[a].parentJoint == 0) == (objects[b].parentJoint == 0):
            continue  # fixed–fixed or moving–moving: never culled
        bound = ball_lower_bound(model, objects[a], objects[b]) - scene.safety_margin_m
        if bound > CULL_DISTANCE_M:
            expected.append((names[a], names[b]))
            least = min(least, bound)
    assert len(expected) > 1000
    assert list(classified.culled) == expected
    assert classified.culled_clearance_m == pytest.approx(least, abs=1e-9)
    assert checker.culled_pairs == expected
