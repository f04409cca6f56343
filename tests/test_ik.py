"""Inverse kinematics (oirrt3d.robots.ik): solutions at the pose, inside the limits, distinct,
collision-free when asked, reproducible, and the refusals."""

from __future__ import annotations

import numpy as np
import pytest

from oirrt3d import load_scene
from oirrt3d.robots.ik import IKOptions, pose_errors, solve_ik


@pytest.fixture(scope="module")
def panda():
    return load_scene("panda_shelf")


def _reachable(scene, rng):
    """A pose the hand reaches at a collision-free state."""
    while True:
        q = scene.space.sample_uniform(rng)
        if scene.checker.is_valid(q):
            return q, scene.robot.link_poses(q)["panda_hand"]


def test_solutions_reach_the_pose_within_the_limits_and_differ(panda):
    """Every solution puts the hand at the pose (checked by forward kinematics), lies inside the
    joint limits, passes the state check, and is at least the separation from the others; the
    redundant Panda has several."""
    options = IKOptions(attempts=24)
    q, target = _reachable(panda, np.random.default_rng(2))
    found = solve_ik(
        panda.robot, "panda_hand", target, np.random.default_rng(0), options, is_valid=panda.checker.is_valid
    )
    assert len(found) >= 3 and found.why_none() == ""
    for s, p_err, a_err in zip(found.states, found.position_errors, found.angle_errors, strict=True):
        e = pose_errors(panda.robot.link_poses(s)["panda_hand"], target)[0]
        assert np.linalg.norm(e[:3]) <= options.position_tolerance and np.linalg.norm(e[3:]) <= options.angle_tolerance
        assert np.linalg.norm(e[:3]) == pytest.approx(p_err) and np.linalg.norm(e[3:]) == pytest.approx(a_err)
        assert panda.space.contains(s) and panda.checker.is_valid(s)
    distances = [panda.space.distance(a, b) for i, a in enumerate(found.states) for b in found.states[i + 1 :]]
    assert min(distances) >= options.separation
    assert found.not_converged + found.in_collision + found.duplicates + len(found) == options.attempts


def test_the_same_generator_gives_the_same_solutions_and_a_seed_state_comes_first(panda):
    q, target = _reachable(panda, np.random.default_rng(3))
    options = IKOptions(attempts=8)
    a = solve_ik(panda.robot, "panda_hand", target, np.random.default_rng(5), options)
    b = solve_ik(panda.robot, "panda_hand", target, np.random.default_rng(5), options)
    assert np.array_equal(a.states, b.states)
    seeded = solve_ik(panda.robot, "panda_hand", target, np.random.default_rng(5), options, seed=q)
    assert panda.space.distance(seeded.states[0], q) < 1e-2  # from its own state it stays there


def test_an_unreachable_pose_and_one_reached_only_in_collision_say_which(panda):
    """A pose 3 m away is reached by no attempt; a pose inside the shelf's board is reached only
    in collision; both say so in words."""
    options = IKOptions(attempts=6)
    far = np.eye(4)
    far[:3, 3] = [3.0, 0.0, 0.5]
    none = solve_ik(panda.robot, "panda_hand", far, np.random.default_rng(0), options, is_valid=panda.checker.is_valid)
    assert len(none) == 0 and none.not_converged == 6 and "no attempt of 6 reached the pose" in none.why_none()
    rng = np.random.default_rng(8)
    while True:  # a reachable pose where the arm touches something
        q = panda.space.sample_uniform(rng)
        if not panda.checker.is_valid(q):
            break
    blocked = solve_ik(panda.robot, "panda_hand", panda.robot.link_poses(q)["panda_hand"], np.random.default_rng(1),
                       IKOptions(attempts=6), seed=q, is_valid=lambda s: False)  # fmt: skip
    assert len(blocked) == 0 and blocked.in_collision >= 1
    assert blocked.why_none().startswith("the pose is reached only in collision")


def test_bad_arguments_are_refused_by_name(panda):
    rng = np.random.default_rng(0)
    with pytest.raises(ValueError, match="link: expected one of the robot's links"):
        solve_ik(panda.robot, "gripper", np.eye(4), rng)
    tilted = np.eye(4)
    tilted[:3, :3] *= 2.0
    with pytest.raises(ValueError, match=r"target: expected a \(4, 4\) rigid transform"):
        solve_ik(panda.robot, "panda_hand", tilted, rng)
    with pytest.raises(ValueError, match="attempts: expected an integer >= 1"):
        IKOptions(attempts=0)
    with pytest.raises(ValueError, match="position_tolerance: expected a number > 0"):
        IKOptions(position_tolerance=0.0)
    with pytest.raises(ValueError, match="max_angle_step: expected a number > 0"):
        IKOptions(max_angle_step=-1.0)


