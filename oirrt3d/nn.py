"""Nearest-neighbour queries on a growing set of configurations under the weighted metric.

Points are stored scaled by the weights, so the weighted distance is the Euclidean one. Three
parts cover them, oldest first: a large ``scipy.spatial.cKDTree``, a small kd-tree over the points
added since the large one was built, and a short tail of the newest points, scanned directly. The
small kd-tree is rebuilt whenever the tail reaches ``min_tail`` points, and the large one once the
points outside it reach ``rebuild_fraction`` of it. A query is two kd-tree searches and a scan of
at most ``min_tail`` points whatever the size, and insertion stays amortised O(log n): without the
middle part the scan would grow with the set (5 % of 100k points is a 5,000-point scan).
"""

from __future__ import annotations

import numpy as np
from scipy.spatial import cKDTree
from scipy.spatial.distance import cdist


class NearestNeighbours:
    """k-nearest and radius queries over points added one at a time.

    Parameters
    ----------
    weights : (n,) float
        The metric's weights.
    capacity : int
        Initial storage; it doubles as needed.
    rebuild_fraction : float
        Rebuild the large kd-tree when the points outside it exceed this fraction of those inside.
    min_tail : int
        Rebuild the small kd-tree when this many points are outside both (below that a scan is
        cheaper than a rebuild).
    """

    def __init__(self, weights: np.ndarray, capacity: int = 1024, rebuild_fraction: float = 0.1, min_tail: int = 128):
        self.w = np.asarray(weights, dtype=float)
        self._pts = np.empty((capacity, self.w.shape[0]))
        self.size = 0
        self._fraction = rebuild_fraction
        self._min_tail = min_tail
        self._clear_index()

    def _clear_index(self) -> None:
        self._large: cKDTree | None = None
        self._small: cKDTree | None = None
        self._indexed = 0  # the large kd-tree covers [0, _indexed)
        self._scanned = 0  # the small one covers [_indexed, _scanned); the tail is [_scanned, size)

    def __len__(self) -> int:
        return self.size

    def add(self, q: np.ndarray) -> int:
        """Add a configuration; returns its index (0, 1, 2, ...)."""
        if self.size == len(self._pts):
            self._pts = np.concatenate([self._pts, np.empty_like(self._pts)])
        self._pts[self.size] = self.w * q
        self.size += 1
        if self.size - self._scanned > self._min_tail:
            self._rebuild()
        return self.size - 1

    def _kd(self, first: int, last: int) -> cKDTree:
        # A view, not a copy: rows below ``size`` are never written while a kd-tree is in use
        # (``reset`` drops them first), and a grown array leaves the old one to the kd-trees.
        # Sliding-midpoint splits build in half the time of median splits, with the same queries.
        return cKDTree(self._pts[first:last], copy_data=False, balanced_tree=False)

    def _rebuild(self) -> None:
        if self.size - self._indexed > self._fraction * self._indexed:
            self._large, self._small = self._kd(0, self.size), None
            self._indexed = self.size
        else:
            self._small = self._kd(self._indexed, self.size)
        self._scanned = self.size

    def _parts(self) -> list[tuple[cKDTree, int]]:
        """The kd-trees with the index of their first point."""
        parts = []
        if self._large is not None:
            parts.append((self._large, 0))
        if self._small is not None:
            parts.append((self._small, self._indexed))
        return parts

    def nbytes(self) -> int:
        """Bytes of the stored points and the kd-trees (their index arrays and nodes: scipy's node
        struct is nine 8-byte fields).
        """
        kd = sum(t.indices.nbytes + 72 * t.size for t, _ in self._parts())
        return self._pts.nbytes + kd

    def reset(self, points: np.ndarray) -> None:
        """Replace the contents with ``points`` ``(m, n)``, indexed 0..m-1 in that order."""
        self.size = 0
        self._clear_index()
        if len(self._pts) < len(points) or np.shares_memory(self._pts, points):
            self._pts = np.empty((max(2 * len(points), 16), self.w.shape[0]))
        self._pts[: len(points)] = self.w * points
        self.size = len(points)
        if self.size > self._min_tail:
            self._rebuild()

    def weighted(self, first: int = 0) -> np.ndarray:
        """The points ``first, ..., size - 1`` in weighted coordinates (a view): ``(size - first, n)``."""
        return self._pts[first : self.size]

    # ------------------------------------------------------------------ queries
    def nearest(self, q: np.ndarray, k: int = 1) -> tuple[np.ndarray, np.ndarray]:
        """The ``k`` nearest points: ``(indices (k',) int, distances (k',) float)``, nearest first,
        ``k' = min(k, size)``.
        """
        idx, dist = self.nearest_many(np.asarray(q, dtype=float)[None], k)
        return idx[0], dist[0]

    def nearest_many(self, qs: np.ndarray, k: int = 1) -> tuple[np.ndarray, np.ndarray]:
        """The ``k`` nearest points of each row of ``qs`` ``(m, n)``: ``(indices (m, k') int,
        distances (m, k') float)``, nearest first, ``k' = min(k, size)``.
        """
        ys = np.atleast_2d(qs) * self.w
        k = min(k, self.size)
        if k == 1:
            return self._nearest_one(ys)
        m = len(ys)
        idx_parts, dist_parts = [], []
        parts = self._parts()
        for tree, first in parts:
            d, i = tree.query(ys, k=min(k, tree.n))
            idx_parts.append(np.reshape(i, (m, -1)) + first)
            dist_parts.append(np.reshape(d, (m, -1)))
        if len(parts) == 1 and self._scanned == self.size and idx_parts[0].shape[1] == k:
            return idx_parts[0], dist_parts[0]  # one kd-tree's answer, sorted already
        if self._scanned < self.size:
            tail = self._pts[self._scanned : self.size]
            idx_parts.append(np.broadcast_to(np.arange(self._scanned, self.size), (m, len(tail))))
            dist_parts.append(cdist(ys, tail))
        idx, dist = np.concatenate(idx_parts, axis=1), np.concatenate(dist_parts, axis=1)
        if idx.shape[1] > k:
            part = np.argpartition(dist, k - 1, axis=1)[:, :k]
            idx, dist = np.take_along_axis(idx, part, 1), np.take_along_axis(dist, part, 1)
        order = np.argsort(dist, axis=1, kind="stable")
        return np.take_along_axis(idx, order, 1), np.take_along_axis(dist, order, 1)

    def _nearest_one(self, ys: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """:meth:`nearest_many` with k = 1 for weighted ``ys``: the minimum over the parts, without
        the general case's concatenation and sorts (which cost the RRTs' batches more than the
        kd-tree searches). A tie between parts goes to the earlier part.
        """
        found = []  # (distances, indices) of each part's nearest point
        for tree, first in self._parts():
            d, i = tree.query(ys, k=1)
            found.append((d, i + first))
        if self._scanned < self.size:
            d_tail = cdist(ys, self._pts[self._scanned : self.size])
            j = d_tail.argmin(axis=1)
            found.append((d_tail[np.arange(len(ys)), j], j + self._scanned))
        best_d, best_i = found[0]
        for d, i in found[1:]:
            closer = d < best_d
            best_d, best_i = np.where(closer, d, best_d), np.where(closer, i, best_i)
        return best_i.astype(np.int64)[:, None], best_d[:, None]

    def within(self, q: np.ndarray, radius: float) -> tuple[np.ndarray, np.ndarray]:
        """All points within ``radius``: ``(indices, distances)``, nearest first."""
        y = self.w * q
        # Python lists until the end: the hits are few, and numpy calls on them cost more.
        hits: list[int] = []
        for tree, first in self._parts():
            found = tree.query_ball_point(y, radius, return_sorted=False)
            hits.extend(found if first == 0 else [i + first for i in found])
        if self._scanned < self.size:
            d_tail = cdist(y[None], self._pts[self._scanned : self.size])[0]
            hits.extend((np.flatnonzero(d_tail <= radius) + self._scanned).tolist())
        if not hits:
            return np.empty(0, dtype=np.int64), np.empty(0)
        idx = np.array(hits, dtype=np.int64)
        dist = cdist(y[None], self._pts[idx])[0]
        order = np.argsort(dist, kind="stable")
        return idx[order], dist[order]
