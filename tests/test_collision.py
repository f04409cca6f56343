import dataclasses
import math

import numpy as np
import pytest
import trimesh
from hypothesis import given, settings
from hypothesis import strategies as st
from oracles import SCENES, point_mesh_distance, ray_parity_inside, vertex_travel

from oirrt3d import load_scene
from oirrt3d.meshes import Solid, winding_numbers
from oirrt3d.space import ConfigurationSpace

PROPERTY = settings(max_examples=60)

ROOM = """
[robot]
shape = "{shape}"
{robot_extra}
dofs = "{dofs}"

[space]
lower = {lower}
upper = {upper}

[problem]
start = {start}
goal = {goal}
"""


def room(
    write_scene,
    obstacles: str,
    shape="sphere",
    robot_extra="radius = 0.05",
    dofs="xyz",
    lower=None,
    upper=None,
    start=None,
    goal=None,
    **kw,
):
    n = {"xyz": 3, "xyz-yaw": 4, "xyz-rpy": 6, "xy": 2}[dofs]
    lower = lower or [0.0] * 3 + [-3.2] * (n - 3)
    upper = upper or [10.0] * 3 + [3.2] * (n - 3)
    start = start or [0.5] * 3 + [0.0] * (n - 3)
    goal = goal or [9.5] * 3 + [0.0] * (n - 3)
    text = ROOM.format(
        shape=shape, robot_extra=robot_extra, dofs=dofs, lower=lower, upper=upper, start=start, goal=goal
    )
    return load_scene(write_scene(text + obstacles), **kw)


SOLIDS = """
[[obstacles]]
mesh = "meshes/lblock.obj"
position = [1.0, 1.0, 1.0]
scale = 2.0
[[obstacles]]
mesh = "meshes/pillar.stl"
position = [7.0, 2.0, 0.0]
scale = [3.0, 3.0, 5.0]
[[obstacles]]
box = [2.0, 2.0, 2.0]
position = [2.0, 7.0, 5.0]
rpy = [0.3, 0.2, 0.1]
[[obstacles]]
sphere = 1.0
position = [7.0, 7.0, 7.0]
[[obstacles]]
cylinder = [1.0, 3.0]
position = [5.0, 5.0, 5.0]
rpy = [1.5707963, 0.0, 0.0]
[[obstacles]]
mesh = "meshes/torus.off"
position = [8.0, 5.0, 2.0]
scale = 1.5
"""


@pytest.mark.parametrize("shape, extra", [("sphere", "radius = 0.05"), ("point", "")])
def test_a_small_robot_inside_any_solid_obstacle_is_in_collision(write_scene, shape, extra):
    scene = room(write_scene, SOLIDS, shape=shape, robot_extra=extra)
    inside = {
        "lblock (non-convex mesh)": [1.6, 1.6, 2.0],
        "lblock far arm": [4.6, 1.6, 2.0],
        "pillar (convex mesh)": [7.0, 2.0, 2.5],
        "rotated box": [2.0, 7.0, 5.0],
        "sphere": [7.0, 7.0, 7.2],
        "cylinder": [5.0, 6.0, 5.0],
        "torus tube": [8.0 + 1.2, 5.0, 2.0],
    }
    for label, q in inside.items():
        assert not scene.is_valid(q), label
    outside = {"lblock notch": [3.5, 3.5, 2.0], "torus hole": [8.0, 5.0, 2.0], "open space": [5.0, 1.0, 8.0]}
    for label, q in outside.items():
        assert scene.is_valid(q), label


def test_a_small_obstacle_inside_a_large_mesh_robot_is_in_collision(write_scene, tmp_path):
    trimesh.creation.box(extents=[3.0, 3.0, 3.0]).export(tmp_path / "bigbox.stl")
    for obstacle in (
        "sphere = 0.2\nposition = [5.0, 5.0, 5.0]",
        "box = [0.3, 0.3, 0.3]\nposition = [5.0, 5.0, 5.0]",
        'mesh = "meshes/rock.glb"\nposition = [5.0, 5.0, 5.0]\nscale = 0.2',
        # nearly as tall as the robot (3 m, which yaw does not change): it still fits inside
        "box = [0.2, 0.2, 2.9]\nposition = [5.0, 5.0, 5.0]",
    ):
        scene = room(
            write_scene,
            "[[obstacles]]\n" + obstacle + "\n",
            shape="mesh",
            robot_extra='mesh = "bigbox.stl"',
            dofs="xyz-yaw",
            start=[2.0, 2.0, 2.0, 0.0],
            goal=[8.0, 8.0, 8.0, 0.0],
        )
        assert scene.robot.solid
        assert not scene.is_valid([5.0, 5.0, 5.0, 0.3]), obstacle
        assert not scene.is_valid([5.5, 4.6, 5.2, 1.0]), obstacle
        assert scene.is_valid([5.0, 5.0, 8.0, 0.0]), obstacle
        # moving the robot over the obstacle is a collision even though no surface is touched at the ends
        assert not scene.check_motion([5.0, 5.0, 8.0, 0.0], [5.0, 5.0, 2.0, 0.0])


