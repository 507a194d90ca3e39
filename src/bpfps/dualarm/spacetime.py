"""The slave arm in space-time: states (q, τ) checked against the main arm at the same time.

A state is the slave's configuration and the time, scaled into the same unit as the joints:
``x = [q_1 … q_n, τ]`` with ``τ = time_scale · t`` (rad, with ``time_scale`` in rad/s), so that
every planner of the toolkit plans in this space unchanged (a :class:`~bpfps.planner.core.
BoxSpace` of the joint ranges and ``[0, time_scale · horizon]``). A state is valid when the
slave is in range and, with the main arm where its trajectory puts it at time t, no pair of
the slave's (slave–obstacle, slave–slave, slave–main) is within the safety margin.

A motion from ``a = (q_a, τ_a)`` to ``b = (q_b, τ_b)`` -- in the direction of the path, as the
planners call it -- is the slave moving from q_a to q_b within the time window
``[t_a, t_b]``, rest to rest, on a stretched trapezoid (:func:`bpfps.trajectory.
from_timed_edges`): time only runs forward (``t_b >= t_a``), waiting is a motion with
``q_a = q_b``, and the window must be long enough for the slave's velocity and acceleration
limits. That motion is *certified*, not sampled in time: the march
(:func:`bpfps.collision.march.certify`) runs over the window's parameter u ∈ [0, 1], with
the slave's joints moving at most ``|Δq_j| · cruise · window`` per unit of u and the main
arm's at most ``V_j · window``, V_j the peak speed of its joint j over the window read off
its trajectory's phases. A clearance at one u then proves a whole stretch of the window
free, whatever the main arm does within it (SPEC §5). The compiled kernel does this in one
call; for geometry it does not cover, the same march runs on Coal in Python.
"""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin

from bpfps.collision import kernel, march
from bpfps.collision.backends import _WARM, CoalBackend, writable
from bpfps.collision.kernel import KernelUnsupported
from bpfps.collision.pairs import classify_pairs, range_cull_cached
from bpfps.collision.tables import kernel_geometry
from bpfps.collision.validators import QueryCounter, range_check
from bpfps.errors import OptionError, StaleCheckerError, as_configuration
from bpfps.planner import BoxSpace, Capabilities
from bpfps.scene import Scene
from bpfps.trajectory import Trajectory, minimum_duration, path_profile

#: The smallest clearance a certified space-time edge accepts as progress, m.
MIN_CLEARANCE_M = 1e-4
#: Queries one certified edge may use before it is refused.
MAX_QUERIES = 500
#: Spacing of the coarse collision probes before a long certification, in the state norm:
#: none (infinite spacing). Most space-time edges the slave tries are free, and a probe
#: on a free edge is a wasted query: without them the whole dual-arm job is 10-17 % faster
#: on all four shipped scenes, with the same successes (20 seeds interleaved, 2026-12-23:
#: paper-table5 8.0 -> 7.2 ms, arms-swap-sides 8.9 -> 8.0, shared-shelf 22.0 -> 18.2,
#: narrow-gap 39.1 -> 35.6 against 0.2; 0.4 and 0.8 in between; docs/dual-arm.md).
PROBE_RESOLUTION = math.inf


