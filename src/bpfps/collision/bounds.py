"""Bodies fitted to a robot's collision bodies: around them (bounding capsules and boxes,
the bounded back-end's first look), inside them (inscribed capsules: contact proven without
Coal), convex hulls, the points that bound a solid, and spheres that contain a body
(``load_robot(..., spheres=N)``, so that every example-robot-data robot can run on the
kernel). Each returns a new ``GeometryModel`` (or plain arrays); names and joints are kept.
"""

from __future__ import annotations

import hashlib
from collections.abc import Callable

import numpy as np
import pinocchio as pin

from bpfps.errors import OptionError


def convex_hulls(collision: pin.GeometryModel) -> pin.GeometryModel:
    """The collision model with each mesh replaced by its convex hull (Qhull)."""
    import coal

    out = pin.GeometryModel()
    for gobj in collision.geometryObjects:
        copy = gobj.copy()
        geometry = gobj.geometry
        if isinstance(geometry, coal.BVHModelBase):
            geometry.buildConvexHull(True, "Qt")
            copy.geometry = geometry.convex
        out.addGeometryObject(copy)
    return out


def bounding_capsules(collision: pin.GeometryModel) -> pin.GeometryModel:
    """The collision model with every moving body that is not a capsule or sphere replaced
    by a capsule containing it (:func:`bounding_capsule`), and every fixed one (a base) that
    is not a box by a box containing it (:func:`bounding_box`); names and joints kept."""
    import coal

    return _bounded(collision, (coal.Capsule, coal.Sphere), (coal.Box,))


def fitted_spheres(collision: pin.GeometryModel, per_body: int, seed: int = 0) -> pin.GeometryModel:
    """The collision model with every moving body that is not a capsule or sphere replaced
    by spheres that together contain it -- ``per_body`` a body on average, shared out by
    surface area (a link gets more than a finger, at least one each) -- and every fixed
    one (a base) that is not a box by a box that contains it (along the frame's axes or
    the body's principal axes, the smaller); joints kept, sphere ``k`` of body ``b`` named
    ``b_s<k>``.

    A mesh is covered by its triangles (Coal collides a mesh's surface), a convex hull, box
    or cylinder by the faces of the convex hull of :func:`shape_points` (which contains
    it). Each triangle lies inside one sphere (:func:`bpfps.collision.spheres.sphere_cover`:
    long triangles split, k-means from ``numpy.random.default_rng(seed)``, then a ball
    around each cluster's vertices, centred as deep as pays), so the spheres contain the
    body's surface (what that means for solids: :mod:`bpfps.collision.spheres`).

    Raises:
        OptionError: bad ``per_body``, or a body whose extent is not finite.
    """
    import coal

    from bpfps.collision.spheres import sphere_cover

    gen = np.random.default_rng(seed)
    out: list[pin.GeometryObject | None] = []
    covered: list[tuple[int, np.ndarray, Callable]] = []  # (slot, triangles, depth)
    for gobj in collision.geometryObjects:
        fixed = gobj.parentJoint == 0
        shape = gobj.geometry
        if isinstance(shape, coal.Capsule | coal.Sphere) or (fixed and isinstance(shape, coal.Box)):
            out.append(gobj.copy())
            continue
        points = shape_points(shape)
        if not np.all(np.isfinite(points)):
            raise OptionError("body", gobj.name, "a body of finite extent to cover")
        rotation, translation = gobj.placement.rotation, gobj.placement.translation
        if fixed:  # a body that never moves (a base plate): the smaller of two boxes
            in_frame = points @ rotation.T + translation
            low, high = in_frame.min(axis=0), in_frame.max(axis=0)  # along the frame's axes
            half_sides = 0.5 * (high - low) + 1e-9
            placement = pin.SE3(np.eye(3), 0.5 * (low + high))
            principal = bounding_box(in_frame)
            if np.prod(principal[0]) < np.prod(half_sides):
                half_sides, placement = principal
            copy = gobj.copy()
            copy.geometry = coal.Box(*(2.0 * half_sides))
            copy.placement = placement
            copy.meshScale = np.ones(3)
            out.append(copy)
            continue
        triangles, depth = _elements(shape, points)
        covered.append((len(out), triangles, depth))
        out.append(None)
    areas = np.array([_area(t) for _, t, _ in covered])
    budget = per_body * len(covered)
    shares = np.maximum(1, np.round(budget * areas / max(areas.sum(), 1e-300))).astype(int)
    for (slot, triangles, depth), count in zip(covered, shares, strict=True):
        gobj = collision.geometryObjects[slot]
        centres, radii = sphere_cover(triangles, int(count), gen, depth)
        rotation, translation = gobj.placement.rotation, gobj.placement.translation
        spheres = []
        for k, (centre, radius) in enumerate(zip(centres, radii, strict=True)):
            copy = gobj.copy()
            copy.name = f"{gobj.name}_s{k}"
            copy.geometry = coal.Sphere(float(radius))
            copy.placement = pin.SE3(np.eye(3), rotation @ centre + translation)
            copy.meshScale = np.ones(3)
            spheres.append(copy)
        out[slot] = spheres  # type: ignore[call-overload]
    model = pin.GeometryModel()
    for item in out:
        for gobj in item if isinstance(item, list) else [item]:
            model.addGeometryObject(gobj)
    return model