def test_a_surface_robot_away_from_its_frame_is_inside_where_its_body_is(write_scene, tmp_path):
    """A mesh robot that is a surface (``solid = false``) of one piece, 3 m from its frame's
    origin: whether it lies wholly inside a solid obstacle is decided at its body, not at the
    origin, in state and segment checks alike."""
    trimesh.creation.box(extents=[0.2, 0.2, 0.2]).apply_translation([3.0, 0.0, 0.0]).export(tmp_path / "cube.stl")
    trimesh.creation.box(extents=[3.0, 3.0, 3.0]).export(tmp_path / "bigbox.stl")
    scene = room(
        write_scene,
        '[[obstacles]]\nmesh = "bigbox.stl"\nposition = [5.0, 5.0, 5.0]\n',
        shape="mesh",
        robot_extra='mesh = "cube.stl"\nsolid = false',
    )
    assert not scene.robot.solid
    body_inside, origin_inside = [2.0, 5.0, 5.0], [5.0, 5.0, 5.0]  # the body is at x + 3
    assert not scene.is_valid(body_inside)
    assert scene.is_valid(origin_inside)
    assert scene.is_valid([2.0, 5.0, 8.0]) and not scene.check_motion([2.0, 5.0, 8.0], [2.0, 5.0, 5.0])
    assert scene.check_motion([5.0, 5.0, 8.0], origin_inside)


@pytest.mark.parametrize("extra_pieces", [0, 9])
def test_a_turned_robot_is_inside_where_its_pieces_are(write_scene, tmp_path, extra_pieces):
    """A mesh robot of separate pieces, turned: a piece 3 m out along x lies wholly inside a solid
    box once a quarter turn brings it to +y. With two pieces the inside test runs in Python floats,
    with eleven on numpy arrays; the verdicts are the same."""
    pieces = [trimesh.creation.box(extents=[0.2, 0.2, 0.2]).apply_translation([x, 0.0, 0.0]) for x in (3.0, -3.0)]
    pieces += [
        trimesh.creation.box(extents=[0.05, 0.05, 0.05]).apply_translation([0.3 * i - 1.2, 0.0, 0.0])
        for i in range(extra_pieces)
    ]
    trimesh.util.concatenate(pieces).export(tmp_path / "pieces.stl")
    trimesh.creation.box(extents=[1.0, 1.0, 1.0]).export(tmp_path / "cube.stl")
    scene = room(
        write_scene,
        '[[obstacles]]\nmesh = "cube.stl"\nposition = [5.0, 8.0, 5.0]\n',
        shape="mesh",
        robot_extra='mesh = "pieces.stl"\nsolid = false',
        dofs="xyz-yaw",
        start=[5.0, 5.0, 8.0, 0.0],
        goal=[5.0, 5.0, 2.0, 0.0],
    )
    assert scene.is_valid([5.0, 5.0, 5.0, 0.0])
    assert not scene.is_valid([5.0, 5.0, 5.0, np.pi / 2])  # the +x piece at (5, 8, 5)
    assert not scene.is_valid([5.0, 5.0, 5.0, -np.pi / 2])  # the -x piece there, turned the other way
    assert scene.is_valid([5.0, 5.0, 5.0, 0.3]) and scene.is_valid([5.0, 5.0, 5.0, np.pi])
    assert not scene.check_motion([5.0, 5.0, 8.0, np.pi / 2], [5.0, 5.0, 2.0, np.pi / 2])


def test_capsule_segment_check_catches_a_thin_wall(write_scene):
    wall = "[[obstacles]]\nbox = [0.01, 10.0, 10.0]\nposition = [5.0, 5.0, 5.0]\n"
    scene = room(write_scene, wall, robot_extra="radius = 0.1")
    a, b = np.array([4.0, 5.0, 5.0]), np.array([6.0, 5.0, 5.0])
    assert scene.is_valid(a) and scene.is_valid(b)
    assert not scene.check_motion(a, b)
    assert scene.check_motion(a, [4.85, 5.0, 5.0])
    assert not scene.check_motion(a, [4.9, 5.0, 5.0])  # touching at the end
    # The approximate mode, explicitly chosen with a coarse resolution, steps over the wall.
    coarse = room(write_scene, wall, robot_extra="radius = 0.1", motion="discrete", resolution=1.0)
    assert coarse.check_motion(a, [6.4, 5.0, 5.0])


def test_capsule_grazing_a_corner(write_scene):
    box = "[[obstacles]]\nbox = [2.0, 2.0, 2.0]\nposition = [5.0, 5.0, 5.0]\n"
    scene = room(write_scene, box, robot_extra="radius = 0.5")
    # passes the edge (x=6, y=6) at distance 0.5 * sqrt(2) * ... diagonal line x + y = 12 + d
    for d, ok in ((0.501, True), (0.499, False)):
        off = d * np.sqrt(2)
        a = np.array([6.0 + off - 2.5, 6.0 + 2.5, 5.0])
        b = np.array([6.0 + off + 2.5, 6.0 - 2.5, 5.0])
        assert scene.check_motion(a, b) is ok, d


