"""Robots other than our own: example-robot-data's Panda, UR5 and Baxter load with their
meshes, plan, and keep the certificate sound (checked by Coal collision at a fine step,
on the full model with every pair, independent of the certificate's code path)."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from bpfps.errors import JointLimitError, ModelFileError, UnknownNameError
from bpfps.jointspace import flange_path_length
from bpfps.model import example_robot_files, load_example_robot, load_robot
from bpfps.scenario import load_scenario
from bpfps.scene import Scene


@pytest.fixture(scope="module")
def panda():
    return load_example_robot("panda", convex=True)


@pytest.fixture(scope="module")
def ur5():
    return load_example_robot("ur5", convex=True)


@pytest.fixture(scope="module")
def baxter():
    return load_example_robot(
        "baxter",
        convex=True,
        locked={"head_pan": 0.0},
        groups={
            "left_arm": [f"left_{j}" for j in ("s0", "s1", "e0", "e1", "w0", "w1", "w2")],
            "right_arm": [f"right_{j}" for j in ("s0", "s1", "e0", "e1", "w0", "w1", "w2")],
        },
    )


def test_panda_loads_with_meshes_its_fingers_locked_and_its_srdf_groups(panda):
    assert panda.model.nq == 7
    assert set(panda.locked) == {"panda_finger_joint1", "panda_finger_joint2"}
    assert panda.group("arm").joints == tuple(f"panda_joint{i}" for i in range(1, 8))
    assert "hand" not in panda.groups  # only locked joints: not plannable
    assert panda.tip_frames("arm") == [("panda", "panda_hand_tcp")]
    # the SRDF's disabled pairs are gone, so the SRDF's default state is self-collision free
    q = panda.named_configurations["default"]
    scene = Scene(panda)
    assert scene.checker("arm").is_valid(q)


def test_meshes_load_as_meshes_without_convex_and_as_hulls_with_it():
    import coal

    mesh = load_example_robot("ur5")
    hull = load_example_robot("ur5", convex=True)
    kinds = {type(g.geometry).__name__ for g in mesh.collision_model.geometryObjects}
    assert any("BVH" in k for k in kinds)
    assert all(
        not isinstance(g.geometry, coal.BVHModelBase) for g in hull.collision_model.geometryObjects
    )
    # a hull contains its mesh: distances to it are never larger
    q = np.array([0.0, -np.pi / 2, np.pi / 2, -np.pi / 2, -np.pi / 2, 0.0])
    scene_m, scene_h = Scene(mesh), Scene(hull)
    scene_m.add_sphere("ball", [0.4, 0.2, 0.3], 0.05)
    scene_h.add_sphere("ball", [0.4, 0.2, 0.3], 0.05)
    assert scene_h.checker("all").clearance(q) <= scene_m.checker("all").clearance(q) + 1e-5


def test_locking_validates_names_and_values():
    with pytest.raises(UnknownNameError):
        load_example_robot("panda", locked={"panda_joint9": 0.0})
    with pytest.raises(JointLimitError):
        load_example_robot("panda", locked={"panda_finger_joint1": 0.5})
    with pytest.raises(UnknownNameError):
        example_robot_files("no-such-robot")


def test_a_missing_mesh_is_a_clear_error(tmp_path):
    urdf, _ = example_robot_files("ur5")
    text = urdf.read_text().replace("package://example-robot-data/", "package://nowhere/")
    path = tmp_path / "ur5.urdf"
    path.write_text(text)
    with pytest.raises(ModelFileError) as info:
        load_robot(path)
    assert "could not be found" in info.value.reason and "package_dirs" in info.value.reason


def test_baxter_has_two_arms_and_a_14_dof_group(baxter):
    both = baxter.group("all")
    assert both.size == 14 and set(both.arms) == {"left", "right"}
    assert [arm for arm, _ in baxter.tip_frames("all")] == ["left", "right"]
    assert baxter.group("left_arm").size == 7


def _certificate_is_sound(
    scene, group, fixed, rng, segments, lengths=(0.1, 0.6), backend="auto"
) -> int:
    """Certified segments (``lengths`` rad long, from valid states) re-checked by Coal
    collision every 0.002 rad on the full model; returns how many were refused."""
    from bpfps.recheck import PathRecheck

    checker = scene.checker(group, fixed=fixed, backend=backend)
    g = scene.robot.group(group)
    recheck = PathRecheck(scene, group, fixed)
    certified = refused = 0
    tries = 0
    while certified < segments and tries < 50 * segments:
        tries += 1
        a = rng.uniform(g.lower, g.upper)
        if not checker.is_valid(a):
            continue
        d = rng.normal(size=g.size)
        b = np.clip(a + rng.uniform(*lengths) * d / np.linalg.norm(d), g.lower, g.upper)
        if checker.certify_segment(a, b).free:
            certified += 1
            assert recheck.path(np.stack([a, b]), 0.002).free, (a, b)
        else:
            refused += 1
    assert certified == segments
    return refused


@pytest.mark.parametrize(
    "robot_name, group",
    [("panda", "arm"), ("ur5", "all"), ("baxter", "all"), ("baxter", "left_arm")],
)
def test_certified_segments_are_free_on_other_robots(robot_name, group, request):
    robot = request.getfixturevalue(robot_name)
    scene = Scene(robot, safety_margin_m=0.005)
    if robot_name == "baxter":
        scene.add_box("table", [0.9, 0.0, -0.25], [0.6, 1.4, 0.05])
    else:
        scene.add_box("table", [0.6, 0.0, -0.03], [0.7, 1.2, 0.05])
        scene.add_sphere("ball", [0.45, 0.25, 0.25], 0.08)
    fixed = pin.neutral(robot.model)
    fixed = np.clip(fixed, robot.model.lowerPositionLimit, robot.model.upperPositionLimit)
    _certificate_is_sound(scene, group, fixed, np.random.default_rng(7), 12)


@pytest.mark.parametrize(
    "name", ["panda-shelf", "panda-window", "ur5-crates", "ur5-crates-capsules", "baxter-shelf"]
)
def test_scenarios_of_other_robots_load_with_valid_ends(name):
    scenario = load_scenario(name)
    start, goal, fixed = scenario.endpoints(scenario.group)
    checker = scenario.scene.checker(scenario.group, fixed=fixed)
    # hulls: the kernel does not cover them (Coal, with the kernel's bounds); capsules: it does
    expected = "kernel" if scenario.scene.robot.capsules else "coal-bounded"
    assert checker.backend_name == expected
    assert checker.is_valid(start) and checker.is_valid(goal)
    assert not checker.certify_segment(start, goal).free  # a planner is needed


@pytest.mark.parametrize("name", ["panda-shelf", "ur5-crates"])
def test_other_robots_plan_with_the_defaults_and_pass_the_recheck(name):
    from bpfps.jointspace import RECHECK_RESOLUTION_RAD, plan_arm

    scenario = load_scenario(name)
    start, goal, fixed = scenario.endpoints(scenario.group)
    arm = plan_arm(
        scenario.scene,
        scenario.group,
        start,
        goal,
        rng=2,
        fixed=fixed,
        recheck_resolution=RECHECK_RESOLUTION_RAD,
    )
    assert arm.result.success and arm.recheck.free
    assert np.allclose(arm.result.path[0], start) and np.allclose(arm.result.path[-1], goal)
    assert arm.flange_length_m > 0


@pytest.mark.parametrize("seed", [4, 7, 8])
def test_lazy_bpfps_threads_the_panda_through_a_window(seed):
    """A narrow passage for a mesh robot (lazy checking): the defaults solve it and the path
    passes the independent re-check. All of seeds 0-9 solve within 2 s (median 0.9 s, 19-52
    thousand iterations, 2026-12-24 with balanced trees; within 10 s before); these three
    take 19-23 thousand, so a slow machine stays far from the 30 s cap and the outcome
    depends on the seed alone."""
    from bpfps.jointspace import RECHECK_RESOLUTION_RAD, default_options, plan_arm

    scenario = load_scenario("panda-window")
    start, goal, fixed = scenario.endpoints(scenario.group)
    arm = plan_arm(
        scenario.scene,
        scenario.group,
        start,
        goal,
        default_options(max_time_s=30.0),
        rng=seed,
        fixed=fixed,
        recheck_resolution=RECHECK_RESOLUTION_RAD,
    )
    assert arm.result.success and arm.recheck.free
    assert arm.result.iterations < 30_000


def test_a_robot_without_an_srdf_disable_list_gets_moveits_rules_and_plans():
    """so100 has no SRDF: its hulls overlap at every joint, so with every pair checked
    (``self_collisions="srdf"``) almost no state is valid; the default ("auto") drops the
    adjacent pairs (the base on the universe too) and those in collision at the reference,
    keeps the others, and plans pass the independent re-check."""
    from bpfps.errors import OptionError
    from bpfps.model import default_disabled_pairs

    strict = load_example_robot("so100", convex=True, self_collisions="srdf")
    robot = load_example_robot("so100", convex=True)
    assert strict.disabled_pairs == {}
    assert robot.disabled_pairs[("base_0", "shoulder_0")] == "adjacent"
    assert set(robot.disabled_pairs.values()) <= {"adjacent", "default", "always"}
    kept = len(robot.collision_model.collisionPairs)
    assert kept + len(robot.disabled_pairs) == len(strict.collision_model.collisionPairs)
    assert kept > 0  # non-adjacent pairs are still checked
    rng = np.random.default_rng(0)

    def valid_share(r):
        checker = Scene(r, safety_margin_m=0.005).checker("all")
        g = checker.group
        return np.mean([checker.is_valid(rng.uniform(g.lower, g.upper)) for _ in range(200)])

    assert valid_share(strict) < 0.05
    assert valid_share(robot) > 0.5
    scene = Scene(robot, safety_margin_m=0.005)
    scene.add_box("box", [0.2, 0.0, 0.1], [0.05, 0.3, 0.05])
    checker = scene.checker("all")
    g = checker.group
    states = [q for q in rng.uniform(g.lower, g.upper, (400, g.size)) if checker.is_valid(q)]
    for arm in _plans_between(scene, "all", states, 3):
        assert arm.result.success and arm.recheck.free
    # seeded: the same pairs every time
    model, collision = strict.model, strict.collision_model
    reference = np.zeros(model.nq)
    assert default_disabled_pairs(model, collision, reference) == default_disabled_pairs(
        model, collision, reference
    )
    with pytest.raises(OptionError, match="self_collisions"):
        load_example_robot("so100", self_collisions="none")


def test_an_srdf_without_disable_entries_gets_the_rules_too():
    """z1's SRDF has groups but no ``<disable_collisions>``: its gripper overlaps its wrist."""
    robot = load_example_robot("z1", convex=True)
    assert robot.disabled_pairs[("gripperStator_0", "gripperMover_0")] == "adjacent"
    assert load_example_robot("panda", convex=True).disabled_pairs == {}  # its SRDF's list


