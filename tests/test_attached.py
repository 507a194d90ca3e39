"""Objects in hand: an attached object moves with its frame, is checked, and is never
carried into an obstacle (checked with the tests' own forward kinematics and Coal)."""

from __future__ import annotations

import coal
import numpy as np
import pinocchio as pin
import pytest
from dh_reference import dh_frames, translation

from bpfps.errors import DuplicateNameError, OptionError, StaleCheckerError, UnknownNameError
from bpfps.jointspace import densify, plan_arm
from bpfps.recheck import PathRecheck
from bpfps.scenario import load_scenario
from bpfps.scene import Capsule, Sphere

ROD = Capsule([0.0, 0.0, 0.11], [0.0, 0.0, 0.35], 0.02)  # in the main flange's frame


def _rod_in_world(q_main: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The rod's segment ends in the world, from the tests' own DH product."""
    flange = dh_frames(q_main, translation(0.0, 0.5, 0.0))[-1]
    return (flange @ np.r_[ROD.start, 1.0])[:3], (flange @ np.r_[ROD.end, 1.0])[:3]


def _rod_clearance(scenario, q_main: np.ndarray) -> float:
    """The rod's smallest distance to the scenario's obstacles, minus the margin (Coal)."""
    a, b = _rod_in_world(q_main)
    axis = b - a
    z = axis / np.linalg.norm(axis)
    x = np.cross(z, [1.0, 0.0, 0.0] if abs(z[0]) < 0.9 else [0.0, 1.0, 0.0])
    x /= np.linalg.norm(x)
    rod = coal.Capsule(ROD.radius, float(np.linalg.norm(axis)))
    where = coal.Transform3s(np.c_[x, np.cross(z, x), z], 0.5 * (a + b))
    worst = np.inf
    for obstacle in scenario.scene.obstacles.values():
        shape, placement = obstacle.geometry()
        other = coal.Transform3s(placement.rotation, placement.translation)
        dist = coal.distance(
            rod, where, shape, other, coal.DistanceRequest(), coal.DistanceResult()
        )
        worst = min(worst, dist)
    return worst - scenario.scene.safety_margin_m


def test_an_object_the_bare_plan_would_carry_into_an_obstacle_is_planned_around():
    bare_scene = load_scenario("cluttered")
    start, goal, fixed = bare_scene.endpoints("main")
    bare = plan_arm(bare_scene.scene, "main", start, goal, rng=0, fixed=fixed)
    assert bare.success
    # the tests' own check: carried along the bare plan, the rod meets an obstacle
    assert min(_rod_clearance(bare_scene, q) for q in densify(bare.path, 0.01)) <= 0.0
    held = load_scenario("cluttered")
    held.scene.attach("rod", ROD, "main_flange", allowed=("main_link6",))
    checker = held.scene.checker("main", fixed=fixed)
    assert not all(
        checker.check_motion(a, b) for a, b in zip(bare.path[:-1], bare.path[1:], strict=True)
    )
    for seed in range(3):
        plan = plan_arm(held.scene, "main", start, goal, rng=seed, fixed=fixed)
        assert plan.success, plan.result.status
        assert PathRecheck(held.scene, "main", fixed).path(plan.path, 0.005).free
        assert min(_rod_clearance(held, q) for q in densify(plan.path, 0.005)) > 0.0


def test_detaching_leaves_the_object_where_the_hand_put_it_and_stales_the_checkers():
    scenario = load_scenario("cluttered")
    scene = scenario.scene
    scene.attach("rod", ROD, "main_flange", allowed=("main_link6",))
    assert "rod" in scene.attached
    checker = scene.checker("main", fixed=scenario.full_configuration("start"))
    q = scenario.full_configuration("start")
    placed = scene.detach("rod", q)
    assert "rod" not in scene.attached and "rod" in scene.obstacles
    a, b = _rod_in_world(q[scenario.robot.group("main").q_indices])
    np.testing.assert_allclose(placed.start, a, atol=1e-9)
    np.testing.assert_allclose(placed.end, b, atol=1e-9)
    with pytest.raises(StaleCheckerError):
        checker.is_valid(scenario.starts["main"])


def test_the_links_that_hold_an_object_are_allowed_by_name_only():
    scenario = load_scenario("cluttered")
    fixed = scenario.full_configuration("start")
    # at the wrist centre (the PUMA's flange frame): inside the tool capsule of main_link6
    # and the end of the forearm's, main_link4: both hold it
    touching = Sphere([0.0, 0.0, 0.06], 0.02)
    scenario.scene.attach("ball", touching, "main_flange", allowed=("main_link6", "main_link4"))
    held = scenario.scene.checker("main", fixed=fixed)
    rng = np.random.default_rng(2)
    group = held.group
    q = next(
        q for q in (rng.uniform(group.lower, group.upper) for _ in range(2000)) if held.is_valid(q)
    )
    bare = load_scenario("cluttered").scene
    bare.attach("ball", touching, "main_flange")  # the tool touches it: never valid
    assert not bare.checker("main", fixed=fixed).is_valid(q)
    pairs = {frozenset(p) for p in scenario.scene.pairs if "ball" in p}
    assert frozenset(("main_link6_0", "ball")) not in pairs
    assert frozenset(("main_link4_0", "ball")) not in pairs
    assert frozenset(("main_link2_0", "ball")) in pairs


def test_a_new_object_does_not_reuse_the_range_culling_of_another(monkeypatch):
    from bpfps.collision import pairs as pairs_module

    evaluated: list[str] = []
    real = pairs_module.range_cull

    def counting(model, geometry_model, pairs, margin, *args):
        evaluated.extend(n for name in pairs.names for n in name)
        return real(model, geometry_model, pairs, margin, *args)

    monkeypatch.setattr(pairs_module, "range_cull", counting)
    first = load_scenario("cluttered")
    fixed = first.full_configuration("start")
    first.scene.attach("thing", Sphere([0.0, 0.0, 0.14], 0.01), "main_flange")
    first.scene.checker("main", fixed=fixed)
    assert "thing" in evaluated
    scenes = []
    for radius, centre in ((0.04, 0.14), (0.01, 0.14 + 1e-12), (0.01, 0.14)):
        scene = load_scenario("cluttered", robot=first.robot).scene
        scene.attach("thing", Sphere([0.0, 0.0, centre], radius), "main_flange")
        evaluated.clear()
        scene.checker("main", fixed=fixed)
        scenes.append("thing" in evaluated)
    # another size, or a change below any printed precision: evaluated again; the same
    # object again: its verdicts reused
    assert scenes == [True, True, False]


def test_bad_attachments_are_refused():
    scene = load_scenario("cluttered").scene
    with pytest.raises(UnknownNameError):
        scene.attach("x", ROD, "no_frame")
    with pytest.raises(UnknownNameError):
        scene.attach("x", ROD, "main_flange", allowed=("no_link",))
    with pytest.raises(OptionError):
        scene.attach("x", "a rod", "main_flange")
    with pytest.raises(OptionError):
        scene.attach("x", ROD, "main_flange", grasp=np.eye(4))
    with pytest.raises(DuplicateNameError):
        scene.attach(next(iter(scene.obstacles)), ROD, "main_flange")
    scene.attach("x", ROD, "main_flange", grasp=pin.SE3.Identity())
    with pytest.raises(DuplicateNameError):
        scene.attach("x", ROD, "main_flange")
    with pytest.raises(DuplicateNameError):  # an obstacle may not take an object's name
        scene.add_sphere("x", [1.0, 1.0, 1.0], 0.1)
    with pytest.raises(UnknownNameError):
        scene.detach("nothing", load_scenario("cluttered").full_configuration("start"))
