"""Timed motions of several arms, and their replay: every pair checked at fine time steps.

A :class:`Motion` holds one :class:`~bpfps.trajectory.Trajectory` per joint group (``main``
and ``slave``, or ``both``) and the configuration of the joints in none of them; it gives
the robot's full configuration at any time (an arm whose motion has ended holds its last
waypoint).

:func:`replay` samples the executed motion finely in time -- at most ``1 / rate_hz`` apart
and so that no joint moves more than ``max_step_rad`` between samples -- and checks every
pair of the scene's collision model (arm–arm, arm–obstacle, within each arm), with no
culling and on the full model. It reports the smallest clearance, when it occurs and for
which pair, and, for a motion that collides, its first contact (time, pair, penetration
depth from Coal). On the kernel a sample is measured unless the clearance of the last one
measured, less how far the motion since can have brought any pair closer (the static rate
bounds), already proves it neither in contact nor the smallest; every
:data:`REPLAY_FIRST_LOOK`-th sample is measured first, so that "the smallest so far" starts
near the motion's smallest and the approach to it passes on the bound too. The answer is
the same as measuring every sample, at a fraction of the cost (``Replay.measured``: 4–8 %
of the samples on the shipped dual-arm scenarios, 19–45 % without the first look). The
pair distances come from the compiled kernel where it covers the scene (validated against
Coal to 1e-9 m in the tests), from Coal otherwise. On mesh robots Coal is asked only where
the kernel's bounding bodies leave the answer open (:func:`_bounded_min_clearance`: the
pairs it may have to measure chosen in one compiled call, a pair no joint moves measured
once, and a measured sample bounding its neighbours pair by pair).
"""

from __future__ import annotations

import bisect
import math
import warnings
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from bpfps import jit  # noqa: F401  numba's cache folder, chosen before any decoration
from bpfps.collision import kernel
from bpfps.collision.kernel import KernelUnsupported
from bpfps.collision.pairs import body_reach
from bpfps.collision.tables import scene_geometry
from bpfps.errors import OptionError
from bpfps.planner.optimize import segment_at
from bpfps.scene import Scene
from bpfps.trajectory import Trajectory

with warnings.catch_warnings():
    warnings.simplefilter("ignore")
    import numba as nb

#: Replay sampling: at most this long between samples, s.
REPLAY_STEP_S = 0.001
#: Replay sampling: no joint moves more than this between samples, rad.
REPLAY_MAX_STEP_RAD = 0.005
#: On the kernel, every this many samples are measured first, so that the smallest
#: clearance so far starts near the motion's (:func:`bpfps.collision.kernel.
#: replay_min_clearance`; the sweep is in docs/benchmarks.md, "Both arms").
REPLAY_FIRST_LOOK = 128


