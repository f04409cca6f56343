"""The planners and :func:`plan`, the one call that runs any of them."""

from __future__ import annotations

import dataclasses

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


def make_planner(problem, planner: str = "ib-rrt", **options) -> Planner:
    """Build a planner by name (see :data:`PLANNERS`) with its options as keywords."""
    problem = as_problem(problem)
    if planner == "ib-rrt":
        if options.get("k", 1) != 1:
            raise ValueError("k: IB-RRT uses k = 1; use planner 'ikn-rrt' for k > 1")
        return InformedRRT(problem, _options(InformedRRTOptions, planner, options))
    if planner == "ikn-rrt":
        options.setdefault("k", IKN_DEFAULT_K)
        if options["k"] < 2:
            raise ValueError("k: IKN-RRT needs k >= 2; use planner 'ib-rrt' for k = 1")
        return InformedRRT(problem, _options(InformedRRTOptions, planner, options))
    if planner == "i-rrt-star":
        return InformedRRTStar(problem, _options(InformedRRTStarOptions, planner, options))
    raise ValueError(f"planner: expected one of {', '.join(PLANNERS)}, got {planner!r}")


def plan(
    scene_or_problem,
    planner: str = "ib-rrt",
    time_limit: float | None = None,
    max_iterations: int | None = None,
    seed: int | None = None,
    progress: ProgressCallback | None = None,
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
    **options
        The planner's options (:class:`InformedRRTOptions`, :class:`InformedRRTStarOptions`).
    """
    p = make_planner(scene_or_problem, planner, **options)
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
]