def test_continuous_joints_are_planned_within_their_range_and_can_be_locked(tmp_path):
    """kinova's three continuous joints load as revolute ones within ±π (its SRDF, which
    names joint 5 twice, gives a 6-joint group); plans pass the re-check; a continuous
    joint locks by value; a relative mesh path still resolves from the edited text."""
    from bpfps.errors import OptionError
    from bpfps.jointspace import RECHECK_RESOLUTION_RAD, plan_arm

    robot = load_example_robot("kinova", convex=True)
    assert len(robot.continuous_joints) == 3
    group = robot.group("end_effector")
    assert group.size == 6
    lower = dict(zip(group.joints, group.lower, strict=True))
    upper = dict(zip(group.joints, group.upper, strict=True))
    for joint in robot.continuous_joints:
        assert lower[joint] == -np.pi and upper[joint] == np.pi
    assert len(robot.visual_model.geometryObjects) > 0
    scene = Scene(robot, safety_margin_m=0.005)
    checker = scene.checker("end_effector")
    rng = np.random.default_rng(1)
    states = [q for q in rng.uniform(group.lower, group.upper, (300, 6)) if checker.is_valid(q)]
    arm = plan_arm(
        scene,
        "end_effector",
        states[0],
        states[1],
        rng=0,
        recheck_resolution=RECHECK_RESOLUTION_RAD,
    )
    assert arm.result.success and arm.recheck.free
    locked = load_example_robot("kinova", locked={robot.continuous_joints[0]: 1.0})
    assert locked.model.nq == 5
    narrow = load_example_robot("kinova", continuous_range=(-1.0, 2.0))
    g = narrow.group("all")
    bounds = {j: (lo, hi) for j, lo, hi in zip(g.joints, g.lower, g.upper, strict=True)}
    assert {bounds[j] for j in narrow.continuous_joints} == {(-1.0, 2.0)}
    for bad in ((1.0, -1.0), (0.0, float("inf")), "wide"):
        with pytest.raises(OptionError, match="continuous_range"):
            load_example_robot("kinova", continuous_range=bad)
    # a URDF of our own: a continuous joint and a mesh given by a relative path
    (tmp_path / "meshes").mkdir()
    (tmp_path / "meshes" / "box.stl").write_text(
        "solid b\nfacet normal 0 0 1\nouter loop\nvertex 0 0 0\nvertex 0.1 0 0\n"
        "vertex 0 0.1 0\nendloop\nendfacet\nendsolid b\n"
    )
    (tmp_path / "r.urdf").write_text(
        "<robot name='r'><link name='a'/><link name='b'><collision><geometry>"
        "<mesh filename='meshes/box.stl'/></geometry></collision></link>"
        "<joint name='j' type='continuous'><parent link='a'/><child link='b'/>"
        "<axis xyz='0 0 1'/></joint></robot>"
    )
    own = load_robot(tmp_path / "r.urdf")
    assert own.continuous_joints == ("j",) and len(own.collision_model.geometryObjects) == 1


