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

__all__ = ["FrameTable", "descend", "frame_poses", "puma560_branches"]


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


@nb.njit(cache=True, inline="always")
def _log3(m, out):  # pragma: no cover - compiled
    """The rotation vector of the 3×3 rotation ``m`` (angle in [0, π]) into ``out``."""
    c = 0.5 * (m[0, 0] + m[1, 1] + m[2, 2] - 1.0)
    c = min(1.0, max(-1.0, c))
    theta = math.acos(c)
    vx, vy, vz = m[2, 1] - m[1, 2], m[0, 2] - m[2, 0], m[1, 0] - m[0, 1]
    if theta < 1e-6:
        out[0], out[1], out[2] = 0.5 * vx, 0.5 * vy, 0.5 * vz
    elif theta < math.pi - 1e-6:
        f = theta / (2.0 * math.sin(theta))
        out[0], out[1], out[2] = f * vx, f * vy, f * vz
    else:  # near π: the axis from the diagonal, its sign from the skew part
        ax = math.sqrt(max(0.0, (m[0, 0] + 1.0) / 2.0))
        ay = math.sqrt(max(0.0, (m[1, 1] + 1.0) / 2.0))
        az = math.sqrt(max(0.0, (m[2, 2] + 1.0) / 2.0))
        if vx < 0.0:
            ax = -ax
        if vy < 0.0:
            ay = -ay
        if vz < 0.0:
            az = -az
        out[0], out[1], out[2] = theta * ax, theta * ay, theta * az
    return theta


@nb.njit(cache=True)
def descend(
    jt,
    full,
    idx,
    rows,
    frame_row,
    frame,
    target_r,
    target_p,
    weights,
    tol,
    lower,
    upper,
    q0,
    iterations,
    stall_window,
    stall_ratio,
    damping,
):  # pragma: no cover - compiled
    """Damped least squares of one frame toward a pose, compiled: the same steps as
    :func:`bpfps.ik._descend` (the weighted error: position in the world's axes, rotation
    ``log3(R*ᵀR)`` in the target's; the Jacobian's rotation rows through ``Jlog3``; steps
    projected back into [lower, upper]; a stalled descent given up when ``stall_window``
    > 0). ``idx``: the group's columns of ``full``; ``rows``: its joints' rows of ``jt``;
    ``frame``: the frame in its joint's (row ``frame_row``) coordinates. Returns the group's
    configuration (the caller measures where it puts the frame)."""
    k = idx.shape[0]
    x = full.copy()
    q = q0.copy()
    rot = np.empty((jt.shape[0], 3, 3))
    pos = np.empty((jt.shape[0], 3))
    r = np.empty((3, 3))
    rel = np.empty((3, 3))
    p = np.empty(3)
    e = np.empty(6)
    v = np.empty(3)
    jac = np.zeros((6, k))
    history = np.empty(iterations)
    for it in range(iterations):
        for i in range(k):
            x[idx[i]] = q[i]
        forward(jt, x, rot, pos)
        fr = frame_row
        for a in range(3):
            p[a] = pos[fr, a]
            for b in range(3):
                r[a, b] = 0.0
                for c in range(3):
                    r[a, b] += rot[fr, a, c] * frame[c, b]
            for c in range(3):
                p[a] += rot[fr, a, c] * frame[c, 3]
        for a in range(3):
            for b in range(3):
                rel[a, b] = 0.0
                for c in range(3):
                    rel[a, b] += target_r[c, a] * r[c, b]
        theta = _log3(rel, v)
        worst = 0.0
        done = True
        for a in range(3):
            e[a] = weights[a] * (p[a] - target_p[a])
            e[3 + a] = weights[3 + a] * v[a]
        for a in range(6):
            worst = max(worst, abs(e[a]))
            if abs(e[a]) > tol[a]:
                done = False
        if done:
            break
        history[it] = worst
        if stall_window > 0 and it >= stall_window:
            if worst > stall_ratio * history[it - stall_window]:
                break
        # Jlog3 of rel (the inverse right Jacobian) for the rotation rows
        if theta < 1e-6:
            coef = 1.0 / 12.0
        else:
            coef = 1.0 / (theta * theta) - (1.0 + math.cos(theta)) / (2.0 * theta * math.sin(theta))
        sk = np.array([[0.0, -v[2], v[1]], [v[2], 0.0, -v[0]], [-v[1], v[0], 0.0]])
        jl = np.eye(3) + 0.5 * sk + coef * (sk @ sk)
        for i in range(k):
            row = rows[i]
            ax = np.zeros(3)
            for a in range(3):
                for c in range(3):
                    ax[a] += rot[row, a, c] * jt[row, 3 + c]
            if jt[row, 0] == 1.0:  # prismatic: moves the frame along its axis
                for a in range(3):
                    jac[a, i] = weights[a] * ax[a]
                    jac[3 + a, i] = 0.0
                continue
            d0, d1, d2 = p[0] - pos[row, 0], p[1] - pos[row, 1], p[2] - pos[row, 2]
            jac[0, i] = weights[0] * (ax[1] * d2 - ax[2] * d1)
            jac[1, i] = weights[1] * (ax[2] * d0 - ax[0] * d2)
            jac[2, i] = weights[2] * (ax[0] * d1 - ax[1] * d0)
            # the frame's angular velocity in its own axes (Rᵀ·axis), through Jlog3
            loc = np.zeros(3)
            for a in range(3):
                for c in range(3):
                    loc[a] += r[c, a] * ax[c]
            for a in range(3):
                acc = 0.0
                for c in range(3):
                    acc += jl[a, c] * loc[c]
                jac[3 + a, i] = weights[3 + a] * acc
        m = jac @ jac.T
        for a in range(6):
            m[a, a] += damping
        step = jac.T @ np.linalg.solve(m, e)
        for i in range(k):
            q[i] = min(upper[i], max(lower[i], q[i] - step[i]))
    return q


