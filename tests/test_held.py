"""Held objects: an object in the hand moves with its link, is checked like a link (but against
its touch links), goes back into the world when let go, and comes from the scene file."""

from __future__ import annotations

import fcl
import numpy as np
import pytest

import oirrt3d
from oirrt3d.loader import resolve_scene
from oirrt3d.scene import SceneError

FINGERS = ["panda_leftfinger", "panda_rightfinger"]
ROD = ("box", (0.03, 0.03, 0.4))


def rod_clips_world(scene, q: np.ndarray, offset: float = 0.05) -> bool:
    """An independent check: a fresh FCL box where the rod is at ``q`` against fresh FCL objects
    of the obstacles."""
    tool = scene.robot.link_pose_array(q)[scene.robot.tool_link]
    T = tool.copy()
    T[:3, 3] = tool[:3, 3] + tool[:3, 2] * offset
    rod = fcl.CollisionObject(fcl.Box(*ROD[1]), fcl.Transform(T[:3, :3], T[:3, 3]))
    for o in scene.obstacles:
        if o.kind == "box":
            other = fcl.CollisionObject(fcl.Box(*o.size), fcl.Transform(o.rotation, o.position))
        else:
            model = fcl.BVHModel()
            model.beginModel(len(o.mesh.vertices), len(o.mesh.faces))
            model.addSubModel(np.asarray(o.mesh.vertices, float), np.asarray(o.mesh.faces, np.int32))
            model.endModel()
            other = fcl.CollisionObject(model, fcl.Transform())
        if fcl.collide(rod, other, fcl.CollisionRequest(), fcl.CollisionResult()) > 0:
            return True
    return False


def test_a_held_object_that_would_clip_a_shelf_is_caught():
    scene = oirrt3d.load_scene("panda_shelf")
    bare = scene.checker
    assert scene.is_valid(scene.goal)
    scene.attach(ROD, pose=[0, 0, 0.05], name="rod", touch_links=FINGERS)
    assert [a.name for a in scene.attached] == ["rod"] and scene.revision == 1
    assert scene.is_valid(scene.start) and not scene.is_valid(scene.goal)
    assert "held:rod touches obstacles[1]" in scene.why_invalid(scene.goal)
    # the verdicts on states agree with an independent check of the rod alone
    rng = np.random.default_rng(0)
    states = [q for q in scene.space.sample_uniform(rng, 300) if bare.is_valid(q)]
    assert len(states) > 50
    clipped = [rod_clips_world(scene, q) for q in states]
    assert any(clipped) and not all(clipped)
    for q, hit in zip(states, clipped, strict=True):
        if hit:
            assert not scene.is_valid(q)


def test_a_path_with_a_held_object_is_free_under_a_fine_check():
    scene = oirrt3d.load_scene("panda_shelf")
    scene.attach(ROD, pose=[0, 0, 0.05], name="rod", touch_links=FINGERS)
    goal = scene.start.copy()
    goal[0] += 1.2  # turn about the base, the rod sweeping the cell
    assert scene.is_valid(goal)
    result = oirrt3d.plan(scene.problem.with_ends(scene.start, goal), max_iterations=300, seed=0)
    assert result.solved
    fine = [scene.space.interpolate(a, b, t) for a, b in zip(result.path[:-1], result.path[1:], strict=True)
            for t in np.linspace(0.0, 1.0, 200)]  # fmt: skip
    assert not any(rod_clips_world(scene, q) for q in fine)


def test_an_object_of_the_world_is_picked_up_and_put_down():
    scene = oirrt3d.load_scene("panda_shelf")
    tool = scene.robot.link_pose_array(scene.start)[scene.robot.tool_link]
    scene.world.add("cube", ("box", (0.1, 0.1, 0.1)), tool[:3, 3])
    put = scene.world.pose("cube")
    assert not scene.is_valid(scene.start)  # the hand is in the cube: until it holds it
    scene.attach("cube", touch_links=FINGERS)
    assert "cube" not in scene.world and scene.is_valid(scene.start)
    moved = scene.start.copy()
    moved[0] += 0.5
    scene.world.add("cube", ("sphere", 0.01), [2.0, 2.0, 2.0])  # another of that name meanwhile
    with pytest.raises(ValueError, match="name: the world already has an object 'cube'"):
        scene.detach("cube", at=moved)
    scene.world.remove("cube")
    scene.detach("cube", at=moved)  # put down where the hand is at that state
    there = scene.robot.link_pose_array(moved)[scene.robot.tool_link]
    np.testing.assert_allclose(scene.world.pose("cube"), there @ np.linalg.inv(tool) @ put, atol=1e-12)
    assert scene.attached == () and len(scene.robot.parts) == len(oirrt3d.load_scene("panda_shelf").robot.parts)
    with pytest.raises(KeyError, match="the robot holds no 'cube' \\(it holds nothing\\)"):
        scene.detach("cube")
    with pytest.raises(ValueError, match="a held geometry needs a name"):
        scene.attach(("sphere", 0.02))
    with pytest.raises(ValueError, match="link"):
        scene.attach(("sphere", 0.02), link="no_such_link", name="ball")


def test_held_objects_come_from_the_scene_file(write_scene, tmp_path):
    shipped = resolve_scene("panda_shelf")
    text = shipped.read_text()
    (tmp_path / "robots").symlink_to(shipped.parent / "robots")
    held = (
        '\n[[attached]]\nname = "rod"\nbox = [0.03, 0.03, 0.4]\nposition = [0.0, 0.0, 0.05]\n'
        'touch_links = ["panda_leftfinger", "panda_rightfinger"]\n'
    )
    path = write_scene(text + held)
    with pytest.raises(SceneError, match=r"problem\.goal: .* is in collision: held:rod touches obstacles\[1\]"):
        oirrt3d.load_scene(path)  # the rod would clip the shelf at the goal
    scene = oirrt3d.load_scene(path, validate=False)
    assert [a.name for a in scene.attached] == ["rod"] and scene.attached[0].link == "panda_hand_tcp"
    assert scene.is_valid(scene.start) and not scene.is_valid(scene.goal)
    with pytest.raises(SceneError, match=r"attached\[0\]: link: 'nowhere' is not a link of the robot"):
        oirrt3d.load_scene(
            write_scene(
                text
                + held.replace(
                    'touch_links = ["panda_leftfinger"', 'link = "nowhere"\ntouch_links = ["panda_leftfinger"'
                )
            )
        )
    with pytest.raises(SceneError, match=r"attached\[0\]\.points: a held object is a mesh or a primitive"):
        oirrt3d.load_scene(write_scene(text + '\n[[attached]]\npoints = "x.ply"\nresolution = 0.1\n'))


def test_a_robot_without_links_holds_nothing(write_scene):
    scene = oirrt3d.load_scene("default")
    with pytest.raises(ValueError, match="link"):
        scene.attach(("sphere", 0.1), name="ball")
