"""The checker of a rigid body (or a car) among obstacles: :class:`~oirrt3d.collision.body.BodyChecker`
with the collision parts of one body (state validity, a motion validator, the distance provider)
over one shared world.
"""

from __future__ import annotations

import fcl
import numpy as np

from oirrt3d.collision.body import BROAD_PHASES, MOTION_MODES, BodyChecker
from oirrt3d.collision.distance import Clearance
from oirrt3d.collision.motion import CapsuleMotion, CertifiedMotion, DiscreteMotion, RigidAdvancing, RigidSpheres
from oirrt3d.collision.state import StateValidity
from oirrt3d.collision.world import CollisionWorld
from oirrt3d.obstacles import Obstacle
from oirrt3d.robot import Robot
from oirrt3d.space import StateSpace

__all__ = ["BROAD_PHASES", "MOTION_MODES", "FCLChecker"]


class FCLChecker(BodyChecker):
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
    broad_phase : {"spheres", "bounding"}
        What a mesh robot's certified segment tries before conservative advancement:
        ``"bounding"`` (the reference) nothing, the advancement on FCL's distance to the nearest
        obstacle; ``"spheres"`` (default) first a sphere cover of the robot against a box about
        each obstacle, at cuts along the segment, with FCL's distance to one obstacle only where
        that bound is short (:class:`~oirrt3d.collision.motion.RigidSpheres`). It only clears, by
        twice ``contact_tolerance``, so the verdicts are the reference's. It applies among two
        or more obstacles (against one, the reference's single distance is the same query).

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
        broad_phase: str = "spheres",
        *,
        world: CollisionWorld | None = None,
    ) -> None:
        if broad_phase not in BROAD_PHASES:
            raise ValueError(f"broad_phase: expected one of {BROAD_PHASES}, got {broad_phase!r}")
        self.robot, self.broad_phase = robot, broad_phase
        self.world = world if world is not None else CollisionWorld.build(robot, obstacles)
        self.obstacles = self.world.obstacle_list
        self._clone_args = (space, robot, self.obstacles, motion, resolution, contact_tolerance, broad_phase)
        corners = np.vstack([robot.translation(space.lower), robot.translation(space.upper)])
        diagonal = float(np.linalg.norm(np.ptp(corners, axis=0))) + 2.0 * robot.radius
        self._setup(space, motion, resolution, contact_tolerance, diagonal)
        self._state = StateValidity(space, self.world, self.world.queries(), self.stats)
        self._distances = Clearance(self._state)
        self._collides = self._state.collides
        if motion == "discrete":
            self._motion: CapsuleMotion | CertifiedMotion | DiscreteMotion = DiscreteMotion(
                space, self._collides, self.resolution
            )
        elif robot.sweeps_capsules:
            self._motion = CapsuleMotion(self._state)
        else:
            body = RigidAdvancing(self._state, self._distances, self.contact_tolerance)
            spheres = broad_phase == "spheres" and len(self.obstacles) > 1
            certify = RigidSpheres(self._state, self.contact_tolerance) if spheres else None
            self._motion = CertifiedMotion(space, self._collides, self._ends_free, body, certify)
        self._in_bounds, self._free = self._state.in_bounds, self._motion.check
        self._free_many = self._motion.check_many if isinstance(self._motion, CapsuleMotion) else self._free_rows
        self._clearance, self._nearest = self._distances.clearance, self._distances.nearest
        self._gradient = self._distances.gradient
        # A curve between two states inside the bounds may leave them (a car reversing by a wall).
        if not space.straight_in_chart:
            inside, along = space.contains_segment, self._motion.check
            self._free = lambda a, b: inside(a, b) and along(a, b)
            self._free_many = self._free_rows
        self._declare(batched=self._motion.batched)

    def with_obstacles(self, obstacles: list[Obstacle], robot: Robot | None = None) -> FCLChecker:
        """A checker of the same options over ``obstacles`` (a changed world), and ``robot`` if
        given: the resolution and contact tolerance stay as resolved here; the geometry of each
        obstacle already seen is reused.
        """
        space, own, _, motion, _, _, broad_phase = self._clone_args
        return FCLChecker(space, robot or own, obstacles, motion, self.resolution, self.contact_tolerance, broad_phase)

    def _ends_free(self, a: np.ndarray, b: np.ndarray) -> bool:
        # With no surface contact along the motion every part of the robot stays on the side of
        # each surface where it starts: one inside test, at the start, serves the segment.
        state = self._state
        if self.world.inside_tests and state.inside_solid(a):
            return False
        return not state.collides(self.space.interpolate(a, b, 1.0))

    def explain(self, q: np.ndarray) -> list[str]:
        """What the robot touches at ``q``, by object name: ``"robot touches obstacles[2]"``, ``"robot is inside a
        solid obstacle"`` (empty when nothing; bounds not looked at).
        """
        state, queries = self._state, self._state.queries
        if not len(self.world.obstacles):
            return []
        placement = state.place(q)
        out = []
        for k, other in enumerate(self.world.obstacles.objects):
            if fcl.collide(queries.robot, other, queries.request, queries.result) > 0:
                queries.result.contacts.clear()
                out.append(f"robot touches {self.obstacles[k].key}")
        if not out and self.world.inside_tests and state.inside_solid(q, placement):
            out.append("robot and an obstacle lie one inside the other")
        return out
