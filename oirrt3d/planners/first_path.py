"""How the planners find their first path when asked for RRT-Connect's two trees (none of this is
in the paper, whose planners grow one tree from the start; ``first_tree = "rrt"`` keeps that).

:class:`TwoTrees` grows a start tree and a goal tree in turns until they meet (Kuffner & LaValle
2000), optionally lazily (``"lazy-connect"``: state checks at :data:`LAZY_PROBES` first, the
motion check only when it matters), greedily after a number of iterations, and with a
valid-state sampler for half the targets. It works for a host planner (:class:`Host`): the
planner's problem, random generator, step, counters and stopping rule, and the hooks through
which the start tree is shown and the path offered.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Protocol, cast

import numpy as np

from oirrt3d.planners.tree import Tree
from oirrt3d.problem import Problem
from oirrt3d.valid_states import VALID_STATE_SAMPLERS, ValidStateSampler

# How a planner finds its first path: its own tree, or RRT-Connect's two (:class:`TwoTrees`),
# checking each segment as it grows or, lazily, only those of a path between the trees.
FIRST_TREES = ("rrt", "connect", "lazy-connect")
FIRST_PREFIX = "first_"
"""How :class:`FirstPathOptions` are spelt as keywords: ``first_tree``, ``first_lazy_depth``."""
# Where the lazy RRT-Connect probes a new segment with state checks: its end, then bisection order.
LAZY_PROBES = (1.0, 0.5, 0.25, 0.75)


@dataclass(frozen=True)
class FirstPathOptions:
    """How a planner finds its first path, nested in every planner's options as ``first``
    (:class:`~oirrt3d.planners.base.TreeOptions`) and spelt with the prefix ``first_`` as
    keywords, on the command line and in benchmark files (``first_tree="connect"``); checked
    when built (:func:`check_first_tree_options`).

    Attributes
    ----------
    tree : {"rrt", "connect", "lazy-connect"}
        The paper's one tree (``"rrt"``, default) or RRT-Connect's two trees (``"connect"``);
        ``"lazy-connect"`` grows them on state checks along each new segment and motion-checks a
        segment only when its end node is to grow a child or the segment is on a path between
        the trees, removing the nodes below any that fails.
    sampler : {None, "gaussian", "bridge", "obstacle"}
        With the two trees: half of their targets from this valid-state sampler, which favours
        narrow passages (:mod:`oirrt3d.valid_states`); None (default): all uniform.
    greedy_after : int or None
        With the two trees: from this iteration on, the tree whose turn it is grows toward its
        target until it reaches it or is blocked, not one step (Kuffner & LaValle's
        RRT-ConCon), in steps of ``greedy_step`` times the step size; None (default): never
        (their RRT-ExtCon, OMPL's RRTConnect).
    greedy_step : float
        The greedy phase's step as a multiple of the planner's, in ``(0, 1]`` (default 0.5).
    lazy_depth : int
        With ``tree="lazy-connect"``: how many uncertified segments may end a node's path from
        the root before the node grows a child and has them certified first (default 1: every
        node is certified before it grows). Deeper certifies fewer of the segments that never
        join a path; a segment that fails then loses more nodes with it.
    """

    tree: str = "rrt"
    sampler: str | None = None
    greedy_after: int | None = None
    greedy_step: float = 0.5
    lazy_depth: int = 1

    def __post_init__(self) -> None:
        check_first_tree_options(self)


def check_first_tree_options(options: FirstPathOptions) -> None:
    """Refuse first-tree options a planner cannot run: a ``first_tree`` that is not in
    :data:`FIRST_TREES`, a ``first_sampler`` that is no
    :data:`~oirrt3d.valid_states.VALID_STATE_SAMPLERS` kind, a ``first_greedy_after`` that is
    not a count of iterations, a ``first_greedy_step`` outside ``(0, 1]``, a
    ``first_lazy_depth`` that is not a count >= 1, and a sampler or a greedy phase without
    RRT-Connect's first trees (the only ones that use them). The lazy depth is read by the lazy
    RRT-Connect alone, so that a first tree given over the rigid-body default's runs as named.
    """
    first_tree, first_sampler = options.tree, options.sampler
    after, step = options.greedy_after, options.greedy_step
    if first_tree not in FIRST_TREES:
        raise ValueError(f"first_tree: expected one of {FIRST_TREES}, got {first_tree!r}")
    if first_sampler is not None and first_sampler not in VALID_STATE_SAMPLERS:
        raise ValueError(f"first_sampler: expected one of {VALID_STATE_SAMPLERS} or None, got {first_sampler!r}")
    if after is not None and not _is_count(after, 0):
        raise ValueError(f"first_greedy_after: expected a number of iterations >= 0 or None, got {after!r}")
    if isinstance(step, bool) or not isinstance(step, (int, float)) or not 0 < step <= 1:
        raise ValueError(f"first_greedy_step: expected a number in (0, 1], got {step!r}")
    depth = options.lazy_depth
    if not _is_count(depth, 1):
        raise ValueError(f"first_lazy_depth: expected a number of segments >= 1, got {depth!r}")
    if first_tree in ("connect", "lazy-connect"):
        return
    for name, value in (("first_sampler", first_sampler), ("first_greedy_after", after)):
        if value is not None:
            raise ValueError(f"{name}: needs first_tree='connect' or 'lazy-connect', got first_tree={first_tree!r}")


def _is_count(value: object, least: int) -> bool:
    """Is ``value`` an integer (not a bool) of at least ``least``?"""
    return isinstance(value, (int, np.integer)) and not isinstance(value, bool) and bool(value >= least)


def _uncertified_depth(tree: Tree, i: int, unchecked: set[int], limit: int) -> int:
    """How many uncertified segments end node ``i``'s path from the root, counted up to ``limit``."""
    n, parent = 0, tree.parent
    while n < limit and i in unchecked:
        n += 1
        i = int(parent[i])
    return n


class Host(Protocol):
    """What :class:`TwoTrees` uses of the planner it grows the first path for."""

    problem: Problem
    space: Any
    checker: Any
    rng: np.random.Generator
    step: float
    tree: Tree  # set to the start tree: the one progress reports show
    _run: Any  # the solve's counters: iterations, trees, lazy_cuts

    def _done(self) -> bool: ...

    def _solution(self, path: np.ndarray, cost: float) -> bool: ...

    def _edge_added(self, child: int) -> None: ...

    def _tree_reset(self) -> None: ...


class TwoTrees:
    """RRT-Connect's first path for ``host`` with ``options`` (see :meth:`grow`)."""

    def __init__(self, host: Host, options: FirstPathOptions) -> None:
        self.host, self.options = host, options
        self.problem, self.space, self.checker = host.problem, host.space, host.checker

    def grow(self) -> np.ndarray | None:
        """RRT-Connect (Kuffner & LaValle 2000): grow a start tree and a goal tree in turns until
        they meet, offer their path as a solution and return it; None when the run ended first.
        Each extends one step toward a uniform sample, then the other is grown straight toward
        the new node until it reaches it or is blocked. From iteration
        ``options.greedy_after`` on (the greedy phase) the first also grows until it
        reaches its sample or is blocked (their RRT-ConCon), both in steps of
        ``options.greedy_step`` times the planner's; ``options.sampler`` draws half
        the targets near obstacles. The start tree becomes the host's ``tree``.

        ``options.tree == "lazy-connect"``: a new segment passes on state checks at
        :data:`LAZY_PROBES` alone. The checker's motion check comes later: for the segments
        between a node and the root before the node grows a child, once its path from the root
        ends in ``options.lazy_depth`` uncertified segments (1: always), and for those of a
        path when the trees meet. The first that fails loses its end node and the nodes below it
        (at most the chains that grew from it before that depth), and the trees grow on.
        Segments at the tips that nothing grows from are never certified; the path returned is,
        segment by segment.
        """
        host, options = self.host, self.options
        problem, run = self.problem, host._run
        trees = (Tree(self.space, problem.start), Tree(self.space, problem.goal))
        for goal in problem.goals[1:]:  # the goal tree is a forest, one root per goal
            trees[1].add(goal, -1, 0.0)
        # Per tree, the nodes whose segment from their parent is not certified yet.
        lazy = options.tree == "lazy-connect"
        unchecked: tuple[set[int], set[int]] | None = (set(), set()) if lazy else None
        host.tree = trees[0]  # the one progress reports show
        run.trees += 1
        host._tree_reset()
        samples = np.empty((0, self.space.dimension))
        kind, after = options.sampler, options.greedy_after
        near = None if kind is None else ValidStateSampler(self.space, self.checker.is_valid, kind, host.step)
        greedy_after = math.inf if after is None else after
        step, grow_steps = host.step, cast(int | None, 1)  # the grow tree's steps (None: greedy)
        while not host._done():
            if not len(samples):
                samples = self.space.sample_uniform(host.rng, 64)
            q, samples = samples[0], samples[1:]
            if near is not None and run.iterations % 4 < 2:  # half the targets, each tree's turn alike
                found = near.sample(host.rng)
                q = q if found is None else found
            if run.iterations == greedy_after:
                step, grow_steps = host.step * options.greedy_step, None
            turn = run.iterations % 2
            grow, other = trees[turn], trees[1 - turn]
            run.iterations += 1
            mine, theirs = (None, None) if unchecked is None else (unchecked[turn], unchecked[1 - turn])
            i = self._extend(grow, q, step, grow_steps, mine, options.lazy_depth)
            if i < 0:
                continue
            j = self._extend(other, grow.points[i], step, None, theirs, options.lazy_depth)
            if j < 0 or not np.array_equal(other.points[j], grow.points[i]):
                continue
            ia, ib = (i, j) if turn == 0 else (j, i)
            if unchecked is not None and not (
                self._certify(trees[0], ia, unchecked[0]) and self._certify(trees[1], ib, unchecked[1])
            ):
                continue
            a, b = trees
            path = np.vstack([a.path_to(ia), b.path_to(ib)[::-1][1:]])
            host._solution(path, float(a.cost[ia] + b.cost[ib]))
            return path
        return None

    def _extend(
        self,
        tree: Tree,
        q: np.ndarray,
        step: float,
        steps: int | None,
        unchecked: set[int] | None = None,
        lazy_depth: int = 1,
    ) -> int:
        """Extend ``tree`` from its nearest node toward ``q`` by up to ``steps`` steps of length
        ``step`` (None: until ``q`` is reached or a segment is blocked). Returns the last node
        added (the nearest node when ``q`` is in the tree already), or -1 when nothing was added.

        With ``unchecked`` (the lazy RRT-Connect's set of the tree's uncertified nodes) a segment
        passes on :meth:`_probes_free` and its new node joins the set; a node whose path from the
        root ends in ``lazy_depth`` uncertified segments has its path certified first.
        """
        (i,), (d,) = tree.nn.nearest(q)
        i, d, last = int(i), float(d), -1
        # Certifying before a node grows bounds what a segment that fails (through a wall too
        # thin for the probes) costs: the nodes that grew from it within ``lazy_depth``.
        if (
            unchecked is not None
            and i in unchecked
            and _uncertified_depth(tree, i, unchecked, lazy_depth) >= lazy_depth
            and not self._certify(tree, i, unchecked)
        ):
            return -1
        if d == 0.0:
            return i
        free = self.checker.check_motion if unchecked is None else self._probes_free
        while steps is None or steps > 0:
            p = tree.points[i]
            new = q if d <= step else self.space.interpolate(p, q, step / d)
            if not free(p, new):
                return last
            i = last = tree.add(new, i, float(tree.cost[i]) + min(d, step))
            if unchecked is not None:
                unchecked.add(i)
            if tree is self.host.tree:
                self.host._edge_added(i)
            if d <= step:
                return last
            d = self.space.distance(new, q)
            steps = None if steps is None else steps - 1
        return last

    def _probes_free(self, a: np.ndarray, b: np.ndarray) -> bool:
        """Are the states at :data:`LAZY_PROBES` along ``a -> b`` valid (not a certificate)?"""
        is_valid, interpolate = self.checker.is_valid, self.space.interpolate
        return all(is_valid(interpolate(a, b, s)) for s in LAZY_PROBES)

    def _certify(self, tree: Tree, i: int, unchecked: set[int]) -> bool:
        """Motion-check the uncertified segments on ``tree``'s path from node ``i`` to its root.

        True when they all pass (they leave ``unchecked``). Otherwise the first that fails loses
        its end node and every node below it (``tree`` is pruned, ``unchecked`` renumbered with
        it) and the answer is False.
        """
        parent, points, check = tree.parent, tree.points, self.checker.check_motion
        while parent[i] >= 0:
            up = int(parent[i])
            if i in unchecked:
                if not check(points[up], points[i]):
                    self._cut(tree, i, unchecked)
                    return False
                unchecked.discard(i)
            i = up
        return True

    def _cut(self, tree: Tree, i: int, unchecked: set[int]) -> None:
        """Remove node ``i`` of ``tree`` and its subtree."""
        keep = np.ones(len(tree), dtype=bool)
        below = [i]
        while below:
            j = below.pop()
            keep[j] = False
            below += tree.children(j)
        remap = tree.prune(keep)
        kept = {int(remap[j]) for j in unchecked}
        unchecked.clear()
        unchecked.update(kept - {-1})
        self.host._run.lazy_cuts += 1
        if tree is self.host.tree:
            self.host._tree_reset()
