"""The first path from each first tree: the plain and the lazy RRT-Connect (and the one tree).

For every problem, ``--seeds`` runs of IB-RRT per ``first_tree`` (and, with ``--greedy-after N``,
per ``first_tree`` with ``first_greedy_after=N`` as well; with ``--lazy-depths K ...``, each lazy
variant at each ``first_lazy_depth``), each stopped at its first path
(``solve(stop_when_solved=True)``) or at ``--limit`` seconds. The runs of the variants alternate
over ``--workers`` processes, so drift on a shared machine hits them alike. Problems are OMPL.app's
SE(3) ones by default (each worker loads a scene once).

Prints per problem and variant: paths found, the median first-path time (unsolved runs count as
infinite), each seed's time, and per run the median motion checks, state checks, lazy cuts and
iterations per second.
Run: ``python benchmarks/first_tree.py [problem ...] [--seeds 4] [--first-seed 1] [--limit 20]
[--trees connect lazy-connect] [--greedy-after 3000] [--lazy-depths 1 6]``.
"""

from __future__ import annotations

import argparse
import math
import os
from concurrent.futures import ProcessPoolExecutor

import numpy as np

from oirrt3d.benchmark.report import run_median
from oirrt3d.benchmark.runner import scene_for
from oirrt3d.planners import make_planner
from oirrt3d.planners.first_path import FIRST_TREES

PROBLEMS = ("Home", "Apartment", "cubicles", "Easy", "alpha-1.5")


Variant = tuple[str, int | None, int]  # first_tree, first_greedy_after, first_lazy_depth


def label(variant: Variant) -> str:
    tree, after, depth = variant
    name = tree if depth == 1 else f"{tree} to depth {depth}"
    return name if after is None else f"{name} greedy after {after}"


def one(job: tuple[str, Variant, int, float]) -> tuple[str, Variant, int, float, dict[str, float]]:
    problem, variant, seed, limit = job
    tree, after, depth = variant
    planner = make_planner(
        scene_for(problem), "ib-rrt", first_tree=tree, first_greedy_after=after, first_lazy_depth=depth
    )
    result = planner.solve(time_limit=limit, seed=seed, stop_when_solved=True)
    return problem, variant, seed, result.first_solution_time, result.stats


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("problems", nargs="*", default=list(PROBLEMS))
    parser.add_argument("--seeds", type=int, default=4)
    parser.add_argument("--first-seed", type=int, default=1)
    parser.add_argument("--limit", type=float, default=20.0, help="seconds before a run counts as unsolved")
    parser.add_argument("--trees", nargs="+", default=["connect", "lazy-connect"], choices=FIRST_TREES)
    parser.add_argument(
        "--greedy-after", nargs="+", type=int, default=[], metavar="N", help="also each RRT-Connect tree with this"
    )
    parser.add_argument(
        "--lazy-depths", nargs="+", type=int, default=[1], metavar="K", help="each lazy tree at these first_lazy_depth"
    )
    parser.add_argument("--workers", type=int, default=os.cpu_count() or 1)
    args = parser.parse_args()
    plain: list[tuple[str, int | None]] = [(t, None) for t in args.trees]
    plain += [(t, n) for t in args.trees if t != "rrt" for n in args.greedy_after]
    variants: list[Variant] = [(t, n, k) for t, n in plain for k in (args.lazy_depths if t == "lazy-connect" else [1])]
    seeds = range(args.first_seed, args.first_seed + args.seeds)
    jobs = [(p, v, seed, args.limit) for p in args.problems for seed in seeds for v in variants]
    runs: dict[tuple[str, Variant], list[tuple[int, float, dict[str, float]]]] = {}
    with ProcessPoolExecutor(args.workers) as pool:
        for problem, tree, seed, first, stats in pool.map(one, jobs):
            runs.setdefault((problem, tree), []).append((seed, first, stats))
    print(f"IB-RRT's first path, {args.seeds} seeds, limit {args.limit:g} s (unsolved count as inf)")
    print(
        f"{'problem':10s} {'first tree':40s} {'solved':>7s} {'median s':>9s} {'motion chk':>11s}"
        f" {'state chk':>10s} {'cuts':>5s} {'it/s':>6s}  seeds' times"
    )
    for problem in args.problems:
        for tree in variants:
            rows = sorted(runs[(problem, tree)], key=lambda r: r[0])
            times = [t for _, t, _ in rows]
            stats = [s for _, _, s in rows]
            motion, state, cuts = (
                np.median([s[k] for s in stats]) for k in ("motion_checks", "state_checks", "lazy_cuts")
            )
            rate = np.median([s["iterations"] / s["time"] for s in stats])
            solved = sum(math.isfinite(t) for t in times)
            seeds = " ".join("-" if not math.isfinite(t) else f"{t:.2f}" for t in times)
            print(
                f"{problem:10s} {label(tree):40s} {f'{solved}/{len(rows)}':>7s} {float(run_median(times)):9.2f}"
                f" {motion:11.0f} {state:10.0f} {cuts:5.0f} {rate:6.0f}  {seeds}"
            )


if __name__ == "__main__":
    main()
