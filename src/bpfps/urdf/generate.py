"""Generate URDF and SRDF text for one PUMA560 and for the dual-PUMA560 set-up.

Frame layout (the usual DH-to-URDF mapping): the URDF link ``<p>link<i>`` is the DH frame
i−1 rotated by θi, so joint i rotates about its parent's z axis and carries no offset of its
own; the fixed part ``Tz(di)·Tx(ai)·Rx(αi)`` of row i becomes the origin of joint i+1, and of
the fixed joint to ``<p>flange`` for row 6. The flange frame is therefore exactly the DH
frame 6.

Mirror convention (SPEC §2): the slave is the main arm reflected across the plane y = 0 by
M = diag(1, −1, 1). Since M·Rz(θ)·M = Rz(−θ) and M·Rx(α)·M = Rx(−α) while M leaves
translations along x and z alone, the slave has joint axes −z and twists −αi, and equal
joint values give mirror-image poses: FK_slave(q) = M·FK_main(q)·M.

Collision bodies: a capsule on each DH link with length, spanning the segment from the
origin of frame i−1 to the origin of frame i (in the URDF link i frame: from (0, 0, 0) to
(ai, 0, di)), plus the wrist/tool capsule on link 6. They are written as ``<cylinder>``
collision elements marked ``<collision_checking><capsule/>``, which Pinocchio loads as Coal
capsules (and other URDF readers still read as cylinders).
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from dataclasses import dataclass, field
from pathlib import Path

from bpfps.files import write_text_atomically
from bpfps.urdf.dh import (
    DEFAULT_LINK_RADII_M,
    DEFAULT_TOOL_LENGTH_M,
    DEFAULT_TOOL_RADIUS_M,
    PUMA560_DH,
    PUMA560_MASSES_KG,
    DHRow,
)

#: Joint velocity limit written into the URDF, rad/s (a conservative PUMA560 figure).
DEFAULT_VELOCITY_LIMIT = 2.0
#: Joint effort limit written into the URDF, N·m (unused by the planners).
DEFAULT_EFFORT_LIMIT = 100.0

SINGLE_ARM_NAME = "puma560"
DUAL_ARM_NAME = "dual_puma560"


@dataclass(frozen=True)
class CollisionSpec:
    """Collision bodies of one arm.

    Attributes:
        link_radii_m: capsule radius per DH link index (1–6) that gets a capsule, in metres.
            Links with zero length cannot carry a capsule.
        tool_length_m: length of the wrist/tool capsule along z6, in metres (0: none).
        tool_radius_m: radius of the wrist/tool capsule, in metres.
    """

    link_radii_m: dict[int, float] = field(default_factory=lambda: dict(DEFAULT_LINK_RADII_M))
    tool_length_m: float = DEFAULT_TOOL_LENGTH_M
    tool_radius_m: float = DEFAULT_TOOL_RADIUS_M

    def __post_init__(self) -> None:
        from bpfps.errors import OptionError

        for link, radius in self.link_radii_m.items():
            if link not in range(1, 7):
                raise OptionError("link_radii_m key", link, "a DH link index 1..6")
            if PUMA560_DH[link - 1].length == 0.0:
                raise OptionError(
                    f"link_radii_m[{link}]", radius, "only links with length (2, 3, 4)"
                )
            if not (math.isfinite(radius) and radius > 0.0):
                raise OptionError(f"link_radii_m[{link}]", radius, "a finite radius > 0 m")
        if not (math.isfinite(self.tool_length_m) and self.tool_length_m >= 0.0):
            raise OptionError("tool_length_m", self.tool_length_m, "finite, >= 0 m")
        if not (math.isfinite(self.tool_radius_m) and self.tool_radius_m > 0.0):
            raise OptionError("tool_radius_m", self.tool_radius_m, "finite, > 0 m")


def _num(x: float) -> str:
    # the shortest text that reads back as the same double: limits given in degrees then
    # convert to exactly the bounds the URDF holds (15 digits left -225° just outside)
    text = repr(float(x))
    if text.endswith(".0"):
        text = text[:-2]
    return "0" if text in ("-0", "0") else text


def _vec(*xs: float) -> str:
    return " ".join(_num(x) for x in xs)


def _origin(parent: ET.Element, xyz: tuple[float, float, float], rpy=(0.0, 0.0, 0.0)) -> None:
    ET.SubElement(parent, "origin", xyz=_vec(*xyz), rpy=_vec(*rpy))


def _inertial(link: ET.Element, mass: float) -> None:
    inertial = ET.SubElement(link, "inertial")
    _origin(inertial, (0.0, 0.0, 0.0))
    ET.SubElement(inertial, "mass", value=_num(mass))
    i = _num(0.01 * mass)
    ET.SubElement(inertial, "inertia", ixx=i, ixy="0", ixz="0", iyy=i, iyz="0", izz=i)


def _capsule(
    link: ET.Element,
    name: str,
    start: tuple[float, float, float],
    end: tuple[float, float, float],
    radius: float,
) -> str:
    """Add a capsule from ``start`` to ``end`` (both in the link frame, in the x–z plane)."""
    dx, dy, dz = (e - s for s, e in zip(start, end, strict=True))
    if abs(dy) > 0.0:
        raise ValueError("capsule axes are generated in the link's x-z plane")
    length = math.hypot(dx, dz)
    centre = tuple((s + e) / 2.0 for s, e in zip(start, end, strict=True))
    pitch = math.atan2(dx, dz)  # Ry(pitch) maps z onto the capsule axis
    for tag in ("visual", "collision"):
        element = ET.SubElement(link, tag, name=name)
        _origin(element, centre, (0.0, pitch, 0.0))
        geometry = ET.SubElement(element, "geometry")
        ET.SubElement(geometry, "cylinder", radius=_num(radius), length=_num(length))
    return name


def _add_arm(
    robot: ET.Element,
    parent: str,
    prefix: str,
    base_xyz: tuple[float, float, float],
    mirrored: bool,
    collision: CollisionSpec,
) -> None:
    sign = -1.0 if mirrored else 1.0
    base = f"{prefix}base"
    ET.SubElement(robot, "link", name=base)
    joint = ET.SubElement(robot, "joint", name=f"{prefix}base_joint", type="fixed")
    ET.SubElement(joint, "parent", link=parent)
    ET.SubElement(joint, "child", link=base)
    _origin(joint, base_xyz)

    previous: DHRow | None = None
    previous_link = base
    for i, row in enumerate(PUMA560_DH, start=1):
        link_name = f"{prefix}link{i}"
        link = ET.SubElement(robot, "link", name=link_name)
        _inertial(link, PUMA560_MASSES_KG[i - 1])
        capsules: list[str] = []
        if i in collision.link_radii_m:
            capsules.append(
                _capsule(
                    link,
                    f"{link_name}_capsule",
                    (0.0, 0.0, 0.0),
                    (row.a, 0.0, row.d),
                    collision.link_radii_m[i],
                )
            )
        if i == 6 and collision.tool_length_m > 0.0:
            capsules.append(
                _capsule(
                    link,
                    f"{prefix}tool_capsule",
                    (0.0, 0.0, 0.0),
                    (0.0, 0.0, collision.tool_length_m),
                    collision.tool_radius_m,
                )
            )
        if capsules:
            checking = ET.SubElement(link, "collision_checking")
            for name in capsules:
                ET.SubElement(checking, "capsule", name=name)

        joint = ET.SubElement(robot, "joint", name=f"{prefix}joint{i}", type="revolute")
        ET.SubElement(joint, "parent", link=previous_link)
        ET.SubElement(joint, "child", link=link_name)
        if previous is None:
            _origin(joint, (0.0, 0.0, 0.0))
        else:
            _origin(
                joint,
                (previous.a, 0.0, previous.d),
                (sign * math.radians(previous.alpha_deg), 0, 0),
            )
        ET.SubElement(joint, "axis", xyz=_vec(0.0, 0.0, sign))
        ET.SubElement(
            joint,
            "limit",
            lower=_num(math.radians(row.lower_deg)),
            upper=_num(math.radians(row.upper_deg)),
            effort=_num(DEFAULT_EFFORT_LIMIT),
            velocity=_num(DEFAULT_VELOCITY_LIMIT),
        )
        previous, previous_link = row, link_name

    assert previous is not None
    flange = f"{prefix}flange"
    ET.SubElement(robot, "link", name=flange)
    joint = ET.SubElement(robot, "joint", name=f"{prefix}flange_joint", type="fixed")
    ET.SubElement(joint, "parent", link=previous_link)
    ET.SubElement(joint, "child", link=flange)
    _origin(joint, (previous.a, 0.0, previous.d), (sign * math.radians(previous.alpha_deg), 0, 0))


def _to_text(root: ET.Element, comment: str) -> str:
    ET.indent(root, space="  ")
    body = ET.tostring(root, encoding="unicode")
    return f'<?xml version="1.0"?>\n<!-- {comment} -->\n{body}\n'


_GENERATED = "Generated by `bpfps urdf` from the paper's DH table; do not edit by hand."


def arm_urdf(collision: CollisionSpec | None = None) -> str:
    """URDF text of one PUMA560 with its base at the world origin (joint names ``joint1..6``)."""
    robot = ET.Element("robot", name=SINGLE_ARM_NAME)
    ET.SubElement(robot, "link", name="world")
    _add_arm(robot, "world", "", (0.0, 0.0, 0.0), False, collision or CollisionSpec())
    return _to_text(robot, _GENERATED)


def dual_arm_urdf(collision: CollisionSpec | None = None, base_distance_m: float = 1.0) -> str:
    """URDF text of the dual set-up.

    ``main_*`` has its base at (0, D/2, 0), the mirrored ``slave_*`` at (0, −D/2, 0).
    """
    robot = ET.Element("robot", name=DUAL_ARM_NAME)
    ET.SubElement(robot, "link", name="world")
    spec = collision or CollisionSpec()
    half = base_distance_m / 2.0
    _add_arm(robot, "world", "main_", (0.0, half, 0.0), False, spec)
    _add_arm(robot, "world", "slave_", (0.0, -half, 0.0), True, spec)
    return _to_text(robot, _GENERATED)


#: Pairs of bodies never checked: consecutive bodies that share a joint origin.
#: Links 4 and 6 are consecutive bodies too: link 5 has no length and no body, and the
#: forearm capsule and the tool capsule meet at the wrist centre.
ADJACENT_LINK_PAIRS: tuple[tuple[int, int], ...] = ((1, 2), (2, 3), (3, 4), (4, 5), (4, 6), (5, 6))


def _srdf_arm(robot: ET.Element, prefix: str, group: str) -> None:
    element = ET.SubElement(robot, "group", name=group)
    for i in range(1, 7):
        ET.SubElement(element, "joint", name=f"{prefix}joint{i}")
    for a, b in ADJACENT_LINK_PAIRS:
        ET.SubElement(
            robot,
            "disable_collisions",
            link1=f"{prefix}link{a}",
            link2=f"{prefix}link{b}",
            reason="Adjacent",
        )


def arm_srdf() -> str:
    """SRDF text of one PUMA560: group ``arm`` and the adjacent-link disable list."""
    robot = ET.Element("robot", name=SINGLE_ARM_NAME)
    _srdf_arm(robot, "", "arm")
    return _to_text(robot, _GENERATED)


def dual_arm_srdf() -> str:
    """SRDF text of the dual set-up: groups ``main``, ``slave``, ``both`` and disable lists."""
    robot = ET.Element("robot", name=DUAL_ARM_NAME)
    _srdf_arm(robot, "main_", "main")
    _srdf_arm(robot, "slave_", "slave")
    both = ET.SubElement(robot, "group", name="both")
    ET.SubElement(both, "group", name="main")
    ET.SubElement(both, "group", name="slave")
    return _to_text(robot, _GENERATED)


def model_files(collision: CollisionSpec | None = None) -> dict[str, str]:
    """File name → text of every generated model file."""
    return {
        f"{SINGLE_ARM_NAME}.urdf": arm_urdf(collision),
        f"{SINGLE_ARM_NAME}.srdf": arm_srdf(),
        f"{DUAL_ARM_NAME}.urdf": dual_arm_urdf(collision),
        f"{DUAL_ARM_NAME}.srdf": dual_arm_srdf(),
    }


def write_model_files(out_dir: Path, collision: CollisionSpec | None = None) -> list[Path]:
    """Write every generated model file into ``out_dir`` (created if missing)."""
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    written = []
    for name, text in model_files(collision).items():
        path = out_dir / name
        write_text_atomically(path, text)
        written.append(path)
    return written
