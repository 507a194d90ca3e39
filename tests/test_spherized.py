"""Spherized robots on the compiled kernel: the body hierarchy, its certificate, set-up."""

from __future__ import annotations

import os

import numpy as np
import pinocchio as pin
import pytest
from sampling import near_contact_segments

from bpfps.collision import kernel
from bpfps.errors import ModelFileError, UnknownNameError
from bpfps.jointspace import RECHECK_RESOLUTION_RAD, plan_arm
from bpfps.model import load_spherized_robot
from bpfps.recheck import PathRecheck
from bpfps.scenario import load_scenario

#: The marked run's segments per robot (``BPFPS_FUZZ=1`` and more: 10,000 within 1 cm).
NEAR_SEGMENTS = 10_000 if os.environ.get("BPFPS_FUZZ") else 60


@pytest.fixture(scope="module")
def bin_scenario():
    return load_scenario("panda-spheres-bin")


@pytest.fixture(scope="module")
def bookshelf():
    return load_scenario("baxter-spheres-bookshelf")


def test_spherized_robots_load_every_sphere_and_run_on_the_kernel_with_a_body_hierarchy():
    panda = load_spherized_robot("panda")
    assert panda.collision_model.ngeoms == 59
    assert panda.group("panda_arm").size == 7
    baxter = load_spherized_robot("baxter")
    assert baxter.collision_model.ngeoms == 75
    assert baxter.group("both_arms").size == 14
    with pytest.raises(UnknownNameError, match="spherized robot 'fetch'"):
        load_spherized_robot("fetch")


def test_a_class_is_every_pair_between_two_bodies_and_its_ball_contains_them(bin_scenario):
    checker = bin_scenario.scene.checker("panda_arm")
    assert checker.backend_name == "kernel"
    geo = checker.backend.geo
    sizes = geo.cls[:, 3] - geo.cls[:, 2]
    assert sizes.sum() == checker.pairs.size and sizes.max() > 1
    assert geo.cls.shape[0] < checker.pairs.size / 5  # far fewer classes than pairs
    # every primitive of a class lies inside the ball its bound row is, at any pose
    rng = np.random.default_rng(0)
    rot, pos = np.empty((geo.jt.shape[0], 3, 3)), np.empty((geo.jt.shape[0], 3))
    world = np.empty((geo.bd.shape[0], kernel.WORLD_COLUMNS))
    for _ in range(20):
        q = rng.uniform(checker.group.lower, checker.group.upper)
        kernel.forward(geo.jt, q, rot, pos)
        kernel.place_bodies(geo.bd, rot, pos, world)
        for c in range(geo.cls.shape[0]):
            for side in (0, 1):
                ball = geo.cls[c, side]
                centre, radius = world[ball, :3], geo.bd[ball, 2]
                for p in range(geo.cls[c, 2], geo.cls[c, 3]):
                    prim = geo.pr[p, side]
                    if geo.bd[prim, 1] != 0.0 or prim == ball:
                        continue
                    far = max(
                        np.linalg.norm(world[prim, :3] - centre),
                        np.linalg.norm(world[prim, 3:6] - centre),
                    )
                    assert far + geo.bd[prim, 2] <= radius + 1e-9


