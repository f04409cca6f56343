"""Nearest-neighbour queries on a growing set of states under a state space's metric.

Points are stored as the space's Euclidean embedding (:meth:`~oirrt3d.space.StateSpace.embed`):
for a real vector space the points scaled by the weights, so the weighted distance is the
Euclidean one. For spaces with rotations the embedding's distances only bound the true ones from
below (``e <= d``, to the nearest of a state's stored copies: a rotation is stored as both its
quaternions), and every query is refined to be exact: the ``k`` nearest in the embedding give a
true distance ``r`` that the true ``k`` nearest cannot exceed, so a ball of radius ``r`` in the
embedding holds them all, and their true distances decide. Three
parts cover them, oldest first: a large ``scipy.spatial.cKDTree``, a small kd-tree over the points
added since the large one was built, and a short tail of the newest points, scanned directly. The
small kd-tree is rebuilt whenever the tail reaches ``min_tail`` points, and the large one once the
points outside it reach ``rebuild_fraction`` of it. A query is two kd-tree searches and a scan of
at most ``min_tail`` points whatever the size, and insertion stays amortised O(log n): without the
middle part the scan would grow with the set (5 % of 100k points is a 5,000-point scan).

A single nearest query under an inexact embedding (the RRTs' extension step) searches the
kd-trees only above ``scan_limit`` points: below it, one pass over the embedded rows bounds
every point from below, and the true metric is evaluated only where that bound does not rule a
point out. A kd-tree search costs more per call than such a scan of a few thousand rows, and
the answer is the same (tested).
"""

from __future__ import annotations

import itertools
from collections.abc import Callable

import numpy as np
from scipy.spatial import cKDTree
from scipy.spatial.distance import cdist

from oirrt3d.space import StateSpace

SPARE = 16
"""Candidates beyond k that a refined query takes from the embedding before it needs a ball."""
BRUTE_FORCE = 256
"""Up to this many points a refined single query computes every true distance instead."""
SCAN_LIMIT = 4096
"""Up to this many points a refined single query scans every embedded row instead of searching
the kd-trees (whose fixed cost per call exceeds a scan's until then)."""


