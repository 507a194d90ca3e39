"""The compiled kernel against Coal: forward kinematics, every pair's distance, certificates."""

from __future__ import annotations

import os

import coal
import numpy as np
import pinocchio as pin
import pytest

from bpfps.collision import kernel
from bpfps.collision.kernel import KernelUnsupported
from bpfps.collision.tables import scene_geometry
from bpfps.errors import OptionError
from bpfps.scene import Box, Scene


def _cluttered(dual_arm, rng) -> Scene:
    """The dual arm among random spheres, rotated boxes and capsules near its arms."""
    scene = Scene(dual_arm)
    for i in range(6):
        centre = rng.uniform([-0.6, -0.9, -0.4], [0.7, 0.9, 0.6])
        scene.add_sphere(f"ball{i}", centre, rng.uniform(0.03, 0.1))
        rotation = pin.rpy.rpyToMatrix(*rng.uniform(-np.pi, np.pi, 3))
        scene.add_box(
            f"box{i}",
            rng.uniform([-0.6, -0.9, -0.4], [0.7, 0.9, 0.6]),
            rng.uniform(0.03, 0.3, 3),
            rotation,
        )
        a = rng.uniform([-0.6, -0.9, -0.4], [0.7, 0.9, 0.6])
        scene.add_capsule(f"rod{i}", a, a + rng.normal(size=3) * 0.2, rng.uniform(0.01, 0.05))
    return scene


def _tight_coal_data(gm: pin.GeometryModel) -> pin.GeometryData:
    """Geometry data whose distance requests run Coal's GJK to its tightest tolerance (the
    reference for boxes)."""
    gd = gm.createData()
    for request in gd.distanceRequests:
        request.gjk_tolerance = 1e-12
        request.gjk_max_iterations = 1000
    return gd


def test_kernel_forward_kinematics_equals_pinocchio(dual_arm):
    km = kernel.kernel_model(dual_arm.model, dual_arm.collision_model)
    data = dual_arm.model.createData()
    rot = np.empty((km.joints, 3, 3))
    pos = np.empty((km.joints, 3))
    rng = np.random.default_rng(1)
    for _ in range(200):
        q = rng.uniform(dual_arm.model.lowerPositionLimit, dual_arm.model.upperPositionLimit)
        pin.forwardKinematics(dual_arm.model, data, q)
        kernel.forward(km.jt, q, rot, pos)
        for j in range(1, dual_arm.model.njoints):
            np.testing.assert_allclose(pos[j - 1], data.oMi[j].translation, atol=1e-12)
            np.testing.assert_allclose(rot[j - 1], data.oMi[j].rotation, atol=1e-12)


def test_kernel_pair_distances_equal_coal_to_1e_9_for_capsules_spheres_and_boxes(dual_arm):
    rng = np.random.default_rng(2)
    scene = _cluttered(dual_arm, rng)
    gm = scene.geometry_model
    model = dual_arm.model
    km = kernel.kernel_model(model, gm)
    pairs = np.array([[p.first, p.second] for p in gm.collisionPairs], dtype=np.int64)
    data, gd = model.createData(), _tight_coal_data(gm)
    rot, pos = np.empty((km.joints, 3, 3)), np.empty((km.joints, 3))
    world = np.empty((km.bd.shape[0], kernel.WORLD_COLUMNS))
    out, mask = np.empty(len(pairs)), np.ones(len(pairs), dtype=np.bool_)
    names = [g.name for g in gm.geometryObjects]
    compared = {"box": 0, "sphere": 0, "capsule": 0}
    for _ in range(120):
        q = rng.uniform(model.lowerPositionLimit, model.upperPositionLimit)
        pin.computeDistances(model, data, gm, gd, q)
        kernel.pair_clearances(km.jt, km.bd, pairs, 0.0, q, mask, out, rot, pos, world)
        for k, (i, j) in enumerate(pairs):
            expected = gd.distanceResults[k].min_distance
            if expected > 1e-6:  # penetration depth is reported differently (both < 0)
                assert out[k] == pytest.approx(expected, abs=1e-9), (names[i], names[j])
                other = names[j]
                kind = "box" if other.startswith("box") else "capsule"
                kind = "sphere" if other.startswith("ball") else kind
                compared[kind] += 1
            elif expected < -1e-6:
                assert out[k] <= 1e-9
    assert min(compared.values()) > 300, compared


