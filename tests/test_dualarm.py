"""Dual-arm planning: both modes solve the shipped scenarios, and the executed motion of both
arms is free under an independent replay (the test's own kinematics and geometry)."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
from dh_reference import clearance_batch

from bpfps.dualarm import (
    DualArmOptions,
    DualStatus,
    SpaceTimeChecker,
    plan_dual,
    replay,
    straight_motion,
)
from bpfps.dualarm.replay import Motion
from bpfps.errors import JointLimitError, OptionError
from bpfps.jointspace import default_options, plan_arm
from bpfps.scenario import load_scenario
from bpfps.trajectory import (
    PUMA560_ACCELERATION_LIMITS,
    PUMA560_VELOCITY_LIMITS,
    parameterize,
)

DUAL_SCENARIOS = ["paper-table5", "arms-swap-sides", "shared-shelf", "narrow-gap"]


def independent_replay(scenario, plan, step_s=0.001) -> float:
    """The smallest clearance of the executed motion, sampled every ``step_s``, from the
    test's own DH kinematics and distances (no bpfps geometry code)."""
    motion = plan.motion
    times = np.arange(0.0, motion.duration + step_s, step_s)
    q = motion.configurations(times)
    main = scenario.robot.group("main").q_indices
    slave = scenario.robot.group("slave").q_indices
    obstacles = list(scenario.scene.obstacles.values())
    return float(
        clearance_batch(q[:, main], q[:, slave], obstacles, scenario.scene.safety_margin_m).min()
    )


@pytest.mark.parametrize("mode", ["prioritised", "composite"])
@pytest.mark.parametrize("name", DUAL_SCENARIOS)
def test_plan_dual_solves_every_dual_scenario_and_the_replay_finds_no_contact(name, mode):
    scenario = load_scenario(name)
    options = DualArmOptions(mode=mode)
    statuses = []
    for seed in range(10):
        plan = plan_dual(scenario.scene, scenario.starts, scenario.goals, options, seed)
        statuses.append(plan.status)
        if not plan.success:
            continue
        assert plan.replay.free and plan.replay.min_clearance_m > 0.0
        assert plan.replay.step_s <= 0.001 + 1e-12
        assert plan.replay.max_joint_step_rad <= 0.005 + 1e-12
        end = plan.motion.configurations(np.array([0.0, plan.duration_s]))
        for arm in ("main", "slave"):
            idx = scenario.robot.group(arm).q_indices
            np.testing.assert_allclose(end[0, idx], scenario.starts[arm], atol=1e-12)
            np.testing.assert_allclose(end[1, idx], scenario.goals[arm], atol=1e-9)
        if seed < 2:  # the independent replay is slow: two seeds of each
            assert independent_replay(scenario, plan) > 0.0
    assert statuses.count(DualStatus.SOLVED) >= 10 - (mode == "prioritised"), statuses
    assert DualStatus.REPLAY_FAILED not in statuses


def test_the_moving_main_arm_matters():
    """Planning the slave against the main arm held at its start gives a motion that
    collides once the main arm moves; prioritised planning in space-time does not."""
    scenario = load_scenario("arms-swap-sides")
    plan = plan_dual(scenario.scene, scenario.starts, scenario.goals, rng=0)
    assert plan.success and independent_replay(scenario, plan, 0.002) > 0.0
    main_traj = plan.trajectories["main"]
    static = plan_arm(
        scenario.scene,
        "slave",
        scenario.starts["slave"],
        scenario.goals["slave"],
        rng=0,
        fixed=scenario.full_configuration("start"),
    )
    assert static.success
    slave_traj = parameterize(static.path, PUMA560_VELOCITY_LIMITS, PUMA560_ACCELERATION_LIMITS)
    ignored = Motion(
        scenario.scene,
        {"main": main_traj, "slave": slave_traj},
        scenario.full_configuration("start"),
    )
    assert not replay(ignored).free


