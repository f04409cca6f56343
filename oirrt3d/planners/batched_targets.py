"""The batched accelerator of :class:`~oirrt3d.planners.targets.ReferenceTargets`: the same
targets, computed for a batch at a time.

Done one at a time, an iteration's sample, nearest nodes, steering and cost bound are a dozen
small numpy calls, each costing more than a sphere robot's segment check. Done for a batch they
are a dozen calls per batch, and the results stay exact for the tree as it is when each target is
used:

* nodes added since the batch was drawn are compared with every unused target at once; the
  targets whose nearest set they change are recomputed (and re-checked) when they are next used;
* when the best cost falls, the targets outside the new, smaller informed set are dropped
  (:class:`~oirrt3d.planners.targets.SampleBatches`, shared with the reference);
* a new or pruned tree starts a new batch.

Two exceptions to the batch's upkeep: before a first path, in a small tree (k = 1), nearly every
iteration adds a node, so the targets are computed one by one from scans of the tree (each scan
for the next few targets, until the tree gains a node), from the same samples; and a planner may
let the stream pass over the targets that leave the tree as it is: those its cost bound would
reject and, for k = 1, those whose segment was checked ahead and found blocked.

With a checker whose batched segment check pays (``specs.batched_motions``), the first candidate
of the next ``window`` targets is checked in one call, ahead of use, once the tree has
``4 * window`` nodes (and of twice as many from ``8 * window`` nodes). A check whose target changes
before its use is spent for nothing; the window and the tree size bound that waste.

In R^n the stream works in weighted coordinates and Python floats, summing distances as ``cdist``
does, so it agrees with the reference to the last bit; in a space with rotations it asks the
space (``distances_to``, ``interpolate``, ``distance``), which the reference uses too.

Who may call what: one stream serves one planner, in the planner's thread.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import NamedTuple, cast

import numpy as np
from scipy.spatial.distance import cdist

from oirrt3d.planners.targets import SampleBatches, Target, extensions
from oirrt3d.planners.tree import Tree

MotionBatch = Callable[[np.ndarray, np.ndarray], np.ndarray]
_SCAN_AHEAD = 8  # rows scanned at once for targets computed afresh


class _Scan(NamedTuple):
    """Nearest nodes of the rows ``first, first + 1, ...`` of one batch (``points``), found by one
    scan of ``tree`` at ``size`` nodes: valid while all three are as they were.
    """

    points: np.ndarray
    tree: Tree
    size: int
    first: int
    nearest: list[int]
    d2: np.ndarray


def _distances(u: list[float], v: list[float], w: list[float]) -> tuple[float, float]:
    """Euclidean distances from ``u`` to ``v`` and to ``w`` in Python floats, summed in the order
    ``cdist`` sums (so the two agree to the last bit, which ``math.dist``'s more careful sum does
    not).
    """
    sv = sw = 0.0
    for x, y, z in zip(u, v, w, strict=True):
        dv, dw = x - y, x - z
        sv += dv * dv
        sw += dw * dw
    return math.sqrt(sv), math.sqrt(sw)


class TargetStream:
    """Batched targets for the iterations of a planner growing :class:`~oirrt3d.planners.tree.Tree`
    objects: the :class:`~oirrt3d.planners.targets.Targets` interface, answering as
    :class:`~oirrt3d.planners.targets.ReferenceTargets` would.

    Parameters
    ----------
    samples : SampleBatches
        Where the targets' points come from (the same as the reference's).
    start, goal : (n,) float
    step : float
        Longest extension (weighted distance).
    k : int
        Nearest nodes per target.
    check_motions : callable ``((m, n), (m, n)) -> (m,) bool``, optional
        A batched segment check (``FCLChecker.check_motions``); without one nothing is checked
        ahead and :attr:`Target.checked` is always None.
    window : int
        Targets prepared, and their first segments checked, at a time; twice as many once the
        tree has ``8 * window`` nodes (each check ahead wasted on a target that changes before
        its use is rarer in a larger tree, and each batched call's fixed cost is spread wider).
    fresh_below : int
        Tree size under which, for k = 1 before a first path, targets are computed one by one.
    """

    _ROW_ARRAYS = (
        "_points", "_is_goal", "_idx", "_dist", "_wpoints", "_kth_d2",
        "_parents", "_new", "_length", "_to_goal", "_from_start", "_least", "_stale", "_checked",
    )  # fmt: skip
    """Arrays with one row per target of the batch."""
    _WINDOW_ARRAYS = ("_parents", "_length", "_to_goal", "_from_start", "_checked")
    """Those :meth:`next` reads as lists, a window at a time."""

    def __init__(
        self,
        samples: SampleBatches,
        start: np.ndarray,
        goals: np.ndarray,
        step: float,
        k: int = 1,
        check_motions: MotionBatch | None = None,
        window: int = 32,
        fresh_below: int = 128,
    ) -> None:
        self.samples, self.sampler = samples, samples.sampler
        self.step, self.k = step, k
        self.check_motions, self.window, self.fresh_below = check_motions, window, fresh_below
        self.space = self.sampler.space
        self._euclidean = self.space.euclidean
        start = np.asarray(start, dtype=float)
        self._ends = np.vstack([np.asarray(goals, dtype=float).reshape(-1, len(start)), start])  # goals, start
        # R^n: targets and nodes in weighted coordinates, where distances are Euclidean
        self.w = self.sampler.w if self._euclidean else np.ones(self.sampler.n)
        *self._goals_w, self._start_w = (self._ends * self.w).tolist()
        n = self.sampler.n
        # The batch: which tree it is for, its size the rows' nearest sets reflect, the best cost.
        self._tree: Tree | None = None
        self._generation, self._size, self._cost = -1, 0, math.inf
        self._indexed = True  # the rows' nearest sets are kept (False while targets are computed afresh)
        self._scan: _Scan | None = None
        self._pos = 0  # the next row to hand out
        self._ready = 0  # rows [_pos, _ready) are computed and, with a batched check, checked
        # Rows [_window_start, _ready) as lists (:meth:`_prepare`): their least costs, and the rest
        # once one of them is handed out (None until then).
        self._window_start, self._window_least = 0, cast(list[float], [])
        self._window_lists: tuple | None = None
        # rows computed, and the tree then
        self._span, self._span_tree, self._span_size = window, cast(Tree | None, None), 0
        self._points = np.empty((0, n))
        self._is_goal = np.empty(0, dtype=bool)
        self._idx = np.empty((0, k), dtype=np.int64)
        self._dist = np.empty((0, k))
        self._wpoints = np.empty((0, n))  # targets in weighted coordinates (R^n; else the targets)
        self._kth_d2 = np.empty(0)  # squared distance to each target's k-th nearest node
        self._parents = np.empty((0, k), dtype=np.int64)  # _idx in the order the candidates are tried
        self._new = np.empty((0, k, n))
        self._length = self._to_goal = self._from_start = np.empty((0, k))
        self._least = np.empty(0)  # least cost-to-come + distance to the goal over a target's candidates
        self._stale = np.empty(0, dtype=bool)  # nearest set changed since the candidates were computed
        self._checked = np.empty(0, dtype=np.int8)  # first candidate's check: -1 not done, 0 / 1

    def next(
        self, tree: Tree, rng: np.random.Generator, cost: float, bound: float = math.inf, limit: int = 0
    ) -> tuple[Target | None, int]:
        """The next target for ``tree`` under best cost ``cost``, and the iterations passed over
        before it (see :meth:`oirrt3d.planners.targets.Targets.next`): up to ``limit`` targets
        none of whose candidates is within ``bound``, or (k = 1) whose one segment was checked
        ahead and found blocked, for a list lookup each instead of a Target and a loop.
        """
        passed = 0
        while True:
            if tree is not self._tree or tree.generation != self._generation or self._pos >= len(self._points):
                self._draw(tree, rng, cost)
            elif cost < self._cost:
                self._shrink(cost)
            r = self._pos
            if r >= len(self._points):
                return None, passed
            if self._fresh(tree, cost):
                self._pos += 1
                return self._fresh_target(tree, r), passed
            if not self._indexed:
                self._index(tree)
            if tree.size > self._size:
                self._absorb(tree)
            if r >= self._ready or self._stale[r]:
                self._prepare(tree, cost)
            o, least = r - self._window_start, self._window_least
            if passed < limit and least[o] >= bound:
                # This row and the prepared rows after it that fail too: the tree and the cost
                # stay as they are meanwhile, so only a row made stale on entry stops the run.
                end, stale, start = min(self._ready, r + limit - passed), self._stale, self._window_start
                j = r + 1
                while j < end and least[j - start] >= bound and not stale[j]:
                    j += 1
                passed += j - r
                self._pos = j
                continue
            if self._window_lists is None:
                rows = slice(self._window_start, self._ready)
                self._window_lists = tuple(getattr(self, name)[rows].tolist() for name in self._WINDOW_ARRAYS)
            parents, length, to_goal, from_start, checked = self._window_lists
            self._pos += 1
            target = Target(
                self._points[r],
                parents[o],
                self._new[r],
                length[o],
                to_goal[o],
                from_start[o],
                None if checked[o] < 0 else bool(checked[o]),
            )
            return target, passed

    # ------------------------------------------------------------------ internals
    def _draw(self, tree: Tree, rng: np.random.Generator, cost: float) -> None:
        self._tree, self._generation, self._size, self._cost = tree, tree.generation, tree.size, cost
        self._pos = self._ready = 0
        points, is_goal = self.samples.draw(rng, cost)
        m = len(points)
        self._points, self._is_goal = points, is_goal
        self._wpoints = points * self.w if self._euclidean else points
        self._stale = np.ones(m, dtype=bool)
        self._checked = np.full(m, -1, dtype=np.int8)
        if self._fresh(tree, cost):  # rows of the right length for :meth:`_shrink`, no nearest sets
            self._idx, self._dist, self._kth_d2 = np.zeros((m, 1), dtype=np.int64), np.zeros((m, 1)), np.zeros(m)
            self._indexed = False
            self._resize_candidates()
        else:
            self._index(tree)

    def _index(self, tree: Tree) -> None:
        """Find every row's nearest nodes afresh, and mark the rows for recomputation."""
        self._idx, self._dist = tree.nn.nearest_many(self._points, self.k)
        self._kth_d2 = self._dist[:, -1] ** 2
        self._size, self._indexed = tree.size, True
        self._resize_candidates()

    def _fresh(self, tree: Tree, cost: float) -> bool:
        """Compute targets one by one, from a scan of the tree? So for k = 1 before a first path
        in a tree under ``fresh_below`` nodes: there nearly every iteration adds a node, which
        would be compared with every waiting target and make some of them stale, and that upkeep
        costs more than a scan of a few dozen nodes.
        """
        return self.k == 1 and cost == math.inf and tree.size < self.fresh_below

    def _fresh_target(self, tree: Tree, r: int) -> Target:
        """Row ``r``'s target computed on its own against the whole tree (k = 1), as
        :func:`~oirrt3d.planners.targets.extensions` computes it, in Python floats.

        Its nearest node comes from one scan of the tree for the next few rows, kept until the
        tree gains a node: most iterations leave it as it is (their segments are blocked).
        """
        scan = self._scan
        if (
            scan is None
            or scan.points is not self._points  # a new batch, or rows dropped: other row numbers
            or scan.tree is not tree
            or scan.size != tree.size
            or not scan.first <= r < scan.first + len(scan.nearest)
        ):
            d2 = self._sq(self._wpoints[r : r + _SCAN_AHEAD], self._nodes(tree, 0))
            scan = self._scan = _Scan(self._points, tree, tree.size, r, d2.argmin(axis=1).tolist(), d2)
        o = r - scan.first
        i = scan.nearest[o]
        dist = math.sqrt(scan.d2[o, i])
        point, a = self._points[r], tree.points[i]
        new = point if dist <= self.step else self.space.interpolate(a, point, self.step / dist)
        if self._euclidean:
            wnew = (new * self.w).tolist()
            to_goal, from_start = _distances(wnew, self._goals_w[0], self._start_w)
            for g in self._goals_w[1:]:
                to_goal = min(to_goal, _distances(wnew, g, self._start_w)[0])
        else:
            to_goal = min(self.space.distance(new, g) for g in self._ends[:-1])
            from_start = self.space.distance(new, self._ends[-1])
        return Target(point, [i], new[None], [min(dist, self.step)], [to_goal], [from_start])

    def _shrink(self, cost: float) -> None:
        """Drop the unused samples outside the informed set of the new best cost."""
        self._cost = cost
        rest = slice(self._pos, len(self._points))
        inside = self.samples.inside(self._points[rest], self._is_goal[rest], cost)
        if inside.all():
            return
        keep = np.flatnonzero(inside) + self._pos
        for name in self._ROW_ARRAYS:
            setattr(self, name, getattr(self, name)[keep])
        self._ready = self._pos = 0  # the window's lists hold the old rows: prepare it afresh

    def _absorb(self, tree: Tree) -> None:
        """Bring the unused targets' nearest sets up to date with the nodes added since."""
        first, self._size, pos = self._size, tree.size, self._pos
        if self._idx.shape[1] < self.k:  # the tree had fewer than k nodes: query afresh
            self._idx, self._dist = tree.nn.nearest_many(self._points, self.k)
            self._kth_d2 = self._dist[:, -1] ** 2
            self._resize_candidates()
            return
        added = self._nodes(tree, first)  # (a, n); usually a single node
        if len(added) == 1:  # the usual case, without a min over one column
            d2 = self._sq(added, self._wpoints[pos:]).T  # (r, 1)
            changed = (d2[:, 0] < self._kth_d2[pos:]).nonzero()[0]
            if self.k == 1 and len(changed):  # the added node is the new nearest
                rows, d2_new = changed + pos, d2[changed, 0]
                self._idx[rows, 0], self._dist[rows, 0], self._kth_d2[rows] = first, np.sqrt(d2_new), d2_new
                self._stale[rows] = True
                return
        else:
            d2 = self._sq(self._wpoints[pos:], added)  # (r, a)
            changed = (d2.min(axis=1) < self._kth_d2[pos:]).nonzero()[0]
        if not len(changed):
            return
        rows = changed + pos
        if self.k == 1:
            j = d2[changed].argmin(axis=1)
            idx, dist = (first + j)[:, None], np.sqrt(d2[changed, j])[:, None]
        else:
            d_added = np.sqrt(d2[changed])
            idx = np.concatenate([self._idx[rows], np.broadcast_to(np.arange(first, tree.size), d_added.shape)], 1)
            dist = np.concatenate([self._dist[rows], d_added], 1)
            order = np.argsort(dist, axis=1, kind="stable")[:, : self.k]
            idx, dist = np.take_along_axis(idx, order, 1), np.take_along_axis(dist, order, 1)
        self._idx[rows], self._dist[rows], self._kth_d2[rows] = idx, dist, dist[:, -1] ** 2
        self._stale[rows] = True

    def _nodes(self, tree: Tree, first: int) -> np.ndarray:
        """The tree's nodes from ``first`` on, as :meth:`_sq` takes them."""
        return tree.nn.weighted(first) if self._euclidean else tree.points[first:]

    def _sq(self, a: np.ndarray, b: np.ndarray) -> np.ndarray:
        """Squared distances between the rows of ``a`` and of ``b``: ``(m, k)``."""
        if self._euclidean:
            return cdist(a, b, "sqeuclidean")
        return self.space.distances_to(a, b) ** 2

    def _resize_candidates(self) -> None:
        m, k = self._idx.shape
        self._parents = np.empty((m, k), dtype=np.int64)
        self._new = np.empty((m, k, self.sampler.n))
        self._length, self._to_goal, self._from_start = np.empty((m, k)), np.empty((m, k)), np.empty((m, k))
        self._least = np.empty(m)
        self._stale[:] = True

    def _prepare(self, tree: Tree, cost: float) -> None:
        """Compute the stale targets of the next window and check their first candidates.

        Each time the tree has not grown since the last window, twice as many rows as the time
        before (up to the batch) are computed, from the window on: a tree that gains no node
        makes no row stale, and where most targets end at the cost bound windows follow each other
        every few dozen iterations, each a dozen numpy calls for a few rows.
        """
        pos = self._pos
        width = self.window if tree.size < 8 * self.window else 2 * self.window
        grown = tree is not self._span_tree or tree.size != self._span_size
        self._span = width if grown else max(width, min(2 * self._span, self.samples.solved_batch))
        self._span_tree, self._span_size = tree, tree.size
        stale = np.flatnonzero(self._stale[pos : pos + self._span]) + pos
        if len(stale):
            self._candidates(tree, stale)
        window = np.arange(pos, min(pos + width, len(self._points)))
        self._ready = int(window[-1]) + 1
        # In a small tree most new nodes are nearer to some waiting target than its nearest node,
        # which would waste a check done ahead; from ``4 * window`` nodes on, few are.
        if self.check_motions is not None and tree.size >= 4 * self.window:
            self._check_ahead(tree, cost, window)
        # The window's rows as Python lists, for :meth:`next`: one conversion per window, not one
        # per target (most targets end at the planner's cost bound soon after), and none but the
        # least costs for a window passed over whole.
        self._window_start = int(window[0])
        least = self._least[window]
        if self.k == 1:  # a lone candidate known to be blocked leaves the tree as it is, like one at the bound
            least[self._checked[window] == 0] = math.inf
        self._window_least, self._window_lists = least.tolist(), None

    def _check_ahead(self, tree: Tree, cost: float, window: np.ndarray) -> None:
        """Check the first candidate segment of the window's targets in one batched call."""
        length, to_goal = self._length[window, 0], self._to_goal[window, 0]
        parents = self._parents[window, 0]
        # Only segments the planner would check: unchecked, within the cost bound, and not
        # reaching the goal (the planners treat those separately).
        bound = cost + self.sampler.tolerance
        todo = (self._checked[window] < 0) & (tree.cost[parents] + length + to_goal < bound)
        todo &= to_goal > self.sampler.tolerance
        rows = window[todo]
        if len(rows) and self.check_motions is not None:
            self._checked[rows] = self.check_motions(tree.points[parents[todo]], self._new[rows, 0])

    def _candidates(self, tree: Tree, rows: np.ndarray) -> None:
        """Steer from each of their nearest nodes toward the targets ``rows``."""
        parents, new, length, to_goal, from_start, come = extensions(
            tree, self._points[rows], self._idx[rows], self._dist[rows], self.step, self._ends
        )
        self._least[rows] = (come + to_goal).min(axis=1)
        self._parents[rows], self._new[rows], self._length[rows] = parents, new, length
        self._to_goal[rows], self._from_start[rows] = to_goal, from_start
        self._stale[rows] = False
        self._checked[rows] = -1