def _boxes_in_hand(scene: Scene, rng) -> list[str]:
    """Rotated boxes held by both arms' links (objects in hand: moving boxes)."""
    names = []
    for k, frame in enumerate(("main_flange", "main_link3", "slave_flange", "slave_link2")):
        rotation = pin.rpy.rpyToMatrix(*rng.uniform(-np.pi, np.pi, 3))
        grasp = pin.SE3(rotation, rng.uniform(-0.1, 0.1, 3))
        size = rng.uniform(0.02, 0.25, 3)
        scene.attach(f"held{k}", Box(np.zeros(3), size), frame, grasp)
        names.append(f"held{k}")
    return names


def test_moving_boxes_are_measured_as_coal_measures_them(dual_arm):
    """Boxes on moving links (objects in hand) against every kind of body: the robot's
    capsules, sphere, capsule and box obstacles, and each other. The kernel's distance is
    Coal's where they are apart, at most zero where they meet, and its ball bound is a
    lower bound."""
    rng = np.random.default_rng(21)
    scene = _cluttered(dual_arm, rng)
    held = set(_boxes_in_hand(scene, rng))
    gm = scene.geometry_model
    model = dual_arm.model
    km = kernel.kernel_model(model, gm)
    assert sorted(np.flatnonzero(km.bd[:, 1] == 2.0)) == sorted(
        i for i, g in enumerate(gm.geometryObjects) if g.name in held
    )
    pairs = np.array([[p.first, p.second] for p in gm.collisionPairs], dtype=np.int64)
    data, gd = model.createData(), _tight_coal_data(gm)
    rot, pos = np.empty((km.joints, 3, 3)), np.empty((km.joints, 3))
    world = np.empty((km.bd.shape[0], kernel.WORLD_COLUMNS))
    out, mask = np.empty(len(pairs)), np.ones(len(pairs), dtype=np.bool_)
    names = [g.name for g in gm.geometryObjects]
    compared: dict[str, int] = {"robot": 0, "ball": 0, "rod": 0, "box": 0, "held": 0}
    met = 0
    for _ in range(150):
        q = rng.uniform(model.lowerPositionLimit, model.upperPositionLimit)
        pin.computeDistances(model, data, gm, gd, q)
        kernel.pair_clearances(km.jt, km.bd, pairs, 0.0, q, mask, out, rot, pos, world)
        for k, (i, j) in enumerate(pairs):
            if names[i] not in held and names[j] not in held:
                continue
            expected = gd.distanceResults[k].min_distance
            assert kernel.ball_gap(km.bd, world, i, j) <= max(expected, 0.0) + 1e-9
            other = names[j] if names[i] in held else names[i]
            if expected > 1e-6:
                assert out[k] == pytest.approx(expected, abs=1e-9), (names[i], names[j])
                kind = next((c for c in compared if other.startswith(c)), "robot")
                compared[kind] += 1
            elif expected < -1e-6:
                assert out[k] <= 1e-9
                met += 1
    assert min(compared.values()) > 100 and met > 50, (compared, met)


def test_a_group_holding_a_box_plans_on_the_kernel_and_its_paths_pass_the_fine_recheck():
    """An object in hand that is a box no longer sends the group to bounded Coal: the
    kernel checks it, its certified motions hold for the real box (Coal's independent
    re-check, finer than planning), and states the kernel calls free are free for Coal."""
    from bpfps.jointspace import plan_arm
    from bpfps.recheck import PathRecheck
    from bpfps.scenario import load_scenario

    scenario = load_scenario("cluttered")
    scene = scenario.scene
    grasp = pin.SE3(pin.rpy.rpyToMatrix(0.0, 0.0, 0.5), np.array([0.0, 0.0, 0.23]))
    bar = Box(np.zeros(3), [0.04, 0.03, 0.24])  # a bar held out along the flange's z axis
    scene.attach("bar", bar, "main_flange", grasp, allowed=("main_link6",))
    start, goal, fixed = scenario.endpoints("main")
    checker = scene.checker("main", fixed=fixed)
    assert checker.backend_name == "kernel"
    coal_checker = scene.checker("main", fixed=fixed, backend="coal")
    rng = np.random.default_rng(4)
    agreed = 0
    for q in rng.uniform(checker.group.lower, checker.group.upper, size=(400, 6)):
        if checker.is_valid(q):
            assert coal_checker.is_valid(q)
            agreed += 1
    assert agreed > 50
    for seed in range(3):
        plan = plan_arm(scene, "main", start, goal, rng=seed, fixed=fixed)
        assert plan.success, plan.result.status
        assert plan.result.planner and checker.backend_name == "kernel"
        assert PathRecheck(scene, "main", fixed).path(plan.path, 0.005).free


