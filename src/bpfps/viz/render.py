"""Draw a :class:`~bpfps.viz.drawing.Drawing` with meshcat: live, or as one HTML file.

The robot is loaded by Pinocchio's ``MeshcatVisualizer`` -- its collision bodies (capsules,
primitives, meshes, convex hulls) under ``robot/collisions`` and, where the robot has them,
its visual bodies under ``robot/visuals`` -- each arm in its own colour. Obstacles, traces,
trees and markers are meshcat primitives. The motion is one meshcat animation: the
configuration is sampled at the drawing's rate in joint space, and each body gets a keyframe
per sample (three.js interpolates positions and rotations between keyframes, so sparse
waypoints must not go in directly: the bodies would drift apart).

Camera: meshcat's camera is ``/Cameras/default/rotated/<object>``, a three.js perspective
camera (75° vertical field of view) in three.js' y-up frame, where the world point
(x, y, z) is (x, z, -y). Its ``position`` is set with an ordinary ``set_property``; the
orbit controls then aim it at ``viewer.controls.target``, which no meshcat command sets, so
the recorded page sets it in its own script. Pinocchio's camera helpers raise
``AttributeError`` with meshcat 0.3.2 and are not used.

The recorded page also exposes ``window.bpfps``: ``duration``, ``frames``, ``bodies`` (body
→ meshcat path), ``arm_of_body``, ``camera_position``, ``camera_target``, ``seek(t)`` and
``ready``; the URL fragment ``#t=2.5&gui=0`` opens it paused at 2.5 s with the controls
hidden.
"""

from __future__ import annotations

import html
import json
import math
import re
import warnings
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pinocchio as pin

from bpfps.errors import OptionError
from bpfps.files import write_atomically
from bpfps.viz._meshcat import Animation, mg, recording_visualizer, static_page
from bpfps.viz.drawing import (
    ARM_COLORS,
    OBSTACLE_COLOR,
    Drawing,
    arms_of_bodies,
)

#: The viewer camera's vertical field of view (meshcat's default), degrees.
CAMERA_FOV_DEG = 75.0
#: Direction from the target to the camera (normalised), world frame.
CAMERA_DIRECTION = (0.72, -0.54, 0.44)
#: Largest recording written without ``max_bytes`` raised, bytes.
MAX_HTML_BYTES = 20_000_000
BACKGROUND_TOP = [0.92, 0.92, 0.92]  # floats in [0, 1]: the viewer multiplies them by 255
BACKGROUND_BOTTOM = [0.75, 0.75, 0.75]
GRID_COLOR = 0x9E9E9E
BASE_COLOR = 0x424242


@dataclass(frozen=True)
class Camera:
    """Where the camera is and what it looks at, world frame, m."""

    position: tuple[float, float, float]
    target: tuple[float, float, float]


@dataclass(frozen=True)
class Export:
    """A written recording.

    Attributes:
        path: the HTML file.
        bytes: its size.
        frames: animation keyframes per body.
        duration_s: the motion's duration.
        camera: the initial camera.
        bodies: collision body name → meshcat path.
        arm_of_body: collision body name → arm.
        urls: URLs found in the page other than the XHTML namespace (should be none).
    """

    path: Path
    bytes: int
    frames: int
    duration_s: float
    camera: Camera
    bodies: dict[str, str] = field(default_factory=dict)
    arm_of_body: dict[str, str] = field(default_factory=dict)
    urls: tuple[str, ...] = ()


def _to_camera_frame(p) -> list[float]:
    p = np.asarray(p, dtype=np.float64)
    return [float(p[0]), float(p[2]), float(-p[1])]


def _body_poses(robot, configurations: np.ndarray) -> np.ndarray:
    model, gm = robot.model, robot.collision_model
    data, gdata = model.createData(), pin.GeometryData(gm)
    out = np.empty((len(configurations), gm.ngeoms, 4, 4))
    for i, q in enumerate(configurations):
        pin.updateGeometryPlacements(model, data, gm, gdata, q)
        for k in range(gm.ngeoms):
            out[i, k] = gdata.oMg[k].homogeneous
    return out


