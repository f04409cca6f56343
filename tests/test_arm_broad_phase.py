"""The arms' sphere broad phase (oirrt3d.collision.spheres, sphere_kernels): covers that hold every
shape, boxes that hold every obstacle, and checks that give the reference's verdicts, faster."""

from __future__ import annotations

import sys
import textwrap
from pathlib import Path

import fcl
import numpy as np
import pytest
import trimesh
from oracles import SCENES

from oirrt3d import load_scene, plan
from oirrt3d.collision.arm import ArmChecker
from oirrt3d.collision.sphere_kernels import _box_distance
from oirrt3d.collision.spheres import ObstacleBoxes, shape_cover
from oirrt3d.collision.world import shape_geometry
from oirrt3d.obstacles import make_mesh, make_primitive
from oirrt3d.problem import verify_path
from oirrt3d.rotations import quaternion_matrix


def _held(points: np.ndarray, cover) -> bool:
    d = np.linalg.norm(points[:, None, :] - cover.centres[None], axis=2) - cover.radii[None]
    return bool((d.min(axis=1) <= 1e-12).all())


def test_covers_hold_every_surface_point():
    """Points sampled on each shipped arm link's collision mesh, on boxes and on cylinders (their
    true round surface, not a mesh of it) lie inside some sphere of the shape's cover."""
    rng = np.random.default_rng(0)
    for name in ("panda_shelf", "ur5_cell"):
        for part in load_scene(name).robot.parts:
            g = part.geometry
            cover = shape_cover(g.kind, g.size, g.mesh)
            assert len(cover.radii) <= 8 and cover.radii.max() <= part.radius + 1e-12
            assert _held(trimesh.sample.sample_surface(g.mesh, 3000, seed=1)[0], cover)
    box = shape_cover("box", (0.4, 0.1, 0.02), None)
    assert _held(trimesh.sample.sample_surface(trimesh.creation.box(extents=(0.4, 0.1, 0.02)), 3000, seed=2)[0], box)
    radius, length = 0.05, 0.7
    theta, z = rng.uniform(0, 2 * np.pi, 3000), rng.uniform(-length / 2, length / 2, 3000)
    rim = np.stack([radius * np.cos(theta), radius * np.sin(theta), z], axis=1)
    caps = np.stack([radius * np.sqrt(rng.uniform(0, 1, 500)) * np.cos(theta[:500]),
                     radius * np.sqrt(rng.uniform(0, 1, 500)) * np.sin(theta[:500]),
                     np.where(rng.uniform(size=500) < 0.5, -length / 2, length / 2)], axis=1)  # fmt: skip
    assert _held(np.vstack([rim, caps]), shape_cover("cylinder", (radius, length), None))
    assert _held(rng.normal(size=(100, 3)) * 0.0 + [0.3, 0, 0], shape_cover("sphere", (0.3,), None))


def test_obstacle_boxes_bound_the_distance_to_every_kind():
    """The distance from a point to an obstacle's box is never more than FCL's distance to the
    obstacle itself: rotated boxes (exact), spheres, cylinders and meshes (lower bounds)."""
    R = quaternion_matrix([0.1, 0.3, np.sin(0.4), np.cos(0.4)] / np.linalg.norm([0.1, 0.3, np.sin(0.4), np.cos(0.4)]))
    obstacles = [
        make_primitive("box", (0.4, 0.2, 0.1), R, np.array([0.5, 0.1, 0.2]), "box"),
        make_primitive("sphere", (0.15,), np.eye(3), np.array([-0.4, 0.2, 0.1]), "ball"),
        make_primitive("cylinder", (0.05, 0.3), R, np.array([0.0, -0.5, 0.3]), "can"),
        make_mesh(trimesh.creation.icosphere(radius=0.1), R, np.array([0.2, 0.4, -0.3]), 1.0, True, "blob"),
    ]
    boxes = ObstacleBoxes.of(obstacles)
    points = np.random.default_rng(4).uniform(-1, 1, (300, 3))
    bound = boxes.distances(points)
    probe = fcl.CollisionObject(fcl.Sphere(1e-12), fcl.Transform())
    request, result = fcl.DistanceRequest(), fcl.DistanceResult()
    for k, o in enumerate(obstacles):
        geometry = shape_geometry(o.kind, o.size, o.mesh)
        other = fcl.CollisionObject(geometry, fcl.Transform(o.rotation, o.position))
        for m, p in enumerate(points):
            probe.setTranslation(p)
            d = fcl.distance(probe, other, request, result)
            assert bound[m, k] <= max(d, 0.0) + 1e-9, (o.label, p)
            kernel = _box_distance(*p, boxes.rotations[k], boxes.centres[k], boxes.halves[k])
            assert kernel == pytest.approx(bound[m, k], abs=1e-12)  # the compiled twin
            if o.kind == "box" and d > 1e-6:
                assert bound[m, k] == pytest.approx(d, abs=1e-7)


