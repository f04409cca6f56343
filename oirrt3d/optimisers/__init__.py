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

import dataclasses
import math
from typing import Any

import numpy as np

from oirrt3d.optimisers.base import OptimiseResult, PathListener
from oirrt3d.optimisers.gradient import gradient
from oirrt3d.optimisers.options import (
    OPTIONS,
    GradientOptions,
    PruningOptions,
    ShortcutOptions,
    WrappingOptions,
    options_for,
)
from oirrt3d.optimisers.pruning import prune
from oirrt3d.optimisers.shortcut import shortcut
from oirrt3d.optimisers.shortcut_budget import ShortcutModel, load_model, seconds_per_check
from oirrt3d.optimisers.wrapping import wrap
from oirrt3d.problem import Problem, as_problem

OPTIMISERS = {"pruning": "PP", "shortcut": "RS", "wrapping": "WP", "gradient": "GB"}
"""Optimiser names and the short names used in planner names (``RS OIB-RRT``)."""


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
    return run_optimiser(as_problem(scene_or_problem), path, optimiser, options_for(optimiser, options), seed,
                         deadline, model, listener)  # fmt: skip


def run_optimiser(
    problem: Problem,
    path,
    optimiser: str,
    settings: Any,
    seed: int | np.random.Generator | None = None,
    deadline: float = math.inf,
    model: ShortcutModel | None = None,
    listener: PathListener | None = None,
) -> OptimiseResult:
    """:func:`optimise` with the optimiser's options already checked (``settings``: one of
    :data:`~oirrt3d.optimisers.options.OPTIONS`' classes, built by
    :func:`~oirrt3d.optimisers.options.options_for`).
    """
    if isinstance(settings, PruningOptions):
        return prune(problem, path, deadline, listener)
    if isinstance(settings, WrappingOptions):
        return wrap(problem, path, deadline, listener=listener, **dataclasses.asdict(settings))
    if isinstance(settings, GradientOptions):
        return gradient(problem, path, deadline, listener=listener, **dataclasses.asdict(settings))
    assert isinstance(settings, ShortcutOptions), optimiser
    rng = seed if isinstance(seed, np.random.Generator) else np.random.default_rng(seed)
    budget = {k: getattr(settings, k) for k in ("time_budget", "max_attempts", "max_checks")}
    if not settings.budgets:
        model = model or load_model()
        arr = np.asarray(path, dtype=float)
        if deadline == math.inf:
            budget["max_checks"] = max(1, round(settings.budget_scale * model.check_budget(problem, arr)))
        else:
            budget["time_budget"] = settings.budget_scale * model.time_budget(problem, arr, seconds_per_check(problem))
    return shortcut(problem, path, rng, deadline, resolution=settings.resolution, listener=listener, **budget)


class PathOptimiser:
    """The hook a planner calls on each new or better path (the optimised informed framework)."""

    def __init__(self, problem: Problem, name: str, **options) -> None:
        self.settings = options_for(name, options)
        """The optimiser's options, checked (a frozen dataclass of every option)."""
        self.problem, self.name, self.options = problem, name, options
        self.short = OPTIMISERS[name]
        self.model = load_model() if name == "shortcut" else None

    def __call__(
        self, path: np.ndarray, deadline: float, rng: np.random.Generator, listener: PathListener | None = None
    ) -> OptimiseResult:
        """Optimise ``path`` until ``deadline`` (see :func:`optimise`)."""
        return run_optimiser(self.problem, path, self.name, self.settings, rng, deadline, self.model, listener)


__all__ = [
    "OPTIMISERS",
    "OPTIONS",
    "GradientOptions",
    "PruningOptions",
    "ShortcutOptions",
    "WrappingOptions",
    "options_for",
    "run_optimiser",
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
