"""A point cloud's cells in the collision layer: the octree holds exactly the cells, the distance
field never overstates a distance, a part's slabs hold it, the nearby boxes are every box near a
part with a gap that never overstates its distance, and a checker over one cloud obstacle gives
the verdicts of the same cells given as boxes."""

from __future__ import annotations

import sys
from pathlib import Path

import fcl
import numpy as np
import pytest
import trimesh
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy import ndimage

import oirrt3d
from oirrt3d.collision.arm import CELLS_REACH, SLAB_DIRECTIONS, CloudField, part_support
from oirrt3d.collision.cells import BoxGrid, DistanceField, cell_boxes, octree
from oirrt3d.collision.sphere_kernels import _cells_bound, cloud_gaps, field_arrays
from oirrt3d.collision.world import fcl_geometry
from oirrt3d.moveit import with_moveit, write_moveit
from oirrt3d.obstacles import Cells, cells_as_boxes
from oirrt3d.pointcloud import PointCloud
from oirrt3d.robots.model import Geometry

cell_sets = st.lists(st.tuples(*[st.integers(-6, 5)] * 3), min_size=1, max_size=80, unique=True)


def _boxes(cells: Cells) -> list[fcl.CollisionObject]:
    lower, upper = cells.boxes
    return [
        fcl.CollisionObject(fcl.Box(*(hi - lo)), fcl.Transform(0.5 * (lo + hi)))
        for lo, hi in zip(lower, upper, strict=True)
    ]


@settings(max_examples=30, deadline=None)
@given(cell_sets, st.integers(0, 2**31 - 1))
def test_the_octree_holds_exactly_the_cells(keys, seed):
    cells = Cells(np.array(keys), 0.1)
    tree = fcl.CollisionObject(octree(cells.keys, cells.resolution), fcl.Transform())
    boxes = _boxes(cells)
    rng = np.random.default_rng(seed)
    request = fcl.CollisionRequest()
    for centre in rng.uniform(-0.8, 0.8, (40, 3)):
        probe = fcl.CollisionObject(fcl.Sphere(float(rng.uniform(0.005, 0.08))), fcl.Transform(centre))
        hit = fcl.collide(probe, tree, request, fcl.CollisionResult()) > 0
        assert hit == any(fcl.collide(probe, b, request, fcl.CollisionResult()) > 0 for b in boxes)
        if not hit:
            d = fcl.distance(probe, tree, fcl.DistanceRequest(), fcl.DistanceResult())
            nearest = min(fcl.distance(probe, b, fcl.DistanceRequest(), fcl.DistanceResult()) for b in boxes)
            assert d == pytest.approx(nearest, abs=1e-6)


@settings(max_examples=30, deadline=None)
@given(cell_sets, st.integers(0, 2**31 - 1))
def test_the_distance_field_never_overstates_a_distance(keys, seed):
    cells = Cells(np.array(keys), 0.1)
    field = DistanceField.of(cells.keys, cells.resolution)
    lower, upper = cells.boxes
    points = np.random.default_rng(seed).uniform(-1.2, 1.2, (300, 3))
    outside = np.maximum(np.maximum(lower[None] - points[:, None], points[:, None] - upper[None]), 0.0)
    exact = np.sqrt((outside**2).sum(axis=2)).min(axis=1)
    bound = field.bound(points)
    assert np.all(bound <= exact + 1e-12)
    assert np.all(field.bound((cells.keys + 0.5) * cells.resolution) == 0.0)
    lo, hi = cells.bounds
    in_grid = np.all((points > lo - 0.25) & (points < hi + 0.25), axis=1)  # the field reaches 0.3 m out
    assert np.all(bound[in_grid] >= exact[in_grid] - np.sqrt(3) * cells.resolution - 1e-12)  # and is not idle


@settings(max_examples=40, deadline=None)
@given(cell_sets)
def test_the_pieces_of_cells_are_their_connected_parts(keys):
    cells = Cells(np.array(keys), 0.1)
    points, sides = cells.pieces
    lo = cells.keys.min(axis=0)
    grid = np.zeros(tuple(cells.keys.max(axis=0) - lo + 1), dtype=bool)
    grid[tuple((cells.keys - lo).T)] = True
    labels, count = ndimage.label(grid, structure=np.ones((3, 3, 3), dtype=bool))  # corners connect
    assert len(points) == count
    found = labels[tuple((np.floor(points / 0.1).astype(int) - lo).T)]
    assert sorted(found.tolist()) == list(range(1, count + 1))  # one point in each piece
    extents = [[s.stop - s.start for s in piece] for piece in ndimage.find_objects(labels)]
    assert np.allclose(sides, 0.1 * np.array(extents)[found - 1])


