"""Path optimisers on planner paths from the shipped scenes.

For each scene, paths from each of the three planners (``--runs`` seeded runs, ``--iterations``
each, no optimiser) go through the four optimisers. Prints per optimiser the median time, the
median cost reduction and the median motion checks, overall and per scene. The random shortcut
runs on its regressed time budget. Run: ``python benchmarks/optimisers.py [--runs N] [scene ...]``.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from oirrt3d import load_scene
from oirrt3d.optimisers import OPTIMISERS, optimise
from oirrt3d.planners import PLANNERS, plan


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument(
        "scenes", nargs="*", default=["default", "forest", "windows", "clutter", "ground", "piano", "Easy"]
    )
    parser.add_argument("--runs", type=int, default=3)
    parser.add_argument("--iterations", type=int, default=3000)
    args = parser.parse_args()
    rows = []  # (scene, planner, optimiser, time, reduction, checks)
    for name in args.scenes:
        scene = load_scene(name)
        for planner in PLANNERS:
            for seed in range(args.runs):
                result = plan(scene, planner, max_iterations=args.iterations, seed=seed)
                if not result.solved:
                    continue
                for opt in OPTIMISERS:
                    # a finite deadline: the random shortcut takes its regressed time budget
                    r = optimise(scene, result.path, opt, seed=seed, deadline=time.perf_counter() + 60.0)
                    rows.append((name, planner, opt, r.time, 1 - r.cost / r.input_cost, r.motion_checks))
    print(f"{len(rows) // len(OPTIMISERS)} paths; medians of time, cost reduction and motion checks")
    print(f"\n{'optimiser':10s} {'time ms':>8s} {'reduction':>9s} {'checks':>7s}   by planner (reduction)")
    for opt in OPTIMISERS:
        sel = [r for r in rows if r[2] == opt]
        by_planner = "  ".join(f"{PLANNERS[p]} {np.median([r[4] for r in sel if r[1] == p]):6.1%}" for p in PLANNERS)
        print(
            f"{opt:10s} {np.median([r[3] for r in sel]) * 1e3:8.1f} {np.median([r[4] for r in sel]):9.1%} "
            f"{np.median([r[5] for r in sel]):7.0f}   {by_planner}"
        )
    print(f"\n{'scene':10s} " + " ".join(f"{o + ' ms / red.':>22s}" for o in OPTIMISERS))
    for name in args.scenes:
        cells = []
        for opt in OPTIMISERS:
            sel = [r for r in rows if r[0] == name and r[2] == opt]
            if not sel:
                cells.append(f"{'-':>22s}")
                continue
            t, red = np.median([r[3] for r in sel]) * 1e3, np.median([r[4] for r in sel])
            cells.append(f"{t:13.1f} / {red:6.1%}")
        print(f"{name:10s} " + " ".join(cells))


if __name__ == "__main__":
    main()
