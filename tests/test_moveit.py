"""MoveIt planning scenes and requests in (oirrt3d.moveit): the .scene text format both ways, the
two YAML flavours of a PlanningScene, and a MotionPlanRequest's joint goal."""

from __future__ import annotations

import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest
import trimesh

from oirrt3d.moveit import MoveItFileError, read_planning_scene, read_request, read_scene_text, scene_text
from oirrt3d.obstacles import make_mesh, make_primitive
from oirrt3d.rotations import quaternion_matrix


def _obstacles():
    R = quaternion_matrix([0.0, 0.0, np.sin(0.3), np.cos(0.3)])
    cone = trimesh.creation.cone(radius=0.1, height=0.3)
    return [
        make_primitive("box", (0.4, 0.2, 0.1), R, np.array([1.0, 0.5, 0.2]), "shelf"),
        make_primitive("sphere", (0.15,), np.eye(3), np.array([0.0, -1.0, 0.5]), "ball"),
        make_primitive("cylinder", (0.05, 0.3), R, np.array([0.3, 0.0, 0.8]), "can"),
        make_mesh(cone, R, np.array([-0.5, 0.2, 0.1]), 1.0, True, "cone"),
    ]


def _same(a, b):
    assert (a.kind, a.label, a.size) == (b.kind, b.label, b.size)
    assert np.allclose(a.position, b.position) and np.allclose(a.rotation, b.rotation)
    assert np.allclose(a.mesh.vertices, b.mesh.vertices)


def test_scene_text_round_trips(tmp_path):
    """Written and read back: the same obstacles (kinds, sizes, poses, mesh vertices)."""
    path = tmp_path / "shelf.scene"
    path.write_text(scene_text("shelf", _obstacles()))
    scene = read_scene_text(path)
    assert scene.name == "shelf" and len(scene.obstacles) == 4
    for a, b in zip(_obstacles(), scene.obstacles, strict=True):
        _same(a, b)


def test_an_old_scene_text_has_no_object_poses(tmp_path):
    """The format before object poses: each shape's pose is its world pose."""
    path = tmp_path / "old.scene"
    path.write_text("old\n* can\n1\ncylinder\n0.05 0.3\n1 2 3\n0 0 0 1\n0 0 0 0\n.\n")
    (can,) = read_scene_text(path).obstacles
    assert can.kind == "cylinder" and can.size == (0.05, 0.3) and can.position.tolist() == [1, 2, 3]
    path.write_text("old\n\n* can\n1\ncylinder\n\n0.05\n1 2 3\n0 0 0 1\n0 0 0 0\n.\n")
    with pytest.raises(MoveItFileError, match=r"old.scene: line 7: object can: shape 0: cylinder size: expected 2"):
        read_scene_text(path)  # the line as the file numbers it, blank lines counted


HEAD = """
name: bench
robot_state:
  joint_state: {name: [j1, j2], position: [0.5, -0.25]}
world:
  collision_objects:
"""

ROS = (
    HEAD
    + """    - id: shelf
      header: {frame_id: world}
      pose:
        position: {x: 1.0, y: 0.0, z: 0.0}
        orientation: {x: 0.0, y: 0.0, z: 0.7071067811865476, w: 0.7071067811865476}
      primitives:
        - type: 1
          dimensions: [0.4, 0.2, 0.1]
        - type: 3
          dimensions: [0.3, 0.05]
      primitive_poses:
        - position: {x: 0.0, y: 0.0, z: 0.5}
          orientation: {x: 0.0, y: 0.0, z: 0.0, w: 1.0}
        - position: {x: 0.2, y: 0.0, z: 0.0}
          orientation: {x: 0.0, y: 0.0, z: 0.0, w: 1.0}
      operation: 0
"""
)

COMPACT = (
    HEAD
    + """    - id: shelf
      pose: {position: [1.0, 0.0, 0.0], orientation: [0.0, 0.0, 0.7071067811865476, 0.7071067811865476]}
      primitives:
        - {type: box, dimensions: [0.4, 0.2, 0.1]}
        - {type: cylinder, dimensions: [0.3, 0.05]}
      primitive_poses:
        - {position: [0.0, 0.0, 0.5], orientation: [0, 0, 0, 1]}
        - {position: [0.2, 0.0, 0.0], orientation: [0, 0, 0, 1]}
      operation: add
"""
)


