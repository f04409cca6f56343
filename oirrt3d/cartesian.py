"""Cartesian moves: a link along straight lines between poses, as MoveIt's ``computeCartesianPath``.

From the start state, the link's frame moves to each waypoint pose in turn: its origin along the
straight line, its orientation by slerp, cut into steps of at most ``step`` metres and
``angle_step`` radians. Each step's state is the inverse kinematics solution from the state
before it (one damped least squares descent, no random restart: it stays on the arm's branch),
and is kept when

* it reaches the step's pose within the tolerances,
* no joint moved more than ``max_joint_step`` (radians or metres) and the step's joint-space
  length is at most ``jump_threshold`` times the mean of the steps so far (MoveIt's relative jump
  test; 0 leaves it out): a branch flip is a jump, never a step,
* and the segment from the state before passes the scene's certified motion check.

The first step that fails ends the move: the result is the path up to there and the fraction of
the waypoints' Cartesian length it covers (1.0: all of it). Between two kept states the joints
move in a straight line, which keeps the link within a small distance of the Cartesian line (a
smaller step, a smaller distance); :func:`line_deviation` measures it.

Threads: :func:`plan_cartesian` reads the scene and uses its checker; another thread takes a
scene whose checker is a clone.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, cast

import numpy as np
from scipy.spatial.transform import Rotation, Slerp

from oirrt3d.goals import PoseGoal
from oirrt3d.rotations import rigid_transform


@dataclass(frozen=True)
class CartesianResult:
    """What :func:`plan_cartesian` did.

    Attributes
    ----------
    path : (m, n) float
        States from the start, one per step kept (every segment certified).
    poses : (m, 4, 4) float
        The poses the link was asked to reach at those states (the start's own first).
    fraction : float
        Of the waypoints' Cartesian length covered, 0 to 1 (MoveIt's fraction).
    stopped : str
        Why the move ended early, in words (empty when it got to the last waypoint).
    link : str
    """

    path: np.ndarray
    poses: np.ndarray
    fraction: float
    stopped: str
    link: str

    @property
    def complete(self) -> bool:
        """Did the link reach the last waypoint?"""
        return self.fraction >= 1.0

    def trajectory(self, scene: Any, limits: Any = None, *, blend: float = 0.0, resolution: float | None = None):
        """The path timed as :meth:`oirrt3d.results.PlanResult.trajectory` times a plan (default
        ``blend=0``: every corner is passed exactly, so the link keeps to the line).
        """
        from oirrt3d.trajectory import time_parameterise

        if len(self.path) < 2:
            raise ValueError("no move to time: the first step failed")
        if limits is None:
            limits = scene.limits(names=("velocity", "acceleration"))
        return time_parameterise(scene.space, scene.checker, self.path, limits, blend=blend, resolution=resolution)


def _pose(position: np.ndarray, rotation: Rotation) -> np.ndarray:
    T = np.eye(4)
    T[:3, :3] = rotation.as_matrix()
    T[:3, 3] = position
    return T


def _as_poses(waypoints: Any) -> list[np.ndarray]:
    """Waypoints as ``(4, 4)`` poses: one PoseGoal or transform, or a list of them."""
    if isinstance(waypoints, PoseGoal) or (isinstance(waypoints, np.ndarray) and waypoints.ndim == 2):
        waypoints = [waypoints]
    poses = []
    for i, w in enumerate(waypoints):
        try:
            poses.append(w.matrix if isinstance(w, PoseGoal) else rigid_transform(w, f"waypoints[{i}]"))
        except ValueError:
            raise ValueError(f"waypoints[{i}]: expected a PoseGoal or a (4, 4) rigid transform") from None
    if not poses:
        raise ValueError("waypoints: expected at least one pose")
    return poses


def plan_cartesian(
    scene: Any,
    waypoints: Any,
    start: Any = None,
    link: str | None = None,
    step: float = 0.01,
    angle_step: float = 0.05,
    jump_threshold: float = 10.0,
    max_joint_step: float = 0.3,
    position_tolerance: float = 1e-3,
    angle_tolerance: float = 1e-2,
) -> CartesianResult:
    """Move ``link`` (default the tool link) along straight lines through ``waypoints``.

    Parameters
    ----------
    scene : Scene
        An arm's (its kind answers :meth:`~oirrt3d.kinds.base.RobotKind.link_pose` and
        :meth:`~oirrt3d.kinds.base.RobotKind.solve_near`).
    waypoints : PoseGoal, (4, 4) float, or a list of them
        World poses; a PoseGoal's link and tolerances are not used (``link`` and the
        tolerances here are).
    start : (n,) float, optional
        Default: the scene's start. Must be collision-free.
    step, angle_step : float
        Longest step, metres and radians.
    jump_threshold : float
        A step longer (joint space) than this times the mean step so far ends the move (0: no
        such test).
    max_joint_step : float
        No joint may move more than this in one step.
    position_tolerance, angle_tolerance : float
        Each step's pose is reached within these.

    Raises
    ------
    ValueError
        One line: a bad argument, a start in collision, a link the robot has not, or a robot
        kind without links.
    """
    for name, value in (("step", step), ("angle_step", angle_step), ("max_joint_step", max_joint_step),
                        ("position_tolerance", position_tolerance), ("angle_tolerance", angle_tolerance)):  # fmt: skip
        if not (isinstance(value, (int, float)) and 0 < value < math.inf):
            raise ValueError(f"{name}: expected a number > 0, got {value!r}")
    if not (isinstance(jump_threshold, (int, float)) and 0 <= jump_threshold < math.inf):
        raise ValueError(f"jump_threshold: expected a number >= 0, got {jump_threshold!r}")
    poses = _as_poses(waypoints)
    kind, space, checker = scene.kind, scene.space, scene.checker
    q = space.check(scene.start if start is None else start, "start")
    if not checker.is_valid(q):
        raise ValueError(f"start: {scene.why_invalid(q) or 'not a valid state'}")
    name = kind.link_name(link)
    here = kind.link_pose(q, name)
    legs = [(here, poses[0]), *zip(poses[:-1], poses[1:], strict=True)]
    total = sum(float(np.linalg.norm(b[:3, 3] - a[:3, 3])) for a, b in legs)
    path, reached, steps = [q], [here], cast(list[float], [])
    goal = PoseGoal(name, here[:3, 3], position_tolerance=position_tolerance, angle_tolerance=angle_tolerance)
    stopped, done = "", 0.0
    for target, covered in _targets(legs, step, angle_step):
        outcome = _step(kind, checker, space, goal, q, target, steps, jump_threshold, max_joint_step)
        if isinstance(outcome, str):
            stopped = outcome
            break
        q, done = outcome, covered
        path.append(q)
        reached.append(target)
    fraction = 1.0 if not stopped else (min(done / total, 1.0) if total > 0 else 0.0)
    return CartesianResult(np.array(path), np.array(reached), fraction, stopped, name)


def _targets(legs: list, step: float, angle_step: float):
    """Each step's pose along the legs ``[(from (4, 4), to (4, 4)), ...]``, with the Cartesian
    length covered once it is reached.
    """
    covered = 0.0
    for a, b in legs:
        length = float(np.linalg.norm(b[:3, 3] - a[:3, 3]))
        turn = Rotation.from_matrix(b[:3, :3] @ a[:3, :3].T).magnitude()
        count = max(1, math.ceil(max(length / step, turn / angle_step)))
        slerp = Slerp([0.0, 1.0], Rotation.from_matrix(np.stack([a[:3, :3], b[:3, :3]])))
        for k in range(1, count + 1):
            t = k / count
            yield _pose((1 - t) * a[:3, 3] + t * b[:3, 3], slerp([t])[0]), covered + t * length
        covered += length


def _step(kind, checker, space, goal: PoseGoal, q, target, steps: list, jump_threshold: float, max_joint_step: float):
    """The next state toward ``target`` from ``q``, or why there is none (a string)."""
    aim = PoseGoal.from_matrix(goal.link, target, position_tolerance=goal.position_tolerance,
                               angle_tolerance=goal.angle_tolerance)  # fmt: skip
    nxt = kind.solve_near(aim, q)
    if nxt is None:
        return f"no inverse kinematics solution near the last state at ({', '.join(f'{v:.4g}' for v in target[:3, 3])})"
    moved = float(np.max(np.abs(space.log(q, nxt))))
    if moved > max_joint_step:
        return f"a joint would move {moved:.3g} in one step (max_joint_step {max_joint_step:g})"
    length = space.distance(q, nxt)
    if jump_threshold > 0 and steps and length > jump_threshold * (sum(steps) / len(steps)):
        return f"a jump in joint space ({length:.3g}, {length / (sum(steps) / len(steps)):.3g} times the mean step)"
    if not checker.check_motion(q, nxt):
        return "the next step is in collision"
    steps.append(length)
    return nxt


def line_deviation(scene: Any, result: CartesianResult, samples: int = 10) -> float:
    """Metres: the farthest the link's origin strays from the straight line of each step, at
    ``samples`` states along each joint-space segment of ``result.path``.
    """
    worst = 0.0
    for i in range(len(result.path) - 1):
        a, b = result.poses[i][:3, 3], result.poses[i + 1][:3, 3]
        qa, qb = result.path[i], result.path[i + 1]
        for t in np.linspace(0.0, 1.0, samples + 1)[1:-1]:
            p = scene.kind.link_pose(scene.space.interpolate(qa, qb, t), result.link)[:3, 3]
            d = b - a
            s = float(np.clip(np.dot(p - a, d) / max(np.dot(d, d), 1e-300), 0.0, 1.0))
            worst = max(worst, float(np.linalg.norm(p - (a + s * d))))
    return worst


__all__ = ["CartesianResult", "line_deviation", "plan_cartesian"]
