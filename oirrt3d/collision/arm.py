"""The checker of an articulated robot (a URDF arm, on a fixed or planar base) among obstacles.

Each collision shape of the robot (:class:`~oirrt3d.robots.arm.Part`) is one FCL object, moved
to its link's pose at each query; the obstacles are the scene's, in the same FCL layer as a
rigid body's (:class:`~oirrt3d.collision.world.Obstacles`, solid meshes with inside tests).

A state is valid when it is inside the joint limits, no shape touches an obstacle's surface or
lies wholly inside a solid obstacle (or holds an obstacle wholly inside it), and no pair of
shapes in ``robot.self_pairs`` touches.

A segment is certified by conservative advancement, as OMPL.app and FCL do for rigid bodies but
per shape: along ``a -> b`` no point of shape ``i`` moves further than ``B_i = motion[i] @ |dq|``
(:meth:`~oirrt3d.robots.arm.ArmRobot.motion_bound`), so a shape at clearance ``d`` from the
obstacles is free for the next ``d / B_i`` of the segment, and a pair of shapes ``d`` apart
for ``d / (B_i + B_j)``. Each shape and pair keeps its own horizon; the segment advances to the
nearest one and only what has run out is measured again. Against the obstacles a shape's horizon
also takes the bound from the pose reached (``advancement="pose"``, the default;
:meth:`~oirrt3d.robots.arm.ArmRobot.pose_bound`): each joint turns it at its distance from
that joint's axis now, which only the joints below can change, so where the arm is folded it may
step further. Whichever bound allows more is taken; both hold. A shape that comes closer than
``contact_tolerance`` counts as a collision. With no surface contact along the motion no shape
can pass into a solid, so the inside tests are needed at the ends only.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from functools import cached_property, lru_cache

import fcl
import numpy as np
import trimesh
from scipy.spatial import cKDTree

from oirrt3d.collision.body import BROAD_PHASES, BodyChecker
from oirrt3d.collision.cells import BoxGrid, DistanceField
from oirrt3d.collision.distance import Contact
from oirrt3d.collision.motion import CertifiedMotion, DiscreteMotion
from oirrt3d.collision.sphere_kernels import ArmKernels, box_gaps, boxes_near_part, cloud_gaps, field_arrays
from oirrt3d.collision.spheres import Cover, ObstacleBoxes, mesh_cover, shape_cover
from oirrt3d.collision.world import ObstacleWorld, built, fcl_distance, shape_geometry, small_pieces
from oirrt3d.meshes import Solid, component_points
from oirrt3d.obstacles import Obstacle
from oirrt3d.robots.arm import ArmRobot, PoseBound
from oirrt3d.robots.model import Geometry

ADVANCEMENTS = ("pose", "joint-sums")
"""How a shape's motion along the rest of a segment is bounded (see :class:`ArmChecker`)."""


_CLEAR = 1e-9  # a sphere bound above this (metres) proves no contact, whatever the rounding


def hull_geometry(g: Geometry) -> fcl.CollisionGeometry:
    """A part's convex hull in FCL, of its geometry ``g`` (a primitive is its own): it holds the
    part, so its distance to anything is a lower bound of the part's, and FCL's GJK answers it in
    microseconds where a triangle mesh far from an obstacle takes milliseconds.
    """
    return _convex(g.mesh) if g.kind == "mesh" else part_geometry(g)


def part_box(g: Geometry) -> tuple[np.ndarray, np.ndarray]:
    """The centre ``(3,)`` and half sides ``(3,)`` of a box in a part's frame that holds its FCL
    geometry and hull, of its geometry ``g``.
    """
    if g.kind == "box":
        return np.zeros(3), 0.5 * np.asarray(g.size, dtype=float)
    if g.kind == "cylinder":
        r, length = (float(v) for v in g.size)
        return np.zeros(3), np.array([r, r, 0.5 * length])
    if g.kind == "sphere":
        return np.zeros(3), np.full(3, float(g.size[0]))
    lower, upper = np.asarray(g.mesh.bounds, dtype=float)
    return 0.5 * (lower + upper), 0.5 * (upper - lower)


LISTED_PIECES = 64
"""A cloud with at most this many pieces small enough to lie inside a part has them tested one by
one in the sphere broad phase's inside test, as other obstacles' are; one with more, by its
distance field."""

SLAB_DIRECTIONS = np.array(trimesh.creation.icosphere(subdivisions=2).vertices)
"""The 162 directions (unit, part frame, in opposite pairs: an icosphere's vertices) of the slabs
that bound a part's hull in distances to a cloud of cells (:func:`part_support`): a box beyond a
slab is at least that far from the hull. A third as many left bounds a quarter looser."""

CELLS_REACH = 0.03
"""How far (metres) from a part the distance to a cloud of cells is bounded by its boxes' gaps
(:meth:`ArmChecker._distance_to_cells`): beyond it, only that it is farther."""


def part_support(g: Geometry, directions: np.ndarray) -> np.ndarray:
    """How far a part's FCL geometry and hull (of geometry ``g``) reach along each of
    ``directions (K, 3)`` (unit, part frame): ``(K,) float``, the slabs that hold it.
    """
    if g.kind == "box":
        return np.abs(directions) @ (0.5 * np.asarray(g.size, dtype=float))
    if g.kind == "cylinder":
        r, length = (float(v) for v in g.size)
        return r * np.hypot(directions[:, 0], directions[:, 1]) + 0.5 * length * np.abs(directions[:, 2])
    if g.kind == "sphere":
        return np.full(len(directions), float(g.size[0]))
    return (np.asarray(g.mesh.convex_hull.vertices, dtype=float) @ directions.T).max(axis=0)


def _convex(mesh) -> fcl.Convex:
    hull = mesh.convex_hull
    faces = np.hstack([np.full((len(hull.faces), 1), 3), hull.faces]).ravel().astype(np.int32)
    return fcl.Convex(np.asarray(hull.vertices, dtype=float), len(hull.faces), faces)