def test_both_yaml_flavours_read_the_same_scene(tmp_path):
    """A ROS message dump and robowflex's compact form: the same obstacles, posed ``pose *
    primitive_pose``, a cylinder's [height, radius] turned into radius, length."""
    scenes = []
    for name, text in (("ros.yaml", ROS), ("compact.yaml", COMPACT)):
        (tmp_path / name).write_text(text)
        scenes.append(read_planning_scene(tmp_path / name))
    for a, b in zip(*(s.obstacles for s in scenes), strict=True):
        _same(a, b)
    box, can = scenes[0].obstacles
    assert box.kind == "box" and np.allclose(box.position, [1.0, 0.0, 0.5])
    assert can.kind == "cylinder" and can.size == (0.05, 0.3)
    assert np.allclose(can.position, [1.0, 0.2, 0.0])  # turned 90 degrees about z with the object
    assert scenes[0].joints == {"j1": 0.5, "j2": -0.25}


def test_operations_and_what_is_refused(tmp_path):
    """append adds to an object, remove drops it (no id: every one); planes, prisms and moves are
    refused in one line naming the object and field."""
    text = """
    world:
      collision_objects:
        - {id: a, primitives: [{type: sphere, dimensions: [0.1]}]}
        - {id: a, operation: append, primitives: [{type: sphere, dimensions: [0.2]}]}
        - {id: b, primitives: [{type: box, dimensions: [1, 1, 1]}]}
        - {id: b, operation: remove}
    """
    path = tmp_path / "ops.yaml"
    path.write_text(textwrap.dedent(text))
    assert [o.size for o in read_planning_scene(path).obstacles] == [(0.1,), (0.2,)]
    for bad, message in [
        ("{id: p, planes: [{coef: [0, 0, 1, 0]}]}", r"collision_objects\[0\] \(p\): planes"),
        ("{id: q, primitives: [{type: 5, dimensions: [1]}]}", r"\(q\): primitives\[0\].type: expected box"),
        ("{id: r, primitives: [{type: box, dimensions: [1, 1]}]}", r"\(r\): primitives\[0\].dimensions: a box needs 3"),
        ("{id: s, operation: move}", r"\(s\): operation: 'move' is not supported"),
    ]:
        path.write_text(f"world:\n  collision_objects:\n    - {bad}\n")
        with pytest.raises(MoveItFileError, match=message):
            read_planning_scene(path)
    path.write_text("world: [")
    with pytest.raises(MoveItFileError, match="not YAML"):
        read_planning_scene(path)


def test_a_request_gives_its_joint_goal_in_the_robots_order(tmp_path):
    """The first goal's joint constraints, and the start state, in the order of the robot's joints
    whatever order the request lists them in; a missing joint is named."""
    path = tmp_path / "request.yaml"
    path.write_text(
        textwrap.dedent(
            """
            group_name: arm
            start_state:
              joint_state: {name: [j2, j1, j3], position: [0.2, 0.1, 0.3]}
            goal_constraints:
              - joint_constraints:
                  - {joint_name: j3, position: -1.0, tolerance_above: 0.001, tolerance_below: 0.001, weight: 1}
                  - {joint_name: j1, position: 1.5}
                  - {joint_name: j2, position: 0.25}
            """
        )
    )
    request = read_request(path)
    assert request.group == "arm"
    assert request.goal_vector(["j1", "j2", "j3"]).tolist() == [1.5, 0.25, -1.0]
    assert request.start_vector(["j1", "j2", "j3"]).tolist() == [0.1, 0.2, 0.3]
    with pytest.raises(ValueError, match="goal: no value for joint 'j4'"):
        request.goal_vector(["j1", "j4"])
    path.write_text("goal_constraints:\n  - position_constraints: [{link_name: hand}]\n")
    with pytest.raises(MoveItFileError, match=r"goal_constraints\[0\].position_constraints: only joint goals"):
        read_request(path)