class Motion:
    """The robot's configuration over time, from one trajectory per joint group.

    Args:
        scene: the scene whose robot moves.
        trajectories: group name → its trajectory (configurations in the group's order).
        fixed: full configuration of the joints in no group, rad.

    Raises:
        UnknownNameError: an unknown group.
        OptionError: a trajectory of the wrong width, or two groups sharing a joint.
    """

    def __init__(self, scene: Scene, trajectories: dict[str, Trajectory], fixed: object) -> None:
        robot = scene.robot
        self.scene = scene
        self.trajectories = dict(trajectories)
        self.fixed = scene.check_full(fixed, "fixed")
        used: set[int] = set()
        self.indices: dict[str, np.ndarray] = {}
        for name, trajectory in self.trajectories.items():
            group = robot.group(name)
            if trajectory.dof != group.size:
                raise OptionError(f"trajectory of {name!r}", trajectory.dof, f"{group.size} dof")
            if used & set(group.q_indices.tolist()):
                raise OptionError("trajectories", list(trajectories), "groups without overlap")
            used |= set(group.q_indices.tolist())
            self.indices[name] = group.q_indices

    @property
    def groups(self) -> tuple[str, ...]:
        """The joint groups that move."""
        return tuple(self.trajectories)

    @property
    def duration(self) -> float:
        """Time until every arm is at rest at its last waypoint, s."""
        return max((t.duration for t in self.trajectories.values()), default=0.0)

    def configurations(self, times: np.ndarray) -> np.ndarray:
        """Full configurations at each time, shape (len(times), nq) (each trajectory's
        :meth:`~bpfps.trajectory.Trajectory.position`, evaluated in one compiled pass)."""
        times = np.ascontiguousarray(times, dtype=np.float64).ravel()
        out = np.repeat(self.fixed[None], len(times), axis=0)
        for name, t in self.trajectories.items():
            if len(t.dt) == 0:
                out[:, self.indices[name]] = t.waypoints[0]
                continue
            _positions_into(
                out,
                np.ascontiguousarray(self.indices[name], dtype=np.int64),
                times,
                np.r_[t.t0, t.duration],
                t.dt,
                t.s0,
                t.v0,
                t.u,
                np.ascontiguousarray(t.line_of_phase, dtype=np.int64),
                t.line_start,
                t.line_delta,
                t.waypoints[0],
                t.waypoints[-1],
            )
        return out

    def states(self, times: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Full configurations, velocities and accelerations at each time, each shape
        (len(times), nq) (rad, rad/s, rad/s²; joints in no group at rest)."""
        q = self.configurations(times)
        qd, qdd = np.zeros_like(q), np.zeros_like(q)
        for name, trajectory in self.trajectories.items():
            _, qd[:, self.indices[name]], qdd[:, self.indices[name]] = trajectory.state(times)
        return q, qd, qdd

    def peak_speed(self) -> float:
        """The largest speed of any joint over the motion, rad/s."""
        peaks = [float(t.peak_abs_velocity().max()) for t in self.trajectories.values() if t.dof]
        return max(peaks, default=0.0)

    def sample_times(
        self, step_s: float = REPLAY_STEP_S, max_step_rad: float = REPLAY_MAX_STEP_RAD
    ) -> np.ndarray:
        """Times from 0 to the end, at most ``step_s`` apart and close enough that no joint
        moves more than ``max_step_rad`` between two of them (the end is included)."""
        speed = self.peak_speed()
        dt = min(step_s, max_step_rad / speed) if speed > 0 else step_s
        end = self.duration
        n = max(1, math.ceil(end / dt))
        return np.linspace(0.0, end, n + 1)


@nb.njit(cache=True)
def _positions_into(
    out, columns, times, breaks, dt, s0, v0, u, line_of_phase, line_start, line_delta, first, last
):  # pragma: no cover - compiled
    """``out[m, columns]`` = a trajectory's position at ``times[m]``, as
    :meth:`~bpfps.trajectory.Trajectory.state` computes it (the phase holding the time,
    its constant path acceleration; at rest before 0 and from the end on). ``breaks``: the
    phases' start times and the end."""
    end = breaks[breaks.shape[0] - 1]
    for m in range(times.shape[0]):
        t = times[m]
        if t >= end:
            for c in range(columns.shape[0]):
                out[m, columns[c]] = last[c]
            continue
        i = segment_at(breaks, t)  # the last phase starting at or before t
        tau = min(max(t - breaks[i], 0.0), dt[i])
        s = s0[i] + v0[i] * tau + 0.5 * u[i] * tau * tau
        k = line_of_phase[i]
        for c in range(columns.shape[0]):
            out[m, columns[c]] = line_start[k, c] + s * line_delta[k, c]
        if t < 0.0:
            for c in range(columns.shape[0]):
                out[m, columns[c]] = first[c]
    return out


@nb.njit(cache=True)
def _candidates(geo, q, above, rot, pos, world, bounds, rows):  # pragma: no cover - compiled
    """The pairs Coal may have to measure at ``q``, in the order to measure them.

    ``bounds[p]``: pair p's lower bound from the bounding bodies (their distance − margin;
    the bounding balls' gap where that clears :data:`~bpfps.collision.kernel.COARSE_M`).
    ``rows[:n]``: first every pair whose bound is not a number (the kernel could not bound
    it: Coal must measure it), then the pairs with a bound below ``above``, ascending (ties
    by row). Returns (n, the smallest bound at or above ``above``: +inf if none)."""
    kernel.forward(geo.jt, q, rot, pos)
    kernel.place_bodies(geo.bd, rot, pos, world)
    every = np.empty(0, dtype=np.bool_)
    p = kernel.pair_distances(
        geo.bd, world, geo.pr, geo.margin, every, bounds, -math.inf, 0, kernel.COARSE_M
    )
    while p >= 0:  # not a number: the pairs after it are bounded too
        p = kernel.pair_distances(
            geo.bd, world, geo.pr, geo.margin, every, bounds, -math.inf, p + 1, kernel.COARSE_M
        )
    n = 0
    rest = math.inf
    for p in range(bounds.shape[0]):
        if bounds[p] != bounds[p]:
            rows[n] = p
            n += 1
    unbounded = n
    for p in range(bounds.shape[0]):
        b = bounds[p]
        if b >= above:
            rest = min(rest, b)
        elif b == b:
            rows[n] = p
            n += 1
    if n - unbounded > 1:
        order = np.argsort(bounds[rows[unbounded:n]], kind="mergesort")
        rows[unbounded:n] = rows[unbounded:n][order]
    return n, rest


@dataclass(frozen=True)
class Contact:
    """The first sample of a motion in contact: time (s), pair, penetration depth (m)."""

    time_s: float
    pair: tuple[str, str]
    depth_m: float


@dataclass(frozen=True)
class Replay:
    """What a replay found.

    Attributes:
        free: no sample has a pair within the safety margin.
        min_clearance_m: the smallest distance minus margin over every sample and pair
            (infinite in a scene with no pair to check).
        min_time_s: when it occurs.
        min_pair: the pair it occurs for (``("", "")`` when there is none).
        samples: samples checked.
        step_s: time between samples.
        max_joint_step_rad: the largest joint motion between two samples.
        first_contact: the first sample in contact (None when free).
        backend: ``"kernel"``, ``"coal-bounded"`` (Coal where the kernel's bounding bodies
            leave it open), ``"coal"``, or ``"none"`` (no pair to check).
        measured: samples whose pairs were measured; on the kernel, a sample that the
            clearance of the last one measured and the motion since prove to be neither
            in contact nor the smallest is bounded, not measured (see
            :func:`bpfps.collision.kernel.replay_min_clearance`); on bounded Coal, the
            samples Coal measured (the kernel's bounding bodies settle the others).
    """

    free: bool
    min_clearance_m: float
    min_time_s: float
    min_pair: tuple[str, str]
    samples: int
    step_s: float
    max_joint_step_rad: float
    first_contact: Contact | None
    backend: str
    measured: int = 0

    def summary(self) -> str:
        """One line for people."""
        if self.free and self.backend == "none":
            return f"free: {self.samples} samples, no pair of bodies to check"
        if self.free:
            return (
                f"free: {self.samples} samples every {self.step_s * 1e3:.2f} ms, smallest "
                f"clearance {self.min_clearance_m * 1e3:.1f} mm at {self.min_time_s:.3f} s "
                f"({self.min_pair[0]}–{self.min_pair[1]})"
            )
        c = self.first_contact
        return (
            f"COLLIDES: first contact at {c.time_s:.3f} s, {c.pair[0]}–{c.pair[1]}, "
            f"depth {c.depth_m * 1e3:.1f} mm"
        )


def replay(
    motion: Motion,
    step_s: float = REPLAY_STEP_S,
    max_step_rad: float = REPLAY_MAX_STEP_RAD,
    backend: str = "auto",
) -> Replay:
    """Check every pair of the scene along the motion, sampled finely (see the module doc).

    Raises:
        OptionError: a bad step or back-end.
    """
    for name, value in (("step_s", step_s), ("max_step_rad", max_step_rad)):
        if not (isinstance(value, int | float) and 0 < value < math.inf):
            raise OptionError(name, value, "a finite number > 0")
    if backend not in ("auto", "kernel", "coal"):
        raise OptionError("backend", backend, "'auto', 'kernel' or 'coal'")
    scene = motion.scene
    gm = scene.geometry_model
    times = motion.sample_times(step_s, max_step_rad)
    qs = motion.configurations(times)
    pairs = scene.pair_bodies
    names = [g.name for g in gm.geometryObjects]
    used = "coal"
    values = which = None
    measured = None  # every sample measured (Coal)
    steps = None  # the largest joint step, where a pass below does not give it
    if not pairs.size:  # nothing that can touch: free, with no pair the nearest
        values, which = np.full(len(qs), math.inf), np.full(len(qs), -1)
        used, measured = "none", np.zeros(len(qs), dtype=bool)
    elif backend != "coal":
        try:
            tables, rate = _scene_tables(scene)
            values, rows, measured, steps = kernel.replay_min_clearance(
                tables.geo, np.ascontiguousarray(qs), rate, REPLAY_FIRST_LOOK
            )
            which = tables.pair_rows[np.maximum(rows, 0)]
            used = "kernel"
        except KernelUnsupported:
            if backend == "kernel":
                raise OptionError("backend", backend, "a scene the kernel covers") from None
    if values is None and backend == "auto":
        try:  # Coal only where the kernel's bounding bodies leave the answer open
            values, which, measured = _bounded_min_clearance(scene, qs)
            used = "coal-bounded"
        except KernelUnsupported:
            values = None
    if values is None:
        values, which = _coal_min_clearance(scene, qs)
    k = int(np.argmin(values))
    if steps is None:  # not given by the kernel's pass
        steps = np.abs(np.diff(qs, axis=0)).max() if len(qs) > 1 else 0.0
    contact = None
    hits = np.flatnonzero(values <= 0.0)
    if hits.size:
        first = int(hits[0])
        contact = Contact(
            float(times[first]),
            (names[pairs[which[first], 0]], names[pairs[which[first], 1]]),
            _depth(scene, qs[first], int(which[first])),
        )
    return Replay(
        free=contact is None,
        min_clearance_m=float(values[k]),
        min_time_s=float(times[k]),
        min_pair=(names[pairs[which[k], 0]], names[pairs[which[k], 1]]) if pairs.size else ("", ""),
        samples=len(times),
        step_s=float(times[1] - times[0]) if len(times) > 1 else 0.0,
        max_joint_step_rad=float(steps),
        first_contact=contact,
        backend=used,
        measured=len(times) if measured is None else int(measured.sum()),
    )


def prepare(scene: Scene) -> None:
    """What the first :func:`replay` of ``scene`` would otherwise do inside its own time:
    build the kernel's tables of every pair of the scene (kept by the scene until it
    changes) and, once a process, load the replay's compiled code from numba's cache (or
    compile it). Nothing for a scene the kernel does not cover (its replays ask Coal)."""
    try:
        tables, rate = _scene_tables(scene)
    except KernelUnsupported:
        return
    if _WARM.get("replay"):
        return
    nq = scene.robot.model.nq
    q = np.repeat(scene.robot.neutral()[None], 2, axis=0)
    kernel.replay_min_clearance(tables.geo, q, rate, REPLAY_FIRST_LOOK)
    out = np.zeros((2, nq))
    times = np.array([0.0, 1.0])
    one = np.zeros(1)
    _positions_into(
        out,
        np.arange(1, dtype=np.int64),
        times,
        np.array([0.0, 1.0]),
        one,
        one,
        one,
        one,
        np.zeros(1, dtype=np.int64),
        np.zeros((1, 1)),
        np.ones((1, 1)),
        np.zeros(1),
        np.ones(1),
    )
    _WARM["replay"] = True


#: Which compiled parts of the replay this process has loaded (see :func:`prepare`).
_WARM: dict[str, bool] = {}


def _scene_tables(scene: Scene):
    """:func:`_replay_tables` of ``scene``, kept by the scene until it changes (raises
    :class:`KernelUnsupported` for a scene the kernel does not cover)."""
    return scene.memo(
        ("replay tables", scene.safety_margin_m),
        lambda: _replay_tables(scene, scene.geometry_model),
    )


def _replay_tables(scene: Scene, gm: pin.GeometryModel):
    """(the kernel's tables of every pair of the scene, their rate bound per joint)."""
    robot = scene.robot
    tables = scene_geometry(
        robot.model, gm, scene.safety_margin_m, robot.collision_model.ngeoms, scene.pair_bodies
    )
    return tables, _rate(tables.geo, robot.model.nq)


def _rate(geo: kernel.KernelGeometry, nq: int) -> np.ndarray:
    """Per joint, how fast any pair's distance can change (m per unit): the largest of the
    classes' static rate coefficients (infinite, so that every sample is measured, when
    they do not cover the configuration)."""
    coef = np.asarray(geo.coef, dtype=np.float64)
    if coef.ndim != 2 or coef.shape[1] != nq:
        return np.full(nq, np.inf)
    if coef.shape[0] == 0:
        return np.zeros(nq)
    return np.ascontiguousarray(coef.max(axis=0))


#: Per exactly measured sample, the mesh replay keeps this many of its pairs' lower bounds
#: (the smallest) for the bound it gives the samples near it in time, and one number (the
#: smallest) for the rest.
NEAR_PAIRS_KEPT = 16


@nb.njit(cache=True)
def _keep_nearest(bounds, rows, dists, keep_rows, keep_vals):  # pragma: no cover - compiled
    """One exactly measured sample's pairs, compressed: ``bounds`` (every pair's lower
    bound) with Coal's distances ``dists`` at ``rows`` put in; the smallest
    ``len(keep_rows)`` of them into ``keep_rows``/``keep_vals``. Returns the smallest of
    the others (+inf if none), or NaN when any value is not a number (then no bound is
    taken from this sample: it fails closed)."""
    low = bounds.copy()
    for m in range(rows.shape[0]):
        low[rows[m]] = dists[m]
    for p in range(low.shape[0]):
        if low[p] != low[p]:
            return math.nan
    order = np.argsort(low, kind="mergesort")
    kept = keep_rows.shape[0]  # at most the number of pairs
    for k in range(kept):
        keep_rows[k] = order[k]
        keep_vals[k] = low[order[k]]
    return low[order[kept]] if kept < low.shape[0] else math.inf


@nb.njit(cache=True)
def _bound_from(keep_rows, keep_vals, rest, row_rate, rate, cum, n, i):  # pragma: no cover
    """A lower bound on sample n's clearance from exactly measured sample i: each kept
    pair's value less its own rate times the joints' motion between them
    (``cum``: per joint the cumulative |Δq|), the rest's smallest less the largest rate's;
    NaN where any of it is not a number."""
    out = rest
    if out != out:
        return math.nan
    travel = 0.0
    for j in range(cum.shape[1]):
        travel += rate[j] * abs(cum[n, j] - cum[i, j])
    out = out - travel
    for k in range(keep_rows.shape[0]):
        row = keep_rows[k]
        moved = 0.0
        for j in range(cum.shape[1]):
            moved += row_rate[row, j] * abs(cum[n, j] - cum[i, j])
        value = keep_vals[k] - moved
        if value != value:  # not a number: no bound from this sample
            return math.nan
        out = min(out, value)
    return out


def _bounded_replay_tables(scene: Scene):
    """(tables of the scene's pairs on bounding bodies, per table row the pair's rate per
    joint, the largest rate per joint, the rows of pairs no joint moves): what every mesh
    replay of this scene state shares (:meth:`Scene.memo`)."""
    from bpfps.collision.bounds import bounding_geometry, robot_bounding_geometry

    robot = scene.robot
    gm = scene.geometry_model
    # the robot's own bodies as the checkers have them: fitted once per robot
    bounds = bounding_geometry(
        gm, robot_bounding_geometry(robot.checker_cache, robot.collision_model)
    )
    pair_bodies = scene.pair_bodies
    tables = scene_geometry(
        robot.model, bounds, scene.safety_margin_m, robot.collision_model.ngeoms, pair_bodies
    )
    # how far the motion can bring any real body closer between two samples: each body's
    # reach without the symmetry exemption (a mesh inside a capsule symmetric about its
    # joint's axis turns with the joint), summed over each pair's two bodies
    reach = body_reach(robot.model, bounds, symmetric=False)
    nq = robot.model.nq
    pair_rate = (
        reach[pair_bodies[:, 0]] + reach[pair_bodies[:, 1]]
        if len(pair_bodies)
        else np.zeros((0, nq))
    )
    row_rate = np.ascontiguousarray(pair_rate[tables.pair_rows])
    rate = np.ascontiguousarray(row_rate.max(axis=0) if len(row_rate) else np.zeros(nq))
    still = np.flatnonzero(~np.any(row_rate > 0.0, axis=1))
    return tables, row_rate, rate, still


def _bounded_min_clearance(
    scene: Scene, qs: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Per sample, the smallest clearance and its pair, with Coal's exact distance only
    where it can matter: the compiled kernel gives every sample a lower bound on bodies
    that contain the real ones (:func:`bpfps.collision.bounds.bounding_geometry`); Coal then
    measures the samples in order of their bound until the bound reaches the smallest exact
    value found (so the smallest clearance, its time and pair are Coal's), and, where bounds say
    contact, the samples in time order until one is in contact by Coal (so the first
    contact is Coal's). Within a sample Coal measures only the pairs whose own bound is
    below what could still change the answer, nearest first (a pair whose bound is above
    the smallest exact value cannot hold it; a pair whose bound is above zero is not in
    contact); a pair no joint moves is measured by Coal once for the whole replay. Other
    samples keep their bound (at least the smallest clearance, or a contact that a sample
    before them already shows). Nor does Coal measure a sample that an exactly measured
    one near it in time already proves out of both searches: each of that sample's
    :data:`NEAR_PAIRS_KEPT` nearest pairs less how far the motion between them can bring
    that pair closer (its bodies' static reach, without the symmetry exemption), and its
    other pairs' smallest less the largest such reach, are above the smallest found (or
    above zero, in the contact search).

    Returns:
        (values, pair of each, which samples Coal measured).

    Raises:
        KernelUnsupported: the scene's bodies cannot be bounded by the kernel's shapes.
    """
    robot = scene.robot
    gm = scene.geometry_model
    margin = scene.safety_margin_m
    tables, row_rate, rate, still = scene.memo(
        ("bounded replay tables", margin), lambda: _bounded_replay_tables(scene)
    )
    geo = tables.geo
    lower, rows = kernel.batch_min_clearance(geo, np.ascontiguousarray(qs))
    values = lower.copy()
    which = tables.pair_rows[np.maximum(rows, 0)]
    exact = np.zeros(len(qs), dtype=bool)
    model = robot.model
    data, gd = model.createData(), gm.createData()
    n_pairs = geo.pr.shape[0]
    per_pair = np.empty(n_pairs)
    order = np.empty(n_pairs, dtype=np.int64)
    rot = np.empty((geo.jt.shape[0], 3, 3))
    pos = np.empty((geo.jt.shape[0], 3))
    world = np.empty((geo.bd.shape[0], kernel.WORLD_COLUMNS))
    fixed: dict[int, float] = {}  # Coal's distance of a pair no joint moves, once
    still_rows = set(still.tolist())
    kept = min(NEAR_PAIRS_KEPT, n_pairs)
    near: dict[int, tuple[np.ndarray, np.ndarray, float]] = {}  # per exact sample

    def measure(n: int, above: float) -> float:
        """Sample n's smallest clearance where it is below ``above`` (Coal on the pairs
        whose bound is below it, nearest first), else a lower bound that is not."""
        q = qs[n]
        count, rest = _candidates(geo, q, above, rot, pos, world, per_pair, order)
        placed = False
        best, arg = math.inf, -1
        measured_rows, measured_dists = [], []
        for row in order[:count].tolist():  # unbounded pairs first: always measured
            bound = per_pair[row]
            if bound >= best:  # every pair left is bounded at least as far as the best
                rest = float(bound)
                break
            k = int(tables.pair_rows[row])
            if row in still_rows and row in fixed:
                dist = fixed[row]
            else:
                if not placed:
                    pin.updateGeometryPlacements(model, data, gm, gd, q)
                    placed = True
                dist = pin.computeDistance(gm, gd, k).min_distance - margin
                if row in still_rows:
                    fixed[row] = dist
            measured_rows.append(row)
            measured_dists.append(dist)
            if not dist >= best:  # smaller, or not a number: kept (fails closed)
                best, arg = dist, k
        if best <= rest or not best == best:
            values[n], which[n], exact[n] = best, arg, True
            if kept:
                keep_rows, keep_vals = np.empty(kept, dtype=np.int64), np.empty(kept)
                others = _keep_nearest(
                    per_pair,
                    np.array(measured_rows, dtype=np.int64),
                    np.array(measured_dists, dtype=np.float64),
                    keep_rows,
                    keep_vals,
                )
                near[n] = (keep_rows, keep_vals, others)
        else:  # nothing measured below the rest's bounds: keep the smallest bound
            values[n] = rest
        return float(values[n])

    cum = np.ascontiguousarray(
        np.vstack([np.zeros((1, qs.shape[1])), np.cumsum(np.abs(np.diff(qs, axis=0)), axis=0)])
        if len(qs)
        else qs
    )
    measured: list[int] = []  # samples measured exactly, in time order

    def proven(n: int) -> float:
        """A lower bound on sample n's clearance from the exact samples nearest it in time
        (:func:`_bound_from`): -inf where there is none (or NaN)."""
        k = bisect.bisect_left(measured, n)
        bound = -math.inf
        for i in measured[max(k - 1, 0) : k + 1]:
            if i not in near:
                continue
            keep_rows, keep_vals, others = near[i]
            value = _bound_from(keep_rows, keep_vals, others, row_rate, rate, cum, n, i)
            if value > bound:
                bound = value
        return bound

    def measured_exactly(n: int, above: float) -> float:
        value = measure(n, above)
        if exact[n]:
            bisect.insort(measured, n)
        return value

    best = math.inf
    for n in np.argsort(lower, kind="stable").tolist():
        if not lower[n] < best:  # not a number sorts last and is measured here
            if lower[n] == lower[n]:
                break
        bound = proven(n)
        if bound > best or (bound >= best and bound > 0.0):
            # cannot hold the smallest (at most tie with it, e.g. a pair no joint moves):
            # Coal is not asked, and the value is kept above the smallest found, so that
            # the smallest is reported at a sample Coal measured
            values[n] = max(values[n], bound)
            if not values[n] > best:
                values[n] = math.nextafter(best, math.inf)
            continue
        best = min(best, measured_exactly(n, best))
    for n in np.flatnonzero(~(values > 0.0)).tolist():  # time order: the first contact
        if not exact[n]:
            bound = proven(n)
            if bound > 0.0:  # proven free by an exact sample near it in time
                values[n] = bound
                continue
        if exact[n] or not measured_exactly(n, 1e-300) > 0.0:
            if not values[n] > 0.0:
                break
    return values, which, exact


def _coal_min_clearance(scene: Scene, qs: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    model, gm = scene.robot.model, scene.geometry_model
    data, gd = model.createData(), gm.createData()
    values = np.empty(len(qs))
    which = np.empty(len(qs), dtype=np.int64)
    for n, q in enumerate(qs):
        k = pin.computeDistances(model, data, gm, gd, q)
        values[n] = gd.distanceResults[k].min_distance - scene.safety_margin_m
        which[n] = k
    return values, which


def _depth(scene: Scene, q: np.ndarray, pair: int) -> float:
    """Penetration depth (m, >= 0) of one pair at q, from Coal (0 when within the margin only)."""
    model, gm = scene.robot.model, scene.geometry_model
    gd = gm.createData()
    gd.deactivateAllCollisionPairs()
    gd.activateCollisionPair(pair)
    k = pin.computeDistances(model, model.createData(), gm, gd, q)
    return max(0.0, -float(gd.distanceResults[k].min_distance))
