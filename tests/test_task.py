"""Tasks: pick, carry, handover, two-handed carry and place, checked with the tests' own
forward kinematics (Pinocchio) and distances (Coal), not the planner's."""

from __future__ import annotations

import itertools
import json
import math

import coal
import numpy as np
import pinocchio as pin
import pytest

from bpfps.dualarm.io import load_plan, task_plan_to_dict, write_plan
from bpfps.dualarm.task import load_task, plan_task, shipped_tasks
from bpfps.errors import ModelFileError

HANDOVER = "puma-handover"
CARRY = "puma-box-carry"
MESHES = "baxter-handover"


@pytest.fixture(scope="module")
def handover():
    return plan_task(load_task(HANDOVER), rng=0)


@pytest.fixture(scope="module")
def carry():
    return plan_task(load_task(CARRY), rng=0)


def _pose(plan, t: float) -> pin.SE3:
    return pin.SE3(plan.motion.object_poses(np.array([t]))[0])


def test_the_shipped_tasks_are_listed():
    assert {HANDOVER, CARRY, MESHES} <= set(shipped_tasks())


def test_a_handover_between_the_arms_of_a_mesh_robot_is_free_under_our_own_check():
    """Baxter (example-robot-data's meshes as convex hulls), numeric inverse kinematics:
    the same steps as the PUMA's, checked independently at 50 ms (Coal on the hulls)."""
    plan = plan_task(load_task(MESHES), rng=1)
    assert plan.solved, plan.message
    assert [(e.kind, e.arm) for e in plan.events] == [
        ("attach", "left_arm"),
        ("handover", "right_arm"),
        ("release", "left_arm"),
        ("detach", "right_arm"),
    ]
    least, pair = _independent_clearance(plan, 0.05)
    assert least > 0.0, f"contact {pair} at {least * 1e3:.2f} mm"


def test_the_handover_is_solved_with_its_events_in_order(handover):
    assert handover.solved, handover.message
    assert [(e.kind, e.arm) for e in handover.events] == [
        ("attach", "main"),
        ("handover", "slave"),
        ("release", "main"),
        ("detach", "slave"),
    ]
    times = [e.time_s for e in handover.events]
    assert times == sorted(times)
    for a, b in itertools.pairwise(handover.segments):  # one clock, back to back
        assert b.t0 == pytest.approx(a.t0 + a.duration, abs=1e-12)
    end = handover.motion.configurations(np.array([handover.duration_s]))[0]
    start = handover.task.scenario.full_configuration("start")
    np.testing.assert_allclose(end, start, atol=1e-9)  # both arms went home


def test_the_object_moves_with_the_hand_that_holds_it(handover):
    task = handover.task
    model = task.scenario.robot.model
    data = model.createData()
    grasps = {"main": task.steps[0].grasp, "slave": task.steps[2].grasp}
    events = {e.kind: e.time_s for e in handover.events}
    place = task.steps[4].to
    times = np.linspace(0.0, handover.duration_s, 600)
    for t, q, pose in zip(
        times,
        handover.motion.configurations(times),
        handover.motion.object_poses(times),
        strict=True,
    ):
        if min(abs(t - e) for e in events.values()) < 1e-6:
            continue
        pin.framesForwardKinematics(model, data, q)
        if t < events["attach"]:
            expected = task.pose
        elif t < events["handover"]:
            expected = data.oMf[model.getFrameId("main_flange")] * grasps["main"]
        elif t < events["detach"]:
            expected = data.oMf[model.getFrameId("slave_flange")] * grasps["slave"]
        else:
            expected = place
        np.testing.assert_allclose(pose, expected.homogeneous, atol=1e-6)
    # at the handover both hands hold it where it is: the taker's grasp meets the giver's
    q = handover.motion.configurations(np.array([events["handover"]]))[0]
    pin.framesForwardKinematics(model, data, q)
    by_main = data.oMf[model.getFrameId("main_flange")] * grasps["main"]
    by_slave = data.oMf[model.getFrameId("slave_flange")] * grasps["slave"]
    np.testing.assert_allclose(by_main.homogeneous, by_slave.homogeneous, atol=1e-6)