@pytest.mark.parametrize(
    "name, group", [("panda-spheres-bin", "panda_arm"), ("baxter-spheres-bookshelf", "both_arms")]
)
def test_a_class_bounded_run_by_run_is_below_its_pairs_and_exact_near_contact(name, group):
    """Inside a class the pairs that share their first primitive form a run, bounded at
    once by that primitive's ball against the other side's bound ball. A certified query's
    class value (bounds above the coarse limit let through) is never above the smallest
    distance of its pairs, and equals it at or below that limit; a state check stops at a
    class that is in contact, and finds one whenever there is one."""
    scenario = load_scenario(name)
    _, _, fixed = scenario.endpoints(group, 0)
    checker = scenario.scene.checker(group, fixed=fixed)
    geo = checker.backend.geo
    runs = 0
    for c in range(geo.cls.shape[0]):
        firsts = geo.pr[geo.cls[c, 2] : geo.cls[c, 3], 0]
        assert np.all(np.diff(firsts) >= 0)  # sorted: a primitive's pairs are one run
        runs += int(np.sum(np.diff(firsts) == 0))
    assert runs > geo.pr.shape[0] / 2
    moving = geo.bd[geo.cls[:, :2], 0] >= 0.0
    obstacle = ~moving.all(axis=1)
    assert not np.any(obstacle[1:] & ~obstacle[:-1])  # the obstacle classes come first
    rot, pos = np.empty((geo.jt.shape[0], 3, 3)), np.empty((geo.jt.shape[0], 3))
    world = np.empty((geo.bd.shape[0], kernel.WORLD_COLUMNS))
    out = np.empty(geo.cls.shape[0])
    every = np.empty(0, dtype=np.bool_)
    rng = np.random.default_rng(4)
    near = contact = 0
    for _ in range(400):
        q = checker.full(rng.uniform(checker.group.lower, checker.group.upper)).copy()
        kernel.forward(geo.jt, q, rot, pos)
        kernel.place_bodies(geo.bd, rot, pos, world)
        pairs = (
            np.array([kernel.body_distance(geo.bd, world, a, b) for a, b in geo.pr]) - geo.margin
        )
        exact = np.array([pairs[s:e].min() for s, e in geo.cls[:, 2:]])
        kernel.class_distances(geo, world, every, out, -np.inf, 0, kernel.COARSE_M)
        assert np.all(out <= exact + 1e-12)
        close = out <= kernel.COARSE_M
        np.testing.assert_allclose(out[close], exact[close], rtol=0, atol=1e-12)
        hit = kernel.class_distances(geo, world, every, np.empty(0), 0.0, 0, 0.0)
        assert (hit >= 0) == bool(np.any(exact <= 0.0))
        if hit >= 0:
            assert exact[hit] <= 0.0
            contact += 1
        near += bool(np.any((exact > 0.0) & (exact < 0.02)))
    assert contact > 40 and near > 40, (contact, near)


def test_kernel_state_checks_and_clearances_equal_coal_on_the_spherized_panda(bin_scenario):
    checker = bin_scenario.scene.checker("panda_arm")
    rng = np.random.default_rng(1)
    valid = 0
    for _ in range(300):
        q = rng.uniform(checker.group.lower, checker.group.upper)
        assert checker.is_valid(q) == checker.coal.is_collision_free(q)
        kernel_min = float(checker.backend.kernel_clearances(q).min())
        k, gd = checker.coal.all_distances(q)
        coal_min = gd.distanceResults[k].min_distance - checker.margin
        if coal_min > 1e-6:  # Coal reports penetration depth otherwise
            assert kernel_min == pytest.approx(coal_min, abs=1e-9)
            valid += 1
    assert valid > 50


def _near_segments(scenario, group, segments, rng):
    """Certified segments that start within 1 cm of contact, re-checked by Coal collision on
    the full model every 0.002 rad: returns (certified, refused)."""
    _start, _, fixed = scenario.endpoints(group, 0)
    checker = scenario.scene.checker(group, fixed=fixed)
    recheck = PathRecheck(scenario.scene, group, fixed)
    certified = refused = 0
    for a, b in near_contact_segments(checker, rng, 0.02, 0.4, 2000 * segments):
        if checker.certify_segment(a, b).free:
            certified += 1
            assert recheck.path(np.stack([a, b]), 0.002).free, (a.tolist(), b.tolist())
            if certified == segments:
                break
        else:
            refused += 1
    return certified, refused


@pytest.mark.parametrize("name, group", [("panda-spheres-bin", "panda_arm")])
def test_certified_segments_within_a_centimetre_of_contact_are_free(name, group):
    certified, refused = _near_segments(
        load_scenario(name), group, NEAR_SEGMENTS, np.random.default_rng(2)
    )
    print(f"\n{name}: {certified} certified within 1 cm of contact, re-checked; {refused} refused")
    assert certified == NEAR_SEGMENTS
    assert refused > 0  # near contact some are refused: the test reaches the edge


