"""Timed motions along straight joint-space segments (toppra), exact at any time.

:func:`parameterize` turns a path (waypoints, shape (n, dof)) into a :class:`Trajectory`: a
rest-to-rest motion that follows the straight segments exactly, stops at every corner (a
polyline's corner can only be passed at zero velocity without leaving the checked segments
or needing an infinite acceleration) and respects per-joint ``|qd_j| <= vmax_j`` and
``|qdd_j| <= amax_j`` everywhere, not only at samples. It runs one TOPPRA call (toppra's
seidel solver) over the whole polyline with the path velocity forced to zero at the
corners, and reads the result as constant path acceleration between gridpoints (toppra's
``ParametrizeConstAccel``, evaluated vectorised). ``method="analytic"`` gives the same
time-optimal trapezoids in closed form (to ~5e-8 of toppra's duration; a test checks it).

:func:`from_timed_edges` builds the motion of a space-time path: each edge moves from its
start to its end within its own time window, rest to rest, with the same acceleration limit
and a lower cruise speed (a "stretched" trapezoid), so that the motion passes every waypoint
at the waypoint's time.

Structure of a trajectory (for evaluation and for the space-time certificate)::

    line k      q(s) = A[k] + s * D[k],    s in [0, 1]         (A = start, D = end - start)
    phase i     on line k_i, for tau in [0, dt_i]:
                s(tau)  = s0_i + v0_i*tau + u_i*tau**2/2        (constant path acceleration u_i)
                q = A + s D,   qd = (v0 + u tau) D,   qdd = u D

Position, velocity and acceleration are closed-form at any t; the largest ``|qd_j|`` of a phase
is at one of its ends, so limits are checked exactly (:meth:`Trajectory.peak_ratios`).
Outside [0, T] the motion rests at its first or last waypoint.

Default limits of the PUMA560 (:data:`PUMA560_VELOCITY_LIMITS`, :data:`PUMA560_ACCELERATION_
LIMITS`): the velocity is the element-wise smaller of the kinematic-constraint set of Lin,
Chang & Luh (IEEE Trans. Automatic Control 28(12), 1983; 100, 95, 100, 150, 130, 110 °/s)
and the load-referenced back-EMF limits of Corke (Visual Control of Robots, 1996, Table 2.21;
1.92, 1.51, 2.40, 5.34, 5.09, 5.74 rad/s); the acceleration is Lin, Chang & Luh's (45, 40,
75, 70, 90, 80 °/s²). These are gentle: a 1 rad shoulder motion takes about 2.4 s.
"""

from __future__ import annotations

import bisect
import math
from dataclasses import dataclass, field
from functools import lru_cache

import numpy as np

from bpfps.deferred import deferred_imports
from bpfps.errors import TrajectoryError

__all__ = [
    "PUMA560_ACCELERATION_LIMITS",
    "PUMA560_VELOCITY_LIMITS",
    "Trajectory",
    "TrajectoryError",
    "from_timed_edges",
    "group_limits",
    "minimum_duration",
    "parameterize",
]

#: PUMA560 joint velocity limits, rad/s (see the module docstring for the sources).
PUMA560_VELOCITY_LIMITS = np.minimum(
    np.deg2rad([100.0, 95.0, 100.0, 150.0, 130.0, 110.0]), [1.92, 1.51, 2.40, 5.34, 5.09, 5.74]
)
#: PUMA560 joint acceleration limits, rad/s² (Lin, Chang & Luh 1983).
PUMA560_ACCELERATION_LIMITS = np.deg2rad([45.0, 40.0, 75.0, 70.0, 90.0, 80.0])
#: Acceleration limit of a robot without published ones, per rad/s of its velocity limit.
DEFAULT_ACCELERATION_PER_VELOCITY = 2.0


def group_limits(robot, group: str) -> tuple[np.ndarray, np.ndarray]:
    """Default per-joint (velocity rad/s, acceleration rad/s²) limits of a joint group.

    The PUMA560 arms of the generated robots get :data:`PUMA560_VELOCITY_LIMITS` and
    :data:`PUMA560_ACCELERATION_LIMITS` (per arm); other robots their URDF velocity limits
    (1 rad/s where the file gives none) and :data:`DEFAULT_ACCELERATION_PER_VELOCITY` times
    that as acceleration.
    """
    g = robot.group(group)
    if "puma560" in robot.name.lower() and g.size % 6 == 0:
        reps = g.size // 6
        return np.tile(PUMA560_VELOCITY_LIMITS, reps), np.tile(PUMA560_ACCELERATION_LIMITS, reps)
    v = np.asarray(robot.model.velocityLimit, dtype=np.float64)[
        [robot.model.joints[j].idx_v for j in g.joint_ids]
    ]
    v = np.where(np.isfinite(v) & (v > 0), v, 1.0)
    return v, DEFAULT_ACCELERATION_PER_VELOCITY * v


