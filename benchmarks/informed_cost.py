"""Which cost bounds an optimised IB-RRT's search: the optimised path's (the paper) or the planner's own.

For every scene, ``--seeds`` runs of ``--time`` seconds of the optimised planner (default WP
OIB-RRT) with ``informed_cost="optimised"`` and with ``informed_cost="planner"``, seed for seed,
alternating on ``--workers`` processes so that drift on a shared machine hits both alike. Prints
per scene and bound the median cost at 1 s and at the end, the quartiles at the end, and the
median number of optimiser calls and trees per run. Both bounds give the same first path (same
seed); what differs is what the trees after it are bounded by.
Run: ``python benchmarks/informed_cost.py [--seeds 10] [--time 10] [--optimiser wrapping] [scene ...]``.
"""

from __future__ import annotations

import argparse
import math
import os
from concurrent.futures import ProcessPoolExecutor

import numpy as np

from oirrt3d.benchmark.runner import scene_for
from oirrt3d.loader import shipped_scenes
from oirrt3d.planners import plan

BOUNDS = ("optimised", "planner")


def one(job: tuple[str, str, str, str, int, float]) -> tuple[str, str, float, float, int, int]:
    scene_name, planner, optimiser, bound, seed, seconds = job
    result = plan(
        scene_for(scene_name), planner, time_limit=seconds, seed=seed, optimiser=optimiser, informed_cost=bound
    )
    at_1s = min((c for t, c in result.trace if t <= 1.0), default=math.inf)
    return scene_name, bound, at_1s, result.cost, result.stats["optimiser_calls"], result.stats["trees"]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    toml_scenes = [name for name, path in shipped_scenes().items() if path.suffix == ".toml"]
    parser.add_argument("scenes", nargs="*", default=toml_scenes)
    parser.add_argument("--seeds", type=int, default=10)
    parser.add_argument("--time", type=float, default=10.0)
    parser.add_argument("--planner", default="ib-rrt", choices=["ib-rrt", "ikn-rrt"])
    parser.add_argument("--optimiser", default="wrapping")
    parser.add_argument("--workers", type=int, default=os.cpu_count() or 1)
    args = parser.parse_args()
    jobs = [
        (s, args.planner, args.optimiser, bound, seed + 1, args.time)
        for s in args.scenes
        for seed in range(args.seeds)
        for bound in BOUNDS
    ]
    rows: dict[tuple[str, str], list[tuple[float, float, int, int]]] = {}
    with ProcessPoolExecutor(args.workers) as pool:
        for scene_name, bound, at_1s, cost, calls, trees in pool.map(one, jobs):
            rows.setdefault((scene_name, bound), []).append((at_1s, cost, calls, trees))
    print(f"{args.planner} + {args.optimiser}, {args.seeds} seeds x {args.time:g} s per scene and bound")
    print(
        f"{'scene':10s} {'bound':10s} {'@1 s':>9s} {f'@{args.time:g} s':>9s} {'quartiles':>19s}"
        f" {'opt calls':>9s} {'trees':>6s}"
    )
    for s in args.scenes:
        for bound in BOUNDS:
            r = np.array(rows[(s, bound)], dtype=float)
            q1, q3 = np.quantile(r[:, 1], [0.25, 0.75])
            print(
                f"{s:10s} {bound:10s} {np.median(r[:, 0]):9.4f} {np.median(r[:, 1]):9.4f}"
                f" {f'{q1:.4f}-{q3:.4f}':>19s} {np.median(r[:, 2]):9.1f} {np.median(r[:, 3]):6.0f}"
            )


if __name__ == "__main__":
    main()