def test_a_pose_with_a_joint_at_its_limit_is_reached_from_near_it(panda):
    """Poses where one joint (each in turn) rests at a limit, each from one start 0.3 rad (per
    joint, normal) away: the descent holds the joint at its limit and moves the others, so every
    one is reached. Full steps, clipped at the limits, miss 6 of these 40."""
    robot, space, rng = panda.robot, panda.space, np.random.default_rng(7)
    reached = 0
    for k in range(40):
        q = space.sample_uniform(rng)
        q[k % 7] = space.upper[k % 7] if k % 2 else space.lower[k % 7]
        start = space.enforce_bounds(q + rng.normal(0.0, 0.3, 7))
        found = solve_ik(robot, "panda_hand", robot.link_poses(q)["panda_hand"], np.random.default_rng(0),
                         IKOptions(attempts=1), seed=start)  # fmt: skip
        reached += len(found)
    assert reached == 40


@pytest.mark.parametrize("name", ["panda_shelf", "mobile_room"])
def test_the_frame_jacobian_is_the_derivative_of_the_pose(name):
    """Central differences of the tool link's pose match the frame Jacobian, a planar base's
    coordinates included."""
    scene = load_scene(name)
    robot = scene.robot
    link = robot.tool_link
    rng = np.random.default_rng(9)
    for q in scene.space.sample_uniform(rng, 5):
        (pose,), (J,) = robot.frame_jacobians(q[None], link)
        assert np.allclose(pose, robot.link_pose_array(q)[link])
        h = 1e-6
        for j in range(robot.dimension):
            dq = np.zeros_like(q)
            dq[j] = h
            plus, minus = robot.link_pose_array(q + dq)[link], robot.link_pose_array(q - dq)[link]
            velocity = (plus[:3, 3] - minus[:3, 3]) / (2 * h)
            turn = pose_errors(minus, plus)[0, 3:] / (2 * h)  # the world rotation from q - h to q + h
            assert np.allclose(J[:3, j], velocity, atol=1e-5) and np.allclose(J[3:, j], turn, atol=1e-5), j


def test_a_solution_is_turned_by_whole_turns_toward_the_start():
    """The UR5's joints span two turns: a solution a turn away in a joint reaches the same pose
    from nearer. The goal set holds each solution's nearest twin, every one at the pose, valid and
    no joint a whole turn inside its limits from nearer the start; the Panda (joints under
    a turn) is left as it is."""
    from oirrt3d.goals import PoseGoal
    from oirrt3d.robots.ik import nearest_twins

    ur5 = load_scene("ur5_cell")
    robot, start = ur5.robot, ur5.start
    far = start.copy()
    far[0] -= 2.0 * np.pi  # 2.18 - 2 pi: inside the limits, the same pose
    assert np.allclose(nearest_twins(robot, far[None], start)[0], start, atol=1e-12)
    tool = robot.link_names[robot.tool_link]
    goal = PoseGoal.from_matrix(tool, robot.link_pose_array(ur5.goal)[robot.tool_link])
    found = solve_ik(robot, tool, goal.matrix, np.random.default_rng(0), IKOptions(), seed=start,
                     is_valid=ur5.checker.is_valid)  # fmt: skip
    posed = ur5.with_pose_goal(goal, seed=0)
    assert ur5.space.distance(start, posed.goals[0]) < ur5.space.distances(start, found.states).min() - 1.0
    for q in posed.goals:
        pose = robot.link_pose_array(q)[robot.tool_link]
        assert np.linalg.norm(pose_errors(pose, goal.matrix)[0, :3]) <= goal.position_tolerance
        assert ur5.checker.is_valid(q) and ur5.space.contains(q)
        for turned in (q - 2 * np.pi, q + 2 * np.pi):  # no whole turn inside the limits comes nearer
            inside = (turned >= ur5.space.lower) & (turned <= ur5.space.upper)
            assert np.all(np.abs(turned - start)[inside] >= np.abs(q - start)[inside])
    panda = load_scene("panda_shelf")
    q = panda.space.sample_uniform(np.random.default_rng(4), 5)
    assert np.array_equal(nearest_twins(panda.robot, q, panda.start), q)
