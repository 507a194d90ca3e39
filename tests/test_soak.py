"""Dual-arm soak: many plans on random scenes, every executed motion judged by an oracle
that shares no geometry code with the toolkit (``tests/oracle.py``).

Each job: a seeded random scene (1–6 spheres and capsules in the shared workspace, on the
paper-table5 robot with its widened limits; a safety margin of 2 mm, none or 1 cm drawn per
job), random start and goal configurations of both arms (uniform in the joint limits; valid
by the toolkit's checker, which only *picks* the ends), then
:func:`bpfps.dualarm.plan_dual` in the prioritised or the composite mode (alternating). A
solved plan's ``Motion`` is replayed on its exact trajectory at times refined until no
joint moves more than 0.002 rad between samples, and the oracle measures every pair the
scene checks (arm–arm, arm–obstacle, the non-adjacent pairs within each arm) with its own
DH kinematics and distances.

A sample with a negative distance (penetration) is UNSAFE and fails the test; samples inside
the safety margin (0 <= d < margin) are counted and reported. The ends of the motion and its
joint limits are checked too. An unsafe motion's reproducer (seeds, scene, ends, the
trajectories, the worst sample) is written to ``out/soak/`` and named in the failure.

The CI sample (12 plans) always runs; the long run is
``BPFPS_SOAK=1000 pytest -s -m soak tests/test_soak.py``. Counts are printed with ``-s``.
"""

from __future__ import annotations

import json
import os
import time
from pathlib import Path

import numpy as np
import oracle
import pinocchio as pin
import pytest
from dh_reference import dh_frames, translation
from dh_reference import segment_segment as reference_segment_segment

from bpfps.dualarm import DualArmOptions, DualStatus, plan_dual
from bpfps.dualarm.io import trajectory_to_dict
from bpfps.scenario import load_scenario
from bpfps.scene import Scene

#: Master seed of the CI sample and of the long run (each job derives its own generator).
SEED = 20240518
CI_PLANS = 12
LONG_PLANS = int(os.environ.get("BPFPS_SOAK", "0") or 0)
#: Largest joint motion between two replayed samples, rad.
FINE_RAD = 0.002
#: Where reproducers of unsafe motions go.
OUT = Path(__file__).resolve().parents[1] / "out" / "soak"
#: The shared workspace obstacles are placed in (m), and the keep-out around each base.
WORKSPACE = np.array([[-0.6, 0.6], [-0.45, 0.45], [-0.3, 0.7]])
BASE_KEEPOUT_M = 0.15
#: Obstacles per random scene: 1 to this many, spheres and capsules alike.
MAX_OBSTACLES = 6
#: Safety margins of the random scenes (m): paper-table5's, none (the toolkit's threshold
#: is then penetration itself), and 1 cm.
MARGINS_M = (0.002, 0.0, 0.01)


# --------------------------------------------------------------------------- the oracle itself


