"""Robots: a shape (point, sphere or mesh) and the dofs that place its frame in the world."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import trimesh

from oirrt3d.geometry import rpy_quaternion, wxyz_matrix
from oirrt3d.space import (
    ConfigurationSpace,
    StateSpace,
    quaternion_angle,
    r3_so2_space,
    se2_space,
    se3_space,
    wrap_angle,
)

DOFS = {"xy": 2, "xyz": 3, "xy-yaw": 3, "xyz-yaw": 4, "xyz-rpy": 6, "se3": 7}
"""Each dof string and its configuration dimension n (coordinates of a state)."""
PLANAR_DOFS = ("xy", "xy-yaw")
"""The dofs of a robot whose frame stays at the fixed height ``z``."""
TRANSLATION = {"xy": 2, "xyz": 3, "xy-yaw": 2, "xyz-yaw": 3, "xyz-rpy": 3, "se3": 3}
"""How many of each dof string's coordinates are the frame's position (the first ones)."""
WEIGHTS = {"xy": 2, "xyz": 3, "xy-yaw": 3, "xyz-yaw": 4, "xyz-rpy": 6, "se3": 4}
"""How many weights each dof string takes: one per coordinate, but one for all of se3's rotation."""

SHAPES = ("point", "sphere", "mesh")
_ROTATION_DOFS = {"xy": (), "xyz": (), "xy-yaw": (2,), "xyz-yaw": (3,), "xyz-rpy": (3, 4, 5), "se3": (3, 4, 5, 6)}


def dof_space(dofs: str, lower, upper, weights=None) -> StateSpace:
    """The state space of a dof string: a box for ``xy``, ``xyz`` and the legacy ``xyz-rpy``
    (angles interpolated linearly), R^2 x SO(2) for ``xy-yaw``, R^3 x SO(2) for ``xyz-yaw``, SE(3)
    for ``se3``. ``lower`` and ``upper`` bound the translation (and, for a box, every coordinate);
    ``weights`` has :data:`WEIGHTS` numbers.
    """
    if dofs in ("xy", "xyz", "xyz-rpy"):
        return ConfigurationSpace(lower, upper, weights)
    return {"xy-yaw": se2_space, "xyz-yaw": r3_so2_space, "se3": se3_space}[dofs](lower, upper, weights)


def placed(meshes, poses: np.ndarray) -> trimesh.Trimesh:
    """``meshes`` moved by ``poses`` ``(B, 4, 4)``, as one mesh (what pictures draw)."""
    out = []
    for mesh, pose in zip(meshes, poses, strict=True):
        m = mesh.copy()
        m.apply_transform(pose)
        out.append(m)
    body = trimesh.util.concatenate(out) if out else trimesh.Trimesh()
    assert isinstance(body, trimesh.Trimesh)
    return body