def test_a_moving_box_lever_arm_bounds_every_corner_distance_from_each_axis(dual_arm):
    """The certificate's lever arm of a box on a moving link is at least the distance of
    each of its corners from the axis of every joint that moves it (the tests' own
    corners, from Pinocchio), and not looser than its diagonal."""
    rng = np.random.default_rng(12)
    scene = Scene(dual_arm)
    held = _boxes_in_hand(scene, rng)
    gm, model = scene.geometry_model, dual_arm.model
    km = kernel.kernel_model(model, gm)
    rows = np.array([gm.getGeometryId(n) for n in held], dtype=np.int64)
    nq = model.nq
    rot, pos = np.empty((km.joints, 3, 3)), np.empty((km.joints, 3))
    world = np.empty((km.bd.shape[0], kernel.WORLD_COLUMNS))
    reach = np.ones((km.bd.shape[0], nq))
    lever = np.zeros((km.bd.shape[0], nq + 1))
    data = model.createData()
    signs = np.array([[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)])
    checked = 0
    for _ in range(50):
        q = rng.uniform(model.lowerPositionLimit, model.upperPositionLimit)
        kernel.forward(km.jt, q, rot, pos)
        kernel.place_bodies(km.bd, rot, pos, world)
        kernel.levers(km.jt, km.bd, reach, rot, pos, world, np.ones(nq), lever, rows, rows.size)
        pin.forwardKinematics(model, data, q)
        gd = gm.createData()
        pin.updateGeometryPlacements(model, data, gm, gd)
        for b, name in zip(rows.tolist(), held, strict=True):
            obj = gm.geometryObjects[b]
            placed = gd.oMg[b]
            corners = placed.translation + (signs * obj.geometry.halfSide) @ placed.rotation.T
            joint = obj.parentJoint
            while joint > 0:
                axis = data.oMi[joint].rotation @ np.asarray(data.joints[joint].S).reshape(6)[3:6]
                rel = corners - data.oMi[joint].translation
                off = np.linalg.norm(rel - np.outer(rel @ axis, axis), axis=1).max()
                column = model.joints[joint].idx_q
                assert lever[b, column] >= off - 1e-12, name
                assert lever[b, column] <= off + 2 * np.linalg.norm(obj.geometry.halfSide)
                checked += 1
                joint = model.parents[joint]
    assert checked > 400


def test_certified_segments_of_a_held_box_within_a_centimetre_of_contact_are_free():
    """The certificate's lever arms for a moving box (its centre's distance from each axis
    plus its half diagonal): segments that start with the held box within 1 cm of contact,
    certified by the kernel, are free for Coal's independent re-check every 0.002 rad."""
    from bpfps.recheck import PathRecheck
    from bpfps.scenario import load_scenario

    scenario = load_scenario("cluttered")
    scene = scenario.scene
    grasp = pin.SE3(pin.rpy.rpyToMatrix(0.3, 0.0, 0.5), np.array([0.0, 0.0, 0.2]))
    scene.attach(
        "slab", Box(np.zeros(3), [0.16, 0.04, 0.22]), "main_flange", grasp, allowed=("main_link6",)
    )
    _, _, fixed = scenario.endpoints("main")
    checker = scene.checker("main", fixed=fixed)
    assert checker.backend_name == "kernel"
    recheck = PathRecheck(scene, "main", fixed)
    rng = np.random.default_rng(9)
    g = checker.group
    wanted = 10_000 if os.environ.get("BPFPS_FUZZ") else 40
    certified = refused = 0
    for _ in range(4000 * wanted):
        if certified >= wanted:
            break
        a = rng.uniform(g.lower, g.upper)
        if not checker.is_valid(a):
            continue
        near = checker.closest(a)
        if near.clearance_m >= 0.01 or "slab" not in near.pair:
            continue
        d = rng.normal(size=g.size)
        b = np.clip(a + rng.uniform(0.02, 0.4) * d / np.linalg.norm(d), g.lower, g.upper)
        if checker.certify_segment(a, b).free:
            certified += 1
            assert recheck.path(np.stack([a, b]), 0.002).free, (a.tolist(), b.tolist())
        else:
            refused += 1
    assert certified == wanted and refused > 0, (certified, refused)