def panda_robot(folder: Path) -> Path:
    """A scene file that gives the shipped Panda, no obstacles, its ready pose at both ends."""
    scenes = Path(__file__).parent.parent / "scenes"
    robot = folder / "panda.toml"
    robot.write_text(
        textwrap.dedent(
            f"""
            name = "panda"
            [robot]
            shape = "urdf"
            urdf = "{scenes}/robots/panda_description/urdf/panda.urdf"
            srdf = "{scenes}/robots/panda_description/srdf/panda.srdf"
            packages = {{ example-robot-data = "{scenes}" }}
            group = "arm"
            [problem]
            start = "default"
            goal = "default"
            """
        )
    )
    return robot


def test_plan_on_a_robot_scene_with_a_moveit_world_and_request(tmp_path, capsys):
    """``oirrt3d plan ROBOT.toml --moveit-scene S.yaml --request R.yaml``: the TOML gives the
    robot, the YAML the world and the ends (joints in any order); an end the world blocks is
    refused naming the file and what touches."""
    from oirrt3d.cli import main

    robot = panda_robot(tmp_path)
    world = tmp_path / "world.yaml"
    world.write_text(
        "world:\n  collision_objects:\n"
        "    - {id: wall, primitives: [{type: box, dimensions: [0.05, 1.0, 1.0]}],"
        " primitive_poses: [{position: [0.6, 0.0, 0.5], orientation: [0, 0, 0, 1]}]}\n"
    )
    joints = ["panda_joint7", "panda_joint1", "panda_joint2", "panda_joint3", "panda_joint4", "panda_joint5",
              "panda_joint6"]  # fmt: skip
    goal = [0.8, 1.4, 0.4, 0.0, -1.8, 0.0, 2.2]  # in that order: joint7 first
    request = tmp_path / "request.yaml"
    request.write_text(
        "group_name: arm\ngoal_constraints:\n  - joint_constraints:\n"
        + "".join(f"      - {{joint_name: {j}, position: {v}}}\n" for j, v in zip(joints, goal, strict=True))
    )
    assert main(["check", str(robot), "--moveit-scene", str(world), "--request", str(request)]) == 0
    out = capsys.readouterr().out
    assert "obstacles  1 box" in out and "goal       [1.4, 0.4, 0, -1.8, 0, 2.2, 0.8] valid" in out
    args = ["plan", str(robot), "--moveit-scene", str(world), "--request", str(request), "--max-iterations", "300"]
    assert main([*args, "--seed", "0"]) == 0
    assert "cost" in capsys.readouterr().out
    from oirrt3d import load_scene

    panda = load_scene(robot)
    hand = panda.robot.link_poses(panda.goal)["panda_hand"][:3, 3].tolist()
    world.write_text(
        "world:\n  collision_objects:\n"
        f"    - {{id: block, primitives: [{{type: sphere, dimensions: [0.05]}}], pose: {{position: {hand}}}}}\n"
    )
    assert main(["plan", str(robot), "--moveit-scene", str(world), "--max-iterations", "50"]) == 2
    err = capsys.readouterr().err  # the TOML's start is its goal: the start is named first
    assert f"{world}: start: in collision: " in err and "panda_hand touches block" in err


READY = [0.0, -0.785, 0.0, -2.356, 0.0, 1.571, 0.785]
ARM = [f"panda_joint{i}" for i in range(1, 8)]


def wall_problems(folder: Path, count: int) -> None:
    """``count`` problems as MotionBenchMaker writes them (robowflex's YAML): a wall in front of
    the Panda, a little further away in each, from its ready pose to a reach behind it."""
    folder.mkdir(parents=True)
    for k in range(1, count + 1):
        (folder / f"scene{k:04d}.yaml").write_text(
            "robot_state:\n  joint_state:\n    name: [panda_joint1]\n    position: [0]\n"
            "world:\n  collision_objects:\n"
            f"    - id: wall\n      primitive_poses:\n        - position: [{0.55 + 0.05 * k}, 0, 0.5]\n"
            "          orientation: [0, 0, 0, 1]\n      primitives:\n"
            "        - type: box\n          dimensions: [0.05, 1.0, 1.0]\n"
        )
        goal = [1.4, 0.4, 0.0, -1.8, 0.0, 2.2, round(0.8 - 0.1 * k, 6)]
        (folder / f"request{k:04d}.yaml").write_text(
            "group_name: panda_arm\nstart_state:\n  joint_state:\n"
            f"    name: [{', '.join(reversed(ARM))}]\n    position: {list(reversed(READY))}\n"
            "goal_constraints:\n  - joint_constraints:\n"
            + "".join(f"      - joint_name: {j}\n        position: {v}\n" for j, v in zip(ARM, goal, strict=True))
        )


