"""Rotations in the scene format's convention and exact point-in-solid tests."""

from __future__ import annotations

import math

import numpy as np
import trimesh


def rpy_matrix(rpy) -> np.ndarray:
    """Rotation ``R = Rz(yaw) Ry(pitch) Rx(roll)`` for ``rpy = (roll, pitch, yaw)``, radians.

    Returns
    -------
    R : (3, 3) float
    """
    # math on Python floats: numpy's trigonometry on scalars costs several times as much, and a
    # mesh robot's segment check computes a few poses.
    r, p, y = rpy.tolist() if isinstance(rpy, np.ndarray) else (float(v) for v in rpy)
    cr, sr, cp, sp, cy, sy = math.cos(r), math.sin(r), math.cos(p), math.sin(p), math.cos(y), math.sin(y)
    return np.array(
        [
            [cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
            [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
            [-sp, cp * sr, cp * cr],
        ]
    )


def rpy_quaternion(roll: float, pitch: float, yaw: float) -> list[float]:
    """:func:`rpy_matrix`'s rotation as a unit quaternion ``[w, x, y, z]`` in Python floats: what
    FCL takes directly (a rotation matrix costs a numpy array and more to hand over)."""
    cr, sr = math.cos(0.5 * roll), math.sin(0.5 * roll)
    cp, sp = math.cos(0.5 * pitch), math.sin(0.5 * pitch)
    cy, sy = math.cos(0.5 * yaw), math.sin(0.5 * yaw)
    return [
        cr * cp * cy + sr * sp * sy,
        sr * cp * cy - cr * sp * sy,
        cr * sp * cy + sr * cp * sy,
        cr * cp * sy - sr * sp * cy,
    ]


def yaw_matrix(yaw: float) -> np.ndarray:
    c, s = math.cos(yaw), math.sin(yaw)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def matrix_to_rpy(R: np.ndarray) -> np.ndarray:
    """Inverse of :func:`rpy_matrix`: roll, yaw in [-pi, pi], pitch in [-pi/2, pi/2]."""
    pitch = np.arcsin(np.clip(-R[2, 0], -1.0, 1.0))
    if abs(R[2, 0]) < 1.0 - 1e-12:
        roll = np.arctan2(R[2, 1], R[2, 2])
        yaw = np.arctan2(R[1, 0], R[0, 0])
    else:  # gimbal lock: only roll - yaw (or roll + yaw) is defined; put it all in roll
        yaw = 0.0
        roll = np.arctan2(np.sign(-R[2, 0]) * R[0, 1], R[1, 1])
    return np.array([roll, pitch, yaw])


def axis_angle_matrix(axis, theta: float) -> np.ndarray:
    """Rotation by ``theta`` radians about ``axis`` (any non-zero length)."""
    axis = np.asarray(axis, dtype=float)
    norm = np.linalg.norm(axis)
    if norm == 0.0:
        if theta == 0.0:
            return np.eye(3)
        raise ValueError("axis: expected a non-zero vector")
    x, y, z = axis / norm
    c, s = np.cos(theta), np.sin(theta)
    C = 1.0 - c
    return np.array(
        [
            [c + x * x * C, x * y * C - z * s, x * z * C + y * s],
            [y * x * C + z * s, c + y * y * C, y * z * C - x * s],
            [z * x * C - y * s, z * y * C + x * s, c + z * z * C],
        ]
    )


def quaternion_matrix(q) -> np.ndarray:
    """Rotation of the quaternion ``(qx, qy, qz, qw)`` (w last, as in OMPL path files)."""
    x, y, z, w = np.asarray(q, dtype=float) / np.linalg.norm(q)
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
            [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
            [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
        ]
    )


def component_points(mesh: trimesh.Trimesh) -> np.ndarray:
    """One vertex of each connected component of ``mesh``: ``(c, 3) float``.

    If a component touches no surface of another body, the whole component is on one side of
    that body's surface, so testing this one vertex tells whether it is inside.
    """
    labels = trimesh.graph.connected_component_labels(mesh.face_adjacency, len(mesh.faces))
    _, first_face = np.unique(labels, return_index=True)
    return mesh.vertices[mesh.faces[first_face, 0]].copy()


class Solid:
    """Exact inside test for a closed (watertight) triangle mesh.

    Convex meshes use their face planes; others the generalised winding number (solid angles),
    which is exact for closed meshes and needs no ray casting.
    """

    def __init__(self, mesh: trimesh.Trimesh) -> None:
        if not mesh.is_watertight:
            raise ValueError("a solid needs a closed (watertight) mesh")
        self.lower, self.upper = mesh.bounds.copy()
        self.convex = bool(mesh.is_convex)
        if self.convex:
            self._normals = mesh.face_normals.copy()
            self._offsets = np.einsum("ij,ij->i", self._normals, mesh.triangles[:, 0])
        else:
            self._triangles = mesh.triangles.copy()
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
