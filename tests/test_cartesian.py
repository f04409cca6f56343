"""Cartesian moves: the link along a straight line, every step's pose reached, every segment
certified, no joint jumps, and the fraction covered when the line is blocked."""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from oirrt3d import load_scene
from oirrt3d.cartesian import line_deviation, plan_cartesian
from oirrt3d.goals import PoseGoal
from oirrt3d.problem import verify_path

TCP = "panda_hand_tcp"


@pytest.fixture(scope="module")
def panda():
    return load_scene("panda_shelf")


def _moved(T, shift, turn=None):
    out = T.copy()
    out[:3, 3] += shift
    if turn is not None:
        out[:3, :3] = Rotation.from_rotvec(turn).as_matrix() @ T[:3, :3]
    return out


def test_a_move_follows_its_lines_and_is_certified(panda):
    T = panda.kind.link_pose(panda.start, TCP)
    down = _moved(T, [0, 0, -0.15])
    aside = _moved(down, [0.1, 0.1, 0.0], turn=[0, 0, 0.3])
    result = plan_cartesian(panda, [down, PoseGoal.from_matrix(None, aside)], step=0.01)
    assert result.complete and result.fraction == 1.0 and result.stopped == ""
    assert np.array_equal(result.path[0], panda.start) and len(result.path) == len(result.poses)
    for q, target in zip(result.path, result.poses, strict=True):  # each step at its pose
        pose = panda.robot.link_poses(q)[TCP]
        assert np.linalg.norm(pose[:3, 3] - target[:3, 3]) <= 1e-3
        assert Rotation.from_matrix(target[:3, :3] @ pose[:3, :3].T).magnitude() <= 1e-2
    ends = [T[:3, 3], down[:3, 3], aside[:3, 3]]
    for target in result.poses[1:]:  # each asked pose lies on one of the two lines
        p = target[:3, 3]
        gaps = [
            np.linalg.norm(np.cross(b - a, p - a)) / np.linalg.norm(b - a) for a, b in zip(ends, ends[1:], strict=False)
        ]
        assert min(gaps) < 1e-9
    assert np.allclose(result.poses[-1], aside)
    assert line_deviation(panda, result) < 1e-3  # between steps, the joints' straight line stays close
    steps = np.abs(np.diff(result.path, axis=0)).max(axis=1)
    assert steps.max() <= 0.3  # no joint flips
    problem = panda.problem.with_ends(result.path[0], result.path[-1])
    assert verify_path(problem, result.path)  # every segment free under the independent re-check


def test_a_blocked_line_stops_and_says_how_far_and_why(panda):
    T = panda.kind.link_pose(panda.start, TCP)
    into_the_shelf = _moved(T, [0.6, 0.0, -0.3])
    result = plan_cartesian(panda, into_the_shelf)
    assert 0.0 < result.fraction < 1.0 and not result.complete
    assert "collision" in result.stopped
    reached = np.linalg.norm(result.poses[-1][:3, 3] - T[:3, 3]) / np.linalg.norm(into_the_shelf[:3, 3] - T[:3, 3])
    assert result.fraction == pytest.approx(reached, abs=1e-9)
    assert verify_path(panda.problem.with_ends(result.path[0], result.path[-1]), result.path)


def test_a_step_that_would_move_a_joint_too_far_ends_the_move(panda):
    T = panda.kind.link_pose(panda.start, TCP)
    result = plan_cartesian(panda, _moved(T, [0, 0, -0.1]), max_joint_step=1e-4)
    assert result.fraction == 0.0 and len(result.path) == 1 and "a joint would move" in result.stopped


def test_bad_arguments_are_refused_by_name(panda):
    T = panda.kind.link_pose(panda.start, TCP)
    with pytest.raises(ValueError, match="step: expected a number > 0"):
        plan_cartesian(panda, T, step=0)
    with pytest.raises(ValueError, match="jump_threshold"):
        plan_cartesian(panda, T, jump_threshold=-1)
    with pytest.raises(ValueError, match=r"waypoints\[0\]: expected a PoseGoal"):
        plan_cartesian(panda, [np.ones((4, 4))])
    with pytest.raises(ValueError, match="link: 'nope' is not a link"):
        plan_cartesian(panda, T, link="nope")
    with pytest.raises(ValueError, match="a car robot has no links"):
        plan_cartesian(load_scene("parking"), T)


def test_the_move_becomes_a_trajectory(panda):
    T = panda.kind.link_pose(panda.start, TCP)
    result = plan_cartesian(panda, _moved(T, [0, 0.1, -0.1]))
    traj = result.trajectory(panda)
    assert np.allclose(traj.positions[0], result.path[0]) and np.allclose(traj.positions[-1], result.path[-1])
    assert all(panda.checker.is_valid(q) for q in traj.sample(0.01).positions)


def _cli(*args):
    return subprocess.run([sys.executable, "-m", "oirrt3d", *args], capture_output=True, text=True, timeout=300)


def test_the_command_line_moves_in_a_line(panda, tmp_path):
    T = panda.kind.link_pose(panda.start, TCP)
    quat = Rotation.from_matrix(T[:3, :3]).as_quat()
    # as Python prints them: the start's quaternion has a small negative part, "-4.6...e-05"
    below = [str(float(v)) for v in (*(T[:3, 3] + [0, 0, -0.1]), *quat)]
    assert any("e-" in v and v.startswith("-") for v in below)
    out = tmp_path / "c.json"
    r = _cli("plan", "panda_shelf", "--cartesian", "--goal-pose", *below, "--out", str(out))
    assert r.returncode == 0, r.stderr
    data = json.loads(out.read_text())
    assert data["fraction"] == 1.0 and data["link"] == TCP and len(data["path"]) > 5
    shelf = [f"{v:.6f}" for v in (*(T[:3, 3] + [0.6, 0, -0.3]), *quat)]
    r = _cli("plan", "panda_shelf", "--cartesian", "--goal-pose", *shelf)
    assert r.returncode == 1 and "is followed for" in r.stderr and "collision" in r.stdout
    r = _cli("plan", "panda_shelf", "--cartesian")
    assert r.returncode == 2 and "--cartesian: needs --goal-pose" in r.stderr