def test_a_scenario_robot_section_is_validated(tmp_path):

    bad = {
        'example = "panda"\nconvex = "yes"': "convex",
        'example = "panda"\nconvex = true\ncapsules = true': "exclude",
        'example = "panda"\nurdf = "x.urdf"': "one of",
        'generated = "dual_puma560"\nconvex = true': "apply to",
        'example = "panda"\nlocked = { panda_joint1 = "a" }': "locked",
        'example = "panda"\ncolour = "red"': "unknown keys",
        'example = "panda"\nself_collisions = "none"': "self_collisions",
    }
    for k, (section, fragment) in enumerate(bad.items()):
        path = tmp_path / f"s{k}.toml"
        path.write_text(f'name = "s"\n[robot]\n{section}\n')
        with pytest.raises(ModelFileError) as info:
            load_scenario(path)
        assert fragment in info.value.reason, (section, info.value.reason)
    path = tmp_path / "group.toml"
    path.write_text('name = "s"\n[robot]\nexample = "panda"\ngroup = "legs"\n')
    with pytest.raises(UnknownNameError):
        load_scenario(path)


@pytest.mark.parametrize("name", ["panda-shelf", "ur5-crates"])
@pytest.mark.parametrize("which", ["coal", "bounded"])
def test_coal_state_checks_agree_with_distances_and_long_certified_motions_are_free(name, which):
    """The Coal back-ends answer states with a collision call (the margin as Coal's security
    margin; "bounded": the kernel's bounding bodies first) and certify with one class per
    reach row: both against plain distances and an independent fine re-check, on the long
    motions (up to 3 rad) the planners ask for."""

    scenario = load_scenario(name)
    group = scenario.group
    _start, _goal, fixed = scenario.endpoints(group)
    checker = scenario.scene.checker(group, fixed=fixed, backend=which)
    backend = checker.backend
    assert backend.name == {"coal": "coal", "bounded": "coal-bounded"}[which]
    assert backend.n_classes > 2
    g = scenario.scene.robot.group(group)
    rng = np.random.default_rng(11)
    agree = 0
    for _ in range(300):
        q = checker.full(rng.uniform(g.lower, g.upper))
        k, data = backend.all_distances(q)
        clearance = data.distanceResults[k].min_distance - backend.margin
        if abs(clearance) > 1e-6:
            assert backend.is_collision_free(q) == (clearance > 0.0), clearance
            agree += 1
    assert agree > 250
    refused = _certificate_is_sound(
        scenario.scene, group, fixed, rng, 10, lengths=(0.5, 3.0), backend=which
    )
    assert refused > 0  # the scene is close enough to the arm to refuse some motions


