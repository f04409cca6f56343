"""A search tree: configurations, parents, costs-to-come and a nearest-neighbour index.

Everything is in flat numpy arrays, children included (each node's first child and next sibling,
a linked list threaded through two int32 arrays), so a node costs a few dozen bytes whatever the
tree's size, and nothing per node is a Python object.
"""

from __future__ import annotations

import numpy as np

from oirrt3d.nn import NearestNeighbours
from oirrt3d.space import StateSpace


class Tree:
    """A tree rooted at ``root``; node 0 is the root and has parent -1.

    More roots may be added (``add(q, -1, 0.0)``: RRT-Connect's goal tree grows from every goal
    of a goal set), which makes it a forest; every method below takes forests.

    Attributes
    ----------
    points : (size, n) float
        View of the stored configurations.
    parent : (size,) int32
    cost : (size,) float
        Cost-to-come along the tree.
    generation : int
        Counts prunes, which renumber the nodes.
    """

    def __init__(self, space: StateSpace, root: np.ndarray, capacity: int = 1024) -> None:
        self.space = space
        self._points = np.empty((capacity, space.dimension))
        self._parent = np.empty(capacity, dtype=np.int32)
        self._cost = np.empty(capacity)
        self._first_child = np.empty(capacity, dtype=np.int32)
        self._next_sibling = np.empty(capacity, dtype=np.int32)
        self.nn = NearestNeighbours(space, capacity)
        self.size = 0
        self.generation = 0
        self.add(root, -1, 0.0)

    @property
    def points(self) -> np.ndarray:
        """The configurations, ``(size, n)`` (a view)."""
        return self._points[: self.size]

    @property
    def parent(self) -> np.ndarray:
        """Each node's parent, ``(size,)`` int (-1 for the root)."""
        return self._parent[: self.size]

    @property
    def cost(self) -> np.ndarray:
        """Each node's cost-to-come, ``(size,)``."""
        return self._cost[: self.size]

    def __len__(self) -> int:
        return self.size

    def nbytes(self) -> int:
        """Bytes held by the tree's arrays and its nearest-neighbour index (allocated capacity)."""
        arrays = (self._points, self._parent, self._cost, self._first_child, self._next_sibling)
        return sum(a.nbytes for a in arrays) + self.nn.nbytes()

    def _grow(self) -> None:
        extra = len(self._points)
        self._points = np.concatenate([self._points, np.empty_like(self._points[:extra])])
        for name in ("_parent", "_cost", "_first_child", "_next_sibling"):
            a = getattr(self, name)
            setattr(self, name, np.concatenate([a, np.empty_like(a[:extra])]))

    def add(self, q: np.ndarray, parent: int, cost: float) -> int:
        """Add node ``q (n,)`` under ``parent`` with cost-to-come ``cost``; returns its index."""
        if self.size == len(self._points):
            self._grow()
        i = self.size
        self._points[i] = q
        self._parent[i] = parent
        self._cost[i] = cost
        self._first_child[i] = -1
        if parent >= 0:
            self._next_sibling[i] = self._first_child[parent]
            self._first_child[parent] = i
        else:
            self._next_sibling[i] = -1
        self.nn.add(q)
        self.size += 1
        return i

    def children(self, i: int) -> list[int]:
        """The children of node ``i``."""
        out, j = [], int(self._first_child[i])
        while j >= 0:
            out.append(j)
            j = int(self._next_sibling[j])
        return out

    def path_to(self, i: int) -> np.ndarray:
        """Configurations from the root to node ``i``: ``(m, n) float``."""
        chain = []
        while i >= 0:
            chain.append(i)
            i = int(self._parent[i])
        return self._points[chain[::-1]].copy()

    def _unlink(self, i: int) -> None:
        parent, nxt = int(self._parent[i]), int(self._next_sibling[i])
        j = int(self._first_child[parent])
        if j == i:
            self._first_child[parent] = nxt
            return
        while True:
            k = int(self._next_sibling[j])
            if k == i:
                self._next_sibling[j] = nxt
                return
            j = k

    def rewire(self, i: int, new_parent: int, new_cost: float) -> None:
        """Give node ``i`` a new parent and cost; its descendants' costs follow."""
        self._unlink(i)
        self._parent[i] = new_parent
        self._next_sibling[i] = self._first_child[new_parent]
        self._first_child[new_parent] = i
        delta = self._cost[i] - new_cost
        first, sibling, cost = self._first_child, self._next_sibling, self._cost
        stack = [int(first[i])]
        while stack:
            j = stack.pop()
            while j >= 0:
                cost[j] -= delta
                c = int(first[j])
                if c >= 0:
                    stack.append(c)
                j = int(sibling[j])
        cost[i] = new_cost  # exact, not accumulated

    def edges(self) -> np.ndarray:
        """Every edge as ``(size - 1, 2, n) float``: parent point, child point."""
        child = np.flatnonzero(self.parent >= 0)
        if not len(child):
            return np.empty((0, 2, self._points.shape[1]))
        return np.stack([self._points[self._parent[child]], self._points[child]], axis=1)

    def edges_of(self, children: list[int]) -> np.ndarray:
        """The edges that end at the given nodes, ``(k, 2, n)``."""
        child = np.asarray(children, dtype=np.int64)
        return np.stack([self._points[self._parent[child]], self._points[child]], axis=1)

    def prune(self, keep: np.ndarray) -> np.ndarray:
        """Keep the nodes where ``keep`` is True, plus every ancestor of a kept node.

        Returns the map old index -> new index (-1 for removed nodes). The root stays node 0 and
        the kept nodes keep their order.
        """
        keep = keep.copy()
        keep[0] = True
        parent = self.parent
        # Close the kept set under "parent of": one vectorised step per level of the deepest gap.
        frontier = np.flatnonzero(keep)
        while len(frontier):
            up = parent[frontier]
            up = up[up >= 0]
            frontier = up[~keep[up]]
            keep[frontier] = True
        old = np.flatnonzero(keep)
        remap = np.full(self.size, -1, dtype=np.int64)
        remap[old] = np.arange(len(old))
        m = len(old)
        points, cost = self._points[old], self._cost[old]
        new_parent = np.where(parent[old] >= 0, remap[parent[old]], -1)
        self._points[:m], self._parent[:m], self._cost[:m] = points, new_parent, cost
        self.size = m
        self._relink()
        self.nn.reset(self._points[:m])
        self.generation += 1
        return remap

    def _relink(self) -> None:
        """Rebuild the child lists from the parent array (vectorised: siblings are sorted by parent)."""
        m = self.size
        self._first_child[:m] = -1
        self._next_sibling[:m] = -1
        if m < 2:
            return
        child = np.flatnonzero(self._parent[:m] >= 0)
        if not len(child):
            return
        order = child[np.argsort(self._parent[child], kind="stable")]
        parents = self._parent[order]
        same = parents[1:] == parents[:-1]
        self._next_sibling[order[:-1][same]] = order[1:][same]
        starts = np.concatenate([[True], ~same])
        self._first_child[parents[starts]] = order[starts]
