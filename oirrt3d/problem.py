"""Planning problems: a space, a start, a goal and a checker, and nothing more.

Planners and optimisers see only this module's and :mod:`oirrt3d.validity`'s interfaces, never a
collision library, so any collision backend or configuration dimension plugs in.
"""

from __future__ import annotations

import dataclasses
import itertools
import math
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from oirrt3d.space import ConfigurationSpace, StateSpace
from oirrt3d.validity import Checker, FunctionChecker


@dataclass(frozen=True, eq=False)
class Problem:
    """Everything a planner needs: the space, start, goal (with tolerance) and a checker.

    Build one from your own functions with :meth:`from_functions`; a loaded
    :class:`~oirrt3d.scene.Scene` has one as ``scene.problem``. A goal set (several goal
    configurations, any of which will do: the inverse kinematics solutions of a pose goal) is
    ``goals``; a path then ends at (within ``goal_tolerance`` of) one of them.

    Attributes
    ----------
    space : StateSpace
    start, goal : (n,) float
        Inside the bounds (read-only arrays). ``goal`` is the goal set's first member.
    checker : Checker
    goal_tolerance : float
        Any configuration within this distance of a goal is a goal (0: the goals themselves).
    name : str
    default_planner : Recommended or None
        What runs when no planner is named, as the problem's maker recommends it (a scene's robot
        kind, :meth:`~oirrt3d.kinds.base.RobotKind.default_planner`); None: the planners' default
        for the space (:func:`~oirrt3d.planners.default_for`).
    goals : (g, n) float, optional
        The goal set, distinct states inside the bounds; ``goal`` must be its first row. Default:
        ``goal`` alone (``(1, n)``).
    goal_source : callable, optional
        ``(rng, is_valid) -> (k, n)``: more goal states (none is fine), which the planners draw
        on while they improve a path, as OMPL's ``GoalLazySamples`` (see
        :data:`oirrt3d.planners.base.GOAL_DRAWS_EVERY`); ``rng`` is the run's generator and
        ``is_valid`` the planner's own state check. None: the goal set is fixed.
    """

    space: StateSpace
    start: np.ndarray
    goal: np.ndarray
    checker: Checker
    goal_tolerance: float = 0.0
    name: str = field(default="problem")
    default_planner: Any = None
    goals: Any = None
    goal_source: Any = None

    def __post_init__(self) -> None:
        for key in ("start", "goal"):
            q = self.space.check(getattr(self, key), key)
            if not self.space.contains(q):
                if self.space.euclidean:
                    raise ValueError(f"{key}: {q.tolist()} is outside the bounds")
                raise ValueError(
                    f"{key}: {q.tolist()} is not a state of {self.space.describe()} (outside the bounds, "
                    "an angle outside [-pi, pi] or a quaternion not of unit length; space.enforce_bounds "
                    "wraps and normalises)"
                )
            q.setflags(write=False)
            object.__setattr__(self, key, q)
        object.__setattr__(self, "goals", self._goal_set())
        if self.goal_source is not None and not callable(self.goal_source):
            raise ValueError(f"goal_source: expected a function (rng, is_valid) -> states, got {self.goal_source!r}")
        tol = self.goal_tolerance
        if isinstance(tol, bool) or not isinstance(tol, (int, float)) or not math.isfinite(tol) or tol < 0:
            raise ValueError(f"goal_tolerance: expected a number >= 0, got {tol!r}")
        if not isinstance(self.checker, Checker):
            raise ValueError(
                "checker: expected an oirrt3d.validity.Checker (is_valid, check_motion, check_motions, "
                "last_valid, clearance, clearance_gradient, clone, stats, specs); subclass CheckerBase"
            )

    def _goal_set(self) -> np.ndarray:
        if self.goals is None:
            return self.goal[None]
        goals = np.array(self.goals, dtype=float)
        if goals.ndim != 2 or goals.shape[1] != self.space.dimension or not len(goals):
            raise ValueError(
                f"goals: expected a (g, {self.space.dimension}) array with g >= 1, got shape {goals.shape}"
            )
        for i, q in enumerate(goals):
            if not np.all(np.isfinite(q)) or not self.space.contains(q):
                raise ValueError(f"goals[{i}]: {q.tolist()} is not a state of {self.space.describe()}")
        if not np.array_equal(goals[0], self.goal):
            raise ValueError("goals: the first row must be goal")
        goals.setflags(write=False)
        return goals

    @property
    def dimension(self) -> int:
        """The configuration dimension n."""
        return self.space.dimension

    def with_checker(self, checker: Checker) -> Problem:
        """The same problem with another checker (e.g. ``checker.clone()`` for another thread)."""
        return dataclasses.replace(self, checker=checker)

    def with_ends(self, start: Any, goal: Any) -> Problem:
        """The same problem between other ends (the viewer's dragged start and goal; one goal)."""
        return dataclasses.replace(self, start=start, goal=goal, goals=None, goal_source=None)

    def with_goals(self, goals: Any) -> Problem:
        """The same problem with the goal set ``goals (g, n)`` (its first row becomes ``goal``)."""
        goals = np.asarray(goals, dtype=float)
        first = goals[0] if goals.ndim == 2 and len(goals) else self.goal
        return dataclasses.replace(self, goal=first, goals=goals)

    def goal_distances(self, q: np.ndarray) -> np.ndarray:
        """``(g,)``: the distance from ``q (n,)`` to each goal (in the direction of motion)."""
        return self.space.distances(q, self.goals)

    @classmethod
    def from_functions(
        cls,
        lower: Any,
        upper: Any,
        start: Any,
        goal: Any,
        is_valid: Callable[[np.ndarray], bool],
        check_motion: Callable[[np.ndarray, np.ndarray], bool] | None = None,
        *,
        weights: Any = None,
        goal_tolerance: float = 0.0,
        resolution: float | None = None,
        name: str = "problem",
    ) -> Problem:
        """A problem in any dimension from plain Python functions (no collision library).

        See :class:`~oirrt3d.validity.FunctionChecker` for ``check_motion`` and ``resolution``.
        """
        space = ConfigurationSpace(lower, upper, weights)
        checker = FunctionChecker(space, is_valid, check_motion, resolution)
        return cls(space, start, goal, checker, goal_tolerance, name)


