"""`bpfps bench setup`: what a robot's scene costs before and while it plans.

For each scenario (its planned group): the checker's set-up for the robot's first scene
(self pairs range-culled, unless a robot with the same joints and bodies was loaded before
in the process), for a new scene of the same robot (an obstacle added: the robot's tables
are reused) and for the scenario loaded again (another robot object, the same joints and
bodies: its tables are shared), the kernel's shape (primitives, checked pairs, classes), and
the mean cost of a state check (``is_valid``, the call OMPL's validity callback makes) and
of a certified 0.3 rad segment check (``certify_segment``, the whole call), over seeded
random states and segments from valid ones. Timing is wall-clock on whatever machine runs
it: compare figures within one run.
"""

from __future__ import annotations

import itertools
import time

import numpy as np

from bpfps.scenario import load_scenario

#: What ``bench setup`` measures by default: the spherized robots and the PUMA.
SCENARIOS = (
    "paper-table5",
    "panda-spheres-shelf",
    "panda-spheres-bin",
    "baxter-spheres-bookshelf",
)


def measure(name: str, seed: int = 0, states: int = 400) -> dict[str, object]:
    """One scenario's figures (see the module docstring)."""
    scenario = load_scenario(name)
    group = scenario.group
    problem = 0 if scenario.problems else None
    _, _, fixed = scenario.endpoints(group, problem)
    t0 = time.perf_counter()
    checker = scenario.scene.checker(group, fixed=fixed)
    first_ms = (time.perf_counter() - t0) * 1e3
    scenario.scene.add_sphere("bench-setup-probe", [0.0, 0.0, 10.0], 0.01)
    t0 = time.perf_counter()
    checker = scenario.scene.checker(group, fixed=fixed)
    new_ms = (time.perf_counter() - t0) * 1e3
    again = load_scenario(name)
    t0 = time.perf_counter()
    again.scene.checker(group, fixed=fixed)
    again_ms = (time.perf_counter() - t0) * 1e3
    rng = np.random.default_rng(seed)
    g = checker.group
    valid: list[np.ndarray] = []
    while len(valid) < states:
        q = rng.uniform(g.lower, g.upper)
        if checker.is_valid(q):
            valid.append(q)
    draws = rng.uniform(g.lower, g.upper, size=(states, g.size))
    t0 = time.perf_counter()
    for q in draws:
        checker.is_valid(q)
    valid_us = (time.perf_counter() - t0) / states * 1e6
    queries = 0
    t0 = time.perf_counter()
    for a, b in itertools.pairwise(valid):
        d = b - a
        queries += checker.certify_segment(a, a + 0.3 * d / np.linalg.norm(d)).queries
    segment_us = (time.perf_counter() - t0) / (len(valid) - 1) * 1e6
    geo = getattr(checker.backend, "geo", None)
    return {
        "scenario": name,
        "group": f"{group} ({g.size} joints)",
        "backend": checker.backend_name,
        "pairs": checker.pairs.size,
        "classes": int(geo.cls.shape[0]) if geo is not None else None,
        "first_scene_ms": first_ms,
        "new_scene_ms": new_ms,
        "loaded_again_ms": again_ms,
        "is_valid_us": valid_us,
        "segment_us": segment_us,
        "queries_per_segment": queries / (len(valid) - 1),
    }


def main(scenarios: tuple[str, ...] = SCENARIOS, seed: int = 0) -> str:
    """The markdown table of :func:`measure` over ``scenarios``."""
    lines = [
        "| scenario | group | back-end | pairs | classes | set-up: first scene ms | "
        "new scene ms | loaded again ms | is_valid µs | certified 0.3 rad µs | queries each |",
        "|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for name in scenarios:
        r = measure(name, seed)
        lines.append(
            f"| {r['scenario']} | {r['group']} | {r['backend']} | {r['pairs']} | "
            f"{r['classes'] if r['classes'] is not None else '–'} | "
            f"{r['first_scene_ms']:.0f} | {r['new_scene_ms']:.0f} | {r['loaded_again_ms']:.0f} | "
            f"{r['is_valid_us']:.1f} | "
            f"{r['segment_us']:.1f} | {r['queries_per_segment']:.1f} |"
        )
    return "\n".join(lines)
