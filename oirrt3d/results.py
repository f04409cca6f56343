"""Planning results and their traces: what a run returns, how its cost evolves, its JSON form."""

from __future__ import annotations

import math
from collections.abc import Iterable
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

if TYPE_CHECKING:
    from oirrt3d.trajectory import Limits, Trajectory

Trace = tuple[tuple[float, float], ...]
"""``((seconds, cost), ...)``: a cost at every improvement, times rising, costs falling."""


@dataclass(frozen=True)
class PlanResult:
    """The outcome of one planning run.

    Attributes
    ----------
    planner : str
        Display name, e.g. ``"IB-RRT"`` or ``"RS OIB-RRT"``.
    solved : bool
    path : (m, n) float or None
        The best path, start to goal; every segment passed the checker's ``check_motion``.
    cost : float
        Its weighted length (inf when unsolved).
    trace : tuple of (seconds, cost)
        The incumbent's cost at every improvement; the first entry is the first solution and the
        costs never increase. With an optimiser, each new planner path enters when it is found,
        then the optimiser's shorter paths as it finds them (at most every 20 ms) and its result.
    raw_trace : tuple of (seconds, cost)
        The planner's own path cost at each of its improvements, before any path optimiser.
    stats : dict
        ``iterations``, ``passed_over``, ``trees``, ``nodes``, ``state_checks``,
        ``motion_checks``, ``distance_queries``, ``check_time``, ``backend_time`` (seconds inside
        FCL), ``time``, ``optimiser_calls``, ``optimiser_time``, ``lazy_cuts`` (segments of the lazy
        RRT-Connect that failed their deferred motion check, each cut from its tree) and
        ``informed_acceptance`` (the fraction of informed sampling's superset draws kept by the
        true heuristic; 1.0 where the informed set is sampled directly).
    seed : int or None
    goal_index : int or None
        Which of the problem's goals (a row of ``problem.goals``) the path ends at (within the
        goal tolerance; the nearest); None when unsolved.
    pose_error : (float, float) or None
        With a pose goal (``plan(..., goal=PoseGoal(...))``): metres and radians between the
        goal link at the path's end and the pose.
    goals : (g, n) float or None
        The goal set the run ended with, when it grew from the problem's (its ``goal_source``);
        ``goal_index`` is a row of it then. None: the problem's own.
    """

    planner: str
    solved: bool
    path: np.ndarray | None
    cost: float
    trace: Trace
    raw_trace: Trace
    stats: dict[str, float]
    seed: int | None
    goal_index: int | None = None
    pose_error: tuple[float, float] | None = None
    goals: np.ndarray | None = None

    @property
    def first_solution_time(self) -> float:
        """Seconds to the first path (inf when unsolved)."""
        return self.trace[0][0] if self.trace else math.inf

    def trajectory(
        self, problem: Any, limits: Limits | None = None, *, blend: float = 0.5, resolution: float | None = None
    ) -> Trajectory:
        """The path timed under ``limits`` (see :func:`oirrt3d.trajectory.time_parameterise`).

        Parameters
        ----------
        problem : Problem or Scene
            The problem the path was planned on (its checker re-checks the blends).
        limits : Limits or None
            Default: a scene's own (its ``[limits]`` table, a URDF's joint velocities).
        blend, resolution
            As :func:`~oirrt3d.trajectory.time_parameterise` takes them.
        """
        from oirrt3d.problem import as_problem
        from oirrt3d.trajectory import time_parameterise

        if self.path is None:
            raise ValueError("no path to time: the run found none")
        if limits is None:
            own = getattr(problem, "limits", None)
            if not callable(own):
                raise ValueError("limits: needed (a Problem has none of its own; a Scene has its [limits] table)")
            limits = own(names=("velocity", "acceleration"))
        p = as_problem(problem)
        return time_parameterise(p.space, p.checker, self.path, limits, blend=blend, resolution=resolution)


def cost_at(trace: Iterable[tuple[float, float]] | Iterable[list[float]], t: float) -> float:
    """The best cost reached by time ``t`` in a ``[(time, cost), ...]`` trace (inf before)."""
    best = math.inf
    for when, cost in trace:
        if when > t:
            break
        best = cost
    return best


def costs_at(trace: Iterable[tuple[float, float]] | Iterable[list[float]], times: Iterable[float]) -> np.ndarray:
    """:func:`cost_at` at each of ``times``, with one sorted search: ``(len(times),)`` float."""
    pairs = np.asarray(list(trace), dtype=float).reshape(-1, 2)
    t = np.asarray(list(times), dtype=float)
    out = np.full(t.shape, math.inf)
    if len(pairs):
        index = np.searchsorted(pairs[:, 0], t, side="right") - 1
        out[index >= 0] = pairs[index[index >= 0], 1]
    return out


def finite_or_none(x: float) -> float | None:
    """``x``, or None for inf and NaN (JSON has no infinity)."""
    return x if math.isfinite(x) else None


RESULT_FORMAT = ("oirrt3d-result", 1)
"""The JSON result's ``format`` and ``version``."""


def result_json(
    scene_name: str,
    result: PlanResult,
    optimiser: str | None,
    seed: int | None,
    time_limit: float | None,
    max_iterations: int | None,
    provenance: dict[str, Any] | None = None,
) -> dict[str, Any]:
    """The JSON form of a plan result (``oirrt3d plan --out``, the viewer's "Path (JSON)").

    ``provenance`` is the scene's (:meth:`oirrt3d.scene.Scene.provenance`: its file, the hash of
    its content, its space and coordinate names), stored as ``scene_file``.
    """
    from oirrt3d.version import __version__

    return {
        "format": RESULT_FORMAT[0],
        "version": RESULT_FORMAT[1],
        "oirrt3d": __version__,
        "scene": scene_name,
        "scene_file": provenance,
        "planner": result.planner,
        "optimiser": optimiser,
        "seed": seed,
        "time_limit": time_limit,
        "max_iterations": max_iterations,
        "solved": result.solved,
        "cost": finite_or_none(result.cost),
        "path": None if result.path is None else result.path.tolist(),
        "trace": [list(p) for p in result.trace],
        "raw_trace": [list(p) for p in result.raw_trace],
        "stats": result.stats,
        "goal_index": result.goal_index,
        "pose_error": None if result.pose_error is None else list(result.pose_error),
    }
