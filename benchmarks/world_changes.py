"""What a world that changes costs: moving an obstacle, holding an object, checking a point cloud.

Prints four tables (run it with nothing else on the cores):

1. **Moving one obstacle in a 50-obstacle world**: the scene's set-up (reading the file and
   building its checker) against ``scene.world.move`` (the new checker, every other obstacle's
   geometry reused), and the first plan of a fixed number of iterations before and after; for
   the Panda among 50 boxes and for a mesh robot among 50 meshes.
2. **A held object**: the median certified segment check on panda_shelf's random short segments,
   bare and holding a rod, beside the median cost per robot part.
3. **Point clouds**: the shelf of panda_shelf scanned (points on its surfaces) at 10^4 to 10^6
   points in 1 cm cells, one obstacle each: the cells, the time to build them and the checker
   (octree and distance field), the median state check and the median and mean segment checks,
   beside the same shelf given as meshes (each check's time the least of three runs, the rows
   taken in turn segment by segment).
4. **The same shape as meshes**: the 10^5- and 10^6-point clouds against their own cells given as
   a few meshes (each board its cells' box, the floor less the self filter's hole, the cone its
   cells' boxes), in turn on every segment, and the 10^5 cells as one mesh on the first
   ``--same-shape`` segments.

Run: ``python benchmarks/world_changes.py [--segments 2000] [--iterations 300] [--same-shape 20]``.
"""

from __future__ import annotations

import argparse
import tempfile
import textwrap
import time
from pathlib import Path

import numpy as np
import trimesh

import oirrt3d
from oirrt3d.obstacles import Cells, make_mesh
from oirrt3d.pointcloud import PointCloud
from oirrt3d.world import as_pose

ROOT = Path(__file__).resolve().parent.parent
PANDA_BOXES = """
name = "panda among 50 boxes"
[robot]
shape = "urdf"
urdf = "{robots}/panda_description/urdf/panda.urdf"
srdf = "{robots}/panda_description/srdf/panda.srdf"
packages = {{ example-robot-data = "{robots}/.." }}
group = "arm"
fixed = {{ panda_finger_joint1 = 0.02 }}
[problem]
start = [0.0, -0.785398, 0.0, -2.35619, 0.0, 1.5707, 0.785398]
goal = [1.0, -0.3, 0.0, -2.0, 0.0, 1.8, 0.785398]
"""
MESH_ROBOT = """
name = "plank among 50 meshes"
[robot]
shape = "mesh"
mesh = "{meshes}/plank.stl"
dofs = "se3"
[space]
lower = [0.0, 0.0, 0.0]
upper = [20.0, 20.0, 4.0]
[problem]
start = [0.5, 0.5, 2.0, 0.0, 0.0, 0.0, 1.0]
goal = [19.5, 19.5, 2.0, 0.0, 0.0, 0.0, 1.0]
"""


def _times(fn, items) -> np.ndarray:
    times = []
    for item in items:
        t0 = time.perf_counter()
        fn(*item)
        times.append(time.perf_counter() - t0)
    return np.array(times)


def _median_seconds(fn, items) -> float:
    return float(np.median(_times(fn, items)))


def _fifty_boxes(rng: np.random.Generator) -> str:
    """50 small boxes around the Panda, out of its start and goal (kept only if both stay valid)."""
    out = []
    for i in range(50):
        r, a, z = rng.uniform(0.55, 0.95), rng.uniform(-np.pi, np.pi), rng.uniform(0.0, 1.0)
        out.append(f'[[obstacles]]\nname = "box{i}"\nbox = [0.05, 0.05, 0.05]\n'
                   f"position = [{r * np.cos(a):.4f}, {r * np.sin(a):.4f}, {z:.4f}]\n")  # fmt: skip
    return "\n".join(out)


def _fifty_meshes(rng: np.random.Generator) -> str:
    out = []
    for i in range(50):
        x, y = rng.uniform(2.0, 18.0, 2)
        out.append(f'[[obstacles]]\nname = "pillar{i}"\nmesh = "{ROOT}/scenes/meshes/pillar.stl"\n'
                   f"position = [{x:.3f}, {y:.3f}, 0.0]\nscale = 0.5\n")  # fmt: skip
    return "\n".join(out)


