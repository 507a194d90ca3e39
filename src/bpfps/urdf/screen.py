"""Screening a parsed URDF before Pinocchio builds anything from it.

urdfdom accepts things that make a wrong robot (a NaN box is dropped, a zero axis becomes
a joint that moves nothing, a negative radius is a sphere) and refuses others only in
C++ log lines. Every value read here is checked with the element it belongs to named, and
the size of the model is bounded before Pinocchio allocates its data:

- at most :data:`MAX_JOINTS` joints, :data:`MAX_LINKS` links and :data:`MAX_SHAPES`
  collision and visual shapes;
- every number finite, lengths and coordinates within ±:data:`MAX_EXTENT_M`, joint limits
  within ±:data:`MAX_JOINT_VALUE` with ``lower <= upper``;
- sizes and radii > 0, joint axes of non-zero length;
- unique link and joint names, joints between existing links, one root and no loop;
- meshes that resolve must be regular files of at most :data:`MAX_MESH_BYTES`.
"""

from __future__ import annotations

import math
import os
import xml.etree.ElementTree as ET
from pathlib import Path

from bpfps.errors import ModelFileError
from bpfps.files import check_regular

#: Most joints (of any type) in a URDF (a 127-joint chain of capsules needs 0.9 GB).
MAX_JOINTS = 100
#: Most links in a URDF.
MAX_LINKS = 256
#: Most ``<collision>`` plus ``<visual>`` shapes in a URDF.
MAX_SHAPES = 2_000
#: Largest coordinate or length in a URDF, m.
MAX_EXTENT_M = 1_000.0
#: Largest magnitude of a joint limit (rad or m).
MAX_JOINT_VALUE = 1_000.0
#: Largest mesh file, bytes.
MAX_MESH_BYTES = 100_000_000

_JOINT_TYPES = {"revolute", "continuous", "prismatic", "fixed", "floating", "planar"}


def screen_urdf(root: ET.Element, path: Path, package_dirs: list[str]) -> None:
    """Refuse a URDF whose content is out of bounds or inconsistent.

    Raises:
        ModelFileError: naming the element and what is wrong with it.
    """
    where = str(path)
    links = root.findall("link")
    joints = root.findall("joint")
    shapes = [s for link in links for s in (*link.findall("collision"), *link.findall("visual"))]
    for what, items, cap in (
        ("joints", joints, MAX_JOINTS),
        ("links", links, MAX_LINKS),
        ("collision and visual shapes", shapes, MAX_SHAPES),
    ):
        if len(items) > cap:
            raise ModelFileError(where, f"{len(items)} {what}; at most {cap} allowed")
    if not links:
        raise ModelFileError(where, "no <link>: a robot needs at least one link")
    link_names = _unique(links, "link", where)
    _unique(joints, "joint", where)
    parent_of: dict[str, str] = {}
    for joint in joints:
        _joint(joint, link_names, parent_of, where)
    roots = [name for name in link_names if name not in parent_of]
    if len(roots) != 1:
        raise ModelFileError(
            where, f"the links must form one tree; roots: {roots or 'none (a loop)'}"
        )
    for name in link_names:  # a loop below the root never reaches it
        seen = {name}
        while name in parent_of:
            name = parent_of[name]
            if name in seen:
                raise ModelFileError(where, f"the joints form a loop through link {name!r}")
            seen.add(name)
    for link in links:
        for element in (*link.findall("collision"), *link.findall("visual")):
            what = f"link {link.get('name')!r} <{element.tag}>"
            _origin(element, what, where)
            _geometry(element, what, path, package_dirs)


def _unique(elements: list[ET.Element], kind: str, where: str) -> list[str]:
    names = []
    for element in elements:
        name = element.get("name")
        if not name:
            raise ModelFileError(where, f"a <{kind}> without a name")
        names.append(name)
    seen: set[str] = set()
    for name in names:
        if name in seen:
            raise ModelFileError(where, f"{kind} name {name!r} is used twice")
        seen.add(name)
    return names


