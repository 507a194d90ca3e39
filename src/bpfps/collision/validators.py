"""Validators, the OMPL way: state validity, certified motion and discrete motion.

* :class:`StateValidator` -- ``is_valid(q)`` (joint ranges, then every checked pair beyond
  the safety margin) and ``clearance(q)`` (to obstacles and other bodies).
* :class:`CertifiedMotionValidator` -- ``check_motion(a, b)`` proves a straight motion free
  by conservative advancement (:func:`bpfps.collision.march.certify`), and
  ``advance(a, b)`` reports how far along it is proven free (OMPL's ``checkMotion`` with
  the last valid state), which lets planners step as far as the proof goes.
* :class:`DiscreteMotionValidator` -- the usual sampled check at a stated resolution: what
  OMPL and pyroboplan do, kept for comparison and for the paper's configuration.

All three sit on a geometry back-end (:mod:`bpfps.collision.backends`) and add the queries
they make to one shared :class:`QueryCounter`.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass

import numpy as np

from bpfps.errors import OptionError


@dataclass
class QueryCounter:
    """Geometry queries made so far (one per configuration evaluated)."""

    queries: int = 0


@dataclass
class Count:
    """Queries made inside one :func:`counting` block (``queries`` is final at its end)."""

    queries: int = 0


@contextmanager
def counting(counter: QueryCounter) -> Iterator[Count]:
    """Count the queries made inside the ``with`` block."""
    start = counter.queries
    count = Count()
    try:
        yield count
    finally:
        count.queries = counter.queries - start


class StateValidator:
    """Joint ranges, then the back-end's collision test.

    Args:
        in_range: the group's range test (``bpfps.collision.validators.range_check``).
        backend: the geometry back-end.
        counter: the shared query counter.
        fixed_valid: False when the bodies the group cannot move already collide: then no
            configuration is valid.
        fixed_clearance_m: clearance of those bodies (reported when they collide), m.
    """

    def __init__(
        self,
        in_range: Callable[[np.ndarray], bool],
        backend,
        counter: QueryCounter,
        fixed_valid: bool = True,
        fixed_clearance_m: float = math.inf,
    ) -> None:
        self.in_range = in_range
        self.backend = backend
        self.counter = counter
        self.fixed_valid = fixed_valid
        self.fixed_clearance_m = fixed_clearance_m

    def is_valid(self, q: np.ndarray) -> bool:
        """True when ``q`` is in range and no checked pair is within the margin."""
        return self.in_range(q) and self.is_collision_free(q)

    def is_collision_free(self, q: np.ndarray) -> bool:
        """True when no checked pair is within the margin (ranges not checked)."""
        self.counter.queries += 1
        return self.fixed_valid and self.backend.is_collision_free(q)

    def clearance(self, q: np.ndarray) -> float:
        """Distance minus margin to the nearest obstacle or other-arm body, m."""
        if not self.fixed_valid:
            return self.fixed_clearance_m
        self.counter.queries += 1
        return self.backend.external_clearance(q)

    def clearances(self, q: np.ndarray) -> tuple[float, float]:
        """(external, internal) clearance at ``q``, m."""
        if not self.fixed_valid:
            return self.fixed_clearance_m, self.fixed_clearance_m
        self.counter.queries += 1
        return self.backend.clearances(q)


class CertifiedMotionValidator:
    """Straight motions proven free by conservative advancement.

    Attributes:
        min_clearance_m: the smallest clearance accepted as progress, m (default 1e-4).
        max_queries: queries one check may use before it refuses the motion (500).
        probe_resolution: spacing (in the configuration norm) of the coarse collision probes
            run before a long certification (0.4 rad: the sweep in
            ``docs/results/probe-resolution.md``).
        advance_steps: queries :meth:`advance` may use (default 8).
        advance_min_fraction: :meth:`advance` stops when its proven step falls below this
            share of the motion (default 0.02).
    """

    def __init__(self, backend, counter: QueryCounter, fixed_valid: bool = True) -> None:
        self.backend = backend
        self.counter = counter
        self.fixed_valid = fixed_valid
        self.min_clearance_m = 1e-4
        self.max_queries = 500
        self.probe_resolution = 0.4
        self.advance_steps = 8
        self.advance_min_fraction = 0.02

    def _extension_settings(self) -> tuple[float, int, float, int, float]:
        """What an extension's certificate takes: the least clearance, the query budget,
        the probes' spacing, the advance's steps and its least fraction."""
        return (
            self.min_clearance_m,
            self.max_queries,
            self.probe_resolution,
            self.advance_steps,
            self.advance_min_fraction,
        )

    def _probes(self, a: np.ndarray, b: np.ndarray) -> int:
        length = math.sqrt(float((b - a) @ (b - a)))
        return math.ceil(length / self.probe_resolution) if length > 0.0 else 0

    def check(self, a: np.ndarray, b: np.ndarray) -> tuple[bool, int]:
        """(free, queries used) for the straight motion a → b."""
        if not self.fixed_valid:
            return False, 0
        free, used = self.backend.certify(
            a, b, self.min_clearance_m, self.max_queries, self._probes(a, b)
        )
        self.counter.queries += used
        return bool(free), int(used)

    def check_motion(self, a: np.ndarray, b: np.ndarray) -> bool:
        """True when the straight motion a → b is proven free."""
        return self.check(a, b)[0]

    def advance(self, a: np.ndarray, b: np.ndarray, forward: bool = True) -> float:
        """Largest proven s in [0, 1] of the motion a → a + s(b − a) (1: all of it).

        The whole motion is certified first; when that fails, the answer is how far the
        march got from ``a`` (see :func:`bpfps.collision.march.advance`). The state at s
        has a clearance above ``min_clearance_m`` (it is a valid state). ``forward`` (which
        way the path runs) does not matter in a static scene.
        """
        if not self.fixed_valid:
            return 0.0
        s, used = self.backend.advance(
            a,
            b,
            self.min_clearance_m,
            self.max_queries,
            self._probes(a, b),
            self.advance_steps,
            self.advance_min_fraction,
        )
        self.counter.queries += used
        return float(s)

    def extend(
        self,
        near: np.ndarray,
        toward: np.ndarray,
        length: float,
        forward: bool,
        certified: bool,
        columns: np.ndarray | None = None,
        base: np.ndarray | None = None,
    ) -> tuple[np.ndarray | None, bool]:
        """One planner extension: the state at most ``length`` from ``near`` toward
        ``toward`` (or, with ``certified``, as far along as is proven free), or None.
        ``columns`` and ``base``: ``near`` and ``toward`` are those columns of the
        configuration, its other values ``base``'s, and so is the state returned (only
        where the back-end ``extends_groups``).

        Returns:
            (new state or None, whether it is ``toward`` itself). With ``near`` equal to
            ``toward``: (None, True). ``forward`` does not matter in a static scene.
        """
        if not self.fixed_valid:
            return None, False
        extend = self.backend.extend
        if extend is None:
            return _generic_extend(self, near, toward, length, forward, certified)
        s, used, target, whole = extend(
            near, toward, length, certified, *self._extension_settings(), columns, base
        )
        self.counter.queries += used
        if s < 0.0:
            return None, True
        if s >= 1.0:
            return (toward, True) if whole else (target, False)
        if s < MIN_PROGRESS:
            return None, False
        return near + (target - near) * s, False

    def shorten(
        self,
        path: np.ndarray,
        draws: np.ndarray | None,
        patience: int | None,
        corner_rounds: int,
        deadline: float,
        partial: np.ndarray | None = None,
        columns: np.ndarray | None = None,
        base: np.ndarray | None = None,
    ) -> np.ndarray:
        """The shortening stages of :mod:`bpfps.planner.optimize` in one compiled call
        (back-ends with a ``shorten``: the kernel): the greedy pass, the shortcuts drawn in
        ``draws`` ((attempts, 4) uniforms; None: the greedy pass only), ``corner_rounds``
        of corner cutting, the partial shortcuts drawn in ``partial`` ((attempts, 3 c)
        uniforms, c candidates an attempt, checked best first; None: none). Every new
        segment is certified as :meth:`check_motion` would. ``columns``, ``base``: the
        path is in a group's coordinates (those columns of the configuration, the other
        joints at ``base``'s values); None: whole configurations."""
        if draws is None:
            draws = np.empty((0, 4))
        if partial is None:
            partial = np.empty((0, 3))
        path, used = self.backend.shorten(
            path,
            draws,
            0 if patience is None else patience,
            corner_rounds,
            partial,
            self.min_clearance_m,
            self.max_queries,
            self.probe_resolution,
            deadline,
            columns,
            base,
        )
        self.counter.queries += int(used)
        return path

    def grow(
        self,
        start: np.ndarray,
        goals: np.ndarray,
        lower: np.ndarray,
        upper: np.ndarray,
        gen: np.random.Generator,
        search,
        capacity: int,
        columns: np.ndarray | None = None,
        base: np.ndarray | None = None,
    ) -> tuple:
        """BPFPS-RRT's two-tree search in one compiled call (back-ends with a ``grow``: the
        kernel), every extension made as :meth:`extend` makes it (``search``: a
        :class:`bpfps.planner.core.Search`; ``columns``, ``base``: the trees are in a
        group's coordinates, those columns of the configuration, the other joints at
        ``base``'s values; empty: whole configurations). Its queries are counted here.

        Returns:
            ``Capabilities.grow``'s tuple (:mod:`bpfps.collision.kernel_grow`).
        """
        out = self.backend.grow(
            (self.fixed_valid, *self._extension_settings()),
            columns,
            base,
            search,
            gen,
            start,
            goals,
            lower,
            upper,
            capacity,
        )
        self.counter.queries += int(out[2])
        return out[:2] + out[3:]


