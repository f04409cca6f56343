"""The robot-kind protocol: everything the scene, the pictures, the viewer and the benchmarks
ask of a robot, so that none of them asks which kind of robot it has.

A kind wraps one robot model (:class:`~oirrt3d.robot.Robot`, :class:`~oirrt3d.robots.arm.ArmRobot`,
...) with the state space it is planned in. Its class reads the scene file's ``[robot]`` table
(with ``[space]`` and the problem's start and goal, whose meaning depends on the kind) and builds
the certified checker; the instance answers the rest.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, ClassVar, Protocol

import numpy as np

from oirrt3d.collision import Contact
from oirrt3d.goals import GoalStates, PoseGoal
from oirrt3d.obstacles import Attached, Obstacle
from oirrt3d.planners import Recommended, default_for
from oirrt3d.space import StateSpace
from oirrt3d.tables import TableReader
from oirrt3d.trajectory_files import Layout
from oirrt3d.validity import Checker

Box = tuple[np.ndarray, np.ndarray]
"""``(lo (3,), hi (3,))``: an axis-aligned box of the world."""


class WorldChecker(Checker, Protocol):
    """A :class:`~oirrt3d.validity.Checker` of a robot among obstacles, which also finds the
    closest points between them (every kind's checker).
    """

    def nearest(self, q: np.ndarray) -> Contact | None:
        """Closest points and separating normal at a collision-free ``q``, world frame (None in
        collision or without obstacles).
        """
        ...

    def explain(self, q: np.ndarray) -> list[str]:
        """What touches what at ``q``, in words (empty when nothing does)."""
        ...

    def with_obstacles(self, obstacles: list[Obstacle], robot: Any = None) -> WorldChecker:
        """A checker of the same options among other obstacles (a changed world), of another
        model of the robot if given (one holding an object).
        """
        ...


@dataclass(frozen=True)
class Handle:
    """How the viewer lets the user move a start or a goal.

    Attributes
    ----------
    kind : {"gizmo", "sliders"}
        A transform gizmo dragged in the world (the state follows :meth:`RobotKind.with_pose`),
        or one slider per state coordinate (a frame marks :meth:`RobotKind.handle_pose`).
    rotations : bool
        The gizmo shows rotation rings.
    planar : bool
        The gizmo moves in the plane only: the x and y arrows and the ring about z.
    """

    kind: str
    rotations: bool = False
    planar: bool = False


@dataclass(frozen=True)
class Loaded:
    """What a kind reads from a scene file: the robot, its space and the problem's two ends
    (the goal a state or a pose, which the scene turns into a goal set), and timing limits per
    tangent coordinate (None where the file gives none).
    """

    robot: Any
    space: StateSpace
    start: np.ndarray
    goal: np.ndarray | PoseGoal
    velocity_limits: np.ndarray | None
    acceleration_limits: np.ndarray | None


class RobotKind(Protocol):
    """One kind of robot, behind one interface (see the module docstring).

    Attributes
    ----------
    name : str
        The kind's name in summaries and docs (``"rigid"``, ``"urdf"``, ``"car"``).
    model : type
        The robot model class it wraps (:func:`oirrt3d.kinds.kind_of` dispatches on it).
    table_keys : set of str
        The keys its ``[robot]`` table takes.
    shapes, dofs_values : tuple of str
        The ``shape`` and ``dofs`` values it reads (no ``dofs`` values: any).
    robot
        The wrapped model.
    space : StateSpace
    """

    name: ClassVar[str]
    model: ClassVar[type]
    table_keys: ClassVar[set[str]]
    shapes: ClassVar[tuple[str, ...]]
    dofs_values: ClassVar[tuple[str, ...]]
    robot: Any
    space: StateSpace

    # ----------------------------------------------------------- the scene file
    @classmethod
    def reads(cls, table: dict) -> bool:
        """Is this ``[robot]`` table (a dict as TOML gave it) of this kind?"""
        ...

    @classmethod
    def label(cls, table: dict) -> str:
        """The table in a word or two for scene lists, without reading its files."""
        ...

    @classmethod
    def read(cls, path: Path, top: TableReader) -> Loaded:
        """Read ``[robot]``, ``[space]``, the problem's start and goal and ``[limits]``."""
        ...

    # ----------------------------------------------------------- naming states
    @property
    def dofs(self) -> str:
        """What a state is, in one word (``"se3"``, ``"joints"``, ``"reeds-shepp"``)."""
        ...

    @property
    def coordinate_names(self) -> tuple[str, ...]:
        """The name of each state coordinate."""
        ...

    @property
    def tangent_names(self) -> tuple[str, ...]:
        """The name of each chart coordinate (what velocities are given in)."""
        ...

    def describe(self) -> str:
        """One line about the robot, for summaries."""
        ...

    def summary_lines(self) -> list[str]:
        """Lines that ``oirrt3d check`` adds about this kind (none for most)."""
        ...

    def layout(self, states: np.ndarray) -> Layout:
        """What a trajectory's numbers are, for its files."""
        ...

    # ----------------------------------------------------------- checking
    def checker(self, obstacles: list[Obstacle], **options: Any) -> WorldChecker:
        """The certified checker of this robot among ``obstacles`` (``options``: ``motion``,
        ``resolution``, ``contact_tolerance``, and the kind's own).
        """
        ...

    def explain(self, checker: WorldChecker, q: np.ndarray) -> str:
        """Why ``q``, inside the bounds, is invalid: ``"in collision"`` and what touches what."""
        ...

    bounds_word: str
    """What the state bounds are called in messages (``"bounds"``, ``"joint limits"``)."""

    # ----------------------------------------------------------- planning
    def default_planner(self) -> Recommended:
        """What runs when no planner is named."""
        ...

    # ----------------------------------------------------------- drawing
    def translation(self, qs: np.ndarray) -> np.ndarray:
        """The point a path is traced by, per state: ``(m, n) -> (m, 3)``."""
        ...

    def trace(self, path: np.ndarray) -> np.ndarray:
        """The world polyline ``(k, 3)`` that the traced point follows along ``path (m, n)`` (each
        segment on the space's own interpolation).
        """
        ...

    def body_meshes(self) -> tuple:
        """The robot's shapes, each in its own frame."""
        ...

    def body_poses(self, q: np.ndarray) -> np.ndarray:
        """World pose of each of :meth:`body_meshes` at ``q``: ``(B, 4, 4)``."""
        ...

    def world_mesh(self, q: np.ndarray):
        """The robot's body placed at ``q``, as one mesh."""
        ...

    def frame_box(self, start: np.ndarray, goal: np.ndarray, obstacles: list[Obstacle]) -> Box:
        """The part of the world a picture or the viewer frames: ``(lo (3,), hi (3,))``."""
        ...

    def bounds_box(self) -> tuple[np.ndarray, np.ndarray] | None:
        """The box of the world the robot's position is bounded to (drawn as a wireframe), or
        None where the bounds are not a box of the world (a joint space).
        """
        ...

    bodies_in_picture: bool
    """Whether ``oirrt3d plan --png`` draws the robot's body at the start and the goal."""

    def handle(self) -> Handle:
        """How the viewer moves an end."""
        ...

    def handle_pose(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Where the end's handle is at ``q``: ``(R (3, 3), t (3,))``."""
        ...

    def with_pose(self, q: np.ndarray, position: np.ndarray, R: np.ndarray) -> np.ndarray:
        """The state ``q`` with its handle moved to ``position (3,)`` and turned to ``R (3, 3)``,
        as far as the robot can follow (a gizmo handle only).
        """
        ...

    def goal_states(
        self,
        goal: PoseGoal,
        is_valid: Callable[[np.ndarray], bool],
        rng: np.random.Generator,
        near: np.ndarray,
        attempts: int = 32,
    ) -> GoalStates:
        """The states that put ``goal.link`` at ``goal``'s pose within its tolerances and pass
        ``is_valid`` (a checker's), nearest ``near`` first; ``rng`` draws any random starts
        (``attempts`` searches in all, the first from ``near``).
        Raises ValueError (one line) for a link the robot has not or a kind without pose goals.
        """
        ...

    def pose_error(self, goal: PoseGoal, q: np.ndarray) -> tuple[float, float]:
        """``(metres, radians)`` between ``goal.link``'s frame at ``q`` and ``goal``'s pose."""
        ...

    def link_name(self, link: str | None) -> str:
        """``link`` checked against the robot's links (None: the tool link); ValueError if not
        one, or for a kind without links.
        """
        ...

    def holding(self, attached: Sequence[Attached]) -> Any:
        """The robot model holding exactly ``attached`` (ValueError for a kind that holds
        nothing).
        """
        ...

    def link_pose(self, q: np.ndarray, link: str) -> np.ndarray:
        """The link's world pose ``(4, 4)`` at ``q``."""
        ...

    def solve_near(self, goal: PoseGoal, q: np.ndarray) -> np.ndarray | None:
        """A state near ``q`` that puts ``goal.link`` at ``goal`` within its tolerances (a local
        descent from ``q``, no random restart), or None. Not checked for collisions.
        """
        ...


class KindBase:
    """What most kinds share: a label from the dofs, the space's default planner, the traced
    polyline through the states themselves, no extra summary lines.
    """

    robot: Any
    space: StateSpace
    name: str
    shapes: tuple[str, ...]
    dofs_values: tuple[str, ...]
    bounds_word = "bounds"
    bodies_in_picture = False

    def __init__(self, robot: Any, space: StateSpace) -> None:
        self.robot, self.space = robot, space

    @classmethod
    def reads(cls, table: dict) -> bool:
        """A table whose ``shape`` is one of :attr:`shapes` and, where the kind names any,
        whose ``dofs`` is one of :attr:`dofs_values`.
        """
        return table.get("shape") in cls.shapes and (not cls.dofs_values or table.get("dofs") in cls.dofs_values)

    @classmethod
    def label(cls, table: dict) -> str:
        """The table's dofs."""
        return str(table.get("dofs", "?"))

    def default_planner(self) -> Recommended:
        """:func:`oirrt3d.planners.default_for` the space."""
        return default_for(self.space)

    def explain(self, checker: WorldChecker, q: np.ndarray) -> str:
        """``"in collision"`` and what the checker says touches what."""
        what = checker.explain(q)
        return "in collision" + (": " + ", ".join(what) if what else "")

    def summary_lines(self) -> list[str]:
        """None."""
        return []

    def translation(self, qs: np.ndarray) -> np.ndarray:
        """The robot model's traced point, per state."""
        return self.robot.translation(qs)

    def trace(self, path: np.ndarray) -> np.ndarray:
        """The traced point at each state of ``path``: straight lines are the segments."""
        return self.translation(np.atleast_2d(path))

    def body_meshes(self) -> tuple:
        """The model's shapes."""
        return self.robot.body_meshes()

    def body_poses(self, q: np.ndarray) -> np.ndarray:
        """The model's shape poses at ``q``."""
        return self.robot.body_poses(q)

    def world_mesh(self, q: np.ndarray):
        """The model placed at ``q``."""
        return self.robot.world_mesh(q)

    def describe(self) -> str:
        """The model's own line."""
        return self.robot.describe()

    def goal_states(
        self,
        goal: PoseGoal,
        is_valid: Callable[[np.ndarray], bool],
        rng: np.random.Generator,
        near: np.ndarray,
        attempts: int = 32,
    ) -> GoalStates:
        """None: this kind takes no pose goals (ValueError)."""
        raise ValueError(f"goal: a {self.name} robot takes no pose goals (give the goal as a state)")

    def pose_error(self, goal: PoseGoal, q: np.ndarray) -> tuple[float, float]:
        """None: this kind takes no pose goals (ValueError)."""
        raise ValueError(f"goal: a {self.name} robot takes no pose goals")

    def holding(self, attached: Sequence[Attached]) -> Any:
        """A kind without links holds nothing (ValueError), unless asked to hold nothing."""
        if attached:
            raise ValueError(f"attach: a {self.name} robot holds no objects (a URDF robot's links do)")
        return self.robot

    def link_name(self, link: str | None) -> str:
        """None: this kind has no links (ValueError)."""
        raise ValueError(f"link: a {self.name} robot has no links to move along a line")

    def link_pose(self, q: np.ndarray, link: str) -> np.ndarray:
        """None: this kind has no links (ValueError)."""
        raise ValueError(f"link: a {self.name} robot has no links")

    def solve_near(self, goal: PoseGoal, q: np.ndarray) -> np.ndarray | None:
        """None: this kind has no links (ValueError)."""
        raise ValueError(f"link: a {self.name} robot has no links")
