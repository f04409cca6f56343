"""Random shortcut (Geraerts & Overmars 2007).

The path is first discretised: points are inserted along its segments so that consecutive points
are at most ``resolution`` apart, so shortcuts can start and end inside segments, not only at
vertices. Then random pairs of points two or more apart are tried; a collision-free straight
connection replaces the points between them (resampled at the same resolution, so later picks
stay uniform along the path). It has no natural end: it runs until its budget (a time limit, an
attempt count, or a number of motion checks) or the deadline runs out. Collinear points are
dropped from the result.
"""

from __future__ import annotations

import math
import time

import numpy as np

from oirrt3d.optimisers.base import Deadline, OptimiseResult, PathListener, discretise, drop_collinear, run
from oirrt3d.problem import Problem


def default_resolution(problem: Problem, path: np.ndarray) -> float:
    """About 100 points along the path, but no finer than 0.1 % of the bounds' diagonal."""
    return max(problem.space.path_length(path) / 100.0, 1e-3 * problem.space.extent)


def shortcut(
    problem: Problem,
    path,
    rng: np.random.Generator,
    deadline: float = math.inf,
    time_budget: float | None = None,
    max_attempts: int | None = None,
    max_checks: int | None = None,
    resolution: float | None = None,
    listener: PathListener | None = None,
) -> OptimiseResult:
    """Random shortcut; see the module docstring.

    Parameters
    ----------
    problem : Problem
    path : (m, n) float
    rng : numpy.random.Generator
        The only source of randomness: with an attempt or check budget the result is a function
        of the seed.
    deadline : float
        A ``time.perf_counter()`` value.
    time_budget : float, optional
        Seconds (the paper's regressed time limit; see :mod:`oirrt3d.optimisers.calibration`).
    max_attempts, max_checks : int, optional
        Stop after this many pairs tried, or this many motion checks.
    resolution : float, optional
        Spacing of the discretisation; default :func:`default_resolution`.
    listener : callable, optional
        Gets ``(path, cost)`` for shorter paths along the way (:class:`~oirrt3d.optimisers.base.Deadline`).

    At least one of ``time_budget``, ``max_attempts``, ``max_checks`` or a finite ``deadline``
    must be given.
    """
    if time_budget is None and max_attempts is None and max_checks is None and deadline == math.inf:
        raise ValueError("shortcut: give time_budget, max_attempts, max_checks or a deadline (it has no natural end)")
    space, check = problem.space, problem.checker.check_motion

    def body(P: np.ndarray, clock: Deadline) -> tuple[np.ndarray, int]:
        res = resolution or default_resolution(problem, P)
        Q = discretise(problem, P, res)
        stop_at = time.perf_counter() + time_budget if time_budget is not None else math.inf
        seg = space.distances(Q[:-1], Q[1:])
        ends, length = space.distance(Q[0], Q[-1]), float(seg.sum())
        attempts = checks = 0
        # A path straight end to end has nothing to shorten, and its attempts pass over without a
        # check, so a budget of checks alone would never run out.
        while len(Q) > 2 and length - ends > 1e-9 * length:
            if max_attempts is not None and attempts >= max_attempts:
                break
            if max_checks is not None and checks >= max_checks:
                break
            if clock.passed() or time.perf_counter() >= stop_at:
                break
            attempts += 1
            n = len(Q)
            i = int(rng.integers(0, n - 2))
            j = int(rng.integers(i + 2, n))
            along = float(seg[i:j].sum())
            direct = space.distance(Q[i], Q[j])
            if along - direct <= 1e-9 * along:
                continue  # already straight there
            checks += 1
            if check(Q[i], Q[j]):
                k = max(1, int(math.ceil(direct / res)))
                inner = space.interpolate(Q[i], Q[j], np.arange(1, k) / k)
                Q = np.concatenate([Q[: i + 1], inner, Q[j:]])
                seg = space.distances(Q[:-1], Q[1:])
                length = float(seg.sum())
                clock.offer_path(Q)
        return drop_collinear(problem, Q, clock=clock), attempts

    return run(problem, path, body, deadline, listener)
