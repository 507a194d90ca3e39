"""A 3-D point among spheres: the paper's §5 experiments (E1 = Table 3, E2 = Table 4).

Units are millimetres throughout, as in the paper. The planning space is the box
``[0, 200]^3`` mm: it holds the start ``[10, 10, 10]``, the goal ``[150, 150, 150]`` and every
sphere of both scenes with room to go around them (the paper does not state its bounds).

E1 (Table 3) -- the paper says "five balls of different specifications" but gives neither
centres nor radii. The scene shipped here (:data:`TABLE3_SPHERES`) is designed so that the
straight line start→goal is blocked by a large sphere on the diagonal and the obvious detours
around it are partly closed by four smaller ones:

=====  ======================  ===========
index  centre (mm)             radius (mm)
=====  ======================  ===========
0      (80, 80, 80)            30
1      (45, 45, 95)            20
2      (115, 115, 65)          20
3      (115, 50, 110)          20
4      (50, 110, 50)           20
=====  ======================  ===========

Sphere 0 holds the diagonal's midpoint region (the line passes through its centre); spheres
1-4 sit around it, off the diagonal, two above and two below the plane that the line spans
with the z axis, so that every side has an obstacle. The straight-line distance is
140·√3 ≈ 242.5 mm.

E2 (Table 4, the ablation) -- the paper's four spheres: centres (100, 100, 100),
(50, 60, 60), (100, 60, 60), (50, 110, 80) mm, radii 30, 20, 20, 20 mm.
"""

from __future__ import annotations

import math

import numpy as np

from bpfps.errors import OptionError
from bpfps.planner.core import BoxSpace, Capabilities, Problem

POINT_LOWER_MM = np.zeros(3)
"""Lower corner of the paper's point space, mm."""
POINT_UPPER_MM = np.full(3, 200.0)
"""Upper corner of the paper's point space, mm."""
PAPER_START_MM = np.array([10.0, 10.0, 10.0])
"""The paper's start point, mm."""
PAPER_GOAL_MM = np.array([150.0, 150.0, 150.0])
"""The paper's goal point, mm."""
PAPER_STEP_MM = 10.0
"""The paper's step size δ, mm."""
_FAST_MAX_SPHERES = 16

TABLE3_SPHERES: tuple[np.ndarray, np.ndarray] = (
    np.array(
        [
            [80.0, 80.0, 80.0],
            [45.0, 45.0, 95.0],
            [115.0, 115.0, 65.0],
            [115.0, 50.0, 110.0],
            [50.0, 110.0, 50.0],
        ]
    ),
    np.array([30.0, 20.0, 20.0, 20.0, 20.0]),
)
"""E1's five spheres (centres in mm, radii in mm); designed here, see the module docstring."""

TABLE4_SPHERES: tuple[np.ndarray, np.ndarray] = (
    np.array(
        [
            [100.0, 100.0, 100.0],
            [50.0, 60.0, 60.0],
            [100.0, 60.0, 60.0],
            [50.0, 110.0, 80.0],
        ]
    ),
    np.array([30.0, 20.0, 20.0, 20.0]),
)
"""E2's four spheres as printed in the paper (centres in mm, radii in mm)."""


