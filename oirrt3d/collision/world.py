"""The FCL layer: obstacles and the robot's body as FCL geometry, their world boxes, the solid
parts that need inside tests, and the query objects one thread reuses.

Everything in :class:`CollisionWorld` is built once per scene and never written afterwards, so
the checkers of several threads share it (:meth:`oirrt3d.collision.FCLChecker.clone`); what a
query writes (the robot's FCL object, the capsule, FCL's request and result) lives in
:class:`QueryObjects`, one per checker.

FCL treats a triangle mesh as a surface. Obstacles are solid, so after the surface query each
closed mesh gets an exact inside test of one point per connected part of the robot (and, for a
closed mesh robot, of one point per part of each obstacle, the reverse case): with no surface
contact a part is wholly inside or wholly outside, so one point decides.
"""

from __future__ import annotations

import math
import threading
import time
import weakref
from collections.abc import Callable
from dataclasses import dataclass
from typing import Protocol, TypeVar

import fcl
import numpy as np

from oirrt3d.collision.cells import octree
from oirrt3d.meshes import Solid, component_points
from oirrt3d.obstacles import Obstacle
from oirrt3d.robot import Robot
from oirrt3d.validity import CheckStats

DIRECT_MAX = 32
"""Up to this many obstacles a query tests their boxes itself and asks FCL about each overlapping
one; beyond it FCL's broad phase does (its Python callback per candidate pair costs more than a
few dozen box tests)."""


T = TypeVar("T")
K = TypeVar("K")
_BUILT: weakref.WeakKeyDictionary[object, dict[str, object]] = weakref.WeakKeyDictionary()
_BUILT_LOCK = threading.Lock()


def built(ob: K, what: str, make: Callable[[K], T]) -> T:
    """``make(ob)``, made once per shape ``ob`` (an obstacle, a robot part's geometry, a robot) and
    ``what``: shapes never change, so every world built around one (a changed world, a robot
    holding an object, a folder of problems) shares its FCL geometry, hull and inside test, which
    are only read once made. Kept as long as the shape is.
    """
    with _BUILT_LOCK:
        made = _BUILT.get(ob)
        if made is not None and what in made:
            return made[what]  # type: ignore[return-value]
    value = make(ob)
    with _BUILT_LOCK:
        return _BUILT.setdefault(ob, {}).setdefault(what, value)  # type: ignore[return-value]


def bvh(vertices: np.ndarray, faces: np.ndarray) -> fcl.BVHModel:
    """An FCL triangle-mesh model of ``vertices (v, 3)`` and ``faces (f, 3)``."""
    model = fcl.BVHModel()
    model.beginModel(len(vertices), len(faces))
    model.addSubModel(np.ascontiguousarray(vertices, dtype=float), np.ascontiguousarray(faces, dtype=np.int32))
    model.endModel()
    return model


def shape_geometry(kind: str, size, mesh) -> fcl.CollisionGeometry:
    """A shape's exact FCL geometry: a ``"box"`` (``size``: its sides), ``"sphere"`` (radius),
    ``"cylinder"`` (radius, height; along local z, as in URDF and in FCL) as FCL's solid
    primitives, anything else as the BVH of ``mesh`` (obstacles and a robot's parts alike).
    """
    if kind == "box":
        return fcl.Box(*size)
    if kind == "sphere":
        return fcl.Sphere(size[0])
    if kind == "cylinder":
        return fcl.Cylinder(size[0], size[1])
    return bvh(mesh.vertices, mesh.faces)


def fcl_geometry(ob: Obstacle) -> fcl.CollisionGeometry:
    """The obstacle's exact FCL geometry (primitives as FCL's solid primitives, cells as FCL's
    octree in the cloud's frame), made once.
    """
    if ob.cells is not None:
        return built(ob.cells, "octree", lambda c: octree(c.keys, c.resolution))
    return built(ob, "geometry", lambda o: shape_geometry(o.kind, o.size, o.mesh))


def obstacle_points(ob: Obstacle) -> np.ndarray:
    """:meth:`~oirrt3d.obstacles.Obstacle.reference_points`, found once."""
    return built(ob, "points", Obstacle.reference_points)


def small_pieces(ob: Obstacle, box: np.ndarray, widest: np.ndarray | float) -> np.ndarray:
    """Points of the pieces of ``ob`` (world box ``box (6,)``) that could lie wholly inside a body
    no wider along any axis than ``widest`` (a diameter, or ``(3,)`` per world axis): one point
    of each, world frame, ``(k, 3)``. A mesh with several pieces gives them all; the cells of a
    cloud, each piece with all sides at most the least width.
    """
    if ob.cells is not None:
        points, sides = ob.cells.pieces
        small = np.all(sides <= np.min(widest), axis=1)
        return points[small] @ ob.rotation.T + ob.position
    points = obstacle_points(ob)
    return points if len(points) > 1 or np.all(box[3:] - box[:3] <= widest) else np.zeros((0, 3))


