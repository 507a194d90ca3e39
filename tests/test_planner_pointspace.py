"""The point-among-spheres checker and the paper's two point problems."""

from __future__ import annotations

import numpy as np
import pytest

from bpfps.errors import OptionError, OutOfBoundsError
from bpfps.planner import (
    TABLE3_SPHERES,
    TABLE4_SPHERES,
    PointSphereChecker,
    sphere_problem,
    table3_problem,
    table4_problem,
)


@pytest.mark.parametrize("spheres", [TABLE3_SPHERES, TABLE4_SPHERES], ids=["E1", "E2"])
@pytest.mark.parametrize("fast", [True, False], ids=["float-path", "numpy-path"])
def test_check_motion_matches_dense_sampling(spheres: tuple, fast: bool) -> None:
    centres, radii = spheres
    checker = PointSphereChecker(centres, radii)
    checker._fast = fast  # exercise both implementations
    gen = np.random.default_rng(3)
    disagreements = 0
    for _ in range(400):
        a = gen.uniform(0, 200, 3)
        b = a + gen.normal(size=3) * gen.uniform(1, 60)
        ts = np.linspace(0, 1, 2001)[:, None]
        pts = a + ts * (b - a)
        sampled_free = bool(
            np.all(np.linalg.norm(pts[:, None] - centres[None], axis=2) > radii[None])
        )
        disagreements += checker.check_motion(a, b) != sampled_free
    # exact and sampled differ only for grazing segments, which random ones almost never are
    assert disagreements == 0


def test_clearance_and_repulsion_are_consistent() -> None:
    centres, radii = TABLE4_SPHERES
    checker = PointSphereChecker(centres, radii, margin_mm=2.0)
    q = np.array([100.0, 100.0, 140.0])  # 40 mm above sphere 0 (r = 30)
    assert checker.clearance(q) == pytest.approx(8.0)
    np.testing.assert_allclose(checker.repulsion(q), [0.0, 0.0, 1.0])
    assert checker.is_valid(q)
    assert not checker.is_valid(np.array([100.0, 100.0, 131.0]))  # inside the margin
    assert checker.queries == 4


def test_point_sphere_checker_raises_option_error_if_radius_negative() -> None:
    with pytest.raises(OptionError) as info:
        PointSphereChecker(np.zeros((1, 3)), np.array([-1.0]))
    assert info.value.value == [-1.0]


def test_point_sphere_checker_raises_option_error_if_margin_nan() -> None:
    with pytest.raises(OptionError, match="margin_mm"):
        PointSphereChecker(np.zeros((1, 3)), np.array([1.0]), margin_mm=float("nan"))


@pytest.mark.parametrize("make", [table3_problem, table4_problem], ids=["E1", "E2"])
def test_paper_problems_block_the_straight_line(make) -> None:
    problem = make()
    assert problem.checker.is_valid(problem.start)
    assert problem.checker.is_valid(problem.goal)
    assert not problem.checker.check_motion(problem.start, problem.goal)


def test_table3_has_five_spheres() -> None:
    assert table3_problem().checker.centres.shape == (5, 3)


def test_sphere_problem_raises_out_of_bounds_error_if_start_outside_box() -> None:
    with pytest.raises(OutOfBoundsError) as info:
        sphere_problem(*TABLE4_SPHERES, start=np.array([10.0, -5.0, 10.0]))
    assert info.value.index == 1
    assert info.value.value == -5.0
