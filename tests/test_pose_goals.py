"""Pose goals: a link at a pose becomes a goal set of inverse kinematics solutions, from Python,
the scene file and the command line; unreachable and colliding poses are refused in one line."""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest
from oracles import SCENES
from scipy.spatial.transform import Rotation

from oirrt3d import load_scene
from oirrt3d.goals import PoseGoal
from oirrt3d.planners import plan
from oirrt3d.problem import verify_path
from oirrt3d.scene import SceneError

yourdfpy = pytest.importorskip("yourdfpy")

URDF = SCENES / "robots/panda_description/urdf/panda.urdf"
TCP = "panda_hand_tcp"


@pytest.fixture(scope="module")
def panda():
    return load_scene("panda_shelf")


@pytest.fixture(scope="module")
def reference():
    return yourdfpy.URDF.load(str(URDF), build_scene_graph=True, load_meshes=False, load_collision_meshes=False)


def _independent_pose(reference, scene, q, link=TCP):
    """The link's world pose at ``q`` by yourdfpy's forward kinematics (not ours)."""
    cfg = dict(zip(scene.robot.joint_names, q, strict=True))
    reference.update_cfg({**{j: reference.cfg[i] for i, j in enumerate(reference.actuated_joint_names)}, **cfg})
    return scene.robot.base_pose @ reference.get_transform(link, reference.base_link)


def _goal_of(scene, q, link=TCP, **tolerances):
    """The pose the link has at the state ``q``, as a goal."""
    return PoseGoal.from_matrix(link, scene.robot.link_poses(q)[link], **tolerances)


def _errors(goal, pose):
    turn = Rotation.from_matrix(goal.matrix[:3, :3] @ pose[:3, :3].T).magnitude()
    return np.linalg.norm(goal.position - pose[:3, 3]), turn


def test_a_pose_goal_is_checked_by_field():
    with pytest.raises(ValueError, match="position: expected 3"):
        PoseGoal(None, [0, 0])
    with pytest.raises(ValueError, match="orientation: expected a unit quaternion"):
        PoseGoal(None, [0, 0, 0], [1, 1, 0, 0])
    with pytest.raises(ValueError, match="position_tolerance"):
        PoseGoal(None, [0, 0, 0], position_tolerance=0)
    with pytest.raises(ValueError, match="rpy"):
        PoseGoal.from_rpy(None, [0, 0, 0], [0, 1])
    with pytest.raises(ValueError, match="pose: expected a"):
        PoseGoal.from_matrix(None, np.ones((4, 4)))
    goal = PoseGoal.from_rpy("a", [1, 2, 3], [0.1, 0.2, 0.3])
    assert np.allclose(PoseGoal.from_matrix("a", goal.matrix).orientation, goal.orientation)


def test_the_goal_set_reaches_the_pose_by_an_independent_check(panda, reference):
    goal = _goal_of(panda, panda.goal)
    scene = panda.with_pose_goal(goal, seed=1)
    assert len(scene.goals) >= 3 and scene.pose_goal is goal
    assert np.array_equal(scene.goal, scene.goals[0]) and np.array_equal(scene.problem.goals, scene.goals)
    distances = panda.space.distances(panda.start, scene.goals)
    assert np.all(np.diff(distances) >= 0)  # nearest the start first
    for q in scene.goals:
        metres, radians = _errors(goal, _independent_pose(reference, panda, q))
        assert metres <= goal.position_tolerance and radians <= goal.angle_tolerance
        assert panda.checker.is_valid(q) and panda.space.contains(q)
    assert min(panda.space.distance(a, b) for i, a in enumerate(scene.goals) for b in scene.goals[i + 1 :]) >= 0.1
    again = panda.with_pose_goal(goal, seed=1)
    assert np.array_equal(again.goals, scene.goals)  # reproducible from the seed


def test_plan_to_a_pose_ends_at_one_of_its_solutions(panda, reference):
    goal = _goal_of(panda, panda.goal)
    result = plan(panda, goal=goal, max_iterations=300, seed=4)
    scene = panda.with_pose_goal(goal, seed=4)  # the goal set plan used: found with the run's seed
    assert result.solved and verify_path(scene.problem, result.path)
    assert np.array_equal(result.path[-1], scene.goals[result.goal_index])
    metres, radians = _errors(goal, _independent_pose(reference, panda, result.path[-1]))
    assert metres <= goal.position_tolerance and radians <= goal.angle_tolerance
    assert result.pose_error == pytest.approx((metres, radians), abs=1e-9)
    same = plan(scene, max_iterations=300, seed=4)
    assert np.array_equal(same.path, result.path) and same.pose_error is None