def world_box(ob: Obstacle) -> list[float]:
    """Axis-aligned world bounds of the obstacle's exact geometry: ``[lower (3), upper (3)]``.

    Primitives from their size (their drawing meshes are inscribed tessellations, smaller than the
    shape), meshes from their vertices.
    """
    if ob.kind in ("mesh", "cells"):  # a cloud's drawing mesh is its cells' boxes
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


def spheres_touching(mesh, centres: np.ndarray, radius: float) -> np.ndarray:
    """Which spheres of ``radius`` about ``centres (k, 3)`` touch the surface of ``mesh`` (a
    trimesh, world frame): ``(k,) bool``.
    """
    surface = fcl.CollisionObject(bvh(mesh.vertices, mesh.faces), fcl.Transform())
    ball = fcl.Sphere(float(radius))
    request, result = fcl.CollisionRequest(), fcl.CollisionResult()
    out = np.zeros(len(centres), dtype=bool)
    for i, c in enumerate(np.asarray(centres, dtype=float)):
        out[i] = fcl.collide(fcl.CollisionObject(ball, fcl.Transform(c)), surface, request, result) > 0
        result.contacts.clear()
    return out


class QueryBuffers(Protocol):
    """FCL's request and result objects that a query reuses (one set per checker)."""

    request: fcl.CollisionRequest
    result: fcl.CollisionResult
    distance_request: fcl.DistanceRequest
    distance_result: fcl.DistanceResult


def fcl_distance(o1: fcl.CollisionObject, o2: fcl.CollisionObject, queries: QueryBuffers, stats: CheckStats) -> float:
    """FCL's distance between two placed objects (<= 0 in contact), counted and timed in ``stats``."""
    t0 = time.perf_counter()
    d = fcl.distance(o1, o2, queries.distance_request, queries.distance_result)
    stats.backend_time += time.perf_counter() - t0
    stats.backend_distances += 1
    return float(d)


class QueryObjects:
    """The FCL objects one checker's queries write: never shared between threads."""

    def __init__(self, robot_geometry: fcl.CollisionGeometry, radius: float) -> None:
        self.robot = fcl.CollisionObject(robot_geometry, fcl.Transform())
        # One capsule, resized per segment: building FCL objects costs more than the query.
        self.capsule = fcl.Capsule(radius, 1.0)
        self.capsule_object = fcl.CollisionObject(self.capsule, fcl.Transform())
        self.request = fcl.CollisionRequest()
        # fcl.collide's return value is per call (the result's flag only accumulates, and its
        # contact list grows by one per hit, so each hit clears it); a distance result already
        # at -inf keeps python-fcl from copying each query's nearest points into it.
        self.result = fcl.CollisionResult()
        self.distance_request = fcl.DistanceRequest()
        self.distance_result = fcl.DistanceResult(-math.inf)


