"""Sampled motions: states along a straight motion, coarse first (not a proof).

The lazy planners grow their trees on them (:mod:`bpfps.planner.rrt`), and the shortening
stages screen their candidate segments with them (:mod:`bpfps.planner.optimize`): a motion
with a state in collision can never be certified, so refusing it on that state decides as
the certificate would, only sooner.
"""

from __future__ import annotations

import functools
import math

import numpy as np


@functools.lru_cache(maxsize=256)
def bisection_order(n: int) -> tuple[float, ...]:
    """The interior points k/n (0 < k < n) of a motion cut into n pieces, coarse first:
    the middle, then the quarters, and so on (OMPL's discrete motion validator's order)."""
    order: list[int] = []
    seen = {0, n}
    queue = [(0, n)]
    while queue:
        nxt = []
        for lo, hi in queue:
            mid = (lo + hi) // 2
            if mid not in seen:
                seen.add(mid)
                order.append(mid)
            if mid - lo > 1:
                nxt.append((lo, mid))
            if hi - mid > 1:
                nxt.append((mid, hi))
        queue = nxt
    return tuple(k / n for k in order)


@functools.lru_cache(maxsize=256)
def sample_parameters(n: int) -> np.ndarray:
    """The parameters of a motion cut into n pieces, in the order they are checked: 1.0
    (the end: most refused motions end in collision), then the interior coarse first."""
    return np.array((1.0, *bisection_order(n)))


def sampled_motion(
    is_valid, a: np.ndarray, b: np.ndarray, resolution: float, check_states=None
) -> bool:
    """True when ``b`` and states at most ``resolution`` apart along a → b (coarse first)
    are valid. Not a proof: states between them are not checked. ``check_states(a, b,
    ts)`` (a checker's, optional) checks the states at parameters ``ts`` in one call."""
    d = b - a
    ts = sample_parameters(max(1, math.ceil(math.sqrt(float(d @ d)) / resolution)))
    if check_states is not None:
        return check_states(a, b, ts)
    return all(is_valid(a + d * t) for t in ts)


def screened(checker):
    """``checker.check_motion``, screened by sampled states where the checker is lazy
    (``lazy_resolution`` and ``check_states``): a motion with a sampled state in collision
    is refused without its certificate. The decisions are the certificate's; the refusals
    cost a few state checks instead of a march."""
    caps = checker.capabilities
    resolution, states = caps.lazy_resolution, caps.check_states
    if resolution is None or states is None:
        return checker.check_motion
    certified = checker.check_motion

    def check(a: np.ndarray, b: np.ndarray) -> bool:
        d = b - a
        ts = sample_parameters(max(1, math.ceil(math.sqrt(float(d @ d)) / resolution)))
        return states(a, b, ts[1:]) and certified(a, b)  # the ends are on a checked path

    return check
