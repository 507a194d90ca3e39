"""`bpfps bench compare`: our planners beside OMPL (and pyroboplan) on the same problems.

Everyone gets the same scene, the same validity function (the group checker's
``is_valid``, on the kernel back-end where it applies) and, for the sampled planners, the
same motion resolution. All run in one process, interleaved seed by seed, after one untimed
warm-up run each. What is timed is the call a user makes:

* bpfps: the whole :func:`bpfps.jointspace.plan_arm` call at its defaults (planning, the
  greedy pass and shortcuts, the flange length; certified motions);
* OMPL: ``SimpleSetup`` set-up, ``solve`` and ``simplifySolution`` (``simplifyMax``), with
  discrete motion checks every ``resolution`` rad; RRT* for a fixed time budget;
* pyroboplan (when importable): its RRT-Connect and shortcutting, same checks.

A *pose problem* (group ``main+pose``: the goal is the pose of the group's tip frame at the
goal configuration) times the inverse kinematics too: bpfps's whole
:func:`bpfps.ik.plan_to_pose` call (the goal set, one goal tree rooted at it); OMPL given
the same inverse kinematics' nearest solution as its goal; pyroboplan with its own
differential inverse kinematics.

Every returned path of every planner is then re-checked independently (Coal's collision
query on the full model, every pair, every 0.005 rad; :mod:`bpfps.recheck`), outside the
timed region. The report gives medians with p10/p90, success, joint-space and flange path
lengths, the ratio of each median time to OMPL RRTConnect's, and the share of returned paths
that fail the re-check. Runs are also written in OMPL's benchmark log format
(:mod:`bpfps.benchmarks.ompl_log`), one ``.log`` per problem, for Planner Arena.
"""

from __future__ import annotations

import json
import time
from collections.abc import Callable
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

from bpfps.benchmarks import baselines
from bpfps.benchmarks.ompl_log import STATUS_NAMES, write_log
from bpfps.errors import OptionError
from bpfps.files import write_text_atomically
from bpfps.ik import PoseTarget, plan_to_pose, solve_ik
from bpfps.jointspace import (
    RECHECK_RESOLUTION_RAD,
    default_options,
    flange_path_length,
    joint_space_planners,
    plan_arm,
)
from bpfps.planner import PlanStatus
from bpfps.progress import bar as progress_bar
from bpfps.recheck import PathRecheck
from bpfps.scenario import load_scenario, shipped_scenarios

#: A problem's group with this suffix is a pose problem (:func:`_problem_runner`).
POSE_SUFFIX = "+pose"


def pose_of_goal(scenario, group: str, goal: np.ndarray, fixed: np.ndarray) -> PoseTarget:
    """The pose problem of a joint problem: where ``goal`` puts ``group``'s tip frame."""
    import pinocchio as pin

    robot = scenario.robot
    frame = robot.tip_frames(group)[0][1]
    q = np.array(fixed, dtype=np.float64)
    q[robot.group(group).q_indices] = goal
    data = robot.model.createData()
    pin.framesForwardKinematics(robot.model, data, q)
    placement = data.oMf[robot.model.getFrameId(frame)]
    return PoseTarget(frame, placement.translation.copy(), placement.rotation.copy())


def _no_goal(group: str, start: np.ndarray):
    """An unsolved ArmPlan for a pose no configuration reaches."""
    from bpfps.jointspace import ArmPlan
    from bpfps.planner.core import PlanResult

    empty = np.empty((0, len(start)))
    result = PlanResult(PlanStatus.INVALID_GOAL, empty, empty, 0.0, 0, [], 0, "none")
    return ArmPlan(result, group, None, 0.0, 0.0)


def _failed_baseline(start: np.ndarray, seconds: float) -> baselines.BaselineResult:
    empty = np.empty((0, len(start)))
    return baselines.BaselineResult(False, empty, empty, 0.0, 0.0, seconds, 0, "Invalid goal")


#: The planners ``bench compare`` knows, in report order; OMPL RRTConnect is the reference.
PLANNERS = (
    "BPFPS-RRT",
    "RRT-Connect (bpfps)",
    "OMPL RRTConnect",
    "OMPL RRT",
    "OMPL RRT*",
    "pyroboplan RRT-Connect",
)
REFERENCE = "OMPL RRTConnect"


@dataclass(frozen=True)
class Run:
    """One run: the problem, the planner, the seed and what it gave."""

    problem: str
    planner: str
    seed: int
    solved: bool
    time_ms: float
    length_rad: float
    flange_m: float
    recheck_free: bool | None
    validity_calls: int
    status: str