@dataclass(frozen=True)
class Trajectory:
    """Piecewise constant-path-acceleration motion along straight joint-space lines.

    Attributes (all numpy arrays, read-only by convention)::

      waypoints      (n, dof) the input waypoints
      waypoint_times (n,)     time at which each input waypoint is passed (stops at corners)
      line_start     (L, dof) A[k], line_delta (L, dof) D[k]
      t0, dt         (P,)     phase start times and durations (t0[0] = 0, t0[-1]+dt[-1] = T)
      line_of_phase  (P,)     index k of the line a phase moves on
      s0, v0, u      (P,)     path position (0..1 on the line), velocity, acceleration
      merge_deviation float   max distance (rad, max-norm) of a merged-away waypoint from
                              its line (0.0 if nothing merged)
    """

    waypoints: np.ndarray
    waypoint_times: np.ndarray
    line_start: np.ndarray
    line_delta: np.ndarray
    t0: np.ndarray
    dt: np.ndarray
    line_of_phase: np.ndarray
    s0: np.ndarray
    v0: np.ndarray
    u: np.ndarray
    merge_deviation: float = 0.0
    info: dict = field(default_factory=dict, compare=False)

    # ---------------------------------------------------------------- basic properties
    @property
    def dof(self) -> int:
        return int(self.waypoints.shape[1])

    @property
    def duration(self) -> float:
        if len(self.dt) == 0:
            return 0.0
        return float(self.t0[-1] + self.dt[-1])

    @property
    def line_times(self) -> np.ndarray:
        """(L+1,) start time of every line and the end time; the motion is at rest there."""
        if len(self.dt) == 0:
            return np.zeros(1)
        starts = self.t0[np.r_[0, np.flatnonzero(np.diff(self.line_of_phase)) + 1]]
        return np.r_[starts, self.duration]

    # ---------------------------------------------------------------- evaluation
    def state(self, t):
        """Return (q, qd, qdd) at time(s) t; shapes (dof,) for a scalar t, else (len(t), dof).

        Outside [0, T] the path rests at its first/last waypoint. qdd is right-continuous at
        phase boundaries (it jumps there by design); at t >= T it is zero.
        """
        return self._evaluate(t, True)

    def _evaluate(self, t, derivatives: bool):
        """:meth:`state`; without ``derivatives``, (q, None, None)."""
        t_arr = np.asarray(t, dtype=float)
        scalar = t_arr.ndim == 0
        tt = np.atleast_1d(t_arr).ravel()
        n, dof = tt.shape[0], self.dof
        if len(self.dt) == 0:
            q = np.broadcast_to(self.waypoints[0], (n, dof)).copy()
            z = np.zeros((n, dof))
            return (q[0], z[0], z[0]) if scalar else (q, z, z.copy())
        idx = np.searchsorted(self.t0, tt, side="right") - 1
        np.clip(idx, 0, len(self.t0) - 1, out=idx)
        tau = np.clip(tt - self.t0[idx], 0.0, self.dt[idx])
        u = self.u[idx]
        v = self.v0[idx] + u * tau
        s = self.s0[idx] + self.v0[idx] * tau + 0.5 * u * tau * tau
        k = self.line_of_phase[idx]
        D = self.line_delta[k]
        q = self.line_start[k] + s[:, None] * D
        before = tt < 0.0
        after = tt >= self.duration
        q[before] = self.waypoints[0]
        q[after] = self.waypoints[-1]
        if not derivatives:
            return (q[0] if scalar else q), None, None
        qd = v[:, None] * D
        qdd = u[:, None] * D
        for rest in (before, after):
            qd[rest] = 0.0
            qdd[rest] = 0.0
        if scalar:
            return q[0], qd[0], qdd[0]
        return q, qd, qdd

    def position(self, t):
        if isinstance(t, float) and len(self.dt):
            return self._position_at(t)
        return self._evaluate(t, False)[0]

    def _position_at(self, t: float) -> np.ndarray:
        """:meth:`position` at one time, on plain floats: the same operations in the same
        order as :meth:`_evaluate` (a tenth of its time; a space-time checker places the
        other arm this way for every state it checks)."""
        t0, dt, s0, v0, u, line = self._phases()
        if t < 0.0:
            return self.waypoints[0].copy()
        if t >= self.duration:
            return self.waypoints[-1].copy()
        i = min(max(bisect.bisect_right(t0, t) - 1, 0), len(t0) - 1)
        tau = t - t0[i]
        if tau < 0.0:
            tau = 0.0
        elif tau > dt[i]:
            tau = dt[i]
        s = s0[i] + v0[i] * tau + 0.5 * u[i] * tau * tau
        k = line[i]
        return self.line_start[k] + s * self.line_delta[k]

    def _phases(self) -> tuple[list, list, list, list, list, list]:
        """The phase arrays as lists (made once; the arrays are read-only by convention)."""
        phases = self.__dict__.get("_phase_lists")
        if phases is None:
            arrays = (self.t0, self.dt, self.s0, self.v0, self.u, self.line_of_phase)
            phases = tuple(np.asarray(a).tolist() for a in arrays)
            object.__setattr__(self, "_phase_lists", phases)  # not a field: not compared
        return phases

    def velocity(self, t):
        return self.state(t)[1]

    def acceleration(self, t):
        return self.state(t)[2]

    def sample(self, rate_hz: float, include_end: bool = True):
        """Sample at a fixed rate: returns (t, q, qd, qdd); t = k/rate_hz for k = 0.. and,
        if ``include_end`` and T is not on that grid, T itself as the last sample."""
        T = self.duration
        n = int(np.floor(T * rate_hz + 1e-9)) + 1
        t = np.arange(n) / float(rate_hz)
        if include_end and t[-1] < T - 1e-12:
            t = np.r_[t, T]
        q, qd, qdd = self.state(t)
        return t, q, qd, qdd

    # ---------------------------------------------------------------- exact limit check
    def peak_abs_velocity(self) -> np.ndarray:
        """(dof,) exact max over the whole motion of ``|qd_j|`` (attained at phase ends)."""
        if len(self.dt) == 0:
            return np.zeros(self.dof)
        v1 = self.v0 + self.u * self.dt
        vmax_phase = np.maximum(np.abs(self.v0), np.abs(v1))
        return np.max(vmax_phase[:, None] * np.abs(self.line_delta[self.line_of_phase]), axis=0)

    def peak_abs_acceleration(self) -> np.ndarray:
        """(dof,) exact max of ``|qdd_j|`` (piecewise constant)."""
        if len(self.dt) == 0:
            return np.zeros(self.dof)
        return np.max(np.abs(self.u)[:, None] * np.abs(self.line_delta[self.line_of_phase]), axis=0)

    def speed_bound(self, t_start: float, t_end: float) -> np.ndarray:
        """(dof,) an upper bound of ``|qd_j|`` over [t_start, t_end]: the exact peak of every
        phase that overlaps the window (a phase's peak is at one of its ends)."""
        if len(self.dt) == 0:
            return np.zeros(self.dof)
        overlap = (self.t0 < t_end) & (self.t0 + self.dt > t_start)
        if not overlap.any():
            return np.zeros(self.dof)
        v1 = self.v0[overlap] + self.u[overlap] * self.dt[overlap]
        peak = np.maximum(np.abs(self.v0[overlap]), np.abs(v1))
        return np.max(peak[:, None] * np.abs(self.line_delta[self.line_of_phase[overlap]]), axis=0)

    def peak_ratios(self, vmax, amax):
        """``(max_j |qd_j|/vmax_j, max_j |qdd_j|/amax_j)`` over the motion, exactly."""
        return (
            float(np.max(self.peak_abs_velocity() / np.asarray(vmax, float))),
            float(np.max(self.peak_abs_acceleration() / np.asarray(amax, float))),
        )


