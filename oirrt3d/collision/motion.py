"""Motion validators: is the straight segment between two configurations free, and how far along
it does it stay free?

A segment is certified, never sampled, unless the approximate mode is asked for:

* :class:`CapsuleMotion`: a translating point or sphere sweeps a capsule, one exact FCL query
  (and, for a batch of segments, a numpy broad phase first);
* :class:`AdvancementMotion`: a mesh robot is moved by conservative advancement, bounding how far
  any of its points moves (:meth:`~oirrt3d.robot.Robot.motion_bound`) against the clearance;
* :class:`DiscreteMotion`: states ``resolution`` apart (approximate; it can step over thin walls).

(The last-valid query is a bisection over these checks: :func:`oirrt3d.validity.bisect_last_valid`.)

Each assumes both ends inside the bounds (:class:`~oirrt3d.collision.FCLChecker` tests that) and
needs one inside test only, at the start: with no surface contact along the motion, every part of
the robot stays on the side of each surface where it starts.
"""

from __future__ import annotations

import math
import time

import fcl
import numpy as np

from oirrt3d.collision.distance import Clearance
from oirrt3d.collision.state import StateValidity

PROBES = (0.5, 0.25, 0.75)
"""Where a segment is probed with state checks before conservative advancement, bisection
order (a rigid body's end first, which an arm's check has tested already): most blocked
segments are blocked at one of these, and a state check costs far less than advancing to the
contact."""

_IDENTITY = (1.0, 0.0, 0.0, 0.0)  # a quaternion (w, x, y, z)


def capsule_pose(pa: list[float], pb: list[float]) -> tuple[float, list[float], np.ndarray]:
    """The capsule a sphere sweeps from ``pa`` to ``pb`` (Python floats): its length, the unit
    quaternion ``(w, x, y, z)`` turning local z onto its axis, and its centre ``(3,)``.

    A capsule is symmetric end for end, so z is turned onto whichever of ``±(pb - pa)`` points
    up: that keeps ``1 + u_z >= 1`` and the half-angle formula free of cancellation.
    """
    (ax, ay, az), (bx, by, bz) = pa, pb
    dx, dy, dz = bx - ax, by - ay, bz - az
    length = math.sqrt(dx * dx + dy * dy + dz * dz)
    if length > 0:
        signed = -length if dz < 0 else length
        ux, uy, w = dx / signed, dy / signed, 1.0 + dz / signed
        norm = math.sqrt(2.0 * w)
        quat = [w / norm, -uy / norm, ux / norm, 0.0]
    else:
        quat = list(_IDENTITY)
    return length, quat, np.array([0.5 * (ax + bx), 0.5 * (ay + by), 0.5 * (az + bz)])


