"""Frames of a robot at many configurations in one compiled pass.

:func:`frame_poses` places frames fixed on joints (a flange, a flange composed with a fixed
offset) at every configuration of a batch, and sums each frame's lever arms to a chosen set
of joints: ``Σ_j |p − o_j|``, how fast (m a radian of every joint at once) revolute joints
can move the point. Cartesian moves (:mod:`bpfps.cartesian`) and closed chains
(:mod:`bpfps.dualarm.carry`) bound how far a frame strays between samples with it.
"""

from __future__ import annotations

import math

import numba as nb
import numpy as np
import pinocchio as pin

from bpfps import jit  # noqa: F401  numba's cache folder, chosen before any decoration
from bpfps.collision.kernel import KernelUnsupported, forward, joint_rows

__all__ = ["FrameTable", "frame_poses"]


@nb.njit(cache=True)
def _frame_poses(jt, qs, frames, rows, pos_out, rot_out, lever_out):  # pragma: no cover
    rot = np.empty((jt.shape[0], 3, 3))
    pos = np.empty((jt.shape[0], 3))
    for m in range(qs.shape[0]):
        forward(jt, qs[m], rot, pos)
        for k in range(frames.shape[0]):
            j = rows[k, 0]
            for r in range(3):
                acc = pos[j, r]
                for c in range(3):
                    acc += rot[j, r, c] * frames[k, c, 3]
                pos_out[m, k, r] = acc
                for c in range(3):
                    rot_out[m, k, r, c] = (
                        rot[j, r, 0] * frames[k, 0, c]
                        + rot[j, r, 1] * frames[k, 1, c]
                        + rot[j, r, 2] * frames[k, 2, c]
                    )
            lever = 0.0
            for i in range(1, rows.shape[1]):
                o = rows[k, i]
                if o < 0:
                    continue
                lever += math.sqrt(
                    (pos_out[m, k, 0] - pos[o, 0]) ** 2
                    + (pos_out[m, k, 1] - pos[o, 1]) ** 2
                    + (pos_out[m, k, 2] - pos[o, 2]) ** 2
                )
            lever_out[m, k] = lever


class FrameTable:
    """Frames to place: each a robot frame composed with an offset, and the joints whose
    lever arms to it are summed.

    Args:
        model: the Pinocchio model.
        frames: frame names.
        offsets: a ``pinocchio.SE3`` per frame (None: none), in the frame's coordinates.
        levers: per frame, the joint ids (Pinocchio's) whose lever arms are summed.
    """

    def __init__(self, model: pin.Model, frames, offsets=None, levers=()) -> None:
        self.model = model
        try:
            self.jt = joint_rows(model)
        except KernelUnsupported:  # joints the kernel does not model: Pinocchio instead
            self.jt = None
        offsets = list(offsets) if offsets is not None else [None] * len(frames)
        placed = []
        for name, offset in zip(frames, offsets, strict=True):
            frame = model.frames[model.getFrameId(name)]
            placement = frame.placement if offset is None else frame.placement * offset
            placed.append((frame.parentJoint - 1, placement.homogeneous))
        self.frames = np.ascontiguousarray(np.stack([h for _, h in placed]))
        width = 1 + max((len(j) for j in levers), default=0)
        self.rows = np.full((len(placed), width), -1, dtype=np.int64)
        for k, (row, _) in enumerate(placed):
            self.rows[k, 0] = row
            joints = levers[k] if k < len(levers) else ()
            self.rows[k, 1 : 1 + len(joints)] = [j - 1 for j in joints]


def frame_poses(table: FrameTable, qs: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(positions (n, K, 3), rotations (n, K, 3, 3), lever sums (n, K)) of the table's K
    frames at the full configurations ``qs`` (n, nq)."""
    qs = np.ascontiguousarray(np.atleast_2d(qs), dtype=np.float64)
    n, k = len(qs), len(table.frames)
    pos, rot, lever = np.empty((n, k, 3)), np.empty((n, k, 3, 3)), np.empty((n, k))
    if table.jt is not None:
        _frame_poses(table.jt, qs, table.frames, table.rows, pos, rot, lever)
        return pos, rot, lever
    model = table.model
    data = model.createData()
    for m, q in enumerate(qs):
        pin.forwardKinematics(model, data, q)
        for f, frame in enumerate(table.frames):
            row = table.rows[f]
            placed = data.oMi[int(row[0]) + 1].homogeneous @ frame
            pos[m, f], rot[m, f] = placed[:3, 3], placed[:3, :3]
            joints = [int(o) + 1 for o in row[1:] if o >= 0]
            lever[m, f] = sum(np.linalg.norm(pos[m, f] - data.oMi[j].translation) for j in joints)
    return pos, rot, lever
