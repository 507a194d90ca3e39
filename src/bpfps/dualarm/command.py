"""``bpfps plan SCENARIO``: plan both arms, validate, write ``plan.json`` and ``joints.png``;
``bpfps task TASK``: plan a task's steps (:mod:`bpfps.dualarm.task`), the same files.

Exit codes (returned by :func:`run`): 0 solved, 2 invalid input (a start or goal in
collision; bad scenarios and values raise the project's errors, which the CLI turns into 2),
3 no plan found within the caps. Output files are written into a fresh temporary folder
next to ``--out`` and moved into it only when complete, so a failed run leaves nothing
behind.
"""

from __future__ import annotations

import shutil
import tempfile
from dataclasses import replace
from pathlib import Path

import numpy as np

from bpfps.dualarm.figure import joint_angle_curves, joint_angle_panels
from bpfps.dualarm.io import plan_to_dict, write_plan
from bpfps.dualarm.plan import (
    DualArmOptions,
    DualStatus,
    _slave_defaults,
    plan_dual,
    plan_group,
    straight_group_motion,
    straight_motion,
)
from bpfps.dualarm.replay import replay
from bpfps.errors import OptionError, UnknownNameError
from bpfps.figures import layout_of
from bpfps.files import publish, signals_deferred, write_atomically
from bpfps.jointspace import flange_path_length, joint_space_planners
from bpfps.scenario import load_scenario

#: Exit status of each outcome.
EXIT_SOLVED, EXIT_INPUT, EXIT_NOT_FOUND = 0, 2, 3


def options_for(
    planner: str, mode: str, max_time_s: float = 5.0, joints: int | None = None
) -> DualArmOptions:
    """The dual-arm options of a planner name (see :func:`bpfps.jointspace.joint_space_planners`);
    ``joints``: the size of the group the main options plan (its step rule; None: an arm
    of six).

    Raises:
        UnknownNameError: an unknown planner.
    """
    planners = joint_space_planners(max_time_s=max_time_s, joints=joints)
    if planner not in planners:
        raise UnknownNameError("planner", planner, planners)
    main = replace(planners[planner], corner_rounds=0)
    slave_time = min(2.0, max_time_s)
    slave = (
        replace(_slave_defaults(), max_time_s=slave_time)
        if planner == "BPFPS-RRT"
        else replace(main, max_time_s=slave_time)
    )
    return DualArmOptions(mode=mode, main=main, slave=slave)  # type: ignore[arg-type]


def run(
    scenario_name: str,
    planner: str = "BPFPS-RRT",
    mode: str = "prioritised",
    seed: int = 0,
    out: str | Path = "out/plan",
    max_time_s: float = 5.0,
    painter=None,
) -> tuple[int, str]:
    """Plan, validate and write the files; return (exit status, summary text).

    ``max_time_s`` caps each arm's planning (the slave's at most 2 s). ``painter``: a
    :class:`~bpfps.dualarm.figure.Painter` that draws the figure (None: drawn here).

    Raises:
        UnknownNameError, ModelFileError, JointLimitError, OptionError: bad input.
    """
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        raise OptionError("seed", seed, "an int >= 0")
    scenario = load_scenario(scenario_name)
    if scenario.has_steps:  # motions chained from the starts: planned as a task
        return run_task(str(scenario.path), seed, out, painter)
    goals = {**scenario.goals, **scenario.goal_poses}  # a pose goal: a PoseTarget
    dual = all(arm in scenario.starts and arm in goals for arm in ("main", "slave"))
    group = scenario.group
    if not dual and not (group in scenario.starts and group in goals):
        raise OptionError(
            f"scenario {scenario.name!r}",
            f"no start and goal for {group!r}",
            "a start and a goal for both arms ([groups.main] and [groups.slave]) or for "
            "the scenario's group ([robot] group)",
        )
    # one group (any robot) is planned at its own size's step rule, as plan_arm plans it
    joints = None if dual else scenario.scene.robot.group(group).size
    options = options_for(planner, mode, max_time_s, joints)
    out_dir = Path(out)
    _check_writable(out_dir)
    if painter is not None:  # the figure drawn once meanwhile, its curves filled in later
        panels = joint_angle_panels(scenario.scene.robot, ("main", "slave") if dual else (group,))
        mode_ = options.mode if dual else "single"
        painter.prepare(layout_of(panels, _title(scenario.name, mode_, planner, seed)))
    if dual:
        plan = plan_dual(scenario.scene, scenario.starts, goals, options, seed)
    else:
        fixed = scenario.full_configuration("start")
        start = scenario.starts[group]
        goal = goals[group] if group in scenario.goal_poses else scenario.endpoints(group)[1]
        plan = plan_group(scenario.scene, group, start, goal, fixed, options.main, seed)
    if plan.status in (DualStatus.INVALID_START, DualStatus.INVALID_GOAL):
        return EXIT_INPUT, f"bpfps: error: {scenario.name}: {plan.message}"
    title = _title(scenario.name, plan.mode, planner, seed)
    if painter is not None and plan.motion is not None:
        painter.submit(*joint_angle_curves(plan.motion), title)  # drawn meanwhile
    reached = {arm: np.array(g["configuration_rad"]) for arm, g in plan.goals.items()}
    if dual:
        ends = {**scenario.goals, **reached}
        straight_motion_ = straight_motion(scenario.scene, scenario.starts, ends, options)
    else:
        goal = reached.get(group, goal)
        straight_motion_ = straight_group_motion(scenario.scene, group, start, goal, fixed)
    straight = replay(straight_motion_)
    flange = _flange_lengths(scenario, plan)
    data = plan_to_dict(plan, scenario, planner, seed, straight, flange)
    written = _write_atomically(out_dir, data, plan.motion, title, painter)
    status = EXIT_SOLVED if plan.success else EXIT_NOT_FOUND
    return status, _summary(scenario, plan, planner, seed, straight, flange, written)