# --------------------------------------------------------------------------------------
# geometry helpers
# --------------------------------------------------------------------------------------
def _lines(W: np.ndarray, dup_tol: float, merge_tol: float | None):
    """Group waypoints into straight lines.

    Returns (A, D, wp_line, wp_frac, deviation): for every input waypoint the line it is on
    and its fraction along that line; line k runs from A[k] to A[k] + D[k].
    """
    n = W.shape[0]
    # drop consecutive duplicates (they get the time of the previous kept waypoint)
    if n > 1:
        step = np.max(np.abs(np.diff(W, axis=0)), axis=1) > dup_tol
        keep = np.flatnonzero(np.concatenate(([True], step)))
        if dup_tol > 0 and len(keep) != n:  # exact chain check against the last kept point
            kk = [0]
            for i in range(1, n):
                if np.max(np.abs(W[i] - W[kk[-1]])) > dup_tol:
                    kk.append(i)
            keep = np.asarray(kk)
    else:
        keep = np.zeros(1, dtype=int)
    Wk = W[keep]
    m = len(keep)
    # interior waypoints that could be merged away (within merge_tol of the line through their
    # neighbours, strictly between them); all others are hard corners
    if merge_tol and m >= 3:
        a, b, mid = Wk[:-2], Wk[2:], Wk[1:-1]
        d = b - a
        f = np.einsum("ij,ij->i", mid - a, d) / np.einsum("ij,ij->i", d, d)
        dev = np.max(np.abs(a + f[:, None] * d - mid), axis=1)
        cand = ((dev <= merge_tol) & (f > 0.0) & (f < 1.0)).tolist()
    else:
        cand = [False] * max(m - 2, 0)
    starts, ends = [], []
    i = 0
    while i < m - 1:
        j = i + 1
        while j + 1 < m and cand[j - 1]:  # try to extend the line i -> j+1 over waypoint j
            a, d = Wk[i], Wk[j + 1] - Wk[i]
            inner = Wk[i + 1 : j + 1]
            f = (inner - a) @ d / float(d @ d)
            dev = float(np.max(np.abs(a + f[:, None] * d - inner)))
            if dev <= merge_tol and f[0] > 0.0 and f[-1] < 1.0 and np.all(np.diff(f) > 0):
                j += 1
            else:
                break
        starts.append(i)
        ends.append(j)
        i = j
    dof = W.shape[1]
    if not ends:
        return W[:1], np.zeros((0, dof)), np.zeros(n, int), np.zeros(n), 0.0
    A = Wk[starts]
    D = Wk[ends] - A
    kept_line = np.zeros(m, dtype=int)
    kept_frac = np.zeros(m)
    deviation = 0.0
    for k, (a_i, b_i) in enumerate(zip(starts, ends, strict=False)):
        kept_line[a_i] = k  # a corner is the start of the next line (same time either way)
        if b_i > a_i + 1:
            inner = Wk[a_i + 1 : b_i]
            f = (inner - A[k]) @ D[k] / float(D[k] @ D[k])
            deviation = max(deviation, float(np.max(np.abs(A[k] + f[:, None] * D[k] - inner))))
            kept_line[a_i + 1 : b_i] = k
            kept_frac[a_i + 1 : b_i] = f
    kept_line[m - 1], kept_frac[m - 1] = len(ends) - 1, 1.0
    pos = np.searchsorted(keep, np.arange(n), side="right") - 1
    return A, D, kept_line[pos], kept_frac[pos], deviation