def test_baxter_extensions_in_its_group_coordinates_equal_those_of_whole_configurations(
    bookshelf,
):
    """Baxter's two-arm group is not in the model's joint order: its extensions place the
    group's vectors in the configuration inside the compiled code. Each gives the state,
    the flag and the query count of the same extension on whole configurations."""
    _, _, fixed = bookshelf.endpoints("both_arms", 0)
    checker = bookshelf.scene.checker("both_arms", fixed=fixed)
    assert checker.backend.extends_groups and not np.array_equal(checker._idx, np.arange(14))
    rng = np.random.default_rng(6)
    g, kinds = checker.group, {"none": 0, "whole": 0, "part": 0}
    for _ in range(300):
        near = rng.uniform(g.lower, g.upper)
        if not checker.is_valid(near):
            continue
        scale = 0.8 if rng.random() < 0.5 else 0.12  # beyond the step, or within it
        toward = np.clip(near + rng.normal(scale=scale, size=14), g.lower, g.upper)
        for certified in (False, True):
            before = checker.queries
            new, reached = checker.extend(near, toward, 1.0, True, certified)
            used = checker.queries - before
            before = checker.queries
            whole_new, whole_reached = checker.motion.extend(
                checker.full(near).copy(), checker.full(toward).copy(), 1.0, True, certified
            )
            assert checker.queries - before == used and reached == whole_reached
            if new is None:
                assert whole_new is None
                kinds["none"] += 1
            else:
                np.testing.assert_array_equal(new, whole_new[checker._idx])
                kinds["whole" if reached else "part"] += 1
    assert min(kinds.values()) > 5, kinds


