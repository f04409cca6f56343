"""Obstacles: solid primitives and triangle meshes placed in the world, each in a named object
that may be moved as one (:func:`placed`).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np
import trimesh

KINDS = ("mesh", "box", "sphere", "cylinder")


@dataclass(frozen=True, eq=False)
class Obstacle:
    """One obstacle.

    Attributes
    ----------
    kind : {"mesh", "box", "sphere", "cylinder"}
    mesh : trimesh.Trimesh
        The obstacle's surface in world coordinates (for meshes, the collision geometry itself;
        for primitives, a tessellation used for drawing and counting only).
    rotation : (3, 3) float
        Orientation of a primitive (identity for meshes, whose vertices are already in the world).
    position : (3,) float
        Centre of a primitive (zero for meshes).
    size : tuple of float
        Box full extents (3), sphere radius (1) or cylinder (radius, height); empty for meshes.
    solid : bool
        False only for a mesh declared a surface (``solid = false``).
    label : str
        Where it came from, for messages: ``"obstacles[2] (meshes/pillar.stl)"``.
    name : str
        The object it belongs to in the scene's world (:class:`oirrt3d.world.World`); obstacles
        of one name (a MoveIt object's shapes) move together. Empty: the label stands for it.
    frame : (4, 4) float or None
        Where its object's frame is (the file's ``position`` and ``rpy``; a MoveIt object's
        pose). None: a primitive's own pose, or the identity for a mesh.
    local : trimesh.Trimesh or None
        A mesh's surface in its object's frame (``mesh`` is ``frame`` applied to it); None: the
        frame is the identity and ``mesh`` is the surface.
    """

    kind: str
    mesh: trimesh.Trimesh
    rotation: np.ndarray
    position: np.ndarray
    size: tuple[float, ...] = ()
    solid: bool = True
    label: str = "obstacle"
    name: str = ""
    frame: np.ndarray | None = None
    local: trimesh.Trimesh | None = None

    @property
    def key(self) -> str:
        """The name of its object in the world (``name``, or ``label`` without one)."""
        return self.name or self.label

    @property
    def pose(self) -> np.ndarray:
        """Its object's frame, ``(4, 4) float`` (see ``frame``)."""
        if self.frame is not None:
            return self.frame.copy()
        return _transform(self.rotation, self.position) if self.kind != "mesh" else np.eye(4)

    @property
    def triangles(self) -> int:
        """Mesh triangles of the collision geometry (0 for primitives)."""
        return int(len(self.mesh.faces)) if self.kind == "mesh" else 0

    @property
    def bounds(self) -> np.ndarray:
        """World axis-aligned bounds, ``(2, 3) float``."""
        return self.mesh.bounds

    def reference_points(self) -> np.ndarray:
        """Points of every connected part of the obstacle, ``(k, 3) float``, world frame.

        A robot that touches no obstacle surface but contains one of these points contains that
        whole part of the obstacle.
        """
        if self.kind != "mesh":
            return self.position[None, :].copy()
        from oirrt3d.meshes import component_points

        return component_points(self.mesh)


@dataclass(frozen=True, eq=False)
class Attached:
    """An object the robot holds (MoveIt's attached collision object).

    Attributes
    ----------
    name : str
    link : str
        The robot link it moves with.
    shapes : tuple of Obstacle
        Its shapes placed in ``link``'s frame (not the world's).
    touch_links : tuple of str
        Links it may touch besides ``link`` (a gripper's fingers).
    """

    name: str
    link: str
    shapes: tuple[Obstacle, ...]
    touch_links: tuple[str, ...] = ()


def _transform(rotation: np.ndarray, position: np.ndarray) -> np.ndarray:
    T = np.eye(4)
    T[:3, :3], T[:3, 3] = rotation, position
    return T


def make_primitive(kind: str, size, rotation: np.ndarray, position: np.ndarray, label: str, name: str = "") -> Obstacle:
    """A box (full extents), sphere (radius) or cylinder (radius, height along local z)."""
    size = tuple(float(s) for s in np.atleast_1d(size))
    if kind == "box":
        mesh = trimesh.creation.box(extents=size)
    elif kind == "sphere":
        mesh = trimesh.creation.icosphere(subdivisions=3, radius=size[0])
    elif kind == "cylinder":
        mesh = trimesh.creation.cylinder(radius=size[0], height=size[1], sections=32)
    else:
        raise ValueError(f"unknown primitive kind {kind!r}")
    mesh.apply_transform(_transform(rotation, position))
    return Obstacle(kind, mesh, rotation.copy(), position.copy(), size, True, label, name)


def make_mesh(
    mesh: trimesh.Trimesh,
    rotation: np.ndarray,
    position: np.ndarray,
    scale,
    solid: bool,
    label: str,
    name: str = "",
    frame: np.ndarray | None = None,
) -> Obstacle:
    """A mesh obstacle: vertices scaled, then rotated, then moved, into world coordinates.

    Its object's frame is ``frame`` (default: the rotation and position), and the mesh in that
    frame is kept (:attr:`Obstacle.local`) so that the object can move.
    """
    T = _transform(rotation, position)
    world = mesh.copy()
    world.apply_scale(scale)
    scaled = world.copy()
    world.apply_transform(T)
    F = T if frame is None else np.asarray(frame, dtype=float)
    if frame is not None:
        scaled.apply_transform(np.linalg.inv(F) @ T)
    return Obstacle("mesh", world, np.eye(3), np.zeros(3), (), solid, label, name, F, scaled)


def placed(ob: Obstacle, pose: np.ndarray) -> Obstacle:
    """``ob`` with its object's frame at ``pose (4, 4)``: its shape where the frame takes it."""
    pose = np.asarray(pose, dtype=float)
    if ob.kind == "mesh":
        local = ob.local if ob.local is not None else ob.mesh
        mesh = local.copy()
        mesh.apply_transform(pose)
        return dataclasses.replace(ob, mesh=mesh, frame=pose.copy(), local=local)
    W = pose @ np.linalg.inv(ob.pose) @ _transform(ob.rotation, ob.position)
    moved = make_primitive(ob.kind, ob.size, W[:3, :3], W[:3, 3], ob.label, ob.name)
    return dataclasses.replace(moved, frame=pose.copy())
