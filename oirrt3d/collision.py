"""Certified state, segment and distance queries with python-fcl.

Three facts about FCL shape this module:

* FCL treats a triangle mesh as a surface. Obstacles are solid, so after the surface query each
  closed mesh gets an exact inside test of one point per connected part of the robot (and, for a
  closed mesh robot, of one point per part of each obstacle, the reverse case).
* A segment is certified, never sampled: a translating point or sphere sweeps a capsule, which is
  one exact query; a mesh robot is moved by conservative advancement, stepping by the clearance
  divided by a bound on how fast any of its points moves.
* FCL's nearest points are in local frames or in swapped order for some geometry pairs, so
  :meth:`FCLChecker.nearest` takes only FCL's distances, and its points only for the pairs where
  the tests show them right.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import fcl
import numpy as np
import trimesh

from oirrt3d.geometry import Solid, component_points
from oirrt3d.obstacles import Obstacle
from oirrt3d.problem import CheckStats
from oirrt3d.robot import Robot
from oirrt3d.space import ConfigurationSpace

MOTION_MODES = ("certified", "discrete")
# Where a mesh robot's segment is probed before advancement: the end, then bisection order.
_PROBES = (1.0, 0.5, 0.25, 0.75)
# Up to this many obstacles a single query tests the obstacles' boxes in Python floats and asks
# FCL about each overlapping one; beyond it FCL's broad phase does, whose Python callback per
# candidate pair costs more than a few dozen box tests.
_DIRECT_MAX = 32


@dataclass(frozen=True)
class Contact:
    """The closest pair of points between the robot and the obstacles, in world coordinates.

    Attributes
    ----------
    distance : float
        Clearance (> 0 when the configuration is collision-free).
    robot_point, obstacle_point : (3,) float
        Closest points on the robot and on the obstacle.
    normal : (3,) float
        Unit vector from ``obstacle_point`` to ``robot_point``: the direction that increases
        clearance.
    obstacle : int
        Index of the obstacle in the checker's obstacle list.
    """

    distance: float
    robot_point: np.ndarray
    obstacle_point: np.ndarray
    normal: np.ndarray
    obstacle: int


def _bvh(vertices: np.ndarray, faces: np.ndarray) -> fcl.BVHModel:
    model = fcl.BVHModel()
    model.beginModel(len(vertices), len(faces))
    model.addSubModel(np.ascontiguousarray(vertices, dtype=float), np.ascontiguousarray(faces, dtype=np.int32))
    model.endModel()
    return model


def _fcl_geometry(ob: Obstacle):
    if ob.kind == "box":
        return fcl.Box(*ob.size)
    if ob.kind == "sphere":
        return fcl.Sphere(ob.size[0])
    if ob.kind == "cylinder":
        return fcl.Cylinder(ob.size[0], ob.size[1])
    return _bvh(ob.mesh.vertices, ob.mesh.faces)


def _world_box(ob: Obstacle) -> list[float]:
    """Axis-aligned world bounds of the obstacle's exact geometry: ``[lower (3), upper (3)]``.

    Primitives from their size (their drawing meshes are inscribed tessellations, smaller than the
    shape), meshes from their vertices.
    """
    if ob.kind == "mesh":
        return ob.mesh.bounds.ravel().tolist()
    R, c = np.asarray(ob.rotation, dtype=float), np.asarray(ob.position, dtype=float)
    if ob.kind == "box":
        half = np.abs(R) @ (0.5 * np.asarray(ob.size))
    elif ob.kind == "sphere":
        half = np.full(3, ob.size[0])
    else:  # cylinder: radius, height along local z
        radius, h = ob.size[0], 0.5 * ob.size[1]
        axis = R[:, 2]
        half = np.abs(axis) * h + radius * np.sqrt(np.clip(1.0 - axis * axis, 0.0, None))
    return (c - half).tolist() + (c + half).tolist()


_IDENTITY = (1.0, 0.0, 0.0, 0.0)  # a quaternion (w, x, y, z)


def _z_to_quaternions(d: np.ndarray, length: np.ndarray) -> np.ndarray:
    """Unit quaternions ``(w, x, y, z)`` turning local z onto ``±d`` for the rows ``d (m, 3)`` of
    lengths ``length (m,)`` (identity where the length is 0): ``(m, 4)``.

    A capsule is symmetric end for end, so each row turns z onto whichever of ``d, -d`` points up:
    that keeps ``1 + u_z >= 1`` and the half-angle formula free of cancellation.
    """
    signed = np.where(d[:, 2] < 0, -length, length)
    u = np.divide(d, signed[:, None], out=np.zeros_like(d), where=signed[:, None] != 0)
    w = 1.0 + u[:, 2]
    q = np.zeros((len(d), 4))
    q[:, 0], q[:, 1], q[:, 2] = w, -u[:, 1], u[:, 0]
    q /= np.sqrt(2.0 * w)[:, None]
    q[length == 0] = _IDENTITY
    return q


class FCLChecker:
    """State, segment and clearance queries for a robot among obstacles.

    Parameters
    ----------
    space : ConfigurationSpace
    robot : Robot
    obstacles : list of Obstacle
    motion : {"certified", "discrete"}
        ``"certified"`` (default) never calls a segment valid when it touches an obstacle.
        ``"discrete"`` checks states spaced ``resolution`` apart: faster, approximate, and only
        used when asked for.
    resolution : float, optional
        State spacing (weighted distance) of the discrete mode; default 0.5 % of the extent.
    contact_tolerance : float, optional
        Conservative advancement (mesh robots) reports a collision when the robot comes closer than
        this to an obstacle; default 1e-4 of the world's bounding-box diagonal. States are
        checked exactly.
    """

    def __init__(
        self,
        space: ConfigurationSpace,
        robot: Robot,
        obstacles: list[Obstacle],
        motion: str = "certified",
        resolution: float | None = None,
        contact_tolerance: float | None = None,
    ) -> None:
        if motion not in MOTION_MODES:
            raise ValueError(f"motion: expected one of {MOTION_MODES}, got {motion!r}")
        self.space, self.robot, self.obstacles = space, robot, list(obstacles)
        self.motion = motion
        self.resolution = float(resolution) if resolution else 0.005 * space.extent
        self.stats = CheckStats()

        corners = np.vstack([robot.translation(space.lower), robot.translation(space.upper)])
        diagonal = float(np.linalg.norm(np.ptp(corners, axis=0))) + 2.0 * robot.radius
        self.contact_tolerance = float(contact_tolerance) if contact_tolerance else 1e-4 * max(diagonal, 1e-9)

        self._objects = [
            fcl.CollisionObject(_fcl_geometry(o), fcl.Transform(o.rotation, o.position)) for o in self.obstacles
        ]
        self._manager = fcl.DynamicAABBTreeCollisionManager()
        if self._objects:
            self._manager.registerObjects(self._objects)
            self._manager.setup()
        # World boxes of the obstacles (lower, upper), for the batched segment check's broad phase;
        # the margin keeps them conservative under rounding.
        self._object_boxes = np.array([_world_box(o) for o in self.obstacles]).reshape(-1, 6)
        self._box_margin = 1e-9 * max(1.0, float(np.abs(self._object_boxes).max(initial=0.0)))
        # (upper, -lower) of each box: a box (lo, hi) overlaps one when (lo, -hi) <= this, all six
        self._box_signs = np.concatenate([self._object_boxes[:, 3:], -self._object_boxes[:, :3]], axis=1)
        self._reach = robot.radius + self._box_margin  # half the side of a box around the robot's frame
        self._request = fcl.CollisionRequest()
        # Reused across queries: fcl.collide's return value is per call (the result's flag only
        # accumulates, and its contact list grows by one per hit, so each hit clears it), and a
        # distance result already at -inf keeps python-fcl from copying each query's nearest
        # points into it (fcl.distance returns the distance).
        self._result = fcl.CollisionResult()
        self._distance_request = fcl.DistanceRequest()
        self._distance_result = fcl.DistanceResult(-math.inf)
        boxes = [tuple(b) for b in self._object_boxes.tolist()]
        self._direct = list(zip(boxes, self._objects, strict=True)) if len(self._objects) <= _DIRECT_MAX else None
        self._single = self._objects[0] if len(self._objects) == 1 else None  # for distance queries

        if robot.shape == "mesh":
            self._robot_geom = _bvh(robot.mesh.vertices, robot.mesh.faces)
            self._robot_refs = component_points(robot.mesh)
            self._robot_solid = Solid(robot.mesh) if robot.solid else None
        else:
            # Radius 0 is fine for FCL spheres and capsules: a point, or a line segment.
            self._robot_geom = fcl.Sphere(robot.radius)
            self._robot_refs = np.zeros((1, 3))
            self._robot_solid = None
        self._robot_obj = fcl.CollisionObject(self._robot_geom, fcl.Transform())
        # One capsule, resized per segment: building FCL objects costs more than the query.
        self._capsule = fcl.Capsule(robot.radius, 1.0)
        self._capsule_obj = fcl.CollisionObject(self._capsule, fcl.Transform())
        self._lower, self._upper = space.lower.tolist(), space.upper.tolist()
        self._bounds2 = np.array([np.tile(space.lower, 2), np.tile(space.upper, 2)])  # for rows (a | b)

        solid_meshes = [i for i, o in enumerate(self.obstacles) if o.kind == "mesh" and o.solid]
        self._solids = [Solid(self.obstacles[i].mesh) for i in solid_meshes]
        self._solid_bounds = np.array([s_.lower.tolist() + s_.upper.tolist() for s_ in self._solids]).reshape(-1, 6)
        self._solid_boxes = [(s_.lower.tolist(), s_.upper.tolist()) for s_ in self._solids]
        # Points of the obstacles that could lie wholly inside a solid robot: not those of a part
        # wider along some axis than the robot can ever be (its boxes are exact, not padded).
        refs = [np.zeros((0, 3))]
        if self._robot_solid is not None:
            widest = robot.widest() + self._box_margin
            for o, box in zip(self.obstacles, self._object_boxes, strict=True):
                points = o.reference_points()
                if len(points) > 1 or np.all(box[3:] - box[:3] <= widest):
                    refs.append(points)
        self._obstacle_refs = np.vstack(refs)
        self._obstacle_ref_list = self._obstacle_refs.tolist()
        # Whether :meth:`_inside_solid` can ever find anything: without it a state's check is
        # its surface query alone, and needs no rotation matrix.
        self._inside_tests = bool(self._solids) or len(self._obstacle_refs) > 0

    @property
    def batched_motion_check(self) -> bool:
        """True when :meth:`check_motions` is much cheaper per segment than :meth:`check_motion`
        (point and sphere robots, certified mode), so planners may check segments in batches."""
        return self.motion == "certified" and self.robot.shape != "mesh"

    # ------------------------------------------------------------------ state checks
    def is_valid(self, q: np.ndarray) -> bool:
        """True when ``q`` is inside the bounds and the robot there touches no obstacle."""
        t0 = time.perf_counter()
        self.stats.state_checks += 1
        try:
            return self._in_bounds(q) and not self._state_collides(q)
        finally:
            self.stats.check_time += time.perf_counter() - t0

    def is_valid_many(self, qs: np.ndarray) -> np.ndarray:
        """``(m, n) -> (m,) bool``, the state check of every row."""
        return np.array([self.is_valid(q) for q in np.atleast_2d(qs)], dtype=bool)

    def _in_bounds(self, q: np.ndarray) -> bool:
        # Python floats: numpy's per-call overhead on a 3-vector is several times this loop.
        for x, lo, hi in zip(q.tolist(), self._lower, self._upper, strict=True):
            if not lo <= x <= hi:  # also False for NaN
                return False
        return True

    def _collide(self, obj: fcl.CollisionObject, lo: list[float], hi: list[float]) -> bool:
        """Does ``obj``, placed inside the box from ``lo`` to ``hi``, touch an obstacle?"""
        clock = time.perf_counter
        if self._direct is None:
            t0 = clock()
            data = fcl.CollisionData()
            self._manager.collide(obj, data, fcl.defaultCollisionCallback)
            self.stats.backend_time += clock() - t0
            return bool(data.result.is_collision)
        (lx, ly, lz), (hx, hy, hz) = lo, hi
        request, result, backend, hit = self._request, self._result, 0.0, False
        for (x0, y0, z0, x1, y1, z1), other in self._direct:
            if lx <= x1 and hx >= x0 and ly <= y1 and hy >= y0 and lz <= z1 and hz >= z0:
                t0 = clock()
                hit = fcl.collide(obj, other, request, result) > 0
                backend += clock() - t0
                if hit:
                    result.contacts.clear()
                    break
        self.stats.backend_time += backend
        return hit

    def _robot_box(self, t: np.ndarray) -> tuple[list[float], list[float]]:
        """A box around the robot with its frame at ``t``: every point is within ``radius``."""
        r = self._reach
        x, y, z = t.tolist()
        return [x - r, y - r, z - r], [x + r, y + r, z + r]

    def _place_robot(self, q: np.ndarray) -> np.ndarray:
        """Put the robot's FCL object at ``q``; returns the frame origin ``(3,)``."""
        quat, t = self.robot.placement(q)
        self._robot_obj.setQuatRotation(quat)
        self._robot_obj.setTranslation(t)
        return t

    def _state_collides(self, q: np.ndarray) -> bool:
        """Does the robot at ``q`` touch an obstacle's surface or lie inside a solid? (Leaves the
        robot's FCL object at ``q``.)"""
        if not self._objects:
            return False
        t = self._place_robot(q)
        if self._collide(self._robot_obj, *self._robot_box(t)):
            return True
        return self._inside_tests and self._inside_solid(*self.robot.pose(q))

    def _inside_solid(self, R: np.ndarray, t: np.ndarray) -> bool:
        """Is a robot part wholly inside a solid mesh obstacle, or an obstacle inside the robot?

        Only meaningful once the surface query found no contact.
        """
        if self.robot.shape != "mesh":  # a point or sphere: its centre is the frame's origin
            return self._point_in_solid(t)
        if self._solids:
            pts = self._robot_refs @ R.T + t
            lo, hi = pts.min(axis=0), pts.max(axis=0)
            near = np.flatnonzero(
                np.all(self._solid_bounds[:, :3] <= hi, axis=1) & np.all(self._solid_bounds[:, 3:] >= lo, axis=1)
            )
            for i in near:
                if self._solids[i].contains(pts).any():
                    return True
        if self._robot_solid is not None and len(self._obstacle_refs):
            # Only a point within the robot's reach of its frame can be inside it; most states
            # have none near, and skip the inside test's numpy.
            tx, ty, tz = t.tolist()
            reach2 = self._reach * self._reach
            near = [
                i
                for i, (x, y, z) in enumerate(self._obstacle_ref_list)
                if (x - tx) ** 2 + (y - ty) ** 2 + (z - tz) ** 2 <= reach2
            ]
            if near and self._robot_solid.contains((self._obstacle_refs[near] - t) @ R).any():
                return True
        return False

    def _point_in_solid(self, p: np.ndarray) -> bool:
        """The point or sphere robot's case: its centre inside a solid mesh (box test first)."""
        if not self._solids:
            return False
        x = p.tolist()
        for solid, (lo, hi) in zip(self._solids, self._solid_boxes, strict=True):
            if lo[0] <= x[0] <= hi[0] and lo[1] <= x[1] <= hi[1] and lo[2] <= x[2] <= hi[2]:
                if solid.contains(p[None])[0]:
                    return True
        return False

    def _points_in_solids(self, p: np.ndarray, rows: np.ndarray) -> np.ndarray:
        """:meth:`_point_in_solid` of the rows of ``p`` ``(m, 3)`` where ``rows`` (``(m,) bool``)
        is set: ``(m,) bool``, False elsewhere."""
        inside = np.zeros(len(p), dtype=bool)
        boxed = np.all(
            (p[:, None, :] >= self._solid_bounds[None, :, :3]) & (p[:, None, :] <= self._solid_bounds[None, :, 3:]),
            axis=2,
        )
        boxed &= rows[:, None]
        for s_ in np.flatnonzero(boxed.any(axis=0)).tolist():
            near = np.flatnonzero(boxed[:, s_] & ~inside)
            if len(near):
                inside[near] = self._solids[s_].contains(p[near])
        return inside

    # ------------------------------------------------------------------ segment checks
    def check_motion(self, a: np.ndarray, b: np.ndarray) -> bool:
        """True only when every configuration on the segment ``a -> b`` is valid."""
        t0 = time.perf_counter()
        self.stats.motion_checks += 1
        try:
            if not (self._in_bounds(a) and self._in_bounds(b)):
                return False
            if self.motion == "discrete":
                return self._discrete_motion(a, b)
            # One inside test suffices: with no surface contact along the motion, every part of
            # the robot stays on the side of each surface where it starts.
            if self.robot.shape == "mesh":
                if self._inside_tests and self._inside_solid(*self.robot.pose(a)):
                    return False
                return not self._objects or (self._probes_free(a, b) and self._advance(a, b))
            ta = self.robot.pose(a)[1]
            if self._point_in_solid(ta):
                return False
            return not self._objects or not self._capsule_collides(ta, self.robot.pose(b)[1])
        finally:
            self.stats.check_time += time.perf_counter() - t0

    def _states_free(self, a: np.ndarray, b: np.ndarray, fractions) -> bool:
        """Is the robot free at ``a + s (b - a)`` for every ``s`` in ``fractions``, in that order?"""
        d = b - a
        for s in fractions:
            if self._state_collides(a + s * d):
                return False
        return True

    def _probes_free(self, a: np.ndarray, b: np.ndarray) -> bool:
        """Are a few states along ``a -> b`` free? An early way out for conservative advancement:
        a state check is one collision query, advancement several distance queries, and slowest
        on the blocked segments (it creeps up to the contact), most of which these states catch."""
        return self._states_free(a, b, _PROBES)

    def _discrete_motion(self, a: np.ndarray, b: np.ndarray) -> bool:
        steps = max(1, int(np.ceil(self.space.distance(a, b) / self.resolution)))
        return self._states_free(a, b, (1.0, 0.0, *(np.arange(1, steps) / steps)))

    def _capsule_collides(self, pa: np.ndarray, pb: np.ndarray) -> bool:
        """The single-segment form of :meth:`check_motions`' capsule set-up, in Python floats
        (numpy on 3-vectors costs more than the FCL query); the same operations, so the same pose."""
        (ax, ay, az), (bx, by, bz) = pa.tolist(), pb.tolist()
        dx, dy, dz = bx - ax, by - ay, bz - az
        length = math.sqrt(dx * dx + dy * dy + dz * dz)
        if length > 0:
            signed = -length if dz < 0 else length
            ux, uy, w = dx / signed, dy / signed, 1.0 + dz / signed
            norm = math.sqrt(2.0 * w)
            quat = [w / norm, -uy / norm, ux / norm, 0.0]
        else:
            quat = _IDENTITY
        self._set_capsule(length, quat, np.array([0.5 * (ax + bx), 0.5 * (ay + by), 0.5 * (az + bz)]))
        r = self._reach
        lo = [min(ax, bx) - r, min(ay, by) - r, min(az, bz) - r]
        hi = [max(ax, bx) + r, max(ay, by) + r, max(az, bz) + r]
        return self._collide(self._capsule_obj, lo, hi)

    def _set_capsule(self, length: float, quat, centre: np.ndarray) -> None:
        """Place the capsule: ``quat`` (w, x, y, z) as a sequence, ``centre`` a (3,) array. (A
        quaternion and a translation set separately cost a third of building a Transform.)"""
        self._capsule.lz = length
        self._capsule.computeLocalAABB()
        self._capsule_obj.setQuatRotation(quat)
        self._capsule_obj.setTranslation(centre)

    def _capsules_hit(
        self,
        rows: list[int],
        length: list[float],
        quat: list[list[float]],
        centre: np.ndarray,
        pairs: tuple[np.ndarray, np.ndarray],
        ok: np.ndarray,
    ) -> None:
        """Set ``ok[rows[j]] = False`` for each capsule ``j`` (its length, quaternion and centre)
        that touches one of its candidate obstacles, given as the pairs ``(j, obstacle)`` in
        order of ``j``. One loop over the pairs in Python floats and lists: per pair it is the
        Python around the FCL call that costs, not the call."""
        obj, objects, request, result = self._capsule_obj, self._objects, self._request, self._result
        clock, backend = time.perf_counter, 0.0
        placed = blocked = -1
        for j, o in zip(pairs[0].tolist(), pairs[1].tolist(), strict=True):
            if j == blocked:
                continue
            if j != placed:
                self._set_capsule(length[j], quat[j], centre[j])
                placed = j
            t0 = clock()
            hit = fcl.collide(obj, objects[o], request, result)
            backend += clock() - t0
            if hit:
                result.contacts.clear()
                blocked = j
                ok[rows[j]] = False
        self.stats.backend_time += backend

    def check_motions(self, a: np.ndarray, b: np.ndarray) -> np.ndarray:
        """``(m, n), (m, n) -> (m,) bool``: :meth:`check_motion` of each pair of rows.

        For point and sphere robots (certified mode) the bounds, inside tests and capsule poses of
        all rows are computed at once, and a broad phase in numpy (capsule boxes against obstacle
        boxes) leaves FCL only the pairs whose boxes overlap, one direct query each; otherwise the
        rows are checked one by one. Same answers as :meth:`check_motion`, several times faster
        per segment.
        """
        a, b = np.atleast_2d(a), np.atleast_2d(b)
        if self.motion == "discrete" or self.robot.shape == "mesh":
            return np.array([self.check_motion(x, y) for x, y in zip(a, b, strict=True)], dtype=bool)
        t0 = time.perf_counter()
        self.stats.motion_checks += len(a)
        ab = np.concatenate([a, b], axis=1)
        ok = np.all((ab >= self._bounds2[0]) & (ab <= self._bounds2[1]), axis=1)
        pa, pb = self.robot.translation(a), self.robot.translation(b)
        if self._solids:
            ok &= ~self._points_in_solids(pa, ok)
        if self._objects:
            r = self._reach
            low_neg_high = np.concatenate([np.minimum(pa, pb) - r, -r - np.maximum(pa, pb)], axis=1)
            overlap = (low_neg_high[:, None, :] <= self._box_signs).all(axis=2)
            overlap &= ok[:, None]
            rows = np.flatnonzero(overlap.any(axis=1))
            if len(rows):
                d = pb[rows] - pa[rows]
                length = np.sqrt(d[:, 0] * d[:, 0] + d[:, 1] * d[:, 1] + d[:, 2] * d[:, 2])
                quat = _z_to_quaternions(d, length)
                centre = 0.5 * (pa[rows] + pb[rows])
                pairs = np.nonzero(overlap[rows])  # (row of ``rows``, obstacle), row by row
                self._capsules_hit(rows.tolist(), length.tolist(), quat.tolist(), centre, pairs, ok)
        self.stats.check_time += time.perf_counter() - t0
        return ok

    def _clearance_at(self, q: np.ndarray) -> float:
        """FCL's distance from the robot at ``q`` to the nearest obstacle (<= 0 in contact).

        Against one obstacle (an OMPL.app environment) a direct query; among several, FCL's
        broad phase, whose ordering in C++ beats ordering the obstacles in Python.
        """
        obj, clock = self._robot_obj, time.perf_counter
        self._place_robot(q)
        t0 = clock()
        if self._single is not None:
            d = fcl.distance(obj, self._single, self._distance_request, self._distance_result)
        else:
            data = fcl.DistanceData()
            self._manager.distance(obj, data, fcl.defaultDistanceCallback)
            d = data.result.min_distance
        self.stats.backend_time += clock() - t0
        return float(d)

    def _advance(self, a: np.ndarray, b: np.ndarray) -> bool:
        """Conservative advancement of a mesh robot along ``a -> b``, by bisection.

        No point of the robot moves further than ``speed * |s1 - s0|`` between the states at
        ``s0`` and ``s1`` (:meth:`Robot.motion_bound`), so the clearance in between is at least
        ``max(d0 - speed (s - s0), d1 - speed (s1 - s))``, whose least value is ``(d0 + d1 -
        speed (s1 - s0)) / 2``. An interval where that is at least half the contact tolerance is
        free (the half absorbs FCL's rounding); any other is split at its middle. Both ends'
        clearances count, so it needs about 40 % fewer distance queries than stepping forward by
        ``d / speed`` from the start alone (piano, yaw only).
        """
        speed = self.robot.motion_bound(a, b)  # largest displacement of any point over s in [0, 1]
        tol, d = self.contact_tolerance, b - a

        def clearance(s: float) -> float:
            return self._clearance_at(a + s * d)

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

    # ------------------------------------------------------------------ distance queries
    def clearance(self, q: np.ndarray) -> float:
        """Distance from the robot at ``q`` to the nearest obstacle (0 when in collision)."""
        t0 = time.perf_counter()
        self.stats.distance_queries += 1
        try:
            if not self._objects:
                return float("inf")
            if self._state_collides(q):
                return 0.0
            return max(self._clearance_at(q), 0.0)
        finally:
            self.stats.check_time += time.perf_counter() - t0

    def nearest(self, q: np.ndarray) -> Contact | None:
        """Closest points and separating normal at a collision-free ``q``, world frame.

        Returns None when the robot is in collision (closest points are meaningless then) or
        there are no obstacles.
        """
        t0 = time.perf_counter()
        self.stats.distance_queries += 1
        try:
            if not self._objects or self._state_collides(q):
                return None
            R, t = self.robot.pose(q)
            # FCL's distances are right for every pair; its points are not (local frames for
            # mesh-sphere pairs, swapped for shape-mesh pairs), so only mesh-robot pairs other than
            # spheres take FCL's points, and the rest are computed exactly here.
            distances = []
            for obj in self._objects:
                res = fcl.DistanceResult()
                t1 = time.perf_counter()
                distances.append(
                    fcl.distance(self._robot_obj, obj, fcl.DistanceRequest(enable_nearest_points=True), res)
                )
                self.stats.backend_time += time.perf_counter() - t1
                if distances[-1] == min(distances):
                    fcl_points = [np.array(p, dtype=float) for p in res.nearest_points]
            i = int(np.argmin(distances))
            ob = self.obstacles[i]
            if self.robot.shape != "mesh":
                p_obstacle = closest_point_on(ob, t)
                p_robot = t + self.robot.radius * _unit(p_obstacle - t)
            elif ob.kind == "sphere":
                body = self.robot.world_mesh(q)
                p_robot = _closest_on_triangles(body.triangles, ob.position)
                p_obstacle = ob.position + ob.size[0] * _unit(p_robot - ob.position)
            else:
                p_robot, p_obstacle = fcl_points
            d = float(np.linalg.norm(p_robot - p_obstacle))
            return Contact(d, p_robot, p_obstacle, _unit(p_robot - p_obstacle), i)
        finally:
            self.stats.check_time += time.perf_counter() - t0

    def clearance_gradient(self, q: np.ndarray) -> tuple[float, np.ndarray] | None:
        """Clearance at a collision-free ``q`` and its gradient with respect to ``q``.

        The gradient is ``n^T J_p``: the normal at the closest points (world frame) times the
        Jacobian of the robot's closest point, which moves with the body (rotations included,
        by central differences of the rotation). None in collision.

        Returns
        -------
        (distance, gradient (n,) float) or None
        """
        contact = self.nearest(q)
        if contact is None:
            return None
        robot, n = self.robot, contact.normal
        g = np.zeros(self.space.dimension)
        planar = robot.planar
        if planar:
            g[:2] = n[:2]
        else:
            g[:3] = n
        if robot.shape == "mesh":
            R, t = robot.pose(q)
            local = R.T @ (contact.robot_point - t)
            h = 1e-6
            for j in robot.rotation_dofs:
                dq = np.zeros_like(q, dtype=float)
                dq[j] = h
                dR = (robot.pose(q + dq)[0] - robot.pose(q - dq)[0]) / (2 * h)
                g[j] = float(n @ (dR @ local))
        return contact.distance, g