@pytest.mark.parametrize("name", ["panda-shelf", "ur5-crates"])
def test_bounded_coal_answers_states_as_coal_does_and_its_bounds_are_lower_bounds(name):
    """Bounded Coal: every state's validity is Coal's; every pair's bounding clearance is
    at most its Coal clearance where the bodies are apart; the exact path gives Coal's."""
    scenario = load_scenario(name)
    group = scenario.group
    start, goal, fixed = scenario.endpoints(group)
    checker = scenario.scene.checker(group, fixed=fixed)
    bounded = checker.backend
    coal = scenario.scene.checker(group, fixed=fixed, backend="coal").backend
    assert bounded.name == "coal-bounded" and coal.name == "coal"
    g = scenario.scene.robot.group(group)
    rng = np.random.default_rng(5)
    states = [checker.full(rng.uniform(g.lower, g.upper)).copy() for _ in range(150)]
    states += [checker.full(start + t * (goal - start)).copy() for t in np.linspace(0, 1, 50)]
    rows = np.arange(bounded.pairs.size)
    from bpfps.collision import kernel_bounded

    near = inner_contacts = face_exact = 0
    for q in states:
        assert bounded.is_collision_free(q) == coal.is_collision_free(q)
        lower = bounded.bounding_clearances(q).copy()
        exact = bounded.exact_distances(q, rows) - bounded.margin
        _, data = coal.all_distances(q)
        reference = np.array(
            [data.distanceResults[k].min_distance for k in bounded.pairs.indices.tolist()]
        )
        # Coal's GJK stops within its tolerance: 1e-6 m
        assert np.allclose(exact, reference - bounded.margin, atol=1e-6)
        apart = exact > 0.0
        assert np.all(lower[apart] <= exact[apart] + 1e-6)
        # inner bodies: within the margin only where the real ones are, farther elsewhere
        inner = bounded.inner_clearances(q).copy()
        assert np.all(exact[inner <= 0.0] <= 1e-6)
        assert np.all(inner[apart] >= exact[apart] - 1e-6)
        inner_contacts += int((inner <= 0.0).sum())
        # a hull against a box: the box-frame bound is a lower bound, exact where flagged
        bounded.bounding_clearances(q)  # the joint placements at q
        points, span, face = bounded.hulls
        for p in np.flatnonzero(face):
            gap, is_exact = kernel_bounded._face_gap(
                bounded.bd, bounded.geo.pr, bounded._rot, bounded._pos, points, span, face, p
            )
            if exact[p] > 0.0:
                assert gap - bounded.margin <= exact[p] + 1e-9
                if is_exact:
                    # Coal stops within its GJK tolerance (relative for far pairs)
                    assert gap - bounded.margin == pytest.approx(exact[p], rel=1e-5, abs=1e-6)
                    face_exact += 1
        near += int((lower < bounded.exact_below).sum())
        # with a stop: the same distances, up to and including the first at or below it
        stop = 0.01
        prefix = bounded.exact_distances(q, rows, stop) - bounded.margin
        first = np.flatnonzero(exact <= stop)
        assert len(prefix) == (first[0] + 1 if first.size else len(rows))
        assert np.array_equal(prefix, exact[: len(prefix)])
    # a distance depends on the configuration alone, not on the queries made before it
    again = [bounded.exact_distances(q, rows) for q in states[::-1]][::-1]
    first_pass = [bounded.exact_distances(q, rows) for q in states]
    assert all(np.array_equal(x, y) for x, y in zip(first_pass, again, strict=True))
    assert 0 < near < 0.5 * len(states) * len(rows)  # most pairs need no Coal call
    assert inner_contacts > 0  # some contacts are proven without Coal
    assert face_exact > 0  # and some distances are found without it


@pytest.mark.parametrize("name", ["panda-shelf", "ur5-crates"])
def test_inner_bodies_change_the_cost_of_bounded_checks_not_their_answers(name):
    """With and without inner bodies, the bounded back-end certifies and advances the
    same motions with the same number of queries (inner bodies only end a query early
    where Coal would refuse), and its state checks agree. Without the hull bounds too
    (every near pair on Coal), it certifies the same motions."""
    from bpfps.collision.backends import BoundedCoalBackend
    from bpfps.collision.bounds import bounding_geometry, hull_points

    scenario = load_scenario(name)
    group = scenario.group
    start, goal, fixed = scenario.endpoints(group)
    checker = scenario.scene.checker(group, fixed=fixed)
    fast = checker.backend
    bounds = bounding_geometry(checker.geometry_model)
    args = (checker.model, checker.geometry_model, checker.pairs, checker.margin, bounds)
    plain = BoundedCoalBackend(*args, hulls=hull_points(checker.geometry_model))
    coal_only = BoundedCoalBackend(*args)
    assert np.all(np.isinf(plain.inner_clearances(checker.full(start))))
    assert fast.hulls[2].any() and not coal_only.hulls[2].any()
    g = scenario.scene.robot.group(group)
    rng = np.random.default_rng(11)
    answers = {"free": 0, "refused": 0}
    for _ in range(120):
        a = checker.full(start + rng.uniform(0.0, 1.0) * (goal - start)).copy()
        b = checker.full(rng.uniform(g.lower, g.upper)).copy()
        assert fast.is_collision_free(b) == plain.is_collision_free(b)
        certified = fast.certify(a, b, 1e-4, 500, 4)
        assert certified == plain.certify(a, b, 1e-4, 500, 4)
        answers["free" if certified[0] else "refused"] += 1
        assert certified[0] == coal_only.certify(a, b, 1e-4, 500, 4)[0]
        assert fast.is_collision_free(b) == coal_only.is_collision_free(b)
        assert fast.advance(a, b, 1e-4, 500, 4, 8, 0.02) == plain.advance(
            a, b, 1e-4, 500, 4, 8, 0.02
        )
    assert answers["free"] > 0 and answers["refused"] > 0


def test_inscribed_capsules_lie_inside_their_hulls():
    import coal
    from scipy.spatial import ConvexHull

    from bpfps.collision.bounds import inner_geometry, inscribed_capsule

    rng = np.random.default_rng(4)
    for _ in range(20):
        scale = rng.uniform(0.01, 0.3, size=3)
        points = rng.normal(size=(rng.integers(8, 400), 3)) * scale + rng.normal(size=3)
        hull = ConvexHull(points)
        radius, half, placement = inscribed_capsule(points)
        # points on the capsule's surface: both end balls and the side
        u = rng.normal(size=(2000, 3))
        u /= np.linalg.norm(u, axis=1)[:, None]
        along = rng.uniform(-half, half, size=2000)
        surface = placement.translation + np.outer(along, placement.rotation[:, 2]) + radius * u
        assert np.max(surface @ hull.equations[:, :3].T + hull.equations[:, 3]) <= 0.0
        # at least as big as the ball about the points' centroid that fits the hull
        centroid = points[hull.vertices].mean(axis=0)
        ball = -np.max(hull.equations[:, :3] @ centroid + hull.equations[:, 3])
        volume = np.pi * radius**2 * 2.0 * half + 4.0 / 3.0 * np.pi * radius**3
        assert volume >= 4.0 / 3.0 * np.pi * (ball - 1e-6) ** 3
    flat = rng.normal(size=(50, 3))
    flat[:, 2] = 0.0
    assert inscribed_capsule(flat) is None
    # computed once a process for the same points; each caller gets its own placement
    again = inscribed_capsule(points)
    assert again[:2] == (radius, half) and np.allclose(again[2].homogeneous, placement.homogeneous)
    again[2].translation = np.zeros(3)
    assert np.allclose(inscribed_capsule(points)[2].homogeneous, placement.homogeneous)
    # solids get inner capsules, triangle meshes (surfaces for Coal) none
    model = pin.GeometryModel()
    for k, shape in enumerate(
        [coal.Box(0.2, 0.1, 0.4), coal.Cylinder(0.05, 0.3), coal.Cone(0.1, 0.2)]
    ):
        model.addGeometryObject(pin.GeometryObject(f"solid{k}", 1, 1, pin.SE3.Identity(), shape))
    mesh = coal.BVHModelOBBRSS()
    mesh.beginModel(1, 3)
    mesh.addTriangle(np.zeros(3), np.array([1.0, 0, 0]), np.array([0, 1.0, 0]))
    mesh.endModel()
    model.addGeometryObject(pin.GeometryObject("mesh", 1, 1, pin.SE3.Identity(), mesh))
    inner, inside = inner_geometry(model)
    assert inside.tolist() == [True, True, True, False]
    box, cylinder = inner.geometryObjects[0].geometry, inner.geometryObjects[1].geometry
    assert isinstance(box, coal.Capsule) and box.radius <= 0.05 + 1e-12
    assert cylinder.radius <= 0.05 and cylinder.halfLength + cylinder.radius <= 0.15 + 1e-9