class PointSphereChecker:
    """Validity of a point among spheres, with exact segment tests.

    Implements :class:`bpfps.planner.core.ValidityChecker`. A point is valid when its
    distance to every sphere centre exceeds that sphere's radius plus the margin; a straight
    motion is valid when the *minimum distance from every centre to the segment* exceeds
    radius plus margin (closed form, no sampling).

    Args:
        centres: sphere centres, shape (k, 3) (any dimension d works: shape (k, d)), in mm.
        radii: sphere radii, shape (k,), in mm, each > 0.
        margin_mm: safety distance added to every radius, in mm, >= 0. Default 0.

    Attributes:
        queries: number of calls to ``is_valid``, ``check_motion``, ``clearance`` and
            ``repulsion`` so far.

    Raises:
        OptionError: if the shapes disagree, a radius is not positive and finite, or the
            margin is negative or not finite.
    """

    def __init__(self, centres: np.ndarray, radii: np.ndarray, margin_mm: float = 0.0) -> None:
        c = np.asarray(centres, dtype=np.float64)
        r = np.asarray(radii, dtype=np.float64).ravel()
        if c.ndim != 2 or c.shape[0] != r.shape[0] or c.shape[0] == 0:
            raise OptionError("centres/radii", (c.shape, r.shape), "shapes (k, d) and (k,), k>0")
        if not (np.all(np.isfinite(c)) and np.all(np.isfinite(r)) and np.all(r > 0)):
            raise OptionError("radii", r.tolist(), "finite and > 0, with finite centres")
        if not (np.isfinite(margin_mm) and margin_mm >= 0):
            raise OptionError("margin_mm", margin_mm, "finite and >= 0")
        self.centres = c
        self.radii = r
        self.margin_mm = float(margin_mm)
        self._reach = r + self.margin_mm
        self._reach2 = self._reach**2
        # 3-D scenes with few spheres: plain float arithmetic beats numpy's per-call overhead
        self._fast = c.shape[1] == 3 and c.shape[0] <= _FAST_MAX_SPHERES
        self._spheres = [
            (float(x), float(y), float(z), float(r2))
            for (x, y, z), r2 in zip(c.tolist() if self._fast else [], self._reach2, strict=False)
        ]
        self._reach_list = self._reach.tolist()
        self.queries = 0

    #: Nothing beyond the protocol: the planners steer and check in Python.
    capabilities = Capabilities()

    def is_valid(self, q: np.ndarray) -> bool:
        """True when ``q`` is farther than radius + margin from every centre."""
        self.queries += 1
        if self._fast:
            x, y, z = q.tolist()
            for cx, cy, cz, r2 in self._spheres:
                dx, dy, dz = x - cx, y - cy, z - cz
                if dx * dx + dy * dy + dz * dz <= r2:
                    return False
            return True
        d = self.centres - q
        return bool(np.all(np.einsum("ij,ij->i", d, d) > self._reach2))

    def check_motion(self, a: np.ndarray, b: np.ndarray) -> bool:
        """True when the whole segment ``a``→``b`` keeps more than radius + margin from
        every centre (exact closest-point test; ``a`` need not be assumed valid)."""
        self.queries += 1
        if self._fast:
            return self._check_motion_3d(a, b)
        ab = b - a
        ac = self.centres - a
        len2 = float(ab @ ab)
        if len2 > 0.0:
            t = np.clip(ac @ ab / len2, 0.0, 1.0)
            ac = ac - t[:, None] * ab
        return bool(np.all(np.einsum("ij,ij->i", ac, ac) > self._reach2))

    def _check_motion_3d(self, a: np.ndarray, b: np.ndarray) -> bool:
        ax, ay, az = a.tolist()
        bx, by, bz = b.tolist()
        ux, uy, uz = bx - ax, by - ay, bz - az
        len2 = ux * ux + uy * uy + uz * uz
        for cx, cy, cz, r2 in self._spheres:
            wx, wy, wz = cx - ax, cy - ay, cz - az
            if len2 > 0.0:
                t = (wx * ux + wy * uy + wz * uz) / len2
                if t > 1.0:
                    t = 1.0
                elif t < 0.0:
                    t = 0.0
                wx -= t * ux
                wy -= t * uy
                wz -= t * uz
            if wx * wx + wy * wy + wz * wz <= r2:
                return False
        return True

    def advance(self, a: np.ndarray, b: np.ndarray, forward: bool = True) -> float:
        """Largest s with a → a + s(b − a) free: just short of the first sphere it enters
        (exact: the smallest root of ``|a + s(b − a) − c|² = (r + margin)²``), 1.0 if none."""
        self.queries += 1
        ab = b - a
        len2 = float(ab @ ab)
        if len2 == 0.0:
            return 1.0
        w = a - self.centres
        half_b = w @ ab
        c = np.einsum("ij,ij->i", w, w) - self._reach2
        disc = half_b * half_b - len2 * c
        hit = 1.0
        for hb, cc, dd in zip(half_b.tolist(), c.tolist(), disc.tolist(), strict=True):
            if cc <= 0.0:
                return 0.0  # a itself is inside
            if dd > 0.0 and hb < 0.0:
                s = (-hb - math.sqrt(dd)) / len2
                hit = min(hit, s)
        if hit >= 1.0:
            return 1.0
        # stop short of the surface by 1e-9 of the motion (the state there is valid)
        return max(0.0, hit - 1e-9)

    def clearance(self, q: np.ndarray) -> float:
        """min over spheres of ``|q - c| - r - margin``, in mm (negative inside a sphere)."""
        self.queries += 1
        if self._fast:
            x, y, z = q.tolist()
            return min(
                math.sqrt((x - cx) ** 2 + (y - cy) ** 2 + (z - cz) ** 2) - reach
                for (cx, cy, cz, _), reach in zip(self._spheres, self._reach_list, strict=True)
            )
        return float(np.min(np.linalg.norm(self.centres - q, axis=1) - self._reach))

    def repulsion(self, q: np.ndarray) -> np.ndarray:
        """Unit vector from the nearest sphere's centre (by surface distance) to ``q``.

        Zero when ``q`` is exactly at that centre.
        """
        self.queries += 1
        d = q - self.centres
        dist = np.linalg.norm(d, axis=1)
        i = int(np.argmin(dist - self._reach))
        if dist[i] == 0.0:
            return np.zeros_like(q, dtype=np.float64)
        return d[i] / dist[i]


