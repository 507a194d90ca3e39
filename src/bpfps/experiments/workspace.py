"""The overlapping workspace of the two arms (paper §3.2), by Monte Carlo with its error.

The PUMA560's flange is its wrist centre (d6 = a6 = 0 in Table 2), which only joints 1–3
place. With the DH product of Table 2, in the arm's base frame the wrist centre is::

    (X, Y) = Rz(θ1)·(x1, −d3),   Z = y1,
    x1 = a2 c2 + L cos(θ2 + θ3 + φ),   y1 = a2 s2 + L sin(θ2 + θ3 + φ),
    L = √(a3² + d4²),  φ = atan2(d4, a3),

so whether a point is reachable has a closed form: up to four inverse solutions (the sign of
x1 and of the elbow angle), reachable when one of them lies within the joint ranges (any
multiple of 2π). The slave is the mirror image of the main arm across y = 0 (SPEC §2), so a
point is in the slave's workspace when its mirror image is in the main arm's.

The overlap volume is then estimated by uniform samples in a box that holds it: with k of N
samples in both workspaces, V = V_box·k/N and its standard error V_box·√(p(1 − p)/N),
p = k/N. A test checks the closed form against Pinocchio's forward kinematics.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from bpfps.errors import OptionError
from bpfps.files import save_figure, write_text_atomically
from bpfps.model import RobotModel, load_dual_arm
from bpfps.urdf.dh import PUMA560_DH


@dataclass(frozen=True)
class Overlap:
    """The Monte Carlo estimate of the overlapping workspace.

    Attributes:
        volume_m3: the estimated volume both flanges can reach, m³.
        standard_error_m3: its standard error, m³.
        main_volume_m3, slave_volume_m3: each arm's workspace volume (same samples), m³.
        samples: uniform samples drawn in ``box``.
        box: (lower, upper) corners of the sampling box, m (world frame).
        points: the samples inside both workspaces (for the plot), shape (k, 3).
        seed: the seed.
    """

    volume_m3: float
    standard_error_m3: float
    main_volume_m3: float
    slave_volume_m3: float
    samples: int
    box: tuple[np.ndarray, np.ndarray]
    points: np.ndarray
    seed: int

    def summary(self) -> str:
        """One paragraph for people."""
        return (
            f"overlapping workspace of the two flanges (paper §3.2): {self.volume_m3:.4f} ± "
            f"{self.standard_error_m3:.4f} m³ (1 s.e., {self.samples} uniform samples in a "
            f"{np.prod(self.box[1] - self.box[0]):.2f} m³ box, seed {self.seed}); each arm "
            f"reaches {self.main_volume_m3:.3f} / {self.slave_volume_m3:.3f} m³"
        )


def _in_range(angle: np.ndarray, lower: float, upper: float) -> np.ndarray:
    """True where some angle + 2πk lies in [lower, upper]."""
    shifted = lower + np.mod(angle - lower, 2.0 * math.pi)
    return shifted <= upper


def reachable(
    points: np.ndarray, base: np.ndarray, lower: np.ndarray, upper: np.ndarray
) -> np.ndarray:
    """For world points (n, 3), whether the main arm's flange (base at ``base``) reaches them
    with joints 1–3 within [lower, upper] (rad)."""
    a2, a3 = PUMA560_DH[1].a, PUMA560_DH[2].a
    d3, d4 = PUMA560_DH[2].d, PUMA560_DH[3].d
    length = math.hypot(a3, d4)
    phi = math.atan2(d4, a3)
    p = np.asarray(points, dtype=float) - base
    r2 = p[:, 0] ** 2 + p[:, 1] ** 2
    ok = np.zeros(len(p), dtype=bool)
    valid_r = r2 >= d3 * d3
    root = np.sqrt(np.maximum(r2 - d3 * d3, 0.0))
    for x1 in (root, -root):
        theta1 = np.arctan2(p[:, 1], p[:, 0]) - np.arctan2(-d3, x1)
        y1 = p[:, 2]
        cos_psi = (x1 * x1 + y1 * y1 - a2 * a2 - length * length) / (2.0 * a2 * length)
        valid = valid_r & (np.abs(cos_psi) <= 1.0)
        for sign in (1.0, -1.0):
            psi = sign * np.arccos(np.clip(cos_psi, -1.0, 1.0))
            theta2 = np.arctan2(y1, x1) - np.arctan2(
                length * np.sin(psi), a2 + length * np.cos(psi)
            )
            theta3 = psi - phi
            ok |= (
                valid
                & _in_range(theta1, lower[0], upper[0])
                & _in_range(theta2, lower[1], upper[1])
                & _in_range(theta3, lower[2], upper[2])
            )
    return ok


def overlap(samples: int = 200_000, seed: int = 0, robot: RobotModel | None = None) -> Overlap:
    """Estimate the volume both flanges can reach (see the module docstring).

    Raises:
        OptionError: ``samples`` below 1000.
    """
    if isinstance(samples, bool) or not isinstance(samples, int) or samples < 1000:
        raise OptionError("samples", samples, "an int >= 1000")
    robot = robot or load_dual_arm()
    main = robot.group("main")
    base = np.array(robot.model.jointPlacements[main.joint_ids[0]].translation)
    reach = PUMA560_DH[1].a + math.hypot(PUMA560_DH[2].a, PUMA560_DH[3].d) + PUMA560_DH[2].d
    # both balls of radius `reach` around the shoulders (0, ±y0, 0) fit in this box
    lower = np.array([-reach, -reach + abs(base[1]), -reach])
    upper = np.array([reach, reach - abs(base[1]), reach])
    rng = np.random.default_rng(seed)
    points = rng.uniform(lower, upper, size=(samples, 3))
    mirror = points * np.array([1.0, -1.0, 1.0])
    box_volume = float(np.prod(upper - lower))
    in_main = reachable(points, base, main.lower, main.upper)
    in_slave = reachable(mirror, base, main.lower, main.upper)
    both = in_main & in_slave
    p = float(both.mean())
    return Overlap(
        volume_m3=box_volume * p,
        standard_error_m3=box_volume * math.sqrt(p * (1.0 - p) / samples),
        main_volume_m3=box_volume * float(in_main.mean()),
        slave_volume_m3=box_volume * float(in_slave.mean()),
        samples=samples,
        box=(lower, upper),
        points=points[both],
        seed=seed,
    )


def write_workspace(result: Overlap, out_dir: Path) -> list[Path]:
    """``workspace.json`` (the figures) and ``workspace.png`` (the overlap, three views)."""
    from matplotlib.figure import Figure

    out_dir.mkdir(parents=True, exist_ok=True)
    paths = [out_dir / "workspace.json", out_dir / "workspace.png"]
    write_text_atomically(
        paths[0],
        json.dumps(
            {
                "volume_m3": result.volume_m3,
                "standard_error_m3": result.standard_error_m3,
                "main_volume_m3": result.main_volume_m3,
                "slave_volume_m3": result.slave_volume_m3,
                "samples": result.samples,
                "seed": result.seed,
                "box_m": [result.box[0].tolist(), result.box[1].tolist()],
            },
            indent=1,
        ),
    )
    fig = Figure(figsize=(11, 3.8), dpi=80, constrained_layout=True)
    axes = fig.subplots(1, 3)
    shown = result.points[:: max(1, len(result.points) // 20000)]
    for ax, (i, j, name) in zip(
        axes, ((0, 1, "top (x–y)"), (0, 2, "front (x–z)"), (1, 2, "side (y–z)")), strict=True
    ):
        ax.scatter(shown[:, i], shown[:, j], s=0.5, alpha=0.3)
        bases = np.array([[0.0, 0.5, 0.0], [0.0, -0.5, 0.0]])
        ax.plot(bases[:, i], bases[:, j], "k^", label="bases")
        ax.set_title(name)
        ax.set_aspect("equal")
        ax.set_xlabel("xyz"[i] + " (m)")
        ax.set_ylabel("xyz"[j] + " (m)")
    fig.suptitle(result.summary().split(";")[0])
    save_figure(fig, paths[1])
    return paths
