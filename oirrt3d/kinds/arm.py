"""The URDF robot kind: a robot tree planned in one group's joints, on a fixed or planar base
(``shape = "urdf"``).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from oirrt3d.collision.arm import ArmChecker
from oirrt3d.goals import GoalStates, PoseGoal
from oirrt3d.kinds.base import Box, Handle, KindBase, Loaded, WorldChecker
from oirrt3d.obstacles import Attached, Obstacle
from oirrt3d.robots.arm import BASES, ArmRobot, Held, build_arm, holding
from oirrt3d.robots.ik import IKOptions, distinct_states, nearest_twins, solve_ik
from oirrt3d.robots.model import (
    COLLISION_MODES,
    Geometry,
    RobotFileError,
    load_urdf,
    triangle_counts,
    with_collision,
    with_joint_limits,
)
from oirrt3d.rotations import rpy_matrix
from oirrt3d.space import wrap_angle
from oirrt3d.tables import PROBLEM_KEYS, SPACE_KEYS, SceneError, TableReader, fmt, read_limits
from oirrt3d.trajectory_files import Layout

_LIMITS_FROM = {"urdf": "URDF limits", "continuous": "continuous: wraps", "scene": "the scene's joint_limits"}

ROBOT_KEYS = {"shape", "urdf", "srdf", "packages", "group", "fixed", "base", "joint_limits", "disable", "collision"}
HEAVY_TRIANGLES = 10_000
"""Collision triangles on one link above which ``check`` warns that planning will be slow."""
BASE_KEYS = {"position", "rpy", "moves"}


class ArmKind(KindBase):
    """An :class:`~oirrt3d.robots.arm.ArmRobot` in its joint space."""

    name = "urdf"
    model = ArmRobot
    table_keys = ROBOT_KEYS
    shapes = ("urdf",)
    dofs_values: tuple[str, ...] = ()
    robot: ArmRobot
    bounds_word = "joint limits"
    bodies_in_picture = True

    @classmethod
    def label(cls, table: dict) -> str:
        """``"urdf FILE"``."""
        return f"urdf {table.get('urdf', '?')}"

    @classmethod
    def read(cls, path: Path, top: TableReader) -> Loaded:
        """The robot table, the optional ``[space]`` (a planar base's bounds, weights), the
        problem's start and goal (joint vectors or SRDF group states) and ``[limits]`` (the
        velocity defaults to the URDF's).
        """
        arm = _read_arm(path, top)
        start = _arm_state(top, arm, "start")
        value = top.sub("problem", PROBLEM_KEYS).required("goal")
        goal = _pose_goal(top, arm) if isinstance(value, dict) and "position" in value else _arm_state(top, arm, "goal")
        velocity, acceleration = read_limits(top, arm.space, arm.velocity_limits, rigid=False)
        return Loaded(arm, arm.space, start, goal, velocity, acceleration)

    @property
    def dofs(self) -> str:
        """``"joints"``, or ``"planar+joints"`` on a planar base."""
        return self.robot.dofs

    @property
    def coordinate_names(self) -> tuple[str, ...]:
        """The base's ``x, y, yaw`` if any, then the joints."""
        return self.robot.coordinate_names

    @property
    def tangent_names(self) -> tuple[str, ...]:
        """The same as :attr:`coordinate_names`."""
        return self.robot.coordinate_names

    def summary_lines(self) -> list[str]:
        """Each coordinate in state order with its limits and where they come from, the links,
        the self-collision rules and whatever of the SRDF was left out.
        """
        arm, lo, hi = self.robot, self.space.lower, self.space.upper
        lines = []
        first = arm.dimension - len(arm.joint_names)
        for i, name in enumerate(arm.coordinate_names):
            if i < first:
                source = "the scene's [space]" if i < 2 else "wraps"
            else:
                source = _LIMITS_FROM[arm.model.joint(name).limits_from]
            lines.append(f"coordinate {name:<24} [{lo[i]:.4g}, {hi[i]:.4g}]  {source}")
        lines.append(f"links      {', '.join(arm.link_names)}")
        counts = triangle_counts(arm.model)
        meshes = [f"{name} {counts[name]}" for name in arm.link_names if counts.get(name)]
        if meshes:
            lines.append(f"triangles  {', '.join(meshes)} (collision meshes)")
        heavy = [name for name in arm.link_names if counts.get(name, 0) > HEAVY_TRIANGLES]
        if heavy:
            lines.append(
                f"warning    {', '.join(heavy)}: over {HEAVY_TRIANGLES} collision triangles each, so checks are slow;"
                ' [robot] collision = "convex" checks convex hulls instead'
            )
        left_out = f"left out: {arm.self_pairs_from}; rigidly joined links"
        lines.append(f"self pairs {len(arm.self_pairs)} shape pairs tested ({left_out})")
        lines += [f"warning    {w}" for w in arm.model.semantics.warnings]
        return lines

    def layout(self, states: np.ndarray) -> Layout:
        """The joint values only; continuous joints and a planar base's yaw written unwrapped."""
        wraps = tuple(i for i, name in enumerate(self.coordinate_names) if _wraps(self.robot, i, name))
        return Layout(self.coordinate_names, self.tangent_names, wraps=wraps)

    def checker(self, obstacles: list[Obstacle], **options: Any) -> WorldChecker:
        """:class:`~oirrt3d.collision.arm.ArmChecker` (``advancement`` among the options)."""
        return ArmChecker(self.robot, obstacles, **options)

    def frame_box(self, start: np.ndarray, goal: np.ndarray, obstacles: list[Obstacle]) -> Box:
        """The obstacles and the robot at the start and the goal."""
        boxes = [self.robot.world_mesh(q).bounds for q in (start, goal)] + [o.bounds for o in obstacles]
        stacked = np.vstack(boxes)
        return stacked.min(axis=0), stacked.max(axis=0)

    def bounds_box(self) -> None:
        """None: a joint space has no box in the world."""
        return None

    def handle(self) -> Handle:
        """A slider per coordinate."""
        return Handle("sliders")

    def handle_pose(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The tool link's pose."""
        T = self.robot.link_pose_array(q)[self.robot.tool_link]
        return T[:3, :3], T[:3, 3]

    def with_pose(self, q: np.ndarray, position: np.ndarray, R: np.ndarray) -> np.ndarray:
        """``q`` itself: an arm's ends move by their sliders, not by a pose."""
        return np.array(q, dtype=float)

    def _goal_link(self, goal: PoseGoal) -> int:
        return self.robot.link_names.index(self.link_name(goal.link))

    def link_name(self, link: str | None) -> str:
        """``link``, or the tool link for None; ValueError for a link the robot has not."""
        names = self.robot.link_names
        if link is None:
            return names[self.robot.tool_link]
        if link not in names:
            raise ValueError(f"link: {link!r} is not a link of the robot (links: {', '.join(names)})")
        return link

    def holding(self, attached: Sequence[Attached]) -> ArmRobot:
        """The arm holding ``attached``: each object a link of its own on its link
        (:func:`~oirrt3d.robots.arm.holding`), its shapes as the link's collision shapes.
        """
        held = [Held(a.name, a.link, tuple(_geometry(o) for o in a.shapes), tuple(a.touch_links)) for a in attached]
        try:
            return holding(self.robot, held)
        except RobotFileError as exc:
            raise ValueError(f"attach: {exc}") from None

    def link_pose(self, q: np.ndarray, link: str) -> np.ndarray:
        """Forward kinematics of one link."""
        return self.robot.link_pose_array(q)[self.robot.link_names.index(link)]

    def solve_near(self, goal: PoseGoal, q: np.ndarray) -> np.ndarray | None:
        """One damped least squares descent from ``q`` (no random start is drawn)."""
        options = IKOptions(position_tolerance=goal.position_tolerance, angle_tolerance=goal.angle_tolerance,
                            attempts=1)  # fmt: skip
        # the one attempt starts at q: the generator is never drawn from
        found = solve_ik(self.robot, self.link_name(goal.link), goal.matrix, np.random.default_rng(0), options, seed=q)
        return found.states[0] if len(found) else None

    def goal_states(
        self,
        goal: PoseGoal,
        is_valid: Callable[[np.ndarray], bool],
        rng: np.random.Generator,
        near: np.ndarray,
        attempts: int = 32,
    ) -> GoalStates:
        """The inverse kinematics solutions (:func:`~oirrt3d.robots.ik.solve_ik`, the first
        attempt from ``near``), distinct and collision-free, nearest ``near`` first.
        """
        link = self.robot.link_names[self._goal_link(goal)]
        options = IKOptions(goal.position_tolerance, goal.angle_tolerance, attempts=attempts)
        found = solve_ik(self.robot, link, goal.matrix, rng, options, seed=near, is_valid=is_valid)
        # a solution's twins a whole turn away in a joint reach the same pose: keep the nearest
        states = nearest_twins(self.robot, found.states, near)
        kept = distinct_states(self.space, states, options.separation)
        order = np.array(kept, dtype=int)[np.argsort(self.space.distances(near, states[kept]), kind="stable")]
        return GoalStates(
            states[order], found.position_errors[order], found.angle_errors[order], found.why_none(), link
        )

    def pose_error(self, goal: PoseGoal, q: np.ndarray) -> tuple[float, float]:
        """The goal link's errors at ``q``."""
        return goal.errors(self.robot.link_pose_array(q)[self._goal_link(goal)])


def _read_arm(path: Path, top: TableReader) -> ArmRobot:
    rob = top.sub("robot", ROBOT_KEYS)
    try:
        packages = {k: path.parent / v for k, v in _string_table(rob, "packages").items()}
        srdf = path.parent / rob.string("srdf") if rob.has("srdf") else None
        model = load_urdf(path.parent / rob.string("urdf"), packages, srdf)
    except RobotFileError as exc:
        raise SceneError(f"{path}: robot: {exc}") from None
    limits = rob.table.get("joint_limits", {})
    if not isinstance(limits, dict):
        raise rob.error("joint_limits", f"expected a table of joint = [lower, upper], got {limits!r}")
    try:
        model = with_joint_limits(model, limits, "joint_limits")
    except RobotFileError as exc:
        raise SceneError(f"{path}: robot.{exc}") from None
    model = with_collision(model, rob.string("collision", "mesh", choices=COLLISION_MODES))
    disable = rob.table.get("disable", [])
    if not isinstance(disable, list):
        raise rob.error("disable", f'expected a list of link pairs, [["a", "b"], ...], got {disable!r}')
    group = rob.table.get("group")
    if group is not None and not (
        isinstance(group, str) or (isinstance(group, list) and all(isinstance(g, str) for g in group))
    ):
        raise rob.error("group", f"expected an SRDF group name or a list of joint names, got {group!r}")
    fixed = rob.table.get("fixed", {})
    if not isinstance(fixed, dict) or not all(
        isinstance(v, (int, float)) and not isinstance(v, bool) for v in fixed.values()
    ):
        raise rob.error("fixed", f"expected a table of joint = number, got {fixed!r}")
    base = rob.sub("base", BASE_KEYS, required=False)
    pose = np.eye(4)
    pose[:3, :3] = rpy_matrix(base.vector("rpy", 3, [0.0, 0.0, 0.0]))
    pose[:3, 3] = base.vector("position", 3, [0.0, 0.0, 0.0])
    moves = base.string("moves", "fixed", choices=BASES)
    bounds: tuple[list[float], list[float]] | None = None
    sp = top.sub("space", SPACE_KEYS, required=False)
    if moves == "planar":
        bounds = (sp.vector("lower", 2).tolist(), sp.vector("upper", 2).tolist())
        if np.any(np.array(bounds[0]) >= np.array(bounds[1])):
            raise sp.error("upper", "expected upper > lower for the base's x and y")
    elif sp.has("lower") or sp.has("upper"):
        raise sp.error("lower", "a fixed-base robot's bounds are its joint limits (give space.weights only)")
    try:
        arm = build_arm(model, group, fixed, pose, moves, bounds, disable=disable)
        if sp.has("weights"):
            weights = sp.vector("weights", arm.dimension, positive=True).tolist()
            arm = build_arm(model, group, fixed, pose, moves, bounds, weights, disable)
    except RobotFileError as exc:
        raise SceneError(f"{path}: robot: {exc}") from None
    return arm


def _arm_state(top: TableReader, arm: ArmRobot, key: str) -> np.ndarray:
    """``problem.start`` or ``problem.goal`` of a URDF robot: numbers in state order, a table of
    joint = value (the joints it leaves out from the SRDF's ``default`` state), or an SRDF group
    state. Continuous joints (and a planar base's yaw) are wrapped into ``[-pi, pi)``.
    """
    pr = top.sub("problem", PROBLEM_KEYS)
    space, value = arm.space, pr.required(key)
    sem = arm.model.semantics
    if isinstance(value, str):
        if value in sem.bad_states:
            raise pr.error(key, f"group_state {value!r} cannot be used: {sem.bad_states[value]}")
        if value not in sem.group_states:
            raise pr.error(
                key, f"{value!r} is not an SRDF group_state (there are: {', '.join(sem.group_states) or 'none'})"
            )
        if arm.base == "planar":
            raise pr.error(key, "a planar base needs x, y, yaw: give the state as numbers")
        given = sem.group_states[value]
        missing = [j for j in arm.joint_names if j not in given]
        if missing:
            raise pr.error(key, f"group_state {value!r} has no value for {', '.join(missing)}")
        q = np.array([given[j] for j in arm.joint_names])
    elif isinstance(value, dict):
        q = _named_state(pr, key, arm, value)
    else:
        if not isinstance(value, list) or len(value) != space.dimension:
            count = f"{len(value)} numbers" if isinstance(value, list) else repr(value)
            raise pr.error(key, f"expected {space.dimension} numbers in the order {', '.join(arm.coordinate_names)}"
                                f" (or a table of joint = value), got {count}")  # fmt: skip
        q = pr.vector(key, space.dimension)
    wraps = [i for i, name in enumerate(arm.coordinate_names) if _wraps(arm, i, name)]
    q[wraps] = wrap_angle(q[wraps])
    if not space.contains(q):
        names = arm.coordinate_names
        out = [f"{names[i]} = {q[i]:.4g} not in [{space.lower[i]:.4g}, {space.upper[i]:.4g}]"
               for i in np.flatnonzero((q < space.lower) | (q > space.upper))]  # fmt: skip
        raise pr.error(key, f"{fmt(q)} is outside the joint limits: {'; '.join(out)}")
    return q


_POSE_KEYS = {"link", "position", "orientation", "rpy", "tolerance"}


def _pose_goal(top: TableReader, arm: ArmRobot) -> PoseGoal:
    """``problem.goal`` as a pose: ``{ link, position, orientation (x y z w) or rpy, tolerance =
    { position, angle } }``; the link defaults to the tool link.
    """
    pr = top.sub("problem", PROBLEM_KEYS).sub("goal", _POSE_KEYS)
    link = pr.string("link", arm.link_names[arm.tool_link])
    if link not in arm.link_names:
        raise pr.error("link", f"{link!r} is not a link of the robot (links: {', '.join(arm.link_names)})")
    if pr.has("orientation") and pr.has("rpy"):
        raise pr.error("rpy", "give orientation (a quaternion x y z w) or rpy, not both")
    tol = pr.sub("tolerance", {"position", "angle"}, required=False)
    tolerances = {
        "position_tolerance": tol.number("position", 1e-3, minimum=0.0),
        "angle_tolerance": tol.number("angle", 1e-2, minimum=0.0),
    }
    for key, value in tolerances.items():
        if not value > 0:
            raise tol.error(key.split("_")[0], f"expected a number > 0, got {value!r}")
    position = pr.vector("position", 3)
    if pr.has("rpy"):
        return PoseGoal.from_rpy(link, position, pr.vector("rpy", 3), **tolerances)
    quat = pr.vector("orientation", 4, [0.0, 0.0, 0.0, 1.0])
    if abs(float(np.linalg.norm(quat)) - 1.0) > 1e-3:
        length = float(np.linalg.norm(quat))
        raise pr.error("orientation", f"expected a unit quaternion x y z w, got {fmt(quat)} (length {length:.4g})")
    return PoseGoal(link, position, quat, **tolerances)


def _wraps(arm: ArmRobot, i: int, name: str) -> bool:
    """Does state coordinate ``i`` wrap: a planar base's yaw or a continuous joint?"""
    first = arm.dimension - len(arm.joint_names)
    if i < first:
        return i == 2
    return arm.model.joint(name).kind == "continuous"


def _named_state(pr: TableReader, key: str, arm: ArmRobot, value: dict) -> np.ndarray:
    """A state given as joint = value: the joints left out come from the SRDF's default state."""
    if arm.base == "planar":
        raise pr.error(key, "a planar base needs x, y, yaw: give the state as numbers")
    unknown = [j for j in value if j not in arm.joint_names]
    if unknown:
        raise pr.error(key, f"joint {unknown[0]!r} is not in the planning group ({', '.join(arm.joint_names)})")
    bad = [j for j, v in value.items() if isinstance(v, bool) or not isinstance(v, (int, float))]
    if bad:
        raise pr.error(key, f"{bad[0]}: expected a number, got {value[bad[0]]!r}")
    default = arm.model.semantics.group_states.get("default", {})
    missing = [j for j in arm.joint_names if j not in value and j not in default]
    if missing:
        where = "the SRDF's default state has none" if default else "there is no SRDF default state"
        raise pr.error(key, f"no value for {', '.join(missing)} ({where})")
    return np.array([float(value.get(j, default.get(j, 0.0))) for j in arm.joint_names])


def _string_table(r: TableReader, key: str) -> dict[str, str]:
    value = r.table.get(key, {})
    if not isinstance(value, dict) or not all(isinstance(v, str) for v in value.values()):
        raise r.error(key, f'expected a table of NAME = "folder", got {value!r}')
    return value


def _geometry(o: Obstacle) -> Geometry:
    """A shape placed in a link's frame as a collision shape of that link."""
    if o.kind == "mesh":
        local = o.local if o.local is not None else o.mesh
        return Geometry("mesh", np.zeros(0), o.pose, local)
    origin = np.eye(4)
    origin[:3, :3], origin[:3, 3] = o.rotation, o.position
    shape = o.mesh.copy()
    shape.apply_transform(np.linalg.inv(origin))  # the tessellation in the shape's own frame
    return Geometry(o.kind, np.asarray(o.size, dtype=float), origin, shape)
