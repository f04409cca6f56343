"""The one checker of a robot among obstacles: every query counted and timed, the bounds, the
motion modes, the default resolution and contact tolerance, the last-valid query, what touches
what, and cloning for another thread, written once for every robot kind.

A kind's checker (:class:`~oirrt3d.collision.FCLChecker` for a rigid body or a car,
:class:`~oirrt3d.collision.arm.ArmChecker` for a URDF robot) subclasses :class:`BodyChecker` and
sets its parts, as callables, in its constructor:

* ``_in_bounds(q)``: is ``q`` inside the space's bounds;
* ``_collides(q)``: does the body at ``q`` (inside the bounds) touch anything;
* ``_free(a, b)``: is the segment free, both ends inside the bounds (certified, or the discrete
  mode's states);
* ``_free_many(a, b)``: the same for the rows of two stacks, bounds included;
* ``_clearance(q)``, ``_nearest(q)``, ``_gradient(q)``: the distance queries;
* ``explain(q)``: what touches what, in words.

Parts are plain attributes, not methods, so that the hot queries cost one call each.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from typing import Any

import numpy as np

from oirrt3d.collision.distance import Contact
from oirrt3d.space import StateSpace
from oirrt3d.validity import CheckerSpecs, CheckStats, LastValid, bisect_last_valid, counted_distance

MOTION_MODES = ("certified", "discrete")
BROAD_PHASES = ("spheres", "bounding")
"""A checker's ``broad_phase``: ``"bounding"`` is the reference, ``"spheres"`` clears more before
FCL is asked, with the same verdicts."""


class BodyChecker:
    """The public queries of every robot kind's checker (see the module docstring).

    Threads: one checker serves one thread at a time (its queries reuse FCL objects and its
    counters are plain attributes). :meth:`clone` gives another thread its own checker over the
    same FCL geometry, which is built once and only read.

    Attributes
    ----------
    space : StateSpace
    stats : CheckStats
    specs : CheckerSpecs
    motion : {"certified", "discrete"}
    resolution : float
        State spacing of the discrete mode and the default tolerance of :meth:`last_valid`.
    contact_tolerance : float
        How close the body may come to anything along a certified segment.
    world
        The kind's FCL geometry, shared by every clone.
    """

    space: StateSpace
    stats: CheckStats
    specs: CheckerSpecs
    motion: str
    resolution: float
    contact_tolerance: float
    world: Any
    _clone_args: tuple
    _in_bounds: Callable[[np.ndarray], bool]
    _collides: Callable[[np.ndarray], bool]
    _free: Callable[[np.ndarray, np.ndarray], bool]
    _free_many: Callable[[np.ndarray, np.ndarray], np.ndarray]
    _clearance: Callable[[np.ndarray], float]
    _nearest: Callable[[np.ndarray], Contact | None]
    _gradient: Callable[[np.ndarray], tuple[float, np.ndarray] | None]

    def _setup(
        self,
        space: StateSpace,
        motion: str,
        resolution: float | None,
        contact_tolerance: float | None,
        extent: float,
    ) -> None:
        """What every kind's constructor starts with: the mode checked, the resolution (default
        0.5 % of the space's extent), the contact tolerance (default 1e-4 of the world's
        ``extent``) and fresh counters. It ends with :meth:`_declare`.
        """
        if motion not in MOTION_MODES:
            raise ValueError(f"motion: expected one of {MOTION_MODES}, got {motion!r}")
        self.space, self.motion = space, motion
        self.resolution = float(resolution) if resolution else 0.005 * space.extent
        self.contact_tolerance = float(contact_tolerance) if contact_tolerance else 1e-4 * max(extent, 1e-9)
        self.stats = CheckStats()

    def _declare(self, batched: bool) -> None:
        """The specs, once the parts are chosen: ``batched`` when ``_free_many`` pays per segment."""
        self.specs = CheckerSpecs(
            certified_motions=self.motion == "certified",
            batched_motions=batched,
            clearance=True,
            clearance_gradient=True,
        )

    def clone(self) -> Any:
        """A checker over the same world (shared, read-only) with its own FCL query objects and
        counters, for another thread.
        """
        make: Any = type(self)
        return make(*self._clone_args, world=self.world)

    # ------------------------------------------------------------------ states
    def is_valid(self, q: np.ndarray) -> bool:
        """True when ``q`` is inside the bounds and the robot there touches nothing."""
        t0 = time.perf_counter()
        self.stats.state_checks += 1
        try:
            return self._in_bounds(q) and not self._collides(q)
        finally:
            self.stats.check_time += time.perf_counter() - t0

    def is_valid_many(self, qs: np.ndarray) -> np.ndarray:
        """``(m, n) -> (m,) bool``, the state check of every row."""
        return np.array([self.is_valid(q) for q in np.atleast_2d(qs)], dtype=bool)

    def explain(self, q: np.ndarray) -> list[str]:
        """What touches what at ``q``, in words (empty when nothing does; bounds not looked at)."""
        raise NotImplementedError

    # ------------------------------------------------------------------ segments
    def check_motion(self, a: np.ndarray, b: np.ndarray) -> bool:
        """True only when every configuration on the segment ``a -> b`` is valid."""
        t0 = time.perf_counter()
        self.stats.motion_checks += 1
        try:
            in_bounds = self._in_bounds
            return in_bounds(a) and in_bounds(b) and self._free(a, b)
        finally:
            self.stats.check_time += time.perf_counter() - t0

    def check_motions(self, a: np.ndarray, b: np.ndarray) -> np.ndarray:
        """``(m, n), (m, n) -> (m,) bool``: :meth:`check_motion` of each pair of rows (cheaper
        per segment where ``specs.batched_motions``).
        """
        a, b = np.atleast_2d(a), np.atleast_2d(b)
        t0 = time.perf_counter()
        self.stats.motion_checks += len(a)
        try:
            return self._free_many(a, b)
        finally:
            self.stats.check_time += time.perf_counter() - t0

    def _free_rows(self, a: np.ndarray, b: np.ndarray) -> np.ndarray:
        """``_free_many`` for parts without a cheaper batch: the bounds, then ``_free``, row by row."""
        in_bounds, free = self._in_bounds, self._free
        return np.array([in_bounds(x) and in_bounds(y) and free(x, y) for x, y in zip(a, b, strict=True)], dtype=bool)

    def last_valid(self, a: np.ndarray, b: np.ndarray, tolerance: float | None = None) -> LastValid:
        """How far along ``a -> b`` the robot stays free (see :class:`~oirrt3d.validity.LastValid`),
        to within ``tolerance`` (weighted distance, default ``resolution``): bisection with
        :meth:`check_motion` on the part not yet known free (each counts as a motion check).
        """
        tol = self.resolution if tolerance is None else float(tolerance)
        return bisect_last_valid(self.check_motion, self.space, a, b, tol)

    # ------------------------------------------------------------------ distances
    def clearance(self, q: np.ndarray) -> float:
        """Distance from the robot at ``q`` to the nearest obstacle (0 when in collision)."""
        return counted_distance(self.stats, self._clearance, q)

    def nearest(self, q: np.ndarray) -> Contact | None:
        """Closest points and separating normal at a collision-free ``q``, world frame (None in
        collision or without obstacles).
        """
        return counted_distance(self.stats, self._nearest, q)

    def clearance_gradient(self, q: np.ndarray) -> tuple[float, np.ndarray] | None:
        """Clearance at a collision-free ``q`` and its gradient ``(d,)`` in the chart (None in
        collision).
        """
        return counted_distance(self.stats, self._gradient, q)
