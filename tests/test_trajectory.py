"""Trajectories: dense resampling, timing under limits, certified blends, files read back."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
import trimesh

from oirrt3d import Problem, load_scene, plan
from oirrt3d.cli import main
from oirrt3d.omplapp import load_path
from oirrt3d.space import se3_space
from oirrt3d.trajectory import Limits, resample, time_parameterise
from oirrt3d.trajectory_files import Layout, read_csv, read_matrix, write_trajectory
from oirrt3d.validity import FunctionChecker

BLEND_TOLERANCE = 0.02  # TOPP-RA meets the limits at its grid points; between them, within this


def box_problem() -> Problem:
    """The plane with the box [1, 2] x [-1, 1]; a path turning round its corner (1, 1)."""

    def free(q):
        return not (1.0 <= q[0] <= 2.0 and -1.0 <= q[1] <= 1.0)

    return Problem.from_functions([-3, -3], [3, 3], [0, 0], [2.5, 2.5], free, resolution=1e-3)


CORNER_PATH = np.array([[0.0, 0.0], [0.99, 1.01], [2.5, 1.01], [2.5, 2.5]])


def se3_problem() -> Problem:
    """SE(3) with a ball of radius 1 at the origin; the path turns the body as it goes round."""
    space = se3_space([-5, -5, -5], [5, 5, 5])

    def free(q):
        return float(np.linalg.norm(q[:3])) > 1.0

    start = np.array([-3.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0])
    goal = np.array([3.0, 0.0, 0.0, 0.0, 0.0, math.sin(1.2), math.cos(1.2)])
    return Problem(space, start, goal, FunctionChecker(space, free, resolution=1e-3))


SE3_PATH = np.array(
    [
        [-3.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0],
        [-1.5, 2.0, 0.5, 0.0, math.sin(0.3), 0.0, math.cos(0.3)],
        [1.5, 2.0, -0.5, math.sin(0.4), 0.0, 0.0, math.cos(0.4)],
        [3.0, 0.0, 0.0, 0.0, 0.0, math.sin(1.2), math.cos(1.2)],
    ]
)


def read_mcap(path) -> list:
    """``(topic, message)`` of every ROS 2 message in an MCAP file, decoded by mcap-ros2-support."""
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory

    with open(path, "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        return [(channel.topic, msg) for _, channel, _, msg in reader.iter_decoded_messages()]


def on_path(space, path, q, tol=1e-7) -> bool:
    """Does ``q`` lie on one of the path's geodesic segments?"""
    return any(
        abs(space.distance(a, q) + space.distance(q, b) - space.distance(a, b)) < tol
        for a, b in zip(path[:-1], path[1:], strict=True)
    )


def ratios(traj, limits, samples=4001):
    _, v, a = traj.at(np.linspace(0.0, traj.duration, samples))
    stacked_v = np.vstack([v, traj.velocities])
    stacked_a = np.vstack([a, traj.accelerations])
    return np.max(np.abs(stacked_v) / limits.velocity), np.max(np.abs(stacked_a) / limits.acceleration)


# ----------------------------------------------------------------------------- resampling
@pytest.mark.parametrize("problem, path", [(box_problem(), CORNER_PATH), (se3_problem(), SE3_PATH)])
def test_resampled_states_lie_on_the_path_and_are_close_together(problem, path):
    space = problem.space
    dense = resample(space, path, 0.1)
    assert len(dense) > 4 * len(path)
    gaps = space.distances(dense[:-1], dense[1:])
    assert np.max(gaps) <= 0.1 + 1e-12
    for waypoint in path:
        assert np.min(space.distances(dense, waypoint)) == 0.0
    assert all(on_path(space, path, q) for q in dense)
    assert space.path_length(dense) == pytest.approx(space.path_length(path), rel=1e-9)


# ----------------------------------------------------------------------------- timing
@pytest.mark.parametrize("problem, path", [(box_problem(), CORNER_PATH), (se3_problem(), SE3_PATH)])
def test_stopping_at_each_waypoint_follows_the_path_within_the_limits(problem, path):
    space = problem.space
    limits = Limits.per_coordinate(space, np.linspace(0.5, 1.5, space.tangent_dimension), 0.8)
    traj = time_parameterise(space, problem.checker, path, limits, blend=0.0)
    assert traj.stops == len(path) - 2
    v, a = ratios(traj, limits)
    assert v <= 1.0 + 1e-9 and a <= 1.0 + 1e-9
    assert v > 0.99 or a > 0.99  # time-optimal: some limit is reached
    q, vel, _ = traj.at(np.linspace(0.0, traj.duration, 2001))
    assert all(on_path(space, path, x) for x in q)
    assert np.array_equal(traj.positions[0], path[0]) and np.array_equal(traj.positions[-1], path[-1])
    assert np.allclose(vel[[0, -1]], 0.0)
    assert np.all(np.diff(traj.times) > 0)