def _independent_clearance(plan, step_s: float) -> tuple[float, tuple[str, str]]:
    """The smallest distance (m) along the task, sampled every ``step_s``, by Pinocchio's
    forward kinematics and Coal: the robot's own pairs, every robot body against every
    obstacle, and the object (placed by this function from the segment's holder) against
    the obstacles and every robot body but the segment's allowed links."""
    scene = plan.task.scenario.scene
    robot = scene.robot
    model, cm = robot.model, robot.collision_model
    data, cdata = model.createData(), cm.createData()
    obstacles = {
        name: obstacle.geometry()
        for name, obstacle in scene.obstacles.items()
        if name != plan.task.object_name
    }
    shape, shape_placement = plan.task.shape.geometry()
    request, result = coal.DistanceRequest(), coal.DistanceResult()

    def distance(g1, p1, g2, p2) -> float:
        result.clear()
        return coal.distance(g1, coal.Transform3s(p1), g2, coal.Transform3s(p2), request, result)

    least, worst = math.inf, ("", "")
    for segment in plan.segments:
        times = np.arange(0.0, segment.duration, step_s)
        for q in segment.motion.configurations(np.append(times, segment.duration)):
            pin.framesForwardKinematics(model, data, q)
            pin.updateGeometryPlacements(model, data, cm, cdata, q)
            pin.computeDistances(cm, cdata)
            for k, pair in enumerate(cm.collisionPairs):
                d = cdata.distanceResults[k].min_distance
                if d < least:
                    names = cm.geometryObjects[pair.first].name, cm.geometryObjects[pair.second]
                    least, worst = d, (names[0], names[1].name)
            if segment.holders:
                hold = segment.holders[0]
                held = data.oMf[model.getFrameId(hold.frame)] * hold.grasp
            else:
                held = segment.rest
            placed = held * shape_placement
            for k, g in enumerate(cm.geometryObjects):
                link = model.frames[g.parentFrame].name
                body = cdata.oMg[k]
                for name, (geometry, placement) in obstacles.items():
                    d = distance(g.geometry, body, geometry, placement)
                    if d < least:
                        least, worst = d, (g.name, name)
                if g.name in segment.allowed or link in segment.allowed:
                    continue
                d = distance(g.geometry, body, shape, placed)
                if d < least:
                    least, worst = d, (g.name, plan.task.object_name)
            for name, (geometry, placement) in obstacles.items():
                d = distance(shape, placed, geometry, placement)
                if d < least:
                    least, worst = d, (plan.task.object_name, name)
    return least, worst


@pytest.mark.parametrize("which", ["handover", "carry"])
def test_every_task_motion_is_free_under_our_own_kinematics_and_distances(which, request):
    plan = request.getfixturevalue(which)
    assert plan.solved, plan.message
    least, pair = _independent_clearance(plan, 0.005)
    assert least > 0.0, f"contact {pair} at {least * 1e3:.2f} mm"


def test_the_two_hands_keep_their_relative_pose_while_carrying(carry):
    assert carry.solved, carry.message
    (segment,) = [s for s in carry.segments if s.kind == "carry"]
    model = carry.task.scenario.robot.model
    data = model.createData()
    main, slave = model.getFrameId("main_flange"), model.getFrameId("slave_flange")
    times = np.arange(0.0, segment.duration, 0.001)  # every millisecond of the timed motion
    relative = None
    worst_m = worst_rad = 0.0
    for q in segment.motion.configurations(np.append(times, segment.duration)):
        pin.framesForwardKinematics(model, data, q)
        now = data.oMf[main].inverse() * data.oMf[slave]
        if relative is None:
            relative = now
        error = relative.inverse() * now
        worst_m = max(worst_m, float(np.linalg.norm(error.translation)))
        worst_rad = max(worst_rad, float(np.linalg.norm(pin.log3(error.rotation))))
    assert worst_m <= 1e-3 and worst_rad <= 0.01
    # the bound the plan reports holds, and the object went through the slot
    assert worst_m <= segment.figures["relative_error_bound_m"] + 1e-9
    assert worst_rad <= segment.figures["relative_error_bound_rad"] + 1e-9
    path = carry.motion.object_poses(np.linspace(segment.t0, segment.t0 + segment.duration, 200))
    x = path[:, 0, 3]
    assert x[0] > 0.4 and x[-1] < 0.15
    crossing = int(np.argmin(np.abs(x - 0.3)))
    assert abs(path[crossing, 2, 3]) < 0.1  # inside the slot's height


