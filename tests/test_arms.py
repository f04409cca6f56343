"""URDF robots: loading, kinematics, certified checks, scene files, planners, bad input."""

from __future__ import annotations

import functools
import subprocess
import sys
import textwrap

import numpy as np
import pytest
from oracles import SCENES

from oirrt3d import load_scene, plan
from oirrt3d.collision.arm import ArmChecker
from oirrt3d.obstacles import make_primitive
from oirrt3d.planners import make_planner, planner_names
from oirrt3d.robots.arm import build_arm
from oirrt3d.robots.model import RobotFileError, load_urdf
from oirrt3d.scene import SceneError
from oirrt3d.space import CompoundSpace

yourdfpy = pytest.importorskip("yourdfpy")

ROBOTS = SCENES / "robots"
PACKAGES = {"example-robot-data": SCENES}

# A small arm of primitives: a continuous base turn (SO(2)), two bounded joints, a held
# prismatic finger and a mimic finger, several shapes on one link.
TOY = """<?xml version="1.0"?>
<robot name="toy">
  <link name="base"><collision><geometry><box size="0.3 0.3 0.1"/></geometry></collision></link>
  <link name="l1"><collision><origin xyz="0 0 0.25"/>
    <geometry><cylinder radius="0.05" length="0.5"/></geometry></collision></link>
  <link name="l2"><collision><origin xyz="0.2 0 0"/><geometry><box size="0.4 0.06 0.06"/></geometry></collision></link>
  <link name="l3">
    <collision><origin xyz="0.15 0 0"/><geometry><box size="0.3 0.05 0.05"/></geometry></collision>
    <collision><origin xyz="0.3 0 0"/><geometry><sphere radius="0.04"/></geometry></collision>
  </link>
  <link name="f1"><collision><origin xyz="0.03 0 0"/>
    <geometry><box size="0.06 0.01 0.02"/></geometry></collision></link>
  <link name="f2"><collision><origin xyz="0.03 0 0"/>
    <geometry><box size="0.06 0.01 0.02"/></geometry></collision></link>
  <link name="tip"/>
  <joint name="j1" type="continuous"><parent link="base"/><child link="l1"/><origin xyz="0 0 0.05"/>
    <axis xyz="0 0 1"/></joint>
  <joint name="j2" type="revolute"><parent link="l1"/><child link="l2"/><origin xyz="0 0 0.5"/><axis xyz="0 1 0"/>
    <limit lower="-1.5" upper="1.5" velocity="2"/></joint>
  <joint name="j3" type="revolute"><parent link="l2"/><child link="l3"/><origin xyz="0.4 0 0"/><axis xyz="0 1 0"/>
    <limit lower="-2.0" upper="2.0" velocity="2"/></joint>
  <joint name="g1" type="prismatic"><parent link="l3"/><child link="f1"/><origin xyz="0.34 0.02 0"/><axis xyz="0 1 0"/>
    <limit lower="0" upper="0.03" velocity="0.1"/></joint>
  <joint name="g2" type="prismatic"><parent link="l3"/><child link="f2"/><origin xyz="0.34 -0.02 0"/>
    <axis xyz="0 -1 0"/>
    <limit lower="0" upper="0.03" velocity="0.1"/><mimic joint="g1" multiplier="1" offset="0"/></joint>
  <joint name="t" type="fixed"><parent link="l3"/><child link="tip"/><origin xyz="0.4 0 0"/></joint>
</robot>
"""

TOY_SCENE = """
name = "toy"
[robot]
shape = "urdf"
urdf = "toy.urdf"
group = ["j1", "j2", "j3"]
fixed = {{ g1 = 0.02 }}
base = {{ position = [0.0, 0.0, 0.1], rpy = [0.0, 0.0, 0.3] }}
[problem]
start = {start}
goal = {goal}
[[obstacles]]
box = [0.1, 0.1, 1.2]
position = [-0.55, 0.0, 0.6]
"""


