"""Scenes: a robot, obstacles, bounds, a start and a goal, with the checker built over them.

A scene is what a loader returns (:func:`oirrt3d.loader.load_scene`: TOML scene files and
OMPL.app problems); it is usable wherever a :class:`~oirrt3d.problem.Problem` is wanted.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from oirrt3d.collision import Contact
from oirrt3d.files import hash_files
from oirrt3d.goals import PoseGoal
from oirrt3d.kinds import RobotKind, WorldChecker, kind_of
from oirrt3d.moveit_messages import attached_object
from oirrt3d.obstacles import Attached, Obstacle, placed
from oirrt3d.problem import Problem
from oirrt3d.space import StateSpace
from oirrt3d.tables import SceneError, fmt, load_mesh
from oirrt3d.trajectory import Limits, limit_vector
from oirrt3d.trajectory_files import Layout
from oirrt3d.world import World, as_pose, make_object

LAZY_ATTEMPTS = 4
"""Inverse kinematics attempts per draw of a lazy pose goal (``with_pose_goal(..., lazy=True)``)."""


@dataclass(frozen=True, eq=False)
class Scene:
    """A loaded scene; use it directly wherever a :class:`~oirrt3d.problem.Problem` is wanted.

    Attributes
    ----------
    name, description : str
    path : pathlib.Path or None
        The file it was loaded from.
    robot
        The robot model: a rigid :class:`~oirrt3d.robot.Robot`, a URDF robot planned in a
        group's joints (:class:`~oirrt3d.robots.arm.ArmRobot`: ``scene.robot.joint_names``,
        ``scene.robot.link_poses(q)``), or another kind's (:mod:`oirrt3d.kinds`).
    space : StateSpace
    start, goal : (n,) float
    goal_tolerance : float
    obstacles : list of Obstacle
    checker : WorldChecker
        The robot kind's certified checker, for the thread that loaded the scene; another thread
        takes ``checker.clone()``.
    velocity_limits, acceleration_limits : (d,) float or None
        Limits on each tangent coordinate for timing paths, from the file's ``[limits]`` and a
        URDF's ``<limit velocity>`` (inf where a coordinate has none).
    sources : tuple of Path
        Every file the scene was read from (the scene file, meshes, URDF, SRDF), as
        :func:`~oirrt3d.loader.load_scene` found them.
    goals : (g, n) float or None
        A goal set (``goal`` its first row), as :meth:`with_pose_goal` finds one; None: ``goal``
        alone.
    pose_goal : PoseGoal or None
        The pose the goal set reaches, when it came from one.
    goal_source : callable or None
        More goal states for the planners to draw on while they plan
        (:attr:`~oirrt3d.problem.Problem.goal_source`; ``with_pose_goal(..., lazy=True)``).
    problem : Problem
        The scene as a planning problem (built once, with ``checker`` and the kind's default
        planner).
    attached : tuple of Attached
        The objects the robot holds (:meth:`attach`); ``robot`` is the model holding them.
    kind : RobotKind
        What the scene asks of its robot (:func:`oirrt3d.kinds.kind_of` the robot).
    revision : int
        How many times its world has changed since it was built (0: as loaded).

    A scene is immutable but for its world and what its robot holds: :attr:`world` changes,
    :meth:`attach` and :meth:`detach` replace ``obstacles``, ``checker`` and ``problem`` (and
    ``robot``, ``attached``, a pose goal's goal set) with new ones, from the thread that owns
    the scene; whoever took the old ones keeps them, unchanged.
    """

    name: str
    description: str
    path: Path | None
    robot: Any
    space: StateSpace
    start: np.ndarray
    goal: np.ndarray
    goal_tolerance: float
    obstacles: list[Obstacle]
    checker: WorldChecker
    velocity_limits: np.ndarray | None = None
    acceleration_limits: np.ndarray | None = None
    sources: tuple[Path, ...] = ()
    goals: np.ndarray | None = None
    pose_goal: PoseGoal | None = None
    goal_source: Any = None
    attached: tuple[Attached, ...] = ()
    problem: Problem = field(init=False)
    kind: RobotKind = field(init=False)
    revision: int = field(init=False, default=0)
    world_listeners: list = field(init=False, repr=False, default_factory=list)

    def __post_init__(self) -> None:
        kind = kind_of(self.robot, self.space)
        object.__setattr__(self, "kind", kind)
        object.__setattr__(self, "problem", self._problem())

    def _problem(self) -> Problem:
        return Problem(self.space, self.start, self.goal, self.checker, self.goal_tolerance, self.name,
                       self.kind.default_planner(), self.goals, self.goal_source)  # fmt: skip

    @property
    def world(self) -> World:
        """The scene's obstacles as named objects, to add, move and remove between plans
        (:class:`~oirrt3d.world.World`).
        """
        return World(self)

    def replace_obstacles(
        self,
        obstacles: list[Obstacle],
        change: tuple[str, str] = ("replace", ""),
        holding: tuple[Attached, ...] | None = None,
    ) -> None:
        """Make ``obstacles`` the scene's world (and ``holding`` what the robot holds, if given):
        a checker of the same options over them (the geometry of every obstacle and robot shape
        already seen reused), a new problem, a pose goal's goal set found again (seed 0), then
        each :meth:`World.on_change` listener told ``change``. What :attr:`world`, :meth:`attach`
        and :meth:`detach` call; ValueError, and the scene as it was, when a pose goal is no
        longer reachable or the robot cannot hold the objects.
        """
        robot, kind = self.robot, self.kind
        if holding is not None:
            robot = kind.holding(holding)
            kind = kind_of(robot, self.space)
        checker = self.checker.with_obstacles(list(obstacles), robot if holding is not None else None)
        goal, goals = self.goal, self.goals
        if self.pose_goal is not None:
            found = kind.goal_states(self.pose_goal, checker.is_valid, np.random.default_rng(0), self.start)
            if not len(found):
                raise ValueError(f"goal: {self.pose_goal.describe(found.link)}: {found.why_none} after the change")
            goal, goals = found.states[0], found.states
        values = {"obstacles": list(obstacles), "checker": checker, "goal": goal, "goals": goals, "robot": robot,
                  "kind": kind, "attached": self.attached if holding is None else tuple(holding)}  # fmt: skip
        for key, value in values.items():
            object.__setattr__(self, key, value)
        object.__setattr__(self, "problem", self._problem())
        object.__setattr__(self, "revision", self.revision + 1)
        for listener in list(self.world_listeners):
            listener(*change)

    def attach(
        self,
        what: Any,
        link: str | None = None,
        pose: Any = None,
        touch_links: Sequence[str] = (),
        name: str | None = None,
        at: Any = None,
    ) -> None:
        """The robot takes hold of an object, which then moves with ``link`` (default the tool
        link): checked against the world and the other links (but ``link`` and ``touch_links``)
        by the same certified checks as the links, and drawn with them.

        ``what`` is the name of an object of the world (taken out of it; held where it is with
        the robot at ``at``, default the start, or at ``pose`` in the link's frame) or a
        geometry as :meth:`World.add <oirrt3d.world.World.add>` takes, called ``name``, at
        ``pose`` in the link's frame (default the link's frame). ValueError (the scene as it
        was) for a robot without links, an unknown link, a name already held or a point cloud.
        """
        kind = self.kind
        link = kind.link_name(link)
        if isinstance(what, str) and what in self.world:
            name, frame = what, kind.link_pose(self.start if at is None else self.space.check(at, "at"), link)
            taken = self.world[what]
            first = as_pose(pose) @ np.linalg.inv(taken[0].pose) if pose is not None else np.linalg.inv(frame)
            shapes = tuple(placed(o, first @ o.pose) for o in taken)
            rest = [o for o in self.obstacles if o.key != what]
        else:
            if not isinstance(name, str) or not name:
                raise ValueError(f"name: a held geometry needs a name (what: {type(what).__name__})")
            shapes, rest = tuple(make_object(name, what, pose)), list(self.obstacles)
        if any(a.name == name for a in self.attached):
            raise ValueError(f"name: the robot already holds {name!r}")
        if any(o.cells is not None for o in shapes):
            raise ValueError(f"what: {name!r} is a point cloud; a robot holds shapes and meshes, not cells")
        touch = tuple(kind.link_name(t) for t in touch_links)
        self.replace_obstacles(rest, ("attach", name), (*self.attached, Attached(name, link, shapes, touch)))

    def detach(self, name: str, pose: Any = None, at: Any = None) -> None:
        """The robot lets go of ``name``, which goes back into the world: where the link holds
        it with the robot at ``at`` (default the start), or with its frame at ``pose`` (world
        frame; see :func:`~oirrt3d.world.as_pose`). KeyError when the robot does not hold it,
        ValueError when the world has an object of that name already.
        """
        held = [a for a in self.attached if a.name == name]
        if not held:
            raise KeyError(
                f"the robot holds no {name!r} (it holds {', '.join(a.name for a in self.attached) or 'nothing'})"
            )
        a = held[0]
        if name in self.world:
            raise ValueError(f"name: the world already has an object {name!r} (remove or rename it first)")
        if pose is None:
            frame = self.kind.link_pose(self.start if at is None else self.space.check(at, "at"), a.link)
        else:
            frame = as_pose(pose) @ np.linalg.inv(a.shapes[0].pose)
        put = [placed(o, frame @ o.pose) for o in a.shapes]
        rest = tuple(x for x in self.attached if x.name != name)
        self.replace_obstacles([*self.obstacles, *put], ("detach", name), rest)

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

    def with_start(self, q: Any) -> Scene:
        """The scene planned from ``q`` (the end of a first plan, say), its world and what its
        robot holds as they are now.
        """
        q = self.space.check(q, "q")
        return dataclasses.replace(self, start=q)

    def with_pose_goal(self, goal: PoseGoal, seed: int = 0, lazy: bool = False) -> Scene:
        """The scene with the goal set that reaches ``goal``: its robot kind's goal states
        (:meth:`~oirrt3d.kinds.base.RobotKind.goal_states`; an arm's collision-free inverse
        kinematics solutions, found from the start first and then from starts drawn with
        ``seed``), nearest the start first. With ``lazy`` the planners also draw more solutions
        while they plan (:data:`LAZY_ATTEMPTS` attempts at a time, from the run's generator).

        Raises
        ------
        ValueError
            One line: no state reaches the pose (out of reach, or only in collision), or the
            robot takes no pose goals.
        """
        kind, start = self.kind, self.start
        found = kind.goal_states(goal, self.checker.is_valid, np.random.default_rng(seed), start)
        if not len(found):
            raise ValueError(f"goal: {goal.describe(found.link)}: {found.why_none}")

        def more(rng: np.random.Generator, is_valid) -> np.ndarray:
            return kind.goal_states(goal, is_valid, rng, start, attempts=LAZY_ATTEMPTS).states

        source = more if lazy else None
        return dataclasses.replace(self, goal=found.states[0], goals=found.states, pose_goal=goal, goal_source=source)

    def pose_error(self, q: Any) -> tuple[float, float]:
        """``(metres, radians)`` between the pose goal's link at ``q`` and its pose (ValueError
        without a pose goal).
        """
        if self.pose_goal is None:
            raise ValueError("pose_error: the scene has no pose goal")
        return self.kind.pose_error(self.pose_goal, self.space.check(q, "q"))

    @property
    def content_hash(self) -> str:
        """``"sha256:..."`` of the files the scene was read from, as they are on disk now."""
        return hash_files(self.sources)

    def provenance(self) -> dict[str, Any]:
        """What a stored result says about its scene: file, content hash, space, coordinates."""
        out: dict[str, Any] = {
            "path": None if self.path is None else str(self.path.resolve()),
            "hash": self.content_hash,
            "space": self.space.describe(),
            "coordinates": list(self.coordinate_names),
        }
        if self.revision:
            out["world_changes"] = self.revision
        return out

    @property
    def coordinate_names(self) -> tuple[str, ...]:
        """The name of each state coordinate (an arm's joints; ``x, y, z, qx, qy, qz, qw`` for se3)."""
        return self.kind.coordinate_names

    @property
    def tangent_names(self) -> tuple[str, ...]:
        """The name of each chart coordinate, what velocities are given in (``wx, wy, wz``: se3's
        rotation vector).
        """
        return self.kind.tangent_names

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
            if own is None or not np.all(np.isfinite(own) & (own > 0)):
                raise ValueError(self._missing_limit(name, own))
            given.append(own)
        return Limits(given[0], given[1])

    def _missing_limit(self, flag: str, own: np.ndarray | None) -> str:
        """Which coordinates lack the limit ``flag`` stands for, and where to give one."""
        quantity = "velocity" if "velocity" in flag else "acceleration"
        names = self.tangent_names
        if own is None:
            lacking = f"every coordinate ({self.name} gives no {quantity} limits)"
        else:
            bad = np.flatnonzero(~(np.isfinite(own) & (own > 0)))
            lacking = ", ".join(f"{names[i]} ({'none' if not np.isfinite(own[i]) else f'{own[i]:g}'})" for i in bad)
        where = f"in {self.path.name}" if self.path is not None else "in the scene file"
        return (
            f"{flag}: needed for {lacking}; give [limits] default_{quantity} = N (for those), "
            f"{quantity} = N or {len(names)} numbers {where}, or {flag} N"
        )

    def layout(self, states: np.ndarray) -> Layout:
        """What a trajectory's numbers are, for its files (the frame's poses for a rigid body, the
        objects the robot holds).
        """
        layout = self.kind.layout(states)
        return dataclasses.replace(layout, attached=tuple(attached_object(a) for a in self.attached))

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
            return f"outside the {self.kind.bounds_word}"
        return self.kind.explain(self.checker, q)

    def summary(self) -> str:
        """A few lines about the scene, as ``oirrt3d check`` prints them."""
        kinds: dict[str, int] = {}
        for o in self.obstacles:
            if o.cells is None:
                kinds[o.kind] = kinds.get(o.kind, 0) + 1
        clouds = [len(o.cells) for o in self.obstacles if o.cells is not None]
        described = [f"{v} {k}" for k, v in sorted(kinds.items())]
        if clouds:
            described.append(f"{len(clouds)} point cloud{'s' * (len(clouds) > 1)} ({sum(clouds)} cells)")
        lines = [
            f"scene      {self.name}" + (f" - {self.description}" if self.description else ""),
            f"file       {self.path}" if self.path is not None else "file       (none)",
            f"dimension  {self.dimension} ({self.kind.dofs})",
            f"space      {self.space.describe()}",
            f"robot      {self.kind.describe()}",
            "obstacles  " + (", ".join(described) or "none") + f" ({self.triangles} mesh triangles)",
            f"start      {fmt(self.start)} {self._verdict(self.start)}",
            f"goal       {fmt(self.goal)} {self._verdict(self.goal)}"
            + (f" (tolerance {self.goal_tolerance:g})" if self.goal_tolerance else ""),
        ]
        lines[5:5] = self.kind.summary_lines()
        return "\n".join(lines)

    def _verdict(self, q: np.ndarray) -> str:
        why = self.why_invalid(q)
        return f"INVALID ({why})" if why else "valid"


def build_scene(
    name: str,
    description: str,
    path: Path | None,
    robot: Any,
    space: StateSpace,
    start: np.ndarray,
    goal: np.ndarray | PoseGoal,
    goal_tolerance: float,
    obstacles: list[Obstacle],
    velocity_limits: np.ndarray | None = None,
    acceleration_limits: np.ndarray | None = None,
    **checker_options: Any,
) -> Scene:
    """A scene with its robot kind's checker (``checker_options``: ``motion``, ``resolution``,
    ``contact_tolerance``; see :class:`~oirrt3d.collision.FCLChecker`). A ``goal`` given as a
    :class:`~oirrt3d.goals.PoseGoal` becomes the goal set of :meth:`Scene.with_pose_goal`
    (seed 0: a file loads the same goal set every time).
    """
    checker = kind_of(robot, space).checker(obstacles, **checker_options)
    pose = goal if isinstance(goal, PoseGoal) else None
    first = start if isinstance(goal, PoseGoal) else goal  # the pose's goal set replaces it below
    scene = Scene(name, description, path, robot, space, start, first, goal_tolerance, obstacles, checker,
                  velocity_limits, acceleration_limits)  # fmt: skip
    if pose is None:
        return scene
    try:
        return scene.with_pose_goal(pose, seed=0)
    except ValueError as exc:
        where = f"{path}: problem.goal" if path is not None else "goal"
        raise SceneError(f"{where}: {str(exc).removeprefix('goal: ')}") from None


__all__ = ["Scene", "SceneError", "build_scene", "fmt", "load_mesh"]
