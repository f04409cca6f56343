"""What planners and optimisers may ask about the world: state validity and motion validation.

The interfaces follow OMPL's split: a state validity checker answers for one configuration, a
motion validator for the straight segment between two, and a checker's :class:`CheckerSpecs`
declares what it can do beyond that (batched segments, clearance and its gradient), so that a
planner asks ``checker.specs`` instead of probing for methods. Nothing here knows about a
collision library: :class:`FunctionChecker` wraps the user's own functions, and
:class:`oirrt3d.collision.FCLChecker` implements the same :class:`Checker` protocol with FCL.

Threads: a checker keeps counters and, for FCL, reusable query objects, so **one checker serves
one thread at a time**. :meth:`Checker.clone` gives another thread its own checker over the same
(read-only) world; every planner built by :func:`oirrt3d.planners.make_planner` works on a clone.
"""

from __future__ import annotations

import copy
import math
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import NamedTuple, Protocol, TypeVar, runtime_checkable

import numpy as np

from oirrt3d.space import StateSpace

T = TypeVar("T")


@dataclass
class CheckStats:
    """Counters kept by a checker; planners and benchmarks read (and may reset) them."""

    state_checks: int = 0
    motion_checks: int = 0
    distance_queries: int = 0
    check_time: float = 0.0
    """Seconds spent inside the checker's state, motion and distance calls."""
    backend_time: float = 0.0
    """Seconds spent inside the collision backend itself (FCL queries), a part of check_time."""
    backend_distances: int = 0
    """Distance computations inside the backend, those of motion checks included (conservative
    advancement is made of them)."""

    def snapshot(self) -> dict[str, float]:
        """The counters as a dict (a copy)."""
        return {
            "state_checks": self.state_checks,
            "motion_checks": self.motion_checks,
            "distance_queries": self.distance_queries,
            "check_time": self.check_time,
            "backend_time": self.backend_time,
            "backend_distances": self.backend_distances,
        }

    def reset(self) -> None:
        """Set every counter to zero."""
        self.state_checks = self.motion_checks = self.distance_queries = self.backend_distances = 0
        self.check_time = self.backend_time = 0.0


@dataclass(frozen=True)
class CheckerSpecs:
    """What a checker offers beyond :meth:`Checker.is_valid` and :meth:`Checker.check_motion`.

    Attributes
    ----------
    certified_motions : bool
        ``check_motion`` never calls a segment valid that touches an obstacle (an exact or
        conservative check, not sampled states).
    batched_motions : bool
        ``check_motions`` is much cheaper per segment than ``check_motion``, so planners may
        check segments ahead, in batches.
    clearance : bool
        ``clearance(q)`` gives the distance to the nearest obstacle.
    clearance_gradient : bool
        ``clearance_gradient(q)`` gives the clearance and its gradient in configuration space
        (the gradient-based optimiser's constraint rows).
    """

    certified_motions: bool = False
    batched_motions: bool = False
    clearance: bool = False
    clearance_gradient: bool = False


class LastValid(NamedTuple):
    """The answer of :meth:`Checker.last_valid` for a segment ``a -> b``.

    Attributes
    ----------
    valid : bool
        The whole segment is valid.
    fraction : float
        1.0 when ``valid``; otherwise a fraction ``s`` such that the segment from ``a`` to
        ``space.interpolate(a, b, s)`` is valid, within the query's tolerance of the first invalid state
        (0.0 when no part beyond ``a`` is known valid, or ``a`` itself is invalid).
    """

    valid: bool
    fraction: float


@runtime_checkable
class StateValidityChecker(Protocol):
    """Answers whether a single configuration is valid (OMPL's ``StateValidityChecker``)."""

    def is_valid(self, q: np.ndarray) -> bool:
        """True when ``q`` ``(n,)`` is inside the bounds and collision-free."""
        ...