def test_one_segment_takes_the_trapezoid_time():
    problem = box_problem()
    path = np.array([[0.0, 0.0], [0.0, 2.5]])  # along y, free of the box
    limits = Limits.per_coordinate(problem.space, [9.0, 1.0], [9.0, 0.5])
    traj = time_parameterise(problem.space, problem.checker, path, limits)
    assert traj.duration == pytest.approx(2.5 / 1.0 + 1.0 / 0.5)  # cruise 2 s at 1, ramps of 2 s
    short = time_parameterise(problem.space, problem.checker, np.array([[0.0, 0.0], [0.0, 1.0]]), limits)
    assert short.duration == pytest.approx(2.0 * math.sqrt(1.0 / 0.5))  # a triangle, never at full speed


@pytest.mark.parametrize("problem, path", [(box_problem(), CORNER_PATH), (se3_problem(), SE3_PATH)])
def test_blended_trajectories_are_faster_valid_and_within_the_limits(problem, path):
    space = problem.space
    limits = Limits.per_coordinate(space, 1.0, 0.8)
    stop = time_parameterise(space, problem.checker, path, limits, blend=0.0)
    blended = time_parameterise(space, problem.checker, path, limits, blend=0.5)
    assert blended.duration < stop.duration
    v, a = ratios(blended, limits)
    assert v <= 1.0 + BLEND_TOLERANCE and a <= 1.0 + BLEND_TOLERANCE
    q, _, _ = blended.at(np.linspace(0.0, blended.duration, 3001))
    assert all(problem.checker.is_valid(x) for x in q)
    assert np.allclose(q[[0, -1]], path[[0, -1]])


def test_a_blend_that_would_clip_the_obstacle_is_caught_and_shortened():
    problem = box_problem()
    limits = Limits.per_coordinate(problem.space, 1.0, 0.5)
    # the full blend at the corner (0.99, 1.01) cuts through the box's corner (1, 1)
    u1 = CORNER_PATH[1] - CORNER_PATH[0]
    u2 = CORNER_PATH[2] - CORNER_PATH[1]
    u1, u2 = u1 / np.linalg.norm(u1), u2 / np.linalg.norm(u2)
    r = (
        0.5
        * 0.5
        * min(np.linalg.norm(CORNER_PATH[1] - CORNER_PATH[0]), np.linalg.norm(CORNER_PATH[2] - CORNER_PATH[1]))
    )
    tau = np.linspace(0, 1, 201)[:, None]
    curve = (
        (1 - tau) ** 2 * (CORNER_PATH[1] - r * u1)
        + 2 * (1 - tau) * tau * CORNER_PATH[1]
        + tau**2 * (CORNER_PATH[1] + r * u2)
    )
    assert not all(problem.checker.is_valid(x) for x in curve)  # naive blending would clip the box
    traj = time_parameterise(problem.space, problem.checker, CORNER_PATH, limits, blend=0.5)
    assert traj.shortened >= 1
    assert traj.chords_checked > 0
    q, _, _ = traj.at(np.linspace(0.0, traj.duration, 20001))
    assert all(problem.checker.is_valid(x) for x in q)


def test_the_samples_on_blends_are_joined_by_certified_segments():
    scene = load_scene("panda_shelf")  # near contact: a chord between two points of a checked blend can clip
    traj = plan(scene, max_iterations=600, seed=0).trajectory(scene)
    corners = traj.blend_corners(traj.times)
    pairs = [i for i in range(len(traj.times) - 1) if corners[i] >= 0 or corners[i + 1] >= 0]
    assert pairs and traj.shortened >= 1
    assert all(scene.check_motion(traj.positions[i], traj.positions[i + 1]) for i in pairs)
    assert all(scene.is_valid(q) for q in traj.positions)


def test_a_blend_that_keeps_failing_becomes_a_stop():
    problem = box_problem()
    path = np.array([[0.0, 0.0], [1.0 - 1e-9, 1.0 + 1e-9], [2.5, 1.0 + 1e-9]])  # touching the corner
    traj = time_parameterise(problem.space, problem.checker, path, Limits.per_coordinate(problem.space, 1.0, 1.0))
    assert traj.stops == 1 and traj.shortened == 1
    q, _, _ = traj.at(np.linspace(0.0, traj.duration, 5001))
    assert all(on_path(problem.space, path, x) for x in q)


