"""Pair classes and reach bounds: frozen values built by pure functions.

For one joint group (the joints a checker moves; the others are locked in a reduced
model), every checked pair of the scene falls into one class:

* **fixed** -- the group moves neither body: evaluated once (in collision: nothing is valid);
* **culled** -- one body is fixed and the moving one can never come within
  :data:`CULL_DISTANCE_M` of it (a ball bound): never checked;
* **external** -- obstacles, locked bodies and, in a 12-DOF group, the other arm: the pair
  moves with every group joint above either body;
* **internal** -- two bodies of one chain: only the joints between them change their
  distance (joints above both move them rigidly);
* **range-culled** -- an internal pair whose distance depends on one or two joints only and
  that a grid over those joints' ranges, with the reach bound between grid points, proves
  never closer than the margin (e.g. the PUMA's upper arm and forearm): never checked.
  Planners only visit configurations within the joint ranges (a box: every straight motion
  between two of them stays inside), so this is exact for them.

Reach bound. A point of a body downstream of revolute joint j moves, per radian of j, by at
most its distance ρ from j's axis. ``reach[b, j]`` bounds ρ for body b in every
configuration: for a body on joint j's own link, its farthest point from the axis; further
down, the next joint origin's distance from the axis plus the fixed joint-origin offsets down
to the body plus the body's offset and extent. A prismatic joint moves its bodies by at most
one metre per metre. A pair's distance therefore changes along a straight motion by at most
``Σ_j coef[p, j]·|Δq_j|`` with ``coef[p, j]`` = ``reach[i, j]`` for joints that move only body
i, ``reach[k, j]`` for joints that move only body k, and 0 for joints that move both.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import coal
import numpy as np
import pinocchio as pin

#: A moving–fixed pair whose distance can never fall below this (m, beyond the margin) is
#: not checked; its bound still caps the clearance a per-class certificate may use.
CULL_DISTANCE_M = 0.2


@dataclass(frozen=True)
class PairSet:
    """The checked pairs of one group, classified (see the module docstring).

    Attributes:
        indices: (P,) indices into ``geometry_model.collisionPairs`` of the active pairs
            (external and internal), in that order.
        bodies: (P, 2) geometry indices of each active pair.
        names: names of the two bodies of each active pair.
        internal: (P,) True for internal pairs.
        coef: (P, nq) metres per radian (or metre) of each joint that each pair's distance
            can change by at most.
        owner: (P, nq) which body of the pair joint column j moves alone (1: the first,
            2: the second, 0: neither or both -- no effect on the pair's distance).
        body_reach: (ngeoms, nq) the per-body reach bound (see :func:`body_reach`).
        fixed: indices of the pairs the group cannot move.
        culled: names of the culled pairs.
        culled_clearance_m: lower bound of the culled pairs' distance minus the margin, m
            (inf when none are culled).
        range_culled: names of the range-culled internal pairs and the lower bound (m) of
            their distance within the joint ranges.
    """

    indices: np.ndarray
    bodies: np.ndarray
    names: tuple[tuple[str, str], ...]
    internal: np.ndarray
    coef: np.ndarray
    owner: np.ndarray
    body_reach: np.ndarray
    fixed: tuple[int, ...]
    culled: tuple[tuple[str, str], ...]
    culled_clearance_m: float
    range_culled: tuple[tuple[tuple[str, str], float], ...] = ()

    @property
    def size(self) -> int:
        return int(self.indices.shape[0])

    def subset(self, keep: np.ndarray, internal: np.ndarray | None = None) -> PairSet:
        """The active pairs where ``keep`` is True (optionally with a new ``internal`` mask,
        which the Coal back-end uses as its second class)."""
        keep = np.asarray(keep, dtype=bool)
        return PairSet(
            indices=self.indices[keep],
            bodies=self.bodies[keep],
            names=tuple(name for name, k in zip(self.names, keep, strict=True) if k),
            internal=(self.internal if internal is None else np.asarray(internal))[keep],
            coef=self.coef[keep],
            owner=self.owner[keep],
            body_reach=self.body_reach,
            fixed=self.fixed,
            culled=self.culled,
            culled_clearance_m=self.culled_clearance_m,
            range_culled=self.range_culled,
        )

    @property
    def external_reach(self) -> np.ndarray:
        """Per joint, the largest coefficient of any external pair (a class-wide bound)."""
        return _column_max(self.coef[~self.internal], self.coef.shape[1])

    @property
    def internal_reach(self) -> np.ndarray:
        """Per joint, the largest coefficient of any internal pair."""
        return _column_max(self.coef[self.internal], self.coef.shape[1])


def _column_max(rows: np.ndarray, width: int) -> np.ndarray:
    return rows.max(axis=0) if rows.shape[0] else np.zeros(width)


def classify_pairs(
    model: pin.Model,
    geometry_model: pin.GeometryModel,
    margin: float,
    pair_bodies: np.ndarray | None = None,
) -> PairSet:
    """Classify every collision pair of ``geometry_model`` for the joints of ``model``.

    ``model`` is the (reduced) model whose joints all belong to the group: every joint
    moves, the bodies on the universe (joint 0) are fixed. ``pair_bodies``: the (P, 2)
    geometry indices of ``geometry_model.collisionPairs`` in their order, where the caller
    has them (:attr:`bpfps.scene.Scene.pair_bodies`); None: read from the model.
    """
    objects = geometry_model.geometryObjects
    names = [g.name for g in objects]
    supports = body_supports(model, geometry_model)
    reach = body_reach(model, geometry_model, supports)
    moves = moving_columns(model, supports)
    if pair_bodies is None:
        pair_bodies = [(p.first, p.second) for p in geometry_model.collisionPairs]
    all_pairs = np.asarray(pair_bodies, dtype=np.int64).reshape(-1, 2)
    first_moves = moves[all_pairs[:, 0]].any(axis=1)
    second_moves = moves[all_pairs[:, 1]].any(axis=1)
    fixed = np.flatnonzero(~first_moves & ~second_moves).tolist()
    keep = first_moves | second_moves
    # moving–fixed pairs: the moving body's reach ball against the fixed body, one Coal
    # call per ball centre (the group's first joint above the body) and fixed body; the
    # ball's distance is its centre's less its radius where that is positive (a ball that
    # meets the body is never culled)
    one = np.flatnonzero(first_moves ^ second_moves)
    mover = np.where(first_moves[one], all_pairs[one, 0], all_pairs[one, 1])
    still = np.where(first_moves[one], all_pairs[one, 1], all_pairs[one, 0])
    radius = np.full(len(objects), np.nan)  # nan: no ball (a prismatic joint moves it)
    centre = np.zeros(len(objects), dtype=np.int64)  # the ball centre's joint
    centres: dict[int, tuple[np.ndarray, np.ndarray]] = {}  # a point, or a rail's segment
    for i in np.unique(mover).tolist():
        ball = _reach_ball(model, objects[i])
        if ball is not None:
            radius[i] = ball[2]
            centre[i] = int(model.supports[objects[i].parentJoint][1])
            centres[int(centre[i])] = ball[:2]
    has_ball = ~np.isnan(radius[mover])
    keys, where = np.unique(
        centre[mover][has_ball] * len(objects) + still[has_ball], return_inverse=True
    )
    gaps = np.array(
        [
            _ball_distance((*centres[c], 0.0), objects[f])
            for c, f in np.stack(np.divmod(keys, len(objects)), axis=1).tolist()
        ],
        dtype=float,
    )
    bound = np.full(one.shape, -math.inf)
    bound[has_ball] = gaps[where.reshape(-1)] - radius[mover[has_ball]]
    cut = bound - margin > CULL_DISTANCE_M
    labels = np.array(names, dtype=object)
    cut_pairs = all_pairs[one[cut]]
    culled = list(
        zip(labels[cut_pairs[:, 0]].tolist(), labels[cut_pairs[:, 1]].tolist(), strict=True)
    )
    culled_clearance = float((bound[cut] - margin).min()) if cut.any() else math.inf
    keep[one[cut]] = False
    both = first_moves & second_moves
    order = np.concatenate([np.flatnonzero(keep & ~both), np.flatnonzero(keep & both)])
    bodies = np.ascontiguousarray(all_pairs[order])
    coef, owner = pair_rates(moves, reach, bodies)
    return PairSet(
        indices=order.astype(np.int64),
        bodies=bodies,
        names=tuple((names[a], names[b]) for a, b in bodies.tolist()),
        internal=both[order],
        coef=coef,
        owner=owner,
        body_reach=reach,
        fixed=tuple(fixed),
        culled=tuple(culled),
        culled_clearance_m=culled_clearance,
    )


def moving_columns(model: pin.Model, supports: list[frozenset[int]]) -> np.ndarray:
    """``moves[b, c]``: configuration column c moves body b (``supports``: the joints that
    move each body, :func:`body_supports`)."""
    moves = np.zeros((len(supports), model.nq), dtype=bool)
    for b, joints in enumerate(supports):
        for j in joints:
            moves[b, model.joints[j].idx_q] = True
    return moves


def pair_rates(
    moves: np.ndarray, reach: np.ndarray, bodies: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """The static rate coefficients and owners of the pairs ``bodies`` (P, 2) (see
    :class:`PairSet`'s ``coef`` and ``owner``): a column that moves one body alone takes
    that body's reach; one that moves both or neither, nothing."""
    i, k = bodies[:, 0], bodies[:, 1]
    only_i, only_k = moves[i] & ~moves[k], moves[k] & ~moves[i]
    coef = np.where(only_i, reach[i], 0.0) + np.where(only_k, reach[k], 0.0)
    owner = np.where(only_i & (reach[i] > 0.0), 1, 0) + np.where(only_k & (reach[k] > 0.0), 2, 0)
    return coef, owner.astype(np.int64)


#: Grid points a range-cull check may use per pair.
RANGE_CULL_BUDGET = 4096


def range_cull(
    model: pin.Model,
    geometry_model: pin.GeometryModel,
    pairs: PairSet,
    margin: float,
    budget: int = RANGE_CULL_BUDGET,
) -> PairSet:
    """Drop the internal pairs that can never come within the margin inside the joint ranges.

    A pair whose coefficients are nonzero for one or two joints only has a distance that
    depends on those joints alone. It is evaluated (Coal) on a grid over their ranges with
    ``n`` points per joint (``n**k <= budget``); between grid points it changes by at most
    ``Σ_j coef_j·h_j/2`` (h_j the spacing), so ``min(grid) − Σ_j coef_j·h_j/2`` bounds it from
    below everywhere in the ranges. Pairs whose bound exceeds the margin by 1 mm are dropped.
    """
    dropped: list[tuple[tuple[str, str], float]] = []
    lower, upper = model.lowerPositionLimit, model.upperPositionLimit
    # the candidates, by the joints their distance depends on: one grid for each set
    by_columns: dict[tuple[int, ...], list[int]] = {}
    for row in np.flatnonzero(pairs.internal).tolist():
        columns = tuple(np.flatnonzero(pairs.coef[row] > 0.0).tolist())
        if 1 <= len(columns) <= 2 and np.all(np.isfinite(lower[list(columns)])):
            by_columns.setdefault(columns, []).append(row)
    if not by_columns:
        return pairs
    evaluate = _grid_evaluator(model, geometry_model)
    for columns, rows in by_columns.items():
        cols = list(columns)
        n = int(budget ** (1.0 / len(cols)))
        axes = [np.linspace(lower[c], upper[c], n) for c in cols]
        grid = np.repeat(np.clip(np.zeros(model.nq), lower, upper)[None], n ** len(cols), 0)
        grid[:, cols] = np.stack(np.meshgrid(*axes, indexing="ij"), -1).reshape(-1, len(cols))
        smallest = evaluate(pairs.bodies[rows], pairs.indices[rows], grid)
        for row, least in zip(rows, smallest.tolist(), strict=True):
            slack = sum(pairs.coef[row, c] * (upper[c] - lower[c]) / (n - 1) / 2.0 for c in cols)
            bound = least - slack
            if bound - margin > 1e-3:
                dropped.append((pairs.names[row], float(bound)))
    return _without(pairs, dropped)


def _without(pairs: PairSet, dropped: list[tuple[tuple[str, str], float]]) -> PairSet:
    """``pairs`` less the range-culled ones ``dropped`` (name, lower bound), which join its
    ``range_culled`` list."""
    if not dropped:
        return pairs
    gone = {name for name, _ in dropped}
    keep = np.array([name not in gone for name in pairs.names], dtype=bool)
    culled = pairs.subset(keep)
    return PairSet(**{**culled.__dict__, "range_culled": pairs.range_culled + tuple(dropped)})


def range_cull_cached(
    cache: dict,
    key: tuple,
    model: pin.Model,
    geometry_model: pin.GeometryModel,
    pairs: PairSet,
    margin: float,
    identities: dict[str, tuple] | None = None,
    robot: bytes | None = None,
) -> PairSet:
    """:func:`range_cull` with each pair's verdict kept in ``cache`` under ``key``: its
    lower bound where it was dropped, None where it was kept. Range-culled pairs are self
    pairs of the robot, so a key that names the robot's group, its ranges, the values of
    the joints above it and the margin lets every scene of that robot reuse the verdicts;
    only pairs never seen are evaluated. A pair is known by its bodies' names, and an
    object in hand by ``identities[name]`` (its shape, frame and grasp, every number's
    bytes): another object of the same name is another body.

    With ``robot`` (the robot's :func:`bpfps.model.robot_signature`) the verdicts are also
    kept in :mod:`bpfps.store`, so that a later process of the same robot and code reads
    them instead of evaluating the grid again."""
    verdicts = cache.get(key)
    if verdicts is None:
        verdicts = cache[key] = _stored_verdicts(robot, key)
    identities = identities or {}
    # a pair's signature as text (its repr: bytes and names, the same in every process)
    signatures = [repr(tuple(identities.get(n, n) for n in name)) for name in pairs.names]
    unseen = np.array([sig not in verdicts for sig in signatures], dtype=bool)
    if unseen.any():
        fresh = range_cull(model, geometry_model, pairs.subset(unseen), margin)
        bounds = dict(fresh.range_culled)
        for name, sig, new in zip(pairs.names, signatures, unseen.tolist(), strict=True):
            if new:
                verdicts[sig] = bounds.get(name)
        _store_verdicts(robot, key, verdicts)
    dropped = [
        (name, verdicts[sig])
        for name, sig in zip(pairs.names, signatures, strict=True)
        if verdicts[sig] is not None
    ]
    return _without(pairs, dropped)


#: The sources a range cull's verdicts are computed by (stored ones are of this code).
_CULL_SOURCES = (__file__, str(Path(__file__).with_name("kernel.py")))


def _verdict_key(robot: bytes, key: tuple) -> bytes:
    """The store's key of a robot's verdicts: its signature, the cull's key, and the
    versions of the libraries whose distances decided them."""
    return robot + repr((key, coal.__version__, pin.__version__)).encode()


def _stored_verdicts(robot: bytes | None, key: tuple) -> dict:
    """The verdicts :func:`_store_verdicts` kept for ``robot`` and ``key`` ({} if none, or
    if anything in them is not a pair's signature and a finite lower bound (m) or None)."""
    from bpfps import store

    if robot is None:
        return {}
    kept = store.load_json("range-cull", _verdict_key(robot, key), _CULL_SOURCES)
    if not isinstance(kept, list):
        return {}
    out: dict = {}
    for item in kept:
        if not (isinstance(item, list) and len(item) == 2 and isinstance(item[0], str)):
            return {}
        bound = item[1]
        if bound is not None and not (isinstance(bound, float) and math.isfinite(bound)):
            return {}
        out[item[0]] = bound
    return out


def _store_verdicts(robot: bytes | None, key: tuple, verdicts: dict) -> None:
    from bpfps import store

    if robot is not None:
        rows = [[sig, bound] for sig, bound in verdicts.items()]
        store.store_json("range-cull", _verdict_key(robot, key), _CULL_SOURCES, rows)


def _grid_evaluator(model: pin.Model, geometry_model: pin.GeometryModel):
    """A function (pair bodies (n, 2), pair indices (n,), configurations) → each pair's
    smallest distance over them (n,): the compiled kernel where it covers the geometry
    (one pass, a pair refined only where its ball bound is below its smallest so far),
    Coal otherwise. A distance that is not a number stays one (the pair is kept)."""
    from bpfps.collision import kernel

    try:
        jt = kernel.joint_rows(model)
        bd = kernel.body_rows(geometry_model)
    except kernel.KernelUnsupported:
        jt = None
    if jt is not None:

        def smallest(bodies: np.ndarray, _indices: np.ndarray, grid: np.ndarray) -> np.ndarray:
            pr = np.ascontiguousarray(bodies, dtype=np.int64).reshape(-1, 2)
            cls, bound = kernel.trivial_classes(pr)
            nothing = np.zeros((pr.shape[0], model.nq))
            geo = kernel.KernelGeometry(
                jt, bd, pr, cls, bound, nothing, cls[:, :1] * 0, np.zeros((len(bd), 1)), 0.0
            )
            return kernel.pair_minima(geo, np.ascontiguousarray(grid))

        return smallest
    data = model.createData()

    def smallest_coal(_bodies: np.ndarray, indices: np.ndarray, grid: np.ndarray) -> np.ndarray:
        gd = geometry_model.createData()
        gd.deactivateAllCollisionPairs()
        for k in indices.tolist():
            gd.activateCollisionPair(k)
        least = np.full(len(indices), math.inf)
        for q in grid:
            pin.computeDistances(model, data, geometry_model, gd, q)
            for n, k in enumerate(indices.tolist()):
                dist = gd.distanceResults[k].min_distance
                if not dist >= least[n] and least[n] == least[n]:  # a NaN stays
                    least[n] = dist
        return least

    return smallest_coal


def body_supports(model: pin.Model, geometry_model: pin.GeometryModel) -> list[frozenset[int]]:
    """For each body, the joints (ids, universe excluded) that move it."""
    return [
        frozenset(j for j in model.supports[g.parentJoint] if j > 0)
        for g in geometry_model.geometryObjects
    ]


def body_reach(
    model: pin.Model,
    geometry_model: pin.GeometryModel,
    supports: list[frozenset[int]] | None = None,
    symmetric: bool = True,
) -> np.ndarray:
    """``reach[b, i]``: metres body b moves at most per unit of configuration value i.

    See the module docstring. Prismatic joints move their bodies 1 m per m. With
    ``symmetric`` False no body counts as symmetric about its own joint's axis (a ball
    that bounds other bodies: they move even where the ball, as a set, does not).
    """
    supports = supports if supports is not None else body_supports(model, geometry_model)
    reach = np.zeros((geometry_model.ngeoms, model.nq))
    chains: dict[int, list[tuple[int, np.ndarray | None, float | None]]] = {}
    for b, g in enumerate(geometry_model.geometryObjects):
        if not supports[b]:
            continue
        if g.parentJoint not in chains:
            chains[g.parentJoint] = _chain_terms_cached(model, g.parentJoint)
        extent = float(np.linalg.norm(g.placement.translation)) + shape_extent(g.geometry)
        for column, axis, above in chains[g.parentJoint]:
            if axis is None:  # prismatic
                reach[b, column] = 1.0
            elif above is not None:
                reach[b, column] = above + extent
            elif symmetric:
                reach[b, column] = axis_distance(g, axis)
            else:
                reach[b, column] = _perp(g.placement.translation, axis) + shape_extent(g.geometry)
    return reach


def _chain_terms_cached(model: pin.Model, joint: int) -> list:
    """:func:`_chain_terms`, kept on the model object under the joint and the joint ranges
    (a prismatic joint's travel enters the bound; a scenario widens ranges in place): the
    robot's model serves every replay of its scenes, a checker's reduced model its pair
    classes and its tables."""
    cache = getattr(model, "_bpfps_chain_terms", None)
    if cache is None:
        cache = {}
        model._bpfps_chain_terms = cache
    key = (joint, model.lowerPositionLimit.tobytes(), model.upperPositionLimit.tobytes())
    if key not in cache:
        if len(cache) > 1024:  # ranges changed again and again: start over
            cache.clear()
        cache[key] = _chain_terms(model, joint)
    return cache[key]


def _chain_terms(model: pin.Model, joint: int) -> list[tuple[int, np.ndarray | None, float | None]]:
    """Per joint above (and at) ``joint``: (configuration column, axis or None for a
    prismatic joint, the reach bound's part that does not depend on the body -- None for
    ``joint`` itself, whose bodies' reach is their own distance from its axis)."""
    chain = [j for j in model.supports[joint] if j > 0]
    terms: list[tuple[int, np.ndarray | None, float | None]] = []
    for pos, j in enumerate(chain):
        column = model.joints[j].idx_q
        if _is_prismatic(model.joints[j]):
            terms.append((column, None, None))
            continue
        axis = joint_axis(model.joints[j])
        below = chain[pos + 1 :]
        if not below:
            terms.append((column, axis, None))
            continue
        rho = _perp(model.jointPlacements[below[0]].translation, axis)
        rho += sum(float(np.linalg.norm(model.jointPlacements[i].translation)) for i in below[1:])
        rho += sum(_travel(model, i) for i in below if _is_prismatic(model.joints[i]))
        terms.append((column, axis, rho))
    return terms


def ball_lower_bound(model: pin.Model, a: pin.GeometryObject, b: pin.GeometryObject) -> float:
    """Lower bound (m) of a moving body's distance to a fixed one, in every configuration.

    Every point of a body moved by the joints lies within R of the origin of the first joint
    above it, R being the joint-origin offsets down to the body plus its own offset and
    extent. That origin is a fixed point, or, when the first joint is a prismatic one (a
    rail), a point on the segment its travel sweeps: the body stays inside that ball, or
    that capsule. The distance from the fixed body to it bounds the pair's distance from
    below. -inf when it does not apply (both moving, or a prismatic joint further down).
    """
    moving, fixed = (a, b) if a.parentJoint else (b, a)
    if fixed.parentJoint != 0 or moving.parentJoint == 0:
        return -math.inf
    return _ball_distance(_reach_ball(model, moving), fixed)


def _reach_ball(
    model: pin.Model, moving: pin.GeometryObject
) -> tuple[np.ndarray, np.ndarray, float] | None:
    """The fixed region that holds a moving body in every configuration (see
    :func:`ball_lower_bound`): (segment start, segment end, radius), the two ends one point
    unless the chain's first joint is prismatic; None when a prismatic joint further down
    moves it."""
    chain = [j for j in model.supports[moving.parentJoint] if j > 0]
    if any(_is_prismatic(model.joints[j]) for j in chain[1:]):
        return None
    first = model.jointPlacements[chain[0]]
    start = end = np.array(first.translation)
    if _is_prismatic(model.joints[chain[0]]):  # its origin slides along its axis
        i = model.joints[chain[0]].idx_q
        axis = first.rotation @ joint_axis(model.joints[chain[0]])
        start = start + model.lowerPositionLimit[i] * axis
        end = end + model.upperPositionLimit[i] * axis
    radius = sum(float(np.linalg.norm(model.jointPlacements[i].translation)) for i in chain[1:])
    radius += float(np.linalg.norm(moving.placement.translation)) + shape_extent(moving.geometry)
    return start, end, radius


def _ball_distance(
    ball: tuple[np.ndarray, np.ndarray, float] | None, fixed: pin.GeometryObject
) -> float:
    """Coal's distance from a ball or capsule (start, end, radius; None: no region, -inf)
    to a fixed body, m."""
    if ball is None:
        return -math.inf
    start, end, radius = ball
    result = coal.DistanceResult()
    tiny = 1e-12  # a point or a segment: Coal's sphere or capsule of (next to) no radius
    length = float(np.linalg.norm(end - start))
    if length > 0.0:
        shape = coal.Capsule(max(radius, tiny), length)
        z = (end - start) / length
        x = np.cross(z, [1.0, 0.0, 0.0] if abs(z[0]) < 0.9 else [0.0, 1.0, 0.0])
        x /= np.linalg.norm(x)
        rotation = np.column_stack((x, np.cross(z, x), z))
    else:
        shape, rotation = coal.Sphere(max(radius, tiny)), np.eye(3)
    return float(
        coal.distance(
            shape,
            coal.Transform3s(rotation, 0.5 * (start + end)),
            fixed.geometry,
            coal.Transform3s(fixed.placement.rotation, fixed.placement.translation),
            coal.DistanceRequest(),
            result,
        )
    ) - (tiny if radius < tiny else 0.0)


def _travel(model: pin.Model, joint: int) -> float:
    """Largest displacement (m) a prismatic joint's value can give its child frame."""
    i = model.joints[joint].idx_q
    return float(max(abs(model.lowerPositionLimit[i]), abs(model.upperPositionLimit[i])))


def _is_prismatic(joint: pin.JointModel) -> bool:
    return joint.shortname().startswith("JointModelP")


def joint_axis(joint: pin.JointModel) -> np.ndarray:
    """Unit axis of a revolute or prismatic joint, in its own frame."""
    name = joint.shortname()
    if name in ("JointModelRevoluteUnaligned", "JointModelPrismaticUnaligned"):
        axis = np.array(joint.extract().axis, dtype=np.float64)
        return axis / np.linalg.norm(axis)
    return {"X": np.array([1.0, 0, 0]), "Y": np.array([0, 1.0, 0]), "Z": np.array([0, 0, 1.0])}[
        name[-1]
    ]


def _perp(v: np.ndarray, axis: np.ndarray) -> float:
    """Distance of point ``v`` from the line through the origin along ``axis``."""
    v = np.asarray(v, dtype=np.float64)
    return float(np.linalg.norm(v - (v @ axis) * axis))


#: A body axis this close to a joint axis (m) counts as on it (see :func:`axis_distance`).
ON_AXIS_M = 1e-12


def axis_distance(g: pin.GeometryObject, axis: np.ndarray) -> float:
    """How far (m) a point of a body fixed in a joint's frame moves per radian of the joint.

    The body's farthest distance from the joint's axis -- or 0 when the body is a capsule,
    cylinder or sphere whose axis lies on the joint axis: rotating about it leaves the body
    (as a set) where it is, so no distance to it changes.
    """
    shape, placement = g.geometry, g.placement
    if isinstance(shape, coal.Capsule | coal.Cylinder):
        tip = placement.rotation @ np.array([0.0, 0.0, shape.halfLength])
        ends = (placement.translation + tip, placement.translation - tip)
        off_axis = max(_perp(e, axis) for e in ends)
        return 0.0 if off_axis <= ON_AXIS_M else off_axis + shape.radius
    if isinstance(shape, coal.Sphere):
        off_axis = _perp(placement.translation, axis)
        return 0.0 if off_axis <= ON_AXIS_M else off_axis + shape.radius
    return _perp(placement.translation, axis) + shape_extent(shape)


def shape_extent(geometry: coal.CollisionGeometry) -> float:
    """Largest distance from a shape's origin to its surface, m."""
    if isinstance(geometry, coal.Capsule):
        return geometry.halfLength + geometry.radius
    if isinstance(geometry, coal.Sphere):
        return geometry.radius
    if isinstance(geometry, coal.Cylinder):
        return math.hypot(geometry.halfLength, geometry.radius)
    if isinstance(geometry, coal.Box):
        return float(np.linalg.norm(geometry.halfSide))
    geometry.computeLocalAABB()
    box = geometry.aabb_local
    low, high = np.asarray(box.min_), np.asarray(box.max_)
    # the farthest corner of the box: per axis the larger magnitude of its two faces
    return float(np.linalg.norm(np.maximum(np.abs(low), np.abs(high))))