@runtime_checkable
class MotionValidator(Protocol):
    """Answers whether straight segments are valid (OMPL's ``MotionValidator``).

    ``check_motion(a, b)`` must be False whenever a configuration on the segment from ``a`` to
    ``b`` is invalid, endpoints included (for a certified checker; a sampled one may miss thin
    obstacles between its samples).
    """

    def check_motion(self, a: np.ndarray, b: np.ndarray) -> bool:
        """True when every configuration on the segment ``a -> b`` is valid."""
        ...

    def check_motions(self, a: np.ndarray, b: np.ndarray) -> np.ndarray:
        """``(m, n), (m, n) -> (m,) bool``: :meth:`check_motion` of each pair of rows."""
        ...

    def last_valid(self, a: np.ndarray, b: np.ndarray, tolerance: float | None = None) -> LastValid:
        """How far along ``a -> b`` the segment stays valid (see :class:`LastValid`).

        ``tolerance`` is a weighted distance along the segment; ``None`` means the checker's own.
        """
        ...


@runtime_checkable
class Checker(StateValidityChecker, MotionValidator, Protocol):
    """Everything a planner or optimiser needs of the world: states, segments, counters, specs.

    Attributes
    ----------
    stats : CheckStats
    specs : CheckerSpecs
    """

    stats: CheckStats
    specs: CheckerSpecs

    def clearance(self, q: np.ndarray) -> float:
        """Distance from the robot at ``q`` to the nearest obstacle (0 in collision).

        Only when ``specs.clearance``; otherwise raises ``NotImplementedError``.
        """
        ...

    def clearance_gradient(self, q: np.ndarray) -> tuple[float, np.ndarray] | None:
        """Clearance at a valid ``q`` and its gradient ``(d,)`` in the space's chart at ``q``
        (:meth:`~oirrt3d.space.StateSpace.log` coordinates; for R^n the coordinates); None in
        collision.

        Only when ``specs.clearance_gradient``; otherwise raises ``NotImplementedError``.
        """
        ...

    def clone(self) -> Checker:
        """An independent checker over the same world, with its own counters, for another thread."""
        ...


def bisect_last_valid(
    check_motion: Callable[[np.ndarray, np.ndarray], bool],
    space: StateSpace,
    a: np.ndarray,
    b: np.ndarray,
    tolerance: float,
) -> LastValid:
    """How far along ``a -> b`` the segment stays valid, by bisection with ``check_motion``.

    The bracket ``[lo, hi]`` around the first invalid fraction halves until it is at most
    ``tolerance`` (weighted distance) long. Each step checks only the part not yet known free,
    ``q(lo) -> q(mid)``: the prefix up to ``lo`` passed already, so the prefix up to ``mid`` is
    free exactly when that part is, and each check is shorter than the one before.
    """
    if check_motion(a, b):
        return LastValid(True, 1.0)
    span = space.distance(a, b)
    lo, hi, q_lo = 0.0, 1.0, a
    while (hi - lo) * span > tolerance:
        mid = 0.5 * (lo + hi)
        q_mid = space.interpolate(a, b, mid)
        if check_motion(q_lo, q_mid):
            lo, q_lo = mid, q_mid
        else:
            hi = mid
    return LastValid(False, lo)


def counted_distance(stats: CheckStats, query: Callable[[np.ndarray], T], q: np.ndarray) -> T:
    """``query(q)``, counted as one distance query of ``stats`` and timed into its check time
    (what every checker's ``clearance``, ``nearest`` and ``clearance_gradient`` share).
    """
    t0 = time.perf_counter()
    stats.distance_queries += 1
    try:
        return query(q)
    finally:
        stats.check_time += time.perf_counter() - t0


