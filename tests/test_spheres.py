"""Fitted spheres (``load_robot(..., spheres=N)``): they contain the bodies, so the kernel
plans on them and every plan is free for the real meshes."""

from __future__ import annotations

import numpy as np
import pytest

from bpfps.collision.bounds import _elements, shape_points
from bpfps.collision.spheres import SLACK_M, enclosing_ball, sphere_cover, subdivide
from bpfps.errors import ModelFileError, OptionError
from bpfps.jointspace import plan_arm
from bpfps.model import load_example_robot
from bpfps.recheck import PathRecheck
from bpfps.scenario import load_scenario


def surface_points(triangles: np.ndarray, n: int, rng: np.random.Generator) -> np.ndarray:
    """Uniform points on the triangles (the test's own barycentric sampling)."""
    pick = rng.integers(0, triangles.shape[0], n)
    u, v = rng.random(n), rng.random(n)
    flip = u + v > 1.0
    u[flip], v[flip] = 1.0 - u[flip], 1.0 - v[flip]
    t = triangles[pick]
    return t[:, 0] + u[:, None] * (t[:, 1] - t[:, 0]) + v[:, None] * (t[:, 2] - t[:, 0])


def inside_union(points, centres, radii) -> np.ndarray:
    d2 = ((points[:, None, :] - centres[None, :, :]) ** 2).sum(axis=2)
    return (d2 <= (radii[None, :] + SLACK_M) ** 2).any(axis=1)


def test_a_ball_contains_its_points_and_subdivision_keeps_the_surface():
    rng = np.random.default_rng(3)
    pts = rng.normal(size=(500, 3))
    centre, radius = enclosing_ball(pts)
    assert np.linalg.norm(pts - centre, axis=1).max() <= radius
    tri = rng.random((20, 3, 3))
    pieces = subdivide(tri, 0.05)

    def area(t):
        return 0.5 * np.linalg.norm(np.cross(t[:, 1] - t[:, 0], t[:, 2] - t[:, 0]), axis=1).sum()

    assert pieces.shape[0] > tri.shape[0]
    assert area(pieces) == pytest.approx(area(tri), rel=1e-9)
    edges = np.linalg.norm(pieces[:, 1] - pieces[:, 0], axis=1)
    assert edges.max() <= 0.05


@pytest.mark.parametrize("count", [1, 4, 16])
def test_the_spheres_of_every_panda_link_contain_its_mesh_surface(count):
    robot = load_example_robot("panda")
    rng = np.random.default_rng(count)
    for body in robot.collision_model.geometryObjects:
        if body.parentJoint == 0:
            continue
        triangles, depth = _elements(body.geometry, shape_points(body.geometry))
        centres, radii = sphere_cover(triangles, count, np.random.default_rng(0), depth)
        assert 1 <= centres.shape[0] <= count
        points = surface_points(triangles, 3000, rng)
        points = np.concatenate([points, triangles.reshape(-1, 3)])  # every vertex too
        assert inside_union(points, centres, radii).all(), body.name


def test_fitting_is_reproducible_and_refuses_bad_counts():
    a = load_example_robot("ur5", spheres=4).collision_model.geometryObjects
    b = load_example_robot("ur5", spheres=4).collision_model.geometryObjects
    assert [g.name for g in a] == [g.name for g in b]
    for x, y in zip(a, b, strict=True):
        np.testing.assert_array_equal(x.placement.translation, y.placement.translation)
    for bad in (0, 65, True, 2.5, "8"):
        with pytest.raises(OptionError, match="spheres"):
            load_example_robot("ur5", spheres=bad)
    with pytest.raises(OptionError, match="spheres"):
        load_example_robot("ur5", spheres=8, capsules=True)
    with pytest.raises(OptionError, match="spheres"):
        sphere_cover(np.zeros((1, 3, 3)), 0, np.random.default_rng(0))


def _fitted(tmp_path, name: str, count: int | None):
    """A shipped mesh scenario on the meshes, with ``count`` spheres fitted (None: none)."""
    from pathlib import Path

    import bpfps

    text = (Path(bpfps.__file__).parent / "scenarios" / f"{name}.toml").read_text()
    text = text.replace("convex = true\n", "")
    if count is not None:
        text = text.replace("[robot]\n", f"[robot]\nspheres = {count}\n")
    path = tmp_path / f"{name}-spheres-{count}.toml"
    path.write_text(text.replace('name = "', 'name = "fitted-', 1))
    return load_scenario(str(path))


def _meshes(tmp_path):
    """ur5-crates on the robot's meshes as they are (no hulls, no spheres)."""
    return _fitted(tmp_path, "ur5-crates", None)


def test_configurations_free_on_the_spheres_are_free_on_the_meshes(tmp_path):
    fitted = _fitted(tmp_path, "ur5-crates", 16)
    group = fitted.group
    _, _, fixed = fitted.endpoints(group)
    checker = fitted.scene.checker(group, fixed)
    assert checker.capabilities.extend is not None  # the compiled kernel covers it
    meshes = _meshes(tmp_path).scene.checker(group, fixed, backend="coal")
    rng = np.random.default_rng(5)
    lower, upper = checker.group.lower, checker.group.upper
    free = 0
    for _ in range(300):
        q = lower + rng.random(lower.size) * (upper - lower)
        if checker.is_valid(q):
            free += 1
            assert meshes.is_valid(q), q
    assert free > 30


def test_a_plan_on_fitted_spheres_is_free_for_the_meshes(tmp_path):
    fitted = _fitted(tmp_path, "ur5-crates", 16)
    group = fitted.group
    start, goal, fixed = fitted.endpoints(group)
    meshes = _meshes(tmp_path)
    for seed in range(2):
        plan = plan_arm(fitted.scene, group, start, goal, rng=seed, fixed=fixed)
        assert plan.success, plan.result.status
        recheck = PathRecheck(meshes.scene, group, fixed).path(plan.path, 0.005)
        assert recheck.free


def test_a_scenario_names_its_sphere_count(tmp_path):
    path = tmp_path / "bad.toml"
    path.write_text('name = "bad"\n[robot]\nexample = "ur5"\nspheres = "many"\n')
    with pytest.raises(ModelFileError, match="spheres"):
        load_scenario(str(path))


def test_bpfps_robot_plans_a_robot_on_fitted_spheres_with_the_kernel(capsys):
    from bpfps.cli import main

    assert main(["robot", "ur5", "--spheres", "4", "--plans", "1"]) == 0
    out = capsys.readouterr().out
    assert "back-end kernel" in out and "1 solved" in out and "0 failing" in out
    assert main(["robot", "ur5", "--spheres", "0"]) == 2
    assert "spheres" in capsys.readouterr().err
