"""How promptly runs end: time-limit overshoot and stop() latency.

For each planner (alone and with each optimiser) on each scene, ``--runs`` runs with a time limit
of ``--time`` seconds: how far past the limit ``solve`` returned (median and worst). Then, for
each planner, how long ``solve`` took to return after ``stop()`` was called from another thread
(median and worst). The tests check that limits and stop() end runs; these are the figures.

Run: ``python benchmarks/deadlines.py [--runs 5] [--time 0.5] [scene ...]``.
"""

from __future__ import annotations

import argparse
import threading
import time

import numpy as np

from oirrt3d import load_scene
from oirrt3d.optimisers import OPTIMISERS
from oirrt3d.planners import PLANNERS, make_planner


def overshoot(scene, planner: str, optimiser: str | None, limit: float, seed: int) -> float:
    p = make_planner(scene, planner, optimiser)
    t0 = time.perf_counter()
    p.solve(time_limit=limit, seed=seed)
    return time.perf_counter() - t0 - limit


def stop_latency(scene, planner: str, seed: int, after: float) -> float:
    p = make_planner(scene, planner)
    called: list[float] = []

    def stopper() -> None:
        time.sleep(after)
        called.append(time.perf_counter())
        p.stop()

    thread = threading.Thread(target=stopper)
    thread.start()
    p.solve(time_limit=3600.0, seed=seed)
    returned = time.perf_counter()
    thread.join()
    return returned - called[0]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("scenes", nargs="*", default=["default", "Easy"])
    parser.add_argument("--runs", type=int, default=5)
    parser.add_argument("--time", type=float, default=0.5)
    args = parser.parse_args()
    print(f"time-limit overshoot, {args.runs} runs of {args.time:g} s: median / worst, ms")
    for name in args.scenes:
        scene = load_scene(name)
        for planner in PLANNERS:
            for optimiser in (None, *OPTIMISERS):
                late = [overshoot(scene, planner, optimiser, args.time, s) for s in range(args.runs)]
                label = f"{planner}{' + ' + optimiser if optimiser else ''}"
                print(f"  {name:8s} {label:22s} {1e3 * np.median(late):8.1f} {1e3 * max(late):8.1f}")
    print(f"stop() latency, {args.runs} runs: median / worst, ms")
    for name in args.scenes:
        scene = load_scene(name)
        for planner in PLANNERS:
            lag = [stop_latency(scene, planner, s, 0.3) for s in range(args.runs)]
            print(f"  {name:8s} {planner:22s} {1e3 * np.median(lag):8.1f} {1e3 * max(lag):8.1f}")


if __name__ == "__main__":
    main()
