"""Figures of the point experiments: box plots (paper Figures 8-9) and trees (Figure 7).

matplotlib is imported here only, with the Agg backend (no display needed); the planners
never import it.
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from bpfps.planner import PlanResult, Problem

if TYPE_CHECKING:
    from bpfps.experiments.tables import TableResult

_LABELS = {
    "time_ms": "search time (ms)",
    "length": "path length (mm)",
    "tree_nodes": "tree nodes",
    "path_nodes": "path nodes",
}


def _pyplot():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def plot_boxplots(result: TableResult, path: Path) -> Path:
    """Four box plots (time, length, tree nodes, path nodes) over successful runs.

    Args:
        result: a :class:`~bpfps.experiments.tables.TableResult`.
        path: PNG file to write.

    Returns:
        ``path``.
    """
    plt = _pyplot()
    names = list(result.records)
    fig, axes = plt.subplots(1, 4, figsize=(4.2 * 4, 4.8))
    for ax, metric in zip(axes, _LABELS, strict=True):
        data = [
            [float(r[metric]) for r in result.records[n] if r["success"]]  # type: ignore[arg-type]
            for n in names
        ]
        ax.boxplot(data, showmeans=True)
        ax.set_xticks(range(1, len(names) + 1), names, rotation=60, ha="right", fontsize=7)
        ax.set_title(_LABELS[metric])
        ax.grid(axis="y", alpha=0.3)
    fig.suptitle(f"{result.name}: {result.runs} seeded runs per planner")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def _draw_spheres(ax, centres: np.ndarray, radii: np.ndarray) -> None:
    u = np.linspace(0, 2 * np.pi, 24)
    v = np.linspace(0, np.pi, 12)
    for c, r in zip(centres, radii, strict=True):
        x = c[0] + r * np.outer(np.cos(u), np.sin(v))
        y = c[1] + r * np.outer(np.sin(u), np.sin(v))
        z = c[2] + r * np.outer(np.ones_like(u), np.cos(v))
        ax.plot_surface(x, y, z, color="0.6", alpha=0.25, linewidth=0)


def plot_trees(problem: Problem, results: dict[str, PlanResult], path: Path) -> Path:
    """One 3-D panel per planner: obstacles, both trees (start tree green, goal tree blue),
    the raw tree path (orange, dashed) and the returned path (red).

    Args:
        problem: the point problem (its checker must have ``centres`` and ``radii``).
        results: planner name → one run's result.
        path: PNG file to write.

    Returns:
        ``path``.
    """
    plt = _pyplot()
    from mpl_toolkits.mplot3d.art3d import Line3DCollection

    n = len(results)
    cols = min(3, n)
    rows = (n + cols - 1) // cols
    fig = plt.figure(figsize=(5.0 * cols, 4.6 * rows))
    centres = getattr(problem.checker, "centres", np.empty((0, 3)))
    radii = getattr(problem.checker, "radii", np.empty(0))
    colours = ["tab:green", "tab:blue"]
    for k, (name, res) in enumerate(results.items()):
        ax = fig.add_subplot(rows, cols, k + 1, projection="3d")
        _draw_spheres(ax, centres, radii)
        for t, tree in enumerate(res.trees):
            if tree.size > 1:
                ax.add_collection3d(
                    Line3DCollection(tree.edges(), colors=colours[t % 2], linewidths=0.6)
                )
            ax.scatter(*tree.nodes.T, s=3, color=colours[t % 2])
        if res.success:
            ax.plot(*res.raw_path.T, color="tab:orange", linestyle="--", linewidth=1.0)
            ax.plot(*res.path.T, color="red", linewidth=2.0)
        ax.scatter(*problem.start, color="green", s=40, marker="o")
        ax.scatter(*problem.goal, color="blue", s=40, marker="^")
        lo, hi = problem.space.lower, problem.space.upper
        ax.set(xlim=(lo[0], hi[0]), ylim=(lo[1], hi[1]), zlim=(lo[2], hi[2]))
        ax.set_xlabel("x (mm)")
        ax.set_ylabel("y (mm)")
        ax.set_zlabel("z (mm)")
        ax.set_title(
            f"{name}\n{res.tree_nodes} tree nodes, {res.path_nodes} path nodes, "
            f"{res.path_length:.1f} mm",
            fontsize=8,
        )
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path
