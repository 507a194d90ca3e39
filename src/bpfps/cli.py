"""The ``bpfps`` command line: ``urdf``, ``demo``, ``plan``, ``replay``, ``scenarios``,
``robot``, ``bench ...``."""

from __future__ import annotations

import argparse
import atexit
import os
import signal
import sys
import threading
from pathlib import Path

from bpfps.errors import BpfpsError


def _cmd_urdf(args: argparse.Namespace) -> int:
    from bpfps.urdf.generate import write_model_files

    for path in write_model_files(Path(args.out)):
        print(path)
    return 0


def _cmd_scenarios(args: argparse.Namespace) -> int:
    from bpfps.scenario import load_scenario, shipped_scenarios

    for name in shipped_scenarios():
        print(f"{name}: {load_scenario(name).description}")
    return 0


def _cmd_demo(args: argparse.Namespace) -> int:
    from bpfps.demo import run_demo

    status, text = run_demo(args.scenario, seed=args.seed, out=args.out)
    print(text, file=sys.stdout if status == 0 else sys.stderr)
    return status


def _cmd_replay(args: argparse.Namespace) -> int:
    from bpfps import viz
    from bpfps.dualarm.io import load_plan

    data, scenario, motion = load_plan(args.plan)
    drawing = viz.plan_drawing(data, scenario, motion, fps=args.fps, trees=not args.no_trees)
    if args.live:
        from bpfps.viz.live import LiveServer, show

        with LiveServer() as server:
            show(server, drawing, visuals=not args.no_visuals)
            print(f"meshcat serves the replay at {server.web_url} (127.0.0.1 only)", flush=True)
            print("Ctrl-C stops it" if args.seconds is None else f"for {args.seconds} s")
            server.wait(args.seconds)
        return 0
    out = Path(args.out) if args.out else Path(args.plan).with_name("replay.html")
    recording = viz.export_html(drawing, out, visuals=not args.no_visuals)
    print(
        f"wrote {recording.path}: {recording.bytes / 1e6:.2f} MB, {recording.frames} frames, "
        f"{recording.duration_s:.2f} s; open it in a browser (it plays offline)"
    )
    return 0


def _painter(args: argparse.Namespace):
    """The figure's child process, started before the planners are imported (only as the
    process's own command: ``main()`` called from Python draws in its own process)."""
    if not getattr(args, "entry_point", False):
        return None
    from bpfps.figures import Painter

    return Painter.start()


def _cmd_plan(args: argparse.Namespace) -> int:
    painter = _painter(args)
    try:
        from bpfps.dualarm.command import run

        status, text = run(
            args.scenario, args.planner, args.mode, args.seed, args.out, args.time, painter
        )
    finally:
        if painter is not None:
            painter.close()
    print(text, file=sys.stdout if status == 0 else sys.stderr)
    return status


def _cmd_task(args: argparse.Namespace) -> int:
    painter = _painter(args)
    try:
        from bpfps.dualarm.command import run_task

        status, text = run_task(args.task, args.seed, args.out, painter)
    finally:
        if painter is not None:
            painter.close()
    print(text, file=sys.stdout if status == 0 else sys.stderr)
    return status


def _cmd_export(args: argparse.Namespace) -> int:
    from bpfps.dualarm.export import export_plan

    written = export_plan(args.plan, args.format, args.out or Path(args.plan).parent, args.rate)
    print(f"wrote {written}")
    return 0


