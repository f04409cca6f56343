"""Robots a user brings: the corpus in tests/robots (and the Panda, UR5 of scenes/robots) loads,
checks and plans without hand edits (docs/scene-format.md#bringing-your-own-robot)."""

from __future__ import annotations

import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest

from oirrt3d import load_scene
from oirrt3d.cli import main
from oirrt3d.planners import plan
from oirrt3d.scene import SceneError
from oirrt3d.trajectory_files import read_csv

ROBOTS = Path(__file__).parent / "robots"
SCENES = Path(__file__).parent.parent / "scenes"
sys.path.insert(0, str(ROBOTS))
from generate import heavy_arm, heavy_scene  # noqa: E402

SHELF = """
[[obstacles]]
box = [0.1, 0.6, 0.6]
position = [0.5, 0.0, 0.3]
"""


@pytest.fixture
def scene(tmp_path):
    """Write a scene whose ``{robots}`` is tests/robots; returns its path."""

    def write(text: str, name: str = "scene.toml") -> Path:
        path = tmp_path / name
        path.write_text(textwrap.dedent(text).replace("{robots}", str(ROBOTS)).replace("{scenes}", str(SCENES)))
        return path

    return write


def urdf_scene(name: str, robot: str, problem: str, rest: str = "") -> str:
    """A scene file of a URDF robot: ``robot`` and ``problem`` the lines of those tables."""
    return f'name = "{name}"\n[robot]\nshape = "urdf"\n{robot}\n[problem]\n{problem}\n{rest}\n'


def locked(extra: str = "", problem: str = "start = [0.0, 0.0, 4.0]\ngoal = [2.0, 0.8, -1.0]") -> str:
    return urdf_scene("locked", f'urdf = "{{robots}}/locked_wrist.urdf"\n{extra}', problem, SHELF)


def two_arms(extra: str = 'group = "both_arms"', start: str = '"home"') -> str:
    robot = f'urdf = "{{robots}}/two_arms.urdf"\nsrdf = "{{robots}}/two_arms.srdf"\n{extra}'
    problem = f"start = {start}\ngoal = [1.0, -1.2, 0.5, -1.0, -1.2, 0.5]"
    return urdf_scene("two", robot, problem, "[[obstacles]]\nbox = [0.1, 1.0, 0.1]\nposition = [0.45, 0.0, 0.9]")


def mobile(extra: str = "") -> str:
    robot = f'urdf = "{{robots}}/mobile_torso.urdf"\nbase = {{ moves = "planar" }}\n{extra}'
    robot += "\n[space]\nlower = [-2, -2]\nupper = [2, 2]"
    return urdf_scene("mobile", robot, "start = [0, 0, 0, 0.1, 0, 0, 0]\ngoal = [1, 1, 1, 0.2, 1, 0.5, 0.5]")


def test_a_locked_joint_is_held_and_joint_limits_set_it_free(scene, capsys):
    """Item 1: lower == upper loads (held at its value); ``joint_limits`` overrides a joint's
    limits, unlocks a locked one and says where each coordinate's limits came from."""
    s = load_scene(scene(locked()))
    assert s.robot.joint_names == ("j1", "j2", "j4")
    assert s.robot.link_poses(s.start)["link3"] is not None
    free = scene(locked('joint_limits = { j3 = [0.0, 1.0], j1 = [-1.0, 2.5] }\ngroup = ["j1", "j2", "j3", "j4"]',
                        "start = [0.0, 0.0, 0.5, 4.0]\ngoal = [2.0, 0.8, 0.2, -1.0]"), "free.toml")  # fmt: skip
    s = load_scene(free)
    assert s.robot.joint_names == ("j1", "j2", "j3", "j4")
    assert s.space.lower[:3].tolist() == [-1.0, -1.5, 0.0] and s.space.upper[:3].tolist() == [2.5, 1.5, 1.0]
    assert main(["check", str(free)]) == 0
    out = capsys.readouterr().out
    assert "coordinate j3                       [0, 1]  the scene's joint_limits" in out
    assert "coordinate j2                       [-1.5, 1.5]  URDF limits" in out
    assert "coordinate j4                       [-3.142, 3.142]  continuous: wraps" in out
    for bad, message in [
        ("joint_limits = { j9 = [0, 1] }", "robot.joint_limits: joint 'j9' is not in the URDF"),
        ("joint_limits = { j1 = [1, 0] }", "joint 'j1': expected [lower, upper] with lower <= upper"),
        ("joint_limits = { j1 = 3 }", "robot.joint_limits: joint 'j1': expected [lower, upper]"),
    ]:  # fmt: skip
        assert main(["check", str(scene(locked(bad), "bad.toml"))]) == 2
        assert message in capsys.readouterr().err


