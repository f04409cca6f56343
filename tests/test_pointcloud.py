"""Point clouds as obstacles: cells merged into boxes exactly, files read, the robot's own points
filtered out, a cloud in the way avoided."""

from __future__ import annotations

import numpy as np
import pytest
import trimesh
from hypothesis import given
from hypothesis import strategies as st

import oirrt3d
from oirrt3d.obstacles import merge_cells
from oirrt3d.pointcloud import PointCloud, binned, read_points
from oirrt3d.problem import verify_path
from oirrt3d.scene import SceneError

OPEN = """
name = "open"
[robot]
shape = "sphere"
radius = 0.1
dofs = "xyz"
[space]
lower = [0.0, 0.0, 0.0]
upper = [10.0, 10.0, 2.0]
[problem]
start = [1.0, 5.0, 1.0]
goal = [9.0, 5.0, 1.0]
"""


def wall_points(rng: np.random.Generator, n: int = 20000) -> np.ndarray:
    """A scan of a wall at x = 5 (y from 2 to 8, z from 0 to 2), 5 cm thick."""
    return np.column_stack([rng.uniform(4.975, 5.025, n), rng.uniform(2.0, 8.0, n), rng.uniform(0.0, 2.0, n)])


@given(st.lists(st.tuples(*[st.integers(-4, 4)] * 3), min_size=1, max_size=120, unique=True))
def test_the_boxes_cover_exactly_the_occupied_cells(cells):
    cells = np.array(cells)
    lower, upper = merge_cells(cells)
    covered = [
        (x, y, z)
        for lo, hi in zip(lower.tolist(), upper.tolist(), strict=True)
        for x in range(lo[0], hi[0])
        for y in range(lo[1], hi[1])
        for z in range(lo[2], hi[2])
    ]
    assert len(covered) == len(set(covered)) == len(cells)  # no cell twice
    assert set(covered) == set(map(tuple, cells.tolist()))


def test_a_cloud_that_blocks_the_straight_path_is_avoided(write_scene):
    scene = oirrt3d.load_scene(write_scene(OPEN))
    assert scene.check_motion(scene.start, scene.goal)
    scene.world.add("scan", PointCloud(wall_points(np.random.default_rng(0)), 0.05))
    (cloud,) = scene.world["scan"]
    assert scene.world.names() == ["scan"] and cloud.kind == "cells" and len(cloud.cells) > 1000
    assert not scene.check_motion(scene.start, scene.goal)
    result = oirrt3d.plan(scene, max_iterations=400, seed=2)
    assert result.solved and result.cost > float(np.linalg.norm(scene.goal - scene.start)) + 0.5
    assert verify_path(scene.problem, result.path)
    fine = [
        a + t * (b - a) for a, b in zip(result.path[:-1], result.path[1:], strict=True) for t in np.linspace(0, 1, 400)
    ]
    assert all(scene.is_valid(q) for q in fine)  # an independent fine check, 400 states a segment
    # every scanned point is inside the obstacle: the robot's centre may never sit on one
    for p in wall_points(np.random.default_rng(1), 200):
        assert not scene.is_valid(p)


def write_pcd(path, points, binary: bool) -> None:
    fields = "FIELDS x y z intensity\nSIZE 4 4 4 4\nTYPE F F F F\nCOUNT 1 1 1 1\n"
    head = f"# .PCD v0.7\nVERSION 0.7\n{fields}WIDTH {len(points)}\nHEIGHT 1\nPOINTS {len(points)}\n"
    rows = np.column_stack([points, np.ones(len(points))]).astype("<f4")
    if binary:
        path.write_bytes((head + "DATA binary\n").encode() + rows.tobytes())
    else:
        path.write_text(head + "DATA ascii\n" + "\n".join(" ".join(f"{v:.7g}" for v in r) for r in rows) + "\n")


def test_ply_and_pcd_files_read_the_same_points(tmp_path):
    points = np.random.default_rng(3).uniform(-1, 1, (500, 3)).astype(np.float32).astype(float)
    trimesh.PointCloud(points).export(tmp_path / "scan.ply")
    write_pcd(tmp_path / "scan.pcd", points, binary=False)
    write_pcd(tmp_path / "scanb.pcd", points, binary=True)
    for name in ("scan.ply", "scan.pcd", "scanb.pcd"):
        np.testing.assert_allclose(read_points(tmp_path / name), points, atol=1e-6, err_msg=name)
    (tmp_path / "bad.pcd").write_text("FIELDS x y\nSIZE 4 4\nTYPE F F\nCOUNT 1 1\nPOINTS 1\nDATA ascii\n1 2\n")
    with pytest.raises(ValueError, match="bad.pcd: FIELDS: expected x, y and z, got x y"):
        read_points(tmp_path / "bad.pcd")
    text = (tmp_path / "scan.pcd").read_text().replace("DATA ascii", "DATA binary_compressed")
    (tmp_path / "zip.pcd").write_text(text)
    with pytest.raises(ValueError, match="DATA binary_compressed is not supported"):
        read_points(tmp_path / "zip.pcd")