def _cmd_ik(args: argparse.Namespace) -> int:
    import numpy as np
    import pinocchio as pin

    from bpfps.ik import PoseTarget, solve_ik
    from bpfps.scenario import load_scenario

    scenario = load_scenario(args.scenario)
    group = args.group or scenario.group
    robot = scenario.robot
    frame = args.frame or dict(robot.tip_frames(group)).popitem()[1]
    rotation = None
    if args.rpy is not None:
        rotation = pin.rpy.rpyToMatrix(*np.radians(args.rpy))
    target = PoseTarget(
        frame, args.position, rotation, free_axis=args.free_axis, relative_to=args.relative_to
    )
    fixed = scenario.full_configuration("start")
    start = scenario.starts.get(group)
    goals = solve_ik(
        scenario.scene, group, target, start=start, fixed=fixed, seeds=args.seeds, rng=args.seed
    )
    what = f"bpfps ik {scenario.name} {group} {frame}"
    if not goals:
        print(f"{what}: no solution -- {goals.reason}: {goals.detail}", file=sys.stderr)
        return 3
    print(f"{what}: {len(goals)} solutions from {goals.seeds} candidates, nearest the start first")
    g = robot.group(group)
    names = g.joints
    metres = g.metres
    print("| # | " + " | ".join(names) + " | pose error |")
    print("|---" * (len(names) + 2) + "|")
    for k, (q, err) in enumerate(zip(goals.configurations, goals.errors, strict=True)):
        cells = " | ".join(f"{v:.2f}" for v in np.where(metres, q, np.degrees(q)))
        print(f"| {k} | {cells} | {np.abs(err).max():.1e} |")
    unit = "degrees, a prismatic joint in metres" if metres.any() else "degrees"
    print(f"({unit}; pose error: the largest of m and rad)")
    return 0


def _cmd_robot(args: argparse.Namespace) -> int:
    from bpfps.robotcheck import check_robot, load

    options = {"convex": args.convex, "capsules": args.capsules}
    if args.spheres is not None:
        options["spheres"] = args.spheres
    if args.package_dir:
        options["package_dirs"] = args.package_dir
    if args.plan_prismatic:
        options["plan_prismatic"] = tuple(args.plan_prismatic)
    robot = load(args.robot, args.srdf, **options)
    report = check_robot(robot, args.group, args.plans, args.seed)
    print(report.text)
    return 0 if report.ok else 3


def _cmd_bench_checks(args: argparse.Namespace) -> int:
    from bpfps.benchmarks.checks import main

    print(main(seed=args.seed, samples=args.samples, repeat=args.repeat))
    return 0


def _cmd_bench_setup(args: argparse.Namespace) -> int:
    from bpfps.benchmarks.setup import SCENARIOS, main

    scenarios = tuple(args.scenarios.split(",")) if args.scenarios else SCENARIOS
    print(main(scenarios, seed=args.seed))
    return 0


def _cmd_bench_table(args: argparse.Namespace) -> int:
    from bpfps.experiments import run_table

    if args.bench == "arm":
        from bpfps.experiments.arm import arm_spec

        spec = arm_spec(step_rad=args.step, connect_rad=args.connect, scenario=args.scenario)
    else:
        spec = args.bench
    out = None if args.no_files else Path(args.out)
    run_table(
        spec,
        runs=args.runs,
        seed=args.seed,
        out_dir=out,
        progress=False if args.quiet else None,
        plots=not args.no_plots,
    )
    return 0


def _cmd_bench_study(args: argparse.Namespace) -> int:
    from bpfps.experiments import studies

    study = {
        "pa-sweep": studies.sweep_goal_probability,
        "completeness": studies.compare_completeness,
        "shortening": studies.compare_shortening,
        "repulsion-sweep": studies.sweep_repulsion,
        "defaults": studies.sweep_joint_defaults,
    }[args.bench]
    study(runs=args.runs, seed=args.seed, progress=False if args.quiet else None)
    return 0


def _cmd_bench_compare(args: argparse.Namespace) -> int:
    from bpfps.benchmarks.compare import main

    print(
        main(
            runs=args.runs,
            seed=args.seed,
            out=None if args.no_files else args.out,
            scenarios=args.scenarios,
            groups=args.groups,
            planners=args.planners,
            time_s=args.time,
            rrtstar_time_s=args.rrtstar_time,
        )
    )
    return 0


