"""The rigid body kind: a point, sphere or mesh whose frame the dofs place (``shape = "point" |
"sphere" | "mesh"`` with one of :data:`~oirrt3d.robot.DOF_KINDS`'s dofs).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from oirrt3d.collision import FCLChecker
from oirrt3d.goals import GoalStates, PoseGoal
from oirrt3d.kinds.base import Box, Handle, KindBase, Loaded, WorldChecker
from oirrt3d.obstacles import Obstacle
from oirrt3d.robot import DOF_KINDS, SHAPES, Robot
from oirrt3d.rotations import rpy_quaternion, to_xyzw
from oirrt3d.space import MAX_BOUND, StateSpace, normalise_quaternion, wrap_angle
from oirrt3d.tables import PROBLEM_KEYS, SPACE_KEYS, TableReader, fmt, load_mesh, read_limits
from oirrt3d.trajectory_files import Layout

ROBOT_KEYS = {"shape", "radius", "mesh", "dofs", "z", "solid"}

NAMES = {
    "xy": (("x", "y"), ("x", "y")),
    "xyz": (("x", "y", "z"), ("x", "y", "z")),
    "xy-yaw": (("x", "y", "yaw"), ("x", "y", "yaw")),
    "xyz-yaw": (("x", "y", "z", "yaw"), ("x", "y", "z", "yaw")),
    "xyz-rpy": (("x", "y", "z", "roll", "pitch", "yaw"), ("x", "y", "z", "roll", "pitch", "yaw")),
    "se3": (("x", "y", "z", "qx", "qy", "qz", "qw"), ("x", "y", "z", "wx", "wy", "wz")),
}
"""Each dof string's state and chart coordinate names (se3's chart: the rotation vector)."""


def read_body(path: Path, rob: TableReader, dofs: str, planar: bool) -> Robot:
    """The body of a ``[robot]`` table (``shape``, ``radius``, ``mesh``, ``solid``, ``z``) as a
    :class:`~oirrt3d.robot.Robot` with ``dofs``; ``planar``: whether ``z`` may be given.
    """
    shape = rob.string("shape", choices=SHAPES)
    z = rob.number("z", 0.0)
    if rob.has("z") and not planar:
        raise rob.error("z", "only used with dofs 'xy' or 'xy-yaw'")
    for key, needs in (("radius", "sphere"), ("mesh", "mesh"), ("solid", "mesh")):
        if rob.has(key) and shape != needs:
            raise rob.error(key, f"only used with shape = {needs!r}")
    if shape == "sphere":
        return Robot("sphere", dofs, rob.number("radius", positive=True), z=z)
    if shape == "point":
        return Robot("point", dofs, 0.0, z=z)
    mesh = load_mesh(path.parent / rob.string("mesh"), "robot.mesh", path)
    # A closed robot mesh is solid; an open one is a surface unless declared solid.
    solid = rob.boolean("solid", bool(mesh.is_watertight))
    if solid and not mesh.is_watertight:
        raise rob.error("solid", "the robot mesh is not closed (watertight), so it cannot be solid")
    radius = float(np.max(np.linalg.norm(mesh.vertices, axis=1)))
    return Robot("mesh", dofs, radius, mesh, z, solid)


def read_box(sp: TableReader, lengths: tuple[int, ...]) -> tuple[np.ndarray, np.ndarray]:
    """``space.lower`` and ``space.upper``: as many numbers each (one of ``lengths``), within
    :data:`~oirrt3d.space.MAX_BOUND`, upper above lower.
    """
    lower, upper = sp.vector("lower", lengths), sp.vector("upper", lengths)
    if len(lower) != len(upper):
        raise sp.error("upper", f"expected {len(lower)} numbers, as many as space.lower, got {len(upper)}")
    for key, v in (("lower", lower), ("upper", upper)):
        if np.any(np.abs(v) > MAX_BOUND):
            raise sp.error(key, f"expected numbers within ±{MAX_BOUND:g}, got {fmt(v)}")
    bad = np.flatnonzero(lower >= upper)
    if bad.size:
        i = int(bad[0])
        raise sp.error(
            "upper", f"expected upper > lower in every dimension, dimension {i} has {upper[i]} <= {lower[i]}"
        )
    return lower, upper


class RigidKind(KindBase):
    """A :class:`~oirrt3d.robot.Robot` in the space its dofs name."""

    name = "rigid"
    model = Robot
    table_keys = ROBOT_KEYS
    shapes = SHAPES
    dofs_values = tuple(DOF_KINDS)
    robot: Robot

    @classmethod
    def read(cls, path: Path, top: TableReader) -> Loaded:
        """The ``[robot]`` table, ``[space]`` and the ends (see docs/scene-format.md: yaw wraps and
        takes no bounds; se3 bounds only the position).
        """
        rob = top.sub("robot", ROBOT_KEYS)
        dofs = rob.string("dofs", choices=tuple(DOF_KINDS))
        robot = read_body(path, rob, dofs, DOF_KINDS[dofs].planar)
        space, start, goal = _space_and_ends(top, robot)
        velocity, acceleration = read_limits(top, space, None, rigid=True)
        return Loaded(robot, space, start, goal, velocity, acceleration)

    @property
    def dofs(self) -> str:
        """The dof string."""
        return self.robot.dofs

    @property
    def coordinate_names(self) -> tuple[str, ...]:
        """``x, y, z, qx, qy, qz, qw`` for se3, and so on (:data:`NAMES`)."""
        return NAMES[self.robot.dofs][0]

    @property
    def tangent_names(self) -> tuple[str, ...]:
        """The chart's: ``wx, wy, wz`` for se3's rotation."""
        return NAMES[self.robot.dofs][1]

    def layout(self, states: np.ndarray) -> Layout:
        """The frame's pose at each state, besides the coordinates."""
        states = np.asarray(states, dtype=float)
        kind = self.robot.kind
        wxyz = np.array([kind.quaternion(q.tolist()) for q in states]).reshape(len(states), 4)
        return Layout(self.coordinate_names, self.tangent_names, True, self.robot.translation(states), to_xyzw(wxyz))

    def checker(self, obstacles: list[Obstacle], **options: Any) -> WorldChecker:
        """:class:`~oirrt3d.collision.FCLChecker`."""
        return FCLChecker(self.space, self.robot, obstacles, **options)

    def frame_box(self, start: np.ndarray, goal: np.ndarray, obstacles: list[Obstacle]) -> Box:
        """The position bounds; on the plane, as high and low as the obstacles."""
        lo, hi = self.bounds_box()
        if self.robot.planar:
            lo[2] = min(lo[2], min((o.bounds[0, 2] for o in obstacles), default=lo[2]))
            hi[2] = max(hi[2], max((o.bounds[1, 2] for o in obstacles), default=hi[2]))
        return lo, hi

    def bounds_box(self) -> tuple[np.ndarray, np.ndarray]:
        """Where the frame's origin may go: ``(lo (3,), hi (3,))``."""
        corners = self.robot.translation(np.array([self.space.lower, self.space.upper]))
        return corners.min(axis=0), corners.max(axis=0)

    def handle(self) -> Handle:
        """A gizmo, with rotation rings where the dofs turn the robot."""
        return Handle("gizmo", rotations=self.robot.rotation_dofs.size > 0, planar=self.robot.planar)

    def handle_pose(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The robot frame's pose."""
        return self.robot.pose(q)

    def with_pose(self, q: np.ndarray, position: np.ndarray, R: np.ndarray) -> np.ndarray:
        """:meth:`~oirrt3d.robot.Robot.with_pose`."""
        return self.robot.with_pose(q, position, R)

    def goal_states(
        self,
        goal: PoseGoal,
        is_valid: Callable[[np.ndarray], bool],
        rng: np.random.Generator,
        near: np.ndarray,
        attempts: int = 32,
    ) -> GoalStates:
        """The one state with the body's frame at the pose (its other coordinates as ``near``'s),
        if the body can take it: a planar body turns about z only.
        """
        if goal.link is not None:
            raise ValueError(f"link: a rigid body has no links (got {goal.link!r}; leave it out)")
        q = self.space.enforce_bounds(self.with_pose(near, goal.position, goal.matrix[:3, :3]))
        position_error, angle_error = self.pose_error(goal, q)
        if position_error > goal.position_tolerance or angle_error > goal.angle_tolerance:
            why = (
                f"the body cannot take the pose (it reaches {position_error:.3g} m and {angle_error:.3g} rad "
                f"from it: {self.robot.kind.name} bounds or turns)"
            )
            return GoalStates(np.empty((0, len(near))), why_none=why)
        if not is_valid(q):
            return GoalStates(np.empty((0, len(near))), why_none="the pose is in collision")
        return GoalStates(q[None], np.array([position_error]), np.array([angle_error]))

    def pose_error(self, goal: PoseGoal, q: np.ndarray) -> tuple[float, float]:
        """The body frame's errors at ``q``."""
        R, t = self.robot.pose(q)
        T = np.eye(4)
        T[:3, :3], T[:3, 3] = R, t
        return goal.errors(T)


def _space_and_ends(top: TableReader, robot: Robot) -> tuple[StateSpace, np.ndarray, np.ndarray]:
    kind, n = robot.kind, robot.dimension
    nt = kind.translation
    sp = top.sub("space", SPACE_KEYS)
    turns, se3 = kind.turning == "yaw", kind.name == "se3"
    lower, upper = read_box(sp, (nt, n) if turns else (nt,) if se3 else (n,))
    if turns and len(lower) == n:
        # a yaw entry, as version 1 files give: accepted when it is a full turn, which is all it can mean now
        if upper[-1] - lower[-1] < 2.0 * math.pi - 1e-4:
            raise sp.error(
                "lower",
                f"yaw wraps and has no bounds: give the {nt} position bounds only "
                f"(a yaw entry is accepted only as a full turn, got {lower[-1]} .. {upper[-1]})",
            )
        lower, upper = lower[:nt], upper[:nt]
    weights = sp.vector("weights", kind.weights, positive=True) if sp.has("weights") else None
    space = kind.space(lower, upper, weights)

    pr = top.sub("problem", PROBLEM_KEYS)
    ends = []
    for key in ("start", "goal"):
        if se3:
            q = pr.vector(key, (7, 6))
            if len(q) == 6:  # x, y, z, roll, pitch, yaw
                q = np.concatenate([q[:3], to_xyzw(rpy_quaternion(*q[3:].tolist()))])
            else:
                try:
                    q = np.concatenate([q[:3], normalise_quaternion(q[3:], "its quaternion (qx, qy, qz, qw)")])
                except ValueError as exc:
                    raise pr.error(key, str(exc)) from None
        else:
            q = pr.vector(key, n)
            if turns:
                q[-1] = wrap_angle(float(q[-1]))
        if not space.contains(q):
            lo, hi = space.lower[:nt], space.upper[:nt]
            raise pr.error(key, f"{fmt(q)} is outside the bounds {fmt(lo)} .. {fmt(hi)}")
        ends.append(q)
    return space, ends[0], ends[1]
