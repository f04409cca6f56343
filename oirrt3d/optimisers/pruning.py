"""Path pruning (Geraerts & Overmars 2007): drop a node whenever its neighbours connect directly."""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np

from oirrt3d.optimisers.base import Deadline, OptimiseResult, PathListener, run
from oirrt3d.problem import Problem


def prune(problem: Problem, path, deadline: float = math.inf, listener: PathListener | None = None) -> OptimiseResult:
    """Walk the path from the start; remove node i+1 when node i connects to node i+2, and step
    back one node after a removal so that chains collapse. Ends at the fixed point: no node's
    neighbours connect directly (or at ``deadline``, a ``time.perf_counter()`` value).

    Parameters
    ----------
    problem : Problem
    path : (m, n) float
    listener : callable, optional
        Gets ``(path, cost)`` for shorter paths along the way (:class:`~oirrt3d.optimisers.base.Deadline`).
    """

    def body(P: np.ndarray, clock: Deadline) -> tuple[np.ndarray, int]:
        nodes = list(P)
        steps = collapse(nodes, problem.checker.check_motion, clock)
        return np.array(nodes), steps

    return run(problem, path, body, deadline, listener)


def collapse(nodes: list, check: Callable[[np.ndarray, np.ndarray], bool], clock: Deadline) -> int:
    """Path pruning in place on ``nodes`` (a list of (n,) float states): the loop of :func:`prune`,
    also the wrapping process's first step with ``prune_first``. Offers each shorter path to
    ``clock``; returns the number of segment checks.
    """
    i = steps = 0
    while i + 2 < len(nodes) and not clock.passed():
        steps += 1
        if check(nodes[i], nodes[i + 2]):
            del nodes[i + 1]
            i = max(i - 1, 0)
            clock.offer(lambda: np.array(nodes))
        else:
            i += 1
    return steps