def test_conservative_advancement_for_translating_and_turning_mesh_robots(write_scene, tmp_path):
    # The plank (3 m long) turning in place by 90 degrees sweeps a pole that neither end pose touches.
    pole = "[[obstacles]]\ncylinder = [0.05, 10.0]\nposition = [6.0, 6.0, 5.0]\n"
    scene = room(
        write_scene,
        pole,
        shape="mesh",
        robot_extra='mesh = "meshes/plank.stl"',
        dofs="xyz-yaw",
        start=[1.0, 1.0, 1.0, 0.0],
        goal=[9.0, 9.0, 9.0, 0.0],
    )
    a, b = np.array([5.0, 5.0, 5.0, 0.0]), np.array([5.0, 5.0, 5.0, np.pi / 2])
    assert scene.is_valid(a) and scene.is_valid(b)
    assert not scene.check_motion(a, b)
    assert scene.check_motion(a, [5.0, 5.0, 5.0, -np.pi / 2])  # turning the other way misses it
    # translating the plank through a thin wall
    wall = "[[obstacles]]\nbox = [0.01, 10.0, 10.0]\nposition = [5.0, 5.0, 5.0]\n"
    scene = room(write_scene, wall, shape="mesh", robot_extra='mesh = "meshes/plank.stl"', dofs="xyz-rpy")
    a, b = np.array([2.0, 5.0, 5.0, 0, 0, 0]), np.array([8.0, 5.0, 5.0, 0, 0, 0])
    assert scene.is_valid(a) and scene.is_valid(b) and not scene.check_motion(a, b)
    assert scene.check_motion(a, [2.0, 8.0, 5.0, 0.5, 0.2, 0.1])


def test_winding_numbers_and_solid_agree_with_ray_parity():
    rng = np.random.default_rng(1)
    mesh = trimesh.load(SCENES / "meshes" / "torus.off", force="mesh")
    solid = Solid(mesh)
    pts = rng.uniform(mesh.bounds[0] - 0.2, mesh.bounds[1] + 0.2, size=(400, 3))
    oracle = np.array([ray_parity_inside(mesh.triangles, p, rng) for p in pts])
    assert 20 < oracle.sum() < 380
    assert np.array_equal(solid.contains(pts), oracle)
    assert np.array_equal(np.abs(winding_numbers(mesh.triangles, pts)) > 0.5, oracle)
    normals, offsets = solid._hull  # the hull's planes leave out the bounds' corners before the winding number
    beyond = np.any(pts @ normals.T > offsets, axis=1)
    assert beyond.sum() > 40 and not oracle[beyond].any()
    with pytest.raises(ValueError, match="watertight"):
        Solid(trimesh.load(SCENES / "meshes" / "sheet.stl", force="mesh"))


def test_distance_and_nearest_points_in_world_frame(write_scene):
    scene = room(write_scene, SOLIDS, robot_extra="radius = 0.3")
    rng = np.random.default_rng(5)
    checked = 0
    while checked < 40:
        q = scene.space.sample_uniform(rng)
        if not scene.is_valid(q):
            assert scene.clearance(q) == 0.0 and scene.nearest(q) is None
            continue
        checked += 1
        c = scene.nearest(q)
        d = scene.clearance(q)
        assert c.distance == pytest.approx(d, abs=1e-6)
        assert np.linalg.norm(c.robot_point - c.obstacle_point) == pytest.approx(d, abs=1e-6)
        assert np.linalg.norm(c.robot_point - q) == pytest.approx(0.3, abs=1e-6)  # on the sphere
        assert np.linalg.norm(c.normal) == pytest.approx(1.0)
        assert np.dot(c.normal, c.robot_point - c.obstacle_point) > 0
        ob = scene.obstacles[c.obstacle]
        if ob.kind in ("mesh", "box"):
            assert point_mesh_distance(ob.mesh.triangles, c.obstacle_point) < 1e-6


def test_nearest_points_for_a_mesh_robot(write_scene):
    scene = room(
        write_scene,
        SOLIDS,
        shape="mesh",
        robot_extra='mesh = "meshes/plank.stl"',
        dofs="xyz-rpy",
        start=[5.0, 1.0, 8.0, 0, 0, 0],
        goal=[5.0, 9.0, 9.0, 0, 0, 0],
    )
    rng = np.random.default_rng(2)
    checked = 0
    while checked < 15:
        q = scene.space.sample_uniform(rng)
        if not scene.is_valid(q):
            continue
        checked += 1
        c = scene.nearest(q)
        body = scene.robot.world_mesh(q)
        assert point_mesh_distance(body.triangles, c.robot_point) < 1e-6
        assert np.linalg.norm(c.robot_point - c.obstacle_point) == pytest.approx(c.distance, abs=1e-6)
        ob = scene.obstacles[c.obstacle]
        if ob.kind in ("mesh", "box"):
            assert point_mesh_distance(ob.mesh.triangles, c.obstacle_point) < 1e-6


def _analytic_distance(ob, p):
    """Distance from a point to a solid obstacle (0 inside), from geometry alone."""
    local = ob.rotation.T @ (p - ob.position)
    if ob.kind == "box":
        return float(np.linalg.norm(np.maximum(np.abs(local) - np.array(ob.size) / 2, 0.0)))
    if ob.kind == "sphere":
        return max(float(np.linalg.norm(local)) - ob.size[0], 0.0)
    if ob.kind == "cylinder":
        r, h = ob.size
        dr = max(np.hypot(local[0], local[1]) - r, 0.0)
        dz = max(abs(local[2]) - h / 2, 0.0)
        return float(np.hypot(dr, dz))
    rng = np.random.default_rng(0)
    if ob.solid and ray_parity_inside(ob.mesh.triangles, p, rng):
        return 0.0
    return point_mesh_distance(ob.mesh.triangles, p)


