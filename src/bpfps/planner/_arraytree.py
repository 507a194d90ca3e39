"""A growing search tree stored in preallocated numpy arrays (no per-node Python objects)."""

from __future__ import annotations

import warnings

import numpy as np

from bpfps import jit  # noqa: F401  (numba's cache folder, chosen before any decoration)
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

    Lazy planners add nodes whose edge (from the parent) is not proven yet (``proven``
    False) and cut off a node whose edge then fails, with its subtree (:meth:`prune`): a cut
    node's row becomes NaN, which no nearest-neighbour query ever picks.

    A goal tree may have several roots (a goal set): nodes added with parent -1.

    Args:
        root: the root state, shape (dim,).
        capacity: initial number of node slots (>= 1).
    """

    __slots__ = ("careful", "n", "nodes", "parents", "proven", "pruned")

    def __init__(self, root: np.ndarray, capacity: int = 256) -> None:
        capacity = max(1, int(capacity))
        self.nodes = np.empty((capacity, root.shape[0]), dtype=np.float64)
        self.parents = np.empty(capacity, dtype=np.int64)
        self.proven = np.ones(capacity, dtype=np.bool_)
        # nodes whose extensions a lazy planner certifies (a lazy edge from them failed)
        self.careful = np.zeros(capacity, dtype=np.bool_)
        self.nodes[0] = root
        self.parents[0] = -1
        self.n = 1
        self.pruned = 0

    @classmethod
    def of(cls, nodes: np.ndarray, parents: np.ndarray, n: int) -> ArrayTree:
        """The tree of the first ``n`` rows of ``nodes`` and ``parents`` (a compiled
        search's: every edge proven, no node careful)."""
        tree = object.__new__(cls)
        tree.nodes = nodes
        tree.parents = parents
        tree.proven = np.ones(nodes.shape[0], dtype=np.bool_)
        tree.careful = np.zeros(nodes.shape[0], dtype=np.bool_)
        tree.n = int(n)
        tree.pruned = 0
        return tree

    @property
    def root(self) -> np.ndarray:
        return self.nodes[0]

    def add(self, q: np.ndarray, parent: int, proven: bool = True) -> int:
        """Append ``q`` with parent index ``parent`` (``proven``: the edge between them is
        proven free); return its index. A node is ``careful`` when its parent is."""
        n = self.n
        if n == self.nodes.shape[0]:
            self.nodes = np.concatenate([self.nodes, np.empty_like(self.nodes)])
            self.parents = np.concatenate([self.parents, np.empty_like(self.parents)])
            self.proven = np.concatenate([self.proven, np.ones_like(self.proven)])
            self.careful = np.concatenate([self.careful, np.zeros_like(self.careful)])
        self.nodes[n] = q
        self.parents[n] = parent
        self.proven[n] = proven
        self.careful[n] = self.careful[parent] if parent >= 0 else False  # -1: a root
        self.n = n + 1
        return n

    def prune(self, i: int) -> int:
        """Cut node ``i`` (not the root) and every node below it out of the tree; return
        how many. Their rows become NaN (parents come before children, so one pass finds
        them); their indices stay, so per-node data of the planners stay aligned."""
        if i <= 0 or self.parents[i] < 0:
            raise ValueError(f"node {i}: only a node other than a root can be pruned")
        n = self.n
        cut = np.zeros(n, dtype=np.bool_)
        cut[i] = True
        parents = self.parents
        for k in range(i + 1, n):
            cut[k] = parents[k] >= 0 and cut[parents[k]]  # -1: another root
        self.nodes[:n][cut] = np.nan
        count = int(cut.sum())
        self.pruned += count
        return count

    def unproven(self, i: int) -> list[int]:
        """The nodes on the branch root → ``i`` whose edge from their parent is not proven,
        root side first."""
        out = []
        parents, proven = self.parents, self.proven
        while i > 0:
            if not proven[i]:
                out.append(i)
            i = int(parents[i])
        return out[::-1]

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
        n = self.n
        if not self.pruned:
            return Tree(self.nodes[:n].copy(), self.parents[:n].copy())
        alive = ~np.isnan(self.nodes[:n, 0])
        index = np.cumsum(alive) - 1  # new index of each kept node
        parents = self.parents[:n][alive]
        parents = np.where(parents >= 0, index[np.maximum(parents, 0)], -1)
        return Tree(self.nodes[:n][alive].copy(), parents)
