"""OMPL.app rigid-body problems (``.cfg`` + COLLADA meshes) as ``se3`` scenes, and OMPL.app's
``.path`` files read and written.

Conventions (checked against the cfg volumes and OMPL.app's sample ``.path`` files):

* The meshes declare Z-up and OMPL.app loads them Y-up, so a vertex that trimesh reads at
  ``(x, y, z)`` is at ``(x, z, -y)`` in OMPL.app's frame.
* The robot is re-centred on the mean of its vertices; poses are poses of that centred robot.
* Rotations in the cfg are axis-angle; in ``.path`` files quaternions ``x y z qx qy qz qw``, our
  ``se3`` state's own order.
* The meshes are triangle soups, so they are surfaces (``solid = false``), not solids.

Rotation weight: a radian of rotation is weighted by the robot's radius (the largest distance of a
vertex from its centre), so it costs as much as the largest displacement it can cause.
"""

from __future__ import annotations

import configparser
from pathlib import Path
from typing import Any

import numpy as np
import trimesh

from oirrt3d.files import note_read, write_atomic
from oirrt3d.obstacles import make_mesh
from oirrt3d.robot import Robot
from oirrt3d.rotations import rotation_vector_quaternion
from oirrt3d.scene import Scene, SceneError, build_scene, load_mesh
from oirrt3d.space import normalise_quaternion, se3_space

# OMPL.app's own descriptions of the problems shipped in scenes/omplapp.
DESCRIPTIONS = {
    "Abstract": "OMPL.app: abstract world with several homotopy classes, for optimising planners",
    "Apartment": "OMPL.app: piano mover's problem in a detailed apartment (37k triangles)",
    "Easy": "OMPL.app: Twistycool with a widened passage",
    "Home": "OMPL.app: home with several homotopy classes, for optimising planners",
    "Twistycool": "OMPL.app: the standard narrow-passage problem",
    "alpha-1.5": "OMPL.app: the alpha puzzle with the passage widened 50 %",
    "bugtrap": "OMPL.app: take a rod out of a trap through a narrow opening",
    "cubicles": "OMPL.app: an office of cubicles",
    "cubicles_opt": "OMPL.app: cubicles, set up for optimising planners",
}

_Y_UP = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, 1.0], [0.0, -1.0, 0.0]])
"""Maps trimesh's (x, y, z) to OMPL.app's (x, z, -y)."""


def _to_ompl_frame(mesh: trimesh.Trimesh) -> trimesh.Trimesh:
    T = np.eye(4)
    T[:3, :3] = _Y_UP
    mesh = mesh.copy()
    mesh.apply_transform(T)
    return mesh


def _problem_section(path: Path) -> configparser.SectionProxy:
    parser = configparser.ConfigParser(strict=False, interpolation=None)
    try:
        with open(path, encoding="utf-8") as f:
            parser.read_file(f)
        note_read(path)
    except (OSError, UnicodeDecodeError, configparser.Error) as exc:
        raise SceneError(f"{path}: cannot read OMPL.app cfg: {exc}") from None
    if not parser.has_section("problem"):
        raise SceneError(f"{path}: [problem]: missing section")
    return parser["problem"]


def cfg_scene_name(path: Path) -> str:
    """An OMPL.app problem's ``name`` (default: the file's stem), read without its meshes."""
    return _problem_section(path).get("name", path.stem)


def cfg_scene_header(path: Path) -> tuple[str, str, str]:
    """``(name, robot, description)`` of an OMPL.app problem, read without its meshes."""
    return cfg_scene_name(path), "se3", DESCRIPTIONS.get(path.stem, "OMPL.app problem")


