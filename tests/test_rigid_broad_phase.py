"""A mesh robot's sphere broad phase (FCLChecker(broad_phase="spheres"), motion.RigidSpheres): the
vectorised placements equal the plain ones, the compiled bounds hold, and segment verdicts are the
reference's."""

from __future__ import annotations

import fcl
import numpy as np
import pytest
from oracles import SCENES

from oirrt3d import load_scene, plan
from oirrt3d.collision import FCLChecker
from oirrt3d.collision.motion import RigidSpheres
from oirrt3d.collision.sphere_kernels import rigid_bounds
from oirrt3d.collision.spheres import ObstacleBoxes, mesh_cover
from oirrt3d.problem import verify_path
from oirrt3d.robot import DOF_KINDS


def test_placements_of_a_stack_are_the_placements_of_each_row():
    """Every dof kind's numpy quaternions are its per-state ones, to the last bit."""
    rng = np.random.default_rng(3)
    for kind in DOF_KINDS.values():
        x = rng.normal(size=(20, kind.dimension))
        plain = np.array([kind.quaternion(row.tolist()) for row in x])
        assert np.array_equal(kind.quaternions(x), plain), kind.name


def test_the_compiled_bounds_are_below_fcls_distance_to_each_obstacle():
    """At random placements of the plank among piano's walls, the kernel's bound to each obstacle
    is what numpy computes from the cover and the boxes, and never above FCL's exact distance."""
    scene = load_scene("piano")
    robot, obstacles = scene.robot, list(scene.obstacles)
    cover, boxes = mesh_cover(robot.mesh), ObstacleBoxes.of(obstacles)
    states = scene.space.sample_uniform(np.random.default_rng(5), 200)
    quats, origins = robot.placements(states)
    out = np.empty((len(states), len(obstacles)))
    rigid_bounds(quats, np.ascontiguousarray(origins), cover.centres, cover.radii,
                 boxes.rotations, boxes.centres, boxes.halves, out)  # fmt: skip
    checker = FCLChecker(scene.space, robot, obstacles, broad_phase="bounding")
    body = checker.world.queries().robot
    request, result = fcl.DistanceRequest(), fcl.DistanceResult()
    for m, q in enumerate(states):
        R, t = robot.pose(q)
        centres = cover.centres @ R.T + t
        expected = (boxes.distances(centres) - cover.radii[:, None]).min(axis=0)
        assert out[m] == pytest.approx(expected, abs=1e-12)
        quat, t = robot.placement(q)
        body.setQuatRotation(quat)
        body.setTranslation(t)
        for k, other in enumerate(checker.world.obstacles.objects):
            assert out[m, k] <= max(fcl.distance(body, other, request, result), 0.0) + 1e-9


CLUTTERED = """
name = "cone among clutter"
[robot]
shape = "mesh"
mesh = "{scenes}/meshes/cone.stl"
dofs = "{dofs}"
[space]
lower = [0.0, 0.0, 0.0{angles_lower}]
upper = [10.0, 10.0, 10.0{angles_upper}]
[problem]
start = [0.8, 0.8, 0.8{start}]
goal = [9.2, 9.2, 9.2{start}]
"""


def _cluttered(tmp_path, dofs: str):
    """A cone, turning freely, among clutter's rotated closed meshes."""
    angles = {
        "se3": ("", "", ", 0, 0, 0, 1"),
        "xyz-rpy": (", -3.2, -3.2, -3.2", ", 3.2, 3.2, 3.2", ", 0, 0, 0"),
    }
    lower, upper, start = angles[dofs]
    head = CLUTTERED.format(scenes=SCENES, dofs=dofs, angles_lower=lower, angles_upper=upper, start=start)
    text = (SCENES / "clutter.toml").read_text()
    obstacles = text[text.index("[[obstacles]]") :].replace('mesh = "meshes/', f'mesh = "{SCENES}/meshes/')
    path = tmp_path / f"cluttered-{dofs}.toml"
    path.write_text(head + "\n" + obstacles)
    return load_scene(path)