def shipped_problems(groups: tuple[str, ...] = ("main", "both")) -> list[tuple[str, str]]:
    """Every shipped scenario with a main-arm start and goal, for each of ``groups`` its
    robot has; the scenarios of other robots (Panda, UR5, Baxter) for their own planning
    group (as a pose problem too when a ``+pose`` group is asked for and that group has one
    tip frame).

    Raises:
        OptionError: a group that no shipped robot has (checked before anything runs).
    """
    problems = []
    known: set[str] = set()
    poses = any(g.endswith(POSE_SUFFIX) for g in groups)
    joints = any(not g.endswith(POSE_SUFFIX) for g in groups)
    for name in shipped_scenarios():
        scenario = load_scenario(name)
        known.update(scenario.robot.groups)
        if "main" in scenario.starts and "main" in scenario.goals:
            own = scenario.robot.groups
            problems += [(name, g) for g in groups if g.removesuffix(POSE_SUFFIX) in own]
        elif "main" not in scenario.robot.groups:
            own = scenario.group
            if joints:
                problems.append((name, own))
            if poses and len(scenario.robot.tip_frames(own)) == 1:
                problems.append((name, own + POSE_SUFFIX))
    unknown = [g for g in groups if g.removesuffix(POSE_SUFFIX) not in known]
    if unknown:
        raise OptionError(
            "groups",
            unknown,
            f"groups of the shipped robots, optionally with {POSE_SUFFIX}: "
            + ", ".join(sorted(known)),
        )
    return problems


def _problem_runner(
    scenario_name: str,
    group: str,
    time_s: float,
    resolution: float,
    rrtstar_time_s: float,
) -> tuple[dict[str, Callable[[int], tuple[object, float]]], object]:
    """Per planner a function seed → (result, seconds), all on one scene and checker. A
    scenario with ``[[problems]]`` gives seed s its problem s mod their number (the same
    problem to every planner). A group named ``<group>+pose`` is a pose problem: the goal
    is where the goal configuration puts the group's tip frame (:func:`pose_of_goal`), and
    every planner's time includes its inverse kinematics (module docstring)."""
    scenario = load_scenario(scenario_name)
    scene = scenario.scene
    pose = group.endswith(POSE_SUFFIX)
    group = group.removesuffix(POSE_SUFFIX)
    count = len(scenario.problems) if group == scenario.group else 0

    def endpoints(seed: int):
        return scenario.endpoints(group, seed % count if count else None)

    _, _, fixed = endpoints(0)
    checker = scene.checker(group, fixed=fixed)  # the same for every problem of the group
    lower, upper = checker.group.lower, checker.group.upper
    joints = checker.group.size
    ours = default_options(max_time_s=time_s, joints=joints)
    rrtc = joint_space_planners(max_time_s=time_s, joints=joints)["RRT-Connect"]

    def bpfps(options):
        def run(seed: int):
            start, goal, fixed = endpoints(seed)
            if pose:  # inverse kinematics and one goal tree at its goal set
                t0 = time.perf_counter()
                target = pose_of_goal(scenario, group, goal, fixed)
                found = plan_to_pose(scene, group, start, target, fixed, seed, options)
                plan = found.plan if found.plan is not None else _no_goal(group, start)
                return plan, time.perf_counter() - t0
            plan = plan_arm(scene, group, start, goal, options, seed, fixed)
            return plan, plan.wall_time_s

        return run

    def ompl(name: str, budget: float):
        def run(seed: int):
            start, goal, fixed = endpoints(seed)
            t0 = time.perf_counter()
            if pose:  # the same inverse kinematics as ours, its nearest solution the goal
                target = pose_of_goal(scenario, group, goal, fixed)
                found = solve_ik(scene, group, target, start=start, fixed=fixed, rng=seed)
                if not found:
                    return _failed_baseline(start, time.perf_counter() - t0), 0.0
                goal = found.configurations[0]
            r = baselines.plan_ompl(
                lower, upper, checker.is_valid, start, goal, name, budget, resolution, seed
            )
            return r, (time.perf_counter() - t0) if pose else r.total_time_s

        return run

    def pyroboplan(seed: int):
        start, goal, fixed = endpoints(seed)
        ik_s = 0.0
        if pose:  # its own inverse kinematics
            target = pose_of_goal(scenario, group, goal, fixed)
            full = np.array(fixed, dtype=np.float64)
            full[checker.group.q_indices] = start
            goal, ik_s = baselines.pyroboplan_ik(
                scenario.robot, checker.group, target, full, checker.is_valid, seed
            )
            if goal is None:
                return _failed_baseline(start, ik_s), ik_s
        r = baselines.plan_pyroboplan(
            lower, upper, checker.is_valid, start, goal, time_s, resolution, seed
        )
        return r, r.total_time_s + ik_s

    runners = {
        "BPFPS-RRT": bpfps(ours),
        "RRT-Connect (bpfps)": bpfps(rrtc),
        "OMPL RRTConnect": ompl("RRTConnect", time_s),
        "OMPL RRT": ompl("RRT", time_s),
        "OMPL RRT*": ompl("RRTstar", rrtstar_time_s),
        "pyroboplan RRT-Connect": pyroboplan,
    }
    context = (scene, group, fixed, checker)
    return runners, context


