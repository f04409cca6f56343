"""What the path optimisers share: their result, deadlines and the never-worse guarantee."""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from oirrt3d.problem import Problem


@dataclass(frozen=True)
class OptimiseResult:
    """The outcome of one optimiser call.

    Attributes
    ----------
    path : (m, n) float
        Valid under the checker's ``check_motion``, same endpoints as the input, and never
        longer than it (the input itself when nothing shorter was found).
    cost, input_cost : float
        Weighted lengths of ``path`` and of the input.
    time : float
        Seconds spent.
    motion_checks, state_checks, distance_queries : int
        Checker calls made.
    iterations : int
        The optimiser's own loop count (passes, attempts or gradient steps).
    interrupted : bool
        True when the deadline stopped it before it finished.
    """

    path: np.ndarray
    cost: float
    input_cost: float
    time: float
    motion_checks: int
    state_checks: int
    distance_queries: int
    iterations: int
    interrupted: bool


PathListener = Callable[[np.ndarray, float], None]
"""Receives ``(path, cost)``: a valid path shorter than any offered before, found mid-run."""


class Deadline:
    """A wall-clock deadline (``math.inf`` for none), checked between checker calls, and the way
    an optimiser shows its path so far to a listener while it runs.

    An optimiser returns some time after its deadline passes (up to one motion check, which for
    a mesh robot near contact can be long), too late for a planner's time limit; what a listener
    was offered last is the path it had then, at most ``interval`` seconds old.
    """

    def __init__(
        self,
        deadline: float = math.inf,
        listener: PathListener | None = None,
        length: Callable[[np.ndarray], float] | None = None,
        cost: float = math.inf,
        interval: float = 0.02,
    ) -> None:
        self.at = deadline
        self.hit = False
        self._listener, self._length, self._best, self._interval = listener, length, cost, interval
        self._last = time.perf_counter()

    def passed(self) -> bool:
        """Has the deadline passed? (Once True, stays True: :attr:`hit`.)"""
        if self.at != math.inf and time.perf_counter() >= self.at:
            self.hit = True
        return self.hit

    def offer_path(self, path: np.ndarray) -> None:
        """:meth:`offer` for a path the optimiser holds as an array already."""
        self.offer(lambda: path)

    def offer(self, current: Callable[[], np.ndarray]) -> None:
        """Called where the optimiser's path is valid; ``current()`` builds it, and only when a
        listener is set and ``interval`` has passed since the last offer.
        """
        if self._listener is None:
            return
        now = time.perf_counter()
        if now - self._last < self._interval:
            return
        self._last = now
        path = current()
        cost = self._length(path) if self._length is not None else -math.inf
        if cost < self._best:
            self._best = cost
            self._listener(path.copy(), cost)


def as_path(problem: Problem, path) -> np.ndarray:
    """``path`` as a float ``(m >= 2, n)`` array; ValueError naming it otherwise."""
    path = np.array(path, dtype=float)
    if path.ndim != 2 or path.shape[1] != problem.dimension or len(path) < 2:
        raise ValueError(f"path: expected shape (m >= 2, {problem.dimension}), got {path.shape}")
    if not np.all(np.isfinite(path)):
        raise ValueError("path: expected finite numbers")
    return path


def run(
    problem: Problem,
    path,
    body: Callable[[np.ndarray, Deadline], tuple[np.ndarray, int]],
    deadline: float,
    listener: PathListener | None = None,
) -> OptimiseResult:
    """Run ``body(path, deadline) -> (new_path, iterations)``, time it, count its checks, and keep
    the input when the output is not shorter. ``listener`` gets the shorter paths the body offers
    on the way (:meth:`Deadline.offer`).
    """
    path = as_path(problem, path)
    stats = problem.checker.stats
    before = (stats.motion_checks, stats.state_checks, stats.distance_queries)
    t0 = time.perf_counter()
    space = problem.space
    cost_in = space.path_length(path)
    clock = Deadline(deadline, listener, space.path_length, cost_in)
    out, iterations = body(path.copy(), clock)
    cost_out = space.path_length(out)
    if not cost_out < cost_in:
        out, cost_out = path, cost_in
    return OptimiseResult(
        path=out,
        cost=cost_out,
        input_cost=cost_in,
        time=time.perf_counter() - t0,
        motion_checks=stats.motion_checks - before[0],
        state_checks=stats.state_checks - before[1],
        distance_queries=stats.distance_queries - before[2],
        iterations=iterations,
        interrupted=clock.hit,
    )


def segment_lengths(problem: Problem, path: np.ndarray) -> np.ndarray:
    """Weighted length of each segment of ``path (m, n)``: ``(m - 1,)``."""
    return problem.space.distances(path[:-1], path[1:])


def drop_collinear(problem: Problem, path: np.ndarray, tol: float = 1e-9, clock: Deadline | None = None) -> np.ndarray:
    """Remove interior points that lie on the segment between their neighbours (the path's shape
    does not change; each merged segment is still re-checked, since "on the segment" is only
    true to rounding). When ``clock`` passes, the points not yet looked at are kept as they are.
    """
    space, checker = problem.space, problem.checker
    out = [path[0]]
    for i in range(1, len(path) - 1):
        if clock is not None and clock.passed():
            out.extend(path[i:-1])
            break
        a, b, c = out[-1], path[i], path[i + 1]
        detour = space.distance(a, b) + space.distance(b, c) - space.distance(a, c)
        if detour <= tol * max(space.distance(a, c), 1e-12) and checker.check_motion(a, c):
            continue
        out.append(b)
    out.append(path[-1])
    return np.array(out)


def discretise(problem: Problem, path: np.ndarray, resolution: float) -> np.ndarray:
    """Insert points so consecutive points are at most ``resolution`` apart: ``(m', n)``. The
    path's own points are kept as they are (``a + 1 (b - a)`` need not be ``b`` in floating point,
    and a path must end at its goal exactly).
    """
    space = problem.space
    out = [path[:1]]
    for a, b in zip(path[:-1], path[1:], strict=True):
        k = max(1, int(math.ceil(space.distance(a, b) / resolution)))
        out.append(space.interpolate(a, b, np.arange(1, k) / k).reshape(-1, len(a)))
        out.append(b[None])
    return np.concatenate(out)