def test_an_uncertified_path_is_refused():
    problem = box_problem()
    with pytest.raises(ValueError, match="segment 0 .* not collision-free"):
        time_parameterise(
            problem.space,
            problem.checker,
            np.array([[0.0, 0.0], [3.0, 0.0]]),
            Limits.per_coordinate(problem.space, 1, 1),
        )


@pytest.mark.parametrize(
    "velocity, acceleration, message",
    [
        (0.0, 1.0, "velocity: expected positive"),
        (-1.0, 1.0, "velocity: expected positive"),
        (math.nan, 1.0, "velocity: expected positive"),
        ([1.0, 2.0, 3.0], 1.0, "velocity: expected one number or 2 numbers"),
        (1.0, [1.0, math.inf], "acceleration: expected positive"),
        ("fast", 1.0, "velocity: expected one number or 2 numbers"),
    ],
)
def test_bad_limits_are_refused_with_one_line(velocity, acceleration, message):
    with pytest.raises(ValueError, match=message) as info:
        Limits.per_coordinate(box_problem().space, velocity, acceleration)
    assert "\n" not in str(info.value)


def test_rigid_limits_bound_the_speed_norms():
    space = se3_space([-5, -5, -5], [5, 5, 5])
    limits = Limits.rigid(space, 2.0, 4.0, 1.0, 3.0)
    assert np.allclose(limits.velocity, [2 / math.sqrt(3)] * 3 + [1 / math.sqrt(3)] * 3)
    assert np.allclose(limits.acceleration, [4 / math.sqrt(3)] * 3 + [3 / math.sqrt(3)] * 3)
    with pytest.raises(ValueError, match="angular_velocity, angular_acceleration: needed"):
        Limits.rigid(space, 2.0, 4.0)


def test_resampling_and_time_steps():
    problem = box_problem()
    limits = Limits.per_coordinate(problem.space, 1.0, 1.0)
    traj = time_parameterise(problem.space, problem.checker, CORNER_PATH, limits, blend=0.0, resolution=0.05)
    assert np.max(problem.space.distances(traj.positions[:-1], traj.positions[1:])) <= 0.05 + 1e-9
    every = traj.sample(0.1)
    assert np.allclose(np.diff(every.times)[:-1], 0.1)
    assert every.times[-1] == pytest.approx(traj.duration)
    assert np.array_equal(every.positions[-1], CORNER_PATH[-1])
    with pytest.raises(ValueError, match="time_step: expected a positive"):
        traj.sample(0.0)
    with pytest.raises(ValueError, match="blend: expected a number in"):
        time_parameterise(problem.space, problem.checker, CORNER_PATH, limits, blend=2.0)


# ----------------------------------------------------------------------------- scenes and files
def test_a_urdf_gives_joint_velocities_and_the_scene_accelerations():
    scene = load_scene("ur5_cell")
    limits = scene.limits()
    assert limits.velocity.tolist() == [3.15, 3.15, 3.15, 3.2, 3.2, 3.2]  # the UR5 URDF's <limit velocity>
    assert limits.acceleration.tolist() == [5.0] * 6
    assert scene.limits(velocity=1.0).velocity.tolist() == [1.0] * 6
    result = plan(scene, max_iterations=400, seed=2)
    traj = result.trajectory(scene)
    v, a = ratios(traj, limits)
    assert v <= 1.0 + BLEND_TOLERANCE and a <= 1.0 + BLEND_TOLERANCE
    with pytest.raises(ValueError, match="limits: needed"):
        result.trajectory(scene.problem)


def test_exports_read_back_equal(tmp_path):
    scene = load_scene("ur5_cell")
    result = plan(scene, max_iterations=300, seed=1)
    traj = result.trajectory(scene, Limits.per_coordinate(scene.space, 2.0, 4.0))
    layout = scene.layout(traj.positions)
    write_trajectory(tmp_path / "t.csv", traj, layout)
    header, table = read_csv(tmp_path / "t.csv")
    assert header[:7] == ["t", *scene.coordinate_names]
    assert header[7] == "v_shoulder_pan_joint" and header[-1] == "a_wrist_3_joint"
    assert np.array_equal(table, np.column_stack([traj.times, traj.positions, traj.velocities, traj.accelerations]))
    write_trajectory(tmp_path / "t.json", traj, layout)
    data = json.loads((tmp_path / "t.json").read_text())
    assert data["format"] == "oirrt3d-trajectory" and data["version"] == 1
    assert np.array_equal(data["positions"], traj.positions) and np.array_equal(data["times"], traj.times)
    assert np.array_equal(data["accelerations"], traj.accelerations)
    write_trajectory(tmp_path / "t.txt", traj, layout)
    assert np.array_equal(read_matrix(tmp_path / "t.txt", 6), traj.positions)
    with pytest.raises(ValueError, match="a .path file holds a rigid body"):
        write_trajectory(tmp_path / "t.path", traj, layout)
    with pytest.raises(ValueError, match="expected a file ending in"):
        write_trajectory(tmp_path / "t.xlsx", traj, layout)