def run_compare(
    problems: list[tuple[str, str]] | None = None,
    planners: tuple[str, ...] | None = None,
    runs: int = 20,
    seed: int = 0,
    time_s: float = 5.0,
    resolution: float = 0.05,
    rrtstar_time_s: float = 1.0,
    out_dir: Path | None = None,
    progress: bool | None = None,
) -> list[Run]:
    """Run the comparison; return every run (and write the files when ``out_dir``).

    Args:
        problems: (scenario, group) pairs; default :func:`shipped_problems`.
        planners: names from :data:`PLANNERS`; default all that can run here (OMPL and
            pyroboplan only when installed).
        runs: seeded runs per planner and problem, >= 1.
        seed: the first seed; run i uses seed + i for every planner.
        time_s: time cap of every planner (except RRT*), s.
        resolution: the sampled planners' motion resolution, rad.
        rrtstar_time_s: RRT*'s time budget, s.
        out_dir: where to write ``compare.json``, ``compare.md`` and the OMPL logs.
        progress: show a progress bar (default: when stderr is a terminal).

    Raises:
        OptionError: an unknown planner, or a bad number.
    """
    if isinstance(runs, bool) or not isinstance(runs, int) or runs < 1:
        raise OptionError("runs", runs, "an int >= 1")
    for name, value in (
        ("time_s", time_s),
        ("resolution", resolution),
        ("rrtstar_time_s", rrtstar_time_s),
    ):
        if not (isinstance(value, int | float) and 0 < value < np.inf):
            raise OptionError(name, value, "a finite number > 0")
    available = [
        p
        for p in PLANNERS
        if not (p.startswith("OMPL") and not baselines.ompl_available())
        and not (p.startswith("pyroboplan") and not baselines.pyroboplan_available())
    ]
    chosen = tuple(available if planners is None else planners)
    for name in chosen:
        if name not in PLANNERS:
            raise OptionError("planner", name, "one of " + ", ".join(PLANNERS))
    problems = shipped_problems() if problems is None else problems
    bar = progress_bar(len(problems) * runs * len(chosen), "bench compare", progress)
    out: list[Run] = []
    for scenario_name, group in problems:
        label = f"{scenario_name}:{group}"
        runners, (scene, group_name, fixed, checker) = _problem_runner(
            scenario_name, group, time_s, resolution, rrtstar_time_s
        )
        recheck = PathRecheck(scene, group_name, fixed)
        for name in chosen:  # warm-up, untimed (compiled code, library start-up)
            runners[name](seed)
        for i in range(runs):
            for name in chosen:
                result, seconds = runners[name](seed + i)
                out.append(_record(label, name, seed + i, result, seconds, recheck, checker))
                bar.update()
    bar.close()
    if out_dir is not None:
        write_outputs(out, Path(out_dir), time_s=time_s, resolution=resolution, seed=seed)
    return out


_STATUS = {
    PlanStatus.SOLVED: "Exact solution",
    PlanStatus.TIME_CAP: "Timeout",
    PlanStatus.ITERATION_CAP: "Timeout",
    PlanStatus.INVALID_START: "Invalid start",
    PlanStatus.INVALID_GOAL: "Invalid goal",
    PlanStatus.REJECTED_PATH: "Crash",
}


def _record(label, name, seed, result, seconds, recheck, checker) -> Run:
    if isinstance(result, baselines.BaselineResult):
        solved, path, calls, status = (
            result.solved,
            result.path,
            result.validity_calls,
            result.status,
        )
    else:  # an ArmPlan
        r = result.result
        solved, path, calls = r.success, r.path, r.collision_queries
        status = _STATUS[r.status]
    length = baselines.path_length(path) if solved else float("nan")
    flange = flange_path_length(checker, path) if solved else float("nan")
    free = recheck.path(path, RECHECK_RESOLUTION_RAD).free if solved else None
    return Run(label, name, seed, solved, seconds * 1e3, length, flange, free, calls, status)