def _area(triangles: np.ndarray) -> float:
    """Total area of (m, 3, 3) triangles, m²."""
    t = triangles
    return float(0.5 * np.linalg.norm(np.cross(t[:, 1] - t[:, 0], t[:, 2] - t[:, 0]), axis=1).sum())


def _elements(shape, points: np.ndarray) -> tuple[np.ndarray, Callable]:
    """What a sphere cover must contain -- a mesh's triangles, or the faces of the convex
    hull of ``points`` (a solid: hull, box, cylinder...), (m, 3, 3) in the shape's own
    frame -- and how deep inside it points lie (m; for a mesh its distance to the
    surface, which Coal measures, taken as depth: the centres are tried inward only)."""
    import coal
    from scipy.spatial import ConvexHull

    if isinstance(shape, coal.BVHModelBase):
        vertices = np.asarray(shape.vertices(), dtype=np.float64)
        faces = np.array(
            [[shape.tri_indices(i)[k] for k in range(3)] for i in range(shape.num_tris)],
            dtype=np.intp,
        ).reshape(-1, 3)
        if faces.size:
            point = coal.Sphere(0.0)
            request, identity = coal.DistanceRequest(), coal.Transform3s()

            def mesh_depth(p: np.ndarray) -> np.ndarray:
                out = np.empty(p.shape[0])
                for k, x in enumerate(p):
                    where = coal.Transform3s(np.eye(3), x)
                    result = coal.DistanceResult()
                    out[k] = coal.distance(point, where, shape, identity, request, result)
                return np.maximum(out, 0.0)

            return vertices[faces], mesh_depth
    hull = ConvexHull(np.asarray(points, dtype=np.float64))
    normals, offsets = hull.equations[:, :3], hull.equations[:, 3]  # n·x + o <= 0 inside

    def hull_depth(p: np.ndarray) -> np.ndarray:
        return np.maximum(-(p @ normals.T + offsets).max(axis=1), 0.0)

    faces = hull.points[hull.simplices]
    facing = np.einsum(
        "ij,ij->i", np.cross(faces[:, 1] - faces[:, 0], faces[:, 2] - faces[:, 0]), normals
    )
    faces[facing < 0.0] = faces[facing < 0.0][:, ::-1]  # wound outward, as a mesh's are
    return faces, hull_depth


def bounding_geometry(
    collision: pin.GeometryModel, robot: tuple[pin.GeometryModel, list] | None = None
) -> pin.GeometryModel:
    """Bodies the compiled kernel measures, each containing the body it stands for: as
    :func:`bounding_capsules`, but fixed spheres and capsules stay as they are (obstacles
    too). Its distances are lower bounds on the real ones (the Coal back-end's accelerator).

    ``robot``: :func:`robot_bounding_geometry` of the robot whose bodies ``collision``
    begins with (a scene's geometry model: the robot's bodies, then objects in hand and
    obstacles). A body fitted there is taken as it is where the body at the same index
    here is the same (:func:`body_key`: name, joint, frame, placement, scale and shape);
    every other body is fitted here.

    Raises:
        OptionError: a body whose extent is not finite (a plane, a half-space).
    """
    import coal

    keep = ((coal.Capsule, coal.Sphere), (coal.Box, coal.Capsule, coal.Sphere))
    return _bounded(collision, *keep, fitted=robot)


