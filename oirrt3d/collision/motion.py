"""Motion validators: is the segment between two configurations free?

A segment is certified, never sampled, unless the approximate mode is asked for:

* :class:`CapsuleMotion`: a translating point or sphere sweeps a capsule, one exact FCL query
  (and, for a batch of segments, a numpy broad phase first): the fast path;
* :class:`CertifiedMotion`: any body of parts, by conservative advancement
  (:mod:`oirrt3d.collision.advancement`) after a few probe states; :class:`RigidAdvancing` is a
  rigid robot as a body of one part (an arm's is in :mod:`oirrt3d.collision.arm`), and
  :class:`RigidSpheres` a cheaper certificate tried before its advancement;
* :class:`DiscreteMotion`: states ``resolution`` apart (approximate; it can step over thin walls).

(The last-valid query is a bisection over these checks: :func:`oirrt3d.validity.bisect_last_valid`.)

Each assumes both ends inside the bounds (the checker tests that first).
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable

import fcl
import numpy as np

from oirrt3d.collision.advancement import Advancing, advance
from oirrt3d.collision.distance import Clearance
from oirrt3d.collision.sphere_kernels import rigid_bounds
from oirrt3d.collision.spheres import ObstacleBoxes, mesh_cover
from oirrt3d.collision.state import StateValidity
from oirrt3d.collision.world import built, fcl_distance
from oirrt3d.space import StateSpace

PROBES = (0.5, 0.25, 0.75)
"""Where a segment is probed with state checks, in bisection order, between its ends and
conservative advancement."""

MAX_PIECES = 1024
"""A segment that would need more cuts than this goes to the reference advancement at once."""

MAX_EXACT = 8
"""FCL distances :class:`RigidSpheres` may ask per segment before it leaves the segment to the
reference advancement."""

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


class CertifiedMotion:
    """Segments certified by conservative advancement (:func:`~oirrt3d.collision.advancement.advance`),
    for any body of parts: the ends, a few probe states, then the advancement.

    Parameters
    ----------
    space : StateSpace
    collides : callable
        ``q -> bool``, the body's state check (inside the bounds).
    ends_free : callable
        ``(a, b) -> bool``, what the body tests at the ends first.
    body : Advancing
    certify : callable, optional
        ``(a, b) -> bool``, a cheaper certificate tried before the advancement (after the ends
        and probes): True only where the advancement would find the segment free too; where it
        cannot say, the advancement decides.
    """

    batched = False

    def __init__(
        self,
        space: StateSpace,
        collides: Callable[[np.ndarray], bool],
        ends_free: Callable[[np.ndarray, np.ndarray], bool],
        body: Advancing,
        certify: Callable[[np.ndarray, np.ndarray], bool] | None = None,
    ) -> None:
        self.space, self.collides, self.ends_free, self.body = space, collides, ends_free, body
        self.certify = certify

    def check(self, a: np.ndarray, b: np.ndarray) -> bool:
        """Is the motion from ``a`` to ``b`` (both inside the bounds) free?"""
        if not self.ends_free(a, b):
            return False
        # Most blocked segments are blocked at one of these: a state check there costs far less
        # than advancing to the contact.
        interpolate, collides = self.space.interpolate, self.collides
        for s in PROBES:
            if collides(interpolate(a, b, s)):
                return False
        if self.certify is not None and self.certify(a, b):
            return True
        return advance(self.body, a, b)


class RigidAdvancing:
    """A rigid robot as a body of one item (:class:`~oirrt3d.collision.advancement.Advancing`):
    no point of it moves further than ``speed * |s1 - s0|`` between fractions ``s0`` and ``s1``
    (``speed`` = :meth:`~oirrt3d.robot.Robot.motion_bound` of the segment).
    """

    def __init__(self, state: StateValidity, clearance: Clearance, contact_tolerance: float) -> None:
        self.state, self.clearance, self.tolerance = state, clearance, contact_tolerance
        self._has_obstacles = len(state.world.obstacles) > 0
        self._a = self._b = np.zeros(0)
        self._q = self._a
        self._speed = 0.0

    def start(self, a: np.ndarray, b: np.ndarray) -> int:
        """One item, or none without obstacles or motion."""
        self._a, self._b, self._q = a, b, a
        self._speed = self.state.robot.motion_bound(a, b)
        return int(self._has_obstacles and self._speed > 0.0)

    def place(self, s: float) -> None:
        """The state at ``s``, placed when it is measured."""
        self._q = self.state.space.interpolate(self._a, self._b, s)

    def ahead(self, k: int, rest: float) -> float:
        """The clearance over the speed (the rigid body is far from no obstacle box)."""
        d = self.clearance.raw(self._q)
        return -1.0 if d <= self.tolerance else d / self._speed


class RigidSpheres:
    """A cheaper certificate for a mesh robot's segment among several obstacles: the
    ``certify`` of :class:`CertifiedMotion` (:class:`~oirrt3d.collision.FCLChecker`'s
    ``broad_phase="spheres"``).

    The robot's sphere cover (:mod:`oirrt3d.collision.spheres`) bounds its distance to each
    obstacle's box from below, in one compiled pass over several placements. Along a piece of the
    segment whose ends are at least ``d0`` and ``d1`` from an obstacle, and along which no point
    of the robot moves further than ``step``, every state is at least ``(d0 + d1 - step) / 2``
    from it. The whole segment is tried as one piece, then cut into pieces a quarter of a cover
    sphere's radius of motion long. An obstacle that some piece leaves within the margin is
    advanced over the span of those pieces on its own exact FCL distance (at most
    :data:`MAX_EXACT` queries a segment); past that budget, or within twice the margin, the
    certificate says nothing (False) and the reference advancement decides.

    True means every state of the segment keeps more than ``margin`` (twice the contact
    tolerance) from every obstacle, so the reference advancement, which stops only within the
    tolerance, finds it free too: the verdicts are the reference's (tested). The ends' inside
    tests (done before) settle the rest: without contact along the segment nothing passes from
    outside a solid to inside it.

    Threads: it moves its checker's FCL robot object, so it belongs to that checker's thread.

    Parameters
    ----------
    state : StateValidity
        The checker's state check: its world, robot and FCL objects (the robot's is moved).
    contact_tolerance : float
    """

    def __init__(self, state: StateValidity, contact_tolerance: float) -> None:
        self.state, self.robot = state, state.robot
        mesh = self.robot.mesh
        assert mesh is not None
        # one cover per robot, however often its world changes
        cover = built(self.robot, "cover", lambda _: mesh_cover(mesh))
        self._centres, self._radii = cover.centres, cover.radii
        # A piece's bound gives up half its step: a quarter of a sphere's radius certifies most
        # free segments, and more cuts cost little (they are one numpy pass).
        self.step = 0.25 * float(cover.radii.mean())
        boxes = ObstacleBoxes.of(state.world.obstacle_list)
        self._boxes = (boxes.rotations, boxes.centres, boxes.halves)
        self._objects = state.world.obstacles.objects
        self.margin = 2.0 * contact_tolerance + 1e-6

    def __call__(self, a: np.ndarray, b: np.ndarray) -> bool:
        """Is the segment ``a -> b`` (its ends free) certainly free?"""
        speed = self.robot.motion_bound(a, b)
        if speed <= 0.0:
            return True
        # The whole segment as one piece first: its two ends are already at hand, and a segment
        # in the open needs no more.
        (qa, ta), (qb, tb) = self.robot.placement(a), self.robot.placement(b)
        whole = self._short(np.array([qa, qb]), np.array([ta, tb]), speed)
        if not whole.any():
            return True
        pieces = math.ceil(speed / self.step)
        if pieces <= 1:
            return self._exact(a, b, speed, whole)
        if pieces > MAX_PIECES:
            return False
        states = self.state.space.interpolate(a, b, np.linspace(0.0, 1.0, pieces + 1))
        short = self._short(*self.robot.placements(states), speed / pieces)
        return not short.any() or self._exact(a, b, speed, short)

    def _short(self, quats: np.ndarray, origins: np.ndarray, step: float) -> np.ndarray:
        """Which pieces between consecutive placements (``quats (m, 4)``, ``origins (m, 3)``),
        ``step`` long, the bounds leave within the margin of which obstacle: ``(m - 1, k) bool``.
        """
        d = np.empty((len(quats), len(self._objects)))
        rigid_bounds(quats, np.ascontiguousarray(origins), self._centres, self._radii, *self._boxes, d)
        return d[:-1] + d[1:] <= 2.0 * self.margin + step

    def _exact(self, a: np.ndarray, b: np.ndarray, speed: float, short: np.ndarray) -> bool:
        """The obstacles of ``short ((pieces, obstacles) bool)``, each advanced over the span of
        its short pieces on its own exact FCL distance: True when each keeps clear of the margin
        within :data:`MAX_EXACT` queries in all.
        """
        state, queries, stats = self.state, self.state.queries, self.state.stats
        interpolate, margin, pieces = state.space.interpolate, self.margin, len(short)
        asked = 0
        for k in np.flatnonzero(short.any(axis=0)).tolist():
            rows = np.flatnonzero(short[:, k])
            s, end = rows[0] / pieces, (rows[-1] + 1) / pieces
            while s < end:
                if asked == MAX_EXACT:
                    return False
                state.place(interpolate(a, b, s))
                exact = fcl_distance(queries.robot, self._objects[k], queries, stats)
                asked += 1
                if exact <= 2.0 * margin:
                    return False
                s += (exact - margin) / speed
        return True


class DiscreteMotion:
    """The approximate mode: the end, the start, then states ``resolution`` apart in order."""

    batched = False

    def __init__(self, space: StateSpace, collides: Callable[[np.ndarray], bool], resolution: float) -> None:
        self.space, self.collides, self.resolution = space, collides, resolution

    def check(self, a: np.ndarray, b: np.ndarray) -> bool:
        """Are the states along ``a -> b``, ``resolution`` apart, free?"""
        space, collides = self.space, self.collides
        steps = max(1, math.ceil(space.distance(a, b) / self.resolution))
        fractions = (1.0, 0.0, *(np.arange(1, steps) / steps))
        return not any(collides(space.interpolate(a, b, s)) for s in fractions)
