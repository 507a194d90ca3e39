"""What a cold compile of the kernel spends, entry point by entry point:
``python scripts/compile_times.py``.

Copies ``src/`` (without numba's caches) to a temporary folder and, in a child process that
imports the package from there, makes the PUMA's first checker with each of the kernel
back-end's warm-up calls timed on its own (their order: each call compiles what the ones
before it left). Prints seconds per call; takes about 11 minutes on 2 cores.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

CHILD = r"""
import math, time
import numpy as np
import bpfps.collision.backends as B
from bpfps.scenario import load_scenario

def timed_warm_up(self):
    q = np.zeros(self.model.nq)
    b = q + 0.5
    path = np.stack([q, b])
    calls = {
        "state check (is_free_at)": lambda: self.is_collision_free(q),
        "clearances": lambda: self.clearances(q),
        "motion_from (certify, advance, extend)": lambda: self.certify(q, b, 1e-4, 4, 2),
        "batch_min_clearance": lambda: self.min_clearance_batch(path),
        "batch_frames": lambda: B.kernel.batch_frames(self.jt, path, 0, np.eye(3), np.zeros(3)),
        "shorten (kernel_shorten)": lambda: self.shorten(
            np.stack([q, b, q, b]), np.full((2, 4), 0.5), 1, 1, np.full((2, 6), 0.5),
            1e-4, 4, 0.2, math.inf,
        ),
        "grow (kernel_grow)": lambda: B.kernel_grow.warm_up(self.geo, self.model.nq),
    }
    for name, call in calls.items():
        t = time.perf_counter()
        call()
        print(f"{name}: {time.perf_counter() - t:.1f} s", flush=True)

B.KernelBackend._warm_up = timed_warm_up
scenario = load_scenario("paper-table5")
start, goal, fixed = scenario.endpoints(scenario.group, None)
t = time.perf_counter()
scenario.scene.checker(scenario.group, fixed=fixed)
print(f"first checker in all: {time.perf_counter() - t:.1f} s", flush=True)
"""


def main() -> None:
    src = Path(__file__).resolve().parents[1] / "src"
    with tempfile.TemporaryDirectory(prefix="bpfps-cold-") as tmp:
        copy = Path(tmp) / "src"
        shutil.copytree(src, copy, ignore=shutil.ignore_patterns("__pycache__", "*.nb[ic]"))
        env = {**os.environ, "PYTHONPATH": str(copy), "NUMBA_CACHE_DIR": str(Path(tmp) / "nb")}
        subprocess.run([sys.executable, "-c", CHILD], env=env, check=True, cwd=tmp)


if __name__ == "__main__":
    main()