def test_a_benchmark_runs_a_folder_of_moveit_problems(tmp_path):
    """``[[moveit]]`` in a benchmark file: each scene/request pair of a folder is one problem,
    labelled by number, loaded with the robot's scene file on every worker; ours and OMPL's
    paths are stored and valid in that problem's world."""
    from oirrt3d.benchmark.config import load_config
    from oirrt3d.benchmark.database import load_run, open_database
    from oirrt3d.benchmark.runner import run_benchmark
    from oirrt3d.loader import load_scene, moveit_parts
    from oirrt3d.problem import verify_path

    panda_robot(tmp_path)
    wall_problems(tmp_path / "problems" / "wall_panda", 3)
    path = tmp_path / "bench.toml"
    path.write_text(
        "time_limit = 0.5\nruns = 1\n[[moveit]]\nrobot = 'panda.toml'\nproblems = 'problems/wall_panda'\n"
        "label = 'wall'\nfirst = 2\n[[planners]]\nplanner = 'default'\n[[planners]]\nplanner = 'ompl:RRTConnect'\n"
    )
    config = load_config(path)
    assert config.labels == ("wall/0001", "wall/0002")
    scene = load_scene(config.scenes[1])
    assert moveit_parts(config.scenes[1])[2] == tmp_path / "problems" / "wall_panda" / "request0002.yaml"
    assert scene.start.tolist() == READY and scene.goal.tolist() == [1.4, 0.4, 0.0, -1.8, 0.0, 2.2, 0.6]
    (wall,) = scene.obstacles
    assert wall.position.tolist() == [0.65, 0.0, 0.5]
    db = tmp_path / "results.db"
    assert run_benchmark(config, str(db), workers=1, quiet=True) == {"runs": 4, "done": 4, "failed": 0}
    conn = open_database(db)
    names = [r[0] for r in conn.execute("SELECT name FROM experiments ORDER BY id")]
    assert names == ["bench: wall/0001", "bench: wall/0002"]
    solved = 0
    for (run_id,) in conn.execute("SELECT id FROM runs WHERE solved = 1"):
        run = load_run(conn, run_id)
        assert verify_path(load_scene(run["scene"]).problem, run["path"])
        solved += 1
    conn.close()
    assert solved >= 1


@pytest.mark.parametrize(
    "extra, message",
    [
        ("label = 'w'\nlabel2 = 1\n", r"moveit\[0\]\.label2: unknown key"),
        ("first = 0\n", r"moveit\[0\]\.first: expected a positive integer"),
        (
            "[[moveit]]\nrobot = 'panda.toml'\nproblems = 'problems/wall_panda'\n",
            r"moveit\[1\]\.label: expected a label",
        ),
    ],
)
def test_bad_moveit_folders_in_a_benchmark_file(tmp_path, extra, message):
    """Each mistake in a ``[[moveit]]`` table is one line naming the file and the field."""
    from oirrt3d.benchmark.config import ConfigError, load_config

    panda_robot(tmp_path)
    wall_problems(tmp_path / "problems" / "wall_panda", 2)
    path = tmp_path / "bench.toml"
    head = "time_limit = 1\nruns = 1\n[[planners]]\nplanner = 'default'\n"
    path.write_text(head + "[[moveit]]\nrobot = 'panda.toml'\nproblems = 'problems/wall_panda'\n" + extra)
    with pytest.raises(ConfigError, match=message) as info:
        load_config(path)
    assert str(path) in str(info.value)


