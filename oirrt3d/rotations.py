"""Rotations, in one place: the scene format's roll-pitch-yaw, quaternions, rotation vectors and
axis-angle, on numpy and on Python floats.

States hold quaternions as OMPL does, ``(x, y, z, w)`` (w last): every function named
``quaternion_*`` or ``*_xyzw`` takes or gives that order. FCL and viser take ``(w, x, y, z)``; the
``wxyz`` functions are for handing a rotation to them, and :func:`to_wxyz` / :func:`to_xyzw` are
the only reorderings.
"""

from __future__ import annotations

import math

import numpy as np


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


def yaw_wxyz(angle: float) -> list[float]:
    """The quaternion ``(w, x, y, z)`` of a turn by ``angle`` about z, for FCL (Python floats)."""
    return [math.cos(0.5 * angle), 0.0, 0.0, math.sin(0.5 * angle)]


def rpy_quaternion(roll: float, pitch: float, yaw: float) -> list[float]:
    """:func:`rpy_matrix`'s rotation as a unit quaternion ``[w, x, y, z]`` in Python floats: what
    FCL takes directly (a rotation matrix costs a numpy array and more to hand over).
    """
    cr, sr = math.cos(0.5 * roll), math.sin(0.5 * roll)
    cp, sp = math.cos(0.5 * pitch), math.sin(0.5 * pitch)
    cy, sy = math.cos(0.5 * yaw), math.sin(0.5 * yaw)
    return [
        cr * cp * cy + sr * sp * sy,
        sr * cp * cy - cr * sp * sy,
        cr * sp * cy + sr * cp * sy,
        cr * cp * sy - sr * sp * cy,
    ]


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
    """Rotation of the quaternion ``(qx, qy, qz, qw)`` (w last, as in OMPL path files), normalised."""
    x, y, z, w = (np.asarray(q, dtype=float) / np.linalg.norm(q)).tolist()
    return wxyz_matrix([w, x, y, z])


def wxyz_transform(quat: list[float], t: list[float], points: list[list[float]]) -> list[list[float]]:
    """``R p + t`` for each of a few ``points`` (Python floats), ``R`` the rotation of the unit
    quaternion ``[w, x, y, z]``: :func:`wxyz_matrix` without numpy's per-call cost.
    """
    w, x, y, z = quat
    tx, ty, tz = t
    r00, r01, r02 = 1.0 - 2.0 * (y * y + z * z), 2.0 * (x * y - z * w), 2.0 * (x * z + y * w)
    r10, r11, r12 = 2.0 * (x * y + z * w), 1.0 - 2.0 * (x * x + z * z), 2.0 * (y * z - x * w)
    r20, r21, r22 = 2.0 * (x * z - y * w), 2.0 * (y * z + x * w), 1.0 - 2.0 * (x * x + y * y)
    return [
        [r00 * a + r01 * b + r02 * c + tx, r10 * a + r11 * b + r12 * c + ty, r20 * a + r21 * b + r22 * c + tz]
        for a, b, c in points
    ]


def wxyz_matrix(quat: list[float]) -> np.ndarray:
    """Rotation matrix ``(3, 3)`` of a unit quaternion ``[w, x, y, z]`` given as Python floats
    (the form :meth:`oirrt3d.robot.Robot.placement` hands to FCL).
    """
    w, x, y, z = quat
    return np.array(
        [
            [1.0 - 2.0 * (y * y + z * z), 2.0 * (x * y - z * w), 2.0 * (x * z + y * w)],
            [2.0 * (x * y + z * w), 1.0 - 2.0 * (x * x + z * z), 2.0 * (y * z - x * w)],
            [2.0 * (x * z - y * w), 2.0 * (y * z + x * w), 1.0 - 2.0 * (x * x + y * y)],
        ]
    )


def quaternion_multiply(p: np.ndarray, q: np.ndarray) -> np.ndarray:
    """Hamilton products ``p q`` of ``(..., 4)`` quaternions ``(x, y, z, w)``."""
    px, py, pz, pw = np.moveaxis(np.asarray(p, dtype=float), -1, 0)
    qx, qy, qz, qw = np.moveaxis(np.asarray(q, dtype=float), -1, 0)
    return np.stack(
        [
            pw * qx + px * qw + py * qz - pz * qy,
            pw * qy - px * qz + py * qw + pz * qx,
            pw * qz + px * qy - py * qx + pz * qw,
            pw * qw - px * qx - py * qy - pz * qz,
        ],
        axis=-1,
    )


