"""The TOML scene file (format version 1; the reference is docs/scene-format.md).

Unknown keys are errors, not warnings: a misspelt ``postion`` that silently put an obstacle at
the origin would be worse. Every error names the file and the field.
"""

from __future__ import annotations

import math
import tomllib
from pathlib import Path
from typing import Any

import numpy as np

from oirrt3d.files import InputTooLarge, note_read, read_text_limited
from oirrt3d.geometry import rpy_matrix, rpy_quaternion
from oirrt3d.obstacles import Obstacle, make_mesh, make_primitive
from oirrt3d.robot import DOF_KINDS, SHAPES, Robot
from oirrt3d.robots.arm import BASES, ArmRobot, build_arm
from oirrt3d.robots.model import RobotFileError, load_urdf
from oirrt3d.scene import Scene, SceneError, build_scene, fmt, load_mesh
from oirrt3d.space import MAX_BOUND, StateSpace, normalise_quaternion, wrap_angle
from oirrt3d.trajectory import limit_vector, norm_limits

_TOP = {"name", "description", "robot", "space", "problem", "obstacles", "limits"}
_ROBOT = {"shape", "radius", "mesh", "dofs", "z", "solid"}
_URDF_ROBOT = {"shape", "urdf", "srdf", "packages", "group", "fixed", "base"}
_BASE = {"position", "rpy", "moves"}
_SPACE = {"lower", "upper", "weights"}
_PROBLEM = {"start", "goal", "goal_tolerance"}
_RIGID_LIMITS = ("linear_velocity", "linear_acceleration", "angular_velocity", "angular_acceleration")
_LIMITS = {"velocity", "acceleration", *_RIGID_LIMITS}
_GEOMETRY = ("mesh", "box", "sphere", "cylinder")
_OBSTACLE = set(_GEOMETRY) | {"position", "rpy", "scale", "solid"}


class _Reader:
    """Typed access to one TOML table, with errors that name the file and the field."""

    def __init__(self, path: Path, table: dict, prefix: str, allowed: set[str]) -> None:
        if not isinstance(table, dict):
            raise SceneError(f"{path}: {prefix}: expected a table")
        self.path, self.table, self.prefix = path, table, prefix
        unknown = sorted(set(table) - allowed)
        if unknown:
            raise self.error(unknown[0], f"unknown key (expected one of {', '.join(sorted(allowed))})")

    def error(self, key: str, message: str) -> SceneError:
        field = f"{self.prefix}.{key}" if self.prefix else key
        return SceneError(f"{self.path}: {field}: {message}")

    def has(self, key: str) -> bool:
        return key in self.table

    def required(self, key: str):
        if key not in self.table:
            raise self.error(key, "missing required key")
        return self.table[key]

    def string(self, key: str, default: str | None = None, choices=None) -> str:
        value = self.table.get(key, default) if default is not None else self.required(key)
        if not isinstance(value, str):
            raise self.error(key, f"expected a string, got {value!r}")
        if choices is not None and value not in choices:
            raise self.error(key, f"expected one of {', '.join(map(repr, choices))}, got {value!r}")
        return value

    def number(
        self, key: str, default: float | None = None, positive: bool = False, minimum: float | None = None
    ) -> float:
        value = self.table.get(key, default) if default is not None else self.required(key)
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
            raise self.error(key, f"expected a finite number, got {value!r}")
        if positive and value <= 0:
            raise self.error(key, f"expected a positive number, got {value!r}")
        if minimum is not None and value < minimum:
            raise self.error(key, f"expected a number >= {minimum}, got {value!r}")
        return float(value)

    def vector(self, key: str, n: int | tuple[int, ...], default=None, positive: bool = False) -> np.ndarray:
        """A list of ``n`` numbers (``n`` a tuple: of any of those lengths)."""
        value = self.table.get(key, default) if default is not None else self.required(key)
        lengths = n if isinstance(n, tuple) else (n,)
        count = " or ".join(map(str, lengths))
        if not isinstance(value, list) or len(value) not in lengths:
            raise self.error(key, f"expected a list of {count} numbers, got {value!r}")
        for v in value:
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
                raise self.error(key, f"expected {count} finite numbers, got {value!r}")
        arr = np.array(value, dtype=float)
        if positive and np.any(arr <= 0):
            raise self.error(key, f"expected {count} positive numbers, got {value!r}")
        return arr

    def boolean(self, key: str, default: bool) -> bool:
        value = self.table.get(key, default)
        if not isinstance(value, bool):
            raise self.error(key, f"expected true or false, got {value!r}")
        return value


