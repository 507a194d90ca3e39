"""The planners users compare against, driven with bpfps's own validity function.

* OMPL 2.x (``pip install 'bpfps[bench]'``): RRTConnect, RRT and RRT* through its Python
  wheel, on a ``RealVectorStateSpace`` with the group's joint ranges, a Python state
  validity callback (the checker's ``is_valid``) and OMPL's discrete motion checks at a
  stated resolution (OMPL takes it as a fraction of the space's extent). Paths are
  simplified with ``SimpleSetup.simplifySolution()`` (``PathSimplifier.simplifyMax``).
* pyroboplan 1.3.1's RRT-Connect, when it is importable: its release pins pin 4.0.0, so pip
  will not install it beside the pin this project uses; ``pip install --no-deps
  pyroboplan==1.3.1`` makes it importable and its planning code runs on pin 4.1. Its
  collision functions are replaced by the same validity callback, and its shortcutting
  (whose splice drops a point in 1.3.1, leaving one segment unchecked) by the same
  algorithm with the splice corrected.

Both return a :class:`BaselineResult`. OMPL keeps one seed generator per process; every
object is built anew after ``RNG.setSeed`` so the same seed gives the same path.
"""

from __future__ import annotations

import contextlib
import io
import math
import time
import warnings
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field

import numpy as np

from bpfps.errors import OptionError

#: The OMPL planners :func:`plan_ompl` runs, by name.
OMPL_PLANNERS = ("RRTConnect", "RRT", "RRTstar")


@dataclass
class BaselineResult:
    """One baseline run: success, path, times (s) and validity calls."""

    solved: bool
    path: np.ndarray
    raw_path: np.ndarray
    plan_time_s: float
    simplify_time_s: float
    total_time_s: float
    validity_calls: int
    status: str
    extra: dict = field(default_factory=dict)


def ompl_available() -> bool:
    """True when the OMPL Python wheel imports."""
    try:
        import ompl  # noqa: F401
    except ImportError:
        return False
    return True


def pyroboplan_available() -> bool:
    """True when pyroboplan's planning modules import (imported here, with meshcat's
    deprecation warning that its visualisation import raises filtered)."""
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", DeprecationWarning)
            import pyroboplan.planning.rrt  # noqa: F401
    except ImportError:
        return False
    return True


def _require_ompl():
    try:
        from ompl import base as ob
        from ompl import geometric as og
        from ompl import util as ou
    except ImportError:
        raise OptionError(
            "planner", "OMPL", "installed: pip install 'bpfps[bench]' (the ompl wheel)"
        ) from None
    ou.setLogLevel(ou.LOG_NONE)
    return ob, og, ou


def _box_space(ob, lower: np.ndarray, upper: np.ndarray):
    """OMPL's ``RealVectorStateSpace`` with the box [lower, upper]."""
    dim = len(lower)
    space = ob.RealVectorStateSpace(dim)
    bounds = ob.RealVectorBounds(dim)
    for i in range(dim):
        bounds.setLow(i, float(lower[i]))
        bounds.setHigh(i, float(upper[i]))
    space.setBounds(bounds)
    return space


def _callback(is_valid: Callable[[np.ndarray], bool], dim: int, counter: list[int]):
    """A validity callback for OMPL states: an unrolled tuple into ``np.array`` is the
    cheapest conversion (about 1 µs); the result must be a Python bool (a numpy bool makes
    OMPL raise ``std::bad_cast``)."""
    items = ", ".join(f"s[{i}]" for i in range(dim))
    source = f"def valid(s):\n    counter[0] += 1\n    return bool(is_valid(array(({items},))))\n"
    namespace = {"counter": counter, "is_valid": is_valid, "array": np.array}
    exec(source, namespace)  # the source holds only state indices
    return namespace["valid"]


def _states(path, dim: int) -> np.ndarray:
    out = np.empty((path.getStateCount(), dim))
    for k in range(out.shape[0]):
        out[k] = path.getState(k)[0:dim]
    return out


