"""A search tree: configurations, parents, costs-to-come and a nearest-neighbour index."""

from __future__ import annotations

import numpy as np

from oirrt3d.nn import NearestNeighbours
from oirrt3d.space import ConfigurationSpace


class Tree:
    """A tree rooted at ``root``; node 0 is the root and has parent -1.

    Attributes
    ----------
    points : (size, n) float
        View of the stored configurations.
    parent : (size,) int
    cost : (size,) float
        Cost-to-come along the tree.
    """

    def __init__(self, space: ConfigurationSpace, root: np.ndarray, capacity: int = 1024) -> None:
        self.space = space
        n = space.dimension
        self._points = np.empty((capacity, n))
        self._parent = np.empty(capacity, dtype=np.int64)
        self._cost = np.empty(capacity)
        self.children: list[list[int]] = []
        self.nn = NearestNeighbours(space.weights, capacity)
        self.size = 0
        self.generation = 0  # counts prunes, which renumber the nodes
        self.add(root, -1, 0.0)

    @property
    def points(self) -> np.ndarray:
        return self._points[: self.size]

    @property
    def parent(self) -> np.ndarray:
        return self._parent[: self.size]

    @property
    def cost(self) -> np.ndarray:
        return self._cost[: self.size]

    def __len__(self) -> int:
        return self.size

    def add(self, q: np.ndarray, parent: int, cost: float) -> int:
        if self.size == len(self._points):
            grow = len(self._points)
            self._points = np.concatenate([self._points, np.empty((grow, self._points.shape[1]))])
            self._parent = np.concatenate([self._parent, np.empty(grow, dtype=np.int64)])
            self._cost = np.concatenate([self._cost, np.empty(grow)])
        i = self.size
        self._points[i] = q
        self._parent[i] = parent
        self._cost[i] = cost
        self.children.append([])
        if parent >= 0:
            self.children[parent].append(i)
        self.nn.add(q)
        self.size += 1
        return i

    def path_to(self, i: int) -> np.ndarray:
        """Configurations from the root to node ``i``: ``(m, n) float``."""
        chain = []
        while i >= 0:
            chain.append(i)
            i = int(self._parent[i])
        return self._points[chain[::-1]].copy()

    def rewire(self, i: int, new_parent: int, new_cost: float) -> None:
        """Give node ``i`` a new parent and cost; its descendants' costs follow."""
        old = int(self._parent[i])
        self.children[old].remove(i)
        self.children[new_parent].append(i)
        self._parent[i] = new_parent
        delta = self._cost[i] - new_cost
        stack = [i]
        while stack:
            j = stack.pop()
            self._cost[j] -= delta
            stack.extend(self.children[j])
        self._cost[i] = new_cost  # exact, not accumulated

    def edges(self) -> np.ndarray:
        """Every edge as ``(size - 1, 2, n) float``: parent point, child point."""
        if self.size < 2:
            return np.empty((0, 2, self._points.shape[1]))
        child = np.arange(1, self.size)
        return np.stack([self._points[self._parent[child]], self._points[child]], axis=1)

    def edges_of(self, children: list[int]) -> np.ndarray:
        """The edges that end at the given nodes, ``(k, 2, n)``."""
        child = np.asarray(children, dtype=np.int64)
        return np.stack([self._points[self._parent[child]], self._points[child]], axis=1)

    def prune(self, keep: np.ndarray) -> np.ndarray:
        """Keep the nodes where ``keep`` is True, plus every ancestor of a kept node.

        Returns the map old index -> new index (-1 for removed nodes). The root stays node 0.
        """
        keep = keep.copy()
        keep[0] = True
        # Children before parents: a kept node keeps its whole ancestry.
        order = [0]
        for j in order:
            order.extend(self.children[j])
        for j in reversed(order):
            if keep[j] and j:
                keep[self._parent[j]] = True
        old = np.array([j for j in order if keep[j]], dtype=np.int64)
        remap = np.full(self.size, -1, dtype=np.int64)
        remap[old] = np.arange(len(old))
        points, parent, cost = self._points[old].copy(), remap[self._parent[old]], self._cost[old].copy()
        parent[0] = -1
        m = len(old)
        self._points[:m], self._parent[:m], self._cost[:m] = points, parent, cost
        self.size = m
        self.children = [[] for _ in range(m)]
        for j in range(1, m):
            self.children[parent[j]].append(j)
        self.nn.reset(points)
        self.generation += 1
        return remap