def test_an_arm_trajectory_reads_back_from_mcap_as_a_joint_trajectory(tmp_path):
    scene = load_scene("ur5_cell")
    traj = plan(scene, max_iterations=300, seed=1).trajectory(scene)
    write_trajectory(tmp_path / "t.mcap", traj, scene.layout(traj.positions))
    messages = read_mcap(tmp_path / "t.mcap")
    assert len(messages) == 1 and messages[0][0] == "/trajectory"
    msg = messages[0][1]
    assert list(msg.joint_names) == list(scene.coordinate_names)
    assert len(msg.points) == len(traj.times)
    times = [p.time_from_start.sec + 1e-9 * p.time_from_start.nanosec for p in msg.points]
    assert np.allclose(times, traj.times, atol=1e-9)
    assert np.array_equal([list(p.positions) for p in msg.points], traj.positions)
    assert np.array_equal([list(p.velocities) for p in msg.points], traj.velocities)


def test_the_objects_an_arm_holds_go_into_mcap_beside_its_trajectory(tmp_path):
    scene = load_scene("panda_shelf")
    scene.attach(("box", (0.03, 0.03, 0.2)), pose=[0, 0, 0.05], name="rod", touch_links=["panda_leftfinger"])
    scene.attach(trimesh.creation.icosphere(subdivisions=1, radius=0.02), pose=[0, 0.05, 0.02], name="ball")
    path = np.array([scene.start, scene.start + 0.01])
    traj = time_parameterise(scene.space, scene.checker, path, scene.limits())
    write_trajectory(tmp_path / "t.mcap", traj, scene.layout(traj.positions))
    messages = read_mcap(tmp_path / "t.mcap")
    assert [topic for topic, _ in messages] == ["/trajectory"] + ["/attached_collision_object"] * 2
    rod, ball = (m for _, m in messages[1:])
    link = scene.attached[0].link
    assert rod.link_name == ball.link_name == link == rod.object.header.frame_id
    assert rod.object.id == "rod" and list(rod.touch_links) == ["panda_leftfinger"]
    assert [p.type for p in rod.object.primitives] == [1] and np.allclose(
        rod.object.primitives[0].dimensions, [0.03, 0.03, 0.2]
    )
    assert rod.object.pose.position.z == pytest.approx(0.05)
    (mesh,) = ball.object.meshes
    assert len(mesh.vertices) == 42 and len(mesh.triangles) == 80 and not ball.object.primitives
    assert ball.object.pose.position.y == pytest.approx(0.05)


def test_a_rigid_body_trajectory_reads_back_from_mcap_and_path_files(tmp_path):
    scene = load_scene("scenes/omplapp/Easy.cfg")
    path = load_path("scenes/omplapp/Easy.path")
    limits = Limits.rigid(scene.space, 20.0, 40.0, 1.0, 2.0)
    traj = time_parameterise(scene.space, scene.checker, path, limits, blend=0.3)
    v, a = ratios(traj, limits, samples=2001)
    assert v <= 1.0 + BLEND_TOLERANCE and a <= 1.0 + BLEND_TOLERANCE
    layout = scene.layout(traj.positions)
    write_trajectory(tmp_path / "t.path", traj, layout)
    assert np.allclose(load_path(tmp_path / "t.path"), traj.positions, atol=1e-15)
    write_trajectory(tmp_path / "t.mcap", traj, layout)
    ((topic, message),) = read_mcap(tmp_path / "t.mcap")
    poses = message.poses
    assert topic == "/path" and len(poses) == len(traj.times)
    xyz = [[p.pose.position.x, p.pose.position.y, p.pose.position.z] for p in poses]
    quat = [[p.pose.orientation.x, p.pose.orientation.y, p.pose.orientation.z, p.pose.orientation.w] for p in poses]
    assert np.array_equal(xyz, traj.positions[:, :3])
    assert np.allclose(quat, traj.positions[:, 3:], atol=1e-12)  # x y z w, as the se3 state stores it
    assert poses[-1].header.stamp.sec + 1e-9 * poses[-1].header.stamp.nanosec == pytest.approx(traj.duration)


