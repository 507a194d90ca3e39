"""A growing search tree stored in preallocated numpy arrays (no per-node Python objects)."""

from __future__ import annotations

import warnings

import numpy as np

from bpfps.planner.core import Tree

with warnings.catch_warnings():
    warnings.simplefilter("ignore")
    import numba as nb


@nb.njit(cache=True)
def _nearest(nodes, n, q):  # pragma: no cover - compiled
    """Index of the row of ``nodes[:n]`` nearest to ``q`` and its squared distance."""
    best = np.inf
    arg = 0
    dim = q.shape[0]
    for i in range(n):
        acc = 0.0
        for k in range(dim):
            d = nodes[i, k] - q[k]
            acc += d * d
            if acc >= best:
                break
        if acc < best:
            best = acc
            arg = i
    return arg, best


# compile (or load from numba's cache) at import, never inside a planner's time cap: for
# writable and read-only queries (the planners' batched uniform draws are read-only views)
_nearest(np.zeros((1, 1)), 1, np.zeros(1))
_READ_ONLY = np.zeros(1)
_READ_ONLY.flags.writeable = False
_nearest(np.zeros((1, 1)), 1, _READ_ONLY)


class ArrayTree:
    """Nodes and parent indices in arrays that double in capacity when full.

    Nearest-neighbour queries are one compiled pass over the filled part (exact squared
    distances, each abandoned as soon as it exceeds the best so far), which beats a k-d tree
    for the few hundred nodes these planners grow.

    Args:
        root: the root state, shape (dim,).
        capacity: initial number of node slots (>= 1).
    """

    __slots__ = ("n", "nodes", "parents")

    def __init__(self, root: np.ndarray, capacity: int = 256) -> None:
        capacity = max(1, int(capacity))
        self.nodes = np.empty((capacity, root.shape[0]), dtype=np.float64)
        self.parents = np.empty(capacity, dtype=np.int64)
        self.nodes[0] = root
        self.parents[0] = -1
        self.n = 1

    @property
    def root(self) -> np.ndarray:
        return self.nodes[0]

    def add(self, q: np.ndarray, parent: int) -> int:
        """Append ``q`` with parent index ``parent``; return its index."""
        n = self.n
        if n == self.nodes.shape[0]:
            self.nodes = np.concatenate([self.nodes, np.empty_like(self.nodes)])
            self.parents = np.concatenate([self.parents, np.empty_like(self.parents)])
        self.nodes[n] = q
        self.parents[n] = parent
        self.n = n + 1
        return n

    def nearest(self, q: np.ndarray) -> tuple[int, float]:
        """Index of the node nearest to ``q`` and its squared distance."""
        if q.dtype != np.float64:
            q = q.astype(np.float64)
        return _nearest(self.nodes, self.n, q)

    def branch(self, i: int) -> np.ndarray:
        """States from the root to node ``i`` (inclusive), shape (k, dim)."""
        idx = []
        parents = self.parents
        while i >= 0:
            idx.append(i)
            i = int(parents[i])
        return self.nodes[idx[::-1]]

    def freeze(self) -> Tree:
        """A copy as a :class:`~bpfps.planner.core.Tree` (for results and plots)."""
        return Tree(self.nodes[: self.n].copy(), self.parents[: self.n].copy())