def test_certified_baxter_segments_within_a_centimetre_of_contact_are_free(bookshelf):
    certified, refused = _near_segments(
        bookshelf, "both_arms", max(NEAR_SEGMENTS // 3, 20), np.random.default_rng(3)
    )
    print(f"\nbaxter: {certified} certified within 1 cm of contact, re-checked; {refused} refused")
    assert certified == max(NEAR_SEGMENTS // 3, 20)


def test_a_distance_that_is_not_a_number_is_contact_everywhere(bin_scenario):
    checker = bin_scenario.scene.checker("panda_arm")
    geo = checker.backend.geo
    bd = geo.bd.copy()
    box = int(np.flatnonzero(bd[:, 1] == 1.0)[0])
    bd[box, 3] = np.nan  # an obstacle's centre
    broken = geo._replace(bd=bd)
    q = bin_scenario.endpoints("panda_arm", 0)[0]
    assert checker.is_valid(q)
    rot, pos = np.empty((geo.jt.shape[0], 3, 3)), np.empty((geo.jt.shape[0], 3))
    world = np.empty((bd.shape[0], kernel.WORLD_COLUMNS))
    assert not kernel.is_free(broken, q, rot, pos, world)
    free, _ = kernel.certify_segment(broken, q, q + 0.01, 1e-4, 1000, 0)
    assert not free
    values, _ = kernel.batch_min_clearance(broken, np.stack([q, q]))
    assert not np.any(values > 0.0)  # contact, or not a number: never free


@pytest.mark.parametrize(
    "name", ["panda-spheres-shelf", "panda-spheres-bin", "baxter-spheres-bookshelf"]
)
def test_the_spherized_scenarios_hold_thirty_valid_problems(name):
    scenario = load_scenario(name)
    assert len(scenario.problems) == 30
    checker = scenario.scene.checker(scenario.group)
    for k in range(len(scenario.problems)):
        start, goal, _ = scenario.endpoints(scenario.group, k)
        assert checker.is_valid(start) and checker.is_valid(goal)
    with pytest.raises(UnknownNameError, match="problem"):
        scenario.endpoints(scenario.group, 30)


@pytest.mark.parametrize("name", ["panda-spheres-shelf", "panda-spheres-bin"])
def test_the_spherized_panda_plans_its_problems_at_the_defaults_and_passes_the_recheck(name):
    scenario = load_scenario(name)
    for k in range(4):
        start, goal, fixed = scenario.endpoints(scenario.group, k)
        _rechecked_plan(scenario, scenario.group, start, goal, k, fixed)


def _rechecked_plan(scenario, group, start, goal, seed, fixed):
    """A plan at the defaults that must solve and pass the independent re-check."""
    plan = plan_arm(
        scenario.scene,
        group,
        start,
        goal,
        rng=seed,
        fixed=fixed,
        recheck_resolution=RECHECK_RESOLUTION_RAD,
    )
    assert plan.result.success, (seed, plan.result.status)
    assert plan.recheck is not None and plan.recheck.free
    return plan


def test_one_arm_of_the_spherized_baxter_plans_with_the_other_held_still(bookshelf):
    # its URDF names four fixed joints like links (left_hand ...): Pinocchio could not
    # reduce the model to one arm until the loader renamed them
    robot = bookshelf.robot
    assert robot.renamed_joints["left_hand"] == "left_hand_joint"
    joints = {robot.model.names[j] for j in range(robot.model.njoints)}
    assert not {"left_hand", "right_hand"} & joints
    start, goal, fixed = bookshelf.endpoints("both_arms", 1)
    both = robot.group("both_arms").q_indices.tolist()
    left = [both.index(i) for i in robot.group("left_arm").q_indices]
    _rechecked_plan(bookshelf, "left_arm", start[left], goal[left], 1, fixed)


def test_baxters_two_arms_are_planned_one_at_a_time_by_default_and_pass_the_recheck(bookshelf):
    for k in (1, 3):
        start, goal, fixed = bookshelf.endpoints("both_arms", k)
        plan = _rechecked_plan(bookshelf, "both_arms", start, goal, k, fixed)
        assert plan.result.planner == "BPFPS-RRT (staged)"


def test_a_new_scene_of_the_same_robot_reuses_the_robots_range_culled_pairs(bin_scenario):
    robot = bin_scenario.robot
    bin_scenario.scene.checker("panda_arm")
    cached = dict(robot.checker_cache)
    assert cached  # the robot's self pairs, culled once
    scene = type(bin_scenario.scene)(robot, bin_scenario.scene.safety_margin_m)
    scene.add_box("table", [0.5, 0.0, -0.05], [1.0, 1.0, 0.02], pin.SE3.Identity().rotation)
    fresh = scene.checker("panda_arm")
    assert robot.checker_cache == cached
    first = bin_scenario.scene.checker("panda_arm").pairs
    internal = {n for n, i in zip(first.names, first.internal, strict=True) if i}
    assert internal == {
        n for n, i in zip(fresh.pairs.names, fresh.pairs.internal, strict=True) if i
    }


def test_a_scenario_loaded_again_shares_its_robots_checker_set_up(monkeypatch):
    """Another load of a robot (another object, the same joints and bodies) evaluates no
    range-culled pair again and culls the same ones; a robot with other bodies or other
    ranges does not share the verdicts."""
    from bpfps.collision import pairs as pairs_module
    from bpfps.model import robot_signature

    evaluated: list[tuple[str, str]] = []
    real = pairs_module.range_cull

    def counting(model, geometry_model, pairs, margin, *args):
        evaluated.extend(pairs.names)
        return real(model, geometry_model, pairs, margin, *args)

    monkeypatch.setattr(pairs_module, "range_cull", counting)
    first = load_scenario("panda-spheres-bin")
    first.scene.checker("panda_arm")
    again = load_scenario("panda-spheres-bin")
    assert again.robot is not first.robot
    assert again.robot.checker_cache is first.robot.checker_cache
    evaluated.clear()
    culled = again.scene.checker("panda_arm").culled_pairs
    assert evaluated == []
    assert culled == first.scene.checker("panda_arm").culled_pairs
    mesh = load_scenario("panda-shelf").robot  # the same arm on its meshes: other bodies
    assert robot_signature(mesh.model, mesh.collision_model) != robot_signature(
        first.robot.model, first.robot.collision_model
    )
    assert mesh.checker_cache is not first.robot.checker_cache
    narrower = load_scenario("panda-spheres-bin")
    narrower.robot.model.upperPositionLimit[0] -= 0.5
    assert robot_signature(narrower.robot.model, narrower.robot.collision_model) != (
        robot_signature(first.robot.model, first.robot.collision_model)
    )


def test_scenario_problems_are_validated(tmp_path):
    path = tmp_path / "s.toml"
    body = '[robot]\nspherized = "panda"\ngroup = "panda_arm"\n'
    path.write_text('name = "s"\n' + body + "[[problems]]\nstart_deg = [0, 0]\n")
    with pytest.raises(ModelFileError, match="exactly start_deg and goal_deg"):
        load_scenario(path)
    path.write_text('name = "s"\nproblems = 3\n' + body)
    with pytest.raises(ModelFileError, match="array of tables"):
        load_scenario(path)
    path.write_text('name = "s"\n' + body + '[[problems]]\nstart_deg = ["a"]\ngoal_deg = [0]\n')
    with pytest.raises(ModelFileError, match="list of numbers"):
        load_scenario(path)


def test_bench_setup_reports_the_kernel_shape_and_costs_of_a_scenario():
    from bpfps.benchmarks.setup import main, measure

    row = measure("panda-spheres-shelf", states=20)
    assert row["backend"] == "kernel" and row["classes"] < row["pairs"]
    assert row["is_valid_us"] > 0 and row["queries_per_segment"] >= 1
    table = main(("paper-table5",))
    assert table.splitlines()[2].startswith("| paper-table5 | main (6 joints) | kernel |")


@pytest.mark.parametrize("name", ["panda-shelf", "ur5-crates"])
def test_a_mesh_replay_bounded_by_the_kernel_gives_coals_answers(name):
    """Replays of mesh robots measure Coal only where the kernel's bounding bodies leave the
    answer open, and not where an exactly measured sample near in time already proves it:
    the smallest clearance, its time and pair, and the first contact are Coal's all the
    same."""
    from bpfps.dualarm.plan import plan_group
    from bpfps.dualarm.replay import Motion, replay
    from bpfps.trajectory import parameterize

    scenario = load_scenario(name)
    group = scenario.group
    start, goal, fixed = scenario.endpoints(group)
    plan = plan_group(scenario.scene, group, start, goal, fixed, rng=0)
    assert plan.status.solved
    bounded, coal = replay(plan.motion), replay(plan.motion, backend="coal")
    assert bounded.backend == "coal-bounded" and coal.backend == "coal"
    assert bounded.free and coal.free
    # Coal measured only some samples (the kernel's bounding bodies settle the rest)
    assert 0 < bounded.measured < bounded.samples and coal.measured == coal.samples
    assert bounded.max_joint_step_rad == coal.max_joint_step_rad > 0.0
    # to Coal's own precision: GJK from a warm start gives a base 2 mm above a table (a
    # pair no joint moves) a distance that varies by 0.3 µm from sample to sample
    assert bounded.min_clearance_m == pytest.approx(coal.min_clearance_m, abs=1e-6)
    assert bounded.min_pair == coal.min_pair
    # the time is one where Coal finds that smallest clearance
    at = plan.motion.configurations(np.array([bounded.min_time_s]))[0]
    model, gm = scenario.robot.model, scenario.scene.geometry_model
    gd = gm.createData()
    k = pin.computeDistances(model, model.createData(), gm, gd, at)
    least = gd.distanceResults[k].min_distance - scenario.scene.safety_margin_m
    assert least == pytest.approx(coal.min_clearance_m, abs=1e-6)
    ones = np.ones(len(start))
    line = parameterize(np.stack([start, goal]), ones, ones)  # not free: a planner is needed
    straight = Motion(scenario.scene, {group: line}, fixed)
    hit_bounded, hit_coal = replay(straight), replay(straight, backend="coal")
    assert not hit_bounded.free and hit_bounded.first_contact == hit_coal.first_contact


def test_the_step_rule_takes_1_rad_beyond_twelve_joints_and_refuses_a_bad_size():
    from bpfps.errors import OptionError
    from bpfps.jointspace import default_options, default_step, joint_space_planners

    assert default_step(None) == default_step(6) == default_step(12) == (3.0, True)
    assert default_step(14) == (1.0, False)
    wide = default_options(joints=14)
    assert wide.step_size == 1.0 and not wide.adaptive_step
    assert joint_space_planners(joints=14)["RRT-Connect"].step_size == 1.0
    for bad in (0, -3, 2.5, "7", True):
        with pytest.raises(OptionError, match="joints"):
            default_step(bad)


def test_a_mesh_replay_asks_coal_for_every_pair_the_kernel_cannot_bound():
    """A pair whose bounding-body distance is not a number (the kernel could not bound it)
    is among the pairs Coal measures, first, whatever the threshold: it is never skipped
    behind a finite bound (fails closed). The others come in ascending order of bound."""
    from bpfps.collision.bounds import bounding_geometry
    from bpfps.collision.tables import scene_geometry
    from bpfps.dualarm.replay import _candidates

    scenario = load_scenario("panda-shelf")
    robot, gm = scenario.robot, scenario.scene.geometry_model
    tables = scene_geometry(
        robot.model,
        bounding_geometry(gm),
        scenario.scene.safety_margin_m,
        robot.collision_model.ngeoms,
        scenario.scene.pair_bodies,
    )
    geo = tables.geo
    n_pairs, joints = geo.pr.shape[0], geo.jt.shape[0]
    scratch = (
        np.empty((joints, 3, 3)),
        np.empty((joints, 3)),
        np.empty((geo.bd.shape[0], kernel.WORLD_COLUMNS)),
    )
    bounds, rows = np.empty(n_pairs), np.empty(n_pairs, dtype=np.int64)
    q = robot.neutral().copy()
    count, rest = _candidates(geo, q, 0.05, *scratch, bounds, rows)
    listed = bounds[rows[:count]]
    assert np.all(np.isfinite(bounds)) and np.all(listed < 0.05) and np.all(np.diff(listed) >= 0)
    assert rest >= 0.05 and np.sum(bounds < 0.05) == count
    q[3] = np.nan  # every body the fourth joint moves cannot be placed
    count, rest = _candidates(geo, q, -1.0, *scratch, bounds, rows)
    unbounded = np.flatnonzero(np.isnan(bounds))
    assert unbounded.size > 0 and count == unbounded.size
    assert sorted(rows[:count].tolist()) == unbounded.tolist()


def test_a_mesh_replays_bound_from_a_measured_sample_fails_closed_and_is_per_pair():
    """The bound an exactly measured sample gives its neighbours in time: each kept pair
    less its own rate times the motion (a pair no joint moves keeps its distance), the rest
    less the largest rate; any value that is not a number gives no bound at all."""
    from bpfps.dualarm.replay import _bound_from, _keep_nearest

    bounds = np.array([0.30, 0.02, 0.50, 0.01, 0.40])
    keep_rows, keep_vals = np.empty(2, dtype=np.int64), np.empty(2)
    rest = _keep_nearest(bounds, np.array([1]), np.array([0.05]), keep_rows, keep_vals)
    assert keep_rows.tolist() == [3, 1] and keep_vals.tolist() == [0.01, 0.05] and rest == 0.30
    row_rate = np.array([[1.0, 1.0], [0.5, 0.0], [1.0, 1.0], [0.0, 0.0], [2.0, 2.0]])
    rate = row_rate.max(axis=0)
    cum = np.array([[0.0, 0.0], [0.01, 0.02]])
    bound = _bound_from(keep_rows, keep_vals, rest, row_rate, rate, cum, 1, 0)
    # pair 3 does not move (0.01), pair 1: 0.05 - 0.005, the rest: 0.30 - 2*0.03
    assert bound == pytest.approx(0.01)
    assert np.isnan(_keep_nearest(bounds, np.array([2]), np.array([np.nan]), keep_rows, keep_vals))
    assert np.isnan(_bound_from(keep_rows, keep_vals, np.nan, row_rate, rate, cum, 1, 0))
    keep_vals[0] = np.nan
    assert np.isnan(_bound_from(keep_rows, keep_vals, 0.3, row_rate, rate, cum, 1, 0))