def _cmd_bench_carry(args: argparse.Namespace) -> int:
    from bpfps.benchmarks.carry import main

    print(main(task=args.task, runs=args.runs, seed=args.seed, time_s=args.time))
    return 0


def _cmd_bench_table6(args: argparse.Namespace) -> int:
    from bpfps.experiments.table6 import format_table6, run_table6

    out = None if args.no_files else Path(args.out)
    for scenario in args.scenario.split(","):
        result = run_table6(scenario, args.config, args.runs, args.seed, out_dir=out)
        print(format_table6(result))
    return 0


def _cmd_bench_workspace(args: argparse.Namespace) -> int:
    from bpfps.experiments.workspace import overlap, write_workspace

    result = overlap(samples=args.samples, seed=args.seed)
    if not args.no_files:
        write_workspace(result, Path(args.out))
    print(result.summary())
    return 0


def _positive(value: str) -> float:
    try:
        number = float(value)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number > 0, got {value!r}") from None
    if not (number > 0 and number < float("inf")):
        raise argparse.ArgumentTypeError(f"expected a number > 0, got {value!r}")
    return number


def _finite(value: str) -> float:
    try:
        number = float(value)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a finite number, got {value!r}") from None
    if not abs(number) < float("inf"):
        raise argparse.ArgumentTypeError(f"expected a finite number, got {value!r}")
    return number


def _cmd_bench_sweep(args: argparse.Namespace) -> int:
    from bpfps.experiments.sweep import load_grid, run_sweep, summary_table

    grid = load_grid(args.grid)
    records, ran = run_sweep(grid, args.out, args.workers, args.scheduler)
    print(summary_table(grid, records))
    print(f"{ran} plans run now, {len(records) - ran} resumed from {args.out}/{grid.name}")
    return 0


def _workers(value: str) -> int:
    try:
        workers = int(value)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected an integer >= 0, got {value!r}") from None
    if workers < 0:
        raise argparse.ArgumentTypeError(f"expected an integer >= 0, got {workers}")
    return workers


def _runs(value: str) -> int:
    try:
        runs = int(value)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected an integer >= 1, got {value!r}") from None
    if runs < 1:
        raise argparse.ArgumentTypeError(f"expected an integer >= 1, got {runs}")
    return runs


def _seed_arg(value: str) -> int:
    try:
        seed = int(value)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected an integer >= 0, got {value!r}") from None
    if seed < 0:
        raise argparse.ArgumentTypeError(f"expected an integer >= 0, got {seed}")
    return seed


class _Parser(argparse.ArgumentParser):
    """One line for a bad command line (argparse prints the usage first otherwise)."""

    def error(self, message: str):
        self.exit(2, f"{self.prog}: error: {message} (see {self.prog} --help)\n")


