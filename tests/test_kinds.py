"""The robot-kind protocol: one contract over every registered kind, and the registry's dispatch."""

from __future__ import annotations

import numpy as np
import pytest

import oirrt3d
from oirrt3d.kinds import KINDS, Handle, kind_of, read_robot, robot_label
from oirrt3d.planners import Recommended
from oirrt3d.scene import SceneError
from oirrt3d.tables import read_top

# Shipped scenes of each kind, as many robot shapes and spaces as there are.
EXAMPLES = {
    "rigid": ["default", "ground", "piano", "Easy"],
    "urdf": ["panda_shelf", "mobile_room"],
    "car": ["parking"],
}


def test_every_registered_kind_has_examples():
    assert {k.name for k in KINDS} == set(EXAMPLES)


@pytest.mark.parametrize("name", [n for names in EXAMPLES.values() for n in names])
def test_the_contract(name, scene_cache):
    scene = scene_cache(name)
    kind = scene.kind
    assert kind.name in EXAMPLES and name in EXAMPLES[kind.name]
    assert kind_of(scene.robot, scene.space).name == kind.name
    space, n = scene.space, scene.space.dimension
    assert len(kind.coordinate_names) == n and len(kind.tangent_names) == space.tangent_dimension
    assert isinstance(kind.dofs, str) and kind.dofs and isinstance(kind.describe(), str)
    assert all(isinstance(line, str) for line in kind.summary_lines())

    rng = np.random.default_rng(1)
    qs = space.sample_uniform(rng, 5)
    assert kind.translation(qs).shape == (5, 3)
    path = np.vstack([scene.start, qs[0], scene.goal])
    trace = kind.trace(path)
    assert trace.ndim == 2 and trace.shape[1] == 3 and len(trace) >= len(path)
    assert np.allclose(trace[0], kind.translation(scene.start[None])[0])
    assert np.allclose(trace[-1], kind.translation(scene.goal[None])[0])

    meshes, poses = kind.body_meshes(), kind.body_poses(scene.start)
    assert poses.shape[1:] == (4, 4) and (len(meshes) == len(poses) or not meshes)
    assert len(kind.world_mesh(scene.start).faces) > 0
    lo, hi = kind.frame_box(scene.start, scene.goal, scene.obstacles)
    assert lo.shape == hi.shape == (3,) and np.all(lo <= hi)
    box = kind.bounds_box()
    assert box is None or np.all(box[0] <= box[1])

    handle = kind.handle()
    assert isinstance(handle, Handle) and handle.kind in ("gizmo", "sliders")
    R, t = kind.handle_pose(scene.start)
    assert R.shape == (3, 3) and t.shape == (3,) and np.allclose(R @ R.T, np.eye(3))
    if handle.kind == "gizmo":  # a state put back where its handle is stays itself
        back = kind.with_pose(scene.start, t, R)
        assert space.distance(back, scene.start) < 1e-9

    layout = kind.layout(path)
    assert tuple(layout.coordinates) == kind.coordinate_names
    assert isinstance(kind.default_planner(), Recommended)
    checker = kind.checker(scene.obstacles)
    clone = checker.clone()
    for q in qs:
        assert checker.is_valid(q) == clone.is_valid(q) == scene.checker.is_valid(q)
    bad = next((q for q in space.sample_uniform(rng, 400) if space.contains(q) and not checker.is_valid(q)), None)
    if bad is not None:
        assert kind.explain(checker, bad).startswith("in collision")
        assert scene.why_invalid(bad).startswith("in collision")


def test_the_registry_reads_each_kind_from_its_table(tmp_path):
    for kinds, table in (
        ("rigid", {"shape": "sphere", "dofs": "xyz", "radius": 1.0}),
        ("urdf", {"shape": "urdf", "urdf": "arm.urdf"}),
        ("car", {"shape": "mesh", "dofs": "dubins", "turning_radius": 2.0}),
    ):
        owner = [k.name for k in KINDS if k.reads(table)]
        assert owner[0] == kinds
    assert robot_label({"shape": "urdf", "urdf": "arm.urdf"}) == "urdf arm.urdf"
    assert robot_label({"shape": "point", "dofs": "se3"}) == "se3"
    assert robot_label({"shape": "cube"}) == "?"


@pytest.mark.parametrize(
    ("robot", "message"),
    [
        ('shape = "cube"\ndofs = "xyz"', r"robot\.shape: expected one of .*'point'.*got 'cube'"),
        ('shape = "point"\ndofs = "xyzw"', r"robot\.dofs: expected one of .*'reeds-shepp'.*'se3', got 'xyzw'"),
        ('shape = "point"', r"robot\.dofs: missing required key"),
        ('shape = "point"\ndofs = "xyz"\nwheels = 4', r"robot\.wheels: unknown key"),
    ],
)
def test_a_table_no_kind_reads_is_named(tmp_path, robot, message):
    path = tmp_path / "scene.toml"
    path.write_text(f"[robot]\n{robot}\n[space]\nlower = [0, 0, 0]\nupper = [1, 1, 1]\n"
                    "[problem]\nstart = [0.1, 0.1, 0.1]\ngoal = [0.9, 0.9, 0.9]\n")  # fmt: skip
    with pytest.raises(SceneError, match=message):
        read_robot(path, read_top(path))


def test_an_unknown_model_is_refused():
    with pytest.raises(TypeError, match="robot: expected one of"):
        kind_of(object(), oirrt3d.ConfigurationSpace([0.0], [1.0]))
