"""Sphere covers of shapes and boxes about obstacles: lower bounds on distances, before any FCL
query (built here in numpy; used by :mod:`oirrt3d.collision.sphere_kernels`).

A *cover* of a shape is a few spheres that hold every point of its surface. The distance from a
covered shape to anything is at least the smallest, over its spheres, of the distance from the
sphere's centre less its radius; between two covered shapes, at least the smallest centre
distance less both radii. Two surfaces that do not touch bound the distance between the solids
too, unless one holds the other, which the checkers' inside tests settle at the ends of a motion.

A mesh is covered by cutting its triangles (in their planes) until no edge is longer than the
shape's size over the number of spheres, then splitting the widest group of triangles at the
median of their centroids along its widest axis, again and again, and giving each group the
smallest sphere about its box's centre that holds its vertices: a triangle lies in the hull of its
vertices, so inside that sphere. A box is its mesh; a sphere is itself; a cylinder is covered by
spheres on its axis.

An obstacle is held by a box in its own frame (:class:`ObstacleBoxes`): a box primitive is its
own, a sphere or cylinder the box about it, a mesh its world bounds. The distance from a point to
such a box is exact and vectorised, and bounds the distance to the obstacle from below.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import trimesh

from oirrt3d.obstacles import Obstacle

SPHERES = 8
"""Spheres per shape (at most): 16 or 32 cleared no more segments of the Panda on
MotionBenchMaker's problems, and cost more to build and to test."""


@dataclass(frozen=True)
class Cover:
    """Spheres that hold a shape's surface, in the shape's frame.

    Attributes
    ----------
    centres : (s, 3) float
    radii : (s,) float
    """

    centres: np.ndarray
    radii: np.ndarray


def mesh_cover(mesh: trimesh.Trimesh, spheres: int | None = None) -> Cover:
    """A cover of a mesh's surface by at most ``spheres`` spheres (default :data:`SPHERES`; see
    the module docstring).
    """
    spheres = SPHERES if spheres is None else spheres
    vertices, faces = np.asarray(mesh.vertices, dtype=float), np.asarray(mesh.faces)
    # Long triangles would hold every sphere wide: cut them (in their own planes, so the surface
    # stays the same) into pieces no longer than a fraction of the shape.
    size = float(np.ptp(vertices, axis=0).max())
    if size > 0:
        vertices, faces = trimesh.remesh.subdivide_to_size(vertices, faces, size / spheres, max_iter=20)
    groups = [np.arange(len(faces))]
    centroids = vertices[faces].mean(axis=1)

    def extent(group: np.ndarray) -> float:
        return float(np.ptp(centroids[group], axis=0).max()) if len(group) > 1 else -1.0

    while len(groups) < spheres:
        widest = max(range(len(groups)), key=lambda g: extent(groups[g]))
        group = groups[widest]
        if len(group) < 2:
            break
        points = centroids[group]
        axis = int(np.argmax(np.ptp(points, axis=0)))
        order = group[np.argsort(points[:, axis], kind="stable")]
        half = len(order) // 2
        groups[widest : widest + 1] = [order[:half], order[half:]]
    centres, radii = [], []
    for group in groups:
        corners = vertices[np.unique(faces[group])]
        centre = 0.5 * (corners.min(axis=0) + corners.max(axis=0))
        centres.append(centre)
        radii.append(float(np.linalg.norm(corners - centre, axis=1).max()))
    return Cover(np.array(centres).reshape(-1, 3), np.array(radii))


def shape_cover(kind: str, size, mesh: trimesh.Trimesh | None, spheres: int | None = None) -> Cover:
    """A cover of a shape as the collision code builds it: ``"mesh"`` (``mesh``), ``"box"`` (full
    sides), ``"sphere"`` (radius), ``"cylinder"`` (radius, length along local z).
    """
    spheres = SPHERES if spheres is None else spheres
    if kind == "sphere":
        return Cover(np.zeros((1, 3)), np.array([float(size[0])]))
    if kind == "cylinder":
        radius, length = float(size[0]), float(size[1])
        # k spheres on the axis, each holding a slice length / k long of the solid cylinder
        k = max(1, min(spheres, int(np.ceil(length / max(radius, 1e-12)))))
        z = (np.arange(k) + 0.5) / k * length - 0.5 * length
        centres = np.stack([np.zeros(k), np.zeros(k), z], axis=1)
        return Cover(centres, np.full(k, float(np.hypot(radius, 0.5 * length / k))))
    if kind == "box":
        return mesh_cover(trimesh.creation.box(extents=size), spheres)
    assert mesh is not None
    return mesh_cover(mesh, spheres)


@dataclass(frozen=True)
class ObstacleBoxes:
    """A box in each obstacle's frame that holds it.

    Attributes
    ----------
    rotations : (k, 3, 3) float
        Each box's axes, world frame.
    centres : (k, 3) float
    halves : (k, 3) float
        Half sides.
    """

    rotations: np.ndarray
    centres: np.ndarray
    halves: np.ndarray

    @classmethod
    def of(cls, obstacles: list[Obstacle]) -> ObstacleBoxes:
        """The boxes of ``obstacles`` (see the module docstring)."""
        rotations, centres, halves = [], [], []
        for o in obstacles:
            if o.cells is not None:
                lo, hi = o.cells.bounds
                rotations.append(np.asarray(o.rotation, dtype=float))
                centres.append(o.rotation @ (0.5 * (lo + hi)) + o.position)
                halves.append(0.5 * (hi - lo))
                continue
            if o.kind == "mesh":
                lo, hi = o.mesh.bounds
                rotations.append(np.eye(3))
                centres.append(0.5 * (lo + hi))
                halves.append(0.5 * (hi - lo))
                continue
            if o.kind == "box":
                half = 0.5 * np.asarray(o.size, dtype=float)
            elif o.kind == "sphere":
                half = np.full(3, o.size[0])
            else:  # cylinder: radius, length along local z
                half = np.array([o.size[0], o.size[0], 0.5 * o.size[1]])
            rotations.append(np.asarray(o.rotation, dtype=float))
            centres.append(np.asarray(o.position, dtype=float))
            halves.append(half)
        return cls(
            np.array(rotations).reshape(-1, 3, 3), np.array(centres).reshape(-1, 3), np.array(halves).reshape(-1, 3)
        )

    def distances(self, points: np.ndarray) -> np.ndarray:
        """Distance from each point ``(m, 3)`` to each box ``(m, k)`` (0 inside)."""
        local = np.matmul(points[None] - self.centres[:, None], self.rotations)  # (k, m, 3)
        outside = np.maximum(np.abs(local) - self.halves[:, None], 0.0)
        outside *= outside
        return np.sqrt(outside.sum(axis=2)).T