def _unit(v: np.ndarray) -> np.ndarray:
    n = np.linalg.norm(v)
    return v / n if n > 0 else np.zeros_like(v)


def _closest_on_triangles(triangles: np.ndarray, p: np.ndarray) -> np.ndarray:
    candidates = trimesh.triangles.closest_point(triangles, np.repeat(p[None], len(triangles), axis=0))
    return candidates[np.argmin(np.linalg.norm(candidates - p, axis=1))]


def closest_point_on(ob: Obstacle, p: np.ndarray) -> np.ndarray:
    """The point of obstacle ``ob``'s surface closest to a point ``p`` outside it, world frame."""
    if ob.kind == "mesh":
        return _closest_on_triangles(ob.mesh.triangles, p)
    local = ob.rotation.T @ (p - ob.position)
    if ob.kind == "box":
        local = np.clip(local, -0.5 * np.array(ob.size), 0.5 * np.array(ob.size))
    elif ob.kind == "sphere":
        local = ob.size[0] * _unit(local)
    else:  # cylinder along local z
        radius, height = ob.size
        radial = np.hypot(local[0], local[1])
        scale = min(1.0, radius / radial) if radial > 0 else 1.0
        local = np.array([local[0] * scale, local[1] * scale, np.clip(local[2], -0.5 * height, 0.5 * height)])
    return ob.rotation @ local + ob.position