def test_oracle_segment_distances_are_exact():
    """The oracle's closed form against the DH reference's (an independent solve) and a
    brute-force grid, on random, parallel, collinear and degenerate segments."""
    rng = np.random.default_rng(1)
    n = 400
    p1, q1 = rng.uniform(-1, 1, (n, 3)), rng.uniform(-1, 1, (n, 3))
    p2, q2 = rng.uniform(-1, 1, (n, 3)), rng.uniform(-1, 1, (n, 3))
    d = q1[:100] - p1[:100]
    q2[:100] = p2[:100] + rng.uniform(-2, 2, (100, 1)) * d  # parallel
    p2[100:150] = p1[100:150] + rng.uniform(-1, 2, (50, 1)) * (q1[100:150] - p1[100:150])
    q2[100:150] = p1[100:150] + rng.uniform(-1, 2, (50, 1)) * (q1[100:150] - p1[100:150])
    q1[150:170] = p1[150:170]  # a point against a segment
    q2[160:180] = p2[160:180]  # points
    q2[180:200] = q1[180:200] + 1e-9 * rng.normal(size=(20, 3))  # touching ends
    got = oracle.segment_segment(p1, q1, p2, q2)
    proper = np.r_[0:150, 180:n]  # the reference divides by a segment's length
    ref = np.array([reference_segment_segment(p1[k], q1[k], p2[k], q2[k]) for k in proper.tolist()])
    np.testing.assert_allclose(got[proper], ref, atol=1e-9)
    s = np.linspace(0.0, 1.0, 301)
    for k in [*range(0, n, 7), *range(150, 180)]:
        a = p1[k] + s[:, None] * (q1[k] - p1[k])
        b = p2[k] + s[:, None] * (q2[k] - p2[k])
        brute = np.linalg.norm(a[:, None] - b[None], axis=2).min()
        assert got[k] <= brute + 1e-12
        grid = (np.linalg.norm(q1[k] - p1[k]) + np.linalg.norm(q2[k] - p2[k])) / 600
        assert got[k] >= brute - grid - 1e-12
    # points against segments
    pts = rng.uniform(-1, 1, (n, 3))
    dense = p1[:, None] + s[None, :, None] * (q1 - p1)[:, None]
    brute = np.linalg.norm(dense - pts[:, None], axis=2).min(axis=1)
    got = oracle.point_segment(pts, p1, q1)
    assert np.all(got <= brute + 1e-12)
    assert np.all(got >= brute - np.linalg.norm(q1 - p1, axis=1) / 300 - 1e-12)


@pytest.fixture(scope="module")
def scenario():
    """paper-table5: its robot, limits, margin, spheres, starts and goals."""
    return load_scenario("paper-table5")


def _random_full(robot, rng, n):
    g = robot.group("all")
    return rng.uniform(g.lower, g.upper, size=(n, len(g.lower)))


def test_oracle_kinematics_match_the_model(scenario):
    """The oracle's capsules (ends, radii) and DH frame 6 agree with the model's collision
    bodies and flange frames at random configurations (Pinocchio's own placements), and
    its distances with Coal's on the same shapes: the oracle is the model it judges."""
    robot = scenario.robot
    rng = np.random.default_rng(2)
    scene = Scene(robot, scenario.scene.safety_margin_m)  # the paper's spheres, and capsules
    for name, o in scenario.scene.obstacles.items():
        scene.add_obstacle(name, o)
    for k in range(4):
        kind, params = _obstacle(rng)
        getattr(scene, f"add_{kind}")(f"extra_{kind}{k}", **params)
    model, gm = robot.model, scene.geometry_model
    data, gd = model.createData(), gm.createData()
    spec = oracle.OracleScene.of(scene)
    qs = _random_full(robot, rng, 100)
    names = [g.name for g in gm.geometryObjects]
    bodies = {f"{arm}_link{i}_0" for arm in oracle.BASES for i in oracle.BODIES}
    assert {g.name for g in robot.collision_model.geometryObjects} == bodies
    ours = oracle.pair_distances(qs, spec)
    for n, q in enumerate(qs):
        pin.forwardKinematics(model, data, q)
        pin.updateFramePlacements(model, data)
        pin.updateGeometryPlacements(model, data, gm, gd, q)
        for arm, idx in spec.q_indices.items():
            caps = oracle.arm_capsules(q[idx][None], arm)
            base_y, mirror = oracle.BASES[arm]
            frame6 = dh_frames(q[idx], translation(0, base_y, 0), mirror)[6]
            flange = data.oMf[model.getFrameId(f"{arm}_flange")]
            np.testing.assert_allclose(flange.translation, frame6[:3, 3], atol=1e-12)
            np.testing.assert_allclose(flange.rotation, frame6[:3, :3], atol=1e-12)
            for link, (a0, a1, r) in caps.items():
                k = names.index(f"{arm}_link{link}_0")
                geom = gm.geometryObjects[k].geometry
                placed = gd.oMg[k]
                half = placed.rotation[:, 2] * geom.halfLength
                ends = np.array([placed.translation - half, placed.translation + half])
                mine = np.array([a0[0], a1[0]])
                gap = min(np.abs(ends - mine).max(), np.abs(ends[::-1] - mine).max())
                assert gap < 1e-12, (arm, link, ends, mine)
                assert geom.radius == pytest.approx(r, abs=1e-15)
        pin.computeDistances(model, data, gm, gd, q)
        coal_d = np.array([r.min_distance for r in gd.distanceResults])
        order = [
            next(
                i
                for i, p in enumerate(gm.collisionPairs)
                if {names[p.first], names[p.second]} == set(pair)
            )
            for pair in spec.pairs
        ]
        np.testing.assert_allclose(ours[n], coal_d[order], atol=1e-6)


