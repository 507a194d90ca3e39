"""Load a robot (URDF + SRDF) into Pinocchio: kinematics, collision bodies, joint groups.

``load_dual_arm()`` returns the generated dual-PUMA560; ``load_robot(urdf, srdf)`` loads any
serial revolute robot the same way, so the scene and planners work on a user's own robot.
XML input is screened before any parser sees it: size cap, no DTD or entity declarations
(no entity-expansion bombs), well-formed, root ``<robot>``.
"""

from __future__ import annotations

import re
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pinocchio as pin

from bpfps.errors import JointLimitError, ModelFileError, UnknownNameError, as_configuration
from bpfps.urdf.generate import DUAL_ARM_NAME, SINGLE_ARM_NAME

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
    try:
        size = path.stat().st_size
    except OSError as exc:
        raise ModelFileError(str(path), f"cannot read file ({exc.strerror})") from exc
    if size > MAX_XML_BYTES:
        raise ModelFileError(str(path), f"file is {size} bytes; at most {MAX_XML_BYTES} allowed")
    data = path.read_bytes()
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
        lower: lower limits, rad.
        upper: upper limits, rad.
    """

    name: str
    joints: tuple[str, ...]
    arms: tuple[str, ...]
    q_indices: np.ndarray
    joint_ids: tuple[int, ...]
    lower: np.ndarray
    upper: np.ndarray

    @property
    def size(self) -> int:
        return len(self.joints)

    def check(self, q: object, what: str = "configuration") -> np.ndarray:
        """Return ``q`` as a float vector of this group, or raise.

        Raises:
            ConfigurationShapeError, NonFiniteConfigurationError: wrong shape or NaN/inf.
            JointLimitError: a joint outside its range (names arm, joint, value, range).
        """
        arr = as_configuration(q, self.size, f"{what} of group {self.name!r}")
        bad = np.flatnonzero((arr < self.lower) | (arr > self.upper))
        if bad.size:
            i = int(bad[0])
            raise JointLimitError(
                self.arms[i], self.joints[i], float(arr[i]), self.lower[i], self.upper[i]
            )
        return arr


class RobotModel:
    """A Pinocchio model with its collision model and named joint groups.

    Attributes:
        name: robot name.
        model: ``pinocchio.Model`` (kinematics).
        collision_model: ``pinocchio.GeometryModel`` with the robot's bodies and the
            self/arm-arm collision pairs left after the SRDF disable list.
        groups: group name → :class:`JointGroup`.
        urdf_path, srdf_path: where it was loaded from.
    """

    def __init__(self, urdf_path: Path | str, srdf_path: Path | str | None = None) -> None:
        urdf_path = Path(urdf_path)
        _, urdf_root = read_xml(urdf_path, "robot")
        srdf_root = read_xml(srdf_path, "robot")[1] if srdf_path is not None else None
        try:
            model = pin.buildModelFromUrdf(str(urdf_path))
            collision_model = pin.buildGeomFromUrdf(model, str(urdf_path), pin.COLLISION)
        except (RuntimeError, ValueError) as exc:
            raise ModelFileError(str(urdf_path), f"Pinocchio could not load it: {exc}") from None
        for j in range(1, model.njoints):
            if model.joints[j].shortname() not in (
                "JointModelRZ",
                "JointModelRevoluteUnaligned",
                "JointModelRX",
                "JointModelRY",
            ):
                raise ModelFileError(
                    str(urdf_path),
                    f"joint {model.names[j]!r} is {model.joints[j].shortname()}; only revolute "
                    "joints with limits are supported",
                )
        collision_model.addAllCollisionPairs()
        if srdf_path is not None:
            try:
                pin.removeCollisionPairs(model, collision_model, str(srdf_path))
            except (RuntimeError, ValueError) as exc:
                raise ModelFileError(
                    str(srdf_path), f"Pinocchio could not read it: {exc}"
                ) from None
        self.name = urdf_root.get("name", urdf_path.stem)
        self.model = model
        self.collision_model = collision_model
        self.urdf_path = urdf_path
        self.srdf_path = Path(srdf_path) if srdf_path is not None else None
        self.groups: dict[str, JointGroup] = {}
        for name, joints in _srdf_groups(srdf_root, model).items():
            self.groups[name] = self._make_group(name, joints)
        if "all" not in self.groups:
            all_joints = [model.names[j] for j in range(1, model.njoints)]
            self.groups["all"] = self._make_group("all", all_joints)

    def _make_group(self, name: str, joints: list[str]) -> JointGroup:
        model = self.model
        ids = []
        for joint in joints:
            if not model.existJointName(joint):
                valid = [model.names[j] for j in range(1, model.njoints)]
                raise UnknownNameError(f"joint (in group {name!r})", joint, valid)
            ids.append(model.getJointId(joint))
        idx = np.array([model.joints[j].idx_q for j in ids], dtype=np.intp)
        arms = tuple(joint.split("_", 1)[0] if "_" in joint else name for joint in joints)
        return JointGroup(
            name=name,
            joints=tuple(joints),
            arms=arms,
            q_indices=idx,
            joint_ids=tuple(ids),
            lower=model.lowerPositionLimit[idx].copy(),
            upper=model.upperPositionLimit[idx].copy(),
        )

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
        if not (np.isfinite(lower) and np.isfinite(upper) and lower < upper):
            raise OptionError(f"limits of {joint}", (lower, upper), "finite with lower < upper")
        idx = self.model.joints[self.model.getJointId(joint)].idx_q
        self.model.lowerPositionLimit[idx] = lower
        self.model.upperPositionLimit[idx] = upper
        for name, group in list(self.groups.items()):
            self.groups[name] = self._make_group(name, list(group.joints))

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
        return joints

    return {name: resolve(name, ()) for name in raw}


def load_robot(urdf_path: Path | str, srdf_path: Path | str | None = None) -> RobotModel:
    """Load any serial revolute robot from URDF (+ optional SRDF)."""
    return RobotModel(urdf_path, srdf_path)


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