def test_coarse_pair_distances_are_lower_bounds_beyond_the_threshold_and_exact_below(dual_arm):
    """Certified queries take the bounding balls' distance for pairs farther apart than
    ``COARSE_M``: a lower bound on the distance, never below the threshold; nearer pairs
    keep their exact distance, so the state check is the same."""
    rng = np.random.default_rng(8)
    scene = _cluttered(dual_arm, rng)
    gm = scene.geometry_model
    km = kernel.kernel_model(dual_arm.model, gm)
    pairs = np.array([[p.first, p.second] for p in gm.collisionPairs], dtype=np.int64)
    geo = scene_geometry(dual_arm.model, gm, 0.0).geo
    rot, pos = np.empty((km.joints, 3, 3)), np.empty((km.joints, 3))
    world = np.empty((geo.bd.shape[0], kernel.WORLD_COLUMNS))
    mask = np.ones(len(pairs), dtype=np.bool_)
    exact, coarse = np.empty(len(pairs)), np.empty(len(pairs))
    bounded = 0
    for _ in range(200):
        q = rng.uniform(dual_arm.model.lowerPositionLimit, dual_arm.model.upperPositionLimit)
        kernel.pair_clearances(km.jt, km.bd, pairs, 0.0, q, mask, exact, rot, pos, world)
        kernel.pair_distances(km.bd, world, pairs, 0.0, mask, coarse, -np.inf, 0, kernel.COARSE_M)
        far = coarse > kernel.COARSE_M
        assert np.all(coarse <= exact + 1e-12)
        assert np.array_equal(coarse[~far], exact[~far])
        bounded += int(np.sum(coarse[far] < exact[far] - 1e-9))
        assert kernel.is_free(geo, q, rot, pos, world) == (exact.min() > 0.0)
    assert bounded > 1000  # the far pairs did take the cheaper bound


def test_kernel_batch_min_clearance_matches_the_per_configuration_query(dual_arm):
    rng = np.random.default_rng(3)
    scene = _cluttered(dual_arm, rng)
    checker = scene.checker("both", backend="kernel")
    qs = rng.uniform(checker.group.lower, checker.group.upper, size=(300, 12))
    values, which = checker.backend.min_clearance_batch(qs)
    for q, value, pair in zip(qs, values, which, strict=True):
        clearances = checker.backend.kernel_clearances(q)
        assert value == pytest.approx(float(clearances.min()), abs=1e-12)
        exact = checker.coal.all_distances(q)[1].distanceResults  # by collision pair
        k = int(checker.pairs.indices[pair])
        if value > 1e-6:  # Coal reports penetration depth otherwise
            assert exact[k].min_distance - checker.margin == pytest.approx(value, abs=1e-9)


@pytest.mark.parametrize("stride", [0, 1, 16, 5000])
def test_a_replay_measures_only_what_can_matter_and_finds_what_measuring_all_finds(
    dual_arm, stride
):
    """Along smooth motions through a cluttered scene (some in contact): the smallest
    clearance, its sample and pair, and every contact are those of measuring every sample;
    a sample left unmeasured has a lower bound above both zero and that smallest; most
    samples are left unmeasured; a rate that is not a number measures every sample. With
    or without a first look at every ``stride``-th sample (1: all of them; 5000: the first
    only)."""
    from bpfps.dualarm.replay import _rate

    rng = np.random.default_rng(11)
    scene = _cluttered(dual_arm, rng)
    tables = scene_geometry(
        dual_arm.model, scene.geometry_model, 0.005, dual_arm.collision_model.ngeoms
    )
    rate = _rate(tables.geo, dual_arm.model.nq)
    assert np.all(np.isfinite(rate)) and np.all(rate >= 0.0)
    lower, upper = dual_arm.model.lowerPositionLimit, dual_arm.model.upperPositionLimit
    skipped, contacts = 0, 0
    for _ in range(12):
        a, b = rng.uniform(lower, upper), rng.uniform(lower, upper)
        s = np.linspace(0.0, 1.0, 2000)
        qs = np.ascontiguousarray(a + (0.5 - 0.5 * np.cos(np.pi * s))[:, None] * (b - a))
        full, rows = kernel.batch_min_clearance(tables.geo, qs)
        values, which, measured, step = kernel.replay_min_clearance(tables.geo, qs, rate, stride)
        assert step == np.abs(np.diff(qs, axis=0)).max()
        k = int(np.argmin(full))
        assert int(np.argmin(values)) == k and values[k] == full[k] and which[k] == rows[k]
        np.testing.assert_array_equal(values <= 0.0, full <= 0.0)
        np.testing.assert_array_equal(values[measured], full[measured])
        left = ~measured
        assert np.all(values[left] <= full[left] + 1e-12)
        assert np.all(values[left] > 0.0) and np.all(values[left] > full[k])
        skipped += int(left.sum())
        contacts += int((full <= 0.0).any())
    if stride != 1:
        assert skipped > 0.3 * 12 * 2000, skipped
    assert 0 < contacts < 12, contacts
    nan = np.full_like(rate, np.nan)
    _, _, measured, _ = kernel.replay_min_clearance(tables.geo, qs, nan, stride)
    assert measured.all()


