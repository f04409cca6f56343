import subprocess
import sys

import numpy as np
import pytest

from oirrt3d import SceneError, load_scene
from oirrt3d.loader import shipped_scenes

TOML_SCENES = ["default", "forest", "windows", "trap", "maze", "clutter", "ground", "piano"]

MINIMAL = """
[robot]
shape = "sphere"
radius = 0.25
dofs = "xyz"

[space]
lower = [0.0, 0.0, 0.0]
upper = [10.0, 10.0, 4.0]

[problem]
start = [1.0, 1.0, 1.0]
goal = [9.0, 9.0, 1.0]
"""


def test_every_shipped_scene_is_well_formed():
    names = shipped_scenes()
    for required in TOML_SCENES + ["Easy", "Twistycool", "cubicles", "Apartment", "Home"]:
        assert required in names
    dims = set()
    for name in names:
        scene = load_scene(name)
        dims.add(scene.dimension)
        assert scene.description, name
        assert scene.is_valid(scene.start) and scene.is_valid(scene.goal), name
        assert not scene.check_motion(scene.start, scene.goal), f"{name}: straight start-goal segment is free"
    assert {2, 3, 4, 7} <= dims


def test_scene_api_and_dofs_semantics(write_scene):
    scene = load_scene("ground")
    assert scene.dimension == 2 and scene.robot.dofs == "xy"
    R, t = scene.robot.pose(np.array([3.0, 4.0]))
    assert np.allclose(t, [3, 4, 0.4]) and np.allclose(R, np.eye(3))
    assert np.array_equal(scene.lower, [0, 0]) and np.array_equal(scene.upper, [20, 12])
    problem = scene.problem
    assert problem.checker is scene.checker and np.array_equal(problem.start, scene.start)
    piano = load_scene("piano")
    R, t = piano.robot.pose(np.array([1.0, 2.0, 3.0, np.pi / 2]))
    assert np.allclose(R @ [1, 0, 0], [0, 1, 0]) and np.allclose(t, [1, 2, 3])
    with pytest.raises(ValueError, match="3 numbers"):
        load_scene("default").is_valid([1.0, 2.0])


def test_rpy_convention_for_obstacles(write_scene):
    # A long thin box yawed by 90 degrees lies along y: Rz(yaw) Ry(pitch) Rx(roll).
    path = write_scene(
        MINIMAL + "\n[[obstacles]]\nbox = [6.0, 0.2, 0.2]\nposition = [5.0, 5.0, 2.0]\nrpy = [0.0, 0.0, 1.5707963]\n"
    )
    scene = load_scene(path)
    assert not scene.is_valid([5.0, 7.5, 2.0])
    assert scene.is_valid([7.5, 5.0, 2.0])
    # pitch then yaw: x axis -> Rz(pi/2) Ry(-pi/2) x = z ... the box stands upright
    path = write_scene(
        MINIMAL
        + "\n[[obstacles]]\nbox = [3.0, 0.2, 0.2]\nposition = [5.0, 5.0, 2.0]\nrpy = [0.3, -1.5707963, 1.5707963]\n"
    )
    scene = load_scene(path)
    assert not scene.is_valid([5.0, 5.0, 3.2]) and scene.is_valid([6.2, 5.0, 2.0])


def test_mesh_formats_and_scale(write_scene):
    for mesh in ["pillar.stl", "lblock.obj", "arch.ply", "torus.off", "rock.glb"]:
        path = write_scene(
            MINIMAL + f'\n[[obstacles]]\nmesh = "meshes/{mesh}"\nposition = [5.0, 5.0, 0.0]\nscale = 1.2\n'
        )
        scene = load_scene(path)
        assert scene.triangles > 0
    path = write_scene(
        MINIMAL + '\n[[obstacles]]\nmesh = "meshes/pillar.stl"\nposition = [5.0, 5.0, 0.0]\nscale = [2.0, 2.0, 3.0]\n'
    )
    scene = load_scene(path)
    assert np.allclose(scene.obstacles[0].bounds, [[4.2, 4.2, 0.0], [5.8, 5.8, 3.0]], atol=0.01)


def test_unknown_key_is_an_error(write_scene):
    path = write_scene(MINIMAL + "\n[[obstacles]]\nbox = [1.0, 1.0, 1.0]\npostion = [5.0, 5.0, 0.0]\n")
    with pytest.raises(SceneError, match=r"obstacles\[0\]\.postion: unknown key"):
        load_scene(path)


