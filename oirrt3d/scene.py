"""Scenes: a robot, obstacles, bounds, a start and a goal, with the checker built over them.

A scene is what a loader returns (:func:`oirrt3d.loader.load_scene`: TOML scene files and
OMPL.app problems); it is usable wherever a :class:`~oirrt3d.problem.Problem` is wanted.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import trimesh

from oirrt3d.collision import Contact, FCLChecker
from oirrt3d.collision.arm import ArmChecker
from oirrt3d.files import hash_files
from oirrt3d.meshes import MeshFileError, read_mesh
from oirrt3d.obstacles import Obstacle
from oirrt3d.problem import Problem
from oirrt3d.robot import Robot
from oirrt3d.robots.arm import ArmRobot
from oirrt3d.space import StateSpace
from oirrt3d.trajectory import Limits, limit_vector
from oirrt3d.trajectory_files import Layout

_RIGID_NAMES = {
    "xy": (("x", "y"), ("x", "y")),
    "xyz": (("x", "y", "z"), ("x", "y", "z")),
    "xy-yaw": (("x", "y", "yaw"), ("x", "y", "yaw")),
    "xyz-yaw": (("x", "y", "z", "yaw"), ("x", "y", "z", "yaw")),
    "xyz-rpy": (("x", "y", "z", "roll", "pitch", "yaw"), ("x", "y", "z", "roll", "pitch", "yaw")),
    "se3": (("x", "y", "z", "qx", "qy", "qz", "qw"), ("x", "y", "z", "wx", "wy", "wz")),
}


class SceneError(ValueError):
    """A scene file that cannot be loaded; the message names the file and the field."""


@dataclass(frozen=True, eq=False)
class Scene:
    """A loaded scene; use it directly wherever a :class:`~oirrt3d.problem.Problem` is wanted.

    Attributes
    ----------
    name, description : str
    path : pathlib.Path or None
        The file it was loaded from.
    robot : Robot or ArmRobot
        A rigid body, or a URDF robot planned in a group's joints (``scene.robot.joint_names``,
        ``scene.robot.link_poses(q)``).
    space : StateSpace
    start, goal : (n,) float
    goal_tolerance : float
    obstacles : list of Obstacle
    checker : FCLChecker or ArmChecker
        For the thread that loaded the scene; another thread takes ``checker.clone()``.
    velocity_limits, acceleration_limits : (d,) float or None
        Limits on each tangent coordinate for timing paths, from the file's ``[limits]`` and a
        URDF's ``<limit velocity>`` (inf where a coordinate has none).
    sources : tuple of Path
        Every file the scene was read from (the scene file, meshes, URDF, SRDF), as
        :func:`~oirrt3d.loader.load_scene` found them.
    problem : Problem
        The scene as a planning problem (built once, with ``checker``).
    """

    name: str
    description: str
    path: Path | None
    robot: Robot | ArmRobot
    space: StateSpace
    start: np.ndarray
    goal: np.ndarray
    goal_tolerance: float
    obstacles: list[Obstacle]
    checker: FCLChecker | ArmChecker
    velocity_limits: np.ndarray | None = None
    acceleration_limits: np.ndarray | None = None
    sources: tuple[Path, ...] = ()
    problem: Problem = field(init=False)

    def __post_init__(self) -> None:
        problem = Problem(self.space, self.start, self.goal, self.checker, self.goal_tolerance, self.name)
        object.__setattr__(self, "problem", problem)

    @property
    def dimension(self) -> int:
        """The configuration dimension n."""
        return self.space.dimension

    @property
    def lower(self) -> np.ndarray:
        """Lower bounds ``(n,)``."""
        return self.space.lower

    @property
    def upper(self) -> np.ndarray:
        """Upper bounds ``(n,)``."""
        return self.space.upper

    def is_valid(self, q: Any) -> bool:
        """Is the robot inside the bounds and collision-free at ``q``?"""
        return self.checker.is_valid(self.space.check(q, "q"))

    def check_motion(self, a: Any, b: Any) -> bool:
        """Is the straight segment from ``a`` to ``b`` collision-free (certified)?"""
        return self.checker.check_motion(self.space.check(a, "a"), self.space.check(b, "b"))

    def clearance(self, q: Any) -> float:
        """Distance from the robot at ``q`` to the nearest obstacle (0 in collision)."""
        return self.checker.clearance(self.space.check(q, "q"))

    def nearest(self, q: Any) -> Contact | None:
        """Closest points between robot and obstacles at a collision-free ``q`` (world frame)."""
        return self.checker.nearest(self.space.check(q, "q"))

    @property
    def content_hash(self) -> str:
        """``"sha256:..."`` of the files the scene was read from, as they are on disk now."""
        return hash_files(self.sources)

    def provenance(self) -> dict[str, Any]:
        """What a stored result says about its scene: file, content hash, space, coordinates."""
        return {
            "path": None if self.path is None else str(self.path.resolve()),
            "hash": self.content_hash,
            "space": self.space.describe(),
            "coordinates": list(self.coordinate_names),
        }

    @property
    def coordinate_names(self) -> tuple[str, ...]:
        """The name of each state coordinate (an arm's joints; ``x, y, z, qx, qy, qz, qw`` for se3)."""
        if isinstance(self.robot, ArmRobot):
            return self.robot.coordinate_names
        return _RIGID_NAMES[self.robot.dofs][0]

    @property
    def tangent_names(self) -> tuple[str, ...]:
        """The name of each chart coordinate, what velocities are given in (``wx, wy, wz``: se3's
        rotation vector).
        """
        if isinstance(self.robot, ArmRobot):
            return self.robot.coordinate_names
        return _RIGID_NAMES[self.robot.dofs][1]

    def limits(self, velocity=None, acceleration=None, names=("--max-velocity", "--max-acceleration")) -> Limits:
        """The scene's timing limits, ``velocity`` or ``acceleration`` (one number or d) replacing
        its own; ``ValueError`` naming ``names`` when a coordinate has no finite limit.
        """
        d = self.space.tangent_dimension
        given = []
        for value, own, name in zip((velocity, acceleration), (self.velocity_limits, self.acceleration_limits),
                                    names, strict=True):  # fmt: skip
            if value is not None:
                given.append(limit_vector(value, d, name))
                continue
            if own is None or not np.all(np.isfinite(own)):
                missing = [] if own is None else [self.tangent_names[i] for i in np.flatnonzero(~np.isfinite(own))]
                where = f" for {', '.join(missing)}" if missing and len(missing) < d else ""
                raise ValueError(f"{name}: needed{where} ({self.name} gives none in its [limits] table)")
            given.append(own)
        return Limits(given[0], given[1])

    def layout(self, states: np.ndarray) -> Layout:
        """What a trajectory's numbers are, for its files (the frame's poses for a rigid body)."""
        if isinstance(self.robot, ArmRobot):
            return Layout(self.coordinate_names, self.tangent_names)
        states = np.asarray(states, dtype=float)
        kind = self.robot.kind
        wxyz = np.array([kind.quaternion(q.tolist()) for q in states]).reshape(len(states), 4)
        return Layout(self.coordinate_names, self.tangent_names, True, self.robot.translation(states),
                      wxyz[:, [1, 2, 3, 0]])  # fmt: skip

    @property
    def triangles(self) -> int:
        """Mesh triangles of the obstacles (primitives count none)."""
        return sum(o.triangles for o in self.obstacles)

    def why_invalid(self, q: Any) -> str:
        """Why ``q`` is not a valid state, in words (empty when it is valid): outside the bounds
        or joint limits, in collision, and for a URDF robot which links touch what.
        """
        q = self.space.check(q, "q")
        if self.is_valid(q):
            return ""
        if not self.space.contains(q):
            return "outside the bounds" if isinstance(self.robot, Robot) else "outside the joint limits"
        if isinstance(self.checker, ArmChecker):
            return "in collision: " + ", ".join(self.checker.touching(q))
        return "in collision"

    def summary(self) -> str:
        """A few lines about the scene, as ``oirrt3d check`` prints them."""
        kinds: dict[str, int] = {}
        for o in self.obstacles:
            kinds[o.kind] = kinds.get(o.kind, 0) + 1
        lines = [
            f"scene      {self.name}" + (f" - {self.description}" if self.description else ""),
            f"file       {self.path}" if self.path is not None else "file       (none)",
            f"dimension  {self.dimension} ({self.robot.dofs})",
            f"space      {self.space.describe()}",
            f"robot      {self.robot.describe()}",
            "obstacles  "
            + (", ".join(f"{v} {k}" for k, v in sorted(kinds.items())) or "none")
            + f" ({self.triangles} mesh triangles)",
            f"start      {fmt(self.start)} {self._verdict(self.start)}",
            f"goal       {fmt(self.goal)} {self._verdict(self.goal)}"
            + (f" (tolerance {self.goal_tolerance:g})" if self.goal_tolerance else ""),
        ]
        if isinstance(self.robot, ArmRobot):
            lines[5:5] = self._arm_lines(self.robot)
        return "\n".join(lines)

    def _verdict(self, q: np.ndarray) -> str:
        why = self.why_invalid(q)
        return f"INVALID ({why})" if why else "valid"

    def _arm_lines(self, arm: ArmRobot) -> list[str]:
        lo, hi = self.space.lower, self.space.upper
        lines = [f"coordinate {name:<24} [{lo[i]:.4g}, {hi[i]:.4g}]" for i, name in enumerate(arm.coordinate_names)]
        lines.append(f"links      {', '.join(arm.link_names)}")
        how = (
            "every link pair the SRDF does not disable"
            if arm.self_pairs_from == "srdf"
            else "no SRDF: every pair of links not joined by one joint"
        )
        lines.append(f"self pairs {len(arm.self_pairs)} shape pairs tested ({how}; rigidly joined links skipped)")
        return lines


def fmt(v: Any) -> str:
    """A vector for messages: ``[1, 2.5, 3]``."""
    return "[" + ", ".join(f"{x:.4g}" for x in v) + "]"


def load_mesh(path: Path, field_name: str, source: Path) -> trimesh.Trimesh:
    """Read any mesh format trimesh knows (COLLADA needs pycollada) as one triangle mesh.

    Errors name the scene file ``source`` and the field that gave the mesh's path.
    """
    if not path.is_file():
        raise SceneError(f"{source}: {field_name}: mesh file {path} does not exist")
    try:
        return read_mesh(path)
    except MeshFileError as exc:
        raise SceneError(f"{source}: {field_name}: {exc}") from None


def build_scene(
    name: str,
    description: str,
    path: Path | None,
    robot: Robot | ArmRobot,
    space: StateSpace,
    start: np.ndarray,
    goal: np.ndarray,
    goal_tolerance: float,
    obstacles: list[Obstacle],
    velocity_limits: np.ndarray | None = None,
    acceleration_limits: np.ndarray | None = None,
    **checker_options: Any,
) -> Scene:
    """A scene with its FCL checker (``checker_options``: ``motion``, ``resolution``,
    ``contact_tolerance``; see :class:`~oirrt3d.collision.FCLChecker`).
    """
    checker: FCLChecker | ArmChecker
    if isinstance(robot, ArmRobot):
        checker = ArmChecker(robot, obstacles, **checker_options)
    else:
        checker = FCLChecker(space, robot, obstacles, **checker_options)
    return Scene(name, description, path, robot, space, start, goal, goal_tolerance, obstacles, checker,
                 velocity_limits, acceleration_limits)  # fmt: skip
