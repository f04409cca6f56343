"""Planning with visual-grade collision meshes: ``collision = "mesh"``, ``"convex"``, ``"simplified"``.

The heavy arm of the test corpus (tests/robots/generate.py: two links of about 25 k triangles
each, a CAD export's tessellation) reaches over a box. For each mode: the time to load, state
and segment checks per second on random states and short segments, and the default planner's
runs (iterations and segment checks in a fixed time, solved, cost), each path re-checked against the exact meshes
(their certified segment check, and states 1/200 of a segment apart).

Run: ``python benchmarks/collision_modes.py [--runs 5] [--time 2] [--subdivisions 5]``.
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT / "tests" / "robots"))

from generate import heavy_arm, heavy_scene  # noqa: E402

from oirrt3d import load_scene  # noqa: E402
from oirrt3d.planners import plan  # noqa: E402


def rate(fn, items) -> float:
    t0 = time.perf_counter()
    for item in items:
        fn(*item)
    return len(items) / (time.perf_counter() - t0)


def exact_checks(exact, path: np.ndarray) -> tuple[bool, bool]:
    """``(certified, states)``: every segment passes the exact meshes' certified check; every
    state 1/200 of a segment apart is free for them. A hull's path can pass within the contact
    tolerance of an obstacle (0.3 mm here), where the exact check may decline it though no state
    touches.
    """
    certified = all(exact.check_motion(a, b) for a, b in zip(path[:-1], path[1:], strict=True))
    states = all(
        exact.is_valid(exact.space.interpolate(a, b, s))
        for a, b in zip(path[:-1], path[1:], strict=True)
        for s in np.linspace(0, 1, 201)
    )
    return certified, states


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=5, help="planning runs per mode (seeds 0..)")
    parser.add_argument("--time", type=float, default=2.0, help="seconds per run")
    parser.add_argument("--subdivisions", type=int, default=5, help="mesh density: 24 * 4**N triangles a link")
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as folder:
        urdf = heavy_arm(Path(folder) / "heavy", args.subdivisions)
        scenes, load = {}, {}
        for mode in ("mesh", "convex", "simplified"):
            path = Path(folder) / f"{mode}.toml"
            path.write_text(heavy_scene(urdf, mode))
            t0 = time.perf_counter()
            scenes[mode] = load_scene(path)
            load[mode] = time.perf_counter() - t0
        exact = scenes["mesh"]
        rng = np.random.default_rng(0)
        states = exact.space.sample_uniform(rng, 400)
        ends = np.array([exact.space.interpolate(q, exact.space.sample_uniform(rng), 0.05) for q in states])
        triangles = {m: sum(len(p.geometry.mesh.faces) for p in s.robot.parts) for m, s in scenes.items()}
        columns = ("triangles", "load s", "states/s", "segments/s", "iterations", "checks", "solved", "median cost",
                   "exact certified", "exact states")  # fmt: skip
        print(f"{'mode':10s} " + " ".join(f"{c:>{max(len(c), 6)}s}" for c in columns))
        for mode, s in scenes.items():
            states_rate = rate(s.checker.is_valid, [(q,) for q in states])
            segments_rate = rate(s.checker.check_motion, list(zip(states, ends, strict=True)))
            iterations, checks, costs, certified, free = [], [], [], 0, 0
            for seed in range(args.runs):
                r = plan(s, time_limit=args.time, seed=seed)
                iterations.append(r.stats["iterations"])
                checks.append(r.stats["motion_checks"])
                if r.solved:
                    costs.append(r.cost)
                    c, f = exact_checks(exact, r.path)
                    certified, free = certified + c, free + f
            median = f"{np.median(costs):.4g}" if costs else "-"
            runs = len(costs)
            cells = [f"{triangles[mode]:9d}", f"{load[mode]:6.2f}", f"{states_rate:8.0f}", f"{segments_rate:10.0f}",
                     f"{np.median(iterations):10.0f}", f"{np.median(checks):6.0f}", f"{runs}/{args.runs}".rjust(6),
                     median.rjust(11), f"{certified}/{runs}".rjust(15), f"{free}/{runs}".rjust(12)]  # fmt: skip
            print(f"{mode:10s} " + " ".join(cells))


if __name__ == "__main__":
    main()
