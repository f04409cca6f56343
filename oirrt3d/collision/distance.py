"""Distance queries: clearance, closest points and the clearance gradient, in world coordinates.

FCL's nearest points are in local frames or in swapped order for some geometry pairs, so
:meth:`Clearance.nearest` takes only FCL's distances, and its points only for the pairs where the
tests show them right; the others are computed exactly here.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import fcl
import numpy as np
import trimesh

from oirrt3d.collision.state import StateValidity
from oirrt3d.obstacles import Obstacle


@dataclass(frozen=True)
class Contact:
    """The closest pair of points between the robot and the obstacles, in world coordinates.

    Attributes
    ----------
    distance : float
        Clearance (> 0 when the configuration is collision-free).
    robot_point, obstacle_point : (3,) float
        Closest points on the robot and on the obstacle.
    normal : (3,) float
        Unit vector from ``obstacle_point`` to ``robot_point``: the direction that increases
        clearance.
    obstacle : int
        Index of the obstacle in the checker's obstacle list.
    """

    distance: float
    robot_point: np.ndarray
    obstacle_point: np.ndarray
    normal: np.ndarray
    obstacle: int


class Clearance:
    """The distance provider of a robot among obstacles (uses the state check's FCL objects)."""

    def __init__(self, state: StateValidity) -> None:
        self.state, self.world, self.robot = state, state.world, state.robot

    def raw(self, q: np.ndarray) -> float:
        """FCL's distance from the robot at ``q`` to the nearest obstacle (<= 0 in contact)."""
        self.state.place(q)
        return self.world.obstacles.distance(self.state.queries.robot, self.state.queries, self.state.stats)

    def clearance(self, q: np.ndarray) -> float:
        """Distance to the nearest obstacle: 0 in collision, inf without obstacles."""
        if not len(self.world.obstacles):
            return float("inf")
        if self.state.collides(q):
            return 0.0
        return max(self.raw(q), 0.0)

    def nearest(self, q: np.ndarray) -> Contact | None:
        """Closest points and separating normal at a collision-free ``q``; None in collision (where
        closest points mean nothing) or without obstacles.
        """
        state, stats = self.state, self.state.stats
        if not len(self.world.obstacles) or state.collides(q):
            return None
        robot_obj = state.queries.robot  # left at q by collides()
        distances, fcl_points = [], []
        for obj in self.world.obstacles.objects:
            res = fcl.DistanceResult()
            t0 = time.perf_counter()
            distances.append(fcl.distance(robot_obj, obj, fcl.DistanceRequest(enable_nearest_points=True), res))
            stats.backend_time += time.perf_counter() - t0
            if distances[-1] == min(distances):
                fcl_points = [np.array(p, dtype=float) for p in res.nearest_points]
        i = int(np.argmin(distances))
        ob = self.world.obstacle_list[i]
        t = self.robot.placement(q)[1]
        if self.robot.mesh is None:  # a point or sphere: the closest point is along the normal
            p_obstacle = closest_point_on(ob, t)
            p_robot = t + self.robot.radius * _unit(p_obstacle - t)
        elif ob.kind == "sphere":
            body = self.robot.world_mesh(q)
            p_robot = _closest_on_triangles(body.triangles, ob.position)
            p_obstacle = ob.position + ob.size[0] * _unit(p_robot - ob.position)
        else:
            p_robot, p_obstacle = fcl_points
        d = float(np.linalg.norm(p_robot - p_obstacle))
        return Contact(d, p_robot, p_obstacle, _unit(p_robot - p_obstacle), i)

    def gradient(self, q: np.ndarray) -> tuple[float, np.ndarray] | None:
        """Clearance at a collision-free ``q`` and its gradient in the space's chart at ``q``
        (``(d,)``; for R^n the coordinates): ``n^T J_p``, the normal at the closest points (world
        frame) times the Jacobian of the robot's closest point, which moves with the body. A
        turn ``w`` about a world axis through the frame's origin ``t`` moves that point ``p`` by
        ``w x (p - t)``, so its entry is ``((p - t) x n) . axis``; the legacy rpy angles have no
        fixed axes and take central differences of the pose. None in collision.
        """
        contact = self.nearest(q)
        if contact is None:
            return None
        robot, n = self.robot, contact.normal
        g = np.zeros(self.state.space.tangent_dimension)
        if robot.planar:
            g[:2] = n[:2]
        else:
            g[:3] = n
        if robot.mesh is None:
            return contact.distance, g
        R, t = robot.pose(q)
        axes = robot.rotation_axes()
        if len(axes):
            lever = np.cross(contact.robot_point - t, n)
            first = 2 if robot.planar else 3
            g[first : first + len(axes)] = axes @ lever
            return contact.distance, g
        local = R.T @ (contact.robot_point - t)
        h = 1e-6
        for j in robot.rotation_dofs:
            dq = np.zeros_like(q, dtype=float)
            dq[j] = h
            dR = (robot.pose(q + dq)[0] - robot.pose(q - dq)[0]) / (2 * h)
            g[j] = float(n @ (dR @ local))
        return contact.distance, g


def _unit(v: np.ndarray) -> np.ndarray:
    n = np.linalg.norm(v)
    return v / n if n > 0 else np.zeros_like(v)


def _closest_on_triangles(triangles: np.ndarray, p: np.ndarray) -> np.ndarray:
    candidates = trimesh.triangles.closest_point(triangles, np.repeat(p[None], len(triangles), axis=0))
    return candidates[np.argmin(np.linalg.norm(candidates - p, axis=1))]


def closest_point_on(ob: Obstacle, p: np.ndarray) -> np.ndarray:
    """The point of obstacle ``ob``'s surface closest to a point ``p (3,)`` outside it, world frame."""
    if ob.kind == "mesh":
        return _closest_on_triangles(ob.mesh.triangles, p)
    local = ob.rotation.T @ (p - ob.position)
    if ob.cells is not None:  # the nearest of the merged boxes, in the cloud's frame
        lower, upper = ob.cells.boxes
        near = np.clip(local, lower, upper)
        return ob.rotation @ near[np.argmin(np.linalg.norm(near - local, axis=1))] + ob.position
    if ob.kind == "box":
        local = np.clip(local, -0.5 * np.array(ob.size), 0.5 * np.array(ob.size))
    elif ob.kind == "sphere":
        local = ob.size[0] * _unit(local)
    else:  # cylinder along local z
        radius, height = ob.size
        radial = np.hypot(local[0], local[1])
        scale = min(1.0, radius / radial) if radial > 0 else 1.0
        local = np.array([local[0] * scale, local[1] * scale, np.clip(local[2], -0.5 * height, 0.5 * height)])
    return ob.rotation @ local + ob.position
