"""Cartesian moves: the flange on its line (the tests' own DH product, every 1 ms of the
timed motion), every segment free under an independent re-check, and the fraction and
reason when the line is blocked."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest
from dh_reference import dh_frames, translation

from bpfps.cartesian import cartesian_move
from bpfps.errors import OptionError, UnknownNameError
from bpfps.recheck import PathRecheck
from bpfps.scenario import load_scenario
from bpfps.trajectory import group_limits, parameterize


def _main(q):
    return dh_frames(q, translation(0.0, 0.5, 0.0))[-1]


def _slave(q):
    return dh_frames(q, translation(0.0, -0.5, 0.0), mirror=True)[-1]


def _off_line(p, a, b) -> float:
    d = b - a
    t = min(max(float((p - a) @ d) / float(d @ d), 0.0), 1.0)
    return float(np.linalg.norm(p - (a + t * d)))


@pytest.fixture(scope="module")
def cluttered():
    return load_scenario("cluttered")


def _flanges(scenario):
    model = scenario.robot.model
    data = model.createData()
    pin.framesForwardKinematics(model, data, scenario.full_configuration("start"))
    return (
        pin.SE3(data.oMf[model.getFrameId("main_flange")]),
        pin.SE3(data.oMf[model.getFrameId("slave_flange")]),
    )


def test_the_flange_stays_on_its_line_at_every_millisecond_of_the_timed_move(cluttered):
    main, _ = _flanges(cluttered)
    fixed = cluttered.full_configuration("start")
    end = pin.SE3(main.rotation, main.translation + np.array([0.0, 0.0, -0.1]))
    move = cartesian_move(
        cluttered.scene, "main", cluttered.starts["main"], {"main_flange": end}, fixed
    )
    assert move.complete and move.fraction == 1.0, move.detail
    assert move.deviation_m <= move.deviation_bound_m <= 0.001
    reached = _main(move.path[-1])
    np.testing.assert_allclose(reached[:3, 3], end.translation, atol=1e-6)
    np.testing.assert_allclose(reached[:3, :3], end.rotation, atol=1e-6)
    assert PathRecheck(cluttered.scene, "main", fixed).path(move.path, 0.005).free
    vmax, amax = group_limits(cluttered.robot, "main")
    timed = parameterize(move.path, vmax, amax)
    times = np.arange(0.0, timed.duration, 0.001)
    worst = max(
        _off_line(_main(q)[:3, 3], main.translation, end.translation) for q in timed.position(times)
    )
    assert worst <= 0.001


def test_a_blocked_line_stops_at_the_last_free_waypoint_and_says_why():
    shelf = load_scenario("shelf")
    main, _ = _flanges(shelf)
    fixed = shelf.full_configuration("start")
    end = pin.SE3(main.rotation, main.translation + np.array([0.0, 0.0, -0.1]))
    move = cartesian_move(shelf.scene, "main", shelf.starts["main"], {"main_flange": end}, fixed)
    assert move.reason == "collision" and "shelf_bottom" in move.detail
    assert 0.0 < move.fraction < 1.0
    assert PathRecheck(shelf.scene, "main", fixed).path(move.path, 0.005).free
    last = _main(move.path[-1])[:3, 3]
    expected = main.translation + move.fraction * (end.translation - main.translation)
    np.testing.assert_allclose(last, expected, atol=1e-6)


def test_both_arms_move_together_and_keep_their_relative_pose(cluttered):
    main, slave = _flanges(cluttered)
    fixed = cluttered.full_configuration("start")
    both = np.concatenate([cluttered.starts["main"], cluttered.starts["slave"]])
    shift = pin.SE3(np.eye(3), np.array([0.0, 0.0, -0.05]))
    move = cartesian_move(
        cluttered.scene,
        "both",
        both,
        {"main_flange": shift * main, "slave_flange": shift * slave},
        fixed,
        together=True,
    )
    assert move.complete, move.detail
    assert PathRecheck(cluttered.scene, "both", fixed).path(move.path, 0.005).free
    vmax, amax = group_limits(cluttered.robot, "both")
    timed = parameterize(move.path, vmax, amax)  # one clock: both start and end together
    relative = np.linalg.inv(main.homogeneous) @ slave.homogeneous
    for q in timed.position(np.arange(0.0, timed.duration, 0.001)):
        m, s = _main(q[:6]), _slave(q[6:])
        assert _off_line(m[:3, 3], main.translation, (shift * main).translation) <= 0.001
        assert _off_line(s[:3, 3], slave.translation, (shift * slave).translation) <= 0.001
        assert np.abs((np.linalg.inv(m) @ s)[:3, 3] - relative[:3, 3]).max() <= 0.002


def test_bad_moves_are_refused(cluttered):
    main, _ = _flanges(cluttered)
    q = cluttered.starts["main"]
    scene = cluttered.scene
    with pytest.raises(OptionError, match="deviation_m"):
        cartesian_move(scene, "main", q, {"main_flange": main}, deviation_m=0.0)
    with pytest.raises(OptionError, match="ends"):
        cartesian_move(scene, "main", q, {})
    with pytest.raises(OptionError, match="ends"):
        cartesian_move(scene, "main", q, {"main_flange": np.eye(4)})
    with pytest.raises(UnknownNameError):
        cartesian_move(scene, "main", q, {"no_frame": main})
    both = np.concatenate([cluttered.starts["main"], cluttered.starts["slave"]])
    with pytest.raises(OptionError, match="together"):  # the slave asked to go elsewhere
        cartesian_move(
            scene, "both", both, {"main_flange": main, "slave_flange": main}, together=True
        )
    still = cartesian_move(scene, "main", q, {"main_flange": main})  # already there
    assert still.complete and len(still.path) == 1


def test_a_line_beyond_a_joint_range_stops_there_and_whole_stops_at_once():
    from bpfps.ik import PoseTarget, solve_ik

    table5 = load_scenario("paper-table5")
    fixed = table5.full_configuration("start")
    down = pin.rpy.rpyToMatrix(np.pi, 0.0, 0.0)
    place = pin.SE3(down, np.array([0.5, -0.5, -0.17]))
    above = pin.SE3(down, place.translation + np.array([0.0, 0.0, 0.06]))
    goals = solve_ik(
        table5.scene,
        "slave",
        PoseTarget("slave_flange", place.translation, down),
        fixed=fixed,
        rng=0,
    )
    limited = []
    for q in goals.configurations:
        at = fixed.copy()
        at[table5.robot.group("slave").q_indices] = q
        move = cartesian_move(table5.scene, "slave", q, {"slave_flange": above}, at)
        if move.reason == "joint limits":
            limited.append((q, at, move))
    assert limited, "a configuration whose line leaves a joint range"
    q, at, move = limited[0]
    assert 0.0 <= move.fraction < 1.0 and "would be" in move.detail
    quick = cartesian_move(table5.scene, "slave", q, {"slave_flange": above}, at, whole=True)
    assert quick.reason == "joint limits" and not quick.complete
    assert quick.fraction <= move.fraction and len(quick.path) <= len(move.path)
