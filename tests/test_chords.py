"""The swept certificate (``kernel.sweep_certify``): its deviation bound, its soundness near
contact, and what it proves beside the march."""

from __future__ import annotations

import os

import numpy as np
import pytest
from sampling import near_contact_segments

from bpfps.collision import kernel
from bpfps.recheck import PathRecheck
from bpfps.scenario import load_scenario

#: Segments re-checked near contact (``BPFPS_FUZZ=1``: the marked run's 10,000).
NEAR_SEGMENTS = 10_000 if os.environ.get("BPFPS_FUZZ") else 60


@pytest.fixture(scope="module")
def bin_scenario():
    return load_scenario("panda-spheres-bin")


def _bound_of(geo) -> np.ndarray:
    """The bound row holding each body row (a primitive's ball, or itself)."""
    bound = np.arange(geo.bd.shape[0])
    for c in range(geo.cls.shape[0]):
        start, end = geo.cls[c, 2], geo.cls[c, 3]
        bound[geo.pr[start:end, 0]] = geo.cls[c, 0]
        bound[geo.pr[start:end, 1]] = geo.cls[c, 1]
    return bound


def _placed(geo, ctx, q, world):
    kernel.forward(geo.jt, q, ctx.rot, ctx.pos)
    kernel.place_bodies(geo.bd, ctx.rot, ctx.pos, world)
    return 0.5 * (world[:, 0:3] + world[:, 3:6])  # every segment's middle (spheres: centre)


@pytest.mark.parametrize("name", ["panda-spheres-bin", "baxter-spheres-bookshelf"])
def test_a_bodys_points_stray_from_their_chords_no_farther_than_the_deviation_bound(name):
    """Along straight joint motions of every length, each sphere's centre stays within the
    bound of its body row (its ball's) from the chord between its two end positions, at
    every sampled parameter; and the bound is tight enough that one a third its size would
    be broken (the test can fail)."""
    scenario = load_scenario(name)
    checker = scenario.scene.checker(scenario.group)
    geo, g = checker.backend.geo, checker.group
    assert kernel.sweeps(geo)
    moving = np.flatnonzero((geo.bd[:, 0] >= 0) & (geo.bd[:, 1] == 0))
    bound = _bound_of(geo)
    all_classes = np.ones(geo.cls.shape[0], dtype=np.bool_)
    rng = np.random.default_rng(4)
    s = np.linspace(0.0, 1.0, 101)
    worst = 0.0
    for _ in range(40):  # lengths up to 2.5 rad: the bound is quadratic in them
        qa = rng.uniform(g.lower, g.upper)
        d = rng.normal(size=g.size)
        qb = np.clip(qa + rng.uniform(0.05, 2.5) * d / np.linalg.norm(d), g.lower, g.upper)
        a, b = checker.full(qa).copy(), checker.full(qb).copy()
        ctx = kernel.segment_context(geo, a, b)
        kernel.ensure_bounds(geo, ctx.delta, ctx.rates, ctx.growth, ctx.ready)
        n = kernel.needed_rows(geo.bound, all_classes, ctx.seen, ctx.rows)
        levers = []
        centres = []
        for q in (a, b):
            world = np.empty((geo.bd.shape[0], kernel.WORLD_COLUMNS))
            lever = np.zeros_like(ctx.lever)
            centres.append(_placed(geo, ctx, q, world))
            kernel.levers(
                geo.jt, geo.bd, geo.reach, ctx.rot, ctx.pos, world, ctx.delta, lever, ctx.rows, n
            )
            levers.append(lever)
        dev = np.array(
            [
                kernel.sweep_deviation(
                    geo.jt, geo.reach, ctx.delta, ctx.growth, levers[0], levers[1], int(r), 1.0
                )
                for r in bound
            ]
        )
        world = np.empty((geo.bd.shape[0], kernel.WORLD_COLUMNS))
        for t in s:
            here = _placed(geo, ctx, a + t * (b - a), world)
            chord = (1.0 - t) * centres[0][moving] + t * centres[1][moving]
            stray = np.linalg.norm(here[moving] - chord, axis=1)
            limit = dev[bound[moving]]
            assert np.all(stray <= limit + 1e-12), (name, t)
            worst = max(worst, float(np.max(stray[limit > 0] / limit[limit > 0])))
    print(f"\n{name}: the largest stray is {worst:.2f} of its bound")
    assert worst > 1.0 / 3.0, worst


def test_the_swept_certificate_is_chosen_for_robots_of_spheres_alone():
    for name, spheres in (("panda-spheres-bin", True), ("paper-table5", False)):
        scenario = load_scenario(name)
        geo = scenario.scene.checker(scenario.group).backend.geo
        assert kernel.sweeps(geo) is spheres, name


