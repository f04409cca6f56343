"""A mesh robot among mesh obstacles: the cost of an iteration and the share inside FCL.

The scene is written afresh each run (so it needs no shipped files): a 0.4 m box robot (a closed
mesh, translation only) in a 10 m cube among ten closed 1.5 m mesh boxes, from one corner to the
other. Closed meshes get inside tests at every state checked (is a part wholly inside a solid?),
and those tests are numpy calls on a few points each, which is where such a scene's time went.

For IB-RRT, IKN-RRT and I-RRT*: one run of ``--iterations`` per seed (cost, microseconds per
iteration, FCL's share of the wall time), then runs of ``--time`` seconds: how many found a path
and the median time of their first one.
Run: ``python benchmarks/mesh_boxes.py [--seeds 5] [--iterations 3000] [--time 5]``.
"""

from __future__ import annotations

import argparse
import statistics
import tempfile
import time
from pathlib import Path

import numpy as np
import trimesh

from oirrt3d import load_scene
from oirrt3d.planners import plan


def write_scene(folder: Path) -> Path:
    trimesh.creation.box(extents=[1.0, 1.0, 1.0]).export(folder / "box.stl")
    trimesh.creation.box(extents=[0.4, 0.4, 0.4]).export(folder / "robot.stl")
    rng = np.random.default_rng(3)
    lines = [
        'name = "mesh_boxes"',
        'description = "a box robot among ten mesh boxes"',
        "[robot]",
        'shape = "mesh"',
        'mesh = "robot.stl"',
        'dofs = "xyz"',
        "[space]",
        "lower = [0.0, 0.0, 0.0]",
        "upper = [10.0, 10.0, 10.0]",
        "[problem]",
        "start = [0.5, 0.5, 0.5]",
        "goal = [9.5, 9.5, 9.5]",
    ]
    for p in rng.uniform(2.0, 8.0, (10, 3)):
        lines += ["[[obstacles]]", 'mesh = "box.stl"', f"position = {p.tolist()}", "scale = 1.5"]
    path = folder / "mesh_boxes.toml"
    path.write_text("\n".join(lines) + "\n")
    return path


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--seeds", type=int, default=5)
    parser.add_argument("--iterations", type=int, default=3000)
    parser.add_argument("--time", type=float, default=5.0)
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as folder:
        scene = load_scene(write_scene(Path(folder)))
    print(f"seeds 1..{args.seeds}: {args.iterations} iterations each, then {args.time:g} s runs; medians")
    print(f"{'planner':11s} {'us/iter':>8s} {'FCL share':>9s} {'cost':>8s} {'solved':>7s} {'first path s':>12s}")
    for planner in ("ib-rrt", "ikn-rrt", "i-rrt-star"):
        per_iteration, share, costs, firsts = [], [], [], []
        for seed in range(1, args.seeds + 1):
            t0 = time.perf_counter()
            r = plan(scene, planner, max_iterations=args.iterations, seed=seed)
            wall = time.perf_counter() - t0
            per_iteration.append(wall / r.stats["iterations"] * 1e6)
            share.append(r.stats["backend_time"] / wall)
            costs.append(r.cost)
            timed = plan(scene, planner, time_limit=args.time, seed=seed)
            if timed.solved:
                firsts.append(timed.first_solution_time)
        first = f"{statistics.median(firsts):.3f}" if firsts else "-"
        print(
            f"{planner:11s} {statistics.median(per_iteration):8.0f} {statistics.median(share):9.0%} "
            f"{statistics.median(costs):8.3f} {len(firsts):3d}/{args.seeds:<3d} {first:>12s}"
        )


if __name__ == "__main__":
    main()