@pytest.fixture(scope="module")
def solids_scene(tmp_path_factory):
    folder = tmp_path_factory.mktemp("solids")
    (folder / "meshes").symlink_to(SCENES / "meshes")
    text = ROOM.format(
        shape="sphere",
        robot_extra="radius = 0.2",
        dofs="xyz",
        lower=[0.0] * 3,
        upper=[10.0] * 3,
        start=[0.5] * 3,
        goal=[9.5] * 3,
    )
    (folder / "s.toml").write_text(text + SOLIDS)
    return load_scene(folder / "s.toml")


@PROPERTY
@given(st.lists(st.floats(0.0, 10.0), min_size=3, max_size=3))
def test_clearance_matches_brute_force(solids_scene, xyz):
    q = np.array(xyz)
    expected = min(_analytic_distance(ob, q) for ob in solids_scene.obstacles) - 0.2
    assert solids_scene.is_valid(q) == (expected > 1e-9) or abs(expected) < 1e-6
    if expected > 1e-6:
        assert solids_scene.clearance(q) == pytest.approx(expected, abs=1e-5)
    elif expected < -1e-6:
        assert solids_scene.clearance(q) == 0.0


@PROPERTY
@given(st.lists(st.floats(0.0, 10.0), min_size=3, max_size=3))
def test_is_valid_false_inside_every_solid_obstacle(solids_scene, xyz):
    q = np.array(xyz)
    if any(_analytic_distance(ob, q) == 0.0 for ob in solids_scene.obstacles):
        assert not solids_scene.is_valid(q)


def _fine_check(scene, a, b, steps=400):
    return all(scene.is_valid(q) for q in scene.space.interpolate(a, b, np.linspace(0.0, 1.0, steps)))


@pytest.mark.parametrize("name", ["default", "clutter", "trap", "piano", "ground", "Easy"])
def test_certified_motion_agrees_with_fine_sampling(scene_cache, name):
    scene = scene_cache(name)
    rng = np.random.default_rng(11)
    valid = invalid = 0
    for _ in range(120):
        a = scene.space.sample_uniform(rng)
        if not scene.is_valid(a):
            continue
        step = rng.uniform(0.02, 0.3) * (scene.space.upper - scene.space.lower)
        b = scene.space.clip(a + rng.uniform(-1, 1, scene.dimension) * step)
        certified, fine = scene.check_motion(a, b), _fine_check(scene, a, b)
        assert not (certified and not fine), (a, b)
        valid += certified
        invalid += fine and not certified
    assert valid > 10, "too few valid segments for the test to mean anything"


@PROPERTY
@given(st.data())
def test_certified_motion_property(scene_cache, data):
    name = data.draw(st.sampled_from(["default", "clutter", "piano", "windows"]))
    scene = scene_cache(name)
    lo, hi = scene.space.lower, scene.space.upper
    a = np.array([data.draw(st.floats(float(low), float(high))) for low, high in zip(lo, hi, strict=True)])
    b = np.array([data.draw(st.floats(float(low), float(high))) for low, high in zip(lo, hi, strict=True)])
    if scene.check_motion(a, b):
        assert _fine_check(scene, a, b, steps=600)


def test_planar_turning_mesh_robot_and_point_robot_segments(write_scene):
    # xy-yaw: the plank at fixed height z = 1 turns about z; a post at (5, 6.2) is hit only when
    # the plank points along y.
    post = "[[obstacles]]\ncylinder = [0.1, 4.0]\nposition = [5.0, 6.2, 1.0]\n"
    text = ROOM.format(
        shape="mesh",
        robot_extra='mesh = "meshes/plank.stl"\nz = 1.0',
        dofs="xy-yaw",
        lower=[0.0, 0.0, -3.2],
        upper=[10.0, 10.0, 3.2],
        start=[2.0, 2.0, 0.0],
        goal=[8.0, 2.0, 0.0],
    )
    scene = load_scene(write_scene(text + post))
    assert scene.dimension == 3
    R, t = scene.robot.pose(np.array([5.0, 5.0, np.pi / 2]))
    assert np.allclose(t, [5.0, 5.0, 1.0]) and np.allclose(R @ [1, 0, 0], [0, 1, 0])
    assert scene.is_valid([5.0, 5.0, 0.0]) and not scene.is_valid([5.0, 5.0, np.pi / 2])
    assert not scene.check_motion([5.0, 5.0, 0.0], [5.0, 5.0, 3.0])  # sweeps through the post
    assert scene.check_motion([5.0, 5.0, 0.0], [5.0, 5.0, 0.6])
    # a point robot's segment is a zero-radius capsule: exact against a thin wall
    wall = "[[obstacles]]\nbox = [0.001, 10.0, 10.0]\nposition = [5.0, 5.0, 5.0]\n"
    point = room(write_scene, wall, shape="point", robot_extra="")
    assert not point.check_motion([4.0, 5.0, 5.0], [6.0, 5.0, 5.0])
    assert point.check_motion([4.0, 5.0, 5.0], [4.999, 9.0, 1.0])