def test_a_scene_file_takes_points_with_a_resolution(write_scene, tmp_path):
    local = wall_points(np.random.default_rng(4)) - [5.0, 5.0, 1.0]  # in the sensor's frame
    write_pcd(tmp_path / "wall.pcd", local, binary=True)
    text = OPEN + '[[obstacles]]\nname = "scan"\npoints = "wall.pcd"\nresolution = 0.05\nposition = [5.0, 5.0, 1.0]\n'
    scene = oirrt3d.load_scene(write_scene(text))
    assert scene.world.names() == ["scan"] and not scene.check_motion(scene.start, scene.goal)
    np.testing.assert_allclose(scene.world.pose("scan")[:3, 3], [5.0, 5.0, 1.0])
    assert "obstacles  1 point cloud (" in scene.summary()
    with pytest.raises(SceneError, match=r"obstacles\[0\]\.resolution: a points obstacle needs resolution"):
        oirrt3d.load_scene(write_scene(text.replace("resolution = 0.05\n", "")))
    with pytest.raises(SceneError, match=r"obstacles\[0\]\.resolution: only used with points obstacles"):
        oirrt3d.load_scene(write_scene(OPEN + "[[obstacles]]\nbox = [1, 1, 1]\nresolution = 0.1\n"))
    far = local.copy()
    far[0] = [400.0, 0.0, 0.0]  # 8 000 cells of 5 cm out: fine; at 1 cm, 40 000: too far for the octree
    write_pcd(tmp_path / "far.pcd", far, binary=True)
    assert oirrt3d.load_scene(write_scene(text.replace("wall.pcd", "far.pcd"))).world.names() == ["scan"]
    with pytest.raises(SceneError, match=r"obstacles\[0\]\.points: a cloud reaches at most 32768 cells \(327.68 m\)"):
        oirrt3d.load_scene(write_scene(text.replace("wall.pcd", "far.pcd").replace("0.05", "0.01")))
    with pytest.raises(SceneError, match=r"obstacles\[0\]\.points: .*missing.pcd"):
        oirrt3d.load_scene(write_scene(text.replace("wall.pcd", "missing.pcd")))


def test_the_robots_own_points_are_filtered_out(write_scene):
    scene = oirrt3d.load_scene(write_scene(OPEN))
    rng = np.random.default_rng(5)
    on_robot = scene.start + 0.1 * trimesh.sample.sample_surface_sphere(300)  # the robot's surface
    cloud = np.vstack([wall_points(rng, 5000), on_robot])
    kept = scene.world
    kept.add("scan", PointCloud(cloud, 0.05, padding=0.02))
    assert scene.is_valid(scene.start) and not scene.check_motion(scene.start, scene.goal)
    scene.world.remove("scan")
    scene.world.add("raw", PointCloud(cloud, 0.05, self_filter=False))
    assert not scene.is_valid(scene.start)


def test_an_arm_filters_itself_out_of_a_scan_of_the_cell():
    scene = oirrt3d.load_scene("panda_shelf")
    body = scene.kind.world_mesh(scene.start)
    rng = np.random.default_rng(6)
    points, _ = trimesh.sample.sample_surface(body, 4000, seed=6)
    shelf = np.vstack([o.mesh.sample(2000) for o in scene.obstacles])
    scene.world.add(
        "scan", PointCloud(np.vstack([points, shelf + rng.normal(0, 0.002, shelf.shape)]), 0.02, padding=0.01)
    )
    assert scene.is_valid(scene.start), scene.why_invalid(scene.start)
    assert len(scene.world["scan"][0].cells) > 10


@given(
    st.lists(st.tuples(*[st.floats(-3, 3, allow_nan=False)] * 3), min_size=1, max_size=200),
    st.sampled_from([0.1, 0.37, 1.0]),
)
def test_points_bin_into_the_cells_that_hold_them(points, resolution):
    points = np.array(points)
    cells, which = binned(points, resolution)
    expected = np.unique(np.floor(points / resolution).astype(np.int64), axis=0)
    assert sorted(map(tuple, cells.tolist())) == sorted(map(tuple, expected.tolist())) and len(cells) == len(expected)
    assert np.array_equal(cells[which], np.floor(points / resolution).astype(np.int64))
    assert np.array_equal(np.lexsort((cells[:, 0], cells[:, 1], cells[:, 2])), np.arange(len(cells)))  # z, y, x