def test_bounding_capsules_and_boxes_contain_their_points():
    from bpfps.collision.bounds import bounding_box, bounding_capsule

    rng = np.random.default_rng(3)
    for shape in range(20):
        scale = rng.uniform(0.01, 0.3, size=3)
        points = rng.normal(size=(rng.integers(4, 400), 3)) * scale + rng.normal(size=3)
        if shape % 4 == 0:
            points[:, rng.integers(3)] = 0.0  # flat: a plate
        radius, half, placement = bounding_capsule(points)
        local = (points - placement.translation) @ placement.rotation
        along = np.clip(local[:, 2], -half, half)
        gap = np.linalg.norm(local - np.c_[np.zeros((len(local), 2)), along], axis=1)
        assert gap.max() <= radius
        sides, box_at = bounding_box(points)
        inside = np.abs((points - box_at.translation) @ box_at.rotation)
        assert np.all(inside <= sides)
        assert np.isclose(np.linalg.det(box_at.rotation), 1.0)


def test_a_capsule_robot_is_conservative_runs_on_the_kernel_and_its_plans_are_free_for_meshes():
    """UR5 with capsules: every pair at most as far apart as with the real meshes (so a
    plan is free for the meshes too); the kernel covers it; plans of ur5-crates-capsules
    pass an independent fine re-check on the mesh robot (Coal, no culling)."""
    from bpfps.jointspace import plan_arm
    from bpfps.recheck import PathRecheck

    meshes = load_example_robot("ur5")
    capsules = load_example_robot("ur5", capsules=True)
    with pytest.raises(Exception, match="convex"):
        load_example_robot("ur5", capsules=True, convex=True)
    scenario = load_scenario("ur5-crates-capsules")
    assert scenario.scene.robot.capsules
    mesh_scene = Scene(meshes, safety_margin_m=scenario.scene.safety_margin_m)
    capsule_scene = Scene(capsules, safety_margin_m=scenario.scene.safety_margin_m)
    for name, obstacle in scenario.scene.obstacles.items():
        mesh_scene.add_obstacle(name, obstacle)
        capsule_scene.add_obstacle(name, obstacle)
    group = scenario.group
    g = meshes.group(group)
    start, goal, fixed = scenario.endpoints(group)
    mesh_checker = mesh_scene.checker(group, fixed=fixed, backend="coal")
    capsule_checker = capsule_scene.checker(group, fixed=fixed)
    assert capsule_checker.backend_name == "kernel" and mesh_checker.backend_name == "coal"
    rng = np.random.default_rng(4)
    compared = 0
    for _ in range(40):
        q = rng.uniform(g.lower, g.upper)
        real = mesh_checker.pair_distances(q)
        for pair, d in capsule_checker.pair_distances(q).items():
            if pair in real:
                assert d <= real[pair] + 1e-9, (pair, d, real[pair])
                compared += 1
    assert compared > 40 * 30
    recheck = PathRecheck(mesh_scene, group, fixed)
    for seed in range(5):
        arm = plan_arm(scenario.scene, group, start, goal, rng=seed, fixed=fixed)
        assert arm.result.success
        assert recheck.path(arm.result.path, 0.002).free


def test_plan_group_counts_building_the_checkers_as_setup_not_planning():
    """``bpfps plan`` on another robot: the checkers' set-up (pair classes, culling,
    bounding bodies, warm-up) is its own timing, paid once per scene."""
    from bpfps.dualarm import plan_group

    scenario = load_scenario("ur5-crates-capsules")
    group = scenario.group
    start, goal, fixed = scenario.endpoints(group)
    first = plan_group(scenario.scene, group, start, goal, fixed, rng=0)
    t = first.timings_s
    assert first.status.solved and t["setup"] > 0.0
    parts = t["setup"] + t["planning"] + t["parameterization"] + t["validation"]
    assert parts <= t["total"] + 1e-9
    assert first.arms[group].wall_time_s <= t["planning"] + 1e-9
    again = plan_group(scenario.scene, group, start, goal, fixed, rng=0)
    assert again.timings_s["setup"] < 0.1 * t["setup"]  # the scene keeps its checkers
    assert np.array_equal(again.arms[group].path, first.arms[group].path)


@pytest.mark.parametrize("name", ["ur5-crates", "baxter-shelf"])
def test_flange_length_on_bounded_coal_is_compiled_and_agrees_with_pinocchio(name):
    """Bounded Coal carries the kernel's joint tables: one compiled pass gives the flange
    length that Pinocchio's frames give on the densified path (Coal alone)."""
    scenario = load_scenario(name)
    _, _, fixed = scenario.endpoints(scenario.group)
    bounded = scenario.scene.checker(scenario.group, fixed=fixed)
    coal = scenario.scene.checker(scenario.group, fixed=fixed, backend="coal")
    assert bounded.backend_name == "coal-bounded" and coal.backend.jt is None
    g = bounded.group
    path = np.random.default_rng(3).uniform(g.lower, g.upper, size=(4, g.size))
    compiled = flange_path_length(bounded, path)
    assert compiled == pytest.approx(flange_path_length(coal, path), abs=1e-9)
    assert compiled > 0.5