def _segments(scene, rng, m=300):
    """Random segments of all lengths, some leaving the bounds, some of length zero."""
    space = scene.space
    lo, hi = space.lower, space.upper
    if space.euclidean:
        a = rng.uniform(lo, hi, (m, scene.dimension))
        b = a + rng.normal(0.0, 1.0, a.shape) * rng.uniform(0.0, 0.3, (m, 1)) * (hi - lo)
    else:  # along the space's geodesics toward uniform states
        a = space.sample_uniform(rng, m)
        b = space.interpolate(a, space.sample_uniform(rng, m), rng.uniform(0.0, 0.3, m))
    b[::17] = a[::17]  # zero length: the capsule is a sphere
    b[5::23] = hi + 1.0  # leaves the bounds
    return a, b


@pytest.mark.parametrize("name", ["default", "forest", "clutter", "ground", "windows", "piano"])
def test_batched_segment_checks_answer_as_single_checks(scene_cache, name):
    scene = scene_cache(name)
    checker = scene.checker
    a, b = _segments(scene, np.random.default_rng(5))
    single = np.array([checker.check_motion(x, y) for x, y in zip(a, b, strict=True)])
    before = checker.stats.motion_checks
    batched = checker.check_motions(a, b)
    assert checker.stats.motion_checks - before == len(a)
    assert batched.dtype == bool and np.array_equal(batched, single)
    assert 0.1 < single.mean() < 0.95, "both outcomes must be well represented"
    assert checker.specs.batched_motions == (scene.robot.shape != "mesh")


def test_batched_segment_checks_among_solids_and_rotated_primitives(solids_scene):
    checker = solids_scene.checker
    a, b = _segments(solids_scene, np.random.default_rng(6), m=600)
    a[:40] = [1.6, 1.6, 2.0]  # starting inside the non-convex mesh
    single = np.array([checker.check_motion(x, y) for x, y in zip(a, b, strict=True)])
    assert np.array_equal(checker.check_motions(a, b), single)
    assert not single[:40].any() and single.any()


@pytest.mark.parametrize("name", ["default", "forest", "clutter", "piano", "Easy"])
def test_single_queries_answer_as_fcls_broad_phase(scene_cache, name):
    """Up to ``_DIRECT_MAX`` obstacles a single query tests their boxes itself and asks FCL pair
    by pair, and a distance query against a single obstacle asks FCL directly; otherwise FCL's
    broad phase does. Both give the same answers."""
    scene = scene_cache(name)
    checker = scene.checker
    rng = np.random.default_rng(8)
    qs = scene.space.sample_uniform(rng, 200)
    a, b = _segments(scene, rng, m=60 if scene.robot.shape == "mesh" else 300)

    def answers():
        return (
            [checker.is_valid(q) for q in qs],
            [checker.check_motion(x, y) for x, y in zip(a, b, strict=True)],
            np.array([checker.clearance(q) for q in qs[:80]]),
        )

    from oirrt3d.collision import CollisionWorld, FCLChecker

    assert not checker.world.obstacles.broad_phase
    direct = answers()
    world = CollisionWorld.build(scene.robot, scene.obstacles, direct_max=0)
    checker = FCLChecker(scene.space, scene.robot, scene.obstacles, world=world)
    assert checker.world.obstacles.broad_phase
    broad = answers()
    assert direct[0] == broad[0] and direct[1] == broad[1]
    assert np.allclose(direct[2], broad[2], rtol=1e-9, atol=1e-12)
    assert 0.05 < np.mean(direct[0]) < 0.98 and 0.05 < np.mean(direct[1]) < 0.98, "both outcomes well represented"
    assert (direct[2] > 0).any()


@pytest.mark.parametrize("name", ["default", "Easy"])
def test_repeated_queries_keep_no_memory(scene_cache, name):
    """The checker reuses one FCL collision result, whose contact list python-fcl extends on every
    hit: thousands of blocked queries must not leave thousands of contacts behind."""
    import tracemalloc

    scene = scene_cache(name)
    checker = scene.checker
    a, b = _segments(scene, np.random.default_rng(9), m=40 if scene.robot.shape == "mesh" else 400)
    qs = scene.space.sample_uniform(np.random.default_rng(10), 400)

    def queries():
        for _ in range(5):
            blocked = [not checker.check_motion(x, y) for x, y in zip(a, b, strict=True)]
            collided = [not checker.is_valid(q) for q in qs]
            if checker.specs.batched_motions:
                checker.check_motions(a, b)
        return sum(blocked) + sum(collided)

    tracemalloc.start()
    try:
        queries()  # caches that numpy and python-fcl fill on first use
        before = tracemalloc.get_traced_memory()[0]
        hits = queries() + queries()
        grown = tracemalloc.get_traced_memory()[0] - before
    finally:
        tracemalloc.stop()
    # A kept contact is about 440 bytes; Python's free lists may keep a few bytes per query.
    assert hits > 50
    assert grown < 100 * 5 * hits, f"{grown} bytes kept after about {5 * hits} blocked queries"


