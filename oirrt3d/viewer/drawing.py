"""What the viewer draws in a viser scene: the world (obstacles, bounds) and robots at states.

Every function here takes a viser scene API (a tab's ``client.scene``, or a server's ``scene``
for a standalone snapshot); the session calls them from one thread at a time.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import trimesh

from oirrt3d.rotations import matrix_xyzw, to_wxyz
from oirrt3d.scene import Scene

COLOURS = {
    "obstacle": (150, 160, 180),
    "tree": (70, 130, 220),
    "raw": (240, 150, 40),
    "best": (220, 40, 120),
    "start": (40, 180, 80),
    "goal": (220, 60, 60),
    "along": (250, 200, 60),
    "invalid": (255, 0, 0),
    "samples": (120, 120, 120),
}


def wxyz(R: np.ndarray) -> tuple[float, float, float, float]:
    """A rotation matrix ``(3, 3)`` as viser's unit quaternion ``(w, x, y, z)``."""
    w, x, y, z = (float(v) for v in to_wxyz(matrix_xyzw(R)))
    return w, x, y, z


def view_box(scene: Scene) -> tuple[np.ndarray, np.ndarray]:
    """The part of the world to frame, ``(lo (3,), hi (3,))``: the robot kind's
    (:meth:`~oirrt3d.kinds.base.RobotKind.frame_box`).
    """
    return scene.kind.frame_box(scene.start, scene.goal, scene.obstacles)


def draw_world(scene_api, scene: Scene) -> WorldDrawing:
    """The scene's obstacles at ``/obstacles/k`` and, for a rigid robot, its position bounds as a
    wireframe box at ``/bounds`` (a joint space has no box in the world); returns the drawing of
    the obstacles, to follow changes of the world with.
    """
    drawing = WorldDrawing(scene_api)
    drawing.show(scene.obstacles)
    bounds = scene.kind.bounds_box()
    if bounds is not None:
        lo, hi = bounds
        box = trimesh.creation.box(bounds=np.array([lo, hi + 1e-3]))
        scene_api.add_mesh_simple(
            "/bounds", box.vertices.astype(np.float32), box.faces.astype(np.int32), color=(90, 90, 90), wireframe=True
        )
    return drawing


class WorldDrawing:
    """The obstacles drawn, one node per object of the world (``/obstacles/k``, ``k`` counting
    every object ever drawn here; a point cloud's boxes are one mesh): :meth:`show` draws the
    objects new to it and removes those gone or changed.
    """

    def __init__(self, scene_api) -> None:
        self.scene_api = scene_api
        self.handles: dict[tuple[int, ...], tuple[list, Any]] = {}  # ids of its obstacles -> (them, handle)
        self._count = 0

    def show(self, obstacles) -> None:
        """Draw exactly ``obstacles`` (a list of :class:`~oirrt3d.obstacles.Obstacle`)."""
        groups: dict[str, list] = {}
        for o in obstacles:
            groups.setdefault(o.key, []).append(o)
        wanted = {tuple(id(o) for o in group): group for group in groups.values()}
        for key in [k for k in self.handles if k not in wanted]:
            self.handles.pop(key)[1].remove()
        for key, group in wanted.items():
            if key in self.handles:
                continue
            mesh: Any = group[0].mesh if len(group) == 1 else trimesh.util.concatenate([o.mesh for o in group])
            handle = self.scene_api.add_mesh_simple(
                f"/obstacles/{self._count}",
                mesh.vertices.astype(np.float32),
                mesh.faces.astype(np.int32),
                color=COLOURS["obstacle"],
                flat_shading=True,
                side="double",
                opacity=0.9,
            )
            self.handles[key] = (group, handle)
            self._count += 1

    def node(self, ob) -> str | None:
        """The node name of the object an obstacle drawn belongs to (None until it is drawn: a
        change to the world is drawn after it is made).
        """
        return next((handle.name for group, handle in self.handles.values() if any(o is ob for o in group)), None)


class RobotDrawing:
    """A robot drawn at one state: one mesh node per shape, ``PREFIX/0``, ``PREFIX/1``, ...,
    placed in the world frame. Showing another state moves the nodes (no mesh is sent again).

    Parameters
    ----------
    scene_api
        The viser scene to draw in.
    robot : RobotKind
        Anything with ``body_meshes()`` and ``body_poses(q)``; a point robot (no shapes) is drawn
        as a sphere of ``marker_radius``.
    prefix : str
    marker_radius : float
    opacity : float, optional
    """

    def __init__(self, scene_api, robot, prefix: str, marker_radius: float, opacity: float | None = None) -> None:
        self.scene_api, self.robot, self.prefix, self.opacity = scene_api, robot, prefix, opacity
        meshes = robot.body_meshes()
        self.point = not meshes
        self.meshes = meshes or (trimesh.creation.icosphere(subdivisions=2, radius=marker_radius),)
        self.handles: list = []
        self.colour: tuple[int, int, int] | None = None

    def poses(self, q: np.ndarray) -> np.ndarray:
        """World pose of each node at ``q``: ``(B, 4, 4)``."""
        if self.point:
            T = np.eye(4)
            T[:3, 3] = self.robot.translation(q[None])[0]
            return T[None]
        return self.robot.body_poses(q)

    def show(self, q: np.ndarray, colour: tuple[int, int, int], visible: bool = True) -> None:
        """Draw the robot at ``q`` in ``colour``."""
        poses = self.poses(q)
        if not self.handles:
            for i, (mesh, T) in enumerate(zip(self.meshes, poses, strict=True)):
                self.handles.append(
                    self.scene_api.add_mesh_simple(
                        f"{self.prefix}/{i}",
                        mesh.vertices.astype(np.float32),
                        mesh.faces.astype(np.int32),
                        color=colour,
                        opacity=self.opacity,
                        wxyz=wxyz(T[:3, :3]),
                        position=tuple(T[:3, 3]),
                        visible=visible,
                    )
                )
            self.colour = colour
            return
        for handle, T in zip(self.handles, poses, strict=True):
            handle.wxyz, handle.position = wxyz(T[:3, :3]), tuple(T[:3, 3])
            handle.visible = visible
            if colour != self.colour:
                handle.color = colour
        self.colour = colour

    def hide(self) -> None:
        """Hide every node (they stay, to be shown again)."""
        for handle in self.handles:
            handle.visible = False
