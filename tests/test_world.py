"""A world that changes between plans: names, add, move and remove, snapshots, reuse."""

from __future__ import annotations

import numpy as np
import pytest
import trimesh

import oirrt3d
from oirrt3d.goals import PoseGoal
from oirrt3d.moveit import with_moveit, write_moveit
from oirrt3d.obstacles import Obstacle
from oirrt3d.scene import SceneError
from oirrt3d.world import as_pose

WALL = """
name = "wall"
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
[[obstacles]]
name = "wall"
box = [0.4, 6.0, 4.0]
position = [5.0, 5.0, 1.0]
[[obstacles]]
sphere = 0.5
position = [2.0, 9.0, 1.0]
"""


def test_objects_are_named_from_the_file_with_defaults(write_scene):
    scene = oirrt3d.load_scene(write_scene(WALL))
    assert scene.world.names() == ["wall", "obstacles[1]"]
    assert len(scene.world) == 2 and "wall" in scene.world and "door" not in scene.world
    np.testing.assert_allclose(scene.world.pose("wall")[:3, 3], [5.0, 5.0, 1.0])
    with pytest.raises(KeyError, match="no object 'door' in the world \\(it has 'wall', 'obstacles\\[1\\]'\\)"):
        scene.world.pose("door")


def test_a_name_used_twice_in_a_file_is_refused(write_scene):
    text = WALL.replace("sphere = 0.5", 'name = "wall"\nsphere = 0.5')
    with pytest.raises(SceneError, match=r"obstacles\[1\]\.name: 'wall' is already obstacles\[0\]'s"):
        oirrt3d.load_scene(write_scene(text))


def test_an_obstacle_moved_between_two_plans_changes_the_second(write_scene):
    scene = oirrt3d.load_scene(write_scene(WALL))
    first = oirrt3d.plan(scene, max_iterations=300, seed=1)
    straight = float(np.linalg.norm(scene.goal - scene.start))
    assert first.solved and first.cost > straight + 0.5  # round the wall
    before = scene.problem
    scene.world.move("wall", [5.0, 5.0, 6.0])  # lifted out of the way
    assert scene.revision == 1 and scene.problem is not before
    second = oirrt3d.plan(scene, max_iterations=300, seed=1)
    assert second.solved and second.cost == pytest.approx(straight)
    # a plan that took the problem before the change keeps the world it started in
    assert not before.checker.check_motion(scene.start, scene.goal)
    assert scene.checker.check_motion(scene.start, scene.goal)
    assert scene.provenance()["world_changes"] == 1


def test_add_and_remove_change_what_is_in_the_way(write_scene):
    scene = oirrt3d.load_scene(write_scene(WALL))
    scene.world.remove("wall")
    assert scene.world.names() == ["obstacles[1]"] and scene.check_motion(scene.start, scene.goal)
    scene.world.add("post", ("cylinder", (0.3, 3.0)), [5.0, 5.0, 1.0])
    assert not scene.check_motion(scene.start, scene.goal)
    assert scene.why_invalid([5.0, 5.2, 1.0]) == "in collision: robot touches post"
    with pytest.raises(ValueError, match="name: the world already has an object 'post'"):
        scene.world.add("post", ("sphere", 0.1))
    with pytest.raises(ValueError, match="a box needs 3 positive numbers"):
        scene.world.add("bad", ("box", (1.0, -1.0, 1.0)))
    with pytest.raises(KeyError, match="no object 'wall'"):
        scene.world.remove("wall")
    gone = scene.world.remove("post")
    assert len(gone) == 1 and gone[0].kind == "cylinder" and scene.check_motion(scene.start, scene.goal)


def test_a_mesh_object_moves_with_its_frame_and_keeps_its_shape(write_scene):
    scene = oirrt3d.load_scene(write_scene(WALL))
    block = trimesh.creation.box(extents=(1.0, 1.0, 1.0))
    scene.world.add("block", block, [5.0, 5.0, 1.0])
    (ob,) = scene.world["block"]
    assert ob.kind == "mesh" and ob.solid
    np.testing.assert_allclose(ob.bounds, [[4.5, 4.5, 0.5], [5.5, 5.5, 1.5]])
    turn = as_pose([7.0, 2.0, 1.0, 0.0, 0.0, np.sin(np.pi / 8), np.cos(np.pi / 8)])  # 45 degrees about z
    scene.world.move("block", turn)
    (moved,) = scene.world["block"]
    np.testing.assert_allclose(scene.world.pose("block"), turn)
    half = np.sqrt(0.5)
    np.testing.assert_allclose(moved.bounds, [[7 - half, 2 - half, 0.5], [7 + half, 2 + half, 1.5]], atol=1e-12)
    assert not scene.is_valid([7.0, 2.0, 1.0]) and scene.is_valid([7.0, 3.0, 1.0])