def plan_ompl(
    lower: np.ndarray,
    upper: np.ndarray,
    is_valid: Callable[[np.ndarray], bool],
    start: np.ndarray,
    goal: np.ndarray,
    planner: str = "RRTConnect",
    time_s: float = 5.0,
    resolution_rad: float = 0.05,
    seed: int = 0,
    simplify: bool = True,
) -> BaselineResult:
    """Plan with an OMPL geometric planner (see the module docstring).

    RRT* runs for the whole ``time_s`` (its default objective never meets its threshold)
    and returns its best path; the others stop at their first exact solution.

    Raises:
        OptionError: OMPL missing or an unknown planner.
    """
    ob, og, ou = _require_ompl()
    planners = {"RRTConnect": og.RRTConnect, "RRT": og.RRT, "RRTstar": og.RRTstar}
    if planner not in planners:
        raise OptionError("planner", planner, f"one of {', '.join(OMPL_PLANNERS)}")
    ou.RNG.setSeed(int(seed) + 1)  # OMPL refuses 0
    dim = len(lower)
    t0 = time.perf_counter()
    space = _box_space(ob, lower, upper)
    setup = og.SimpleSetup(space)
    counter = [0]
    setup.setStateValidityChecker(_callback(is_valid, dim, counter))
    info = setup.getSpaceInformation()
    info.setStateValidityCheckingResolution(resolution_rad / space.getMaximumExtent())
    a, b = space.allocState(), space.allocState()
    for i in range(dim):
        a[i], b[i] = float(start[i]), float(goal[i])
    setup.setStartAndGoalStates(a, b)
    setup.setPlanner(planners[planner](info))
    setup.setup()
    status = setup.solve(float(time_s))
    plan_time = setup.getLastPlanComputationTime()
    solved = bool(setup.haveExactSolutionPath())
    raw = _states(setup.getSolutionPath(), dim) if solved else np.empty((0, dim))
    path, simplify_time = raw, 0.0
    if solved and simplify:
        setup.simplifySolution()
        simplify_time = setup.getLastSimplificationTime()
        path = _states(setup.getSolutionPath(), dim)
    return BaselineResult(
        solved,
        path,
        raw,
        plan_time,
        simplify_time,
        time.perf_counter() - t0,
        counter[0],
        status.asString(),
    )


def plan_ompl_projected(
    lower: np.ndarray,
    upper: np.ndarray,
    is_valid: Callable[[np.ndarray], bool],
    start: np.ndarray,
    goal: np.ndarray,
    constraint: Callable[[np.ndarray], np.ndarray],
    jacobian: Callable[[np.ndarray], np.ndarray],
    codimension: int,
    time_s: float = 10.0,
    delta: float = 0.05,
    seed: int = 0,
    tolerance: float = 1e-4,
    simplify: bool = True,
) -> BaselineResult:
    """Plan on a constraint manifold with OMPL's ``ProjectedStateSpace`` and RRT-Connect
    (OMPL's constrained planning: states projected onto ``constraint(x) = 0`` by Newton
    steps on ``jacobian``, motions checked along the discrete geodesic every ``delta``),
    then simplify (which keeps the path on the manifold). ``extra["interpolated"]``: the
    solution interpolated along the manifold (OMPL's ``interpolate``).

    Raises:
        OptionError: OMPL missing.
    """
    ob, og, ou = _require_ompl()
    ou.RNG.setSeed(int(seed) + 1)
    dim = len(lower)

    class _Constraint(ob.Constraint):
        def __init__(self) -> None:
            super().__init__(dim, codimension, tolerance)

        def function(self, x, out) -> None:
            out[:] = constraint(x)  # in place: a rebound ``out`` is silently ignored

        def jacobian(self, x, out) -> None:
            out[:, :] = jacobian(x)

    t0 = time.perf_counter()
    space = _box_space(ob, lower, upper)
    projected = ob.ProjectedStateSpace(space, _Constraint())
    info = ob.ConstrainedSpaceInformation(projected)
    setup = og.SimpleSetup(info)
    counter = [0]
    setup.setStateValidityChecker(_callback(is_valid, dim, counter))
    projected.setDelta(delta)  # last: it sets the motion-check resolution too
    a, b = projected.allocState(), projected.allocState()
    a.copy([float(v) for v in start])
    b.copy([float(v) for v in goal])
    setup.setStartAndGoalStates(a, b)
    setup.setPlanner(og.RRTConnect(info))
    setup.setup()
    status = setup.solve(float(time_s))
    plan_time = setup.getLastPlanComputationTime()
    solved = bool(setup.haveExactSolutionPath())

    def states(path) -> np.ndarray:
        return np.array([[s[i] for i in range(dim)] for s in path.getStates()])

    raw = states(setup.getSolutionPath()) if solved else np.empty((0, dim))
    path, simplify_time = raw, 0.0
    if solved and simplify:
        setup.simplifySolution()
        simplify_time = setup.getLastSimplificationTime()
        path = states(setup.getSolutionPath())
    total = time.perf_counter() - t0
    extra = {}
    if solved:
        solution = setup.getSolutionPath()
        solution.interpolate()
        extra["interpolated"] = states(solution)
    return BaselineResult(
        solved, path, raw, plan_time, simplify_time, total, counter[0], status.asString(), extra
    )


