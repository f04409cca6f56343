"""The planners and :func:`plan`, the one call that runs any of them.

Without a planner named, :func:`plan`, :func:`make_planner`, ``oirrt3d plan`` and the viewer
run the default for the problem's space (:func:`default_for`): WP OIB-RRT with the planner's own
cost as the informed bound and RRT-Connect's two trees for the first path, the best of our
configurations in the side-by-side studies with OMPL (docs/performance.md). For a rigid body
(SE(2), SE(3), R^3 x SO(2): :data:`RIGID_BODY_DEFAULT`) the first trees check their segments
lazily, up to six deep, and turn greedy after 3000 iterations, and the wrapping prunes each path
first; everywhere else (:data:`DEFAULT`: points and spheres in R^n, arms) they check each segment
as it grows. The paper's plain IB-RRT is ``planner="ib-rrt"``.
"""

from __future__ import annotations

import dataclasses
from typing import Any

from oirrt3d.optimisers import OPTIMISERS, PathOptimiser
from oirrt3d.planners.base import Planner, PlanResult, Progress, ProgressCallback
from oirrt3d.planners.rrt import InformedRRT, InformedRRTOptions
from oirrt3d.planners.rrt_star import InformedRRTStar, InformedRRTStarOptions
from oirrt3d.problem import as_problem
from oirrt3d.space import StateSpace, is_rigid_body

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
    optimiser_options : dict
        Options of its optimiser, used when that optimiser runs; any given alongside take
        precedence.
    """

    planner: str
    optimiser: str
    options: dict
    name: str
    optimiser_options: dict = dataclasses.field(default_factory=dict)


DEFAULT = Recommended(
    "ib-rrt",
    "wrapping",
    {"first_tree": "connect", "informed_cost": "planner"},
    "WP OIB-RRT (connect, planner cost)",
)
"""What runs when no planner is named, in every space but a rigid body's."""

RIGID_BODY_DEFAULT = Recommended(
    "ib-rrt",
    "wrapping",
    {
        "first_tree": "lazy-connect",
        "first_lazy_depth": 6,
        "first_greedy_after": 3000,
        "tree_iterations_factor": 5,
        "informed_cost": "planner",
    },
    "WP OIB-RRT (lazy connect to depth 6, greedy after 3000, 5x tree budget, prune first, planner cost)",
    {"prune_first": True},
)
"""What runs when no planner is named for a rigid body (:func:`oirrt3d.space.is_rigid_body`).

A rigid body's segment check is many clearance queries (conservative advancement), and most of
the first trees' segments never join a path: checking them only when a node grows a child or a
path forms found the first path sooner on the hard OMPL.app problems, and letting a node grow on
up to five uncertified segments above it (``first_lazy_depth=6``) sooner still (Apartment's
median about 5.2 -> 2 s, alpha-1.5's 7.6 -> 4.6 s). A point's or sphere's
segment is one capsule query, so R^n keeps the plain trees. After 3000 iterations without a path
(about a second of an SE(3) problem) both trees grow greedily in half steps, which found the
first path about twice as often by 10 s on the hard problems and leaves the quick ones as they
were. The later one-tree RRTs need more iterations than the two trees did, so a tree may go five
times the first path's iterations without improving (twice in R^n), which shortened Home's paths
by 60 s. The wrapping prunes each path before it pulls nodes (``prune_first``), which shortens
the first paths of Home and Apartment sooner.
"""


ONE_WAY_DEFAULT = Recommended(
    "ib-rrt",
    "shortcut",
    {"informed_cost": "planner"},
    "RS OIB-RRT (one tree, planner cost)",
)
"""What runs when no planner is named in a space whose motions go one way
(:attr:`~oirrt3d.space.StateSpace.symmetric` false: a forward-only car): one tree from the start,
since a goal tree's edges would be driven backwards, and the random shortcut, which joins states
along the path by the space's own curves."""


def default_for(space: StateSpace | None) -> Recommended:
    """The configuration run when no planner is named, for a problem in ``space`` (None: the
    one for every space but a rigid body's and a one-way space's).
    """
    if space is not None and not space.symmetric:
        return ONE_WAY_DEFAULT
    return RIGID_BODY_DEFAULT if space is not None and is_rigid_body(space) else DEFAULT


def resolve_default(
    planner: str | None,
    optimiser: str | None,
    options: dict[str, Any],
    space: StateSpace | None = None,
    optimiser_options: dict[str, Any] | None = None,
    default: Recommended | None = None,
) -> tuple[str, str | None, dict[str, Any], dict[str, Any]]:
    """``(planner, optimiser, options, optimiser_options)`` with the default filled in when
    ``planner`` is None: ``default`` (a robot kind's, :meth:`~oirrt3d.kinds.base.RobotKind.default_planner`)
    or else :func:`default_for` ``space``; its optimiser unless another is given, its options
    under those given, and its optimiser's options under those given when its optimiser runs.
    """
    optimiser_options = dict(optimiser_options or {})
    if planner is not None:
        return planner, optimiser, options, optimiser_options
    default = default or default_for(space)
    if optimiser in (None, default.optimiser):
        optimiser_options = {**default.optimiser_options, **optimiser_options}
    return default.planner, optimiser or default.optimiser, {**default.options, **options}, optimiser_options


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
    """Build a planner by name (see :data:`PLANNERS`; None: the problem's ``default_planner``, else
    :func:`default_for` its space), optionally with a path optimiser (see
    :data:`oirrt3d.optimisers.OPTIMISERS`), with the planner's options as keywords.

    The planner works on its own clone of the problem's checker (``checker.clone()``), so a scene
    may be queried, or planned on by other planners, from other threads meanwhile.
    """
    problem = as_problem(problem)
    planner, optimiser, options, optimiser_options = resolve_default(
        planner, optimiser, options, problem.space, optimiser_options, problem.default_planner
    )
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
        Default: :func:`default_for` the problem's space (WP OIB-RRT, ``first_tree="connect"``,
        or for a rigid body ``"lazy-connect"`` with ``first_lazy_depth=6``,
        ``first_greedy_after=3000``, ``tree_iterations_factor=5`` and the wrapping's
        ``prune_first=True``, and ``informed_cost="planner"``; ``optimiser`` and ``options``
        given with it replace its parts).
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
    "ONE_WAY_DEFAULT",
    "RIGID_BODY_DEFAULT",
    "InformedRRT",
    "InformedRRTOptions",
    "InformedRRTStar",
    "InformedRRTStarOptions",
    "PlanResult",
    "Planner",
    "Progress",
    "default_for",
    "make_planner",
    "plan",
    "planner_names",
]
