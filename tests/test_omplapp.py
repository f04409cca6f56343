import numpy as np
import pytest
from oracles import SCENES
from scipy.spatial.transform import Rotation

from oirrt3d import SceneError, load_scene
from oirrt3d.omplapp import load_path, write_path
from oirrt3d.robot import Robot
from oirrt3d.rotations import axis_angle_matrix, matrix_to_rpy, quaternion_matrix, rpy_matrix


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


@pytest.mark.parametrize("dofs", ["xy", "xyz", "xy-yaw", "xyz-yaw", "xyz-rpy", "se3"])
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


@pytest.mark.parametrize("dofs", ["xy", "xyz", "xy-yaw", "xyz-yaw", "xyz-rpy", "se3"])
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


@pytest.mark.parametrize("name", ["Easy", "Twistycool", "cubicles", "Apartment", "alpha-1.5"])
def test_shipped_solution_paths_are_valid_segment_by_segment(scene_cache, name):
    """OMPL.app's own solutions, read as se3 states, pass our certified segment check: every
    segment along SE(3)'s geodesic (slerp), cubicles' turn through yaw +-pi included."""
    scene = scene_cache(name)
    path = load_path(SCENES / "omplapp" / f"{name}.path")
    assert path.shape[1] == 7 and np.allclose(np.linalg.norm(path[:, 3:], axis=1), 1.0)
    # OMPL ends its paths within a goal region: the last position matches, its turn may not.
    assert scene.space.distance(path[0], scene.start) < 1e-3
    assert np.allclose(path[-1, :3], scene.goal[:3], atol=1.0)
    assert all(scene.checker.check_motion(a, b) for a, b in zip(path[:-1], path[1:], strict=True))


def test_cubicles_sample_path_turns_through_the_seam_and_needs_slerp(scene_cache):
    """The cubicles path has a segment whose yaw crosses +-pi: read as roll, pitch, yaw angles
    and interpolated linearly (the legacy space) it goes the long way round, into the walls."""
    scene = scene_cache("cubicles")
    path = load_path(SCENES / "omplapp" / "cubicles.path")
    yaw = np.array([matrix_to_rpy(quaternion_matrix(q[3:]))[2] for q in path])
    jumps = np.flatnonzero(np.abs(np.diff(yaw)) > np.pi)
    assert len(jumps) >= 1

    def linear_rpy_valid(a, b):
        legacy = [np.r_[q[:3], matrix_to_rpy(quaternion_matrix(q[3:]))] for q in (a, b)]
        for t in np.linspace(0.0, 1.0, 400):
            q = legacy[0] + t * (legacy[1] - legacy[0])
            if not scene.is_valid(np.r_[q[:3], Rotation.from_matrix(rpy_matrix(q[3:])).as_quat()]):
                return False
        return True

    long_way = [k for k in jumps if not linear_rpy_valid(path[k], path[k + 1])]
    assert long_way, "no seam segment is blocked the long way round"
    assert all(scene.checker.check_motion(path[k], path[k + 1]) for k in long_way)


def test_write_path_round_trips_and_bad_paths_are_refused(tmp_path):
    path = load_path(SCENES / "omplapp" / "Easy.path")
    out = tmp_path / "out.path"
    write_path(out, path)
    assert np.array_equal(load_path(out), path)
    assert len(out.read_text().splitlines()) == len(path)
    with pytest.raises(ValueError, match=r"states: expected shape \(m >= 1, 7\)"):
        write_path(out, path[:, :6])
    assert np.array_equal(load_path(out), path)  # the file written before is untouched
    for text, message in [
        ("1 2 3 0 0 0 1\n1 2 3 0 0 1\n", r"bad.path:2: expected 7 numbers \(x y z qx qy qz qw\), got 6"),
        ("1 2 3 0 0 0 1 5\n", r"bad.path:1: expected 7 numbers"),
        ("1 2 3 0 0 0 one\n", r"bad.path:1: expected 7 numbers"),
        ("1 2 3 0 0 0 0\n", r"bad.path:1: quaternion: expected a unit quaternion .* length 0"),
        ("1 2 3 0 0 0 2\n", r"bad.path:1: quaternion: expected a unit quaternion .* length 2"),
        ("1 2 3 nan 0 0 1\n", r"bad.path:1: expected finite numbers"),
        ("\n", r"bad.path: expected at least one state"),
    ]:
        bad = tmp_path / "bad.path"
        bad.write_text(text)
        with pytest.raises(ValueError, match=message):
            load_path(bad)


def test_the_path_check_can_fail(scene_cache):
    # Twistycool's passage is narrow: the solution's middle waypoints, turned by a quarter turn,
    # collide. (Guards against a validity check that accepts everything.)
    scene = scene_cache("Twistycool")
    path = load_path(SCENES / "omplapp" / "Twistycool.path")
    quarter = Rotation.from_rotvec([0.0, 0.0, np.pi / 2])
    turned = [np.r_[q[:3], (quarter * Rotation.from_quat(q[3:])).as_quat()] for q in path]
    assert not all(scene.is_valid(q) for q in turned)


def test_omplapp_problems_load_as_se3_with_a_radius_weighted_rotation():
    scene = load_scene("Easy")
    r = scene.robot.radius
    assert scene.robot.dofs == "se3" and scene.dimension == 7 and not scene.obstacles[0].solid
    translation, rotation = scene.space.components
    assert np.allclose(translation.weights, 1.0) and rotation.weight == r
    assert scene.space.tangent_dimension == 6 and np.allclose(scene.lower[:3], translation.lower)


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