BAD = [
    (
        "missing robot",
        MINIMAL.replace('[robot]\nshape = "sphere"\nradius = 0.25\ndofs = "xyz"\n', ""),
        r"robot: missing required key",
    ),
    ("missing start", MINIMAL.replace("start = [1.0, 1.0, 1.0]\n", ""), r"problem\.start: missing required key"),
    ("missing dofs", MINIMAL.replace('dofs = "xyz"\n', ""), r"robot\.dofs: missing required key"),
    ("bad dofs", MINIMAL.replace('dofs = "xyz"', 'dofs = "xyzw"'), r"robot\.dofs: expected one of"),
    ("bad shape", MINIMAL.replace('shape = "sphere"', 'shape = "cube"'), r"robot\.shape: expected one of"),
    (
        "short vector",
        MINIMAL.replace("goal = [9.0, 9.0, 1.0]", "goal = [9.0, 9.0]"),
        r"problem\.goal: expected a list of 3 numbers",
    ),
    (
        "string value",
        MINIMAL.replace("upper = [10.0, 10.0, 4.0]", 'upper = [10.0, "ten", 4.0]'),
        r"space\.upper: expected 3 finite numbers",
    ),
    (
        "nan value",
        MINIMAL.replace("upper = [10.0, 10.0, 4.0]", "upper = [10.0, nan, 4.0]"),
        r"space\.upper: expected 3 finite",
    ),
    ("inf value", MINIMAL.replace("radius = 0.25", "radius = inf"), r"robot\.radius: expected a finite number"),
    (
        "lower >= upper",
        MINIMAL.replace("upper = [10.0, 10.0, 4.0]", "upper = [10.0, 0.0, 4.0]"),
        r"space\.upper: expected upper > lower",
    ),
    ("zero radius", MINIMAL.replace("radius = 0.25", "radius = 0.0"), r"robot\.radius: expected a positive number"),
    (
        "negative weight",
        MINIMAL.replace("upper = [10.0, 10.0, 4.0]", "upper = [10.0, 10.0, 4.0]\nweights = [1.0, -1.0, 1.0]"),
        r"space\.weights: expected 3 positive",
    ),
    (
        "start outside",
        MINIMAL.replace("start = [1.0, 1.0, 1.0]", "start = [-1.0, 1.0, 1.0]"),
        r"problem\.start: .* is outside the bounds",
    ),
    (
        "goal outside",
        MINIMAL.replace("goal = [9.0, 9.0, 1.0]", "goal = [9.0, 9.0, 5.0]"),
        r"problem\.goal: .* is outside the bounds",
    ),
    (
        "start in collision",
        MINIMAL + "\n[[obstacles]]\nsphere = 0.5\nposition = [1.0, 1.0, 1.0]\n",
        r"problem\.start: .* is in collision",
    ),
    (
        "goal in collision",
        MINIMAL + "\n[[obstacles]]\nbox = [1.0, 1.0, 1.0]\nposition = [9.0, 9.0, 1.0]\n",
        r"problem\.goal: .* is in collision",
    ),
    (
        "two geometries",
        MINIMAL + "\n[[obstacles]]\nbox = [1.0, 1.0, 1.0]\nsphere = 1.0\n",
        r"obstacles\[0\]: expected exactly one of",
    ),
    (
        "no geometry",
        MINIMAL + "\n[[obstacles]]\nposition = [1.0, 1.0, 1.0]\n",
        r"obstacles\[0\]: expected exactly one of",
    ),
    (
        "missing mesh",
        MINIMAL + '\n[[obstacles]]\nmesh = "meshes/nope.stl"\n',
        r"obstacles\[0\]\.mesh: mesh file .*nope\.stl does not exist",
    ),
    ("unreadable mesh", MINIMAL + '\n[[obstacles]]\nmesh = "garbage.stl"\n', r"obstacles\[0\]\.mesh: "),
    (
        "open mesh",
        MINIMAL + '\n[[obstacles]]\nmesh = "meshes/sheet.stl"\nposition = [5.0, 5.0, 2.0]\n',
        r"obstacles\[0\]\.mesh: .*not a closed.*solid = false",
    ),
    (
        "scale on a box",
        MINIMAL + "\n[[obstacles]]\nbox = [1.0, 1.0, 1.0]\nscale = 2.0\n",
        r"obstacles\[0\]\.scale: only used with mesh",
    ),
    (
        "bad cylinder",
        MINIMAL + "\n[[obstacles]]\ncylinder = [1.0]\n",
        r"obstacles\[0\]\.cylinder: expected a list of 2",
    ),
    (
        "negative tolerance",
        MINIMAL.replace("goal = [9.0, 9.0, 1.0]", "goal = [9.0, 9.0, 1.0]\ngoal_tolerance = -0.1"),
        r"problem\.goal_tolerance",
    ),
    (
        "radius on point",
        MINIMAL.replace('shape = "sphere"', 'shape = "point"'),
        r"robot\.radius: only used with shape = 'sphere'",
    ),
    ("z with xyz", MINIMAL.replace("radius = 0.25", "radius = 0.25\nz = 1.0"), r"robot\.z: only used with dofs"),
    (
        "obstacles not array",
        MINIMAL + "\n[obstacles]\nbox = [1.0, 1.0, 1.0]\n",
        r"obstacles: expected an array of tables",
    ),
]