def _trapezoid(D: np.ndarray, vmax: np.ndarray, amax: np.ndarray):
    """Per line: (v, a, s1) of the time-optimal rest-to-rest profile in s in [0, 1]:
    s-velocity cap v, s-acceleration a, end of the acceleration phase s1 (<= 0.5)."""
    absD = np.abs(D)
    with np.errstate(divide="ignore"):
        v = np.min(np.where(absD > 0, vmax / absD, np.inf), axis=1)
        a = np.min(np.where(absD > 0, amax / absD, np.inf), axis=1)
    s1 = np.minimum(0.5, v * v / (2.0 * a))
    return v, a, s1


def _trapezoid_time(v, a, s1):
    tri = s1 >= 0.5
    return np.where(tri, 2.0 / np.sqrt(a), 1.0 / v + v / a)


# --------------------------------------------------------------------------------------
# toppra back-end
# --------------------------------------------------------------------------------------
@lru_cache(maxsize=64)
def _cached_constraints(vkey: bytes, akey: bytes, dof: int):
    # Constructing toppra constraints formats their limits into strings (numpy array2string):
    # ~0.25 ms each. Cache them per limit set.
    import toppra.constraint as tc

    vmax = np.frombuffer(vkey, dtype=float, count=dof).copy()
    amax = np.frombuffer(akey, dtype=float, count=dof).copy()
    pv = tc.JointVelocityConstraint(vmax)
    pa = tc.JointAccelerationConstraint(
        amax, discretization_scheme=tc.DiscretizationType.Collocation
    )
    return pv, pa


def _toppra_classes():
    from toppra.constraint.linear_constraint import LinearConstraint
    from toppra.interpolator import AbstractGeometricPath

    class _Polyline(AbstractGeometricPath):
        """Piecewise-linear path; line k is s in [S[k], S[k+1]], q' right-continuous."""

        def __init__(self, A, D, S):
            self._A, self._S = A, S
            self._Dn = D / np.diff(S)[:, None]  # dq/ds on each line
            self._L = len(S) - 1

        @property
        def dof(self):
            return self._A.shape[1]

        @property
        def path_interval(self):
            return np.array([self._S[0], self._S[-1]])

        def __call__(self, s, order=0):
            s_arr = np.asarray(s, dtype=float)
            sc = np.atleast_1d(s_arr)
            k = np.clip(np.searchsorted(self._S, sc, side="right") - 1, 0, self._L - 1)
            if order == 0:
                out = self._A[k] + (sc - self._S[k])[:, None] * self._Dn[k]
            elif order == 1:
                out = self._Dn[k]
            else:  # order 2: straight lines
                out = np.zeros((sc.shape[0], self.dof))
            return out if s_arr.ndim else out[0]

    class _ZeroVelocityAt(LinearConstraint):
        """x = sd**2 forced to (almost) 0 at the given gridpoint indices (polyline corners).

        The bound is CORNER_EPS, not 0: with an exact 0 the seidel LP returns controllable
        sets like [4.4e-16, 0] (lower > upper) and TOPPRA reports "not controllable" or
        fails in the forward pass (44 of 1800 random cases). The read-out sets sd = 0 at
        the corners and re-checks the limits exactly, so this costs nothing in safety.
        """

        def __init__(self, dof, indices):
            super().__init__()
            self.dof = dof
            self._indices = np.asarray(indices, dtype=int)
            self._format_string = "    Zero path velocity at corners\n"

        def compute_constraint_params(self, path, gridpoints, *args, **kwargs):
            xbound = np.zeros((len(gridpoints), 2))
            xbound[:, 1] = np.inf
            xbound[self._indices, 1] = CORNER_EPS
            return None, None, None, None, None, None, xbound

    return _Polyline, _ZeroVelocityAt