@pytest.mark.parametrize("method", ["toppra", "analytic"])
def test_trajectories_respect_limits_start_and_end_at_rest_and_pass_every_waypoint(method):
    rng = np.random.default_rng(3)
    vmax, amax = PUMA560_VELOCITY_LIMITS, PUMA560_ACCELERATION_LIMITS
    for _ in range(20):
        waypoints = rng.uniform(-2.0, 2.0, size=(int(rng.integers(2, 7)), 6))
        trajectory = parameterize(waypoints, vmax, amax, method=method)
        t = np.linspace(0.0, trajectory.duration, 40001)
        q = trajectory.position(t)
        dt = t[1] - t[0]
        velocity = np.diff(q, axis=0) / dt
        acceleration = np.diff(velocity, axis=0) / dt
        assert np.all(np.abs(velocity) <= vmax * (1 + 1e-6))
        assert np.all(np.abs(acceleration) <= amax * 1.02)  # finite differences at switches
        assert np.all(np.abs(trajectory.velocity(np.array([0.0, trajectory.duration]))) < 1e-9)
        np.testing.assert_allclose(
            trajectory.position(trajectory.waypoint_times), waypoints, atol=1e-9
        )


def test_toppra_and_the_closed_form_give_the_same_time_optimal_durations():
    rng = np.random.default_rng(4)
    vmax, amax = PUMA560_VELOCITY_LIMITS, PUMA560_ACCELERATION_LIMITS
    for _ in range(20):
        waypoints = rng.uniform(-2.0, 2.0, size=(4, 6))
        a = parameterize(waypoints, vmax, amax, method="toppra").duration
        b = parameterize(waypoints, vmax, amax, method="analytic").duration
        assert a == pytest.approx(b, rel=1e-6)


def test_the_space_time_certificate_holds_in_time_against_a_moving_main_arm():
    """Random slave edges against the main arm's trajectory: every edge certified free is
    free when the executed motion is sampled finely in time with Coal on the full model."""
    import pinocchio as pin

    scenario = load_scenario("arms-swap-sides")
    scene = scenario.scene
    plan = plan_dual(scene, scenario.starts, scenario.goals, rng=1)
    main_traj = plan.trajectories["main"]
    limits = (PUMA560_VELOCITY_LIMITS, PUMA560_ACCELERATION_LIMITS)
    checker = SpaceTimeChecker(
        scene,
        "slave",
        "main",
        main_traj,
        limits,
        main_traj.duration,
        scenario.full_configuration("start"),
    )
    robot = scene.robot
    model, gm = robot.model, scene.geometry_model
    data, gd = model.createData(), gm.createData()
    slave_bodies = {i for i, g in enumerate(gm.geometryObjects) if g.name.startswith("slave")}
    for k, pair in enumerate(gm.collisionPairs):
        if pair.first not in slave_bodies and pair.second not in slave_bodies:
            gd.deactivateCollisionPair(k)
    rng = np.random.default_rng(5)
    group = robot.group("slave")
    certified = refused = 0
    while certified < 25 or refused < 10:
        qa = rng.uniform(group.lower, group.upper)
        qb = np.clip(qa + rng.normal(scale=0.5, size=6), group.lower, group.upper)
        ta = rng.uniform(0.0, main_traj.duration * 0.7)
        window = 1.5 * max(0.2, _minimum(qb - qa))
        tb = min(ta + window, main_traj.duration)
        a, b = checker.state(qa, ta), checker.state(qb, tb)
        if not checker.is_valid(a):
            continue
        free, _ = checker.check(a, b)
        if not free:
            refused += 1
            continue
        certified += 1
        edge = np.stack([a, b])
        from bpfps.trajectory import from_timed_edges

        slave_traj = from_timed_edges(edge[:, :-1], edge[:, -1], *limits)
        for t in np.linspace(ta, tb, 400):
            q = scenario.full_configuration("start")
            q[robot.group("main").q_indices] = main_traj.position(t)
            q[group.q_indices] = slave_traj.position(t)
            k = pin.computeDistances(model, data, gm, gd, q)
            assert gd.distanceResults[k].min_distance > scene.safety_margin_m


def _minimum(delta):
    from bpfps.trajectory import minimum_duration

    return minimum_duration(delta, PUMA560_VELOCITY_LIMITS, PUMA560_ACCELERATION_LIMITS)


def test_the_straight_motion_of_table5_collides_and_reports_its_first_contact():
    scenario = load_scenario("paper-table5")
    result = replay(straight_motion(scenario.scene, scenario.starts, scenario.goals))
    assert not result.free
    contact = result.first_contact
    assert contact.time_s > 0.0 and "main" in contact.pair[0] and contact.depth_m >= 0.0