@pytest.mark.parametrize("label, text, message", BAD, ids=[b[0] for b in BAD])
def test_bad_scene_input(write_scene, label, text, message):
    path = write_scene(text)
    (path.parent / "garbage.stl").write_bytes(b"\x00\x01 this is not a mesh \xff" * 3)
    with pytest.raises(SceneError, match=message) as info:
        load_scene(path)
    assert str(path) in str(info.value)
    assert "\n" not in str(info.value)


def test_malformed_toml_and_missing_file(write_scene, tmp_path):
    path = write_scene("[robot\nshape = 1")
    with pytest.raises(SceneError, match="malformed TOML"):
        load_scene(path)
    with pytest.raises(SceneError, match="no such file or shipped scene"):
        load_scene(tmp_path / "absent.toml")


def test_open_mesh_as_surface_and_mesh_robot_solidity(write_scene):
    path = write_scene(
        MINIMAL + '\n[[obstacles]]\nmesh = "meshes/sheet.stl"\nsolid = false\nposition = [4.0, 4.0, 2.0]\nscale = 2.0\n'
    )
    scene = load_scene(path)
    assert not scene.obstacles[0].solid
    assert not scene.is_valid([5.0, 5.0, 2.1])  # touching the sheet
    assert scene.is_valid([5.0, 5.0, 2.5])
    closed = MINIMAL.replace('shape = "sphere"\nradius = 0.25', 'shape = "mesh"\nmesh = "meshes/plank.stl"')
    assert load_scene(write_scene(closed)).robot.solid
    open_robot = MINIMAL.replace('shape = "sphere"\nradius = 0.25', 'shape = "mesh"\nmesh = "meshes/sheet.stl"')
    assert not load_scene(write_scene(open_robot)).robot.solid
    with pytest.raises(SceneError, match=r"robot\.solid: .*not closed"):
        load_scene(write_scene(open_robot.replace('sheet.stl"', 'sheet.stl"\nsolid = true')))


def _cli(*args):
    return subprocess.run([sys.executable, "-m", "oirrt3d", *args], capture_output=True, text=True, timeout=120)


def test_cli_check_and_scenes(write_scene):
    out = _cli("check", "default")
    assert out.returncode == 0, out.stderr
    for word in ("dimension", "space", "obstacles", "triangles", "robot", "start", "goal"):
        assert word in out.stdout
    out = _cli("check", "Easy")
    assert out.returncode == 0 and "se3" in out.stdout and "SO(3)" in out.stdout
    out = _cli("scenes")
    assert out.returncode == 0 and "forest" in out.stdout and "Twistycool" in out.stdout


def test_cli_errors_are_one_line_exit_2(write_scene):
    out = _cli("check", "no-such-scene")
    assert out.returncode == 2
    assert out.stderr.count("\n") == 1 and "Traceback" not in out.stderr and "no-such-scene" in out.stderr
    path = write_scene(MINIMAL.replace("radius = 0.25", "radius = -1.0"))
    out = _cli("check", str(path))
    assert out.returncode == 2 and "robot.radius" in out.stderr and "Traceback" not in out.stderr
    path = write_scene(MINIMAL + "\n[[obstacles]]\nsphere = 0.5\nposition = [1.0, 1.0, 1.0]\n")
    out = _cli("check", str(path))
    assert out.returncode == 2 and "problem.start" in out.stderr and "collision" in out.stderr


# ----------------------------------------------------------------------------- hostile inputs
def _cli(*args, env=None, timeout=300):
    import os
    import subprocess
    import sys

    return subprocess.run(
        [sys.executable, "-m", "oirrt3d", *args], capture_output=True, text=True, timeout=timeout,
        env={**os.environ, **(env or {})},
    )  # fmt: skip