def as_problem(obj: Any) -> Problem:
    """Accept a :class:`Problem` or anything with a ``problem`` attribute (a Scene)."""
    if isinstance(obj, Problem):
        return obj
    problem = getattr(obj, "problem", None)
    if isinstance(problem, Problem):
        return problem
    raise ValueError(f"expected a Problem or a Scene, got {type(obj).__name__}")


def verify_path(problem: Problem, path: Any, resolution: float | None = None) -> bool:
    """Independent re-check of a path.

    It must start at the start and end in the goal region (of one of the goals), and every state along every segment
    (the space's interpolation), spaced at most ``resolution`` apart (default 1/2000 of the
    extent), must pass the state check. It never calls ``check_motion``.

    Parameters
    ----------
    problem : Problem
    path : (m, n) float
    resolution : float, optional
    """
    space = problem.space
    arr = np.asarray(path, dtype=float)
    if arr.ndim != 2 or arr.shape[1] != space.dimension or len(arr) < 1:
        return False
    if space.distance(arr[0], problem.start) > 1e-9:
        return False
    if problem.goal_distances(arr[-1]).min() > problem.goal_tolerance + 1e-9:
        return False
    step = resolution or space.extent / 2000.0
    checker = problem.checker
    for a, b in zip(arr[:-1], arr[1:], strict=True):
        count = max(1, math.ceil(space.distance(a, b) / step))
        # the ends are the path's own states: interpolated at t = 1, a state at a joint limit
        # could land a rounding error outside it
        inner = (space.interpolate(a, b, t) for t in np.linspace(0.0, 1.0, count + 1)[1:-1])
        if not all(checker.is_valid(q) for q in itertools.chain([a], inner, [b])):
            return False
    return bool(arr.shape[0] > 1 or checker.is_valid(arr[0]))