def capsule_poses(pa: np.ndarray, pb: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """:func:`capsule_pose` of the rows of ``pa, pb (m, 3)``, vectorised for batches (the same
    operations, so the same poses to the last bit; tested): ``length (m,)``, ``quat (m, 4)``,
    ``centre (m, 3)``.
    """
    d = pb - pa
    length = np.sqrt(d[:, 0] * d[:, 0] + d[:, 1] * d[:, 1] + d[:, 2] * d[:, 2])
    signed = np.where(d[:, 2] < 0, -length, length)
    safe = np.where(signed == 0, 1.0, signed)
    ux, uy, w = d[:, 0] / safe, d[:, 1] / safe, 1.0 + d[:, 2] / safe
    norm = np.sqrt(2.0 * w)
    quat = np.stack([w / norm, -uy / norm, ux / norm, np.zeros(len(d))], axis=1)
    quat[length == 0] = _IDENTITY
    centre = np.stack([0.5 * (pa[:, 0] + pb[:, 0]), 0.5 * (pa[:, 1] + pb[:, 1]), 0.5 * (pa[:, 2] + pb[:, 2])], axis=1)
    return length, quat, centre


class CapsuleMotion:
    """Segments of a point or sphere robot (which does not turn, or whose turns do not matter)."""

    batched = True
    """:meth:`check_many` is several times cheaper per segment than :meth:`check`."""

    def __init__(self, state: StateValidity) -> None:
        self.state, self.world, self.queries = state, state.world, state.queries
        self.robot = state.robot
        self._origin, self._solids = state.robot.origin, state.world.solids
        self._has_solids = bool(self._solids)
        self._has_obstacles, self._collide = len(state.world.obstacles) > 0, state.world.obstacles.collide
        self._lower2 = np.concatenate([state.space.lower, state.space.lower])  # bounds of rows (a | b)
        self._upper2 = np.concatenate([state.space.upper, state.space.upper])

    def check(self, a: np.ndarray, b: np.ndarray) -> bool:
        """Is the capsule from the robot at ``a`` to the robot at ``b`` free?"""
        pa = self._origin(a)
        if self._has_solids and self._solids.contain_point(pa):
            return False
        return not self._has_obstacles or not self._sweep_hits(pa, self._origin(b))

    def _place(self, length: float, quat: list[float], centre: np.ndarray) -> None:
        # A quaternion and a translation set separately cost a third of building a Transform.
        capsule, obj = self.queries.capsule, self.queries.capsule_object
        capsule.lz = length
        capsule.computeLocalAABB()
        obj.setQuatRotation(quat)
        obj.setTranslation(centre)

    def _sweep_hits(self, pa: list[float], pb: list[float]) -> bool:
        self._place(*capsule_pose(pa, pb))
        r = self.world.body.reach
        lo = [min(pa[0], pb[0]) - r, min(pa[1], pb[1]) - r, min(pa[2], pb[2]) - r]
        hi = [max(pa[0], pb[0]) + r, max(pa[1], pb[1]) + r, max(pa[2], pb[2]) + r]
        return self._collide(self.queries.capsule_object, lo, hi, self.queries, self.state.stats)

    def check_many(self, a: np.ndarray, b: np.ndarray) -> np.ndarray:
        """``(m, n), (m, n) -> (m,) bool``, bounds included: :meth:`check` of every row.

        The bounds, inside tests and a broad phase (each capsule's box against the obstacles'
        boxes) are computed for all rows at once; FCL gets only the overlapping pairs, one direct
        query each, placing each capsule as :meth:`check` does.
        """
        ab = np.concatenate([a, b], axis=1)
        ok = np.all((ab >= self._lower2) & (ab <= self._upper2), axis=1)
        pa, pb = self.robot.translation(a), self.robot.translation(b)
        world = self.world
        if world.solids:
            ok &= ~world.solids.contain_points(pa, ok)
        if not len(world.obstacles):
            return ok
        r = world.body.reach
        low_neg_high = np.concatenate([np.minimum(pa, pb) - r, -r - np.maximum(pa, pb)], axis=1)
        overlap = world.obstacles.overlapping(low_neg_high)
        overlap &= ok[:, None]
        rows = np.flatnonzero(overlap.any(axis=1))
        if len(rows):
            length, quat, centre = capsule_poses(pa[rows], pb[rows])
            self._hits(rows.tolist(), length.tolist(), quat.tolist(), centre, np.nonzero(overlap[rows]), ok)
        return ok

    def _hits(
        self,
        rows: list[int],
        length: list[float],
        quat: list[list[float]],
        centre: np.ndarray,
        pairs: tuple[np.ndarray, ...],
        ok: np.ndarray,
    ) -> None:
        """Set ``ok[rows[j]] = False`` for each capsule ``j`` (its pose: ``length``, ``quat``,
        ``centre``) that touches one of its candidate obstacles, given as the pairs
        ``(j, obstacle)`` in order of ``j``: one loop in Python floats, since per pair it is the
        Python around the FCL call that costs, not the call.
        """
        queries, stats = self.queries, self.state.stats
        obj, objects = queries.capsule_object, self.world.obstacles.objects
        request, result = queries.request, queries.result
        clock, backend = time.perf_counter, 0.0
        placed = blocked = -1
        for j, o in zip(pairs[0].tolist(), pairs[1].tolist(), strict=True):
            if j == blocked:
                continue
            if j != placed:
                self._place(length[j], quat[j], centre[j])
                placed = j
            t0 = clock()
            hit = fcl.collide(obj, objects[o], request, result)
            backend += clock() - t0
            if hit:
                result.contacts.clear()
                blocked = j
                ok[rows[j]] = False
        stats.backend_time += backend


class _OneByOne:
    """What the validators without a cheaper batch share: ``check_many`` is ``check`` row by row."""

    batched = False
    state: StateValidity

    def check(self, a: np.ndarray, b: np.ndarray) -> bool:  # pragma: no cover - each subclass has one
        raise NotImplementedError

    def check_many(self, a: np.ndarray, b: np.ndarray) -> np.ndarray:
        """:meth:`check` of every row, bounds included."""
        in_bounds = self.state.in_bounds
        return np.array([in_bounds(x) and in_bounds(y) and self.check(x, y) for x, y in zip(a, b, strict=True)])


class AdvancementMotion(_OneByOne):
    """Segments of a mesh robot, certified by conservative advancement.

    No point of the robot moves further than ``speed * |s1 - s0|`` between the states at
    fractions ``s0`` and ``s1`` (``speed`` = :meth:`~oirrt3d.robot.Robot.motion_bound` of the
    segment), so the clearance in between is at least ``(d0 + d1 - speed (s1 - s0)) / 2`` for
    clearances ``d0, d1`` at the two. An interval where that is at least half the contact
    tolerance is free (the half absorbs FCL's rounding); any other is split at its middle. A
    motion that brings the robot within ``contact_tolerance`` of an obstacle is reported blocked,
    so the check always ends.
    """

    def __init__(self, state: StateValidity, clearance: Clearance, contact_tolerance: float) -> None:
        self.state, self.clearance, self.robot = state, clearance, state.robot
        self.tolerance = contact_tolerance
        self._inside_tests, self._has_obstacles = state.world.inside_tests, len(state.world.obstacles) > 0

    def check(self, a: np.ndarray, b: np.ndarray) -> bool:
        """Is the motion of the mesh robot from ``a`` to ``b`` free?"""
        if self._inside_tests and self.state.inside_solid(a):
            return False
        return not self._has_obstacles or (self._probes_free(a, b) and self._advance(a, b))

    def _probes_free(self, a: np.ndarray, b: np.ndarray) -> bool:
        """Are a few states along ``a -> b`` free? An early way out: a state check is one
        collision query, advancement several distance queries, and slowest on blocked segments
        (it creeps up to the contact), most of which these states catch.
        """
        interpolate, collides = self.state.space.interpolate, self.state.collides
        for s in (1.0, *PROBES):
            if collides(interpolate(a, b, s)):
                return False
        return True

    def _advance(self, a: np.ndarray, b: np.ndarray) -> bool:
        speed = self.robot.motion_bound(a, b)  # largest displacement of any point over s in [0, 1]
        tol, space = self.tolerance, self.state.space

        def clearance(s: float) -> float:
            return self.clearance.raw(space.interpolate(a, b, s))

        d0 = clearance(0.0)
        if d0 <= tol:
            return False
        if speed == 0.0:
            return True
        d1 = clearance(1.0)
        if d1 <= tol:
            return False
        intervals = [(0.0, d0, 1.0, d1)]
        while intervals:
            s0, d0, s1, d1 = intervals.pop()
            if d0 + d1 - speed * (s1 - s0) >= tol:
                continue
            sm = 0.5 * (s0 + s1)
            dm = clearance(sm)
            if dm <= tol:
                return False
            intervals += ((sm, dm, s1, d1), (s0, d0, sm, dm))
        return True


class DiscreteMotion(_OneByOne):
    """The approximate mode: the end, the start, then states ``resolution`` apart in order."""

    def __init__(self, state: StateValidity, resolution: float) -> None:
        self.state, self.resolution = state, resolution

    def _steps(self, a: np.ndarray, b: np.ndarray) -> int:
        return max(1, math.ceil(self.state.space.distance(a, b) / self.resolution))

    def check(self, a: np.ndarray, b: np.ndarray) -> bool:
        """Are the states along ``a -> b``, ``resolution`` apart, free?"""
        space, collides, steps = self.state.space, self.state.collides, self._steps(a, b)
        fractions = (1.0, 0.0, *(np.arange(1, steps) / steps))
        return not any(collides(space.interpolate(a, b, s)) for s in fractions)
