import numpy as np
import pytest
from oracles import SCENES
from scipy.spatial.transform import Rotation

from oirrt3d import SceneError, load_scene
from oirrt3d.geometry import axis_angle_matrix, matrix_to_rpy, quaternion_matrix, rpy_matrix
from oirrt3d.omplapp import load_path
from oirrt3d.robot import Robot


def test_rotation_conventions_match_scipy():
    rng = np.random.default_rng(0)
    for _ in range(50):
        rpy = rng.uniform([-np.pi, -np.pi / 2, -np.pi], [np.pi, np.pi / 2, np.pi])
        R = rpy_matrix(rpy)
        assert np.allclose(R, Rotation.from_euler("ZYX", rpy[::-1]).as_matrix())
        assert np.allclose(rpy_matrix(matrix_to_rpy(R)), R)
        quat = rng.normal(size=4)
        assert np.allclose(quaternion_matrix(quat), Rotation.from_quat(quat).as_matrix())
        axis, theta = rng.normal(size=3), rng.uniform(-np.pi, np.pi)
        assert np.allclose(
            axis_angle_matrix(axis, theta), Rotation.from_rotvec(axis / np.linalg.norm(axis) * theta).as_matrix()
        )
    # gimbal lock still round-trips
    R = rpy_matrix([0.4, np.pi / 2, -0.2])
    assert np.allclose(rpy_matrix(matrix_to_rpy(R)), R)


@pytest.mark.parametrize("dofs", ["xy", "xyz", "xy-yaw", "xyz-yaw", "xyz-rpy"])
def test_a_robot_is_never_wider_than_it_says(dofs):
    """``Robot.widest`` bounds the placed body's extent along each world axis, at every pose,
    and is reached for a robot that does not turn."""
    import trimesh

    mesh = trimesh.creation.box(extents=[3.0, 0.4, 1.0]).apply_translation([0.5, 0.2, -0.1])
    robot = Robot("mesh", dofs, radius=float(np.linalg.norm(mesh.vertices, axis=1).max()), mesh=mesh)
    widest, rng = robot.widest(), np.random.default_rng(2)
    for _ in range(200):
        extent = np.ptp(robot.world_mesh(rng.uniform(-3.2, 3.2, robot.dimension)).vertices, axis=0)
        assert np.all(extent <= widest + 1e-9)
        if dofs in ("xy", "xyz"):
            assert np.allclose(extent, widest)


@pytest.mark.parametrize("dofs", ["xy", "xyz", "xy-yaw", "xyz-yaw", "xyz-rpy"])
def test_a_robot_is_placed_in_fcl_where_its_pose_says(dofs):
    """The checker hands FCL a quaternion and an origin (``Robot.placement``); they must give the
    rotation and translation of ``Robot.pose``, and FCL must take them so."""
    import fcl

    robot = Robot("mesh", dofs, radius=1.0, z=0.7)
    obj, rng = fcl.CollisionObject(fcl.Sphere(1.0), fcl.Transform()), np.random.default_rng(1)
    for _ in range(50):
        q = rng.uniform(-4.0, 4.0, robot.dimension)
        (w, x, y, z), t = robot.placement(q)
        R, t_pose = robot.pose(q)
        assert np.allclose(quaternion_matrix([x, y, z, w]), R, atol=1e-12) and np.array_equal(t, t_pose)
        obj.setQuatRotation([w, x, y, z])
        obj.setTranslation(t)
        assert np.allclose(obj.getRotation(), R, atol=1e-12) and np.array_equal(obj.getTranslation(), t_pose)


@pytest.mark.parametrize("name", ["Easy", "Twistycool", "cubicles", "Apartment"])
def test_shipped_solution_paths_are_collision_free(name):
    scene = load_scene(name)
    path = load_path(SCENES / "omplapp" / f"{name}.path")
    assert path.shape[1] == 6
    # OMPL ends its paths within a goal region: the last position matches, its turn may not.
    assert np.allclose(path[0], scene.start, atol=1e-3) and np.allclose(path[-1, :3], scene.goal[:3], atol=1.0)
    assert all(scene.is_valid(q) for q in path)


def test_axis_map_reproduces_the_cfg_volume():
    # With OMPL.app's Y-up map the environment's bounding box is the cfg's volume.
    scene = load_scene("Easy")
    lo, hi = scene.obstacles[0].bounds
    assert np.allclose(lo, scene.lower[:3], atol=1e-3) and np.allclose(hi, scene.upper[:3], atol=1e-3)


def test_the_path_check_can_fail():
    # Twistycool's passage is narrow: the solution's middle waypoints, turned by a quarter turn,
    # collide. (Guards against a validity check that accepts everything.)
    scene = load_scene("Twistycool")
    path = load_path(SCENES / "omplapp" / "Twistycool.path")
    turned = path.copy()
    turned[:, 5] = np.clip(turned[:, 5] + np.pi / 2, -np.pi, np.pi)
    assert not all(scene.is_valid(q) for q in turned)


def test_rotation_weights_and_bounds():
    scene = load_scene("Easy")
    r = scene.robot.radius
    assert np.allclose(scene.space.weights, [1, 1, 1, r, r, r])
    assert np.allclose(scene.lower[3:], [-np.pi, -np.pi / 2, -np.pi])
    assert scene.robot.dofs == "xyz-rpy" and not scene.obstacles[0].solid


def test_cfg_with_missing_fields(tmp_path):
    text = (SCENES / "omplapp" / "Easy.cfg").read_text()
    for line in ("goal.z = -400.0", "robot = Easy_robot.dae", "volume.max.y = 321.25"):
        bad = tmp_path / "bad.cfg"
        bad.write_text(text.replace(line + "\n", ""))
        field = line.split(" = ")[0]
        with pytest.raises(SceneError, match=rf"problem\.{field}: missing required field"):
            load_scene(bad)
    bad.write_text(text.replace("start.x = 270.0", "start.x = abc"))
    with pytest.raises(SceneError, match=r"problem\.start\.x: expected a number"):
        load_scene(bad)
    bad.write_text("no sections here\n")
    with pytest.raises(SceneError, match="cannot read OMPL.app cfg"):
        load_scene(bad)
    bad.write_text("[benchmark]\ntime_limit=1\n")
    with pytest.raises(SceneError, match=r"\[problem\]: missing section"):
        load_scene(bad)