#: A certified extension shorter than this share of its segment is not worth a node.
MIN_PROGRESS = 1e-3


def _generic_extend(validator, near, toward, length, forward, certified):
    """The same extension in Python, for back-ends without a compiled one."""
    d = toward - near
    dist = math.sqrt(float(d @ d))
    if dist == 0.0:
        return None, True
    target = toward if dist <= length else near + d * (length / dist)
    if not certified:
        # near → target whichever way the path runs (a static scene): the march queries
        # its end first, and the new state is the one that may be in collision
        ok = validator.check_motion(near, target)
        return (target, target is toward) if ok else (None, False)
    s = validator.advance(near, target, forward)
    if s >= 1.0:
        return target, target is toward
    if s < MIN_PROGRESS:
        return None, False
    return near + (target - near) * s, False


class DiscreteMotionValidator:
    """Sampled motion checks: configurations at most ``resolution`` apart must be valid.

    Args:
        state: the state validator.
        resolution: spacing of the checked configurations (configuration norm, rad), > 0.

    Raises:
        OptionError: ``resolution`` not a finite number > 0.
    """

    def __init__(self, state: StateValidator, resolution: float) -> None:
        if not (isinstance(resolution, int | float) and math.isfinite(resolution)):
            raise OptionError("resolution", resolution, "a finite step > 0 rad")
        if resolution <= 0:
            raise OptionError("resolution", resolution, "a finite step > 0 rad")
        self.state = state
        self.resolution = float(resolution)

    def check_motion(self, a: np.ndarray, b: np.ndarray) -> bool:
        """True when every sampled configuration of a → b is collision-free."""
        return self.advance(a, b) == 1.0

    def advance(self, a: np.ndarray, b: np.ndarray, forward: bool = True) -> float:
        """The last sampled s whose configuration (and every one before it) is free."""
        last = 0.0
        for s, q in interpolate_at(a, b, self.resolution, with_s=True):
            if s > 0.0 and not self.state.is_collision_free(q):
                return last
            last = s
        return 1.0