def test_a_path_to_a_solution_at_a_joint_limit_passes_the_fine_re_check(panda):
    """Inverse kinematics holds joints at their limits, so goal states sit exactly on them; the
    straight segment to one (a benchmark's pose whose last joint is at -2.8973) interpolated at
    t = 1 lands 4e-16 outside. The re-check takes the path's own ends, and still refuses a path
    through a state 1e-6 beyond the limit."""
    start = panda.start
    goal = np.array([0.54974482, 0.49096417, 0.51123702, -2.29636922, 1.72566525, 2.28468551, -2.8973])
    assert goal[6] == panda.space.lower[6] and not panda.space.contains(panda.space.interpolate(start, goal, 1.0))
    problem = panda.problem.with_goals(goal[None])
    assert panda.check_motion(start, goal) and verify_path(problem, np.array([start, goal]))
    beyond = goal.copy()
    beyond[6] -= 1e-6
    assert not verify_path(problem, np.array([start, beyond, goal]))


def test_unreachable_and_colliding_poses_say_which(panda):
    with pytest.raises(ValueError, match="out of reach") as far:
        panda.with_pose_goal(PoseGoal(TCP, [3.0, 0.0, 0.5]))
    assert "\n" not in str(far.value) and str(far.value).startswith("goal: panda_hand_tcp at (3, 0, 0.5)")
    # the goal's hand position, the hand turned upside down: the arm reaches it only through the shelf
    with pytest.raises(ValueError, match="only in collision"):
        panda.with_pose_goal(PoseGoal(None, [0.66, 0.05, 0.2], [1, 0, 0, 0]))
    with pytest.raises(ValueError, match="link: 'nope' is not a link"):
        panda.with_pose_goal(PoseGoal("nope", [0.5, 0, 0.5]))


def _scene_file(tmp_path, goal_line: str):
    for name in ("robots", "meshes"):
        (tmp_path / name).symlink_to(SCENES / name)
    text = (SCENES / "panda_shelf.toml").read_text()
    lines = [goal_line if line.startswith("goal = ") else line for line in text.splitlines()]
    path = tmp_path / "pose.toml"
    path.write_text("\n".join(lines) + "\n")
    return path


def test_the_scene_file_takes_a_pose_goal(panda, tmp_path, reference):
    T = panda.robot.link_poses(panda.goal)[TCP]
    x, y, z = T[:3, 3].tolist()
    qx, qy, qz, qw = Rotation.from_matrix(T[:3, :3]).as_quat().tolist()
    line = (
        f"goal = {{ link = '{TCP}', position = [{x!r}, {y!r}, {z!r}], orientation = [{qx!r}, {qy!r}, {qz!r}, {qw!r}],"
        " tolerance = { position = 0.002, angle = 0.02 } }"
    )
    scene = load_scene(_scene_file(tmp_path, line))
    assert scene.pose_goal is not None and scene.pose_goal.position_tolerance == 0.002
    assert len(scene.goals) >= 3
    for q in scene.goals:
        metres, radians = _errors(scene.pose_goal, _independent_pose(reference, panda, q))
        assert metres <= 0.002 and radians <= 0.02
    assert np.array_equal(load_scene(scene.path).goals, scene.goals)  # a file loads one goal set


@pytest.mark.parametrize(
    "line, message",
    [
        ("goal = { position = [0.5, 0, 0.5], orientation = [0, 0, 0, 1], rpy = [0, 0, 0] }", "give orientation"),
        (
            "goal = { position = [0.5, 0, 0.5], orientation = [0, 0, 1, 1] }",
            "problem.goal.orientation: expected a unit",
        ),
        ("goal = { position = [0.5, 0, 0.5], link = 'nope' }", "problem.goal.link: 'nope' is not a link"),
        ("goal = { position = [0.5, 0, 0.5], frame = 'x' }", "problem.goal.frame: unknown key"),
        ("goal = { position = [0.5, 0], rpy = [0, 0, 0] }", "problem.goal.position"),
        ("goal = { position = [0.5, 0, 0.5], tolerance = { position = 0 } }", "problem.goal.tolerance.position"),
        ("goal = { position = [3.0, 0, 0.5] }", r"problem.goal: panda_hand_tcp at \(3, 0, 0.5\).*out of reach"),
    ],
)
def test_a_bad_pose_goal_in_a_scene_file_is_named(tmp_path, line, message):
    with pytest.raises(SceneError, match=message) as bad:
        load_scene(_scene_file(tmp_path, line))
    assert "\n" not in str(bad.value) and "pose.toml" in str(bad.value)


def _cli(*args):
    return subprocess.run([sys.executable, "-m", "oirrt3d", *args], capture_output=True, text=True, timeout=300)