def test_the_oracle_sees_the_contact_of_the_straight_motion(scenario):
    """The paper's "no planning" motion collides: on the toolkit's replay samples the
    oracle finds the same contact and the same smallest clearance (both exact)."""
    from bpfps.dualarm import replay, straight_motion

    scene = scenario.scene
    motion = straight_motion(scene, scenario.starts, scenario.goals)
    theirs = replay(motion)
    times = motion.sample_times()
    distance, which = oracle.min_distance(
        motion.configurations(times), oracle.OracleScene.of(scene)
    )
    assert not theirs.free and distance.min() < 0.0
    k = int(np.argmin(distance))
    assert distance[k] - scene.safety_margin_m == pytest.approx(theirs.min_clearance_m, abs=1e-9)
    assert set(oracle.OracleScene.of(scene).pairs[int(which[k])]) == set(theirs.min_pair)
    first = int(np.flatnonzero(distance <= scene.safety_margin_m)[0])
    assert times[first] == pytest.approx(theirs.first_contact.time_s, abs=1e-12)


def test_the_toolkit_checks_the_documented_pairs(scenario):
    """``scene.pairs`` (what the oracle measures) is every pair the toolkit documents:
    arm–arm, arm–obstacle, and within an arm all but the adjacent bodies."""
    scene = scenario.scene
    got = {frozenset(p) for p in scene.pairs}
    assert len(got) == len(scene.pairs)
    assert got == oracle.expected_pairs(scene.obstacles)
    assert len(got) == 16 + 2 * 3 + 8 * len(scene.obstacles)


# --------------------------------------------------------------------------- the soak


def _obstacle(rng):
    lo, hi = WORKSPACE[:, 0], WORKSPACE[:, 1]
    if rng.random() < 0.5:
        return "sphere", {"centre": rng.uniform(lo, hi), "radius": float(rng.uniform(0.04, 0.12))}
    start = rng.uniform(lo, hi)
    axis = rng.normal(size=3)
    end = start + axis / np.linalg.norm(axis) * rng.uniform(0.1, 0.4)
    return "capsule", {"start": start, "end": end, "radius": float(rng.uniform(0.02, 0.06))}


def _base_gap(kind, params):
    bases = np.array([[0.0, y, 0.0] for y, _ in oracle.BASES.values()])
    if kind == "sphere":
        return float(np.min(np.linalg.norm(bases - params["centre"], axis=1)) - params["radius"])
    d = oracle.point_segment(bases, params["start"][None], params["end"][None])
    return float(d.min() - params["radius"])


def _make_job(scene, rng, tries: int = 300):
    """A random scene (set on ``scene``) and valid ends of both arms, from ``rng`` alone."""
    robot = scene.robot
    g = robot.group("all")
    idx = {arm: robot.group(arm).q_indices for arm in ("main", "slave")}
    while True:
        scene.clear_obstacles()
        obstacles = []
        count = int(rng.integers(1, MAX_OBSTACLES + 1))
        while len(obstacles) < count:
            kind, params = _obstacle(rng)
            if _base_gap(kind, params) > BASE_KEEPOUT_M:
                obstacles.append((kind, params))
        for k, (kind, params) in enumerate(obstacles):
            getattr(scene, f"add_{kind}")(f"{kind}{k}", **params)
        ends = []
        for _ in range(2):
            for _ in range(tries):
                q = rng.uniform(g.lower, g.upper)
                if scene.is_valid(q):  # the toolkit picks the ends; it never judges
                    ends.append(q)
                    break
            else:
                break
        if len(ends) == 2:
            starts = {arm: ends[0][i] for arm, i in idx.items()}
            goals = {arm: ends[1][i] for arm, i in idx.items()}
            return obstacles, starts, goals