def load_cfg(path: Path, **checker_options: Any) -> Scene:
    """Load an OMPL.app ``.cfg`` problem; see the module docstring for the conventions."""
    prob = _problem_section(path)

    def field(key: str) -> str:
        if key not in prob:
            raise SceneError(f"{path}: problem.{key}: missing required field")
        return prob[key]

    def number(key: str) -> float:
        raw = field(key)
        try:
            value = float(raw)
        except ValueError:
            raise SceneError(f"{path}: problem.{key}: expected a number, got {raw!r}") from None
        if not np.isfinite(value):
            raise SceneError(f"{path}: problem.{key}: expected a finite number, got {raw!r}")
        return value

    def pose(prefix: str) -> np.ndarray:
        xyz = [number(f"{prefix}.{a}") for a in "xyz"]
        axis = [number(f"{prefix}.axis.{a}") for a in "xyz"]
        theta = number(f"{prefix}.theta")
        norm = float(np.linalg.norm(axis))
        if norm == 0.0:
            raise SceneError(f"{path}: problem.{prefix}.axis: expected a non-zero axis")
        return np.concatenate([xyz, rotation_vector_quaternion(np.array(axis) * (theta / norm))])

    vmin = np.array([number(f"volume.min.{a}") for a in "xyz"])
    vmax = np.array([number(f"volume.max.{a}") for a in "xyz"])
    if np.any(vmin >= vmax):
        raise SceneError(f"{path}: problem.volume: expected volume.min < volume.max on every axis")
    start, goal = pose("start"), pose("goal")
    robot_file, world_file = field("robot"), field("world")

    robot_mesh = _to_ompl_frame(load_mesh(path.parent / robot_file, "problem.robot", path))
    robot_mesh.apply_translation(-robot_mesh.vertices.mean(axis=0))
    world_mesh = _to_ompl_frame(load_mesh(path.parent / world_file, "problem.world", path))
    radius = float(np.max(np.linalg.norm(robot_mesh.vertices, axis=1)))
    robot = Robot("mesh", "se3", radius, robot_mesh, solid=False)
    space = se3_space(vmin, vmax, [1.0, 1.0, 1.0, radius])

    for key, q in (("start", start), ("goal", goal)):
        if not space.contains(q):
            raise SceneError(f"{path}: problem.{key}: position {q[:3].tolist()} is outside the volume")
    world = make_mesh(world_mesh, np.eye(3), np.zeros(3), 1.0, False, f"world ({world_file})", "environment")
    name = prob.get("name", path.stem)
    description = DESCRIPTIONS.get(path.stem, "OMPL.app problem")
    return build_scene(name, description, path, robot, space, start, goal, 0.0, [world], **checker_options)


def load_path(path: str | Path) -> np.ndarray:
    """An OMPL.app ``.path`` file (rows ``x y z qx qy qz qw``) as ``(m, 7)`` ``se3`` states, the
    quaternions normalised (``ValueError`` naming the file and line for a row that is not seven
    finite numbers or whose quaternion is not of unit length within 1e-3).
    """
    rows = []
    for lineno, line in enumerate(Path(path).read_text().splitlines(), 1):
        if not line.strip():
            continue
        where = f"{path}:{lineno}"
        try:
            values = np.array([float(v) for v in line.split()])
        except ValueError:
            raise ValueError(f"{where}: expected 7 numbers (x y z qx qy qz qw), got {line.strip()!r}") from None
        if len(values) != 7:
            raise ValueError(f"{where}: expected 7 numbers (x y z qx qy qz qw), got {len(values)}")
        if not np.all(np.isfinite(values)):
            raise ValueError(f"{where}: expected finite numbers, got {line.strip()!r}")
        rows.append(np.concatenate([values[:3], normalise_quaternion(values[3:], f"{where}: quaternion")]))
    if not rows:
        raise ValueError(f"{path}: expected at least one state (x y z qx qy qz qw), the file is empty")
    return np.array(rows)


def write_path(path: str | Path, states: np.ndarray) -> None:
    """Write ``(m, 7)`` ``se3`` states as an OMPL.app ``.path`` file (``x y z qx qy qz qw`` rows,
    full precision), replacing the file only once it is written whole.
    """
    arr = np.asarray(states, dtype=float)
    if arr.ndim != 2 or arr.shape[1] != 7 or not len(arr):
        raise ValueError(f"states: expected shape (m >= 1, 7) se3 states, got {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ValueError("states: expected finite numbers")
    write_atomic(path, "".join(" ".join(repr(float(v)) for v in row) + "\n" for row in arr))