def _title(name: str, mode: str, planner: str, seed: int) -> str:
    return f"{name}: {mode}, {planner}, seed {seed}"


def _check_writable(out_dir: Path) -> None:
    parent = out_dir.resolve().parent
    while not parent.exists():
        parent = parent.parent
    probe = None
    try:
        probe = tempfile.mkdtemp(prefix=".bpfps-", dir=parent)
    except OSError as exc:
        reason = f"a folder that can be written ({exc.strerror})"
        raise OptionError("--out", str(out_dir), reason) from None
    finally:
        if probe:
            shutil.rmtree(probe, ignore_errors=True)


def _flange_lengths(scenario, plan) -> dict[str, float]:
    out: dict[str, float] = {}
    if plan.motion is None:
        return out
    fixed = scenario.full_configuration("start")
    if plan.mode == "single":
        for group in plan.trajectories:
            checker = scenario.scene.checker(group, fixed=fixed)
            out[group] = flange_path_length(checker, plan.waypoints(group))
        return out
    for arm in ("main", "slave"):
        checker = scenario.scene.checker(arm, fixed=fixed)
        out[arm] = flange_path_length(checker, plan.waypoints(arm))
    if "both" in plan.arms and out:
        out["both"] = out["main"] + out["slave"]
    return out


def _write_atomically(out_dir: Path, data: dict, motion, title: str, painter=None) -> list[Path]:
    """plan.json and (with a motion) joints.png in ``out_dir``, both or neither (SIGINT and
    SIGTERM wait until they are, a fraction of a second). The figure is ``painter``'s when
    it rendered it, else drawn here."""
    from bpfps.dualarm.figure import plot_joint_angles

    out_dir.parent.mkdir(parents=True, exist_ok=True)
    with signals_deferred():
        staging = Path(tempfile.mkdtemp(prefix=".bpfps-plan-", dir=out_dir.parent))
        try:
            names = [write_plan(staging / "plan.json", data).name]
            if motion is not None:
                png = painter.png() if painter is not None else None
                if png is not None:
                    write_atomically(staging / "joints.png", png)
                else:
                    plot_joint_angles(motion, staging / "joints.png", title)
                names.append("joints.png")
            return publish(staging, out_dir, names)
        finally:
            shutil.rmtree(staging, ignore_errors=True)