def moving(iterations: int) -> None:
    rng = np.random.default_rng(0)
    robots = ROOT / "scenes" / "robots"
    cases = [
        ("Panda, 50 boxes", PANDA_BOXES.format(robots=robots) + _fifty_boxes(rng), "box7", [0.0, 0.0, 0.03]),
        ("plank (mesh), 50 meshes", MESH_ROBOT.format(meshes=ROOT / "scenes" / "meshes") + _fifty_meshes(rng),
         "pillar7", [0.3, 0.0, 0.0]),
    ]  # fmt: skip
    print("| world | set-up (load + checker) | move one obstacle | move / set-up | first plan before | after |")
    print("| --- | --- | --- | --- | --- | --- |")
    with tempfile.TemporaryDirectory() as folder:
        for label, text, name, shift in cases:
            path = Path(folder) / "scene.toml"
            path.write_text(textwrap.dedent(text))
            t0 = time.perf_counter()
            scene = oirrt3d.load_scene(path, validate=False)
            setup = time.perf_counter() - t0
            t0 = time.perf_counter()
            before = oirrt3d.plan(scene, max_iterations=iterations, seed=0)
            plan_before = time.perf_counter() - t0
            moves = []
            for k in range(5):  # back and forth: each move a new checker
                target = scene.world.pose(name) @ as_pose(np.array(shift) * (1 if k % 2 == 0 else -1))
                t0 = time.perf_counter()
                scene.world.move(name, target)
                moves.append(time.perf_counter() - t0)
            move = float(np.median(moves))
            t0 = time.perf_counter()
            after = oirrt3d.plan(scene, max_iterations=iterations, seed=0)
            plan_after = time.perf_counter() - t0
            print(f"| {label} | {setup * 1e3:.0f} ms | {move * 1e3:.1f} ms | {100 * move / setup:.1f} % | "
                  f"{plan_before * 1e3:.0f} ms ({'solved' if before.solved else 'unsolved'}) | "
                  f"{plan_after * 1e3:.0f} ms ({'solved' if after.solved else 'unsolved'}) |")  # fmt: skip


def _segments(scene, count: int, rng: np.random.Generator) -> list[tuple[np.ndarray, np.ndarray]]:
    out: list[tuple[np.ndarray, np.ndarray]] = []
    while len(out) < count:
        a = scene.space.sample_uniform(rng, 1)[0]
        b = scene.space.interpolate(a, scene.space.sample_uniform(rng, 1)[0], 0.1)
        if scene.checker.is_valid(a) and scene.checker.is_valid(b):
            out.append((a, b))
    return out


def holding(count: int) -> None:
    scene = oirrt3d.load_scene("panda_shelf")
    rng = np.random.default_rng(1)
    segments = _segments(scene, count, rng)
    bare = _median_seconds(scene.checker.check_motion, segments)
    parts = len(scene.robot.parts)
    scene.attach(("box", (0.03, 0.03, 0.2)), pose=[0, 0, 0.05], name="rod",
                 touch_links=["panda_leftfinger", "panda_rightfinger"])  # fmt: skip
    held = _median_seconds(scene.checker.check_motion, segments)
    print("| panda_shelf, random short segments | median certified segment check | parts |")
    print("| --- | --- | --- |")
    print(f"| bare | {bare * 1e6:.0f} µs | {parts} |")
    print(f"| holding a rod | {held * 1e6:.0f} µs | {len(scene.robot.parts)} |")
    print(f"| added | {(held - bare) * 1e6:+.0f} µs; bare cost per part {bare / parts * 1e6:.0f} µs | |")


def _interleaved(checks: list, items: list, rounds: int = 3) -> list[np.ndarray]:
    """Each check's time on each item, the least of ``rounds``, taking the checks in turn item by
    item: on a shared machine the rows then see the same moments, and the least of a few runs
    drops most of the noise.
    """
    best = [np.full(len(items), np.inf) for _ in checks]
    for _ in range(rounds):
        for j, item in enumerate(items):
            for times, check in zip(best, checks, strict=True):
                t0 = time.perf_counter()
                check(*item)
                times[j] = min(times[j], time.perf_counter() - t0)
    return best


