"""Where planning time goes: the share spent inside FCL queries, for all fifteen planners.

For each planner on the default scene (a sphere robot among primitives and two meshes) and on the
OMPL.app problem Easy (a 6-dof mesh robot), one seeded run of ``--time`` seconds: wall time, the
share inside FCL calls (the checker's ``backend_time``: collision and distance queries, python-fcl's
wrapper included), the share inside the checker as a whole (bounds, poses, inside tests, FCL), and
iterations and segment checks per second. Targets: FCL share >= 60 % for IB-RRT and IKN-RRT and
>= 40 % for I-RRT*.

``--breakdown PLANNER`` also prints, for that planner on the first scene, the functions that take
the most time (cProfile, so slower than the plain run). Runs use ``--workers`` processes.
Run: ``python benchmarks/profile.py [--time 10] [--scenes default Easy] [--breakdown ib-rrt]``.
"""

from __future__ import annotations

import argparse
import io
import os
import sys
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

from oirrt3d.benchmark.runner import scene_for
from oirrt3d.planners import plan, planner_names

# This file's name is the standard library's profile module's, which cProfile imports: take this
# folder off the path first, so that the import finds the real one.
_HERE = Path(__file__).resolve().parent
sys.path[:] = [p for p in sys.path if Path(p or ".").resolve() != _HERE]
import cProfile  # noqa: E402
import pstats  # noqa: E402


def one(job: tuple[str, str, str | None, float]) -> tuple[str, str, dict]:
    scene_name, planner, optimiser, seconds = job
    result = plan(scene_for(scene_name), planner, time_limit=seconds, seed=1, optimiser=optimiser)
    return scene_name, result.planner, result.stats


def breakdown(scene_name: str, planner: str, seconds: float) -> str:
    scene = scene_for(scene_name)
    profiler = cProfile.Profile()
    profiler.enable()
    plan(scene, planner, time_limit=seconds, seed=1)
    profiler.disable()
    out = io.StringIO()
    pstats.Stats(profiler, stream=out).sort_stats("tottime").print_stats(15)
    return out.getvalue()


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--time", type=float, default=10.0)
    parser.add_argument("--scenes", nargs="+", default=["default", "Easy"])
    parser.add_argument("--workers", type=int, default=os.cpu_count() or 1)
    parser.add_argument("--breakdown", metavar="PLANNER")
    args = parser.parse_args()
    jobs = [(s, p, o, args.time) for s in args.scenes for p, o, _ in planner_names()]
    with ProcessPoolExecutor(args.workers) as pool:
        rows = list(pool.map(one, jobs))
    print(f"one run of {args.time:g} s per planner and scene, seed 1")
    print(f"{'scene':9s} {'planner':13s} {'FCL share':>9s} {'checker':>8s} {'iter/s':>8s} {'checks/s':>9s}")
    for scene_name, name, s in rows:
        t = s["time"]
        print(
            f"{scene_name:9s} {name:13s} {s['backend_time'] / t:9.0%} {s['check_time'] / t:8.0%} "
            f"{s['iterations'] / t:8.0f} {s['motion_checks'] / t:9.0f}"
        )
    if args.breakdown:
        print(f"\n{args.breakdown} on {args.scenes[0]}, by own time:")
        print(breakdown(args.scenes[0], args.breakdown, args.time))


if __name__ == "__main__":
    main()
