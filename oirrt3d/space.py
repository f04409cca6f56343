"""State spaces, OMPL's decomposition: a bounded weighted real vector space, SO(2), SO(3) and
compound spaces of them (SE(2) = R^2 x SO(2); SE(3) = R^3 x SO(3), its own class), all under one
name here; each lives in its own module of :mod:`oirrt3d.spaces` (a car's curves in
:mod:`oirrt3d.kinds.car_space`).

A state is always a flat float vector of :attr:`StateSpace.dimension` coordinates: angles in
radians in ``[-pi, pi)`` for SO(2), unit quaternions ``(x, y, z, w)`` (w last, OMPL's ``.path``
order) for SO(3). Everything above this module goes through a space's methods (distance,
interpolate, sample, chart) and never does arithmetic on states itself, so the planners and
optimisers run on any of them. Every space is immutable, so any number of threads may share one.

Metrics are OMPL's: SO(2)'s distance is the shorter arc, SO(3)'s the rotation angle between two
rotations (``q`` and ``-q`` are the same rotation), a compound space's the weighted *sum* of its
components' distances, so a path's cost here equals OMPL's for the same weights (OMPL's SO(3)
distance is half the rotation angle, so OMPL's SO(3) weight is twice ours).
"""

from __future__ import annotations

from oirrt3d.spaces.base import MAX_BOUND, TWO_PI, StateSpace, as_vector, wrap_angle
from oirrt3d.spaces.compound import CompoundSpace
from oirrt3d.spaces.real import ConfigurationSpace
from oirrt3d.spaces.rigid import is_rigid_body, r3_so2_space, se2_space, se3_space
from oirrt3d.spaces.se3 import SE3Space
from oirrt3d.spaces.so2 import SO2Space
from oirrt3d.spaces.so3 import SO3Space, normalise_quaternion

__all__ = [
    "MAX_BOUND",
    "TWO_PI",
    "CompoundSpace",
    "ConfigurationSpace",
    "SE3Space",
    "SO2Space",
    "SO3Space",
    "StateSpace",
    "as_vector",
    "is_rigid_body",
    "normalise_quaternion",
    "r3_so2_space",
    "se2_space",
    "se3_space",
    "wrap_angle",
]
