"""SE(3) = R^3 x SO(3), a rigid body's pose ``(x, y, z, qx, qy, qz, qw)``, as its own space: the
compound space's metric and geodesics, fused into fewer calls for the planners' hot paths.
"""

from __future__ import annotations

import math

import numpy as np

from oirrt3d.rotations import quaternion_angle, rotation_angles, slerp
from oirrt3d.spaces.compound import CompoundSpace
from oirrt3d.spaces.real import ConfigurationSpace
from oirrt3d.spaces.so3 import SO3Space


class SE3Space(CompoundSpace):
    """SE(3): a position box (R^3) then a rotation (SO(3)), with the compound space's weights.

    Parameters
    ----------
    translation : ConfigurationSpace
        Three coordinates.
    rotation : SO3Space
    weights : (2,) float, optional
        The two components' weights, default ones.

    One state's interpolation runs in Python floats in one call, and distances in fewer numpy
    calls, with the same operations in the same order as the components', so the same states
    and distances to the last bit (tested against :class:`CompoundSpace` of the same parts).
    """

    __slots__ = ("_scales", "_box_weights")
    _scales: tuple[float, float, float]  # the two components' weights, then SO(3)'s own
    _box_weights: np.ndarray  # the box's weights

    def __init__(self, translation: ConfigurationSpace, rotation: SO3Space, weights=None) -> None:
        if type(translation) is not ConfigurationSpace or translation.dimension != 3 or type(rotation) is not SO3Space:
            raise ValueError("SE3Space: expected a 3-D ConfigurationSpace and an SO3Space")
        super().__init__([translation, rotation], weights)
        ws = self.component_weights
        object.__setattr__(self, "_scales", (ws[0], ws[1], rotation.weight))
        object.__setattr__(self, "_box_weights", translation.weights)

    def __repr__(self) -> str:
        box, rotation = self.components
        return f"SE3Space({box!r}, {rotation!r}, weights={list(self.component_weights)})"

    def distance(self, a: np.ndarray, b: np.ndarray) -> float:
        """The compound distance in one call: the translation's dot product in numpy, as the
        box computes it (BLAS may order its sum otherwise than Python), the angle in floats.
        """
        w0, w1, w_rotation = self._scales
        v = self._box_weights * (b[:3] - a[:3])
        angle = quaternion_angle(a[3:].tolist(), b[3:].tolist())
        return w0 * math.sqrt(float(v @ v)) + w1 * (w_rotation * angle)

    def distances(self, a: np.ndarray, b: np.ndarray) -> np.ndarray:
        """The compound distances of stacks: the components' numpy operations in their order,
        without the calls around them (the nearest-neighbour refinement's hot case).
        """
        a, b = np.asarray(a), np.asarray(b)
        w0, w1, w_rotation = self._scales
        v = self._box_weights * (b[..., :3] - a[..., :3])
        angles = rotation_angles(a[..., 3:], b[..., 3:])
        return w0 * np.sqrt(np.einsum("...i,...i->...", v, v)) + w1 * (w_rotation * angles)

    def interpolate(self, a: np.ndarray, b: np.ndarray, t) -> np.ndarray:
        """Straight in the position, slerp in the rotation; one state in Python floats."""
        if isinstance(t, float) and a.ndim == 1 and b.ndim == 1:  # the hot case, one state
            x0, x1, x2, *r = a.tolist()
            y0, y1, y2, *s = b.tolist()
            return np.array([x0 + t * (y0 - x0), x1 + t * (y1 - x1), x2 + t * (y2 - x2), *slerp(r, s, t)])
        return super().interpolate(a, b, t)
