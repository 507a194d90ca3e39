"""Figures of the point experiments: box plots (paper Figures 8-9) and trees (Figure 7).

matplotlib is imported here only, with the Agg backend (no display needed); the planners
never import it.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import numpy as np

from bpfps.dualarm.figure import plot_joint_angles
from bpfps.files import save_figure
from bpfps.planner import PlanResult, Problem

__all__ = ["plot_boxplots", "plot_joint_angles", "plot_trees"]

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


def plot_boxplots(result, path: Path, length_unit: str = "mm") -> Path:
    """Four box plots (time, length, tree nodes, path nodes) over successful runs.

    Args:
        result: a :class:`~bpfps.experiments.tables.TableResult`.
        path: PNG file to write.
        length_unit: unit of the path length (mm in point space, rad in joint space).

    Returns:
        ``path``.
    """
    plt = _pyplot()
    labels = {**_LABELS, "length": f"path length ({length_unit})"}
    names = list(result.records)
    fig, axes = plt.subplots(1, 4, figsize=(4.2 * 4, 4.8))
    for ax, metric in zip(axes, labels, strict=True):
        data = [
            [float(r[metric]) for r in result.records[n] if r["success"]]  # type: ignore[arg-type]
            for n in names
        ]
        ax.boxplot(data, showmeans=True)
        ax.set_xticks(range(1, len(names) + 1), names, rotation=60, ha="right", fontsize=7)
        ax.set_title(labels[metric])
        ax.grid(axis="y", alpha=0.3)
    fig.suptitle(f"{result.name}: {result.runs} seeded runs per planner")
    fig.tight_layout()
    save_figure(fig, path, dpi=110)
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


def plot_trees(
    problem: Problem,
    results: dict[str, PlanResult],
    path: Path | None = None,
    to_points: Callable[[Problem, np.ndarray], np.ndarray] | None = None,
    spheres: Callable[[Problem], tuple[np.ndarray, np.ndarray]] | None = None,
):
    """One 3-D panel per planner: obstacles, both trees (start tree green, goal tree blue),
    the raw tree path (orange, dashed) and the returned path (red).

    Args:
        problem: the problem (a point problem's checker has ``centres`` and ``radii``).
        results: planner name → one run's result.
        path: PNG file to write (None: only return the figure, e.g. to show it inline).
        to_points: maps states (n, dim) to 3-D points, e.g. an arm's flange positions (m);
            None: the states are points (mm).
        spheres: the sphere obstacles (centres, radii) in the same units; None: read them
            from a point problem's checker.

    Returns:
        ``path``, or the matplotlib figure when ``path`` is None.
    """
    from matplotlib.figure import Figure
    from mpl_toolkits.mplot3d.art3d import Line3DCollection

    points = to_points or (lambda _problem, states: states)
    unit = "mm" if to_points is None else "m"
    n = len(results)
    cols = min(3, n)
    rows = (n + cols - 1) // cols
    fig = Figure(figsize=(5.0 * cols, 4.6 * rows))
    if spheres is not None:
        centres, radii = spheres(problem)
    else:
        centres = getattr(problem.checker, "centres", np.empty((0, 3)))
        radii = getattr(problem.checker, "radii", np.empty(0))
    colours = ["tab:green", "tab:blue"]
    for k, (name, res) in enumerate(results.items()):
        ax = fig.add_subplot(rows, cols, k + 1, projection="3d")
        _draw_spheres(ax, centres, radii)
        for t, tree in enumerate(res.trees):
            nodes = points(problem, tree.nodes)
            if tree.size > 1:
                child = np.flatnonzero(tree.parents >= 0)
                edges = np.stack([nodes[tree.parents[child]], nodes[child]], axis=1)
                ax.add_collection3d(Line3DCollection(edges, colors=colours[t % 2], linewidths=0.6))
            ax.scatter(*nodes.T, s=3, color=colours[t % 2])
        if res.success:
            ax.plot(
                *points(problem, res.raw_path).T, color="tab:orange", linestyle="--", linewidth=1.0
            )
            ax.plot(*points(problem, res.path).T, color="red", linewidth=2.0)
        ends = points(problem, np.stack([problem.start, problem.goal]))
        ax.scatter(*ends[0], color="green", s=40, marker="o")
        ax.scatter(*ends[1], color="blue", s=40, marker="^")
        if to_points is None:
            lo, hi = problem.space.lower, problem.space.upper
            ax.set(xlim=(lo[0], hi[0]), ylim=(lo[1], hi[1]), zlim=(lo[2], hi[2]))
        ax.set_xlabel(f"x ({unit})")
        ax.set_ylabel(f"y ({unit})")
        ax.set_zlabel(f"z ({unit})")
        length_unit = "mm" if to_points is None else "rad"
        ax.set_title(
            f"{name}\n{res.tree_nodes} tree nodes, {res.path_nodes} path nodes, "
            f"{res.path_length:.1f} {length_unit}",
            fontsize=8,
        )
    fig.tight_layout()
    if path is None:
        return fig
    save_figure(fig, path, dpi=80)
    return path