def test_a_scene_without_its_request_is_named(tmp_path):
    """A folder whose scene has no request beside it (or the other way) is refused naming the file;
    so is a problem file that has gone by the time it is loaded."""
    from oirrt3d.benchmark.config import ConfigError, load_config
    from oirrt3d.loader import load_scene
    from oirrt3d.scene import SceneError

    panda_robot(tmp_path)
    folder = tmp_path / "problems" / "wall_panda"
    wall_problems(folder, 2)
    path = tmp_path / "bench.toml"
    path.write_text(
        "time_limit = 1\nruns = 1\n[[planners]]\nplanner = 'default'\n"
        "[[moveit]]\nrobot = 'panda.toml'\nproblems = 'problems/wall_panda'\n"
    )
    config = load_config(path)
    assert config.labels == ("wall_panda/0001", "wall_panda/0002")
    (folder / "request0002.yaml").unlink()
    with pytest.raises(SceneError, match=r"request0002.yaml: no such file \(in the MoveIt problem"):
        load_scene(config.scenes[1])
    with pytest.raises(ConfigError, match=r"moveit\[0\]\.problems: .*scene0002.yaml: no request0002 beside it"):
        load_config(path)


def test_motionbenchmaker_problems_load_and_the_invalid_are_named(tmp_path, monkeypatch):
    """benchmarks/mbm.py: MotionBenchMaker's Panda (its limits, fingers 6.5 cm apart) loads; its
    folders of problems become one benchmark of the problems valid under our meshes, and a
    problem whose goal lies in the world is named, with what touches, and left out."""
    import importlib.util

    from oirrt3d.benchmark.config import load_config
    from oirrt3d.loader import load_scene

    bench = Path(__file__).parent.parent / "benchmarks"
    spec = importlib.util.spec_from_file_location("mbm", bench / "mbm.py")
    mbm = importlib.util.module_from_spec(spec)
    monkeypatch.setitem(sys.modules, "mbm", mbm)  # its dataclasses look their module up
    spec.loader.exec_module(mbm)
    panda = load_scene(bench / "mbm" / "panda.toml")
    assert panda.space.upper.tolist()[3] == 0.0873 and panda.space.lower.tolist()[5] == -0.0873
    links = panda.robot.link_poses(panda.start)
    fingers = links["panda_leftfinger"][:3, 3] - links["panda_rightfinger"][:3, 3]
    assert np.linalg.norm(fingers) == pytest.approx(0.13)
    for scenario in mbm.SCENARIOS:
        wall_problems(tmp_path / f"{scenario}_panda", 2)
    goal = tmp_path / "cage_panda" / "request0002.yaml"
    text = goal.read_text()
    for was, now in (("1.4", "0.0"), ("0.4", "0.8"), ("-1.8", "-0.3"), ("2.2", "1.5")):  # reach into the wall
        text = text.replace(f"position: {was}\n", f"position: {now}\n")
    goal.write_text(text)
    refs, invalid = mbm.valid_references(tmp_path, 2, "panda")
    assert len(refs) == 13 and all(not v for k, v in invalid.items() if k != "cage")
    (why,) = invalid["cage"]
    assert why.startswith("0002: goal in collision: ") and "touches wall" in why  # the MoveIt object's id
    config = load_config(mbm.write_config(refs, 3.0, tmp_path / "mbm.toml"))
    assert config.labels[:2] == ("table_pick_panda/scene0001", "table_pick_panda/scene0002")
    assert [p.name for p in config.planners] == [name for name, _ in mbm.PLANNERS]


