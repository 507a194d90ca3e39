"""Reference kinematics written independently of bpfps: the DH product of Table 2."""

from __future__ import annotations

import numpy as np

# The paper's Table 2, written out here independently of bpfps.urdf.dh:
# (d [m], a [m], alpha [deg]) per row.
DH_TABLE = [
    (0.0, 0.0, 90.0),
    (0.0, 0.4318, 0.0),
    (0.15, 0.0203, -90.0),
    (0.4318, 0.0, 90.0),
    (0.0, 0.0, -90.0),
    (0.0, 0.0, 0.0),
]


def dh_frames(q: np.ndarray, base: np.ndarray, mirror: bool = False) -> list[np.ndarray]:
    """World frames 0..6 of the DH chain Rz(θ)·Tz(d)·Tx(a)·Rx(α) (slave: θ, α negated)."""
    sign = -1.0 if mirror else 1.0
    frames = [base]
    T = base
    for theta, (d, a, alpha_deg) in zip(q, DH_TABLE, strict=True):
        th, al = sign * theta, sign * np.radians(alpha_deg)
        rz = np.array(
            [
                [np.cos(th), -np.sin(th), 0, 0],
                [np.sin(th), np.cos(th), 0, 0],
                [0, 0, 1, 0],
                [0, 0, 0, 1],
            ]
        )
        tz = np.eye(4)
        tz[2, 3] = d
        tx = np.eye(4)
        tx[0, 3] = a
        rx = np.array(
            [
                [1, 0, 0, 0],
                [0, np.cos(al), -np.sin(al), 0],
                [0, np.sin(al), np.cos(al), 0],
                [0, 0, 0, 1],
            ]
        )
        T = T @ rz @ tz @ tx @ rx
        frames.append(T)
    return frames


def translation(x: float, y: float, z: float) -> np.ndarray:
    T = np.eye(4)
    T[:3, 3] = (x, y, z)
    return T


#: Capsule radii and the tool capsule, as documented in bpfps.urdf.dh (m).
LINK_RADII = {2: 0.05, 3: 0.05, 4: 0.05}
TOOL_LENGTH, TOOL_RADIUS = 0.056, 0.03


def arm_capsules(q: np.ndarray, base_y: float, mirror: bool) -> dict[str, tuple]:
    """World capsules (end, end, radius) of one arm from the DH product alone."""
    frames = dh_frames(q, translation(0, base_y, 0), mirror)
    caps = {
        link: (frames[link - 1][:3, 3], frames[link][:3, 3], r) for link, r in LINK_RADII.items()
    }
    wrist = frames[6][:3, 3]
    caps[6] = (wrist, wrist + TOOL_LENGTH * frames[6][:3, 2], TOOL_RADIUS)
    return caps


def point_segment(p, a, b) -> float:
    ab = b - a
    t = np.clip(np.dot(p - a, ab) / np.dot(ab, ab), 0.0, 1.0)
    return float(np.linalg.norm(p - (a + t * ab)))


def segment_segment(a0, a1, b0, b1) -> float:
    """Exact distance: the interior stationary point or the best of the four edge cases."""
    candidates = [
        point_segment(a0, b0, b1),
        point_segment(a1, b0, b1),
        point_segment(b0, a0, a1),
        point_segment(b1, a0, a1),
    ]
    u, v, w = a1 - a0, b1 - b0, a0 - b0
    A = np.array([[u @ u, -(u @ v)], [-(u @ v), v @ v]])
    if abs(np.linalg.det(A)) > 1e-12:
        s, t = np.linalg.solve(A, [-(u @ w), v @ w])
        if 0 <= s <= 1 and 0 <= t <= 1:
            candidates.append(float(np.linalg.norm(w + s * u - t * v)))
    return min(candidates)


def main_arm_clearance(q_main, q_slave, spheres, margin: float) -> float:
    """Smallest (distance − margin) of the main arm to spheres, the slave and itself."""
    main = arm_capsules(q_main, 0.5, False)
    slave = arm_capsules(q_slave, -0.5, True)
    worst = np.inf
    for a0, a1, ra in main.values():
        for centre, radius in spheres:
            worst = min(worst, point_segment(np.asarray(centre), a0, a1) - ra - radius)
        for b0, b1, rb in slave.values():
            worst = min(worst, segment_segment(a0, a1, b0, b1) - ra - rb)
    for i, j in ((2, 4), (2, 6), (3, 6)):  # the pairs left after the SRDF disable list
        a0, a1, ra = main[i]
        b0, b1, rb = main[j]
        worst = min(worst, segment_segment(a0, a1, b0, b1) - ra - rb)
    return worst - margin


