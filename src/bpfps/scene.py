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

Objects in hand: :meth:`Scene.attach` fixes a sphere, box or capsule to a frame of the robot
(its coordinates in that frame, after an optional grasp transform). From then on it is a
robot body of the scene: checked against the obstacles, against every robot body but the
``allowed`` ones (the gripper links that touch it, named explicitly), and it moves with the
frame in every certificate (its bodies' reach bounds and lever arms include it), the
replay and the independent re-check. :meth:`Scene.detach` leaves it in the scene as an
obstacle where a configuration puts it. Either change makes the scene's checkers stale.
"""

from __future__ import annotations

from dataclasses import dataclass, field, fields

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
    "Attached",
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
class Attached:
    """An object fixed to a frame of the robot (:meth:`Scene.attach`).

    Attributes:
        name: its name (a body of the scene's geometry).
        shape: a :class:`Sphere`, :class:`Box` or :class:`Capsule` in the frame's
            coordinates (after ``grasp``), m.
        frame: the robot frame that holds it.
        grasp: the object's frame in ``frame``'s.
        allowed: links or robot bodies whose pairs with it are not checked.
    """

    name: str
    shape: Obstacle
    frame: str
    grasp: pin.SE3
    allowed: tuple[str, ...] = ()

    def placed(self, model: pin.Model, q: np.ndarray) -> Obstacle:
        """The object as an obstacle in the world, where ``q`` puts the frame."""
        data = model.createData()
        pin.framesForwardKinematics(model, data, q)
        pose = data.oMf[model.getFrameId(self.frame)] * self.grasp
        shape = self.shape
        if isinstance(shape, Sphere):
            return Sphere(pose.act(shape.centre), shape.radius)
        if isinstance(shape, Box):
            return Box(pose.act(shape.centre), shape.size, pose.rotation @ shape.rotation)
        return Capsule(pose.act(shape.start), pose.act(shape.end), shape.radius)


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
        self._attached: dict[str, Attached] = {}
        self._version = 0
        self._memo: tuple[int, dict] = (0, {})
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
        self._check_free_name(name, "obstacle")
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

    # ------------------------------------------------------------------ objects in hand
    @property
    def attached(self) -> dict[str, Attached]:
        """Name → attached object (a copy; change it through attach/detach)."""
        return dict(self._attached)

    def attach(
        self,
        name: str,
        shape: Obstacle,
        frame: str,
        grasp: pin.SE3 | None = None,
        allowed: tuple[str, ...] = (),
    ) -> Attached:
        """Fix ``shape`` (a Sphere, Box or Capsule, its coordinates in ``frame``'s, after
        ``grasp``) to ``frame``: it moves with the frame and is checked (module docstring).

        Args:
            allowed: links or robot bodies whose pairs with the object are not checked
                (the gripper links that hold it), by name.

        Raises:
            DuplicateNameError: the name is taken (an obstacle, a robot body, an object).
            UnknownNameError: no such frame, or an ``allowed`` name that is neither a link
                nor a robot body.
            OptionError: a bad name, shape or grasp.
        """
        if not isinstance(name, str) or not name:
            raise OptionError("object name", name, "a non-empty string")
        if not isinstance(shape, Sphere | Box | Capsule):
            raise OptionError("attached object", shape, "a Sphere, Box or Capsule")
        model = self.robot.model
        if not isinstance(frame, str) or not model.existFrame(frame):
            raise UnknownNameError("frame", str(frame), [f.name for f in model.frames])
        if grasp is None:
            grasp = pin.SE3.Identity()
        if not isinstance(grasp, pin.SE3) or not np.all(np.isfinite(grasp.homogeneous)):
            raise OptionError("grasp", grasp, "a finite pinocchio.SE3 (or None)")
        self._check_free_name(name, "object")
        links = {f.name for f in model.frames}
        links |= {g.name for g in self.robot.collision_model.geometryObjects}
        if isinstance(allowed, str) or not all(isinstance(a, str) for a in allowed):
            raise OptionError("allowed", allowed, "a tuple of link or body names")
        for link in allowed:
            if link not in links:
                raise UnknownNameError("allowed link", link, sorted(links))
        attached = Attached(name, shape, frame, pin.SE3(grasp), tuple(allowed))
        self._attached[name] = attached
        self._changed()
        return attached

    def detach(self, name: str, configuration: object) -> Obstacle:
        """Take the attached object ``name`` off its frame and leave it in the scene as an
        obstacle of the same name, where the full ``configuration`` (rad) puts it.

        Raises:
            UnknownNameError: nothing of that name is attached.
            ConfigurationShapeError, NonFiniteConfigurationError, JointLimitError: bad
                configuration.
        """
        if name not in self._attached:
            raise UnknownNameError("attached object", name, self._attached)
        q = self.check_full(configuration, "configuration")
        obstacle = self._attached[name].placed(self.robot.model, q)
        del self._attached[name]
        self._obstacles[name] = obstacle
        self._changed()
        return obstacle

    def _check_free_name(self, name: str, what: str) -> None:
        """Raise DuplicateNameError when an obstacle, a robot body or an object has ``name``."""
        bodies = {g.name for g in self.robot.collision_model.geometryObjects}
        if name in self._obstacles or name in bodies or name in self._attached:
            raise DuplicateNameError(what, name)

    @property
    def attachment_key(self) -> tuple:
        """What the attached objects are, exactly (every number's bytes), for caches of
        robot-side results (range culling keys on it: an object is a robot body of this
        scene)."""
        return tuple(
            (
                a.name,
                type(a.shape).__name__,
                tuple(
                    np.asarray(getattr(a.shape, f.name), dtype=np.float64).tobytes()
                    for f in fields(a.shape)
                ),
                a.frame,
                a.grasp.homogeneous.tobytes(),
                a.allowed,
            )
            for a in self._attached.values()
        )

    @property
    def body_identities(self) -> dict[str, tuple]:
        """Each attached object's name → what it is as a body (shape, frame, grasp: every
        number's bytes; not its allowed links), so that caches of per-pair results tell
        two objects of one name apart."""
        return {entry[0]: entry[:-1] for entry in self.attachment_key}

    @property
    def version(self) -> int:
        """How many times the scene has changed (an obstacle, an attachment, the robot's
        ranges): what a result made earlier compares with to know it is stale."""
        return self._version

    def _changed(self) -> None:
        self._version += 1
        for checker in self._checkers.values():
            checker._mark_stale()
        self._checkers.clear()

    def memo(self, key: tuple, build):
        """``build()``, computed once for the scene as it is now and kept until it changes
        (an obstacle, an attachment, the robot's ranges): e.g. a replay's kernel tables,
        which every replay in this state shares. ``key`` names what is built and anything
        else it depends on (the margin)."""
        if self._memo[0] != self._version:
            self._memo = (self._version, {})
        store = self._memo[1]
        if key not in store:
            store[key] = build()
        return store[key]

    # ------------------------------------------------------------------ geometry
    @property
    def geometry_model(self) -> pin.GeometryModel:
        """Robot bodies + obstacles with every checked pair (rebuilt after a change)."""
        return self.memo(("geometry model",), self._build_geometry)[0]

    @property
    def pair_bodies(self) -> np.ndarray:
        """(P, 2) int64: the two geometry objects of every pair of :attr:`geometry_model`,
        in its ``collisionPairs``' order (first < second; read without a Python call per
        pair)."""
        return self.memo(("geometry model",), self._build_geometry)[1]

    def _build_geometry(self) -> tuple[pin.GeometryModel, np.ndarray]:
        gm = self.robot.collision_model.copy()
        model = self.robot.model
        n_robot = gm.ngeoms
        # names and links copied first: adding objects reallocates the vector under them
        robot_bodies = [(g.name, model.frames[g.parentFrame].name) for g in gm.geometryObjects]
        own = np.array([(p.first, p.second) for p in gm.collisionPairs], dtype=np.int64)
        pairs = [np.sort(own.reshape(-1, 2), axis=1)]
        for attached in self._attached.values():  # robot bodies of this scene
            frame_id = model.getFrameId(attached.frame)
            frame = model.frames[frame_id]
            shape, placement = attached.shape.geometry()
            where = frame.placement * attached.grasp * placement
            k = gm.addGeometryObject(
                pin.GeometryObject(attached.name, frame.parentJoint, frame_id, where, shape)
            )
            near = [
                i
                for i, (body, link) in enumerate(robot_bodies)
                if body not in attached.allowed and link not in attached.allowed
            ]
            near += range(n_robot, k)  # the objects attached before this one
            pairs.append(np.array([(i, k) for i in near], dtype=np.int64).reshape(-1, 2))
        n_moving = gm.ngeoms
        for name, obstacle in self._obstacles.items():
            shape, placement = obstacle.geometry()
            gm.addGeometryObject(pin.GeometryObject(name, 0, 0, placement, shape))
        n = gm.ngeoms
        moving, fixed = np.meshgrid(np.arange(n_moving), np.arange(n_moving, n), indexing="ij")
        pairs.append(np.column_stack((moving.ravel(), fixed.ravel())))
        # one map for every pair: Pinocchio's addCollisionPair looks for a duplicate first,
        # which made a scene of a thousand obstacles take seconds; the map's pairs come in
        # row-major order (the robot's own are already: first < second, sorted)
        checked = np.zeros((n, n), dtype=bool)
        for rows in pairs:
            checked[rows[:, 0], rows[:, 1]] = True
        gm.setCollisionPairs(checked, True)
        return gm, np.argwhere(checked).astype(np.int64)

    @property
    def pairs(self) -> list[tuple[str, str]]:
        """Names of every checked pair."""
        names = [g.name for g in self.geometry_model.geometryObjects]
        return [(names[a], names[b]) for a, b in self.pair_bodies.tolist()]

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
