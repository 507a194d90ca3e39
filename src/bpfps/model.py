"""Load a robot (URDF + SRDF) into Pinocchio: kinematics, collision bodies, joint groups.

``load_dual_arm()`` returns the generated dual-PUMA560; ``load_robot(urdf, srdf)`` loads any
serial revolute robot the same way, so the scene and planners work on a user's own robot.
XML input is screened before any parser sees it: size cap, no DTD or entity declarations
(no entity-expansion bombs), well-formed, root ``<robot>``.
"""

from __future__ import annotations

import hashlib
import math
import os
import re
import weakref
import xml.etree.ElementTree as ET
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pinocchio as pin

from bpfps.collision.bounds import bounding_capsules, convex_hulls, fitted_spheres, shape_points
from bpfps.errors import (
    JointLimitError,
    ModelFileError,
    OptionError,
    UnknownNameError,
    as_configuration,
    within,
)
from bpfps.files import NativeStderr, read_bytes
from bpfps.urdf.generate import DUAL_ARM_NAME, SINGLE_ARM_NAME
from bpfps.urdf.screen import MAX_JOINT_VALUE, screen_urdf

#: Largest URDF/SRDF file accepted, in bytes (the generated dual URDF is ≈ 20 kB).
MAX_XML_BYTES = 5_000_000

#: Folder of the committed, generated model files.
URDF_DIR = Path(__file__).resolve().parents[2] / "urdf"

_DTD = re.compile(rb"<!\s*(DOCTYPE|ENTITY)", re.IGNORECASE)


def read_xml(path: Path | str, root_tag: str) -> tuple[str, ET.Element]:
    """Read and screen an XML model file; return its text and parsed root.

    Raises:
        ModelFileError: missing file, too large, DTD/entity declarations, not well-formed,
            or a root element other than ``root_tag``.
    """
    path = Path(path)
    data = read_bytes(path, MAX_XML_BYTES)
    if _DTD.search(data):
        raise ModelFileError(
            str(path), "DOCTYPE/ENTITY declarations are not allowed (entity expansion)"
        )
    try:
        root = ET.fromstring(data)
    except ET.ParseError as exc:
        raise ModelFileError(str(path), f"not well-formed XML: {exc}") from None
    if root.tag != root_tag:
        raise ModelFileError(str(path), f"root element is <{root.tag}>, expected <{root_tag}>")
    return data.decode("utf-8", errors="replace"), root


@dataclass(frozen=True)
class JointGroup:
    """A named set of joints planned together (an SRDF group).

    Attributes:
        name: group name (``main``, ``slave``, ``both`` for the dual set-up).
        joints: joint names in configuration order.
        arms: for each joint, the arm it belongs to (its name prefix, or the group name).
        q_indices: indices of the joints in the full Pinocchio configuration vector.
        joint_ids: Pinocchio joint ids.
        lower: lower limits, rad (m for a prismatic joint).
        upper: upper limits, rad (m for a prismatic joint).
        prismatic: for each joint, True when it is prismatic (planned in metres: see
            ``RobotModel(plan_prismatic=...)``); empty: all revolute.
    """

    name: str
    joints: tuple[str, ...]
    arms: tuple[str, ...]
    q_indices: np.ndarray
    joint_ids: tuple[int, ...]
    lower: np.ndarray
    upper: np.ndarray
    prismatic: tuple[bool, ...] = ()

    @property
    def metres(self) -> np.ndarray:
        """(size,) bool: the joints whose values are metres (prismatic), not radians."""
        return np.array(self.prismatic or (False,) * self.size, dtype=bool)

    def unit(self, i: int) -> str:
        """The unit of joint ``i``'s value: "m" for a prismatic joint, else "rad"."""
        return "m" if self.metres[i] else "rad"

    @property
    def size(self) -> int:
        return len(self.joints)

    def check(self, q: object, what: str = "configuration") -> np.ndarray:
        """Return ``q`` as a float vector of this group, or raise.

        Raises:
            ConfigurationShapeError, NonFiniteConfigurationError: wrong shape or NaN/inf.
            JointLimitError: a joint outside its range (names arm, joint, value, range).
        """
        fast = within(q, self.size, self.lower, self.upper)
        if fast is not None:
            return fast
        arr = as_configuration(q, self.size, f"{what} of group {self.name!r}")
        out = (arr < self.lower) | (arr > self.upper)
        if out.any():
            i = int(np.flatnonzero(out)[0])
            raise JointLimitError(
                self.arms[i],
                self.joints[i],
                float(arr[i]),
                self.lower[i],
                self.upper[i],
                self.unit(i),
            )
        return arr


#: Pinocchio joint types that can be planned (revolute with limits).
REVOLUTE_TYPES = ("JointModelRZ", "JointModelRevoluteUnaligned", "JointModelRX", "JointModelRY")
#: Joint types locked automatically when no value is given (at 0 clipped into range).
AUTO_LOCKED_TYPES = (
    "JointModelPX",
    "JointModelPY",
    "JointModelPZ",
    "JointModelPrismaticUnaligned",
)


#: Most self-collision pairs a robot may leave checked after its SRDF (spherized Baxter:
#: 2,608 after MoveIt's rules).
MAX_SELF_PAIRS = 20_000

#: The values of ``RobotModel(self_collisions=...)``.
SELF_COLLISION_RULES = ("auto", "srdf")
#: The range (rad) continuous joints are planned in: revolute joints, no wrap-around.
CONTINUOUS_RANGE = (-math.pi, math.pi)