_CLASSES = None
CORNER_EPS = 1e-12  # x = sd^2 bound at corners; x is O(1) because s is scaled to time


def _grid_for_line(n_grid: int, extra) -> np.ndarray:
    """Uniform grid on [0, 1] with n_grid intervals plus the points in ``extra``; points
    closer than 1e-9 to a neighbour are dropped (0 and 1 are kept)."""
    n = max(int(n_grid), 1)
    pts = sorted([i / n for i in range(n + 1)] + [min(max(float(e), 0.0), 1.0) for e in extra])
    out = [0.0]
    for p in pts[1:-1]:
        if p - out[-1] > 1e-9 and 1.0 - p > 1e-9:
            out.append(p)
    out.append(1.0)
    return np.array(out)


#: What toppra imports at its own import for splines, plots and solvers this module never
#: uses (scipy.interpolate: about 0.5 s; matplotlib.pyplot: about 0.4 s; scipy.sparse, for
#: its ECOS wrapper: 0.15 s): module → the names it takes from it (None: the module itself).
#: :func:`load_toppra` defers them to first use.
_TOPPRA_DEFERRED = {
    "scipy.interpolate": ("UnivariateSpline", "CubicSpline", "PPoly", "BPoly"),
    "scipy.sparse": None,
    "matplotlib": None,
    "matplotlib.pyplot": None,
}


def load_toppra() -> None:
    """Import toppra now, so that callers who time their work (``plan_dual``) do not time
    the import (about 0.3 s the first time in a process). The splines and plots toppra
    imports for itself (:data:`_TOPPRA_DEFERRED`) are deferred: stand-ins take their place
    while toppra imports, and import the real modules if toppra ever uses them; once toppra
    is in, the stand-ins leave ``sys.modules``, so every other import gets the real modules."""
    global _CLASSES
    import sys

    if "toppra.algorithm" not in sys.modules:
        with deferred_imports(_TOPPRA_DEFERRED):
            import toppra.algorithm  # noqa: F401
    if _CLASSES is None:
        _CLASSES = _toppra_classes()
        _solvers_found_once()


def _solvers_found_once() -> None:
    """toppra asks ``importlib`` which optional QP solvers are installed every time an
    algorithm is made (twelve ``find_spec`` calls, about 0.15 ms of a 0.6 ms
    parameterisation). What is installed does not change while a process runs: the answer
    is found once and given from then on (the same tuple, the same messages)."""
    import toppra.solverwrapper as wrappers

    if getattr(wrappers.available_solvers, "found_once", False):
        return
    found = wrappers.available_solvers(output_msg=False)

    def available_solvers(output_msg: bool = True):
        if output_msg:
            print(found)
        return found

    available_solvers.found_once = True  # type: ignore[attr-defined]
    wrappers.available_solvers = available_solvers


def _profile_toppra(D, vmax, amax, wp_fracs_per_line, n_grid, switch_points):
    import toppra.algorithm as ta_algo
    from toppra.algorithm.algorithm import ParameterizationReturnCode

    load_toppra()
    _Polyline, _ZeroVelocityAt = _CLASSES
    L, dof = D.shape
    v, a, s1 = _trapezoid(D, vmax, amax)
    # each line gets a path-parameter length equal to its optimal duration, so that the path
    # velocity toppra works with is O(1) whatever the segment length (keeps seidel well
    # conditioned: with s in [0, 1] a 1e-5 rad segment is reported uncontrollable)
    ell = _trapezoid_time(v, a, s1)
    S = np.r_[0.0, np.cumsum(ell)]
    local_grids = []
    for k in range(L):
        extra = list(wp_fracs_per_line[k])
        if switch_points:
            extra += [s1[k], 1.0 - s1[k]]
        local_grids.append(_grid_for_line(n_grid, extra))
    glob = [S[k] + ell[k] * g[:-1] for k, g in enumerate(local_grids)]
    gridpoints = np.r_[np.concatenate(glob), S[-1]]
    counts = np.array([len(g) - 1 for g in local_grids])
    corners = np.cumsum(counts)[:-1]
    path = _Polyline(np.zeros((L, dof)), D, S)  # positions irrelevant for the constraints
    pv, pa = _cached_constraints(vmax.tobytes(), amax.tobytes(), dof)
    cons = [pv, pa] + ([_ZeroVelocityAt(dof, corners)] if L > 1 else [])
    inst = ta_algo.TOPPRA(cons, path, gridpoints=gridpoints, solver_wrapper="seidel")
    inst.compute_parameterization(0.0, 0.0)
    pdata = inst.problem_data
    if pdata.return_code != ParameterizationReturnCode.Ok or pdata.sd_vec is None:
        raise TrajectoryError(f"toppra failed: {pdata.return_code}")
    sd = np.asarray(pdata.sd_vec, dtype=float)
    # back to per-line local parameter s in [0, 1]: ds_local/dt = sd / ell
    out = []
    start = 0
    for k in range(L):
        c = counts[k]
        sd_k = sd[start : start + c + 1] / ell[k]
        sd_k = sd_k.copy()
        sd_k[0] = 0.0
        sd_k[-1] = 0.0
        out.append((local_grids[k], sd_k))
        start += c
    return out, len(gridpoints)