def _cover(g: Geometry) -> Cover:
    """Spheres that hold a part's FCL geometry (:func:`part_geometry`) of geometry ``g``."""
    if g.kind == "mesh" or g.convex:
        return mesh_cover(g.mesh.convex_hull if g.convex else g.mesh)
    return shape_cover(g.kind, g.size, g.mesh)


def part_geometry(g: Geometry) -> fcl.CollisionGeometry:
    """A part's exact FCL geometry, of its geometry ``g`` (primitives as FCL's primitives; URDF
    cylinders lie along local z, as FCL's do).
    """
    return _convex(g.mesh) if g.convex else shape_geometry(g.kind, g.size, g.mesh)


@lru_cache(maxsize=8)
def _robot_shapes(robot: ArmRobot) -> tuple[list, list, list[np.ndarray], list[Solid | None]]:
    """What a world holds of the robot alone (see :class:`ArmWorld`), built once per robot: a
    folder of MoveIt problems builds one world per problem around the same robot. FCL geometry is
    only read once built, so worlds may share it.
    """
    shapes = [built(p.geometry, "shapes", _part_shapes) for p in robot.parts]
    return [s[0] for s in shapes], [s[1] for s in shapes], [s[2] for s in shapes], [s[3] for s in shapes]


def _part_shapes(g: Geometry) -> tuple:
    """A part's exact geometry, hull, inside-test points and solid, of its geometry ``g`` alone
    (so that a robot rebuilt around the same shapes, holding an object, shares them).
    """
    points = component_points(g.mesh) if g.kind == "mesh" else np.zeros((1, 3))
    solid = Solid(g.mesh) if g.kind == "mesh" and g.mesh.is_watertight else None
    return part_geometry(g), hull_geometry(g), points, solid


@lru_cache(maxsize=8)
def _covers(robot: ArmRobot) -> list[Cover]:
    return [built(p.geometry, "cover", _cover) for p in robot.parts]


@dataclass(frozen=True, eq=False)
class CloudBoxes:
    """A cloud of cells' merged boxes in the world, for distances near it.

    Attributes
    ----------
    bounds : (6, b) float
        Each box's world bounds (lower corner, upper corner).
    centres : (3, b) float
        World centres.
    halves : (3, b) float
        Half sides, along the cloud's axes.
    rotation : (3, 3) float
        The cloud's frame.
    objects : list of fcl.CollisionObject or None
        The boxes in FCL, placed, each made when first asked for (:meth:`object`).
    grid : BoxGrid
        The boxes by the buckets their world bounds overlap.

    Coordinates run along rows, as :func:`~oirrt3d.collision.sphere_kernels.boxes_near_part`
    reads them.
    """

    bounds: np.ndarray
    centres: np.ndarray
    halves: np.ndarray
    rotation: np.ndarray
    objects: list
    grid: BoxGrid

    def object(self, b: int) -> fcl.CollisionObject:
        """Box ``b`` in FCL (threads that race make equal objects; the list keeps one)."""
        obj = self.objects[b]
        if obj is None:
            side = (2.0 * self.halves[:, b]).tolist()
            obj = self.objects[b] = fcl.CollisionObject(
                fcl.Box(*side), fcl.Transform(self.rotation, self.centres[:, b])
            )
        return obj


@dataclass(frozen=True, eq=False)
class CloudField:
    """A cloud of cells' distance field where the cloud stands, for the ``"spheres"`` broad phase.

    Attributes
    ----------
    obstacle : int
        The cloud's index among the world's obstacles.
    field : DistanceField
        Built once per cloud, wherever it is moved.
    rotation : (3, 3) float
    position : (3,) float
        The cloud's frame.
    unlisted : bool
        Whether the field stands for the cloud's pieces in the inside test (too many to list).
    """

    obstacle: int
    field: DistanceField
    rotation: np.ndarray
    position: np.ndarray
    unlisted: bool