def _cylinder_arm(tmp_path):
    """Two links of cylinders, straight up at zero (the tip's end face at z = 0.7 m)."""

    def link(name, radius, length):
        return (
            f"<link name='{name}'><collision><origin xyz='0 0 {length / 2}'/><geometry>"
            f"<cylinder radius='{radius}' length='{length}'/></geometry></collision></link>"
        )

    def joint(name, parent, child, z, axis):
        return (
            f"<joint name='{name}' type='revolute'><parent link='{parent}'/>"
            f"<child link='{child}'/><origin xyz='0 0 {z}'/><axis xyz='{axis}'/>"
            "<limit lower='-2' upper='2' effort='1' velocity='1'/></joint>"
        )

    (tmp_path / "cyl.urdf").write_text(
        "<robot name='cyl'><link name='base'/>"
        + link("upper", 0.05, 0.4)
        + link("fore", 0.04, 0.3)
        + joint("j1", "base", "upper", 0.0, "0 0 1")
        + joint("j2", "upper", "fore", 0.4, "0 1 0")
        + "</robot>"
    )
    return load_robot(tmp_path / "cyl.urdf")


def test_cylinders_go_to_the_kernel_as_the_capsules_that_contain_them(tmp_path):
    """A robot of cylinders is planned on the kernel, each cylinder checked as the capsule
    around it, and says so: a state free for the cylinders but not for the capsules (an
    obstacle 2 cm above the tip's end face, inside the capsule's cap) is refused, every
    state the kernel accepts is free for Coal's cylinders, and plans pass the re-check."""
    from bpfps.robotcheck import check_robot
    from bpfps.scene import Scene

    robot = _cylinder_arm(tmp_path)
    scene = Scene(robot, safety_margin_m=0.005)
    scene.add_box("lid", [0.0, 0.0, 0.77], [0.1, 0.1, 0.1])  # its bottom face at 0.72 m
    kernel = scene.checker("all")
    coal = scene.checker("all", backend="coal")
    assert kernel.backend_name == "kernel"
    cylinders = {g.name for g in robot.collision_model.geometryObjects}
    assert set(kernel.stand_ins) == cylinders and len(cylinders) == 2
    assert coal.stand_ins == ()
    upright = np.zeros(2)
    assert coal.is_valid(upright) and not kernel.is_valid(upright)
    rng = np.random.default_rng(3)
    states = rng.uniform(kernel.group.lower, kernel.group.upper, (300, 2))
    accepted = [q for q in states if kernel.is_valid(q)]
    assert len(accepted) > 100
    assert all(coal.is_valid(q) for q in accepted)
    # the lid parts the leaning-forward states from the leaning-back ones: plan within one
    forward = [q for q in accepted if q[1] > 0.3]
    for plan in _plans_between(scene, "all", forward, 3):
        assert plan.success and plan.recheck.free
    assert "checked as the capsules that contain them" in check_robot(robot, "all", plans=0).text


def _plans_between(scene, group, states, count):
    """Plans at the defaults between consecutive pairs of ``states``, each re-checked."""
    from bpfps.jointspace import RECHECK_RESOLUTION_RAD, plan_arm

    return [
        plan_arm(
            scene,
            group,
            states[2 * k],
            states[2 * k + 1],
            rng=k,
            recheck_resolution=RECHECK_RESOLUTION_RAD,
        )
        for k in range(count)
    ]


@pytest.mark.parametrize("backend", ["kernel", "bounded", "coal"])
def test_a_scene_with_no_pair_to_check_is_set_up_planned_and_replayed(tmp_path, backend):
    """Two links whose one pair is adjacent (disabled) and no obstacle: nothing can touch.
    Every back-end's checker is made (the kernel's warm-up once raised an IndexError on an
    empty pair list), states are valid at an infinite clearance, and a whole job's replay
    says there is no pair to check instead of indexing the empty list."""
    import bpfps.collision.backends as backends
    from bpfps.dualarm.plan import plan_group
    from bpfps.dualarm.replay import replay

    backends._WARM.pop("kernel", None)  # the kernel's warm-up runs on this checker
    scene = Scene(_cylinder_arm(tmp_path), safety_margin_m=0.005)
    checker = scene.checker("all", backend=backend)
    assert checker.pairs.size == 0
    q = np.array([0.3, -0.4])
    assert checker.is_valid(q) and checker.check_motion(q, -q)
    plan = plan_group(scene, "all", q, -q, rng=0)
    assert plan.success
    assert plan.replay.free and plan.replay.backend == "none"
    assert plan.replay.min_clearance_m == np.inf
    assert "no pair of bodies to check" in plan.replay.summary()
    assert replay(plan.motion).free


def _rail_robot(tmp_path, **options):
    """A two-link arm (capsule, sphere, a box on the forearm) on a 1.8 m linear rail."""
    (tmp_path / "rail.urdf").write_text(
        "<robot name='rail'>"
        "<link name='base'><collision><origin xyz='0 0 -0.05'/><geometry>"
        "<box size='2 0.2 0.1'/></geometry></collision></link>"
        "<link name='cart'><collision><geometry><box size='0.2 0.2 0.1'/></geometry>"
        "</collision></link>"
        "<link name='upper'><collision><origin xyz='0 0 0.25'/><geometry>"
        "<capsule radius='0.05' length='0.4'/></geometry></collision></link>"
        "<link name='fore'><collision><origin xyz='0 0 0.2'/><geometry>"
        "<sphere radius='0.06'/></geometry></collision>"
        "<collision><origin xyz='0 0 0.35'/><geometry><box size='0.08 0.05 0.1'/></geometry>"
        "</collision></link>"
        "<joint name='slide' type='prismatic'><parent link='base'/><child link='cart'/>"
        "<origin xyz='0 0 0.05'/><axis xyz='1 0 0'/>"
        "<limit lower='-0.9' upper='0.9' effort='1' velocity='0.5'/></joint>"
        "<joint name='j1' type='revolute'><parent link='cart'/><child link='upper'/>"
        "<origin xyz='0 0 0.05'/><axis xyz='0 1 0'/>"
        "<limit lower='-2' upper='2' effort='1' velocity='1'/></joint>"
        "<joint name='j2' type='revolute'><parent link='upper'/><child link='fore'/>"
        "<origin xyz='0 0 0.5'/><axis xyz='0 1 0'/>"
        "<limit lower='-2.5' upper='2.5' effort='1' velocity='1'/></joint>"
        "</robot>"
    )
    return load_robot(tmp_path / "rail.urdf", **options)