class RobotModel:
    """A Pinocchio model with its collision model and named joint groups.

    Any serial or branched robot of revolute joints loads, with its meshes: ``package://``
    URIs resolve against ``package_dirs`` and example-robot-data's own folder. Joints that
    are not planned -- prismatic fingers, a head, the other arm -- are locked at fixed
    values (:attr:`locked`) in a reduced model; prismatic joints are locked automatically
    (at 0 clipped into their range) when no value is given, unless ``plan_prismatic`` names
    them (a linear rail, a torso lift: planned in metres beside the revolute joints'
    radians). Continuous joints are planned within ``continuous_range``.

    Args:
        urdf_path: the URDF.
        srdf_path: its SRDF (groups, disabled collision pairs, named states), optional.
        package_dirs: folders that hold the packages ``package://`` URIs name.
        locked: joint name → value (rad or m) of joints to lock.
        convex: replace every mesh collision body by its convex hull (Qhull). Distances to
            a hull are 100-600× cheaper than to a mesh and never larger than to the mesh,
            so plans stay safe; they are more conservative near concave parts (UR5: the
            per-pair distance is up to 37 mm smaller, 11 mm at the 95th percentile).
        capsules: replace every moving robot body that is not a capsule or sphere (meshes,
            boxes, cylinders, ...) by a capsule that contains it (fitted along the body's
            principal axes, the smallest of the three), and every fixed one (a base) by a
            box that contains it; pairs on a joint and its child are then not checked
            (their capsules meet at the joint). The compiled kernel then covers the robot:
            each query is a few microseconds instead of Coal's 40-100 µs on hulls. Every
            capsule contains its body, so plans stay safe for the real geometry; they are
            more conservative still than hulls (a capsule fills the corners of a box or the
            concave side of a link), which can close narrow passages. Not with ``convex``.
        spheres: replace every moving robot body that is not a capsule or sphere by
            spheres that together contain its surface, this many a body on average, shared
            out by area (:func:`fitted_spheres`: each of a mesh's triangles, or of a hull's
            or primitive's faces, inside one sphere), and every fixed one by a box that
            contains it; pairs on a joint and its child are then
            not checked. The compiled kernel covers the robot, plans stay safe for the
            real geometry (containment), and the spheres' bulge beyond the bodies is the
            price (``docs/robots.md``, "Fitted spheres"). None (default): bodies as they
            are. With ``convex`` the hulls are fitted, else the meshes. Not with
            ``capsules``.
        groups: extra joint groups, name → joint names (added to the SRDF's).
        name: the robot's name (default: the URDF's).
        self_collisions: which robot pairs are checked. ``"auto"`` (default): the SRDF's
            disable list where it has one; where it has none (no SRDF, or one without
            ``<disable_collisions>``), MoveIt Setup Assistant's rules instead
            (:func:`default_disabled_pairs`: adjacent bodies, bodies in contact at the
            reference configuration, bodies in contact in 95 % of seeded random
            configurations), listed in :attr:`disabled_pairs`. ``"srdf"``: the SRDF's list
            only (every pair is checked without one).
        continuous_range: (lower, upper) rad of every continuous joint (default ±π),
            listed in :attr:`continuous_joints`.
        plan_prismatic: prismatic joints to plan (within their URDF limits, in metres)
            instead of locking them; their groups' distances, steps and speeds then mix
            metres with radians, one metre counted as one radian.

    Attributes:
        name: robot name.
        model: ``pinocchio.Model`` (kinematics; locked joints removed).
        collision_model: ``pinocchio.GeometryModel`` with the robot's bodies and the
            self/arm-arm collision pairs left after the SRDF disable list (pairs of bodies
            that locking made rigid to each other are dropped).
        groups: group name → :class:`JointGroup`.
        disabled_pairs: (body, body) → the rule that left it unchecked ("adjacent",
            "default", "always"), for ``self_collisions="auto"`` without an SRDF list.
        locked: joint name → the value it is locked at.
        continuous_joints: the URDF's continuous joints (planned within
            ``continuous_range``).
        renamed_joints: fixed joints renamed ``<name>_joint`` because a link has their
            name (Pinocchio cannot hold the other joints still otherwise), old → new.
        named_configurations: the SRDF's group states as full configurations.
        urdf_path, srdf_path, package_dirs: where it was loaded from.
    """

    def __init__(
        self,
        urdf_path: Path | str,
        srdf_path: Path | str | None = None,
        *,
        package_dirs: list[Path | str] | tuple[Path | str, ...] = (),
        locked: dict[str, float] | None = None,
        convex: bool = False,
        capsules: bool = False,
        spheres: int | None = None,
        groups: dict[str, list[str]] | None = None,
        name: str | None = None,
        self_collisions: str = "auto",
        continuous_range: tuple[float, float] = CONTINUOUS_RANGE,
        plan_prismatic: tuple[str, ...] | list[str] = (),
    ) -> None:
        if self_collisions not in SELF_COLLISION_RULES:
            raise OptionError("self_collisions", self_collisions, f"one of {SELF_COLLISION_RULES}")
        if convex and capsules:
            raise OptionError("capsules", capsules, "False when convex is True (one of them)")
        if spheres is not None and (
            isinstance(spheres, bool) or not isinstance(spheres, int) or not 1 <= spheres <= 64
        ):
            raise OptionError("spheres", spheres, "None or an int in 1..64 (spheres per body)")
        if spheres is not None and capsules:
            raise OptionError("spheres", spheres, "None when capsules is True (one of them)")
        urdf_path = Path(urdf_path)
        _, urdf_root = read_xml(urdf_path, "robot")
        srdf_root = read_xml(srdf_path, "robot")[1] if srdf_path is not None else None
        dirs = [str(Path(d)) for d in package_dirs] + _default_package_dirs()
        screen_urdf(urdf_root, urdf_path, dirs)
        self.continuous_joints = _bound_continuous(urdf_root, urdf_path, continuous_range)
        #: Fixed joints renamed because a link has the same name (old → new name).
        self.renamed_joints = _rename_shadowing_fixed_joints(urdf_root)
        edited = self.continuous_joints or self.renamed_joints
        if edited:
            _absolute_meshes(urdf_root, urdf_path)
        self._urdf_text = ET.tostring(urdf_root, encoding="unicode") if edited else None
        self.package_dirs = tuple(dirs)
        full, collision = self._build(pin.GeometryType.COLLISION, urdf_path)
        planned = _planned_prismatic(full, urdf_path, plan_prismatic, dict(locked or {}))
        lock = _locked_values(full, urdf_path, dict(locked or {}), planned)
        if srdf_path is not None:
            log = NativeStderr()
            try:
                with log:
                    pin.loadReferenceConfigurations(full, str(srdf_path), False)
            except (RuntimeError, ValueError) as exc:
                said = log.first_error()
                raise ModelFileError(
                    str(srdf_path),
                    f"Pinocchio could not read it: {_one_line(exc)}"
                    + (f" ({said})" if said else ""),
                ) from None
        named_full = {e.key(): np.array(e.data()) for e in full.referenceConfigurations}
        reference = pin.neutral(full)
        reference = np.clip(reference, full.lowerPositionLimit, full.upperPositionLimit)
        for joint, value in lock.items():
            reference[full.joints[full.getJointId(joint)].idx_q] = value
        if lock:
            ids = [full.getJointId(j) for j in lock]
            model, collision = pin.buildReducedModel(full, collision, ids, reference)
        else:
            model = full
        if model.nq == 0:
            raise ModelFileError(
                str(urdf_path),
                f"no revolute joint left to plan (locked: {sorted(lock)}; plan_prismatic "
                "names the prismatic ones to plan)",
            )
        if convex:
            collision = convex_hulls(collision)
        if capsules:
            collision = bounding_capsules(collision)
        if spheres is not None:
            collision = fitted_spheres(collision, spheres)
        collision.addAllCollisionPairs()
        if srdf_path is not None:
            log = NativeStderr()
            try:
                with log:
                    pin.removeCollisionPairs(model, collision, str(srdf_path), False)
            except (RuntimeError, ValueError) as exc:
                said = log.first_error()
                raise ModelFileError(
                    str(srdf_path),
                    f"Pinocchio could not read it: {_one_line(exc)}"
                    + (f" ({said})" if said else ""),
                ) from None
        _drop_rigid_pairs(collision)
        if len(collision.collisionPairs) > MAX_SELF_PAIRS:
            raise ModelFileError(
                str(urdf_path),
                f"{len(collision.collisionPairs)} self-collision pairs to check; at most "
                f"{MAX_SELF_PAIRS} allowed (disable pairs in an SRDF, or use fewer shapes)",
            )
        if capsules or spheres is not None:
            _drop_adjacent_pairs(model, collision)
        #: Pairs left unchecked by :func:`default_disabled_pairs` (name pair → rule).
        self.disabled_pairs: dict[tuple[str, str], str] = {}
        if self_collisions == "auto" and not _srdf_disables_pairs(srdf_root):
            self.disabled_pairs = default_disabled_pairs(
                model, collision, _reduce(full, model, reference)
            )
            names = {g.name: k for k, g in enumerate(collision.geometryObjects)}
            for a, b in self.disabled_pairs:
                collision.removeCollisionPair(pin.CollisionPair(names[a], names[b]))
        self.name = name or urdf_root.get("name", urdf_path.stem)
        self.model = model
        self.collision_model = collision
        self.locked = lock
        self.urdf_path = urdf_path
        self.srdf_path = Path(srdf_path) if srdf_path is not None else None
        self.convex = bool(convex)
        self.capsules = bool(capsules)
        #: Spheres fitted per body (None: the bodies as loaded), see :func:`fitted_spheres`.
        self.spheres = spheres
        self._visual_model: pin.GeometryModel | None = None
        self._scenes: weakref.WeakSet = weakref.WeakSet()  # told when the limits change
        #: Robot-side results of checker set-up, reused by every scene of this robot (the
        #: range-culled self pairs; keyed by group, ranges, the other joints and margin),
        #: and shared by every robot of this process with the same joints and bodies
        #: (:func:`robot_signature`: a scenario loaded again, another scene of a robot).
        self.signature = robot_signature(model, collision)
        self.checker_cache: dict[tuple, object] = _shared_checker_cache(self.signature)
        self._end_effectors = _srdf_end_effectors(srdf_root)
        self.named_configurations = {key: _reduce(full, model, q) for key, q in named_full.items()}
        self.groups: dict[str, JointGroup] = {}
        wanted = _srdf_groups(srdf_root, full)
        wanted.update({k: list(v) for k, v in (groups or {}).items()})
        for group_name, joints in wanted.items():
            kept = [j for j in joints if j not in lock]
            if kept:  # a group of locked joints only (Panda's "hand") is not plannable
                self.groups[group_name] = self._make_group(group_name, kept)
        if "all" not in self.groups:
            all_joints = [model.names[j] for j in range(1, model.njoints)]
            self.groups["all"] = self._make_group("all", all_joints)

    def _build(self, kind: pin.GeometryType, urdf_path: Path):
        """The full Pinocchio model and its ``kind`` bodies, from the file or, where
        continuous joints were bounded, from the edited text."""
        dirs = list(self.package_dirs)
        log = NativeStderr()
        try:
            with log:
                if self._urdf_text is None:
                    return pin.buildModelsFromUrdf(
                        str(urdf_path), package_dirs=dirs, geometry_types=kind
                    )
                full = pin.buildModelFromXML(self._urdf_text)
                geometry = pin.buildGeomFromUrdfString(
                    full, self._urdf_text, kind, package_dirs=dirs
                )
            return full, geometry
        except (RuntimeError, ValueError) as exc:
            raise ModelFileError(str(urdf_path), _load_message(exc, dirs, log)) from None

    @property
    def visual_model(self) -> pin.GeometryModel:
        """The visual bodies (loaded on first use; empty for robots without any)."""
        if self._visual_model is None:
            full, visual = self._build(pin.GeometryType.VISUAL, self.urdf_path)
            if self.locked:
                q = pin.neutral(full)
                q = np.clip(q, full.lowerPositionLimit, full.upperPositionLimit)
                for joint, value in self.locked.items():
                    q[full.joints[full.getJointId(joint)].idx_q] = value
                ids = [full.getJointId(j) for j in self.locked]
                _, visual = pin.buildReducedModel(full, visual, ids, q)
            self._visual_model = visual
        return self._visual_model

    def _make_group(self, name: str, joints: list[str]) -> JointGroup:
        model = self.model
        ids = []
        for joint in joints:
            if not model.existJointName(joint):
                valid = [model.names[j] for j in range(1, model.njoints)]
                raise UnknownNameError(f"joint (in group {name!r})", joint, valid)
            ids.append(model.getJointId(joint))
        idx = np.array([model.joints[j].idx_q for j in ids], dtype=np.intp)
        # an arm is a chain from the base: with several (two arms, Baxter), each is named
        # by its first joint's prefix (main, slave; left, right); with one, by the robot
        chains = {self._chain_root(j) for j in range(1, model.njoints)}
        roots = [self._chain_root(j) for j in ids]
        if len(chains) == 1:
            arms = tuple(self.name for _ in joints)
        else:
            arms = tuple(_prefix(model.names[r]) for r in roots)
        return JointGroup(
            name=name,
            joints=tuple(joints),
            arms=arms,
            q_indices=idx,
            joint_ids=tuple(ids),
            lower=model.lowerPositionLimit[idx].copy(),
            upper=model.upperPositionLimit[idx].copy(),
            prismatic=tuple(model.joints[j].shortname() in AUTO_LOCKED_TYPES for j in ids),
        )

    def _chain_root(self, joint_id: int) -> int:
        """The first joint of the chain ``joint_id`` is on (a child of the universe)."""
        j = joint_id
        while self.model.parents[j] != 0:
            j = self.model.parents[j]
        return j

    def tip_frames(self, group: str) -> list[tuple[str, str]]:
        """(arm, frame) of each chain's end in ``group``: the ``<arm>_flange`` frame where
        the robot has one, else the frame the SRDF names as end effector on that chain,
        else the frame on the chain's last joint farthest from that joint."""
        g = self.group(group)
        model = self.model
        out: list[tuple[str, str]] = []
        last: dict[str, int] = {}
        for arm, j in zip(g.arms, g.joint_ids, strict=True):
            last[arm] = j  # joints are in chain order
        for arm, j in last.items():
            flange = f"{arm}_flange"
            if model.existFrame(flange):
                out.append((arm, flange))
                continue
            if model.existFrame("flange") and len(last) == 1:
                out.append((arm, "flange"))
                continue
            effector = next(
                (
                    f
                    for f in self._end_effectors
                    if model.existFrame(f) and _on_chain(model, model.getFrameId(f), j)
                ),
                None,
            )
            if effector is not None:
                out.append((arm, effector))
                continue
            frames = [f for f in model.frames if f.parentJoint == j]
            bodies = [f for f in frames if f.type == pin.FrameType.BODY] or frames
            far = max(bodies, key=lambda f: float(np.linalg.norm(f.placement.translation)))
            out.append((arm, far.name))
        return out

    def group(self, name: str) -> JointGroup:
        """The joint group called ``name``.

        Raises:
            UnknownNameError: no such group (the message lists the groups).
        """
        try:
            return self.groups[name]
        except KeyError:
            raise UnknownNameError("group", name, self.groups) from None

    def frame_id(self, name: str) -> int:
        """Pinocchio id of the frame called ``name``.

        Raises:
            UnknownNameError: no such frame (the message lists the frames).
        """
        if not self.model.existFrame(name):
            raise UnknownNameError("frame", name, [f.name for f in self.model.frames])
        return self.model.getFrameId(name)

    def with_limits(self, joint: str, lower: float, upper: float) -> None:
        """Change one joint's range (radians), e.g. a scenario's documented widening.

        Raises:
            UnknownNameError: no such joint.
            OptionError: lower >= upper or not finite.
        """
        from bpfps.errors import OptionError

        if not self.model.existJointName(joint):
            valid = [self.model.names[j] for j in range(1, self.model.njoints)]
            raise UnknownNameError("joint", joint, valid)
        if not (-MAX_JOINT_VALUE <= lower < upper <= MAX_JOINT_VALUE):
            raise OptionError(
                f"limits of {joint}",
                (lower, upper),
                f"lower < upper, both within ±{MAX_JOINT_VALUE:g} rad",
            )
        idx = self.model.joints[self.model.getJointId(joint)].idx_q
        self.model.lowerPositionLimit[idx] = lower
        self.model.upperPositionLimit[idx] = upper
        for name, group in list(self.groups.items()):
            self.groups[name] = self._make_group(name, list(group.joints))
        for scene in list(self._scenes):  # their checkers test the old ranges: stale now
            scene._changed()

    def neutral(self) -> np.ndarray:
        """The full configuration with every joint at 0 (clipped into its range)."""
        return np.clip(
            np.zeros(self.model.nq), self.model.lowerPositionLimit, self.model.upperPositionLimit
        )