def test_swept_segments_near_contact_are_free_and_it_proves_what_the_march_proves(bin_scenario):
    """Segments of up to 1 rad that start within 1 cm of contact: every one the swept
    certificate proves passes a fine re-check by Coal on the full model; it proves at least
    what the march proves, at fewer queries in all."""
    group = "panda_arm"
    _, _, fixed = bin_scenario.endpoints(group, 0)
    checker = bin_scenario.scene.checker(group, fixed=fixed)
    geo = checker.backend.geo
    recheck = PathRecheck(bin_scenario.scene, group, fixed)
    rng = np.random.default_rng(8)
    swept = marched = refused = 0
    queries = np.zeros(2, dtype=np.int64)
    for a, b in near_contact_segments(checker, rng, 0.05, 1.0, 2000 * NEAR_SEGMENTS):
        qa, qb = checker.full(a).copy(), checker.full(b).copy()
        probes = int(np.ceil(np.linalg.norm(b - a) / 0.4))
        free, used = kernel.certify_segment(geo, qa, qb, 1e-4, 500, probes)
        ctx = kernel.segment_context(geo, qa, qb)
        march_free, march_used, _ = kernel._certify(ctx, geo.cls.shape[0], 1e-4, 500, probes, 2)
        queries += (used, march_used)
        marched += march_free
        if free:
            swept += 1
            assert recheck.path(np.stack([a, b]), 0.002).free, (a.tolist(), b.tolist())
            if swept == NEAR_SEGMENTS:
                break
        else:
            refused += 1
            assert not march_free, (a.tolist(), b.tolist())
    print(f"\nswept {swept}, marched {marched}, refused {refused}; queries {queries.tolist()}")
    assert swept == NEAR_SEGMENTS and refused > 0
    assert queries[0] < queries[1]


@pytest.mark.parametrize(
    ("name", "group"), [("panda-spheres-bin", "panda_arm"), ("paper-table5", "main")]
)
def test_a_long_shortcut_in_contact_at_its_middle_is_refused_by_one_check(name, group):
    """Most refused shortcuts join two valid states and are in contact half way: the
    certificate looks there first and refuses at one query, without measuring the ends, on
    a robot of spheres (the sweep) and of capsules (the march) alike; a segment too short
    for probes is not looked at there first."""
    scenario = load_scenario(name)
    _, _, fixed = scenario.endpoints(group, 0 if scenario.problems else None)
    checker = scenario.scene.checker(group, fixed=fixed)
    geo = checker.backend.geo
    lower, upper = checker.group.lower, checker.group.upper
    rng = np.random.default_rng(3)
    found = 0
    while found < 5:
        a, b = rng.uniform(lower, upper), rng.uniform(lower, upper)
        if not (checker.is_valid(a) and checker.is_valid(b)) or checker.is_valid(0.5 * (a + b)):
            continue
        found += 1
        qa, qb = checker.full(a).copy(), checker.full(b).copy()
        probes = int(np.ceil(np.linalg.norm(b - a) / 0.4))
        assert probes > 1
        assert kernel.certify_segment(geo, qa, qb, 1e-4, 500, probes) == (False, 1)
        # without probes the ends are measured first (two queries at least), then refused
        free, used = kernel.certify_segment(geo, qa, qb, 1e-4, 500, 1)
        assert not free and used >= 2


def test_the_capsule_certificate_decides_as_the_march_alone():
    """On the PUMA (capsules: the march) the certificate's middle check changes what a
    motion costs, never a decision: random segments between valid states, long and short,
    are proven exactly when the march alone proves them; any costs at most the march's
    queries and the one check, and a free one whose march probes costs no more than the
    march alone (its probes start at the quarters: the middle is not checked twice)."""
    scenario = load_scenario("paper-table5")
    checker = scenario.scene.checker("main")
    geo = checker.backend.geo
    assert not kernel.sweeps(geo)
    lower, upper = checker.group.lower, checker.group.upper
    rng = np.random.default_rng(5)
    seen = {True: 0, False: 0}
    no_dearer = 0  # free long segments at the march's own cost
    while min(seen.values()) < 40:
        a = rng.uniform(lower, upper)
        b = a + rng.uniform(-1.0, 1.0) * rng.uniform(0.0, 1.0, a.shape)
        if not (np.all((b >= lower) & (b <= upper)) and checker.is_valid(a)):
            continue
        if not checker.is_valid(b):
            continue
        qa, qb = checker.full(a).copy(), checker.full(b).copy()
        probes = int(np.ceil(np.linalg.norm(b - a) / 0.2))
        free, used = kernel.certify_segment(geo, qa, qb, 1e-4, 500, probes)
        ctx = kernel.segment_context(geo, qa, qb)
        march_free, march_used, _ = kernel._certify(ctx, geo.cls.shape[0], 1e-4, 500, probes, 2)
        assert free == march_free, (a.tolist(), b.tolist())
        seen[bool(free)] += 1
        assert used <= march_used + (probes > 1), (a.tolist(), b.tolist())
        no_dearer += bool(free) and probes > 1 and used <= march_used
    assert no_dearer > 0
