"""A compiled (numba) kinematics + distance kernel for revolute/prismatic trees of capsules.

What it covers: a Pinocchio model whose joints are revolute (any fixed axis) or prismatic,
bodies that are Coal capsules, spheres and boxes (moving or fixed), and cylinders as the
capsules that contain them. For such a scene
one call does forward kinematics and every pair's distance (VAMP's "fkcc"), and the
certified march of :mod:`bpfps.collision.march` runs whole edges inside compiled code. On a
robot of spheres a straight motion is certified by its bodies' chords instead
(:func:`sweep_certify`: a body strays from its chord by the square of the piece, so a
motion that passes close to an obstacle is proven in a few halvings).
Coal stays the reference: the tests compare every pair distance against Coal to 1e-9 m,
and anything the kernel does not cover (meshes, other joints)
raises :class:`KernelUnsupported` so that the caller falls back to Coal.

Data layout (plain arrays, so that a call passes few arguments):

* ``jt`` (J, 18) float64, one row per joint in Pinocchio's order (parents first):
  ``[kind, parent, q_index, axis(3), R(9) row-major, p(3)]`` with ``kind`` 0 revolute,
  1 prismatic; ``parent`` the row of the parent joint (-1: the world); ``R, p`` the joint
  placement in the parent frame (at zero joint value).
* ``bd`` (B, 18) float64, one row per body: ``[joint, kind, radius, p0(3), p1(3), R(9)]``.
  ``kind`` 0: a segment swept by ``radius`` (capsule; a sphere has p0 = p1), with ``p0, p1``
  in the frame of joint row ``joint`` (-1: world, fixed) and half its length in column 9;
  ``kind`` 1: a fixed box with centre ``p0``, half sides ``p1`` and rotation ``R`` (world);
  ``kind`` 2: a moving box, the same in the frame of joint row ``joint``.
* ``world`` (B, :data:`WORLD_COLUMNS`) float64, the bodies as placed at one configuration
  (:func:`place_bodies`): a segment's world ends in columns 0-5; a box's world centre, half
  sides and rotation in columns 3-17, the layout of its ``bd`` row, so that the box
  distances read a box from ``world`` as they would from ``bd``.
* ``pr`` (P, 2) int64 body rows of each checked pair; ``margin`` is subtracted from every
  distance, so the kernel reports clearances.
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass
from typing import NamedTuple

import coal
import numpy as np
import pinocchio as pin

from bpfps import jit  # numba's cache folder, chosen before any decoration
from bpfps.collision import march

with warnings.catch_warnings():
    warnings.simplefilter("ignore")
    import numba as nb
    from numba.core import types
    from numba.extending import overload

_JOINT_KINDS = {
    "JointModelRX": (0, (1.0, 0.0, 0.0)),
    "JointModelRY": (0, (0.0, 1.0, 0.0)),
    "JointModelRZ": (0, (0.0, 0.0, 1.0)),
    "JointModelPX": (1, (1.0, 0.0, 0.0)),
    "JointModelPY": (1, (0.0, 1.0, 0.0)),
    "JointModelPZ": (1, (0.0, 0.0, 1.0)),
}


class KernelUnsupported(Exception):
    """The model or geometry holds something the compiled kernel does not cover."""


@dataclass(frozen=True)
class KernelModel:
    """The arrays of one kinematic tree and its bodies (see the module docstring)."""

    jt: np.ndarray
    bd: np.ndarray
    nq: int

    @property
    def joints(self) -> int:
        return int(self.jt.shape[0])


def joint_rows(model: pin.Model) -> np.ndarray:
    """The ``jt`` array of a Pinocchio model (raises :class:`KernelUnsupported`)."""
    jt = np.zeros((model.njoints - 1, 18))
    for j in range(1, model.njoints):
        joint = model.joints[j]
        name = joint.shortname()
        if name in _JOINT_KINDS:
            kind, axis = _JOINT_KINDS[name]
        elif name in ("JointModelRevoluteUnaligned", "JointModelPrismaticUnaligned"):
            kind = 0 if name == "JointModelRevoluteUnaligned" else 1
            axis = np.asarray(joint.extract().axis, dtype=np.float64)
            axis = tuple(axis / np.linalg.norm(axis))
        else:
            raise KernelUnsupported(f"joint {model.names[j]!r} is {name}")
        if joint.nq != 1:
            raise KernelUnsupported(f"joint {model.names[j]!r} has {joint.nq} values")
        placement = model.jointPlacements[j]
        jt[j - 1, 0] = kind
        jt[j - 1, 1] = model.parents[j] - 1
        jt[j - 1, 2] = joint.idx_q
        jt[j - 1, 3:6] = axis
        jt[j - 1, 6:15] = placement.rotation.ravel()
        jt[j - 1, 15:18] = placement.translation
    return jt


def body_rows(geometry_model: pin.GeometryModel) -> np.ndarray:
    """The ``bd`` array of a geometry model (raises :class:`KernelUnsupported`).

    A cylinder is checked as the capsule that contains it (same axis, radius and length:
    it bulges by the radius beyond each end face), so every state the kernel accepts is
    free for the cylinder (:func:`capsule_stand_ins` names them). Its proofs stay sound for
    the cylinder: the capsule's distance is at most the cylinder's, and the lever arms
    are the capsule's, never shorter."""
    bd = np.zeros((geometry_model.ngeoms, 18))
    for i, g in enumerate(geometry_model.geometryObjects):
        shape, placement = g.geometry, g.placement
        bd[i, 0] = g.parentJoint - 1
        if isinstance(shape, coal.Capsule | coal.Sphere | coal.Cylinder):
            half = 0.0 if isinstance(shape, coal.Sphere) else shape.halfLength
            tip = placement.rotation[:, 2] * half
            bd[i, 1] = 0
            bd[i, 2] = shape.radius
            bd[i, 3:6] = placement.translation - tip
            bd[i, 6:9] = placement.translation + tip
            bd[i, 9] = half  # the ball about the segment's middle: radius half + radius
        elif isinstance(shape, coal.Box):  # fixed (kind 1) or moving with its joint (2)
            bd[i, 1] = 1 if g.parentJoint == 0 else 2
            bd[i, 3:6] = placement.translation
            bd[i, 6:9] = shape.halfSide
            bd[i, 9:18] = placement.rotation.ravel()
        else:
            where = "moving" if g.parentJoint else "fixed"
            raise KernelUnsupported(f"body {g.name!r} is a {where} {type(shape).__name__}")
    return bd


def capsule_stand_ins(geometry_model: pin.GeometryModel) -> tuple[str, ...]:
    """The bodies the kernel checks as the capsules that contain them (the cylinders)."""
    return tuple(
        g.name for g in geometry_model.geometryObjects if isinstance(g.geometry, coal.Cylinder)
    )


def owner_rows(pairs: np.ndarray, owner: np.ndarray, reach: np.ndarray) -> np.ndarray:
    """The kernel's ``owner`` table (P, nq + 1) int64: :class:`PairSet`'s ``owner`` (which
    body of pair p joint column c moves alone: 1 the first, 2 the second, 0 neither or
    both) and a last column, 1 where no column moving either body (``reach > 0``) moves
    both. Those pairs' lever sums and rates are the sums of their two bodies'."""
    pairs = np.asarray(pairs, dtype=np.int64).reshape(-1, 2)
    owner = np.asarray(owner, dtype=np.int64)
    moves = np.asarray(reach) > 0.0
    first, second = moves[pairs[:, 0]], moves[pairs[:, 1]]
    alone = np.all((first == (owner == 1)) & (second == (owner == 2)), axis=1)
    return np.ascontiguousarray(np.c_[owner, alone.astype(np.int64)])


def kernel_model(model: pin.Model, geometry_model: pin.GeometryModel) -> KernelModel:
    """The kernel's arrays for a model and its geometry (raises :class:`KernelUnsupported`)."""
    return KernelModel(joint_rows(model), body_rows(geometry_model), int(model.nq))


# --------------------------------------------------------------------------- kinematics


@nb.njit(cache=True, fastmath=False, inline="always")
def forward(jt, q, rot, pos):  # pragma: no cover - compiled
    """World rotation ``rot[j]`` (3×3) and origin ``pos[j]`` of every joint at ``q``."""
    for j in range(jt.shape[0]):
        parent = int(jt[j, 1])
        value = q[int(jt[j, 2])]
        # placement in the world: parent ∘ placement
        if parent < 0:
            for r in range(3):
                for c in range(3):
                    rot[j, r, c] = jt[j, 6 + 3 * r + c]
                pos[j, r] = jt[j, 15 + r]
        else:
            for r in range(3):
                acc = rot[parent, r, 0] * jt[j, 15]
                acc += rot[parent, r, 1] * jt[j, 16]
                acc += rot[parent, r, 2] * jt[j, 17]
                pos[j, r] = pos[parent, r] + acc
                for c in range(3):
                    rot[j, r, c] = (
                        rot[parent, r, 0] * jt[j, 6 + c]
                        + rot[parent, r, 1] * jt[j, 9 + c]
                        + rot[parent, r, 2] * jt[j, 12 + c]
                    )
        ux, uy, uz = jt[j, 3], jt[j, 4], jt[j, 5]
        if jt[j, 0] == 1.0:  # prismatic: translate along the axis
            for r in range(3):
                pos[j, r] += value * (rot[j, r, 0] * ux + rot[j, r, 1] * uy + rot[j, r, 2] * uz)
            continue
        c, s = math.cos(value), math.sin(value)
        if ux == 0.0 and uy == 0.0:  # about z (±): columns 0 and 1 rotate
            s = s * uz
            for r in range(3):
                x, y = rot[j, r, 0], rot[j, r, 1]
                rot[j, r, 0] = c * x + s * y
                rot[j, r, 1] = -s * x + c * y
            continue
        # Rodrigues: rot ← rot · (c I + s [u]× + (1 − c) u uᵀ)
        t = 1.0 - c
        m00, m01, m02 = c + t * ux * ux, t * ux * uy - s * uz, t * ux * uz + s * uy
        m10, m11, m12 = t * ux * uy + s * uz, c + t * uy * uy, t * uy * uz - s * ux
        m20, m21, m22 = t * ux * uz - s * uy, t * uy * uz + s * ux, c + t * uz * uz
        for r in range(3):
            x, y, z = rot[j, r, 0], rot[j, r, 1], rot[j, r, 2]
            rot[j, r, 0] = x * m00 + y * m10 + z * m20
            rot[j, r, 1] = x * m01 + y * m11 + z * m21
            rot[j, r, 2] = x * m02 + y * m12 + z * m22


#: Columns of a ``world`` array (module docstring): a box's placed row is its ``bd`` row's
#: columns 3-17.
WORLD_COLUMNS = 18


@nb.njit(cache=True)
def _narrow_world():  # pragma: no cover - compiled
    raise ValueError("world must have WORLD_COLUMNS (18) columns")


@nb.njit(cache=True, inline="always")
def place_bodies(bd, rot, pos, world):  # pragma: no cover - compiled
    """Every body as placed at the configuration of the last :func:`forward` (module
    docstring: ``world``), a world too narrow for a box raising ValueError.

    :func:`place_body` written out over the bodies: called in this loop it made the PUMA's
    whole plan ≈ 40 % slower (numba's call cost, see :func:`pair_distances`)."""
    if world.shape[1] < WORLD_COLUMNS or world.shape[0] < bd.shape[0]:
        _narrow_world()
    for i in range(bd.shape[0]):
        j = int(bd[i, 0])
        kind = bd[i, 1]
        if kind == 0.0 and j >= 0:
            for e in range(2):
                x, y, z = bd[i, 3 + 3 * e], bd[i, 4 + 3 * e], bd[i, 5 + 3 * e]
                for r in range(3):
                    world[i, 3 * e + r] = (
                        pos[j, r] + rot[j, r, 0] * x + rot[j, r, 1] * y + rot[j, r, 2] * z
                    )
        elif kind == 2.0:
            _place_box(bd, rot, pos, world, i, j)
        elif kind == 0.0:  # a fixed segment: its ends as given
            for k in range(6):
                world[i, k] = bd[i, 3 + k]
        else:  # a fixed box: its row as given
            for k in range(3, WORLD_COLUMNS):
                world[i, k] = bd[i, k]