def _srdf_groups(root: ET.Element | None, model: pin.Model) -> dict[str, list[str]]:
    """Joint lists of the SRDF's groups (``<joint>`` entries and nested ``<group>``s)."""
    if root is None:
        return {}
    raw = {g.get("name", ""): g for g in root.findall("group")}

    def resolve(name: str, seen: tuple[str, ...]) -> list[str]:
        if name in seen:
            raise ModelFileError("SRDF", f"group {name!r} includes itself")
        if name not in raw:
            raise UnknownNameError("SRDF group", name, raw)
        joints: list[str] = []
        for child in raw[name]:
            if child.tag == "joint":
                joints.append(child.get("name", ""))
            elif child.tag == "group":
                joints.extend(resolve(child.get("name", ""), (*seen, name)))
            elif child.tag == "chain":
                joints.extend(_chain(model, child.get("base_link", ""), child.get("tip_link", "")))
        return joints

    out = {}
    for name in raw:
        joints = resolve(name, ())
        # groups naming joints this model lacks (e.g. Baxter's "baxter/…" names) are skipped
        if joints and all(model.existJointName(j) for j in joints):
            out[name] = list(dict.fromkeys(joints))  # a joint named twice (kinova) counts once
    return out


def _chain(model: pin.Model, base_link: str, tip_link: str) -> list[str]:
    """The joints from ``base_link`` to ``tip_link`` (an SRDF ``<chain>``), base first."""
    for link in (base_link, tip_link):
        if not model.existFrame(link):
            return [f"<unknown link {link}>"]
    base = model.frames[model.getFrameId(base_link)].parentJoint
    j = model.frames[model.getFrameId(tip_link)].parentJoint
    joints = []
    while j > 0 and j != base:
        joints.append(model.names[j])
        j = model.parents[j]
    return joints[::-1]