@pytest.fixture
def toy(tmp_path):
    (tmp_path / "toy.urdf").write_text(TOY)

    def make(start="[2.0, 0.3, 0.5]", goal="[-2.6, 0.3, 0.5]", name="scene.toml"):
        path = tmp_path / name
        path.write_text(textwrap.dedent(TOY_SCENE.format(start=start, goal=goal)))
        return path

    return make


def panda():
    return load_urdf(
        ROBOTS / "panda_description/urdf/panda.urdf", PACKAGES, ROBOTS / "panda_description/srdf/panda.srdf"
    )


@functools.cache
def _yourdfpy(urdf_file):
    return yourdfpy.URDF.load(str(urdf_file), build_scene_graph=True, load_meshes=False, load_collision_meshes=False)


def reference_poses(urdf_file, arm, q, base=None):
    """Link poses by yourdfpy's own forward kinematics (a second implementation)."""
    base = np.eye(4) if base is None else base
    u = _yourdfpy(urdf_file)
    cfg = {n: v for n, v in zip(arm.joint_names, q, strict=True)}
    for j in arm.model.joints:
        if j.name not in cfg and j.mimic is None and j.kind != "fixed":
            cfg[j.name] = arm.kinematics._steps[[s.name for s in arm.kinematics._steps].index(j.name)].offset
    u.update_cfg(cfg)
    return {name: base @ u.get_transform(name, u.base_link) for name in arm.link_names}


def test_the_shipped_arms_load_as_users_have_them():
    m = panda()
    assert m.root == "panda_link0" and len(m.joints) == 12
    assert m.joint("panda_finger_joint2").mimic == ("panda_finger_joint1", 1.0, 0.0)
    assert m.semantics.groups["arm"] == tuple(f"panda_joint{i}" for i in range(1, 8))
    assert m.semantics.group_states["default"]["panda_joint4"] == pytest.approx(-2.35619)
    arm = build_arm(m, "arm")
    assert arm.joint_names == m.semantics.groups["arm"] and arm.self_pairs_from == "adjacent links, 35 SRDF pairs"
    assert len(arm.parts) == 17 and all(p.geometry.mesh.is_watertight for p in arm.parts)
    ur5 = load_urdf(ROBOTS / "ur_description/urdf/ur5_robot.urdf", PACKAGES)  # Gazebo tags are ignored
    arm5 = build_arm(ur5)
    assert arm5.joint_names[0] == "shoulder_pan_joint" and arm5.dimension == 6
    assert arm5.self_pairs_from == "adjacent links"


def test_forward_kinematics_matches_yourdfpy_and_batches_match_single_states(toy):
    rng = np.random.default_rng(0)
    arm = build_arm(panda(), "arm")
    qs = arm.space.sample_uniform(rng, 25)
    batch = arm.link_pose_array(qs)
    urdf = ROBOTS / "panda_description/urdf/panda.urdf"
    for q, T in zip(qs[:8], batch[:8], strict=True):
        ref = reference_poses(urdf, arm, q)
        for i, name in enumerate(arm.link_names):
            assert np.allclose(T[i], ref[name], atol=1e-12), name
    assert all(np.array_equal(arm.link_pose_array(q), T) for q, T in zip(qs, batch, strict=True))
    # a placed base, a continuous joint and a held finger with its mimic
    scene = load_scene(toy())
    toy_arm = scene.robot
    assert isinstance(toy_arm.space, CompoundSpace) and toy_arm.space.components[0].dimension == 1
    base = np.eye(4)
    base[:3, 3] = [0.0, 0.0, 0.1]
    c, s = np.cos(0.3), np.sin(0.3)
    base[:2, :2] = [[c, -s], [s, c]]
    for q in toy_arm.space.sample_uniform(rng, 5):
        ref = reference_poses(toy().parent / "toy.urdf", toy_arm, q, base)
        got = toy_arm.link_poses(q)
        assert all(np.allclose(got[n], ref[n], atol=1e-12) for n in toy_arm.link_names)
    poses = toy_arm.link_poses(scene.start)
    assert np.allclose(poses["f1"][:3, 3] - poses["f2"][:3, 3], poses["l3"][:3, 1] * (0.04 + 2 * 0.02))


