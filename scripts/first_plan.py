"""The first plan of a fresh process against a warm one: ``python scripts/first_plan.py
[--runs 3] [--scenarios paper-table5,panda-spheres-bin,...]``.

Each run is a new Python process that imports the toolkit, loads the scenario and plans its
first problem seven times (seed 0, the defaults), in one of two ways, alternating run by
run: ``plan`` calls ``plan_arm`` straight away (its first call makes the scene's checker,
which loads the compiled code from numba's cache), ``checker`` makes the checker first and
then plans. Printed per scenario and way: the imports, the checker (``checker`` only), the
first plan and the median of the six after it (ms), and their ratio.
"""

from __future__ import annotations

import argparse
import subprocess
import sys

import numpy as np

SCENARIOS = "paper-table5,panda-spheres-bin,panda-spheres-shelf,baxter-spheres-bookshelf"

CHILD = (
    "import sys, time\n"
    "t0 = time.perf_counter()\n"
    "from bpfps.jointspace import default_options, plan_arm\n"
    "from bpfps.scenario import load_scenario\n"
    "t1 = time.perf_counter()\n"
    "sc = load_scenario(sys.argv[1]); group = sc.group\n"
    "a, b, fixed = sc.endpoints(group, 0 if sc.problems else None)\n"
    "t2 = time.perf_counter()\n"
    "if sys.argv[2] == 'checker':\n"
    "    sc.scene.checker(group, fixed=fixed)\n"
    "t3 = time.perf_counter()\n"
    "options = default_options(joints=a.size)\n"
    "walls = []\n"
    "for _ in range(7):\n"
    "    t = time.perf_counter()\n"
    "    plan_arm(sc.scene, group, a, b, options, 0, fixed)\n"
    "    walls.append(time.perf_counter() - t)\n"
    "rest = sorted(walls[1:])\n"
    "print(t1 - t0, t3 - t2, walls[0], 0.5 * (rest[2] + rest[3]))\n"
)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=3)
    ap.add_argument("--scenarios", default=SCENARIOS)
    args = ap.parse_args()
    print("| scenario | way | imports s | checker ms | first plan ms | warm plan ms | first/warm |")
    print("|---|---|---|---|---|---|---|")
    for name in args.scenarios.split(","):
        rows: dict[str, list[list[float]]] = {"plan": [], "checker": []}
        for _ in range(args.runs):
            for way in rows:
                out = subprocess.run(
                    [sys.executable, "-c", CHILD, name, way],
                    capture_output=True,
                    text=True,
                    check=True,
                )
                rows[way].append([float(x) for x in out.stdout.split()[-4:]])
        for way, values in rows.items():
            imports, checker, first, warm = np.median(np.array(values), axis=0)
            checker_ms = f"{checker * 1e3:.0f}" if way == "checker" else "-"
            print(
                f"| {name} | {way} | {imports:.2f} | {checker_ms} | {first * 1e3:.1f} | "
                f"{warm * 1e3:.2f} | {first / warm:.1f}× |"
            )


if __name__ == "__main__":
    main()
