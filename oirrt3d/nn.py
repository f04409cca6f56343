"""Nearest-neighbour queries on a growing set of configurations under the weighted metric.

Points are stored scaled by the weights, so the weighted distance is the Euclidean one. A
``scipy.spatial.cKDTree`` covers all but the newest points; those are scanned directly, and the
kd-tree is rebuilt once they reach a fraction of the whole. Each point is rebuilt O(log n) times
in all, so insertion is amortised O(log n) and a query costs a kd-tree search plus a short scan.
"""

from __future__ import annotations

import math

import numpy as np
from scipy.spatial import cKDTree


class NearestNeighbours:
    """k-nearest and radius queries over points added one at a time.

    Parameters
    ----------
    weights : (n,) float
        The metric's weights.
    capacity : int
        Initial storage; it doubles as needed.
    rebuild_fraction : float
        Rebuild the kd-tree when the unindexed tail exceeds this fraction of the indexed points.
    min_tail : int
        ... or at least this many points (below that a scan is cheaper than a rebuild).
    """

    def __init__(self, weights: np.ndarray, capacity: int = 1024, rebuild_fraction: float = 0.05, min_tail: int = 128):
        self.w = np.asarray(weights, dtype=float)
        self._pts = np.empty((capacity, self.w.shape[0]))
        self.size = 0
        self._tree: cKDTree | None = None
        self._indexed = 0
        self._fraction = rebuild_fraction
        self._min_tail = min_tail

    def __len__(self) -> int:
        return self.size

    def add(self, q: np.ndarray) -> int:
        """Add a configuration; returns its index (0, 1, 2, ...)."""
        if self.size == len(self._pts):
            self._pts = np.concatenate([self._pts, np.empty_like(self._pts)])
        self._pts[self.size] = self.w * q
        self.size += 1
        if self.size - self._indexed > max(self._min_tail, self._fraction * self._indexed):
            self._rebuild()
        return self.size - 1

    def _rebuild(self) -> None:
        self._tree = cKDTree(self._pts[: self.size].copy())
        self._indexed = self.size

    def reset(self, points: np.ndarray) -> None:
        """Replace the contents with ``points`` ``(m, n)``, indexed 0..m-1 in that order."""
        self.size = 0
        self._tree, self._indexed = None, 0
        if len(self._pts) < len(points):
            self._pts = np.empty((2 * len(points), self.w.shape[0]))
        self._pts[: len(points)] = self.w * points
        self.size = len(points)
        if self.size > self._min_tail:
            self._rebuild()

    def nearest(self, q: np.ndarray, k: int = 1) -> tuple[np.ndarray, np.ndarray]:
        """The ``k`` nearest points: ``(indices (k',) int, distances (k',) float)``, nearest first,
        ``k' = min(k, size)``."""
        y = self.w * q
        k = min(k, self.size)
        if k == 1:
            return self._nearest_one(y)
        idx_parts, dist_parts = [], []
        if self._tree is not None:
            d, i = self._tree.query(y, k=min(k, self._indexed))
            idx_parts.append(np.atleast_1d(i))
            dist_parts.append(np.atleast_1d(d))
        if self._indexed < self.size:
            tail = self._pts[self._indexed : self.size]
            d = np.sqrt(np.sum((tail - y) ** 2, axis=1))
            idx_parts.append(np.arange(self._indexed, self.size))
            dist_parts.append(d)
        idx, dist = np.concatenate(idx_parts), np.concatenate(dist_parts)
        if len(idx) > k:
            part = np.argpartition(dist, k - 1)[:k]
            idx, dist = idx[part], dist[part]
        order = np.argsort(dist, kind="stable")
        return idx[order], dist[order]

    def nearest_many(self, qs: np.ndarray, k: int = 1) -> tuple[np.ndarray, np.ndarray]:
        """The ``k`` nearest points of each row of ``qs`` ``(m, n)``: ``(indices (m, k') int,
        distances (m, k') float)``, nearest first, ``k' = min(k, size)``."""
        ys = np.atleast_2d(qs) * self.w
        k = min(k, self.size)
        m = len(ys)
        idx_parts, dist_parts = [], []
        if self._tree is not None:
            d, i = self._tree.query(ys, k=min(k, self._indexed))
            idx_parts.append(np.reshape(i, (m, -1)))
            dist_parts.append(np.reshape(d, (m, -1)))
        if self._indexed < self.size:
            tail = self._pts[self._indexed : self.size]
            diff = ys[:, None, :] - tail[None, :, :]
            idx_parts.append(np.broadcast_to(np.arange(self._indexed, self.size), (m, len(tail))))
            dist_parts.append(np.sqrt(np.einsum("ijk,ijk->ij", diff, diff)))
        idx, dist = np.concatenate(idx_parts, axis=1), np.concatenate(dist_parts, axis=1)
        if idx.shape[1] > k:
            part = np.argpartition(dist, k - 1, axis=1)[:, :k]
            idx, dist = np.take_along_axis(idx, part, 1), np.take_along_axis(dist, part, 1)
        order = np.argsort(dist, axis=1, kind="stable")
        return np.take_along_axis(idx, order, 1), np.take_along_axis(dist, order, 1)

    def weighted(self, first: int = 0) -> np.ndarray:
        """The points ``first, ..., size - 1`` in weighted coordinates (a view): ``(size - first, n)``."""
        return self._pts[first : self.size]

    def _nearest_one(self, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        best_i, best_d = -1, np.inf
        if self._tree is not None:
            best_d, best_i = self._tree.query(y)
        if self._indexed < self.size:
            diff = self._pts[self._indexed : self.size] - y
            d2 = np.einsum("ij,ij->i", diff, diff)
            j = int(np.argmin(d2))
            d = math.sqrt(d2[j])
            if d < best_d:
                best_i, best_d = self._indexed + j, d
        return np.array([best_i]), np.array([best_d])

    def within(self, q: np.ndarray, radius: float) -> tuple[np.ndarray, np.ndarray]:
        """All points within ``radius``: ``(indices, distances)``, nearest first."""
        y = self.w * q
        idx_parts, dist_parts = [], []
        if self._tree is not None:
            i = np.array(self._tree.query_ball_point(y, radius), dtype=int)
            if i.size:
                idx_parts.append(i)
                dist_parts.append(np.sqrt(np.sum((self._pts[i] - y) ** 2, axis=1)))
        if self._indexed < self.size:
            tail = self._pts[self._indexed : self.size]
            d = np.sqrt(np.sum((tail - y) ** 2, axis=1))
            keep = np.flatnonzero(d <= radius)
            idx_parts.append(keep + self._indexed)
            dist_parts.append(d[keep])
        if not idx_parts:
            return np.empty(0, dtype=int), np.empty(0)
        idx, dist = np.concatenate(idx_parts), np.concatenate(dist_parts)
        order = np.argsort(dist, kind="stable")
        return idx[order], dist[order]