def _top(path: Path) -> _Reader:
    """The file's top-level table (malformed or unreadable files raise SceneError)."""
    note_read(path)
    try:
        data = tomllib.loads(read_text_limited(path))
    except tomllib.TOMLDecodeError as exc:
        raise SceneError(f"{path}: malformed TOML: {exc}") from None
    except RecursionError:
        raise SceneError(f"{path}: malformed TOML: arrays or tables nested too deeply to read") from None
    except InputTooLarge as exc:
        raise SceneError(str(exc)) from None
    except (OSError, UnicodeDecodeError) as exc:
        raise SceneError(f"{path}: cannot read: {exc}") from None
    return _Reader(path, data, "", _TOP)


def load_toml(path: Path, **checker_options: Any) -> Scene:
    """Load a TOML scene file (its checker built with ``checker_options``)."""
    top = _top(path)
    name = top.string("name", path.stem)
    description = top.string("description", "")

    table = top.required("robot")
    if isinstance(table, dict) and table.get("shape") == "urdf":
        arm, space, start, goal = _urdf_robot(path, top)
        pr = _Reader(path, top.required("problem"), "problem", _PROBLEM)
        tol = pr.number("goal_tolerance", 0.0, minimum=0.0)
        velocity, acceleration = _limits(path, top, space, arm.velocity_limits, rigid=False)
        return build_scene(name, description, path, arm, space, start, goal, tol, _obstacles(path, top),
                           velocity, acceleration, **checker_options)  # fmt: skip
    rob = _Reader(path, table, "robot", _ROBOT)
    shape = rob.string("shape", choices=(*SHAPES, "urdf"))
    dofs = rob.string("dofs", choices=tuple(DOF_KINDS))
    z = rob.number("z", 0.0)
    if rob.has("z") and not DOF_KINDS[dofs].planar:
        raise rob.error("z", "only used with dofs 'xy' or 'xy-yaw'")
    for key, needs in (("radius", "sphere"), ("mesh", "mesh"), ("solid", "mesh")):
        if rob.has(key) and shape != needs:
            raise rob.error(key, f"only used with shape = {needs!r}")
    if shape == "sphere":
        robot = Robot("sphere", dofs, rob.number("radius", positive=True), z=z)
    elif shape == "point":
        robot = Robot("point", dofs, 0.0, z=z)
    else:
        mesh = load_mesh(path.parent / rob.string("mesh"), "robot.mesh", path)
        # A closed robot mesh is solid; an open one is a surface unless declared solid.
        solid = rob.boolean("solid", bool(mesh.is_watertight))
        if solid and not mesh.is_watertight:
            raise rob.error("solid", "the robot mesh is not closed (watertight), so it cannot be solid")
        radius = float(np.max(np.linalg.norm(mesh.vertices, axis=1)))
        robot = Robot("mesh", dofs, radius, mesh, z, solid)
    space, start, goal = _space_and_ends(path, top, robot)
    pr = _Reader(path, top.required("problem"), "problem", _PROBLEM)
    tol = pr.number("goal_tolerance", 0.0, minimum=0.0)

    obstacles = _obstacles(path, top)
    velocity, acceleration = _limits(path, top, space, None, rigid=True)
    return build_scene(name, description, path, robot, space, start, goal, tol, obstacles, velocity, acceleration,
                       **checker_options)  # fmt: skip