def test_an_srdf_loads_what_it_can_and_refuses_only_what_the_scene_uses(scene, capsys):
    """Item 2: unusable groups and states are warnings (printed by ``check``) unless used."""
    s = load_scene(scene(two_arms()))
    sem = s.robot.model.semantics
    assert s.robot.joint_names == ("l_j1", "l_j2", "l_j3", "r_j1", "r_j2", "r_j3")
    assert set(sem.bad_groups) == {"left_hand", "right_arm_ros"} and set(sem.bad_states) == {"ros_home"}
    assert len(sem.disabled) == 4  # the pair naming a missing link is left out
    assert main(["check", str(scene(two_arms(), "ok.toml"))]) == 0
    out = capsys.readouterr().out
    assert "warning    " in out and "group 'left_hand' left out: no chain from 'torso' to 'l_gripper'" in out
    assert "group_state 'ros_home' left out: joint 'robot/r_j1' is not in the URDF" in out
    with pytest.raises(SceneError, match="group 'left_hand' cannot be used: no chain from 'torso' to 'l_gripper'"):
        load_scene(scene(two_arms('group = "left_hand"'), "hand.toml"))
    with pytest.raises(SceneError, match="problem.start: group_state 'ros_home' cannot be used: joint 'robot/r_j1'"):
        load_scene(scene(two_arms(start='"ros_home"'), "ros.toml"))


def test_adjacent_links_are_skipped_with_an_srdf_too(scene):
    """Item 3: the SRDF disables no adjacent pair, yet its robot's zero pose is valid and plans."""
    s = load_scene(scene(two_arms()))
    assert s.is_valid(s.start) and "adjacent links, 4 SRDF pairs" in s.robot.self_pairs_from
    r = plan(s, max_iterations=400, seed=1)
    assert r.solved


def test_a_generated_srdf_makes_a_robot_without_one_plannable(scene, tmp_path, capsys):
    """Item 4: without an SRDF the mobile manipulator's torso and upper arm touch in every pose;
    ``oirrt3d srdf`` writes a matrix that disables them (with reasons), and it then plans; the
    scene's ``disable`` does the same by hand. Item 9: ``check`` names what touches."""
    assert main(["check", str(scene(mobile()))]) == 2
    assert "problem.start: in collision: torso touches upper_arm" in capsys.readouterr().err
    srdf = tmp_path / "mobile_torso.srdf"
    assert main(["srdf", str(ROBOTS / "mobile_torso.urdf"), "--samples", "1000", "--out", str(srdf)]) == 0
    err = capsys.readouterr().err
    assert "1 Default, 0 Always" in err and "under 0.30% of the joint space" in err
    text = srdf.read_text()
    assert '<disable_collisions link1="torso" link2="upper_arm" reason="Default"/>' in text
    assert '<disable_collisions link1="base_link" link2="torso" reason="Adjacent"/>' in text
    assert '<group_state name="default" group="all">' in text
    s = load_scene(scene(mobile(f'srdf = "{srdf}"'), "with.toml"))
    assert s.is_valid(s.start) and plan(s, max_iterations=600, seed=2).solved
    s = load_scene(scene(mobile('disable = [["torso", "upper_arm"]]'), "by_hand.toml"))
    assert s.is_valid(s.start) and "1 scene pairs" in s.robot.self_pairs_from
    with pytest.raises(SceneError, match="disable: link 'arm' is not in the URDF"):
        load_scene(scene(mobile('disable = [["torso", "arm"]]'), "bad.toml"))


