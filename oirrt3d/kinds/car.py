"""The car-like robot kind: a point, sphere or mesh on the ground plane that drives along arcs of
a bounded turning radius (``dofs = "dubins"``: forward only; ``dofs = "reeds-shepp"``: forward
and reverse), the mobile robots of the paper's title in a 3-D mesh world.

A state is ``(x, y, yaw)`` as for ``xy-yaw``, but a segment between two states is the shortest
curve the car can drive (:mod:`oirrt3d.kinds.car_space`), and it is certified along that curve:
conservative advancement bounds how far any point of the body moves by the curve's length times
``1 + r / rho`` (a point ``r`` from the frame's origin moves at most ``r / rho`` per unit of arc
on a turn, and not at all relative to it on a straight), so a segment is called free only when
the whole body clears every obstacle along the curve.
"""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path
from typing import Any

import numpy as np

from oirrt3d.collision import FCLChecker
from oirrt3d.kinds.base import Box, Handle, KindBase, Loaded, WorldChecker
from oirrt3d.kinds.car_space import CarPath, CarSpace, DubinsSpace, ReedsSheppSpace, dubins_path, reeds_shepp_path
from oirrt3d.kinds.rigid import ROBOT_KEYS as RIGID_KEYS
from oirrt3d.kinds.rigid import read_body, read_box
from oirrt3d.obstacles import Obstacle
from oirrt3d.robot import SHAPES, Robot
from oirrt3d.rotations import rotation_vector_quaternion
from oirrt3d.space import wrap_angle
from oirrt3d.tables import PROBLEM_KEYS, TableReader, fmt, read_limits
from oirrt3d.trajectory_files import Layout

CAR_DOFS = ("dubins", "reeds-shepp")
ROBOT_KEYS = RIGID_KEYS | {"turning_radius"}
_SPACE_KEYS = {"lower", "upper"}
_SPACES = {"dubins": DubinsSpace, "reeds-shepp": ReedsSheppSpace}


@dataclasses.dataclass(frozen=True, eq=False)
class CarRobot(Robot):
    """A rigid body on the plane at height ``z`` that drives along curves of radius
    ``turning_radius``, in reverse too when ``reverse``.

    Its frame is placed as the ``xy-yaw`` dofs place it; the motion between two states is the
    shortest curve, not the straight segment.
    """

    turning_radius: float = 1.0
    reverse: bool = True

    @property
    def sweeps_capsules(self) -> bool:
        """False: even a point sweeps a curve, not a capsule."""
        return False

    def path(self, a: np.ndarray, b: np.ndarray) -> CarPath:
        """The shortest curve from ``a`` to ``b``, in radii."""
        return (reeds_shepp_path if self.reverse else dubins_path)(a, b, self.turning_radius)

    def motion_bound(self, a: np.ndarray, b: np.ndarray) -> float:
        """How fast any point of the body can move per unit fraction of the curve ``a -> b``:
        its length, times ``1 + radius / rho`` where it turns.
        """
        path = self.path(a, b)
        length = self.turning_radius * path.length
        return length * (1.0 + self.radius / self.turning_radius) if path.turning > 0 else length

    def describe(self) -> str:
        """One line about the robot, for summaries."""
        body = super().describe().rsplit(", dofs", 1)[0]
        drives = "Reeds-Shepp (forward and reverse)" if self.reverse else "Dubins (forward only)"
        return f"car: {body}, {drives}, turning radius {self.turning_radius:g}"


