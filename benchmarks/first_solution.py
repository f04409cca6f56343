"""Time to the first solution: our IB-RRT against OMPL's RRT, side by side, same checker.

For every scene, ``--seeds`` runs of each, each stopped at its first path: IB-RRT through
``solve(stop_when_solved=True)``, OMPL's unidirectional ``RRT`` (whose ``solve`` returns at its
first path) with the same goal bias (0.05) and range (our step: 10 % of the weighted diagonal,
in OMPL's weighted coordinates), through the benchmark's OMPL harness and our certified checker.
Both clocks start when planning starts (OMPL's setup excluded). Runs alternate between the two
planners on ``--workers`` processes, so drift on a shared machine hits both alike.

Prints per scene the median first-solution time of each, their ratio (target <= 1.0) with a 95 %
bootstrap interval (``oirrt3d.benchmark.report.median_ratio_interval``; first-solution times are
heavy-tailed, so 30 seeds leave a wide interval), the solved counts, the median per-run
segment checks, and the time per segment check (all solved runs' time over all their checks):
the two run the same algorithm, so this is the cost per iteration, free of the spread in how many
iterations a seed needs. Needs ``pip install ompl==2.0.1``.
Run: ``python benchmarks/first_solution.py [--seeds 30] [--limit 10] [scene ...]``.
"""

from __future__ import annotations

import argparse
import math
import os
from concurrent.futures import ProcessPoolExecutor

import numpy as np

from oirrt3d.benchmark.config import PlannerEntry
from oirrt3d.benchmark.ompl_harness import run_ompl
from oirrt3d.benchmark.report import median_ratio_interval, run_median
from oirrt3d.benchmark.runner import Job, scene_for
from oirrt3d.loader import shipped_scenes
from oirrt3d.planners import make_planner
from oirrt3d.planners.base import default_step

GOAL_BIAS = 0.05


def ours(scene_name: str, seed: int, limit: float) -> tuple[float, int]:
    scene = scene_for(scene_name)
    planner = make_planner(scene, "ib-rrt", goal_bias=GOAL_BIAS)
    result = planner.solve(time_limit=limit, seed=seed, stop_when_solved=True)
    return result.first_solution_time, int(result.stats["motion_checks"])


def theirs(scene_name: str, seed: int, limit: float) -> tuple[float, int]:
    scene = scene_for(scene_name)
    entry = PlannerEntry(
        "ompl:RRT", None, "RRT", options={"range": default_step(scene.problem), "goal_bias": GOAL_BIAS}
    )
    record = run_ompl(Job(scene_name, scene_name, entry, seed, seed, limit, 10.0))
    return record.values["first_solution_time"], int(record.values["edge_collision_checks"])


def one(job: tuple[str, str, int, float]) -> tuple[str, str, float, int]:
    who, scene_name, seed, limit = job
    first, checks = (ours if who == "IB-RRT" else theirs)(scene_name, seed + 1, limit)
    return who, scene_name, first, checks


def _us_per_check(runs: list[tuple[float, int]]) -> float:
    solved = [(t, c) for t, c in runs if math.isfinite(t)]
    return 1e6 * sum(t for t, _ in solved) / max(1, sum(c for _, c in solved))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    toml_scenes = [name for name, path in shipped_scenes().items() if path.suffix == ".toml"]
    parser.add_argument("scenes", nargs="*", default=toml_scenes)
    parser.add_argument("--seeds", type=int, default=30)
    parser.add_argument("--limit", type=float, default=10.0, help="seconds before a run counts as unsolved")
    parser.add_argument("--workers", type=int, default=os.cpu_count() or 1)
    args = parser.parse_args()
    jobs = [(who, s, seed, args.limit) for s in args.scenes for seed in range(args.seeds) for who in ("IB-RRT", "RRT")]
    results: dict[tuple[str, str], list[tuple[float, int]]] = {}
    with ProcessPoolExecutor(args.workers) as pool:
        for who, scene_name, first, checks in pool.map(one, jobs):
            results.setdefault((scene_name, who), []).append((first, checks))
    print(f"first-solution time, {args.seeds} seeds per scene, limit {args.limit:g} s (unsolved count as inf)")
    print(
        f"{'scene':10s} {'IB-RRT s':>10s} {'RRT s':>10s} {'ratio':>7s} {'95 % interval':>15s}"
        f" {'solved':>9s} {'checks':>13s} {'us/chk':>7s} {'(OMPL)':>7s}"
    )
    ratios = []
    rng = np.random.default_rng(0)
    for s in args.scenes:
        a, b = results[(s, "IB-RRT")], results[(s, "RRT")]
        ta, tb = (float(run_median([x for x, _ in r])) for r in (a, b))
        ratio = ta / tb if math.isfinite(tb) and tb > 0 else math.nan
        ratios.append(ratio)
        lo, hi = median_ratio_interval(np.array([x for x, _ in a]), np.array([x for x, _ in b]), rng)
        solved = f"{sum(math.isfinite(x) for x, _ in a)}/{sum(math.isfinite(x) for x, _ in b)}"
        checks = f"{np.median([c for _, c in a]):.0f}/{np.median([c for _, c in b]):.0f}"
        per_check = [_us_per_check(r) for r in (a, b)]
        print(
            f"{s:10s} {ta:10.4f} {tb:10.4f} {ratio:7.2f} {f'{lo:.2f}-{hi:.2f}':>15s} {solved:>9s} {checks:>13s}"
            f" {per_check[0]:7.1f} {per_check[1]:7.1f}"
        )
    print(f"worst ratio {max(ratios):.2f}, geometric mean {math.exp(np.mean(np.log(ratios))):.2f} (target <= 1.0)")


if __name__ == "__main__":
    main()