def test_a_moveit_object_of_several_shapes_moves_as_one(tmp_path, write_scene):
    yaml = tmp_path / "two.yaml"
    yaml.write_text(
        "world:\n  collision_objects:\n    - id: table\n"
        "      pose: {position: [5, 2, 0.5], orientation: [0, 0, 0, 1]}\n"
        "      primitives:\n        - {type: box, dimensions: [1, 1, 0.1]}\n"
        "        - {type: box, dimensions: [0.1, 0.1, 1]}\n"
        "      primitive_poses:\n        - {position: [0, 0, 0.5]}\n        - {position: [0.3, 0, 0]}\n"
    )
    scene = with_moveit(oirrt3d.load_scene(write_scene(WALL)), yaml)
    assert scene.world.names() == ["wall", "obstacles[1]", "table"] and len(scene.world["table"]) == 2
    scene.world.move("table", [5.0, 7.0, 0.5])
    top, leg = scene.world["table"]
    np.testing.assert_allclose(top.position, [5.0, 7.0, 1.0])
    np.testing.assert_allclose(leg.position, [5.3, 7.0, 0.5])
    np.testing.assert_allclose(scene.world.pose("table")[:3, 3], [5.0, 7.0, 0.5])


def test_listeners_hear_each_change_after_the_checker_is_new(write_scene):
    scene = oirrt3d.load_scene(write_scene(WALL))
    heard = []
    stop = scene.world.on_change(lambda change, name: heard.append((change, name, scene.revision)))
    scene.world.move("wall", [5.0, 5.0, 6.0])
    scene.world.add("b", ("box", (1.0, 1.0, 1.0)), [5.0, 5.0, 1.0])
    scene.world.remove("b")
    stop()
    scene.world.remove("wall")
    assert heard == [("move", "wall", 1), ("add", "b", 2), ("remove", "b", 3)]


def test_poses_are_read_or_refused_in_one_line():
    np.testing.assert_allclose(as_pose(None), np.eye(4))
    np.testing.assert_allclose(as_pose([1, 2, 3])[:3, 3], [1, 2, 3])
    with pytest.raises(ValueError, match="pose: expected a \\(4, 4\\) transform, a position"):
        as_pose([1, 2])
    with pytest.raises(ValueError, match="quaternion qx, qy, qz, qw is not of unit length"):
        as_pose([0, 0, 0, 0, 0, 0, 2])
    with pytest.raises(ValueError, match="orthonormal"):
        as_pose(np.diag([2.0, 1.0, 1.0, 1.0]))


@pytest.mark.parametrize("name", ["panda_shelf", "default", "piano"])
def test_a_changed_world_checks_as_a_world_built_afresh(name):
    """The rebuilt checker (unchanged obstacles' geometry reused) gives the verdicts of a checker
    built from scratch over the same obstacles, on random states and segments."""
    scene = oirrt3d.load_scene(name)
    first = scene.world.names()[0]
    scene.world.move(first, scene.world.pose(first) @ as_pose([0.05, -0.04, 0.03]))
    scene.world.add(
        "extra", ("sphere", 0.15 if name == "panda_shelf" else 0.8), scene.kind.translation(scene.goal[None])[0]
    )
    fields = ("kind", "mesh", "rotation", "position", "size", "solid", "label")
    copies = [Obstacle(**{f: getattr(o, f) for f in fields}) for o in scene.obstacles]  # new objects: nothing reused
    fresh = scene.kind.checker(copies, contact_tolerance=scene.checker.contact_tolerance)
    rng = np.random.default_rng(3)
    qs = scene.space.sample_uniform(rng, 400)
    assert [scene.checker.is_valid(q) for q in qs] == [fresh.is_valid(q) for q in qs]
    a, b = qs[:150], qs[150:300]
    b = np.array([scene.space.interpolate(x, y, 0.2) for x, y in zip(a, b, strict=True)])
    assert [scene.checker.check_motion(x, y) for x, y in zip(a, b, strict=True)] == [
        fresh.check_motion(x, y) for x, y in zip(a, b, strict=True)
    ]


def test_a_move_keeps_a_mesh_robots_own_geometry():
    """The robot does not change when the world does: the rebuilt checker takes its FCL model,
    pieces, inside test and sphere cover as the first checker made them."""
    scene = oirrt3d.load_scene("piano")
    body, spheres = scene.checker.world.body, scene.checker._motion.certify
    first = scene.world.names()[0]
    scene.world.move(first, scene.world.pose(first) @ as_pose([0.05, -0.04, 0.03]))
    moved = scene.checker.world.body
    assert moved is not body and scene.checker._motion.certify is not spheres
    assert moved.geometry is body.geometry and moved.parts is body.parts and moved.solid is body.solid
    assert scene.checker._motion.certify._centres is spheres._centres