def auto_camera(drawing: Drawing, aspect: float = 4 / 3) -> Camera:
    """A camera that sees every body over the whole motion and every obstacle.

    It looks at the centre of their bounding box from :data:`CAMERA_DIRECTION`, far enough
    that the bounding sphere fits the narrower field of view.
    """
    every = max(1, len(drawing.times) // 60)
    poses = _body_poses(drawing.scene.robot, drawing.configurations[::every])
    points = [poses[:, :, :3, 3].reshape(-1, 3)]
    for obstacle in drawing.scene.obstacles.values():
        geometry, placement = obstacle.geometry()
        geometry.computeLocalAABB()
        r = float(geometry.aabb_radius)
        points.append(np.asarray(placement.translation) + r * np.vstack([np.eye(3), -np.eye(3)]))
    points = np.concatenate(points)
    lo, hi = points.min(axis=0), points.max(axis=0)
    centre = 0.5 * (lo + hi)
    radius = max(0.3, 0.5 * float(np.linalg.norm(hi - lo)) + 0.1)
    half = math.radians(CAMERA_FOV_DEG) / 2
    half = min(half, math.atan(math.tan(half) * aspect))
    distance = radius / math.sin(half) * 0.75
    direction = np.asarray(CAMERA_DIRECTION) / np.linalg.norm(CAMERA_DIRECTION)
    position = centre + distance * direction
    return Camera(tuple(map(float, position)), tuple(map(float, centre)))


def _capsule_mesh(radius: float, length: float, radial: int = 24, rings: int = 6):
    """A capsule along z centred at the origin (Coal's convention) as a triangle mesh."""
    h = length / 2.0
    phi = np.linspace(0.0, 2.0 * np.pi, radial, endpoint=False)
    thetas = [(t, h) for t in np.linspace(0.0, np.pi / 2, rings + 1)[1:]]
    thetas += [(t, -h) for t in np.linspace(np.pi / 2, np.pi, rings + 1)[:-1]]
    verts = [
        (radius * np.sin(t) * np.cos(p), radius * np.sin(t) * np.sin(p), z + radius * np.cos(t))
        for t, z in thetas
        for p in phi
    ]
    top, bottom = len(verts), len(verts) + 1
    verts += [(0.0, 0.0, h + radius), (0.0, 0.0, -h - radius)]
    n = len(thetas)
    faces = []
    for j in range(radial):
        jn = (j + 1) % radial
        last = (n - 1) * radial
        faces += [(top, j, jn), (bottom, last + jn, last + j)]
        for i in range(n - 1):
            a, b = i * radial + j, i * radial + jn
            faces += [(a, a + radial, b), (b, a + radial, b + radial)]
    return mg.TriangularMeshGeometry(np.array(verts), np.array(faces))


def _primitive(geometry):
    import coal

    if isinstance(geometry, coal.Capsule):
        return _capsule_mesh(geometry.radius, 2.0 * geometry.halfLength)
    if isinstance(geometry, coal.Sphere):
        return mg.Sphere(geometry.radius)
    if isinstance(geometry, coal.Box):
        return mg.Box(list(2.0 * np.asarray(geometry.halfSide)))
    if isinstance(geometry, coal.Cylinder):
        cylinder = mg.Cylinder(2.0 * geometry.halfLength, geometry.radius)
        turn = np.array([[1, 0, 0, 0], [0, 0, -1, 0], [0, 1, 0, 0], [0, 0, 0, 1.0]])
        cylinder.intrinsic_transform = lambda: turn  # three.js cylinders lie along y
        return cylinder
    raise OptionError("obstacle geometry", type(geometry).__name__, "sphere, box, capsule")


def _color_rgba(color: int) -> np.ndarray:
    return np.array([(color >> 16) & 255, (color >> 8) & 255, color & 255, 255]) / 255.0


def _line(points, color: int, segments: bool = False):
    pts = np.asarray(points, dtype=np.float32).reshape(-1, 3)
    kind = mg.LineSegments if segments else mg.Line
    return kind(mg.PointsGeometry(pts.T), mg.LineBasicMaterial(color=color))


def _dots(points, color: int, size: float):
    pts = np.asarray(points, dtype=np.float32).reshape(-1, 3)
    colors = np.tile(_color_rgba(color)[:3].astype(np.float32), (len(pts), 1))
    return mg.Points(mg.PointsGeometry(pts.T, colors.T), mg.PointsMaterial(size=size))


def _grid(half: float = 1.2, step: float = 0.1):
    ticks = np.arange(-half, half + 1e-9, step)
    segments = []
    for t in ticks:
        segments += [(t, -half, 0.0), (t, half, 0.0), (-half, t, 0.0), (half, t, 0.0)]
    return _line(np.array(segments), GRID_COLOR, segments=True)


def _node(name: str) -> str:
    return re.sub(r"[^A-Za-z0-9_.-]+", "_", name)


class _Robot:
    """Pinocchio's MeshcatVisualizer on a colour-per-arm copy of the robot's models."""

    def __init__(self, vis, robot, visuals: bool) -> None:
        from pinocchio.visualize import MeshcatVisualizer

        self.arm_of_body = arms_of_bodies(robot)
        arms = list(dict.fromkeys(self.arm_of_body.values()))
        palette = {"main": ARM_COLORS[0], "slave": ARM_COLORS[1]}
        for arm in arms:
            if arm not in palette:
                palette[arm] = ARM_COLORS[len(palette) % len(ARM_COLORS)]
        import coal

        visual = getattr(robot, "visual_model", None)
        self.has_visuals = visual is not None and visual.ngeoms > 0
        visual = visual.copy() if self.has_visuals else pin.GeometryModel()
        # mesh visuals keep their own look; then the collision bodies are drawn see-through
        meshes = any(not isinstance(g.geometry, coal.ShapeBase) for g in visual.geometryObjects)
        collision = robot.collision_model.copy()
        for gobj in collision.geometryObjects:
            rgba = _color_rgba(palette[self.arm_of_body[gobj.name]])
            rgba[3] = 0.45 if meshes else 1.0
            gobj.meshColor = rgba
        arm_of_joint = _arm_of_joints(robot.model)
        for gobj in visual.geometryObjects:
            if isinstance(gobj.geometry, coal.ShapeBase):  # primitives: the arm's colour
                gobj.meshColor = _color_rgba(palette.get(arm_of_joint[gobj.parentJoint], 0x9E9E9E))
        self.viz = MeshcatVisualizer(robot.model, collision, visual)
        self.viz.initViewer(viewer=vis)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", UserWarning)  # geometry meshcat cannot show
            self.viz.loadViewerModel(rootNodeName="robot")
        self.viz.displayCollisions(True)
        self.viz.displayVisuals(self.has_visuals)
        if self.has_visuals and not visuals:
            vis[self.viz.viewerVisualGroupName].set_property("visible", False)
        self.bodies = {
            g.name: "/meshcat/" + self.viz.getViewerNodeName(g, pin.GeometryType.COLLISION)
            for g in collision.geometryObjects
        }

    def display(self, viewer, q: np.ndarray) -> None:
        real = self.viz.viewer
        self.viz.viewer = viewer
        try:
            self.viz.display(q)
        finally:
            self.viz.viewer = real


def _arm_of_joints(model) -> dict[int, str]:
    out = {0: "base"}
    for j in range(1, model.njoints):
        root = j
        while model.parents[root] != 0:
            root = model.parents[root]
        name = model.names[root]
        out[j] = name.split("_", 1)[0] if "_" in name else name
    return out


def draw(vis, drawing: Drawing, visuals: bool = True, camera: Camera | None = None) -> dict:
    """Send the drawing to a meshcat visualizer (a live one or a recording).

    Args:
        vis: ``meshcat.Visualizer``.
        drawing: what to draw.
        visuals: show the robot's visual bodies (where it has them); the collision bodies
            are always drawn. Both groups can be toggled in the viewer's controls.
        camera: the initial camera (default :func:`auto_camera`).

    Returns:
        ``bodies`` (collision body → meshcat path), ``arm_of_body``, ``camera`` and
        ``frames`` (keyframes per body).
    """
    camera = camera or auto_camera(drawing)
    vis["/Background"].set_property("top_color", BACKGROUND_TOP)
    vis["/Background"].set_property("bottom_color", BACKGROUND_BOTTOM)
    vis["/Axes"].set_property("visible", False)
    # meshcat's 20 m grid loses its near lines in software WebGL (lines crossing behind the
    # camera are dropped); a grid the size of the workspace shows whole everywhere
    vis["/Grid"].set_object(_grid())
    robot = _Robot(vis, drawing.scene.robot, visuals)
    robot.display(vis, drawing.configurations[0])
    model = drawing.scene.robot.model
    data = model.createData()
    pin.forwardKinematics(model, data, drawing.configurations[0])
    for j in range(1, model.njoints):  # a dark pedestal under each chain's first joint
        if model.parents[j] == 0:
            z = float(data.oMi[j].translation[2])
            pose = data.oMi[j].homogeneous.copy()
            pose[:3, :3] = np.eye(3)
            pose[2, 3] = z / 2 if z > 0.02 else z
            shape = mg.Cylinder(z, 0.07) if z > 0.02 else mg.Sphere(0.06)
            turn = np.array([[1, 0, 0, 0], [0, 0, -1, 0], [0, 1, 0, 0], [0, 0, 0, 1.0]])
            node = vis[f"bases/{_node(model.names[j])}"]
            node.set_object(shape, mg.MeshPhongMaterial(color=BASE_COLOR))
            node.set_transform(pose @ turn if z > 0.02 else pose)
    for name, obstacle in drawing.scene.obstacles.items():
        geometry, placement = obstacle.geometry()
        node = vis[f"obstacles/{_node(name)}"]
        node.set_object(_primitive(geometry), mg.MeshPhongMaterial(color=OBSTACLE_COLOR))
        node.set_transform(placement.homogeneous)
    for body in drawing.bodies:  # objects in hand: placed again at every keyframe
        geometry, placement = body.shape.geometry()
        node = vis[f"objects/{_node(body.name)}"]
        node.set_object(_primitive(geometry), mg.MeshPhongMaterial(color=body.color))
        node.set_transform(body.poses[0] @ placement.homogeneous)
    for k, trace in enumerate(drawing.traces):
        # WebGL draws every line 1 px wide: dots make a trace visible
        node = f"traces/{k}_{_node(trace.name)}"
        vis[f"{node}/line"].set_object(_line(trace.points, trace.color))
        vis[f"{node}/dots"].set_object(_dots(trace.points[::2], trace.color, 0.008))
    for k, tree in enumerate(drawing.trees):
        node = f"trees/{k}_{_node(tree.name)}"
        child = np.flatnonzero(tree.parents >= 0)
        if len(child):
            segments = np.stack([tree.points[tree.parents[child]], tree.points[child]], axis=1)
            vis[f"{node}/edges"].set_object(_line(segments, tree.color, segments=True))
        vis[f"{node}/nodes"].set_object(_dots(tree.points, tree.color, 0.01))
    for marker in drawing.markers:
        node = vis[f"markers/{_node(marker.name)}"]
        node.set_object(mg.Sphere(marker.radius), mg.MeshBasicMaterial(color=marker.color))
        pose = np.eye(4)
        pose[:3, 3] = marker.position
        node.set_transform(pose)
    vis["/Cameras/default/rotated/<object>"].set_property(
        "position", _to_camera_frame(camera.position)
    )
    frames = 1
    if len(drawing.times) > 1:
        animation = Animation(default_framerate=1)  # keyframe times in seconds
        start = float(drawing.times[0])
        for i, (t, q) in enumerate(zip(drawing.times, drawing.configurations, strict=True)):
            with animation.at_frame(vis, float(t) - start) as frame:
                robot.display(frame, q)
                for body in drawing.bodies:
                    placement = body.shape.geometry()[1].homogeneous
                    frame[f"objects/{_node(body.name)}"].set_transform(body.poses[i] @ placement)
        vis.set_animation(animation, play=True, repetitions=1)
        frames = len(drawing.times)
    return {
        "bodies": robot.bodies,
        "arm_of_body": robot.arm_of_body,
        "camera": camera,
        "frames": frames,
    }


_PAGE_JS = """
viewer.controls.target.set(%(target)s);
viewer.controls.update();
viewer.set_dirty();
window.bpfps = %(info)s;
window.bpfps.seek = function (t) {
  var a = viewer.animator; a.play(); a.pause(); a.seek(t); viewer.set_dirty();
};
(function () {
  var h = location.hash, m = /[#&]t=([0-9.eE+-]+)/.exec(h);
  if (m) window.bpfps.seek(parseFloat(m[1]));
  if (/[#&]gui=0/.test(h)) {
    var s = document.createElement("style");
    s.textContent = ".dg.main {display: none !important;} #bpfps-caption {display: none;}";
    document.head.appendChild(s);
  }
})();
window.bpfps.ready = true;
"""

_CAPTION_STYLE = (
    "position: absolute; left: 8px; bottom: 8px; z-index: 10; margin: 0; padding: 4px 8px; "
    "font: 12px/1.35 sans-serif; color: #212121; background: rgba(255, 255, 255, 0.8); "
    "border-radius: 3px; pointer-events: none;"
)


def page(drawing: Drawing, visuals: bool = True, camera: Camera | None = None) -> tuple[str, dict]:
    """The recording's HTML text and what :func:`draw` returned."""
    vis = recording_visualizer()
    info = draw(vis, drawing, visuals, camera)
    target = ", ".join(repr(v) for v in _to_camera_frame(info["camera"].target))
    js = _PAGE_JS % {
        "target": target,
        "info": json.dumps(
            {
                "duration": drawing.duration,
                "frames": info["frames"],
                "bodies": info["bodies"],
                "arm_of_body": info["arm_of_body"],
                "camera_position": list(info["camera"].position),
                "camera_target": list(info["camera"].target),
                "caption": drawing.caption,
            }
        ),
    }
    caption = ""
    if drawing.caption:
        lines = "<br>".join(html.escape(line) for line in drawing.caption)
        caption = f'<p id="bpfps-caption" style="{_CAPTION_STYLE}">{lines}</p>\n'
    text = static_page(vis.window.commands, js, drawing.title, caption)
    return text, info


_URL = re.compile(r"""(?:https?|wss?|ftp)://[^\s"'<>)\\]+""")
_NAMESPACES = ("http://www.w3.org/",)


def page_urls(text: str) -> tuple[str, ...]:
    """Literal URLs written in a page, other than XML namespace names.

    A page that fetches nothing may still name the XHTML namespace, and meshcat's viewer
    holds the template ``ws://${location.host}`` of the websocket it opens only when served
    by a meshcat server; neither is an address the page requests.
    """
    found = {u for u in _URL.findall(text) if not u.startswith(_NAMESPACES) and "${" not in u}
    return tuple(sorted(found))


def export_html(
    drawing: Drawing,
    path: str | Path,
    visuals: bool = True,
    camera: Camera | None = None,
    max_bytes: int = MAX_HTML_BYTES,
) -> Export:
    """Write the drawing as one self-contained HTML file that replays with no server.

    The file is written next to ``path`` first and moved into place when complete.

    Raises:
        OptionError: the page would exceed ``max_bytes`` (shorten the motion or lower the
            drawing's rate), or ``path`` cannot be written.
    """
    text, info = page(drawing, visuals, camera)
    data = text.encode("utf-8")
    if len(data) > max_bytes:
        raise OptionError("recording size", len(data), f"at most {max_bytes} bytes")
    path = Path(path)
    try:
        write_atomically(path, data)
    except OSError as exc:
        raise OptionError("--out", str(path), f"a writable file ({exc.strerror})") from None
    return Export(
        path=path,
        bytes=len(data),
        frames=info["frames"],
        duration_s=drawing.duration,
        camera=info["camera"],
        bodies=info["bodies"],
        arm_of_body=info["arm_of_body"],
        urls=page_urls(text),
    )


def notebook_view(drawing: Drawing, height: int = 480, visuals: bool = True):
    """The recording inline in a Jupyter notebook (an ``IPython.display.HTML`` iframe)."""
    from IPython.display import HTML

    text, _ = page(drawing, visuals)
    return HTML(
        f'<iframe srcdoc="{html.escape(text, quote=True)}" style="width: 100%; '
        f'height: {int(height)}px; border: 0;"></iframe>'
    )