def _prefix(name: str) -> str:
    return name.split("_", 1)[0] if "_" in name else name


def _on_chain(model: pin.Model, frame_id: int, joint_id: int) -> bool:
    """Whether the frame moves with ``joint_id`` (hangs on it or on a joint below it)."""
    j = model.frames[frame_id].parentJoint
    while j > 0:
        if j == joint_id:
            return True
        j = model.parents[j]
    return False


def _srdf_end_effectors(root: ET.Element | None) -> list[str]:
    if root is None:
        return []
    return [e.get("parent_link", "") for e in root.findall("end_effector")]


def _default_package_dirs() -> list[str]:
    """example-robot-data's ``share`` folder, where its ``package://`` URIs resolve."""
    try:
        from example_robot_data import robots_loader
    except ImportError:
        return []
    try:
        robots = Path(robots_loader.getModelPath("panda_description/urdf/panda.urdf"))
    except (OSError, ValueError):
        return []
    return [str(robots.resolve().parents[1])]


def _load_message(exc: Exception, dirs: list[str], log: NativeStderr) -> str:
    """One line: Pinocchio's error and what the C++ loggers said (urdfdom, assimp)."""
    lines = [line.strip() for line in str(exc).splitlines() if line.strip()]
    said = log.first_error()
    text = lines[0] if lines else type(exc).__name__
    message = [line for line in lines if line.startswith("message:")]
    if message:  # Coal's mesh loader: a source location, then "message: ..."
        detail = " ".join(line for line in lines[lines.index(message[0]) + 1 :])
        text = message[0].removeprefix("message:").strip() + (f": {detail}" if detail else "")
    elif said and said not in text:
        text = f"{text} ({said})"
    if "could not be found" in text:
        return f"Pinocchio could not load it: {text} (searched package_dirs {dirs})"
    return f"Pinocchio could not load it: {text}"