class CheckerBase:
    """Defaults for the optional parts of :class:`Checker`; subclass it for your own checker.

    A subclass sets ``space``, ``stats`` and ``specs`` and implements ``is_valid`` and
    ``check_motion``; it inherits ``check_motions`` (row by row), ``last_valid`` (bisection with
    ``check_motion``), ``clone`` (a shallow copy with fresh counters) and ``clearance`` /
    ``clearance_gradient`` that raise ``NotImplementedError``.
    """

    space: StateSpace
    stats: CheckStats
    specs: CheckerSpecs = CheckerSpecs()
    resolution: float

    def is_valid(self, q: np.ndarray) -> bool:  # pragma: no cover - every checker defines it
        """True when ``q`` is valid."""
        raise NotImplementedError

    def check_motion(self, a: np.ndarray, b: np.ndarray) -> bool:  # pragma: no cover
        """True when the segment ``a -> b`` is valid."""
        raise NotImplementedError

    def check_motions(self, a: np.ndarray, b: np.ndarray) -> np.ndarray:
        """``(m, n), (m, n) -> (m,) bool``, one :meth:`check_motion` per row."""
        a, b = np.atleast_2d(a), np.atleast_2d(b)
        return np.array([self.check_motion(x, y) for x, y in zip(a, b, strict=True)], dtype=bool)

    def last_valid(self, a: np.ndarray, b: np.ndarray, tolerance: float | None = None) -> LastValid:
        """:func:`bisect_last_valid` with this checker's ``check_motion`` (default tolerance: its
        ``resolution``).
        """
        tol = self.resolution if tolerance is None else tolerance
        return bisect_last_valid(self.check_motion, self.space, a, b, tol)

    def clearance(self, q: np.ndarray) -> float:
        """Not offered by this checker (``specs.clearance`` is False)."""
        raise NotImplementedError(f"{type(self).__name__} offers no clearance queries")

    def clearance_gradient(self, q: np.ndarray) -> tuple[float, np.ndarray] | None:
        """Not offered by this checker (``specs.clearance_gradient`` is False)."""
        raise NotImplementedError(f"{type(self).__name__} offers no clearance gradient")

    def clone(self) -> CheckerBase:
        """A shallow copy with its own counters: enough for checkers that keep no scratch state."""
        twin = copy.copy(self)
        twin.stats = CheckStats()
        return twin


class FunctionChecker(CheckerBase):
    """A checker built from the user's own functions, for any dimension.

    Parameters
    ----------
    space : StateSpace
        Used for the bounds (configurations outside them are invalid) and for the motion
        resolution.
    is_valid : callable ``(n,) float -> bool``
        The user's state check (collision, joint limits, ...).
    check_motion : callable ``((n,), (n,)) -> bool``, optional
        The user's exact segment check. Without one, segments are checked at states spaced at most
        ``resolution`` apart (weighted distance): an **approximate** check, as good as that
        resolution.
    resolution : float, optional
        Spacing of the discrete motion check; default 0.5 % of the space's extent.

    A clone calls the same functions: they must be safe to call from several threads if clones
    are used from several threads.
    """

    def __init__(
        self,
        space: StateSpace,
        is_valid: Callable[[np.ndarray], bool],
        check_motion: Callable[[np.ndarray, np.ndarray], bool] | None = None,
        resolution: float | None = None,
    ) -> None:
        if not callable(is_valid):
            raise ValueError("is_valid: expected a callable q -> bool")
        if check_motion is not None and not callable(check_motion):
            raise ValueError("check_motion: expected a callable (a, b) -> bool or None")
        if resolution is not None and not (math.isfinite(resolution) and resolution > 0):
            raise ValueError(f"resolution: expected a positive number, got {resolution!r}")
        self.space = space
        self._is_valid = is_valid
        self._check_motion = check_motion
        self.resolution = float(resolution) if resolution is not None else 0.005 * space.extent
        self.stats = CheckStats()
        self.specs = CheckerSpecs(certified_motions=check_motion is not None)

    def is_valid(self, q: np.ndarray) -> bool:
        """The user's state check, inside the bounds."""
        t0 = time.perf_counter()
        self.stats.state_checks += 1
        ok = bool(self.space.contains(q)) and bool(self._is_valid(q))
        self.stats.check_time += time.perf_counter() - t0
        return ok

    def check_motion(self, a: np.ndarray, b: np.ndarray) -> bool:
        """The user's segment check, or states ``resolution`` apart, endpoints first."""
        t0 = time.perf_counter()
        self.stats.motion_checks += 1
        try:
            if not (self.space.contains(a) and self.space.contains(b)):
                return False
            if self._check_motion is not None:
                return bool(self._is_valid(a) and self._is_valid(b) and self._check_motion(a, b))
            steps = max(1, math.ceil(self.space.distance(a, b) / self.resolution))
            # Endpoints first: most invalid segments end in collision.
            if not (self._is_valid(b) and self._is_valid(a)):
                return False
            return all(self._is_valid(self.space.interpolate(a, b, i / steps)) for i in range(1, steps))
        finally:
            self.stats.check_time += time.perf_counter() - t0
