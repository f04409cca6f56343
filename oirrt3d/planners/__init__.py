"""The planners and :func:`plan`, the one call that runs any of them."""

from __future__ import annotations

import dataclasses

from oirrt3d.optimisers import OPTIMISERS, PathOptimiser
from oirrt3d.planners.base import Planner, PlanResult, Progress, ProgressCallback
from oirrt3d.planners.rrt import InformedRRT, InformedRRTOptions
from oirrt3d.planners.rrt_star import InformedRRTStar, InformedRRTStarOptions
from oirrt3d.problem import as_problem

PLANNERS = {
    "ib-rrt": "IB-RRT",
    "ikn-rrt": "IKN-RRT",
    "i-rrt-star": "I-RRT*",
}
"""Planner names (as the API and the command line take them) and the paper's names."""

IKN_DEFAULT_K = 10


def _options(cls, name: str, options: dict):
    fields = {f.name for f in dataclasses.fields(cls)}
    unknown = sorted(set(options) - fields)
    if unknown:
        raise ValueError(f"{unknown[0]}: not an option of {name} (options: {', '.join(sorted(fields))})")
    return cls(**options)


def make_planner(
    problem, planner: str = "ib-rrt", optimiser: str | None = None, optimiser_options: dict | None = None, **options
) -> Planner:
    """Build a planner by name (see :data:`PLANNERS`), optionally with a path optimiser (see
    :data:`oirrt3d.optimisers.OPTIMISERS`), with the planner's options as keywords."""
    problem = as_problem(problem)
    if planner not in PLANNERS:
        raise ValueError(f"planner: expected one of {', '.join(PLANNERS)}, got {planner!r}")
    hook = None
    if optimiser is not None:
        hook = PathOptimiser(problem, optimiser, **(optimiser_options or {}))
    elif optimiser_options:
        raise ValueError("optimiser_options: given without an optimiser")
    if planner == "i-rrt-star":
        return InformedRRTStar(problem, _options(InformedRRTStarOptions, planner, options), optimiser=hook)
    if planner == "ib-rrt" and options.get("k", 1) != 1:
        raise ValueError("k: IB-RRT uses k = 1; use planner 'ikn-rrt' for k > 1")
    if planner == "ikn-rrt":
        options.setdefault("k", IKN_DEFAULT_K)
        if not isinstance(options["k"], int) or options["k"] < 2:
            raise ValueError("k: IKN-RRT needs an integer k >= 2; use planner 'ib-rrt' for k = 1")
    return InformedRRT(problem, _options(InformedRRTOptions, planner, options), optimiser=hook)


def planner_names() -> list[tuple[str, str | None, str]]:
    """All fifteen combinations: ``(planner, optimiser or None, the paper's name)``."""
    out = []
    for key, name in PLANNERS.items():
        out.append((key, None, name))
        for opt, short in OPTIMISERS.items():
            out.append((key, opt, f"{short} O{name}"))
    return out


def plan(
    scene_or_problem,
    planner: str = "ib-rrt",
    time_limit: float | None = None,
    max_iterations: int | None = None,
    seed: int | None = None,
    progress: ProgressCallback | None = None,
    optimiser: str | None = None,
    optimiser_options: dict | None = None,
    **options,
) -> PlanResult:
    """Plan on a scene or problem with one of the planners.

    Parameters
    ----------
    scene_or_problem : Scene or Problem
    planner : {"ib-rrt", "ikn-rrt", "i-rrt-star"}
    time_limit : float, optional
        Seconds; default 5 when no ``max_iterations`` is given.
    max_iterations : int, optional
        With a seed and no time limit, the run is reproducible bit for bit.
    seed : int, optional
    progress : callable, optional
        Receives :class:`Progress` reports at a bounded rate.
    optimiser : {"pruning", "shortcut", "wrapping", "gradient"}, optional
        Optimise every new path before its cost feeds informed sampling: OIB-RRT, OIKN-RRT,
        OI-RRT* (e.g. "RS OIB-RRT").
    optimiser_options : dict, optional
        The optimiser's options (see :func:`oirrt3d.optimisers.optimise`).
    **options
        The planner's options (:class:`InformedRRTOptions`, :class:`InformedRRTStarOptions`).
    """
    p = make_planner(scene_or_problem, planner, optimiser, optimiser_options, **options)
    return p.solve(time_limit=time_limit, max_iterations=max_iterations, seed=seed, progress=progress)


__all__ = [
    "PLANNERS",
    "InformedRRT",
    "InformedRRTOptions",
    "InformedRRTStar",
    "InformedRRTStarOptions",
    "PlanResult",
    "Planner",
    "Progress",
    "make_planner",
    "plan",
    "planner_names",
]
