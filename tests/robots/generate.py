"""Write the test corpus of robot descriptions in this folder (run: ``python tests/robots/generate.py``).

Each stands for a kind of published description that loaded badly or not at all before
(docs/scene-format.md#bringing-your-own-robot); with the Panda and the UR5 in scenes/robots they
are the corpus the tests plan on:

* ``locked_wrist.urdf``: a four-joint arm with a locked joint (``lower == upper``), a continuous
  wrist, a joint whose ``<limit velocity>`` is 0 and one without any, and no SRDF;
* ``two_arms.urdf`` / ``two_arms.srdf``: a torso with two three-joint arms whose upper arms and
  forearms lie against the torso at the zero pose. The SRDF disables those pairs but no adjacent
  pair, and holds groups and states the URDF cannot give (a chain to a link it calls otherwise,
  joints with a ROS prefix, a pair naming a missing link) beside usable ones;
* ``mobile_torso.urdf``: a mobile manipulator (a planar base in the scene) with a torso lift whose
  upper arm always overlaps the torso, two joints apart, and no SRDF;
* ``double_pendulum.urdf``: two continuous joints, no limits at all;
* :func:`heavy_arm`: a two-link arm whose collision meshes are dense visual-grade spheres
  (about 20 k triangles per link), written by the tests into a temporary folder.
"""

from __future__ import annotations

from pathlib import Path

import trimesh

HERE = Path(__file__).resolve().parent


def _box(size: tuple[float, float, float], xyz: tuple[float, float, float] = (0, 0, 0)) -> str:
    return (
        f'<collision><origin xyz="{xyz[0]} {xyz[1]} {xyz[2]}"/>'
        f'<geometry><box size="{size[0]} {size[1]} {size[2]}"/></geometry></collision>'
    )


def _cylinder(radius: float, length: float, xyz: tuple[float, float, float] = (0, 0, 0)) -> str:
    return (
        f'<collision><origin xyz="{xyz[0]} {xyz[1]} {xyz[2]}"/>'
        f'<geometry><cylinder radius="{radius}" length="{length}"/></geometry></collision>'
    )


def _sphere(radius: float) -> str:
    return f'<collision><geometry><sphere radius="{radius}"/></geometry></collision>'


def _link(name: str, *collisions: str) -> str:
    return f'  <link name="{name}">{"".join(collisions)}</link>\n'


def _joint(name: str, kind: str, parent: str, child: str, xyz=(0, 0, 0), axis=(0, 0, 1), limit: str = "") -> str:
    return (
        f'  <joint name="{name}" type="{kind}"><parent link="{parent}"/><child link="{child}"/>'
        f'<origin xyz="{xyz[0]} {xyz[1]} {xyz[2]}"/><axis xyz="{axis[0]} {axis[1]} {axis[2]}"/>{limit}</joint>\n'
    )


def _lim(lower: float, upper: float, velocity: float) -> str:
    return f'<limit lower="{lower}" upper="{upper}" velocity="{velocity}"/>'


def _urdf(name: str, body: str) -> str:
    return f'<?xml version="1.0"?>\n<robot name="{name}">\n{body}</robot>\n'


def locked_wrist() -> str:
    """A four-joint arm: j3 locked at 0.5, j4 continuous, j2's velocity 0, j4 without one."""
    return _urdf(
        "locked_wrist",
        _link("base_link", _box((0.2, 0.2, 0.1), (0, 0, 0.05)))
        + _joint("j1", "revolute", "base_link", "link1", (0, 0, 0.1), (0, 0, 1), _lim(-3, 3, 1))
        + _link("link1", _cylinder(0.04, 0.3, (0, 0, 0.15)))
        + _joint("j2", "revolute", "link1", "link2", (0, 0, 0.3), (0, 1, 0), _lim(-1.5, 1.5, 0))
        + _link("link2", _box((0.06, 0.06, 0.3), (0, 0, 0.15)))
        + _joint("j3", "revolute", "link2", "link3", (0, 0, 0.3), (0, 1, 0), _lim(0.5, 0.5, 1))
        + _link("link3", _box((0.05, 0.05, 0.2), (0, 0, 0.1)))
        + _joint("j4", "continuous", "link3", "tool", (0, 0, 0.2))
        + _link("tool", _box((0.12, 0.02, 0.02))),
    )  # fmt: skip


def two_arms() -> str:
    """A torso with a left and a right arm (shoulder, upper arm, forearm), against the torso at zero."""
    body = _link("torso", _box((0.2, 0.3, 0.6), (0, 0, 0.3)))
    for side, y in (("l", 0.16), ("r", -0.16)):
        lim = _lim(-2, 2, 1)
        body += _joint(f"{side}_j1", "revolute", "torso", f"{side}_shoulder", (0, y, 0.5), (0, 0, 1), lim)
        body += _link(f"{side}_shoulder", _sphere(0.035))
        body += _joint(f"{side}_j2", "revolute", f"{side}_shoulder", f"{side}_upper", (0, 0, 0), (0, 1, 0), lim)
        body += _link(f"{side}_upper", _box((0.05, 0.05, 0.3), (0, 0, -0.15)))
        body += _joint(f"{side}_j3", "revolute", f"{side}_upper", f"{side}_fore", (0, 0, -0.28), (0, 1, 0), lim)
        body += _link(f"{side}_fore", _box((0.04, 0.04, 0.25), (0, 0, -0.125)))
    return _urdf("two_arms", body)


