"""An iteration's target: the sample, the nearest tree nodes and the extensions toward it.

Every planner iteration (the paper's Alg. 3 and Alg. 2) starts the same way: draw a target (a
goal with probability ``goal_bias``, one of the goal set's at random, else a uniform sample of
the informed set), find the ``k`` nearest tree nodes, and steer from each at most ``step``
toward it. :class:`ReferenceTargets` does
exactly that, one iteration at a time, and is the specification.
:class:`~oirrt3d.planners.batched_targets.TargetStream` is its accelerator behind the same
:class:`Targets` interface (``batched_targets=True``, the default): same targets, same runs,
fewer numpy calls. Both draw their samples through :class:`SampleBatches`, so a seed gives the
same samples either way.
"""

from __future__ import annotations

import math
from typing import NamedTuple, Protocol

import numpy as np

from oirrt3d.planners.tree import Tree
from oirrt3d.sampling import GoalSetSampler, InformedSampler


class Target(NamedTuple):
    """One iteration's target and its candidate extensions.

    With ``k > 1`` the candidates are ordered by cost-to-come, cheapest first, as the tree's costs
    were when the target was computed (only rewiring changes them, and the RRTs never rewire).

    Attributes
    ----------
    point : (n,) float
        The target (a sample, or a goal itself).
    parents : list of int
        Tree nodes to extend from (the ``k`` nearest).
    new : (k, n) float
        The configuration reached from each parent, at most ``step`` toward the target.
    length : list of float
        Weighted length of each extension: the cost-to-come of ``new`` is the parent's plus this.
    to_goal, from_start : list of float
        Weighted distance from each new configuration to the nearest goal, and from the start.
    checked : bool or None
        The segment check of the first candidate (``parents[0] -> new[0]``) when it was done
        already (the batched stream checks ahead), else None.
    """

    point: np.ndarray
    parents: list[int]
    new: np.ndarray
    length: list[float]
    to_goal: list[float]
    from_start: list[float]
    checked: bool | None = None


class Targets(Protocol):
    """Where a planner's iterations get their targets."""

    def next(
        self, tree: Tree, rng: np.random.Generator, cost: float, bound: float = math.inf, limit: int = 0
    ) -> tuple[Target | None, int]:
        """The next target for ``tree`` under best cost ``cost``, and how many iterations were
        passed over before it.

        An implementation may pass over up to ``limit`` iterations whose target would leave the
        tree as it is (every candidate at or above the cost ``bound``: cost-to-come plus distance
        to the goal; or, for k = 1, a segment already known blocked), counting them instead of
        returning them. The target is None when sampling found nothing (the informed set is a
        tiny part of what it draws from).
        """
        ...


class SampleBatches:
    """The targets' points, drawn ``batch`` at a time before a path exists and ``solved_batch``
    after it: a draw is ``rng.random(size) < goal_bias`` (goal slots), then the informed samples
    for the other slots, then (with several goals) which goal fills each goal slot.

    A new or pruned tree starts a new batch; when the best cost falls, the unused samples outside
    the new informed set are dropped, and the rest are uniform samples of the new set (rejection
    from a superset), as drawing afresh would give.
    """

    def __init__(
        self,
        sampler: InformedSampler | GoalSetSampler,
        goals: np.ndarray,
        goal_bias: float,
        batch: int = 64,
        solved_batch: int = 512,
    ) -> None:
        self.sampler, self.goal_bias = sampler, goal_bias
        self.goals = np.asarray(goals, dtype=float).reshape(-1, sampler.n)
        self.batch, self.solved_batch = batch, solved_batch

    def draw(self, rng: np.random.Generator, cost: float) -> tuple[np.ndarray, np.ndarray]:
        """A new batch: ``(points (m, n), is_goal (m,) bool)``. Slots whose sample the sampler did
        not find are left out, as a failed draw is.
        """
        goal_slot = rng.random(self.batch if cost == math.inf else self.solved_batch) < self.goal_bias
        samples = self.sampler.sample_many(rng, cost, int(np.count_nonzero(~goal_slot)))
        keep = goal_slot | (np.cumsum(~goal_slot) <= len(samples))
        is_goal = goal_slot[keep]
        points = np.empty((len(is_goal), self.sampler.n))
        if len(self.goals) == 1:
            points[is_goal] = self.goals[0]
        else:
            points[is_goal] = self.goals[rng.integers(len(self.goals), size=int(is_goal.sum()))]
        points[~is_goal] = samples
        return points, is_goal

    def inside(self, points: np.ndarray, is_goal: np.ndarray, cost: float) -> np.ndarray:
        """``(m,) bool``: which points a best cost of ``cost`` keeps."""
        return is_goal | (self.sampler.heuristic(points) <= cost + self.sampler.tolerance)