@dataclass(frozen=True, eq=False)
class Robot:
    """A rigid robot.

    Attributes
    ----------
    shape : {"point", "sphere", "mesh"}
    dofs : {"xy", "xyz", "xy-yaw", "xyz-yaw", "xyz-rpy", "se3"}
    radius : float
        Sphere radius; for a mesh, the largest distance of a vertex from the robot frame's
        origin (so a rotation by one radian moves no point of the robot further than this).
    mesh : trimesh.Trimesh or None
        Vertices in the robot frame (shape "mesh" only).
    z : float
        Fixed height of the frame for the planar dofs "xy" and "xy-yaw".
    solid : bool
        Whether the robot body is solid (a closed mesh, a sphere) rather than a surface.
    """

    shape: str
    dofs: str
    radius: float = 0.0
    mesh: trimesh.Trimesh | None = None
    z: float = 0.0
    solid: bool = True

    @property
    def dimension(self) -> int:
        """The configuration dimension n of the dofs."""
        return DOFS[self.dofs]

    @property
    def planar(self) -> bool:
        """True when the frame moves in the plane at height ``z`` (:data:`PLANAR_DOFS`)."""
        return self.dofs in PLANAR_DOFS

    @property
    def rotation_dofs(self) -> np.ndarray:
        """Indices of the configuration entries that are angles."""
        return np.array(_ROTATION_DOFS[self.dofs], dtype=int)

    @property
    def rotates(self) -> bool:
        """True when the robot's body changes with its orientation (a rotating mesh)."""
        return self.shape == "mesh" and self.rotation_dofs.size > 0

    def pose(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """World pose of the robot frame at configuration ``q``: ``(R (3, 3), t (3,))``, the
        rotation of :meth:`placement`'s quaternion.
        """
        quat, t = self.placement(q)
        return wxyz_matrix(quat), t

    def placement(self, q: np.ndarray) -> tuple[list[float], np.ndarray]:
        """World pose of the robot frame at ``q`` as FCL takes it: the rotation as a unit
        quaternion ``[w, x, y, z]`` (Python floats) and the frame origin ``(3,)``.

        The one pose routine: :meth:`pose`, :meth:`origin` and every collision query derive from
        it.
        """
        d, x = self.dofs, q.tolist()
        if d == "xyz":
            return [1.0, 0.0, 0.0, 0.0], np.array(x[:3])
        if d == "xy":
            return [1.0, 0.0, 0.0, 0.0], np.array([x[0], x[1], self.z])
        if d == "xy-yaw":
            return [math.cos(0.5 * x[2]), 0.0, 0.0, math.sin(0.5 * x[2])], np.array([x[0], x[1], self.z])
        if d == "xyz-yaw":
            return [math.cos(0.5 * x[3]), 0.0, 0.0, math.sin(0.5 * x[3])], np.array(x[:3])
        if d == "se3":
            qx, qy, qz, qw = x[3:7]
            norm = math.sqrt(qx * qx + qy * qy + qz * qz + qw * qw)
            return [qw / norm, qx / norm, qy / norm, qz / norm], np.array(x[:3])
        return rpy_quaternion(x[3], x[4], x[5]), np.array(x[:3])

    def origin(self, q: np.ndarray) -> list[float]:
        """:meth:`placement`'s frame origin as three Python floats (what a sphere's segment check
        works in).
        """
        if self.planar:
            return [float(q[0]), float(q[1]), self.z]
        return q[:3].tolist()

    def translation(self, qs: np.ndarray) -> np.ndarray:
        """Frame origins for a stack of configurations: ``(m, n) -> (m, 3)``; for the spatial dofs
        a view of the first three columns (read it, do not write it).
        """
        qs = np.atleast_2d(qs)
        if self.dofs in PLANAR_DOFS:
            return np.column_stack([qs[:, 0], qs[:, 1], np.full(len(qs), self.z)])
        return qs[:, :3]

    def rotation_axes(self) -> np.ndarray:
        """The world axes the chart's rotation coordinates turn about: ``(r, 3)``, none for a
        robot that does not turn, ``z`` for yaw, ``x, y, z`` for ``se3`` (world-frame rotation
        vectors). The legacy ``xyz-rpy`` angles have no fixed axes (empty).
        """
        if self.dofs in ("xy-yaw", "xyz-yaw"):
            return np.array([[0.0, 0.0, 1.0]])
        if self.dofs == "se3":
            return np.eye(3)
        return np.empty((0, 3))

    def motion_bound(self, a: np.ndarray, b: np.ndarray) -> float:
        """Upper bound on how far any point of the robot moves along the segment ``a -> b`` (the
        space's interpolation of it).

        The translation moves every point by ``|dt|``; a turn through the angle ``theta`` about a
        fixed axis moves a point at most ``radius theta``. That is the motion along every
        geodesic here: the short arc in yaw, slerp for ``se3`` (``theta`` the rotation angle
        between the ends). Along the legacy linear rpy interpolation of ``R = Rz(y) Ry(p) Rx(r)``
        the world angular velocity is ``w = y' z + p' Rz y + r' Rz Ry x``, whose three axes are
        pairwise orthogonal but for the first and last (cosine ``-sin p``), so ``|w|^2 <= p'^2 +
        (|y'| + |r'|)^2`` at every point of the segment: up to 34 % below the sum of the three
        angle changes, and so that many fewer steps of conservative advancement.
        """
        # Python floats: numpy on a few 7-vectors costs more than a mesh robot's probe query.
        qa, qb, d = a.tolist(), b.tolist(), self.dofs
        if d in PLANAR_DOFS:
            dt = math.hypot(qb[0] - qa[0], qb[1] - qa[1])
        else:
            dt = math.hypot(qb[0] - qa[0], qb[1] - qa[1], qb[2] - qa[2])
        if d == "se3":
            dtheta = quaternion_angle(qa[3:7], qb[3:7])
        elif d in ("xy-yaw", "xyz-yaw"):
            i = _ROTATION_DOFS[d][0]
            dtheta = abs(wrap_angle(float(qb[i] - qa[i])))
        elif d == "xyz-rpy":
            r, p, y = (abs(qb[i] - qa[i]) for i in (3, 4, 5))
            dtheta = math.sqrt(p**2 + (y + r) ** 2)
        else:
            dtheta = 0.0
        return dt + self.radius * dtheta

    def widest(self) -> np.ndarray:
        """How wide the robot can be along each world axis, over every orientation its dofs allow:
        ``(3,) float``. Its exact extent for a robot that does not turn, the width of the cylinder
        it sweeps for yaw, its diameter for roll, pitch and yaw.
        """
        if self.mesh is None:
            return np.full(3, 2.0 * self.radius)
        v = self.mesh.vertices
        if self.dofs in ("xy", "xyz"):
            return v.max(axis=0) - v.min(axis=0)
        if self.dofs in ("xy-yaw", "xyz-yaw"):
            across = 2.0 * float(np.hypot(v[:, 0], v[:, 1]).max())
            return np.array([across, across, v[:, 2].max() - v[:, 2].min()])
        return np.full(3, 2.0 * self.radius)

    def body_meshes(self) -> tuple[trimesh.Trimesh, ...]:
        """The robot's shapes, each in its own frame, for drawing (:meth:`body_poses` places
        them): the mesh, an icosphere for a sphere, none for a point.
        """
        if self.mesh is not None:
            return (self.mesh,)
        if self.shape == "sphere":
            return (trimesh.creation.icosphere(subdivisions=2, radius=self.radius),)
        return ()

    def body_poses(self, q: np.ndarray) -> np.ndarray:
        """World pose of each of :meth:`body_meshes` at ``q``: ``(B, 4, 4)`` (one, the frame's)."""
        R, t = self.pose(q)
        T = np.eye(4)
        T[:3, :3], T[:3, 3] = R, t
        return T[None]

    def world_mesh(self, q: np.ndarray) -> trimesh.Trimesh:
        """The robot's body placed at ``q`` (a tiny icosphere for a point)."""
        meshes = self.body_meshes() or (trimesh.creation.icosphere(subdivisions=2, radius=1e-3),)
        return placed(meshes, self.body_poses(q))

    def describe(self) -> str:
        """One line about the robot, for summaries."""
        if self.mesh is not None:
            return f"mesh ({len(self.mesh.faces)} triangles, radius {self.radius:.3g}), dofs {self.dofs}"
        if self.shape == "sphere":
            return f"sphere (radius {self.radius:.3g}), dofs {self.dofs}"
        return f"point, dofs {self.dofs}"
