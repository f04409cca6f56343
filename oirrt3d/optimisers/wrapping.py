"""The wrapping process (Kim & Song 2015): prune redundant nodes and pull the others onto the
obstacles, so that the path wraps around them like a taut string.

Each pass walks the path from the start. At node i: if node i connects directly to node i+2,
node i+1 is redundant and removed. Otherwise node b = i+1, between a and c, is moved toward the
obstacles in three ways, each as far as its segments stay free (found by bisection to within
``tolerance``):

1. toward its chord, its closest point on the segment a-c (weighted metric, in the space's chart
   at a when it has rotations): the sum of distances to two fixed points is convex, so the path
   shortens all the way;
2. along b-c toward c: b-c keeps its line (a sub-segment of a free segment is free) and by the
   triangle inequality a-b' + b'-c <= a-b + b-c;
3. along b-a toward a, the same way.

Every move follows the space's own interpolation (slerp, the short arc in yaw), and a part of a
free segment is free along it as along a straight line. Pulling alone stalls once a segment rests
on an obstacle's corner away from its nodes; sliding then carries the node onto the corner, which
is what wraps the path tightly around it. Passes repeat until one shortens the path by less than
``rel_tol``.

With ``prune_first``, path pruning (:func:`~oirrt3d.optimisers.pruning.prune`) runs before the
first pass, as in the two-step description (remove the redundant nodes, then wrap the rest): a
node that a later shortcut removes is then not pulled first. A first path of RRT-Connect has many
such nodes (Home: 56-88 nodes, 20-21 after pruning), and a pull near contact costs dozens of
segment checks where a removal costs one.
"""

from __future__ import annotations

import math

import numpy as np

from oirrt3d.optimisers.base import Deadline, OptimiseResult, PathListener, run
from oirrt3d.optimisers.pruning import collapse
from oirrt3d.problem import Problem


def wrap(
    problem: Problem,
    path,
    deadline: float = math.inf,
    tolerance: float | None = None,
    rel_tol: float = 1e-3,
    max_passes: int = 10,
    listener: PathListener | None = None,
    prune_first: bool = False,
) -> OptimiseResult:
    """Wrap a path onto the obstacles; see the module docstring.

    Parameters
    ----------
    problem : Problem
    path : (m, n) float
    deadline : float
        A ``time.perf_counter()`` value; the path so far is returned when it passes.
    tolerance : float, optional
        Bisection resolution, weighted distance; default 0.1 % of the bounds' diagonal. A moved
        node ends within this distance of the farthest free position the bisection can find.
    rel_tol : float
        Stop when a pass shortens the path by less than this fraction.
    max_passes : int
    listener : callable, optional
        Gets ``(path, cost)`` for shorter paths along the way (:class:`~oirrt3d.optimisers.base.Deadline`).
    prune_first : bool
        Prune the path before the first pass (see the module docstring; default False).
    """
    space, check = problem.space, problem.checker.check_motion
    delta = tolerance if tolerance is not None else 1e-3 * space.extent
    if not delta > 0:
        raise ValueError(f"tolerance: expected a positive number, got {tolerance!r}")
    w2 = space.tangent_weights**2

    def farthest(b: np.ndarray, m: np.ndarray, free, clock: Deadline) -> np.ndarray:
        """The point of b -> m farthest from b that ``free`` accepts, to within ``delta``
        (bisection; b itself when none).
        """
        span = space.distance(b, m)
        lo, hi = 0.0, 1.0
        while (hi - lo) * span > delta and not clock.passed():
            mid = 0.5 * (lo + hi)
            if free(space.interpolate(b, m, mid)):
                lo = mid
            else:
                hi = mid
        return space.interpolate(b, m, lo) if lo > 0 else b

    def move(a: np.ndarray, b: np.ndarray, c: np.ndarray, clock: Deadline) -> np.ndarray:
        # b's projection on a -> c, in the chart at a (for R^n the Euclidean projection)
        ac = space.log(a, c)
        t = float(np.clip(np.dot(w2 * space.log(a, b), ac) / max(np.dot(w2 * ac, ac), 1e-300), 0.0, 1.0))

        # Both segments are checked at every step: a point moved along b -> c is on that segment
        # only up to rounding, and at grazing contact rounding decides.
        def both(y: np.ndarray) -> bool:
            return check(a, y) and check(y, c)

        b = farthest(b, space.interpolate(a, c, t), both, clock)
        b = farthest(b, c, both, clock)
        return farthest(b, a, both, clock)

    def body(P: np.ndarray, clock: Deadline) -> tuple[np.ndarray, int]:
        nodes = list(P)
        if prune_first:
            collapse(nodes, check, clock)
        passes = 0
        while passes < max_passes:
            passes += 1
            before = space.path_length(np.array(nodes))
            i = 0
            while i + 2 < len(nodes) and not clock.passed():
                a, b, c = nodes[i], nodes[i + 1], nodes[i + 2]
                if check(a, c):
                    del nodes[i + 1]
                else:
                    nodes[i + 1] = move(a, b, c, clock)
                    i += 1
                clock.offer(lambda: np.array(nodes))
            after = space.path_length(np.array(nodes))
            if clock.passed() or before - after < rel_tol * before:
                break
        return np.array(nodes), passes

    return run(problem, path, body, deadline, listener)