def _jsonable(x):
    if isinstance(x, np.ndarray):
        return x.tolist()
    if isinstance(x, dict):
        return {k: _jsonable(v) for k, v in x.items()}
    if isinstance(x, list | tuple):
        return [_jsonable(v) for v in x]
    if isinstance(x, np.floating | np.integer):
        return x.item()
    return x


def _save_reproducer(record: dict) -> Path:
    OUT.mkdir(parents=True, exist_ok=True)
    path = OUT / f"unsafe-{record['master_seed']}-{record['job']}.json"
    path.write_text(json.dumps(_jsonable(record), indent=1), encoding="utf-8")
    return path


def run_soak(plans: int, master_seed: int = SEED) -> dict:
    """Plan ``plans`` dual-arm jobs (modes alternating, margins drawn from ``MARGINS_M``)
    and judge every solved motion."""
    robot = load_scenario("paper-table5").robot  # its own: the soak replaces the obstacles
    scenes = {margin: Scene(robot, margin) for margin in MARGINS_M}
    lower, upper = robot.group("all").lower, robot.group("all").upper
    counts = {
        "plans": 0,
        "solved": 0,
        "solved_prioritised": 0,
        "solved_composite": 0,
        "solved_by_margin": dict.fromkeys(MARGINS_M, 0),
        "replay_failed": 0,
        "samples": 0,
        "unsafe_samples": 0,
        "unsafe_plans": 0,
        "in_margin_samples": 0,
        "in_margin_plans": 0,
        "end_mismatch": 0,
        "limit_violations": 0,
        "min_distance_m": np.inf,
        "min_clearance_m": np.inf,
        "max_joint_step_rad": 0.0,
        "planning_s": 0.0,
        "oracle_s": 0.0,
        "statuses": {},
        "reproducers": [],
        "in_margin": [],
    }
    for job in range(plans):
        rng = np.random.default_rng([master_seed, job])
        margin = MARGINS_M[int(rng.integers(len(MARGINS_M)))]
        scene = scenes[margin]
        obstacles, starts, goals = _make_job(scene, rng)
        mode = ("prioritised", "composite")[job % 2]
        plan_seed = int(rng.integers(2**31))
        options = DualArmOptions(mode=mode)
        t0 = time.perf_counter()
        plan = plan_dual(scene, starts, goals, options, plan_seed)
        counts["planning_s"] += time.perf_counter() - t0
        counts["plans"] += 1
        status = plan.status.value
        counts["statuses"][status] = counts["statuses"].get(status, 0) + 1
        counts["replay_failed"] += plan.status is DualStatus.REPLAY_FAILED
        if not plan.success:
            continue
        counts["solved"] += 1
        counts[f"solved_{mode}"] += 1
        counts["solved_by_margin"][margin] += 1
        t0 = time.perf_counter()
        spec = oracle.OracleScene.of(scene)
        assert spec.margin == margin
        motion = plan.motion
        dt0 = FINE_RAD / float(np.max(options.velocity_limits))
        times, qs = oracle.densify_times(motion.configurations, motion.duration, FINE_RAD, dt0)
        step = float(np.abs(np.diff(qs, axis=0)).max()) if len(qs) > 1 else 0.0
        assert step <= FINE_RAD
        counts["max_joint_step_rad"] = max(counts["max_joint_step_rad"], step)
        for arm, idx in spec.q_indices.items():
            if not (
                np.allclose(qs[0, idx], starts[arm], atol=1e-9)
                and np.allclose(qs[-1, idx], goals[arm], atol=1e-9)
            ):
                counts["end_mismatch"] += 1
        counts["limit_violations"] += int(np.sum((qs < lower - 1e-9) | (qs > upper + 1e-9)))
        distance, which = oracle.min_distance(qs, spec)
        counts["oracle_s"] += time.perf_counter() - t0
        counts["samples"] += len(times)
        counts["min_distance_m"] = min(counts["min_distance_m"], float(distance.min()))
        counts["min_clearance_m"] = min(counts["min_clearance_m"], float(distance.min()) - margin)
        unsafe = int(np.sum(distance < 0.0))
        in_margin = int(np.sum(distance < margin))
        counts["unsafe_samples"] += unsafe
        counts["unsafe_plans"] += unsafe > 0
        counts["in_margin_samples"] += in_margin
        counts["in_margin_plans"] += in_margin > 0
        if unsafe or in_margin:
            worst = int(np.argmin(distance))
            record = {
                "verdict": "UNSAFE" if unsafe else "in margin",
                "master_seed": master_seed,
                "job": job,
                "mode": mode,
                "plan_seed": plan_seed,
                "robot": "paper-table5",
                "margin_m": margin,
                "obstacles": obstacles,
                "starts": starts,
                "goals": goals,
                "message": plan.message,
                "toolkit_replay": plan.replay.summary() if plan.replay else None,
                "trajectories": {k: trajectory_to_dict(t) for k, t in plan.trajectories.items()},
                "worst": {
                    "time_s": float(times[worst]),
                    "q": qs[worst],
                    "pair": spec.pairs[int(which[worst])],
                    "distance_m": float(distance[worst]),
                },
                "unsafe_samples": unsafe,
                "in_margin_samples": in_margin,
            }
            if unsafe:
                counts["reproducers"].append(str(_save_reproducer(record)))
            else:
                counts["in_margin"].append((job, margin, record["worst"]))
    return counts


