"""Triangle meshes: reading mesh files, and for solid bodies connected parts and exact
point-in-solid tests.

Reading: any format trimesh knows, as one triangle mesh, refused when too large or when a vertex
is not a finite number. trimesh drops the faces of a NaN vertex while it processes a mesh, so a
box with one bad vertex would quietly lose triangles (and a robot inside it pass as valid). The
file is read once, unprocessed; each of its meshes is checked, then processed as loading would
have, and they are joined: the same vertices and faces as ``trimesh.load(path, force="mesh")``.
"""

from __future__ import annotations

from functools import cached_property
from pathlib import Path

import numpy as np
import trimesh
from scipy.spatial import ConvexHull

from oirrt3d.files import check_size, note_read


def component_points(mesh: trimesh.Trimesh) -> np.ndarray:
    """One vertex of each connected component of ``mesh``: ``(c, 3) float``.

    If a component touches no surface of another body, the whole component is on one side of
    that body's surface, so testing this one vertex tells whether it is inside.
    """
    labels = trimesh.graph.connected_component_labels(mesh.face_adjacency, len(mesh.faces))
    _, first_face = np.unique(labels, return_index=True)
    return np.array(mesh.vertices[mesh.faces[first_face, 0]], dtype=float)


class Solid:
    """Exact inside test for a closed (watertight) triangle mesh.

    Convex meshes use their face planes; others the generalised winding number (solid angles),
    which is exact for closed meshes and needs no ray casting, of the points inside their convex
    hull's planes (a point beyond one is outside: most near a thin mesh are, and the winding
    number costs a pass over every triangle a point).
    """

    def __init__(self, mesh: trimesh.Trimesh) -> None:
        if not mesh.is_watertight:
            raise ValueError("a solid needs a closed (watertight) mesh")
        # Plain arrays, not trimesh's TrackedArray: that one hashes and wraps on every numpy call,
        # which costs more than the test itself on the few points a state asks about.
        self.lower, self.upper = np.array(mesh.bounds, dtype=float)
        self.convex = bool(mesh.is_convex)
        if self.convex:
            self._normals = np.array(mesh.face_normals, dtype=float)
            self._offsets = np.einsum("ij,ij->i", self._normals, np.array(mesh.triangles[:, 0], dtype=float))
        else:
            self._triangles = np.array(mesh.triangles, dtype=float)
        # Points within this distance of a face plane count as inside (on the surface is in
        # collision anyway); it absorbs rounding in the plane offsets.
        self._eps = 1e-9 * max(1.0, float(np.max(self.upper - self.lower)))

    def contains(self, points: np.ndarray) -> np.ndarray:
        """``points : (k, 3) float`` -> ``(k,) bool``, True for points inside or on the solid."""
        points = np.atleast_2d(points)
        inside = np.all((points >= self.lower - self._eps) & (points <= self.upper + self._eps), axis=1)
        idx = np.flatnonzero(inside)
        if idx.size == 0:
            return inside
        p = points[idx]
        if self.convex:
            inside[idx] = np.all(p @ self._normals.T <= self._offsets + self._eps, axis=1)
        else:
            normals, offsets = self._hull
            in_hull = idx[np.all(p @ normals.T <= offsets + self._eps, axis=1)]
            inside[idx] = False
            inside[in_hull] = np.abs(winding_numbers(self._triangles, points[in_hull])) > 0.5
        return inside

    @cached_property
    def _hull(self) -> tuple[np.ndarray, np.ndarray]:
        """The convex hull's face planes, outward normals ``(h, 3)`` and offsets ``(h,)``, found
        when first asked for (a pure result: threads that race find the same).
        """
        equations = ConvexHull(self._triangles.reshape(-1, 3)).equations
        return equations[:, :3], -equations[:, 3]


def winding_numbers(triangles: np.ndarray, points: np.ndarray) -> np.ndarray:
    """Generalised winding number of each point w.r.t. a triangle mesh.

    Parameters
    ----------
    triangles : (f, 3, 3) float
    points : (k, 3) float

    Returns
    -------
    w : (k,) float
        About 1 inside a closed, outward-oriented mesh and 0 outside.
    """
    out = np.empty(len(points))
    for i, p in enumerate(points):
        a, b, c = (triangles[:, j] - p for j in range(3))
        la, lb, lc = (np.linalg.norm(v, axis=1) for v in (a, b, c))
        det = np.einsum("ij,ij->i", a, np.cross(b, c))
        den = (
            la * lb * lc
            + np.einsum("ij,ij->i", a, b) * lc
            + np.einsum("ij,ij->i", b, c) * la
            + np.einsum("ij,ij->i", c, a) * lb
        )
        out[i] = np.sum(np.arctan2(det, den)) / (2.0 * np.pi)
    return out


class MeshFileError(ValueError):
    """A mesh file that cannot be used; the message says why (the caller adds the file's field)."""


def read_mesh(path: str | Path) -> trimesh.Trimesh:
    """The file's triangles as one mesh (a scene of several meshes is joined).

    Raises
    ------
    MeshFileError
        The file is over the input size cap (:func:`oirrt3d.files.max_file_bytes`), unreadable,
        holds no triangles, or has a vertex that is not finite.
    """
    path = Path(path)
    try:
        check_size(path)
    except ValueError as exc:
        raise MeshFileError(str(exc)) from None
    note_read(path)
    try:
        scene = trimesh.load_scene(path, process=False)
    except Exception as exc:  # trimesh raises many types for unreadable files
        raise MeshFileError(f"cannot read mesh {path}: {exc}") from None
    for geometry in scene.geometry.values():
        if not isinstance(geometry, trimesh.Trimesh):
            continue
        bad = ~np.isfinite(geometry.vertices).all(axis=1)
        if bad.any():
            raise MeshFileError(
                f"{path}: vertex {int(np.argmax(bad))} is not finite ({int(bad.sum())} such vertices); "
                "expected finite coordinates"
            )
        geometry.process()  # what loading with process=True does to each mesh
    mesh = scene.to_mesh()
    if len(mesh.faces) == 0:
        raise MeshFileError(f"{path} holds no triangles")
    return mesh