def build_parser() -> argparse.ArgumentParser:
    """The argument parser (exposed for tests and documentation)."""
    parser = _Parser(prog="bpfps", description="Dual-manipulator path planning with BPFPS-RRT.")
    sub = parser.add_subparsers(dest="command", required=True)

    p = sub.add_parser("urdf", help="write the generated URDF/SRDF files")
    p.add_argument("--out", default="urdf", help="output folder (default: urdf)")
    p.set_defaults(func=_cmd_urdf)

    p = sub.add_parser("scenarios", help="list the shipped scenarios")
    p.set_defaults(func=_cmd_scenarios)

    p = sub.add_parser("demo", help="plan both arms of the paper's scene, validate, record")
    p.add_argument("--scenario", default="paper-table5", help="scenario name or .toml path")
    p.add_argument("--seed", type=_seed_arg, default=0, help="planner seed (0)")
    p.add_argument("--out", default="out/demo", help="output folder (out/demo)")
    p.set_defaults(func=_cmd_demo)

    p = sub.add_parser("replay", help="replay a saved plan.json: HTML recording or live")
    p.add_argument("plan", help="a plan.json written by bpfps plan, task or demo")
    p.add_argument("--out", default=None, help="HTML file (default: replay.html beside it)")
    p.add_argument("--live", action="store_true", help="serve it on meshcat (127.0.0.1)")
    p.add_argument("--seconds", type=_positive, default=None, help="--live: serve this long")
    p.add_argument("--fps", type=_positive, default=30.0, help="animation samples per s (30)")
    p.add_argument("--no-trees", action="store_true", help="leave the search trees out")
    p.add_argument("--no-visuals", action="store_true", help="hide visual meshes at first")
    p.set_defaults(func=_cmd_replay)

    p = sub.add_parser(
        "export", help="a plan.json as ROS 2 JointTrajectory messages (a bag or YAML), one per arm"
    )
    p.add_argument("plan", help="a plan.json written by bpfps plan")
    p.add_argument("--format", choices=("ros2-bag", "yaml"), required=True, help="what to write")
    p.add_argument("--out", default=None, help="folder to write in (the plan's)")
    p.add_argument("--rate", type=_finite, default=None, help="samples a second (the plan's)")
    p.set_defaults(func=_cmd_export)

    p = sub.add_parser("ik", help="joint configurations that put a frame at a pose, and why not")
    p.add_argument("scenario", help="shipped scenario name or .toml path")
    p.add_argument("--group", default=None, help="joint group (the scenario's)")
    p.add_argument("--frame", default=None, help="frame to place (the group's tip)")
    p.add_argument(
        "--position", type=_finite, nargs=3, required=True, metavar=("X", "Y", "Z"), help="m"
    )
    p.add_argument(
        "--rpy",
        type=_finite,
        nargs=3,
        default=None,
        metavar=("R", "P", "Y"),
        help="orientation, roll-pitch-yaw in degrees (default: any)",
    )
    p.add_argument("--free-axis", choices=("x", "y", "z"), default=None, help="free spin axis")
    p.add_argument(
        "--relative-to",
        default=None,
        metavar="FRAME",
        help="the pose is in this frame of another group, where the scenario's start puts it",
    )
    p.add_argument("--seeds", type=_runs, default=32, help="seeds of the numeric solver (32)")
    p.add_argument("--seed", type=_seed_arg, default=0, help="seed of the seeds (0)")
    p.set_defaults(func=_cmd_ik)

    p = sub.add_parser("plan", help="plan both arms of a scenario, validate, write plan.json")
    p.add_argument("scenario", help="shipped scenario name or .toml path")
    p.add_argument(
        "--planner",
        default="BPFPS-RRT",
        help="BPFPS-RRT (default), RRT-Connect, GBI-RRT, G-RRT or VT-RRT",
    )
    p.add_argument("--mode", default="prioritised", choices=("prioritised", "composite"))
    p.add_argument("--seed", type=_seed_arg, default=0, help="planner seed (0)")
    p.add_argument("--out", default="out/plan", help="folder for plan.json, joints.png")
    p.add_argument("--time", type=_positive, default=5.0, help="planning cap per arm, s (5)")
    p.set_defaults(func=_cmd_plan)

    p = sub.add_parser(
        "task", help="plan a task (pick, carry, handover, place), validate, write plan.json"
    )
    p.add_argument("task", help="shipped task name (puma-handover, ...) or .toml path")
    p.add_argument("--seed", type=_seed_arg, default=0, help="planner seed (0)")
    p.add_argument("--out", default="out/task", help="folder for plan.json, joints.png")
    p.set_defaults(func=_cmd_task)

    p = sub.add_parser("robot", help="what loads of a robot, what is checked, and test plans")
    p.add_argument("robot", help="an example-robot-data name (panda, so100, ...) or a URDF path")
    p.add_argument("--srdf", default=None, help="its SRDF (with a URDF path)")
    p.add_argument("--package-dir", action="append", help="where package:// URIs resolve")
    p.add_argument("--group", default=None, help="group to plan (default: the arm-sized one)")
    p.add_argument("--convex", action="store_true", help="mesh bodies as convex hulls")
    p.add_argument("--capsules", action="store_true", help="every body in a capsule (kernel)")
    p.add_argument(
        "--spheres",
        type=int,
        default=None,
        help="every body in about N spheres that contain it (kernel; 1..64)",
    )
    p.add_argument(
        "--plan-prismatic",
        action="append",
        metavar="JOINT",
        help="plan this prismatic joint (metres) instead of locking it (repeatable)",
    )
    p.add_argument("--plans", type=int, default=3, help="test plans (3)")
    p.add_argument("--seed", type=_seed_arg, default=0, help="seed of the states and plans (0)")
    p.set_defaults(func=_cmd_robot)

    bench = sub.add_parser("bench", help="benchmarks (print figures)")
    bsub = bench.add_subparsers(dest="bench", required=True)
    p = bsub.add_parser("checks", help="µs per validity/clearance query and segment check")
    p.add_argument("--seed", type=_seed_arg, default=0)
    p.add_argument("--samples", type=_runs, default=40, help="segments per row (default 40)")
    p.add_argument("--repeat", type=_runs, default=15, help="timing batches (default 15)")
    p.set_defaults(func=_cmd_bench_checks)
    p = bsub.add_parser(
        "setup", help="a scene's set-up (first, new), state checks and certified queries"
    )
    p.add_argument("--scenarios", default=None, help="comma-separated (default: four)")
    p.add_argument("--seed", type=_seed_arg, default=0)
    p.set_defaults(func=_cmd_bench_setup)
    for name, text in (
        ("table3", "E1, paper Table 3: point space, five spheres (Figures 7-8)"),
        ("table4", "E2, paper Table 4: the ablation, four spheres (Figure 9)"),
        ("arm", "every planner on the paper's main-arm problem, in joint space"),
    ):
        p = bsub.add_parser(name, help=text)
        p.add_argument("--runs", type=_runs, default=20, help="seeded runs per planner (20)")
        p.add_argument("--seed", type=_seed_arg, default=0, help="seed of the first run (0)")
        p.add_argument("--out", default=f"results/{name}", help="folder for JSON/CSV/PNG")
        p.add_argument("--no-files", action="store_true", help="print the tables only")
        p.add_argument("--no-plots", action="store_true", help="skip the PNG figures")
        p.add_argument("--quiet", action="store_true", help="no progress on stderr")
        if name == "arm":
            p.add_argument("--step", type=_positive, default=0.1, help="step δ, rad (0.1)")
            p.add_argument(
                "--connect", type=_positive, default=3.0, help="joining distance, rad (3.0)"
            )
            p.add_argument(
                "--scenario",
                default="paper-table5",
                help="scenario with a main-arm start and goal (paper-table5)",
            )
        p.set_defaults(func=_cmd_bench_table)
    p = bsub.add_parser(
        "compare", help="our planners beside OMPL (and pyroboplan) on every shipped scenario"
    )
    p.add_argument("--runs", type=_runs, default=20, help="seeded runs per planner (20)")
    p.add_argument("--seed", type=_seed_arg, default=0, help="seed of the first run (0)")
    p.add_argument("--out", default="results/compare", help="folder for JSON, markdown, logs")
    p.add_argument("--no-files", action="store_true", help="print the table only")
    p.add_argument("--scenarios", default=None, help="comma-separated scenario names (all)")
    p.add_argument("--groups", default="main,both", help="groups to plan (main,both)")
    p.add_argument("--planners", default=None, help="comma-separated planner names (all)")
    p.add_argument("--time", type=_positive, default=5.0, help="time cap per run, s (5)")
    p.add_argument("--rrtstar-time", type=_positive, default=1.0, help="RRT* budget, s (1)")
    p.set_defaults(func=_cmd_bench_compare)
    p = bsub.add_parser(
        "carry", help="a two-handed carry: our closed chain beside OMPL's ProjectedStateSpace"
    )
    p.add_argument("--task", default="puma-box-carry", help="a task with a two-handed carry")
    p.add_argument("--runs", type=_runs, default=10, help="seeded runs (10)")
    p.add_argument("--seed", type=_seed_arg, default=0, help="seed of the first run (0)")
    p.add_argument("--time", type=_positive, default=10.0, help="OMPL's cap per run, s (10)")
    p.set_defaults(func=_cmd_bench_carry)
    p = bsub.add_parser("table6", help="E3, paper Table 6: both arms, prioritised, every planner")
    p.add_argument("--runs", type=_runs, default=20, help="seeded runs per planner (20)")
    p.add_argument("--seed", type=_seed_arg, default=0, help="seed of the first run (0)")
    p.add_argument(
        "--scenario",
        default="paper-table5",
        help="dual-arm scenario(s), comma-separated (paper-table5)",
    )
    p.add_argument(
        "--config",
        default="paper",
        choices=("paper", "default"),
        help="the paper's step δ = 0.1 rad, or the toolkit's defaults (paper)",
    )
    p.add_argument("--out", default="results/table6", help="folder for JSON/markdown/PNG")
    p.add_argument("--no-files", action="store_true", help="print the table only")
    p.set_defaults(func=_cmd_bench_table6)
    p = bsub.add_parser("workspace", help="overlapping workspace of the two flanges (§3.2)")
    p.add_argument("--samples", type=_runs, default=200_000, help="Monte Carlo samples per arm")
    p.add_argument("--seed", type=_seed_arg, default=0)
    p.add_argument("--out", default="results/workspace", help="folder for JSON/PNG")
    p.add_argument("--no-files", action="store_true", help="print the figures only")
    p.set_defaults(func=_cmd_bench_workspace)
    p = bsub.add_parser("sweep", help="a grid of planners and options from a TOML file (Dask)")
    p.add_argument("grid", help="grid file (see bpfps.experiments.sweep)")
    p.add_argument(
        "--out", default="results/sweeps", help="folder for results.jsonl/.csv, summary.md"
    )
    p.add_argument(
        "--local-cluster",
        "--workers",
        dest="workers",
        type=_workers,
        default=0,
        metavar="N",
        help="run on a local Dask cluster of N processes (0, the default: serially here)",
    )
    p.add_argument("--scheduler", default=None, help="address of an existing Dask scheduler")
    p.set_defaults(func=_cmd_bench_sweep)
    for name, text in (
        ("pa-sweep", "BPFPS-RRT's goal probability Pa on E2"),
        ("completeness", "the completeness rules on the cup trap and E2"),
        ("shortening", "greedy rules and random shortcutting on E2"),
        ("repulsion-sweep", "BPFPS-RRT's obstacle repulsion on the main arm (joint space)"),
        ("defaults", "the sweep behind the joint-space defaults (every kind of scene)"),
    ):
        p = bsub.add_parser(name, help=text)
        p.add_argument("--runs", type=_runs, default=100, help="seeded runs per setting (100)")
        p.add_argument("--seed", type=_seed_arg, default=0)
        p.add_argument("--quiet", action="store_true", help="no progress on stderr")
        p.set_defaults(func=_cmd_bench_study)
    return parser