def test_many_obstacles_go_through_fcls_broad_phase(write_scene):
    from oirrt3d.collision.world import DIRECT_MAX as _DIRECT_MAX

    rng = np.random.default_rng(4)
    centres = rng.uniform(0.5, 9.5, (_DIRECT_MAX + 16, 3))
    boxes = "".join(f"[[obstacles]]\nbox = [0.6, 0.6, 0.6]\nposition = {c.tolist()}\n" for c in centres)
    scene = room(write_scene, boxes, robot_extra="radius = 0.1", start=[0.01] * 3, goal=[9.99] * 3)
    assert scene.checker.world.obstacles.broad_phase
    qs = rng.uniform(0.0, 10.0, (400, 3))
    gap = np.linalg.norm(np.maximum(np.abs(qs[:, None, :] - centres[None]) - 0.3, 0.0), axis=2).min(axis=1) - 0.1
    clear = np.abs(gap) > 1e-6
    assert np.array_equal([scene.is_valid(q) for q in qs[clear]], gap[clear] > 0)
    free = qs[gap > 1e-3]
    assert np.allclose([scene.clearance(q) for q in free[:50]], gap[gap > 1e-3][:50], atol=1e-6)
    ends = np.clip(free[:60] + rng.normal(0.0, 1.0, (60, 3)), 0.0, 10.0)
    motions = [scene.check_motion(x, y) for x, y in zip(free[:60], ends, strict=True)]
    assert motions == [_fine_check(scene, x, y, steps=2000) for x, y in zip(free[:60], ends, strict=True)]
    assert 0 < sum(motions) < len(motions)


def test_world_boxes_hold_the_exact_primitives():
    from oirrt3d.collision.world import world_box as _world_box
    from oirrt3d.obstacles import make_primitive
    from oirrt3d.rotations import rpy_matrix

    rng = np.random.default_rng(2)
    for kind, size in (("box", [2.0, 1.0, 0.5]), ("sphere", [1.5]), ("cylinder", [0.7, 3.0])):
        R, c = rpy_matrix(rng.uniform(-np.pi, np.pi, 3)), rng.uniform(-5, 5, 3)
        ob = make_primitive(kind, size, R, c, kind)
        box = np.array(_world_box(ob))
        # points on the exact surface, in the primitive's frame, then placed
        u = rng.normal(size=(4000, 3))
        u /= np.linalg.norm(u, axis=1, keepdims=True)
        if kind == "box":
            local = u / np.abs(u).max(axis=1, keepdims=True) * (0.5 * np.array(size))
        elif kind == "sphere":
            local = size[0] * u
        else:
            ring = u[:, :2] / np.linalg.norm(u[:, :2], axis=1, keepdims=True)
            local = np.column_stack([size[0] * ring, rng.uniform(-0.5, 0.5, len(u)) * size[1]])
        world = local @ R.T + c
        assert np.all(world >= box[:3] - 1e-9) and np.all(world <= box[3:] + 1e-9), kind
        # and tight: the surface comes within 2 % of every face of the box
        span = box[3:] - box[:3]
        assert np.all(world.min(axis=0) - box[:3] < 0.02 * span) and np.all(box[3:] - world.max(axis=0) < 0.02 * span)


def test_mesh_robot_segments_blocked_at_a_probe_need_no_advancement(scene_cache):
    """A mesh robot's segment is first probed at its end and bisection points (one collision query
    each); a segment blocked there is answered without conservative advancement."""
    scene = scene_cache("Easy")
    checker = scene.checker
    rng = np.random.default_rng(3)
    free = [q for q in scene.space.sample_uniform(rng, 400) if scene.is_valid(q)]
    blocked = [(a, b) for a, b in zip(free[:-1], free[1:], strict=True) if not _fine_check(scene, a, b, steps=5)]
    assert len(blocked) > 20
    before = checker.stats.backend_distances
    assert not any(checker.check_motion(a, b) for a, b in blocked)
    assert checker.stats.backend_distances == before, "conservative advancement on a probed-blocked segment"
    # a free segment is certified by advancement, made of distance queries
    free_pair = next((a, b) for a, b in zip(free[:-1], free[1:], strict=True) if checker.check_motion(a, b))
    before = checker.stats.backend_distances
    assert checker.check_motion(*free_pair) and checker.stats.backend_distances >= before + 2


def test_the_rpy_motion_bound_holds_and_beats_the_sum_of_angle_changes(scene_cache):
    easy = scene_cache("Easy").problem.checker.robot
    robot = dataclasses.replace(easy, dofs="xyz-rpy")  # the legacy linear-angle space
    space = ConfigurationSpace([-5] * 6, [5] * 6)
    rng = np.random.default_rng(4)
    cases = [(rng.uniform(-3, 3, 6), rng.uniform(-3, 3, 6)) for _ in range(12)]
    # near pitch -pi/2 roll and yaw turn about almost the same axis: |w| is nearly |r'| + |y'|,
    # well above the norm of the three rates
    cases.append((np.array([0, 0, 0, 0.0, -1.5, 0.0]), np.array([0, 0, 0, 0.6, -1.5, 0.6])))
    for a, b in cases:
        travelled, bound = vertex_travel(robot, space, a, b), robot.motion_bound(a, b)
        assert travelled <= bound * (1 + 1e-9)
        angle_sum = np.linalg.norm(b[:3] - a[:3]) + robot.radius * np.abs(b[3:] - a[3:]).sum()
        assert bound <= angle_sum * (1 + 1e-12)
    a, b = cases[-1]
    norm_bound = robot.radius * np.linalg.norm(b[3:] - a[3:])
    assert vertex_travel(robot, space, a, b) > norm_bound  # so the cross term cannot be dropped


