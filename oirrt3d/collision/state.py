"""State validity: is the robot at one configuration inside the bounds and touching nothing?"""

from __future__ import annotations

import numpy as np

from oirrt3d.collision.world import CollisionWorld, QueryObjects
from oirrt3d.rotations import wxyz_matrix, wxyz_transform
from oirrt3d.space import StateSpace
from oirrt3d.validity import CheckStats

_FEW_PARTS = 8


class StateValidity:
    """The state check of a robot among obstacles: FCL's surface query, then the inside tests.

    Parameters
    ----------
    space : StateSpace
    world : CollisionWorld
    queries : QueryObjects
        This checker's own FCL objects (the robot's is left placed at the last state checked).
    stats : CheckStats
        Receives the time spent inside FCL.
    """

    def __init__(self, space: StateSpace, world: CollisionWorld, queries: QueryObjects, stats: CheckStats):
        self.space, self.world, self.queries, self.stats = space, world, queries, stats
        self.robot = world.robot
        self._lower, self._upper = space.lower.tolist(), space.upper.tolist()
        self._inside_tests = world.inside_tests
        self._has_obstacles, self._collide = len(world.obstacles) > 0, world.obstacles.collide
        self._mesh, self._has_solids = world.robot.mesh is not None, bool(world.solids)
        self._inner = world.body.solid is not None and len(world.body.inner_points) > 0
        # A robot of few parts places them in Python floats and tests them one by one: most
        # states are in no solid's box, and numpy's per-call cost is the test's on few points.
        parts = world.body.parts
        self._part_floats = parts.tolist() if len(parts) <= _FEW_PARTS else None

    def in_bounds(self, q: np.ndarray) -> bool:
        """Is ``q`` inside the closed bounds (False for NaN)?"""
        # Python floats: numpy's per-call overhead on a short vector is several times this loop.
        for x, lo, hi in zip(q.tolist(), self._lower, self._upper, strict=True):
            if not lo <= x <= hi:
                return False
        return True

    def place(self, q: np.ndarray) -> tuple[list[float], np.ndarray]:
        """Put the robot's FCL object at ``q``; returns :meth:`~oirrt3d.robot.Robot.placement`."""
        quat, t = placement = self.robot.placement(q)
        obj = self.queries.robot
        obj.setQuatRotation(quat)
        obj.setTranslation(t)
        return placement

    def robot_box(self, t: np.ndarray) -> tuple[list[float], list[float]]:
        """A box around the robot with its frame at ``t``: every point is within ``reach``."""
        r = self.world.body.reach
        x, y, z = t.tolist()
        return [x - r, y - r, z - r], [x + r, y + r, z + r]

    def collides(self, q: np.ndarray) -> bool:
        """Does the robot at ``q`` (inside the bounds) touch an obstacle's surface or lie inside a
        solid? Leaves the robot's FCL object at ``q``.
        """
        if not self._has_obstacles:
            return False
        placement = self.place(q)
        if self._collide(self.queries.robot, *self.robot_box(placement[1]), self.queries, self.stats):
            return True
        return self._inside_tests and self.inside_solid(q, placement)

    def inside_solid(self, q: np.ndarray, placement: tuple[list[float], np.ndarray] | None = None) -> bool:
        """Is a part of the robot at ``q`` wholly inside a solid obstacle, or an obstacle part
        wholly inside the robot? Only meaningful where the surface query found no contact.
        ``placement`` is ``robot.placement(q)`` when the caller has it.
        """
        world = self.world
        if not self._mesh:  # a point or sphere: its centre is the frame's origin
            return self._has_solids and world.solids.contain_point(self.robot.origin(q))
        quat, t = placement or self.robot.placement(q)
        R = None  # the rotation matrix, only where a test needs it
        if self._has_solids:
            if self._part_floats is not None:
                contain = world.solids.contain_point
                if any(contain(p) for p in wxyz_transform(quat, t.tolist(), self._part_floats)):
                    return True
            else:
                R = wxyz_matrix(quat)
                if world.solids.contain_any(world.body.parts @ R.T + t):
                    return True
        if self._inner:
            body = world.body
            near = body.inner_points_near(t)
            if near:
                R = wxyz_matrix(quat) if R is None else R
                if body.solid is not None and body.solid.contains((body.inner_points[near] - t) @ R).any():
                    return True
        return False
