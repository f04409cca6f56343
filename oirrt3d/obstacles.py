"""Obstacles: solid primitives and triangle meshes placed in the world."""

from __future__ import annotations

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
    """

    kind: str
    mesh: trimesh.Trimesh
    rotation: np.ndarray
    position: np.ndarray
    size: tuple[float, ...] = ()
    solid: bool = True
    label: str = "obstacle"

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


def _transform(rotation: np.ndarray, position: np.ndarray) -> np.ndarray:
    T = np.eye(4)
    T[:3, :3], T[:3, 3] = rotation, position
    return T


def make_primitive(kind: str, size, rotation: np.ndarray, position: np.ndarray, label: str) -> Obstacle:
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
    return Obstacle(kind, mesh, rotation.copy(), position.copy(), size, True, label)


def make_mesh(
    mesh: trimesh.Trimesh, rotation: np.ndarray, position: np.ndarray, scale, solid: bool, label: str
) -> Obstacle:
    """A mesh obstacle: vertices scaled, then rotated, then moved, into world coordinates."""
    mesh = mesh.copy()
    mesh.apply_scale(scale)
    mesh.apply_transform(_transform(rotation, position))
    return Obstacle("mesh", mesh, np.eye(3), np.zeros(3), (), solid, label)