def test_a_prismatic_joint_named_to_plan_is_planned_in_metres_and_certified_soundly(tmp_path):
    """A rail is locked unless ``plan_prismatic`` names it; then it is a planned joint in
    metres: its range errors say so, the kernel's clearances are Coal's, certified motions
    that slide and turn together are free when Coal re-checks them every 2 mm/mrad, and a
    plan slides the cart under a wall the arm must stoop to pass."""
    from bpfps.jointspace import RECHECK_RESOLUTION_RAD, plan_arm
    from bpfps.recheck import PathRecheck

    assert load_robot(_rail_robot(tmp_path).urdf_path).group("all").joints == ("j1", "j2")
    robot = _rail_robot(tmp_path, plan_prismatic=["slide"])
    group = robot.group("all")
    assert group.joints == ("slide", "j1", "j2") and group.prismatic == (True, False, False)
    assert group.lower[0] == -0.9 and group.upper[0] == 0.9
    with pytest.raises(
        JointLimitError, match=r"value 1\.2 m is outside its range \[-0\.9, 0\.9\] m"
    ):
        group.check(np.array([1.2, 0.0, 0.0]))
    scene = Scene(robot, safety_margin_m=0.005)
    scene.add_box("wall", [0.0, 0.0, 1.0], [0.06, 0.6, 1.1])  # hangs 0.45 m above the rail
    scene.add_sphere("lamp", [0.5, 0.0, 0.75], 0.08)
    kernel = scene.checker("all")
    coal = scene.checker("all", backend="coal")
    assert kernel.backend_name == "kernel"
    rng = np.random.default_rng(11)
    free = 0
    for q in rng.uniform(group.lower, group.upper, (200, 3)):
        exact = coal.clearance(q)
        if exact > 0.0:  # in contact the kernel's boxes say 0, not a depth
            free += 1
            assert kernel.clearance(q) == pytest.approx(exact, abs=1e-9)
        else:
            assert kernel.clearance(q) <= 0.0
    assert free > 60
    fixed = robot.neutral()
    for backend in ("kernel", "coal"):
        _certificate_is_sound(scene, "all", fixed, rng, 25, (0.1, 0.8), backend)
    # slides alone and slides with a turn, close past the lamp
    recheck = PathRecheck(scene, "all", fixed)
    for a, b in [([0.1, 0.0, 0.0], [0.9, 0.0, 0.0]), ([0.2, 0.3, -0.5], [0.85, -0.2, 0.4])]:
        a, b = np.array(a), np.array(b)
        if kernel.check_motion(a, b):
            assert recheck.path(np.stack([a, b]), 0.002).free
    start, goal = np.array([-0.6, 0.2, 0.3]), np.array([0.8, -0.3, 0.5])
    assert kernel.is_valid(start) and kernel.is_valid(goal)
    assert not kernel.check_motion(start, goal)  # the arm must stoop to pass under the wall
    plan = plan_arm(scene, "all", start, goal, rng=0, recheck_resolution=RECHECK_RESOLUTION_RAD)
    assert plan.success and plan.recheck.free
    assert np.ptp(plan.path[:, 0]) >= 1.4  # the cart slid from one side to the other
    # a pose goal beyond the wall: numeric IK moves the rail too, and the job is replayed
    from bpfps.dualarm.plan import plan_group
    from bpfps.ik import PoseTarget, solve_ik

    target = PoseTarget(frame="fore", position=np.array([0.5, 0.0, 0.6]))
    goals = solve_ik(scene, "all", target, start=start, rng=0)
    assert goals and np.abs(goals.errors[0]).max() < 1e-6
    job = plan_group(scene, "all", start, target, rng=0)
    assert job.success and job.replay.free


def test_plan_prismatic_names_only_prismatic_joints_that_are_not_locked(tmp_path):
    from bpfps.errors import OptionError

    _rail_robot(tmp_path)  # writes the file
    path = tmp_path / "rail.urdf"
    with pytest.raises(UnknownNameError, match=r"prismatic joint to plan 'rail'.*slide"):
        load_robot(path, plan_prismatic=["rail"])
    with pytest.raises(ModelFileError, match="'j1', which is JointModelRY, not prismatic"):
        load_robot(path, plan_prismatic=["j1"])
    with pytest.raises(OptionError, match="not locked too"):
        load_robot(path, plan_prismatic=["slide"], locked={"slide": 0.2})
    with pytest.raises(OptionError, match="a list of prismatic joint names"):
        load_robot(path, plan_prismatic="slide")


def test_a_scenario_plans_a_rail_its_entry_in_metres(tmp_path):
    """``[robot] plan_prismatic`` in a scenario file: the rail's entries of start_deg and
    goal_deg are metres, the others degrees, and limits_deg refuses the rail."""
    _rail_robot(tmp_path)
    body = (
        'name = "rail"\n[robot]\nurdf = "rail.urdf"\nplan_prismatic = ["slide"]\n'
        '[[obstacles]]\nname = "wall"\n'
        "box = { centre = [0.0, 0.0, 1.0], size = [0.06, 0.6, 1.1] }\n"
        "[groups.all]\nstart_deg = [-0.6, 10.0, 20.0]\ngoal_deg = [0.6, -10.0, -20.0]\n"
    )
    (tmp_path / "rail.toml").write_text(body)
    scenario = load_scenario(tmp_path / "rail.toml")
    assert scenario.group == "all"
    np.testing.assert_allclose(scenario.starts["all"], [-0.6, np.radians(10), np.radians(20)])
    (tmp_path / "limits.toml").write_text(body + "[limits_deg]\nslide = [-60, 60]\n")
    with pytest.raises(ModelFileError, match="prismatic joint keeps its URDF range"):
        load_scenario(tmp_path / "limits.toml")