@nb.njit(cache=True, inline="always")
def _place_box(bd, rot, pos, world, i, j):  # pragma: no cover - compiled
    """``world[i, 3:18]``: box ``i`` (kind 2, on joint row ``j``) placed: its centre, half
    sides and rotation (row-major) in the world."""
    x, y, z = bd[i, 3], bd[i, 4], bd[i, 5]
    for r in range(3):
        world[i, 3 + r] = pos[j, r] + rot[j, r, 0] * x + rot[j, r, 1] * y + rot[j, r, 2] * z
        world[i, 6 + r] = bd[i, 6 + r]
        for c in range(3):
            world[i, 9 + 3 * r + c] = (
                rot[j, r, 0] * bd[i, 9 + c]
                + rot[j, r, 1] * bd[i, 12 + c]
                + rot[j, r, 2] * bd[i, 15 + c]
            )


@nb.njit(cache=True, inline="always")
def place_body(bd, rot, pos, world, i):  # pragma: no cover - compiled
    """``world[i]`` of body ``i`` alone (see :func:`place_bodies`)."""
    if world.shape[1] < WORLD_COLUMNS:
        _narrow_world()
    j = int(bd[i, 0])
    kind = bd[i, 1]
    if kind == 0.0 and j >= 0:
        for e in range(2):
            x, y, z = bd[i, 3 + 3 * e], bd[i, 4 + 3 * e], bd[i, 5 + 3 * e]
            for r in range(3):
                world[i, 3 * e + r] = (
                    pos[j, r] + rot[j, r, 0] * x + rot[j, r, 1] * y + rot[j, r, 2] * z
                )
    elif kind == 2.0:
        _place_box(bd, rot, pos, world, i, j)
    elif kind == 0.0:
        for k in range(6):
            world[i, k] = bd[i, 3 + k]
    else:
        for k in range(3, WORLD_COLUMNS):
            world[i, k] = bd[i, k]


# --------------------------------------------------------------------------- distances


@nb.njit(cache=True)
def segment_segment(ax, ay, az, bx, by, bz, cx, cy, cz, dx, dy, dz):  # pragma: no cover
    """Distance between segments [a, b] and [c, d] (Ericson, Real-Time Collision Detection
    §5.1.9), exact for degenerate segments (points)."""
    ux, uy, uz = bx - ax, by - ay, bz - az
    vx, vy, vz = dx - cx, dy - cy, dz - cz
    wx, wy, wz = ax - cx, ay - cy, az - cz
    a = ux * ux + uy * uy + uz * uz
    e = vx * vx + vy * vy + vz * vz
    f = vx * wx + vy * wy + vz * wz
    eps = 1e-30
    if a <= eps and e <= eps:
        s = 0.0
        t = 0.0
    elif a <= eps:
        s = 0.0
        t = min(max(f / e, 0.0), 1.0)
    else:
        c = ux * wx + uy * wy + uz * wz
        if e <= eps:
            t = 0.0
            s = min(max(-c / a, 0.0), 1.0)
        else:
            b = ux * vx + uy * vy + uz * vz
            denom = a * e - b * b
            s = min(max((b * f - c * e) / denom, 0.0), 1.0) if denom > 0.0 else 0.0
            t = (b * s + f) / e
            if t < 0.0:
                t = 0.0
                s = min(max(-c / a, 0.0), 1.0)
            elif t > 1.0:
                t = 1.0
                s = min(max((b - c) / a, 0.0), 1.0)
    px = wx + s * ux - t * vx
    py = wy + s * uy - t * vy
    pz = wz + s * uz - t * vz
    return math.sqrt(px * px + py * py + pz * pz)


@nb.njit(cache=True)
def _excess(p, d, h, t):  # pragma: no cover - compiled
    """Signed excess of the coordinate p + t·d beyond the interval [-h, h] (0 inside)."""
    x = p + t * d
    if x > h:
        return x - h
    if x < -h:
        return x + h
    return 0.0


@nb.njit(cache=True)
def _slope(p0, d0, h0, p1, d1, h1, p2, d2, h2, t):  # pragma: no cover - compiled
    """Half the derivative of the squared point-box distance along the segment, at t."""
    return d0 * _excess(p0, d0, h0, t) + d1 * _excess(p1, d1, h1, t) + d2 * _excess(p2, d2, h2, t)


@nb.njit(cache=True, inline="always")
def point_box(x, y, z, bd, k):  # pragma: no cover - compiled
    """Distance between the point (x, y, z) and box ``bd[k]`` (0 inside): ``bd`` a box row
    in the world, of ``bd`` itself (a fixed box) or of ``world`` (any box as placed)."""
    ex, ey, ez = x - bd[k, 3], y - bd[k, 4], z - bd[k, 5]
    gap = 0.0
    for c in range(3):
        local = bd[k, 9 + c] * ex + bd[k, 12 + c] * ey + bd[k, 15 + c] * ez
        out = abs(local) - bd[k, 6 + c]
        if out > 0.0:
            gap += out * out
    return math.sqrt(gap)


@nb.njit(cache=True)
def segment_box(ax, ay, az, bx, by, bz, bd, k):  # pragma: no cover - compiled
    """Distance between segment [a, b] and box ``bd[k]`` (0 when they meet; ``bd`` as in
    :func:`point_box`).

    In the box frame the squared distance f(t) of the point a + t(b − a) to the box is
    convex and piecewise quadratic, so f' is piecewise linear and non-decreasing with kinks
    where a coordinate crosses a face plane. The minimiser is t = 0 or 1, or the zero of f'
    between the last kink where f' <= 0 and the first where f' >= 0 (f' is linear there).
    """
    cx, cy, cz = bd[k, 3], bd[k, 4], bd[k, 5]
    hx, hy, hz = bd[k, 6], bd[k, 7], bd[k, 8]
    ex, ey, ez = ax - cx, ay - cy, az - cz
    fx, fy, fz = bx - ax, by - ay, bz - az
    # local = Rᵀ (x − c), R stored row-major in box[9:18]
    p0 = bd[k, 9] * ex + bd[k, 12] * ey + bd[k, 15] * ez
    p1 = bd[k, 10] * ex + bd[k, 13] * ey + bd[k, 16] * ez
    p2 = bd[k, 11] * ex + bd[k, 14] * ey + bd[k, 17] * ez
    d0 = bd[k, 9] * fx + bd[k, 12] * fy + bd[k, 15] * fz
    d1 = bd[k, 10] * fx + bd[k, 13] * fy + bd[k, 16] * fz
    d2 = bd[k, 11] * fx + bd[k, 14] * fy + bd[k, 17] * fz
    g0 = _slope(p0, d0, hx, p1, d1, hy, p2, d2, hz, 0.0)
    g1 = _slope(p0, d0, hx, p1, d1, hy, p2, d2, hz, 1.0)
    if g0 >= 0.0:
        t = 0.0
    elif g1 <= 0.0:
        t = 1.0
    else:
        t_lo, g_lo, t_hi, g_hi = 0.0, g0, 1.0, g1
        for e in range(6):
            p = p0 if e < 2 else (p1 if e < 4 else p2)
            d = d0 if e < 2 else (d1 if e < 4 else d2)
            h = hx if e < 2 else (hy if e < 4 else hz)
            if d == 0.0:
                continue
            t = ((h if e % 2 == 0 else -h) - p) / d
            if not (t_lo < t < t_hi):
                continue
            g = _slope(p0, d0, hx, p1, d1, hy, p2, d2, hz, t)
            if g <= 0.0:
                t_lo, g_lo = t, g
            if g >= 0.0:
                t_hi, g_hi = t, g
        t = t_lo if g_hi == g_lo else t_lo - g_lo * (t_hi - t_lo) / (g_hi - g_lo)
    x = _excess(p0, d0, hx, t)
    y = _excess(p1, d1, hy, t)
    z = _excess(p2, d2, hz, t)
    return math.sqrt(x * x + y * y + z * z)


@nb.njit(cache=True)
def box_box(bd, a, b):  # pragma: no cover - compiled
    """Distance between boxes ``bd[a]`` and ``bd[b]`` (0 when they meet; rows as in
    :func:`point_box`): the least of every edge of each against the other
    (:func:`segment_box`). Two convex polyhedra that meet have an edge of one meeting the
    other, and two that do not have a closest pair with a point on an edge of one of them,
    so the least is the distance."""
    best = math.inf
    for first in range(2):
        k, o = (a, b) if first == 0 else (b, a)
        for e in range(3):  # the edges along axis e: the other two half sides signed
            u, v = (e + 1) % 3, (e + 2) % 3
            for corner in range(4):
                su = -1.0 if corner < 2 else 1.0
                sv = -1.0 if corner % 2 == 0 else 1.0
                # the edge's middle and half its length along the box's column e
                mx, my, mz = bd[k, 3], bd[k, 4], bd[k, 5]
                mx += bd[k, 9 + u] * su * bd[k, 6 + u] + bd[k, 9 + v] * sv * bd[k, 6 + v]
                my += bd[k, 12 + u] * su * bd[k, 6 + u] + bd[k, 12 + v] * sv * bd[k, 6 + v]
                mz += bd[k, 15 + u] * su * bd[k, 6 + u] + bd[k, 15 + v] * sv * bd[k, 6 + v]
                hx = bd[k, 9 + e] * bd[k, 6 + e]
                hy = bd[k, 12 + e] * bd[k, 6 + e]
                hz = bd[k, 15 + e] * bd[k, 6 + e]
                d = segment_box(mx - hx, my - hy, mz - hz, mx + hx, my + hy, mz + hz, bd, o)
                if not d >= best:  # smaller, or not a number: kept
                    best = d
    return best


#: Pairs whose bounding balls are farther apart than this (m) take that lower bound in
#: certified queries (see :func:`pair_distances`).
COARSE_M = 0.1


# --------------------------------------------------------------------------- typed values


class KernelGeometry(NamedTuple):
    """Everything the compiled kernel knows of one group's scene: one value, passed whole.

    Pairs are checked in *classes* (the march's unit, one proven radius each). A class is
    the set of checked primitive pairs between two bodies -- a body being the primitives
    rigidly attached to one joint (a spherized link's dozens of spheres), or an obstacle
    (:mod:`bpfps.collision.tables`) -- with a *bound*
    row for each side: a ball that contains the side's primitives (the primitive itself
    when a side has one). The bound rows give the class's lower bound on its distance
    (their own distance), its lever arms and its rates, so a class is refined to its
    primitive pairs only when that bound is not already enough (:func:`class_distances`).
    A robot of capsules has one pair per class and its bound rows are the pair's own.

    Attributes:
        jt: (J, 18) joint rows (module docstring).
        bd: (B, 18) body rows: the primitives, then the bound balls of multi-primitive
            bodies (ordinary sphere rows on the same joint).
        pr: (P, 2) int64 body rows of every checked primitive pair, grouped by class and,
            within a class, by its first primitive (runs :func:`class_distances` bounds
            at once).
        cls: (C, 4) int64 per class: [bound row a, bound row b, first pair, end pair].
        bound: (C, 2) int64 the bound rows alone (the pairs of the lever and rate code).
        coef: (C, nq) the static rate coefficients of each class (on its bound rows).
        owner: (C, nq + 1) which side joint column c moves alone, see :func:`owner_rows`.
        reach: (B, nq) per body row the reach bound (0 for a primitive inside a bound
            ball: its levers are never used).
        margin: the safety margin, m (subtracted from every distance).
    """

    jt: np.ndarray
    bd: np.ndarray
    pr: np.ndarray
    cls: np.ndarray
    bound: np.ndarray
    coef: np.ndarray
    owner: np.ndarray
    reach: np.ndarray
    margin: float


class Segment(NamedTuple):
    """The march's context for the straight motion a → b (scratch and bounds; ``rates`` and
    ``growth`` filled on first use, ``ready`` says so: :func:`ensure_bounds`; ``rows`` and
    ``seen``: the body rows whose levers a query needs, see :func:`needed_rows`)."""

    geo: KernelGeometry
    a: np.ndarray
    b: np.ndarray
    q: np.ndarray
    rot: np.ndarray
    pos: np.ndarray
    world: np.ndarray
    delta: np.ndarray
    rates: np.ndarray
    growth: np.ndarray
    ready: np.ndarray
    lever: np.ndarray
    terms: np.ndarray
    rows: np.ndarray
    seen: np.ndarray