class CarKind(KindBase):
    """A :class:`CarRobot` in its :class:`~oirrt3d.kinds.car_space.CarSpace`."""

    name = "car"
    model = CarRobot
    table_keys = ROBOT_KEYS
    shapes = SHAPES
    dofs_values = CAR_DOFS
    robot: CarRobot
    space: CarSpace

    @classmethod
    def read(cls, path: Path, top: TableReader) -> Loaded:
        """``[robot]`` (a body as a rigid robot's, on the plane at ``z``, and ``turning_radius``),
        ``[space]`` (the ``x, y`` box: yaw wraps, and the metric is the curves' length, so no
        weights) and the ends ``[x, y, yaw]``.
        """
        rob = top.sub("robot", ROBOT_KEYS)
        dofs = rob.string("dofs", choices=CAR_DOFS)
        rho = rob.number("turning_radius", positive=True)
        body = read_body(path, rob, "xy-yaw", planar=True)
        fields = {f.name: getattr(body, f.name) for f in dataclasses.fields(Robot)}
        robot = CarRobot(**fields, turning_radius=rho, reverse=dofs == "reeds-shepp")
        sp = top.sub("space", _SPACE_KEYS | {"weights"})
        if sp.has("weights"):
            raise sp.error("weights", "a car's metric is the length of its curves: it takes no weights")
        lower, upper = read_box(sp, (2,))
        space = _SPACES[dofs](lower, upper, rho)
        pr = top.sub("problem", PROBLEM_KEYS)
        ends = []
        for key in ("start", "goal"):
            q = pr.vector(key, 3)
            q[2] = wrap_angle(float(q[2]))
            if not space.contains(q):
                raise pr.error(key, f"{fmt(q)} is outside the bounds {fmt(lower)} .. {fmt(upper)}")
            ends.append(q)
        velocity, acceleration = read_limits(top, space, None, rigid=True)
        return Loaded(robot, space, ends[0], ends[1], velocity, acceleration)

    @property
    def dofs(self) -> str:
        """``"reeds-shepp"`` or ``"dubins"``."""
        return "reeds-shepp" if self.robot.reverse else "dubins"

    @property
    def coordinate_names(self) -> tuple[str, ...]:
        """``x, y, yaw``."""
        return ("x", "y", "yaw")

    @property
    def tangent_names(self) -> tuple[str, ...]:
        """``x, y, yaw``."""
        return ("x", "y", "yaw")

    def layout(self, states: np.ndarray) -> Layout:
        """The frame's pose at each state, besides the coordinates."""
        states = np.asarray(states, dtype=float).reshape(-1, 3)
        xyzw = rotation_vector_quaternion(np.column_stack([np.zeros((len(states), 2)), states[:, 2]]))
        return Layout(self.coordinate_names, self.tangent_names, True, self.robot.translation(states), xyzw)

    def checker(self, obstacles: list[Obstacle], **options: Any) -> WorldChecker:
        """:class:`~oirrt3d.collision.FCLChecker` over the car's curves (its space's interpolation
        and :meth:`CarRobot.motion_bound`).
        """
        return FCLChecker(self.space, self.robot, obstacles, **options)

    def trace(self, path: np.ndarray) -> np.ndarray:
        """The frame's origin along each segment's curve, a point every tenth of the turning
        radius.
        """
        path = np.atleast_2d(np.asarray(path, dtype=float))
        points = [self.robot.translation(path[:1])]
        for a, b in zip(path[:-1], path[1:], strict=True):
            steps = max(1, math.ceil(self.space.distance(a, b) / (0.1 * self.space.turning_radius)))
            states = self.space.interpolate(a, b, np.arange(1, steps + 1) / steps)
            points.append(self.robot.translation(states))
        return np.vstack(points)

    def frame_box(self, start: np.ndarray, goal: np.ndarray, obstacles: list[Obstacle]) -> Box:
        """The ``x, y`` box, as high and low as the obstacles and the body."""
        lo, hi = self.bounds_box()
        lo[2] = min([lo[2] - self.robot.radius, *(o.bounds[0, 2] for o in obstacles)])
        hi[2] = max([hi[2] + self.robot.radius, *(o.bounds[1, 2] for o in obstacles)])
        return lo, hi

    def bounds_box(self) -> Box:
        """Where the frame's origin may go."""
        corners = self.robot.translation(np.array([self.space.lower, self.space.upper]))
        return corners.min(axis=0), corners.max(axis=0)

    def handle(self) -> Handle:
        """A gizmo on the plane with the ring about z."""
        return Handle("gizmo", rotations=True, planar=True)

    def handle_pose(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The frame's pose."""
        return self.robot.pose(q)

    def with_pose(self, q: np.ndarray, position: np.ndarray, R: np.ndarray) -> np.ndarray:
        """The position's ``x, y`` and the yaw of ``R``."""
        return self.robot.with_pose(q, position, R)
