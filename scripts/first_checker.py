"""A robot's first checker in a fresh process, with the set-up store (bpfps.store) off and
warm: ``python scripts/first_checker.py [--runs 3] [--scenarios panda-shelf,...]``.

Each run is a new Python process that loads the scenario, builds the checker of its group
and checks one state; the time printed is the checker's (ms), not the imports'. The store
is warmed once first in a folder of its own (the user's is left alone), and the two modes
alternate run by run.
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile

SCENARIOS = "panda-shelf,ur5-crates,baxter-shelf,panda-spheres-bin,baxter-spheres-bookshelf"

CHILD = (
    "import sys, time\n"
    "from bpfps.scenario import load_scenario\n"
    "sc = load_scenario(sys.argv[1])\n"
    "start, goal, fixed = sc.endpoints(sc.group, 0 if sc.problems else None)\n"
    "t0 = time.perf_counter()\n"
    "sc.scene.checker(sc.group, fixed=fixed).is_valid(start)\n"
    "print(round((time.perf_counter() - t0) * 1e3))\n"
)


def _run(name: str, store: str) -> int:
    env = {**os.environ, "BPFPS_CACHE_DIR": store}
    out = subprocess.run(
        [sys.executable, "-c", CHILD, name], capture_output=True, text=True, env=env, check=True
    )
    return int(out.stdout.split()[-1])


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=3)
    ap.add_argument("--scenarios", default=SCENARIOS)
    args = ap.parse_args()
    print("| scenario | store off, ms | store warm, ms |")
    print("|---|---|---|")
    with tempfile.TemporaryDirectory(prefix="bpfps-store-") as store:
        for name in args.scenarios.split(","):
            _run(name, store)  # warms the store
            off, warm = [], []
            for _ in range(args.runs):
                off.append(_run(name, "off"))
                warm.append(_run(name, store))
            print(f"| {name} | {', '.join(map(str, off))} | {', '.join(map(str, warm))} |")


if __name__ == "__main__":
    main()
