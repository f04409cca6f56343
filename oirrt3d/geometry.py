"""Rotations: the scene format's roll-pitch-yaw, quaternions and axis-angle, on numpy and on floats."""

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