def test_plan_dual_reports_which_arm_failed_when_the_slave_cannot_move():
    """One planner iteration cannot get the slave round the main arm in arms-swap-sides."""
    scenario = load_scenario("arms-swap-sides")
    tiny = replace(default_options(max_time_s=0.05), max_iterations=1)
    options = DualArmOptions(slave=tiny, horizons=(1.0,))
    plan = plan_dual(scenario.scene, scenario.starts, scenario.goals, options, 0)
    assert plan.status is DualStatus.SLAVE_FAILED
    assert plan.message.startswith("slave arm:") and "iteration cap" in plan.message
    assert plan.motion is None and plan.replay is None and "main" in plan.trajectories


def test_plan_dual_raises_JointLimitError_for_a_goal_out_of_range():
    scenario = load_scenario("paper-table5")
    goals = {**scenario.goals, "main": scenario.goals["main"] + np.radians(400.0)}
    with pytest.raises(JointLimitError):
        plan_dual(scenario.scene, scenario.starts, goals)


def test_plan_dual_reports_a_start_in_collision_without_planning():
    import pinocchio as pin

    scenario = load_scenario("paper-table5")
    robot = scenario.robot
    data = robot.model.createData()
    pin.framesForwardKinematics(robot.model, data, scenario.full_configuration("start"))
    flange = data.oMf[robot.model.getFrameId("slave_flange")].translation
    scenario.scene.add_sphere("on_the_slave", flange, 0.05)
    plan = plan_dual(scenario.scene, scenario.starts, scenario.goals, rng=0)
    assert plan.status is DualStatus.INVALID_START
    assert "on_the_slave" in plan.message and not plan.arms


@pytest.mark.parametrize(
    "bad",
    [
        {"mode": "sideways"},
        {"horizons": (0.5,)},
        {"rounds": (0.5,)},  # the last round must give the full cap
        {"rounds": (1.0, 0.5)},  # increasing
        {"rounds": ()},
        {"rounds": (0.0, 1.0)},
        {"velocity_limits": np.zeros(6)},
        {"replay_step_s": 0.0},
    ],
)
def test_dual_arm_options_raise_OptionError_for_bad_values(bad):
    with pytest.raises(OptionError):
        DualArmOptions(**bad)


@pytest.mark.parametrize("seed", [100, 102, 105, 108])
def test_both_arms_plan_in_scenes_nobody_tuned_for(seed):
    """Seeded random boxes and spheres around the two arms, random valid starts and goals
    (both arms at once), ``plan_dual`` at the defaults: solved, and the replay of every pair
    every millisecond finds no contact."""
    scenario = load_scenario("paper-table5")
    scene = scenario.scene
    for name in list(scene.obstacles):
        scene.remove_obstacle(name)
    rng = np.random.default_rng(seed)
    for i in range(rng.integers(2, 7)):
        centre = rng.uniform([-0.2, -0.7, -0.4], [0.9, 0.7, 0.5])
        if rng.random() < 0.5:
            scene.add_box(f"b{i}", centre, rng.uniform(0.05, 0.4, 3))
        else:
            scene.add_sphere(f"s{i}", centre, rng.uniform(0.03, 0.15))
    both = scene.checker("both")
    g = both.group
    states = [q for q in rng.uniform(g.lower, g.upper, (3000, g.size)) if both.is_valid(q)]
    assert len(states) >= 2
    start, goal = states[0], states[1]
    plan = plan_dual(
        scene,
        {"main": start[:6], "slave": start[6:]},
        {"main": goal[:6], "slave": goal[6:]},
        rng=seed,
    )
    assert plan.status is DualStatus.SOLVED, plan.message
    assert plan.replay.free and plan.replay.min_clearance_m > 0.0


def test_the_minimum_duration_on_plain_floats_is_the_trapezoids_bit_for_bit():
    """minimum_duration (asked on every space-time edge) computes the vectorised
    trapezoid's duration on plain floats: the same value for every motion, NaN, zero
    limits and infinite ones included."""
    import warnings

    from bpfps.trajectory import _trapezoid, _trapezoid_time, minimum_duration

    rng = np.random.default_rng(0)
    for _ in range(3000):
        n = int(rng.integers(1, 8))
        d = rng.normal(size=n) * 10 ** rng.uniform(-8, 1)
        d[rng.random(n) < 0.3] = 0.0
        vmax, amax = rng.uniform(0.1, 5, n), rng.uniform(0.1, 10, n)
        if rng.random() < 0.1:
            d[0] = np.nan
        if rng.random() < 0.1:
            vmax[0] = 0.0
        if rng.random() < 0.1:
            amax[-1] = np.inf
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            if np.any(d):
                v, a, s1 = _trapezoid(d[None], vmax, amax)
                expected = float(_trapezoid_time(v, a, s1)[0])
            else:
                expected = 0.0
        got = minimum_duration(d, vmax, amax)
        assert got == expected or (np.isnan(got) and np.isnan(expected)), (d, vmax, amax)


