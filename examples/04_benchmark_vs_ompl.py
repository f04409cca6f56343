"""A small benchmark against OMPL: the default planner, IB-RRT and two of OMPL's planners.

Writes a benchmark file into a temporary folder, runs it (one process per core, results in a
Planner Arena database: open it with ``plannerarena`` to browse), and prints each planner's
median cost at the time limit. The same certified checker, cost and time limit serve both sides.
Needs the ``[bench]`` extra (OMPL 2.0.1).

Run: ``python examples/04_benchmark_vs_ompl.py [--seconds 2] [--runs 3] [--keep results.db]``.
"""

import argparse
import shutil
import sqlite3
import tempfile
from pathlib import Path

import numpy as np

from oirrt3d.benchmark.config import load_config
from oirrt3d.benchmark.runner import run_benchmark

CONFIG = """
name = "example"
time_limit = {seconds}
runs = {runs}
scenes = ["default", "windows"]

[[planners]]
planner = "ib-rrt"
optimiser = "wrapping"
name = "default planner"
options = {{ first_tree = "connect", informed_cost = "planner" }}

[[planners]]
planner = "ib-rrt"

[[planners]]
planner = "ompl:InformedRRTstar"

[[planners]]
planner = "ompl:RRTConnect"
"""

parser = argparse.ArgumentParser(description=__doc__)
parser.add_argument("--seconds", type=float, default=2.0, help="time limit of each run")
parser.add_argument("--runs", type=int, default=3, help="runs per planner and scene")
parser.add_argument("--keep", help="copy the results database here")
args = parser.parse_args()

with tempfile.TemporaryDirectory() as folder:
    config_file, db = Path(folder) / "example.toml", Path(folder) / "example.db"
    config_file.write_text(CONFIG.format(seconds=args.seconds, runs=args.runs))
    counts = run_benchmark(load_config(config_file), str(db), quiet=True)
    print(f"{counts['done']} runs, {counts['failed']} failed")
    with sqlite3.connect(db) as conn:
        rows = conn.execute(
            "SELECT e.name, c.name, r.best_cost FROM runs r JOIN experiments e ON e.id = r.experimentid"
            " JOIN plannerConfigs c ON c.id = r.plannerid"
        ).fetchall()
    costs: dict = {}
    for experiment, planner, cost in rows:
        costs.setdefault(experiment, {}).setdefault(planner, []).append(np.inf if cost is None else cost)
    for experiment, planners in costs.items():
        print(experiment)
        for planner, values in planners.items():
            print(f"  {planner:22s} median cost at {args.seconds:g} s: {np.median(values):.4f}")
    if args.keep:
        shutil.copy(db, args.keep)
        print(f"kept {args.keep}")