class SpaceTimeChecker:
    """Validity checker of one arm in space-time against another arm's trajectory.

    Implements the planners' ``ValidityChecker`` protocol over states ``[q, τ]``. A part
    of a free motion is not a free motion here (it is a different motion in time), which
    its capabilities tell the path optimisation stages (``subsegments_inherit`` False).

    Args:
        scene: the scene (obstacles, margin).
        group: the planned arm's group (``slave``).
        other: the moving arm's group (``main``).
        trajectory: the other arm's motion (its configuration at every time).
        limits: the planned arm's (velocity rad/s, acceleration rad/s²) limits, per joint.
        horizon_s: the largest time a state may have, s.
        fixed: full configuration of the joints in neither group, rad (default neutral).
        time_scale: rad of the state's last coordinate per second. Default 1.
        backend: ``"auto"`` (the kernel where it covers the scene), ``"kernel"`` or ``"coal"``.

    Raises:
        OptionError: bad limits, horizon, scale or back-end.
    """

    def __init__(
        self,
        scene: Scene,
        group: str,
        other: str,
        trajectory: Trajectory,
        limits: tuple[np.ndarray, np.ndarray],
        horizon_s: float,
        fixed: object = None,
        time_scale: float = 1.0,
        backend: str = "auto",
    ) -> None:
        robot = scene.robot
        self.scene = scene
        self.group = robot.group(group)
        self.other = robot.group(other)
        self.trajectory = trajectory
        n = self.group.size
        self.vmax = np.broadcast_to(np.asarray(limits[0], float), (n,)).copy()
        self.amax = np.broadcast_to(np.asarray(limits[1], float), (n,)).copy()
        if not (np.all(self.vmax > 0) and np.all(self.amax > 0)):
            raise OptionError("limits", limits, "velocity and acceleration limits > 0")
        self._limits = (self.vmax.tolist(), self.amax.tolist())  # for path_profile
        for name, value in (("horizon_s", horizon_s), ("time_scale", time_scale)):
            if not (isinstance(value, int | float) and 0 < value < math.inf):
                raise OptionError(name, value, "a finite number > 0")
        if backend not in ("auto", "kernel", "coal"):
            raise OptionError("backend", backend, "'auto', 'kernel' or 'coal'")
        self.horizon_s = float(horizon_s)
        self.time_scale = float(time_scale)
        self.margin = scene.safety_margin_m
        self._version = scene.version  # a scene change makes every later query raise
        full = robot.neutral() if fixed is None else scene.check_full(fixed, "fixed")
        moving_q = np.union1d(self.group.q_indices, self.other.q_indices)
        # what does not depend on the other arm's motion: once per scene state
        tables = scene.memo(
            (
                "spacetime tables",
                self.group.name,
                self.other.name,
                np.delete(full, moving_q).tobytes(),
                self.margin,
                backend != "coal",
            ),
            lambda: _tables(scene, self.group, self.other, full, self.margin, backend != "coal"),
        )
        (self.model, self.geometry_model, self.mine, self.theirs, self.pairs, geo, unsupported,
         order) = tables  # fmt: skip
        self.counter = QueryCounter()
        self._in_range = range_check(self.group.lower, self.group.upper)
        self._q = np.array(full[order], dtype=np.float64)
        self._traj = (
            trajectory.t0,
            trajectory.dt,
            trajectory.line_of_phase.astype(np.int64),
            trajectory.s0,
            trajectory.v0,
            trajectory.u,
            np.ascontiguousarray(trajectory.line_start),
            np.ascontiguousarray(trajectory.line_delta),
        )
        self.backend_name = "coal"
        self._coal: CoalBackend | None = None  # built on first use
        #: Its own extension (each new state gets a time); never lazy; for the path stages,
        #: a part of a certified edge is not itself certified.
        self.capabilities = Capabilities(extend=self.extend, subsegments_inherit=False)
        if geo is not None:
            self._geo = geo
            self.backend_name = "kernel"
            self._warm_up()
        elif backend == "kernel":
            raise OptionError("backend", backend, f"the kernel does not cover {unsupported}")

    @property
    def coal(self) -> CoalBackend:
        """Coal on this checker's pairs (built on first use: the kernel rarely needs it)."""
        if self._coal is None:
            self._coal = CoalBackend(self.model, self.geometry_model, self.pairs, self.margin)
        return self._coal

    def _warm_up(self) -> None:
        """Compile (or load) the space-time kernel now, not inside a planner's time cap."""
        if _WARM.get("spacetime"):
            return
        a = np.zeros(len(self.mine))
        kernel.certify_spacetime_from(
            *self._geo,
            self.mine,
            self.theirs,
            a,
            a + 0.1,
            0.0,
            0.5,
            1.0,
            1.0,
            0.1,
            self._traj,
            MIN_CLEARANCE_M,
            4,
            1,
        )
        _WARM["spacetime"] = True

    # ------------------------------------------------------------------ the space
    def set_horizon(self, horizon_s: float) -> None:
        """Change the largest time a state may have, s (the rest is reused).

        Raises:
            OptionError: not a finite number > 0.
        """
        if not (isinstance(horizon_s, int | float) and 0 < horizon_s < math.inf):
            raise OptionError("horizon_s", horizon_s, "a finite number > 0")
        self.horizon_s = float(horizon_s)

    @property
    def queries(self) -> int:
        """Geometry queries made so far."""
        return self.counter.queries

    def space(self) -> BoxSpace:
        """The planning space: the arm's joint ranges and τ ∈ [0, time_scale · horizon]."""
        return BoxSpace(
            np.append(self.group.lower, 0.0),
            np.append(self.group.upper, self.time_scale * self.horizon_s),
            names=[*self.group.joints, "time"],
        )

    def state(self, q: object, t: float) -> np.ndarray:
        """The state of configuration ``q`` (rad) at time ``t`` (s)."""
        q = self.group.check(q, "configuration")
        return np.append(q, self.time_scale * float(t))

    def time_of(self, x: np.ndarray) -> float:
        """The time (s) of a state."""
        return float(x[-1]) / self.time_scale

    def configuration(self, x: np.ndarray) -> np.ndarray:
        """The checker model's configuration at state ``x`` (the other arm at its time)."""
        q = self._q.copy()
        q[self.mine] = x[:-1]
        q[self.theirs] = self.trajectory.position(self.time_of(x))
        return q

    def _fresh(self) -> None:
        """Raise when the scene changed after this checker was made (its tables would not
        hold the new obstacle): the same guard as a scene's own checkers."""
        if self.scene.version != self._version:
            raise StaleCheckerError(self.group.name)

    # ------------------------------------------------------------------ protocol
    def is_valid(self, x: np.ndarray) -> bool:
        """True when the arm is in range, τ within the horizon, and no pair of the arm's is
        within the margin with the other arm where it is at that time."""
        self._fresh()
        if not (0.0 <= x[-1] <= self.time_scale * self.horizon_s and self._in_range(x[:-1])):
            return False
        self.counter.queries += 1
        q = self.configuration(x)
        if self.backend_name == "kernel":
            return bool(kernel.is_free_at(*self._geo, writable(q)))
        return self.coal.is_collision_free(q)

    def clearance(self, x: np.ndarray) -> float:
        """Distance minus margin to the nearest obstacle or body of the other arm, m."""
        self._fresh()
        self.counter.queries += 1
        return (
            self.coal.external_clearance(self.configuration(x)) if self.pairs.size else (math.inf)
        )

    def edge(self, a: np.ndarray, b: np.ndarray) -> tuple[float, float, float] | None:
        """The slave's profile on the motion a → b: (path acceleration, cruise speed, ramp
        time), (0, 0, 0) for a wait; None when the window is too short or runs backward."""
        window = self.time_of(b) - self.time_of(a)
        delta = (b[:-1] - a[:-1]).tolist()
        if window < 0.0:
            return None
        if not any(delta):
            return 0.0, 0.0, 0.0
        _, acc, needed = path_profile(delta, *self._limits)
        if window < needed:
            return None
        cruise = (acc * window - math.sqrt(max(acc * acc * window * window - 4.0 * acc, 0.0))) / 2
        return acc, cruise, cruise / acc

    def check(self, a: np.ndarray, b: np.ndarray) -> tuple[bool, int]:
        """(free, queries) of the motion a → b (a before b along the path)."""
        self._fresh()
        profile = self.edge(a, b)
        if profile is None:
            return False, 0
        acc, cruise, ramp = profile
        ta, tb = self.time_of(a), self.time_of(b)
        length = math.sqrt(float((b - a) @ (b - a)))
        probes = math.ceil(length / PROBE_RESOLUTION) if length > 0 else 0
        if tb == ta:  # no motion, no time: the state itself
            ok = self.is_valid(b)
            return ok, 1
        if self.backend_name == "kernel":
            free, used = kernel.certify_spacetime_from(
                *self._geo,
                self.mine,
                self.theirs,
                writable(a[:-1]),
                writable(b[:-1]),
                ta,
                tb,
                acc,
                cruise,
                ramp,
                self._traj,
                MIN_CLEARANCE_M,
                MAX_QUERIES,
                probes,
            )
        else:
            ctx = _CoalSpaceTime(self, a, b, ta, tb, acc, cruise, ramp)
            free, used, _ = march.certify(ctx, 2, MIN_CLEARANCE_M, MAX_QUERIES, probes, 2)
        self.counter.queries += int(used)
        return bool(free), int(used)

    def check_motion(self, a: np.ndarray, b: np.ndarray) -> bool:
        """True when the motion a → b (a before b along the path) is proven free."""
        return self.check(a, b)[0]

    def extend(
        self, near: np.ndarray, toward: np.ndarray, length: float, forward: bool, certified: bool
    ) -> tuple[np.ndarray | None, bool]:
        """A planner's extension in space-time: steer the configuration at most ``length``
        (rad) toward ``toward``'s, and give the new state a time the arm can make.

        When ``toward``'s configuration is within reach, the new state is ``toward`` itself
        (its time included, so that trees join) if the window allows it. Otherwise the new
        configuration is ``length`` along, at ``toward``'s time interpolated by the share
        covered but never sooner than the arm can get there (on the goal tree, which grows
        back in time: never later than it must leave). The motion is then certified in the
        direction of the path. ``certified`` (the step rule) does not change this.
        """
        dq = toward[:-1] - near[:-1]
        dist = math.sqrt(float(dq @ dq))
        t_near, t_toward = self.time_of(near), self.time_of(toward)
        if dist == 0.0 and t_toward == t_near:
            return None, True
        whole = dist <= length
        if whole:
            new = toward
        else:
            share = length / dist
            step = dq * share
            needed = minimum_duration(step, self.vmax, self.amax)
            t_share = t_near + share * (t_toward - t_near)
            t_new = max(t_near + needed, t_share) if forward else min(t_near - needed, t_share)
            if not 0.0 <= t_new <= self.horizon_s:
                return None, False
            new = np.append(near[:-1] + step, self.time_scale * t_new)
        if not (0.0 <= new[-1] <= self.time_scale * self.horizon_s):
            return None, False
        free = self.check(near, new)[0] if forward else self.check(new, near)[0]
        return (new, whole) if free else (None, False)

    def advance(self, a: np.ndarray, b: np.ndarray, forward: bool = True) -> float:
        """1.0 when the motion between a and b (in path order) is proven free, else 0.0."""
        return 1.0 if (self.check(a, b) if forward else self.check(b, a))[0] else 0.0

    def validate_state(self, q: object, t: float, what: str) -> np.ndarray:
        """``state(q, t)`` with input validation (raises on bad input)."""
        x = self.state(as_configuration(q, self.group.size, what), t)
        return x


