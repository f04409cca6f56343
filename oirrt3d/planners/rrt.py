"""The informed RRT of the paper (Alg. 3): IB-RRT (k = 1) and IKN-RRT (k > 1).

Each tree is grown from scratch, sampling the informed set of the best cost so far. Among the k
nearest nodes to a sample the parent giving the cheapest cost-to-come is tried first, as in the
anytime RRT the paper adapts (Ferguson & Stentz 2006); with k = 1 that is the basic RRT's nearest
node. Also as in the anytime RRT, a new node is kept only if it could still lead to a better path
(cost-to-come + straight distance to the goal < best cost), which is checked before the motion.

When a tree ends: a new tree starts as soon as the current one has improved the solution (the
anytime RRT's rule: the informed set has just shrunk, and a tree grown for the old, larger set
mostly lies outside the new one), or when it has gone ``tree_iterations`` iterations (or
``max_time_per_tree`` seconds, the paper's limit) without improving. The first tree grows until it
finds a solution.

The first path may instead come from RRT-Connect (Kuffner & LaValle 2000; ``first_tree="connect"``):
a tree from the start and one from the goal take turns to extend toward a sample, and after each
extension the other tree is grown straight toward the new node until it reaches it or is blocked.
Two trees find their way through narrow passages sooner than one (measured on OMPL.app's Easy and
cubicles). Before a path exists the informed set is the whole space, so nothing informed is lost;
after it, every tree is the paper's.

With a path optimiser the paper bounds the informed set and the trees by the optimised path's
cost. A tree that does not rewire rarely finds a raw path that short, so after the first
optimisation its trees mostly come to nothing, and the run stays in the homotopy class of its
first paths. ``informed_cost="planner"`` bounds them by the planner's own best path instead: every
tree path shorter than that is optimised, and the shortest optimised path is kept.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from oirrt3d.planners.base import Planner, TreeOptions, default_step
from oirrt3d.planners.tree import Tree
from oirrt3d.problem import Problem

INFORMED_COSTS = ("optimised", "planner")
# Iterations passed over in one call at most: they skip the per-iteration checks of time, stop
# requests and progress reports, a few hundred microseconds' worth at most.
_PASS_MAX = 256


@dataclass(frozen=True)
class InformedRRTOptions(TreeOptions):
    """Options of IB-RRT and IKN-RRT: the first path's (``first``) and the trees'
    (:class:`~oirrt3d.planners.base.TreeOptions`), then these; None means derived from the
    problem.

    Attributes
    ----------
    k : int
        Neighbours considered as parents: 1 is IB-RRT, more is IKN-RRT (default 10 there).
    tree_iterations : int or None
        Iterations a tree may go without improving the solution; default
        ``tree_iterations_factor`` times the iterations the first path needed, and at least 500.
    tree_iterations_factor : float
        See ``tree_iterations`` (default 2). RRT-Connect's two trees find a path in fewer
        iterations than the one-tree RRTs that follow them need, so a larger factor suits them
        where the first path is hard (measured on OMPL.app's Home).
    max_time_per_tree : float or None
        The paper's limit, in seconds, on the same (off by default: a time limit makes runs with
        an iteration limit depend on the machine's speed).
    restart_on_improvement : bool
        Start a new tree as soon as a tree improves the solution (default True); False follows
        Alg. 3 literally and grows the same tree until its limit.
    informed_cost : {"optimised", "planner"}
        With a path optimiser, whose cost bounds the informed set and the trees: the best
        optimised path's (``"optimised"``, the paper's framework, default) or the planner's own
        best path's (``"planner"``), so that each tree path shorter than the planner's best is
        optimised and the shortest optimised path is kept. The same without an optimiser.
    """

    k: int = 1
    tree_iterations: int | None = None
    tree_iterations_factor: float = 2.0
    max_time_per_tree: float | None = None
    restart_on_improvement: bool = True
    informed_cost: str = "optimised"

    def __post_init__(self) -> None:
        if not isinstance(self.k, int) or self.k < 1:
            raise ValueError(f"k: expected an integer >= 1, got {self.k!r}")
        super().__post_init__()
        if self.tree_iterations is not None and (not isinstance(self.tree_iterations, int) or self.tree_iterations < 1):
            raise ValueError(f"tree_iterations: expected a positive integer, got {self.tree_iterations!r}")
        factor = self.tree_iterations_factor
        if isinstance(factor, bool) or not isinstance(factor, (int, float)) or not (0 < factor < math.inf):
            raise ValueError(f"tree_iterations_factor: expected a positive number, got {factor!r}")
        if self.max_time_per_tree is not None and not self.max_time_per_tree > 0:
            raise ValueError(f"max_time_per_tree: expected a positive number, got {self.max_time_per_tree!r}")
        if self.informed_cost not in INFORMED_COSTS:
            raise ValueError(f"informed_cost: expected one of {INFORMED_COSTS}, got {self.informed_cost!r}")


class InformedRRT(Planner):
    """IB-RRT / IKN-RRT; see the module docstring."""

    def __init__(self, problem: Problem, options: InformedRRTOptions | None = None, optimiser=None) -> None:
        self.options = options or InformedRRTOptions()
        self.name = "IB-RRT" if self.options.k == 1 else "IKN-RRT"  # before the base builds display_name
        super().__init__(problem, optimiser)
        self._one_way_check(self.options.first.tree)
        self.informed_cost = self.options.informed_cost
        self.step = self.options.step_size or default_step(problem)
        self.tree = Tree(self.space, problem.start)  # the current tree (a new one per tree grown)
        opts = self.options
        self.targets = self._targets(opts.goal_bias, self.step, opts.k, opts.batched_targets)

    def _node_count(self) -> int:
        return len(self.tree)

    def _tree_for_report(self):
        return self.tree

    def _search(self) -> None:
        opts, run = self.options, self._run
        tree_iterations = opts.tree_iterations
        if opts.first.tree != "rrt":
            self._connect(opts.first)
            if tree_iterations is None:
                tree_iterations = self._budget(run.iterations)
        while not self._done():
            self.tree = Tree(self.space, self.problem.start)
            run.trees += 1
            self._tree_reset()
            born_iteration, born_time = run.iterations, self._elapsed()
            solved_before = self.best_cost < math.inf
            while not self._done():
                limit = _PASS_MAX  # of iterations passed over; see _iterate
                if tree_iterations is not None:
                    limit = min(limit, tree_iterations - (run.iterations - born_iteration) - 1)
                improved = self._iterate(limit)
                if improved and not solved_before and tree_iterations is None:
                    tree_iterations = self._budget(run.iterations - born_iteration)
                if improved and opts.restart_on_improvement:
                    break
                if self.best_cost < math.inf:
                    age = run.iterations - born_iteration
                    if tree_iterations is not None and age >= tree_iterations and not improved:
                        break
                    if opts.max_time_per_tree is not None and self._elapsed() - born_time >= opts.max_time_per_tree:
                        break

    def _budget(self, first_iterations: int) -> int:
        """The default ``tree_iterations`` after a first path that took ``first_iterations``."""
        return max(500, math.ceil(self.options.tree_iterations_factor * first_iterations))

    def _iterate(self, limit: int = 0) -> bool:
        """One iteration of Alg. 3's ``growInformedRRT``: an informed sample, then
        ``extendInformedRRT`` (the k nearest nodes, cheapest cost-to-come first, the first that
        extends). True when it improved the solution.

        The batched targets may pass over up to ``limit`` iterations before it that would leave
        the tree as it is (every candidate at the cost bound, or a lone candidate already known
        blocked): they count here as iterations, so the run is the plain one, iteration for
        iteration. ``limit`` keeps within the run's and the tree's iteration limits.
        """
        run, tree = self._run, self.tree
        run.iterations += 1
        bound = self.best_cost + self.problem.goal_tolerance
        limit = int(max(0, min(limit, run.max_iterations - run.iterations)))
        target, passed = self.targets.next(tree, self.rng, self.best_cost, bound, limit)
        run.iterations += passed
        run.passed_over += passed
        if target is None:
            return False
        for c, parent in enumerate(target.parents):
            cost = float(tree.cost[parent]) + target.length[c]
            # A node that cannot lead to a better path is not worth its collision check.
            if cost + target.to_goal[c] >= bound:
                continue
            q_new = target.new[c]
            ok = target.checked if c == 0 else None
            if ok is None:
                ok = self.checker.check_motion(tree.points[parent], q_new)
            if not ok:
                continue
            child = tree.add(q_new, parent, cost)
            self._edge_added(child)
            return self._try_goal(child, target.to_goal[c])
        return False

    def _try_goal(self, i: int, to_goal: float) -> bool:
        tree = self.tree
        cost = float(tree.cost[i])
        if to_goal <= self.problem.goal_tolerance:
            return self._solution(tree.path_to(i), cost)
        if to_goal > self.step or cost + to_goal >= self.best_cost:
            return False
        goal = self._nearest_goal(tree.points[i])
        if self.checker.check_motion(tree.points[i], goal):
            j = tree.add(goal, i, cost + to_goal)
            self._edge_added(j)
            return self._solution(tree.path_to(j), cost + to_goal)
        return False
