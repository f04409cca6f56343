"""The planners and :func:`plan`, the one call that runs any of them.

Without a planner named, :func:`plan`, :func:`make_planner`, ``oirrt3d plan`` and the viewer
run :data:`DEFAULT`: WP OIB-RRT with RRT-Connect's first path and the planner's own cost as the
informed bound, the best of our configurations in the side-by-side study with OMPL (ahead of
OMPL's best on all eleven problems at 10 s; docs/performance.md). The paper's plain IB-RRT is
``planner="ib-rrt"``.
"""

from __future__ import annotations

import dataclasses
from typing import Any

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


@dataclasses.dataclass(frozen=True)
class Recommended:
    """The configuration run when no planner is named.

    Attributes
    ----------
    planner, optimiser : str
    options : dict
        Planner options; any given alongside take precedence.
    name : str
        How lists and pickers show it.
    """

    planner: str
    optimiser: str
    options: dict
    name: str


DEFAULT = Recommended(
    "ib-rrt",
    "wrapping",
    {"first_tree": "connect", "informed_cost": "planner"},
    "WP OIB-RRT (connect, planner cost)",
)
"""What runs when no planner is named (see the module docstring)."""


def resolve_default(
    planner: str | None, optimiser: str | None, options: dict[str, Any]
) -> tuple[str, str | None, dict[str, Any]]:
    """``(planner, optimiser, options)`` with :data:`DEFAULT` filled in when ``planner`` is None:
    its optimiser unless another is given, its options under those given.
    """
    if planner is not None:
        return planner, optimiser, options
    return DEFAULT.planner, optimiser or DEFAULT.optimiser, {**DEFAULT.options, **options}


def _options(cls, name: str, options: dict):
    fields = {f.name for f in dataclasses.fields(cls)}
    unknown = sorted(set(options) - fields)
    if unknown:
        raise ValueError(f"{unknown[0]}: not an option of {name} (options: {', '.join(sorted(fields))})")
    return cls(**options)


def make_planner(
    problem: Any,
    planner: str | None = None,
    optimiser: str | None = None,
    optimiser_options: dict | None = None,
    **options: Any,
) -> Planner:
    """Build a planner by name (see :data:`PLANNERS`; None: :data:`DEFAULT`), optionally with a
    path optimiser (see :data:`oirrt3d.optimisers.OPTIMISERS`), with the planner's options as
    keywords.

    The planner works on its own clone of the problem's checker (``checker.clone()``), so a scene
    may be queried, or planned on by other planners, from other threads meanwhile.
    """
    problem = as_problem(problem)
    planner, optimiser, options = resolve_default(planner, optimiser, options)
    if planner not in PLANNERS:
        raise ValueError(f"planner: expected one of {', '.join(PLANNERS)}, got {planner!r}")
    problem = problem.with_checker(problem.checker.clone())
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
    out: list[tuple[str, str | None, str]] = []
    for key, name in PLANNERS.items():
        out.append((key, None, name))
        for opt, short in OPTIMISERS.items():
            out.append((key, opt, f"{short} O{name}"))
    return out


def plan(
    scene_or_problem: Any,
    planner: str | None = None,
    time_limit: float | None = None,
    max_iterations: int | None = None,
    seed: int | None = None,
    progress: ProgressCallback | None = None,
    optimiser: str | None = None,
    optimiser_options: dict | None = None,
    **options: Any,
) -> PlanResult:
    """Plan on a scene or problem with one of the planners.

    Parameters
    ----------
    scene_or_problem : Scene or Problem
    planner : {"ib-rrt", "ikn-rrt", "i-rrt-star"}, optional
        Default: :data:`DEFAULT` (WP OIB-RRT, ``first_tree="connect"``,
        ``informed_cost="planner"``; ``optimiser`` and ``options`` given with it replace its
        parts).
    time_limit : float, optional
        Seconds; default 5 when no ``max_iterations`` is given.
    max_iterations : int, optional
        With a seed and no time limit, the run is reproducible bit for bit.
    seed : int, optional
        Default: one drawn at random, used, and stored as ``result.seed`` (the run can be repeated).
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
    "DEFAULT",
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
