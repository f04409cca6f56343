"""The four path optimisers, each usable on its own, and the hook the planners call.

======== ===== ==========================================================
name     short what
======== ===== ==========================================================
pruning  PP    drop nodes whose neighbours connect directly
shortcut RS    random shortcuts between points along the path
wrapping WP    prune and pull nodes onto the obstacles (Kim & Song 2015)
gradient GB    constrained Newton steps (Campana et al. 2016)
======== ===== ==========================================================
"""

from __future__ import annotations

import math

import numpy as np

from oirrt3d.optimisers.base import OptimiseResult, PathListener
from oirrt3d.optimisers.gradient import check_waypoints, gradient
from oirrt3d.optimisers.pruning import prune
from oirrt3d.optimisers.shortcut import shortcut
from oirrt3d.optimisers.shortcut_budget import ShortcutModel, load_model, seconds_per_check
from oirrt3d.optimisers.wrapping import wrap
from oirrt3d.problem import Problem, as_problem

OPTIMISERS = {"pruning": "PP", "shortcut": "RS", "wrapping": "WP", "gradient": "GB"}
"""Optimiser names and the short names used in planner names (``RS OIB-RRT``)."""

_OPTIONS = {
    "pruning": set(),
    "shortcut": {"time_budget", "max_attempts", "max_checks", "resolution", "budget_scale"},
    "wrapping": {"tolerance", "rel_tol", "max_passes", "prune_first"},
    "gradient": {"alpha_init", "eps", "max_iterations", "bisections", "constraints", "waypoints"},
}


def _check(name: str, options: dict) -> None:
    if name not in OPTIMISERS:
        raise ValueError(f"optimiser: expected one of {', '.join(OPTIMISERS)}, got {name!r}")
    unknown = sorted(set(options) - _OPTIONS[name])
    if unknown:
        allowed = ", ".join(sorted(_OPTIONS[name])) or "none"
        raise ValueError(f"{unknown[0]}: not an option of the {name} optimiser (options: {allowed})")
    scale = options.get("budget_scale", 1.0)
    if isinstance(scale, bool) or not isinstance(scale, int | float) or not (0 < scale < math.inf):
        raise ValueError(f"budget_scale: expected a positive number, got {scale!r}")
    budgets = sorted({"time_budget", "max_attempts", "max_checks"} & set(options))
    if budgets and scale != 1.0:
        raise ValueError(f"budget_scale: scales the regressed budget, so not with {budgets[0]}")
    if not isinstance(options.get("prune_first", False), bool):
        raise ValueError(f"prune_first: expected True or False, got {options['prune_first']!r}")
    check_waypoints(options.get("waypoints"))


def optimise(
    scene_or_problem,
    path,
    optimiser: str,
    seed: int | np.random.Generator | None = None,
    deadline: float = math.inf,
    model: ShortcutModel | None = None,
    listener: PathListener | None = None,
    **options,
) -> OptimiseResult:
    """Run one optimiser on a path.

    Parameters
    ----------
    scene_or_problem : Scene or Problem
    path : (m, n) float
        A valid path.
    optimiser : {"pruning", "shortcut", "wrapping", "gradient"}
    seed : int or Generator, optional
        Randomness of the random shortcut (the others are deterministic).
    deadline : float
        A ``time.perf_counter()`` value at which to stop (anytime).
    model : ShortcutModel, optional
        Budget model of the random shortcut when no budget option is given (the shipped one
        by default); the budget is a time limit when ``deadline`` is finite and a number of
        motion checks otherwise, so that runs without a clock stay reproducible.
    listener : callable, optional
        Called as ``listener(path, cost)`` with each shorter valid path while the optimiser runs
        (at most every 20 ms), so a caller with a deadline has the path of the moment it passes.
    **options
        The optimiser's own options (see each function). The random shortcut also takes
        ``budget_scale``: a factor on the model's budget (default 1), for ablations.
    """
    problem = as_problem(scene_or_problem)
    _check(optimiser, options)
    if optimiser == "pruning":
        return prune(problem, path, deadline, listener)
    if optimiser == "wrapping":
        return wrap(problem, path, deadline, listener=listener, **options)
    if optimiser == "gradient":
        return gradient(problem, path, deadline, listener=listener, **options)
    rng = seed if isinstance(seed, np.random.Generator) else np.random.default_rng(seed)
    scale = options.pop("budget_scale", 1.0)
    if not ({"time_budget", "max_attempts", "max_checks"} & set(options)):
        model = model or load_model()
        arr = np.asarray(path, dtype=float)
        if deadline == math.inf:
            options["max_checks"] = max(1, round(scale * model.check_budget(problem, arr)))
        else:
            options["time_budget"] = scale * model.time_budget(problem, arr, seconds_per_check(problem))
    return shortcut(problem, path, rng, deadline, listener=listener, **options)


class PathOptimiser:
    """The hook a planner calls on each new or better path (the optimised informed framework)."""

    def __init__(self, problem: Problem, name: str, **options) -> None:
        _check(name, options)
        self.problem, self.name, self.options = problem, name, options
        self.short = OPTIMISERS[name]
        self.model = load_model() if name == "shortcut" else None

    def __call__(
        self, path: np.ndarray, deadline: float, rng: np.random.Generator, listener: PathListener | None = None
    ) -> OptimiseResult:
        """Optimise ``path`` until ``deadline`` (see :func:`optimise`)."""
        return optimise(self.problem, path, self.name, rng, deadline, self.model, listener, **self.options)


__all__ = [
    "OPTIMISERS",
    "OptimiseResult",
    "PathListener",
    "PathOptimiser",
    "ShortcutModel",
    "gradient",
    "optimise",
    "prune",
    "shortcut",
    "wrap",
]