@settings(max_examples=40, deadline=None)
@given(cell_sets, st.integers(1, 12))
def test_a_clouds_few_boxes_hold_its_cells_and_each_is_the_box_of_the_cells_in_it(keys, most):
    keys = np.array(keys)
    lower, upper = cell_boxes(keys, most)
    assert 1 <= len(lower) <= most
    inside = np.all((keys[:, None] >= lower[None]) & (keys[:, None] < upper[None]), axis=2)  # (cells, boxes)
    assert inside.any(axis=1).all()
    for b in range(len(lower)):  # no face of a box stands off its cells
        assert keys[inside[:, b]].min(axis=0).tolist() == lower[b].tolist()
        assert (keys[inside[:, b]].max(axis=0) + 1).tolist() == upper[b].tolist()


def _cabinet(n: int = 40, wall: int = 2) -> np.ndarray:
    """The cells of an open cabinet ``n`` cells a side: a floor, a back, two sides and a shelf
    half way up, each ``wall`` cells thick."""
    i, j, k = np.meshgrid(*[np.arange(n)] * 3, indexing="ij")
    board = (k < wall) | (i >= n - wall) | (j < wall) | (j >= n - wall) | ((k >= n // 2) & (k < n // 2 + wall))
    return np.argwhere(board)


def test_a_scanned_cabinets_few_boxes_are_its_boards_and_leave_its_inside_free():
    keys = _cabinet()
    lower, upper = cell_boxes(keys)
    assert len(lower) <= 6 and np.prod(upper - lower, axis=1).sum() <= 1.2 * len(keys)
    field = DistanceField.of(keys, 0.01)
    inside = np.array([[0.15, 0.2, 0.1], [0.2, 0.2, 0.3]])  # between the floor, the shelf and the walls
    assert np.all(field.bound(inside) >= 0.07)
    sparse = keys[np.random.default_rng(5).random(len(keys)) < 0.3]  # a thin scan misses most cells
    lower, upper = cell_boxes(sparse)
    assert len(lower) <= 6 and np.all(np.min(upper - lower, axis=1) <= 2)


def test_the_kernels_bound_a_moved_cloud_as_its_field_does():
    rod = np.array([[25 + i, 25 + i, i] for i in range(30)])  # its few boxes hold it loosely
    cells = Cells(np.vstack([_cabinet(20), rod, [[-6, 3, 2]]]), 0.05)
    field = DistanceField.of(cells.keys, cells.resolution)
    R = trimesh.transformations.rotation_matrix(0.7, [1.0, 2.0, -0.5])[:3, :3]
    t = np.array([0.3, -1.2, 0.8])
    meta, values, obstacles = field_arrays([CloudField(2, field, R, t, True)])
    points = np.random.default_rng(3).uniform(-0.5, 2.8, (2000, 3))  # cloud frame
    bound = field.bound(points)
    outside = np.maximum(np.maximum(field.lower[None] - points[:, None], points[:, None] - field.upper[None]), 0.0)
    by_boxes = np.sqrt((outside**2).sum(axis=2).min(axis=1))
    assert (bound > by_boxes).sum() > 100 and (bound == by_boxes).sum() > 100  # both bounds tell
    for p, expected in zip(points @ R.T + t, bound.tolist(), strict=True):
        gaps = np.zeros(3)
        cloud_gaps(p, meta, values, obstacles, gaps)
        assert gaps[:2].tolist() == [0.0, 0.0] and gaps[2] == pytest.approx(expected, abs=1e-12)


@pytest.mark.parametrize(
    "geometry",
    [
        Geometry("box", np.array([0.1, 0.3, 0.05]), np.eye(4), trimesh.creation.box((0.1, 0.3, 0.05))),
        Geometry("cylinder", np.array([0.04, 0.2]), np.eye(4), trimesh.creation.cylinder(0.04, 0.2)),
        Geometry("sphere", np.array([0.07]), np.eye(4), trimesh.creation.icosphere(2, 0.07)),
        Geometry("mesh", np.zeros(0), np.eye(4), trimesh.creation.capsule(0.1, 0.03)),
    ],
    ids=["box", "cylinder", "sphere", "mesh"],
)
def test_a_parts_slabs_hold_its_shape_and_touch_it(geometry):
    shape = {
        "box": lambda: trimesh.creation.box(geometry.size),
        "cylinder": lambda: trimesh.creation.cylinder(*geometry.size, sections=720),
        "sphere": lambda: trimesh.creation.icosphere(5, geometry.size[0]),
        "mesh": lambda: geometry.mesh,
    }[geometry.kind]()
    support = part_support(geometry, SLAB_DIRECTIONS)
    reached = (shape.vertices @ SLAB_DIRECTIONS.T).max(axis=0)
    assert np.all(reached <= support + 1e-12)
    assert np.allclose(reached, support, atol=1e-4 * np.abs(shape.extents).max())


def test_a_box_grid_lists_each_box_in_every_bucket_it_overlaps():
    rng = np.random.default_rng(4)
    lower = rng.uniform(-1.0, 1.0, (300, 3))
    bounds = np.vstack([lower.T, (lower + rng.uniform(0.0, 0.3, (300, 3))).T])
    grid = BoxGrid.of(bounds, 0.1)
    for u in rng.integers(0, np.prod(grid.shape), 200).tolist():
        cell = np.array(np.unravel_index(u, tuple(grid.shape)))
        lo, hi = grid.origin + cell * grid.side, grid.origin + (cell + 1) * grid.side
        overlapping = np.flatnonzero(np.all((bounds[:3].T <= hi) & (bounds[3:].T >= lo), axis=1))
        listed = grid.boxes[grid.start[u] : grid.start[u + 1]]
        assert set(overlapping.tolist()) <= set(listed.tolist())
        assert np.all(np.all((bounds[:3, listed].T <= hi + 1e-12) & (bounds[3:, listed].T >= lo - 1e-12), axis=1))


def _shelf_scan(points: int, resolution: float):
    """panda_shelf's shelf as a scanned cloud, and the same cells as boxes."""
    scene = oirrt3d.load_scene("panda_shelf")
    surfaces = trimesh.util.concatenate([o.mesh for o in scene.obstacles])
    samples, _ = trimesh.sample.sample_surface(surfaces, points, seed=7)
    for name in scene.world.names():
        scene.world.remove(name)
    scene.world.add("scan", PointCloud(samples, resolution))
    boxes = oirrt3d.load_scene("panda_shelf")
    boxes.replace_obstacles(cells_as_boxes(scene.obstacles[0]))
    return scene, boxes


@pytest.fixture(scope="module")
def shelf_scan():
    """A 20 000-point scan of panda_shelf's shelf in 1 cm cells, and its merged boxes in FCL (the
    tests only read it: each places the arm itself)."""
    cloud, _ = _shelf_scan(20000, 0.01)
    merged = cloud.checker.world.boxes_of(0)
    return cloud, [merged.object(b) for b in range(len(merged.objects))]


def test_the_boxes_that_say_a_link_is_near_a_moved_cloud_hold_every_cell():
    scene = oirrt3d.load_scene("panda_shelf")
    for name in scene.world.names()[1:]:  # the floor stays: a mesh among the cloud's boxes
        scene.world.remove(name)
    keys = np.vstack([_cabinet(20), [[30, 30, 30]]])
    pose = trimesh.transformations.rotation_matrix(0.4, [0.0, 1.0, 2.0])
    pose[:3, 3] = [0.5, -0.4, 0.05]
    scene.world.add("scan", PointCloud((keys + 0.5) * 0.02, 0.02, self_filter=False), pose)
    world = scene.checker.world
    near = world.near_boxes
    assert len(near) == 1 + len(world.fields[0].field.lower) < 10
    o = scene.obstacles[1]
    corners = np.array([[x, y, z] for x in (0, 1) for y in (0, 1) for z in (0, 1)])
    points = ((o.cells.keys[:, None] + corners[None]) * o.cells.resolution).reshape(-1, 3) @ o.rotation.T + o.position
    held = np.all(
        (points[:, None] >= near[None, :, :3] - 1e-12) & (points[:, None] <= near[None, :, 3:] + 1e-12), axis=2
    )
    assert held[:, 1:].any(axis=1).all()
    assert np.array_equal(near[0], world.obstacles.boxes[0])


def test_an_arm_among_a_cloud_gets_the_verdicts_of_its_cells_as_boxes():
    cloud, boxes = _shelf_scan(4000, 0.03)
    assert [o.kind for o in cloud.obstacles] == ["cells"] and len(boxes.obstacles) > 50
    rng = np.random.default_rng(8)
    states = cloud.space.sample_uniform(rng, 300)
    valid = [cloud.is_valid(q) for q in states]
    assert valid == [boxes.is_valid(q) for q in states]
    assert 30 < sum(valid) < 270
    free = [q for q, v in zip(states, valid, strict=True) if v]
    segments = [(a, cloud.space.interpolate(a, b, 0.3)) for a, b in zip(free[:-1], free[1:], strict=True)][:40]
    segments = [(a, b) for a, b in segments if cloud.is_valid(b)]
    verdicts = [cloud.check_motion(a, b) for a, b in segments]
    assert verdicts == [boxes.check_motion(a, b) for a, b in segments]
    reference = cloud.checker.with_obstacles(cloud.obstacles)
    reference = type(reference)(cloud.robot, cloud.obstacles, broad_phase="bounding")
    assert verdicts == [reference.check_motion(a, b) for a, b in segments]
    assert 0 < sum(verdicts) < len(verdicts)


def test_an_arm_among_two_clouds_and_meshes_gets_the_verdicts_of_their_cells_as_boxes():
    """Clouds among other obstacles: each cloud's field, boxes and distances are its own."""
    cloud = oirrt3d.load_scene("panda_shelf")
    names = cloud.world.names()
    for name, seed in ((names[1], 1), (names[4], 2)):  # two boards become scans of themselves
        board = cloud.world[name][0]
        samples, _ = trimesh.sample.sample_surface(board.mesh, 3000, seed=seed)
        cloud.world.remove(name)
        cloud.world.add(f"scan of {name}", PointCloud(samples, 0.02))
    assert sorted(o.kind for o in cloud.obstacles).count("cells") == 2 and len(cloud.obstacles) == 7
    boxes = oirrt3d.load_scene("panda_shelf")
    boxes.replace_obstacles([b for o in cloud.obstacles for b in cells_as_boxes(o)])
    rng = np.random.default_rng(9)
    states = cloud.space.sample_uniform(rng, 200)
    valid = [cloud.is_valid(q) for q in states]
    assert valid == [boxes.is_valid(q) for q in states]
    free = [q for q, v in zip(states, valid, strict=True) if v]
    segments = [(a, cloud.space.interpolate(a, b, 0.6)) for a, b in zip(free[:-1], free[1:], strict=True)][:40]
    segments = [(a, b) for a, b in segments if cloud.is_valid(b)]
    verdicts = [cloud.check_motion(a, b) for a, b in segments]
    assert verdicts == [boxes.check_motion(a, b) for a, b in segments]
    reference = type(cloud.checker)(cloud.robot, cloud.obstacles, broad_phase="bounding")
    assert verdicts == [reference.check_motion(a, b) for a, b in segments]
    assert 0 < sum(verdicts) < len(verdicts)


def test_an_arm_sweeping_through_a_thin_scanned_wall_is_stopped_by_it():
    """A wall one cell thick, which a step too long would pass over: the verdicts of its cells as
    boxes, the sphere kernels clearing links by the nearby boxes as they advance."""
    cloud = oirrt3d.load_scene("panda_shelf")
    for name in cloud.world.names():
        cloud.world.remove(name)
    rng = np.random.default_rng(21)
    wall = np.column_stack([np.full(6000, 0.45), rng.uniform(-0.6, 0.6, 6000), rng.uniform(0.2, 1.0, 6000)])
    cloud.world.add("wall", PointCloud(wall, 0.01))
    boxes = oirrt3d.load_scene("panda_shelf")
    boxes.replace_obstacles(cells_as_boxes(cloud.obstacles[0]))
    states = [q for q in cloud.space.sample_uniform(rng, 300) if cloud.is_valid(q)]
    segments = list(zip(states[:-1], states[1:], strict=True))
    segments = segments[:60]
    verdicts = [cloud.check_motion(a, b) for a, b in segments]
    assert verdicts == [boxes.check_motion(a, b) for a, b in segments]
    assert 10 < sum(verdicts) < len(verdicts) - 10


def test_distances_to_a_clouds_nearby_boxes_are_fcls_to_every_box(shelf_scan):
    """The nearby boxes are taken nearest first by a bound and most are never asked: what is left
    is FCL's least distance over all of them, for the hull and for the shape, up to the reach
    where the boxes' least gap is inside the window, and else that gap, a bound between the
    window and the distance (or the reach)."""
    cloud, boxes = shelf_scan
    checker = cloud.checker
    window = checker._cells_within
    rng = np.random.default_rng(15)
    index, gaps = np.empty(len(boxes), dtype=np.int64), np.empty(len(boxes))
    request, result, compared, touching, bounded = fcl.DistanceRequest(), fcl.DistanceResult(), 0, 0, 0
    for q in cloud.space.sample_uniform(rng, 60):
        poses = checker._place(q)
        for i in checker._moving:
            if np.linalg.norm(poses[i][:3, 3] - [0.7, 0.0, 0.5]) > 0.6:  # far from the shelf
                continue
            within, reach = window + checker._pads[i], CELLS_REACH + checker._pads[i]
            n = checker._boxes_near(i, 0, poses[i], reach, within, index, gaps)
            least = gaps[:n].min() if n else reach
            for hull in (True, False):
                obj = checker._hull(i) if hull else checker._obj(i)
                exact = min(fcl.distance(obj, b, request, result) for b in boxes)
                got = checker._distance_to_cells(i, 0, hull)
                if exact <= 0.0:
                    assert got <= 0.0
                    touching += 1
                elif least < within:
                    assert got == pytest.approx(min(exact, reach), abs=1e-9)
                    compared += 1
                else:
                    assert least == got and within - 1e-12 <= got <= min(exact, reach) + 1e-9
                    bounded += got > 0.5 * min(exact, CELLS_REACH)  # and the bound is not idle
    assert compared > 5 and touching > 5 and bounded > 20


def test_a_distance_to_a_cloud_that_fcl_measures_is_not_cut_at_the_window(shelf_scan):
    """Where the boxes' least gap falls inside the window but the part is farther, FCL's distance
    is the answer, not the window: a link that grazes the cloud steps as far as it is free."""
    cloud, boxes = shelf_scan
    checker = cloud.checker
    default = checker._cells_within
    index, gaps = np.empty(len(boxes), dtype=np.int64), np.empty(len(boxes))
    request, result, found = fcl.DistanceRequest(), fcl.DistanceResult(), 0
    try:
        for q in cloud.space.sample_uniform(np.random.default_rng(18), 60):
            poses = checker._place(q)
            for i in checker._moving:
                reach = CELLS_REACH + checker._pads[i]
                n = checker._boxes_near(i, 0, poses[i], reach, reach, index, gaps)
                exact = min(fcl.distance(checker._hull(i), b, request, result) for b in boxes)
                least = gaps[:n].min() if n else reach
                if not 0.0 < least < exact - 1e-4 or exact > reach - 1e-3:
                    continue
                checker._cells_within = 0.5 * (least + exact) - checker._pads[i]  # the gap inside, the hull beyond
                checker._place(q)  # a new placement: nothing kept from the last window
                assert checker._distance_to_cells(i, 0, True) == pytest.approx(exact, abs=1e-9)
                found += 1
                checker._cells_within = default
    finally:
        checker._cells_within = default
    assert found > 10


def test_the_boxes_near_a_part_are_every_box_near_its_hull_with_lower_bounds(shelf_scan):
    cloud, boxes = shelf_scan
    checker = cloud.checker
    index, gaps = np.empty(len(boxes), dtype=np.int64), np.empty(len(boxes))
    request, result, listed, tight = fcl.DistanceRequest(), fcl.DistanceResult(), 0, 0
    for q in cloud.space.sample_uniform(np.random.default_rng(16), 20):
        poses = checker._place(q)
        for i in checker._moving:
            below, beyond = 0.03, 0.002
            n = checker._boxes_near(i, 0, poses[i], below, below, index, gaps)
            hull = checker._hull(i)
            exact = np.array([fcl.distance(hull, b, request, result) for b in boxes])
            near = dict(zip(index[:n].tolist(), gaps[:n].tolist(), strict=True))
            assert set(np.flatnonzero(exact < below).tolist()) <= set(near)
            for b, gap in near.items():
                assert gap <= max(exact[b], 0.0) + 1e-9 and gap < below
                tight += exact[b] > 0.005 and gap > 0.8 * exact[b]
            listed += n
            # measured only as far as matters: the least gap, and every gap below beyond, the same
            m = checker._boxes_near(i, 0, poses[i], below, beyond, index, gaps)
            early = dict(zip(index[:m].tolist(), gaps[:m].tolist(), strict=True))
            assert early.keys() >= near.keys()  # a box may be left before its gap reaches below
            assert all(early[b] == gap or (gap >= beyond and early[b] <= gap) for b, gap in near.items())
            assert all(gap >= beyond for b, gap in early.items() if b not in near)
            assert min(early.values(), default=1.0) == min(near.values(), default=1.0)
    assert listed > 200 and tight > 0.3 * listed


def test_the_kernels_bound_on_a_links_distance_to_a_cloud_is_below_fcls(shelf_scan):
    """What the sphere kernels clear a link with near a cloud, never above FCL's distance."""
    cloud, boxes = shelf_scan
    checker = cloud.checker
    kernels = checker._kernels
    radii, pads, *_, field_meta, field_values, _, _ = kernels.geometry
    index, gaps = np.empty(len(boxes), dtype=np.int64), np.empty(len(boxes))
    request, result, cleared, handed = fcl.DistanceRequest(), fcl.DistanceResult(), 0, 0
    for q in cloud.space.sample_uniform(np.random.default_rng(17), 40):
        _, parts = kernels.place(q)
        checker._place(q)
        for i in checker._moving:
            within, reach = checker._cells_within + pads[i], CELLS_REACH + pads[i]
            bound = _cells_bound(i, parts, radii, field_meta, field_values, *kernels.cells, within, reach, index,
                                 gaps)  # fmt: skip
            if bound == -np.inf:
                handed += 1
                continue
            exact = min(fcl.distance(checker._hull(i), b, request, result) for b in boxes)
            assert within <= bound <= max(exact, 0.0) + 1e-9
            cleared += bound < reach
    assert cleared > 20 and handed > 5


def test_a_mesh_robot_among_a_cloud_and_boxes_gets_the_verdicts_of_all_boxes(write_scene):
    text = """
name = "plank among a cloud"
[robot]
shape = "mesh"
mesh = "meshes/plank.stl"
dofs = "se3"
[space]
lower = [0.0, 0.0, 0.0]
upper = [10.0, 10.0, 4.0]
[problem]
start = [1.5, 1.5, 2.0, 0.0, 0.0, 0.0, 1.0]
goal = [8.5, 8.5, 2.0, 0.0, 0.0, 0.0, 1.0]
[[obstacles]]
box = [1.0, 1.0, 1.0]
position = [3.0, 7.0, 2.0]
"""
    cloud = oirrt3d.load_scene(write_scene(text))
    rng = np.random.default_rng(9)
    wall = np.column_stack([rng.uniform(4.8, 5.2, 8000), rng.uniform(1.0, 9.0, 8000), rng.uniform(0.0, 4.0, 8000)])
    cloud.world.add("scan", PointCloud(wall, 0.25), pose=np.eye(4))
    boxes = oirrt3d.load_scene(write_scene(text))
    boxes.replace_obstacles([boxes.obstacles[0], *cells_as_boxes(cloud.obstacles[1])])
    states = cloud.space.sample_uniform(rng, 300)
    assert [cloud.is_valid(q) for q in states] == [boxes.is_valid(q) for q in states]
    pairs = [(a, cloud.space.interpolate(a, b, 0.2)) for a, b in zip(states[:-1], states[1:], strict=True)]
    pairs = [(a, b) for a, b in pairs if cloud.is_valid(a) and cloud.is_valid(b)][:60]
    verdicts = [cloud.check_motion(a, b) for a, b in pairs]
    assert verdicts == [boxes.check_motion(a, b) for a, b in pairs] and 0 < sum(verdicts) < len(verdicts)
    assert cloud.checker.clearance(cloud.start) == pytest.approx(boxes.checker.clearance(cloud.start), abs=1e-6)


def test_a_sparse_clouds_pieces_inside_a_part_are_found_by_its_field():
    scene = oirrt3d.load_scene("panda_shelf")
    scene.replace_obstacles([])
    rng = np.random.default_rng(12)
    specks = rng.uniform([-0.6, -0.6, 0.05], [0.6, 0.6, 1.0], (300, 3))  # lone cells, some inside links
    scene.world.add("specks", PointCloud(specks, 0.01, self_filter=False))
    assert scene.checker.world.unlisted_clouds == {0}  # more pieces than are listed one by one
    boxes = oirrt3d.load_scene("panda_shelf")
    boxes.replace_obstacles(cells_as_boxes(scene.obstacles[0]))
    states = scene.space.sample_uniform(rng, 300)
    valid = [scene.is_valid(q) for q in states]
    assert valid == [boxes.is_valid(q) for q in states] and 0 < sum(valid) < 300
    # some speck lies wholly inside a link, touching none of its surface
    assert any(what == -1 for q in states for _, what in scene.checker.contacts(q))


def test_a_padded_arm_among_a_cloud_gets_the_verdicts_of_its_cells_as_boxes(tmp_path):
    """Links decimated with ``collision = "simplified"`` count their padding as contact: the
    distances to a cloud's nearby boxes reach past it."""
    sys.path.insert(0, str(Path(__file__).parent / "robots"))
    from generate import heavy_arm, heavy_scene

    path = tmp_path / "heavy.toml"
    path.write_text(heavy_scene(heavy_arm(tmp_path / "heavy", subdivisions=4), "simplified"))
    cloud = oirrt3d.load_scene(path)
    assert max(p.geometry.padding for p in cloud.robot.parts) > 0
    surfaces = trimesh.util.concatenate([o.mesh for o in cloud.obstacles])
    points, _ = trimesh.sample.sample_surface(surfaces, 3000, seed=13)
    cloud.replace_obstacles([])
    cloud.world.add("scan", PointCloud(points, 0.01, self_filter=False))
    boxes = oirrt3d.load_scene(path)
    boxes.replace_obstacles(cells_as_boxes(cloud.obstacles[0]))
    rng = np.random.default_rng(14)
    states = cloud.space.sample_uniform(rng, 400)
    valid = [cloud.is_valid(q) for q in states]
    assert valid == [boxes.is_valid(q) for q in states]
    free = states[valid]
    span = cloud.space.upper - cloud.space.lower
    segments = [(a, cloud.space.clip(a + rng.uniform(-1, 1, len(a)) * span * 0.1)) for a in free[:80]]
    verdicts = [cloud.check_motion(a, b) for a, b in segments]
    assert verdicts == [boxes.check_motion(a, b) for a, b in segments] and 0 < sum(verdicts) < len(verdicts)


def test_a_moved_cloud_keeps_its_octree_and_changes_the_verdicts():
    cloud, _ = _shelf_scan(4000, 0.03)
    before = fcl_geometry(cloud.obstacles[0])
    rng = np.random.default_rng(10)
    states = cloud.space.sample_uniform(rng, 200)
    valid = [cloud.is_valid(q) for q in states]
    pose = np.eye(4)
    pose[:3, 3] = [0.0, 0.0, 3.0]  # lifted out of reach
    cloud.world.move("scan", pose)
    assert fcl_geometry(cloud.obstacles[0]) is before
    assert cloud.obstacles[0].mesh.bounds[0, 2] > 2.9
    lifted = [cloud.is_valid(q) for q in states]
    assert sum(lifted) > sum(valid) and all(lifted[i] for i, v in enumerate(valid) if v)


def test_a_cloud_goes_to_moveit_as_its_boxes(tmp_path):
    cloud, boxes = _shelf_scan(2000, 0.04)
    write_moveit(cloud, tmp_path / "cell.yaml")
    empty = oirrt3d.load_scene("panda_shelf")
    for name in empty.world.names():
        empty.world.remove(name)
    back = with_moveit(empty, tmp_path / "cell.yaml")
    assert len(back.obstacles) == len(boxes.obstacles) and back.world.names() == ["scan"]
    states = cloud.space.sample_uniform(np.random.default_rng(11), 100)
    assert [back.is_valid(q) for q in states] == [cloud.is_valid(q) for q in states]


def test_a_robot_cannot_hold_a_cloud():
    cloud, _ = _shelf_scan(500, 0.05)
    with pytest.raises(ValueError, match="'scan' is a point cloud"):
        cloud.attach("scan")
    assert cloud.world.names() == ["scan"] and not cloud.attached
