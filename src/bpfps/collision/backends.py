"""Geometry back-ends for one group: Coal (the reference) and the compiled kernel.

Both answer the same questions for configurations of a (reduced) Pinocchio model whose
joints all move: is a configuration collision-free, what are its clearances per pair class,
and is a straight motion proven free (:func:`bpfps.collision.march.certify`) or how far is
it (:func:`bpfps.collision.march.advance`). The validators in :mod:`bpfps.collision.
validators` are written against this interface; a new back-end is a new class here, not an
``if`` inside a validator.

* :class:`CoalBackend` uses ``pinocchio.computeDistances`` (with a ``GeometryData`` of
  its own for the external and the internal pairs, for the clearances) and runs the march in
  Python with one class per distinct reach row (pairs that move with the same joints at
  the same rates: in practice one per robot body and side), so that a body near an
  obstacle is bounded by its own rate, not by the fastest body's; each class has a
  ``GeometryData`` of its own, and a query computes only the classes still open.
  Collision probes and state checks use ``pinocchio.computeCollisions`` with the margin
  as Coal's security margin, stopping at the first pair in contact (a boolean answer
  costs a third of a distance).
* :class:`KernelBackend` uses the numba kernel (:mod:`bpfps.collision.kernel`): forward
  kinematics and every pair's distance in one compiled call, the march compiled around it
  with one class per pair (a tighter bound: each pair moves only with its own joints).
  It raises :class:`~bpfps.collision.kernel.KernelUnsupported` for geometry it does not
  cover (meshes, cones, planes) and for joints other than revolute/prismatic (cylinders go
  as the capsules that contain them, boxes fixed or moving as they are).
"""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin

from bpfps.collision import kernel, kernel_bounded, kernel_grow, kernel_shorten, march
from bpfps.collision.pairs import PairSet
from bpfps.collision.tables import kernel_geometry

#: Relative inflation of the rates (covers rounding in the bound's arithmetic).
RATE_INFLATION = kernel.RATE_INFLATION

#: :class:`BoundedCoalBackend`: pairs whose bounding clearance is below this (m) are
#: measured by Coal; the others keep the bounding clearance (a lower bound). Swept on
#: replayed certified checks (docs/profile.md): 0.25-1 cm flat, 2 cm 5-6 % slower.
EXACT_BELOW_M = 0.01


class _KernelTables:
    """The kernel's geometry for a (reduced) model, bodies the kernel covers and the
    checked pairs (:func:`bpfps.collision.tables.kernel_geometry`), with scratch buffers:
    what the compiled entry points take."""

    def _tables(
        self,
        model: pin.Model,
        bodies: pin.GeometryModel,
        pairs: PairSet,
        margin: float,
        hierarchy: bool,
        robot_bodies: int = 0,
    ) -> None:
        tables = kernel_geometry(model, bodies, pairs, margin, hierarchy, robot_bodies)
        self.geo = geo = tables.geo
        self.jt, self.bd = geo.jt, geo.bd
        #: The :class:`PairSet` row of each kernel pair row, and the internal classes.
        self.pair_rows = tables.pair_rows
        self.class_internal = tables.class_internal
        self._rot = np.empty((geo.jt.shape[0], 3, 3))
        self._pos = np.empty((geo.jt.shape[0], 3))
        self._world = np.empty((geo.bd.shape[0], kernel.WORLD_COLUMNS))
        self._mask = np.ones(geo.cls.shape[0], dtype=np.bool_)
        self._out = np.empty(geo.cls.shape[0])

    def kernel_clearances(self, q: np.ndarray) -> np.ndarray:
        """Every class's exact clearance at ``q`` (a buffer, overwritten by the next
        call; with one class per pair, every pair's)."""
        kernel.clearances_into(*self.geo, writable(q), self._out)
        return self._out