def _report(title: str, counts: dict, seconds: float) -> str:
    margins = ", ".join(f"{m * 1e3:g} mm: {n}" for m, n in counts["solved_by_margin"].items())
    return (
        f"\n{title}: {counts['plans']} plans, {counts['solved']} solved "
        f"({counts['solved_prioritised']} prioritised, {counts['solved_composite']} composite; "
        f"by margin {margins}), statuses {counts['statuses']}; {counts['samples']} samples "
        f"checked (max joint step {counts['max_joint_step_rad']:.5f} rad); min distance "
        f"{counts['min_distance_m'] * 1e3:.3f} mm, min clearance (distance - margin) "
        f"{counts['min_clearance_m'] * 1e3:.3f} mm; UNSAFE samples {counts['unsafe_samples']} "
        f"in {counts['unsafe_plans']} plans; inside the margin {counts['in_margin_samples']} "
        f"samples in {counts['in_margin_plans']} plans; end mismatches "
        f"{counts['end_mismatch']}, joint limit violations {counts['limit_violations']}; "
        f"planning {counts['planning_s']:.1f} s, oracle {counts['oracle_s']:.1f} s, "
        f"total {seconds:.1f} s"
    )


def _check(counts: dict) -> None:
    assert counts["unsafe_samples"] == 0, ("UNSAFE motions", counts["reproducers"])
    assert counts["end_mismatch"] == 0
    assert counts["limit_violations"] == 0


def test_soak_ci_sample():
    """12 random dual-arm jobs, both modes: no executed motion penetrates (oracle)."""
    t0 = time.perf_counter()
    counts = run_soak(CI_PLANS, SEED)
    print(_report("soak CI sample", counts, time.perf_counter() - t0))
    _check(counts)
    assert counts["solved_prioritised"] >= 1 and counts["solved_composite"] >= 1


@pytest.mark.soak
@pytest.mark.skipif(LONG_PLANS <= 0, reason="set BPFPS_SOAK (e.g. 1000) for the long soak")
def test_soak_long():
    """``BPFPS_SOAK`` random dual-arm jobs (a different master seed from the CI sample)."""
    t0 = time.perf_counter()
    counts = run_soak(LONG_PLANS, SEED + 1)
    print(_report(f"soak BPFPS_SOAK={LONG_PLANS}", counts, time.perf_counter() - t0))
    _check(counts)