def test_a_never_pair_stays_under_its_documented_rate_on_held_out_states():
    """A Never pair touches in under 3 / N of the joint space (95 % confidence): on 4000 held-out
    states of the Panda none of them touches more often than that."""
    from oirrt3d.collision.arm import ArmChecker
    from oirrt3d.collision.matrix import collision_matrix
    from oirrt3d.robots.arm import build_arm
    from oirrt3d.robots.model import load_urdf

    model = load_urdf(SCENES / "robots/panda_description/urdf/panda.urdf", {"example-robot-data": SCENES})
    samples = 2000
    matrix = collision_matrix(model, samples=samples, seed=0)
    never = {pair for pair, reason in matrix.reasons.items() if reason == "Never"}
    assert len(never) >= 10
    arm = build_arm(model)
    checker = ArmChecker(arm, [])
    rng = np.random.default_rng(12345)
    held_out = rng.uniform(arm.space.lower, arm.space.upper, (4000, arm.dimension))
    touches: dict[tuple[str, str], int] = {}
    for q in held_out:
        for a, b in checker.contacts(q):
            pair = tuple(sorted((a, str(b))))
            touches[pair] = touches.get(pair, 0) + 1
    assert all(touches.get(pair, 0) / len(held_out) <= 3 / samples for pair in never)
    # and a pair the matrix leaves to test does touch somewhere (the test can tell them apart)
    assert any(c > 0 for pair, c in touches.items() if pair not in matrix.reasons)


def test_heavy_meshes_are_counted_and_convex_hulls_plan_certified_paths(scene, tmp_path, capsys):
    """Item 5: ``check`` counts each link's triangles and warns on heavy ones; ``collision =
    "convex"`` plans on hulls, and its paths are free for the exact meshes."""
    urdf = heavy_arm(tmp_path / "heavy", subdivisions=5)
    exact_path = scene(heavy_scene(urdf), "exact.toml")
    assert main(["check", str(exact_path)]) == 0
    out = capsys.readouterr().out
    assert "triangles  upper 24576, fore 24576 (collision meshes)" in out
    assert "warning    upper, fore: over 10000 collision triangles each" in out
    convex = load_scene(scene(heavy_scene(urdf, "convex"), "convex.toml"))
    assert all(len(g.mesh.faces) < 100 for link in convex.robot.model.links.values() for g in link.geometries)
    exact = load_scene(exact_path)
    assert not convex.check_motion(convex.start, convex.goal) and not exact.check_motion(exact.start, exact.goal)
    r = plan(convex, max_iterations=300, seed=0)
    assert r.solved and len(r.path) > 2
    assert all(exact.check_motion(a, b) for a, b in zip(r.path[:-1], r.path[1:], strict=True))
    with pytest.raises(SceneError, match="collision"):
        load_scene(scene(heavy_scene(urdf, "hull"), "bad.toml"))


def test_simplified_meshes_carry_their_distance_bound_as_padding(scene, tmp_path):
    """Item 5: ``collision = "simplified"`` decimates each heavy mesh to 1000 triangles; no point
    of the mesh as given lies farther from it than its padding, and the paths it plans are free
    for the meshes as given."""
    import trimesh

    urdf = heavy_arm(tmp_path / "heavy", subdivisions=5)
    exact = load_scene(scene(heavy_scene(urdf), "exact.toml"))
    small = load_scene(scene(heavy_scene(urdf, "simplified"), "small.toml"))
    for given, part in zip(exact.robot.parts, small.robot.parts, strict=True):
        if given.geometry.kind != "mesh":
            continue
        assert len(part.geometry.mesh.faces) <= 1000 and part.geometry.padding > 0
        points = np.vstack([given.geometry.mesh.vertices, given.geometry.mesh.sample(20000, seed=0)])
        _, distance, _ = trimesh.proximity.closest_point(part.geometry.mesh, points)
        assert distance.max() <= part.geometry.padding
        assert part.radius >= given.radius
    # the padded clearance is a lower bound of the meshes' own
    assert small.is_valid(small.start) and small.clearance(small.start) <= exact.clearance(exact.start) + 1e-9
    r = plan(small, max_iterations=200, seed=0)
    assert r.solved and len(r.path) > 2
    assert all(
        exact.is_valid(exact.space.interpolate(a, b, s)) for a, b in zip(r.path[:-1], r.path[1:], strict=True)
        for s in np.linspace(0.0, 1.0, 201)
    )  # fmt: skip


