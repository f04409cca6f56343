"""Head-to-head of the three benchmark planners (the paper's Section 4.1).

For each scene, ``--runs`` seeded runs of IB-RRT, IKN-RRT and I-RRT* of ``--time`` seconds each,
one process per core. Prints the share of runs solved and the median time to the first path, and
the median, 90th-percentile and best cost at checkpoints through the run. The paper's findings to
look for: IB-RRT finds first paths fastest, the RRT-based planners plateau, and I-RRT*'s costs keep
falling toward the best. Run: ``python benchmarks/planners.py [--runs N] [--time S] [scene ...]``.
"""

from __future__ import annotations

import argparse
import math
import os
from concurrent.futures import ProcessPoolExecutor

import numpy as np

from oirrt3d import load_scene
from oirrt3d.planners import PLANNERS, plan


def cost_at(trace, t: float) -> float:
    best = math.inf
    for when, cost in trace:
        if when <= t:
            best = cost
    return best


def one_run(job):
    scene_name, planner, seed, time_limit = job
    result = plan(load_scene(scene_name), planner, time_limit=time_limit, seed=seed)
    return scene_name, planner, result.trace


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("scenes", nargs="*", default=["default", "forest", "windows"])
    parser.add_argument("--runs", type=int, default=10)
    parser.add_argument("--time", type=float, default=5.0)
    parser.add_argument("--workers", type=int, default=os.cpu_count() or 1)
    args = parser.parse_args()
    checkpoints = [args.time * f for f in (0.05, 0.1, 0.2, 0.5, 1.0)]
    jobs = [(s, p, seed, args.time) for s in args.scenes for p in PLANNERS for seed in range(args.runs)]
    traces: dict[tuple[str, str], list] = {}
    with ProcessPoolExecutor(args.workers) as pool:
        for scene, planner, trace in pool.map(one_run, jobs):
            traces.setdefault((scene, planner), []).append(trace)
    head = " ".join(f"{'t=' + format(t, 'g') + 's':>22s}" for t in checkpoints)
    print(f"{args.runs} runs of {args.time:g} s each")
    print("cost columns: median / 90th percentile / best (inf: some runs have no path yet)")
    for scene in args.scenes:
        print(f"\n{scene}\n{'planner':11s} {'solved':>6s} {'first s':>8s} {head}")
        for planner in PLANNERS:
            runs = traces[(scene, planner)]
            firsts = [t[0][0] if t else math.inf for t in runs]
            cells = []
            for t in checkpoints:
                costs = np.array([cost_at(tr, t) for tr in runs])
                # "higher" picks a run's value, so runs without a path yet (inf) give inf, not nan
                med, p90 = np.quantile(costs, [0.5, 0.9], method="higher")
                cells.append(f"{med:7.3f} {p90:7.3f} {costs.min():6.3f}")
            solved = np.mean(np.isfinite(firsts))
            first = np.quantile(firsts, 0.5, method="higher")
            print(f"{PLANNERS[planner]:11s} {solved:6.0%} {first:8.3f} {' '.join(f'{c:>22s}' for c in cells)}")


if __name__ == "__main__":
    main()