def summarize(runs: list[Run]) -> list[dict[str, object]]:
    """One row per problem and planner: medians, p10/p90, success, re-check failures."""
    rows = []
    problems = list(dict.fromkeys(r.problem for r in runs))
    for problem in problems:
        mine = [r for r in runs if r.problem == problem]
        reference = [r.time_ms for r in mine if r.planner == REFERENCE]
        ref_median = float(np.median(reference)) if reference else float("nan")
        for planner in dict.fromkeys(r.planner for r in mine):
            sample = [r for r in mine if r.planner == planner]
            solved = [r for r in sample if r.solved]
            times = np.array([r.time_ms for r in sample])
            rows.append(
                {
                    "problem": problem,
                    "planner": planner,
                    "solved": len(solved),
                    "runs": len(sample),
                    "median_ms": float(np.median(times)),
                    "p10_ms": float(np.percentile(times, 10)),
                    "p90_ms": float(np.percentile(times, 90)),
                    "ratio": float(np.median(times)) / ref_median,
                    "length_rad": float(np.median([r.length_rad for r in solved]))
                    if solved
                    else float("nan"),
                    "flange_m": float(np.median([r.flange_m for r in solved]))
                    if solved
                    else float("nan"),
                    "recheck_failed": sum(r.recheck_free is False for r in solved),
                }
            )
    return rows


def format_table(rows: list[dict[str, object]]) -> str:
    """The summary as a markdown table."""
    lines = [
        "| problem | planner | solved | median ms (p10–p90) | × OMPL RRTConnect | joint length "
        "rad | flange m | re-check fails |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        lines.append(
            f"| {r['problem']} | {r['planner']} | {r['solved']}/{r['runs']} | "
            f"{r['median_ms']:.1f} ({r['p10_ms']:.1f}–{r['p90_ms']:.1f}) | {r['ratio']:.2f} | "
            f"{r['length_rad']:.2f} | {r['flange_m']:.2f} | {r['recheck_failed']}/{r['solved']} |"
        )
    return "\n".join(lines)


def write_outputs(
    runs: list[Run], out_dir: Path, time_s: float, resolution: float, seed: int
) -> list[Path]:
    """``compare.json`` (every run), ``compare.md`` (the table) and one OMPL log per problem."""
    out_dir.mkdir(parents=True, exist_ok=True)
    rows = summarize(runs)
    written = [out_dir / "compare.json", out_dir / "compare.md"]
    write_text_atomically(
        written[0],
        json.dumps(
            {
                "runs": [asdict(r) for r in runs],
                "summary": rows,
                "time_s": time_s,
                "resolution_rad": resolution,
            },
            indent=1,
        ),
    )
    write_text_atomically(written[1], format_table(rows) + "\n")
    for problem in dict.fromkeys(r.problem for r in runs):
        planners: dict[str, list[dict[str, object]]] = {}
        for r in runs:
            if r.problem != problem:
                continue
            planners.setdefault(r.planner, []).append(
                {
                    "time REAL": r.time_ms / 1e3,
                    "solved BOOLEAN": r.solved,
                    "status ENUM": STATUS_NAMES.index(r.status) if r.status in STATUS_NAMES else 0,
                    "solution length REAL": r.length_rad if r.solved else None,
                    "flange length REAL": r.flange_m if r.solved else None,
                    "recheck free BOOLEAN": r.recheck_free,
                    "validity checks INTEGER": r.validity_calls,
                }
            )
        name = problem.replace(":", "-")
        written.append(
            write_log(
                out_dir / f"{name}.log",
                f"bpfps {problem}",
                planners,
                time_s,
                seed,
                setup=f"bpfps bench compare: {problem}, motion resolution "
                f"{resolution} rad for sampled planners, certified for bpfps",
            )
        )
    return written


def main(
    runs: int = 20,
    seed: int = 0,
    out: str | None = None,
    scenarios: str | None = None,
    groups: str = "main,both",
    planners: str | None = None,
    time_s: float = 5.0,
    rrtstar_time_s: float = 1.0,
    progress: bool | None = None,
) -> str:
    """What the CLI prints: the table, and the command's settings."""
    wanted_groups = tuple(g.strip() for g in groups.split(",") if g.strip())
    problems = shipped_problems(wanted_groups)
    if scenarios:
        names = {s.strip() for s in scenarios.split(",")}
        unknown = names - {p[0] for p in problems}
        if unknown:
            raise OptionError(
                "scenarios", sorted(unknown), "shipped scenarios with a problem for those groups"
            )
        problems = [p for p in problems if p[0] in names]
    chosen = tuple(p.strip() for p in planners.split(",")) if planners else None
    t0 = time.perf_counter()
    result = run_compare(
        problems,
        chosen,
        runs,
        seed,
        time_s,
        0.05,
        rrtstar_time_s,
        Path(out) if out else None,
        progress,
    )
    head = (
        f"bpfps bench compare: {runs} seeds from {seed}, interleaved; caps {time_s} s "
        f"(RRT* {rrtstar_time_s} s); sampled motion checks every 0.05 rad; every path "
        f"re-checked at {RECHECK_RESOLUTION_RAD} rad; {time.perf_counter() - t0:.0f} s\n\n"
    )
    return head + format_table(summarize(result))