def test_layouts_name_every_coordinate():
    assert load_scene("piano").tangent_names == ("x", "y", "z", "yaw")
    scene = load_scene("scenes/omplapp/Easy.cfg")
    assert scene.coordinate_names == ("x", "y", "z", "qx", "qy", "qz", "qw")
    assert scene.tangent_names == ("x", "y", "z", "wx", "wy", "wz")
    assert isinstance(scene.layout(np.array([scene.start])), Layout)


# ----------------------------------------------------------------------------- the command line
def test_plan_writes_a_trajectory_and_its_picture(tmp_path, capsys):
    out, png = tmp_path / "t.csv", tmp_path / "p.png"
    args = ["plan", "default", "--max-iterations", "300", "--seed", "0", "--trajectory", str(out), "--png", str(png)]
    code = main(args)  # a fixed seed: a drawn one may find no path in 300 iterations
    assert code == 0
    printed = capsys.readouterr().out
    assert "trajectory  " in printed and f"wrote       {out}" in printed
    header, table = read_csv(out)
    assert header[:4] == ["t", "x", "y", "z"]
    limits = load_scene("default").limits()
    assert np.max(np.abs(table[:, 4:7]) / limits.velocity) <= 1.0 + BLEND_TOLERANCE
    assert png.stat().st_size > 10_000


@pytest.mark.parametrize(
    "extra, message",
    [
        (["--max-velocity", "2"], "--max-velocity: given without --trajectory"),
        (["--trajectory", "T/t.xlsx"], "--trajectory: expected a file ending in"),
        (["--trajectory", "T/t.csv", "--max-velocity", "0"], "--max-velocity: expected positive"),
        (["--trajectory", "T/t.csv", "--max-velocity", "nan"], "--max-velocity: expected positive"),
        (["--trajectory", "T/t.csv", "--max-velocity", "1,2"], "--max-velocity: expected one number or 3 numbers"),
        (["--trajectory", "T/t.csv", "--max-acceleration", "x"], "--max-acceleration: expected a number"),
        (["--trajectory", "T/t.csv", "--blend", "1.5"], "--blend: expected a number in"),
        (["--trajectory", "T/t.csv", "--resolution", "-1"], "--resolution: expected a positive"),
    ],
)
def test_bad_trajectory_flags_exit_2_with_one_line(tmp_path, capsys, extra, message):
    extra = [e.replace("T/", f"{tmp_path}/") for e in extra]
    assert main(["plan", "default", "--max-iterations", "50", *extra]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert message in err[-1] and err[-1].startswith("oirrt3d plan: error: ")
    assert not list(tmp_path.iterdir())  # nothing written


def test_a_scene_without_limits_asks_for_them(tmp_path, capsys):
    assert main(["plan", "trap", "--max-iterations", "50", "--trajectory", str(tmp_path / "t.csv")]) == 2
    err = capsys.readouterr().err
    assert "--max-velocity: needed for every coordinate (trap gives no velocity limits)" in err
    assert "give [limits] default_velocity = N (for those), velocity = N or 3 numbers in trap.toml" in err


@pytest.mark.parametrize(
    "table, message",
    [
        ("[limits]\nspeed = 1\n", "limits.speed: unknown key"),
        ("[limits]\nvelocity = 0\n", "limits.velocity: expected positive"),
        ("[limits]\nvelocity = [1, 2]\n", "limits.velocity: expected one number or 3 numbers"),
        ("[limits]\nvelocity = 1\nlinear_velocity = 1\n", "limits.velocity: give either velocity"),
        ("[limits]\nlinear_acceleration = -2\n", "limits.linear_acceleration: expected a positive number"),
    ],
)
def test_bad_limits_tables_name_the_field(tmp_path, table, message):
    scene = tmp_path / "s.toml"
    scene.write_text(MINIMAL_SCENE + table)
    with pytest.raises(ValueError, match=message) as info:
        load_scene(scene)
    assert str(scene) in str(info.value) and "\n" not in str(info.value)


MINIMAL_SCENE = """
[robot]
shape = "sphere"
radius = 0.2
dofs = "xyz"

[space]
lower = [0, 0, 0]
upper = [5, 5, 5]

[problem]
start = [1, 1, 1]
goal = [4, 4, 4]

"""
