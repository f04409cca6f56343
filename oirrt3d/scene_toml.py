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

from oirrt3d.geometry import rpy_matrix, rpy_quaternion
from oirrt3d.obstacles import Obstacle, make_mesh, make_primitive
from oirrt3d.robot import DOFS, PLANAR_DOFS, SHAPES, TRANSLATION, WEIGHTS, Robot, dof_space
from oirrt3d.scene import Scene, SceneError, build_scene, fmt, load_mesh
from oirrt3d.space import StateSpace, normalise_quaternion, wrap_angle

_TOP = {"name", "description", "robot", "space", "problem", "obstacles"}
_ROBOT = {"shape", "radius", "mesh", "dofs", "z", "solid"}
_SPACE = {"lower", "upper", "weights"}
_PROBLEM = {"start", "goal", "goal_tolerance"}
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
    try:
        data = tomllib.loads(path.read_text(encoding="utf-8"))
    except tomllib.TOMLDecodeError as exc:
        raise SceneError(f"{path}: malformed TOML: {exc}") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise SceneError(f"{path}: cannot read: {exc}") from None
    return _Reader(path, data, "", _TOP)


def load_toml(path: Path, **checker_options: Any) -> Scene:
    """Load a TOML scene file (its checker built with ``checker_options``)."""
    top = _top(path)
    name = top.string("name", path.stem)
    description = top.string("description", "")

    rob = _Reader(path, top.required("robot"), "robot", _ROBOT)
    shape = rob.string("shape", choices=SHAPES)
    dofs = rob.string("dofs", choices=tuple(DOFS))
    z = rob.number("z", 0.0)
    if rob.has("z") and dofs not in PLANAR_DOFS:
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

    tables = top.table.get("obstacles", [])
    if not isinstance(tables, list):
        raise top.error("obstacles", "expected an array of tables ([[obstacles]])")
    obstacles = [_obstacle(path, i, t) for i, t in enumerate(tables)]

    return build_scene(name, description, path, robot, space, start, goal, tol, obstacles, **checker_options)


def _space_and_ends(path: Path, top: _Reader, robot: Robot) -> tuple[StateSpace, np.ndarray, np.ndarray]:
    """The ``[space]`` table and ``problem.start``/``goal`` for the robot's dofs (see
    docs/scene-format.md: yaw wraps and takes no bounds; se3 bounds only the position).
    """
    dofs, n = robot.dofs, robot.dimension
    nt = TRANSLATION[dofs]
    sp = _Reader(path, top.required("space"), "space", _SPACE)
    turns = dofs in ("xy-yaw", "xyz-yaw")
    lengths = (nt, n) if turns else (nt,) if dofs == "se3" else (n,)
    lower, upper = sp.vector("lower", lengths), sp.vector("upper", lengths)
    if len(lower) != len(upper):
        raise sp.error("upper", f"expected {len(lower)} numbers, as many as space.lower, got {len(upper)}")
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
    weights = sp.vector("weights", WEIGHTS[dofs], positive=True) if sp.has("weights") else None
    space = dof_space(dofs, lower, upper, weights)

    pr = _Reader(path, top.required("problem"), "problem", _PROBLEM)
    ends = []
    for key in ("start", "goal"):
        if dofs == "se3":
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


def toml_scene_name(path: Path) -> str:
    """A TOML scene's ``name`` (default: the file's stem), read without loading its meshes."""
    return _top(path).string("name", path.stem)
