"""An independent safety oracle for dual-PUMA560 motions: no bpfps geometry, no Coal.

Kinematics: the DH product of the paper's Table 2 in ``tests/dh_reference.py`` (its own
table, written out independently of ``bpfps.urdf.dh``), with the two bases where the
generated URDF puts them: ``main`` at (0, +0.5, 0), ``slave`` at (0, −0.5, 0) reflected
across y = 0 (θ and α negated). Bodies: a capsule from the origin of DH frame i−1 to that of
frame i for links 2, 3, 4 (radius 0.05 m) and the tool capsule from the wrist centre 0.056 m
along z6 (radius 0.03 m). ``tests/test_soak.py`` checks this against the model's link
frames and capsules at random configurations.

Distances: closed-form numpy segment–segment (Ericson's clamped solution, with the four
endpoint-to-segment distances as a fallback for (near-)parallel segments) and
point–segment, vectorised over samples. Obstacles: spheres and capsules (boxes are
refused: the soak does not make any).

The only thing taken from the toolkit is *which* pairs to check (``scene.pairs``, by name)
and the obstacles' defining numbers (the user's input); everything else is computed here.
"""

from __future__ import annotations

import re
from dataclasses import dataclass

import numpy as np
from dh_reference import LINK_RADII, TOOL_RADIUS, capsules_batch

#: Where the generated dual URDF puts each arm's base: (y of the base, mirrored?).
BASES = {"main": (0.5, False), "slave": (-0.5, True)}
#: The oracle's bodies of one arm: link index → radius (6 is the wrist/tool capsule).
BODIES = {**LINK_RADII, 6: TOOL_RADIUS}
#: Pairs within one arm the SRDF disables (consecutive bodies, link 5 having no body).
ADJACENT = {(2, 3), (3, 4), (4, 6)}

_BODY = re.compile(r"^(main|slave)_link([1-6])_0$")


def arm_capsules(qs: np.ndarray, arm: str) -> dict[int, tuple[np.ndarray, np.ndarray, float]]:
    """World capsules (ends (n, 3), (n, 3), radius) of one arm for configurations (n, 6)."""
    base_y, mirror = BASES[arm]
    return capsules_batch(np.atleast_2d(qs), base_y, mirror)


def _dot(u: np.ndarray, v: np.ndarray) -> np.ndarray:
    return np.einsum("ij,ij->i", u, v)


