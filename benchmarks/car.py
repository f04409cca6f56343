"""How fast the car-like robots plan, with and without the cheap lower bound that informed
sampling asks a car's space for before it measures curves (``CarSpace.distance_bounds``).

Runs the default planner on the shipped car parks for a fixed number of iterations and seeds,
once as shipped and once with the bound switched off (the reference: every superset sample
measured exactly), and prints the seconds of each and whether the runs are the same (they must
be: the bound only spares samples it rules out).

Run: ``python benchmarks/car.py [--iterations 1500] [--seeds 3]``.
"""

from __future__ import annotations

import argparse
import statistics
import time

from oirrt3d import load_scene, plan
from oirrt3d.kinds.car_space import CarSpace


def runs(name: str, iterations: int, seeds: int) -> list[tuple[float, float, int]]:
    """``(seconds, cost, motion checks)`` of each seed's run on scene ``name``."""
    scene = load_scene(name)
    out = []
    for seed in range(seeds):
        t0 = time.perf_counter()
        result = plan(scene, max_iterations=iterations, seed=seed)
        out.append((time.perf_counter() - t0, result.cost, result.stats["motion_checks"]))
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--iterations", type=int, default=1500)
    parser.add_argument("--seeds", type=int, default=3)
    args = parser.parse_args()
    shipped = CarSpace.distance_bounds
    for name in ("parking", "parking_forward"):
        fast = runs(name, args.iterations, args.seeds)
        CarSpace.distance_bounds = lambda self, a, b: None  # type: ignore[method-assign,assignment]
        try:
            plain = runs(name, args.iterations, args.seeds)
        finally:
            CarSpace.distance_bounds = shipped  # type: ignore[method-assign]
        same = all(f[1:] == p[1:] for f, p in zip(fast, plain, strict=True))
        t_fast, t_plain = statistics.median(r[0] for r in fast), statistics.median(r[0] for r in plain)
        print(
            f"{name:16s} {args.iterations} iterations, {args.seeds} seeds: median {t_plain:.2f} s without the bound, "
            f"{t_fast:.2f} s with it ({t_plain / t_fast:.1f}x); runs the same: {same}"
        )


if __name__ == "__main__":
    main()
