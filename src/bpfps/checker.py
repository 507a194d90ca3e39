"""What a planner sees of one joint group: OMPL's SpaceInformation for a scene.

A :class:`GroupChecker` locks the joints outside its group in a reduced Pinocchio model,
classifies the scene's pairs once (:func:`bpfps.collision.pairs.classify_pairs`), picks a
geometry back-end (the compiled kernel where it covers the geometry, Coal otherwise) and
holds three small validators on it (:mod:`bpfps.collision.validators`):

* ``checker.state`` -- state validity and clearance;
* ``checker.motion`` -- certified motions: ``check_motion`` and ``advance``;
* ``checker.discrete(resolution)`` -- a sampled motion validator, on request.

The checker implements the planners' ``ValidityChecker`` protocol by handing those
validators' methods straight to the planner (no wrapper in the hot path), and adds the
validated, slower API for people: ``closest`` (witness points, Coal), ``pair_distances``,
``certify_segment``, ``sample_segment``, ``clearances``. It never caches answers across
calls, so the same query sequence always costs the same number of queries.
"""

from __future__ import annotations

import math
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from typing import Literal, Protocol

import coal
import numpy as np
import pinocchio as pin

from bpfps.collision.backends import BoundedCoalBackend, CoalBackend, KernelBackend
from bpfps.collision.bounds import (
    bounding_geometry,
    hull_points,
    inner_geometry,
    robot_bounding_geometry,
)
from bpfps.collision.kernel import KernelUnsupported
from bpfps.collision.pairs import PairSet, classify_pairs, range_cull_cached
from bpfps.collision.validators import (
    CertifiedMotionValidator,
    Count,
    DiscreteMotionValidator,
    QueryCounter,
    StateValidator,
    counting,
    interpolate_at,
    range_check,
)
from bpfps.errors import OptionError, StaleCheckerError, as_configuration
from bpfps.model import JointGroup, RobotModel
from bpfps.planner.core import Capabilities


class SceneView(Protocol):
    """What a checker needs of its scene (:class:`bpfps.scene.Scene` is one): the robot,
    the geometry with its pairs and the margin. A protocol, so that ``checker`` does not
    import ``scene`` (the scene makes checkers)."""

    robot: RobotModel
    geometry_model: pin.GeometryModel
    pair_bodies: np.ndarray  # (P, 2): the geometry's pairs, in its order
    safety_margin_m: float
    body_identities: dict  # the objects fixed to the robot, by what they are (caches)


Backend = Literal["auto", "kernel", "bounded", "coal"]
"""Which geometry back-end a checker uses: ``"auto"`` is the kernel where it covers the
scene (capsules, spheres, boxes, cylinders as capsules; revolute/prismatic joints), else
``"bounded"`` (Coal's exact answers, with the kernel's distances between bounding capsules
and boxes as lower bounds that spare most Coal calls), else ``"coal"`` (Coal alone)."""


@dataclass(frozen=True)
class Closest:
    """The closest checked pair of a configuration.

    Attributes:
        distance_m: distance between the two bodies (negative: penetration depth), m.
        clearance_m: ``distance_m`` minus the safety margin, m.
        pair: names of the two bodies (robot body first).
        point_a, point_b: witness points on each body, world frame, m.
        normal: unit separating direction from the first body to the second (Coal's).
        geometry: the two bodies' indices in the checker's geometry model.
    """

    distance_m: float
    clearance_m: float
    pair: tuple[str, str]
    point_a: np.ndarray
    point_b: np.ndarray
    normal: np.ndarray
    geometry: tuple[int, int]


@dataclass(frozen=True)
class SegmentCheck:
    """Outcome of a segment check: ``free`` and the number of geometry ``queries`` used."""

    free: bool
    queries: int

    def __bool__(self) -> bool:
        return self.free


#: Spacing of the sampled states of a lazy planner's motions on mesh robots (rad), chosen
#: by the sweep in docs/planners.md (0.2 and 0.4 rad on the Panda, UR5 and Baxter).
LAZY_RESOLUTION_RAD = 0.4