def test_a_pose_goal_is_solved_again_in_the_changed_world():
    scene = oirrt3d.load_scene("panda_shelf")
    tool = scene.robot.link_pose_array(scene.goal)[scene.robot.tool_link]
    posed = scene.with_pose_goal(PoseGoal.from_matrix(None, tool))
    goals = posed.goals.copy()
    posed.world.add("far away", ("sphere", 0.05), [3.0, 3.0, 3.0])
    assert posed.revision == 1 and np.array_equal(posed.goals, goals)  # solved again, the same
    before = list(posed.obstacles)
    with pytest.raises(ValueError, match="after the change"):
        posed.world.add("on the pose", ("sphere", 0.05), tool[:3, 3])
    # refused: the scene is as it was
    assert posed.obstacles == before and posed.revision == 1 and np.array_equal(posed.goals, goals)


def same_obstacles(a, b) -> None:
    assert [o.key for o in a] == [o.key for o in b]
    for x, y in zip(a, b, strict=True):
        assert x.kind == y.kind and np.allclose(x.size, y.size)
        np.testing.assert_allclose(x.mesh.bounds, y.mesh.bounds, atol=1e-9)
        if x.kind == "mesh":
            np.testing.assert_allclose(x.mesh.vertices, y.mesh.vertices, atol=1e-9)
        else:
            np.testing.assert_allclose(x.position, y.position, atol=1e-12)
            np.testing.assert_allclose(x.rotation, y.rotation, atol=1e-12)


@pytest.mark.parametrize("suffix", [".scene", ".yaml"])
def test_a_changed_world_exported_for_moveit_reads_back_equal(tmp_path, suffix):
    scene = oirrt3d.load_scene("panda_shelf")
    first = scene.world.names()[0]
    scene.world.move(first, scene.world.pose(first) @ as_pose([0.0, 0.02, 0.0, 0.0, 0.0, 0.0998334, 0.9950042]))
    scene.world.add("post", ("cylinder", (0.03, 0.3)), [0.3, -0.4, 0.15])
    scene.world.add("block", trimesh.creation.box(extents=(0.05, 0.06, 0.07)), [0.5, -0.4, 0.1, 0, 0, 0.6, 0.8])
    if suffix == ".yaml":
        scene.attach(("box", (0.02, 0.02, 0.1)), pose=[0, 0, 0.03], name="rod", touch_links=["panda_leftfinger"])
    out = tmp_path / f"world{suffix}"
    write_moveit(scene, out)
    empty = oirrt3d.load_scene("panda_shelf")
    for name in empty.world.names():
        empty.world.remove(name)
    back = with_moveit(empty, out)
    same_obstacles(scene.obstacles, back.obstacles)
    assert [(a.name, a.link, a.touch_links) for a in back.attached] == [
        (a.name, a.link, a.touch_links) for a in scene.attached
    ]
    for a, b in zip(scene.attached, back.attached, strict=True):
        same_obstacles(a.shapes, b.shapes)
    rng = np.random.default_rng(5)
    qs = scene.space.sample_uniform(rng, 100)
    assert [scene.is_valid(q) for q in qs] == [back.is_valid(q) for q in qs]
    if suffix == ".scene":
        scene.attach(("sphere", 0.02), name="ball")
        with pytest.raises(ValueError, match="a .scene file has no place for held objects"):
            write_moveit(scene, out)


def test_the_command_line_changes_the_world_and_exports_it(tmp_path, capsys, write_scene):
    from oirrt3d.cli import main

    path = write_scene(WALL)
    out = tmp_path / "w.yaml"
    assert (
        main(["check", str(path), "--remove", "obstacles[1]", "--move", "wall=5,5,6", "--export-moveit", str(out)]) == 0
    )
    assert "1 box" in capsys.readouterr().out
    text = out.read_text()
    assert "id: wall" in text and "obstacles[1]" not in text
    assert main(["plan", str(path), "--move", "wall=5,5,6", "--max-iterations", "50", "--seed", "0"]) == 0
    assert "cost        8 (straight-line bound 8)" in capsys.readouterr().out  # the wall lifted away
    assert main(["check", str(path), "--remove", "door"]) == 2
    assert "--remove: no object 'door' in the world" in capsys.readouterr().err
    assert main(["check", str(path), "--move", "wall=1,2"]) == 2
    assert "--move: 'wall=1,2': --move: expected a (4, 4) transform, a position" in capsys.readouterr().err
    assert main(["check", str(path), "--attach", "wall"]) == 2
    assert "--attach: link: a rigid robot has no links" in capsys.readouterr().err
