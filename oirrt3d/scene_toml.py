"""The TOML scene file (format version 1; the reference is docs/scene-format.md).

The robot's tables are read by its kind (:func:`oirrt3d.kinds.read_robot`); this module reads the
rest: the name, the problem's goal tolerance and the obstacles. Every error names the file and
the field.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import trimesh

from oirrt3d.kinds import kind_of, read_robot, robot_label
from oirrt3d.obstacles import Obstacle, make_mesh, make_primitive
from oirrt3d.pointcloud import PointCloud, cloud_obstacle, read_points, self_filtered
from oirrt3d.rotations import rpy_matrix
from oirrt3d.scene import Scene, SceneError, build_scene, load_mesh
from oirrt3d.tables import PROBLEM_KEYS, TableReader, read_top

_GEOMETRY = ("mesh", "box", "sphere", "cylinder", "points")
_OBSTACLE = set(_GEOMETRY) | {"position", "rpy", "scale", "solid", "name", "resolution", "padding", "self_filter"}


def load_toml(path: Path, **checker_options: Any) -> Scene:
    """Load a TOML scene file (its checker built with ``checker_options``)."""
    top = read_top(path)
    name = top.string("name", path.stem)
    description = top.string("description", "")
    loaded = read_robot(path, top)
    tol = top.sub("problem", PROBLEM_KEYS).number("goal_tolerance", 0.0, minimum=0.0)
    kind = kind_of(loaded.robot, loaded.space)
    obstacles = _obstacles(path, top, lambda: kind.world_mesh(loaded.start))
    held = _attached(path, top)
    scene = build_scene(name, description, path, loaded.robot, loaded.space, loaded.start, loaded.goal, tol,
                        obstacles, loaded.velocity_limits, loaded.acceleration_limits, **checker_options)  # fmt: skip
    for i, (shapes, link, touch) in enumerate(held):
        try:
            scene.attach(shapes, link, touch_links=touch, name=shapes[0].name)
        except ValueError as exc:
            raise SceneError(f"{path}: attached[{i}]: {exc}") from None
    return scene


def _attached(path: Path, top: TableReader) -> list[tuple[list[Obstacle], str | None, list[str]]]:
    """The ``[[attached]]`` tables: each object's shapes in its link's frame, the link and the
    touch links.
    """
    tables = top.table.get("attached", [])
    if not isinstance(tables, list):
        raise top.error("attached", "expected an array of tables ([[attached]])")
    out = []
    for i, table in enumerate(tables):
        if not isinstance(table, dict):
            raise top.error(f"attached[{i}]", "expected a table")
        r = TableReader(path, table, f"attached[{i}]", _OBSTACLE | {"link", "touch_links"})
        link = r.string("link") if r.has("link") else None
        touch = table.get("touch_links", [])
        if not isinstance(touch, list) or not all(isinstance(t, str) for t in touch):
            raise r.error("touch_links", f"expected a list of link names, got {touch!r}")
        if r.has("points"):
            raise r.error("points", "a held object is a mesh or a primitive")
        shape = {k: v for k, v in table.items() if k not in ("link", "touch_links")}
        shape.setdefault("name", f"attached[{i}]")
        made = _obstacle(path, i, shape, lambda: trimesh.Trimesh(), prefix="attached")
        out.append((made, link, list(touch)))
    return out


def _obstacles(path: Path, top: TableReader, body: Callable[[], trimesh.Trimesh]) -> list[Obstacle]:
    """The ``[[obstacles]]`` (``body``: the robot at the start, for a point cloud's self filter)."""
    tables = top.table.get("obstacles", [])
    if not isinstance(tables, list):
        raise top.error("obstacles", "expected an array of tables ([[obstacles]])")
    obstacles: list[Obstacle] = []
    seen: dict[str, int] = {}
    for i, t in enumerate(tables):
        made = _obstacle(path, i, t, body)
        name = made[0].name
        if name in seen:
            raise SceneError(f"{path}: obstacles[{i}].name: {name!r} is already obstacles[{seen[name]}]'s")
        seen[name] = i
        obstacles += made
    return obstacles


def _obstacle(
    path: Path, index: int, table: dict, body: Callable[[], trimesh.Trimesh], prefix: str = "obstacles"
) -> list[Obstacle]:
    r = TableReader(path, table, f"{prefix}[{index}]", _OBSTACLE)
    kinds = [k for k in _GEOMETRY if r.has(k)]
    if len(kinds) != 1:
        raise SceneError(
            f"{path}: {prefix}[{index}]: expected exactly one of mesh, box, sphere, cylinder, points, "
            f"got {kinds or 'none'}"
        )
    kind = kinds[0]
    name = r.string("name", f"{prefix}[{index}]")
    if not name.strip():
        raise r.error("name", "expected a non-empty name")
    position = r.vector("position", 3, [0.0, 0.0, 0.0])
    rotation = rpy_matrix(r.vector("rpy", 3, [0.0, 0.0, 0.0]))
    if kind != "points":
        for key in ("resolution", "padding", "self_filter"):
            if r.has(key):
                raise r.error(key, "only used with points obstacles")
    if kind == "points":
        return _points(path, index, r, rotation, position, name, body)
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
        return [make_primitive(kind, size, rotation, position, f"{prefix}[{index}] ({kind})", name)]
    file = r.string("mesh")
    raw = r.table.get("scale", 1.0)
    scale = r.vector("scale", 3, positive=True) if isinstance(raw, list) else r.number("scale", 1.0, positive=True)
    mesh = load_mesh(path.parent / file, f"{prefix}[{index}].mesh", path)
    solid = r.boolean("solid", True)
    if solid and not mesh.is_watertight:
        raise r.error("mesh", f"{file} is not a closed (watertight) mesh; add solid = false to use it as a surface")
    return [make_mesh(mesh, rotation, position, scale, solid, f"{prefix}[{index}] ({file})", name)]


def _points(path: Path, index: int, r: TableReader, rotation: np.ndarray, position: np.ndarray, name: str,
            body: Callable[[], trimesh.Trimesh]) -> list[Obstacle]:  # fmt: skip
    """A point cloud's occupied cells, its file's points placed by ``position`` and ``rpy``."""
    for key in ("scale", "solid"):
        if r.has(key):
            raise r.error(key, "only used with mesh obstacles")
    file = r.string("points")
    if not r.has("resolution"):
        raise r.error("resolution", "a points obstacle needs resolution = the side of a cell (metres)")
    resolution = r.number("resolution", positive=True)
    padding = r.number("padding", 0.0, minimum=0.0)
    try:
        points = read_points(path.parent / file)
        cloud = PointCloud(points, resolution, r.boolean("self_filter", True), padding)
        pose = np.eye(4)
        pose[:3, :3], pose[:3, 3] = rotation, position
        if cloud.self_filter:
            cloud = self_filtered(cloud, pose, body())
        return [cloud_obstacle(cloud, pose, name, f"obstacles[{index}] ({file})")]
    except ValueError as exc:
        key, _, rest = str(exc).partition(": ")  # the cloud's messages name their argument first
        raise (
            r.error(key, rest) if key in ("points", "resolution", "padding") else r.error("points", str(exc))
        ) from None


def toml_scene_header(path: Path) -> tuple[str, str, str]:
    """``(name, robot, description)`` of a TOML scene, read without its meshes or robot file:
    the robot as its dofs (``"xyz"``, ``"se3"``, ...) or ``"urdf <file>"``.
    """
    top = read_top(path)
    robot = top.table.get("robot", {})
    return (
        top.string("name", path.stem),
        robot_label(robot if isinstance(robot, dict) else {}),
        top.string("description", ""),
    )


def toml_scene_name(path: Path) -> str:
    """A TOML scene's ``name`` (default: the file's stem), read without loading its meshes."""
    return read_top(path).string("name", path.stem)