def test_a_task_is_reproducible(handover):
    again = plan_task(load_task(HANDOVER), rng=0)
    assert [s.name for s in again.segments] == [s.name for s in handover.segments]
    times = np.linspace(0.0, handover.duration_s, 50)
    np.testing.assert_array_equal(
        again.motion.configurations(times), handover.motion.configurations(times)
    )


def test_a_task_plan_is_saved_and_read_back(handover, tmp_path):
    path = write_plan(tmp_path / "plan.json", task_plan_to_dict(handover, 0))
    data = json.loads(path.read_text())
    assert data["version"] == 2 and data["mode"] == "task"
    assert [e["kind"] for e in data["task"]["events"]] == [
        "attach",
        "handover",
        "release",
        "detach",
    ]
    assert len(data["sampled"]["object_pose"]) == len(data["sampled"]["times_s"])
    loaded, scenario, motion = load_plan(path)
    assert loaded["validation"]["free"]  # replayed again, segment by segment
    times = np.linspace(0.0, handover.duration_s, 80)
    np.testing.assert_allclose(
        motion.configurations(times), handover.motion.configurations(times), atol=1e-12
    )
    np.testing.assert_allclose(
        motion.object_poses(times), handover.motion.object_poses(times), atol=1e-12
    )
    assert scenario.name == "paper-table5"


def test_a_task_plan_whose_segment_is_tampered_with_is_refused(handover, tmp_path):
    data = task_plan_to_dict(handover, 0)
    data["task"]["segments"][3]["t0_s"] += 1.0
    path = write_plan(tmp_path / "plan.json", data)
    with pytest.raises(ModelFileError, match="segments/3: starts at"):
        load_plan(path)


def _task_file(tmp_path, steps: str, object_pose="[0.5, 0.5, -0.30]") -> str:
    path = tmp_path / "task.toml"
    path.write_text(
        f"""
name = "t"
scenario = "paper-table5"
[object]
name = "rod"
capsule = {{ start = [0, 0, -0.035], end = [0, 0, 0.035], radius = 0.015 }}
pose = {{ position = {object_pose}, rpy_deg = [180, 0, 0] }}
{steps}
"""
    )
    return str(path)


PICK = """
[[steps]]
kind = "pick"
arm = "main"
grasp = { position = [0, 0, 0.13] }
"""


@pytest.mark.parametrize(
    ("steps", "match"),
    [
        ('[[steps]]\nkind = "throw"\narm = "main"\n', "kind is 'throw'; allowed: pick"),
        ('[[steps]]\nkind = "pick"\narm = "main"\n', r"\(pick\) needs grasp"),
        ('[[steps]]\nkind = "pick"\narm = "left"\ngrasp = { position = [0, 0, 0] }\n', "arm"),
        (PICK.replace("0.13] }", "0.13] }\napproach_m = 0"), r"approach_m is 0; a number in"),
        (PICK.replace("0.13] }", "0.13] }\nallowed = ['nothing']"), "no link 'nothing'"),
        (PICK.replace("0.13] }", "0.13], rpy_deg = [0, 0] }"), "rpy_deg must be three"),
        (PICK + "speed = 3\n", r"unknown keys \['speed'\]"),
    ],
)
def test_bad_task_files_are_refused_with_what_is_wrong(tmp_path, steps, match):
    with pytest.raises(ModelFileError, match=match):
        load_task(_task_file(tmp_path, steps))


