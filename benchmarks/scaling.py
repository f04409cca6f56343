"""How I-RRT* scales with its tree: iterations per second at 1k and at 100k nodes, and bytes per node.

The problem (n = 3) keeps the tree growing: the goal sits inside a closed box, so no path exists,
nothing is pruned and the informed set stays the whole space, while a few pillars keep the collision
checks real. The rate at N nodes is measured over the iterations that take the tree from N to
1.25 N nodes (progress reports every 5 ms). Memory per node is the tree's allocated arrays and
nearest-neighbour index divided by its nodes, and the growth of the process's resident memory
between 1k and 100k nodes divided by the nodes added.

Run: ``python benchmarks/scaling.py [--nodes 100000] [--seeds 3]``. Target: the rate at 100k is at
least half of that at 1k, and under 200 bytes per node.
"""

from __future__ import annotations

import argparse
import os
import tempfile
import time
from pathlib import Path

import numpy as np

from oirrt3d import load_scene
from oirrt3d.planners import make_planner

SCENE = """
name = "scaling"
description = "the goal shut inside a box: the tree grows until stopped"
[robot]
shape = "sphere"
radius = 0.05
dofs = "xyz"
[space]
lower = [0.0, 0.0, 0.0]
upper = [10.0, 10.0, 10.0]
[problem]
start = [1.0, 1.0, 1.0]
goal = [8.0, 8.0, 8.0]
"""
# A closed shell of six slabs around the goal, and four pillars.
SHELL = [((8.0, 8.0, 7.0), (2.2, 2.2, 0.2)), ((8.0, 8.0, 9.0), (2.2, 2.2, 0.2)),
         ((7.0, 8.0, 8.0), (0.2, 2.2, 2.2)), ((9.0, 8.0, 8.0), (0.2, 2.2, 2.2)),
         ((8.0, 7.0, 8.0), (2.2, 0.2, 2.2)), ((8.0, 9.0, 8.0), (2.2, 0.2, 2.2))]  # fmt: skip
PILLARS = [(3.0, 3.0), (3.0, 7.0), (7.0, 3.0), (5.0, 5.0)]


def scene_text() -> str:
    parts = [SCENE]
    for (x, y, z), (sx, sy, sz) in SHELL:
        parts.append(f"[[obstacles]]\nbox = [{sx}, {sy}, {sz}]\nposition = [{x}, {y}, {z}]\n")
    for x, y in PILLARS:
        parts.append(f"[[obstacles]]\ncylinder = [0.4, 10.0]\nposition = [{x}, {y}, 5.0]\n")
    return "\n".join(parts)


def rss_bytes() -> int:
    with open("/proc/self/statm") as f:
        return int(f.read().split()[1]) * os.sysconf("SC_PAGE_SIZE")


def one_run(scene, nodes: int, seed: int) -> dict[str, float]:
    planner = make_planner(scene, "i-rrt-star")
    reports: list[tuple[float, int, int]] = []
    memory: dict[int, int] = {}
    checkpoints = [1000, nodes]

    def progress(p) -> None:
        reports.append((p.elapsed, p.iterations, p.nodes))
        for c in checkpoints:
            if p.nodes >= c and c not in memory:
                memory[c] = rss_bytes()
        if p.nodes >= 1.25 * nodes:
            planner.stop()

    t0 = time.perf_counter()
    planner.solve(time_limit=3600.0, seed=seed, progress=progress, progress_interval=0.005, snapshot_interval=1e9)
    wall = time.perf_counter() - t0
    tree = planner.tree

    def rate(n: int) -> float:
        a = next(r for r in reports if r[2] >= n)
        b = next(r for r in reports if r[2] >= 1.25 * n)
        return (b[1] - a[1]) / (b[0] - a[0])

    return {
        "rate_1k": rate(1000),
        "rate_big": rate(nodes),
        "bytes_per_node": tree.nbytes() / len(tree),
        "rss_per_node": (memory[nodes] - memory[1000]) / (nodes - 1000),
        "nodes": len(tree),
        "wall": wall,
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--nodes", type=int, default=100_000)
    parser.add_argument("--seeds", type=int, default=3)
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "scaling.toml"
        path.write_text(scene_text())
        scene = load_scene(path)
    runs = [one_run(scene, args.nodes, seed) for seed in range(args.seeds)]
    big = f"{args.nodes // 1000}k"
    print(f"I-RRT*, n = 3, goal unreachable; {args.seeds} seeds, medians")
    print(f"{'':24s} {'median':>10s}   per seed")
    rows = [
        ("iterations/s at 1k", "rate_1k", "{:.0f}"),
        (f"iterations/s at {big}", "rate_big", "{:.0f}"),
        ("bytes/node (arrays)", "bytes_per_node", "{:.0f}"),
        ("bytes/node (RSS growth)", "rss_per_node", "{:.0f}"),
        ("seconds to grow", "wall", "{:.1f}"),
    ]
    for label, key, fmt in rows:
        values = [r[key] for r in runs]
        print(f"{label:24s} {fmt.format(float(np.median(values))):>10s}   " + " ".join(fmt.format(v) for v in values))
    ratio = float(np.median([r["rate_big"] / r["rate_1k"] for r in runs]))
    print(f"rate at {big} / rate at 1k: {ratio:.2f} (target >= 0.5)")


if __name__ == "__main__":
    main()
