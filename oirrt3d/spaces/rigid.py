"""The rigid bodies' spaces, as OMPL has them: SE(2), SE(3) and R^3 x SO(2), weighted."""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from oirrt3d.spaces.base import StateSpace, as_vector
from oirrt3d.spaces.compound import CompoundSpace
from oirrt3d.spaces.real import ConfigurationSpace
from oirrt3d.spaces.se3 import SE3Space
from oirrt3d.spaces.so2 import SO2Space
from oirrt3d.spaces.so3 import SO3Space


def se2_space(lower: ArrayLike, upper: ArrayLike, weights: ArrayLike | None = None) -> CompoundSpace:
    """SE(2) = R^2 x SO(2), states ``(x, y, yaw)``: ``weights = (wx, wy, w_yaw)``, default ones."""
    return _rigid(lower, upper, weights, 2, SO2Space)


def se3_space(lower: ArrayLike, upper: ArrayLike, weights: ArrayLike | None = None) -> SE3Space:
    """SE(3) = R^3 x SO(3), states ``(x, y, z, qx, qy, qz, qw)``: ``weights = (wx, wy, wz,
    w_rot)``, default ones; ``w_rot`` is the cost of one radian of rotation.
    """
    translation, rotation = _parts(lower, upper, weights, 3, SO3Space)
    return SE3Space(translation, rotation)


def r3_so2_space(lower: ArrayLike, upper: ArrayLike, weights: ArrayLike | None = None) -> CompoundSpace:
    """R^3 x SO(2), states ``(x, y, z, yaw)``: ``weights = (wx, wy, wz, w_yaw)``, default ones."""
    return _rigid(lower, upper, weights, 3, SO2Space)


def is_rigid_body(space: StateSpace) -> bool:
    """Whether ``space`` moves one rigid body as OMPL's SE(2), SE(3) and R^3 x SO(2) do: a
    translation of 3 coordinates and one rotation, or of 2 and a turn in the plane, as
    :func:`se2_space`, :func:`se3_space` and :func:`r3_so2_space` build (an arm's joints, a mobile
    base with joints, boxes with roll, pitch, yaw coordinates and R^2 x SO(3) are not).
    """
    if not isinstance(space, CompoundSpace) or len(space.components) != 2:
        return False
    translation, rotation = space.components
    if type(translation) is not ConfigurationSpace:
        return False
    return (translation.dimension == 3 and isinstance(rotation, (SO2Space, SO3Space))) or (
        translation.dimension == 2 and isinstance(rotation, SO2Space)
    )


def _parts(lower, upper, weights, n: int, rotation):
    w = np.ones(n + 1) if weights is None else as_vector(weights, n + 1, "weights")
    if np.any(w <= 0):
        raise ValueError(f"weights: expected positive numbers, got {w.tolist()}")
    translation = ConfigurationSpace(as_vector(lower, n, "lower"), as_vector(upper, n, "upper"), w[:n])
    return translation, rotation(float(w[n]))


def _rigid(lower, upper, weights, n: int, rotation) -> CompoundSpace:
    return CompoundSpace(list(_parts(lower, upper, weights, n, rotation)))