def interpolate_at(a: np.ndarray, b: np.ndarray, resolution: float, with_s: bool = False):
    """Configurations from ``a`` to ``b`` inclusive, consecutive ones ≤ ``resolution`` apart.

    The ends are ``a`` and ``b`` exactly, and every point lies in the box spanned by them
    (rounding never pushes a joint at its limit out of range). With ``with_s``, yields
    ``(s, q)`` pairs.
    """
    n = max(1, math.ceil(float(np.linalg.norm(b - a)) / resolution))
    low, high = np.minimum(a, b), np.maximum(a, b)
    yield (0.0, a) if with_s else a
    for i in range(1, n):
        q = np.clip(a + (i / n) * (b - a), low, high)
        yield (i / n, q) if with_s else q
    yield (1.0, b) if with_s else b


def check_resolution(resolution: object) -> None:
    """Raise :class:`~bpfps.errors.OptionError` unless ``resolution`` is a finite step > 0."""
    if not (isinstance(resolution, int | float) and math.isfinite(resolution) and resolution > 0):
        raise OptionError("resolution", resolution, "a finite step > 0 rad")


def densify(path: np.ndarray, resolution: float) -> np.ndarray:
    """The path's configurations with every segment sampled at most ``resolution`` apart.

    Vectorised; the segment ends are exact and each point stays in the box of its ends.

    Raises:
        OptionError: ``resolution`` not a finite number > 0.
    """
    check_resolution(resolution)
    path = np.asarray(path, dtype=np.float64)
    if path.shape[0] < 2:
        return path.copy()
    a, b = path[:-1], path[1:]
    counts = np.maximum(1, np.ceil(np.linalg.norm(b - a, axis=1) / resolution).astype(np.int64))
    seg = np.repeat(np.arange(len(a)), counts)
    first = np.repeat(np.cumsum(counts) - counts, counts)
    s = ((np.arange(int(counts.sum())) - first) / counts[seg])[:, None]
    points = np.clip(a[seg] + s * (b[seg] - a[seg]), np.minimum(a, b)[seg], np.maximum(a, b)[seg])
    return np.concatenate([points, path[-1:]])


def range_check(lower: np.ndarray, upper: np.ndarray) -> Callable[[np.ndarray], bool]:
    """A function telling whether a vector lies within [lower, upper] (inclusive).

    The hottest test in planning, so it is generated once per checker with the bounds
    written in as exact float literals (``repr`` round-trips) and the comparisons unrolled:
    about half the cost of a loop, a third of one numpy comparison. The function of a pair
    of bounds is made once a process and shared (it holds nothing else): building it costs
    ≈ 0.3 ms, and a dual-arm job makes a checker for every plan.
    """
    return _range_check(tuple(float(lo) for lo in lower), tuple(float(hi) for hi in upper))


@functools.lru_cache(maxsize=256)
def _range_check(
    lower: tuple[float, ...], upper: tuple[float, ...]
) -> Callable[[np.ndarray], bool]:
    names = [f"x{i}" for i in range(len(lower))]
    tests = " and ".join(
        f"{lo!r} <= {x} <= {hi!r}" for lo, x, hi in zip(lower, names, upper, strict=True)
    )
    source = f"def in_range(q):\n    {', '.join(names)}, = q.tolist()\n    return {tests}\n"
    namespace: dict[str, object] = {}
    exec(source, namespace)  # the source holds nothing but the bounds' float literals
    return namespace["in_range"]  # type: ignore[return-value]