def _one_line(exc: Exception) -> str:
    lines = [line.strip() for line in str(exc).splitlines() if line.strip()]
    return lines[0] if lines else type(exc).__name__


def _planned_prismatic(
    model: pin.Model, urdf_path: Path, names: object, locked: dict[str, float]
) -> frozenset[str]:
    """The validated ``plan_prismatic`` names: prismatic joints of the model, not locked."""
    if isinstance(names, str) or not isinstance(names, tuple | list):
        raise OptionError("plan_prismatic", names, "a list of prismatic joint names")
    out = set()
    for name in names:
        if not isinstance(name, str) or not model.existJointName(name):
            valid = [
                model.names[j]
                for j in range(1, model.njoints)
                if model.joints[j].shortname() in AUTO_LOCKED_TYPES
            ]
            raise UnknownNameError("prismatic joint to plan", str(name), valid)
        kind = model.joints[model.getJointId(name)].shortname()
        if kind not in AUTO_LOCKED_TYPES:
            raise ModelFileError(
                str(urdf_path), f"plan_prismatic names {name!r}, which is {kind}, not prismatic"
            )
        if name in locked:
            raise OptionError(f"plan_prismatic {name!r}", name, "a joint that is not locked too")
        out.add(name)
    return frozenset(out)


def _locked_values(
    model: pin.Model,
    urdf_path: Path,
    locked: dict[str, float],
    planned: frozenset[str] = frozenset(),
) -> dict:
    """Validated joint → value to lock: the given ones, plus prismatic joints not given and
    not ``planned``."""
    out = {}
    for joint, value in locked.items():
        if not model.existJointName(joint):
            valid = [model.names[j] for j in range(1, model.njoints)]
            raise UnknownNameError("joint to lock", joint, valid)
        jm = model.joints[model.getJointId(joint)]
        if jm.nq != 1:
            raise ModelFileError(
                str(urdf_path), f"joint {joint!r} ({jm.shortname()}) cannot be locked by value"
            )
        lo, hi = model.lowerPositionLimit[jm.idx_q], model.upperPositionLimit[jm.idx_q]
        try:
            number = float(value)
        except (TypeError, ValueError):
            raise OptionError(f"locked value of {joint}", value, "a number") from None
        if not (np.isfinite(number) and lo <= number <= hi):
            unit = "rad" if jm.shortname() in REVOLUTE_TYPES else "m"
            raise JointLimitError("locked", joint, number, lo, hi, unit)
        out[joint] = number
    for j in range(1, model.njoints):
        name, kind = model.names[j], model.joints[j].shortname()
        if name in out or name in planned or kind in REVOLUTE_TYPES:
            continue
        if kind in AUTO_LOCKED_TYPES:
            idx = model.joints[j].idx_q
            lo, hi = model.lowerPositionLimit[idx], model.upperPositionLimit[idx]
            out[name] = float(np.clip(0.0, lo, hi))
            continue
        raise ModelFileError(
            str(urdf_path),
            f"joint {name!r} is {kind}; planned joints must be revolute (continuous ones are "
            "planned within continuous_range) or prismatic (locked); a floating or planar "
            "joint cannot be planned here",
        )
    return out


