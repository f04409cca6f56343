"""Collision checking with python-fcl, in OMPL.app's parts.

* :mod:`~oirrt3d.collision.world`: the FCL layer (obstacles, the robot's body, world boxes, the
  solid parts), built once and shared;
* :mod:`~oirrt3d.collision.state`: state validity (surface query, then the inside tests);
* :mod:`~oirrt3d.collision.motion`: motion validators (capsule sweep, conservative advancement,
  the approximate discrete mode), each with a last-valid query;
* :mod:`~oirrt3d.collision.distance`: clearance, closest points, the clearance gradient;
* :mod:`~oirrt3d.collision.checker`: :class:`FCLChecker`, the :class:`~oirrt3d.validity.Checker`
  that puts them together.
"""

from oirrt3d.collision.checker import MOTION_MODES, FCLChecker
from oirrt3d.collision.distance import Contact, closest_point_on
from oirrt3d.collision.world import CollisionWorld

__all__ = ["MOTION_MODES", "CollisionWorld", "Contact", "FCLChecker", "closest_point_on"]