class GroupChecker:
    """Validity, clearance and segment queries for one joint group (see the module doc).

    Args:
        scene: the scene (robot, obstacles, margin).
        group: the joint group to move.
        fixed: full configuration giving the joints outside the group, rad.
        backend: ``"auto"`` (default), ``"kernel"``, ``"bounded"`` or ``"coal"``.
        ignore: joint groups whose bodies are left out of every pair (e.g. the slave, when
            the main arm is planned "among the static obstacles" only, as in the paper's
            prioritised planning).

    Raises:
        OptionError: unknown ``backend``, or ``"kernel"`` / ``"bounded"`` for a scene they
            do not cover.
    """

    def __init__(
        self,
        scene: SceneView,
        group: JointGroup,
        fixed: np.ndarray,
        backend: Backend = "auto",
        ignore: tuple[str, ...] = (),
    ) -> None:
        if backend not in ("auto", "kernel", "bounded", "coal"):
            raise OptionError("backend", backend, "'auto', 'kernel', 'bounded' or 'coal'")
        self.scene = scene
        self.group = group
        #: The full configuration holding the joints outside the group, rad.
        self.fixed = np.array(fixed, dtype=np.float64)
        self.margin = scene.safety_margin_m
        robot = scene.robot
        others = [j for j in range(1, robot.model.njoints) if j not in group.joint_ids]
        if others:
            self.model, self.geometry_model = pin.buildReducedModel(
                robot.model, scene.geometry_model, others, fixed
            )
        else:
            self.model, self.geometry_model = robot.model, scene.geometry_model
        self._joint_ids = tuple(self.model.getJointId(name) for name in group.joints)
        self._idx = np.array([self.model.joints[j].idx_q for j in self._joint_ids], dtype=np.intp)
        self._direct = bool(np.array_equal(self._idx, np.arange(self.model.nq)))
        self._shape = (group.size,)
        self._q = np.zeros(self.model.nq)
        self._q[self._idx] = fixed[group.q_indices]
        self.names = [g.name for g in self.geometry_model.geometryObjects]
        #: The classified pairs (frozen): active, fixed, culled, per-pair rate coefficients.
        classified = classify_pairs(self.model, self.geometry_model, self.margin, scene.pair_bodies)
        self.ignored = _bodies_of(scene, ignore)
        if self.ignored:
            keep = np.array(
                [a not in self.ignored and b not in self.ignored for a, b in classified.names],
                dtype=bool,
            )
            fixed_pairs = tuple(
                k
                for k in classified.fixed
                if self.names[self.geometry_model.collisionPairs[k].first] not in self.ignored
                and self.names[self.geometry_model.collisionPairs[k].second] not in self.ignored
            )
            classified = PairSet(**{**classified.subset(keep).__dict__, "fixed": fixed_pairs})
        self.pairs: PairSet = self._range_culled(classified, fixed)
        #: The clearance (m) of the pairs the group cannot move, and the nearest such pair
        #: (None when there is none): in contact, no configuration of the group is valid.
        self.fixed_clearance_m, self.fixed_pair = self._fixed_clearance()
        self.fixed_valid = self.fixed_clearance_m > 0.0
        self._coal: CoalBackend | _StaleBackend | None = None  # built on first use
        self.backend = self._backend(backend)
        self.counter = QueryCounter()
        self.state = StateValidator(
            range_check(group.lower, group.upper),
            self.backend,
            self.counter,
            self.fixed_valid,
            self.fixed_clearance_m,
        )
        self.motion = CertifiedMotionValidator(self.backend, self.counter, self.fixed_valid)
        if self._direct:  # planners call the validators' own bound methods (the public
            # queries stay methods: they validate what is not a float vector, at no
            # measurable cost)
            self.advance = self.motion.advance
            self.extend = self.motion.extend
        compiled = hasattr(self.backend, "shorten") and self.fixed_valid
        #: What planners may use beyond the protocol: the compiled extension, the compiled
        #: shortening stages (the kernel; a group that is not the whole model too, its
        #: path placed in whole configurations by the compiled code), batched states, the
        #: lazy resolution.
        self.capabilities = Capabilities(
            extend=self.extend,
            shorten_path=(self.motion.shorten if self._direct else self._shorten_group)
            if compiled
            else None,
            check_states=self.check_states,
            lazy_resolution=self.lazy_resolution,
            grow=self._grow
            if hasattr(self.backend, "grow")
            and self.fixed_valid
            and (self._direct or self.backend.extends_groups)
            else None,
        )

    # ------------------------------------------------------------------ set-up
    def _backend(self, backend: Backend):
        """The hot path's back-end: the kernel, else bounded Coal, else Coal (``"auto"``)."""
        if backend == "coal":
            return self._coal_hot()
        if backend in ("auto", "kernel"):
            try:
                return KernelBackend(
                    self.model,
                    self.geometry_model,
                    self.pairs,
                    self.margin,
                    self.scene.robot.collision_model.ngeoms,
                )
            except KernelUnsupported as exc:
                if backend == "kernel":
                    raise OptionError(
                        "backend", backend, f"the kernel does not cover {exc}"
                    ) from None
        try:
            robot = self.scene.robot  # its own bodies fitted once per robot
            bounds = bounding_geometry(
                self.geometry_model,
                robot_bounding_geometry(robot.checker_cache, robot.collision_model),
            )
            inner = inner_geometry(self.geometry_model)
            hulls = hull_points(self.geometry_model)
            return BoundedCoalBackend(
                self.model, self.geometry_model, self.pairs, self.margin, bounds, inner, hulls
            )
        except (KernelUnsupported, OptionError) as exc:
            if backend == "bounded":
                raise OptionError(
                    "backend", backend, f"the kernel cannot bound this scene: {exc}"
                ) from None
        return self._coal_hot()

    def _coal_hot(self) -> CoalBackend:
        """Coal as the hot path's back-end, its work sets built now (set-up, not planning)."""
        self.coal.prepare()
        return self.coal

    def _range_culled(self, classified: PairSet, fixed: np.ndarray) -> PairSet:
        """The range-culled self pairs, computed once per robot, group, ranges, other joints
        and margin (:func:`~bpfps.collision.pairs.range_cull_cached`): a new scene of the
        same robot reuses the list."""
        robot = self.scene.robot
        model = robot.model
        # the internal pairs' bodies are moved by the group's joints and their ancestors
        # only (not by another arm): the ancestors' values are what the list depends on
        ancestors = {a for j in self.group.joint_ids for a in model.supports[j] if a > 0}
        ancestors -= set(self.group.joint_ids)
        above = np.array(
            sorted(model.joints[a].idx_q for a in ancestors if model.joints[a].nq == 1),
            dtype=np.int64,
        )
        if any(model.joints[a].nq != 1 for a in ancestors):
            above = np.setdiff1d(np.arange(model.nq), self.group.q_indices)
        key = (
            "range_cull",
            self.group.joints,
            self.group.lower.tobytes(),
            self.group.upper.tobytes(),
            np.asarray(fixed, dtype=np.float64)[above].tobytes(),
            self.margin,
        )
        return range_cull_cached(
            robot.checker_cache,
            key,
            self.model,
            self.geometry_model,
            classified,
            self.margin,
            self.scene.body_identities,  # an object in hand is a robot body of this scene
            robot.signature,  # kept on disk too (bpfps.store)
        )

    def _fixed_clearance(self) -> tuple[float, tuple[str, str] | None]:
        """Clearance of the pairs the group cannot move (evaluated once), m, and the pair."""
        if not self.pairs.fixed:
            return math.inf, None
        objects, pairs = self.geometry_model.geometryObjects, self.geometry_model.collisionPairs
        least = math.inf
        nearest = None
        for k in self.pairs.fixed:  # both bodies on the universe: placed where they stand
            a, b = objects[pairs[k].first], objects[pairs[k].second]
            dist = coal.distance(
                a.geometry,
                coal.Transform3s(a.placement.rotation, a.placement.translation),
                b.geometry,
                coal.Transform3s(b.placement.rotation, b.placement.translation),
                coal.DistanceRequest(),
                coal.DistanceResult(),
            )
            if not dist >= least:  # smaller, or not a number (it stays: fails closed)
                least = dist
                nearest = (a.name, b.name)
                if dist != dist:
                    break
        return float(least - self.margin), nearest

    @property
    def coal(self) -> CoalBackend:
        """Coal, always there: the reference, and witness points for people and the field
        (built on first use: a plan on the kernel never needs it)."""
        if self._coal is None:
            self._coal = CoalBackend(self.model, self.geometry_model, self.pairs, self.margin)
        return self._coal  # type: ignore[return-value]

    def _mark_stale(self) -> None:
        """Called by the scene when it changes: every later query raises."""
        stale = _StaleBackend(self.group.name)
        for validator in (self.state, self.motion):
            validator.backend = stale
            validator.fixed_valid = True  # reach the back-end, which raises
        self.state.in_range = stale.in_range
        self._coal = stale

    @property
    def backend_name(self) -> str:
        """``"kernel"`` or ``"coal"``: the back-end of the hot path."""
        return self.backend.name

    @property
    def stand_ins(self) -> tuple[str, ...]:
        """The bodies the hot path checks as the capsules that contain them (the kernel's
        cylinders: conservative, a state free for the capsule is free for the cylinder;
        :meth:`closest` and the independent re-check measure the cylinders themselves)."""
        return self.backend.stand_ins

    @property
    def lazy_resolution(self) -> float | None:
        """The lazy resolution (rad) planners take with ``lazy_resolution="auto"``:
        :data:`LAZY_RESOLUTION_RAD` on Coal and bounded Coal, where a certified motion costs
        many state checks (meshes, hulls); None on the kernel, whose certified extension is
        one compiled call that costs about what the sampled states would."""
        return None if self.backend.name == "kernel" else LAZY_RESOLUTION_RAD

    @property
    def queries(self) -> int:
        """Geometry queries made so far by this checker."""
        return self.counter.queries

    @contextmanager
    def counting(self) -> Iterator[Count]:
        """Count the queries made inside a ``with`` block.

        Example::

            with checker.counting() as count:
                checker.check_motion(a, b)
            count.queries
        """
        with counting(self.counter) as count:
            yield count

    # ------------------------------------------------------------------ fast queries
    def full(self, q: np.ndarray) -> np.ndarray:
        """The checker model's configuration for group vector ``q`` (may be a shared buffer)."""
        if self._direct:
            return q
        self._q[self._idx] = q
        return self._q

    def full_batch(self, states: np.ndarray) -> np.ndarray:
        """The checker model's configurations (n, model nq) for group states (n, size)."""
        states = np.asarray(states, dtype=np.float64)
        if self._direct:
            return np.ascontiguousarray(states)
        full = np.repeat(self._q[None], len(states), axis=0)
        full[:, self._idx] = states
        return full

    def _vector(self, q: object) -> np.ndarray:
        """``q`` itself when it is a float vector of the group's size (the planners' fast
        path; NaN there is simply not valid), else validated (a list, a wrong length or
        NaN in a list raise the project's errors)."""
        if type(q) is np.ndarray and q.shape == self._shape and q.dtype == np.float64:
            return q
        return self._check(q, "configuration")

    def is_valid(self, q: np.ndarray) -> bool:
        """True when ``q`` (group vector, rad) is in range and no checked pair is too close.

        Raises:
            ConfigurationShapeError: ``q`` is not a vector of the group's size.
            NonFiniteConfigurationError: ``q`` is not an array and holds NaN or inf (an
                array holding them is not valid).
        """
        q = self._vector(q)
        return self.state.in_range(q) and self.state.is_collision_free(self.full(q))

    def is_collision_free(self, q: np.ndarray) -> bool:
        """True when no checked pair is within the margin (joint ranges not checked)."""
        return self.state.is_collision_free(self.full(self._vector(q)))

    def clearance(self, q: np.ndarray) -> float:
        """Distance minus margin to the nearest obstacle or other-arm body, m.

        This is the clearance the potential field and VT-RRT use: pairs within one arm are
        checked for validity but left out here (the PUMA's upper arm and forearm are never
        more than 0.051 m apart, which would pin every step at its minimum).
        """
        return self.state.clearance(self.full(self._vector(q)))

    def check_motion(self, a: np.ndarray, b: np.ndarray) -> bool:
        """Certified check of the straight motion ``a → b``."""
        a, b = self._vector(a), self._vector(b)
        return self.motion.check_motion(self.full(a).copy(), self.full(b))

    def check_states(self, a: np.ndarray, b: np.ndarray, ts: np.ndarray) -> bool:
        """True when every state ``a + t(b − a)`` for t in ``ts`` is valid, checked in that
        order up to the first that is not (a lazy planner's sampled motion; not a proof of
        the motion). One compiled call on bounded Coal; ``a`` and ``b`` in range make every
        state between them in range."""
        if not (self.state.in_range(a) and self.state.in_range(b)):
            return False
        states = self.backend.sampled_motion
        if states is None or not self.state.fixed_valid:
            return all(self.is_valid(a + (b - a) * t) for t in ts)
        free, used = states(self.full(a).copy(), self.full(b).copy(), ts)
        self.counter.queries += used
        return free

    def _shorten_group(self, path, draws, patience, corner_rounds, deadline, partial=None):
        """:meth:`CertifiedMotionValidator.shorten` of a path in this group's coordinates
        (the group is not the whole model: the other joints stay at their fixed values)."""
        return self.motion.shorten(
            path, draws, patience, corner_rounds, deadline, partial, self._idx, self._q.copy()
        )

    def _grow(self, start, goals, lower, upper, gen, search, capacity):
        """:meth:`CertifiedMotionValidator.grow` in this group's coordinates (the compiled
        code places them in the configuration where the group is not the whole model)."""
        if self._direct:
            return self.motion.grow(start, goals, lower, upper, gen, search, capacity)
        return self.motion.grow(
            start, goals, lower, upper, gen, search, capacity, self._idx, self._q
        )

    def advance(self, a: np.ndarray, b: np.ndarray, forward: bool = True) -> float:
        """How far along ``a → b`` (fraction) the motion is proven free; see the validator."""
        return self.motion.advance(self.full(a).copy(), self.full(b), forward)

    def extend(
        self, near: np.ndarray, toward: np.ndarray, length: float, forward: bool, certified: bool
    ) -> tuple[np.ndarray | None, bool]:
        """One planner extension (see :meth:`CertifiedMotionValidator.extend`)."""
        if self._direct:
            return self.motion.extend(near, toward, length, forward, certified)
        if self.backend.extends_groups:  # the compiled code places the group's vectors
            return self.motion.extend(near, toward, length, forward, certified, self._idx, self._q)
        new, reached = self.motion.extend(
            self.full(near).copy(), self.full(toward).copy(), length, forward, certified
        )
        return (None if new is None else new[self._idx].copy()), reached

    def clearances(self, q: np.ndarray) -> tuple[float, float]:
        """(external, internal) clearance at group configuration ``q``, m."""
        return self.state.clearances(self.full(self._vector(q)))

    def discrete(self, resolution: float) -> DiscreteMotionValidator:
        """A sampled motion validator on this checker's state validity (resolution in rad)."""
        return DiscreteMotionValidator(self.state, resolution)

    # ------------------------------------------------------------------ validated API
    def _check(self, q: object, what: str) -> np.ndarray:
        if isinstance(self._coal, _StaleBackend):
            raise StaleCheckerError(self.group.name)
        return as_configuration(q, self.group.size, f"{what} of group {self.group.name!r}")

    def closest(self, q: object) -> Closest:
        """The closest checked pair at ``q``, with witness points (Coal).

        Raises:
            ConfigurationShapeError, NonFiniteConfigurationError: bad ``q``.
        """
        q = self.full(self._check(q, "configuration"))
        self.counter.queries += 1
        k, gd = self.coal.all_distances(q)
        return self._closest(k, gd)

    def external_closest(self, q: np.ndarray) -> Closest | None:
        """The closest obstacle / other-arm pair at group vector ``q`` (Coal), or None."""
        if isinstance(self._coal, _StaleBackend):
            raise StaleCheckerError(self.group.name)
        self.counter.queries += 1
        found = self.coal.external_closest(self.full(q))
        return None if found is None else self._closest(*found)

    def _closest(self, k: int, gd: pin.GeometryData) -> Closest:
        result = gd.distanceResults[k]
        pair = self.geometry_model.collisionPairs[k]
        return Closest(
            distance_m=float(result.min_distance),
            clearance_m=float(result.min_distance - self.margin),
            pair=(self.names[pair.first], self.names[pair.second]),
            point_a=np.array(result.getNearestPoint1()),
            point_b=np.array(result.getNearestPoint2()),
            normal=np.array(result.normal),
            geometry=(int(pair.first), int(pair.second)),
        )

    def pair_distances(self, q: object) -> dict[tuple[str, str], float]:
        """Distance (m, negative: penetration) of every active pair at ``q`` (Coal).

        A diagnostic (it reads every result back into Python): planners use ``clearance``.

        Raises:
            ConfigurationShapeError, NonFiniteConfigurationError: bad ``q``.
        """
        q = self.full(self._check(q, "configuration"))
        self.counter.queries += 1
        _, gd = self.coal.all_distances(q)
        return {
            name: float(gd.distanceResults[k].min_distance)
            for name, k in zip(self.pairs.names, self.pairs.indices.tolist(), strict=True)
        }

    def certify_segment(self, a: object, b: object) -> SegmentCheck:
        """Certified check of ``a → b``: free only when proven free (with queries used).

        Raises:
            ConfigurationShapeError, NonFiniteConfigurationError, JointLimitError: bad ends.
        """
        self._check(a, "segment start")
        a = self.group.check(a, "segment start")
        b = self.group.check(b, "segment end")
        free, used = self.motion.check(self.full(a).copy(), self.full(b).copy())
        return SegmentCheck(free, used)

    def sample_segment(self, a: object, b: object, resolution: float) -> SegmentCheck:
        """Sampled check of ``a → b``: configurations at most ``resolution`` rad apart.

        Raises:
            OptionError: ``resolution`` not a finite number > 0.
            ConfigurationShapeError, NonFiniteConfigurationError, JointLimitError: bad ends.
        """
        self._check(a, "segment start")
        if not (isinstance(resolution, int | float) and math.isfinite(resolution)):
            raise OptionError("resolution", resolution, "a finite step > 0 rad")
        if resolution <= 0:
            raise OptionError("resolution", resolution, "a finite step > 0 rad")
        a = self.group.check(a, "segment start")
        b = self.group.check(b, "segment end")
        start = self.counter.queries
        for q in interpolate_at(a, b, resolution):
            if not self.is_collision_free(q):
                return SegmentCheck(False, self.counter.queries - start)
        return SegmentCheck(True, self.counter.queries - start)

    def is_valid_checked(self, q: object) -> bool:
        """``is_valid`` with input validation (shape and finiteness raise; range → False)."""
        return self.is_valid(self._check(q, "configuration"))

    # ------------------------------------------------------------------ descriptive
    @property
    def active_pairs(self) -> list[tuple[str, str]]:
        """Names of the pairs checked at every query."""
        return list(self.pairs.names)

    @property
    def culled_pairs(self) -> list[tuple[str, str]]:
        """Pairs left out because their bodies can never come close."""
        return list(self.pairs.culled)

    @property
    def reach(self) -> np.ndarray:
        """Per group joint: metres any external pair's distance changes per radian (bound)."""
        return self.pairs.external_reach[self._idx]

    @property
    def internal_reach(self) -> np.ndarray:
        """The same bound for pairs within one chain (zero for joints above both bodies)."""
        return self.pairs.internal_reach[self._idx]


def _bodies_of(scene: SceneView, groups: tuple[str, ...]) -> frozenset[str]:
    """Names of the robot bodies (objects in hand too) moved by any joint of the groups."""
    robot = scene.robot
    joints = {j for name in groups for j in robot.group(name).joint_ids}
    return frozenset(
        g.name
        for g in scene.geometry_model.geometryObjects
        if joints & set(robot.model.supports[g.parentJoint])
    )


class _StaleBackend:
    """Stands in for the back-end of a checker whose scene changed: every call raises."""

    name = "stale"

    def __init__(self, group: str) -> None:
        self.group = group

    def __getattr__(self, name: str):
        raise StaleCheckerError(self.group)

    def in_range(self, q: np.ndarray) -> bool:
        raise StaleCheckerError(self.group)