def test_kernel_raises_KernelUnsupported_for_a_mesh_and_the_checker_falls_back_to_coal():
    from bpfps.model import load_dual_arm

    robot = load_dual_arm()
    mesh = coal.BVHModelOBBRSS()
    mesh.beginModel(1, 3)
    mesh.addTriangle(np.zeros(3), np.array([0.1, 0, 0]), np.array([0, 0.1, 0]))
    mesh.endModel()
    joint = robot.model.getJointId("main_joint3")
    robot.collision_model.addGeometryObject(
        pin.GeometryObject("plate", joint, joint, pin.SE3.Identity(), mesh)
    )
    with pytest.raises(KernelUnsupported, match="plate"):
        kernel.kernel_model(robot.model, robot.collision_model)
    scene = Scene(robot)
    # Coal answers, with the kernel's bounding capsule of the plate as a first filter
    assert scene.checker("main").backend_name == "coal-bounded"
    assert scene.checker("main", backend="coal").backend_name == "coal"
    with pytest.raises(OptionError, match="kernel does not cover"):
        scene.checker("main", backend="kernel")


def test_checker_raises_OptionError_for_an_unknown_backend(dual_arm):
    with pytest.raises(OptionError, match="backend"):
        Scene(dual_arm).checker("main", backend="gpu")  # type: ignore[arg-type]


@pytest.mark.parametrize("backend", ["kernel", "coal"])
def test_validity_agrees_between_the_kernel_and_coal(dual_arm, backend):
    rng = np.random.default_rng(4)
    scene = _cluttered(dual_arm, rng)
    reference = scene.checker("both", backend="coal")
    checker = scene.checker("both", backend=backend)
    agree = 0
    for _ in range(500):
        q = rng.uniform(checker.group.lower, checker.group.upper)
        external, internal = reference.clearances(q)
        if min(external, internal) > 1e-7 or min(external, internal) < -1e-7:
            assert checker.is_valid(q) == reference.is_valid(q)
            agree += 1
    assert agree > 450


def test_a_march_cache_older_than_a_source_it_inlines_is_dropped(tmp_path):
    """numba keys a compiled function by its own file alone; the march inlines the kernel's
    queries (and the frames its forward kinematics, the shortening its certificate, a
    replay's positions the shortening's bisection), so a cache older than a source it
    calls into would run old code: it is deleted."""
    import os
    from pathlib import Path

    from bpfps import jit

    package = Path(kernel.__file__).resolve().parent.parent
    stale = []
    for module in (
        "collision/march",
        "collision/kernel",
        "collision/frames",
        "collision/kernel_shorten",
        "collision/kernel_grow",
        "collision/kernel_bounded",
        "dualarm/replay",
    ):
        source = package / f"{module}.py"
        folder = jit.cache_path(source)
        folder.mkdir(parents=True, exist_ok=True)
        stale.append(folder / f"{source.stem}.stale-test.py311.nbi")
        stale[-1].write_bytes(b"")
        os.utime(stale[-1], (0, 0))  # 1970: older than every source
    try:
        dropped = kernel.drop_stale_march_cache()
        assert {s.name for s in stale} <= set(dropped)
        assert not any(s.exists() for s in stale)
        assert kernel.drop_stale_march_cache() == []  # what import left is current
    finally:
        for s in stale:
            s.unlink(missing_ok=True)


