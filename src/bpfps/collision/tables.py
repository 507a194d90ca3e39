"""The compiled kernel's geometry for one group: bodies, classes and their bounds.

:func:`kernel_geometry` turns a (reduced) Pinocchio model, its geometry and the classified
pairs (:class:`bpfps.collision.pairs.PairSet`) into one
:class:`~bpfps.collision.kernel.KernelGeometry`: the value every compiled entry point takes.

The hierarchy. The primitives (spheres, capsules) rigidly attached to one joint of the
robot form one *body*: a spherized link's dozens of spheres with the links fixed to it, or
a capsule robot's single capsule; a fixed box or an obstacle is a body of its own. A body
of several primitives gets a bound ball (in its joint's frame) that contains them all.
The checked primitive pairs between two bodies form one *class*; the class's bound rows
are the two bodies' balls (a single primitive is its own bound). The kernel
measures a class's bound first and its pairs only when the bound is not enough, and the
certified march keeps one proven radius per class, from the bound rows' levers and rates.
The bound rows' reach is taken without the symmetry exemption of
:func:`bpfps.collision.pairs.axis_distance` (the primitives inside a ball move as the joint
turns even where the ball, as a set, does not), so every rate a class uses bounds each of
its pairs: a proof on a class is a proof on every pair in it.
"""

from __future__ import annotations

from typing import NamedTuple

import coal
import numpy as np
import pinocchio as pin

from bpfps.collision import kernel
from bpfps.collision.pairs import PairSet, body_reach, body_supports, moving_columns, pair_rates

#: A joint's primitives form one body from this many on: a ball around two capsules proves
#: less than each of them does (the PUMA's forearm and wrist capsules: +5 % queries).
MIN_BODY_PRIMITIVES = 3


class Tables(NamedTuple):
    """A group's kernel geometry and how its rows relate to the pair set.

    Attributes:
        geo: the compiled kernel's geometry.
        pair_rows: (P,) the :class:`PairSet` row of each of ``geo.pr``'s rows.
        class_internal: (C,) True for classes of internal pairs (both bodies on one chain).
    """

    geo: kernel.KernelGeometry
    pair_rows: np.ndarray
    class_internal: np.ndarray


def _bodies(geometry_model: pin.GeometryModel, bd: np.ndarray, robot_bodies: int) -> list[int]:
    """The body of each geometry object: the spheres and capsules rigidly attached to one
    joint share one (a spherized link and the links fixed to it: a gripper's fingers), and
    so do those of one fixed robot frame (a torso); every other object (a box, an
    obstacle) is a body of its own. The first ``robot_bodies`` objects are the robot's
    (a scene's obstacles follow them). Measured per query on the spherized Baxter: 181
    classes by joint, 691 by frame, 739 with a body per primitive."""
    objects = geometry_model.geometryObjects

    def shared(i: int, g: pin.GeometryObject) -> tuple:
        if bd[i, 1] == 0.0 and g.parentJoint > 0:
            return ("joint", g.parentJoint)
        if bd[i, 1] == 0.0 and i < robot_bodies:  # a fixed part of the robot
            return ("frame", g.parentFrame)
        return ("own", i)

    wanted = [shared(i, g) for i, g in enumerate(objects)]
    counts: dict[tuple, int] = {}
    for key in wanted:
        counts[key] = counts.get(key, 0) + 1
    keys: dict[tuple, int] = {}
    return [
        keys.setdefault(key if counts[key] >= MIN_BODY_PRIMITIVES else ("own", i), len(keys))
        for i, key in enumerate(wanted)
    ]


def _ball(rows: np.ndarray) -> tuple[np.ndarray, float]:
    """Centre and radius of a ball around segment bodies ``rows`` (bd rows, one frame)."""
    ends = np.concatenate([rows[:, 3:6], rows[:, 6:9]])
    radii = np.concatenate([rows[:, 2], rows[:, 2]])
    centre = 0.5 * ((ends - radii[:, None]).min(axis=0) + (ends + radii[:, None]).max(axis=0))
    radius = float(np.max(np.linalg.norm(ends - centre, axis=1) + radii))
    return centre, radius * (1.0 + 1e-12) + 1e-15


def kernel_geometry(
    model: pin.Model,
    geometry_model: pin.GeometryModel,
    pairs: PairSet,
    margin: float,
    hierarchy: bool = True,
    robot_bodies: int = 0,
) -> Tables:
    """The kernel's geometry of a group (see the module docstring).

    Args:
        model: the group's (reduced) model.
        geometry_model: its geometry (robot bodies and obstacles).
        pairs: the classified pairs to check.
        margin: the safety margin, m.
        hierarchy: group a joint's primitives into one body with a bound ball (False: one
            class per pair, each pair its own bound, as the bounded back-end needs).
        robot_bodies: how many of the first geometry objects are the robot's (its fixed
            parts are grouped by frame; the objects after them, obstacles, never are).

    Raises:
        KernelUnsupported: joints or bodies the kernel does not cover.
    """
    return _tables(
        model,
        geometry_model,
        pairs.bodies,
        pairs.internal,
        pairs.body_reach,
        margin,
        hierarchy,
        robot_bodies,
    )


