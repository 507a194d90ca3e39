"""The joint angles of a timed motion against time (the paper's Figure 12), for ``bpfps plan``.

matplotlib's object API (no pyplot, no display); the planners never import it.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from bpfps.files import save_figure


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
    from matplotlib.figure import Figure

    robot = motion.scene.robot
    times = np.arange(0.0, motion.duration + 0.5 / rate_hz, 1.0 / rate_hz)
    q = np.degrees(motion.configurations(np.minimum(times, motion.duration)))
    arms = [a for a in ("main", "slave") if a in robot.groups]
    if not arms or not set(motion.groups) <= {"main", "slave", "both"}:
        arms = list(motion.groups)  # another robot: one panel per planned group
    height = 2.6 * len(arms)
    fig = Figure(figsize=(8, height), dpi=80)
    # fixed margins (in inches) instead of a constrained layout, which measures every label
    # again and again (about 0.1 s of a 0.3 s figure)
    fig.subplots_adjust(
        left=0.75 / 8,
        right=1 - 0.15 / 8,
        bottom=0.5 / height,
        top=1 - 0.45 / height,
        hspace=0.35 / 2.6,
    )
    axes = fig.subplots(len(arms), 1, sharex=True, squeeze=False)[:, 0]
    for ax, arm in zip(axes, arms, strict=True):
        group = robot.group(arm)
        for k, index in enumerate(group.q_indices):
            ax.plot(times, q[:, index], label=f"θ{k + 1}")
        ax.set_ylabel(f"{arm} arm, deg" if arm in ("main", "slave") else f"{arm}, deg")
        ax.grid(True, alpha=0.3)
        ax.legend(loc="upper right", ncol=min(7, group.size), fontsize="small")
    axes[-1].set_xlabel("time (s)")
    if title:
        fig.suptitle(title)
    if path is not None:
        save_figure(fig, path)
    return fig
