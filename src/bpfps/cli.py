"""The ``bpfps`` command line: ``urdf``, ``demo``, ``scenarios``, ``bench ...``."""

from __future__ import annotations

import argparse
import sys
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

    print(run_demo(args.scenario))
    return 0


def _cmd_bench_checks(args: argparse.Namespace) -> int:
    from bpfps.benchmarks.checks import main

    print(main(seed=args.seed, samples=args.samples, repeat=args.repeat))
    return 0


def build_parser() -> argparse.ArgumentParser:
    """The argument parser (exposed for tests and documentation)."""
    parser = argparse.ArgumentParser(
        prog="bpfps", description="Dual-manipulator path planning with BPFPS-RRT."
    )
    sub = parser.add_subparsers(dest="command", required=True)

    p = sub.add_parser("urdf", help="write the generated URDF/SRDF files")
    p.add_argument("--out", default="urdf", help="output folder (default: urdf)")
    p.set_defaults(func=_cmd_urdf)

    p = sub.add_parser("scenarios", help="list the shipped scenarios")
    p.set_defaults(func=_cmd_scenarios)

    p = sub.add_parser("demo", help="build the paper's scene, check it and plan it")
    p.add_argument("--scenario", default="paper-table5", help="scenario name or .toml path")
    p.set_defaults(func=_cmd_demo)

    bench = sub.add_parser("bench", help="benchmarks (print figures)")
    bsub = bench.add_subparsers(dest="bench", required=True)
    p = bsub.add_parser("checks", help="µs per validity/clearance query and segment check")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--samples", type=int, default=40, help="segments per row (default 40)")
    p.add_argument("--repeat", type=int, default=15, help="timing batches (default 15)")
    p.set_defaults(func=_cmd_bench_checks)
    return parser


def main(argv: list[str] | None = None) -> int:
    """Entry point of the ``bpfps`` command; returns the exit status."""
    args = build_parser().parse_args(argv)
    try:
        return int(args.func(args))
    except BpfpsError as exc:
        print(f"bpfps: error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