def extensions(
    tree: Tree, points: np.ndarray, idx: np.ndarray, dist: np.ndarray, step: float, ends: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Steer from each target's nearest nodes toward it, cheapest cost-to-come first.

    Parameters
    ----------
    tree : Tree
    points : (m, n) float
        Targets.
    idx, dist : (m, k) int, (m, k) float
        Their nearest nodes and weighted distances.
    step : float
    ends : (g + 1, n) float
        The goals, then the start.

    Returns
    -------
    parents (m, k) int, new (m, k, n) float, length, to_goal, from_start, come (m, k) float
        ``come`` is each candidate's cost-to-come.
    """
    n, space = points.shape[1], tree.space
    parent_pts = tree.points[idx]  # (m, k, n)
    toward = points[:, None, :]
    new = space.interpolate(parent_pts, toward, step / np.maximum(dist, step))
    np.copyto(new, toward, where=(dist <= step)[..., None])  # the target itself, not a rounding of it
    length = np.minimum(dist, step)
    if space.symmetric:
        to_ends = space.distances_to(new.reshape(-1, n), ends).reshape(*idx.shape, len(ends))
        to_goal, from_start = to_ends[..., :-1].min(axis=-1), to_ends[..., -1]
    else:  # each in the direction of motion
        flat = new.reshape(-1, n)
        to_goal = np.min([space.distances(flat, g) for g in ends[:-1]], axis=0).reshape(idx.shape)
        from_start = space.distances(ends[-1], flat).reshape(idx.shape)
    come = tree.cost[idx] + length
    if idx.shape[1] > 1:
        order = np.argsort(come, axis=1, kind="stable")
        idx, length, come = (np.take_along_axis(a, order, 1) for a in (idx, length, come))
        new = np.take_along_axis(new, order[..., None], 1)
        to_goal, from_start = np.take_along_axis(to_goal, order, 1), np.take_along_axis(from_start, order, 1)
    return idx, new, length, to_goal, from_start, come


class ReferenceTargets:
    """The plain iteration: one sample, its ``k`` nearest nodes, one steered extension each.

    Parameters
    ----------
    samples : SampleBatches
    start : (n,) float
    goals : (g, n) float
    step : float
        Longest extension (weighted distance).
    k : int
        Nearest nodes per target.
    """

    def __init__(self, samples: SampleBatches, start: np.ndarray, goals: np.ndarray, step: float, k: int = 1) -> None:
        self.samples, self.step, self.k = samples, step, k
        self._ends = np.vstack([np.reshape(goals, (-1, len(start))), start])
        self._tree: Tree | None = None
        self._generation, self._cost = -1, math.inf
        self._points, self._is_goal = np.empty((0, samples.sampler.n)), np.empty(0, dtype=bool)

    def next(
        self, tree: Tree, rng: np.random.Generator, cost: float, bound: float = math.inf, limit: int = 0
    ) -> tuple[Target | None, int]:
        """The next target; never passes over any (``bound`` and ``limit`` are the accelerator's)."""
        if tree is not self._tree or tree.generation != self._generation or not len(self._points):
            self._tree, self._generation, self._cost = tree, tree.generation, cost
            self._points, self._is_goal = self.samples.draw(rng, cost)
        elif cost < self._cost:
            self._cost = cost
            keep = self.samples.inside(self._points, self._is_goal, cost)
            self._points, self._is_goal = self._points[keep], self._is_goal[keep]
        if not len(self._points):
            return None, 0
        point, self._points, self._is_goal = self._points[0], self._points[1:], self._is_goal[1:]
        idx, dist = tree.nn.nearest_many(point[None], self.k)
        parents, new, length, to_goal, from_start, _ = extensions(tree, point[None], idx, dist, self.step, self._ends)
        return Target(
            point, parents[0].tolist(), new[0], length[0].tolist(), to_goal[0].tolist(), from_start[0].tolist()
        ), 0