class _LimitsModel:
    """The part of a pinocchio.Model that pyroboplan's RRT planner uses: limits, data."""

    def __init__(self, lower: np.ndarray, upper: np.ndarray) -> None:
        self.lowerPositionLimit = lower
        self.upperPositionLimit = upper
        self.nq = len(lower)

    def createData(self) -> None:
        return None


@contextlib.contextmanager
def _pyroboplan_validity(is_valid, counter: list[int]) -> Iterator[None]:
    """Replace pyroboplan's collision functions (True means *in collision*) where its
    modules imported them by name."""
    import pyroboplan.planning.path_shortcutting as shortcutting
    import pyroboplan.planning.rrt as rrt
    import pyroboplan.planning.utils as utils

    def at_state(model, collision_model, q, *args, **kwargs):
        counter[0] += 1
        return not is_valid(q)

    def along_path(model, collision_model, q_path, *args, **kwargs):
        for q in q_path:
            counter[0] += 1
            if not is_valid(q):
                return True
        return False

    targets = [
        (rrt, "check_collisions_at_state", at_state),
        (rrt, "check_collisions_along_path", along_path),
        (utils, "check_collisions_at_state", at_state),
        (utils, "check_collisions_along_path", along_path),
        (shortcutting, "check_collisions_along_path", along_path),
    ]
    saved = [(module, name, getattr(module, name)) for module, name, _ in targets]
    try:
        for module, name, function in targets:
            setattr(module, name, function)
        yield
    finally:
        for module, name, function in saved:
            setattr(module, name, function)


def _shortcut(q_path: list[np.ndarray], iterations: int, resolution: float) -> list[np.ndarray]:
    """pyroboplan 1.3.1's random shortcutting with its splice corrected: the checked
    segment q_low → q_high is what enters the path (upstream drops q_low)."""
    import pyroboplan.planning.path_shortcutting as shortcutting
    import pyroboplan.planning.utils as utils

    along = shortcutting.check_collisions_along_path
    q = list(q_path)
    changed = True
    for _ in range(iterations):
        if len(q) < 3:
            break
        if changed and len(q) == 3:
            if not along(None, None, utils.discretize_joint_space_path([q[0], q[2]], resolution)):
                q = [q[0], q[2]]
                break
        changed = False
        scalings = shortcutting.get_normalized_path_scaling(q)
        low, high = sorted(np.random.random(2))  # noqa: NPY002 - pyroboplan seeds the global RNG
        q_low, i_low = shortcutting.get_configuration_from_normalized_path_scaling(q, scalings, low)
        q_high, i_high = shortcutting.get_configuration_from_normalized_path_scaling(
            q, scalings, high
        )
        if i_low == i_high:
            continue
        segment = utils.discretize_joint_space_path([q_low, q_high], resolution)
        if not along(None, None, segment):
            q = [*q[:i_low], q_low, q_high, *q[i_high:]]
            changed = True
    return q