@pytest.mark.parametrize("timed_edges", [False, True])
def test_a_trajectory_placed_at_one_time_is_where_its_vectorised_evaluation_puts_it(timed_edges):
    """Trajectory.position of one time (the space-time checker places the other arm so for
    every state) takes plain floats; it equals the vectorised evaluation bit for bit, before
    the start, at every phase boundary, after the end and at NaN."""
    from bpfps.trajectory import from_timed_edges, parameterize

    rng = np.random.default_rng(3)
    for _ in range(20):
        waypoints = rng.uniform(-2.0, 2.0, (int(rng.integers(2, 7)), 6))
        if timed_edges:
            times = np.cumsum(np.r_[0.0, rng.uniform(6.0, 9.0, len(waypoints) - 1)])
            trajectory = from_timed_edges(waypoints, times, np.ones(6), np.ones(6))
        else:
            trajectory = parameterize(waypoints, rng.uniform(0.5, 2, 6), rng.uniform(0.5, 3, 6))
        ends = trajectory.t0 + trajectory.dt
        times = np.r_[
            -1.0, 0.0, trajectory.t0, ends, np.nextafter(ends, 0), trajectory.duration + 1.0,
            rng.uniform(0.0, trajectory.duration, 200), np.nan,
        ]  # fmt: skip
        many = trajectory.position(times)
        for t, expected in zip(times, many, strict=True):
            got = trajectory.position(float(t))
            assert np.array_equal(got, expected, equal_nan=True), t


def test_a_space_time_checker_made_before_a_scene_change_refuses_to_answer():
    """An obstacle added after the checker was made is not in its tables: it must not call
    a state free that the new obstacle swallows. Like a scene's own checkers, every later
    query raises instead (fails closed); a new checker sees the obstacle."""
    import pinocchio as pin

    from bpfps.errors import StaleCheckerError

    scenario = load_scenario("arms-swap-sides")
    scene = scenario.scene
    plan = plan_dual(scene, scenario.starts, scenario.goals, rng=1)
    main = plan.trajectories["main"]
    limits = (PUMA560_VELOCITY_LIMITS, PUMA560_ACCELERATION_LIMITS)
    start = scenario.full_configuration("start")

    def made():
        return SpaceTimeChecker(scene, "slave", "main", main, limits, main.duration, start)

    checker = made()
    x = checker.state(scenario.starts["slave"], 0.0)
    assert checker.is_valid(x)
    robot = scene.robot
    data = robot.model.createData()
    pin.framesForwardKinematics(robot.model, data, start)
    flange = data.oMf[robot.model.getFrameId("slave_flange")].translation
    scene.add_sphere("blob", flange, 0.3)  # swallows the slave's hand at the start
    for query in (
        lambda: checker.is_valid(x),
        lambda: checker.clearance(x),
        lambda: checker.check_motion(x, x + 0.1),
        lambda: checker.extend(x, x + 0.1, 0.05, True, True),
    ):
        with pytest.raises(StaleCheckerError):
            query()
    assert not made().is_valid(x)


@pytest.mark.parametrize("mode", ["prioritised", "composite"])
def test_a_new_scenes_checkers_are_its_jobs_setup_not_its_planning(mode):
    """The first job on a scene builds the checkers and the replay's tables; that is its
    ``setup``, and a second job on the same scene finds them built and plans the same."""
    scenario = load_scenario("paper-table5")
    options = DualArmOptions(mode=mode)
    first = plan_dual(scenario.scene, scenario.starts, scenario.goals, options, rng=0)
    t = first.timings_s
    assert first.success
    assert set(t) == {"setup", "planning", "parameterization", "validation", "total"}
    assert sum(t[k] for k in t if k != "total") <= t["total"] + 1e-9
    assert t["setup"] > 0.0
    group = "both" if mode == "composite" else "main"
    assert first.arms[group].result.wall_time_s <= t["planning"] + 1e-9
    again = plan_dual(scenario.scene, scenario.starts, scenario.goals, options, rng=0)
    assert again.timings_s["setup"] < t["setup"]
    for name, arm in first.arms.items():
        assert np.array_equal(again.arms[name].path, arm.path)
    assert again.replay.min_clearance_m == first.replay.min_clearance_m