def _limits(
    path: Path, top: _Reader, space: StateSpace, urdf_velocity: np.ndarray | None, rigid: bool
) -> tuple[np.ndarray | None, np.ndarray | None]:
    """The ``[limits]`` table: per-coordinate ``velocity``/``acceleration`` (a number or d), or
    for a rigid body speed limits ``linear_*``/``angular_*``; an arm's velocity defaults to its URDF's.
    """
    lim = _Reader(path, top.table.get("limits", {}), "limits", _LIMITS)
    d = space.tangent_dimension
    norms = [k for k in _RIGID_LIMITS if lim.has(k)]
    if norms and not rigid:
        raise lim.error(norms[0], "only for rigid bodies (an arm's limits are per joint: velocity, acceleration)")
    out: list[np.ndarray | None] = []
    for quantity in ("velocity", "acceleration"):
        keys = [k for k in norms if k.endswith(quantity)]
        if keys and lim.has(quantity):
            raise lim.error(quantity, f"give either {quantity} (per coordinate) or {', '.join(keys)}, not both")
        if lim.has(quantity):
            try:
                out.append(limit_vector(lim.table[quantity], d, quantity))
            except ValueError as exc:
                raise lim.error(quantity, str(exc).split(": ", 1)[1]) from None
        elif keys:  # a group without a limit stays inf: the CLI must give one
            linear, angular = (lim.number(f"{g}_{quantity}", positive=True) if lim.has(f"{g}_{quantity}") else None
                               for g in ("linear", "angular"))  # fmt: skip
            out.append(norm_limits(space, linear, angular, quantity))
        else:
            out.append(urdf_velocity if quantity == "velocity" else None)
    return out[0], out[1]


def _obstacles(path: Path, top: _Reader) -> list[Obstacle]:
    tables = top.table.get("obstacles", [])
    if not isinstance(tables, list):
        raise top.error("obstacles", "expected an array of tables ([[obstacles]])")
    return [_obstacle(path, i, t) for i, t in enumerate(tables)]


def _urdf_robot(path: Path, top: _Reader) -> tuple[ArmRobot, StateSpace, np.ndarray, np.ndarray]:
    """A ``shape = "urdf"`` robot table, the optional ``[space]`` (a planar base's bounds,
    weights) and the problem's start and goal (joint vectors or SRDF group states).
    """
    rob = _Reader(path, top.required("robot"), "robot", _URDF_ROBOT)
    try:
        packages = {k: path.parent / v for k, v in _string_table(rob, "packages").items()}
        srdf = path.parent / rob.string("srdf") if rob.has("srdf") else None
        model = load_urdf(path.parent / rob.string("urdf"), packages, srdf)
    except RobotFileError as exc:
        raise SceneError(f"{path}: robot: {exc}") from None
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
    base = _Reader(path, rob.table.get("base", {}), "robot.base", _BASE)
    pose = np.eye(4)
    pose[:3, :3] = rpy_matrix(base.vector("rpy", 3, [0.0, 0.0, 0.0]))
    pose[:3, 3] = base.vector("position", 3, [0.0, 0.0, 0.0])
    moves = base.string("moves", "fixed", choices=BASES)
    bounds: tuple[list[float], list[float]] | None = None
    sp = _Reader(path, top.table.get("space", {}), "space", _SPACE)
    if moves == "planar":
        bounds = (sp.vector("lower", 2).tolist(), sp.vector("upper", 2).tolist())
        if np.any(np.array(bounds[0]) >= np.array(bounds[1])):
            raise sp.error("upper", "expected upper > lower for the base's x and y")
    elif sp.has("lower") or sp.has("upper"):
        raise sp.error("lower", "a fixed-base robot's bounds are its joint limits (give space.weights only)")
    try:
        arm = build_arm(model, group, fixed, pose, moves, bounds)
        if sp.has("weights"):
            weights = sp.vector("weights", arm.dimension, positive=True).tolist()
            arm = build_arm(model, group, fixed, pose, moves, bounds, weights)
    except RobotFileError as exc:
        raise SceneError(f"{path}: robot: {exc}") from None
    space = arm.space
    start, goal = (_arm_state(path, top, arm, key) for key in ("start", "goal"))
    return arm, space, start, goal


def _arm_state(path: Path, top: _Reader, arm: ArmRobot, key: str) -> np.ndarray:
    """``problem.start`` or ``problem.goal`` of a URDF robot: numbers, or an SRDF group state."""
    pr = _Reader(path, top.required("problem"), "problem", _PROBLEM)
    space, value = arm.space, pr.required(key)
    if isinstance(value, str):
        states = arm.model.semantics.group_states
        if value not in states:
            raise pr.error(key, f"{value!r} is not an SRDF group_state (there are: {', '.join(states) or 'none'})")
        if arm.base == "planar":
            raise pr.error(key, "a planar base needs x, y, yaw: give the state as numbers")
        missing = [j for j in arm.joint_names if j not in states[value]]
        if missing:
            raise pr.error(key, f"group_state {value!r} has no value for {', '.join(missing)}")
        q = np.array([states[value][j] for j in arm.joint_names])
    else:
        q = pr.vector(key, space.dimension)
    if arm.base == "planar":
        q[2] = wrap_angle(float(q[2]))
    if not space.contains(q):
        names = arm.coordinate_names
        out = [f"{names[i]} = {q[i]:.4g} not in [{space.lower[i]:.4g}, {space.upper[i]:.4g}]"
               for i in np.flatnonzero((q < space.lower) | (q > space.upper))]  # fmt: skip
        raise pr.error(key, f"{fmt(q)} is outside the joint limits: {'; '.join(out)}")
    return q