def plan_pyroboplan(
    lower: np.ndarray,
    upper: np.ndarray,
    is_valid: Callable[[np.ndarray], bool],
    start: np.ndarray,
    goal: np.ndarray,
    time_s: float = 5.0,
    resolution_rad: float = 0.05,
    seed: int = 0,
    shortcut_iterations: int = 100,
) -> BaselineResult:
    """pyroboplan's RRT-Connect with OMPL's default range (0.2 × the extent).

    Raises:
        OptionError: pyroboplan not importable.
    """
    if not pyroboplan_available():
        raise OptionError(
            "planner", "pyroboplan", "importable: pip install --no-deps pyroboplan==1.3.1"
        )
    from pyroboplan.planning.rrt import RRTPlanner, RRTPlannerOptions

    options = RRTPlannerOptions(
        max_step_size=resolution_rad,
        max_connection_dist=0.2 * float(np.linalg.norm(upper - lower)),
        rrt_connect=True,
        bidirectional_rrt=True,
        rrt_star=False,
        max_planning_time=time_s,
        rng_seed=seed,
        fast_return=True,
        goal_biasing_probability=0.0,
    )
    counter = [0]
    model = _LimitsModel(np.asarray(lower, float), np.asarray(upper, float))
    t0 = time.perf_counter()
    with _pyroboplan_validity(is_valid, counter), contextlib.redirect_stdout(io.StringIO()):
        planner = RRTPlanner(model, model, options)
        raw = planner.plan(np.array(start, float), np.array(goal, float))
        plan_time = time.perf_counter() - t0
        solved = bool(raw)
        raw_arr = np.array(raw, float) if solved else np.empty((0, len(lower)))
        path, t1 = raw_arr, time.perf_counter()
        if solved:
            path = np.array(
                _shortcut([q.copy() for q in raw], shortcut_iterations, resolution_rad), float
            )
        simplify_time = time.perf_counter() - t1
    return BaselineResult(
        solved,
        path,
        raw_arr,
        plan_time,
        simplify_time,
        time.perf_counter() - t0,
        counter[0],
        "Exact solution" if solved else "Timeout",
    )


def pyroboplan_ik(robot, group, target, fixed, is_valid, seed: int, restarts: int = 20):
    """pyroboplan's differential inverse kinematics (``DifferentialIk``) for ``group``'s
    joints, with ``is_valid`` as the collision check: (configuration or None, seconds).

    pyroboplan has no joint groups (its frozen joints are still randomised and wrapped), so
    it works on a model reduced to the group's joints; it takes no collision callback, so
    each call is one descent (``max_retries=0``) from a start this function draws (the
    first from ``fixed``'s values, then uniform in the limits from a generator seeded
    with ``seed``), kept when within the limits and valid; its global ``np.random.seed``
    is set from ``seed`` too, so runs repeat.
    """
    import pinocchio as pin

    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DeprecationWarning)
        from pyroboplan.ik.differential_ik import DifferentialIk, DifferentialIkOptions

    t0 = time.perf_counter()
    locked = [j for j in range(1, robot.model.njoints) if j not in group.joint_ids]
    model, _ = pin.buildReducedModel(robot.model, robot.collision_model, locked, fixed)
    options = DifferentialIkOptions(
        max_retries=0,
        max_translation_error=1e-6,
        max_rotation_error=1e-6,
        rng_seed=int(seed),
    )
    solver = DifferentialIk(model, collision_model=None, options=options)
    pose = pin.SE3(np.asarray(target.rotation), np.asarray(target.position))
    gen = np.random.default_rng(seed)
    starts = [np.array(fixed, dtype=np.float64)[group.q_indices]]
    for k in range(restarts + 1):
        q0 = starts[0].copy() if k == 0 else gen.uniform(group.lower, group.upper)
        q = solver.solve(target.frame, pose, init_state=q0)  # edits q0 in place
        if q is None:
            continue
        if np.all(q >= group.lower) and np.all(q <= group.upper) and is_valid(q):
            return np.asarray(q, dtype=np.float64), time.perf_counter() - t0
    return None, time.perf_counter() - t0


def path_length(path: np.ndarray) -> float:
    """Sum of the Euclidean lengths of a polyline's segments (nan when empty)."""
    if len(path) < 2:
        return math.nan if len(path) == 0 else 0.0
    return float(np.linalg.norm(np.diff(path, axis=0), axis=1).sum())
