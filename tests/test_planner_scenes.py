"""An independent path check shared by the planner tests, and checks of the test scenes."""

from __future__ import annotations

import itertools

import numpy as np

from bpfps.planner import cup_trap_problem, enclosed_goal_problem


def path_collides_sampled(
    path: np.ndarray, centres: np.ndarray, radii: np.ndarray, resolution: float = 0.1
) -> bool:
    """True when some point sampled every ``resolution`` (mm) along the path is inside a ball.

    Written with numpy only, independent of the planners' checker.
    """
    for a, b in itertools.pairwise(path):
        n = max(2, int(np.ceil(np.linalg.norm(b - a) / resolution)) + 1)
        pts = a + np.linspace(0.0, 1.0, n)[:, None] * (b - a)
        d = np.linalg.norm(pts[:, None, :] - centres[None, :, :], axis=2)
        if np.any(d <= radii[None, :]):
            return True
    return False


def _uncovered_distance(centres: np.ndarray, centre: np.ndarray, radius: float, min_axis: float):
    gen = np.random.default_rng(0)
    v = gen.normal(size=(20000, 3))
    v /= np.linalg.norm(v, axis=1)[:, None]
    surface = centre + radius * v[v[:, 0] >= min_axis]
    d = np.linalg.norm(surface[:, None, :] - centres[None, :, :], axis=2)
    return float(d.min(axis=1).max())


def test_cup_trap_wall_has_no_hole() -> None:
    problem = cup_trap_problem()
    # every point of the wall's mid-surface lies well inside some ball (r = 8 mm)
    assert _uncovered_distance(problem.checker.centres, problem.start, 25.0, -0.3) < 5.0
    assert problem.checker.is_valid(problem.start)
    assert not problem.checker.check_motion(problem.start, problem.goal)


def test_enclosed_goal_hollow_is_closed() -> None:
    problem = enclosed_goal_problem()
    assert _uncovered_distance(problem.checker.centres, problem.goal, 25.0, -1.0) < 5.0
    assert problem.checker.is_valid(problem.goal)