def dual_arm_clearance(q_main, q_slave, spheres, margin: float) -> float:
    """Smallest (distance − margin) over every pair of the dual set-up (both arms moving)."""
    arms = [arm_capsules(q_main, 0.5, False), arm_capsules(q_slave, -0.5, True)]
    worst = main_arm_clearance(q_main, q_slave, spheres, margin) + margin
    slave = arms[1]
    for a0, a1, ra in slave.values():
        for centre, radius in spheres:
            worst = min(worst, point_segment(np.asarray(centre), a0, a1) - ra - radius)
    for i, j in ((2, 4), (2, 6), (3, 6)):
        a0, a1, ra = slave[i]
        b0, b1, rb = slave[j]
        worst = min(worst, segment_segment(a0, a1, b0, b1) - ra - rb)
    return worst - margin


def _coal_obstacle(obstacle):
    """A Coal shape and placement for a bpfps obstacle, built here from its fields."""
    import coal

    kind = type(obstacle).__name__
    if kind == "Sphere":
        return coal.Sphere(obstacle.radius), coal.Transform3s(np.eye(3), obstacle.centre)
    if kind == "Box":
        return coal.Box(*obstacle.size), coal.Transform3s(obstacle.rotation, obstacle.centre)
    axis = obstacle.end - obstacle.start
    length = float(np.linalg.norm(axis))
    z = axis / length
    x = np.cross(z, [1.0, 0.0, 0.0])
    if np.linalg.norm(x) < 1e-6:
        x = np.cross(z, [0.0, 1.0, 0.0])
    x /= np.linalg.norm(x)
    rotation = np.column_stack([x, np.cross(z, x), z])
    return coal.Capsule(obstacle.radius, length), coal.Transform3s(
        rotation, (obstacle.start + obstacle.end) / 2
    )


def _capsule_shape(a0, a1, r):
    import coal

    axis = a1 - a0
    length = float(np.linalg.norm(axis))
    if length < 1e-12:
        return coal.Sphere(r), coal.Transform3s(np.eye(3), (a0 + a1) / 2)
    z = axis / length
    x = np.cross(z, [1.0, 0.0, 0.0])
    if np.linalg.norm(x) < 1e-6:
        x = np.cross(z, [0.0, 1.0, 0.0])
    x /= np.linalg.norm(x)
    return coal.Capsule(r, length), coal.Transform3s(
        np.column_stack([x, np.cross(z, x), z]), (a0 + a1) / 2
    )


def clearance_of(q_main, q_slave, obstacles, margin: float, moving=("main", "slave")) -> float:
    """Smallest (distance − margin) over every pair of the dual set-up, from this module's
    own DH product and capsules, and Coal queries on shapes built here (spheres, boxes,
    capsules): no bpfps code involved. ``moving`` limits the pairs to those touching the
    named arms (pairs between held bodies cannot change along a path)."""
    import coal

    arms = {"main": arm_capsules(q_main, 0.5, False), "slave": arm_capsules(q_slave, -0.5, True)}
    worst = np.inf
    request = coal.DistanceRequest()
    shapes = [_coal_obstacle(o) for o in obstacles]
    for name in moving:
        for a0, a1, ra in arms[name].values():
            capsule, placement = _capsule_shape(a0, a1, ra)
            for shape, where in shapes:
                result = coal.DistanceResult()
                coal.distance(capsule, placement, shape, where, request, result)
                worst = min(worst, result.min_distance)
        other = arms["slave" if name == "main" else "main"]
        for a0, a1, ra in arms[name].values():
            for b0, b1, rb in other.values():
                worst = min(worst, segment_segment(a0, a1, b0, b1) - ra - rb)
        for i, j in ((2, 4), (2, 6), (3, 6)):
            a0, a1, ra = arms[name][i]
            b0, b1, rb = arms[name][j]
            worst = min(worst, segment_segment(a0, a1, b0, b1) - ra - rb)
    return worst - margin


# --------------------------------------------------------------------------- vectorised


def dh_frames_batch(qs: np.ndarray, base_y: float, mirror: bool) -> list[np.ndarray]:
    """World frames 0..6 (each (n, 4, 4)) of many configurations (n, 6) at once."""
    sign = -1.0 if mirror else 1.0
    n = qs.shape[0]
    T = np.repeat(translation(0, base_y, 0)[None], n, axis=0)
    frames = [T]
    for k, (d, a, alpha_deg) in enumerate(DH_TABLE):
        th = sign * qs[:, k]
        al = sign * np.radians(alpha_deg)
        c, s = np.cos(th), np.sin(th)
        ca, sa = np.cos(al), np.sin(al)
        A = np.zeros((n, 4, 4))
        A[:, 0, 0], A[:, 0, 1], A[:, 0, 2], A[:, 0, 3] = c, -s * ca, s * sa, a * c
        A[:, 1, 0], A[:, 1, 1], A[:, 1, 2], A[:, 1, 3] = s, c * ca, -c * sa, a * s
        A[:, 2, 1], A[:, 2, 2], A[:, 2, 3] = sa, ca, d
        A[:, 3, 3] = 1.0
        T = T @ A
        frames.append(T)
    return frames