#: Bytes no other process has: a signature made unique with them is never found on disk.
_PROCESS_NONCE = os.urandom(16)


def robot_signature(model: pin.Model, collision: pin.GeometryModel) -> bytes:
    """A digest of everything a robot's checker set-up depends on: each joint's name,
    type, parent, placement and range, and each body's name, joint, placement and shape
    (its kind, sizes and points). Two robots with the same signature have the same
    range-culled pairs, whatever objects they are (in this process, and through
    :mod:`bpfps.store` in later ones)."""
    import coal

    digest = hashlib.blake2b(digest_size=20)
    for j in range(1, model.njoints):
        joint = model.joints[j]
        digest.update(f"{model.names[j]}|{joint.shortname()}|{model.parents[j]}|".encode())
        digest.update(model.jointPlacements[j].homogeneous.tobytes())
    digest.update(np.asarray(model.lowerPositionLimit, dtype=np.float64).tobytes())
    digest.update(np.asarray(model.upperPositionLimit, dtype=np.float64).tobytes())
    for g in collision.geometryObjects:
        shape = g.geometry
        digest.update(f"{g.name}|{g.parentJoint}|{type(shape).__name__}|".encode())
        digest.update(g.placement.homogeneous.tobytes())
        digest.update(np.asarray(g.meshScale, dtype=np.float64).tobytes())
        if isinstance(shape, coal.Capsule | coal.Cylinder | coal.Cone):
            sizes = [shape.radius, shape.halfLength]
        elif isinstance(shape, coal.Sphere):
            sizes = [shape.radius]
        elif isinstance(shape, coal.Box):
            sizes = list(shape.halfSide)
        else:
            sizes = []
        digest.update(np.asarray(sizes, dtype=np.float64).tobytes())
        if isinstance(shape, coal.BVHModelBase | coal.ConvexBase):
            digest.update(shape_points(shape).tobytes())
        elif not sizes:  # a shape whose sizes this does not read: never shared (nor stored)
            digest.update(_PROCESS_NONCE + str(id(shape)).encode())
    return digest.digest()


#: The robot-side checker caches of this process, by :func:`robot_signature` (at most
#: :data:`_SHARED_KEPT` robots, the oldest dropped first).
_SHARED_CACHES: dict[bytes, dict] = {}
_SHARED_KEPT = 32


def _shared_checker_cache(key: bytes) -> dict:
    if key not in _SHARED_CACHES and len(_SHARED_CACHES) >= _SHARED_KEPT:
        _SHARED_CACHES.pop(next(iter(_SHARED_CACHES)))
    return _SHARED_CACHES.setdefault(key, {})


def _drop_pairs(collision: pin.GeometryModel, between: Callable[[int, int], bool]) -> None:
    """Remove the pairs whose bodies' parent joints satisfy ``between(joint_a, joint_b)``
    (the index pairs are copied first: removing while iterating corrupts the list)."""
    objects = collision.geometryObjects
    dropped = [
        (cp.first, cp.second)
        for cp in list(collision.collisionPairs)
        if between(objects[cp.first].parentJoint, objects[cp.second].parentJoint)
    ]
    for a, b in dropped:
        collision.removeCollisionPair(pin.CollisionPair(a, b))


def _bound_continuous(
    root: ET.Element, urdf_path: Path, bounds: tuple[float, float]
) -> tuple[str, ...]:
    """Make every continuous joint of the parsed URDF a revolute one within ``bounds``
    (in place; relative mesh paths made absolute, since the edited text has no folder);
    return their names.

    Raises:
        OptionError: ``bounds`` is not two finite numbers, lower < upper.
    """
    try:
        lo, hi = (float(b) for b in bounds)
    except (TypeError, ValueError):
        raise OptionError("continuous_range", bounds, "(lower, upper) in rad") from None
    if not (math.isfinite(lo) and math.isfinite(hi) and lo < hi):
        raise OptionError("continuous_range", bounds, "finite (lower, upper), lower < upper")
    joints = [j for j in root.iter("joint") if j.get("type") == "continuous"]
    for joint in joints:
        joint.set("type", "revolute")
        limit = joint.find("limit")
        if limit is None:
            limit = ET.SubElement(joint, "limit", {"effort": "0", "velocity": "0"})
        limit.set("lower", repr(lo))
        limit.set("upper", repr(hi))
    return tuple(j.get("name", "") for j in joints)


