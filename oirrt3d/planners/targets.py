"""Sampling targets drawn in batches, each with its nearest tree nodes and steered candidates.

A planner's iteration draws a target (the goal with probability ``goal_bias``, else an informed
sample), finds the nearest tree nodes, steers toward the target and bounds the cost of the result.
Done one at a time, these are a dozen small numpy calls per iteration, which cost far more than the
collision check that follows. Done for a batch they are a dozen calls per batch, and the results stay
exact for the current tree:

* nodes added since the batch was drawn are compared with every unused target at once, and the
  targets whose nearest set they change are recomputed;
* when the best cost falls, the targets outside the new, smaller informed set are dropped: the rest
  are then uniform samples of the new set (rejection from a superset), as drawing afresh would give;
* a new or pruned tree starts a new batch.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from oirrt3d.planners.tree import Tree
from oirrt3d.sampling import InformedSampler
from oirrt3d.space import ConfigurationSpace


class Target(NamedTuple):
    """One iteration's target and its candidate extensions.

    With ``k > 1`` the candidates are ordered by cost-to-come, cheapest first, as the tree's costs
    were when the target was computed (only rewiring changes them, and the RRTs never rewire).

    Attributes
    ----------
    point : (n,) float
        The target (a sample, or the goal itself).
    parents : list of int
        Tree nodes to extend from (the ``k`` nearest).
    new : (k, n) float
        The configuration reached from each parent, at most ``step`` toward the target.
    length : list of float
        Weighted length of each extension: the cost-to-come of ``new`` is the parent's plus this.
    to_goal, from_start : list of float
        Weighted distance from each new configuration to the goal, and from the start.
    """

    point: np.ndarray
    parents: list[int]
    new: np.ndarray
    length: list[float]
    to_goal: list[float]
    from_start: list[float]


class TargetStream:
    """Targets for the iterations of a planner growing ``Tree`` objects.

    Parameters
    ----------
    space : ConfigurationSpace
    sampler : InformedSampler
    goal : (n,) float
    goal_bias : float
        Share of targets that are the goal.
    step : float
        Longest extension (weighted distance).
    k : int
        Nearest nodes per target.
    batch : int
        Targets drawn at a time. Larger batches spread the numpy calls over more iterations but
        recompute more targets as the tree grows under them.
    """

    def __init__(
        self,
        space: ConfigurationSpace,
        sampler: InformedSampler,
        goal: np.ndarray,
        goal_bias: float,
        step: float,
        k: int = 1,
        batch: int = 64,
    ) -> None:
        self.space, self.sampler, self.goal = space, sampler, np.asarray(goal, dtype=float)
        self.goal_bias, self.step, self.k, self.batch = goal_bias, step, k, batch
        self.w = space.weights
        self._tree: Tree | None = None
        self._generation = -1
        self._size = 0
        self._cost = math.inf
        self._pos = 0
        self._points = np.empty((0, space.dimension))
        self._is_goal = np.empty(0, dtype=bool)
        self._idx = np.empty((0, k), dtype=np.int64)
        self._dist = np.empty((0, k))
        self._wpoints = np.empty((0, space.dimension))  # targets in weighted coordinates
        self._kth2 = np.empty(0)  # squared distance to each target's k-th nearest node
        self._rows: list[Target] = []

    def next(self, tree: Tree, rng: np.random.Generator, cost: float) -> Target | None:
        """The next target for ``tree`` under best cost ``cost``; None when sampling found nothing
        (the informed set is a tiny part of what it draws from)."""
        if tree is not self._tree or tree.generation != self._generation or self._pos >= len(self._rows):
            self._draw(tree, rng, cost)
        elif cost < self._cost:
            self._shrink(tree, cost)
        if self._pos >= len(self._rows):
            return None
        if tree.size > self._size:
            self._absorb(tree)
        self._pos += 1
        return self._rows[self._pos - 1]

    # ------------------------------------------------------------------ internals
    def _draw(self, tree: Tree, rng: np.random.Generator, cost: float) -> None:
        self._tree, self._generation, self._size, self._cost, self._pos = tree, tree.generation, tree.size, cost, 0
        goal_slot = rng.random(self.batch) < self.goal_bias
        samples = self.sampler.sample_many(rng, cost, int(np.count_nonzero(~goal_slot)))
        # Slots whose sample was not found are left out, as a failed draw is.
        keep = goal_slot | (np.cumsum(~goal_slot) <= len(samples))
        points = np.empty((int(np.count_nonzero(keep)), self.space.dimension))
        is_goal = goal_slot[keep]
        points[is_goal] = self.goal
        points[~is_goal] = samples
        self._set_rows(tree, points, is_goal, *tree.nn.nearest_many(points, self.k))

    def _set_rows(self, tree: Tree, points, is_goal, idx, dist) -> None:
        self._points, self._is_goal, self._idx, self._dist = points, is_goal, idx, dist
        self._wpoints, self._kth2 = points * self.w, dist[:, -1] ** 2
        self._rows = self._candidates(tree, points, idx, dist)

    def _shrink(self, tree: Tree, cost: float) -> None:
        """Drop the unused samples outside the informed set of the new best cost."""
        self._cost = cost
        rest = slice(self._pos, len(self._rows))
        points, is_goal = self._points[rest], self._is_goal[rest]
        inside = is_goal | (self.sampler.heuristic(points) <= cost + self.sampler.tolerance)
        if inside.all():
            return
        keep = np.flatnonzero(inside)
        rows = self._rows[rest]
        self._points, self._is_goal = points[keep], is_goal[keep]
        self._idx, self._dist = self._idx[rest][keep], self._dist[rest][keep]
        self._wpoints, self._kth2 = self._wpoints[rest][keep], self._kth2[rest][keep]
        self._rows = [rows[i] for i in keep]
        self._pos = 0

    def _absorb(self, tree: Tree) -> None:
        """Bring the unused targets up to date with the nodes added since they were computed."""
        first, self._size, pos = self._size, tree.size, self._pos
        if pos >= len(self._rows):
            return
        if self._idx.shape[1] < self.k:  # the tree had fewer than k nodes: query afresh
            self._set_rows(tree, self._points, self._is_goal, *tree.nn.nearest_many(self._points, self.k))
            return
        added = tree.nn.weighted(first)  # (a, n); usually a single node
        if len(added) == 1:
            diff = self._wpoints[pos:] - added[0]
            d2 = np.einsum("ij,ij->i", diff, diff)[:, None]
        else:
            diff = self._wpoints[pos:, None, :] - added[None, :, :]
            d2 = np.einsum("ija,ija->ij", diff, diff)  # (r, a)
        changed = np.flatnonzero(d2.min(axis=1) < self._kth2[pos:])
        if not len(changed):
            return
        rows = changed + pos
        d_added = np.sqrt(d2[changed])
        idx = np.concatenate([self._idx[rows], np.broadcast_to(np.arange(first, tree.size), d_added.shape)], 1)
        dist = np.concatenate([self._dist[rows], d_added], 1)
        order = np.argsort(dist, axis=1, kind="stable")[:, : self.k]
        idx, dist = np.take_along_axis(idx, order, 1), np.take_along_axis(dist, order, 1)
        self._idx[rows], self._dist[rows], self._kth2[rows] = idx, dist, dist[:, -1] ** 2
        for r, t in zip(rows.tolist(), self._candidates(tree, self._points[rows], idx, dist), strict=True):
            self._rows[r] = t

    def _candidates(self, tree: Tree, points: np.ndarray, idx: np.ndarray, dist: np.ndarray) -> list[Target]:
        """Steer from each of its nearest nodes toward every target: ``points (m, n)``, ``idx, dist (m, k)``."""
        step = self.step
        parent_pts = tree.points[idx]  # (m, k, n)
        with np.errstate(divide="ignore", invalid="ignore"):
            frac = np.where(dist > step, step / dist, 1.0)
        toward = points[:, None, :]
        new = np.where((dist <= step)[..., None], toward, parent_pts + frac[..., None] * (toward - parent_pts))
        length = np.minimum(dist, step)
        g, st = self.w * (new - self.goal), self.w * (new - self.sampler.start)
        to_goal = np.sqrt(np.einsum("...i,...i->...", g, g))
        from_start = np.sqrt(np.einsum("...i,...i->...", st, st))
        if idx.shape[1] > 1:  # the cheapest cost-to-come first
            order = np.argsort(tree.cost[idx] + length, axis=1, kind="stable")
            idx, length = np.take_along_axis(idx, order, 1), np.take_along_axis(length, order, 1)
            new = np.take_along_axis(new, order[..., None], 1)
            to_goal, from_start = np.take_along_axis(to_goal, order, 1), np.take_along_axis(from_start, order, 1)
        return [
            Target(p, i, q, c, g, s)
            for p, i, q, c, g, s in zip(
                points, idx.tolist(), new, length.tolist(), to_goal.tolist(), from_start.tolist(), strict=True
            )
        ]