@dataclass(frozen=True, eq=False)
class ArmWorld(ObstacleWorld):
    """An arm among obstacles, in FCL (:class:`~oirrt3d.collision.world.ObstacleWorld` and the
    arm's parts).

    Attributes
    ----------
    robot : ArmRobot
    geometries, hulls : list of fcl.CollisionGeometry
        One per part: its exact geometry, and its convex hull (:func:`hull_geometry`).
    obstacle_hulls : list of fcl.CollisionObject
        Each obstacle's convex hull (a primitive: the obstacle's own object), placed as the
        obstacle: distances to them bound the obstacles' from below.
    part_points : list of (c, 3) float
        One point of each connected piece of each part, in the part's frame (its inside test
        against solid obstacles).
    part_solids : list of Solid or None
        A closed mesh part's inside test (part frame), for obstacles small enough to lie inside it.
    inner_points : (r, 3) float
        Points of the obstacle pieces small enough to lie wholly inside some part, world frame.
    listed_inner : (r', 3) float
        Those the sphere broad phase tests one by one: all but the pieces of a cloud of cells
        with more than :data:`LISTED_PIECES` of them.
    unlisted_clouds : frozenset of int
        Those clouds (obstacle indices): the broad phase asks their distance fields whether a
        cell lies within a part's radius instead.
    """

    robot: ArmRobot
    geometries: list
    hulls: list
    obstacle_hulls: list
    part_points: list[np.ndarray]
    part_solids: list[Solid | None]
    inner_points: np.ndarray
    listed_inner: np.ndarray
    unlisted_clouds: frozenset[int]

    @classmethod
    def build(cls, robot: ArmRobot, obstacles: list[Obstacle]) -> ArmWorld:
        """The FCL geometry and inside-test data of ``robot`` among ``obstacles``."""
        shared = ObstacleWorld.fields_for(obstacles)
        fcl_obstacles = shared["obstacles"]
        geometries, hulls, points, solids = _robot_shapes(robot)
        obstacle_hulls = [
            fcl.CollisionObject(built(o, "hull", lambda o: _convex(o.mesh)), fcl.Transform(o.rotation, o.position))
            if o.kind == "mesh"
            else obj
            for o, obj in zip(obstacles, fcl_obstacles.objects, strict=True)
        ]
        widest = 2.0 * max((p.radius for p, s in zip(robot.parts, solids, strict=True) if s is not None), default=0.0)
        listed, clouds, unlisted = [np.zeros((0, 3))], [np.zeros((0, 3))], []
        for k, (o, box) in enumerate(zip(obstacles, fcl_obstacles.boxes, strict=True)):
            pieces = small_pieces(o, box, widest)
            if o.cells is not None and len(pieces) > LISTED_PIECES:
                clouds.append(pieces)
                unlisted.append(k)
            else:
                listed.append(pieces)
        return cls(**shared, robot=robot, geometries=geometries, hulls=hulls, obstacle_hulls=obstacle_hulls,
                   part_points=points, part_solids=solids, inner_points=np.vstack(listed + clouds),
                   listed_inner=np.vstack(listed), unlisted_clouds=frozenset(unlisted))  # fmt: skip

    @cached_property
    def cloud_boxes(self) -> dict[int, CloudBoxes]:
        """Each cloud of cells' merged boxes by obstacle index, made when first asked for
        (:meth:`boxes_of`).
        """
        return {}

    def boxes_of(self, k: int) -> CloudBoxes:
        """Cloud ``k``'s merged boxes, placed (a pure result: threads that race build the same)."""
        if k not in self.cloud_boxes:
            o = self.obstacle_list[k]
            assert o.cells is not None
            lower, upper = o.cells.boxes
            R, t = np.ascontiguousarray(o.rotation, dtype=float), np.asarray(o.position, dtype=float)
            centres, halves = R @ (0.5 * (lower + upper)).T + t[:, None], np.ascontiguousarray(0.5 * (upper - lower).T)
            spans = np.abs(R) @ halves
            bounds = np.vstack([centres - spans, centres + spans])
            grid = BoxGrid.of(bounds, max(CELLS_REACH, 2.0 * o.cells.resolution))
            self.cloud_boxes[k] = CloudBoxes(bounds, centres, halves, R, [None] * len(lower), grid)
        return self.cloud_boxes[k]

    @cached_property
    def inner_tree(self) -> cKDTree:
        """:attr:`inner_points` in a k-d tree (scipy's), for the parts' inside tests: a sparse
        cloud has thousands (a pure result: threads that race build the same).
        """
        return cKDTree(self.inner_points)

    @cached_property
    def covers(self) -> list[Cover]:
        """Spheres holding each part's FCL geometry (part frame), for the ``"spheres"`` broad
        phase; built when first asked for (a pure result: threads that race build the same).
        """
        return _covers(self.robot)

    @cached_property
    def fields(self) -> list[CloudField]:
        """Each cloud of cells' distance field, in the order of the obstacles (a pure result)."""
        return [
            CloudField(k, built(o.cells, "field", lambda c: DistanceField.of(c.keys, c.resolution)), o.rotation,
                       o.position, k in self.unlisted_clouds)
            for k, o in enumerate(self.obstacle_list)
            if o.cells is not None
        ]  # fmt: skip

    @cached_property
    def near_boxes(self) -> np.ndarray:
        """World boxes ``(k', 6)`` (lower, upper corner) that hold every obstacle, for the sphere
        broad phase's first test of a part: each obstacle's world box, a cloud of cells' as the
        world boxes of its cells' few boxes (:func:`~oirrt3d.collision.cells.cell_boxes`), which
        leave out the empty inside of a scanned shelf (a pure result).
        """
        clouds = {f.obstacle for f in self.fields}
        boxes = [self.obstacles.boxes[[k for k in range(len(self.obstacle_list)) if k not in clouds]]]
        for f in self.fields:
            R, field = np.asarray(f.rotation, dtype=float), f.field
            centres = (0.5 * (field.lower + field.upper)) @ R.T + f.position
            spans = (0.5 * (field.upper - field.lower)) @ np.abs(R).T
            boxes.append(np.hstack([centres - spans, centres + spans]))
        return np.vstack(boxes)

    @cached_property
    def field_arrays(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """:attr:`fields` as the compiled kernels read them
        (:func:`~oirrt3d.collision.sphere_kernels.field_arrays`; a pure result).
        """
        return field_arrays(self.fields)

    @cached_property
    def obstacle_boxes(self) -> ObstacleBoxes:
        """A box in each obstacle's frame that holds it."""
        return ObstacleBoxes.of(self.obstacle_list)

    def extent(self) -> float:
        """The diagonal of a box that holds the obstacles and everywhere the robot can reach."""
        lo, hi = self.robot.reach_box()
        if len(self.obstacles):
            lo = np.minimum(lo, self.obstacles.boxes[:, :3].min(axis=0))
            hi = np.maximum(hi, self.obstacles.boxes[:, 3:].max(axis=0))
        return float(np.linalg.norm(hi - lo))


class _Queries:
    """What one checker's FCL queries write: never shared between threads."""

    def __init__(self, world: ArmWorld) -> None:
        self.objects = [fcl.CollisionObject(g, fcl.Transform()) for g in world.geometries]
        self.hulls = [fcl.CollisionObject(g, fcl.Transform()) for g in world.hulls]
        self.request = fcl.CollisionRequest()
        self.result = fcl.CollisionResult()
        self.distance_request = fcl.DistanceRequest()
        # at -inf python-fcl leaves the result alone instead of copying nearest points into it
        self.distance_result = fcl.DistanceResult(-math.inf)
        # each cloud's scratch for the nearby-box kernel: (index, gaps), one slot per box
        self.near: dict[int, tuple[np.ndarray, np.ndarray]] = {}


class _ArmAdvancing:
    """An arm as a body of items for conservative advancement
    (:class:`~oirrt3d.collision.advancement.Advancing`): each moving shape against the
    obstacles, each self-collision pair against itself.

    A shape is first settled, where it can be, by the gap between its bounding sphere and the
    obstacles' boxes (or the pair's spheres), less its padding; then measured on the hulls, and on
    the exact shapes where the hulls come close. Its speed is the joint-sum bound, or with
    ``advancement="pose"`` whichever of that and the bound from the pose reached allows more.
    This is the reference advancement whichever the broad phase: the sphere certificate
    (:meth:`ArmChecker._segment_clear`) runs before it and hands it only what it cannot clear.
    """

    def __init__(self, checker: ArmChecker) -> None:
        self.checker = checker
        self._a = self._b = np.zeros(0)
        self._items: list[tuple[int, int]] = []  # (part, other part or -1)
        self._speeds: list[float] = []
        self._along: PoseBound | None = None
        self._pose: tuple[np.ndarray, np.ndarray] | None = None

    def start(self, a: np.ndarray, b: np.ndarray) -> int:
        c = self.checker
        c._place(a)
        self._a, self._b, self._pose = a, b, None
        bound, pair_bound = c.robot.motion_bound(a, b)
        self._along = c.robot.pose_bound(np.abs(c.space.log(a, b))) if c.advancement == "pose" else None
        items = [(i, -1) for i in c._moving if bound[i] > 0] if len(c.world.obstacles) else []
        speeds = [float(bound[i]) for i, _ in items]
        for (i, j), speed in zip(c._pairs, pair_bound.tolist(), strict=True):
            if speed > 0:
                items.append((i, j))
                speeds.append(speed)
        self._items, self._speeds = items, speeds
        return len(items)

    def place(self, s: float) -> None:
        self.checker._place(self.checker.space.interpolate(self._a, self._b, s))
        self._pose = None  # the pose bound of the new placement, asked for when first needed

    def ahead(self, k: int, rest: float) -> float:
        c = self.checker
        (i, j), speed = self._items[k], self._speeds[k]
        centres, radii = c._placed[:, :3, 3], c._radii
        A = B = 0.0
        reach = rest * speed  # how far the rest of the segment can take it
        if j < 0 and self._along is not None:
            if self._pose is None:
                self._pose = self._along.at(c._links, centres)
            A, B = float(self._pose[0][i]), float(self._pose[1][i])
            reach = min(reach, rest * (A + 0.5 * B * rest))
        gaps = None
        if j < 0:
            gaps = c._box_gaps(centres[i]) - radii[i]
            gap = float(gaps.min()) - c._pads[i]
        else:
            gap = float(np.linalg.norm(centres[i] - centres[j])) - radii[i] - radii[j] - c._pads[i] - c._pads[j]
        if gap >= reach:
            return math.inf
        d = c._item_distance(i, j, gaps)
        if d <= c.contact_tolerance:
            return -1.0
        # free while the shape moves less than d, by either bound
        ahead = d / speed
        if A > 0.0 or B > 0.0:
            ahead = max(ahead, 2.0 * d / (A + math.sqrt(A * A + 2.0 * B * d)))
        return ahead


class ArmChecker(BodyChecker):
    """State, segment and distance queries for an :class:`~oirrt3d.robots.arm.ArmRobot` among
    obstacles, with python-fcl (the :class:`~oirrt3d.validity.Checker` of a URDF scene).

    Parameters
    ----------
    robot : ArmRobot
    obstacles : list of Obstacle
    motion : {"certified", "discrete"}
        ``"certified"`` (default): conservative advancement, never a segment called free that
        touches anything. ``"discrete"``: states ``resolution`` apart, approximate, only when
        asked for.
    resolution : float, optional
        State spacing (weighted joint-space distance) of the discrete mode and the default
        tolerance of :meth:`last_valid`; default 0.5 % of the space's extent.
    contact_tolerance : float, optional
        How close a shape may come to an obstacle or another shape along a segment before it
        counts as a collision; default 1e-4 of the world's extent (obstacles and the robot's
        reach, in metres: not of the joint space). States are checked exactly.
    advancement : {"pose", "joint-sums"}
        How far a shape may move along the rest of a segment, as conservative advancement
        bounds it against the obstacles: ``"joint-sums"`` takes the constant coefficients of
        :meth:`~oirrt3d.robots.arm.ArmRobot.motion_bound` (the reference); ``"pose"`` (default)
        also the bound from the pose reached (:meth:`~oirrt3d.robots.arm.ArmRobot.pose_bound`)
        and steps by whichever allows more. Both certify; the pose bound needs fewer steps.
    broad_phase : {"spheres", "bounding"}
        What settles a shape before FCL is asked: ``"bounding"`` (the reference) one sphere about
        each shape against the obstacles' world boxes and the other shapes' spheres;
        ``"spheres"`` (default) also a cover of a few spheres per shape against a box in each
        obstacle's own frame and the other shapes' covers
        (:mod:`~oirrt3d.collision.spheres`), in compiled kernels, tighter, so far fewer FCL
        queries. It only clears: what it cannot clear goes to the reference's own queries, and a
        segment it certifies clears everything by twice ``contact_tolerance``, so the verdicts are
        the reference's. A planar base uses the reference.

    Threads: one checker serves one thread at a time; :meth:`clone` gives another thread its own
    FCL objects and counters over the same world.
    """

    def __init__(
        self,
        robot: ArmRobot,
        obstacles: list[Obstacle],
        motion: str = "certified",
        resolution: float | None = None,
        contact_tolerance: float | None = None,
        advancement: str = "pose",
        broad_phase: str = "spheres",
        *,
        world: ArmWorld | None = None,
    ) -> None:
        if advancement not in ADVANCEMENTS:
            raise ValueError(f"advancement: expected one of {ADVANCEMENTS}, got {advancement!r}")
        if broad_phase not in BROAD_PHASES:
            raise ValueError(f"broad_phase: expected one of {BROAD_PHASES}, got {broad_phase!r}")
        self.advancement, self.broad_phase = advancement, broad_phase
        self.robot = robot
        self.world = world if world is not None else ArmWorld.build(robot, obstacles)
        self.obstacles = self.world.obstacle_list
        self._clone_args = (robot, self.obstacles, motion, resolution, contact_tolerance, advancement, broad_phase)
        self._setup(robot.space, motion, resolution, contact_tolerance, self.world.extent())
        self._q = _Queries(self.world)
        self._stamps, self._version = [-1] * len(robot.parts), 0
        self._hull_stamps = [-1] * len(robot.parts)
        # below this hull distance the exact shape's distance is asked for (a hull may touch
        # where the shape does not)
        self._exact_below = 2.0 * self.contact_tolerance
        self._pairs = [tuple(p) for p in robot.self_pairs.tolist()]
        # bounding spheres about each shape's origin: a pair farther apart than their radii
        # cannot touch, and their gap bounds the pair's distance from below
        self._radii = np.array([p.radius for p in robot.parts])
        # how far each part as given may lie outside its (simplified) shape: within it counts as contact
        self._pads = [p.geometry.padding for p in robot.parts]
        self._pair_index = (robot.self_pairs[:, 0], robot.self_pairs[:, 1])
        self._pair_radii = self._radii[self._pair_index[0]] + self._radii[self._pair_index[1]]
        self._boxes = self.world.obstacles.boxes
        self._cells = [o.cells is not None for o in self.obstacles]
        # the clouds' distance fields, as :meth:`_box_gaps` reads them
        self._fields = self.world.field_arrays if any(self._cells) else None
        # each part's box and slabs in its own frame (centre, half sides; supports along
        # SLAB_DIRECTIONS), and at the last placement each cloud's nearby boxes with what bounds
        # their distance (:meth:`_distance_to_cells`)
        self._part_boxes = [part_box(p.geometry) for p in robot.parts]
        self._part_slabs = [part_support(p.geometry, SLAB_DIRECTIONS) for p in robot.parts]
        self._near_cells: dict[tuple[int, int], tuple] = {}
        # below this a distance to a cloud of cells is FCL's (beyond every distance compared)
        self._cells_within = max(0.002, 4.0 * self.contact_tolerance)
        # parts that no state moves (a fixed base) keep one clearance: left out of clearance
        # queries, whose gradient they could only zero
        self._moving = [i for i in range(len(robot.parts)) if robot.motion[i].any()]
        if any(self._cells):
            self._prepare_cells()
        self._lower, self._upper = self.space.lower.tolist(), self.space.upper.tolist()
        self._margin = self.world.obstacles.margin
        self._part_solid = np.array([s is not None for s in self.world.part_solids], dtype=np.bool_)
        if self._part_solid.any() and len(self.world.inner_points):
            self.world.inner_tree  # noqa: B018 (built now, not in the first plan)
        # the sphere broad phase runs compiled, for a fixed base (a planar base keeps the reference)
        self._kernels: ArmKernels | None = None
        if broad_phase == "spheres" and robot.base == "fixed":
            self._kernels = self._sphere_kernels()
        # the sphere certificate of a segment clears it by more than twice the contact
        # tolerance (and FCL's rounding), so the exact advancement would clear it too
        self._segment_margin = 2.0 * self.contact_tolerance + 1e-6
        if motion == "discrete":
            self._free = DiscreteMotion(self.space, self._collides, self.resolution).check
        else:
            certify = self._segment_clear if self._kernels is not None else None
            self._free = CertifiedMotion(
                self.space, self._collides, self._ends_free, _ArmAdvancing(self), certify
            ).check
        self._free_many = self._free_rows
        self._declare(batched=False)

    def _prepare_cells(self) -> None:
        """What the distances to a cloud of cells need, made at set-up rather than inside the
        first plan: the distance fields (which bound every part's distance, whichever the broad
        phase), each cloud's boxes and the kernels of both (compiled, or loaded from numba's
        cache).
        """
        self._box_gaps(np.zeros(3))
        for f in self.world.fields:
            self._boxes_near(0, f.obstacle, np.eye(4), 0.0, 0.0, np.zeros(0, dtype=np.int64), np.zeros(0))

    def with_obstacles(self, obstacles: list[Obstacle], robot: ArmRobot | None = None) -> ArmChecker:
        """A checker of the same options over ``obstacles`` (a changed world), and ``robot`` if
        given (one holding an object): the resolution and contact tolerance stay as resolved
        here; the geometry of each obstacle and robot shape already seen is reused.
        """
        own, _, motion, _, _, advancement, broad_phase = self._clone_args
        tolerance = self.contact_tolerance
        return ArmChecker(robot or own, obstacles, motion, self.resolution, tolerance, advancement, broad_phase)

    def _sphere_kernels(self) -> ArmKernels:
        """The compiled broad phase's arrays, its kernels run once (compiled now, or loaded from
        numba's cache, rather than inside a timed plan).
        """
        robot, world = self.robot, self.world
        kernels = ArmKernels(robot.kinematics, robot.kinematics.base, robot.part_links, robot.part_origins,
                             self._radii, self._pads, world.covers, world.obstacle_boxes, world.field_arrays,
                             robot.self_pairs, [world.boxes_of(f.obstacle) for f in world.fields],
                             [np.concatenate(b) for b in self._part_boxes], SLAB_DIRECTIONS,
                             self._part_slabs)  # fmt: skip
        q = 0.5 * (self.space.lower + self.space.upper)
        # Parts that no state moves, and pairs of them, meet the same things at every state: what
        # the reference finds for them once stands for every state check.
        found = self._touching(self._place(q), first_only=False)
        moving = set(self._moving)
        self._settled = np.array([i not in moving and all(j != i for j, _ in found) for i in range(len(self._radii))])
        self._pair_settled = np.array([a not in moving and b not in moving and (a, f"self:{b}") not in found
                                       for a, b in self._pairs], dtype=np.bool_)  # fmt: skip
        _, parts = kernels.place(q)
        kernels.todo(parts, self._margin, world.near_boxes, world.listed_inner, self._part_solid, self._settled,
                     self._pair_settled, _CLEAR)  # fmt: skip
        items = len(parts) + len(robot.self_pairs)
        kernels.advance(q, np.zeros_like(q), np.zeros(len(parts)), np.zeros(len(robot.self_pairs)), 1.0, False,
                        np.zeros(2), np.zeros(items), np.zeros(items, dtype=np.bool_))  # fmt: skip
        return kernels

    def _segment_clear(self, a: np.ndarray, b: np.ndarray) -> bool:
        """Is ``a -> b`` certified clear by more than the contact tolerance everywhere? The
        compiled advancement on the sphere bounds (:func:`~oirrt3d.collision.sphere_kernels.advance_spheres`)
        carries it where it can; where a bound falls to the margin, that item's exact distance
        (the hulls', then the shape's, as the reference measures it) gives its next step. True only
        if every bound and distance measured stays above twice the tolerance (False: the
        reference decides).
        """
        assert self._kernels is not None
        kernels, margin = self._kernels, self._segment_margin
        delta = self.space.log(a, b)
        bound, pair_bound = self.robot.motion_bound(a, b)
        P = len(bound)
        speeds = np.concatenate([bound, pair_bound]).tolist()
        progress, horizon = np.zeros(2), np.zeros(P + len(pair_bound))
        need = np.zeros(len(horizon), dtype=np.bool_)
        resume = False
        while True:
            status = kernels.advance(a, delta, bound, pair_bound, margin, resume, progress, horizon, need,
                                     cells_within=self._cells_within, cells_reach=CELLS_REACH)  # fmt: skip
            if status != 0:
                return status == 1
            s = float(progress[0])
            poses = self._place(a + s * delta)
            centres, rest = poses[:, :3, 3], 1.0 - s
            for k in np.flatnonzero(need).tolist():
                if k < P:
                    d = self._item_distance(k, -1, self._box_gaps(centres[k]) - self._radii[k])
                else:
                    i, j = self._pairs[k - P]
                    d = self._item_distance(i, j, None)
                if d <= margin:
                    return False
                horizon[k] = math.inf if d >= rest * speeds[k] else s + d / speeds[k]
            resume = True

    # ------------------------------------------------------------------ placing
    def _place(self, q: np.ndarray) -> np.ndarray:
        """The parts' poses at ``q`` ``(P, 4, 4)``; each FCL object is moved there when a query
        first needs it (:meth:`_obj`): most parts are far from everything at most states.
        """
        if self._kernels is not None:
            self._links, poses = self._kernels.place(q)
        else:
            self._links = self.robot.link_pose_array(q)
            poses = self.robot.parts_at(self._links)
        self._placed = poses
        self._version += 1
        return poses

    def _obj(self, i: int):
        """Part ``i``'s FCL object, at the pose of the last :meth:`_place`."""
        return self._moved(self._q.objects, self._stamps, i)

    def _hull(self, i: int):
        """Part ``i``'s convex hull's FCL object, at the pose of the last :meth:`_place`."""
        return self._moved(self._q.hulls, self._hull_stamps, i)

    def _moved(self, objects: list, stamps: list[int], i: int):
        obj = objects[i]
        if stamps[i] != self._version:
            pose = self._placed[i]
            obj.setRotation(pose[:3, :3])
            obj.setTranslation(pose[:3, 3])
            stamps[i] = self._version
        return obj

    def _in_bounds(self, q: np.ndarray) -> bool:
        for x, lo, hi in zip(q.tolist(), self._lower, self._upper, strict=True):
            if not lo <= x <= hi:
                return False
        return True

    # ------------------------------------------------------------------ states
    def _touching(self, poses: np.ndarray, first_only: bool) -> list[tuple[int, int | str]]:
        """What touches at the placed state: ``(part, obstacle index)`` and ``(part, "self:" +
        other part)`` entries (the first only, when ``first_only``).
        """
        q, stats = self._q, self.stats
        found: list[tuple[int, int | str]] = []
        obstacles = self.world.obstacles
        centres = poses[:, :3, 3]
        parts, pairs = self._candidates(poses)
        for i, surface in parts:
            r = self._radii[i] + self._margin
            box = (centres[i] - r).tolist(), (centres[i] + r).tolist()
            if not surface:
                touches = False  # clear of every obstacle: only the inside test is left
            elif self._pads[i]:
                touches = self._within_padding(i, centres[i])
            else:  # the hull holds the part: where it touches nothing neither does the part
                touches = obstacles.collide(self._hull(i), *box, q, stats) and obstacles.collide(
                    self._obj(i), *box, q, stats
                )
            if touches or self._inside(i, poses[i]):
                found.append((i, self._which_obstacle(self._obj(i), self._pads[i])))
                if first_only:
                    return found
        for k in pairs:
            a, b = self._pairs[k]
            pad = self._pads[a] + self._pads[b]
            if pad:
                hit = self._pair_distance(self._hull(a), self._hull(b)) <= pad
                hit = hit and self._pair_distance(self._obj(a), self._obj(b)) <= pad
            else:
                t0 = time.perf_counter()
                hit = fcl.collide(self._hull(a), self._hull(b), q.request, q.result) > 0
                if hit:
                    q.result.contacts.clear()
                    hit = fcl.collide(self._obj(a), self._obj(b), q.request, q.result) > 0
                stats.backend_time += time.perf_counter() - t0
            if hit:
                q.result.contacts.clear()
                found.append((a, f"self:{b}"))
                if first_only:
                    return found
        return found

    def _candidates(self, poses: np.ndarray) -> tuple[list[tuple[int, bool]], list[int]]:
        """The parts the state check must look at, each with whether its surface needs FCL (else
        only the inside test), and the self pairs it must ask FCL about, at ``poses (P, 4, 4)``.

        The reference takes every part whose box (its bounding sphere grown by the obstacles'
        margin) meets an obstacle's box, and every pair whose bounding spheres come that close;
        the sphere broad phase leaves out those its covers clear
        (:func:`~oirrt3d.collision.sphere_kernels.todo_at`).
        """
        if self._kernels is not None:
            part_todo, pair_todo = self._kernels.todo(
                poses, self._margin, self.world.near_boxes, self.world.listed_inner, self._part_solid, self._settled,
                self._pair_settled, _CLEAR,
            )  # fmt: skip
            parts = [(i, part_todo[i] == 2) for i in np.flatnonzero(part_todo).tolist()]
            return parts, np.flatnonzero(pair_todo).tolist()
        parts = []
        centres = poses[:, :3, 3]
        if len(self.world.obstacles):
            r = self._radii[:, None] + self._margin
            lo, hi = centres - r, centres + r
            near = np.all(
                (lo[:, None, :] <= self._boxes[None, :, 3:]) & (hi[:, None, :] >= self._boxes[None, :, :3]), axis=2
            )
            parts = [(i, True) for i in np.flatnonzero(near.any(axis=1)).tolist()]
        pa, pb = self._pair_index
        gap = np.linalg.norm(centres[pa] - centres[pb], axis=1) - self._pair_radii
        return parts, np.flatnonzero(gap <= self._margin).tolist()

    def _within_padding(self, i: int, centre: np.ndarray) -> bool:
        """Does padded part ``i`` (placed) come within its padding of an obstacle? Its hull's
        distance first (a lower bound), then its shape's.
        """
        pad, gaps = self._pads[i], self._box_gaps(centre) - self._radii[i]
        return self._obstacle_distance(i, gaps, hull=True) <= pad and self._obstacle_distance(i, gaps, False) <= pad

    def _which_obstacle(self, obj, pad: float = 0.0) -> int:
        """The index of an obstacle the placed ``obj`` touches or is inside of, or comes within
        ``pad`` of (-1: none found).
        """
        q = self._q
        for k, other in enumerate(self.world.obstacles.objects):
            if pad and fcl.distance(obj, other, q.distance_request, q.distance_result) <= pad:
                return k
            if fcl.collide(obj, other, q.request, q.result) > 0:
                q.result.contacts.clear()
                return k
        return -1

    def _inside(self, i: int, pose: np.ndarray) -> bool:
        """Is part ``i`` (placed at ``pose``, touching no surface) wholly inside a solid obstacle,
        or an obstacle piece wholly inside it?
        """
        world = self.world
        R, t = pose[:3, :3], pose[:3, 3]
        if world.solids and world.solids.contain_any(world.part_points[i] @ R.T + t):
            return True
        solid = world.part_solids[i]
        if solid is not None and len(world.inner_points):
            r = self.robot.parts[i].radius
            # the tree's candidates a hair wider, the radius itself then as it always was
            points = world.inner_points[world.inner_tree.query_ball_point(t, r * (1.0 + 1e-9) + 1e-12)]
            near = points[np.linalg.norm(points - t, axis=1) <= r]
            if len(near) and solid.contains((near - t) @ R).any():
                return True
        return False

    def _collides(self, q: np.ndarray) -> bool:
        return bool(self._touching(self._place(q), first_only=True))

    def contacts(self, q: np.ndarray) -> list[tuple[str, str | int]]:
        """What touches at ``q``: ``(link, other link)`` for a self-collision pair and ``(link,
        obstacle index)`` for an obstacle (-1: inside one without touching a surface), each once;
        empty when ``q`` is free (limits are not looked at).
        """
        names, parts = self.robot.link_names, self.robot.parts
        out: list[tuple[str, str | int]] = []
        for i, what in self._touching(self._place(q), first_only=False):
            link = names[parts[i].link]
            out.append((link, names[parts[int(what[5:])].link]) if isinstance(what, str) else (link, what))
        return list(dict.fromkeys(out))

    def explain(self, q: np.ndarray) -> list[str]:
        """What touches at ``q``, in words: ``"panda_hand touches obstacles[2]"``, ``"panda_link7
        touches panda_link2"`` (empty when ``q`` is free; limits are not looked at).
        """
        out = []
        for link, what in self.contacts(q):
            if isinstance(what, str):
                out.append(f"{link} touches {what}")
            else:
                out.append(
                    f"{link} touches {self.obstacles[what].key}" if what >= 0 else f"{link} is inside an obstacle"
                )
        return out

    # ------------------------------------------------------------------ segments
    def _ends_free(self, a: np.ndarray, b: np.ndarray) -> bool:
        return not self._touching(self._place(b), True) and not self._touching(self._place(a), True)

    def _item_distance(self, i: int, j: int, gaps: np.ndarray | None) -> float:
        """Part ``i``'s distance from the obstacles when ``gaps`` is given (as for
        :meth:`_obstacle_distance`), else from part ``j``: the hulls' first, a lower bound, then
        the shapes' own where the hulls come close; less the parts' padding.
        """
        if gaps is not None:
            pad = self._pads[i]
            d = self._obstacle_distance(i, gaps, hull=True)
            return (self._obstacle_distance(i, gaps, hull=False) if d - pad < self._exact_below else d) - pad
        pad = self._pads[i] + self._pads[j]
        d = self._pair_distance(self._hull(i), self._hull(j))
        return (self._pair_distance(self._obj(i), self._obj(j)) if d - pad < self._exact_below else d) - pad

    def _box_gaps(self, p: np.ndarray) -> np.ndarray:
        """A lower bound on the distance from the point ``p`` to each obstacle ``(k,)``: to its
        world box, or for a cloud of cells, where larger, its bound by its few boxes and its
        distance field (:func:`~oirrt3d.collision.sphere_kernels.cloud_gaps`).
        """
        gaps = box_gaps(self._boxes, p)
        if self._fields is not None:
            meta, values, obstacles = self._fields
            cloud_gaps(p, meta, values, obstacles, gaps)
        return gaps

    def _obstacle_distance(self, i: int, gaps: np.ndarray, hull: bool) -> float:
        """FCL's distance from part ``i`` (or its hull: a lower bound) to the nearest obstacle,
        a cloud of cells' bounded as :meth:`_distance_to_cells` bounds it; ``gaps (k,)`` bound
        each obstacle's distance from below, so the obstacles are taken nearest first and those
        that cannot beat the best so far are never asked (<= 0 in contact).
        """
        world, q = self.world, self._q
        obj, others = (self._hull(i), world.obstacle_hulls) if hull else (self._obj(i), world.obstacles.objects)
        best, backend = math.inf, 0.0
        for k in np.argsort(gaps).tolist():
            if gaps[k] >= best:
                break
            t0 = time.perf_counter()
            if not self._cells[k]:
                d = fcl.distance(obj, others[k], q.distance_request, q.distance_result)
                self.stats.backend_distances += 1
            elif gaps[k] >= CELLS_REACH + self._pads[i]:
                d = gaps[k]  # the field's bound is as much as the nearby boxes could give
            else:
                d = max(self._distance_to_cells(i, k, hull), gaps[k])
            backend += time.perf_counter() - t0
            best = min(best, float(d))
        self.stats.backend_time += backend
        return best

    def _distance_to_cells(self, i: int, k: int, hull: bool) -> float:
        """A lower bound on part ``i``'s distance (or its hull's), placed, to cloud ``k``'s merged
        boxes: the least gap of the boxes within :data:`CELLS_REACH` (or that reach, when none
        is so near) where that gap is at least ``w``, and else FCL's own up to that reach (a
        link that grazes the cloud then takes steps as long as its true distance allows). ``w``
        is 2 mm, or four contact tolerances if more, plus the part's padding: beyond every
        distance the checks compare against exactly. The sphere kernels take the same first
        steps themselves (:func:`~oirrt3d.collision.sphere_kernels.advance_among_cells`). FCL's
        own distance to the octree takes milliseconds, to a mesh tens of them.

        Each nearby box's gap (to the part's box and slabs, :func:`boxes_near_part`, both in the
        part's frame) bounds the hull's distance from below. Below ``w`` the boxes are measured
        nearest first by it; the shape's distance is asked only of a box whose hull distance
        (measured at this placement, if the hull's was asked first) is below the best so far.
        """
        within = self._cells_within + self._pads[i]
        boxes = self.world.boxes_of(k)
        known = self._near_cells.get((i, k))
        if known is not None and known[0] == self._version:
            _, near, lower, measured = known
        else:
            if k not in self._q.near:
                self._q.near[k] = (np.empty(len(boxes.objects), dtype=np.int64), np.empty(len(boxes.objects)))
            near, lower = self._q.near[k]
            n = self._boxes_near(i, k, self._placed[i], CELLS_REACH + self._pads[i], within, near, lower)
            near, lower, measured = near[:n].copy(), lower[:n].copy(), np.zeros(n, dtype=bool)
            self._near_cells[(i, k)] = (self._version, near, lower, measured)
        least = float(lower.min()) if len(lower) else CELLS_REACH + self._pads[i]
        if least >= within:
            return least
        q, best = self._q, CELLS_REACH + self._pads[i]
        shape = self._hull(i) if hull else self._obj(i)
        for b in np.argsort(lower).tolist():
            if lower[b] >= best:
                break
            if not measured[b]:  # the hull's distance, a lower bound of the shape's
                lower[b] = fcl.distance(self._hull(i), boxes.object(near[b]), q.distance_request, q.distance_result)
                measured[b] = True
                self.stats.backend_distances += 1
                if lower[b] >= best:
                    continue
            d = lower[b] if hull else fcl.distance(shape, boxes.object(near[b]), q.distance_request, q.distance_result)
            self.stats.backend_distances += not hull
            best = min(best, float(d))
            if best <= 0.0:
                break
        return best

    def _boxes_near(self, i: int, k: int, pose: np.ndarray, below: float, beyond: float, index: np.ndarray,
                    gaps: np.ndarray) -> int:  # fmt: skip
        """:func:`boxes_near_part` of part ``i`` at ``pose (4, 4)`` among cloud ``k``'s boxes."""
        boxes, (middle, half) = self.world.boxes_of(k), self._part_boxes[i]
        g = boxes.grid
        slabs = self._part_slabs[i]
        return boxes_near_part(boxes.bounds, boxes.centres, boxes.halves, boxes.rotation, g.origin, g.side, g.shape,
                               g.start, g.boxes, g.first, pose, middle, half, SLAB_DIRECTIONS, slabs, below, beyond,
                               index, gaps)  # fmt: skip

    def _pair_distance(self, o1, o2) -> float:
        return fcl_distance(o1, o2, self._q, self.stats)

    # ------------------------------------------------------------------ distances
    def _closest(self, q: np.ndarray, with_self: bool = True):
        """At a free ``q``: ``(distance, part, point on it, other part or -1, point on the other or
        on the obstacle, obstacle index or -1)`` of the closest pair, world frame (less the parts'
        padding); None in collision or with nothing to be near.
        """
        poses = self._place(q)
        if self._touching(poses, True):
            return None
        best = None
        request = fcl.DistanceRequest(enable_nearest_points=True)
        for i in self._moving:
            obj = self._obj(i)
            for k, other in enumerate(self.world.obstacles.objects):
                res = fcl.DistanceResult()
                d = fcl.distance(obj, other, request, res) - self._pads[i]
                if best is None or d < best[0]:
                    best = (d, i, np.array(res.nearest_points[0]), -1, np.array(res.nearest_points[1]), k)
        if with_self:
            for i, j in self._pairs:
                res = fcl.DistanceResult()
                d = fcl.distance(self._obj(i), self._obj(j), request, res) - self._pads[i] - self._pads[j]
                if best is None or d < best[0]:
                    best = (d, i, np.array(res.nearest_points[0]), j, np.array(res.nearest_points[1]), -1)
        return best

    def _clearance(self, q: np.ndarray) -> float:
        """Distance from the robot at ``q`` to the nearest obstacle or self-collision pair (0 in
        collision, inf with neither).
        """
        if not self._in_bounds(q):
            return 0.0
        best = self._closest(q)
        if best is None:
            return 0.0 if self._touching(self._place(q), True) else math.inf
        return max(float(best[0]), 0.0)

    def _nearest(self, q: np.ndarray) -> Contact | None:
        """Closest points between the robot and the obstacles at a collision-free ``q`` (world
        frame; None in collision or without obstacles).
        """
        best = self._closest(q, with_self=False)
        if best is None:
            return None
        d, _, p, _, o, k = best
        n = p - o
        return Contact(float(d), p, o, n / max(float(np.linalg.norm(n)), 1e-300), k)

    def _gradient(self, q: np.ndarray) -> tuple[float, np.ndarray] | None:
        """Clearance at a collision-free ``q`` and its gradient ``(n,)`` in the chart: the unit
        normal at the closest points times the Jacobian of the robot's closest point (for a
        self pair, the difference of the two points' Jacobians). None in collision.
        """
        best = self._closest(q)
        if best is None:
            return None
        d, i, p, j, o, _ = best
        n = p - o
        n = n / max(float(np.linalg.norm(n)), 1e-300)
        parts = self.robot.parts
        J = self.robot.point_jacobian(q, parts[i].link, p)
        if j >= 0:
            J = J - self.robot.point_jacobian(q, parts[j].link, o)
        return float(d), n @ J