def robot_bounding_geometry(
    cache: dict, collision: pin.GeometryModel
) -> tuple[pin.GeometryModel, list]:
    """(:func:`bounding_geometry` of a robot's own collision model, the :func:`body_key`
    of each of its bodies), computed once per robot-side ``cache``
    (:attr:`bpfps.model.RobotModel.checker_cache`)."""
    key = ("bounding geometry", collision.ngeoms)
    if key not in cache:
        cache[key] = (
            bounding_geometry(collision),
            [body_key(g) for g in collision.geometryObjects],
        )
    return cache[key]


def body_key(gobj) -> tuple:
    """What a body's bounding body depends on: its name, joint, frame, placement, scale,
    shape type and shape (a primitive's sizes, a mesh's file and vertex or point count)."""
    shape = gobj.geometry
    sizes = tuple(
        float(getattr(shape, name)) for name in ("radius", "halfLength") if hasattr(shape, name)
    )
    if hasattr(shape, "halfSide"):
        sizes += tuple(np.asarray(shape.halfSide, dtype=float).tolist())
    vertices = tuple(int(getattr(shape, name, -1)) for name in ("num_vertices", "num_points"))
    return (
        gobj.name,
        int(gobj.parentJoint),
        int(gobj.parentFrame),
        np.asarray(gobj.placement.homogeneous, dtype=float).tobytes(),
        np.asarray(gobj.meshScale, dtype=float).tobytes(),
        type(shape).__name__,
        sizes,
        str(getattr(gobj, "meshPath", "")),
        vertices,
    )


def inner_geometry(collision: pin.GeometryModel) -> tuple[pin.GeometryModel, np.ndarray]:
    """Bodies the compiled kernel measures, each *inside* the body it stands for: capsules,
    spheres and boxes as they are, every other solid body (convex hulls, moving boxes,
    cylinders, cones) replaced by a capsule it contains (:func:`inscribed_capsule`). An
    inner distance is therefore an upper bound on the real one: inner bodies within the
    margin prove the real ones are, without asking Coal.

    Returns:
        (geometry model, inside): ``inside[i]`` is False where body i has no inner body
        (a triangle mesh, which Coal treats as a surface, or a degenerate solid); its
        stand-in sphere must not be used.
    """
    import coal

    out = pin.GeometryModel()
    inside = np.ones(len(collision.geometryObjects), dtype=bool)
    for i, gobj in enumerate(collision.geometryObjects):
        copy = gobj.copy()
        shape = gobj.geometry
        fixed = gobj.parentJoint == 0
        if not isinstance(shape, (coal.Capsule, coal.Sphere) + ((coal.Box,) if fixed else ())):
            points = _solid_points(shape)
            found = None
            if points is not None:
                in_joint = points @ gobj.placement.rotation.T + gobj.placement.translation
                found = inscribed_capsule(in_joint)
            if found is None:
                inside[i] = False
                copy.geometry = coal.Sphere(1.0)
                copy.placement = pin.SE3.Identity()
            else:
                radius, half, placement = found
                copy.geometry = coal.Capsule(radius, 2.0 * half)
                copy.placement = placement
            copy.meshScale = np.ones(3)
        out.addGeometryObject(copy)
    return out, inside


def hull_points(collision: pin.GeometryModel) -> list[np.ndarray | None]:
    """For each moving body that is not a capsule or sphere, points (n, 3) in its joint's
    frame whose convex hull contains it (a convex hull's vertices, a mesh's vertices, a
    box's corners, a cylinder's circumscribed polygons); None for the others."""
    import coal

    out: list[np.ndarray | None] = []
    for gobj in collision.geometryObjects:
        if gobj.parentJoint == 0 or isinstance(gobj.geometry, coal.Capsule | coal.Sphere):
            out.append(None)
            continue
        points = shape_points(gobj.geometry)
        out.append(
            np.ascontiguousarray(points @ gobj.placement.rotation.T + gobj.placement.translation)
        )
    return out