def _profile_analytic(D, vmax, amax, wp_fracs_per_line):
    v, a, s1 = _trapezoid(D, vmax, amax)
    out = []
    for k in range(D.shape[0]):
        g = _grid_for_line(1, [s1[k], 1.0 - s1[k], *list(wp_fracs_per_line[k])])
        x = np.minimum(np.minimum(2.0 * a[k] * g, 2.0 * a[k] * (1.0 - g)), v[k] * v[k])
        sd = np.sqrt(np.maximum(x, 0.0))
        sd[0] = sd[-1] = 0.0
        out.append((g, sd))
    return out


# --------------------------------------------------------------------------------------
# public entry point
# --------------------------------------------------------------------------------------
def parameterize(
    waypoints,
    vmax,
    amax,
    *,
    method: str = "toppra",
    n_grid: int = 2,
    switch_points: bool = True,
    merge_tol: float | None = None,
    dup_tol: float = 1e-12,
    safety: float = 1e-9,
    enforce_limits: bool = True,
) -> Trajectory:
    """Time-parameterise the polyline through ``waypoints`` (n, dof), rest to rest.

    Args:
        waypoints: the path, shape (n, dof), rad.
        vmax, amax: per-joint velocity (rad/s) and acceleration (rad/s²) limits, > 0.
        method: ``"toppra"`` (one TOPPRA call, seidel solver) or ``"analytic"``
            (closed-form trapezoids).
        n_grid: uniform gridpoints per segment for toppra, besides each segment's analytic
            switch points (with them 2 is enough: the duration is within ~5e-8 of optimal).
        switch_points: add the accelerate/cruise/decelerate switch points to the grid.
        merge_tol: merge same-direction collinear segments deviating less than this (rad,
            max-norm) and pass their joint without stopping; None (default): stop at every
            waypoint, so that the motion lies exactly on the given segments.
        dup_tol: consecutive waypoints closer than this are one (rad).
        safety: the profile is slowed so that every peak is at most (1 − safety) × limit.
        enforce_limits: False keeps toppra's raw profile (it can exceed a limit by ~1e-8).

    Raises:
        TrajectoryError: bad waypoints or limits, or toppra failed.
    """
    W = np.asarray(waypoints, dtype=float)
    if W.ndim != 2 or W.shape[0] < 1:
        raise TrajectoryError("waypoints must have shape (n, dof), n >= 1")
    dof = W.shape[1]
    vmax = np.broadcast_to(np.asarray(vmax, dtype=float), (dof,)).copy()
    amax = np.broadcast_to(np.asarray(amax, dtype=float), (dof,)).copy()
    if not (np.all(vmax > 0) and np.all(amax > 0) and np.all(np.isfinite(W))):
        raise TrajectoryError("limits must be > 0 and waypoints finite")

    A, D, wp_line, wp_frac, deviation = _lines(W, dup_tol, merge_tol)
    L = D.shape[0]
    if method == "toppra" and not switch_points and n_grid < 2:
        raise TrajectoryError("n_grid must be >= 2 without switch points")
    if L == 0:
        e = np.zeros(0)
        return Trajectory(
            W,
            np.zeros(W.shape[0]),
            A[:0],
            D,
            e,
            e,
            e.astype(int),
            e,
            e,
            e,
            0.0,
            {"method": method, "gridpoints": 0, "slowdown": 1.0},
        )
    inner = [[] for _ in range(L)]
    for ln, f in zip(wp_line, wp_frac, strict=False):
        if 0.0 < f < 1.0:
            inner[ln].append(float(f))

    info = {"method": method}
    if method == "toppra":
        prof, ngp = _profile_toppra(D, vmax, amax, inner, n_grid, switch_points)
        info["gridpoints"] = ngp
    elif method == "analytic":
        prof = _profile_analytic(D, vmax, amax, inner)
        info["gridpoints"] = int(sum(len(g) for g, _ in prof))
    else:
        raise TrajectoryError(f"unknown method {method!r}; 'toppra' or 'analytic'")

    # ---- build phases, with an exact per-line limit check and uniform slow-down if needed
    G = np.concatenate([g for g, _ in prof])
    SD = np.concatenate([sd for _, sd in prof])
    npts = np.array([len(g) for g, _ in prof])
    first = np.concatenate(([0], np.cumsum(npts)[:-1]))  # index of each line's first point
    ln_pt = np.repeat(np.arange(L), npts)
    ph = np.flatnonzero(ln_pt[1:] == ln_pt[:-1])  # phase i runs from point ph[i] to ph[i]+1
    line_of_phase = ln_pt[ph]
    ds = G[ph + 1] - G[ph]
    u = (SD[ph + 1] ** 2 - SD[ph] ** 2) / (2.0 * ds)
    absD = np.abs(D)
    kv = np.max(absD / vmax, axis=1)  # |qd_j|/vmax_j <= sd * kv
    ka = np.max(absD / amax, axis=1)
    rv = np.maximum.reduceat(SD, first) * kv
    ra = np.zeros(L)
    np.maximum.at(ra, line_of_phase, np.abs(u))
    ra *= ka
    with np.errstate(divide="ignore"):
        c = np.minimum(
            1.0,
            np.minimum(
                np.where(rv > 0, (1.0 - safety) / rv, 1.0),
                np.sqrt(np.where(ra > 0, (1.0 - safety) / ra, 1.0)),
            ),
        )
    if not enforce_limits:
        c[:] = 1.0
    SD = SD * c[ln_pt]
    u = u * (c * c)[line_of_phase]
    scale_applied = float(c.min())
    denom = SD[ph + 1] + SD[ph]
    if np.any(denom <= 0.0):
        raise TrajectoryError("zero path velocity over a whole interval")
    dt = 2.0 * ds / denom
    t_end = np.cumsum(dt)
    t0 = t_end - dt
    t_cur = float(t_end[-1])
    s0 = G[ph]
    V0cat = SD[ph]
    Ucat = u
    first_phase = np.searchsorted(line_of_phase, np.arange(L))
    line_start_time = t0[first_phase]
    # waypoint times: corners are line starts; merged-away waypoints are solved for exactly
    wp_t = np.where(wp_frac <= 0.0, line_start_time[wp_line], 0.0)
    wp_t[-1] = t_cur
    for i in np.flatnonzero((wp_frac > 0.0) & (wp_frac < 1.0)):
        ln, f = wp_line[i], wp_frac[i]
        p = np.flatnonzero((line_of_phase == ln) & (s0 <= f))[-1]
        dlt = f - s0[p]
        v0p, up = V0cat[p], Ucat[p]
        tau = 2.0 * dlt / (v0p + np.sqrt(max(v0p * v0p + 2.0 * up * dlt, 0.0))) if dlt > 0 else 0.0
        wp_t[i] = t0[p] + min(tau, dt[p])
    for i in np.flatnonzero(wp_frac >= 1.0):
        wp_t[i] = line_start_time[wp_line[i] + 1] if wp_line[i] + 1 < L else t_cur
    info["slowdown"] = scale_applied
    return Trajectory(
        waypoints=W,
        waypoint_times=wp_t,
        line_start=A,
        line_delta=D,
        t0=t0,
        dt=dt,
        line_of_phase=line_of_phase,
        s0=s0,
        v0=V0cat,
        u=Ucat,
        merge_deviation=deviation,
        info=info,
    )


