"""Staged planning for a group made of independent blocks (one arm each): one arm at a time.

Two arms planned as one group (Baxter's 14 joints) make a search space whose volume grows
with both arms, although most of the time each arm has its own way to go. :func:`plan_staged`
first plans the blocks one after the other, each in the whole group's space with the other
blocks *pinned* (their coordinates held at the values they have at that point: the later
arms at their starts, the earlier ones at their goals), so every stage is a search over one
arm's joints with the other arm as a still obstacle. The stages' raw paths are joined and
shortened in the whole space, where the shortening makes the arms move together wherever
that is free. When the given order fails the reverse order is tried (the first arm's goal
can block the second arm's way); when that fails too, the whole group is planned with the
time left, so the call stays as complete as the planner it runs.

Every stage is an ordinary planner run on the same checker, so every motion it returns is
certified like any other, and the joined path is shortened by the same stages with the
same certificate. Nothing here sees geometry.
"""

from __future__ import annotations

import dataclasses
import time
from collections.abc import Sequence

import numpy as np

from bpfps.errors import OptionError
from bpfps.planner.core import BoxSpace, PlanResult, PlanStatus, Problem, RngLike, make_rng
from bpfps.planner.options import PlannerOptions
from bpfps.planner.rrt import _Run, _Shortening, plan

__all__ = ["STAGE_SHARE", "pinned_space", "plan_staged"]

#: Each stage may take this share of the whole call's time cap (four stages at most: two
#: blocks in either order), so at least half of it is left for the whole-group planner.
STAGE_SHARE = 0.125


def pinned_space(space: BoxSpace, free: np.ndarray, values: np.ndarray) -> BoxSpace:
    """``space`` with every coordinate outside ``free`` (indices) held at ``values``.

    Its samples keep the pinned coordinates at their values (their bounds are equal), so a
    planner on it moves the free coordinates only. States keep the space's dimension.
    """
    keep = np.zeros(space.dim, dtype=bool)
    keep[np.asarray(free, dtype=np.intp)] = True
    lower = np.where(keep, space.lower, values)
    upper = np.where(keep, space.upper, values)
    pinned = object.__new__(BoxSpace)  # lower == upper where pinned: not a user's box
    pinned.lower, pinned.upper, pinned.dim = lower, upper, space.dim
    pinned.names = list(space.names)
    pinned.extent = float(np.linalg.norm(upper - lower))
    return pinned


def _blocks(blocks: Sequence[Sequence[int]], dim: int) -> list[np.ndarray]:
    out = [np.asarray(b, dtype=np.intp).ravel() for b in blocks]
    flat = np.concatenate(out) if out else np.empty(0, dtype=np.intp)
    if (
        len(out) < 2
        or any(b.size == 0 for b in out)
        or flat.size != np.unique(flat).size
        or flat.min() < 0
        or flat.max() >= dim
    ):
        raise OptionError(
            "blocks", [b.tolist() for b in out], f"two or more disjoint index sets in 0..{dim - 1}"
        )
    return out


def plan_staged(
    problem: Problem,
    options: PlannerOptions,
    blocks: Sequence[Sequence[int]],
    rng: RngLike = None,
    share: float = STAGE_SHARE,
) -> PlanResult:
    """Plan ``problem`` one block at a time, else as a whole (module docstring).

    Args:
        problem: the whole group's query.
        options: the whole group's planner options: every stage plans with them (its time
            cap ``share`` of theirs, no shortening of its own), and their shortening stages
            shorten the joined path.
        blocks: the coordinate indices of each block (disjoint; two or more). Coordinates
            in no block never move.
        rng: generator or seed; stages draw from it in turn (same seed, same result).
        share: the share of the time cap each stage may take, in (0, 1].

    Returns:
        The :class:`PlanResult`: named ``"<planner> (staged)"`` when the stages solved it,
        else the whole-group run's. Its iterations, queries and wall time cover every stage
        (failed ones too).

    Raises:
        OptionError: bad ``blocks`` or ``share``.
    """
    t0 = time.perf_counter()
    parts = _blocks(blocks, problem.space.dim)
    if not 0.0 < share <= 1.0:
        raise OptionError("share", share, "a share of the time cap in (0, 1]")
    cap = options.max_time_s * share
    gen = make_rng(rng)
    checker = problem.checker
    q0 = checker.queries
    iterations = 0
    for order in (parts, parts[::-1]):
        state = problem.start.copy()
        pieces = [state[None, :]]
        planner = ""
        for block in order:
            target = state.copy()
            target[block] = problem.goal[block]
            if np.array_equal(target, state):
                continue
            # the group's options with the stage's cap; the joined path is shortened once
            o = dataclasses.replace(options, max_time_s=cap, optimize=False)
            space = pinned_space(problem.space, block, state)
            result = plan(Problem(space, checker, state, target), o, gen)
            iterations += result.iterations
            if not result.success:
                break
            planner = result.planner
            pieces.append(result.raw_path[1:])
            state = target
        else:
            if len(pieces) == 1:  # nothing to move (start is goal): the planner says so
                break
            left = options.max_time_s - (time.perf_counter() - t0)
            run = _Run(problem, f"{planner} (staged)", max(left, 0.0), gen, _Shortening.of(options))
            run.t0, run.q0 = t0, q0
            return run.finish(
                PlanStatus.SOLVED, np.vstack(pieces), [], iterations, options.optimize
            )
    left = options.max_time_s - (time.perf_counter() - t0)
    if left > 0.0:
        result = plan(problem, dataclasses.replace(options, max_time_s=left), gen)
    else:  # the stages took the whole cap (a share of a quarter or more can)
        result = _Run(problem, "", 0.0, gen).finish(PlanStatus.TIME_CAP, None, [], 0, False)
    result.iterations += iterations
    result.collision_queries = checker.queries - q0
    result.wall_time_s = time.perf_counter() - t0
    return result