def _model_order(robot, model: pin.Model) -> np.ndarray:
    """For each configuration value of ``model`` (reduced), its index in the full model."""
    out = np.empty(model.nq, dtype=np.int64)
    for j in range(1, model.njoints):
        full = robot.model.getJointId(model.names[j])
        out[model.joints[j].idx_q] = robot.model.joints[full].idx_q
    return out


class _CoalSpaceTime:
    """The march's context of one space-time edge on the Coal back-end (two classes: the
    arm against obstacles and itself, and the arm against the other arm)."""

    def __init__(self, checker: SpaceTimeChecker, a, b, ta, tb, acc, cruise, ramp) -> None:
        self.checker = checker
        self.qa, self.dq = a[:-1], b[:-1] - a[:-1]
        self.ta, self.window = ta, tb - ta
        self.acc, self.cruise, self.ramp = acc, cruise, ramp
        delta = np.zeros(checker.model.nq)
        delta[checker.mine] = np.abs(self.dq) * cruise * self.window
        delta[checker.theirs] = checker.trajectory.speed_bound(ta, tb) * self.window
        backend = checker.coal
        self.rates = np.array(
            [float(backend.external_reach @ delta), float(backend.internal_reach @ delta)]
        ) * (1.0 + kernel.RATE_INFLATION)

    def _config(self, u: float) -> np.ndarray:
        tau = u * self.window
        if self.acc <= 0.0:
            sigma = 0.0
        elif tau < self.ramp:
            sigma = 0.5 * self.acc * tau * tau
        elif tau <= self.window - self.ramp:
            sigma = 0.5 * self.acc * self.ramp**2 + self.cruise * (tau - self.ramp)
        else:
            sigma = 1.0 - 0.5 * self.acc * (self.window - tau) ** 2
        q = self.checker._q.copy()
        q[self.checker.mine] = self.qa + sigma * self.dq
        q[self.checker.theirs] = self.checker.trajectory.position(self.ta + tau)
        return q

    def query(self, u: float, mask: np.ndarray, d: np.ndarray, r: np.ndarray) -> None:
        backend = self.checker.coal
        q = self._config(u)
        d[0] = backend.external_clearance(q) if backend._has_external else backend.cap
        if not backend._has_external:
            pin.forwardKinematics(backend.model, backend.data, q)
        d[1] = backend._internal_after_fk()
        for c in (0, 1):
            r[c] = d[c] / self.rates[c] if self.rates[c] > 0.0 else math.inf

    def probe(self, u: float) -> bool:
        return not self.checker.coal.is_collision_free(self._config(u))