def clouds(count: int, same: int) -> None:
    base = oirrt3d.load_scene("panda_shelf")
    surfaces = trimesh.util.concatenate([o.mesh for o in base.obstacles])
    rng = np.random.default_rng(2)
    segments = _segments(base, count, rng)
    states = [s[:1] for s in segments]
    meshes = [make_mesh(o.mesh, np.eye(3), np.zeros(3), 1.0, bool(o.mesh.is_watertight), o.label, o.key)
              for o in base.obstacles]  # fmt: skip
    rows = [("the shelf as meshes", meshes, None)]
    scans = {}
    for n in (10_000, 100_000, 1_000_000):
        scans[n], _ = trimesh.sample.sample_surface(surfaces, n, seed=n)
        # the self filter takes out the floor's cells under the robot's base, which stands on it
        rows.append((f"{n:.0e} points, 1 cm cells", None, PointCloud(scans[n], 0.01)))
    scenes, builds = [], []
    for _, obstacles, cloud in rows:
        scene = oirrt3d.load_scene("panda_shelf")
        t0 = time.perf_counter()
        for name in scene.world.names():
            scene.world.remove(name)
        if cloud is not None:
            scene.world.add("scan", cloud)
        else:
            scene.replace_obstacles(obstacles)
        builds.append(time.perf_counter() - t0)
        scene.checker.check_motion(*segments[0])  # compiled kernels loaded before the clock runs
        scenes.append(scene)
    state_times = _interleaved([s.checker.is_valid for s in scenes], states)
    segment_times = _interleaved([s.checker.check_motion for s in scenes], segments)
    print("| obstacles | cells | build (cells + checker) | median state check | median segment check "
          "| mean segment check | median, mean / the meshes' | segments free |")  # fmt: skip
    print("| --- | --- | --- | --- | --- | --- | --- | --- |")
    meshes_median, meshes_mean = np.median(segment_times[0]), segment_times[0].mean()
    for (label, _, cloud), scene, build, state, times in zip(rows, scenes, builds, state_times, segment_times,
                                                             strict=True):  # fmt: skip
        free = sum(scene.checker.check_motion(a, b) for a, b in segments)
        cells = len(scene.obstacles[0].cells) if cloud is not None else "-"
        median, mean = np.median(times), times.mean()
        print(f"| {label} | {cells} | {build:.2f} s | {np.median(state) * 1e6:.0f} µs | {median * 1e6:.0f} µs "
              f"| {mean * 1e6:.0f} µs | {median / meshes_median:.2f}, {mean / meshes_mean:.2f} "
              f"| {free} of {len(segments)} |")  # fmt: skip
    same_shape({n: (scenes[i], scans[n]) for i, n in ((2, 100_000), (3, 1_000_000))}, segments, same)


def _box(lower: np.ndarray, upper: np.ndarray) -> trimesh.Trimesh:
    box = trimesh.creation.box(extents=upper - lower)
    box.apply_translation(0.5 * (lower + upper))
    return box


