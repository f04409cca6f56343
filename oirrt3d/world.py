"""A scene's world: its obstacles as named objects, to add, move and remove between plans.

``scene.world`` (:class:`World`) is a view of one scene's obstacles, grouped by object name
(:attr:`~oirrt3d.obstacles.Obstacle.key`: a scene file's ``name``, default ``obstacles[i]``; a
MoveIt object's id). Each change replaces the scene's obstacles, checker and problem with new
ones built over the changed list; the geometry of every obstacle that did not change (its FCL
model, hull, inside test) is reused, and the robot's is never rebuilt. A planner that started
before the change keeps the checker it was given, a consistent snapshot of the world as it was.

Threads: change a world from one thread at a time, the one that owns the scene; plans running
in other threads are unaffected. Listeners (:meth:`World.on_change`) run in the changing thread,
after the scene has its new checker.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np
import trimesh

from oirrt3d.obstacles import Obstacle, make_mesh, make_primitive, placed
from oirrt3d.pointcloud import PointCloud, cloud_obstacle, self_filtered
from oirrt3d.rotations import quaternion_matrix, rigid_transform

PRIMITIVES = {"box": 3, "sphere": 1, "cylinder": 2}
"""The primitive shapes :meth:`World.add` takes as ``(kind, size)``, with their number of sizes."""

Geometry = Obstacle | trimesh.Trimesh | PointCloud | tuple[str, Any] | Sequence[Obstacle]
"""What :meth:`World.add` places: a primitive ``("box", (x, y, z))``, ``("sphere", r)``,
``("cylinder", (r, h))``; a mesh in the object's frame (closed: solid, else a surface); a
:class:`~oirrt3d.pointcloud.PointCloud` (its occupied cells, as boxes); or obstacles already
made (their own object's frame is moved to the pose)."""


def as_pose(pose: Any, name: str = "pose") -> np.ndarray:
    """``pose`` as a ``(4, 4)`` rigid transform: None (the identity), a ``(4, 4)`` transform, a
    position ``(3,)``, or a position and a unit quaternion ``x, y, z, w`` ``(7,)``; ValueError
    naming ``name`` otherwise.
    """
    if pose is None:
        return np.eye(4)
    value = np.asarray(pose, dtype=float)
    if value.ndim == 2:
        if not np.all(np.isfinite(value)):
            raise ValueError(f"{name}: expected finite numbers")
        return rigid_transform(value, name)
    flat = value.reshape(-1)
    if flat.size not in (3, 7) or not np.all(np.isfinite(flat)):
        raise ValueError(
            f"{name}: expected a (4, 4) transform, a position x, y, z or x, y, z, qx, qy, qz, qw, got {pose!r}"
        )
    T = np.eye(4)
    T[:3, 3] = flat[:3]
    if flat.size == 7:
        q = flat[3:]
        if abs(np.linalg.norm(q) - 1.0) > 1e-3:
            raise ValueError(f"{name}: the quaternion qx, qy, qz, qw is not of unit length ({np.linalg.norm(q):.6g})")
        T[:3, :3] = quaternion_matrix(q / np.linalg.norm(q))
    return T


def make_object(name: str, geometry: Geometry, pose: Any = None) -> list[Obstacle]:
    """The obstacles of object ``name`` made from ``geometry`` (see :data:`Geometry`) with its
    frame at ``pose`` (see :func:`as_pose`; for obstacles already made, None leaves them where
    they are).
    """
    if not isinstance(name, str) or not name.strip():
        raise ValueError(f"name: expected a non-empty string, got {name!r}")
    label = f"world[{name!r}]"
    if isinstance(geometry, Obstacle) or (
        isinstance(geometry, (list, tuple)) and geometry and all(isinstance(g, Obstacle) for g in geometry)
    ):
        given = [geometry] if isinstance(geometry, Obstacle) else list(geometry)
        named = [_renamed(o, name) for o in given]
        if pose is None:
            return named
        # the object's frame is the first obstacle's; the others keep their place relative to it
        frame, target = named[0].pose, as_pose(pose)
        return [placed(o, target @ np.linalg.inv(frame) @ o.pose) for o in named]
    T = as_pose(pose)
    R, t = T[:3, :3], T[:3, 3]
    if isinstance(geometry, PointCloud):
        return [cloud_obstacle(geometry, T, name, label)]
    if isinstance(geometry, trimesh.Trimesh):
        if not len(geometry.faces) or not np.all(np.isfinite(geometry.vertices)):
            raise ValueError(f"geometry of {name!r}: expected a mesh with triangles and finite vertices")
        return [make_mesh(geometry, R, t, 1.0, bool(geometry.is_watertight), label, name)]
    if isinstance(geometry, tuple) and len(geometry) == 2 and geometry[0] in PRIMITIVES:
        kind, size = geometry
        sizes = np.atleast_1d(np.asarray(size, dtype=float)).reshape(-1)
        if sizes.size != PRIMITIVES[kind] or not np.all(np.isfinite(sizes) & (sizes > 0)):
            raise ValueError(f"geometry of {name!r}: a {kind} needs {PRIMITIVES[kind]} positive numbers, got {size!r}")
        return [make_primitive(kind, sizes, R, t, label, name)]
    raise ValueError(
        f"geometry of {name!r}: expected ('box', (x, y, z)), ('sphere', r), ('cylinder', (r, h)), "
        f"a trimesh.Trimesh or Obstacles, got {type(geometry).__name__}"
    )


def _renamed(o: Obstacle, name: str) -> Obstacle:
    return o if o.name == name else dataclasses.replace(o, name=name)


class World:
    """The named objects of one scene (``scene.world``); each change rebuilds the scene's checker
    over the changed obstacles (see the module docstring).

    Names are in the order the objects were added; an object is one obstacle, or several that
    move together (a MoveIt object's shapes).
    """

    def __init__(self, scene: Any) -> None:
        self._scene = scene  # a Scene (not imported: the scene imports this module)

    def names(self) -> list[str]:
        """The objects' names, in order."""
        return list(dict.fromkeys(o.key for o in self._scene.obstacles))

    def __contains__(self, name: object) -> bool:
        return any(o.key == name for o in self._scene.obstacles)

    def __len__(self) -> int:
        return len(self.names())

    def __getitem__(self, name: str) -> tuple[Obstacle, ...]:
        """The obstacles of object ``name`` (KeyError naming the objects there are)."""
        found = tuple(o for o in self._scene.obstacles if o.key == name)
        if not found:
            raise KeyError(f"no object {name!r} in the world (it has {', '.join(map(repr, self.names())) or 'none'})")
        return found

    def pose(self, name: str) -> np.ndarray:
        """Where object ``name``'s frame is, ``(4, 4) float``."""
        return self[name][0].pose

    def add(self, name: str, geometry: Geometry, pose: Any = None) -> None:
        """Add object ``name`` (see :func:`make_object`); ValueError if the name is taken. A point
        cloud's cells that the robot touches at the scene's start are left out (unless its
        ``self_filter`` is off).
        """
        if name in self:
            raise ValueError(f"name: the world already has an object {name!r} (move or remove it)")
        if isinstance(geometry, PointCloud) and geometry.self_filter:
            body = self._scene.kind.world_mesh(self._scene.start)
            geometry = self_filtered(geometry, as_pose(pose), body)
        self._scene.replace_obstacles([*self._scene.obstacles, *make_object(name, geometry, pose)], ("add", name))

    def remove(self, name: str) -> tuple[Obstacle, ...]:
        """Remove object ``name``; returns its obstacles (KeyError when there is none)."""
        gone = self[name]
        self._scene.replace_obstacles([o for o in self._scene.obstacles if o.key != name], ("remove", name))
        return gone

    def move(self, name: str, pose: Any) -> None:
        """Put object ``name``'s frame at ``pose`` (see :func:`as_pose`); its shapes keep their
        places relative to the frame.
        """
        frame = self.pose(name)
        target = as_pose(pose)
        shift = target @ np.linalg.inv(frame)
        moved = [placed(o, shift @ o.pose) if o.key == name else o for o in self._scene.obstacles]
        self._scene.replace_obstacles(moved, ("move", name))

    def on_change(self, listener: Callable[[str, str], None]) -> Callable[[], None]:
        """Call ``listener(change, name)`` (``change``: ``"add"``, ``"remove"``, ``"move"``) after
        each change of this scene's world; returns a function that stops it.
        """
        listeners = self._scene.world_listeners
        listeners.append(listener)
        return lambda: listeners.remove(listener) if listener in listeners else None