def _joint(joint: ET.Element, links: list[str], parent_of: dict[str, str], where: str) -> None:
    name = joint.get("name")
    what = f"joint {name!r}"
    kind = joint.get("type")
    if kind not in _JOINT_TYPES:
        raise ModelFileError(where, f"{what}: type {kind!r}; allowed: {sorted(_JOINT_TYPES)}")
    ends = []
    for tag in ("parent", "child"):
        element = joint.find(tag)
        link = element.get("link") if element is not None else None
        if link not in links:
            raise ModelFileError(where, f"{what}: <{tag} link={link!r}> is not a link")
        ends.append(link)
    parent, child = ends
    if child in parent_of:
        raise ModelFileError(where, f"{what}: link {child!r} is the child of two joints")
    parent_of[child] = parent
    _origin(joint, what, where)
    if kind in {"revolute", "continuous", "prismatic", "planar"}:
        axis = joint.find("axis")
        if axis is not None:
            xyz = _numbers(axis.get("xyz", "1 0 0"), 3, f"{what} <axis xyz>", where)
            if math.hypot(*xyz) < 1e-9:
                raise ModelFileError(where, f"{what}: <axis xyz> has zero length: {xyz}")
    limit = joint.find("limit")
    if limit is not None and kind in {"revolute", "prismatic"}:
        lower = _number(limit.get("lower", "0"), f"{what} <limit lower>", where)
        upper = _number(limit.get("upper", "0"), f"{what} <limit upper>", where)
        for value, side in ((lower, "lower"), (upper, "upper")):
            if abs(value) > MAX_JOINT_VALUE:
                raise ModelFileError(
                    where, f"{what}: <limit {side}={value}> is beyond ±{MAX_JOINT_VALUE:g}"
                )
        if lower > upper:
            raise ModelFileError(where, f"{what}: <limit> lower {lower} > upper {upper}")
        for key in ("effort", "velocity"):
            if key in limit.attrib:
                value = _number(limit.get(key), f"{what} <limit {key}>", where)
                if value < 0:
                    raise ModelFileError(where, f"{what}: <limit {key}={value}> is negative")


def _origin(element: ET.Element, what: str, where: str) -> None:
    origin = element.find("origin")
    if origin is None:
        return
    for key in ("xyz", "rpy"):
        if key in origin.attrib:
            values = _numbers(origin.get(key), 3, f"{what} <origin {key}>", where)
            if max(abs(v) for v in values) > MAX_EXTENT_M:
                raise ModelFileError(
                    where, f"{what} <origin {key}>: {values} is beyond ±{MAX_EXTENT_M:g}"
                )


def _geometry(element: ET.Element, what: str, path: Path, dirs: list[str]) -> None:
    where = str(path)
    geometry = element.find("geometry")
    shapes = list(geometry) if geometry is not None else []
    if len(shapes) != 1:
        raise ModelFileError(where, f"{what}: <geometry> needs exactly one shape")
    shape = shapes[0]
    sizes: list[float] = []
    if shape.tag == "box":
        sizes = _numbers(shape.get("size"), 3, f"{what} <box size>", where)
    elif shape.tag == "sphere":
        sizes = [_number(shape.get("radius"), f"{what} <sphere radius>", where)]
    elif shape.tag in {"cylinder", "capsule"}:
        sizes = [
            _number(shape.get(key), f"{what} <{shape.tag} {key}>", where)
            for key in ("radius", "length")
        ]
    elif shape.tag == "mesh":
        if "scale" in shape.attrib:
            sizes = [abs(v) for v in _numbers(shape.get("scale"), 3, f"{what} <mesh scale>", where)]
        _mesh(shape.get("filename") or "", what, path, dirs)
    else:
        raise ModelFileError(where, f"{what}: unknown shape <{shape.tag}>")
    for value in sizes:
        if not 0.0 < value <= MAX_EXTENT_M:
            raise ModelFileError(
                where,
                f"{what} <{shape.tag}>: size {value} must be > 0 and ≤ {MAX_EXTENT_M:g}",
            )


def _mesh(filename: str, what: str, path: Path, dirs: list[str]) -> None:
    """Check the mesh file where it resolves (Pinocchio reports one that does not)."""
    if not filename:
        raise ModelFileError(str(path), f"{what}: <mesh> without a filename")
    candidates: list[Path] = []
    if filename.startswith("package://"):
        rest = filename[len("package://") :]
        search = [*dirs, *os.environ.get("ROS_PACKAGE_PATH", "").split(os.pathsep)]
        for d in filter(None, search):
            candidates += [Path(d) / rest, Path(d) / rest.partition("/")[2]]
    elif filename.startswith("file://"):
        candidates.append(Path(filename[len("file://") :]))
    else:
        candidates += [path.parent / filename, *(Path(d) / filename for d in dirs)]
    for candidate in candidates:
        if os.path.lexists(candidate):
            check_regular(candidate, MAX_MESH_BYTES, f"mesh of {what}")
            return


def _number(text: str | None, what: str, where: str) -> float:
    values = _numbers(text, 1, what, where)
    return values[0]


def _numbers(text: str | None, count: int, what: str, where: str) -> list[float]:
    parts = (text or "").split()
    try:
        values = [float(p) for p in parts]
    except ValueError:
        values = []
    if len(values) != count or not all(math.isfinite(v) for v in values):
        raise ModelFileError(where, f"{what} = {text!r}: expected {count} finite number(s)")
    return values
