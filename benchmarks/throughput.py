"""Benchmark throughput: runs per hour with 1 and W local workers, and the Dask path's overhead.

The same small benchmark (``--runs`` runs of IB-RRT and I-RRT* on the default scene, ``--time``
seconds each, into a fresh database each time) runs three ways: one local process, W local
processes, and a Dask ``LocalCluster`` of W single-threaded worker processes, started before the
clock so that only per-run costs count. Targets: W-worker throughput at least 0.9 W times the
one-worker throughput, and the Dask path within 5 % of the local pool.

Run: ``python benchmarks/throughput.py [--runs 12] [--time 1] [--workers 2]``.
"""

from __future__ import annotations

import argparse
import os
import tempfile
import time
from pathlib import Path

from oirrt3d.benchmark.config import load_config
from oirrt3d.benchmark.runner import run_benchmark

CONFIG = """
name = "throughput"
time_limit = {time}
runs = {runs}
seed = 1
scenes = ["default"]
[[planners]]
planner = "ib-rrt"
[[planners]]
planner = "i-rrt-star"
"""


def timed(config, folder: Path, tag: str, **how) -> float:
    t0 = time.perf_counter()
    counts = run_benchmark(config, str(folder / f"{tag}.db"), quiet=True, **how)
    wall = time.perf_counter() - t0
    if counts["failed"] or counts["done"] != counts["runs"]:
        raise SystemExit(f"{tag}: {counts}")
    return wall


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--runs", type=int, default=12, help="runs per planner")
    parser.add_argument("--time", type=float, default=1.0, help="seconds per run")
    parser.add_argument("--workers", type=int, default=os.cpu_count() or 1)
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        path = folder / "throughput.toml"
        path.write_text(CONFIG.format(time=args.time, runs=args.runs))
        config = load_config(path)
        total = 2 * args.runs
        one = timed(config, folder, "one", workers=1)
        many = timed(config, folder, "many", workers=args.workers)
        from dask.distributed import LocalCluster

        with LocalCluster(n_workers=args.workers, threads_per_worker=1, processes=True) as cluster:
            dask = timed(config, folder, "dask", scheduler=cluster.scheduler_address)
    per_hour = {k: 3600.0 * total / v for k, v in (("one", one), ("many", many), ("dask", dask))}
    w = args.workers
    print(f"{total} runs of {args.time:g} s (IB-RRT and I-RRT* on default)")
    print(f"{'how':26s} {'wall s':>8s} {'runs/hour':>10s}")
    print(f"{'1 local worker':26s} {one:8.1f} {per_hour['one']:10.0f}")
    print(f"{f'{w} local workers':26s} {many:8.1f} {per_hour['many']:10.0f}")
    print(f"{f'Dask, {w} worker processes':26s} {dask:8.1f} {per_hour['dask']:10.0f}")
    print(f"speed-up with {w} workers: {per_hour['many'] / per_hour['one']:.2f} (target >= {0.9 * w:.1f})")
    print(f"Dask overhead: {100 * (dask / many - 1):+.1f} % of the local pool's wall time (target <= 5 %)")


if __name__ == "__main__":
    main()