def _absolute_meshes(root: ET.Element, urdf_path: Path) -> None:
    """Make relative mesh paths of the parsed URDF absolute (in place): the edited text
    that Pinocchio then reads has no folder."""
    for mesh in root.iter("mesh"):
        name = mesh.get("filename", "")
        if name and "://" not in name and not Path(name).is_absolute():
            mesh.set("filename", str((urdf_path.parent / name).resolve()))


def _rename_shadowing_fixed_joints(root: ET.Element) -> dict[str, str]:
    """Rename (in place) every fixed joint that has a link's name to ``<name>_joint`` (with
    a number when that is taken too); return old → new names.

    URDF allows a joint and a link to share a name (VAMP's spherized Baxter has
    ``left_hand`` for both), but Pinocchio then has two frames of that name, and
    ``buildReducedModel`` -- how a checker holds the other joints still -- refuses to pick
    one. A fixed joint is never planned, so only its frame's name changes."""
    links = {link.get("name") for link in root.iter("link")}
    taken = links | {joint.get("name") for joint in root.iter("joint")}
    renamed: dict[str, str] = {}
    for joint in root.iter("joint"):
        name = joint.get("name")
        if joint.get("type") != "fixed" or name not in links:
            continue
        new, k = f"{name}_joint", 1
        while new in taken:
            k += 1
            new = f"{name}_joint{k}"
        taken.add(new)
        joint.set("name", new)
        renamed[name] = new
    return renamed


#: Random configurations sampled by :func:`default_disabled_pairs` (seeded, fixed).
SELF_COLLISION_SAMPLES = 1000
#: A pair in contact in at least this share of the samples is "always" in contact.
ALWAYS_IN_CONTACT_FRACTION = 0.95
#: Bodies closer than this (m) count as in contact (above every shipped safety margin).
CONTACT_DISTANCE_M = 0.01


def _srdf_disables_pairs(root: ET.Element | None) -> bool:
    return root is not None and root.find("disable_collisions") is not None


def default_disabled_pairs(
    model: pin.Model,
    collision: pin.GeometryModel,
    reference: np.ndarray,
    samples: int = SELF_COLLISION_SAMPLES,
    seed: int = 0,
) -> dict[tuple[str, str], str]:
    """The robot pairs MoveIt Setup Assistant would disable, for robots whose SRDF lists
    none: ``"adjacent"`` (bodies on a joint and its child, the base on the universe
    included), ``"default"`` (in collision at ``reference``: a folded rest pose) and
    ``"always"`` (within :data:`CONTACT_DISTANCE_M` in at least
    :data:`ALWAYS_IN_CONTACT_FRACTION` of ``samples`` configurations drawn uniformly within
    the joint limits from ``numpy.random.default_rng(seed)``; with a safety margin such a
    pair would refuse almost every state). Without them a hull robot whose neighbouring
    links overlap at their joints has no valid configuration at all.

    Returns:
        (body, body) name pair → rule, for the pairs of ``collision`` to drop.
    """
    objects = collision.geometryObjects
    pairs = [(cp.first, cp.second) for cp in list(collision.collisionPairs)]
    parents = model.parents
    out: dict[tuple[str, str], str] = {}
    rest = []
    for k, (a, b) in enumerate(pairs):
        ja, jb = objects[a].parentJoint, objects[b].parentJoint
        if _adjacent(parents, ja, jb):
            out[(objects[a].name, objects[b].name)] = "adjacent"
        else:
            rest.append(k)
    if not rest:
        return out
    data, gdata = model.createData(), pin.GeometryData(collision)

    def distances(q: np.ndarray) -> np.ndarray:
        pin.computeDistances(model, data, collision, gdata, q)
        return np.array([gdata.distanceResults[k].min_distance for k in rest])

    at_reference = distances(reference) <= 0.0
    rng = np.random.default_rng(seed)
    lower, upper = model.lowerPositionLimit, model.upperPositionLimit
    hits = np.zeros(len(rest))
    for _ in range(samples):
        hits += distances(rng.uniform(lower, upper)) < CONTACT_DISTANCE_M
    for m, k in enumerate(rest):
        a, b = pairs[k]
        if at_reference[m]:
            out[(objects[a].name, objects[b].name)] = "default"
        elif hits[m] >= ALWAYS_IN_CONTACT_FRACTION * samples:
            out[(objects[a].name, objects[b].name)] = "always"
    return out


def _drop_adjacent_pairs(model: pin.Model, collision: pin.GeometryModel) -> None:
    """Remove pairs whose bodies sit on a joint and its child (MoveIt's "adjacent" rule):
    their capsules overlap at the shared joint by construction."""
    parents = model.parents
    _drop_pairs(collision, lambda a, b: bool(a and b and _adjacent(parents, a, b)))


def _adjacent(parents, a: int, b: int) -> bool:
    """Whether joints ``a`` and ``b`` are a joint and its child (MoveIt's "adjacent")."""
    return parents[a] == b or parents[b] == a


def _drop_rigid_pairs(collision: pin.GeometryModel) -> None:
    """Remove pairs whose two bodies sit on the same joint (rigid to each other)."""
    _drop_pairs(collision, lambda a, b: a == b)