def _cells_as_meshes(scene, points: np.ndarray) -> list:
    """The cloud's own cells as a few meshes, the shelf's obstacles where they were: each board
    its cells' box, the floor its cells' box less the hole the self filter left under the base
    (four boxes), the cone its cells' merged boxes. Each cell goes to the first obstacle its cube
    touches; a board's hollow between its two faces' cells is filled, which no distance from
    outside sees.
    """
    cells = scene.obstacles[0].cells
    unfiltered = oirrt3d.load_scene("panda_shelf")
    for name in unfiltered.world.names():
        unfiltered.world.remove(name)
    unfiltered.world.add("scan", PointCloud(points, cells.resolution, self_filter=False))
    kept = {tuple(k) for k in cells.keys.tolist()}
    hole = np.array([k for k in unfiltered.obstacles[0].cells.keys.tolist() if tuple(k) not in kept])
    lower = cells.keys * cells.resolution
    upper = lower + cells.resolution
    left = np.ones(len(lower), dtype=bool)
    meshes = []
    for i, o in enumerate(oirrt3d.load_scene("panda_shelf").obstacles):
        lo, hi = o.mesh.bounds
        mine = left & np.all((upper > lo - 1e-9) & (lower < hi + 1e-9), axis=1)
        left &= ~mine
        a, b = lower[mine].min(axis=0), upper[mine].max(axis=0)
        if i == 0:
            h0, h1 = hole.min(axis=0) * cells.resolution, (hole.max(axis=0) + 1) * cells.resolution
            pieces = [_box(a, np.r_[h0[0], b[1:]]), _box(np.r_[h1[0], a[1:]], b),
                      _box(np.r_[h0[0], a[1:]], np.r_[h1[0], h0[1], b[2]]),
                      _box(np.r_[h0[0], h1[1], a[2]], np.r_[h1[0], b[1:]])]  # fmt: skip
        elif o.mesh.is_watertight and len(o.mesh.faces) > 12:
            pieces = [Cells(cells.keys[mine], cells.resolution).mesh()]
        else:
            pieces = [_box(a, b)]
        for j, piece in enumerate(pieces):
            meshes.append(make_mesh(piece, np.eye(3), np.zeros(3), 1.0, True, f"{o.label} cells {j}", f"{o.key}/{j}"))
    assert not left.any(), "every cell belongs to one of the shelf's obstacles"
    return meshes


def same_shape(clouds: dict, segments: list[tuple[np.ndarray, np.ndarray]], same: int) -> None:
    """Each cloud (``{points: (scene, (n, 3) points)}``) against the same cells given as meshes:
    as a few (:func:`_cells_as_meshes`), timed in turn with the cloud on every segment; and the
    10^5-point cloud's as one (their merged boxes' surfaces, as a user who meshed the scan would
    load it) on the first ``same`` segments: a mesh of that many triangles checks in seconds.
    """
    print()
    print("| cells | as | triangles | build | segments | median segment check | mean segment check "
          "| median, mean / the cloud's | segments free |")  # fmt: skip
    print("| --- | --- | --- | --- | --- | --- | --- | --- | --- |")
    for n, (cloud, points) in clouds.items():
        few, meshes = oirrt3d.load_scene("panda_shelf"), _cells_as_meshes(cloud, points)
        t0 = time.perf_counter()
        few.replace_obstacles(meshes)
        few_build = time.perf_counter() - t0
        few.checker.check_motion(*segments[0])
        times = _interleaved([cloud.checker.check_motion, few.checker.check_motion], segments)
        rows = [("the cloud", cloud, "-", "(above)", segments, times[0]),
                ("a few meshes", few, sum(len(m.mesh.faces) for m in few.obstacles), f"{few_build:.2f} s", segments,
                 times[1])]  # fmt: skip
        if n == 100_000:
            o, one = cloud.obstacles[0], oirrt3d.load_scene("panda_shelf")
            t0 = time.perf_counter()
            one.replace_obstacles([make_mesh(o.cells.mesh(), o.rotation, o.position, 1.0, True, "scan", "scan")])
            one_build = time.perf_counter() - t0
            rows.append(("one mesh", one, len(one.obstacles[0].mesh.faces), f"{one_build:.2f} s", segments[:same],
                         _times(one.checker.check_motion, segments[:same])))  # fmt: skip
        for label, scene, triangles, built_in, items, t in rows:
            free = sum(scene.checker.check_motion(a, b) for a, b in items)
            base = times[0][: len(items)]
            print(f"| {n:.0e} points | {label} | {triangles} | {built_in} | {len(items)} "
                  f"| {np.median(t) * 1e6:.0f} µs | {t.mean() * 1e6:.0f} µs "
                  f"| {np.median(t) / np.median(base):.2f}, {t.mean() / base.mean():.2f} "
                  f"| {free} of {len(items)} |")  # fmt: skip


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--segments", type=int, default=2000, help="random segments per figure")
    parser.add_argument("--iterations", type=int, default=300, help="iterations of each plan")
    parser.add_argument("--same-shape", type=int, default=20, help="segments of the cloud against its cells as a mesh")
    args = parser.parse_args()
    moving(args.iterations)
    print()
    holding(args.segments)
    print()
    clouds(args.segments, args.same_shape)


if __name__ == "__main__":
    main()
