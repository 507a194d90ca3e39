"""Reference kinematics written independently of bpfps: the DH product of Table 2."""

from __future__ import annotations

import numpy as np

# The paper's Table 2, written out here independently of bpfps.urdf.dh:
# (d [m], a [m], alpha [deg]) per row.
DH_TABLE = [
    (0.0, 0.0, 90.0),
    (0.0, 0.4318, 0.0),
    (0.15, 0.0203, -90.0),
    (0.4318, 0.0, 90.0),
    (0.0, 0.0, -90.0),
    (0.0, 0.0, 0.0),
]


def dh_frames(q: np.ndarray, base: np.ndarray, mirror: bool = False) -> list[np.ndarray]:
    """World frames 0..6 of the DH chain Rz(θ)·Tz(d)·Tx(a)·Rx(α) (slave: θ, α negated)."""
    sign = -1.0 if mirror else 1.0
    frames = [base]
    T = base
    for theta, (d, a, alpha_deg) in zip(q, DH_TABLE, strict=True):
        th, al = sign * theta, sign * np.radians(alpha_deg)
        rz = np.array(
            [
                [np.cos(th), -np.sin(th), 0, 0],
                [np.sin(th), np.cos(th), 0, 0],
                [0, 0, 1, 0],
                [0, 0, 0, 1],
            ]
        )
        tz = np.eye(4)
        tz[2, 3] = d
        tx = np.eye(4)
        tx[0, 3] = a
        rx = np.array(
            [
                [1, 0, 0, 0],
                [0, np.cos(al), -np.sin(al), 0],
                [0, np.sin(al), np.cos(al), 0],
                [0, 0, 0, 1],
            ]
        )
        T = T @ rz @ tz @ tx @ rx
        frames.append(T)
    return frames


def translation(x: float, y: float, z: float) -> np.ndarray:
    T = np.eye(4)
    T[:3, 3] = (x, y, z)
    return T