def _clearances(checker, space, a, b, states=2000):
    """The fractions ``(states + 1,)`` along ``a -> b`` and the clearance at each (0 in collision)."""
    fractions = np.linspace(0.0, 1.0, states + 1)
    return fractions, np.array([checker.clearance(space.interpolate(a, b, s)) for s in fractions])


@pytest.mark.parametrize(
    "name, motion",
    [
        ("default", "certified"),
        ("clutter", "certified"),
        ("piano", "certified"),
        ("Easy", "certified"),
        ("default", "discrete"),
    ],  # fmt: skip
)
def test_last_valid_is_free_up_to_its_fraction_and_tight(scene_cache, name, motion):
    """``last_valid(a, b)`` stops no later than the first state in collision and no sooner than
    the tolerance before the first state a check could call blocked (certified: within the
    contact tolerance; discrete: in collision), and the prefix it returns passes
    ``check_motion`` unless it comes within the contact tolerance (where whether a certified
    check blocks depends on where its steps land)."""
    scene = scene_cache(name) if motion == "certified" else load_scene(name, motion="discrete")
    checker, space = scene.checker, scene.space
    rng = np.random.default_rng(21)
    a_s, b_s = _segments(scene, rng, m=600)
    blocked = 0
    for a, b in zip(a_s, b_s, strict=True):
        if not (checker.is_valid(a) and space.contains(b)) or checker.check_motion(a, b):
            continue
        span = space.distance(a, b)
        tol = 0.002 * space.extent
        answer = checker.last_valid(a, b, tolerance=tol)
        assert not answer.valid and 0.0 <= answer.fraction < 1.0
        fractions, clear = _clearances(checker, space, a, b)
        first_hit = fractions[np.argmax(clear <= 0.0)] if (clear <= 0.0).any() else 1.0
        near = clear <= (checker.contact_tolerance if motion == "certified" else 0.0)
        assert near.any(), "blocked, so it comes within the contact tolerance (or into collision)"
        first_near = fractions[np.argmax(near)]
        step = fractions[1]
        if motion == "certified":
            assert answer.fraction <= first_hit
            assert answer.fraction >= first_near - tol / span - step
            end = space.interpolate(a, b, answer.fraction)
            if not checker.check_motion(a, end):
                assert clear[fractions <= answer.fraction].min() <= checker.contact_tolerance, "the prefix must be free"
        else:
            slack = checker.resolution / span
            assert first_hit - slack - step <= answer.fraction <= first_hit + slack
        blocked += 1
        if blocked == 25:
            break
    assert blocked >= 10
    free_a = next(q for q in a_s if checker.is_valid(q))
    assert checker.last_valid(free_a, free_a) == (True, 1.0)


def test_last_valid_of_the_users_own_checker():
    from oracles import segment_hits_box

    from oirrt3d import Problem

    lo, hi = np.array([4.0, 0.0]), np.array([6.0, 8.0])
    problem = Problem.from_functions(
        [0, 0], [10, 10], [1, 1], [9, 1], lambda q: not np.all((q >= lo) & (q <= hi)),
        lambda a, b: not segment_hits_box(a, b, lo, hi),
    )  # fmt: skip
    answer = problem.checker.last_valid(np.array([1.0, 1.0]), np.array([9.0, 1.0]), tolerance=1e-3)
    assert not answer.valid and abs(1.0 + 8.0 * answer.fraction - 4.0) <= 1e-3  # the wall's face at x = 4


def test_clones_share_the_world_and_count_their_own_checks(scene_cache):
    scene = scene_cache("forest")
    twin = scene.checker.clone()
    assert twin.world is scene.checker.world and twin is not scene.checker
    rng = np.random.default_rng(3)
    a, b = _segments(scene, rng, m=80)
    before = scene.checker.stats.snapshot()
    assert [twin.check_motion(x, y) for x, y in zip(a, b, strict=True)] == [
        scene.checker.check_motion(x, y) for x, y in zip(a, b, strict=True)
    ]
    assert twin.stats.motion_checks == 80
    assert scene.checker.stats.motion_checks - before["motion_checks"] == 80
    assert twin.specs == scene.checker.specs


@pytest.mark.parametrize("name", ["forest", "piano"])
def test_planning_while_another_thread_hammers_the_scene(scene_cache, name):
    """Threads: a planner works on a clone of the scene's checker, so another thread may query the
    scene meanwhile; every path returned passes an independent re-check."""
    import threading

    from oirrt3d.planners import make_planner
    from oirrt3d.problem import verify_path

    scene = scene_cache(name)
    stop, answers = threading.Event(), []
    rng = np.random.default_rng(5)
    qs = scene.space.sample_uniform(rng, 300)
    expected = [scene.is_valid(q) for q in qs]

    def hammer():
        i = 0
        while not stop.is_set():
            q = qs[i % len(qs)]
            answers.append(scene.is_valid(q) == expected[i % len(qs)])
            scene.check_motion(q, qs[(i + 1) % len(qs)])
            i += 1

    paths = []
    thread = threading.Thread(target=hammer)
    thread.start()
    try:
        for seed in range(3):
            planner = make_planner(scene, "ib-rrt", optimiser="wrapping")
            assert planner.checker is not scene.checker
            result = planner.solve(max_iterations=1500 if name == "forest" else 3000, seed=seed)
            if result.solved:
                paths.append(result.path)
    finally:
        stop.set()
        thread.join()
    fresh = load_scene(scene.path)
    assert paths and all(verify_path(fresh.problem, p) for p in paths)
    assert len(answers) > 100 and all(answers), "the scene's own answers stayed right"