class CoalBackend:
    """Coal distance queries through Pinocchio, reusing one Data/GeometryData per class.

    Args:
        model: the group's (reduced) model.
        geometry_model: its geometry (robot bodies and obstacles) with the collision pairs.
        pairs: the classified pairs (:func:`bpfps.collision.pairs.classify_pairs`).
        margin: safety margin, m: clearances are distances minus this.
    """

    name = "coal"
    #: What a back-end offers beyond the common queries is declared, never probed for: the
    #: kernel's joint tables (None: Pinocchio's kinematics), one compiled extension
    #: (``extend``; ``extends_groups``: of a group's vectors too, placed in the
    #: configuration by the compiled code) and a lazy planner's sampled motion in one call
    #: (``sampled_motion``); None where the back-end has no such call.
    jt: np.ndarray | None = None
    extend = None
    extends_groups = False
    sampled_motion = None
    #: The bodies checked as the capsules that contain them (the kernel's cylinders).
    stand_ins: tuple[str, ...] = ()

    def __init__(
        self, model: pin.Model, geometry_model: pin.GeometryModel, pairs: PairSet, margin: float
    ) -> None:
        self.model = model
        self.geometry_model = geometry_model
        self.pairs = pairs
        self.margin = margin
        self.data = model.createData()
        self._coal_data: tuple[pin.GeometryData, ...] | None = None
        self._has_external = bool((~pairs.internal).any())
        self._has_internal = bool(pairs.internal.any())
        self.external_reach = pairs.external_reach
        self.internal_reach = pairs.internal_reach
        self.cap = pairs.culled_clearance_m
        self._classes(pairs)

    def prepare(self) -> tuple[pin.GeometryData, ...]:
        """Coal's work sets (every pair, the external ones, the internal ones, the collision
        call's with the margin), built on first use: the kernel and bounded back-ends
        answer planning queries without them, and a scene of many pairs would pay for
        them at every new checker (Baxter's meshes: 679 pairs, four sets, ≈ 25 ms)."""
        if self._coal_data is None:
            gm, pairs = self.geometry_model, self.pairs
            every, external, internal, collide = (gm.createData() for _ in range(4))
            for gd in (every, external, internal, collide):
                gd.deactivateAllCollisionPairs()
            indices = pairs.indices.tolist()
            for k, inner in zip(indices, pairs.internal.tolist(), strict=True):
                every.activateCollisionPair(k)
                collide.activateCollisionPair(k)
                collide.collisionRequests[k].security_margin = self.margin
                (internal if inner else external).activateCollisionPair(k)
            for gd in (every, external, internal, collide):
                _history_free(gd, indices)
            self._coal_data = (every, external, internal, collide)
        return self._coal_data

    @property
    def geometry_data(self) -> pin.GeometryData:
        """Coal's work set with every checked pair active."""
        return self.prepare()[0]

    @property
    def _external(self) -> pin.GeometryData:
        return self.prepare()[1]

    @property
    def _internal(self) -> pin.GeometryData:
        return self.prepare()[2]

    @property
    def _collide(self) -> pin.GeometryData:
        return self.prepare()[3]

    @property
    def _results(self):
        return self.prepare()[0].distanceResults

    def _classes(self, pairs: PairSet) -> None:
        """The march's classes: pairs with the same side and the same reach row share one
        (their rate is the same). Each class gets a ``GeometryData`` with only its pairs
        active (so that a query computes only the classes the march still has open), built
        on the first march: a robot with many classes (Baxter: 193, each a copy of every
        pair's requests) would otherwise pay seconds at set-up for a march it may never run
        (the kernel and bounded back-ends march on their own)."""
        keys: dict[tuple[bool, bytes], int] = {}
        ids = [
            keys.setdefault((bool(internal), row.tobytes()), len(keys))
            for internal, row in zip(pairs.internal, pairs.coef, strict=True)
        ]
        self.n_classes = max(len(keys), 1)
        coef = np.zeros((self.n_classes, pairs.coef.shape[1]))
        self._class_pairs: list[list[int]] = [[] for _ in range(len(keys))]
        for row, (k, c) in enumerate(zip(pairs.indices.tolist(), ids, strict=True)):
            self._class_pairs[c].append(k)
            coef[c] = np.maximum(coef[c], pairs.coef[row])
        self._class_data: list[pin.GeometryData] | None = None
        # no cap from the culled pairs here: they are proven out of range over the whole
        # joint box, so a class answers for its own pairs only (as in the kernel)
        self._class_coef = coef * (1.0 + RATE_INFLATION)

    def _class_geometry(self) -> list[pin.GeometryData]:
        """Each class's ``GeometryData`` (built on first use)."""
        if self._class_data is None:
            self._class_data = []
            for members in self._class_pairs:
                gd = self.geometry_model.createData()
                gd.deactivateAllCollisionPairs()
                for k in members:
                    gd.activateCollisionPair(k)
                _history_free(gd, members)  # the only pairs this class queries
                self._class_data.append(gd)
        return self._class_data

    # ------------------------------------------------------------------ configurations
    def is_collision_free(self, q: np.ndarray) -> bool:
        """True when every active pair is farther apart than the margin (Coal's collision
        call with the margin as its security margin, stopping at the first contact)."""
        if not self.pairs.size:
            return True
        return not pin.computeCollisions(
            self.model, self.data, self.geometry_model, self._collide, q, True
        )

    def class_clearances(self, q: np.ndarray, mask: np.ndarray, out: np.ndarray) -> None:
        """The march's clearance at ``q`` of every class with ``mask`` into ``out``
        (distance minus margin, m)."""
        classes = self._class_geometry()
        if not classes:
            out[:] = self.cap
            return
        model, data, gm = self.model, self.data, self.geometry_model
        pin.forwardKinematics(model, data, q)
        for c in np.flatnonzero(mask).tolist():
            gd = classes[c]
            pin.updateGeometryPlacements(model, data, gm, gd)
            k = pin.computeDistances(gm, gd)
            out[c] = gd.distanceResults[k].min_distance - self.margin

    def external_clearance(self, q: np.ndarray) -> float:
        """Distance minus margin to the nearest external body (culled bound as cap), m."""
        if not self._has_external:
            return self.cap
        k = pin.computeDistances(self.model, self.data, self.geometry_model, self._external, q)
        return min(self._external.distanceResults[k].min_distance - self.margin, self.cap)

    def clearances(self, q: np.ndarray) -> tuple[float, float]:
        """(external, internal) clearance at ``q``, m (inf for an empty class)."""
        external = self.external_clearance(q)  # runs forward kinematics
        if not self._has_external:
            pin.forwardKinematics(self.model, self.data, q)
        return external, self._internal_after_fk()

    def _internal_after_fk(self) -> float:
        if not self._has_internal:
            return math.inf
        pin.updateGeometryPlacements(self.model, self.data, self.geometry_model, self._internal)
        k = pin.computeDistances(self.geometry_model, self._internal)
        return self._internal.distanceResults[k].min_distance - self.margin

    def all_distances(self, q: np.ndarray) -> tuple[int, pin.GeometryData]:
        """Every active pair's distance at ``q``: the closest pair's index and the data."""
        k = pin.computeDistances(self.model, self.data, self.geometry_model, self.geometry_data, q)
        return k, self.geometry_data

    def external_closest(self, q: np.ndarray) -> tuple[int, pin.GeometryData] | None:
        """The closest external pair at ``q`` (index, data), or None without such pairs."""
        if not self._has_external:
            return None
        k = pin.computeDistances(self.model, self.data, self.geometry_model, self._external, q)
        return k, self._external

    # ------------------------------------------------------------------ segments
    def _rates(self, a: np.ndarray, b: np.ndarray) -> np.ndarray:
        """Each class's bound on how fast its distance changes along a → b (m per unit s)."""
        return self._class_coef @ np.abs(b - a)

    def certify(
        self, a: np.ndarray, b: np.ndarray, least: float, max_queries: int, probe_count: int
    ) -> tuple[bool, int]:
        """:func:`bpfps.collision.march.certify` of a → b, one class per reach row."""
        free, used, _ = march.certify(
            _CoalSegment(self, a, b), self.n_classes, least, max_queries, probe_count, 2
        )
        return free, used

    def advance(
        self,
        a: np.ndarray,
        b: np.ndarray,
        least: float,
        max_queries: int,
        probe_count: int,
        max_steps: int,
        min_radius: float,
    ) -> tuple[float, int]:
        """:func:`bpfps.collision.march.advance` along a → b, one class per reach row."""
        return march.advance(
            _CoalSegment(self, a, b),
            self.n_classes,
            least,
            max_queries,
            probe_count,
            max_steps,
            min_radius,
        )

    def min_clearance_batch(self, qs: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Smallest clearance at each configuration and the row (in ``pairs``) of its pair."""
        position = {k: row for row, k in enumerate(self.pairs.indices.tolist())}
        values = np.empty(len(qs))
        which = np.empty(len(qs), dtype=np.int64)
        for n, q in enumerate(qs):
            k = pin.computeDistances(
                self.model, self.data, self.geometry_model, self.geometry_data, q
            )
            values[n] = self._results[k].min_distance - self.margin
            which[n] = position.get(k, -1)
        return values, which


class BoundedCoalBackend(CoalBackend, _KernelTables):
    """Coal's exact answers, most of them found without Coal: the compiled kernel measures
    every pair on *bounding* geometry first (each body that is not a capsule or sphere
    replaced by a capsule or, fixed, a box that contains it, see
    :func:`bpfps.collision.bounds.bounding_geometry`).

    Bounding bodies contain the real ones, so a bounding distance is a lower bound on the
    real distance of separated bodies. A state check is the kernel's when every bounding
    clearance is positive, else Coal's collision call on the other pairs: validity is
    exactly Coal's. A segment is certified by the compiled march of
    :mod:`bpfps.collision.kernel_bounded` (one class per pair, the lever-arm radius of the
    bounding bodies): pairs whose bounding clearance is at least ``exact_below`` keep that
    lower bound (a smaller proven radius, never a wrong one), the others get Coal's distance.
    A refusal (a clearance at or below the march's ``least``) is always on Coal's distance
    or on *inner* bodies (each inside its real body, see
    :func:`bpfps.collision.bounds.inner_geometry`) within the margin: where bounding bodies
    touch, inner ones that touch too prove contact without Coal, and the query or state
    check ends there.

    Args:
        model, geometry_model, pairs, margin: as :class:`CoalBackend`.
        bounds: the bounding geometry model (same objects, same order, kernel shapes).
        inner: (the inner geometry model, which bodies have one), same objects and order;
            None: no inner bodies (Coal decides every contact).
        hulls: per body, points in its joint's frame whose hull contains it, or None
            (:func:`bpfps.collision.bounds.hull_points`): a pair of such a body and a fixed
            box first gets the distance from the box to the points' bounds in the box
            frame, a lower bound that is exact across a face; None: no such bounds.
        exact_below: bounding clearance (m) under which a pair is measured by Coal.

    Raises:
        KernelUnsupported: the bounding geometry or the joints are not the kernel's.
    """

    name = "coal-bounded"

    def __init__(
        self,
        model: pin.Model,
        geometry_model: pin.GeometryModel,
        pairs: PairSet,
        margin: float,
        bounds: pin.GeometryModel,
        inner: tuple[pin.GeometryModel, np.ndarray] | None = None,
        hulls: list[np.ndarray | None] | None = None,
        exact_below: float = EXACT_BELOW_M,
    ) -> None:
        self._tables(model, bounds, pairs, margin, hierarchy=False)  # first: KernelUnsupported
        if not np.array_equal(self.pair_rows, np.arange(pairs.size)):
            # the Coal pairs, hulls and inner bodies below are indexed by the pair set's rows
            raise RuntimeError("the bounded back-end needs its kernel pairs in pair set order")
        if inner is None:
            self.inner = np.zeros_like(self.bd)
            self.inner[:, 2] = -math.inf  # bodies of no extent at distance +inf
        else:
            self.inner = kernel.body_rows(inner[0])
            self.inner[~np.asarray(inner[1], dtype=bool), 2] = -math.inf
        self._placed = np.empty((self.bd.shape[0], kernel.WORLD_COLUMNS))
        present = self.inner[:, 2] > -math.inf
        #: The pairs whose two bodies both have an inner body (the others never prove).
        self._inner_pairs = present[self.geo.pr[:, 0]] & present[self.geo.pr[:, 1]]
        self.hulls = _hull_tables(hulls, geometry_model, pairs.bodies)
        super().__init__(model, geometry_model, pairs, margin)
        self.exact_below = float(exact_below)
        self._index = pairs.indices.astype(np.int64)
        # Coal for the near pairs: distances pair by pair on placements of their own, and
        # collision calls with the pairs of a probe switched on, computed, switched off
        self._near = geometry_model.createData()
        self._near_collide = geometry_model.createData()
        self._near_collide.deactivateAllCollisionPairs()
        near = self._index.tolist()
        for k in near:
            self._near_collide.collisionRequests[k].security_margin = margin
        _history_free(self._near, near)
        _history_free(self._near_collide, near)
        self.token = kernel_bounded.register(self)
        self._warm_up()

    def _warm_up(self) -> None:
        """Compile (or load) the entry points now, never inside a planner's time cap."""
        if _WARM.get("bounded") or not self.pairs.size:
            return
        q = np.zeros(self.model.nq)
        self.is_collision_free(q)
        self.certify(q, q + 0.5, 1e-4, 4, 2)
        self.advance(q, q + 0.5, 1e-4, 4, 2, 2, 0.02)
        self.sampled_motion(q, q + 0.5, np.array([1.0, 0.5]))
        _WARM["bounded"] = True

    def bounding_clearances(self, q: np.ndarray) -> np.ndarray:
        """Every pair's bounding clearance at ``q``, m (a lower bound on its clearance
        where the bodies are apart; a buffer, overwritten by the next call)."""
        return self.kernel_clearances(q)

    def inner_clearances(self, q: np.ndarray) -> np.ndarray:
        """Every pair's clearance at ``q`` on the inner bodies, m: at least its real
        clearance where the bodies are apart, and at most 0 only where they touch (+inf
        for a body without one; a buffer, overwritten by the next call)."""
        self._out[:] = math.inf
        kernel.pair_clearances(
            self.jt,
            self.inner,
            self.geo.pr,
            self.margin,
            writable(q),
            self._inner_pairs,
            self._out,
            self._rot,
            self._pos,
            self._placed,
        )
        return self._out

    def exact_distances(
        self, q: np.ndarray, rows: np.ndarray, stop: float = -math.inf
    ) -> np.ndarray:
        """Coal's distance (m, margin not subtracted) of each pair row in ``rows`` at q, in
        order, up to and including the first whose clearance (distance − margin) is at
        most ``stop``: a prefix of ``rows`` (all of them with the default)."""
        gm, gd = self.geometry_model, self._near
        pin.updateGeometryPlacements(self.model, self.data, gm, gd, q)  # with the kinematics
        limit = stop + self.margin
        out = []
        for k in self._index[rows].tolist():
            dist = pin.computeDistance(gm, gd, k).min_distance
            out.append(dist)
            if dist <= limit:
                break
        return np.array(out)

    def exact_collides(self, q: np.ndarray, rows: np.ndarray) -> bool:
        """Coal's collision call (the margin as security margin) on the pair rows ``rows``."""
        gd = self._near_collide
        ks = self._index[rows].tolist()
        for k in ks:
            gd.activateCollisionPair(k)
        try:
            return bool(
                pin.computeCollisions(self.model, self.data, self.geometry_model, gd, q, True)
            )
        finally:
            for k in ks:
                gd.deactivateCollisionPair(k)

    def is_collision_free(self, q: np.ndarray) -> bool:
        if not self.pairs.size:
            return True
        q = writable(q)
        hit, near = kernel_bounded.state_rows(
            self.jt,
            self.bd,
            self.geo.pr,
            self.margin,
            q,
            self._rot,
            self._pos,
            self._world,
            self._mask,
            self._out,
            self.inner,
            self._placed,
            self.hulls,
        )
        return not hit and (not near.size or not self.exact_collides(q, near))

    def sampled_motion(self, a: np.ndarray, b: np.ndarray, ts: np.ndarray) -> tuple[bool, int]:
        """The state check at ``a + t(b − a)`` for each t of ``ts`` in order, up to the
        first in collision, in one compiled call: (all free, states checked)."""
        if not self.pairs.size:
            return True, 0
        free, used = kernel_bounded.sampled_rows(
            self.jt,
            self.bd,
            self.geo.pr,
            self.margin,
            writable(a),
            writable(b),
            ts,
            np.empty_like(a),
            self._rot,
            self._pos,
            self._world,
            self._mask,
            self._out,
            self.inner,
            self._placed,
            self.hulls,
            self.token,
        )
        return bool(free), int(used)

    def certify(
        self, a: np.ndarray, b: np.ndarray, least: float, max_queries: int, probe_count: int
    ) -> tuple[bool, int]:
        """:func:`bpfps.collision.march.certify` of a → b, compiled on the bounding bodies."""
        if not self.pairs.size:
            return True, 0
        return kernel_bounded.certify_bounded(
            self.geo,
            writable(a),
            writable(b),
            least,
            max_queries,
            probe_count,
            self.token,
            self.exact_below,
            self.inner,
            self.hulls,
        )

    def advance(
        self,
        a: np.ndarray,
        b: np.ndarray,
        least: float,
        max_queries: int,
        probe_count: int,
        max_steps: int,
        min_radius: float,
    ) -> tuple[float, int]:
        """:func:`bpfps.collision.march.advance` along a → b, compiled on the bounding bodies."""
        if not self.pairs.size:
            return 1.0, 0
        return kernel_bounded.advance_bounded(
            self.geo,
            writable(a),
            writable(b),
            least,
            max_queries,
            probe_count,
            max_steps,
            min_radius,
            self.token,
            self.exact_below,
            self.inner,
            self.hulls,
        )


def _hull_tables(
    hulls: list[np.ndarray | None] | None, geometry_model: pin.GeometryModel, bodies: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The compiled tables of the hull bounds: (points (N, 3), each body's row span
    ``[start, end, own]`` (``own`` 1 when the points are the body's own vertices: a convex
    hull, a mesh, a box), each pair's ``face``: 1 when its first body has points and its
    second is a fixed box, 2 the other way round, 0 otherwise)."""
    import coal

    objects = geometry_model.geometryObjects
    n = len(objects)
    hulls = hulls if hulls is not None else [None] * n
    span = np.zeros((n, 3), dtype=np.int64)
    chunks, start = [], 0
    for i, points in enumerate(hulls):
        if points is not None:
            chunks.append(np.asarray(points, dtype=np.float64).reshape(-1, 3))
            own = isinstance(objects[i].geometry, coal.ConvexBase | coal.BVHModelBase | coal.Box)
            span[i] = (start, start + len(chunks[-1]), int(own))
            start += len(chunks[-1])
    points = np.ascontiguousarray(np.concatenate(chunks)) if chunks else np.zeros((0, 3))

    def box(k: int) -> bool:
        return objects[k].parentJoint == 0 and isinstance(objects[k].geometry, coal.Box)

    face = np.zeros(len(bodies), dtype=np.int64)
    for p, (i, k) in enumerate(np.asarray(bodies).reshape(-1, 2).tolist()):
        if hulls[i] is not None and box(k):
            face[p] = 1
        elif hulls[k] is not None and box(i):
            face[p] = 2
    return points, span, face


def _history_free(data: pin.GeometryData, pairs: list[int]) -> None:
    """Coal's GJK starts every query of ``pairs`` from its default guess, not from the last
    query's answer: a distance then depends on the configuration alone (the last answer
    moves it within Coal's tolerance, and planners that share a checker would see each
    other's history)."""
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DeprecationWarning)  # the flag is Coal 3's way
        for k in pairs:
            data.distanceRequests[k].enable_cached_gjk_guess = False
            data.collisionRequests[k].enable_cached_gjk_guess = False


class _CoalSegment:
    """The march's context for a straight motion a → b on the Coal back-end."""

    __slots__ = ("a", "b", "backend", "rates")

    def __init__(self, backend: CoalBackend, a: np.ndarray, b: np.ndarray) -> None:
        self.backend, self.a, self.b = backend, a, b
        self.rates = backend._rates(a, b)

    def query(self, s: float, mask: np.ndarray, d: np.ndarray, r: np.ndarray) -> None:
        self.backend.class_clearances(self.a + s * (self.b - self.a), mask, d)
        rates = self.rates
        with np.errstate(divide="ignore", invalid="ignore"):
            r[mask] = np.where(rates[mask] > 0.0, d[mask] / rates[mask], np.inf)

    def probe(self, s: float) -> bool:
        return not self.backend.is_collision_free(self.a + s * (self.b - self.a))


#: A shortening on whole configurations: no columns to place a path's points in.
_NO_COLUMNS = np.empty(0, dtype=np.int64)
_NO_BASE = np.empty(0)

#: Which compiled entry points this process has already run (see KernelBackend._warm_up).
_WARM: dict[str, bool] = {}


def writable(x: np.ndarray) -> np.ndarray:
    """``x`` as a writable C-contiguous float64 array (a copy only when it is not one).

    numba compiles one version per array type, and read-only or strided arrays are other
    types: passing them through here keeps every call on the version compiled up front.
    """
    if x.flags.writeable and x.flags.c_contiguous and x.dtype == np.float64:
        return x
    return np.array(x, dtype=np.float64, order="C")


class KernelBackend(_KernelTables):
    """The compiled kernel for one group (same interface as :class:`CoalBackend`);
    ``robot_bodies``: how many of the first geometry objects are the robot's (see
    :func:`bpfps.collision.tables.kernel_geometry`).

    Raises:
        KernelUnsupported: the model or geometry holds what the kernel does not cover.
    """

    name = "kernel"
    sampled_motion = None  # its certified extension costs what sampled states would
    extends_groups = True

    def __init__(
        self,
        model: pin.Model,
        geometry_model: pin.GeometryModel,
        pairs: PairSet,
        margin: float,
        robot_bodies: int = 0,
    ) -> None:
        self._tables(model, geometry_model, pairs, margin, True, robot_bodies)
        #: The bodies checked as the capsules that contain them (cylinders).
        self.stand_ins = kernel.capsule_stand_ins(geometry_model)
        self.model = model
        self.geometry_model = geometry_model
        self.pairs = pairs
        self.margin = margin
        self.internal = self.class_internal
        self.cap = pairs.culled_clearance_m
        #: The classes still in a search's box, and its geometry, by its moving columns.
        self._search_geos: dict[bytes, tuple[np.ndarray, kernel.KernelGeometry | None]] = {}
        self._external_rows = np.flatnonzero(~self.internal)
        self._warm_up()

    def _warm_up(self) -> None:
        """Run every entry point once on throwaway input, so that numba compiles (or loads
        from its cache) here, when the checker is made, and never inside a planner's time
        cap. A fresh install compiles once (about 10-20 s); later processes load the cache."""
        if _WARM.get("kernel"):
            return
        q = np.zeros(self.model.nq)
        b = q + 0.5
        self.is_collision_free(q)
        self.clearances(q)
        self.certify(q, b, 1e-4, 4, 2)
        self.advance(q, b, 1e-4, 4, 2, 2, 0.02)
        self.extend(q, b, 0.5, True, 1e-4, 4, 0.2, 2, 0.02)
        self.extend(q, b, 0.5, True, 1e-4, 4, 0.2, 2, 0.02, np.arange(q.size), q)
        path = np.stack([q, b])
        self.min_clearance_batch(path)
        kernel.batch_frames(self.jt, path, 0, np.eye(3), np.zeros(3))
        kernel.path_frames_length(
            self.jt, path, np.zeros(1, dtype=np.int64), np.eye(3)[None], np.zeros((1, 3)), 0.5
        )
        zigzag = np.stack([q, b, q, b])
        self.shorten(
            zigzag, np.full((2, 4), 0.5), 1, 1, np.full((2, 6), 0.5), 1e-4, 4, 0.2, math.inf
        )
        kernel_grow.warm_up(self.geo, self.model.nq)
        _WARM["kernel"] = True

    def is_collision_free(self, q: np.ndarray) -> bool:
        return kernel.is_free_at(*self.geo, writable(q))

    def external_clearance(self, q: np.ndarray) -> float:
        out = self.kernel_clearances(q)
        if not self._external_rows.size:
            return self.cap
        return min(float(out[self._external_rows].min()), self.cap)

    def clearances(self, q: np.ndarray) -> tuple[float, float]:
        out = self.kernel_clearances(q)
        external = float(out[~self.internal].min()) if self._external_rows.size else math.inf
        internal = float(out[self.internal].min()) if self.internal.any() else math.inf
        return min(external, self.cap), internal

    def certify(
        self, a: np.ndarray, b: np.ndarray, least: float, max_queries: int, probe_count: int
    ) -> tuple[bool, int]:
        s, used, _, _ = self._motion(
            a, b, kernel.CERTIFY, math.inf, least, max_queries, probe_count
        )
        return s == 1.0, used

    def advance(
        self,
        a: np.ndarray,
        b: np.ndarray,
        least: float,
        max_queries: int,
        probe_count: int,
        max_steps: int,
        min_radius: float,
    ) -> tuple[float, int]:
        s, used, _, _ = self._motion(
            a,
            b,
            kernel.ADVANCE,
            math.inf,
            least,
            max_queries,
            probe_count,
            0.0,
            max_steps,
            min_radius,
        )
        return s, used

    def extend(
        self,
        near: np.ndarray,
        toward: np.ndarray,
        length: float,
        certified: bool,
        least: float,
        max_queries: int,
        probe_resolution: float,
        max_steps: int,
        min_radius: float,
        columns: np.ndarray | None = None,
        base: np.ndarray | None = None,
    ) -> tuple[float, int, np.ndarray, bool]:
        """:func:`bpfps.collision.kernel.extend_segment`: steer and certify in one call
        (``near`` and ``toward`` a group's ``columns`` of the configuration, its other
        values ``base``'s, and the target returned in the group's coordinates; None: whole
        configurations)."""
        kind = kernel.EXTEND_ADVANCING if certified else kernel.EXTEND
        return self._motion(
            near,
            toward,
            kind,
            length,
            least,
            max_queries,
            0,
            probe_resolution,
            max_steps,
            min_radius,
            columns,
            base,
        )

    def _motion(
        self,
        a: np.ndarray,
        b: np.ndarray,
        kind: int,
        length: float,
        least: float,
        max_queries: int,
        probe_count: int,
        probe_resolution: float = 0.0,
        max_steps: int = 0,
        min_radius: float = 0.0,
        columns: np.ndarray | None = None,
        base: np.ndarray | None = None,
    ) -> tuple[float, int, np.ndarray, bool]:
        """:func:`bpfps.collision.kernel.motion_from`, every argument of the type its one
        compiled version takes."""
        if columns is None or base is None:
            columns, base = _NO_COLUMNS, _NO_BASE
        return kernel.motion_from(
            *self.geo,
            writable(a),
            writable(b),
            kind,
            float(length),
            float(least),
            int(max_queries),
            int(probe_count),
            float(probe_resolution),
            int(max_steps),
            float(min_radius),
            columns,
            base,
        )

    def shorten(
        self,
        path: np.ndarray,
        draws: np.ndarray,
        patience: int,
        corner_rounds: int,
        partial: np.ndarray,
        least: float,
        max_queries: int,
        probe_resolution: float,
        deadline: float,
        columns: np.ndarray | None = None,
        base: np.ndarray | None = None,
    ) -> tuple[np.ndarray, int]:
        """:func:`bpfps.collision.kernel_shorten.shorten`: the shortening stages compiled
        (``path`` in a group's coordinates: its ``columns`` of the configuration, the other
        joints at ``base``'s values; None: whole configurations)."""
        if columns is None or base is None:
            columns, base = _NO_COLUMNS, _NO_BASE
        return kernel_shorten.shorten(
            self.geo,
            writable(path),
            writable(draws),
            int(patience),
            int(corner_rounds),
            writable(partial),
            float(least),
            int(max_queries),
            float(probe_resolution),
            float(deadline),
            np.ascontiguousarray(columns, dtype=np.int64),
            writable(base),
        )

    def grow(
        self,
        certificate: tuple,
        columns: np.ndarray | None,
        base: np.ndarray | None,
        search,
        gen: np.random.Generator,
        start: np.ndarray,
        goals: np.ndarray,
        lower: np.ndarray,
        upper: np.ndarray,
        capacity: int,
    ) -> tuple:
        """:func:`bpfps.collision.kernel_grow.grow`: BPFPS-RRT's two-tree search in one
        compiled call (``certificate``: a motion validator's (fixed_valid, least,
        max_queries, probe_resolution, max_steps, min_radius); ``search`` a
        :class:`bpfps.planner.core.Search`; ``columns``, ``base`` as in :meth:`extend`)."""
        if columns is None or base is None:
            columns, base = _NO_COLUMNS, _NO_BASE
        fixed_valid, least, max_queries, probe_resolution, max_steps, min_radius = certificate
        geo = self.search_geometry(start, goals, lower, upper, columns, base, least)
        cert = kernel_grow.Certificate(
            bool(fixed_valid),
            float(least),
            int(max_queries),
            float(probe_resolution),
            int(max_steps),
            float(min_radius),
            np.ascontiguousarray(columns, dtype=np.int64),
            writable(base),
        )
        start, goals = writable(start), writable(np.atleast_2d(goals))
        lower, upper = writable(lower), writable(upper)
        with gen.bit_generator.lock:  # the draws go on in ``gen`` as its own methods'
            return kernel_grow.grow(
                geo,
                cert,
                search,
                kernel_grow.bit_generator(gen),
                start,
                goals,
                lower,
                upper,
                int(capacity),
            )

    def search_geometry(
        self,
        start: np.ndarray,
        goals: np.ndarray,
        lower: np.ndarray,
        upper: np.ndarray,
        columns: np.ndarray,
        base: np.ndarray,
        least: float,
    ) -> kernel.KernelGeometry:
        """The geometry a search in the box ``lower``-``upper`` needs: without the classes
        that cannot move in it, when that is the same answer.

        A coordinate whose bounds are equal never moves in a search: every state it makes
        is a sample of the box, a node, or a point between two of them, and each of those
        keeps the coordinate's value exactly (``a + s·0 = a``). A staged arm's search pins
        the other arm so (:func:`bpfps.planner.staged.pinned_space`), and a group's own
        checker holds the joints outside it at ``base``. A class none of whose bodies moves
        with a free coordinate then has one clearance at every state of the search, the
        start's: when that is above ``least`` (and a number), no query of the search can
        refuse on it and no proof needs it, and the search runs on the other classes
        alone, with the same decisions and queries (``tests/test_grow.py``). Otherwise,
        or when the start or a goal is not on the pinned values, the whole geometry.
        """
        geo = self.geo
        pinned = lower == upper
        if pinned.any():
            value = lower[pinned]
            if not (start[pinned] == value).all():
                return geo
            if not (np.atleast_2d(goals)[:, pinned] == value).all():
                return geo
        elif columns.size == 0:  # the whole configuration moves
            return geo
        if not least < kernel.COARSE_M:  # (a coarse bound is then no longer above it)
            return geo
        moving = np.flatnonzero(~pinned)
        if columns.size:
            moving = columns[moving]
        key = moving.tobytes()
        cached = self._search_geos.get(key)
        if cached is None:
            moves = (geo.reach[:, moving] > 0.0).any(axis=1)
            still = ~(moves[geo.cls[:, 0]] | moves[geo.cls[:, 1]])
            keep = np.flatnonzero(~still)
            reduced = geo._replace(
                cls=np.ascontiguousarray(geo.cls[keep]),
                bound=np.ascontiguousarray(geo.bound[keep]),
                coef=np.ascontiguousarray(geo.coef[keep]),
                owner=np.ascontiguousarray(geo.owner[keep]),
            )
            cached = self._search_geos[key] = (still, reduced if keep.size < still.size else None)
        still, reduced = cached
        if reduced is None:
            return geo
        q = start
        if columns.size:
            q = np.array(base, dtype=np.float64)
            q[columns] = start
        clearance = self.kernel_clearances(q)[still]
        if not (clearance > max(least, 0.0)).all():  # near contact, or not a number
            return geo
        return reduced

    def min_clearance_batch(self, qs: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Smallest clearance at each configuration and the row (in ``pairs``) of its pair."""
        values, which = kernel.batch_min_clearance(self.geo, np.ascontiguousarray(qs))
        if not self.pair_rows.size:  # nothing to check: every clearance is infinite
            return values, np.full(which.shape, -1, dtype=np.int64)
        return values, np.where(which >= 0, self.pair_rows[np.maximum(which, 0)], -1)