def test_the_command_line_plans_to_a_pose_and_refuses_bad_ones_in_one_line(panda, tmp_path):
    T = panda.robot.link_poses(panda.goal)[TCP]
    pose = [f"{v:.6f}" for v in (*T[:3, 3], *Rotation.from_matrix(T[:3, :3]).as_quat())]
    out = tmp_path / "r.json"
    r = _cli("plan", "panda_shelf", "--goal-pose", *pose, "--max-iterations", "200", "--seed", "2", "--out", str(out))
    assert r.returncode == 0, r.stderr
    data = json.loads(out.read_text())
    assert data["goal_index"] is not None and data["pose_error"][0] <= 1e-3 and data["pose_error"][1] <= 1e-2
    assert "pose error" in r.stdout and "of a goal set of" in r.stdout
    for args, words in [
        (["--goal-pose", "3", "0", "0.5", "0", "0", "0", "1"], "out of reach"),
        (["--goal-pose", "0.5", "0", "0.5", "0", "0", "2", "1"], "orientation: expected a unit quaternion"),
        (["--goal-pose", *pose, "--goal-link", "nope"], "link: 'nope' is not a link"),
        (["--goal-link", TCP], "--goal-link: given without --goal-pose"),
    ]:
        r = _cli("plan", "panda_shelf", *args, "--max-iterations", "10")
        assert r.returncode == 2 and words in r.stderr and len(r.stderr.strip().splitlines()) == 1, r.stderr


def test_a_rigid_body_pose_goal_is_its_state():
    scene = load_scene("piano")
    R, t = scene.kind.robot.pose(scene.goal)
    goal = PoseGoal.from_matrix(None, np.block([[R, t[:, None]], [np.zeros((1, 3)), np.ones((1, 1))]]))
    moved = scene.with_pose_goal(goal)
    assert moved.goals.shape == (1, scene.dimension)
    assert scene.space.distance(moved.goal, scene.goal) < 1e-6
    with pytest.raises(ValueError, match="a rigid body has no links"):
        scene.with_pose_goal(PoseGoal("hand", t))
    tipped = PoseGoal(None, t, (Rotation.from_euler("x", 1.0) * Rotation.from_matrix(R)).as_quat())
    with pytest.raises(ValueError, match="cannot take the pose"):  # the piano turns about z only
        scene.with_pose_goal(tipped)
    with pytest.raises(ValueError, match="a car robot takes no pose goals"):
        load_scene("parking").with_pose_goal(goal)


@pytest.mark.parametrize("planner", ["RRTConnect", "BITstar"])
def test_ompl_gets_the_same_goal_set(panda, tmp_path, planner):
    """A benchmark on a pose-goal scene gives OMPL the goal set ours gets (OMPL's GoalStates)."""
    pytest.importorskip("ompl")
    T = panda.robot.link_poses(panda.goal)[TCP]
    x, y, z = T[:3, 3].tolist()
    qx, qy, qz, qw = Rotation.from_matrix(T[:3, :3]).as_quat().tolist()
    line = f"goal = {{ position = [{x!r}, {y!r}, {z!r}], orientation = [{qx!r}, {qy!r}, {qz!r}, {qw!r}] }}"
    path = _scene_file(tmp_path, line)
    code = f"""
import json
from oirrt3d.benchmark.config import PlannerEntry
from oirrt3d.benchmark.ompl_harness import run_ompl
from oirrt3d.benchmark.runner import Job, scene_for
entry = PlannerEntry("ompl:{planner}", None, "{planner}", simplify=True)
record = run_ompl(Job({str(path)!r}, "pose", entry, 0, 1, 5.0, 0.5))
print(json.dumps([record.status, record.path, scene_for({str(path)!r}).goals.tolist()]))
"""
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    status, found, goals = json.loads(r.stdout.strip().splitlines()[-1])
    assert len(goals) >= 3 and found is not None
    scene = load_scene(path)
    assert np.array_equal(scene.goals, np.array(goals))
    assert verify_path(scene.problem, np.array(found))
    assert min(np.linalg.norm(np.array(goals) - found[-1], axis=1)) < 1e-6  # it ends at one of them


def test_a_lazy_pose_goal_draws_more_solutions_while_planning(panda, reference):
    goal = _goal_of(panda, panda.goal)
    posed = panda.with_pose_goal(goal, seed=0, lazy=True)
    result = plan(posed, max_iterations=1500, seed=1)
    assert result.solved and result.goals is not None and len(result.goals) > len(posed.goals)
    assert np.array_equal(result.goals[: len(posed.goals)], posed.goals)  # the first set, then the drawn
    for q in result.goals:
        metres, radians = _errors(goal, _independent_pose(reference, panda, q))
        assert metres <= goal.position_tolerance and radians <= goal.angle_tolerance
        assert panda.checker.is_valid(q)
    assert verify_path(posed.problem.with_goals(result.goals), result.path)
    assert np.array_equal(result.path[-1], result.goals[result.goal_index])
    assert panda.with_pose_goal(goal, seed=0).goal_source is None  # not lazy unless asked
