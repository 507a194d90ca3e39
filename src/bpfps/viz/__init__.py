"""Meshcat replay of scenes, search trees and planned motions: live, or one HTML file.

At the edge of the design: nothing in the planners, the scene or ``bpfps.dualarm`` imports
this package. A :class:`Drawing` (plain data, :mod:`bpfps.viz.drawing`) is drawn by
:mod:`bpfps.viz.render` into a live meshcat server bound to 127.0.0.1
(:mod:`bpfps.viz.live`) or into a self-contained HTML recording that replays offline
(:func:`export_html`). :mod:`bpfps.viz.browser` opens recordings in headless Chromium for
tests and screenshots.
"""

from bpfps.viz.drawing import (
    Drawing,
    Marker,
    MovingBody,
    Trace,
    TreeDrawing,
    arm_plan_drawing,
    contact_marker,
    dual_plan_drawing,
    motion_drawing,
    plan_drawing,
    still_drawing,
    task_drawing,
    task_plan_drawing,
)
from bpfps.viz.render import Camera, Export, auto_camera, draw, export_html, notebook_view, page

__all__ = [
    "Camera",
    "Drawing",
    "Export",
    "Marker",
    "MovingBody",
    "Trace",
    "TreeDrawing",
    "arm_plan_drawing",
    "auto_camera",
    "contact_marker",
    "draw",
    "dual_plan_drawing",
    "export_html",
    "motion_drawing",
    "notebook_view",
    "page",
    "plan_drawing",
    "still_drawing",
    "task_drawing",
    "task_plan_drawing",
]