def point_segment(p: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Distances (n,) from points p to segments [a, b] (all (n, 3), or broadcastable)."""
    p, a, b = np.broadcast_arrays(p, a, b)
    ab = b - a
    den = _dot(ab, ab)
    t = np.where(den > 0.0, _dot(p - a, ab) / np.where(den > 0.0, den, 1.0), 0.0)
    t = np.clip(t, 0.0, 1.0)
    return np.linalg.norm(p - (a + t[:, None] * ab), axis=1)


def segment_segment(p1: np.ndarray, q1: np.ndarray, p2: np.ndarray, q2: np.ndarray) -> np.ndarray:
    """Exact distances (n,) between segments [p1, q1] and [p2, q2] (each (n, 3)).

    Ericson, *Real-Time Collision Detection* §5.1.9, vectorised; every candidate is the
    distance of two actual points of the segments, and the minimum is taken with the four
    endpoint-to-segment distances, which contain the answer whenever the closest points are
    not both interior (and so cover parallel and degenerate segments exactly)."""
    p1, q1, p2, q2 = (np.asarray(x, dtype=np.float64) for x in np.broadcast_arrays(p1, q1, p2, q2))
    d1, d2, r = q1 - p1, q2 - p2, p1 - p2
    a, e, f = _dot(d1, d1), _dot(d2, d2), _dot(d2, r)
    b, c = _dot(d1, d2), _dot(d1, r)
    denom = a * e - b * b
    ok = (a > 1e-18) & (e > 1e-18) & (denom > 1e-12 * a * e)
    safe = np.where(ok, denom, 1.0)
    s = np.clip(np.where(ok, (b * f - c * e) / safe, 0.0), 0.0, 1.0)
    e_safe = np.where(e > 1e-18, e, 1.0)
    a_safe = np.where(a > 1e-18, a, 1.0)
    t = (b * s + f) / e_safe
    low, high = t < 0.0, t > 1.0
    t = np.clip(t, 0.0, 1.0)
    s = np.where(low, np.clip(-c / a_safe, 0.0, 1.0), s)
    s = np.where(high, np.clip((b - c) / a_safe, 0.0, 1.0), s)
    interior = np.linalg.norm((p1 + s[:, None] * d1) - (p2 + t[:, None] * d2), axis=1)
    interior = np.where(ok, interior, np.inf)
    return np.minimum.reduce(
        [
            interior,
            point_segment(p1, p2, q2),
            point_segment(q1, p2, q2),
            point_segment(p2, p1, q1),
            point_segment(q2, p1, q1),
        ]
    )


@dataclass(frozen=True)
class OracleScene:
    """What the oracle needs of a scene: the pairs (by name), obstacles, margin, and where
    each arm's six joints sit in a full configuration."""

    pairs: tuple[tuple[str, str], ...]
    obstacles: dict[str, tuple]  # name → ("sphere", centre, r) | ("capsule", a, b, r)
    margin: float
    q_indices: dict[str, np.ndarray]

    @classmethod
    def of(cls, scene) -> OracleScene:
        obstacles = {}
        for name, o in scene.obstacles.items():
            kind = type(o).__name__
            if kind == "Sphere":
                obstacles[name] = ("sphere", np.array(o.centre, float), float(o.radius))
            elif kind == "Capsule":
                obstacles[name] = (
                    "capsule",
                    np.array(o.start, float),
                    np.array(o.end, float),
                    float(o.radius),
                )
            else:
                raise NotImplementedError(f"the oracle measures spheres and capsules, not {kind}")
        robot = scene.robot
        return cls(
            tuple(tuple(p) for p in scene.pairs),
            obstacles,
            float(scene.safety_margin_m),
            {arm: np.asarray(robot.group(arm).q_indices) for arm in ("main", "slave")},
        )


def body(name: str) -> tuple[str, int] | None:
    """``main_link4_0`` → ("main", 4); None for an obstacle."""
    m = _BODY.match(name)
    return (m.group(1), int(m.group(2))) if m else None


def expected_pairs(obstacles) -> set[frozenset[str]]:
    """The pairs the toolkit documents it checks: arm–arm (every body), each body against
    every obstacle, and within an arm every pair but the adjacent ones."""
    names = {arm: [f"{arm}_link{i}_0" for i in BODIES] for arm in BASES}
    out: set[frozenset[str]] = set()
    for a in names["main"]:
        for b in names["slave"]:
            out.add(frozenset((a, b)))
    for arm, bodies in names.items():
        for a in bodies:
            for o in obstacles:
                out.add(frozenset((a, o)))
        for i in BODIES:
            for j in BODIES:
                if i < j and (i, j) not in ADJACENT:
                    out.add(frozenset((f"{arm}_link{i}_0", f"{arm}_link{j}_0")))
    return out


def pair_distances(qs: np.ndarray, scene: OracleScene) -> np.ndarray:
    """Distances (n, pairs) of every pair of ``scene.pairs`` (negative: penetration) at full
    configurations ``qs`` (n, nq)."""
    qs = np.atleast_2d(np.asarray(qs, dtype=np.float64))
    caps = {arm: arm_capsules(qs[:, idx], arm) for arm, idx in scene.q_indices.items()}
    out = np.empty((len(qs), len(scene.pairs)))
    for k, (na, nb) in enumerate(scene.pairs):
        ba, bb = body(na), body(nb)
        if ba is None and bb is None:
            raise ValueError(f"obstacle–obstacle pair {na}–{nb}")
        if ba is None:
            ba, bb, na, nb = bb, ba, nb, na
        a0, a1, ra = caps[ba[0]][ba[1]]
        if bb is not None:
            b0, b1, rb = caps[bb[0]][bb[1]]
            out[:, k] = segment_segment(a0, a1, b0, b1) - ra - rb
            continue
        o = scene.obstacles[nb]
        if o[0] == "sphere":
            out[:, k] = point_segment(o[1][None], a0, a1) - ra - o[2]
        else:
            n = len(qs)
            out[:, k] = (
                segment_segment(a0, a1, np.tile(o[1], (n, 1)), np.tile(o[2], (n, 1))) - ra - o[3]
            )
    return out


def min_distance(
    qs: np.ndarray, scene: OracleScene, chunk: int = 4096
) -> tuple[np.ndarray, np.ndarray]:
    """Per sample, the smallest pair distance (m, negative: penetration) and its pair index."""
    values, which = [], []
    for start in range(0, len(qs), chunk):
        d = pair_distances(qs[start : start + chunk], scene)
        k = np.argmin(d, axis=1)
        values.append(d[np.arange(len(k)), k])
        which.append(k)
    return np.concatenate(values), np.concatenate(which)


def densify_times(
    positions, t_end: float, max_step_rad: float, dt0: float, max_rounds: int = 30
) -> tuple[np.ndarray, np.ndarray]:
    """Times in [0, t_end] and the configurations ``positions(times)`` there, refined until
    no joint moves more than ``max_step_rad`` between consecutive samples (midpoints are
    inserted where it does). Returns (times, configurations)."""
    n = max(1, int(np.ceil(t_end / dt0)))
    times = np.linspace(0.0, t_end, n + 1)
    qs = positions(times)
    for _ in range(max_rounds):
        step = np.abs(np.diff(qs, axis=0)).max(axis=1) if len(qs) > 1 else np.zeros(0)
        bad = np.flatnonzero(step > max_step_rad)
        if bad.size == 0:
            return times, qs
        mid = (times[bad] + times[bad + 1]) / 2
        times = np.insert(times, bad + 1, mid)
        qs = np.insert(qs, bad + 1, positions(mid), axis=0)
    raise AssertionError(f"could not densify to {max_step_rad} rad in {max_rounds} rounds")
