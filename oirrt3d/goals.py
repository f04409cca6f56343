"""Pose goals: a link of the robot (or a rigid body itself) at a pose, within tolerances.

A planner's goal is a configuration, or a goal set of several
(:attr:`~oirrt3d.problem.Problem.goals`). A :class:`PoseGoal` becomes a goal set through the
robot's kind (:meth:`~oirrt3d.kinds.base.RobotKind.goal_states`): an arm's inverse kinematics
solutions (:func:`~oirrt3d.robots.ik.solve_ik`, each collision-free and within the joint limits),
a rigid body's state at that pose. :meth:`~oirrt3d.scene.Scene.with_pose_goal` does it for a
scene; ``plan(scene, goal=PoseGoal(...))``, the scene file's ``goal = { link = ..., position =
..., orientation = ... }`` and ``oirrt3d plan --goal-pose`` call it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from scipy.spatial.transform import Rotation

from oirrt3d.rotations import rigid_transform


@dataclass(frozen=True)
class PoseGoal:
    """A frame at a pose: ``link`` (None: the arm's tool link, or a rigid body's own frame) with
    its origin at ``position`` and its axes turned by ``orientation``, world frame.

    Attributes
    ----------
    link : str or None
    position : (3,) float
        Metres.
    orientation : (4,) float
        A unit quaternion ``x, y, z, w`` (scipy's order, MoveIt's message order).
    position_tolerance, angle_tolerance : float
        Metres and radians a goal state may be off (MoveIt's pose goals default to 1e-3, 1e-2).
    """

    link: str | None
    position: Any
    orientation: Any = (0.0, 0.0, 0.0, 1.0)
    position_tolerance: float = 1e-3
    angle_tolerance: float = 1e-2

    def __post_init__(self) -> None:
        if self.link is not None and not (isinstance(self.link, str) and self.link):
            raise ValueError(f"link: expected a link's name, got {self.link!r}")
        position = np.array(self.position, dtype=float).reshape(-1)
        if position.size != 3 or not np.all(np.isfinite(position)):
            raise ValueError(f"position: expected 3 finite numbers, got {self.position!r}")
        quat = np.array(self.orientation, dtype=float).reshape(-1)
        if quat.size != 4 or not np.all(np.isfinite(quat)) or abs(np.linalg.norm(quat) - 1.0) > 1e-3:
            raise ValueError(f"orientation: expected a unit quaternion x y z w, got {self.orientation!r}")
        for name in ("position_tolerance", "angle_tolerance"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, (int, float)) or not 0 < value < math.inf:
                raise ValueError(f"{name}: expected a number > 0, got {value!r}")
        position.setflags(write=False)
        quat = quat / np.linalg.norm(quat)
        quat.setflags(write=False)
        object.__setattr__(self, "position", position)
        object.__setattr__(self, "orientation", quat)

    @classmethod
    def from_rpy(cls, link: str | None, position: Any, rpy: Any, **tolerances: float) -> PoseGoal:
        """The goal with its orientation as roll, pitch, yaw (radians, fixed axes x-y-z, as URDF)."""
        rpy = np.array(rpy, dtype=float).reshape(-1)
        if rpy.size != 3 or not np.all(np.isfinite(rpy)):
            raise ValueError(f"rpy: expected 3 finite numbers, got {rpy.tolist()!r}")
        return cls(link, position, Rotation.from_euler("xyz", rpy).as_quat(), **tolerances)

    @classmethod
    def from_matrix(cls, link: str | None, pose: Any, **tolerances: float) -> PoseGoal:
        """The goal at the rigid transform ``pose (4, 4)``."""
        pose = rigid_transform(pose, "pose")
        return cls(link, pose[:3, 3], Rotation.from_matrix(pose[:3, :3]).as_quat(), **tolerances)

    @property
    def matrix(self) -> np.ndarray:
        """The pose as a ``(4, 4)`` transform."""
        T = np.eye(4)
        T[:3, :3] = Rotation.from_quat(self.orientation).as_matrix()
        T[:3, 3] = self.position
        return T

    def errors(self, pose: np.ndarray) -> tuple[float, float]:
        """``(metres, radians)`` between the frame at ``pose (4, 4)`` and this goal."""
        pose = np.asarray(pose, dtype=float)
        turn = Rotation.from_matrix(self.matrix[:3, :3] @ pose[:3, :3].T).magnitude()
        return float(np.linalg.norm(self.position - pose[:3, 3])), float(turn)

    def describe(self, link: str | None = None) -> str:
        """One line: the link (``link`` names it when the goal leaves it out) and the pose."""
        p = ", ".join(f"{v:.4g}" for v in self.position)
        o = ", ".join(f"{v:.4g}" for v in self.orientation)
        return f"{self.link or link or 'the robot'} at ({p}) turned ({o})"


@dataclass(frozen=True)
class GoalStates:
    """The goal set a robot kind found for a :class:`PoseGoal`.

    Attributes
    ----------
    states : (g, n) float
        Collision-free states at the pose, nearest the start first (empty when none was found).
    position_errors, angle_errors : (g,) float
        Each one's errors (metres, radians).
    why_none : str
        When there are none: why, in a few words ("out of reach ...", "only in collision ...").
    link : str
        What the pose places, in words (the link's name; "the body").
    """

    states: np.ndarray
    position_errors: np.ndarray = field(default_factory=lambda: np.empty(0))
    angle_errors: np.ndarray = field(default_factory=lambda: np.empty(0))
    why_none: str = ""
    link: str = "the body"

    def __len__(self) -> int:
        return len(self.states)


__all__ = ["GoalStates", "PoseGoal"]