def test_bpfps_robot_plans_a_rail_it_is_told_to(tmp_path, capsys):
    from bpfps.cli import main

    _rail_robot(tmp_path)
    path = str(tmp_path / "rail.urdf")
    assert main(["robot", path, "--plans", "0"]) == 0
    assert "2 joints planned, locked {'slide': 0.0}" in capsys.readouterr().out
    assert main(["robot", path, "--plan-prismatic", "slide", "--plans", "2"]) == 0
    out = capsys.readouterr().out
    assert "3 joints planned" in out and "locked" not in out.splitlines()[0]
    assert "2 solved" in out and "0 failing the independent re-check" in out


def test_a_rail_robots_far_obstacles_are_culled_by_the_capsule_its_rail_sweeps(tmp_path):
    """With the rail planned, every body stays inside the capsule its reach ball sweeps
    along the rail: obstacles beyond it are culled, near ones are checked, and no culled
    pair comes closer than its bound at 2,000 random configurations (Coal)."""
    from bpfps.collision.pairs import CULL_DISTANCE_M, ball_lower_bound

    robot = _rail_robot(tmp_path, plan_prismatic=["slide"])
    scene = Scene(robot, safety_margin_m=0.005)
    scene.add_sphere("far_end", [2.6, 0.0, 0.5], 0.1)  # beyond the rail's end and the arm
    scene.add_box("far_side", [0.0, 1.6, 0.5], [0.4, 0.1, 0.4])
    scene.add_sphere("near", [0.95, 0.0, 0.5], 0.05)  # within the arm's reach at x = 0.9
    scene.add_sphere("slid_to", [1.5, 0.0, 0.6], 0.05)  # reached only with the cart slid
    checker = scene.checker("all")
    culled = {frozenset(p) for p in checker.culled_pairs}
    names = {g.name for g in robot.collision_model.geometryObjects if g.parentJoint}
    for body in names:
        assert frozenset((body, "far_end")) in culled
        assert frozenset((body, "far_side")) in culled
        if not body.startswith("cart"):  # the cart stays low on the rail: culled there too
            assert frozenset((body, "near")) not in culled
        if body.startswith("fore"):  # a ball about the rail's origin would cull it
            assert frozenset((body, "slid_to")) not in culled
    gm, model = checker.geometry_model, checker.model
    objects = {g.name: k for k, g in enumerate(gm.geometryObjects)}
    data, gd = model.createData(), gm.createData()
    g = robot.group("all")
    pairs = [(objects[a], objects[b]) for a, b in checker.culled_pairs]
    bounds = [
        ball_lower_bound(model, gm.geometryObjects[a], gm.geometryObjects[b]) for a, b in pairs
    ]
    assert min(bounds) > CULL_DISTANCE_M
    index = {(p.first, p.second): k for k, p in enumerate(gm.collisionPairs)}
    for q in np.random.default_rng(2).uniform(g.lower, g.upper, (2000, g.size)):
        pin.updateGeometryPlacements(model, data, gm, gd, q)
        for (a, b), bound in zip(pairs, bounds, strict=True):
            k = index[(min(a, b), max(a, b))]
            assert pin.computeDistance(gm, gd, k).min_distance >= bound - 1e-9


@pytest.mark.parametrize("name", ["panda-shelf", "baxter-shelf"])
def test_a_new_scene_reuses_the_robots_bounding_bodies_and_they_are_the_fitted_ones(name):
    """The bounded back-end's bounding bodies of the robot's own bodies are fitted once per
    robot and taken as they are in every scene (with an object in hand and an obstacle
    added): body for body, the same shapes and placements as fitting them again; a body
    that differs from the robot's (here its placement) is fitted again, not taken."""
    import coal

    from bpfps.collision.bounds import bounding_geometry, robot_bounding_geometry
    from bpfps.scene import Box

    scenario = load_scenario(name)
    scene = scenario.scene
    robot = scene.robot
    frame = robot.model.frames[robot.model.nframes - 1].name
    scene.attach("held", Box([0.0, 0.0, 0.05], [0.04, 0.04, 0.1]), frame)
    scene.add_box("new-crate", [0.4, -0.6, 0.3], [0.2, 0.3, 0.25])
    gm = scene.geometry_model
    cached = robot_bounding_geometry(robot.checker_cache, robot.collision_model)
    assert robot_bounding_geometry(robot.checker_cache, robot.collision_model) is cached
    reused, fresh = bounding_geometry(gm, cached), bounding_geometry(gm)
    assert reused.ngeoms == fresh.ngeoms == gm.ngeoms > robot.collision_model.ngeoms

    def described(gobj):
        shape = gobj.geometry
        sizes = [getattr(shape, n) for n in ("radius", "halfLength") if hasattr(shape, n)]
        if isinstance(shape, coal.Box):
            sizes += list(np.asarray(shape.halfSide))
        return (gobj.name, type(shape).__name__, sizes, gobj.placement.homogeneous.tolist())

    for a, b in zip(reused.geometryObjects, fresh.geometryObjects, strict=True):
        assert described(a) == described(b)
    moving = next(
        i for i, g in enumerate(robot.collision_model.geometryObjects) if g.parentJoint > 0
    )
    moved = gm.copy()
    moved.geometryObjects[moving].placement = pin.SE3(np.eye(3), np.array([0.0, 0.0, 0.3]))
    again = bounding_geometry(moved, cached).geometryObjects[moving]
    refit = bounding_geometry(moved).geometryObjects[moving]
    assert described(again) == described(refit) != described(reused.geometryObjects[moving])