def rotation_vector_quaternion(v: np.ndarray) -> np.ndarray:
    """Unit quaternions ``(x, y, z, w)`` of rotation vectors ``(..., 3)`` (axis times angle)."""
    v = np.asarray(v, dtype=float)
    angle = np.linalg.norm(v, axis=-1, keepdims=True)
    half = 0.5 * angle
    # sin(half) / angle, with its limit 1/2 at zero
    scale = np.where(angle > 1e-12, np.sin(half) / np.where(angle > 1e-12, angle, 1.0), 0.5 - angle**2 / 48.0)
    return np.concatenate([v * scale, np.cos(half)], axis=-1)


def quaternion_rotation_vector(q: np.ndarray) -> np.ndarray:
    """Rotation vectors ``(..., 3)`` of unit quaternions ``(..., 4)``, angles in ``[0, pi]``."""
    q = np.asarray(q, dtype=float)
    q = np.where(q[..., 3:] < 0, -q, q)
    s = np.linalg.norm(q[..., :3], axis=-1, keepdims=True)
    angle = 2.0 * np.arctan2(s, q[..., 3:])
    scale = np.where(s > 1e-12, angle / np.where(s > 1e-12, s, 1.0), 2.0)
    return q[..., :3] * scale


def rotation_angles(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Rotation angles in ``[0, pi]`` between unit quaternions ``(..., 4)``: ``2 acos |a . b|``,
    computed as ``4 atan2(|a - s b|, |a + s b|)`` with ``s`` the sign of ``a . b``, which keeps its
    precision for small angles (``acos`` near 1 loses half the digits).
    """
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    flip = np.einsum("...i,...i->...", a, b) < 0
    # For a flipped b, a - (-b) and a + (-b) are a + b and a - b to the bit (IEEE subtraction
    # adds the negation), so the two squared norms swap instead of b being negated.
    minus, plus = a - b, a + b
    mm, pp = np.einsum("...i,...i->...", minus, minus), np.einsum("...i,...i->...", plus, plus)
    return 4.0 * np.arctan2(np.sqrt(np.where(flip, pp, mm)), np.sqrt(np.where(flip, mm, pp)))


def quaternion_angle(a: list[float], b: list[float]) -> float:
    """:func:`rotation_angles` of two quaternions given as Python floats (numpy costs more on one
    pair), written out term by term: the same operations in the same order, so the same bits.
    """
    a0, a1, a2, a3 = a
    b0, b1, b2, b3 = b
    if a0 * b0 + a1 * b1 + a2 * b2 + a3 * b3 < 0:
        b0, b1, b2, b3 = -b0, -b1, -b2, -b3
    return 4.0 * half_turns(a0, a1, a2, a3, b0, b1, b2, b3)


def half_turns(a0: float, a1: float, a2: float, a3: float, b0: float, b1: float, b2: float, b3: float) -> float:
    """``atan2(|a - b|, |a + b|)`` for quaternions already on the same side (``a . b >= 0``)."""
    minus = math.sqrt((a0 - b0) ** 2 + (a1 - b1) ** 2 + (a2 - b2) ** 2 + (a3 - b3) ** 2)
    plus = math.sqrt((a0 + b0) ** 2 + (a1 + b1) ** 2 + (a2 + b2) ** 2 + (a3 + b3) ** 2)
    return math.atan2(minus, plus)


def slerp(a: list[float], b: list[float], t: float) -> list[float]:
    """The slerp of two unit quaternions (Python floats) at ``t``, the shorter way: what
    :meth:`~oirrt3d.space.SO3Space.interpolate` gives for one pair.
    """
    a0, a1, a2, a3 = a
    b0, b1, b2, b3 = b
    if a0 * b0 + a1 * b1 + a2 * b2 + a3 * b3 < 0:
        b0, b1, b2, b3 = -b0, -b1, -b2, -b3
    omega = 0.5 * (4.0 * half_turns(a0, a1, a2, a3, b0, b1, b2, b3))  # the angle between a and b on S^3
    sin_omega = math.sin(omega)
    if sin_omega < 1e-9:
        wa, wb = 1.0 - t, t
    else:
        wa, wb = math.sin((1.0 - t) * omega) / sin_omega, math.sin(t * omega) / sin_omega
    q0, q1, q2, q3 = wa * a0 + wb * b0, wa * a1 + wb * b1, wa * a2 + wb * b2, wa * a3 + wb * b3
    norm = math.sqrt(q0 * q0 + q1 * q1 + q2 * q2 + q3 * q3)
    return [q0 / norm, q1 / norm, q2 / norm, q3 / norm]


def to_wxyz(xyzw) -> np.ndarray:
    """Quaternions ``(..., 4)`` from the states' ``(x, y, z, w)`` to FCL's and viser's ``(w, x, y, z)``."""
    return np.asarray(xyzw, dtype=float)[..., [3, 0, 1, 2]]


def to_xyzw(wxyz) -> np.ndarray:
    """Quaternions ``(..., 4)`` from ``(w, x, y, z)`` to the states' ``(x, y, z, w)``."""
    return np.asarray(wxyz, dtype=float)[..., [1, 2, 3, 0]]


def unit_wxyz(xyzw: list[float]) -> list[float]:
    """A state's quaternion ``(x, y, z, w)`` (Python floats) normalised and in FCL's order
    ``[w, x, y, z]``, in floats: what a rigid body's placement hands to FCL.
    """
    qx, qy, qz, qw = xyzw
    norm = math.sqrt(qx * qx + qy * qy + qz * qz + qw * qw)
    return [qw / norm, qx / norm, qy / norm, qz / norm]


def matrix_xyzw(R: np.ndarray) -> np.ndarray:
    """The unit quaternion ``(x, y, z, w)`` of a rotation matrix ``(3, 3)``, ``w >= 0``: Shepperd's
    method, from the largest of the four squared components, so it keeps its precision at every
    rotation (no detour through angles, which lose it near gimbal lock).
    """
    R = np.asarray(R, dtype=float)
    trace = R[0, 0] + R[1, 1] + R[2, 2]
    squares = [1.0 + trace, 1.0 + R[0, 0] - R[1, 1] - R[2, 2], 1.0 - R[0, 0] + R[1, 1] - R[2, 2],
               1.0 - R[0, 0] - R[1, 1] + R[2, 2]]  # fmt: skip  # 4 w^2, 4 x^2, 4 y^2, 4 z^2
    k = int(np.argmax(squares))
    s = 2.0 * math.sqrt(max(squares[k], 0.0))  # 4 times the largest component
    if k == 0:
        q = [(R[2, 1] - R[1, 2]) / s, (R[0, 2] - R[2, 0]) / s, (R[1, 0] - R[0, 1]) / s, s / 4.0]
    elif k == 1:
        q = [s / 4.0, (R[0, 1] + R[1, 0]) / s, (R[0, 2] + R[2, 0]) / s, (R[2, 1] - R[1, 2]) / s]
    elif k == 2:
        q = [(R[0, 1] + R[1, 0]) / s, s / 4.0, (R[1, 2] + R[2, 1]) / s, (R[0, 2] - R[2, 0]) / s]
    else:
        q = [(R[0, 2] + R[2, 0]) / s, (R[1, 2] + R[2, 1]) / s, s / 4.0, (R[1, 0] - R[0, 1]) / s]
    out = np.array(q) / np.linalg.norm(q)
    return -out if out[3] < 0 else out


def cross_matrix(axis: np.ndarray) -> np.ndarray:
    """``K`` with ``K v = axis x v``: a turn by ``theta`` about a unit axis is
    ``I + sin(theta) K + (1 - cos(theta)) K^2`` (Rodrigues).
    """
    x, y, z = np.asarray(axis, dtype=float)
    return np.array([[0.0, -z, y], [z, 0.0, -x], [-y, x, 0.0]])


def rigid_transform(value, name: str) -> np.ndarray:
    """``value`` as a ``(4, 4)`` rigid transform (an orthonormal rotation and a translation);
    ValueError naming ``name`` otherwise.
    """
    T = np.asarray(value, dtype=float)
    if np.shape(T) != (4, 4) or not np.allclose(T[:3, :3] @ T[:3, :3].T, np.eye(3), atol=1e-6):
        raise ValueError(f"{name}: expected a (4, 4) rigid transform (an orthonormal rotation)")
    return T
