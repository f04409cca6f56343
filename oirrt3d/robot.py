"""Robots: a shape (point, sphere or mesh) and the dofs that place its frame in the world."""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from functools import cached_property

import numpy as np
import trimesh

from oirrt3d.rotations import (
    matrix_to_rpy,
    matrix_xyzw,
    quaternion_angle,
    rpy_quaternion,
    unit_wxyz,
    wxyz_matrix,
    yaw_wxyz,
)
from oirrt3d.space import ConfigurationSpace, StateSpace, r3_so2_space, se2_space, se3_space, wrap_angle

SHAPES = ("point", "sphere", "mesh")


def _unturned(x: list[float]) -> list[float]:
    return [1.0, 0.0, 0.0, 0.0]


def _no_turn(a: list[float], b: list[float]) -> float:
    return 0.0


def _yaw(i: int) -> tuple[Callable, Callable]:
    """A yaw at coordinate ``i``: its quaternion and the turn along a segment (the short arc)."""

    def quaternion(x: list[float]) -> list[float]:
        return yaw_wxyz(x[i])

    def turn(a: list[float], b: list[float]) -> float:
        return abs(wrap_angle(float(b[i] - a[i])))

    return quaternion, turn


def _unturned_many(x: np.ndarray) -> np.ndarray:
    return np.tile([1.0, 0.0, 0.0, 0.0], (len(x), 1))


def _yaw_many(i: int) -> Callable[[np.ndarray], np.ndarray]:
    def quaternions(x: np.ndarray) -> np.ndarray:
        half = 0.5 * x[:, i]
        zero = np.zeros(len(x))
        return np.stack([np.cos(half), zero, zero, np.sin(half)], axis=1)

    return quaternions


def _se3_quaternions(x: np.ndarray) -> np.ndarray:
    qx, qy, qz, qw = x[:, 3], x[:, 4], x[:, 5], x[:, 6]
    norm = np.sqrt(qx * qx + qy * qy + qz * qz + qw * qw)
    return np.stack([qw / norm, qx / norm, qy / norm, qz / norm], axis=1)


def _rpy_quaternions(x: np.ndarray) -> np.ndarray:
    c, s = np.cos(0.5 * x[:, 3:6]), np.sin(0.5 * x[:, 3:6])
    (cr, cp, cy), (sr, sp, sy) = c.T, s.T
    return np.stack(
        [
            cr * cp * cy + sr * sp * sy,
            sr * cp * cy - cr * sp * sy,
            cr * sp * cy + sr * cp * sy,
            cr * cp * sy - sr * sp * cy,
        ],
        axis=1,
    )


def _se3_quaternion(x: list[float]) -> list[float]:
    return unit_wxyz(x[3:7])


def _se3_turn(a: list[float], b: list[float]) -> float:
    return quaternion_angle(a[3:7], b[3:7])


def _rpy_quaternion(x: list[float]) -> list[float]:
    return rpy_quaternion(x[3], x[4], x[5])


def _rpy_turn(a: list[float], b: list[float]) -> float:
    # see Robot.motion_bound: |w|^2 <= p'^2 + (|y'| + |r'|)^2 along the linear rpy interpolation
    r, p, y = (abs(b[i] - a[i]) for i in (3, 4, 5))
    return math.sqrt(p**2 + (y + r) ** 2)


@dataclass(frozen=True)
class Dofs:
    """What a dof string means: how a state's coordinates place the robot's frame.

    Attributes
    ----------
    name : str
    dimension : int
        Coordinates of a state, n.
    translation : int
        How many leading coordinates are the frame's position.
    weights : int
        How many weights the space takes (one per coordinate, but one for all of se3's rotation).
    rotation : tuple of int
        The coordinates that are angles (or the quaternion).
    planar : bool
        The frame stays at the robot's fixed height ``z``.
    turning : {"none", "yaw", "free"}
        What the dofs can turn the robot by: nothing, yaw about z, anything.
    axes : (r, 3) float
        The world axes the chart's rotation coordinates turn about (none for the legacy rpy
        angles, which have no fixed axes).
    space : callable(lower, upper, weights) -> StateSpace
    quaternion : callable(list of float) -> list of float
        A state's rotation as the unit quaternion ``[w, x, y, z]`` FCL takes.
    quaternions : callable((m, n) float) -> (m, 4) float
        The same for a stack of states, in numpy (the same formulas; tested equal row by row).
    turn : callable(list of float, list of float) -> float
        A bound on the rotation angle of the frame along the segment between two states (on the
        space's interpolation).
    """

    name: str
    dimension: int
    translation: int
    weights: int
    rotation: tuple[int, ...]
    planar: bool
    turning: str
    axes: tuple[tuple[float, float, float], ...]
    space: Callable[..., StateSpace]
    quaternion: Callable[[list[float]], list[float]]
    turn: Callable[[list[float], list[float]], float]
    quaternions: Callable[[np.ndarray], np.ndarray]


def _box(lower, upper, weights=None) -> StateSpace:
    return ConfigurationSpace(lower, upper, weights)


