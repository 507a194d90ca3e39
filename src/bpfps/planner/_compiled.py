"""Small compiled helpers of the planners' inner loop (numba, compiled or loaded from
numba's cache at import, never inside a planner's time cap).

Each replaces a handful of numpy calls on short vectors, whose per-call overhead (about
0.5 µs each) dominates a point-space iteration.
"""

from __future__ import annotations

import math
import warnings

import numpy as np

from bpfps import jit  # noqa: F401  (numba's cache folder, chosen before any decoration)

with warnings.catch_warnings():
    warnings.simplefilter("ignore")
    import numba as nb


@nb.njit(cache=True)
def bpfps_proposal(
    q_near, q_rand, goal, d2, gamma, delta, angle, field, kr, kg, rep, k_rep, fade, lower, upper
):  # pragma: no cover - compiled
    """One BPFPS-RRT extension's arithmetic (parts B and C of the paper).

    Args:
        q_near, q_rand, goal: the nearest node, the sample, the tree's goal, shape (dim,).
        d2: |q_rand - q_near|^2 (> 0).
        gamma: the iteration's γ in [0, 1).
        delta: the step δ of this extension.
        angle: part B on: S = δ(2 - γ) when angle(q_rand - q_near, goal - q_near) <= π/2,
            else δγ; off: S = δ.
        field: part C on: compute the field's target (else only S).
        kr, kg: random and goal gains.
        rep: the node's repulsion vector (zeros without repulsion), k_rep its gain, fade
            the distance to the goal below which the repulsion fades (0: never).
        lower, upper: the box.

    Returns:
        ``(S, dot, |goal - q_near|, target, |force|, usable)``: the dot product of the two
        directions, the field target ``q_near + force·scale`` (force capped at the distance
        to the goal) and whether the target is usable (a non-zero move, inside the box).
    """
    dim = q_near.shape[0]
    dot = 0.0
    ng2 = 0.0
    for k in range(dim):
        dg = goal[k] - q_near[k]
        dot += (q_rand[k] - q_near[k]) * dg
        ng2 += dg * dg
    ng = math.sqrt(ng2)
    if angle:
        step = delta * (2.0 - gamma) if dot >= 0.0 else delta * gamma
    else:
        step = delta
    target = np.empty(dim)
    if not field:
        return step, dot, ng, target, 0.0, False
    alpha = step * kr / math.sqrt(d2)
    beta = step * kg / ng if ng > 0.0 else 0.0
    weight = step * k_rep
    if fade > 0.0:
        weight *= min(1.0, ng / fade)
    nf2 = 0.0
    for k in range(dim):
        f = (q_rand[k] - q_near[k]) * alpha + (goal[k] - q_near[k]) * beta + weight * rep[k]
        target[k] = f
        nf2 += f * f
    nf = math.sqrt(nf2)
    scale = ng / nf if nf > ng > 0.0 else 1.0
    usable = nf > 0.0
    moved = False
    for k in range(dim):
        v = q_near[k] + target[k] * scale
        target[k] = v
        if v < lower[k] or v > upper[k]:
            usable = False
        if v != q_near[k]:
            moved = True
    return step, dot, ng, target, nf, usable and moved


@nb.njit(cache=True)
def distance(a, b):  # pragma: no cover - compiled
    """|a − b|, summed in order (a BLAS dot product may sum otherwise and round
    differently: the compiled search, :mod:`bpfps.collision.kernel_grow`, sums so)."""
    total = 0.0
    for k in range(a.shape[0]):
        d = a[k] - b[k]
        total += d * d
    return math.sqrt(total)


def _warm() -> None:
    z = np.zeros(2)
    o = np.ones(2)
    ro = np.ones(2)
    ro.flags.writeable = False
    for q_rand in (o, ro):
        bpfps_proposal(z, q_rand, o, 2.0, 0.5, 0.1, True, True, 1.0, 1.5, z, 0.0, 0.0, z, o)
    distance(z, o)


_warm()
