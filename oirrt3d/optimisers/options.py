"""Each optimiser's options as a frozen dataclass, checked when built: what the command line's
``--optimiser-option``, a benchmark file's ``optimiser_options`` and the viewer's box become.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import Any

from oirrt3d.optimisers.gradient import check_waypoints


def _positive(name: str, value: Any, integer: bool = False, none: bool = True) -> None:
    if value is None and none:
        return
    kind = int if integer else (int, float)
    if isinstance(value, bool) or not isinstance(value, kind) or not (0 < value < math.inf):
        what = "a positive whole number" if integer else "a positive number"
        raise ValueError(f"{name}: expected {what}, got {value!r}")


@dataclass(frozen=True)
class PruningOptions:
    """Path pruning takes no options."""


@dataclass(frozen=True)
class ShortcutOptions:
    """The random shortcut's (:func:`~oirrt3d.optimisers.shortcut.shortcut`).

    Attributes
    ----------
    time_budget, max_attempts, max_checks : float, int, int or None
        Its budget; none given: the shipped model's (a time when a deadline is set, motion
        checks otherwise).
    resolution : float or None
        Spacing of the points it picks along the path.
    budget_scale : float
        A factor on the model's budget (only without a budget given), for ablations.
    """

    time_budget: float | None = None
    max_attempts: int | None = None
    max_checks: int | None = None
    resolution: float | None = None
    budget_scale: float = 1.0

    def __post_init__(self) -> None:
        _positive("time_budget", self.time_budget)
        _positive("max_attempts", self.max_attempts, integer=True)
        _positive("max_checks", self.max_checks, integer=True)
        _positive("resolution", self.resolution)
        _positive("budget_scale", self.budget_scale, none=False)
        if self.budgets and self.budget_scale != 1.0:
            raise ValueError(f"budget_scale: scales the regressed budget, so not with {self.budgets[0]}")

    @property
    def budgets(self) -> list[str]:
        """The budget options given, by name."""
        return [k for k in ("max_attempts", "max_checks", "time_budget") if getattr(self, k) is not None]


@dataclass(frozen=True)
class WrappingOptions:
    """The wrapping process's (:func:`~oirrt3d.optimisers.wrapping.wrap`).

    Attributes
    ----------
    tolerance : float or None
        How close a pulled node comes to the obstacles (default from the checker's resolution).
    rel_tol : float
        Stop when a pass shortens the path by less than this fraction.
    max_passes : int
    prune_first : bool
        Prune the path before pulling its nodes.
    """

    tolerance: float | None = None
    rel_tol: float = 1e-3
    max_passes: int = 10
    prune_first: bool = False

    def __post_init__(self) -> None:
        _positive("tolerance", self.tolerance)
        _positive("rel_tol", self.rel_tol, none=False)
        _positive("max_passes", self.max_passes, integer=True, none=False)
        if not isinstance(self.prune_first, bool):
            raise ValueError(f"prune_first: expected True or False, got {self.prune_first!r}")


GRADIENT_CONSTRAINTS = ("inequality", "equality")
"""The gradient optimiser's two ways with the clearance constraints."""


@dataclass(frozen=True)
class GradientOptions:
    """Gradient-based optimisation's (:func:`~oirrt3d.optimisers.gradient.gradient`).

    Attributes
    ----------
    alpha_init, eps : float
        The first step's size and the convergence threshold.
    max_iterations, bisections : int
    constraints : {"inequality", "equality"}
    waypoints : int or None
        Resample the path to this many waypoints first (at least 3); None keeps its own.
    """

    alpha_init: float = 0.25
    eps: float = 1e-5
    max_iterations: int = 200
    bisections: int = 10
    constraints: str = "inequality"
    waypoints: int | None = None

    def __post_init__(self) -> None:
        a = self.alpha_init
        if isinstance(a, bool) or not isinstance(a, (int, float)) or not 0.0 < a < 1.0:
            raise ValueError(f"alpha_init: expected a number in (0, 1), got {a!r}")
        _positive("eps", self.eps, none=False)
        _positive("max_iterations", self.max_iterations, integer=True, none=False)
        _positive("bisections", self.bisections, integer=True, none=False)
        if self.constraints not in GRADIENT_CONSTRAINTS:
            raise ValueError(f"constraints: expected 'inequality' or 'equality', got {self.constraints!r}")
        check_waypoints(self.waypoints)


OPTIONS: dict[str, type] = {
    "pruning": PruningOptions,
    "shortcut": ShortcutOptions,
    "wrapping": WrappingOptions,
    "gradient": GradientOptions,
}
"""Each optimiser's options class."""


def options_for(name: str, given: dict[str, Any]) -> Any:
    """The options of optimiser ``name`` from ``given`` (names to values), checked: an unknown
    name or a bad value is a ``ValueError`` naming it.
    """
    if name not in OPTIONS:
        raise ValueError(f"optimiser: expected one of {', '.join(OPTIONS)}, got {name!r}")
    cls = OPTIONS[name]
    fields = {f.name for f in dataclasses.fields(cls)}
    unknown = sorted(set(given) - fields)
    if unknown:
        allowed = ", ".join(sorted(fields)) or "none"
        raise ValueError(f"{unknown[0]}: not an option of the {name} optimiser (options: {allowed})")
    return cls(**given)