_Z = ((0.0, 0.0, 1.0),)
DOF_KINDS: dict[str, Dofs] = {
    d.name: d
    for d in (
        Dofs("xy", 2, 2, 2, (), True, "none", (), _box, _unturned, _no_turn, _unturned_many),
        Dofs("xyz", 3, 3, 3, (), False, "none", (), _box, _unturned, _no_turn, _unturned_many),
        Dofs("xy-yaw", 3, 2, 3, (2,), True, "yaw", _Z, se2_space, *_yaw(2), _yaw_many(2)),
        Dofs("xyz-yaw", 4, 3, 4, (3,), False, "yaw", _Z, r3_so2_space, *_yaw(3), _yaw_many(3)),
        Dofs("xyz-rpy", 6, 3, 6, (3, 4, 5), False, "free", (), _box, _rpy_quaternion, _rpy_turn, _rpy_quaternions),
        Dofs(
            "se3",
            7,
            3,
            4,
            (3, 4, 5, 6),
            False,
            "free",
            tuple(map(tuple, np.eye(3))),
            se3_space,
            _se3_quaternion,
            _se3_turn,
            _se3_quaternions,
        ),  # fmt: skip
    )
}
"""Every dof string a rigid robot takes: a box for ``xy``, ``xyz`` and the legacy ``xyz-rpy``
(angles interpolated linearly), R^2 x SO(2) for ``xy-yaw``, R^3 x SO(2) for ``xyz-yaw``, SE(3)
(x, y, z, qx, qy, qz, qw) for ``se3``."""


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

    @cached_property
    def kind(self) -> Dofs:
        """What :attr:`dofs` means (:data:`DOF_KINDS`)."""
        return DOF_KINDS[self.dofs]

    @property
    def dimension(self) -> int:
        """The configuration dimension n of the dofs."""
        return self.kind.dimension

    @property
    def planar(self) -> bool:
        """True when the frame moves in the plane at height ``z``."""
        return self.kind.planar

    @property
    def rotation_dofs(self) -> np.ndarray:
        """Indices of the configuration entries that are angles."""
        return np.array(self.kind.rotation, dtype=int)

    @property
    def sweeps_capsules(self) -> bool:
        """True when a segment's motion is the capsule the robot's sphere sweeps: a point or
        sphere, whose frame's origin moves in a straight line along the space's interpolation
        (so :class:`~oirrt3d.collision.motion.CapsuleMotion` certifies it in one query).
        """
        return self.mesh is None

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
        x, kind = q.tolist(), self.kind
        return kind.quaternion(x), np.array([x[0], x[1], self.z] if kind.planar else x[:3])

    def placements(self, qs: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """:meth:`placement` of each row of ``qs (m, n)`` in numpy: ``quaternions (m, 4)``
        (``w, x, y, z``) and ``origins (m, 3)``.
        """
        qs = np.atleast_2d(qs)
        return self.kind.quaternions(qs), self.translation(qs)

    def with_pose(self, q: np.ndarray, position, R: np.ndarray) -> np.ndarray:
        """The state ``q`` with its frame moved to ``position (3,)`` and turned to ``R (3, 3)``,
        as far as the dofs can follow: the plane's height stays, the yaw dofs take the yaw of
        ``R``, the position-only dofs keep no rotation.
        """
        q = np.array(q, dtype=float)
        p = np.asarray(position, dtype=float)
        kind = self.kind
        q[: kind.translation] = p[: kind.translation]
        if kind.turning == "yaw":
            q[kind.rotation[0]] = math.atan2(R[1, 0], R[0, 0])
        elif kind.name == "se3":
            q[3:7] = matrix_xyzw(R)
        elif kind.name == "xyz-rpy":
            q[3:6] = matrix_to_rpy(R)
        return q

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
        if self.planar:
            return np.column_stack([qs[:, 0], qs[:, 1], np.full(len(qs), self.z)])
        return qs[:, :3]

    def rotation_axes(self) -> np.ndarray:
        """The world axes the chart's rotation coordinates turn about: ``(r, 3)``, none for a
        robot that does not turn, ``z`` for yaw, ``x, y, z`` for ``se3`` (world-frame rotation
        vectors). The legacy ``xyz-rpy`` angles have no fixed axes (empty).
        """
        return np.array(self.kind.axes, dtype=float).reshape(-1, 3)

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
        qa, qb, kind = a.tolist(), b.tolist(), self.kind
        if kind.planar:
            dt = math.hypot(qb[0] - qa[0], qb[1] - qa[1])
        else:
            dt = math.hypot(qb[0] - qa[0], qb[1] - qa[1], qb[2] - qa[2])
        return dt + self.radius * kind.turn(qa, qb)

    def widest(self) -> np.ndarray:
        """How wide the robot can be along each world axis, over every orientation its dofs allow:
        ``(3,) float``. Its exact extent for a robot that does not turn, the width of the cylinder
        it sweeps for yaw, its diameter for roll, pitch and yaw.
        """
        if self.mesh is None:
            return np.full(3, 2.0 * self.radius)
        v = self.mesh.vertices
        if self.kind.turning == "none":
            return v.max(axis=0) - v.min(axis=0)
        if self.kind.turning == "yaw":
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