class Terminated(BaseException):
    """SIGTERM, raised in the main thread so that every ``finally`` and ``with`` block
    runs (staged files removed, child servers stopped) before the command exits 143."""


#: How soon a SIGTERM that arrived inside LLVM's callbacks is taken again, s.
SIGTERM_RETRY_S = 0.02


def _on_sigterm(signum: int, frame: object) -> None:
    """Raise :class:`Terminated`, except inside llvmlite's Python code: numba loading or
    compiling a kernel, where LLVM calls back into Python through ctypes (its object
    cache). An exception raised in such a callback is dropped ("Exception ignored on
    calling ctypes callback function") and LLVM goes on with what the callback left: a
    segfault, not exit 143. There the signal is raised again in a moment, once out."""
    if _in_llvm_callback(frame):
        timer = threading.Timer(SIGTERM_RETRY_S, signal.raise_signal, (signal.SIGTERM,))
        timer.daemon = True
        timer.start()
        return
    raise Terminated()


def _in_llvm_callback(frame) -> bool:
    """True when a frame of the stack from ``frame`` up runs llvmlite's code."""
    llvmlite = sys.modules.get("llvmlite")
    if llvmlite is None or not getattr(llvmlite, "__file__", None):
        return False
    folder = os.path.dirname(llvmlite.__file__) + os.sep
    while frame is not None:
        if frame.f_code.co_filename.startswith(folder):
            return True
        frame = frame.f_back
    return False


