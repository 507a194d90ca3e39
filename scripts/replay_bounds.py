"""How many replay samples a class-level bound would leave unmeasured: ``python
scripts/replay_bounds.py [--scenario paper-table5] [--seeds 10]``.

The replay (``kernel.replay_min_clearance``) measures a sample unless the last measured
clearance, less the largest class rate times the joints' motion since, already keeps it
above zero and above the smallest clearance so far. This script plans ``--seeds`` dual-arm
jobs, measures every class at every sample (``kernel.clearances_at``), and counts the
samples the replay measures against those a bound per class would (each class's own
clearance at the last measured sample, less its own rates times each joint's motion since,
tried only where the one-rate bound fails). It changes nothing: a measurement for a
decision not yet taken.
"""

from __future__ import annotations

import argparse
import importlib
import math

import numpy as np

from bpfps.collision import kernel
from bpfps.dualarm.plan import DualArmOptions, plan_dual
from bpfps.scenario import load_scenario

replay = importlib.import_module("bpfps.dualarm.replay")


def class_level_measured(d: np.ndarray, qs: np.ndarray, rate, coef, stride: int) -> int:
    """Samples measured with the per-class bound as a second try (``d``: every class's
    clearance at every sample)."""
    n = len(qs)
    truemin = d.min(axis=1)
    measured = np.zeros(n, dtype=bool)
    least = math.inf
    for m in range(0, n, stride):
        measured[m] = True
        least = min(least, truemin[m])
    steps = np.abs(np.diff(qs, axis=0))
    moved = np.zeros(qs.shape[1])
    base, drift, base_c = math.nan, 0.0, None
    for m in range(n):
        if m > 0:
            moved += steps[m - 1]
            drift += float(rate @ steps[m - 1])
        if not measured[m]:
            if base - drift > max(least, 0.0):
                continue
            if base_c is not None and (base_c - coef @ moved).min() > max(least, 0.0):
                continue
            measured[m] = True
            least = min(least, truemin[m])
        base, drift, base_c = truemin[m], 0.0, d[m].copy()
        moved[:] = 0.0
    return int(measured.sum())


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenario", default="paper-table5")
    ap.add_argument("--seeds", type=int, default=10)
    args = ap.parse_args()
    scenario = load_scenario(args.scenario)
    options = DualArmOptions()
    samples = now = per_class = 0
    for seed in range(args.seeds):
        plan = plan_dual(scenario.scene, scenario.starts, scenario.goals, options, rng=seed)
        if plan.motion is None:
            continue
        times = plan.motion.sample_times(replay.REPLAY_STEP_S, replay.REPLAY_MAX_STEP_RAD)
        qs = np.ascontiguousarray(plan.motion.configurations(times))
        tables, rate = replay._scene_tables(scenario.scene)
        geo = tables.geo
        _, _, measured, _ = kernel.replay_min_clearance(geo, qs, rate, replay.REPLAY_FIRST_LOOK)
        d = np.empty((len(qs), geo.cls.shape[0]))
        for m in range(len(qs)):
            kernel.clearances_at(geo, qs[m], d[m])
        samples += len(qs)
        now += int(measured.sum())
        per_class += class_level_measured(d, qs, rate, geo.coef, replay.REPLAY_FIRST_LOOK)
    print(
        f"{args.scenario}: {samples} samples over {args.seeds} jobs; measured now {now} "
        f"({now / samples:.1%}), with a per-class bound {per_class} ({per_class / samples:.1%})"
    )


if __name__ == "__main__":
    main()