class Obstacles:
    """The obstacles in FCL, their exact world boxes, and the two ways of finding which of them a
    query box meets: with up to ``direct_max`` obstacles the query's own box tests, else FCL's
    broad phase (both give the same answers; ``direct_max = 0`` forces the broad phase).

    Attributes
    ----------
    objects : list of fcl.CollisionObject
    boxes : (k, 6) float
        ``[lower, upper]`` of each obstacle (read-only). The per-query loop reads it as Python
        floats and the batched broad phase as ``(upper, -lower)``; both are built from it here.
    margin : float
        Added around query boxes so that rounding never makes them miss a touching obstacle.
    """

    def __init__(self, obstacles: list[Obstacle], direct_max: int = DIRECT_MAX) -> None:
        self.objects = [fcl.CollisionObject(fcl_geometry(o), fcl.Transform(o.rotation, o.position)) for o in obstacles]
        self.manager = fcl.DynamicAABBTreeCollisionManager()
        if self.objects:
            self.manager.registerObjects(self.objects)
            self.manager.setup()
        self.boxes = np.array([world_box(o) for o in obstacles]).reshape(-1, 6)
        self.boxes.setflags(write=False)
        self.margin = 1e-9 * max(1.0, float(np.abs(self.boxes).max(initial=0.0)))
        few = len(self.objects) <= direct_max
        self._direct = list(zip(map(tuple, self.boxes.tolist()), self.objects, strict=True)) if few else None
        # A box (lo, hi) overlaps obstacle i when (lo, -hi) <= (upper_i, -lower_i) in all six.
        self._signs = np.concatenate([self.boxes[:, 3:], -self.boxes[:, :3]], axis=1)
        self.single = self.objects[0] if len(self.objects) == 1 and direct_max > 0 else None

    def __len__(self) -> int:
        return len(self.objects)

    @property
    def broad_phase(self) -> bool:
        """True when FCL's broad phase picks the obstacles a query meets."""
        return self._direct is None

    def collide(
        self, obj: fcl.CollisionObject, lo: list[float], hi: list[float], queries: QueryBuffers, stats: CheckStats
    ) -> bool:
        """Does ``obj``, placed inside the box from ``lo`` to ``hi``, touch an obstacle?"""
        clock = time.perf_counter
        if self._direct is None:
            t0 = clock()
            data = fcl.CollisionData()
            self.manager.collide(obj, data, fcl.defaultCollisionCallback)
            stats.backend_time += clock() - t0
            return bool(data.result.is_collision)
        (lx, ly, lz), (hx, hy, hz) = lo, hi
        request, result, backend, hit = queries.request, queries.result, 0.0, False
        for (x0, y0, z0, x1, y1, z1), other in self._direct:
            if lx <= x1 and hx >= x0 and ly <= y1 and hy >= y0 and lz <= z1 and hz >= z0:
                t0 = clock()
                hit = fcl.collide(obj, other, request, result) > 0
                backend += clock() - t0
                if hit:
                    result.contacts.clear()
                    break
        stats.backend_time += backend
        return hit

    def overlapping(self, low_neg_high: np.ndarray) -> np.ndarray:
        """``(m, 6)`` query boxes as ``(lower, -upper)`` rows -> ``(m, k) bool``: which obstacle
        boxes each meets (one comparison, exact under negation).
        """
        return np.all(low_neg_high[:, None, :] <= self._signs, axis=2)

    def distance(self, obj: fcl.CollisionObject, queries: QueryBuffers, stats: CheckStats) -> float:
        """FCL's distance from ``obj`` to the nearest obstacle (<= 0 in contact).

        Against one obstacle (an OMPL.app environment) a direct query; among several, FCL's
        broad phase, whose ordering in C++ beats ordering the obstacles in Python.
        """
        t0 = time.perf_counter()
        if self.single is not None:
            d = fcl.distance(obj, self.single, queries.distance_request, queries.distance_result)
        else:
            data = fcl.DistanceData()
            self.manager.distance(obj, data, fcl.defaultDistanceCallback)
            d = data.result.min_distance
        stats.backend_time += time.perf_counter() - t0
        stats.backend_distances += 1
        return float(d)


class SolidObstacles:
    """The closed mesh obstacles, for the test of a robot part lying wholly inside one.

    Attributes
    ----------
    solids : list of Solid
    bounds : (s, 6) float
        ``[lower, upper]`` of each (read-only); the single-point test reads it as Python floats.
    """

    def __init__(self, obstacles: list[Obstacle]) -> None:
        self.solids = [built(o, "solid", lambda o: Solid(o.mesh)) for o in obstacles if o.kind == "mesh" and o.solid]
        self.bounds = np.array([s.lower.tolist() + s.upper.tolist() for s in self.solids]).reshape(-1, 6)
        self.bounds.setflags(write=False)
        self._bounds_floats = self.bounds.tolist()

    def __bool__(self) -> bool:
        return bool(self.solids)

    def contain_point(self, p: list[float]) -> bool:
        """Is the point ``p`` (three Python floats) inside a solid?"""
        x, y, z = p
        for solid, (x0, y0, z0, x1, y1, z1) in zip(self.solids, self._bounds_floats, strict=True):
            if x0 <= x <= x1 and y0 <= y <= y1 and z0 <= z <= z1 and solid.contains(np.array([p]))[0]:
                return True
        return False

    def contain_any(self, points: np.ndarray) -> bool:
        """Is any of ``points (k, 3)`` inside a solid?"""
        lo, hi = points.min(axis=0), points.max(axis=0)
        near = np.flatnonzero(np.all(self.bounds[:, :3] <= hi, axis=1) & np.all(self.bounds[:, 3:] >= lo, axis=1))
        return any(self.solids[i].contains(points).any() for i in near.tolist())

    def contain_points(self, p: np.ndarray, rows: np.ndarray) -> np.ndarray:
        """:meth:`contain_point` of the rows of ``p (m, 3)`` where ``rows ((m,) bool)`` is set:
        ``(m,) bool``, False elsewhere.
        """
        inside = np.zeros(len(p), dtype=bool)
        boxed = np.all(
            (p[:, None, :] >= self.bounds[None, :, :3]) & (p[:, None, :] <= self.bounds[None, :, 3:]), axis=2
        )
        boxed &= rows[:, None]
        for s in np.flatnonzero(boxed.any(axis=0)).tolist():
            near = np.flatnonzero(boxed[:, s] & ~inside)
            if len(near):
                inside[near] = self.solids[s].contains(p[near])
        return inside