def test_a_segment_that_cannot_be_planned_names_itself_and_why(tmp_path):
    unreachable = PICK + (
        '[[steps]]\nkind = "carry"\narm = "main"\nto = { position = [3.0, 0.0, 0.0] }\n'
    )
    plan = plan_task(load_task(_task_file(tmp_path, unreachable)), rng=0)
    assert not plan.solved
    assert plan.message.startswith("1 carry main: to the pose: no goal for main")
    assert len(plan.segments) == 2  # the pick's two segments were planned
    misuse = '[[steps]]\nkind = "release"\narm = "main"\n'
    plan = plan_task(load_task(_task_file(tmp_path, misuse)), rng=0)
    assert not plan.solved and "main does not hold rod" in plan.message


def test_bpfps_task_writes_a_plan_that_replays(tmp_path):
    from bpfps.cli import main

    out = tmp_path / "out"
    assert main(["task", HANDOVER, "--out", str(out)]) == 0
    assert (out / "plan.json").is_file() and (out / "joints.png").is_file()
    assert main(["replay", str(out / "plan.json"), "--out", str(tmp_path / "r.html")]) == 0
    assert (tmp_path / "r.html").stat().st_size > 100_000


def test_the_replay_draws_the_object_where_the_hand_holds_it(handover):
    from bpfps import viz

    drawing = viz.task_plan_drawing(handover, seed=0)
    (body,) = drawing.bodies
    assert body.name == "rod"
    np.testing.assert_allclose(body.poses, handover.motion.object_poses(drawing.times), atol=1e-12)
    assert any("handover (slave)" in line for line in drawing.caption)


def test_the_independent_check_sees_the_object(handover):
    """Without its allowed links the rod in the hand touches the tool's capsule: the
    check above would say so (it is not blind to the object)."""
    import dataclasses
    from types import SimpleNamespace

    held = [s for s in handover.segments if s.holders]
    strict = [dataclasses.replace(s, allowed=()) for s in held[:1]]
    least, pair = _independent_clearance(SimpleNamespace(task=handover.task, segments=strict), 0.05)
    assert least <= 0.0 and "rod" in pair


def test_a_task_plan_exports_for_a_controller_on_one_clock(handover, tmp_path):
    import yaml

    from bpfps.dualarm.export import export_plan

    path = write_plan(tmp_path / "plan.json", task_plan_to_dict(handover, 0))
    written = export_plan(path, "yaml", tmp_path)
    messages = yaml.safe_load(written.read_text())
    data = json.loads(path.read_text())
    for arm in ("main", "slave"):
        points = messages[f"/{arm}/joint_trajectory"]["points"]
        assert len(points) == len(data["sampled"]["times_s"])
        np.testing.assert_allclose(
            [p["positions"] for p in points], data["sampled"][f"{arm}_rad"], atol=1e-12
        )


def test_a_task_without_an_object_chains_a_planned_motion_and_a_straight_insert(tmp_path):
    """An approach pose, then straight down 8 cm (the tests' own forward kinematics: the
    flange's orientation kept, its path a straight line within 1 mm every millisecond),
    then a configuration, all on one clock."""
    path = tmp_path / "insert.toml"
    path.write_text(
        """
name = "insert"
scenario = "paper-table5"
[[steps]]
kind = "move"
arm = "main"
to = { position = [0.45, 0.45, -0.05], rpy_deg = [180, 0, 0] }
[[steps]]
kind = "line"
arm = "main"
by = [0.0, 0.0, -0.08]
[[steps]]
kind = "move"
arm = "slave"
to_deg = [-150, -225, 0, 180, 135, -30]
"""
    )
    plan = plan_task(load_task(str(path)), rng=0)
    assert plan.solved, plan.message
    assert [s.kind for s in plan.segments] == ["free", "straight", "free"] and not plan.events
    model = plan.task.scenario.robot.model
    data = model.createData()
    flange = model.getFrameId("main_flange")
    line = plan.segments[1]
    times = np.arange(0.0, line.duration, 0.001)
    points, rotations = [], []
    for q in line.motion.configurations(np.append(times, line.duration)):
        pin.framesForwardKinematics(model, data, q)
        points.append(data.oMf[flange].translation.copy())
        rotations.append(data.oMf[flange].rotation.copy())
    a, b = points[0], points[-1]
    np.testing.assert_allclose(a, [0.45, 0.45, -0.05], atol=1e-6)
    np.testing.assert_allclose(b - a, [0.0, 0.0, -0.08], atol=1e-6)
    d = (b - a) / np.linalg.norm(b - a)
    off = max(np.linalg.norm((p - a) - ((p - a) @ d) * d) for p in points)
    assert off <= 1e-3
    np.testing.assert_allclose(rotations[-1], pin.rpy.rpyToMatrix(np.pi, 0.0, 0.0), atol=1e-6)
    end = plan.motion.configurations(np.array([plan.duration_s]))[0]
    np.testing.assert_allclose(
        np.degrees(end[plan.task.scenario.robot.group("slave").q_indices]),
        [-150, -225, 0, 180, 135, -30],
        atol=1e-9,
    )


