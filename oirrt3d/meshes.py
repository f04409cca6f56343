"""Triangle-mesh helpers for solid bodies: connected parts and exact point-in-solid tests."""

from __future__ import annotations

import numpy as np
import trimesh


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
    which is exact for closed meshes and needs no ray casting.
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
            inside[idx] = np.abs(winding_numbers(self._triangles, p)) > 0.5
        return inside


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