def _agree(scene, count: int, seed: int, fewer: bool = True) -> tuple[int, int]:
    """Segments (a planner's 5 % steps and 20 % ones) from valid states, checked with and without
    the sphere broad phase: every verdict the same, and (``fewer``) fewer FCL distance queries.
    Returns (segments, of them free)."""
    fast = scene.checker
    reference = FCLChecker(scene.space, scene.robot, list(scene.obstacles), broad_phase="bounding")
    assert fast.broad_phase == "spheres" and isinstance(fast._motion.certify, RigidSpheres)
    assert reference._motion.certify is None
    rng = np.random.default_rng(seed)
    space = scene.space
    states = space.sample_uniform(rng, 4 * count)
    free = states[[reference.is_valid(q) for q in states]]
    verdicts = []
    for k in range(count):
        a, towards = free[k % len(free)], space.sample_uniform(rng)
        b = space.interpolate(a, towards, 0.05 if k % 3 else 0.2)
        verdict = fast.check_motion(a, b)
        assert verdict == reference.check_motion(a, b), (k, a.tolist(), b.tolist())
        verdicts.append(verdict)
    if fewer:
        assert fast.stats.backend_distances < 0.7 * reference.stats.backend_distances
    return len(verdicts), sum(verdicts)


@pytest.mark.parametrize("name", ["piano", "parking"])
def test_the_sphere_broad_phase_gives_the_references_verdicts_on_shipped_scenes(name):
    """The plank turning through piano's doorway and the car's curves among parked cars: the same
    verdicts as the reference, free and blocked ones among them."""
    segments, free = _agree(load_scene(name), 400 if name == "piano" else 150, 21)
    assert 0.2 * segments < free < segments


@pytest.mark.parametrize("dofs", ["se3", "xyz-rpy"])
def test_the_sphere_broad_phase_gives_the_references_verdicts_among_rotated_solids(tmp_path, dofs):
    """A cone turning freely (quaternions, and the legacy angles) among clutter's rotated,
    scaled closed meshes, whose world boxes are loose: the same verdicts."""
    segments, free = _agree(_cluttered(tmp_path, dofs), 300, 22, fewer=False)
    assert 0.2 * segments < free < segments


def test_the_certificate_never_clears_a_segment_within_twice_the_tolerance():
    """A plank sliding past a wall closer than twice the contact tolerance is never certified by
    the spheres (the reference decides); a little further off, it is."""
    scene = load_scene("piano")
    checker = scene.checker
    certify = checker._motion.certify
    tol = checker.contact_tolerance
    # The plank lies along y (yaw pi/2): its faces are 0.05 m from its axis along x, and the
    # wall at x = 5 has its face at 4.85.
    half = float(np.abs(scene.robot.mesh.vertices[:, 1]).max())
    for gap, clears in ((1.5 * tol, False), (0.5, True)):
        x = 4.85 - half - gap
        a, b = np.array([x, 1.0, 1.0, np.pi / 2]), np.array([x, 1.2, 1.0, np.pi / 2])
        assert checker.is_valid(a) and checker.is_valid(b)
        assert certify(a, b) is clears


def test_the_broad_phase_is_an_option_and_clones_keep_it():
    """``broad_phase`` passes through load_scene, is refused in one line when unknown, is kept by
    clones, and is left out against a single obstacle (an OMPL.app environment)."""
    scene = load_scene("piano", broad_phase="bounding")
    assert scene.checker.broad_phase == "bounding" and scene.checker.clone().broad_phase == "bounding"
    assert load_scene("piano").checker.clone()._motion.certify is not None
    with pytest.raises(ValueError, match="broad_phase: expected one of"):
        load_scene("piano", broad_phase="octree")
    easy = load_scene("Easy")
    assert easy.checker.broad_phase == "spheres" and easy.checker._motion.certify is None


def test_paths_planned_with_the_sphere_broad_phase_pass_a_fine_recheck():
    """The plank's paths through the doorway, planned with the broad phase: free under the
    independent fine recheck, and the same paths as with the reference."""
    fast, reference = load_scene("piano"), load_scene("piano", broad_phase="bounding")
    for seed in range(2):
        a = plan(fast, max_iterations=400, seed=seed)
        b = plan(reference, max_iterations=400, seed=seed)
        assert a.solved and np.array_equal(a.path, b.path)
        assert verify_path(fast.problem, a.path)