def scene_geometry(
    model: pin.Model,
    geometry_model: pin.GeometryModel,
    margin: float,
    robot_bodies: int = 0,
    pair_bodies: np.ndarray | None = None,
) -> Tables:
    """The kernel's geometry of every collision pair of a model, in ``collisionPairs``'
    order (for state checks and replays over the whole scene), with the hierarchy: its
    ``pr`` rows are the pairs' indices after :attr:`Tables.pair_rows`. ``pair_bodies``:
    the (P, 2) geometry indices of the pairs, where the caller has them (a scene's
    :attr:`~bpfps.scene.Scene.pair_bodies`; the pairs of a model with the same objects in
    the same order, for its bounding bodies); None: ``geometry_model``'s own.

    Raises:
        KernelUnsupported: joints or bodies the kernel does not cover.
    """
    if pair_bodies is None:
        pair_bodies = [(p.first, p.second) for p in geometry_model.collisionPairs]
    bodies = np.asarray(pair_bodies, dtype=np.int64).reshape(-1, 2)
    reach = body_reach(model, geometry_model)
    internal = np.zeros(len(bodies), dtype=bool)
    return _tables(model, geometry_model, bodies, internal, reach, margin, True, robot_bodies)


def _tables(
    model,
    geometry_model,
    pair_bodies,
    pair_internal,
    body_reach_rows,
    margin,
    hierarchy,
    robot_bodies,
):
    jt = kernel.joint_rows(model)
    prims = kernel.body_rows(geometry_model)
    n_prims = prims.shape[0]
    reach = np.array(body_reach_rows, dtype=np.float64)
    body = _bodies(geometry_model, prims, robot_bodies) if hierarchy else list(range(n_prims))
    members: dict[int, list[int]] = {}
    for i, b in enumerate(body):
        members.setdefault(b, []).append(i)
    # each body's bound row: its primitive, or a ball appended after the primitives
    bound_of = np.empty(len(members), dtype=np.int64)
    balls = pin.GeometryModel()
    rows = [prims]
    for b, ids in members.items():
        if len(ids) == 1:
            bound_of[b] = ids[0]
            continue
        g = geometry_model.geometryObjects[ids[0]]
        centre, radius = _ball(prims[ids])
        row = np.zeros((1, 18))
        row[0, 0], row[0, 2] = g.parentJoint - 1, radius
        row[0, 3:6] = row[0, 6:9] = centre
        rows.append(row)
        bound_of[b] = n_prims + balls.ngeoms
        balls.addGeometryObject(
            pin.GeometryObject(
                f"bound:{g.name}",
                g.parentJoint,
                g.parentFrame,
                pin.SE3(np.eye(3), centre),
                coal.Sphere(radius),
            )
        )
        reach[ids] = 0.0  # levers of primitives inside a ball are never used
    bd = np.ascontiguousarray(np.concatenate(rows))
    if balls.ngeoms:
        reach = np.concatenate([reach, body_reach(model, balls, symmetric=False)])
    supports = body_supports(model, geometry_model)
    supports += [
        frozenset(j for j in model.supports[g.parentJoint] if j > 0) for g in balls.geometryObjects
    ]
    # classes: the pairs between two bodies, in the pair set's order of first appearance
    # and within a class by the first primitive (stably): a run of pairs sharing it is
    # bounded at once by its ball against the other body's (kernel.class_distances; the
    # spherized Baxter's free state checks measure 198 balls instead of 771)
    order: dict[tuple[int, int], list[int]] = {}
    listed = np.asarray(pair_bodies).reshape(-1, 2).tolist()
    for row, (i, k) in enumerate(listed):
        order.setdefault((body[i], body[k]), []).append(row)
    for rows_of in order.values():
        rows_of.sort(key=lambda row: listed[row][0])
    # with the hierarchy, the classes against obstacles first and the bodies that move most
    # first: a check that stops at the first contact meets it sooner (on the spherized
    # Baxter's refused extensions, 29 classes looked at on average before the one in
    # contact, from 125). Without it the pairs keep the pair set's order: the bounded
    # back-end's Coal pairs and hulls are indexed by it.
    moves = reach.sum(axis=1)

    def urgency(item: tuple[tuple[int, int], list[int]]) -> tuple[bool, float]:
        (bi, bk), _ = item
        a, b = bound_of[bi], bound_of[bk]
        return (bd[a, 0] >= 0.0 and bd[b, 0] >= 0.0, -(moves[a] + moves[b]))

    if hierarchy:
        order = dict(sorted(order.items(), key=urgency))
    pair_rows = np.array([r for rs in order.values() for r in rs], dtype=np.int64)
    pr = np.ascontiguousarray(np.asarray(pair_bodies, dtype=np.int64).reshape(-1, 2)[pair_rows])
    n_cls = len(order)
    cls = np.zeros((n_cls, 4), dtype=np.int64)
    internal = np.zeros(n_cls, dtype=bool)
    start = 0
    for c, ((bi, bk), rs) in enumerate(order.items()):
        cls[c] = (bound_of[bi], bound_of[bk], start, start + len(rs))
        start += len(rs)
        internal[c] = bool(pair_internal[rs[0]])
    # the classes' rates on their bound rows, by the pair set's own rule
    coef, owner = pair_rates(moving_columns(model, supports), reach, cls[:, :2])
    bound = np.ascontiguousarray(cls[:, :2])
    geo = kernel.KernelGeometry(
        jt=jt,
        bd=bd,
        pr=pr,
        cls=cls,
        bound=bound,
        coef=np.ascontiguousarray(coef),
        owner=kernel.owner_rows(bound, owner, reach),
        reach=np.ascontiguousarray(reach),
        margin=float(margin),
    )
    return Tables(geo, pair_rows, internal)