def point_space() -> BoxSpace:
    """The paper's point space: the box [0, 200]^3 mm with coordinates x, y, z."""
    return BoxSpace(POINT_LOWER_MM, POINT_UPPER_MM, names=["x", "y", "z"])


def sphere_problem(
    centres: np.ndarray,
    radii: np.ndarray,
    start: np.ndarray = PAPER_START_MM,
    goal: np.ndarray = PAPER_GOAL_MM,
    margin_mm: float = 0.0,
) -> Problem:
    """A point problem in :func:`point_space` among the given spheres (all in mm).

    Raises:
        OutOfBoundsError: if start or goal lies outside [0, 200]^3 mm.
        OptionError: bad sphere data (see :class:`PointSphereChecker`).
    """
    checker = PointSphereChecker(centres, radii, margin_mm)
    return Problem(point_space(), checker, np.asarray(start), np.asarray(goal))


def table3_problem(margin_mm: float = 0.0) -> Problem:
    """E1 (paper Table 3): start [10,10,10], goal [150,150,150] mm, five designed spheres."""
    return sphere_problem(*TABLE3_SPHERES, margin_mm=margin_mm)


def table4_problem(margin_mm: float = 0.0) -> Problem:
    """E2 (paper Table 4, ablation): the paper's four spheres, same start and goal."""
    return sphere_problem(*TABLE4_SPHERES, margin_mm=margin_mm)


def fibonacci_shell(
    centre: np.ndarray, shell_radius: float, ball_radius: float, n: int, min_axis: float
) -> tuple[np.ndarray, np.ndarray]:
    """Balls on a Fibonacci lattice of a sphere, keeping lattice directions with x >= min_axis.

    ``min_axis = -1`` gives a closed hollow; ``min_axis > -1`` a cup that opens toward -x.

    Args:
        centre: centre of the shell, shape (3,), mm.
        shell_radius: radius of the lattice sphere, mm.
        ball_radius: radius of every ball, mm.
        n: lattice points on the whole sphere (before the cut).
        min_axis: keep directions whose x component is >= this, in [-1, 1].

    Returns:
        ``(centres (k, 3), radii (k,))`` in mm.
    """
    i = np.arange(n) + 0.5
    x = 1.0 - 2.0 * i / n
    phi = np.pi * (1.0 + 5.0**0.5) * i
    ring = np.sqrt(1.0 - x * x)
    dirs = np.stack([x, ring * np.cos(phi), ring * np.sin(phi)], axis=1)
    dirs = dirs[dirs[:, 0] >= min_axis]
    return np.asarray(centre, dtype=np.float64) + shell_radius * dirs, np.full(
        dirs.shape[0], float(ball_radius)
    )


def cup_trap_problem() -> Problem:
    """The completeness trap (SPEC §4): the start inside a cup that opens away from the goal.

    The start (60, 100, 100) mm is the centre of a cup of 270 balls of radius 8 mm on a
    25 mm shell (lattice directions with x >= -0.35; the opening faces -x); the goal
    (160, 100, 100) mm lies in the +x direction. Every step of the paper's field (kg > kr)
    points within 42° of +x, into the cup's wall.
    """
    start = np.array([60.0, 100.0, 100.0])
    goal = np.array([160.0, 100.0, 100.0])
    return sphere_problem(*fibonacci_shell(start, 25.0, 8.0, 400, -0.35), start, goal)


def enclosed_goal_problem() -> Problem:
    """The goal (140, 140, 140) mm inside a closed hollow of balls: valid but unreachable."""
    start = np.array([20.0, 20.0, 20.0])
    goal = np.array([140.0, 140.0, 140.0])
    return sphere_problem(*fibonacci_shell(goal, 25.0, 8.0, 400, -1.0), start, goal)