def _mesh_body(robot: Robot) -> tuple[fcl.BVHModel, np.ndarray, Solid | None]:
    """A mesh robot's FCL model, a point in each of its pieces and its inside test (None when the
    mesh is used as a surface).
    """
    mesh = robot.mesh
    assert mesh is not None
    return bvh(mesh.vertices, mesh.faces), component_points(mesh), Solid(mesh) if robot.solid else None


class RobotBody:
    """The robot's FCL geometry and what its inside tests need.

    Attributes
    ----------
    geometry : fcl.CollisionGeometry
        A BVH of the mesh, or a sphere (radius 0 for a point).
    parts : (c, 3) float
        One point of each connected part of a mesh robot, robot frame.
    solid : Solid or None
        A closed mesh robot's inside test, robot frame.
    inner_points : (r, 3) float
        Points of the obstacle parts that could lie wholly inside a solid robot (none of a part
        wider along some axis than the robot can ever be), world frame.
    reach : float
        Half the side of a box around the robot's frame that holds the whole robot.
    """

    def __init__(self, robot: Robot, obstacles: list[Obstacle], boxes: np.ndarray, margin: float) -> None:
        if robot.mesh is not None:
            # made once per robot and shared (read-only) by every world it moves in
            self.geometry, self.parts, self.solid = built(robot, "body", _mesh_body)
        else:
            # Radius 0 is fine for FCL spheres and capsules: a point, or a line segment.
            self.geometry = fcl.Sphere(robot.radius)
            self.parts = np.zeros((1, 3))
            self.solid = None
        self.reach = robot.radius + margin
        inner = [np.zeros((0, 3))]
        if self.solid is not None:
            widest = robot.widest() + margin
            for o, box in zip(obstacles, boxes, strict=True):
                inner.append(small_pieces(o, box, widest))
        self.inner_points = np.vstack(inner)
        self.inner_points.setflags(write=False)
        self._inner_floats = self.inner_points.tolist()

    def inner_points_near(self, t: np.ndarray) -> list[int]:
        """Indices of :attr:`inner_points` within :attr:`reach` of the frame origin ``t``: the
        only ones that can be inside the robot (most states have none, and skip the numpy).
        """
        tx, ty, tz = t.tolist()
        reach2 = self.reach * self.reach
        return [
            i
            for i, (x, y, z) in enumerate(self._inner_floats)
            if (x - tx) ** 2 + (y - ty) ** 2 + (z - tz) ** 2 <= reach2
        ]


@dataclass(frozen=True, eq=False)
class ObstacleWorld:
    """The obstacles in FCL, as every robot kind's world holds them: built once, read-only,
    shared by every clone of a checker.

    Attributes
    ----------
    obstacle_list : list of Obstacle
    obstacles : Obstacles
        Their FCL objects, world boxes and broad phase.
    solids : SolidObstacles
        The closed mesh obstacles' inside tests.
    """

    obstacle_list: list[Obstacle]
    obstacles: Obstacles
    solids: SolidObstacles

    @staticmethod
    def fields_for(obstacles: list[Obstacle], direct_max: int = DIRECT_MAX) -> dict:
        """The obstacles' fields of a world, built (``direct_max``: see :class:`Obstacles`)."""
        return {
            "obstacle_list": list(obstacles),
            "obstacles": Obstacles(obstacles, direct_max),
            "solids": SolidObstacles(obstacles),
        }


@dataclass(frozen=True, eq=False)
class CollisionWorld(ObstacleWorld):
    """A rigid body among obstacles, in FCL (:class:`ObstacleWorld` and the body).

    Attributes
    ----------
    robot : Robot
    body : RobotBody
    """

    robot: Robot
    body: RobotBody

    @classmethod
    def build(cls, robot: Robot, obstacles: list[Obstacle], direct_max: int = DIRECT_MAX) -> CollisionWorld:
        """Build the FCL geometry and inside-test data of a robot among obstacles (``direct_max``:
        see :class:`Obstacles`).
        """
        shared = ObstacleWorld.fields_for(obstacles, direct_max)
        fcl_obstacles = shared["obstacles"]
        body = RobotBody(robot, obstacles, fcl_obstacles.boxes, fcl_obstacles.margin)
        return cls(**shared, robot=robot, body=body)

    @property
    def inside_tests(self) -> bool:
        """Can a part lie wholly inside something (a solid obstacle, or an obstacle inside a solid
        robot)? Without it a state's check is its surface query alone.
        """
        return bool(self.solids) or len(self.body.inner_points) > 0

    def queries(self) -> QueryObjects:
        """Fresh query objects for one checker."""
        return QueryObjects(self.body.geometry, self.robot.radius)
