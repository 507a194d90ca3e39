"""The collision scene: a robot, named obstacles, the checked pairs and a safety margin.

Coal does the geometry through Pinocchio's ``GeometryModel``. A scene hands out
:class:`~bpfps.checker.GroupChecker` objects, one per joint group (``main``, ``slave``,
``both``) and held configuration of the other joints; each owns its Pinocchio ``Data`` and
``GeometryData`` (or the compiled kernel's arrays) and reuses them on every query.

Pairs checked: every robot body against every obstacle; robot bodies against each other
(arm against arm, and within an arm all pairs except the SRDF's disable list). A
configuration is valid when it is within the joint ranges and every checked pair is more
than ``safety_margin_m`` apart. Segment checks are certified by conservative advancement
(:mod:`bpfps.collision.march`, with the reach bounds of :mod:`bpfps.collision.pairs`).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import coal
import numpy as np
import pinocchio as pin

from bpfps.checker import Backend, Closest, GroupChecker, SegmentCheck
from bpfps.collision.pairs import CULL_DISTANCE_M
from bpfps.collision.validators import interpolate_at
from bpfps.errors import DuplicateNameError, OptionError, UnknownNameError
from bpfps.model import RobotModel

__all__ = [
    "CULL_DISTANCE_M",
    "Box",
    "Capsule",
    "Closest",
    "GroupChecker",
    "Obstacle",
    "Scene",
    "SegmentCheck",
    "Sphere",
    "interpolate_at",
]


#: Largest magnitude of any obstacle coordinate or size, m. Far enough for any work cell,
#: and small enough that no distance computed from it can overflow (a safety check must
#: never rest on an inf or a NaN).
MAX_EXTENT_M = 1_000.0

#: Largest safety margin, m.
MAX_MARGIN_M = 1.0

#: Most obstacles a scene holds (each is a row of every checker's tables).
MAX_OBSTACLES = 1_000


def _point(value: object, name: str) -> np.ndarray:
    try:
        arr = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError):
        arr = np.full(1, np.nan)
    if arr.shape != (3,) or not np.all(np.abs(arr) <= MAX_EXTENT_M):
        raise OptionError(name, value, f"three finite numbers, each within ±{MAX_EXTENT_M:g} m")
    return arr


def _positive(value: object, name: str) -> float:
    if not (
        isinstance(value, int | float | np.floating | np.integer)
        and not isinstance(value, bool)
        and 0.0 < value <= MAX_EXTENT_M
    ):
        raise OptionError(name, value, f"a number > 0 and ≤ {MAX_EXTENT_M:g} (metres)")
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
        if not np.all(size > 0):
            raise OptionError(
                "box size", self.size, f"three edge lengths > 0 and ≤ {MAX_EXTENT_M:g} m"
            )
        object.__setattr__(self, "size", size)
        try:
            rot = np.asarray(self.rotation, dtype=np.float64)
        except (TypeError, ValueError):
            rot = np.full(1, np.nan)
        if (
            rot.shape != (3, 3)
            or not np.all(np.isfinite(rot))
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


class Scene:
    """A robot with obstacles and a safety margin.

    Args:
        robot: the loaded robot.
        safety_margin_m: a pair closer than this is a collision, m (paper: "safety
            distance"). Default 0.
    """

    def __init__(self, robot: RobotModel, safety_margin_m: float = 0.0) -> None:
        if not (
            isinstance(safety_margin_m, int | float | np.floating | np.integer)
            and not isinstance(safety_margin_m, bool)
            and 0.0 <= safety_margin_m <= MAX_MARGIN_M
        ):
            raise OptionError(
                "safety_margin_m", safety_margin_m, f"a distance from 0 to {MAX_MARGIN_M:g} m"
            )
        self.robot = robot
        self.safety_margin_m = float(safety_margin_m)
        self._obstacles: dict[str, Obstacle] = {}
        self._version = 0
        self._geometry: tuple[int, pin.GeometryModel] | None = None
        self._checkers: dict[tuple, GroupChecker] = {}
        robot._scenes.add(self)

    # ------------------------------------------------------------------ obstacles
    @property
    def obstacles(self) -> dict[str, Obstacle]:
        """Name → obstacle (a copy; change the scene through add/remove)."""
        return dict(self._obstacles)

    def add_obstacle(self, name: str, obstacle: Obstacle) -> None:
        """Add an obstacle under a new name.

        Raises:
            DuplicateNameError: the name is taken (by an obstacle or a robot body).
            OptionError: the name is not a non-empty string, ``obstacle`` is not a Sphere,
                Box or Capsule, or the scene holds :data:`MAX_OBSTACLES` already.
        """
        if not isinstance(name, str) or not name:
            raise OptionError("obstacle name", name, "a non-empty string")
        if not isinstance(obstacle, Sphere | Box | Capsule):
            raise OptionError("obstacle", obstacle, "a Sphere, Box or Capsule")
        if len(self._obstacles) >= MAX_OBSTACLES:
            raise OptionError(
                "obstacles", len(self._obstacles) + 1, f"at most {MAX_OBSTACLES} in a scene"
            )
        body_names = {g.name for g in self.robot.collision_model.geometryObjects}
        if name in self._obstacles or name in body_names:
            raise DuplicateNameError("obstacle", name)
        self._obstacles[name] = obstacle
        self._changed()

    def add_sphere(self, name: str, centre: object, radius: float) -> Sphere:
        """Add a sphere (centre in m, radius in m) and return it."""
        sphere = Sphere(centre, radius)  # type: ignore[arg-type]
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
            checker._mark_stale()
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

    def checker(
        self,
        group: str = "both",
        fixed: object = None,
        backend: Backend = "auto",
        ignore: tuple[str, ...] = (),
    ) -> GroupChecker:
        """A reusable checker for the joints of ``group``.

        Args:
            group: joint group name (``main``, ``slave``, ``both`` for the dual arm).
            fixed: full configuration (``robot.model.nq`` values, rad) giving the joints
                outside the group; default: every joint at 0 clipped into its range.
            backend: ``"auto"`` (the compiled kernel where it covers the scene, else Coal),
                ``"kernel"`` or ``"coal"``.
            ignore: joint groups whose bodies are left out of every checked pair.

        Raises:
            UnknownNameError: no such group.
            ConfigurationShapeError, NonFiniteConfigurationError, JointLimitError: bad ``fixed``.
            OptionError: unknown back-end, or ``"kernel"`` where it does not apply.
        """
        g = self.robot.group(group)
        q_full = self.robot.neutral() if fixed is None else self.check_full(fixed, "fixed")
        others = q_full.copy()
        others[g.q_indices] = 0.0  # the group's own values do not change its checker
        key = (group, others.tobytes(), backend, tuple(ignore))
        if key not in self._checkers:
            for name in ignore:
                self.robot.group(name)  # raises UnknownNameError
            self._checkers[key] = GroupChecker(self, g, q_full, backend, tuple(ignore))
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