def capsules_batch(qs, base_y, mirror):
    """World capsules {link: (ends (n, 3), (n, 3), radius)} for configurations (n, 6)."""
    frames = dh_frames_batch(qs, base_y, mirror)
    caps = {
        link: (frames[link - 1][:, :3, 3], frames[link][:, :3, 3], r)
        for link, r in LINK_RADII.items()
    }
    wrist = frames[6][:, :3, 3]
    caps[6] = (wrist, wrist + TOOL_LENGTH * frames[6][:, :3, 2], TOOL_RADIUS)
    return caps


def _point_segment_batch(p, a, b):
    ab = b - a
    t = np.clip(
        np.einsum("ij,ij->i", p - a, ab) / np.maximum(np.einsum("ij,ij->i", ab, ab), 1e-300),
        0.0,
        1.0,
    )
    return np.linalg.norm(p - (a + t[:, None] * ab), axis=1)


def _golden_min(f, n: int, iterations: int = 40) -> np.ndarray:
    """min over t ∈ [0, 1] of a convex function f(t) (vectorised over n problems), by
    golden-section search (the interval shrinks to 0.618^40 ≈ 4e-9), ends included."""
    lo, hi = np.zeros(n), np.ones(n)
    g = (np.sqrt(5.0) - 1.0) / 2.0
    c, d = hi - g * (hi - lo), lo + g * (hi - lo)
    fc, fd = f(c), f(d)
    for _ in range(iterations):
        left = fc < fd
        hi = np.where(left, d, hi)
        lo = np.where(left, lo, c)
        d_new = np.where(left, c, lo + g * (hi - lo))
        c_new = np.where(left, hi - g * (hi - lo), d)
        fd_new = np.where(left, fc, np.nan)
        fc_new = np.where(left, np.nan, fd)
        c, d = c_new, d_new
        fc = np.where(np.isnan(fc_new), f(c), fc_new)
        fd = np.where(np.isnan(fd_new), f(d), fd_new)
    return np.minimum(np.minimum(fc, fd), np.minimum(f(np.zeros(n)), f(np.ones(n))))


def _segment_segment_batch(a0, a1, b0, b1):
    """Exact segment–segment distances, many at once: the distance from a point of [a0, a1]
    to the segment [b0, b1] is convex along [a0, a1], so a golden-section search finds it."""
    return _golden_min(
        lambda t: _point_segment_batch(a0 + t[:, None] * (a1 - a0), b0, b1), a0.shape[0]
    )


def _segment_box_batch(a0, a1, box):
    """Exact distances from many segments to one box (convex along the segment)."""
    rot, centre, half = box.rotation, box.centre, box.size / 2

    def to_box(t):
        p = (a0 + t[:, None] * (a1 - a0) - centre) @ rot
        return np.linalg.norm(np.maximum(np.abs(p) - half, 0.0), axis=1)

    return _golden_min(to_box, a0.shape[0])


def clearance_batch(q_main, q_slave, obstacles, margin):
    """For many pairs of arm configurations (n, 6), the smallest (distance − margin) over
    every pair of the dual set-up, from this module's own DH product and geometry: points
    and segments exactly, segment–segment and segment–box by golden-section search of a
    convex function (no bpfps code, no Coal). Overlapping bodies give a value <= −radii."""
    arms = {
        "main": capsules_batch(q_main, 0.5, False),
        "slave": capsules_batch(q_slave, -0.5, True),
    }
    worst = np.full(q_main.shape[0], np.inf)
    for _name, caps in arms.items():
        for a0, a1, ra in caps.values():
            for o in obstacles:
                kind = type(o).__name__
                if kind == "Sphere":
                    c = np.broadcast_to(o.centre, a0.shape)
                    d = _point_segment_batch(c, a0, a1) - ra - o.radius
                elif kind == "Capsule":
                    b0 = np.broadcast_to(o.start, a0.shape)
                    b1 = np.broadcast_to(o.end, a0.shape)
                    d = _segment_segment_batch(a0, a1, b0, b1) - ra - o.radius
                else:
                    d = _segment_box_batch(a0, a1, o) - ra
                worst = np.minimum(worst, d)
        for i, j in ((2, 4), (2, 6), (3, 6)):
            a0, a1, ra = caps[i]
            b0, b1, rb = caps[j]
            worst = np.minimum(worst, _segment_segment_batch(a0, a1, b0, b1) - ra - rb)
    for a0, a1, ra in arms["main"].values():
        for b0, b1, rb in arms["slave"].values():
            worst = np.minimum(worst, _segment_segment_batch(a0, a1, b0, b1) - ra - rb)
    return worst - margin