def _solid_points(shape) -> np.ndarray | None:
    """Points whose convex hull lies inside the solid ``shape`` (its own frame), or None
    (a triangle mesh: Coal collides its surface only; an ellipsoid or anything else)."""
    import coal

    if isinstance(shape, coal.ConvexBase | coal.Box):  # its own vertices, as for bounding
        return shape_points(shape)
    if isinstance(shape, coal.Cylinder | coal.Cone):  # a 64-gon inscribed in each circle
        angles = np.linspace(0.0, 2.0 * np.pi, 64, endpoint=False)
        ring = np.stack([np.cos(angles), np.sin(angles)], axis=1) * shape.radius
        base = np.c_[ring, np.full(64, -shape.halfLength)]
        if isinstance(shape, coal.Cone):
            return np.concatenate([base, [[0.0, 0.0, shape.halfLength]]])
        return np.concatenate([base, np.c_[ring, np.full(64, shape.halfLength)]])
    return None


def inscribed_capsule(points: np.ndarray) -> tuple[float, float, pin.SE3] | None:
    """A capsule inside the convex hull of ``points`` (n, 3): (radius, half length,
    placement with the capsule's axis as the placement's z), or None when the hull is
    flat.

    The hull's faces are half-spaces ``n·x + o <= 0``. From the centre of a large ball
    inside them (:func:`_deep_point`), along each principal axis of the points, a capsule
    of radius ρ fits from ``lo(ρ)`` to ``hi(ρ)`` (the ends' balls inside every face, so the
    whole capsule is); over a grid of ρ the largest volume is kept. A tiny slack (1e-9 m)
    is taken off the radius for rounding.
    """
    points = np.ascontiguousarray(points, dtype=np.float64)
    key = hashlib.blake2b(points.tobytes(), digest_size=16).digest()
    if key not in _INSCRIBED:  # a body of a robot loaded again: its capsule once a process
        if len(_INSCRIBED) >= _INSCRIBED_KEPT:
            _INSCRIBED.pop(next(iter(_INSCRIBED)))
        _INSCRIBED[key] = _stored_capsule(key, points)
    found = _INSCRIBED[key]
    return None if found is None else (found[0], found[1], pin.SE3(found[2]))


def _stored_capsule(key: bytes, points: np.ndarray) -> tuple[float, float, np.ndarray] | None:
    """:func:`_inscribed_capsule` of ``points`` (digest ``key``), kept in :mod:`bpfps.store`
    across processes as 18 numbers: radius, half length, the placement's 4×4 matrix (NaN:
    no capsule). A stored value is used only when it is a capsule centred inside the
    points' bounding box with a positive radius and a rotation (anything else: computed
    again). An inner body only ever proves contact, so even a wrong one could make a
    checker refuse a free state, never accept one in collision."""
    from bpfps import store

    kept = store.load_array("inscribed-capsule", key, _CAPSULE_SOURCES)
    if kept is not None and kept.shape == (18,):
        if np.all(np.isnan(kept)):
            return None
        radius, half, matrix = float(kept[0]), float(kept[1]), kept[2:].reshape(4, 4)
        low, high = points.min(axis=0), points.max(axis=0)
        if (
            np.all(np.isfinite(kept))
            and radius > 0.0
            and half >= 0.0
            and np.all(low - 1e-9 <= matrix[:3, 3])
            and np.all(matrix[:3, 3] <= high + 1e-9)
            and np.allclose(matrix[:3, :3].T @ matrix[:3, :3], np.eye(3), atol=1e-9)
        ):
            return radius, half, matrix.copy()
    found = _inscribed_capsule(points)
    value = (
        np.full(18, np.nan)
        if found is None
        else np.concatenate([[found[0], found[1]], found[2].homogeneous.ravel()])
    )
    store.store_array("inscribed-capsule", key, _CAPSULE_SOURCES, value)
    return None if found is None else (found[0], found[1], found[2].homogeneous.copy())


#: The sources an inscribed capsule is computed by (a stored one is of this code).
_CAPSULE_SOURCES = (__file__,)