def two_arms_srdf() -> str:
    """Its SRDF: usable and unusable groups and states, and the non-adjacent pairs that touch."""
    pairs = [("torso", f"{s}_{p}") for s in "lr" for p in ("upper", "fore")] + [("torso", "l_gripper")]
    disabled = "".join(f'  <disable_collisions link1="{a}" link2="{b}" reason="Default"/>\n' for a, b in pairs)
    zeros = "".join(f'<joint name="{s}_j{i}" value="0"/>' for s in "lr" for i in (1, 2, 3))
    return (
        '<?xml version="1.0"?>\n<robot name="two_arms">\n'
        '  <group name="left_arm"><joint name="l_j1"/><joint name="l_j2"/><joint name="l_j3"/></group>\n'
        '  <group name="right_arm"><chain base_link="torso" tip_link="r_fore"/></group>\n'
        '  <group name="both_arms"><group name="left_arm"/><group name="right_arm"/></group>\n'
        '  <group name="left_hand"><chain base_link="torso" tip_link="l_gripper"/></group>\n'
        '  <group name="right_arm_ros"><joint name="robot/r_j1"/><joint name="robot/r_j2"/></group>\n'
        f'  <group_state name="home" group="both_arms">{zeros}</group_state>\n'
        '  <group_state name="ros_home" group="right_arm_ros"><joint name="robot/r_j1" value="0"/></group_state>\n'
        f"{disabled}</robot>\n"
    )


def mobile_torso() -> str:
    """A cart, a torso lift, a shoulder, an upper arm pivoting on the torso's top, a forearm."""
    return _urdf(
        "mobile_torso",
        _link("base_link", _box((0.5, 0.4, 0.2), (0, 0, 0.1)))
        + _joint("torso_lift", "prismatic", "base_link", "torso", (0, 0, 0.2), (0, 0, 1), _lim(0, 0.3, 0.1))
        + _link("torso", _box((0.1, 0.1, 0.5), (0, 0, 0.25)))
        + _joint("shoulder_pan", "revolute", "torso", "shoulder", (0, 0, 0.5), (0, 0, 1), _lim(-3, 3, 1))
        + _link("shoulder", _cylinder(0.03, 0.02))
        + _joint("shoulder_lift", "revolute", "shoulder", "upper_arm", (0, 0, 0), (0, 1, 0), _lim(-1.2, 1.2, 1))
        + _link("upper_arm", _box((0.45, 0.05, 0.05), (0.2, 0, 0)))
        + _joint("elbow", "revolute", "upper_arm", "forearm", (0.4, 0, 0), (0, 1, 0), _lim(-2, 2, 1))
        + _link("forearm", _box((0.3, 0.04, 0.04), (0.15, 0, 0))),
    )  # fmt: skip


def double_pendulum() -> str:
    """Two links on continuous joints about y, no limits."""
    return _urdf(
        "double_pendulum",
        _link("base_link", _box((0.1, 0.1, 0.1)))
        + _joint("swing1", "continuous", "base_link", "link1", (0, 0.08, 0), (0, 1, 0))
        + _link("link1", _box((0.04, 0.04, 0.4), (0, 0, -0.2)))
        + _joint("swing2", "continuous", "link1", "link2", (0, 0.05, -0.4), (0, 1, 0))
        + _link("link2", _box((0.04, 0.04, 0.3), (0, 0, -0.15))),
    )


def heavy_arm(folder: Path, subdivisions: int = 5) -> Path:
    """A two-joint arm whose links are each two crossing boxes tessellated as a CAD export would
    be, ``2 * 12 * 4**subdivisions`` triangles per link (visual-grade collision meshes), written
    into ``folder``; returns the URDF's path. Their convex hulls have a few dozen triangles.
    """
    folder.mkdir(parents=True, exist_ok=True)
    for name, length in (("upper", 0.4), ("fore", 0.3)):
        beam = trimesh.creation.box(extents=(0.06, 0.06, length))
        beam.apply_translation((0, 0, 0.5 * length))
        flange = trimesh.creation.box(extents=(0.16, 0.04, 0.04))
        flange.apply_translation((0, 0, 0.7 * length))
        for _ in range(subdivisions):
            beam, flange = beam.subdivide(), flange.subdivide()
        trimesh.util.concatenate([beam, flange]).export(folder / f"{name}.stl")
    urdf = _urdf(
        "heavy_arm",
        _link("base_link", _box((0.2, 0.2, 0.1), (0, 0, 0.05)))
        + _joint("j1", "revolute", "base_link", "upper", (0, 0, 0.1), (0, 0, 1), _lim(-3, 3, 1))
        + '  <link name="upper"><collision><geometry><mesh filename="upper.stl"/></geometry></collision></link>\n'
        + _joint("j2", "revolute", "upper", "fore", (0, 0, 0.4), (0, 1, 0), _lim(-2, 2, 1))
        + '  <link name="fore"><collision><geometry><mesh filename="fore.stl"/></geometry></collision></link>\n',
    )  # fmt: skip
    path = folder / "heavy_arm.urdf"
    path.write_text(urdf)
    return path


def heavy_scene(urdf: Path, collision: str = "mesh") -> str:
    """A scene file's text: the heavy arm reaching over a box, its straight path blocked."""
    return f"""name = "heavy_{collision}"
[robot]
shape = "urdf"
urdf = "{urdf}"
collision = "{collision}"
[problem]
start = [-1.5, 1.2]
goal = [1.5, 1.2]
[[obstacles]]
box = [0.08, 0.08, 0.08]
position = [0.22, 0.0, 0.6]
"""


FILES = {
    "locked_wrist.urdf": locked_wrist,
    "two_arms.urdf": two_arms,
    "two_arms.srdf": two_arms_srdf,
    "mobile_torso.urdf": mobile_torso,
    "double_pendulum.urdf": double_pendulum,
}


if __name__ == "__main__":
    for name, make in FILES.items():
        (HERE / name).write_text(make())
        print(f"wrote {HERE / name}")