def test_a_compiled_module_is_stale_after_an_edit_of_any_source_its_code_contains():
    """numba links a callee's code into its caller's cache entry, so the shortening (which
    compiles the stages of planner/optimize.py on the kernel's certificate, itself the
    march, compiled with the bounded kernel's queries too) is stale after an edit of any
    of them: the relation is followed through, not one level deep."""
    assert kernel.callees_of("collision/kernel_shorten.py") == {
        "collision/kernel.py",
        "collision/march.py",
        "collision/kernel_bounded.py",
        "planner/optimize.py",
    }
    assert "planner/optimize.py" in kernel.callees_of("dualarm/replay.py")
    assert kernel.callees_of("collision/frames.py") >= {"collision/march.py"}
    # the compiled search: the kernel's extensions, the planner's compiled helpers
    assert kernel.callees_of("collision/kernel_grow.py") >= {
        "collision/kernel.py",
        "collision/march.py",
        "planner/_arraytree.py",
        "planner/_compiled.py",
    }


def test_an_install_that_cannot_be_written_caches_the_kernels_per_user(tmp_path):
    """Another user's install: the in-tree ``__pycache__`` is not writable, so the kernels
    go to ``$XDG_CACHE_HOME/bpfps/numba`` (numba's CACHE_DIR), not nowhere."""
    import subprocess
    import sys

    code = (
        "import sys; from pathlib import Path\n"
        "import bpfps.jit as jit\n"
        "from numba import config\n"
        "config.CACHE_DIR = ''\n"
        "root = str(Path(jit.__file__).parent)\n"
        "writable = jit.writable\n"
        "jit.writable = lambda f: not str(f).startswith(root) and writable(f)\n"
        "print(jit.choose_cache_dir()); print(config.CACHE_DIR)\n"
    )
    env = {**os.environ, "XDG_CACHE_HOME": str(tmp_path)}
    env.pop("NUMBA_CACHE_DIR", None)
    out = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, env=env, check=True
    ).stdout.split()
    assert out == [str(tmp_path / "bpfps" / "numba")] * 2


def test_a_cold_cache_is_announced_once_in_one_line(tmp_path):
    import subprocess
    import sys

    env = {**os.environ, "NUMBA_CACHE_DIR": str(tmp_path)}
    proc = subprocess.run(
        [sys.executable, "-c", "import bpfps.collision.kernel"],
        capture_output=True,
        text=True,
        env=env,
        check=True,
    )
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and "compiling the collision kernels once" in lines[0], lines
    assert str(tmp_path) in lines[0]


def test_two_fixed_boxes_are_measured_as_coal_measures_them():
    """A fixed robot body bounded by a box against a box obstacle (a base on a table): the
    kernel's distance is Coal's where they are apart, 0 where they meet, and its ball bound
    is a lower bound."""
    rng = np.random.default_rng(5)
    bd = np.zeros((2, 18))
    world = np.zeros((2, kernel.WORLD_COLUMNS))
    apart = met = 0
    for _ in range(400):
        boxes = []
        for i in range(2):
            centre = rng.uniform(-0.3, 0.3, 3)
            half = rng.uniform(0.01, 0.3, 3)
            rotation = pin.rpy.rpyToMatrix(*rng.uniform(-np.pi, np.pi, 3))
            bd[i, 0], bd[i, 1] = -1, 1
            bd[i, 3:6], bd[i, 6:9], bd[i, 9:18] = centre, half, rotation.ravel()
            world[i, 3:] = bd[i, 3:]  # a fixed box is placed as it is given
            boxes.append((coal.Box(*(2 * half)), pin.SE3(rotation, centre)))
        result = coal.DistanceResult()
        coal.distance(
            boxes[0][0],
            coal.Transform3s(boxes[0][1].rotation, boxes[0][1].translation),
            boxes[1][0],
            coal.Transform3s(boxes[1][1].rotation, boxes[1][1].translation),
            coal.DistanceRequest(),
            result,
        )
        exact = result.min_distance
        measured = kernel.body_distance(bd, world, 0, 1)
        assert kernel.ball_gap(bd, world, 0, 1) <= max(exact, 0.0) + 1e-12
        if exact > 1e-9:
            assert measured == pytest.approx(exact, abs=1e-9)
            apart += 1
        elif exact < -1e-9:
            assert measured == pytest.approx(0.0, abs=1e-12)
            met += 1
    assert apart > 50 and met > 50
