"""Segments drawn for the certificate's tests: straight motions that start near contact."""

from __future__ import annotations

import numpy as np


def near_contact_segment(checker, rng, shortest: float, longest: float, within: float = 0.01):
    """One draw: a start in the group's box, valid and within ``within`` m of contact, and
    an end ``shortest``–``longest`` rad away in a random direction (clipped to the box);
    None when the drawn start is not near contact."""
    g = checker.group
    a = rng.uniform(g.lower, g.upper)
    if not (checker.is_valid(a) and min(checker.clearances(a)) < within):
        return None
    d = rng.normal(size=g.size)
    b = np.clip(a + rng.uniform(shortest, longest) * d / np.linalg.norm(d), g.lower, g.upper)
    return a, b


def near_contact_segments(checker, rng, shortest: float, longest: float, draws: int):
    """The segments of :func:`near_contact_segment` over at most ``draws`` draws (the
    caller stops when it has enough)."""
    for _ in range(draws):
        drawn = near_contact_segment(checker, rng, shortest, longest)
        if drawn is not None:
            yield drawn