class SpaceTime(NamedTuple):
    """The march's context for a space-time edge: the slave (``mine``) on its stretched
    trapezoid from ``qa`` by ``dq`` over [ta, ta + window], the other arm (``theirs``) on
    its trajectory ``traj`` (see :func:`certify_spacetime`)."""

    geo: KernelGeometry
    q: np.ndarray
    rot: np.ndarray
    pos: np.ndarray
    world: np.ndarray
    delta: np.ndarray
    rates: np.ndarray
    growth: np.ndarray
    ready: np.ndarray
    lever: np.ndarray
    terms: np.ndarray
    rows: np.ndarray
    seen: np.ndarray
    qa: np.ndarray
    dq: np.ndarray
    ta: float
    window: float
    acc: float
    cruise: float
    ramp: float
    mine: np.ndarray
    theirs: np.ndarray
    traj: tuple
    other: np.ndarray


def trivial_classes(pr: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(cls, bound) of one class per pair, each pair its own bound."""
    pr = np.ascontiguousarray(pr, dtype=np.int64).reshape(-1, 2)
    rows = np.arange(pr.shape[0], dtype=np.int64)
    cls = np.ascontiguousarray(np.c_[pr, rows, rows + 1])
    return cls, pr.copy()


# --------------------------------------------------------------------------- classes


@nb.njit(cache=True, inline="always")
def ball_gap(bd, world, a, b):  # pragma: no cover - compiled
    """A lower bound (m) on the distance of bodies a and b: the distance of a ball around
    each (about a segment's middle; a box is taken as it is)."""
    if bd[a, 1] != 0.0 and bd[b, 1] != 0.0:  # two boxes: their bounding balls
        dx = world[a, 3] - world[b, 3]
        dy = world[a, 4] - world[b, 4]
        dz = world[a, 5] - world[b, 5]
        ra = math.sqrt(world[a, 6] ** 2 + world[a, 7] ** 2 + world[a, 8] ** 2)
        rb = math.sqrt(world[b, 6] ** 2 + world[b, 7] ** 2 + world[b, 8] ** 2)
        return finite_distance(math.sqrt(dx * dx + dy * dy + dz * dz) - ra - rb)
    if bd[a, 1] != 0.0:  # a box first: swap so that the segment comes first
        a, b = b, a
    ball = bd[a, 9] + bd[a, 2]
    ax = 0.5 * (world[a, 0] + world[a, 3])
    ay = 0.5 * (world[a, 1] + world[a, 4])
    az = 0.5 * (world[a, 2] + world[a, 5])
    if bd[b, 1] != 0.0:
        return finite_distance(point_box(ax, ay, az, world, b) - ball)
    bx = 0.5 * (world[b, 0] + world[b, 3]) - ax
    by = 0.5 * (world[b, 1] + world[b, 4]) - ay
    bz = 0.5 * (world[b, 2] + world[b, 5]) - az
    return finite_distance(math.sqrt(bx * bx + by * by + bz * bz) - ball - bd[b, 9] - bd[b, 2])


@nb.njit(cache=True, inline="always")
def finite_distance(dist):  # pragma: no cover - compiled
    """``dist``, or NaN where it overflowed to +inf. No real distance is infinite (a
    scene's magnitudes are bounded); NaN is what every caller takes as contact."""
    return dist if dist < math.inf else math.nan


@nb.njit(cache=True, inline="always")
def body_distance(bd, world, a, b):  # pragma: no cover - compiled
    """The distance of bodies a and b as placed (negative radii sum when they overlap;
    0 for two boxes that meet)."""
    if bd[a, 1] != 0.0 and bd[b, 1] != 0.0:  # two boxes
        return finite_distance(box_box(world, a, b))
    if bd[a, 1] != 0.0:
        a, b = b, a
    if bd[b, 1] != 0.0:
        dist = segment_box(
            world[a, 0], world[a, 1], world[a, 2], world[a, 3], world[a, 4], world[a, 5], world, b
        )
        return finite_distance(dist - bd[a, 2])
    if bd[a, 9] == 0.0 and bd[b, 9] == 0.0:  # two spheres
        dx = world[a, 0] - world[b, 0]
        dy = world[a, 1] - world[b, 1]
        dz = world[a, 2] - world[b, 2]
        return finite_distance(math.sqrt(dx * dx + dy * dy + dz * dz) - bd[a, 2] - bd[b, 2])
    dist = segment_segment(
        world[a, 0],
        world[a, 1],
        world[a, 2],
        world[a, 3],
        world[a, 4],
        world[a, 5],
        world[b, 0],
        world[b, 1],
        world[b, 2],
        world[b, 3],
        world[b, 4],
        world[b, 5],
    )
    return finite_distance(dist - bd[a, 2] - bd[b, 2])


@nb.njit(cache=True, inline="always")
def pair_distances(bd, world, pr, margin, mask, out, stop, first, coarse):  # pragma: no cover
    """Distance − margin of every pair p >= ``first`` with ``mask[p]`` (every pair for an
    empty mask) into ``out[p]`` (not stored for an empty ``out``), bodies as placed in
    ``world``: one class per pair (the bounded back-end's bodies).

    Returns at the first pair whose clearance is at most ``stop`` or is not a number
    (fail closed): its row (else −1; with ``stop`` = −inf every number is measured).

    A pair whose bounding balls give a clearance above ``coarse`` gets that lower bound
    instead of its distance (+inf: every distance exact): far pairs cost a third.
    """
    every = mask.shape[0] == 0
    keep = out.shape[0] > 0
    for p in range(first, pr.shape[0]):
        if not every and not mask[p]:
            continue
        a, b = pr[p, 0], pr[p, 1]
        if coarse < math.inf:
            gap = ball_gap(bd, world, a, b) - margin
            if gap > coarse:
                if keep:
                    out[p] = gap
                continue
        dist = body_distance(bd, world, a, b) - margin
        if keep:
            out[p] = dist
        if not dist > stop:
            return p
    return -1


@nb.njit(cache=True, inline="always")
def class_distances(geo, world, mask, out, stop, first, coarse):  # pragma: no cover
    """:func:`pair_distances` over the classes of ``geo`` (see :class:`KernelGeometry`).

    A class's value is a lower bound on its smallest pair distance − margin: its bound
    rows' when their balls already clear ``coarse`` (or, inside the class, a bound above
    ``coarse`` of a run of pairs that share their first primitive -- its ball against the
    other side's bound ball -- or of one pair, their balls), else the pairs' distances,
    stopping at the first pair at or below ``stop``. The value is exact whenever it is at
    most ``coarse``. Returns the first class at or below ``stop`` or not a number (fail
    closed), else −1.
    """
    bd, pr, cls, margin = geo.bd, geo.pr, geo.cls, geo.margin
    every = mask.shape[0] == 0
    keep = out.shape[0] > 0
    for c in range(first, cls.shape[0]):
        if not every and not mask[c]:
            continue
        start, end = cls[c, 2], cls[c, 3]
        if coarse < math.inf:
            gap = ball_gap(bd, world, cls[c, 0], cls[c, 1]) - margin
            if gap > coarse:
                if keep:
                    out[c] = gap
                continue
        best = math.inf
        group = -1  # the a-side primitive of the run of pairs being looked at
        skip = False
        for p in range(start, end):
            a, b = pr[p, 0], pr[p, 1]
            if end - start > 1:
                if a != group:
                    # a run of pairs of one primitive (the tables sort a class by it):
                    # its ball against the other side's bound ball bounds them all
                    group = a
                    skip = False
                    if p + 1 < end and pr[p + 1, 0] == a:
                        gap = ball_gap(bd, world, a, cls[c, 1]) - margin
                        if gap >= best:
                            skip = True
                        elif gap > coarse:
                            best = gap
                            skip = True
                if skip:
                    continue
                gap = ball_gap(bd, world, a, b) - margin
                if gap >= best:
                    continue
                if gap > coarse:
                    best = gap
                    continue
                # two spheres (segments of no length): their balls are themselves, and the
                # gap is their distance
                if bd[a, 1] == 0.0 and bd[b, 1] == 0.0 and bd[a, 9] == 0.0 and bd[b, 9] == 0.0:
                    dist = gap
                else:
                    dist = body_distance(bd, world, a, b) - margin
            else:
                dist = body_distance(bd, world, a, b) - margin
            if not dist >= best:  # smaller, or not a number: kept
                best = dist
                if not best > stop:
                    break
        if keep:
            out[c] = best
        if not best > stop:
            return c
    return -1


@nb.njit(cache=True)
def pair_clearances(jt, bd, pr, margin, q, mask, out, rot, pos, world):  # pragma: no cover
    """``out[p]`` = distance − margin of every pair ``p`` with ``mask[p]``, at ``q`` (NaN
    where it overflowed: the pairs after it are measured too)."""
    forward(jt, q, rot, pos)
    place_bodies(bd, rot, pos, world)
    p = pair_distances(bd, world, pr, margin, mask, out, -math.inf, 0, math.inf)
    while p >= 0:
        p = pair_distances(bd, world, pr, margin, mask, out, -math.inf, p + 1, math.inf)


@nb.njit(cache=True)
def class_clearances(geo, q, mask, out, rot, pos, world):  # pragma: no cover - compiled
    """``out[c]`` = the exact smallest distance − margin of every class ``c`` with
    ``mask[c]``, at ``q``."""
    forward(geo.jt, q, rot, pos)
    place_bodies(geo.bd, rot, pos, world)
    c = class_distances(geo, world, mask, out, -math.inf, 0, math.inf)
    while c >= 0:  # a class that is not a number: the classes after it are measured too
        c = class_distances(geo, world, mask, out, -math.inf, c + 1, math.inf)


@nb.njit(cache=True, inline="always")
def _open_contact(geo, q, rot, pos, world, mask):  # pragma: no cover - compiled
    """True when some class of ``mask`` (a probe's: those the march has not proven free
    over the whole segment, no other can be in contact on it; empty: every class) is
    within the margin at ``q``, or not a number (fails closed); the first such class ends
    the check."""
    forward(geo.jt, q, rot, pos)
    place_bodies(geo.bd, rot, pos, world)
    return class_distances(geo, world, mask, np.empty(0), 0.0, 0, 0.0) >= 0


@nb.njit(cache=True)
def is_free(geo, q, rot, pos, world):  # pragma: no cover - compiled
    """True when every class is farther apart than the margin: a bound above it settles a
    class, and the check stops at the first class that is not (fails closed on NaN)."""
    return not _open_contact(geo, q, rot, pos, world, np.empty(0, dtype=np.bool_))


@nb.njit(cache=True, inline="always")
def _balls(bd, world, balls, moving_only):  # pragma: no cover - compiled
    """``balls[b]`` = (centre, radius) of a ball around every body row (a box's own bounding
    ball); with ``moving_only`` the rows on the universe are left as they are."""
    for b in range(bd.shape[0]):
        if moving_only and bd[b, 0] < 0.0:
            continue
        if bd[b, 1] != 0.0:
            hx, hy, hz = world[b, 6], world[b, 7], world[b, 8]
            balls[b, 0], balls[b, 1], balls[b, 2] = world[b, 3], world[b, 4], world[b, 5]
            balls[b, 3] = math.sqrt(hx * hx + hy * hy + hz * hz)
            continue
        for r in range(3):
            balls[b, r] = 0.5 * (world[b, r] + world[b, 3 + r])
        balls[b, 3] = bd[b, 9] + bd[b, 2]


@nb.njit(cache=True, inline="always")
def _apart(balls, a, b, low):  # pragma: no cover - compiled
    """True when the balls of rows a and b are at least ``low`` apart (never where their
    gap overflowed: that pair is measured, and fails closed)."""
    dx = balls[a, 0] - balls[b, 0]
    dy = balls[a, 1] - balls[b, 1]
    dz = balls[a, 2] - balls[b, 2]
    gap = math.sqrt(dx * dx + dy * dy + dz * dz) - balls[a, 3] - balls[b, 3]
    return gap >= low and gap < math.inf


@nb.njit(cache=True, inline="always")
def _sample_min(geo, q, rot, pos, world, balls, fixed_done, closest):  # pragma: no cover
    """(smallest distance at ``q``, its pair row, its class): a class is refined unless
    its bound balls already put it farther than the smallest found so far, and so is a pair
    inside it; class ``closest`` is computed first. A distance that is not a number is
    taken as the smallest (fail closed). ``fixed_done``: the fixed rows' balls are placed."""
    bd, pr, cls = geo.bd, geo.pr, geo.cls
    forward(geo.jt, q, rot, pos)
    place_bodies(bd, rot, pos, world)
    _balls(bd, world, balls, fixed_done)
    low = math.inf
    arg = -1
    first = closest
    for step in range(cls.shape[0] + 1):
        c = first if step == 0 else step - 1
        if (step > 0 and c == first) or c >= cls.shape[0]:
            continue
        if low != low:  # a distance that is not a number: it stays the answer
            break
        start, end = cls[c, 2], cls[c, 3]
        if end - start > 1 and _apart(balls, cls[c, 0], cls[c, 1], low):
            continue  # one pair: its own test below
        for p in range(start, end):
            a, b = pr[p, 0], pr[p, 1]
            if _apart(balls, a, b, low):
                continue
            d = body_distance(bd, world, a, b)
            if not d >= low:
                low = d
                arg = p
                closest = c
                if d != d:
                    break
    return low, arg, closest


@nb.njit(cache=True)
def batch_min_clearance(geo, qs):  # pragma: no cover - compiled
    """Smallest clearance of each configuration ``qs[n]`` and the pair row (in ``geo.pr``)
    that has it (exact, see :func:`_sample_min`; the class that was closest at the
    previous configuration is computed first): :func:`replay_min_clearance` measuring
    every configuration (no rate bound)."""
    unbounded = np.full(qs.shape[1], math.inf)
    values, which, _, _ = replay_min_clearance(geo, qs, unbounded, 0)
    return values, which


@nb.njit(cache=True, inline="always")
def _measure_sample(
    geo, qs, m, rot, pos, world, balls, placed, closest, values, which, measured, least
):  # pragma: no cover - compiled
    """Sample m of a replay measured exactly (:func:`_sample_min`) into ``values``,
    ``which`` and ``measured``; returns (its closest class, the smallest clearance
    measured so far, which a clearance that is not a number becomes: nothing passes
    unmeasured after it)."""
    low, arg, closest = _sample_min(geo, qs[m], rot, pos, world, balls, placed, closest)
    values[m] = low - geo.margin
    which[m] = arg
    measured[m] = True
    if not values[m] >= least:  # smaller, or not a number
        least = values[m]
    return closest, least


@nb.njit(cache=True)
def replay_min_clearance(geo, qs, rate, stride):  # pragma: no cover - compiled
    """:func:`batch_min_clearance` measured only where it can matter: along a sequence of
    configurations (a replay's samples), the smallest clearance, its pair, and every
    contact.

    ``rate[j]`` bounds how fast (m per unit) any pair's distance changes with joint value
    ``j`` anywhere (the classes' static rate coefficients, :attr:`KernelGeometry.coef`).
    From the last measured sample, with clearance ``c``, a later sample's clearance is at
    least ``c − Σ_k Σ_j rate[j]·|Δq_j|`` over the steps between them. A sample whose bound
    is above both zero and the smallest clearance measured so far can be neither the
    smallest nor a contact: it gets that bound (and the last measured pair) without being
    measured. Every other sample is measured exactly. So the smallest clearance (and its
    sample and pair) and the contacts are :func:`batch_min_clearance`'s. A bound or a
    clearance that is not a number never lets a sample pass unmeasured (fail closed).

    ``stride`` >= 1: every ``stride``-th sample is measured first, so that "the smallest
    clearance measured so far" starts near the motion's smallest (it is a clearance some
    measured sample has, so the smallest sample is still measured) and the samples before
    the motion's closest approach pass too; 0: no first look.

    Returns:
        (values, pair rows, measured, largest step): per sample the clearance or its lower
        bound, the pair row, and whether it was measured; the largest joint motion between
        two samples.
    """
    n = qs.shape[0]
    rot = np.empty((geo.jt.shape[0], 3, 3))
    pos = np.empty((geo.jt.shape[0], 3))
    world = np.empty((geo.bd.shape[0], WORLD_COLUMNS))
    balls = np.empty((geo.bd.shape[0], 4))
    values = np.empty(n)
    which = np.empty(n, dtype=np.int64)
    measured = np.zeros(n, dtype=np.bool_)
    closest = 0
    least = math.inf
    placed = False  # the fixed rows' balls are placed (by the first sample measured)
    if stride >= 1:
        for m in range(0, n, stride):
            closest, least = _measure_sample(
                geo, qs, m, rot, pos, world, balls, placed, closest, values, which, measured, least
            )
            placed = True
    base = math.nan
    drift = 0.0
    last = -1
    largest = 0.0
    for m in range(n):
        if m > 0:
            step = 0.0
            for j in range(qs.shape[1]):
                moved = abs(qs[m, j] - qs[m - 1, j])
                step += rate[j] * moved
                if not moved <= largest:
                    largest = moved
            drift += step
        if not measured[m]:
            bound = base - drift
            if bound > least and bound > 0.0:
                values[m] = bound
                which[m] = last
                continue
            closest, least = _measure_sample(
                geo, qs, m, rot, pos, world, balls, placed, closest, values, which, measured, least
            )
            placed = True
        base = values[m]
        drift = 0.0
        last = which[m]
    return values, which, measured, largest


@nb.njit(cache=True)
def pair_minima(geo, qs):  # pragma: no cover - compiled
    """Each pair's smallest distance (m, margin not subtracted) over the configurations
    ``qs``: a pair is refined only where its ball bound is below its smallest so far."""
    bd, pr = geo.bd, geo.pr
    rot = np.empty((geo.jt.shape[0], 3, 3))
    pos = np.empty((geo.jt.shape[0], 3))
    world = np.empty((bd.shape[0], WORLD_COLUMNS))
    low = np.full(pr.shape[0], math.inf)
    for m in range(qs.shape[0]):
        forward(geo.jt, qs[m], rot, pos)
        place_bodies(bd, rot, pos, world)
        for p in range(pr.shape[0]):
            a, b = pr[p, 0], pr[p, 1]
            if ball_gap(bd, world, a, b) >= low[p]:
                continue
            d = body_distance(bd, world, a, b)
            if not d >= low[p] and low[p] == low[p]:  # a NaN stays
                low[p] = d
    return low


@nb.njit(cache=True)
def batch_frames(jt, qs, joint, rot_f, pos_f):  # pragma: no cover - compiled
    """World positions of a frame fixed on joint row ``joint`` (rotation ``rot_f``, offset
    ``pos_f`` in the joint frame) at every configuration ``qs[n]``."""
    n = qs.shape[0]
    rot = np.empty((jt.shape[0], 3, 3))
    pos = np.empty((jt.shape[0], 3))
    out = np.empty((n, 3))
    for m in range(n):
        forward(jt, qs[m], rot, pos)
        for r in range(3):
            out[m, r] = (
                pos[joint, r]
                + rot[joint, r, 0] * pos_f[0]
                + rot[joint, r, 1] * pos_f[1]
                + rot[joint, r, 2] * pos_f[2]
            )
    return out


@nb.njit(cache=True)
def path_frames_length(jt, path, joints, rots, poss, resolution):  # pragma: no cover
    """Summed length (m) swept by frames fixed on joint rows ``joints[f]`` (rotation
    ``rots[f]``, offset ``poss[f]`` in that joint's frame) along the straight segments of
    ``path`` (n, nq), each sampled at ``ceil(|b - a| / resolution)`` equal steps (the samples
    of :func:`bpfps.collision.validators.densify`): one compiled pass, one forward
    kinematics per sample for all frames."""
    n_f = joints.shape[0]
    rot = np.empty((jt.shape[0], 3, 3))
    pos = np.empty((jt.shape[0], 3))
    q = path[0].copy()
    prev = np.empty((n_f, 3))
    total = 0.0
    for i in range(path.shape[0]):
        steps = 1
        if i > 0:
            norm = 0.0
            for j in range(path.shape[1]):
                norm += (path[i, j] - path[i - 1, j]) ** 2
            steps = max(1, math.ceil(math.sqrt(norm) / resolution))
        for k in range(1, steps + 1):
            if i > 0:
                for j in range(path.shape[1]):
                    q[j] = path[i - 1, j] + (k / steps) * (path[i, j] - path[i - 1, j])
            forward(jt, q, rot, pos)
            for f in range(n_f):
                jf = joints[f]
                step2 = 0.0
                for r in range(3):
                    x = (
                        pos[jf, r]
                        + rot[jf, r, 0] * poss[f, 0]
                        + rot[jf, r, 1] * poss[f, 1]
                        + rot[jf, r, 2] * poss[f, 2]
                    )
                    step2 += (x - prev[f, r]) ** 2
                    prev[f, r] = x
                if i > 0:
                    total += math.sqrt(step2)
    return total


# --------------------------------------------------------------------------- whole edges

#: Relative inflation of every rate (covers the rounding of the bound's arithmetic).
RATE_INFLATION = 1e-6


@nb.njit(cache=True, inline="always")
def levers(jt, bd, reach, rot, pos, world, delta, lever, rows, n):  # pragma: no cover
    """``lever[b, c]``: the largest distance (m) of body b from the axis of the joint with
    configuration column c, at the configuration of the last :func:`forward` (1 for a
    prismatic joint). Only where ``reach[b, c] > 0`` (the body moves with that joint) and
    ``delta[c] > 0`` (the motion moves the joint: every use multiplies by it), and only for
    the body rows ``rows[:n]`` (the others keep what they had).
    The last column, ``lever[b, nq]``, is the body's sum ``Σ_c delta[c]·lever[b, c]``."""
    nq = delta.shape[0]
    for k in range(n):
        lever[rows[k], nq] = 0.0
    for j in range(jt.shape[0]):
        c = int(jt[j, 2])
        if delta[c] == 0.0:  # a joint the motion does not move: its levers count for nothing
            continue
        prismatic = jt[j, 0] == 1.0
        ux = rot[j, 0, 0] * jt[j, 3] + rot[j, 0, 1] * jt[j, 4] + rot[j, 0, 2] * jt[j, 5]
        uy = rot[j, 1, 0] * jt[j, 3] + rot[j, 1, 1] * jt[j, 4] + rot[j, 1, 2] * jt[j, 5]
        uz = rot[j, 2, 0] * jt[j, 3] + rot[j, 2, 1] * jt[j, 4] + rot[j, 2, 2] * jt[j, 5]
        ox, oy, oz = pos[j, 0], pos[j, 1], pos[j, 2]
        for k in range(n):
            b = rows[k]
            if reach[b, c] <= 0.0:
                continue
            if prismatic:
                lever[b, c] = 1.0
                lever[b, nq] += delta[c]
                continue
            far = 0.0
            box = bd[b, 1] != 0.0  # its centre, and the half diagonal as its radius
            first = 3 if box else 0  # a segment's two ends, or a box's centre
            for e in range(1 if box else 2):
                vx = world[b, first + 3 * e] - ox
                vy = world[b, first + 3 * e + 1] - oy
                vz = world[b, first + 3 * e + 2] - oz
                along = vx * ux + vy * uy + vz * uz
                perp2 = vx * vx + vy * vy + vz * vz - along * along
                far = max(far, math.sqrt(max(perp2, 0.0)))
            if box:
                far += math.sqrt(world[b, 6] ** 2 + world[b, 7] ** 2 + world[b, 8] ** 2)
            lever[b, c] = far + bd[b, 2]
            lever[b, nq] += delta[c] * lever[b, c]


@nb.njit(cache=True, inline="always")
def needed_rows(bound, mask, seen, rows):  # pragma: no cover - compiled
    """The body rows of every masked row of ``bound`` (pairs of body rows), each once, into
    ``rows[:n]``; returns n. ``seen`` is (B,) scratch, all False before and after."""
    n = 0
    for c in range(bound.shape[0]):
        if mask[c]:
            for side in range(2):
                b = bound[c, side]
                if not seen[b]:
                    seen[b] = True
                    rows[n] = b
                    n += 1
    for k in range(n):
        seen[rows[k]] = False
    return n


@nb.njit(cache=True, inline="always")
def _radii(
    geo, q, rot, pos, world, delta, rates, growth, ready, lever, terms, rows, seen, mask, d, r
):  # pragma: no cover
    """Clearance ``d`` and proven radius ``r`` of every masked class at configuration ``q``.

    ``delta[c]`` bounds how fast configuration value c moves per unit of the segment's
    parameter. Two bounds hold for the class's distance away from the query, and the
    larger radius wins. The static one: ``rate = Σ_c coef[k, c]·delta[c]`` (the reach
    bound). The lever one: here every point of a bound row lies within ``lever[b, c]`` of
    joint c's axis, and that distance grows by at most ``growth[b, c] = Σ_{k below c}
    delta[k]·reach[b, k]`` per unit, so the class moves at most ``A·u + B·u²/2`` within a
    parameter distance u, with ``A = Σ_c delta[c]·lever`` and ``B = Σ_c delta[c]·growth``
    over the joints that move one side alone; ``terms[k]`` keeps (A, B) for
    :func:`radius_of`. Every primitive of a class lies inside its bound rows, so their
    levers and rates bound the primitives' too.

    A class within the margin (clearance <= 0, or not a number) ends the query: the march
    refuses on it whatever the others measure, so their entries are left as they were.
    Returns its row (−1 when every masked class was measured). The rates and growth are
    computed on the first query that gets this far (``ready``, see :func:`bounds_into`):
    most refused motions end at their first query, which needs neither.
    """
    forward(geo.jt, q, rot, pos)
    place_bodies(geo.bd, rot, pos, world)
    hit = class_distances(geo, world, mask, d, 0.0, 0, COARSE_M)
    if hit >= 0:
        return hit
    ensure_bounds(geo, delta, rates, growth, ready)
    n = needed_rows(geo.bound, mask, seen, rows)
    levers(geo.jt, geo.bd, geo.reach, rot, pos, world, delta, lever, rows, n)
    pair_radii(geo.bound, delta, rates, geo.owner, growth, lever, terms, mask, d, r)
    return -1


@nb.njit(cache=True, inline="always")
def pair_radii(pr, delta, rates, owner, growth, lever, terms, mask, d, r):  # pragma: no cover
    """The proven radius ``r[p]`` of every masked pair at clearance ``d[p]`` (see
    :func:`_radii`), from the levers of the last :func:`levers` call.

    A pair whose bodies share no joint that moves either (``owner[p, nq]``, see
    :func:`owner_rows`: a body and an obstacle, or bodies on different arms) takes the
    bodies' sums; the others sum over the joints that move one body alone."""
    nq = delta.shape[0]
    for p in range(pr.shape[0]):
        if not mask[p]:
            continue
        i, k = pr[p, 0], pr[p, 1]
        dist = d[p]
        if owner[p, nq] != 0:
            lin = lever[i, nq] + lever[k, nq]
            quad = growth[i, nq] + growth[k, nq]
        else:
            lin = 0.0
            quad = 0.0
            for c in range(nq):
                side = owner[p, c]
                if side == 0 or delta[c] == 0.0:
                    continue
                body = i if side == 1 else k
                lin += delta[c] * lever[body, c]
                quad += delta[c] * growth[body, c]
        terms[p, 0] = lin
        terms[p, 1] = quad
        r[p] = radius_of(dist, rates[p], lin, quad)


@nb.njit(cache=True, inline="always")
def radius_of(dist, rate, lin, quad):  # pragma: no cover - compiled
    """The proven radius (in the segment's parameter) of a pair at clearance ``dist``, with
    static rate ``rate`` and lever sums ``lin``, ``quad`` (see :func:`_radii`)."""
    if not 0.0 < dist < math.inf:  # within the margin, not a number, or an overflow
        return 0.0
    if not (rate >= 0.0 and lin >= 0.0 and quad >= 0.0):  # a bound that is not a number
        return 0.0
    inflate = 1.0 + RATE_INFLATION
    lin *= inflate
    quad *= inflate
    radius = math.inf if rate <= 0.0 else dist / rate
    if lin > 0.0 or quad > 0.0:
        radius = max(radius, 2.0 * dist / (lin + math.sqrt(lin * lin + 2.0 * quad * dist)))
    return radius


@nb.njit(cache=True, inline="always")
def _segment_query(ctx, s, mask, d, r):  # pragma: no cover - compiled
    """Clearance and proven radius of every masked class at s along a → b (see _radii)."""
    a, b, q = ctx.a, ctx.b, ctx.q
    for k in range(q.shape[0]):
        q[k] = a[k] + s * (b[k] - a[k])
    _radii(
        ctx.geo,
        q,
        ctx.rot,
        ctx.pos,
        ctx.world,
        ctx.delta,
        ctx.rates,
        ctx.growth,
        ctx.ready,
        ctx.lever,
        ctx.terms,
        ctx.rows,
        ctx.seen,
        mask,
        d,
        r,
    )


@nb.njit(cache=True)
def _segment_probe(ctx, s, mask):  # pragma: no cover - compiled
    a, b, q = ctx.a, ctx.b, ctx.q
    for k in range(q.shape[0]):
        q[k] = a[k] + s * (b[k] - a[k])
    return _open_contact(ctx.geo, q, ctx.rot, ctx.pos, ctx.world, mask)


def context_of(ctx, kind) -> bool:
    """True when the (numba) type ``ctx`` is the named tuple ``kind``."""
    return isinstance(ctx, types.BaseNamedTuple) and ctx.instance_class is kind


@overload(march.query, jit_options={"cache": True})
def _query_overload(ctx, s, mask, d, r):  # pragma: no cover - compiled
    if context_of(ctx, Segment):
        return lambda ctx, s, mask, d, r: _segment_query(ctx, s, mask, d, r)
    if context_of(ctx, SpaceTime):
        return lambda ctx, s, mask, d, r: _spacetime_query(ctx, s, mask, d, r)
    return None


@overload(march.probe, jit_options={"cache": True})
def _probe_overload(ctx, s, mask):  # pragma: no cover - compiled
    if context_of(ctx, Segment):
        return lambda ctx, s, mask: _segment_probe(ctx, s, mask)
    if context_of(ctx, SpaceTime):
        return lambda ctx, s, mask: _spacetime_probe(ctx, s, mask)
    return None


#: A compiled module → the sources whose compiled functions it calls directly (the march
#: inlines this module's and the bounded kernel's queries, the shortening compiles the
#: stages of :mod:`bpfps.planner.optimize` on the certificate, a replay's positions call
#: the stages' bisection and its Coal candidates this module's distances).
_CALLS = {
    "collision/march.py": ("collision/kernel.py", "collision/kernel_bounded.py"),
    "collision/frames.py": ("collision/kernel.py",),
    "collision/kernel.py": ("collision/march.py",),
    "collision/kernel_shorten.py": ("collision/kernel.py", "planner/optimize.py"),
    "collision/kernel_grow.py": (
        "collision/kernel.py",
        "collision/kernel_shorten.py",
        "planner/_arraytree.py",
        "planner/_compiled.py",
    ),
    "collision/kernel_bounded.py": ("collision/kernel.py", "collision/march.py"),
    "dualarm/replay.py": ("planner/optimize.py", "collision/kernel.py"),
}


def callees_of(module: str) -> set[str]:
    """Every source whose compiled code ``module``'s compiled functions contain, directly or
    through another's (numba links a callee's code into its caller's cache entry)."""
    seen: set[str] = set()
    todo = list(_CALLS.get(module, ()))
    while todo:
        name = todo.pop()
        if name not in seen and name != module:
            seen.add(name)
            todo.extend(_CALLS.get(name, ()))
    return seen


def drop_stale_march_cache() -> list[str]:
    """Delete numba's cache of a compiled module where it is older than a source whose
    compiled functions it calls. numba keys a cached function by its own file only, but
    a function calls into others' compiled code (the march inlines this module's and
    :mod:`~bpfps.collision.kernel_bounded`'s queries, the frames' passes this module's
    forward kinematics, the shortening its certificate, a replay's positions the
    shortening's bisection and its Coal candidates this module's distances): after an
    edit of the callee, the old compiled caller would still load. Returns the files
    deleted."""
    from pathlib import Path

    package = Path(__file__).resolve().parent.parent
    dropped = []
    for module in _CALLS:
        source = package / module
        sources = [source, *(package / name for name in callees_of(module))]
        newest = max(p.stat().st_mtime for p in sources if p.exists())
        for cached in jit.cache_path(source).glob(f"{source.stem}.*.nb[ic]"):
            try:
                if cached.stat().st_mtime < newest:
                    cached.unlink()
                    dropped.append(cached.name)
            except OSError:  # another process got there first, or a read-only install
                continue
    return dropped


drop_stale_march_cache()
_certify = nb.njit(cache=True)(march.certify)
_advance = nb.njit(cache=True)(march.advance)


@nb.njit(cache=True, inline="always")
def ensure_bounds(geo, delta, rates, growth, ready):  # pragma: no cover - compiled
    """:func:`bounds_into` a context's ``rates`` and ``growth`` unless ``ready[0]``."""
    if not ready[0]:
        bounds_into(geo.jt, geo.bd, geo.bound, geo.coef, geo.owner, geo.reach, delta, rates, growth)
        ready[0] = True


@nb.njit(cache=True)
def bounds_into(jt, bd, pr, coef, owner, reach, delta, rates, growth):  # pragma: no cover
    """Per-pair static rates ``rates`` and per-body lever growth ``growth`` for parameter
    speeds ``delta`` (``growth[b, nq]``: the body's sum ``Σ_c delta[c]·growth[b, c]``)."""
    nq = delta.shape[0]
    # growth[b, col(j)] = Σ over joints k below j (later rows of b's chain) of delta_k·reach
    growth[:, :] = 0.0
    moves = np.zeros(bd.shape[0])  # Σ_c delta[c]·reach[b, c]
    for body in range(bd.shape[0]):
        below = 0.0
        for j in range(jt.shape[0] - 1, -1, -1):
            c = int(jt[j, 2])
            if reach[body, c] > 0.0:
                growth[body, c] = below
                growth[body, nq] += delta[c] * below
                below += delta[c] * reach[body, c]
        moves[body] = below
    for p in range(pr.shape[0]):
        if owner[p, nq] != 0:  # coef[p] is the two bodies' reach
            acc = moves[pr[p, 0]] + moves[pr[p, 1]]
        else:
            acc = 0.0
            for c in range(nq):
                acc += coef[p, c] * delta[c]
        rates[p] = acc * (1.0 + RATE_INFLATION)


@nb.njit(cache=True)
def segment_context(geo, a, b):  # pragma: no cover - compiled
    """The :class:`Segment` of the straight motion a → b."""
    nq = a.shape[0]
    delta = np.empty(nq)
    for c in range(nq):
        delta[c] = abs(b[c] - a[c])
    n_bodies = geo.bd.shape[0]
    return Segment(
        geo,
        a,
        b,
        np.empty(nq),
        np.empty((geo.jt.shape[0], 3, 3)),
        np.empty((geo.jt.shape[0], 3)),
        np.empty((n_bodies, WORLD_COLUMNS)),
        delta,
        np.empty(geo.cls.shape[0]),
        np.empty((n_bodies, nq + 1)),
        np.zeros(1, dtype=np.bool_),  # rates and growth not computed yet
        np.zeros((n_bodies, nq + 1)),
        np.empty((geo.cls.shape[0], 2)),
        np.empty(n_bodies, dtype=np.int64),
        np.zeros(n_bodies, dtype=np.bool_),
    )


# --------------------------------------------------------------------------- swept chords
#
# The march proves a motion from the radii its queries prove: a radius is the clearance
# over a bound on how fast the distance can change, so it shrinks with the clearance, and a
# motion that passes an obstacle at a few millimetres takes dozens of queries. The swept
# certificate follows a body's points along their *chords* instead: over a piece of the
# motion each point stays within a distance of the straight line between its two end
# positions that shrinks with the square of the piece (sweep_deviation), so a class is
# proven over a piece when its bodies, swept along their chords and grown by that
# deviation, stay apart (sweep_gap). A piece that neither this nor the march's radii prove
# is halved. Every bound is a lower bound on a distance; anything not a number fails closed.

#: The swept certificate (:func:`sweep_certify`) halves a piece at most this many times
#: (a piece is then 2⁻¹⁴ of its segment); a piece still unproven there is refused.
SWEEP_DEPTH = 14


@nb.njit(cache=True, inline="always")
def sweep_deviation(jt, reach, delta, growth, lev_lo, lev_hi, b, h):  # pragma: no cover
    """A bound (m) on how far any point of body row ``b`` strays from its chord (the
    straight line between where it is at the two ends) over a piece of length ``h`` of
    the segment's parameter.

    The point p(s) is the forward kinematics of a straight joint motion, so (Taylor, with
    every joint's speed ``delta[c]``) ``|p''| ≤ Σ_l δ_l ρ_l (δ_l + 2 Σ_{k above l} δ_k)``,
    where ρ_l bounds the point's distance from joint l's axis (1 for a prismatic joint,
    which is at least its term) over the piece; a C² curve strays at most
    ``max|p''|·h²/8`` from its chord. ρ_l is the body's lever at the piece's two ends
    (``lev_lo``, ``lev_hi``: their half sum) plus half the piece times the lever's growth
    rate (``growth``): the largest value a function of that slope can take between two
    known ends. The levers include the body's radius: conservative by that much.
    Not a number (a lever or speed that overflowed) comes back as NaN: not proven."""
    acc = 0.0
    above = 0.0
    for j in range(jt.shape[0]):
        c = int(jt[j, 2])
        if reach[b, c] <= 0.0 or delta[c] == 0.0:
            continue
        rho = 0.5 * (lev_lo[b, c] + lev_hi[b, c]) + 0.5 * h * growth[b, c]
        acc += delta[c] * rho * (delta[c] + 2.0 * above)
        above += delta[c]
    dev = acc * h * h * 0.125 * (1.0 + RATE_INFLATION)
    return dev if dev >= 0.0 and dev < math.inf else math.nan


@nb.njit(cache=True, inline="always")
def _swept_centre(bd, world, a):  # pragma: no cover - compiled
    """(x, y, z, R): a body's centre as placed and the radius of a ball about it that holds
    the body (a segment's middle and half length + radius; a box's centre and half
    diagonal)."""
    if bd[a, 1] == 0.0:
        return (
            0.5 * (world[a, 0] + world[a, 3]),
            0.5 * (world[a, 1] + world[a, 4]),
            0.5 * (world[a, 2] + world[a, 5]),
            bd[a, 2] + bd[a, 9],
        )
    return (
        world[a, 3],
        world[a, 4],
        world[a, 5],
        math.sqrt(bd[a, 6] ** 2 + bd[a, 7] ** 2 + bd[a, 8] ** 2),
    )


@nb.njit(cache=True, inline="always")
def sweep_gap(bd, w_lo, w_hi, a, b, need):  # pragma: no cover - compiled
    """A lower bound (m) on the distance of bodies ``a`` and ``b`` over a piece whose ends
    place them in ``w_lo`` and ``w_hi``, *before* their deviations from their chords are
    taken off: a moving body is the ball of :func:`_swept_centre` swept along the chord of
    its centre, a fixed body is itself. NaN where it overflowed (not proven). Where a
    cheaper lower bound (the chords' middles, less their half lengths) already exceeds
    ``need``, that bound is returned instead."""
    a_moves = bd[a, 0] >= 0.0
    b_moves = bd[b, 0] >= 0.0
    if not a_moves and not b_moves:  # neither moves: its distance is constant
        return body_distance(bd, w_lo, a, b)
    if not a_moves:
        a, b = b, a
        b_moves = False
    ax0, ay0, az0, ra = _swept_centre(bd, w_lo, a)
    ax1, ay1, az1, _ = _swept_centre(bd, w_hi, a)
    # first the chord's middle, less half the chord: a lower bound that is often enough
    mx, my, mz = 0.5 * (ax0 + ax1), 0.5 * (ay0 + ay1), 0.5 * (az0 + az1)
    half = 0.5 * math.sqrt((ax1 - ax0) ** 2 + (ay1 - ay0) ** 2 + (az1 - az0) ** 2)
    if b_moves:
        bx0, by0, bz0, rb = _swept_centre(bd, w_lo, b)
        bx1, by1, bz1, _ = _swept_centre(bd, w_hi, b)
        quick = (
            math.sqrt(
                (0.5 * (bx0 + bx1) - mx) ** 2
                + (0.5 * (by0 + by1) - my) ** 2
                + (0.5 * (bz0 + bz1) - mz) ** 2
            )
            - half
            - 0.5 * math.sqrt((bx1 - bx0) ** 2 + (by1 - by0) ** 2 + (bz1 - bz0) ** 2)
            - ra
            - rb
        )
        if finite_distance(quick) > need:  # an overflow is NaN: measured, and refused
            return quick
        gap = segment_segment(ax0, ay0, az0, ax1, ay1, az1, bx0, by0, bz0, bx1, by1, bz1)
        return finite_distance(gap - ra - rb)
    if bd[b, 1] != 0.0:  # a fixed box
        quick = point_box(mx, my, mz, bd, b) - half - ra
        if finite_distance(quick) > need:
            return quick
        return finite_distance(segment_box(ax0, ay0, az0, ax1, ay1, az1, bd, b) - ra)
    gap = segment_segment(
        ax0, ay0, az0, ax1, ay1, az1, bd[b, 3], bd[b, 4], bd[b, 5], bd[b, 6], bd[b, 7], bd[b, 8]
    )
    return finite_distance(gap - ra - bd[b, 2])


@nb.njit(cache=True, inline="always")
def _swept_class(
    geo, growth, delta, w_lo, w_hi, lev_lo, lev_hi, c, h, least, devs, stamps, piece, d_end
):  # pragma: no cover
    """True when class ``c`` is proven clear of contact over the piece (its chords, see
    :func:`sweep_gap`, farther apart than the margin and ``least`` once the bound rows'
    deviations are taken off): the bound rows first, then each pair of the class.
    ``devs[b]`` keeps a body's deviation over piece number ``stamps[b]``."""
    bd = geo.bd
    i, k = geo.cls[c, 0], geo.cls[c, 1]
    dev = 0.0
    for side in (i, k):
        if bd[side, 0] >= 0.0:
            if stamps[side] != piece:
                devs[side] = sweep_deviation(
                    geo.jt, geo.reach, delta, growth, lev_lo, lev_hi, side, h
                )
                stamps[side] = piece
            dev += devs[side]
    if not dev >= 0.0:  # not a number
        return False
    # a pair's chord passes through its end positions: a class no farther than its
    # deviation at an end (``d_end``, its clearance there) cannot be proven by chords
    if not d_end > least + dev:
        return False
    need = geo.margin + least + dev
    if sweep_gap(bd, w_lo, w_hi, i, k, need) > need:
        return True
    start, end = geo.cls[c, 2], geo.cls[c, 3]
    if end - start == 1 and geo.pr[start, 0] == i and geo.pr[start, 1] == k:
        return False  # the class is its one pair: nothing finer to look at
    group = -1  # a run of pairs sharing their first primitive (see class_distances)
    skip = False
    for p in range(start, end):
        a = geo.pr[p, 0]
        if a != group:
            group = a
            skip = (
                p + 1 < end
                and geo.pr[p + 1, 0] == a
                and sweep_gap(bd, w_lo, w_hi, a, k, need) > need
            )
        if skip:
            continue
        if not sweep_gap(bd, w_lo, w_hi, a, geo.pr[p, 1], need) > need:
            return False
    return True


@nb.njit(cache=True, inline="always")
def _swept_classes(
    geo,
    growth,
    delta,
    w_lo,
    w_hi,
    lev_lo,
    lev_hi,
    mask,
    h,
    least,
    devs,
    stamps,
    piece,
    d0,
    d1,
    out,
):  # pragma: no cover - compiled
    """``out[c]``: class ``c`` of ``mask`` is left open by its chords over the piece (not
    :func:`_swept_class`, its clearance at the piece's ends the smaller of ``d0[c]`` and
    ``d1[c]``); ``out`` may be ``mask``. Returns how many are open. :func:`sweep_certify`
    calls it at one place only (inlined there: as a function of its own, the sweep ran
    10-15 % slower; inlined at several places, it made most of the kernel's cold
    compile)."""
    n_open = 0
    for c in range(mask.shape[0]):
        out[c] = mask[c] and not _swept_class(
            geo,
            growth,
            delta,
            w_lo,
            w_hi,
            lev_lo,
            lev_hi,
            c,
            h,
            least,
            devs,
            stamps,
            piece,
            min(d0[c], d1[c]),
        )
        n_open += out[c]
    return n_open


@nb.njit(cache=True)
def _grown(worlds, levs, ds, rs, where, refs):  # pragma: no cover - compiled
    """The sweep's slots, twice as many, the old ones copied."""
    n = where.shape[0]
    w = np.empty((2 * n, worlds.shape[1], worlds.shape[2]))
    lv = np.empty((2 * n, levs.shape[1], levs.shape[2]))
    d = np.empty((2 * n, ds.shape[1]))
    r = np.empty((2 * n, rs.shape[1]))
    at = np.empty(2 * n)
    rf = np.zeros(2 * n, dtype=np.int64)
    w[:n] = worlds
    lv[:n] = levs
    d[:n] = ds
    r[:n] = rs
    at[:n] = where
    rf[:n] = refs
    return w, lv, d, r, at, rf


# The sweep's steps, each compiled once as a function of its own (the sweep calls them at
# several places: inlined at each, they made most of the kernel's cold compile).


@nb.njit(cache=True)
def _placed(ctx, s, world):  # pragma: no cover - compiled
    """Place the bodies at s of the segment in ``world``."""
    a, b, q = ctx.a, ctx.b, ctx.q
    for k in range(q.shape[0]):
        q[k] = a[k] + s * (b[k] - a[k])
    forward(ctx.geo.jt, q, ctx.rot, ctx.pos)
    place_bodies(ctx.geo.bd, ctx.rot, ctx.pos, world)


@nb.njit(cache=True)
def _levered(ctx, mask, world, lever):  # pragma: no cover - compiled
    """The levers of the bound rows of the classes of ``mask`` into ``lever``, the bodies
    as :func:`_placed` placed them (the segment's rates made ready first)."""
    geo = ctx.geo
    ensure_bounds(geo, ctx.delta, ctx.rates, ctx.growth, ctx.ready)
    n = needed_rows(geo.bound, mask, ctx.seen, ctx.rows)
    levers(geo.jt, geo.bd, geo.reach, ctx.rot, ctx.pos, world, ctx.delta, lever, ctx.rows, n)


@nb.njit(cache=True)
def _clear(ctx, mask, world, d, least):  # pragma: no cover - compiled
    """The clearance ``d`` of the classes of ``mask`` as placed in ``world``; False when one
    is at or below ``least``, or not a number (its class ends the measuring)."""
    if class_distances(ctx.geo, world, mask, d, 0.0, 0, COARSE_M) >= 0:
        return False
    for c in range(d.shape[0]):
        if mask[c] and not d[c] > least:  # within reach of contact, or not a number
            return False
    return True


@nb.njit(cache=True, inline="always")
def _proven_radii(ctx, mask, lever, d, r):  # pragma: no cover - compiled
    """The proven radius ``r`` of the classes of ``mask`` from their clearances ``d`` and
    the levers ``lever`` (:func:`pair_radii` on the segment's rates)."""
    pair_radii(
        ctx.geo.bound, ctx.delta, ctx.rates, ctx.geo.owner, ctx.growth, lever, ctx.terms, mask, d, r
    )


@nb.njit(cache=True, inline="always")
def _measured(ctx, s, mask, world, lever, d, r, least):  # pragma: no cover - compiled
    """Measure the configuration at s of the segment for the classes of ``mask`` (their
    clearance and proven radius, the bodies placed in ``world``, their levers in
    ``lever``); False when one is at or below ``least``, or not a number. The levers and
    radii are taken only when every class is clear."""
    _placed(ctx, s, world)
    if not _clear(ctx, mask, world, d, least):
        return False
    _levered(ctx, mask, world, lever)
    _proven_radii(ctx, mask, lever, d, r)
    return True


@nb.njit(cache=True, inline="always")
def _place(ctx, s, mask, world, lever):  # pragma: no cover - compiled
    """Place the bodies at s of the segment in ``world`` and take the levers of the bound
    rows of the classes of ``mask`` into ``lever`` (the segment's rates ready)."""
    _placed(ctx, s, world)
    _levered(ctx, mask, world, lever)


@nb.njit(cache=True, inline="always")
def _measure_placed(ctx, mask, world, lever, d, r, least):  # pragma: no cover - compiled
    """The clearance and proven radius of the classes of ``mask`` with the bodies as placed
    by :func:`_place` (their levers too); False when one is at or below ``least``, or not a
    number."""
    if not _clear(ctx, mask, world, d, least):
        return False
    _proven_radii(ctx, mask, lever, d, r)
    return True


@nb.njit(cache=True)
def sweep_certify(ctx, least, max_queries, probe_count):  # pragma: no cover - compiled
    """Prove the straight motion of :class:`Segment` ``ctx`` free, or refuse, by halving.

    A long segment (``probe_count`` > 1) has been checked for contact at its middle by the
    caller (:func:`certify_segment`; most refused shortcuts are in contact there). The ends
    are measured (clearance and proven radius of every class, as the march measures them,
    see :func:`_radii`). A class
    is proven over a piece when the radii its two ends prove cover it (the march's
    argument), or when its chords are clear (:func:`_swept_class`): a body's points stray
    from their chords only by the square of the piece's length (:func:`sweep_deviation`),
    so near an obstacle, where the radii shrink with the clearance, a few halvings prove
    what the march needs dozens of steps for. A piece with a class unproven is halved (the
    middle measured, every open class of it), depth first, at most :data:`SWEEP_DEPTH`
    times. Before halving, the rest of ``probe_count`` − 1 coarse probes look for a
    configuration in contact (as the march's).
    Refused: a clearance at or below ``least`` or not a number anywhere measured, a piece
    unproven at the depth limit, or ``max_queries`` spent. Fails closed throughout.

    Returns:
        (free, queries used, 0.0): the march's triple (this certificate reports no partial
        progress).
    """
    geo = ctx.geo
    n_cls = geo.cls.shape[0]
    pending = np.ones(n_cls, dtype=np.bool_)
    d_end = np.empty(n_cls)
    r_end = np.empty(n_cls)
    # the end first, in the context's own arrays (a long segment's middle has been checked
    # for contact by the caller, :func:`certify_segment`): a refused motion that is not in
    # contact at its middle often ends in contact
    used = 1
    if not _measured(ctx, 1.0, pending, ctx.world, ctx.lever, d_end, r_end, least):
        return False, used, 0.0
    # a piece's ends, in slots (grown as the halving deepens: most motions need three)
    slots = 3
    n_bodies = geo.bd.shape[0]
    worlds = np.empty((slots, n_bodies, WORLD_COLUMNS))
    levs = np.empty((slots, n_bodies, ctx.lever.shape[1]))
    ds = np.empty((slots, n_cls))
    rs = np.empty((slots, n_cls))
    where = np.zeros(slots)
    refs = np.zeros(slots, dtype=np.int64)
    worlds[1] = ctx.world
    levs[1] = ctx.lever
    ds[1] = d_end
    rs[1] = r_end
    where[1] = 1.0
    # the start, for the classes the end's radii do not prove over the whole segment
    open_classes = 0
    for c in range(n_cls):
        pending[c] = not r_end[c] > 1.0
        open_classes += pending[c]
    if open_classes == 0:
        return True, used, 0.0
    used += 1
    if not _measured(ctx, 0.0, pending, worlds[0], levs[0], ds[0], rs[0], least):
        return False, used, 0.0
    masks = np.empty((SWEEP_DEPTH + 2, n_cls), dtype=np.bool_)
    st_lo = np.empty(SWEEP_DEPTH + 2, dtype=np.int64)
    st_hi = np.empty(SWEEP_DEPTH + 2, dtype=np.int64)
    st_depth = np.empty(SWEEP_DEPTH + 2, dtype=np.int64)
    mask = np.empty(n_cls, dtype=np.bool_)
    upper = np.empty(n_cls, dtype=np.bool_)
    lower = np.empty(n_cls, dtype=np.bool_)
    # the radii of the two ends, then a look for a configuration in contact, then the chords
    open_classes = 0
    for c in range(n_cls):
        pending[c] = pending[c] and not rs[0, c] + rs[1, c] > 1.0
        open_classes += pending[c]
    if open_classes == 0:
        return True, used, 0.0
    if probe_count > 2:  # the others (the middle was the first)
        level = 4
        tried = 1
        while tried < probe_count - 1 and level <= 4 * probe_count:
            for k in range(1, level, 2):
                if tried >= probe_count - 1:
                    break
                tried += 1
                used += 1
                if _segment_probe(ctx, k / level, pending):
                    return False, used, 0.0
            level *= 2
    devs = np.empty(n_bodies)
    stamps = np.full(n_bodies, -1, dtype=np.int64)
    piece = -1
    refs[0] = refs[1] = 1
    top = 0
    st_lo[0], st_hi[0], st_depth[0] = 0, 1, 0
    # the whole segment's chords first, then the pieces the halving makes, in one loop: the
    # chords are tested at one place (inlined, their code is compiled once)
    whole = True
    mid, h = 1, 1.0  # (set by each piece; numba types them here)
    while top >= 0:
        if not whole:
            lo, hi, depth = st_lo[top], st_hi[top], st_depth[top]
            mask[:] = masks[top]
            top -= 1
            if depth >= SWEEP_DEPTH or used >= max_queries:
                return False, used, 0.0
            # the middle, measured for the piece's open classes
            mid = -1
            for m in range(slots):
                if refs[m] == 0:
                    mid = m
                    break
            if mid < 0:  # every slot holds a piece's end: twice as many (depth first holds
                # at most SWEEP_DEPTH + 2 ends)
                mid = slots
                worlds, levs, ds, rs, where, refs = _grown(worlds, levs, ds, rs, where, refs)
                slots = where.shape[0]
            s = 0.5 * (where[lo] + where[hi])
            used += 1
            # the middle placed, with the levers of the piece's open classes; first the
            # chords of the two halves, then the clearance and radii of the classes they
            # leave open
            _place(ctx, s, mask, worlds[mid], levs[mid])
            where[mid] = s
            h = 0.5 * (where[hi] - where[lo])
            refs[lo] -= 1
            refs[hi] -= 1
        measure = False
        for side in range(1 if whole else 2):
            if whole:  # the segment's two ends
                p_lo, p_hi, end_a, end_b = 0, 1, 0, 1
                inside, out = pending, pending
            else:  # a half of the piece, and the piece's end already measured
                p_lo, p_hi = (mid, hi) if side == 0 else (lo, mid)
                end_a = end_b = hi if side == 0 else lo
                inside, out = mask, (upper if side == 0 else lower)
            piece += 1
            if (
                _swept_classes(
                    geo,
                    ctx.growth,
                    ctx.delta,
                    worlds[p_lo],
                    worlds[p_hi],
                    levs[p_lo],
                    levs[p_hi],
                    inside,
                    h,
                    least,
                    devs,
                    stamps,
                    piece,
                    ds[end_a],
                    ds[end_b],
                    out,
                )
                > 0
            ):
                measure = True
        if whole:
            if not measure:
                return True, used, 0.0
            whole = False
            masks[0, :] = pending
            continue
        if measure:
            for c in range(n_cls):
                pending[c] = upper[c] or lower[c]
            if not _measure_placed(ctx, pending, worlds[mid], levs[mid], ds[mid], rs[mid], least):
                return False, used, 0.0
        # the halves the chords left open (upper first: the lower is popped first), less
        # the classes the radii of their ends prove
        for side in range(2):
            p_lo, p_hi = (mid, hi) if side == 0 else (lo, mid)
            keep = upper if side == 0 else lower
            open_classes = 0
            for c in range(n_cls):
                if keep[c] and rs[p_lo, c] + rs[p_hi, c] > h:
                    keep[c] = False
                open_classes += keep[c]
            if open_classes > 0:
                top += 1
                st_lo[top], st_hi[top], st_depth[top] = p_lo, p_hi, depth + 1
                masks[top, :] = keep
                refs[p_lo] += 1
                refs[p_hi] += 1
    return True, used, 0.0


@nb.njit(cache=True, inline="always")
def sweeps(geo):  # pragma: no cover - compiled
    """True when every moving body of ``geo`` is a sphere (a segment of no length): then a
    body's chord follows it exactly and :func:`sweep_certify` proves near obstacles what
    the march needs many steps for. A capsule or box that moves would be swept as the ball
    around it, a loose bound: those robots keep the march."""
    bd = geo.bd
    for b in range(bd.shape[0]):
        if bd[b, 0] >= 0.0 and (bd[b, 1] != 0.0 or bd[b, 9] != 0.0):
            return False
    return True


@nb.njit(cache=True)
def certify_segment(geo, a, b, least, max_queries, probe_count):  # pragma: no cover
    """The certificate of the straight motion a → b, compiled: :func:`sweep_certify` on a
    robot of spheres (:func:`sweeps`), else :func:`bpfps.collision.march.certify`, both
    after one contact check at the middle of a segment long enough for probes
    (``probe_count`` > 1; it is the first of them, and the march's own probes then start at
    the quarters): a shortcut joins two valid states, and a refused one is most often in
    contact half way (on the PUMA 948 of 1,091 refused shortening segments,
    docs/profile.md). A configuration in contact refuses what the march would refuse (it
    accepts nothing within ``least`` of contact), so the decisions are the march's, for one
    query instead of the two ends measured and the probes. The march is written once
    (``march.py``) for the space-time edges and the extensions too, whose advance reports
    how far it got; this check is the certificate's callers' alone."""
    ctx = segment_context(geo, a, b)
    middle = 1 if probe_count > 1 else 0  # the queries of the middle's check
    if middle and _segment_probe(ctx, 0.5, np.empty(0, dtype=np.bool_)):
        return False, 1
    if sweeps(geo):
        free, used, _ = sweep_certify(ctx, least, max_queries - middle, probe_count)
    else:  # the march's coarse probes from the quarters on when the middle is checked
        first_level = 4 if middle else 2
        free, used, _ = _certify(
            ctx, geo.cls.shape[0], least, max_queries - middle, probe_count, first_level
        )
    return free, used + middle


@nb.njit(cache=True)
def advance_segment(
    geo, a, b, least, max_queries, probe_count, max_steps, min_radius
):  # pragma: no cover
    """:func:`bpfps.collision.march.advance` along a → b, compiled."""
    ctx = segment_context(geo, a, b)
    return _advance(ctx, geo.cls.shape[0], least, max_queries, probe_count, max_steps, min_radius)


@nb.njit(cache=True)
def extend_segment(
    geo,
    near,
    toward,
    length,
    certified,
    least,
    max_queries,
    probe_resolution,
    max_steps,
    min_radius,
):  # pragma: no cover
    """One planner extension in one call: steer from ``near`` at most ``length`` toward
    ``toward``, then certify that motion (``certified`` False: all or nothing) or advance
    along it as far as proven (True).

    Returns:
        (s, queries, target, whole): the proven fraction s of near → target (1.0: all of
        it, 0.0: nothing; -1.0 when ``near`` already is ``toward``), the steered target, and
        whether the target is ``toward`` itself (it was within ``length``).
    """
    n = near.shape[0]
    dist2 = 0.0
    for k in range(n):
        dist2 += (toward[k] - near[k]) ** 2
    if dist2 == 0.0:
        return -1.0, 0, toward, True
    dist = math.sqrt(dist2)
    whole = dist <= length
    if whole:
        target = toward
        span = dist
    else:
        target = np.empty(n)
        for k in range(n):
            target[k] = near[k] + (toward[k] - near[k]) * (length / dist)
        span = length
    probes = int(math.ceil(span / probe_resolution))  # noqa: RUF046 - numba: a float
    ctx = segment_context(geo, near, target)
    n_cls = geo.cls.shape[0]
    if certified:
        s, used = _advance(ctx, n_cls, least, max_queries, probes, max_steps, min_radius)
        return s, used, target, whole
    # the far end first, as a contact check: most refused extensions end in contact, and a
    # check that stops at the first contact costs a third of the march's first query (the
    # spherized Baxter: 70 % of its extensions end there)
    if _segment_probe(ctx, 1.0, np.empty(0, dtype=np.bool_)):
        return 0.0, 1, target, whole
    free, used, _ = _certify(ctx, n_cls, least, max_queries, probes, 2)
    used += 1
    return (1.0 if free else 0.0), used, target, whole


# --------------------------------------------------------------------------- space-time


@nb.njit(cache=True)
def trajectory_at(t, t0, dt, line, s0, v0, acc, line_start, line_delta, out):  # pragma: no cover
    """The configuration of a :class:`bpfps.trajectory.Trajectory` at time t, into ``out``
    (before its start: the first waypoint; after its end: the last)."""
    n = t0.shape[0]
    if n == 0:
        return
    i = np.searchsorted(t0, t, side="right") - 1
    if i < 0:
        i = 0
        tau = 0.0
    else:
        tau = min(max(t - t0[i], 0.0), dt[i])
    k = line[i]
    s = s0[i] + v0[i] * tau + 0.5 * acc[i] * tau * tau
    for c in range(out.shape[0]):
        out[c] = line_start[k, c] + s * line_delta[k, c]


@nb.njit(cache=True)
def trajectory_speed(t_start, t_end, t0, dt, line, v0, acc, line_delta, out):  # pragma: no cover
    """``out[c]``: the largest ``|velocity|`` of value c over [t_start, t_end] (phase peaks)."""
    for c in range(out.shape[0]):
        out[c] = 0.0
    for i in range(t0.shape[0]):
        if t0[i] >= t_end or t0[i] + dt[i] <= t_start:
            continue
        peak = max(abs(v0[i]), abs(v0[i] + acc[i] * dt[i]))
        for c in range(out.shape[0]):
            out[c] = max(out[c], peak * abs(line_delta[line[i], c]))


@nb.njit(cache=True)
def _spacetime_config(ctx, u):  # pragma: no cover - compiled
    """Fill the context's configuration for parameter u of a space-time edge."""
    q, window, acc, ramp, cruise = ctx.q, ctx.window, ctx.acc, ctx.ramp, ctx.cruise
    mine, theirs, qa, dq = ctx.mine, ctx.theirs, ctx.qa, ctx.dq
    t = ctx.ta + u * window
    # the slave's stretched trapezoid over the window
    tau = u * window
    if acc <= 0.0:
        sigma = 0.0
    elif tau < ramp:
        sigma = 0.5 * acc * tau * tau
    elif tau <= window - ramp:
        sigma = 0.5 * acc * ramp * ramp + cruise * (tau - ramp)
    else:
        rest = window - tau
        sigma = 1.0 - 0.5 * acc * rest * rest
    for k in range(mine.shape[0]):
        q[mine[k]] = qa[k] + sigma * dq[k]
    t0, dt, line, s0, v0, pa, starts, deltas = ctx.traj
    other = ctx.other
    trajectory_at(t, t0, dt, line, s0, v0, pa, starts, deltas, other)
    for k in range(theirs.shape[0]):
        q[theirs[k]] = other[k]


@nb.njit(cache=True)
def _spacetime_query(ctx, u, mask, d, r):  # pragma: no cover - compiled
    _spacetime_config(ctx, u)
    _radii(
        ctx.geo,
        ctx.q,
        ctx.rot,
        ctx.pos,
        ctx.world,
        ctx.delta,
        ctx.rates,
        ctx.growth,
        ctx.ready,
        ctx.lever,
        ctx.terms,
        ctx.rows,
        ctx.seen,
        mask,
        d,
        r,
    )


@nb.njit(cache=True)
def _spacetime_probe(ctx, u, mask):  # pragma: no cover - compiled
    _spacetime_config(ctx, u)
    return _open_contact(ctx.geo, ctx.q, ctx.rot, ctx.pos, ctx.world, mask)


@nb.njit(cache=True)
def _spacetime_context(
    geo, mine, theirs, qa, qb, ta, tb, acc, cruise, ramp, traj
):  # pragma: no cover
    jt = geo.jt
    nq = jt.shape[0]
    window = tb - ta
    delta = np.zeros(nq)
    # per unit of the edge parameter: the slave moves at most |Δq|·(cruise·window), the other
    # arm at most its peak speed over the window times the window
    dq = np.empty(mine.shape[0])
    for k in range(mine.shape[0]):
        dq[k] = qb[k] - qa[k]
        delta[mine[k]] = abs(dq[k]) * cruise * window
    t0, dt, line, _, v0, pa, _, deltas = traj
    speed = np.empty(theirs.shape[0])
    trajectory_speed(ta, tb, t0, dt, line, v0, pa, deltas, speed)
    for k in range(theirs.shape[0]):
        delta[theirs[k]] = speed[k] * window
    n_bodies = geo.bd.shape[0]
    return SpaceTime(
        geo,
        np.empty(nq),
        np.empty((jt.shape[0], 3, 3)),
        np.empty((jt.shape[0], 3)),
        np.empty((n_bodies, WORLD_COLUMNS)),
        delta,
        np.empty(geo.cls.shape[0]),
        np.empty((n_bodies, nq + 1)),
        np.zeros(1, dtype=np.bool_),
        np.zeros((n_bodies, nq + 1)),
        np.empty((geo.cls.shape[0], 2)),
        np.empty(n_bodies, dtype=np.int64),
        np.zeros(n_bodies, dtype=np.bool_),
        qa,
        dq,
        ta,
        window,
        acc,
        cruise,
        ramp,
        mine,
        theirs,
        traj,
        np.empty(theirs.shape[0]),
    )


@nb.njit(cache=True)
def certify_spacetime(
    geo, mine, theirs, qa, qb, ta, tb, acc, cruise, ramp, traj, least, max_queries, probe_count
):  # pragma: no cover
    """:func:`bpfps.collision.march.certify` of one space-time edge, compiled: the slave
    (``mine`` columns) moves from qa to qb over [ta, tb] on its stretched trapezoid (path
    acceleration ``acc``, ``cruise`` speed, ``ramp`` time; ``acc = 0``: a wait) while the
    other arm (``theirs``) follows its trajectory ``traj`` (the arrays of a
    :class:`bpfps.trajectory.Trajectory`)."""
    ctx = _spacetime_context(geo, mine, theirs, qa, qb, ta, tb, acc, cruise, ramp, traj)
    free, used, _ = _certify(ctx, geo.cls.shape[0], least, max_queries, probe_count, 2)
    return free, used


@nb.njit(cache=True)
def clearances_at(geo, q, out):  # pragma: no cover - compiled
    """Every class's clearance at ``q`` (a fresh work set; for occasional queries)."""
    rot = np.empty((geo.jt.shape[0], 3, 3))
    pos = np.empty((geo.jt.shape[0], 3))
    world = np.empty((geo.bd.shape[0], WORLD_COLUMNS))
    mask = np.ones(geo.cls.shape[0], dtype=np.bool_)
    class_clearances(geo, q, mask, out, rot, pos, world)


# --------------------------------------------------------------------------- from Python
# numba types a named tuple argument in Python (about 3 µs a call: as much as a state
# check), but arrays in C. The calls Python makes per state or per motion therefore take
# the fields of a KernelGeometry one by one (``*geo``) and rebuild it here, at no cost.


@nb.njit(cache=True)
def is_free_at(jt, bd, pr, cls, bound, coef, owner, reach, margin, q):  # pragma: no cover
    """:func:`is_free` from Python (``*geo, q``), with scratch of its own."""
    geo = KernelGeometry(jt, bd, pr, cls, bound, coef, owner, reach, margin)
    rot = np.empty((jt.shape[0], 3, 3))
    pos = np.empty((jt.shape[0], 3))
    world = np.empty((bd.shape[0], WORLD_COLUMNS))
    return is_free(geo, q, rot, pos, world)


@nb.njit(cache=True)
def clearances_into(jt, bd, pr, cls, bound, coef, owner, reach, margin, q, out):  # pragma: no cover
    """:func:`clearances_at` from Python (``*geo, q, out``)."""
    geo = KernelGeometry(jt, bd, pr, cls, bound, coef, owner, reach, margin)
    clearances_at(geo, q, out)


#: The motions :func:`motion_from` checks (its ``kind``).
CERTIFY, ADVANCE, EXTEND, EXTEND_ADVANCING = 0, 1, 2, 3


@nb.njit(cache=True)
def motion_from(
    jt,
    bd,
    pr,
    cls,
    bound,
    coef,
    owner,
    reach,
    margin,
    near,
    toward,
    kind,
    length,
    least,
    max_queries,
    probe_count,
    probe_resolution,
    max_steps,
    min_radius,
    columns,
    base,
):  # pragma: no cover
    """Every motion check Python asks of the kernel, in one compiled function (``*geo,
    ...``): one cache entry to load in a new process, not one for each kind.

    ``kind``:

    * :data:`CERTIFY`: :func:`certify_segment` of near → toward (``probe_count`` probes);
    * :data:`ADVANCE`: :func:`advance_segment` of it (``max_steps``, ``min_radius``);
    * :data:`EXTEND` and :data:`EXTEND_ADVANCING`: :func:`extend_segment`, steered at most
      ``length`` toward ``toward``, then certified all or nothing, or advanced along as far
      as proven (probes every ``probe_resolution``).

    ``columns`` (int64): ``near`` and ``toward`` are those columns of the configuration, its
    other values ``base``'s (a group whose joints are not in the model's order: Baxter's two
    arms), and the target comes back in the group's coordinates; empty: whole
    configurations.

    Returns:
        (s, queries, target, whole): the proven fraction s of near → target (certify: 1.0
        free, 0.0 refused; extend: -1.0 when ``near`` already is ``toward``), the target
        (``toward`` unless steered) and whether it is ``toward`` itself.
    """
    geo = KernelGeometry(jt, bd, pr, cls, bound, coef, owner, reach, margin)
    a, b = near, toward
    if columns.shape[0] > 0:
        a = base.copy()
        b = base.copy()
        for k in range(columns.shape[0]):
            a[columns[k]] = near[k]
            b[columns[k]] = toward[k]
    if kind == CERTIFY:
        free, used = certify_segment(geo, a, b, least, max_queries, probe_count)
        s, target, whole = (1.0 if free else 0.0), b, True
    elif kind == ADVANCE:
        s, used = advance_segment(geo, a, b, least, max_queries, probe_count, max_steps, min_radius)
        target, whole = b, True
    else:
        s, used, target, whole = extend_segment(
            geo,
            a,
            b,
            length,
            kind == EXTEND_ADVANCING,
            least,
            max_queries,
            probe_resolution,
            max_steps,
            min_radius,
        )
    if columns.shape[0] == 0:
        return s, used, target, whole
    out = np.empty(columns.shape[0])
    for k in range(columns.shape[0]):
        out[k] = target[columns[k]]
    return s, used, out, whole


@nb.njit(cache=True)
def certify_spacetime_from(
    jt,
    bd,
    pr,
    cls,
    bound,
    coef,
    owner,
    reach,
    margin,
    mine,
    theirs,
    qa,
    qb,
    ta,
    tb,
    acc,
    cruise,
    ramp,
    traj,
    least,
    max_queries,
    probe_count,
):  # pragma: no cover
    """:func:`certify_spacetime` from Python (``*geo, ...``)."""
    geo = KernelGeometry(jt, bd, pr, cls, bound, coef, owner, reach, margin)
    return certify_spacetime(
        geo, mine, theirs, qa, qb, ta, tb, acc, cruise, ramp, traj, least, max_queries, probe_count
    )