def _string_table(r: _Reader, key: str) -> dict[str, str]:
    value = r.table.get(key, {})
    if not isinstance(value, dict) or not all(isinstance(v, str) for v in value.values()):
        raise r.error(key, f'expected a table of NAME = "folder", got {value!r}')
    return value


def _space_and_ends(path: Path, top: _Reader, robot: Robot) -> tuple[StateSpace, np.ndarray, np.ndarray]:
    """The ``[space]`` table and ``problem.start``/``goal`` for the robot's dofs (see
    docs/scene-format.md: yaw wraps and takes no bounds; se3 bounds only the position).
    """
    kind, n = robot.kind, robot.dimension
    nt = kind.translation
    sp = _Reader(path, top.required("space"), "space", _SPACE)
    turns, se3 = kind.turning == "yaw", kind.name == "se3"
    lengths = (nt, n) if turns else (nt,) if se3 else (n,)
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

    pr = _Reader(path, top.required("problem"), "problem", _PROBLEM)
    ends = []
    for key in ("start", "goal"):
        if se3:
            q = pr.vector(key, (7, 6))
            if len(q) == 6:  # x, y, z, roll, pitch, yaw
                w, x, y, z = rpy_quaternion(*q[3:].tolist())
                q = np.concatenate([q[:3], [x, y, z, w]])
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


def _obstacle(path: Path, index: int, table: dict) -> Obstacle:
    r = _Reader(path, table, f"obstacles[{index}]", _OBSTACLE)
    kinds = [k for k in _GEOMETRY if r.has(k)]
    if len(kinds) != 1:
        raise SceneError(
            f"{path}: obstacles[{index}]: expected exactly one of mesh, box, sphere, cylinder, got {kinds or 'none'}"
        )
    kind = kinds[0]
    position = r.vector("position", 3, [0.0, 0.0, 0.0])
    rotation = rpy_matrix(r.vector("rpy", 3, [0.0, 0.0, 0.0]))
    if kind != "mesh":
        for key in ("scale", "solid"):
            if r.has(key):
                raise r.error(key, "only used with mesh obstacles")
        if kind == "box":
            size = r.vector("box", 3, positive=True)
        elif kind == "sphere":
            size = np.array([r.number("sphere", positive=True)])
        else:
            size = r.vector("cylinder", 2, positive=True)
        return make_primitive(kind, size, rotation, position, f"obstacles[{index}] ({kind})")
    file = r.string("mesh")
    raw = r.table.get("scale", 1.0)
    scale = r.vector("scale", 3, positive=True) if isinstance(raw, list) else r.number("scale", 1.0, positive=True)
    mesh = load_mesh(path.parent / file, f"obstacles[{index}].mesh", path)
    solid = r.boolean("solid", True)
    if solid and not mesh.is_watertight:
        raise r.error("mesh", f"{file} is not a closed (watertight) mesh; add solid = false to use it as a surface")
    return make_mesh(mesh, rotation, position, scale, solid, f"obstacles[{index}] ({file})")


def toml_scene_header(path: Path) -> tuple[str, str, str]:
    """``(name, robot, description)`` of a TOML scene, read without its meshes or robot file:
    the robot as its dofs (``"xyz"``, ``"se3"``, ...) or ``"urdf <file>"``.
    """
    top = _top(path)
    robot = top.table.get("robot", {})
    robot = robot if isinstance(robot, dict) else {}
    kind = f"urdf {robot.get('urdf', '?')}" if robot.get("shape") == "urdf" else str(robot.get("dofs", "?"))
    return top.string("name", path.stem), kind, top.string("description", "")


def toml_scene_name(path: Path) -> str:
    """A TOML scene's ``name`` (default: the file's stem), read without loading its meshes."""
    return _top(path).string("name", path.stem)