@nb.njit(cache=True)
def _wrap(t):  # pragma: no cover - compiled
    """``t`` in [−π, π] (``math.remainder(t, 2π)``)."""
    return t - 2.0 * math.pi * np.round(t / (2.0 * math.pi))


@nb.njit(cache=True)
def puma560_branches(pose, a2, a3, d3, d4, out):  # pragma: no cover - compiled
    """The eight closed-form branches of a PUMA560 wrist-partitioned arm into ``out`` (8, 6).

    ``pose`` is the flange (DH frame 6) in the arm's base (DH frame 0); ``a2, a3, d3, d4``
    are its DH lengths. Row ``4·shoulder + 2·elbow + wrist`` holds shoulder left/right ×
    elbow up/down × wrist flip/no flip (Paul and Zhang, as in Corke's ``ikine6s``); a
    branch beyond reach is a row of NaN. :func:`bpfps.ik.puma560_ik` is the documented
    entry point.
    """
    px, py, pz = pose[0, 3], pose[1, 3], pose[2, 3]
    ox, oy, oz = pose[0, 1], pose[1, 1], pose[2, 1]
    ax, ay, az = pose[0, 2], pose[1, 2], pose[2, 2]
    out[:] = np.nan
    reach = math.hypot(px, py)
    for shoulder_row in range(2):
        if reach < abs(d3):
            continue
        shoulder = math.asin(d3 / reach)
        t1 = math.atan2(py, px) + (shoulder if shoulder_row == 0 else math.pi - shoulder)
        c1, s1 = math.cos(t1), math.sin(t1)
        v114 = px * c1 + py * s1
        r = math.hypot(v114, pz)
        cos_psi = (a2 * a2 - d4 * d4 - a3 * a3 + v114 * v114 + pz * pz) / (2.0 * a2 * r)
        if not -1.0 <= cos_psi <= 1.0:
            continue
        psi = math.acos(cos_psi)
        v113 = c1 * ax + s1 * ay
        v323 = c1 * ay - s1 * ax
        v112 = c1 * ox + s1 * oy
        v132 = s1 * ox - c1 * oy
        for elbow_row in range(2):
            elbow = 1.0 if elbow_row == 0 else -1.0
            t2 = math.atan2(pz, v114) + elbow * psi
            c2, s2 = math.cos(t2), math.sin(t2)
            t3 = math.atan2(a3, d4) - math.atan2(c2 * v114 + s2 * pz - a2, c2 * pz - s2 * v114)
            c23, s23 = math.cos(t2 + t3), math.sin(t2 + t3)
            v313 = c23 * v113 + s23 * az
            v312 = v112 * c23 + oz * s23
            v322 = -v112 * s23 + oz * c23
            for wrist_row in range(2):
                wrist = 1.0 if wrist_row == 0 else -1.0
                t4 = math.atan2(wrist * v323, wrist * v313)
                c4, s4 = math.cos(t4), math.sin(t4)
                t5 = math.atan2(-c4 * v313 - v323 * s4, -v113 * s23 + az * c23)
                v412 = v312 * c4 - v132 * s4
                v432 = v312 * s4 + v132 * c4
                t6 = math.atan2(-v412 * math.cos(t5) - v322 * math.sin(t5), -v432)
                row = 4 * shoulder_row + 2 * elbow_row + wrist_row
                out[row, 0] = _wrap(t1)
                out[row, 1] = _wrap(t2)
                out[row, 2] = _wrap(t3)
                out[row, 3] = _wrap(t4)
                out[row, 4] = _wrap(t5)
                out[row, 5] = _wrap(t6)