CAGE = """
name = "cage"
[robot]
shape = "urdf"
urdf = "{scenes}/robots/panda_description/urdf/panda.urdf"
srdf = "{scenes}/robots/panda_description/srdf/panda.srdf"
packages = {{ example-robot-data = "{scenes}" }}
group = "arm"
collision = "{collision}"
[problem]
start = "default"
goal = [1.2, 0.3, 0.0, -2.0, 0.0, 2.3, 0.8]
[[obstacles]]  # a table, posts, a lid, a board and a can around the arm: close quarters
box = [1.2, 1.2, 0.04]
position = [0.3, 0.0, -0.03]
[[obstacles]]
box = [0.04, 0.04, 0.9]
position = [0.55, 0.35, 0.45]
rpy = [0.0, 0.0, 0.4]
[[obstacles]]
box = [0.04, 0.04, 0.9]
position = [0.55, -0.35, 0.45]
[[obstacles]]
box = [0.6, 0.8, 0.03]
position = [0.55, 0.0, 0.95]
rpy = [0.1, 0.0, 0.2]
[[obstacles]]
box = [0.3, 0.6, 0.02]
position = [0.6, 0.0, 0.4]
[[obstacles]]
cylinder = [0.04, 0.3]
position = [-0.35, 0.3, 0.15]
[[obstacles]]
sphere = 0.08
position = [-0.3, -0.35, 0.6]
"""


def _cage(tmp_path, collision: str = "mesh"):
    path = tmp_path / f"cage-{collision}.toml"
    path.write_text(textwrap.dedent(CAGE.format(scenes=SCENES, collision=collision)))
    return load_scene(path)


def _agree(scene, count: int, seed: int) -> tuple[int, int]:
    """States and segments (a planner's 5 % steps and 20 % ones) checked by the reference and by
    the sphere broad phase: every verdict the same. Returns (segments, of them free)."""
    arm, fast = scene.robot, scene.checker
    reference = ArmChecker(arm, list(scene.obstacles), broad_phase="bounding")
    assert fast.broad_phase == "spheres" and reference.broad_phase == "bounding"
    rng = np.random.default_rng(seed)
    space = scene.space
    states = space.sample_uniform(rng, 3 * count)
    valid = [fast.is_valid(q) for q in states]
    assert valid == [reference.is_valid(q) for q in states]
    free = states[valid]
    span = space.upper - space.lower
    verdicts = []
    for k in range(count):
        a = free[k % len(free)]
        b = space.clip(a + rng.uniform(-1, 1, space.dimension) * span * (0.05 if k % 3 else 0.2))
        verdict = fast.check_motion(a, b)
        assert verdict == reference.check_motion(a, b), (k, a.tolist(), b.tolist())
        verdicts.append(verdict)
    assert fast.stats.backend_distances < 0.7 * reference.stats.backend_distances
    return len(verdicts), sum(verdicts)


@pytest.mark.slow
@pytest.mark.parametrize("name", ["panda_shelf", "ur5_cell"])
def test_the_sphere_broad_phase_gives_the_references_verdicts_on_the_shipped_arms(name):
    """Thousands of states and segments on each shipped fixed-base arm: the same verdict from the
    compiled sphere broad phase as from the reference, free and blocked ones among them, with
    far fewer FCL distance queries."""
    segments, free = _agree(load_scene(name), 1500, 11)
    assert 0.3 * segments < free < segments