class NearestNeighbours:
    """k-nearest and radius queries over points added one at a time.

    Not thread-safe: one tree's index, used by the thread that plans with it.

    Parameters
    ----------
    space : StateSpace
        Whose metric the queries use.
    capacity : int
        Initial storage; it doubles as needed.
    rebuild_fraction : float
        Rebuild the large kd-tree when the points outside it exceed this fraction of those inside.
    min_tail : int
        Rebuild the small kd-tree when this many points are outside both (below that a scan is
        cheaper than a rebuild).
    scan_limit : int
        Up to this many points a single nearest query under an inexact embedding (rotations)
        scans the embedded rows and computes true distances only where the embedding cannot rule
        a point out; 0 always searches the kd-trees. The answers are the same either way.
    """

    def __init__(
        self,
        space: StateSpace,
        capacity: int = 1024,
        rebuild_fraction: float = 0.1,
        min_tail: int = 128,
        scan_limit: int = SCAN_LIMIT,
    ):
        self.space = space
        # A query asks how far each stored state is from it along the space's motions: from the
        # stored state to the query (the same either way round in a symmetric space).
        self._distances: Callable[[np.ndarray, np.ndarray], np.ndarray] = space.distances
        self._distance: Callable[[np.ndarray, np.ndarray], float] = space.distance
        if not space.symmetric:
            self._distances = lambda q, stored: space.distances(stored, q)
            self._distance = lambda q, stored: space.distance(stored, q)
        self._embed, self._stored = space.embed, space.embed_stored
        self._exact = space.exact_embedding
        self._copies = c = space.embedding_copies  # embedded rows per stored state: row r is state r // c
        self._width = space.embed(np.zeros((1, space.dimension))).shape[1]
        self._pts = np.empty((capacity * c, self._width))
        # the states themselves, for the exact refinement (none needed when the embedding is exact)
        self._raw = np.empty((0 if self._exact else capacity, space.dimension))
        self.size = 0
        self._fraction = rebuild_fraction
        self._min_tail = min_tail
        self._scan_limit = scan_limit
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
        c = self._copies
        if (self.size + 1) * c > len(self._pts):
            self._pts = np.concatenate([self._pts, np.empty_like(self._pts)])
            if not self._exact:
                self._raw = np.concatenate([self._raw, np.empty_like(self._raw)])
        if c == 1:
            self._pts[self.size] = self._embed(q)
        else:
            self._pts[self.size * c : (self.size + 1) * c] = self._stored(q)
        if not self._exact:
            self._raw[self.size] = q
        self.size += 1
        if self.size - self._scanned > self._min_tail:
            self._rebuild()
        return self.size - 1

    def _kd(self, first: int, last: int) -> cKDTree:
        # A view, not a copy: rows below ``size`` are never written while a kd-tree is in use
        # (``reset`` drops them first), and a grown array leaves the old one to the kd-trees.
        # Sliding-midpoint splits build in half the time of median splits, with the same queries.
        c = self._copies
        return cKDTree(self._pts[first * c : last * c], copy_data=False, balanced_tree=False)

    def _rebuild(self) -> None:
        if self.size - self._indexed > self._fraction * self._indexed:
            self._large, self._small = self._kd(0, self.size), None
            self._indexed = self.size
        else:
            self._small = self._kd(self._indexed, self.size)
        self._scanned = self.size

    def _parts(self) -> list[tuple[cKDTree, int]]:
        """The kd-trees with the index of their first embedded row."""
        parts = []
        if self._large is not None:
            parts.append((self._large, 0))
        if self._small is not None:
            parts.append((self._small, self._indexed * self._copies))
        return parts

    def _tail(self) -> tuple[int, int]:
        """The embedded rows of the points in neither kd-tree: ``[first, last)``."""
        return self._scanned * self._copies, self.size * self._copies

    def nbytes(self) -> int:
        """Bytes of the stored points and the kd-trees (their index arrays and nodes: scipy's node
        struct is nine 8-byte fields).
        """
        kd = sum(t.indices.nbytes + 72 * t.size for t, _ in self._parts())
        return self._pts.nbytes + self._raw.nbytes + kd

    def reset(self, points: np.ndarray) -> None:
        """Replace the contents with ``points`` ``(m, n)``, indexed 0..m-1 in that order."""
        self.size = 0
        self._clear_index()
        c = self._copies
        if len(self._pts) < len(points) * c or np.shares_memory(self._pts, points):
            self._pts = np.empty((max(2 * len(points), 16) * c, self._width))
        self._pts[: len(points) * c] = self._stored(points)
        if not self._exact:
            self._raw = np.empty((len(self._pts) // c, self.space.dimension))
            self._raw[: len(points)] = points
        self.size = len(points)
        if self.size > self._min_tail:
            self._rebuild()

    def weighted(self, first: int = 0) -> np.ndarray:
        """The points ``first, ..., size - 1`` embedded (a view): ``(size - first, e)``; for a real
        vector space the weighted coordinates.
        """
        return self._pts[first * self._copies : self.size * self._copies]

    # ------------------------------------------------------------------ queries
    def nearest(self, q: np.ndarray, k: int = 1) -> tuple[np.ndarray, np.ndarray]:
        """The ``k`` nearest points: ``(indices (k',) int, distances (k',) float)``, nearest first,
        ``k' = min(k, size)``.
        """
        q = np.asarray(q, dtype=float)
        if k == 1 and not self._exact and self.size:  # the RRTs' question, without the batch's wrapping
            idx, dist = self._refined_one(q, None)
        else:
            idx, dist = self.nearest_many(q[None], k)
        return idx[0], dist[0]

    def nearest_many(self, qs: np.ndarray, k: int = 1) -> tuple[np.ndarray, np.ndarray]:
        """The ``k`` nearest points of each row of ``qs`` ``(m, n)``: ``(indices (m, k') int,
        distances (m, k') float)``, nearest first, ``k' = min(k, size)``.
        """
        qs = np.atleast_2d(np.asarray(qs, dtype=float))
        ys = self._embed(qs)
        k = min(k, self.size)
        if not self._exact:
            return self._refined(qs, ys, k)
        return self._nearest_embedded(ys, k)

    def _refined(self, qs: np.ndarray, ys: np.ndarray, k: int) -> tuple[np.ndarray, np.ndarray]:
        """Exact k nearest under the true metric (ties to the lower index). The embedding's nearest
        ``(k + SPARE)`` points' rows are candidates; when the last of them is, in the embedding,
        at least as far as the k-th best true distance among them, no other point can be nearer
        (every row of a point is at least as far as its nearest, and that one bounds ``d`` from
        below); otherwise a ball of that radius in the embedding collects every contender.
        """
        if len(qs) == 1 and k == 1:
            return self._refined_one(qs[0], ys[0])
        c = self._copies
        m = min(self.size, k + SPARE) * c
        rows, d_e = self._nearest_embedded(ys, m)
        cand = rows // c
        true = self._distances(qs[:, None, :], self._raw[cand])  # (queries, m)
        order = np.lexsort((cand, true), axis=1)
        cand, true = np.take_along_axis(cand, order, 1), np.take_along_axis(true, order, 1)
        if c > 1:  # a point's other rows: the same point again, adjacent after the sort
            twin = np.zeros(cand.shape, dtype=bool)
            twin[:, 1:] = cand[:, 1:] == cand[:, :-1]
            keep = np.argsort(twin, axis=1, kind="stable")
            cand, true = np.take_along_axis(cand, keep, 1), np.take_along_axis(true, keep, 1)
        out_i, out_d = cand[:, :k].copy(), true[:, :k].copy()
        if m < self.size * c:
            rows = np.flatnonzero(d_e[:, -1] < out_d[:, -1])
            if len(rows):
                owner, found = self._balls_points(ys[rows], out_d[rows, -1] * (1.0 + 1e-12))
                d = self._distances(qs[rows[owner]], self._raw[found])
                # Each ball holds its row's k candidates: sorted by row, then distance, then index,
                # a row's first k entries are its answer.
                order = np.lexsort((found, d, owner))
                owner, found, d = owner[order], found[order], d[order]
                starts = np.searchsorted(owner, np.arange(len(rows)))
                keep = np.arange(len(owner)) - starts[owner] < k
                out_i[rows] = found[keep].reshape(len(rows), k)
                out_d[rows] = d[keep].reshape(len(rows), k)
        return out_i, out_d

    def _refined_one(self, q: np.ndarray, y: np.ndarray | None) -> tuple[np.ndarray, np.ndarray]:
        """:meth:`_refined` for one query ``q`` (embedded: ``y``, None to embed it here) and
        k = 1, the RRTs' usual question, with fewer numpy calls: each kd-tree's nearest
        ``(1 + SPARE)`` points' rows and the tail are the candidates, and a ball is needed only
        when a kd-tree's last candidate is nearer in the embedding than the best true distance.
        Up to ``scan_limit`` points, :meth:`_scanned_one` answers instead.
        """
        distances, c = self._distances, self._copies
        if self.size <= BRUTE_FORCE:
            d = distances(q, self._raw[: self.size])
            i = int(np.argmin(d))
            return np.array([[i]]), np.array([[d[i]]])
        if self.size <= self._scan_limit:
            return self._scanned_one(q, y)
        if y is None:
            y = self._embed(q)
        cand, bound = [], np.inf
        for tree, first in self._parts():
            m = min((1 + SPARE) * c, tree.n)
            d_e, i = tree.query(y, k=m)
            cand.append((i + first) // c)
            if m < tree.n:
                bound = min(bound, float(d_e[-1]))
        if self._scanned < self.size:
            cand.append(np.arange(self._scanned, self.size))
        idx = np.concatenate(cand)
        d = distances(q, self._raw[idx])
        if bound < float(d.min()):
            idx = self._ball_points(y, float(d.min()) * (1.0 + 1e-12))
            d = distances(q, self._raw[idx])
        return _closest(idx, d)

    def _scanned_one(self, q: np.ndarray, y: np.ndarray | None) -> tuple[np.ndarray, np.ndarray]:
        """:meth:`_refined_one` by a scan: the embedded distance to every row, the true distance
        ``d0`` of the point nearest in the embedding, then the true distances of the points with
        a row within ``d0`` in the embedding (the embedding bounds them from below, so no other
        point can be nearer). Ties go to the lower index.
        """
        c = self._copies
        if y is None:
            y = self._embed(q)
        e = cdist(y[None], self._pts[: self.size * c], "sqeuclidean")[0]
        row = int(e.argmin())
        d0 = self._distance(q, self._raw[row // c])
        cand = np.flatnonzero(e <= max(float(e[row]), (d0 * (1.0 + 1e-12)) ** 2)) // c
        return _closest(cand, self._distances(q, self._raw[cand]))

    def _nearest_embedded(self, ys: np.ndarray, k: int) -> tuple[np.ndarray, np.ndarray]:
        """The k nearest embedded rows of embedded queries ``ys`` (for one copy per point, the
        points themselves): ``(rows (m, k), embedded distances (m, k))``.
        """
        if k == 1:
            return self._nearest_one(ys)
        m = len(ys)
        idx_parts, dist_parts = [], []
        parts = self._parts()
        first_tail, last_tail = self._tail()
        for tree, first in parts:
            d, i = tree.query(ys, k=min(k, tree.n))
            idx_parts.append(np.reshape(i, (m, -1)) + first)
            dist_parts.append(np.reshape(d, (m, -1)))
        if len(parts) == 1 and first_tail == last_tail and idx_parts[0].shape[1] == k:
            return idx_parts[0], dist_parts[0]  # one kd-tree's answer, sorted already
        if first_tail < last_tail:
            tail = self._pts[first_tail:last_tail]
            idx_parts.append(np.broadcast_to(np.arange(first_tail, last_tail), (m, len(tail))))
            dist_parts.append(cdist(ys, tail))
        idx, dist = np.concatenate(idx_parts, axis=1), np.concatenate(dist_parts, axis=1)
        if idx.shape[1] > k:
            part = np.argpartition(dist, k - 1, axis=1)[:, :k]
            idx, dist = np.take_along_axis(idx, part, 1), np.take_along_axis(dist, part, 1)
        order = np.argsort(dist, axis=1, kind="stable")
        return np.take_along_axis(idx, order, 1), np.take_along_axis(dist, order, 1)

    def _nearest_one(self, ys: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """:meth:`_nearest_embedded` with k = 1: the minimum over the parts, without the general
        case's concatenation and sorts (which cost the RRTs' batches more than the kd-tree
        searches). A tie between parts goes to the earlier part.
        """
        found = []  # (distances, rows) of each part's nearest row
        for tree, first in self._parts():
            d, i = tree.query(ys, k=1)
            found.append((d, i + first))
        first_tail, last_tail = self._tail()
        if first_tail < last_tail:
            d_tail = cdist(ys, self._pts[first_tail:last_tail])
            j = d_tail.argmin(axis=1)
            found.append((d_tail[np.arange(len(ys)), j], j + first_tail))
        best_d, best_i = found[0]
        for d, i in found[1:]:
            closer = d < best_d
            best_d, best_i = np.where(closer, d, best_d), np.where(closer, i, best_i)
        return best_i.astype(np.int64)[:, None], best_d[:, None]

    def within(self, q: np.ndarray, radius: float) -> tuple[np.ndarray, np.ndarray]:
        """All points within ``radius``: ``(indices, distances)``, nearest first."""
        y = self._embed(q)
        idx = self._ball(y, radius) if self._exact else self._ball_points(y, radius)
        if not len(idx):
            return idx, np.empty(0)
        if self._exact:
            dist = cdist(y[None], self._pts[idx])[0]
        else:
            dist = self._distances(q, self._raw[idx])
            keep = dist <= radius
            idx, dist = idx[keep], dist[keep]
        order = np.lexsort((idx, dist))
        return idx[order], dist[order]

    def _ball(self, y: np.ndarray, radius: float) -> np.ndarray:
        """The embedded rows within ``radius`` of ``y`` (unsorted)."""
        # Python lists until the end: the hits are few, and numpy calls on them cost more.
        hits: list[int] = []
        for tree, first in self._parts():
            found = tree.query_ball_point(y, radius, return_sorted=False)
            hits.extend(found if first == 0 else [i + first for i in found])
        first_tail, last_tail = self._tail()
        if first_tail < last_tail:
            d_tail = cdist(y[None], self._pts[first_tail:last_tail])[0]
            hits.extend((np.flatnonzero(d_tail <= radius) + first_tail).tolist())
        return np.array(hits, dtype=np.int64)

    def _balls_points(self, ys: np.ndarray, radii: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """:meth:`_ball_points` of many embedded queries ``ys (m, e)`` at once, each with its own
        radius ``radii (m,)``: ``(owner (h,) int, points (h,) int)``, each pair once, ``owner``
        the query's row.
        """
        owners, rows = [], []
        for tree, first in self._parts():
            found = tree.query_ball_point(ys, radii, return_sorted=False)
            owners.append(np.repeat(np.arange(len(ys)), [len(f) for f in found]))
            rows.append(np.fromiter(itertools.chain.from_iterable(found), dtype=np.int64) + first)
        first_tail, last_tail = self._tail()
        if first_tail < last_tail:
            r, j = np.nonzero(cdist(ys, self._pts[first_tail:last_tail]) <= radii[:, None])
            owners.append(r)
            rows.append(j + first_tail)
        owner, point = np.concatenate(owners), np.concatenate(rows) // self._copies
        if self._copies > 1:  # a point's copies found twice count once
            pairs = _distinct(owner * self.size + point)
            owner, point = pairs // self.size, pairs % self.size
        return owner, point

    def _ball_points(self, y: np.ndarray, radius: float) -> np.ndarray:
        """The points one of whose rows is within ``radius`` of ``y``: sorted, each once."""
        rows = self._ball(y, radius)
        return _distinct(rows // self._copies) if self._copies > 1 else rows


def _closest(idx: np.ndarray, d: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The candidate of ``idx (m,)`` nearest by ``d (m,)``, a tie to the lower index, as a single
    query's answer: ``(index (1, 1), distance (1, 1))``.
    """
    best = float(d.min())
    return np.array([[int(idx[d == best].min())]]), np.array([[best]])


def _distinct(values: np.ndarray) -> np.ndarray:
    """The distinct values of ``values (h,) int``, sorted: ``np.unique`` by a sort (numpy 2's
    unique hashes, and takes several times longer on these arrays).
    """
    out = np.sort(values)
    return out[np.concatenate([[True], out[1:] != out[:-1]])] if len(out) else out
