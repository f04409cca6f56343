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

import numpy as np

from oirrt3d.goals import PoseGoal
from oirrt3d.optimisers import OPTIMISERS, PathOptimiser
from oirrt3d.optimisers.options import OPTIONS as OPTIMISER_OPTIONS
from oirrt3d.optimisers.options import WrappingOptions
from oirrt3d.planners.base import Planner, PlanResult, Progress, ProgressCallback, new_seed
from oirrt3d.planners.first_path import FirstPathOptions
from oirrt3d.planners.options import changed_fields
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
    """A configuration run when no planner is named: typed, so that it is checked when defined,
    and named from what it sets, so that its name cannot go stale.

    Attributes
    ----------
    planner : str
    optimiser : str
    planner_options : InformedRRTOptions or InformedRRTStarOptions
    optimiser_settings : object
        Its optimiser's options (:mod:`oirrt3d.optimisers.options`); None: the optimiser's
        defaults.
    """

    planner: str
    optimiser: str
    planner_options: InformedRRTOptions | InformedRRTStarOptions
    optimiser_settings: Any = None

    def __post_init__(self) -> None:
        expected = InformedRRTStarOptions if self.planner == "i-rrt-star" else InformedRRTOptions
        if self.planner not in PLANNERS or not isinstance(self.planner_options, expected):
            raise ValueError(f"planner_options: expected {expected.__name__} for {self.planner!r}")
        settings = self.optimiser_settings
        if settings is not None and not isinstance(settings, OPTIMISER_OPTIONS[self.optimiser]):
            raise ValueError(f"optimiser_settings: expected {OPTIMISER_OPTIONS[self.optimiser].__name__}")

    @property
    def options(self) -> dict[str, Any]:
        """Its planner options that differ from the planner's defaults, as keywords; any given
        alongside take precedence.
        """
        return self.planner_options.keywords()

    @property
    def optimiser_options(self) -> dict[str, Any]:
        """Its optimiser options that differ from the optimiser's defaults, as keywords, used
        when that optimiser runs; any given alongside take precedence.
        """
        return {} if self.optimiser_settings is None else changed_fields(self.optimiser_settings)

    @property
    def name(self) -> str:
        """How lists, pickers and benchmark reports show it: ``"WP OIB-RRT (first_tree=connect,
        informed_cost=planner)"``.
        """
        given = ", ".join(f"{k}={v}" for k, v in {**self.options, **self.optimiser_options}.items())
        return f"{OPTIMISERS[self.optimiser]} O{PLANNERS[self.planner]} ({given})"


DEFAULT = Recommended(
    "ib-rrt",
    "wrapping",
    InformedRRTOptions(first=FirstPathOptions(tree="connect"), informed_cost="planner"),
)
"""What runs when no planner is named, in every space but a rigid body's."""

RIGID_BODY_DEFAULT = Recommended(
    "ib-rrt",
    "wrapping",
    InformedRRTOptions(
        first=FirstPathOptions(tree="lazy-connect", lazy_depth=6, greedy_after=3000),
        tree_iterations_factor=5,
        informed_cost="planner",
    ),
    WrappingOptions(prune_first=True),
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


ONE_WAY_DEFAULT = Recommended("ib-rrt", "shortcut", InformedRRTOptions(informed_cost="planner"))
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
        return InformedRRTStar(problem, InformedRRTStarOptions.from_keywords(options, planner), optimiser=hook)
    if planner == "ib-rrt" and options.get("k", 1) != 1:
        raise ValueError("k: IB-RRT uses k = 1; use planner 'ikn-rrt' for k > 1")
    if planner == "ikn-rrt":
        options.setdefault("k", IKN_DEFAULT_K)
        if not isinstance(options["k"], int) or options["k"] < 2:
            raise ValueError("k: IKN-RRT needs an integer k >= 2; use planner 'ib-rrt' for k = 1")
    return InformedRRT(problem, InformedRRTOptions.from_keywords(options, planner), optimiser=hook)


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
    goal: Any = None,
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
    goal : PoseGoal or (g, n) float, optional
        Instead of the problem's goal: a pose (a scene only; its goal set is
        :meth:`~oirrt3d.scene.Scene.with_pose_goal`'s, found with the run's seed, and the result
        has its ``pose_error``), or a goal set of states.
    **options
        The planner's options (:class:`InformedRRTOptions`, :class:`InformedRRTStarOptions`).
    """
    if isinstance(goal, PoseGoal):
        if not hasattr(scene_or_problem, "with_pose_goal"):
            raise ValueError("goal: a pose goal needs a scene (its robot), not a bare Problem")
        seed = new_seed() if seed is None else seed
        scene_or_problem = scene_or_problem.with_pose_goal(goal, seed)
    elif goal is not None:
        scene_or_problem = as_problem(scene_or_problem).with_goals(np.atleast_2d(np.asarray(goal, dtype=float)))
    p = make_planner(scene_or_problem, planner, optimiser, optimiser_options, **options)
    result = p.solve(time_limit=time_limit, max_iterations=max_iterations, seed=seed, progress=progress)
    if isinstance(goal, PoseGoal) and result.path is not None:
        result = dataclasses.replace(result, pose_error=scene_or_problem.pose_error(result.path[-1]))
    return result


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
