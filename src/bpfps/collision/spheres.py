"""Spheres that contain a body's surface: a cover of its triangles by a few balls.

A body is given by the triangles of its surface (a mesh's own, or a convex solid's hull
faces). :func:`sphere_cover` first splits every triangle longer than a share of the body's
size into four (:func:`subdivide`; the pieces make up the triangle exactly), clusters the
pieces (k-means on their centroids, weighted by area, from a seeded generator) and gives
each cluster the smallest ball it can find around every vertex of its pieces. A ball is
convex, so it contains each of its pieces whole; the balls together contain the surface.
That is the guarantee -- containment of the surface, exact up to 1e-9 m of rounding slack.
Coal collides a mesh's surface too; for a solid it means that something wholly inside the
body, touching no face, is not seen -- which no certified motion from a valid state can
bring about, since to get there it must cross a face. What containment costs is the balls'
bulge beyond the body (:func:`bulge`), which more balls make smaller.

Pure numpy; the robot-side use (a robot's meshes as spheres for the compiled kernel) is
:func:`bpfps.collision.bounds.fitted_spheres`.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from bpfps.errors import OptionError

__all__ = ["SLACK_M", "bulge", "enclosing_ball", "sphere_cover", "subdivide"]

#: Added to every radius: covers the rounding of the radius' own arithmetic, m.
SLACK_M = 1e-9

#: Lloyd iterations of the clustering (it settles in a few on link meshes).
LLOYD_ITERATIONS = 12

#: At most this many triangles after subdivision (a bound on the fitting's memory).
MAX_PIECES = 200_000


def subdivide(triangles: np.ndarray, longest: float) -> np.ndarray:
    """Split (m, 3, 3) triangles into four at their edges' midpoints until no edge is
    longer than ``longest`` (m) -- or until :data:`MAX_PIECES` would be exceeded. The
    pieces of a triangle make it up exactly."""
    tri = np.asarray(triangles, dtype=np.float64)
    while True:
        edges = np.stack(
            [
                np.linalg.norm(tri[:, 1] - tri[:, 0], axis=1),
                np.linalg.norm(tri[:, 2] - tri[:, 1], axis=1),
                np.linalg.norm(tri[:, 0] - tri[:, 2], axis=1),
            ],
            axis=1,
        ).max(axis=1)
        big = edges > longest
        if not big.any() or tri.shape[0] + 3 * int(big.sum()) > MAX_PIECES:
            return tri
        a, b, c = tri[big, 0], tri[big, 1], tri[big, 2]
        ab, bc, ca = 0.5 * (a + b), 0.5 * (b + c), 0.5 * (c + a)
        pieces = ((a, ab, ca), (ab, b, bc), (ca, bc, c), (ab, bc, ca))
        split = np.concatenate([np.stack(t, axis=1) for t in pieces])
        tri = np.concatenate([tri[~big], split])


def enclosing_ball(points: np.ndarray, iterations: int = 64) -> tuple[np.ndarray, float]:
    """A small ball containing ``points`` (n, 3): (centre, radius).

    Bădoiu and Clarkson's iteration (the centre steps toward the farthest point by 1/(t+1))
    from the bounding box's centre; the radius is then the exact largest distance from the
    centre found (plus :data:`SLACK_M`), so the ball contains every point whatever the
    iteration's progress. Within a few per cent of the smallest ball after 64 steps on link meshes.
    """
    pts = np.asarray(points, dtype=np.float64).reshape(-1, 3)
    centre = 0.5 * (pts.min(axis=0) + pts.max(axis=0))
    best_c = centre.copy()
    best_r = float(np.sqrt(((pts - centre) ** 2).sum(axis=1).max()))
    for t in range(1, iterations + 1):
        far = pts[int(((pts - centre) ** 2).sum(axis=1).argmax())]
        centre = centre + (far - centre) / (t + 1)
        r = float(np.sqrt(((pts - centre) ** 2).sum(axis=1).max()))
        if r < best_r:
            best_c, best_r = centre.copy(), r
    return best_c, best_r + SLACK_M


def sphere_cover(
    triangles: np.ndarray,
    count: int,
    rng: np.random.Generator,
    depth: Callable[[np.ndarray], np.ndarray] | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """At most ``count`` balls that together contain every triangle (module docstring).

    Triangles longer than the body's bounding-box diagonal over ``2·√count`` are split
    first, so that no long sliver forces a ball as large as the body.

    Args:
        triangles: (m, 3, 3), m >= 1, finite.
        count: the number of balls wanted, >= 1 (fewer when a cluster ends empty).
        rng: the generator the clustering starts from (same generator state, same balls).
        depth: (n, 3) points → how deep inside the body each lies (m; 0 outside), to place
            each ball's centre: the smallest ball around a patch of surface is centred on
            the patch and bulges out by its radius, while one centred deeper bulges out by
            about its radius less its depth. With ``depth`` each ball's centre is the point
            on the line from its patch inward (against the patch's area-weighted normal, or
            toward the body's centre) that makes radius − depth least. Containment never
            depends on it: a ball's radius is always the distance to its farthest vertex.

    Returns:
        (centres (k, 3), radii (k,)), m.

    Raises:
        OptionError: bad ``count`` or triangles.
    """
    if isinstance(count, bool) or not isinstance(count, int | np.integer) or count < 1:
        raise OptionError("spheres", count, "an int >= 1 (spheres per body)")
    e = np.asarray(triangles, dtype=np.float64)
    if e.ndim != 3 or e.shape[0] < 1 or e.shape[1:] != (3, 3):
        raise OptionError("triangles", e.shape, "(m, 3, 3) triangles, m >= 1")
    if not np.all(np.isfinite(e)):
        raise OptionError("triangles", "not finite", "finite vertex coordinates")
    flat = e.reshape(-1, 3)
    diagonal = float(np.linalg.norm(flat.max(axis=0) - flat.min(axis=0)))
    e = subdivide(e, diagonal / (2.0 * np.sqrt(count)))
    centroids = e.mean(axis=1)
    area = 0.5 * np.linalg.norm(np.cross(e[:, 1] - e[:, 0], e[:, 2] - e[:, 0]), axis=1)
    weights = area + 1e-12
    k = min(int(count), e.shape[0])
    # k-means++ seeding on the centroids, weighted by size, then Lloyd iterations
    centres = [centroids[rng.choice(e.shape[0], p=weights / weights.sum())]]
    for _ in range(1, k):
        d2 = np.min([((centroids - c) ** 2).sum(axis=1) for c in centres], axis=0) * weights
        if d2.sum() <= 0.0:
            break
        centres.append(centroids[rng.choice(e.shape[0], p=d2 / d2.sum())])
    c = np.array(centres)
    for _ in range(LLOYD_ITERATIONS):
        label = ((centroids[:, None, :] - c[None, :, :]) ** 2).sum(axis=2).argmin(axis=1)
        for j in range(c.shape[0]):
            mine = label == j
            if mine.any():
                c[j] = (centroids[mine] * weights[mine, None]).sum(axis=0) / weights[mine].sum()
    label = ((centroids[:, None, :] - c[None, :, :]) ** 2).sum(axis=2).argmin(axis=1)
    normals = np.cross(e[:, 1] - e[:, 0], e[:, 2] - e[:, 0])  # length: twice the area
    middle = 0.5 * (flat.max(axis=0) + flat.min(axis=0))
    out_c, out_r = [], []
    for j in range(c.shape[0]):
        mine = label == j
        if not mine.any():
            continue
        vertices = e[mine].reshape(-1, 3)
        centre, radius = enclosing_ball(vertices)
        if depth is not None:
            centre, radius = _deeper(
                centre, radius, vertices, normals[mine], middle, diagonal, depth
            )
        out_c.append(centre)
        out_r.append(radius)
    return np.array(out_c), np.array(out_r)


#: Centres tried along each patch's inward line (:func:`sphere_cover` with ``depth``).
DEPTH_STEPS = 24


def _deeper(centre, radius, vertices, normals, middle, diagonal, depth):
    """The centre on the patch's inward line with the least radius − depth (see
    :func:`sphere_cover`), and its radius (farthest vertex + slack)."""
    inward = -normals.sum(axis=0)
    if not np.linalg.norm(inward) > 1e-12 * diagonal * diagonal:
        inward = middle - centre
    length = float(np.linalg.norm(inward))
    if not length > 0.0:
        return centre, radius
    steps = np.linspace(0.0, 0.5 * diagonal, DEPTH_STEPS)
    tried = centre + steps[:, None] * (inward / length)
    radii = np.sqrt(((vertices[None, :, :] - tried[:, None, :]) ** 2).sum(axis=2).max(axis=1))
    score = radii - np.asarray(depth(tried), dtype=np.float64)
    best = int(np.argmin(np.where(np.isfinite(score), score, np.inf)))
    if not score[best] < radius - float(depth(centre[None])[0]):
        return centre, radius
    return tried[best], float(radii[best]) + SLACK_M


def bulge(centres: np.ndarray, radii: np.ndarray, distance_to_body, samples: int = 200) -> float:
    """How far the balls reach beyond the body, m: the largest ``distance_to_body(p)`` over
    points p on the balls' spheres that no other ball contains (the cover's outer surface,
    ``samples`` Fibonacci points a ball). ``distance_to_body`` takes (n, 3) points and gives
    their distances (0 inside or on the body)."""
    n = np.arange(samples) + 0.5
    phi = np.arccos(1.0 - 2.0 * n / samples)
    theta = np.pi * (1.0 + 5.0**0.5) * n
    unit = np.stack([np.cos(theta) * np.sin(phi), np.sin(theta) * np.sin(phi), np.cos(phi)], 1)
    worst = 0.0
    for i, (c, r) in enumerate(zip(centres, radii, strict=True)):
        pts = c + r * unit
        outer = np.ones(samples, dtype=bool)
        for j, (c2, r2) in enumerate(zip(centres, radii, strict=True)):
            if j != i:
                outer &= ((pts - c2) ** 2).sum(axis=1) > r2 * r2
        if outer.any():
            worst = max(worst, float(np.max(distance_to_body(pts[outer]))))
    return worst