def main(argv: list[str] | None = None) -> int:
    """Entry point of the ``bpfps`` command; returns the exit status."""
    try:
        args = build_parser().parse_args(argv)
    except SystemExit as exc:  # --help, or a bad command line (its one line is printed)
        return int(exc.code or 0)
    args.entry_point = argv is None  # the process's own command (a child may draw)
    previous = None
    if threading.current_thread() is threading.main_thread():
        previous = signal.signal(signal.SIGTERM, _on_sigterm)
    try:
        return _run(args)
    finally:
        if previous is not None:
            # the command's work is done and its files are whole: as the process's entry
            # point, a SIGTERM during the interpreter's shutdown is ignored (it would end
            # the process as killed, -15); called from Python, the old handler comes back
            signal.signal(signal.SIGTERM, signal.SIG_IGN if argv is None else previous)


def _run(args: argparse.Namespace) -> int:
    try:
        return int(args.func(args))
    except BpfpsError as exc:
        print(f"bpfps: error: {exc}", file=sys.stderr)
        return 2
    except BrokenPipeError:  # output piped into `head` and the like
        sys.stderr.close()
        return 0
    except KeyboardInterrupt:
        print("bpfps: interrupted (SIGINT); nothing partial was left", file=sys.stderr)
        return 130
    except Terminated:
        print("bpfps: terminated (SIGTERM); nothing partial was left", file=sys.stderr)
        return 143
    except OSError as exc:  # a file or folder that cannot be read or written
        where = f" {exc.filename}" if exc.filename else ""
        print(f"bpfps: error:{where}: {exc.strerror or exc}", file=sys.stderr)
        return 2
    except Exception as exc:  # a bug: one line, the traceback on request
        if os.environ.get("BPFPS_DEBUG"):
            raise
        print(
            f"bpfps: internal error: {type(exc).__name__}: {exc} "
            "(set BPFPS_DEBUG=1 for the traceback, and please report it)",
            file=sys.stderr,
        )
        return 1


def entry() -> None:
    """The ``bpfps`` console command: :func:`main`, then the process ends at once.

    When :func:`main` returns, the command's files are whole and closed. What is left is
    the interpreter's own teardown, which frees numba's, LLVM's and Pinocchio's objects one
    by one: about 0.25 s after a plan, longer than the plan. It is skipped; the rest of
    what an exit does is not. The exit handlers registered with :mod:`atexit` run, and the
    output is flushed. While a thread that is not a daemon still runs, the process exits
    the usual way, which waits for it.
    """
    status = main()
    others = [t for t in threading.enumerate() if t is not threading.main_thread()]
    if any(t.is_alive() and not t.daemon for t in others):
        sys.exit(status)
    atexit._run_exitfuncs()
    for stream in (sys.stdout, sys.stderr):
        try:
            stream.flush()
        except (OSError, ValueError):  # a closed stream, or a pipe whose reader left
            pass
    os._exit(status)


if __name__ == "__main__":  # pragma: no cover
    entry()
