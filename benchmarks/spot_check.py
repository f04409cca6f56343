"""Spot check of the side-by-side study: the default planner's median cost at 1 s and 10 s.

Runs WP OIB-RRT with ``first_tree="connect"`` and ``informed_cost="planner"`` (the default
planner, the study's best of ours) for ``--time`` seconds on seeds ``--first`` .. ``--first +
--seeds - 1`` on each scene, two runs at a time, and prints each scene's median cost at 1 s and at
the time limit next to OMPL's best median from the committed study
(docs/results/vs-ompl/summary.md), so a code change can be checked against the study in minutes
rather than hours. Costs at a time come from each run's exact trace.

Run: ``python benchmarks/spot_check.py [--seeds 20] [--first 1000] [--time 10] [scene ...]``.
"""

from __future__ import annotations

import argparse
import math
import os
from concurrent.futures import ProcessPoolExecutor

import numpy as np

from oirrt3d import load_scene, plan
from oirrt3d.results import cost_at

# OMPL's best median cost in the committed study (20 runs x 10 s): at 1 s and at 10 s.
OMPL_BEST = {
    "default": (9.9701, 9.9429),
    "forest": (27.53, 27.506),
    "clutter": (14.711, 14.707),
    "ground": (24.589, 24.492),
    "windows": (14.316, 14.316),
    "trap": (12.104, 11.879),
    "maze": (36.837, 35.936),
    "piano": (7.2316, 6.8376),
}
_SCENES: dict = {}


def one(job: tuple[str, int, float]) -> tuple[str, float, float]:
    name, seed, limit = job
    if name not in _SCENES:
        _SCENES[name] = load_scene(name)
    result = plan(
        _SCENES[name],
        "ib-rrt",
        optimiser="wrapping",
        first_tree="connect",
        informed_cost="planner",
        time_limit=limit,
        seed=seed,
    )
    return name, cost_at(result.trace, 1.0), cost_at(result.trace, limit)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("scenes", nargs="*", default=["forest", "clutter", "ground"])
    parser.add_argument("--seeds", type=int, default=20)
    parser.add_argument("--first", type=int, default=1000)
    parser.add_argument("--time", type=float, default=10.0)
    parser.add_argument("--workers", type=int, default=os.cpu_count() or 1)
    args = parser.parse_args()
    jobs = [(s, seed, args.time) for seed in range(args.first, args.first + args.seeds) for s in args.scenes]
    out: dict[str, list[tuple[float, float]]] = {}
    with ProcessPoolExecutor(args.workers) as pool:
        for name, early, late in pool.map(one, jobs):
            out.setdefault(name, []).append((early, late))
    print(f"WP OIB-RRT (connect, planner cost), seeds {args.first}-{args.first + args.seeds - 1}, {args.time:g} s")
    print(f"{'scene':10s} {'@1 s':>10s} {'OMPL @1 s':>10s} {f'@{args.time:g} s':>10s} {'OMPL @10 s':>11s}")
    for name in args.scenes:
        early, late = (np.median([r[i] for r in out[name]]) for i in (0, 1))
        ompl = OMPL_BEST.get(name, (math.nan, math.nan))
        print(f"{name:10s} {early:10.4f} {ompl[0]:10.4f} {late:10.4f} {ompl[1]:11.4f}")


if __name__ == "__main__":
    main()