def test_continuous_joints_wrap_and_are_written_unwrapped(scene, tmp_path):
    """Item 6: a start of 4.0 rad on a continuous joint is wrapped; the trajectory CSV writes the
    angle unwrapped (no jump of a turn between rows) while the states stay wrapped."""
    s = load_scene(scene(locked()))
    assert s.start[2] == pytest.approx(4.0 - 2 * np.pi)
    pend = scene(
        """
        name = "pendulum"
        [robot]
        shape = "urdf"
        urdf = "{robots}/double_pendulum.urdf"
        [problem]
        start = [3.0, 0.0]
        goal = [-3.0, 0.5]
        [limits]
        default_velocity = 2.0
        default_acceleration = 4.0
        """,
        "pendulum.toml",
    )
    csv = tmp_path / "t.csv"
    args = ["plan", str(pend), "--max-iterations", "200", "--seed", "1", "--trajectory", str(csv)]
    assert main(args) == 0
    header, rows = read_csv(csv)
    swing = rows[:, header.index("swing1")]
    assert np.all(np.abs(np.diff(swing)) < 0.5) and swing.max() > np.pi  # through +pi, not back round
    assert swing[0] == pytest.approx(3.0)


def test_start_and_goal_by_joint_name(scene):
    """Item 7: a table of joint = value, the rest from the SRDF's default state; a list of the
    wrong length names the expected order."""
    text = """
        name = "panda"
        [robot]
        shape = "urdf"
        urdf = "{scenes}/robots/panda_description/urdf/panda.urdf"
        srdf = "{scenes}/robots/panda_description/srdf/panda.srdf"
        packages = { example-robot-data = "{scenes}" }
        group = "arm"
        [problem]
        START
        goal = "default"
        """
    s = load_scene(scene(text.replace("START", "start = { panda_joint1 = 0.5, panda_joint4 = -2.0 }")))
    default = s.robot.model.semantics.group_states["default"]
    assert s.start[0] == 0.5 and s.start[3] == -2.0 and s.start[1] == pytest.approx(default["panda_joint2"])
    with pytest.raises(SceneError, match="expected 7 numbers in the order panda_joint1, panda_joint2, .*got 6 numbers"):
        load_scene(scene(text.replace("START", "start = [0, 0, 0, -2, 0, 2]"), "short.toml"))
    with pytest.raises(SceneError, match="joint 'panda_joint9' is not in the planning group"):
        load_scene(scene(text.replace("START", "start = { panda_joint9 = 0.5 }"), "unknown.toml"))
    with pytest.raises(SceneError, match=r"no value for j2 \(there is no SRDF default state\)"):
        load_scene(scene(locked(problem="start = { j1 = 0.5, j4 = 0.0 }\ngoal = [2.0, 0.8, -1.0]"), "l.toml"))


def test_timing_names_the_joints_without_limits(scene, tmp_path, capsys):
    """Item 8: no acceleration anywhere, a URDF velocity of 0 and one missing: the error names
    each joint and where to give the limit; a scene-wide default fills them in."""
    out = tmp_path / "t.csv"
    args = ["plan", str(scene(locked())), "--max-iterations", "200", "--seed", "1", "--trajectory", str(out)]
    assert main(args) == 2
    err = capsys.readouterr().err.strip().splitlines()[-1]
    assert "--max-velocity: needed for j2 (0), j4 (none); give [limits] default_velocity = N" in err
    assert main([*args, "--max-velocity", "1"]) == 2
    err = capsys.readouterr().err.strip().splitlines()[-1]
    assert "--max-acceleration: needed for every coordinate (locked gives no acceleration limits)" in err
    limited = scene(locked("", "start = [0.0, 0.0, 4.0]\ngoal = [2.0, 0.8, -1.0]\n[limits]\ndefault_velocity = 1.0\n"
                               "default_acceleration = 2.0"), "limited.toml")  # fmt: skip
    assert main(["plan", str(limited), "--max-iterations", "200", "--seed", "1", "--trajectory", str(out)]) == 0
    assert not list(tmp_path.glob("*.tmp*"))
    header, rows = read_csv(out)
    assert header[1:4] == ["j1", "j2", "j4"] and len(rows) > 2