BOX_SCENE = """
[robot]
shape = "sphere"
radius = 0.1
dofs = "xyz"
[space]
lower = {lower}
upper = {upper}
[problem]
start = [0.0, 0.0, 0.0]
goal = [0.5, 0.5, 0.5]
[[obstacles]]
mesh = "{mesh}"
solid = {solid}
"""


def _scene(tmp_path, mesh="box.stl", solid="true", lower="[-1.0, -1.0, -1.0]", upper="[1.0, 1.0, 1.0]"):
    path = tmp_path / "scene.toml"
    path.write_text(BOX_SCENE.format(mesh=mesh, solid=solid, lower=lower, upper=upper))
    return path


@pytest.mark.parametrize(("suffix", "solid"), [(".stl", "true"), (".obj", "false")])
def test_a_mesh_with_a_nan_vertex_is_refused_naming_the_file(tmp_path, suffix, solid):
    import trimesh

    mesh = trimesh.creation.box(extents=(0.2, 0.2, 0.2)) if suffix == ".stl" else trimesh.creation.icosphere(0)
    mesh.apply_translation((-0.7, -0.7, -0.7))
    text = mesh.export(file_type=suffix[1:])
    if suffix == ".stl":  # binary STL: the first vertex of the first triangle at byte 84 + 12
        data = bytearray(text)
        data[96:100] = np.float32(np.nan).tobytes()
        (tmp_path / f"m{suffix}").write_bytes(bytes(data))
    else:
        lines = text.splitlines()
        first = next(i for i, line in enumerate(lines) if line.startswith("v "))
        lines[first] = "v nan 0.0 0.0"
        (tmp_path / f"m{suffix}").write_text("\n".join(lines) + "\n")
    path = _scene(tmp_path, mesh=f"m{suffix}", solid=solid)
    with pytest.raises(SceneError, match=rf"obstacles\[0\]\.mesh: .*m\{suffix}: vertex \d+ is not finite"):
        load_scene(path)
    r = _cli("check", str(path))
    assert r.returncode == 2 and r.stderr.count("\n") == 1 and "not finite" in r.stderr, r.stderr


def test_a_toml_nested_too_deep_or_bounds_past_1e12_exit_2(tmp_path):
    deep = tmp_path / "deep.toml"
    deep.write_text("x = " + "[" * 5000 + "]" * 5000 + "\n")
    r = _cli("check", str(deep))
    assert r.returncode == 2 and r.stderr.count("\n") == 1 and "nested too deeply" in r.stderr, r.stderr
    import trimesh

    trimesh.creation.box(extents=(0.2, 0.2, 0.2)).apply_translation((-0.7, -0.7, -0.7)).export(tmp_path / "box.stl")
    huge = _scene(tmp_path, lower="[-1e308, -1.0, -1.0]", upper="[1e308, 1.0, 1.0]")
    r = _cli("plan", str(huge), "--max-iterations", "100")
    assert r.returncode == 2 and r.stderr.count("\n") == 1, r.stderr
    assert "space.lower: expected numbers within ±1e+12" in r.stderr
    from oirrt3d.space import ConfigurationSpace

    with pytest.raises(ValueError, match="upper: expected numbers within"):
        ConfigurationSpace([0.0], [1e300])


def test_inputs_over_the_size_cap_are_refused_at_once_naming_the_option(tmp_path):
    import trimesh

    trimesh.creation.box(extents=(0.2, 0.2, 0.2)).apply_translation((-0.7, -0.7, -0.7)).export(tmp_path / "box.stl")
    path = _scene(tmp_path)
    size = (tmp_path / "box.stl").stat().st_size
    cap = f"{0.5 * size / 1e6:g}"
    for args, env in ((["--max-file-mb", cap], None), ([], {"OIRRT3D_MAX_FILE_MB": cap})):
        r = _cli(*args, "check", str(path), env=env)
        assert r.returncode == 2 and r.stderr.count("\n") == 1, r.stderr
        assert "box.stl" in r.stderr and f"over the {cap} MB limit" in r.stderr and "--max-file-mb" in r.stderr
    assert _cli("--max-file-mb", "1", "check", str(path)).returncode == 0
    r = _cli("--max-file-mb", "0", "check", str(path))
    assert r.returncode == 2 and "--max-file-mb: expected a positive number" in r.stderr
    r = _cli("check", str(path), env={"OIRRT3D_MAX_FILE_MB": "lots"})
    assert r.returncode == 2 and r.stderr.count("\n") == 1 and "OIRRT3D_MAX_FILE_MB: expected a number" in r.stderr
