"""The FCL checker: a scene's :class:`~oirrt3d.validity.Checker`, assembled from the collision
parts (state validity, a motion validator, the distance provider) over one shared world.
"""

from __future__ import annotations

import time
from typing import TypeVar

import numpy as np

from oirrt3d.collision.distance import Clearance, Contact
from oirrt3d.collision.motion import AdvancementMotion, CapsuleMotion, DiscreteMotion
from oirrt3d.collision.state import StateValidity
from oirrt3d.collision.world import CollisionWorld
from oirrt3d.obstacles import Obstacle
from oirrt3d.robot import Robot
from oirrt3d.space import StateSpace
from oirrt3d.validity import CheckerSpecs, CheckStats, LastValid, bisect_last_valid, counted_distance

MOTION_MODES = ("certified", "discrete")
T = TypeVar("T")


class FCLChecker:
    """State, segment and distance queries for a robot among obstacles, with python-fcl.

    Parameters
    ----------
    space : StateSpace
    robot : Robot
    obstacles : list of Obstacle
    motion : {"certified", "discrete"}
        ``"certified"`` (default) never calls a segment valid when it touches an obstacle.
        ``"discrete"`` checks states spaced ``resolution`` apart: faster, approximate, and only
        used when asked for.
    resolution : float, optional
        State spacing (weighted distance) of the discrete mode, and the default tolerance of
        :meth:`last_valid`; default 0.5 % of the extent.
    contact_tolerance : float, optional
        Conservative advancement (mesh robots) reports a collision when the robot comes closer than
        this to an obstacle; default 1e-4 of the world's bounding-box diagonal. States are
        checked exactly.

    Threads: one checker serves one thread at a time (its queries reuse FCL objects and its
    counters are plain attributes). :meth:`clone` gives another thread its own checker over the
    same FCL geometry, which is built once and only read.
    """

    def __init__(
        self,
        space: StateSpace,
        robot: Robot,
        obstacles: list[Obstacle],
        motion: str = "certified",
        resolution: float | None = None,
        contact_tolerance: float | None = None,
        *,
        world: CollisionWorld | None = None,
    ) -> None:
        if motion not in MOTION_MODES:
            raise ValueError(f"motion: expected one of {MOTION_MODES}, got {motion!r}")
        self.space, self.robot = space, robot
        self.world = world if world is not None else CollisionWorld.build(robot, obstacles)
        self.obstacles = self.world.obstacle_list
        self.motion = motion
        self.resolution = float(resolution) if resolution else 0.005 * space.extent
        corners = np.vstack([robot.translation(space.lower), robot.translation(space.upper)])
        diagonal = float(np.linalg.norm(np.ptp(corners, axis=0))) + 2.0 * robot.radius
        self.contact_tolerance = float(contact_tolerance) if contact_tolerance else 1e-4 * max(diagonal, 1e-9)
        self._options = (motion, resolution, contact_tolerance)

        self.stats = CheckStats()
        self._state = StateValidity(space, self.world, self.world.queries(), self.stats)
        self._clearance = Clearance(self._state)
        self._collides = self._state.collides
        if motion == "discrete":
            self._motion: CapsuleMotion | AdvancementMotion | DiscreteMotion = DiscreteMotion(
                self._state, self.resolution
            )
        elif robot.sweeps_capsules:
            self._motion = CapsuleMotion(self._state)
        else:
            self._motion = AdvancementMotion(self._state, self._clearance, self.contact_tolerance)
        self._in_bounds, self._check = self._state.in_bounds, self._motion.check
        # A curve between two states inside the bounds may leave them (a car reversing by a wall).
        self._curves = not space.straight_in_chart
        if self._curves:
            inside, along = space.contains_segment, self._motion.check
            self._check = lambda a, b: inside(a, b) and along(a, b)
        self.specs = CheckerSpecs(
            certified_motions=motion == "certified",
            batched_motions=self._motion.batched,
            clearance=True,
            clearance_gradient=True,
        )

    def clone(self) -> FCLChecker:
        """A checker over the same world (shared, read-only) with its own FCL query objects and
        counters, for another thread.
        """
        return FCLChecker(self.space, self.robot, self.obstacles, *self._options, world=self.world)

    # ------------------------------------------------------------------ states
    def is_valid(self, q: np.ndarray) -> bool:
        """True when ``q`` is inside the bounds and the robot there touches no obstacle."""
        t0 = time.perf_counter()
        self.stats.state_checks += 1
        try:
            return self._in_bounds(q) and not self._collides(q)
        finally:
            self.stats.check_time += time.perf_counter() - t0

    def is_valid_many(self, qs: np.ndarray) -> np.ndarray:
        """``(m, n) -> (m,) bool``, the state check of every row."""
        return np.array([self.is_valid(q) for q in np.atleast_2d(qs)], dtype=bool)

    # ------------------------------------------------------------------ segments
    def check_motion(self, a: np.ndarray, b: np.ndarray) -> bool:
        """True only when every configuration on the segment ``a -> b`` is valid."""
        t0 = time.perf_counter()
        self.stats.motion_checks += 1
        try:
            in_bounds = self._in_bounds
            return in_bounds(a) and in_bounds(b) and self._check(a, b)
        finally:
            self.stats.check_time += time.perf_counter() - t0

    def check_motions(self, a: np.ndarray, b: np.ndarray) -> np.ndarray:
        """``(m, n), (m, n) -> (m,) bool``: :meth:`check_motion` of each pair of rows (several
        times cheaper per segment for point and sphere robots: ``specs.batched_motions``).
        """
        a, b = np.atleast_2d(a), np.atleast_2d(b)
        t0 = time.perf_counter()
        self.stats.motion_checks += len(a)
        try:
            if self._curves:
                in_bounds, check = self._in_bounds, self._check
                return np.array([in_bounds(x) and in_bounds(y) and check(x, y) for x, y in zip(a, b, strict=True)])
            return self._motion.check_many(a, b)
        finally:
            self.stats.check_time += time.perf_counter() - t0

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
        return counted_distance(self.stats, self._clearance.clearance, q)

    def nearest(self, q: np.ndarray) -> Contact | None:
        """Closest points and separating normal at a collision-free ``q``, world frame (None in
        collision or without obstacles).
        """
        return counted_distance(self.stats, self._clearance.nearest, q)

    def clearance_gradient(self, q: np.ndarray) -> tuple[float, np.ndarray] | None:
        """Clearance at a collision-free ``q`` and its gradient ``(n,)`` (None in collision)."""
        return counted_distance(self.stats, self._clearance.gradient, q)