def _reduce(full: pin.Model, reduced: pin.Model, q: np.ndarray) -> np.ndarray:
    """A full-model configuration as a configuration of the reduced model."""
    out = pin.neutral(reduced)
    for j in range(1, reduced.njoints):
        name = reduced.names[j]
        if full.existJointName(name):
            src = full.joints[full.getJointId(name)]
            dst = reduced.joints[j]
            out[dst.idx_q : dst.idx_q + dst.nq] = q[src.idx_q : src.idx_q + src.nq]
    return out


def load_robot(urdf_path: Path | str, srdf_path: Path | str | None = None, **options) -> RobotModel:
    """Load a robot from URDF (+ optional SRDF); ``options`` as :class:`RobotModel`'s
    (``package_dirs``, ``locked``, ``plan_prismatic``, ``convex``, ``groups``, ``name``)."""
    return RobotModel(urdf_path, srdf_path, **options)


#: example-robot-data robots known to work here: name → (URDF, SRDF) under its robots/.
EXAMPLE_ROBOTS = {
    "panda": ("panda_description/urdf/panda.urdf", "panda_description/srdf/panda.srdf"),
    "ur5": ("ur_description/urdf/ur5_robot.urdf", "ur_description/srdf/ur5.srdf"),
    "ur10": ("ur_description/urdf/ur10_robot.urdf", "ur_description/srdf/ur5.srdf"),
    "baxter": (
        "baxter_description/urdf/baxter.urdf",
        "baxter_description/srdf/baxter_manipulation.srdf",
    ),
}


def example_robot_files(name: str) -> tuple[Path, Path | None]:
    """(URDF, SRDF) of an example-robot-data robot (:data:`EXAMPLE_ROBOTS`, or any
    loader name of ``example_robot_data.robots_loader.ROBOTS``).

    Raises:
        UnknownNameError: not an example-robot-data robot.
        ModelFileError: example-robot-data is not installed.
    """
    try:
        from example_robot_data import robots_loader
    except ImportError:
        raise ModelFileError(name, "example-robot-data is not installed") from None
    if name in EXAMPLE_ROBOTS:
        urdf_rel, srdf_rel = EXAMPLE_ROBOTS[name]
        robots = Path(robots_loader.getModelPath(urdf_rel)).resolve()
        return robots / urdf_rel, robots / srdf_rel
    if name not in robots_loader.ROBOTS:
        raise UnknownNameError(
            "example-robot-data robot",
            name,
            sorted(set(EXAMPLE_ROBOTS) | set(robots_loader.ROBOTS)),
        )
    loader = robots_loader.ROBOTS[name]
    urdf_rel = str(Path(loader.path) / loader.urdf_subpath / loader.urdf_filename)
    robots = Path(robots_loader.getModelPath(urdf_rel)).resolve()
    srdf = (
        robots / loader.path / loader.srdf_subpath / loader.srdf_filename
        if loader.srdf_filename
        else None
    )
    return robots / urdf_rel, srdf


def load_example_robot(name: str, **options) -> RobotModel:
    """Load an example-robot-data robot (meshes resolved, prismatic joints locked);
    ``options`` as :class:`RobotModel`'s."""
    urdf, srdf = example_robot_files(name)
    return RobotModel(urdf, srdf, **options)


#: The spherized robots shipped with bpfps (VAMP's; see ``robots/NOTICE.md``): name →
#: (URDF, SRDF) file names in the package's ``robots`` folder.
SPHERIZED_ROBOTS = {
    "panda": ("panda_spheres.urdf", "panda_spheres.srdf"),
    "baxter": ("baxter_spheres.urdf", "baxter_spheres.srdf"),
}


def load_spherized_robot(name: str, **options) -> RobotModel:
    """Load a shipped spherized robot: the Panda (59 collision spheres) or Baxter (75),
    as VAMP and MotionBenchMaker plan them. Every body is a sphere, so the compiled kernel
    covers it as it is; ``options`` as :class:`RobotModel`'s.

    Raises:
        UnknownNameError: not one of :data:`SPHERIZED_ROBOTS`.
    """
    if name not in SPHERIZED_ROBOTS:
        raise UnknownNameError("spherized robot", name, sorted(SPHERIZED_ROBOTS))
    from importlib import resources

    folder = Path(str(resources.files("bpfps") / "robots"))
    urdf, srdf = SPHERIZED_ROBOTS[name]
    return RobotModel(folder / urdf, folder / srdf, **options)


def load_dual_arm(model_dir: Path | str | None = None) -> RobotModel:
    """Load the generated dual-PUMA560 (groups ``main``, ``slave``, ``both``).

    Args:
        model_dir: folder holding ``dual_puma560.urdf``/``.srdf``; default: the committed
            ``urdf/`` folder, or freshly generated files when that is not available.
    """
    return _load_generated(DUAL_ARM_NAME, model_dir)


def load_single_arm(model_dir: Path | str | None = None) -> RobotModel:
    """Load the generated single PUMA560 (group ``arm``)."""
    return _load_generated(SINGLE_ARM_NAME, model_dir)


def _load_generated(name: str, model_dir: Path | str | None) -> RobotModel:
    folder = Path(model_dir) if model_dir is not None else URDF_DIR
    urdf, srdf = folder / f"{name}.urdf", folder / f"{name}.srdf"
    if model_dir is None and not urdf.exists():  # installed without the repository
        import tempfile

        from bpfps.urdf.generate import write_model_files

        folder = Path(tempfile.mkdtemp(prefix="bpfps-urdf-"))
        write_model_files(folder)
        urdf, srdf = folder / f"{name}.urdf", folder / f"{name}.srdf"
    return RobotModel(urdf, srdf)