def test_batched_capsule_poses_are_the_single_ones_to_the_last_bit():
    """The batched segment check places its capsules with the vectorised twin of the single
    check's pose routine: the same poses, bit for bit (zero-length and downward segments too)."""
    from oirrt3d.collision.motion import capsule_pose, capsule_poses

    rng = np.random.default_rng(12)
    pa, pb = rng.normal(0.0, 5.0, (400, 3)), rng.normal(0.0, 5.0, (400, 3))
    pb[::7] = pa[::7]  # length 0
    pb[3::11, :2] = pa[3::11, :2]  # straight up or down
    length, quat, centre = capsule_poses(pa, pb)
    for i in range(len(pa)):
        one = capsule_pose(pa[i].tolist(), pb[i].tolist())
        assert one[0] == length[i] and one[1] == quat[i].tolist() and one[2].tolist() == centre[i].tolist()


def test_every_checker_says_what_touches_what(write_scene, scene_cache):
    """One explain(q) for every kind: the obstacles a rigid body touches, one inside the other,
    and an arm's links (its own tests name self pairs)."""
    path = write_scene(
        """
        [robot]
        shape = "sphere"
        radius = 0.1
        dofs = "xyz"
        [space]
        lower = [0.0, 0.0, 0.0]
        upper = [10.0, 10.0, 4.0]
        [problem]
        start = [0.5, 0.5, 0.5]
        goal = [9.5, 9.5, 0.5]
        [[obstacles]]
        box = [1.0, 1.0, 1.0]
        position = [5.0, 5.0, 0.5]
        [[obstacles]]
        mesh = "meshes/pillar.stl"
        position = [2.0, 8.0, 0.0]
        scale = [3.0, 3.0, 3.0]
        """
    )
    scene = load_scene(path)
    checker = scene.checker
    assert checker.explain(np.array([5.0, 5.5, 0.5])) == ["robot touches obstacles[0]"]  # on the box's face
    assert checker.explain(np.array([2.0, 8.0, 1.5])) == ["robot and an obstacle lie one inside the other"]
    assert checker.explain(np.array([8.0, 2.0, 2.0])) == [] and scene.is_valid([8.0, 2.0, 2.0])
    assert scene.why_invalid([5.0, 5.5, 0.5]) == "in collision: robot touches obstacles[0]"
    arm = scene_cache("panda_shelf")
    rng = np.random.default_rng(3)
    bad = next(q for q in arm.space.sample_uniform(rng, 500) if not arm.is_valid(q))
    assert arm.checker.explain(bad) and all(" touches " in w or "inside" in w for w in arm.checker.explain(bad))
    # a clone explains alike and counts on its own
    clone = checker.clone()
    assert (
        clone.explain(np.array([5.0, 5.5, 0.5])) == ["robot touches obstacles[0]"] and clone.stats is not checker.stats
    )


class _Points:
    """A toy body for :func:`~oirrt3d.collision.advancement.advance`: points on a line, each
    moving from ``a[k]`` to ``b[k]``, each an item against a wall at ``wall``, with a speed bound
    ``loose`` times its true speed."""

    def __init__(self, wall, tolerance=1e-6, loose=2.0):
        self.wall, self.tolerance, self.loose, self.measured = wall, tolerance, loose, []

    def start(self, a, b):
        self.a, self.b, self.s = np.asarray(a, float), np.asarray(b, float), 0.0
        return len(self.a)

    def place(self, s):
        self.s = s

    def ahead(self, k, rest):
        x = self.a[k] + self.s * (self.b[k] - self.a[k])
        self.measured.append((k, self.s))
        d, speed = abs(self.wall - x), self.loose * abs(self.b[k] - self.a[k])
        if d <= self.tolerance:
            return -1.0
        return math.inf if d >= rest * speed else d / speed


def test_advancement_is_certified_and_measures_only_what_runs_out():
    """One algorithm for any body of items: a point crossing the wall is blocked, one stopping
    short is free, and an item far from the wall is not measured again while a near one is."""
    from oirrt3d.collision.advancement import advance

    assert not advance(_Points(wall=1.0), [0.0], [2.0])
    assert advance(_Points(wall=1.0), [0.0], [0.999])
    body = _Points(wall=1.0)
    assert advance(body, [0.0, -10.0], [0.999, -9.0])  # the first creeps up to the wall
    near = [s for k, s in body.measured if k == 0]
    far = [s for k, s in body.measured if k == 1]
    assert len(far) == 1 and len(near) > 5
    assert near == sorted(near) and near[-1] < 1.0
