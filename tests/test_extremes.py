"""Extreme numbers: a safety check fails closed.

A scene's magnitudes are bounded (±1000 m, see ``bpfps.scene.MAX_EXTENT_M``), so every
distance the toolkit computes from a scene is finite. Two things are tested here:

- at the bound, with obstacles as large and as far as a scene allows, the checkers agree
  with the tests' own geometry (tests/dh_reference.py, no bpfps code, no Coal): a state they
  call free is free;
- beyond it, where the arithmetic overflows (a sphere of radius 1.1e300 m at 1e300 m, put
  into the kernel's tables directly, since no scene accepts it), the kernel's answer is
  "not free": an inf or a NaN in a distance or a bound is a contact.
"""

from __future__ import annotations

import os

import numpy as np
import pytest
from dh_reference import clearance_batch
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from bpfps.collision import kernel
from bpfps.scenario import load_scenario
from bpfps.scene import MAX_EXTENT_M, Capsule, Sphere

EXAMPLES = int(os.environ.get("BPFPS_FUZZ", "12"))
LIMIT = MAX_EXTENT_M

far = st.floats(-LIMIT, LIMIT)
point = st.tuples(far, far, far).map(np.array)
radius = st.floats(1e-3, LIMIT)
obstacle = st.one_of(
    st.builds(Sphere, point, radius),
    st.builds(Capsule, point, point, radius),
    # at the bound, just touching the workspace: a huge sphere whose surface passes near it
    st.builds(
        lambda d, r, gap: Sphere(d / np.linalg.norm(d) * (r + gap), r),
        st.tuples(st.floats(-1, 1), st.floats(-1, 1), st.floats(0.1, 1)).map(np.array),
        st.floats(100.0, LIMIT - 2.0),
        st.floats(0.2, 1.5),
    ),
)


@pytest.fixture(scope="module")
def scenario():
    return load_scenario("paper-table5")


@settings(
    max_examples=EXAMPLES,
    deadline=None,
    suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow],
)
@given(
    obstacles=st.lists(obstacle, min_size=1, max_size=3),
    seed=st.integers(0, 2**31 - 1),
)
@pytest.mark.parametrize("backend", ["auto", "coal"])
def test_at_the_bound_a_state_called_free_is_free(scenario, backend, obstacles, seed):
    scene = scenario.scene
    scene.clear_obstacles()
    for k, o in enumerate(obstacles):
        scene.add_obstacle(f"o{k}", o)
    slave = scenario.starts["slave"]
    checker = scene.checker("main", fixed=scenario.full_configuration("start"), backend=backend)
    rng = np.random.default_rng(seed)
    group = checker.group
    qs = rng.uniform(group.lower, group.upper, size=(64, 6))
    truth = clearance_batch(qs, np.broadcast_to(slave, qs.shape), obstacles, 0.0)
    for q, clearance in zip(qs, truth, strict=True):
        if checker.is_valid(q):
            assert clearance > -1e-6, (q, clearance, obstacles)


def _overflowing(checker) -> tuple:
    """The checker's kernel tables with its one obstacle made a sphere of radius 1.1e300 m
    centred 1e300 m away: it encloses the robot, and every distance to it overflows."""
    geo = checker.backend.geo
    bd = geo.bd.copy()
    row = checker.names.index("o0")
    assert any(row in pair for pair in geo.pr.tolist()), "the obstacle must be checked"
    bd[row, 3:9] = (1e300, 0.0, 0.0, 1e300, 0.0, 0.0)
    bd[row, 2] = 1.1e300
    return geo._replace(bd=bd)


def test_an_overflowing_distance_is_a_contact_in_the_kernel(scenario):
    scene = scenario.scene
    scene.clear_obstacles()
    scene.add_sphere("o0", [0.5, 0.3, 0.5], 0.05)  # within reach, so checked; free here
    checker = scene.checker("main", fixed=scenario.full_configuration("start"))
    assert checker.backend_name == "kernel"
    q = scenario.starts["main"]
    assert checker.is_valid(q)
    geo = _overflowing(checker)
    assert not kernel.is_free_at(*geo, checker.full(q).copy())
    out = np.empty(geo.cls.shape[0])  # one clearance per class
    kernel.clearances_into(*geo, checker.full(q).copy(), out)
    assert not np.all(out > 0.0), out  # no clearance from an overflow
    minima = kernel.batch_min_clearance(geo, checker.full_batch(q[None]))
    assert not minima[0] > 0.0, minima


def test_an_overflowing_distance_certifies_no_motion(scenario):
    """The certified march on the overflowing tables proves nothing: not a motion, not a
    state, not an extension."""
    scene = scenario.scene
    scene.clear_obstacles()
    scene.add_sphere("o0", [0.5, 0.3, 0.5], 0.05)
    checker = scene.checker("main", fixed=scenario.full_configuration("start"))
    q = scenario.starts["main"]
    toward = q + 0.05
    assert checker.check_motion(q, toward)
    checker.backend.geo = _overflowing(checker)
    assert not checker.is_valid(q)
    assert not checker.check_motion(q, toward)
    assert checker.advance(q, toward) == 0.0
    new, _ = checker.extend(q, toward, 0.05, True, True)
    assert new is None or np.allclose(new, q)
