"""Same seed, same result bit for bit -- across processes and across ``PYTHONHASHSEED``
values (no hidden state: no global random generator, no cache or set order that changes
what a planner does). Floats travel as JSON, whose ``repr`` round-trips every bit."""

from __future__ import annotations

import json
import os
import subprocess
import sys

SCRIPT = """
import json, sys
import numpy as np
from bpfps.dualarm import plan_dual
from bpfps.jointspace import plan_arm
from bpfps.scenario import load_scenario

s = load_scenario("shelf")
start, goal, fixed = s.endpoints("main")
arm = plan_arm(s.scene, "main", start, goal, rng=int(sys.argv[1]), fixed=fixed)
t = load_scenario("paper-table5")
dual = plan_dual(t.scene, t.starts, t.goals, rng=int(sys.argv[1]))
print(json.dumps({
    "arm": arm.result.path.tolist(),
    "queries": arm.result.collision_queries,
    "iterations": arm.result.iterations,
    "dual": {k: v.waypoints.tolist() for k, v in dual.trajectories.items()},
    "samples": {k: v.sample(100.0)[1].tolist() for k, v in dual.trajectories.items()},
    "duration": dual.duration_s,
}))
"""


def _run(seed: int, hash_seed: str = "0") -> dict:
    env = {**os.environ, "PYTHONHASHSEED": hash_seed}
    out = subprocess.run(
        [sys.executable, "-c", SCRIPT, str(seed)],
        capture_output=True,
        text=True,
        timeout=300,
        env=env,
    )
    assert out.returncode == 0, out.stderr
    return json.loads(out.stdout.strip().splitlines()[-1])


def test_the_same_seed_gives_the_same_plans_bit_for_bit_in_two_processes_and_hash_seeds():
    a, b = _run(3, "0"), _run(3, "12345")
    assert a == b
    assert _run(4)["arm"] != a["arm"]  # and the seed matters