def test_motion_bounds_hold_along_sampled_segments():
    rng = np.random.default_rng(1)
    arm = build_arm(panda(), "arm")
    for _ in range(20):
        a, b = arm.space.sample_uniform(rng, 2)
        b = a + 0.3 * (b - a)
        bound, pair_bound = arm.motion_bound(a, b)
        path = np.array([arm.space.interpolate(a, b, t) for t in np.linspace(0, 1, 41)])
        poses = arm.link_pose_array(path)
        world = []
        for i, part in enumerate(arm.parts):
            shape = poses[:, part.link] @ part.geometry.origin
            v = part.geometry.mesh.vertices
            world.append(np.einsum("mij,vj->mvi", shape[:, :3, :3], v) + shape[:, None, :3, 3])
            assert np.linalg.norm(world[i] - world[i][0], axis=2).max() <= bound[i] + 1e-9, part
        for k, (i, j) in enumerate(arm.self_pairs.tolist()):
            # every distance between a point of i and a point of j changes by at most the pair's bound
            d = np.linalg.norm(world[i][:, ::7, None, :] - world[j][:, None, ::7, :], axis=3)
            assert np.abs(d - d[0]).max() <= pair_bound[k] + 1e-9, (i, j)


@pytest.mark.slow
def test_certified_segments_hold_under_fine_sampling_and_block_where_they_should():
    scene = load_scene("panda_shelf")
    checker, rng = scene.checker, np.random.default_rng(2)
    qs = scene.space.sample_uniform(rng, 300)
    free = qs[[checker.is_valid(q) for q in qs]]
    verdicts = []
    for i in range(24):
        a, b = free[i], free[i] + 0.25 * (free[i + 60] - free[i])
        if not checker.is_valid(b):
            continue
        ok = checker.check_motion(a, b)
        verdicts.append(ok)
        if ok:
            assert all(checker.is_valid(scene.space.interpolate(a, b, t)) for t in np.linspace(0, 1, 300))
    assert any(verdicts) and not all(verdicts), verdicts
    assert checker.stats.backend_distances > 0
    discrete = load_scene("panda_shelf", motion="discrete").checker
    assert discrete.check_motion(scene.start, scene.start) and not discrete.specs.certified_motions


@pytest.mark.parametrize("name", ["ur5_cell", "mobile_room"])
def test_the_pose_bound_holds_and_certifies_what_the_reference_does(name):
    """The bound from a pose reached along a segment (a planar base's yaw included) against the
    parts' vertices sampled finely; then the advancement with it against the joint sums alone,
    on short segments from free states as a planner makes them: the same verdicts, in fewer
    distance queries."""
    scene = load_scene(name)
    arm, rng = scene.robot, np.random.default_rng(3)
    for h in (0.01, 0.1, 1.0):
        for _ in range(6):
            a, b = arm.space.sample_uniform(rng, 2)
            s = float(rng.uniform(0.0, 1.0 - h)) if h < 1.0 else 0.0
            T = arm.link_pose_array(np.array([arm.space.interpolate(a, b, t) for t in np.linspace(s, s + h, 41)]))
            shapes = np.matmul(T[:, arm.part_links], arm.part_origins)
            A, B = arm.pose_bound(np.abs(arm.space.log(a, b))).at(T[0], shapes[0, :, :3, 3])
            for i, part in enumerate(arm.parts):
                V = part.geometry.mesh.vertices
                world = np.einsum("mij,vj->mvi", shapes[:, i, :3, :3], V) + shapes[:, i, None, :3, 3]
                assert np.linalg.norm(world - world[0], axis=2).max() <= A[i] * h + B[i] * h * h / 2 + 1e-9, (h, i)
    pose = scene.checker
    sums = ArmChecker(arm, pose.obstacles, advancement="joint-sums")
    assert pose.advancement == "pose" and pose.clone().advancement == "pose"
    qs = arm.space.sample_uniform(rng, 400)
    free = qs[[pose.is_valid(q) for q in qs]]
    assert len(free) >= 60
    verdicts = []
    for i in range(30):
        a, b = free[i], arm.space.interpolate(free[i], free[i + 30], 0.2)
        verdicts.append(pose.check_motion(a, b))
        assert sums.check_motion(a, b) == verdicts[-1], i
    assert any(verdicts) and not all(verdicts), verdicts
    assert pose.stats.backend_distances < sums.stats.backend_distances
    with pytest.raises(ValueError, match="advancement: expected one of"):
        ArmChecker(arm, pose.obstacles, advancement="capsules")