#: Inscribed capsules computed in this process, by their points' digest (at most
#: :data:`_INSCRIBED_KEPT`, the oldest dropped first).
_INSCRIBED: dict[bytes, tuple[float, float, np.ndarray] | None] = {}
_INSCRIBED_KEPT = 4096


def _inscribed_capsule(points: np.ndarray) -> tuple[float, float, pin.SE3] | None:
    """:func:`inscribed_capsule`, computed."""
    from scipy.spatial import ConvexHull, QhullError

    try:
        faces = ConvexHull(points).equations  # unit normals, n·x + o <= 0 inside
    except QhullError:
        return None
    normals, offsets = faces[:, :3], faces[:, 3]
    centre = _deep_point(normals, offsets, points.mean(axis=0))
    room = -(normals @ centre + offsets)  # each face's distance from the centre
    if not room.min() > 1e-9:
        return None
    rel = points - points.mean(axis=0)
    _, vectors = np.linalg.eigh(rel.T @ rel + 1e-18 * np.eye(3))
    best = None
    for axis in vectors.T:
        g = normals @ axis  # a point c + t·axis has room − t·g to face j
        radii = np.linspace(0.0, room.min(), 201)[1:]
        slack = room[None, :] - radii[:, None]  # (ρ, face)
        with np.errstate(divide="ignore", invalid="ignore"):
            bound = slack / g[None, :]
        hi = np.where(g > 0.0, bound, np.inf).min(axis=1)
        lo = np.where(g < 0.0, bound, -np.inf).max(axis=1)
        volume = np.pi * radii**2 * (hi - lo) + 4.0 / 3.0 * np.pi * radii**3
        k = int(np.argmax(volume))
        if best is None or volume[k] > best[0]:
            best = (volume[k], radii[k], lo[k], hi[k], axis)
    _, radius, lo, hi, axis = best
    middle = centre + 0.5 * (lo + hi) * axis
    return float(radius) - 1e-9, 0.5 * float(hi - lo), pin.SE3(_frame_with_z(axis), middle)


def _deep_point(normals: np.ndarray, offsets: np.ndarray, start: np.ndarray) -> np.ndarray:
    """A point deep inside the half-spaces ``normals·x + offsets <= 0`` (unit normals): the
    centre of the largest inner ball, approached by subgradient ascent on the distance to
    the nearest face from ``start`` (inside), steps shrinking as 1/k; the best point seen.
    Any inside point serves (the capsule is then smaller, never outside); no solver needed.
    """
    point = np.asarray(start, dtype=np.float64).copy()
    room = -(normals @ point + offsets)
    best, depth = point.copy(), float(room.min())
    step = 0.25 * float(np.abs(offsets).max() + 1e-12)
    for k in range(1, 301):
        nearest = int(np.argmin(room))
        point = point - (step / k) * normals[nearest]
        room = -(normals @ point + offsets)
        if room.min() > depth:
            best, depth = point.copy(), float(room.min())
    return best


def _bounded(
    collision: pin.GeometryModel,
    moving_keep: tuple,
    fixed_keep: tuple,
    fitted: tuple[pin.GeometryModel, list] | None = None,
):
    import coal

    out = pin.GeometryModel()
    done, keys = (fitted[0].geometryObjects, fitted[1]) if fitted is not None else ([], [])
    for i, gobj in enumerate(collision.geometryObjects):
        copy = gobj.copy()
        if i < len(keys) and keys[i] == body_key(gobj):
            copy.geometry = done[i].geometry  # fitted to the same body before
            copy.placement = done[i].placement
            copy.meshScale = done[i].meshScale
            out.addGeometryObject(copy)
            continue
        fixed = gobj.parentJoint == 0
        if not isinstance(gobj.geometry, fixed_keep if fixed else moving_keep):
            points = shape_points(gobj.geometry)
            if not np.all(np.isfinite(points)):
                raise OptionError("body", gobj.name, "a body of finite extent to bound")
            in_joint = points @ gobj.placement.rotation.T + gobj.placement.translation
            if fixed:  # a body that never moves (a base plate): a box fits it better
                half_sides, placement = bounding_box(in_joint)
                copy.geometry = coal.Box(*(2.0 * half_sides))
            else:
                radius, half, placement = bounding_capsule(in_joint)
                copy.geometry = coal.Capsule(radius, 2.0 * half)
            copy.placement = placement
            copy.meshScale = np.ones(3)
        out.addGeometryObject(copy)
    return out


