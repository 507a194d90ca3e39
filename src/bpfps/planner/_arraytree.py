"""A growing search tree stored in preallocated numpy arrays (no per-node Python objects)."""

from __future__ import annotations

import numpy as np

from bpfps.planner.core import Tree


class ArrayTree:
    """Nodes and parent indices in arrays that double in capacity when full.

    Nearest-neighbour queries are one vectorised pass over the filled part
    (argmin of ``|x|²/2 - x·q``, the squared distance up to terms constant in ``x``, with the
    half squared norms stored per node), which beats a k-d tree for the few hundred nodes
    these planners grow. The returned squared distance is recomputed exactly.

    Args:
        root: the root state, shape (dim,).
        capacity: initial number of node slots (>= 1).
    """

    __slots__ = ("half_norms", "n", "nodes", "parents")

    def __init__(self, root: np.ndarray, capacity: int = 256) -> None:
        capacity = max(1, int(capacity))
        self.nodes = np.empty((capacity, root.shape[0]), dtype=np.float64)
        self.parents = np.empty(capacity, dtype=np.int64)
        self.nodes[0] = root
        self.parents[0] = -1
        self.half_norms = np.empty(capacity, dtype=np.float64)
        self.half_norms[0] = 0.5 * float(root @ root)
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
            self.half_norms = np.concatenate([self.half_norms, np.empty_like(self.half_norms)])
        self.nodes[n] = q
        self.parents[n] = parent
        self.half_norms[n] = 0.5 * float(q @ q)
        self.n = n + 1
        return n

    def nearest(self, q: np.ndarray) -> tuple[int, float]:
        """Index of the node nearest to ``q`` and its squared distance."""
        n = self.n
        i = int((self.half_norms[:n] - self.nodes[:n] @ q).argmin())
        d = self.nodes[i] - q
        return i, float(d @ d)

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