def _summary(scenario, plan, planner, seed, straight, flange, written) -> str:
    lines = [
        f"bpfps plan {scenario.name} ({plan.mode}, {planner}, seed {seed}): "
        f"{plan.status.value} -- {plan.message}",
        "",
        "| arm | status | waypoints | joint path rad | flange path m | planning ms |",
        "|---|---|---|---|---|---|",
    ]
    for name, result in plan.arms.items():
        r = getattr(result, "result", result)
        waypoints = r.path.shape[0]
        length = (
            r.path_length
            if name != "slave"
            else float(
                sum(
                    ((b[:-1] - a[:-1]) ** 2).sum() ** 0.5
                    for a, b in zip(r.path[:-1], r.path[1:], strict=True)
                )
            )
        )
        lines.append(
            f"| {name} | {r.status.value} | {waypoints} | {length:.2f} | "
            f"{flange.get(name, float('nan')):.2f} | {r.wall_time_s * 1e3:.1f} |"
        )
    lines.append("")
    for arm, goal in plan.goals.items():  # pose goals: which one was reached
        where = f" in {goal['relative_to']}" if goal["relative_to"] else ""
        lines.append(
            f"{arm} pose goal ({goal['frame']}{where}): solution {goal['rank']} of "
            f"{goal['candidates']} nearest the start, pose error "
            f"{max(abs(e) for e in goal['pose_error']):.1e} (m, rad)"
        )
    if plan.replay is not None:
        lines.append(f"motion {plan.duration_s:.2f} s; replay: {plan.replay.summary()}")
    what = "both arms" if plan.mode != "single" else "the group"
    lines.append(f"no planning ({what} straight at once): {straight.summary()}")
    t = plan.timings_s
    setup = f"set-up {t['setup'] * 1e3:.1f} ms, " if t.get("setup") else ""
    lines.append(
        f"time: {setup}planning {t['planning'] * 1e3:.1f} ms, parameterisation "
        f"{t['parameterization'] * 1e3:.1f} ms, validation {t['validation'] * 1e3:.1f} ms, "
        f"total {t['total'] * 1e3:.1f} ms"
    )
    lines.append("wrote " + ", ".join(str(p) for p in written))
    return "\n".join(lines)


def run_task(
    task_name: str, seed: int = 0, out: str | Path = "out/task", painter=None
) -> tuple[int, str]:
    """Plan a task file's steps, validate, write ``plan.json`` and ``joints.png``; return
    (exit status, summary): 0 solved, 3 a segment could not be planned (the summary names
    it and says why; ``plan.json`` holds the segments before it). ``painter`` as for
    :func:`run`.

    Raises:
        UnknownNameError, ModelFileError, OptionError: bad input.
    """
    from bpfps.dualarm.io import task_plan_to_dict
    from bpfps.dualarm.task import load_task, plan_task

    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        raise OptionError("seed", seed, "an int >= 0")
    task = load_task(task_name)
    out_dir = Path(out)
    _check_writable(out_dir)
    plan = plan_task(task, seed)
    motion = plan.motion if plan.segments else None
    title = f"{task.name}: seed {seed}"
    if painter is not None and motion is not None:
        painter.submit(*joint_angle_curves(motion), title)
    data = task_plan_to_dict(plan, seed)
    written = _write_atomically(out_dir, data, motion, title, painter)
    lines = [
        f"bpfps task {task.name} ({task.scenario.name}, seed {seed}): "
        f"{'solved' if plan.solved else 'failed'} -- {plan.message}",
        "",
        "| # | segment | kind | group | starts s | lasts s | planned ms | smallest clearance mm |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for k, segment in enumerate(plan.segments):
        lines.append(
            f"| {k} | {segment.name} | {segment.kind} | {segment.group} | {segment.t0:.2f} | "
            f"{segment.duration:.2f} | {1e3 * segment.figures.get('seconds', 0.0):.1f} | "
            f"{1e3 * segment.replay.min_clearance_m:.1f} |"
        )
    lines.append("")
    for event in plan.events:
        lines.append(f"{event.time_s:7.2f} s  {event.kind} {event.object} ({event.arm})")
    carries = [s.figures for s in plan.segments if s.kind == "carry"]
    for figures in carries:
        lines.append(
            f"two-handed carry: relative pose within {1e3 * figures['relative_error_bound_m']:.2f}"
            f" mm and {figures['relative_error_bound_rad']:.1e} rad (proven)"
        )
    lines.append(f"time: total {plan.timings_s['total'] * 1e3:.1f} ms")
    lines.append("wrote " + ", ".join(str(p) for p in written))
    return (EXIT_SOLVED if plan.solved else EXIT_NOT_FOUND), "\n".join(lines)