def minimum_duration(delta: np.ndarray, vmax: np.ndarray, amax: np.ndarray) -> float:
    """The shortest rest-to-rest duration (s) of the straight motion by ``delta`` (rad).

    :func:`_trapezoid` and :func:`_trapezoid_time` of one line, on plain floats (the same
    IEEE operations in the same order, so the same value, NaN included, in a tenth of the
    time: the space-time checker asks for it on every edge it checks)."""
    d = np.asarray(delta, dtype=float).tolist()
    if not any(d):
        return 0.0
    return path_profile(d, _per_joint(vmax, len(d)), _per_joint(amax, len(d)))[2]


def _per_joint(limits, n: int) -> list:
    """A limit for every joint, as a list: ``limits`` as given when it holds one per joint
    (the usual case, without the cost of a broadcast), else broadcast to ``n``."""
    values = np.asarray(limits, dtype=float)
    if values.shape != (n,):
        values = np.broadcast_to(values, (n,))
    return values.tolist()


def path_profile(delta: list, vmax: list, amax: list) -> tuple[float, float, float]:
    """(path velocity cap v, path acceleration a, shortest duration) of the rest-to-rest
    motion by ``delta`` (plain floats; a motion with some non-zero component): the
    :func:`_trapezoid` line with ``s`` in [0, 1]."""
    v = a = math.inf
    for d, vm, am in zip(delta, vmax, amax, strict=True):
        size = abs(d)
        if size > 0:
            v = min(v, vm / size)  # np.min: a NaN ratio propagates
            a = min(a, am / size)
            if vm / size != vm / size:
                v = math.nan
            if am / size != am / size:
                a = math.nan
    ratio = _divide(v * v, 2.0 * a)
    s1 = 0.5 if ratio >= 0.5 else ratio  # np.minimum(0.5, ratio), NaN kept
    if s1 >= 0.5:
        duration = _divide(2.0, math.sqrt(a) if a >= 0.0 else math.nan)
    else:
        duration = _divide(1.0, v) + _divide(v, a)
    return v, a, duration


