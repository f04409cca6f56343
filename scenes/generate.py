"""Regenerate the shipped meshes and the generated parts of the shipped scenes.

Run from the repository root: ``python scenes/generate.py``. The meshes are simple solids made with
trimesh; the clutter and forest layouts are drawn from a fixed seed, so the output is the same
every time. The other scenes are written by hand and only checked here.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import trimesh

HERE = Path(__file__).resolve().parent
MESHES = HERE / "meshes"


def prism(outline: list[tuple[float, float]], triangles: list[tuple[int, int, int]], height: float) -> trimesh.Trimesh:
    """A closed prism over a hand-triangulated polygon (counter-clockwise), base on z = 0."""
    mesh = trimesh.creation.extrude_triangulation(np.array(outline, float), np.array(triangles), height)
    mesh.fix_normals()
    return mesh


def meshes() -> None:
    MESHES.mkdir(exist_ok=True)
    pillar = trimesh.creation.cylinder(radius=0.4, height=1.0, sections=24)
    pillar.apply_translation([0, 0, 0.5])  # base on the floor, scale z for the height
    pillar.export(MESHES / "pillar.stl")
    # L-shaped block: not convex, so its inside test uses winding numbers.
    lblock = prism(
        [(0, 0), (2, 0), (2, 0.6), (0.6, 0.6), (0.6, 2), (0, 2)], [(0, 1, 2), (0, 2, 3), (0, 3, 4), (0, 4, 5)], 1.5
    )
    lblock.export(MESHES / "lblock.obj")
    # Arch: a U-shaped prism standing on its legs.
    arch = prism(
        [(0, 0), (0.4, 0), (0.4, 1.2), (1.6, 1.2), (1.6, 0), (2, 0), (2, 1.6), (0, 1.6)],
        [(0, 1, 2), (0, 2, 7), (2, 3, 7), (3, 6, 7), (3, 4, 5), (3, 5, 6)],
        0.5,
    )
    arch.export(MESHES / "arch.ply")
    trimesh.creation.torus(major_radius=0.8, minor_radius=0.25, major_sections=32, minor_sections=16).export(
        MESHES / "torus.off"
    )
    trimesh.creation.cone(radius=0.6, height=1.4, sections=24).export(MESHES / "cone.stl")
    trimesh.creation.icosphere(subdivisions=1, radius=0.6).export(MESHES / "rock.glb")
    trimesh.creation.box(extents=[3.0, 0.4, 0.4]).export(MESHES / "plank.stl")
    # An open sheet (two triangles): usable only with solid = false.
    sheet = trimesh.Trimesh([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0]], [[0, 1, 2], [0, 2, 3]], process=False)
    sheet.export(MESHES / "sheet.stl")
    car().export(MESHES / "car.stl")


def car() -> trimesh.Trimesh:
    """A car's body, 4.2 m long and 1.8 m wide, its side profile (bonnet, cabin, boot) extruded
    across its width: the frame's origin at its centre on the ground, x forward.
    """
    side = [(-2.1, 0.15), (2.1, 0.15), (2.1, 0.8), (0.8, 0.9), (0.3, 1.5), (-1.3, 1.5), (-1.8, 0.95), (-2.1, 0.9)]
    body = prism(side, [(0, i, i + 1) for i in range(1, len(side) - 1)], 1.8)
    body.apply_translation([0.0, 0.0, -0.9])
    body.apply_transform(trimesh.transformations.rotation_matrix(np.pi / 2, [1, 0, 0]))  # extruded z -> -y
    return body


def _fmt(v) -> str:
    return "[" + ", ".join(str(round(float(x), 3)) for x in v) + "]"


def clutter(rng: np.random.Generator) -> str:
    shapes = ["torus.off", "cone.stl", "rock.glb", "lblock.obj", "arch.ply"]
    out = []
    # One rock on the diagonal so the straight start-goal segment is blocked.
    placements = [("rock.glb", np.array([5.0, 5.0, 5.0]), np.zeros(3), 1.5)]
    while len(placements) < 28:
        p = rng.uniform(1.0, 9.0, 3)
        if min(np.linalg.norm(p - np.array([0.8] * 3)), np.linalg.norm(p - np.array([9.2] * 3))) < 2.0:
            continue
        placements.append(
            (shapes[len(placements) % len(shapes)], p, rng.uniform(-np.pi, np.pi, 3), float(rng.uniform(0.8, 1.6)))
        )
    for mesh, p, rpy, s in placements:
        out.append(f'[[obstacles]]\nmesh = "meshes/{mesh}"\nposition = {_fmt(p)}\nrpy = {_fmt(rpy)}\nscale = {s:.2f}\n')
    return "\n".join(out)


def forest(rng: np.random.Generator) -> str:
    out = []
    for i in range(5):
        for j in range(5):
            p = np.array([2.0 + 4.0 * i, 2.0 + 4.0 * j]) + rng.uniform(-1.0, 1.0, 2)
            if i == j:  # on the diagonal, exactly: blocks the straight start-goal segment
                p = np.array([2.0 + 4.0 * i, 2.0 + 4.0 * i])
            r = rng.uniform(0.8, 2.0)
            position = _fmt([*p, 0.0])
            scale = f"[{r:.2f}, {r:.2f}, 6.0]"
            out.append(f'[[obstacles]]\nmesh = "meshes/pillar.stl"\nposition = {position}\nscale = {scale}\n')
    return "\n".join(out)


def write(name: str, header: str, body: str) -> None:
    (HERE / f"{name}.toml").write_text(header.strip() + "\n\n" + body)


CLUTTER = """
name = "clutter"
description = "random clutter of rotated and scaled meshes (torus, cone, rock, L-block, arch) in a 10 m cube"

[robot]
shape = "sphere"
radius = 0.2
dofs = "xyz"

[space]
lower = [0.0, 0.0, 0.0]
upper = [10.0, 10.0, 10.0]

[problem]
start = [0.8, 0.8, 0.8]
goal = [9.2, 9.2, 9.2]
"""

FOREST = """
name = "forest"
description = "a forest of 25 mesh pillars under a roof in a 20 x 20 x 6 m hall"

[robot]
shape = "sphere"
radius = 0.25
dofs = "xyz"

[space]
lower = [0.0, 0.0, 0.0]
upper = [20.0, 20.0, 6.0]

[problem]
start = [0.5, 0.5, 1.0]
goal = [19.5, 19.5, 5.0]

[[obstacles]]
box = [20.0, 20.0, 0.4]
position = [10.0, 10.0, 5.8]
"""

if __name__ == "__main__":
    meshes()
    write("clutter", CLUTTER, clutter(np.random.default_rng(7)))
    write("forest", FOREST, forest(np.random.default_rng(3)))
