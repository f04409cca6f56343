"""The informed RRT* (Gammell et al. 2014; the paper's Alg. 2 with Alg. 4's informed sampling).

One tree for the whole run: steer toward an informed sample from the nearest node, choose the
cheapest collision-free parent among the neighbours (cheapest first, so usually one check), rewire
the neighbours through the new node, and prune the tree each time the best cost has dropped by
``prune_threshold``: nodes whose admissible estimate ``d(start, v) + d(v, goal)`` exceeds the best
cost are removed unless a descendant is kept.

Neighbourhood: the r-disc of Karaman & Frazzoli (2011), as OMPL writes it,
``r = min(step, rewire_factor * (2 (1 + 1/d) mu / zeta_d)^(1/d) * (log n / n)^(1/d))``, with ``mu``
the measure of the informed set (weighted coordinates) rather than of the whole space once a
solution exists. The r-disc shrinks with the informed set, which is what makes it the natural
companion of informed sampling; the k-nearest alternative
(``k = ceil(rewire_factor * e * (1 + 1/d) * log n)``, the RRG constant) is available as
``neighbourhood = "k-nearest"``.

``first_tree = "connect"`` finds the first path with RRT-Connect's two trees instead (see
:mod:`oirrt3d.planners.rrt`) and starts the one tree from that path: where one tree needs
thousands of iterations to leave a narrow start (an arm reaching into a shelf), two find a path
in a few hundred, and from then on the run is the informed RRT*'s.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from oirrt3d.planners.base import Planner, TreeOptions, default_step
from oirrt3d.planners.tree import Tree
from oirrt3d.problem import Problem
from oirrt3d.sampling import unit_ball_volume


@dataclass(frozen=True)
class InformedRRTStarOptions(TreeOptions):
    """Options of I-RRT*: the first path's (``first``: with RRT-Connect's two trees their path
    seeds the one tree) and the trees' (:class:`~oirrt3d.planners.base.TreeOptions`), then
    these.

    Attributes
    ----------
    rewire_factor : float
        Multiplies the neighbourhood constant (1.1 as in OMPL).
    neighbourhood : {"radius", "k-nearest"}
    prune_threshold : float
        Prune when the best cost fell by this fraction since the last prune (0.05 as in OMPL).
    """

    rewire_factor: float = 1.1
    neighbourhood: str = "radius"
    prune_threshold: float = 0.05

    def __post_init__(self) -> None:
        super().__post_init__()
        if not self.rewire_factor > 0:
            raise ValueError(f"rewire_factor: expected a positive number, got {self.rewire_factor!r}")
        if self.neighbourhood not in ("radius", "k-nearest"):
            raise ValueError(f"neighbourhood: expected 'radius' or 'k-nearest', got {self.neighbourhood!r}")
        if not 0.0 <= self.prune_threshold < 1.0:
            raise ValueError(f"prune_threshold: expected a number in [0, 1), got {self.prune_threshold!r}")


class InformedRRTStar(Planner):
    """I-RRT*; see the module docstring."""

    name = "I-RRT*"

    def __init__(self, problem: Problem, options: InformedRRTStarOptions | None = None, optimiser=None) -> None:
        self.options = options or InformedRRTStarOptions()
        super().__init__(problem, optimiser)
        self._one_way_check(self.options.first.tree)
        self.step = self.options.step_size or default_step(problem)
        self.tree = Tree(self.space, problem.start)
        self.targets = self._targets(self.options.goal_bias, self.step, 1, self.options.batched_targets)
        d = self.space.tangent_dimension
        self._k_rrg = self.options.rewire_factor * math.e * (1.0 + 1.0 / d)
        self._set_measure(self.space.measure)

    def _set_measure(self, measure: float) -> None:
        d = self.space.tangent_dimension
        self._r_rrt = self.options.rewire_factor * (2.0 * (1.0 + 1.0 / d) * measure / unit_ball_volume(d)) ** (1.0 / d)

    def _node_count(self) -> int:
        return len(self.tree)

    def _tree_for_report(self):
        return self.tree

    def _near(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        n = len(self.tree) + 1
        if self.options.neighbourhood == "k-nearest":
            return self.tree.nn.nearest(q, int(math.ceil(self._k_rrg * math.log(n))))
        radius = min(self.step, self._r_rrt * (math.log(n) / n) ** (1.0 / self.space.tangent_dimension))
        return self.tree.nn.within(q, radius)

    def _search(self) -> None:
        self._goal_nodes: list[int] = []
        self._pruned_at = math.inf
        if self.options.first.tree != "rrt":
            path = self._connect(self.options.first)
            if path is None:
                return
            self._seed(path)
        else:
            self.tree = Tree(self.space, self.problem.start)
            self._run.trees = 1
            self._tree_reset()
        while not self._done():
            self._iterate()

    def _seed(self, path: np.ndarray) -> None:
        """Start the one tree from RRT-Connect's first path: its states as a chain from the start,
        the last one the goal. Each edge is a step at most and passed its motion check, so
        rewiring can shorten the chain from the first iteration.
        """
        tree = Tree(self.space, path[0])
        for q in path[1:]:
            last = len(tree) - 1
            tree.add(q, last, float(tree.cost[last]) + self.space.distance(tree.points[last], q))
        self.tree = tree
        self._goal_nodes = [len(tree) - 1]
        self._tree_reset()
        self._maybe_prune()

    def _iterate(self) -> None:
        """One iteration of Alg. 2 with Alg. 4's informed sample: steer from the nearest node,
        choose the parent, insert, rewire, and offer any better path to the goal.
        """
        run, tree, checker = self._run, self.tree, self.checker
        run.iterations += 1
        tol = self.problem.goal_tolerance
        target, _ = self.targets.next(tree, self.rng, self.best_cost)  # I-RRT* passes nothing over
        if target is None:
            return
        nearest, q_new, to_goal = target.parents[0], target.new[0], target.to_goal[0]
        is_goal = to_goal <= tol
        if is_goal and tol == 0 and self._goal_in_tree(q_new):
            return  # rewiring improves the goal's node
        if target.from_start[0] + to_goal >= self.best_cost + tol:
            return  # outside the informed set: no path through it can be better
        ok = target.checked
        if ok is None:
            ok = checker.check_motion(tree.points[nearest], q_new)
        if not ok:
            return
        near, dist = self._near(q_new)
        parent, parent_cost = self._choose_parent(
            q_new, nearest, float(tree.cost[nearest]) + target.length[0], near, dist
        )
        new = tree.add(q_new, parent, parent_cost)
        self._edge_added(new)
        if not self.space.symmetric:  # the neighbours' distances from the new node, not to it
            dist = self.space.distances(q_new, tree.points[near])
        if self._rewire(new, parent, parent_cost, near, dist):
            self._tree_rewired()
        if is_goal:
            self._goal_nodes.append(new)
        elif not self._goal_nodes or tol > 0 or len(self.problem.goals) > 1:
            self._connect_goal(new, parent_cost, to_goal)
        if self._goal_nodes:
            costs = tree.cost[self._goal_nodes]
            best = int(np.argmin(costs))
            if costs[best] < self.best_cost:
                self._solution(tree.path_to(self._goal_nodes[best]), float(costs[best]))
                self._maybe_prune()

    def _choose_parent(
        self, q_new: np.ndarray, nearest: int, cost: float, near: np.ndarray, dist: np.ndarray
    ) -> tuple[int, float]:
        """The cheapest collision-free parent among the neighbours ``near`` (at distances
        ``dist``), tried in order of the cost-to-come through each, so usually one check: the
        nearest node (cost-to-come ``cost``) unless one is cheaper.
        """
        tree, parent, parent_cost = self.tree, nearest, cost
        if len(near):
            through = tree.cost[near] + dist
            for j in np.argsort(through, kind="stable"):
                if through[j] >= parent_cost:
                    break
                candidate = int(near[j])
                if self.checker.check_motion(tree.points[candidate], q_new):
                    parent, parent_cost = candidate, float(through[j])
                    break
        return parent, float(parent_cost)

    def _rewire(self, new: int, parent: int, cost: float, near: np.ndarray, dist: np.ndarray) -> bool:
        """Give the neighbours that are cheaper to reach through node ``new`` (cost-to-come
        ``cost``) that node as their parent; True when any was.
        """
        tree, q_new = self.tree, self.tree.points[new]
        rewired = False
        through_new = cost + dist
        better = np.flatnonzero((through_new < tree.cost[near] - 1e-12) & (near != parent))
        for j in better.tolist():
            i = int(near[j])
            # An earlier rewire in this loop may have lowered this node's cost already.
            if through_new[j] < tree.cost[i] - 1e-12 and self.checker.check_motion(q_new, tree.points[i]):
                tree.rewire(i, new, float(through_new[j]))
                rewired = True
        return rewired

    def _connect_goal(self, new: int, cost: float, to_goal: float) -> None:
        """Join node ``new`` (cost-to-come ``cost``) to the goal when it is within a step and the
        joined path would be better.
        """
        tree = self.tree
        q_new = tree.points[new]
        if to_goal > self.step or cost + to_goal >= self.best_cost:
            return
        goal = self._nearest_goal(q_new)
        if self.problem.goal_tolerance == 0 and self._goal_in_tree(goal):
            return
        if self.checker.check_motion(q_new, goal):
            g = tree.add(goal, new, float(cost + to_goal))
            self._edge_added(g)
            self._goal_nodes.append(g)

    def _goal_in_tree(self, goal: np.ndarray) -> bool:
        """Is the goal ``goal`` a node of the tree already (the one goal: is any goal node)?"""
        if len(self.problem.goals) == 1:
            return bool(self._goal_nodes)
        points = self.tree.points
        return any(np.array_equal(points[g], goal) for g in self._goal_nodes)

    def _maybe_prune(self) -> None:
        c = self.best_cost
        if c > (1.0 - self.options.prune_threshold) * self._pruned_at:
            return
        self._pruned_at = c
        tree = self.tree
        # Goal nodes always pass (their estimate is at most c_min), so the best path survives.
        keep = self.sampler.heuristic(tree.points) <= c + self.problem.goal_tolerance
        remap = tree.prune(keep)
        self._goal_nodes = [int(remap[g]) for g in self._goal_nodes if remap[g] >= 0]
        self._set_measure(self.sampler.informed_measure(c))
        self._tree_reset()
