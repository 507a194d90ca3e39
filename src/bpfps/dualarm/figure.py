"""The joint angles of a timed motion against time (the paper's Figure 12), for ``bpfps plan``.

matplotlib's object API (no pyplot, no display); the planners never import it. The drawing
itself, and the child process that draws for the command line, are
:mod:`bpfps.figures`'s.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from bpfps.figures import draw_joint_angles


def joint_angle_panels(robot, groups) -> list[tuple[str, list[str], object]]:
    """(y label, curve labels, group) of each panel of a motion of ``groups``: both arms of
    the paper's robot, else one panel per planned group."""
    arms = [a for a in ("main", "slave") if a in robot.groups]
    if not arms or not set(groups) <= {"main", "slave", "both"}:
        arms = list(groups)  # another robot: one panel per planned group
    panels = []
    for arm in arms:
        group = robot.group(arm)
        label = f"{arm} arm, deg" if arm in ("main", "slave") else f"{arm}, deg"
        names = [f"d{k + 1}, cm" if m else f"θ{k + 1}" for k, m in enumerate(group.metres)]
        panels.append((label, names, group))
    return panels


def joint_angle_curves(motion, rate_hz: float = 100.0) -> tuple[np.ndarray, list[tuple]]:
    """(times s, panels): each panel (y label, curve labels, angles deg (n, k)) of every
    arm of ``motion`` (:func:`plot_joint_angles`)."""
    times = np.arange(0.0, motion.duration + 0.5 / rate_hz, 1.0 / rate_hz)
    q = motion.configurations(np.minimum(times, motion.duration))
    panels = joint_angle_panels(motion.scene.robot, motion.groups)
    curves = []
    for label, names, group in panels:
        values = q[:, group.q_indices]
        values = np.where(group.metres, values * 100.0, np.degrees(values))  # cm for a rail
        curves.append((label, names, np.ascontiguousarray(values)))
    return times, curves


def plot_joint_angles(motion, path: Path | None = None, title: str = "", rate_hz: float = 100.0):
    """Joint angles (deg) against time (s) of every arm of a motion (the paper's Figure 12).

    Args:
        motion: a :class:`bpfps.dualarm.replay.Motion` (or a task's
            :class:`~bpfps.dualarm.task.TaskMotion`).
        path: where to write the PNG (None: only return the figure).
        title: the figure's title.
        rate_hz: sampling rate of the curves.

    Returns:
        The matplotlib figure.
    """
    return draw_joint_angles(*joint_angle_curves(motion, rate_hz), path, title)
