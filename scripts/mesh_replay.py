"""Mesh robots' replay validation beside their planning: ``python scripts/mesh_replay.py
[--seeds 4] [--scenarios panda-shelf,ur5-crates,baxter-shelf]``.

Per scenario, the group planned at the defaults for each seed (``plan_group``), then each
motion replayed twice (bounded Coal: the kernel's bounding bodies, Coal where they leave
the answer open); prints the medians (ms) of the planning and of one replay, the share of
samples Coal measured, a new scene's checker (an obstacle added far away, five times: the
robot's tables reused, the scene's work done again), and the issue's test: set-up plus
validation against planning + 100 ms.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from bpfps.dualarm.plan import plan_group
from bpfps.dualarm.replay import replay
from bpfps.scenario import load_scenario

SCENARIOS = "panda-shelf,ur5-crates,baxter-shelf"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=4)
    ap.add_argument("--scenarios", default=SCENARIOS)
    args = ap.parse_args()
    print(
        "| scenario | planning ms | replay ms | samples Coal measured | new scene's checker ms "
        "| set-up + replay ≤ planning + 100 ms |"
    )
    print("|---|---|---|---|---|---|")
    for name in args.scenarios.split(","):
        scenario = load_scenario(name)
        start, goal, fixed = scenario.endpoints(scenario.group, None)
        plans = [
            plan_group(scenario.scene, scenario.group, start, goal, fixed, rng=seed)
            for seed in range(args.seeds)
        ]
        motions = [p.motion for p in plans if p.success]
        if not motions:
            print(f"| {name} | unsolved | — | — |")
            continue
        replay(motions[0])  # warm-up, not counted
        seconds, shares = [], []
        for motion in motions * 2:
            t0 = time.perf_counter()
            result = replay(motion)
            seconds.append(time.perf_counter() - t0)
            shares.append(result.measured / result.samples)
        planning = np.median([p.timings_s["planning"] for p in plans if p.success]) * 1e3
        setups = []
        for k in range(5):
            scenario.scene.add_sphere(f"mesh-replay-probe-{k}", [0.0, 0.0, 10.0 + k], 0.01)
            t0 = time.perf_counter()
            scenario.scene.checker(scenario.group, fixed=fixed)
            setups.append(time.perf_counter() - t0)
        setup = np.median(setups) * 1e3
        replay_ms = np.median(seconds) * 1e3
        verdict = "yes" if setup + replay_ms <= planning + 100.0 else "no"
        print(
            f"| {name} | {planning:.1f} | {replay_ms:.1f} | {np.median(shares) * 100:.0f} % | "
            f"{setup:.0f} | {verdict} ({setup + replay_ms:.0f} against {planning + 100.0:.0f}) |"
        )


if __name__ == "__main__":
    main()