def test_motionbenchmaker_fetches_a_robots_collision_files_and_problems(tmp_path, monkeypatch):
    """benchmarks/mbm.py --robot R --resources DIR: the robot's files come from VAMP's folder
    into the cache (its URDF, SRDF and the meshes its collisions name, not its visuals or what a
    comment holds), the problems archive is extracted beside them, and nothing is fetched twice."""
    import importlib.util
    import tarfile

    bench = Path(__file__).parent.parent / "benchmarks"
    spec = importlib.util.spec_from_file_location("mbm", bench / "mbm.py")
    mbm = importlib.util.module_from_spec(spec)
    monkeypatch.setitem(sys.modules, "mbm", mbm)  # its dataclasses look their module up
    spec.loader.exec_module(mbm)
    monkeypatch.setattr(mbm, "HERE", tmp_path / "here")
    vamp = tmp_path / "resources" / "toy"
    (vamp / "meshes" / "arm").mkdir(parents=True)
    for name in ("base.stl", "arm/link.STL", "link.dae", "old.stl"):
        (vamp / "meshes" / name).write_text(name)
    (vamp / "toy.srdf").write_text("<robot name='toy'/>")
    (vamp / "toy.urdf").write_text(
        "<robot name='toy'><link name='a'><visual><geometry><mesh filename='package://meshes/link.dae'/>"
        '</geometry></visual><collision><geometry><mesh filename="package://meshes/base.stl"/></geometry>'
        '</collision><!-- <collision><geometry><mesh filename="package://meshes/old.stl"/></geometry>'
        '</collision> --></link><link name="b"><collision><geometry><mesh scale="1 1 1" '
        'filename="meshes/arm/link.STL"/></geometry></collision></link></robot>'
    )
    wall_problems(tmp_path / "made" / "problems" / "box_toy", 1)
    with tarfile.open(vamp / "problems.tar.bz2", "w:bz2") as tar:
        tar.add(tmp_path / "made" / "problems", arcname="problems")
    robot = mbm.MbmRobot("toy", ("toy.urdf", "toy.srdf"), "none")
    mbm.robot_files(robot, tmp_path / "resources")
    got = sorted(str(p.relative_to(robot.cache)) for p in robot.cache.rglob("*") if p.is_file())
    assert got == ["meshes/arm/link.STL", "meshes/base.stl", "toy.srdf", "toy.urdf"]
    folder = mbm.problems(robot, None, tmp_path / "resources")
    assert folder == robot.cache / "problems" and (folder / "box_toy" / "request0001.yaml").is_file()
    (vamp / "toy.urdf").unlink()
    mbm.robot_files(robot, tmp_path / "resources")  # already in the cache: not asked for again
    assert robot.scene == tmp_path / "here" / "toy.toml"
    assert set(mbm.ROBOTS) == {"panda", "ur5", "fetch"}
    assert all((bench / "mbm" / f"{name}.toml").is_file() for name in mbm.ROBOTS)


def test_a_request_outside_the_limits_names_the_joint(tmp_path):
    """A request whose goal puts a joint past its limit is refused in one line naming the file,
    the end, the joint, its value and its limits."""
    from oirrt3d.loader import load_scene, moveit_reference
    from oirrt3d.scene import SceneError

    robot = panda_robot(tmp_path)
    wall_problems(tmp_path / "p", 1)
    request = tmp_path / "p" / "request0001.yaml"
    request.write_text(request.read_text().replace("position: 1.4\n", "position: 3.2\n"))
    with pytest.raises(SceneError) as caught:
        load_scene(moveit_reference(robot, tmp_path / "p" / "scene0001.yaml", request))
    message = str(caught.value)
    assert "\n" not in message and message.startswith(f"{request}: goal is outside the bounds: ")
    assert message.endswith("panda_joint1 = 3.2 not in [-2.8973, 2.8973]"), message


def test_problems_of_one_robot_share_its_loading_until_its_files_change(tmp_path):
    """A folder of MoveIt problems reads the robot's scene file once per process: the problems
    share its robot (each its own world and checker, with the checker options given), and a
    change to any file the robot was read from loads it again."""
    from oirrt3d.loader import load_scene, moveit_reference

    robot = panda_robot(tmp_path)
    wall_problems(tmp_path / "p", 2)
    one, two = (moveit_reference(robot, tmp_path / "p" / f"scene000{k}.yaml", tmp_path / "p" / f"request000{k}.yaml")
                for k in (1, 2))  # fmt: skip
    a, b = load_scene(one), load_scene(two)
    assert a.robot is b.robot and a.checker is not b.checker
    assert a.obstacles[0].position[0] != b.obstacles[0].position[0]
    assert (
        a.checker.broad_phase == "spheres" and load_scene(one, broad_phase="bounding").checker.broad_phase == "bounding"
    )
    assert load_scene(one, broad_phase="bounding").robot is not a.robot  # other options, its own robot
    text = robot.read_text()
    robot.write_text(text + "\n# touched\n")
    assert load_scene(one).robot is not a.robot