def _divide(x: float, y: float) -> float:
    """``x / y`` as numpy divides floats (±inf or NaN where y is 0, not an exception)."""
    if y != 0.0:
        return x / y
    if x != x or x == 0.0:
        return math.nan
    return math.copysign(math.inf, x) * math.copysign(1.0, y)


def from_timed_edges(
    waypoints: np.ndarray, times: np.ndarray, vmax: np.ndarray, amax: np.ndarray
) -> Trajectory:
    """The motion through ``waypoints`` (n, dof) that passes waypoint k at ``times[k]``.

    Each edge runs rest to rest within its own window: with the edge's path-acceleration
    limit ``a = min_j amax_j/|D_j|`` and a cruise speed lowered so that it arrives exactly at
    the window's end (a stretched trapezoid); an edge without motion is a wait. This is how
    the slave executes its space-time plan (the certificate checks exactly this motion).

    Raises:
        TrajectoryError: times not increasing, or an edge too fast for the limits.
    """
    W = np.asarray(waypoints, dtype=float)
    T = np.asarray(times, dtype=float)
    vmax = np.asarray(vmax, dtype=float)
    amax = np.asarray(amax, dtype=float)
    if W.ndim != 2 or T.shape != (W.shape[0],) or W.shape[0] < 1:
        raise TrajectoryError("waypoints (n, dof) and times (n,) are needed")
    if np.any(np.diff(T) < 0.0) or T[0] < 0.0:
        raise TrajectoryError("times must start at >= 0 and never decrease")
    lines_a, lines_d, t0, dt, line, s0, v0, u = [], [], [], [], [], [], [], []
    for k in range(W.shape[0] - 1):
        delta = W[k + 1] - W[k]
        window = T[k + 1] - T[k]
        if window <= 0.0:
            if np.any(delta):
                raise TrajectoryError(f"edge {k} moves in no time")
            continue
        lines_a.append(W[k])
        lines_d.append(delta)
        index = len(lines_a) - 1
        if not np.any(delta):
            t0.append(T[k]), dt.append(window), line.append(index)
            s0.append(0.0), v0.append(0.0), u.append(0.0)
            continue
        needed = minimum_duration(delta, vmax, amax)
        if window < needed * (1.0 - 1e-9):
            raise TrajectoryError(f"edge {k} needs {needed:.6g} s, has {window:.6g} s")
        absd = np.abs(delta)
        acc = float(np.min(np.where(absd > 0, amax / np.where(absd > 0, absd, 1.0), np.inf)))
        window = max(window, needed)
        disc = max(acc * acc * window * window - 4.0 * acc, 0.0)
        cruise = (acc * window - np.sqrt(disc)) / 2.0
        ramp = cruise / acc
        flat = max(window - 2.0 * ramp, 0.0)
        phases = [
            (0.0, 0.0, acc, ramp),
            (0.5 * acc * ramp * ramp, cruise, 0.0, flat),
            (1.0 - 0.5 * acc * ramp * ramp, cruise, -acc, ramp),
        ]
        start = T[k]
        for s_start, v_start, accel, length in phases:
            if length <= 0.0:
                continue
            t0.append(start), dt.append(length), line.append(index)
            s0.append(s_start), v0.append(v_start), u.append(accel)
            start += length
    dof = W.shape[1]
    return Trajectory(
        waypoints=W,
        waypoint_times=T.copy(),
        line_start=np.array(lines_a).reshape(-1, dof),
        line_delta=np.array(lines_d).reshape(-1, dof),
        t0=np.array(t0),
        dt=np.array(dt),
        line_of_phase=np.array(line, dtype=np.int64),
        s0=np.array(s0),
        v0=np.array(v0),
        u=np.array(u),
        info={"method": "timed edges"},
    )
