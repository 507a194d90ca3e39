"""``bpfps robot``: what the toolkit makes of a robot before you plan with it.

A user who brings a robot wants to know, in one call, what loaded (joints, locked and
continuous ones, groups), which robot pairs go unchecked and why (the SRDF, or MoveIt's
rules where it lists none), which back-end checks it, how much of its joint box is free, and
whether the defaults plan on it. :func:`check_robot` answers that: it plans between seeded
random valid states of a group and re-checks every path independently
(:data:`~bpfps.jointspace.RECHECK_RESOLUTION_RAD`).
"""

from __future__ import annotations

import time
from collections import Counter
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from bpfps.errors import OptionError
from bpfps.jointspace import RECHECK_RESOLUTION_RAD, plan_arm
from bpfps.model import RobotModel, load_example_robot, load_robot
from bpfps.scene import Scene

#: Random states drawn to measure the free share of a group's joint box.
FREE_SAMPLES = 1000


@dataclass(frozen=True)
class RobotReport:
    """What :func:`check_robot` found. ``ok``: every plan solved and re-checked free."""

    text: str
    ok: bool
    free_share: float
    solved: int
    plans: int


def load(robot: str, srdf: str | None = None, **options) -> RobotModel:
    """An example-robot-data robot by name, or a URDF path (with an optional SRDF)."""
    if robot.endswith(".urdf") or Path(robot).is_file():
        return load_robot(robot, srdf, **options)
    if srdf is not None:
        raise OptionError("srdf", srdf, "only with a URDF path, not an example-robot-data name")
    return load_example_robot(robot, **options)


def check_robot(
    robot: RobotModel,
    group: str | None = None,
    plans: int = 3,
    seed: int = 0,
    safety_margin_m: float = 0.005,
) -> RobotReport:
    """Load report, free share of ``FREE_SAMPLES`` seeded states and ``plans`` plans at the
    defaults between seeded random valid states of ``group`` (default: the largest group of
    at most 8 joints, else "all"), each re-checked independently.

    Raises:
        OptionError: ``plans`` < 0. UnknownNameError: no such group.
    """
    if isinstance(plans, bool) or not isinstance(plans, int) or plans < 0:
        raise OptionError("plans", plans, "an int >= 0")
    sizes = {name: g.size for name, g in robot.groups.items()}
    if group is None:
        small = [n for n in sizes if n != "all" and sizes[n] <= 8]
        group = max(small, key=lambda n: sizes[n]) if small else "all"
    g = robot.group(group)
    lines = [
        f"robot {robot.name}: {robot.model.nq} joints planned"
        + (f", locked {robot.locked}" if robot.locked else "")
        + (
            f", continuous (planned within their range) {list(robot.continuous_joints)}"
            if robot.continuous_joints
            else ""
        ),
        "groups: " + ", ".join(f"{n} ({s})" for n, s in sizes.items()),
    ]
    rules = Counter(robot.disabled_pairs.values())
    source = (
        "MoveIt's rules (no SRDF disable list): "
        + ", ".join(f"{k} {v}" for k, v in sorted(rules.items()))
        if robot.disabled_pairs
        else "the SRDF's list"
        if robot.srdf_path is not None
        else "none disabled"
    )
    lines.append(
        f"robot pairs checked: {len(robot.collision_model.collisionPairs)}; unchecked by " + source
    )
    scene = Scene(robot, safety_margin_m=safety_margin_m)
    t = time.perf_counter()
    checker = scene.checker(group)
    lines.append(
        f"group {group!r} ({g.size} joints): back-end {checker.backend_name}, set-up "
        f"{time.perf_counter() - t:.2f} s, safety margin {safety_margin_m} m"
    )
    if checker.stand_ins:
        lines.append(
            "  checked as the capsules that contain them (a radius beyond each end face): "
            + ", ".join(checker.stand_ins)
        )
    rng = np.random.default_rng(seed)
    states = rng.uniform(g.lower, g.upper, (FREE_SAMPLES, g.size))
    valid = [q for q in states if checker.is_valid(q)]
    share = len(valid) / FREE_SAMPLES
    lines.append(f"free share of {FREE_SAMPLES} seeded random states: {100 * share:.1f} %")
    if share < 0.05:
        lines.append(
            "  almost nothing is free: see robot.disabled_pairs and checker.closest(q) for "
            "the pair in contact (an SRDF disable list, or self_collisions='auto')"
        )
    solved, times, fails = 0, [], 0
    runs = min(plans, len(valid) // 2)
    for k in range(runs):
        arm = plan_arm(
            scene,
            group,
            valid[2 * k],
            valid[2 * k + 1],
            rng=seed + k,
            recheck_resolution=RECHECK_RESOLUTION_RAD,
        )
        solved += arm.result.success
        fails += arm.result.success and not arm.recheck.free
        times.append(arm.wall_time_s * 1e3)
    if runs:
        lines.append(
            f"{runs} plans between seeded random valid states (BPFPS-RRT, defaults): "
            f"{solved} solved, median {np.median(times):.1f} ms, {fails} failing the "
            f"independent re-check every {RECHECK_RESOLUTION_RAD} rad"
        )
    ok = runs == plans and solved == runs and fails == 0
    return RobotReport("\n".join(lines), ok, share, solved, runs)
