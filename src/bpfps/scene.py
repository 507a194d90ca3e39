"""The collision scene: a robot, named obstacles, the checked pairs and a safety margin.

Coal does the geometry through Pinocchio's ``GeometryModel``/``GeometryData``. A scene
hands out :class:`GroupChecker` objects, one per joint group (``main``, ``slave``, ``both``),
that own their Pinocchio ``Data`` and ``GeometryData`` and reuse them on every query.

Pairs checked: every robot body against every obstacle; robot bodies against each other
(arm against arm, and within an arm all pairs except the SRDF's disable list). A
configuration is valid when it is within the joint ranges and every checked pair is more
than ``safety_margin_m`` apart.

Certified segment check (conservative advancement). Along a straight joint motion, a point
of a body downstream of revolute joint j moves, per radian of joint j, by at most its
distance ρ from joint j's axis. An upper bound ``reach[j]`` of ρ, valid in every
configuration, is read off the placements: for a body on joint j's own link, its farthest
point from the axis (a capsule along the axis barely moves); for a body further down, the
next joint origin's distance from the axis plus the fixed joint-origin offsets down to the
body plus the body's offset and extent. For a motion ``a → b`` every point of the robot
therefore moves at most ``rate = Σ_j reach[j]·|b_j − a_j|`` per unit of the segment
parameter t, and so does every pair's relative position (obstacle pairs: one moving body;
arm–arm pairs: the sum over both arms). Pairs within one chain ("internal") only move with
the joints between their two bodies (joints above both move them rigidly), so they get
their own, smaller rate. A configuration with clearance c (distance minus margin) thus
proves ``|t − t0| < c / rate`` free. Each class of pairs is marched from both ends until
its proven intervals meet; the check refuses (reports *not free*) once a clearance falls
below ``min_clearance_m`` or ``max_queries`` queries were used, so it never accepts what it
has not proven. A configuration in collision found on the way (coarse probes before a long
march, an extrapolated contact point when the clearance shrinks) ends the check at once.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field

import coal
import numpy as np
import pinocchio as pin

from bpfps.errors import (
    DuplicateNameError,
    OptionError,
    StaleCheckerError,
    UnknownNameError,
    as_configuration,
)
from bpfps.model import JointGroup, RobotModel


def _point(value: object, name: str) -> np.ndarray:
    arr = np.asarray(value, dtype=np.float64)
    if arr.shape != (3,) or not np.all(np.isfinite(arr)):
        raise OptionError(name, value, "three finite coordinates in metres")
    return arr


def _positive(value: float, name: str) -> float:
    if not (isinstance(value, int | float) and math.isfinite(value) and value > 0.0):
        raise OptionError(name, value, "a finite number > 0 (metres)")
    return float(value)


@dataclass(frozen=True)
class Sphere:
    """A sphere obstacle: ``centre`` (m, world frame) and ``radius`` (m)."""

    centre: np.ndarray
    radius: float

    def __post_init__(self) -> None:
        object.__setattr__(self, "centre", _point(self.centre, "sphere centre"))
        object.__setattr__(self, "radius", _positive(self.radius, "sphere radius"))

    def geometry(self) -> tuple[coal.CollisionGeometry, pin.SE3]:
        return coal.Sphere(self.radius), pin.SE3(np.eye(3), self.centre)


@dataclass(frozen=True)
class Box:
    """A box obstacle: ``centre`` (m), full edge lengths ``size`` (m), ``rotation`` (3×3)."""

    centre: np.ndarray
    size: np.ndarray
    rotation: np.ndarray = field(default_factory=lambda: np.eye(3))

    def __post_init__(self) -> None:
        object.__setattr__(self, "centre", _point(self.centre, "box centre"))
        size = _point(self.size, "box size")
        if np.any(size <= 0):
            raise OptionError("box size", self.size, "three edge lengths > 0 m")
        object.__setattr__(self, "size", size)
        rot = np.asarray(self.rotation, dtype=np.float64)
        if (
            rot.shape != (3, 3)
            or not np.allclose(rot @ rot.T, np.eye(3), atol=1e-9)
            or (np.linalg.det(rot) < 0)
        ):
            raise OptionError("box rotation", self.rotation, "a 3×3 rotation matrix")
        object.__setattr__(self, "rotation", rot)

    def geometry(self) -> tuple[coal.CollisionGeometry, pin.SE3]:
        return coal.Box(*self.size), pin.SE3(self.rotation, self.centre)


@dataclass(frozen=True)
class Capsule:
    """A capsule obstacle: the segment ``start``–``end`` (m) swept by ``radius`` (m)."""

    start: np.ndarray
    end: np.ndarray
    radius: float

    def __post_init__(self) -> None:
        object.__setattr__(self, "start", _point(self.start, "capsule start"))
        object.__setattr__(self, "end", _point(self.end, "capsule end"))
        object.__setattr__(self, "radius", _positive(self.radius, "capsule radius"))

    def geometry(self) -> tuple[coal.CollisionGeometry, pin.SE3]:
        axis = self.end - self.start
        length = float(np.linalg.norm(axis))
        rot = np.eye(3)
        if length > 0:
            rot = pin.Quaternion.FromTwoVectors(np.array([0.0, 0.0, 1.0]), axis / length)
            rot = rot.matrix()
        return coal.Capsule(self.radius, length), pin.SE3(rot, (self.start + self.end) / 2)


Obstacle = Sphere | Box | Capsule


@dataclass(frozen=True)
class Closest:
    """The closest checked pair of a configuration.

    Attributes:
        distance_m: distance between the two bodies (negative: penetration depth), m.
        clearance_m: ``distance_m`` minus the safety margin, m.
        pair: names of the two bodies (robot body first).
        point_a, point_b: witness points on each body, world frame, m.
    """

    distance_m: float
    clearance_m: float
    pair: tuple[str, str]
    point_a: np.ndarray
    point_b: np.ndarray


@dataclass(frozen=True)
class SegmentCheck:
    """Outcome of a segment check: ``free`` and the number of geometry ``queries`` used."""

    free: bool
    queries: int

    def __bool__(self) -> bool:
        return self.free


class Scene:
    """A robot with obstacles and a safety margin.

    Args:
        robot: the loaded robot.
        safety_margin_m: a pair closer than this is a collision, m (paper: "safety
            distance"). Default 0.
    """

    def __init__(self, robot: RobotModel, safety_margin_m: float = 0.0) -> None:
        if not (math.isfinite(safety_margin_m) and safety_margin_m >= 0.0):
            raise OptionError("safety_margin_m", safety_margin_m, "a finite distance >= 0 m")
        self.robot = robot
        self.safety_margin_m = float(safety_margin_m)
        self._obstacles: dict[str, Obstacle] = {}
        self._version = 0
        self._geometry: tuple[int, pin.GeometryModel] | None = None
        self._checkers: dict[tuple, GroupChecker] = {}

    # ------------------------------------------------------------------ obstacles
    @property
    def obstacles(self) -> dict[str, Obstacle]:
        """Name → obstacle (a copy; change the scene through add/remove)."""
        return dict(self._obstacles)

    def add_obstacle(self, name: str, obstacle: Obstacle) -> None:
        """Add an obstacle under a new name.

        Raises:
            DuplicateNameError: the name is taken (by an obstacle or a robot body).
            OptionError: ``obstacle`` is not a Sphere, Box or Capsule.
        """
        if not isinstance(obstacle, Sphere | Box | Capsule):
            raise OptionError("obstacle", obstacle, "a Sphere, Box or Capsule")
        body_names = {g.name for g in self.robot.collision_model.geometryObjects}
        if name in self._obstacles or name in body_names:
            raise DuplicateNameError("obstacle", name)
        self._obstacles[name] = obstacle
        self._changed()

    def add_sphere(self, name: str, centre: object, radius: float) -> Sphere:
        """Add a sphere (centre in m, radius in m) and return it."""
        sphere = Sphere(np.asarray(centre, dtype=np.float64), radius)
        self.add_obstacle(name, sphere)
        return sphere

    def add_box(self, name: str, centre: object, size: object, rotation: object = None) -> Box:
        """Add a box (centre, full edge lengths in m, optional 3×3 rotation) and return it."""
        box = Box(centre, size, np.eye(3) if rotation is None else rotation)  # type: ignore[arg-type]
        self.add_obstacle(name, box)
        return box

    def add_capsule(self, name: str, start: object, end: object, radius: float) -> Capsule:
        """Add a capsule (segment ends in m, radius in m) and return it."""
        capsule = Capsule(start, end, radius)  # type: ignore[arg-type]
        self.add_obstacle(name, capsule)
        return capsule

    def remove_obstacle(self, name: str) -> Obstacle:
        """Remove an obstacle and return it.

        Raises:
            UnknownNameError: no obstacle of that name (the message lists them).
        """
        if name not in self._obstacles:
            raise UnknownNameError("obstacle", name, self._obstacles)
        obstacle = self._obstacles.pop(name)
        self._changed()
        return obstacle

    def clear_obstacles(self) -> None:
        """Remove every obstacle."""
        self._obstacles.clear()
        self._changed()

    def _changed(self) -> None:
        self._version += 1
        for checker in self._checkers.values():
            checker._stale = True
        self._checkers.clear()

    # ------------------------------------------------------------------ geometry
    @property
    def geometry_model(self) -> pin.GeometryModel:
        """Robot bodies + obstacles with every checked pair (rebuilt after a change)."""
        if self._geometry is None or self._geometry[0] != self._version:
            self._geometry = (self._version, self._build_geometry())
        return self._geometry[1]

    def _build_geometry(self) -> pin.GeometryModel:
        gm = self.robot.collision_model.copy()
        n_robot = gm.ngeoms
        for name, obstacle in self._obstacles.items():
            shape, placement = obstacle.geometry()
            gm.addGeometryObject(pin.GeometryObject(name, 0, 0, placement, shape))
        for i in range(n_robot):
            for k in range(n_robot, gm.ngeoms):
                gm.addCollisionPair(pin.CollisionPair(i, k))
        return gm

    @property
    def pairs(self) -> list[tuple[str, str]]:
        """Names of every checked pair."""
        gm = self.geometry_model
        names = [g.name for g in gm.geometryObjects]
        return [(names[p.first], names[p.second]) for p in gm.collisionPairs]

    def checker(self, group: str = "both", fixed: object = None) -> GroupChecker:
        """A reusable checker for the joints of ``group``.

        Args:
            group: joint group name (``main``, ``slave``, ``both`` for the dual arm).
            fixed: full configuration (``robot.model.nq`` values, rad) giving the joints
                outside the group; default: every joint at 0 clipped into its range.

        Raises:
            UnknownNameError: no such group.
            ConfigurationShapeError, NonFiniteConfigurationError, JointLimitError: bad ``fixed``.
        """
        g = self.robot.group(group)
        q_full = self.robot.neutral() if fixed is None else self.check_full(fixed, "fixed")
        key = (group, q_full.tobytes())
        if key not in self._checkers:
            self._checkers[key] = GroupChecker(self, g, q_full)
        return self._checkers[key]

    def check_full(self, q: object, what: str = "configuration") -> np.ndarray:
        """Validate a full configuration (shape, finiteness, every joint's range)."""
        return self.robot.group("all").check(q, what)

    # ------------------------------------------------------------------ convenience
    def is_valid(self, q: object) -> bool:
        """True when the full configuration ``q`` is in range and collision-free.

        Raises:
            ConfigurationShapeError, NonFiniteConfigurationError: bad ``q``.
        """
        return self.checker("all").is_valid_checked(q)

    def clearance(self, q: object) -> Closest:
        """The closest pair of the full configuration ``q``."""
        return self.checker("all").closest(q)


class GroupChecker:
    """Validity, clearance and segment queries for one joint group, reusing all data.

    The joints outside the group stay at the values of ``fixed``. Pairs that none of the
    group's joints can move are evaluated once, at construction: if they are in
    collision, every configuration of the group is invalid.

    Implements the planners' ``ValidityChecker`` protocol: ``is_valid``, ``check_motion``
    (certified), ``clearance`` (float), ``repulsion`` and the ``queries`` counter. Those
    fast methods take a float64 vector of the group's size and do no shape checks; the
    ``closest``/``certify_segment``/``sample_segment`` methods validate their input.
    """

    def __init__(self, scene: Scene, group: JointGroup, fixed: np.ndarray) -> None:
        self.scene = scene
        self.group = group
        self.margin = scene.safety_margin_m
        self.queries = 0
        robot = scene.robot
        # Joints outside the group are locked at ``fixed`` in a reduced model: forward
        # kinematics then runs over the group's joints only and, when the group's order is
        # the model's order, a group vector is passed to Pinocchio without any copy.
        others = [j for j in range(1, robot.model.njoints) if j not in group.joint_ids]
        if others:
            self.model, self.geometry_model = pin.buildReducedModel(
                robot.model, scene.geometry_model, others, fixed
            )
        else:
            self.model, self.geometry_model = robot.model, scene.geometry_model
        self.data = self.model.createData()
        self.geometry_data = self.geometry_model.createData()
        self._joint_ids = tuple(self.model.getJointId(name) for name in group.joints)
        self._idx = np.array([self.model.joints[j].idx_q for j in self._joint_ids], dtype=np.intp)
        self._direct = bool(np.array_equal(self._idx, np.arange(self.model.nq)))
        self._q = np.zeros(self.model.nq)
        self._q[self._idx] = fixed[group.q_indices]
        self._slice = _as_slice(self._idx)
        #: Minimum clearance the certified check accepts as progress, m.
        self.min_clearance_m = 1e-4
        #: Distance queries the certified check may use before it refuses a segment.
        self.max_queries = 500
        self._stale = False  # set by the scene when it changes
        #: Spacing (rad) of the collision probes run before a long certification.
        self.probe_resolution = 0.2
        self._cache: dict[bytes, tuple[float, float]] = {}
        # which configuration the external results belong to (clearance → repulsion)
        self._external_of: bytes | None = None
        self._external_index = 0
        self._external_value = math.inf

        gm, gd = self.geometry_model, self.geometry_data
        supports = self._group_supports()
        self._names = [g.name for g in gm.geometryObjects]
        # Two classes of active pairs for the certificate: "external" pairs (obstacles, the
        # other arm) move with every group joint above either body; "internal" pairs (two
        # bodies of one chain) only with the joints between them (shared joints move both
        # rigidly and leave their distance unchanged).
        self.active_pairs: list[tuple[str, str]] = []
        self._external = gm.createData()
        self._internal = gm.createData()
        self._external.deactivateAllCollisionPairs()
        self._internal.deactivateAllCollisionPairs()
        internal_joints = np.zeros(group.size, dtype=bool)
        fixed_pairs = []
        #: Pairs left out because their bodies can never come close (see _reach_bound).
        self.culled_pairs: list[tuple[str, str]] = []
        #: Lower bound of the culled pairs' clearance, m (inf when none are culled).
        self.culled_clearance_m = math.inf
        for k, pair in enumerate(gm.collisionPairs):
            gd.collisionRequests[k].security_margin = self.margin
            first, second = supports[pair.first], supports[pair.second]
            if not (first or second):
                gd.deactivateCollisionPair(k)
                fixed_pairs.append(k)
                continue
            bound = self._reach_bound(pair) if not (first and second) else -math.inf
            if bound - self.margin > CULL_DISTANCE_M:
                # this pair can never come within CULL_DISTANCE_M: not checked, but its
                # bound still caps the clearance the certificate may use
                gd.deactivateCollisionPair(k)
                self.culled_clearance_m = min(self.culled_clearance_m, bound - self.margin)
                self.culled_pairs.append((self._names[pair.first], self._names[pair.second]))
                continue
            self.active_pairs.append((self._names[pair.first], self._names[pair.second]))
            if first & second:
                self._internal.activateCollisionPair(k)
                for col, j in enumerate(self._joint_ids):
                    internal_joints[col] |= j in (first ^ second)
            else:
                self._external.activateCollisionPair(k)
        self._has_internal = bool(np.any(self._internal.activeCollisionPairs))
        self._has_external = bool(np.any(self._external.activeCollisionPairs))
        self.fixed_clearance_m = math.inf
        if fixed_pairs:
            fd = gm.createData()
            fd.deactivateAllCollisionPairs()
            for k in fixed_pairs:
                fd.activateCollisionPair(k)
            k = pin.computeDistances(self.model, self.data, gm, fd, self._q)
            self.fixed_clearance_m = fd.distanceResults[k].min_distance - self.margin
        self.fixed_valid = self.fixed_clearance_m > 0.0
        # hot-path constants: the distance results vector (reused by Pinocchio) and the
        # distance a configuration must exceed (inf: nothing is valid)
        self._results = gd.distanceResults
        self._external_results = self._external.distanceResults
        threshold = self.margin if self.fixed_valid else math.inf
        self._hot = (self.model, self.data, gm, gd, self._results, threshold)
        self._in_range = _range_check(group.lower, group.upper)
        #: Upper bound of how far any body point moves per radian of each group joint, m.
        self.reach = self._reach([bool(s) for s in supports])
        #: The same bound for internal pairs: zero for joints above both bodies of every pair.
        self.internal_reach = np.where(internal_joints, self.reach, 0.0)

    # ------------------------------------------------------------------ set-up
    def _reach_bound(self, pair: pin.CollisionPair) -> float:
        """Lower bound (m) of a moving body's distance to a fixed one, in every configuration.

        Every point of a body moved by the group lies within R of the origin of the first
        group joint above it (a fixed point), R being the joint-origin offsets down to the
        body plus its own offset and extent. The distance from the fixed body to that ball
        bounds the pair's distance from below. -inf when it does not apply.
        """
        gm, model = self.geometry_model, self.model
        objects = gm.geometryObjects
        moving, fixed = objects[pair.first], objects[pair.second]
        if moving.parentJoint == 0:
            moving, fixed = fixed, moving
        if fixed.parentJoint != 0 or moving.parentJoint == 0:
            return -math.inf
        chain = list(model.supports[moving.parentJoint])[1:]
        origin = model.jointPlacements[chain[0]].translation
        radius = sum(np.linalg.norm(model.jointPlacements[i].translation) for i in chain[1:])
        radius += np.linalg.norm(moving.placement.translation) + _extent(moving.geometry)
        result = coal.DistanceResult()
        return float(
            coal.distance(
                coal.Sphere(radius),
                coal.Transform3s(np.eye(3), origin),
                fixed.geometry,
                coal.Transform3s(fixed.placement.rotation, fixed.placement.translation),
                coal.DistanceRequest(),
                result,
            )
        )

    def _group_supports(self) -> list[frozenset[int]]:
        """For each geometry, the group joints that move it."""
        ids = set(self._joint_ids)
        return [
            frozenset(j for j in self.model.supports[g.parentJoint] if j in ids)
            for g in self.geometry_model.geometryObjects
        ]

    def _reach(self, moved: list[bool]) -> np.ndarray:
        """Upper bound, per group joint, of how far (m) any body point moves per radian.

        A point at distance ρ from joint j's axis moves ρ per radian of j. For a body on
        joint j's own link, ρ is read off its placement (a capsule along the axis barely
        moves). For a body further down, ρ ≤ (distance of the next joint's origin from
        j's axis) + (fixed joint-origin offsets down to the body) + (body offset + extent),
        which holds in every configuration.
        """
        model = self.model
        reach = np.zeros(self.group.size)
        for g, is_moved in zip(self.geometry_model.geometryObjects, moved, strict=True):
            if not is_moved:
                continue
            extent = np.linalg.norm(g.placement.translation) + _extent(g.geometry)
            chain = list(model.supports[g.parentJoint])
            for col, j in enumerate(self._joint_ids):
                if j not in chain:
                    continue
                axis = _joint_axis(model.joints[j])
                below = chain[chain.index(j) + 1 :]
                if not below:
                    rho = _axis_distance(g, axis)
                else:
                    rho = _perp(model.jointPlacements[below[0]].translation, axis)
                    rho += sum(
                        np.linalg.norm(model.jointPlacements[i].translation) for i in below[1:]
                    )
                    rho += extent
                reach[col] = max(reach[col], rho)
        return reach

    # ------------------------------------------------------------------ fast queries
    def _full(self, q: np.ndarray) -> np.ndarray:
        """The model configuration for group vector ``q``."""
        if self._direct:
            return q
        self._q[self._slice] = q
        return self._q

    def is_valid(self, q: np.ndarray) -> bool:
        """True when ``q`` (group vector, rad) is in range and no checked pair is too close."""
        return self._in_range(q) and self.is_collision_free(q)

    def is_collision_free(self, q: np.ndarray) -> bool:
        """True when no checked pair is within the margin (joint ranges not checked).

        One ``pinocchio.computeDistances`` call: on capsules and spheres Coal's distance
        queries are cheaper than its collision queries with a security margin.

        Raises:
            StaleCheckerError: the scene changed since this checker was made.
        """
        if self._stale:
            raise StaleCheckerError(self.group.name)
        self.queries += 1
        if not self._direct:
            self._q[self._slice] = q
            q = self._q
        model, data, geometry_model, geometry_data, results, threshold = self._hot
        return results[_distances(model, data, geometry_model, geometry_data, q)].min_distance > (
            threshold
        )

    def clearance(self, q: np.ndarray) -> float:
        """Distance minus margin to the nearest obstacle or other-arm body, m.

        This is the clearance the potential field and VT-RRT use: pairs within one arm are
        checked for validity but left out here (the PUMA's upper arm and forearm are never
        more than 0.051 m apart, which would pin every step at its minimum). Pairs the
        group cannot move are left out too, unless they are in collision themselves (then
        their negative clearance is returned). Negative in contact.
        """
        if self._stale:
            raise StaleCheckerError(self.group.name)
        if not self.fixed_valid:
            return self.fixed_clearance_m
        key = q.tobytes()
        if key == self._external_of:  # just computed for this configuration
            return self._external_value
        self.queries += 1
        return self._external_clearance(self._full(q), key)

    def _external_clearance(self, q: np.ndarray, key: bytes | None) -> float:
        """External-pair clearance at model configuration ``q`` (runs forward kinematics)."""
        if not self._has_external:
            pin.forwardKinematics(self.model, self.data, q)
            self._external_of = None
            return self.culled_clearance_m
        k = _distances(self.model, self.data, self.geometry_model, self._external, q)
        c = self._external_results[k].min_distance - self.margin
        if c > self.culled_clearance_m:
            c = self.culled_clearance_m
        self._external_of, self._external_index, self._external_value = key, k, c
        return c

    def _clearances(self, q: np.ndarray, key: bytes | None = None) -> tuple[float, float]:
        """(external, internal) pair clearances at ``q``, m; inf for an empty class.

        ``key`` (``q.tobytes()``) lets a following ``clearance``/``repulsion`` of the same
        configuration reuse the external results.
        """
        self.queries += 1
        if not self.fixed_valid:
            return self.fixed_clearance_m, self.fixed_clearance_m
        external = self._external_clearance(self._full(q), key)  # runs forward kinematics
        internal = self._internal_distance() if self._has_internal else math.inf
        return external, internal

    def _internal_distance(self) -> float:
        """Internal-pair clearance, m, at the configuration of the last forward kinematics."""
        pin.updateGeometryPlacements(self.model, self.data, self.geometry_model, self._internal)
        k = pin.computeDistances(self.geometry_model, self._internal)
        return self._internal.distanceResults[k].min_distance - self.margin

    def repulsion(self, q: np.ndarray) -> np.ndarray:
        """Joint-space unit direction that increases :meth:`clearance` fastest.

        The witness points of the closest obstacle / other-arm pair give a Cartesian
        direction; the Jacobian of the robot body at its witness point maps it into joint
        space (Cartesian potential-field steering). Zero when there is no such pair or the
        closest one cannot be moved by the group.
        """
        key = q.tobytes()
        if key != self._external_of:
            self.clearance(q)
        if key != self._external_of:  # no external pairs (or the fixed part collides)
            return np.zeros(self.group.size)
        q = self._full(q)
        gm = self.geometry_model
        k = self._external_index
        pair = gm.collisionPairs[k]
        result = self._external_results[k]
        grad = np.zeros(self.group.size)
        normal = np.array(result.normal)  # separating direction from body 1 to body 2
        pin.computeJointJacobians(self.model, self.data, q)
        for geom_index, witness, away in (
            (pair.first, result.getNearestPoint1(), -normal),
            (pair.second, result.getNearestPoint2(), normal),
        ):
            joint = gm.geometryObjects[geom_index].parentJoint
            if joint == 0:
                continue
            jac = pin.getJointJacobian(self.model, self.data, joint, pin.ReferenceFrame.WORLD)
            # d(away·p)/dq = away·(v_origin + ω × p) = away·J_lin + (p × away)·J_ang
            moment = np.array(
                [
                    witness[1] * away[2] - witness[2] * away[1],
                    witness[2] * away[0] - witness[0] * away[2],
                    witness[0] * away[1] - witness[1] * away[0],
                ]
            )
            grad += (away @ jac[:3] + moment @ jac[3:])[self._idx]
        norm = np.linalg.norm(grad)
        return grad / norm if norm > 0 else grad

    def check_motion(self, a: np.ndarray, b: np.ndarray) -> bool:
        """Certified check of the straight motion ``a → b`` (see the module docstring)."""
        return self._certify(a, b).free

    def _end_clearances(self, q: np.ndarray) -> tuple[float, float]:
        """``_clearances`` of a segment end, cached: planners reuse ends (tree nodes)."""
        key = q.tobytes()
        found = self._cache.get(key)
        if found is None:
            if len(self._cache) >= _CACHE_SIZE:
                self._cache.clear()
            found = self._cache[key] = self._clearances(q, key)
        return found

    def _internal_clearance(self, q: np.ndarray) -> float:
        """Internal-pair clearance at group configuration ``q`` (one query), m."""
        self.queries += 1
        pin.forwardKinematics(self.model, self.data, self._full(q))
        return self._internal_distance()

    def _external_query(self, q: np.ndarray) -> float:
        """External-pair clearance at group configuration ``q`` (one query), m."""
        self.queries += 1
        return self._external_clearance(self._full(q), None)

    def _certify(self, a: np.ndarray, b: np.ndarray) -> SegmentCheck:
        if self._stale:
            raise StaleCheckerError(self.group.name)
        start = self.queries
        diff = b - a
        delta = np.abs(diff)
        # metres any point (pair) moves per unit of the segment parameter, rounded up, for
        # the two classes of pairs: a clearance c at t proves |t' − t| < c·inv free
        rate_ext = float(self.reach @ delta) * 1.000001
        rate_int = float(self.internal_reach @ delta) * 1.000001
        inv = (
            1.0 / rate_ext if rate_ext > 0.0 else math.inf,
            1.0 / rate_int if rate_int > 0.0 else math.inf,
        )
        least = self.min_clearance_m

        # The end is tried first: most refused extensions end inside an obstacle. Both
        # ends are usually tree nodes, whose clearances are cached.
        ext_b, int_b = self._end_clearances(b)
        if ext_b <= least or int_b <= least:
            return SegmentCheck(False, self.queries - start)
        hi = [1.0 - ext_b * inv[0], 1.0 - int_b * inv[1]]
        if hi[0] <= 0.0 and hi[1] <= 0.0:
            return SegmentCheck(True, self.queries - start)
        ext_a, int_a = self._end_clearances(a)
        if ext_a <= least or int_a <= least:
            return SegmentCheck(False, self.queries - start)
        lo = [ext_a * inv[0], int_a * inv[1]]
        if lo[0] >= hi[0] and lo[1] >= hi[1]:
            return SegmentCheck(True, self.queries - start)
        # A long way to prove: first look for a configuration in collision (which proves
        # the segment is not free) at coarse, evenly spread points, midpoint first.
        if lo[0] < hi[0] and (hi[0] - lo[0]) / min(lo[0], 1.0 - hi[0]) > 8.0:
            length = float(np.linalg.norm(diff))
            for t in _spread(max(2, math.ceil(length / self.probe_resolution))):
                if lo[0] < t < hi[0] and not self.is_collision_free(a + t * diff):
                    return SegmentCheck(False, self.queries - start)
        # March each class of pairs from both ends until its proven intervals meet; a class
        # is only queried where it is not proven yet (internal pairs, which only the joints
        # between their bodies move, are usually proven by the two ends alone). When the
        # proven radius shrinks, the segment is heading for contact: extrapolate where
        # contact would be and test that one configuration; a configuration in collision
        # proves the segment is not free, sparing the ever smaller steps toward contact.
        query = (self._external_query, self._internal_clearance)
        previous = [[(0.0, lo[0]), (1.0, 1.0 - hi[0])], [(0.0, lo[1]), (1.0, 1.0 - hi[1])]]
        low_side = [True, True]
        limit = start + self.max_queries
        while True:
            cls = 0 if lo[0] < hi[0] else 1 if lo[1] < hi[1] else -1
            if cls < 0:
                return SegmentCheck(True, self.queries - start)
            if self.queries >= limit:
                return SegmentCheck(False, self.queries - start)
            side = low_side[cls]
            low_side[cls] = not side
            t = lo[cls] if side else hi[cls]
            c = query[cls](a + t * diff)
            if c <= least:
                return SegmentCheck(False, self.queries - start)
            r = c * inv[cls]
            t_prev, r_prev = previous[cls][0 if side else 1]
            previous[cls][0 if side else 1] = (t, r)
            if r < 0.5 * r_prev:
                gap = abs(t - t_prev) * r / (r_prev - r)  # extrapolated distance to contact
                probe = t + gap if side else t - gap
                if lo[cls] < probe < hi[cls] and not self.is_collision_free(a + probe * diff):
                    return SegmentCheck(False, self.queries - start)
            if side:
                lo[cls] = t + r
            else:
                hi[cls] = t - r

    # ------------------------------------------------------------------ validated API
    def _check(self, q: object, what: str) -> np.ndarray:
        if self._stale:
            raise StaleCheckerError(self.group.name)
        return as_configuration(q, self.group.size, f"{what} of group {self.group.name!r}")

    def _all_distances(self, q: object) -> int:
        """Validate ``q``, compute every active pair's distance; the closest pair's index."""
        q = self._full(self._check(q, "configuration"))
        self.queries += 1
        return pin.computeDistances(
            self.model, self.data, self.geometry_model, self.geometry_data, q
        )

    def closest(self, q: object) -> Closest:
        """The closest checked pair at ``q``, with witness points.

        Raises:
            ConfigurationShapeError, NonFiniteConfigurationError: bad ``q``.
        """
        k = self._all_distances(q)
        result = self.geometry_data.distanceResults[k]
        pair = self.geometry_model.collisionPairs[k]
        return Closest(
            distance_m=float(result.min_distance),
            clearance_m=float(result.min_distance - self.margin),
            pair=(self._names[pair.first], self._names[pair.second]),
            point_a=np.array(result.getNearestPoint1()),
            point_b=np.array(result.getNearestPoint2()),
        )

    def pair_distances(self, q: object) -> dict[tuple[str, str], float]:
        """Distance (m, negative: penetration) of every pair the group moves, at ``q``.

        A diagnostic (it reads every result back into Python): planners use ``clearance``.

        Raises:
            ConfigurationShapeError, NonFiniteConfigurationError: bad ``q``.
        """
        self._all_distances(q)
        gm, gd = self.geometry_model, self.geometry_data
        return {
            (self._names[p.first], self._names[p.second]): float(gd.distanceResults[k].min_distance)
            for k, p in enumerate(gm.collisionPairs)
            if gd.activeCollisionPairs[k]
        }

    def certify_segment(self, a: object, b: object) -> SegmentCheck:
        """Certified check of ``a → b``: free only when proven free (with queries used).

        Raises:
            ConfigurationShapeError, NonFiniteConfigurationError, JointLimitError: bad ends.
        """
        a = self.group.check(a, "segment start")
        b = self.group.check(b, "segment end")
        return self._certify(a, b)

    def sample_segment(self, a: object, b: object, resolution: float) -> SegmentCheck:
        """Sampled check of ``a → b``: configurations at most ``resolution`` rad apart.

        Raises:
            OptionError: ``resolution`` not a finite number > 0.
            ConfigurationShapeError, NonFiniteConfigurationError, JointLimitError: bad ends.
        """
        if not (math.isfinite(resolution) and resolution > 0):
            raise OptionError("resolution", resolution, "a finite step > 0 rad")
        a = self.group.check(a, "segment start")
        b = self.group.check(b, "segment end")
        start = self.queries
        for q in interpolate_at(a, b, resolution):
            if not self.is_collision_free(q):
                return SegmentCheck(False, self.queries - start)
        return SegmentCheck(True, self.queries - start)

    def is_valid_checked(self, q: object) -> bool:
        """``is_valid`` with input validation (shape and finiteness raise; range → False)."""
        return self.is_valid(self._check(q, "configuration"))


@functools.lru_cache(maxsize=256)
def _spread(n: int) -> tuple[float, ...]:
    """The interior points i/n (0 < i < n) in bisection order: 1/2, 1/4, 3/4, 1/8, …"""
    order, seen, level = [], set(), 2
    while len(order) < n - 1:
        for k in range(1, level, 2):
            i = round(k * n / level)
            if 0 < i < n and i not in seen:
                seen.add(i)
                order.append(i / n)
        level *= 2
        if level > 4 * n:
            order.extend(i / n for i in range(1, n) if i not in seen)
            break
    return tuple(order)


_distances = pin.computeDistances


def _range_check(lower: np.ndarray, upper: np.ndarray) -> Callable[[np.ndarray], bool]:
    """A function telling whether a vector lies within [lower, upper] (inclusive).

    The hottest test in planning, so it is generated once per checker with the bounds
    written in as exact float literals (``repr`` round-trips) and the comparisons unrolled:
    about half the cost of a loop, a third of one numpy comparison.
    """
    names = [f"x{i}" for i in range(len(lower))]
    tests = " and ".join(
        f"{float(lo)!r} <= {x} <= {float(hi)!r}"
        for lo, x, hi in zip(lower, names, upper, strict=True)
    )
    source = f"def in_range(q):\n    {', '.join(names)}, = q.tolist()\n    return {tests}\n"
    namespace: dict[str, object] = {}
    exec(source, namespace)  # the source holds nothing but the bounds' float literals
    return namespace["in_range"]  # type: ignore[return-value]


#: A moving–fixed pair whose distance can never fall below this (m, beyond the margin) is
#: not checked; its bound still caps the clearance a certificate may use.
CULL_DISTANCE_M = 0.2

#: Segment-end clearances a checker remembers (cleared when full).
_CACHE_SIZE = 200_000


def interpolate_at(a: np.ndarray, b: np.ndarray, resolution: float) -> Iterator[np.ndarray]:
    """Configurations from ``a`` to ``b`` inclusive, consecutive ones ≤ ``resolution`` apart.

    The ends are ``a`` and ``b`` exactly, and every point lies in the box spanned by them
    (rounding never pushes a joint at its limit out of range).
    """
    n = max(1, math.ceil(float(np.linalg.norm(b - a)) / resolution))
    low, high = np.minimum(a, b), np.maximum(a, b)
    yield a
    for i in range(1, n):
        yield np.clip(a + (i / n) * (b - a), low, high)
    yield b


def _as_slice(idx: np.ndarray) -> slice | np.ndarray:
    if idx.size and np.all(np.diff(idx) == 1):
        return slice(int(idx[0]), int(idx[-1]) + 1)
    return idx


def _joint_axis(joint: pin.JointModel) -> np.ndarray:
    """Unit rotation axis of a revolute joint, in its own frame."""
    name = joint.shortname()
    if name == "JointModelRevoluteUnaligned":
        axis = np.array(joint.extract().axis, dtype=np.float64)
        return axis / np.linalg.norm(axis)
    return {
        "JointModelRX": np.array([1.0, 0, 0]),
        "JointModelRY": np.array([0, 1.0, 0]),
        "JointModelRZ": np.array([0, 0, 1.0]),
    }[name]


def _perp(v: np.ndarray, axis: np.ndarray) -> float:
    """Distance of point ``v`` from the line through the origin along ``axis``."""
    v = np.asarray(v, dtype=np.float64)
    return float(np.linalg.norm(v - (v @ axis) * axis))


def _axis_distance(g: pin.GeometryObject, axis: np.ndarray) -> float:
    """Farthest distance of a body, fixed in a joint's frame, from that joint's axis, m."""
    shape, placement = g.geometry, g.placement
    if isinstance(shape, coal.Capsule | coal.Cylinder):
        tip = placement.rotation @ np.array([0.0, 0.0, shape.halfLength])
        ends = (placement.translation + tip, placement.translation - tip)
        return max(_perp(e, axis) for e in ends) + shape.radius
    if isinstance(shape, coal.Sphere):
        return _perp(placement.translation, axis) + shape.radius
    return _perp(placement.translation, axis) + _extent(shape)


def _extent(geometry: coal.CollisionGeometry) -> float:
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
    return float(max(np.linalg.norm(box.min_), np.linalg.norm(box.max_)))