def bounding_box(points: np.ndarray) -> tuple[np.ndarray, pin.SE3]:
    """A box containing ``points`` (n, 3) along their principal axes: (half sides,
    placement of its centre)."""
    points = np.asarray(points, dtype=np.float64)
    rel = points - points.mean(axis=0)
    _, vectors = np.linalg.eigh(rel.T @ rel + 1e-18 * np.eye(3))
    if np.linalg.det(vectors) < 0.0:
        vectors[:, 0] = -vectors[:, 0]
    local = points @ vectors
    low, high = local.min(axis=0), local.max(axis=0)
    half = 0.5 * (high - low) + 1e-9
    return half, pin.SE3(vectors, vectors @ (0.5 * (low + high)))


def shape_points(shape) -> np.ndarray:
    """Points whose convex hull contains ``shape`` (its own frame)."""
    import coal

    if isinstance(shape, coal.BVHModelBase):
        return np.asarray(shape.vertices(), dtype=np.float64)
    if isinstance(shape, coal.ConvexBase):
        return np.asarray(shape.points(), dtype=np.float64)
    if isinstance(shape, coal.Cylinder):  # its two end discs, sampled densely, radius grown
        angles = np.linspace(0.0, 2.0 * np.pi, 64, endpoint=False)
        grow = 1.0 / np.cos(np.pi / 64)  # the 64-gon around the circle contains it
        ring = np.stack([np.cos(angles), np.sin(angles)], axis=1) * shape.radius * grow
        return np.concatenate(
            [np.c_[ring, np.full(64, z)] for z in (-shape.halfLength, shape.halfLength)]
        )
    shape.computeLocalAABB()  # boxes and anything else: the corners of its bounding box
    low, high = np.asarray(shape.aabb_local.min_), np.asarray(shape.aabb_local.max_)
    return np.array(
        [[x, y, z] for x in (low[0], high[0]) for y in (low[1], high[1]) for z in (low[2], high[2])]
    )


def bounding_capsule(points: np.ndarray) -> tuple[float, float, pin.SE3]:
    """A capsule containing ``points`` (n, 3): (radius, half length, placement with the
    capsule's axis as the placement's z).

    For each principal axis of the points: the radius is the largest distance from the
    axis through their mean, and the segment is as short as that radius allows (each
    point within the radius of the segment). The capsule of least volume is kept; a
    tiny absolute slack (1e-9 m) covers rounding.
    """
    points = np.asarray(points, dtype=np.float64)
    centre = points.mean(axis=0)
    rel = points - centre
    _, vectors = np.linalg.eigh(rel.T @ rel + 1e-18 * np.eye(3))
    best = None
    for axis in vectors.T:
        t = rel @ axis
        perp = np.linalg.norm(rel - np.outer(t, axis), axis=1)
        radius = float(perp.max())
        room = np.sqrt(np.maximum(radius**2 - perp**2, 0.0))
        lo, hi = float((t + room).min()), float((t - room).max())
        if lo > hi:  # a sphere is enough
            mid = 0.5 * (lo + hi)
            radius = float(np.linalg.norm(rel - mid * axis, axis=1).max())
            lo = hi = mid
        radius += 1e-9  # after the segment is fixed: the slack covers its rounding
        volume = np.pi * radius**2 * (hi - lo) + 4.0 / 3.0 * np.pi * radius**3
        if best is None or volume < best[0]:
            best = (volume, radius, 0.5 * (hi - lo), centre + 0.5 * (lo + hi) * axis, axis)
    _, radius, half, middle, axis = best
    return radius, half, pin.SE3(_frame_with_z(axis), middle)


def _frame_with_z(z: np.ndarray) -> np.ndarray:
    """A rotation whose third column is the unit vector ``z``."""
    z = z / np.linalg.norm(z)
    helper = np.array([1.0, 0.0, 0.0]) if abs(z[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    x = np.cross(helper, z)
    x /= np.linalg.norm(x)
    return np.stack([x, np.cross(z, x), z], axis=1)