def test_self_collision_is_named_and_srdf_pairs_are_skipped(toy, tmp_path):
    arm = build_arm(panda(), "arm")
    checker = ArmChecker(arm, [])
    q = np.array([-0.29, 1.04, -1.56, -2.92, -0.55, 0.73, -2.37])  # folded: the hand onto the shoulder
    assert not checker.is_valid(q)
    assert "panda_link1 touches panda_hand" in checker.explain(q), checker.explain(q)
    pairs = {
        frozenset((arm.link_names[arm.parts[i].link], arm.link_names[arm.parts[j].link])) for i, j in arm.self_pairs
    }
    assert frozenset(("panda_link0", "panda_link1")) not in pairs  # SRDF: adjacent
    assert frozenset(("panda_link0", "panda_hand")) in pairs
    # without an SRDF: every pair not joined by one joint, and `check` says so
    path = toy()
    r = subprocess.run([sys.executable, "-m", "oirrt3d", "check", str(path)], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    for word in ("coordinate j1", "coordinate j3", "left out: adjacent links", "links      base, l1", "start", "valid"):
        assert word in r.stdout, (word, r.stdout)


def test_start_and_goal_problems_are_named(toy):
    with pytest.raises(SceneError, match=r"problem.start: .* is in collision: l3 touches obstacles\[0\]"):
        load_scene(toy(start="[2.84, 0.3, 0.5]"))  # turned onto the post
    with pytest.raises(SceneError, match=r"problem.goal: .*outside the joint limits: j2 = 2 not in \[-1.5, 1.5\]"):
        load_scene(toy(goal="[0.0, 2.0, 0.0]"))
    with pytest.raises(SceneError, match="problem.goal: expected 3 numbers in the order j1, j2, j3"):
        load_scene(toy(goal="[0.0, 0.0]"))
    with pytest.raises(SceneError, match="'home' is not an SRDF group_state"):
        load_scene(toy(goal='"home"'))
    # folded back onto itself: the pair is named
    with pytest.raises(SceneError, match=r"problem.start: .* in collision: .*l3 touches l1|l1 touches l3"):
        load_scene(toy(start="[2.5, 1.5, -2.0]"))


@pytest.mark.parametrize(
    ("edit", "message"),
    [
        (lambda u: u.replace("</robot>", ""), "malformed XML|not a URDF file"),
        (lambda u: '<?xml version="1.0"?><robot name="x"></robot>', "has no links"),
        (lambda u: u.replace('<parent link="base"/><child link="l1"/>', '<parent link="tip"/><child link="l1"/>'),
         "cycle|not one tree"),
        (lambda u: u.replace('<geometry><sphere radius="0.04"/></geometry>',
                             '<geometry><mesh filename="package://nowhere/m.stl"/></geometry>'),
         "cannot find package://nowhere/m.stl"),
        (lambda u: u.replace('<geometry><sphere radius="0.04"/></geometry>',
                             '<geometry><mesh filename="missing.stl"/></geometry>'),
         "collision mesh missing.stl does not exist"),
    ],
)  # fmt: skip
def test_bad_robot_files_are_refused_with_one_line(toy, edit, message):
    path = toy()
    urdf = path.parent / "toy.urdf"
    urdf.write_text(edit(TOY))
    with pytest.raises(SceneError, match=message):
        load_scene(path)
    r = subprocess.run([sys.executable, "-m", "oirrt3d", "check", str(path)], capture_output=True, text=True)
    assert r.returncode == 2 and r.stderr.count("\n") == 1 and "Traceback" not in r.stderr, r.stderr


@pytest.mark.parametrize(
    ("old", "new", "message"),
    [
        ('group = ["j1", "j2", "j3"]', 'group = ["j1", "jx"]', "joint 'jx' is not in the URDF"),
        ('group = ["j1", "j2", "j3"]', 'group = "arm"', "group 'arm' is not an SRDF group"),
        ('group = ["j1", "j2", "j3"]', 'group = ["j1", "t"]', "joint 't' is fixed"),
        ("fixed = { g1 = 0.02 }", "fixed = { gx = 0.02 }", "fixed: joint 'gx' is not in the URDF"),
        ("fixed = { g1 = 0.02 }", "fixed = { g1 = 0.5 }", "outside its limits"),
        ("fixed = { g1 = 0.02 }", "fixed = { j2 = 0.1 }", "is in the planning group"),
        ('urdf = "toy.urdf"', 'urdf = "none.urdf"', "no such URDF file"),
        ('urdf = "toy.urdf"', 'urdf = "toy.urdf"\nsrdf = "none.srdf"', "no such SRDF file"),
        ('urdf = "toy.urdf"', 'urdf = "toy.urdf"\ndofs = "xyz"', "unknown key"),
    ],
)
def test_bad_groups_and_fields_are_refused(toy, old, new, message):
    path = toy()
    path.write_text(path.read_text().replace(old, new))
    with pytest.raises(SceneError, match=message):
        load_scene(path)


def test_srdf_groups_states_and_chains(tmp_path):
    (tmp_path / "toy.urdf").write_text(TOY)
    srdf = tmp_path / "toy.srdf"
    srdf.write_text(
        '<robot name="toy"><group name="arm"><chain base_link="base" tip_link="l3"/></group>'
        '<group name="all"><group name="arm"/><joint name="g1"/></group>'
        '<group_state name="up" group="arm"><joint name="j1" value="0"/><joint name="j2" value="0"/>'
        '<joint name="j3" value="0"/></group_state>'
        '<disable_collisions link1="l1" link2="l3" reason="Never"/></robot>'
    )
    m = load_urdf(tmp_path / "toy.urdf", srdf=srdf)
    assert m.semantics.groups["arm"] == ("j1", "j2", "j3") and m.semantics.groups["all"][-1] == "g1"
    assert frozenset(("l1", "l3")) in m.semantics.disabled
    srdf.write_text('<robot name="toy"><group name="arm"><joint name="nope"/></group></robot>')
    m = load_urdf(tmp_path / "toy.urdf", srdf=srdf)  # what the URDF cannot give is left out, with why
    assert m.semantics.bad_groups == {"arm": "joint 'nope' is not in the URDF"} and not m.semantics.groups
    assert "group 'arm' left out: joint 'nope' is not in the URDF" in m.semantics.warnings[0]
    srdf.write_text("<robot name='toy'><group name='arm'>")
    with pytest.raises(RobotFileError, match="malformed XML"):
        load_urdf(tmp_path / "toy.urdf", srdf=srdf)


def test_every_planner_plans_on_an_arm_and_every_path_is_rechecked(toy):
    scene = load_scene(toy())
    arm = scene.robot
    urdf = toy().parent / "toy.urdf"
    fine = ArmChecker(arm, scene.obstacles, motion="discrete", resolution=0.002)
    for planner, optimiser, name in planner_names():
        r = plan(scene, planner, optimiser=optimiser, max_iterations=150, seed=0)
        assert r.solved, name
        assert np.allclose(r.path[0], scene.start) and np.allclose(r.path[-1], scene.goal)
        for a, b in zip(r.path[:-1], r.path[1:], strict=True):
            assert fine.check_motion(a, b), name  # FCL at a fine resolution, independent of the bounds
        for q in r.path:  # the poses by yourdfpy's kinematics agree with ours
            ref = reference_poses(urdf, arm, q, arm.base_pose)
            assert np.allclose(arm.link_poses(q)["tip"], ref["tip"], atol=1e-12)


def base_move(arm, q):
    """The root's world pose at ``q``: the fixed base pose, or a planar base's x, y, yaw on it."""
    if arm.base != "planar":
        return arm.base_pose
    c, s = np.cos(q[2]), np.sin(q[2])
    return arm.base_pose @ np.array([[c, -s, 0, q[0]], [s, c, 0, q[1]], [0, 0, 1, 0], [0, 0, 0, 1.0]])


def independent_recheck(scene, path, states=120):
    """The path re-checked without our kinematics or checker: states along it (the waypoints and
    ``states`` more, spread by length) posed by yourdfpy's forward kinematics, every collision
    shape as a mesh in trimesh's FCL collision managers; no shape may touch an obstacle or the
    other shape of a tested self pair. Meshes of primitives lie inside the true shapes, so this
    never fails a path the exact shapes would pass."""
    from trimesh.collision import CollisionManager

    arm, space = scene.robot, scene.space
    lengths = space.distances(path[:-1], path[1:])
    counts = np.maximum(1, np.round(states * lengths / lengths.sum())).astype(int)
    qs = [path[0]] + [
        space.interpolate(a, b, t)
        for a, b, k in zip(path[:-1], path[1:], counts, strict=True)
        for t in np.arange(1, k + 1) / k
    ]
    world = CollisionManager()
    for i, ob in enumerate(scene.obstacles):
        world.add_object(f"obstacle {i}", ob.mesh)
    body = CollisionManager()
    for i, part in enumerate(arm.parts):
        body.add_object(str(i), part.geometry.mesh)
    tested = {frozenset((str(a), str(b))) for a, b in arm.self_pairs}
    joints = slice(3, None) if arm.base == "planar" else slice(None)
    for q in qs:
        poses = reference_poses(arm.model.source, arm, q[joints], base_move(arm, q))
        for i, part in enumerate(arm.parts):
            body.set_transform(str(i), poses[arm.link_names[part.link]] @ part.geometry.origin)
        assert not body.in_collision_other(world), q
        _, pairs = body.in_collision_internal(return_names=True)
        assert not {frozenset(p) for p in pairs} & tested, q


SHIPPED_ARMS = ("panda_shelf", "ur5_cell", "mobile_room")


@pytest.mark.slow
@pytest.mark.parametrize("planner", ["ib-rrt", "ikn-rrt", "i-rrt-star"])
@pytest.mark.parametrize("name", SHIPPED_ARMS)
def test_the_shipped_arm_scenes_plan_with_every_planner_and_pass_an_independent_recheck(name, planner):
    """All fifteen planners, 300 iterations each, the first path from RRT-Connect's trees (the one
    tree of I-RRT* alone finds no path in the Panda's shelf within thousands of iterations), then
    each planner's own trees; every path re-checked by a second kinematics and collision check."""
    scene = load_scene(name)
    for optimiser in (None, "pruning", "shortcut", "wrapping", "gradient"):
        runner = make_planner(scene, planner, optimiser, None, first_tree="connect")
        r = runner.solve(max_iterations=300, seed=0)
        assert r.solved and r.stats["iterations"] == 300, runner.display_name
        assert np.array_equal(r.path[0], scene.start) and np.array_equal(r.path[-1], scene.goal)
        independent_recheck(scene, r.path)


def test_clearance_gradient_is_the_derivative_of_clearance():
    m = panda()
    arm = build_arm(m, "arm")
    obstacles = [make_primitive("box", np.array([0.2, 0.2, 0.2]), np.eye(3), np.array([0.5, 0.3, 0.5]), "box")]
    checker = ArmChecker(arm, obstacles)
    rng = np.random.default_rng(4)
    checked = 0
    for q in arm.space.sample_uniform(rng, 60):
        out = checker.clearance_gradient(q)
        if out is None or out[0] < 0.02:
            continue
        d, g = out
        assert d == pytest.approx(checker.clearance(q))
        h = 1e-6
        for k in range(arm.dimension):
            dq = np.zeros(arm.dimension)
            dq[k] = h
            lo, hi = checker.clearance(q - dq), checker.clearance(q + dq)
            assert (hi - lo) / (2 * h) == pytest.approx(g[k], abs=2e-3), (k, q)
        checked += 1
        if checked == 5:
            break
    assert checked == 5


def test_a_planar_base_moves_the_arm_and_bounds_hold(toy):
    path = toy(start="[0.5, 0.5, 0.0, 2.0, 0.3, 0.5]", goal="[2.5, 1.5, 1.0, -2.6, 0.3, 0.5]")
    text = path.read_text().replace("rpy = [0.0, 0.0, 0.3] }", 'rpy = [0.0, 0.0, 0.3], moves = "planar" }')
    path.write_text(text + "[space]\nlower = [0.0, 0.0]\nupper = [3.0, 2.0]\n")
    scene = load_scene(path)
    arm = scene.robot
    assert arm.coordinate_names[:4] == ("x", "y", "yaw", "j1") and arm.dofs == "planar+joints"
    rng = np.random.default_rng(5)
    for q in arm.space.sample_uniform(rng, 4):  # the base's pose, then yourdfpy's chain on it
        ref = reference_poses(path.parent / "toy.urdf", arm, q[3:], base_move(arm, q))
        assert all(np.allclose(arm.link_poses(q)[n], ref[n], atol=1e-12) for n in arm.link_names)
        # the Jacobian of the tip against central differences of its position
        tip = arm.link_names.index("tip")
        point = arm.link_poses(q)["tip"][:3, 3]
        J = arm.point_jacobian(q, tip, point)
        for k in range(arm.dimension):
            dq = np.zeros(arm.dimension)
            dq[k] = 1e-6
            numeric = (arm.link_poses(q + dq)["tip"][:3, 3] - arm.link_poses(q - dq)["tip"][:3, 3]) / 2e-6
            assert np.allclose(J[:, k], numeric, atol=1e-6), k
    a, b = arm.space.sample_uniform(rng, 2)
    bound, _ = arm.motion_bound(a, b)
    poses = arm.link_pose_array(np.array([arm.space.interpolate(a, b, t) for t in np.linspace(0, 1, 41)]))
    for i, part in enumerate(arm.parts):
        shape = poses[:, part.link] @ part.geometry.origin
        world = np.einsum("mij,vj->mvi", shape[:, :3, :3], part.geometry.mesh.vertices) + shape[:, None, :3, 3]
        assert np.linalg.norm(world - world[0], axis=2).max() <= bound[i] + 1e-9
    r = plan(scene, max_iterations=300, seed=0)
    assert r.solved and all(scene.check_motion(x, y) for x, y in zip(r.path[:-1], r.path[1:], strict=True))


def test_the_command_line_plans_an_arm_and_draws_it(toy, tmp_path):
    path = toy()
    out, png = tmp_path / "plan.json", tmp_path / "plan.png"
    cmd = [
        sys.executable,
        "-m",
        "oirrt3d",
        "plan",
        str(path),
        "--planner",
        "ib-rrt",
        "--max-iterations",
        "150",
        "--seed",
        "1",
    ]
    r = subprocess.run([*cmd, "--out", str(out), "--png", str(png)], capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    import json

    data = json.loads(out.read_text())
    assert data["solved"] and len(data["path"][0]) == 3
    from PIL import Image

    pixels = np.asarray(Image.open(png).convert("L"), dtype=float)
    assert pixels.std() > 10  # the obstacles, the arm at both ends and the tip's path


def test_ompl_plans_an_arm_in_the_same_joint_space(toy, tmp_path):
    """OMPL's side of a study on an arm: its compound space of the same parts (the planar base's
    R^2 and SO(2), the continuous joint's SO(2), the bounded joints' R^2) and our checker; every
    path it returns passes our re-check. (OMPL's informed planners, BIT* and InformedRRT*, take
    no compound space but SE(2) and SE(3): they refuse it in their setup.)"""
    pytest.importorskip("ompl")
    import sqlite3

    from oirrt3d.benchmark.config import load_config
    from oirrt3d.benchmark.runner import run_benchmark

    path = toy(start="[0.5, 0.5, 0.0, 2.0, 0.3, 0.5]", goal="[2.5, 1.5, 1.0, -2.6, 0.3, 0.5]")
    text = path.read_text().replace("rpy = [0.0, 0.0, 0.3] }", 'rpy = [0.0, 0.0, 0.3], moves = "planar" }')
    path.write_text(text + "[space]\nlower = [0.0, 0.0]\nupper = [3.0, 2.0]\n")
    assert [type(c).__name__ for c in load_scene(path).space.components] == [
        "ConfigurationSpace", "SO2Space", "SO2Space", "ConfigurationSpace"
    ]  # fmt: skip
    config = tmp_path / "arm.toml"
    config.write_text(
        f"time_limit = 60.0\nruns = 1\nscenes = ['{path}']\n"  # both return at their first path
        "[[planners]]\nplanner = 'ompl:RRTConnect'\n[[planners]]\nplanner = 'ompl:RRT'\n"
    )
    db = tmp_path / "arm.db"
    assert run_benchmark(load_config(config), str(db), workers=1, quiet=True) == {"runs": 2, "done": 2, "failed": 0}
    rows = sqlite3.connect(db).execute("SELECT solved, correct_solution, solution_length FROM runs").fetchall()
    scene = load_scene(path)
    assert len(rows) == 2
    for solved, correct, length in rows:
        assert solved == 1 and correct == 1 and length >= scene.space.distance(scene.start, scene.goal)


def test_a_locked_joint_is_held_outside_the_group_and_refused_in_it(toy, tmp_path):
    """A revolute joint with lower == upper, as published URDFs hold a joint still."""
    from oirrt3d.robots.arm import build_arm

    locked = TOY.replace(
        '<limit lower="-2.0" upper="2.0" velocity="2"/>', '<limit lower="0.4" upper="0.4" velocity="2"/>'
    )
    path = toy(start="[2.0, 0.3]", goal="[-2.6, 0.3]")
    urdf = path.parent / "toy.urdf"
    urdf.write_text(locked)
    model = load_urdf(urdf)
    assert build_arm(model).joint_names == ("j1", "j2", "g1")  # the default group leaves it out
    text = path.read_text()
    path.write_text(text.replace('group = ["j1", "j2", "j3"]', 'group = ["j1", "j2"]'))
    scene = load_scene(path)
    assert scene.robot.joint_names == ("j1", "j2")
    poses = scene.robot.link_poses(scene.start)
    u = _yourdfpy(urdf)
    u.update_cfg({"j1": 2.0, "j2": 0.3, "j3": 0.4, "g1": 0.02})  # held at its one value
    base = scene.robot.kinematics.base
    assert np.allclose(poses["l3"], base @ u.get_transform("l3", u.base_link), atol=1e-12)
    path.write_text(text.replace("[2.0, 0.3]", "[2.0, 0.3, 0.4]").replace("[-2.6, 0.3]", "[-2.6, 0.3, 0.4]"))
    r = subprocess.run([sys.executable, "-m", "oirrt3d", "check", str(path)], capture_output=True, text=True)
    assert r.returncode == 2 and r.stderr.count("\n") == 1 and "joint 'j3' is locked" in r.stderr, r.stderr


def test_a_urdf_with_a_huge_comment_parses_in_linear_time_and_a_huge_text_node_is_named(toy, tmp_path):
    """Read in one pass: a 30 MB comment costs about one parse of 30 MB (the old pre-parse grew
    with the square of the size), and yourdfpy is given the file without it."""
    from oirrt3d.robots.model import RobotFileError

    urdf = tmp_path / "big.urdf"
    urdf.write_text(TOY.replace('<robot name="toy">', '<robot name="toy"><!-- ' + "x" * 30_000_000 + " -->"))
    model = load_urdf(urdf)
    assert {j.name for j in model.joints} >= {"j1", "j2", "j3"}
    urdf.write_text(TOY.replace('<link name="tip"/>', '<link name="tip">' + "y" * 12_000_000 + "</link>"))
    with pytest.raises(RobotFileError, match=r"yourdfpy read \d+ of the \d+ (link|joint)s .a text node of over 10 MB"):
        load_urdf(urdf)
    import os

    os.environ["OIRRT3D_MAX_FILE_MB"] = "5"
    try:
        with pytest.raises(RobotFileError, match=r"big.urdf: 12.0 MB is over the 5 MB limit"):
            load_urdf(urdf)
    finally:
        del os.environ["OIRRT3D_MAX_FILE_MB"]
