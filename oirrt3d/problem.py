"""Planning problems: a space, a start, a goal and a validity checker, and nothing more.

Planners and optimisers see only this module's interfaces, never a collision library, so any
collision backend or configuration dimension plugs in.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Protocol, runtime_checkable

import numpy as np

from oirrt3d.space import ConfigurationSpace


@dataclass
class CheckStats:
    """Counters kept by a checker. Planners and benchmarks read (and may reset) them."""

    state_checks: int = 0
    motion_checks: int = 0
    distance_queries: int = 0
    check_time: float = 0.0
    """Seconds spent inside the checker's state, motion and distance calls."""
    backend_time: float = 0.0
    """Seconds spent inside the collision backend itself (FCL queries), a part of check_time."""

    def snapshot(self) -> dict[str, float]:
        return {
            "state_checks": self.state_checks,
            "motion_checks": self.motion_checks,
            "distance_queries": self.distance_queries,
            "check_time": self.check_time,
            "backend_time": self.backend_time,
        }

    def reset(self) -> None:
        self.state_checks = self.motion_checks = self.distance_queries = 0
        self.check_time = self.backend_time = 0.0


@runtime_checkable
class Checker(Protocol):
    """What a planner needs to know about the world.

    ``check_motion(a, b)`` must be False whenever any configuration on the straight segment from
    ``a`` to ``b`` is invalid, endpoints included.
    """

    stats: CheckStats

    def is_valid(self, q: np.ndarray) -> bool: ...

    def check_motion(self, a: np.ndarray, b: np.ndarray) -> bool: ...


class FunctionChecker:
    """A checker built from the user's own functions, for any dimension.

    Parameters
    ----------
    space : ConfigurationSpace
        Used for the bounds (configurations outside them are invalid) and for the motion
        resolution.
    is_valid : callable ``(n,) float -> bool``
        The user's state check (collision, joint limits, ...).
    check_motion : callable ``((n,), (n,)) -> bool``, optional
        The user's exact segment check. Without one, segments are checked at states spaced at most
        ``resolution`` apart (weighted distance): an **approximate** check, as good as that
        resolution.
    resolution : float, optional
        Spacing of the discrete motion check; default 0.5 % of the space's extent.
    """

    def __init__(
        self,
        space: ConfigurationSpace,
        is_valid: Callable[[np.ndarray], bool],
        check_motion: Callable[[np.ndarray, np.ndarray], bool] | None = None,
        resolution: float | None = None,
    ) -> None:
        if not callable(is_valid):
            raise ValueError("is_valid: expected a callable q -> bool")
        if check_motion is not None and not callable(check_motion):
            raise ValueError("check_motion: expected a callable (a, b) -> bool or None")
        if resolution is not None and not (np.isfinite(resolution) and resolution > 0):
            raise ValueError(f"resolution: expected a positive number, got {resolution!r}")
        self.space = space
        self._is_valid = is_valid
        self._check_motion = check_motion
        self.resolution = float(resolution) if resolution is not None else 0.005 * space.extent
        self.stats = CheckStats()

    def is_valid(self, q: np.ndarray) -> bool:
        t0 = time.perf_counter()
        self.stats.state_checks += 1
        ok = bool(self.space.contains(q)) and bool(self._is_valid(q))
        self.stats.check_time += time.perf_counter() - t0
        return ok

    def check_motion(self, a: np.ndarray, b: np.ndarray) -> bool:
        t0 = time.perf_counter()
        self.stats.motion_checks += 1
        try:
            if not (self.space.contains(a) and self.space.contains(b)):
                return False
            if self._check_motion is not None:
                return bool(self._is_valid(a) and self._is_valid(b) and self._check_motion(a, b))
            steps = max(1, int(np.ceil(self.space.distance(a, b) / self.resolution)))
            # Endpoints first: most invalid segments end in collision.
            if not (self._is_valid(b) and self._is_valid(a)):
                return False
            return all(self._is_valid(a + (i / steps) * (b - a)) for i in range(1, steps))
        finally:
            self.stats.check_time += time.perf_counter() - t0


@dataclass(frozen=True, eq=False)
class Problem:
    """Everything a planner needs: the space, start, goal (with tolerance) and a checker.

    Build one from your own functions with :meth:`from_functions`; a loaded
    :class:`~oirrt3d.scene.Scene` converts with ``scene.problem``.
    """

    space: ConfigurationSpace
    start: np.ndarray
    goal: np.ndarray
    checker: Checker
    goal_tolerance: float = 0.0
    name: str = field(default="problem")

    def __post_init__(self) -> None:
        n = self.space.dimension
        for key in ("start", "goal"):
            q = self.space.check(getattr(self, key), key)
            if not self.space.contains(q):
                raise ValueError(f"{key}: {q.tolist()} is outside the bounds")
            q.setflags(write=False)
            object.__setattr__(self, key, q)
        tol = self.goal_tolerance
        if not (isinstance(tol, (int, float)) and np.isfinite(tol) and tol >= 0):
            raise ValueError(f"goal_tolerance: expected a number >= 0, got {tol!r}")
        if not isinstance(self.checker, Checker):
            raise ValueError("checker: expected an object with is_valid(q), check_motion(a, b) and stats")
        assert self.start.shape == (n,)

    @property
    def dimension(self) -> int:
        return self.space.dimension

    @property
    def problem(self) -> Problem:
        return self

    @classmethod
    def from_functions(
        cls,
        lower,
        upper,
        start,
        goal,
        is_valid: Callable[[np.ndarray], bool],
        check_motion: Callable[[np.ndarray, np.ndarray], bool] | None = None,
        *,
        weights=None,
        goal_tolerance: float = 0.0,
        resolution: float | None = None,
        name: str = "problem",
    ) -> Problem:
        """A problem in any dimension from plain Python functions (no collision library).

        See :class:`FunctionChecker` for ``check_motion`` and ``resolution``.
        """
        space = ConfigurationSpace(lower, upper, weights)
        checker = FunctionChecker(space, is_valid, check_motion, resolution)
        return cls(space, start, goal, checker, goal_tolerance, name)


def as_problem(obj) -> Problem:
    """Accept a :class:`Problem` or anything with a ``problem`` attribute (a Scene)."""
    if isinstance(obj, Problem):
        return obj
    problem = getattr(obj, "problem", None)
    if isinstance(problem, Problem):
        return problem
    raise ValueError(f"expected a Problem or a Scene, got {type(obj).__name__}")


def verify_path(problem: Problem, path, resolution: float | None = None) -> bool:
    """Independent re-check of a path: it must start at the start, end in the goal region, and
    every state along every segment, spaced at most ``resolution`` apart (default 1/2000 of the
    extent), must pass the state check. It never calls ``check_motion``.
    """
    space = problem.space
    path = np.asarray(path, dtype=float)
    if path.ndim != 2 or path.shape[1] != space.dimension or len(path) < 1:
        return False
    if not np.allclose(path[0], problem.start, rtol=0.0, atol=1e-9):
        return False
    if space.distance(path[-1], problem.goal) > problem.goal_tolerance + 1e-9:
        return False
    step = resolution or space.extent / 2000.0
    checker = problem.checker
    for a, b in zip(path[:-1], path[1:], strict=True):
        count = max(1, int(np.ceil(space.distance(a, b) / step)))
        for t in np.linspace(0.0, 1.0, count + 1):
            if not checker.is_valid(a + t * (b - a)):
                return False
    return bool(path.shape[0] > 1 or checker.is_valid(path[0]))