def _tables(scene: Scene, group, other, full: np.ndarray, margin: float, compiled: bool):
    """What a space-time checker of ``group`` against ``other`` needs that does not depend
    on the other arm's motion: (reduced model, its geometry, the group's and the other's
    configuration columns, the checked pairs, the kernel's geometry or None, why the kernel
    does not cover the scene or "", each reduced value's index in the full model)."""
    robot = scene.robot
    moving = set(group.joint_ids) | set(other.joint_ids)
    locked = [j for j in range(1, robot.model.njoints) if j not in moving]
    if locked:
        model, geometry_model = pin.buildReducedModel(
            robot.model, scene.geometry_model, locked, full
        )
    else:
        model, geometry_model = robot.model, scene.geometry_model
    ids = lambda g: [model.getJointId(j) for j in g.joints]  # noqa: E731
    mine = np.array([model.joints[j].idx_q for j in ids(group)], np.int64)
    theirs = np.array([model.joints[j].idx_q for j in ids(other)], np.int64)
    pairs = classify_pairs(model, geometry_model, margin, scene.pair_bodies)
    mine_cols = np.zeros(model.nq, dtype=bool)
    mine_cols[mine] = True
    involves_me = np.any(pairs.coef[:, mine_cols] > 0, axis=1)
    moving_q = np.union1d(group.q_indices, other.q_indices)
    key = (
        "range_cull:spacetime",
        group.joints,
        other.joints,
        robot.model.lowerPositionLimit[moving_q].tobytes(),
        robot.model.upperPositionLimit[moving_q].tobytes(),
        np.delete(full, moving_q).tobytes(),
        margin,
    )
    pairs = range_cull_cached(
        robot.checker_cache,
        key,
        model,
        geometry_model,
        pairs.subset(involves_me),
        margin,
        scene.body_identities,
        robot.signature,
    )
    # the Coal back-end's two classes: the pairs with the other arm (dynamic) and the rest
    dynamic = np.any(pairs.coef[:, ~mine_cols] > 0, axis=1)
    pairs = pairs.subset(np.ones(pairs.size, dtype=bool), internal=dynamic)
    geo, unsupported = None, ""
    if compiled:
        try:
            geo = kernel_geometry(
                model, geometry_model, pairs, margin, robot_bodies=robot.collision_model.ngeoms
            ).geo
        except KernelUnsupported as exc:
            unsupported = str(exc)
    return model, geometry_model, mine, theirs, pairs, geo, unsupported, _model_order(robot, model)