@pytest.mark.slow
@pytest.mark.parametrize("collision", ["mesh", "convex"])
def test_the_sphere_broad_phase_gives_the_references_verdicts_in_close_quarters(tmp_path, collision):
    """A Panda caged by rotated boxes, a cylinder and a sphere (as MotionBenchMaker's scenes are),
    with its links as given and as their hulls: the same verdicts."""
    segments, free = _agree(_cage(tmp_path, collision), 1500 if collision == "mesh" else 500, 12)
    assert 0.3 * segments < free < segments


def test_the_sphere_broad_phase_counts_a_simplified_links_padding(tmp_path):
    """Links decimated with ``collision = "simplified"`` carry a padding that counts as contact:
    the covers hold the decimated shape and the padding is taken off their bounds, so the
    verdicts stay the reference's."""
    sys.path.insert(0, str(Path(__file__).parent / "robots"))
    from generate import heavy_arm, heavy_scene

    path = tmp_path / "heavy.toml"
    path.write_text(heavy_scene(heavy_arm(tmp_path / "heavy", subdivisions=4), "simplified"))
    scene = load_scene(path)
    assert max(p.geometry.padding for p in scene.robot.parts) > 0
    segments, free = _agree(scene, 300, 14)
    assert 0.3 * segments < free < segments


def test_the_sphere_broad_phase_handles_primitive_links_a_turning_base_and_a_mimic(tmp_path):
    """An arm of boxes, cylinders and spheres whose first joint is continuous (it wraps) and whose
    fingers are a held prismatic joint and its mimic: the same verdicts as the reference."""
    from test_arms import TOY, TOY_SCENE

    (tmp_path / "toy.urdf").write_text(TOY)
    path = tmp_path / "toy.toml"
    path.write_text(textwrap.dedent(TOY_SCENE.format(start="[2.0, 0.3, 0.5]", goal="[-2.6, 0.3, 0.5]")))
    segments, free = _agree(load_scene(path), 600, 13)
    assert 0.3 * segments < free < segments


def test_paths_planned_with_the_sphere_broad_phase_pass_a_fine_recheck(tmp_path):
    """Paths planned in close quarters with the sphere broad phase: every segment free under the
    independent fine recheck; and the broad phase is a checker option like any other."""
    scene = _cage(tmp_path)
    for seed in range(3):
        result = plan(scene, max_iterations=300, seed=seed)
        assert result.path is not None and verify_path(scene.problem, result.path)
    assert ArmChecker(scene.robot, list(scene.obstacles)).broad_phase == "spheres"
    with pytest.raises(ValueError, match="broad_phase: expected one of"):
        ArmChecker(scene.robot, list(scene.obstacles), broad_phase="octree")


@pytest.mark.parametrize("broad_phase", ["spheres", "bounding"])
def test_a_small_piece_of_a_wide_mesh_inside_a_link_is_caught(broad_phase):
    """A mesh obstacle of two pieces, a wide plate and a small cube, has its cube in the arm's
    inside test however wide the plate makes the whole: a cube wholly inside a closed link,
    touching none of its surface, is a collision (as it is for a rigid body)."""
    scene = load_scene("panda_shelf")
    checker = scene.checker
    poses = checker._place(scene.start)
    solid = next(i for i in checker._moving if checker.world.part_solids[i] is not None)
    mesh = scene.robot.parts[solid].geometry.mesh
    rng = np.random.default_rng(16)
    candidates = rng.uniform(*mesh.bounds, (2000, 3))
    deep = candidates[np.argmax(trimesh.proximity.signed_distance(mesh, candidates))]  # inside: positive
    assert trimesh.proximity.signed_distance(mesh, deep[None])[0] > 0.01
    inside = poses[solid][:3, :3] @ deep + poses[solid][:3, 3]
    cube = trimesh.creation.box(extents=[0.005] * 3).apply_translation(inside)
    plate = trimesh.creation.box(extents=[1.0, 1.0, 0.01]).apply_translation([3.0, 0.0, 0.0])
    both = trimesh.util.concatenate([plate, cube])
    obstacle = make_mesh(both, np.eye(3), np.zeros(3), 1.0, True, "two pieces", "two pieces")
    checker = ArmChecker(scene.robot, [obstacle], broad_phase=broad_phase)
    assert not checker.is_valid(scene.start)
    assert checker.contacts(scene.start) and all(what == -1 for _, what in checker.contacts(scene.start))