@pytest.mark.parametrize(
    ("steps", "match"),
    [
        ('[[steps]]\nkind = "move"\narm = "main"\n', r"needs to \(a pose\) or to_deg"),
        ('[[steps]]\nkind = "move"\narm = "main"\nto_deg = [0, 0]\n', "to_deg must be 6"),
        ('[[steps]]\nkind = "line"\narm = "main"\nby = [0, 0, 0]\n', "more than 0"),
        (
            '[[steps]]\nkind = "pick"\narm = "main"\ngrasp = { position = [0, 0, 0] }\n',
            r"needs an \[object\]",
        ),
    ],
)
def test_bad_motion_steps_are_refused(tmp_path, steps, match):
    path = tmp_path / "t.toml"
    path.write_text(f'name = "t"\nscenario = "paper-table5"\n{steps}')
    with pytest.raises(ModelFileError, match=match):
        load_task(str(path))


def test_a_scenario_with_steps_is_planned_by_bpfps_plan_and_replays(tmp_path, capsys):
    """A scenario file's [[steps]] (paper-table5-insert: an approach pose, a straight line
    down, home) run by ``bpfps plan``; the plan.json is a task plan that replays."""
    from bpfps.cli import main

    out = tmp_path / "out"
    assert main(["plan", "paper-table5-insert", "--out", str(out)]) == 0
    text = capsys.readouterr().out
    assert "3 segments" in text and "straight" in text
    data = json.loads((out / "plan.json").read_text())
    assert data["mode"] == "task" and data["task"]["object"] is None
    assert [s["kind"] for s in data["task"]["segments"]] == ["free", "straight", "free"]
    loaded, _, motion = load_plan(out / "plan.json")
    assert loaded["validation"]["free"] and motion.duration == pytest.approx(
        data["figures"]["duration_s"]
    )


def test_a_scenarios_steps_move_nothing_in_hand(tmp_path):
    path = tmp_path / "s.toml"
    path.write_text(
        'name = "s"\n[groups.main]\nstart_deg = [0, -45, 0, 0, 0, 0]\n'
        '[[steps]]\nkind = "pick"\narm = "main"\ngrasp = { position = [0, 0, 0] }\n'
    )
    with pytest.raises(ModelFileError, match="move, line and home"):
        load_task(str(path))


def test_an_approach_tries_fresh_goals_when_the_nearest_have_no_straight_line(monkeypatch):
    """Baxter's seed 15: from none of the six goals nearest the start does the straight
    approach of the first pick stay within the wrist's range; fresh goal sets give one
    that does, and the task is solved. Goals already tried are not tried again."""
    from bpfps.dualarm import task as task_module

    tried: list[np.ndarray] = []
    real = task_module.cartesian_move

    def counting(scene, arm, q, *args, **kwargs):
        tried.append(np.array(q))
        return real(scene, arm, q, *args, **kwargs)

    monkeypatch.setattr(task_module, "cartesian_move", counting)
    plan = plan_task(load_task(MESHES), rng=15)
    assert plan.solved, plan.message
    first = tried[: task_module.VIA_GOALS + 1]  # the first pick's approach
    assert len(first) == task_module.VIA_GOALS + 1
    assert all(np.abs(a - b).max() > 1e-3 for a, b in itertools.combinations(first, 2))
