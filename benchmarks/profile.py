"""Where planning time goes: the share spent inside FCL queries, for all fifteen planners.

For each planner on the default scene (a sphere robot among primitives and two meshes) and on the
OMPL.app problem Easy (a 6-dof mesh robot), one seeded run of ``--time`` seconds: wall time, the
share inside FCL calls (the checker's ``backend_time``: collision and distance queries, python-fcl's
wrapper included), the share inside the checker as a whole (bounds, poses, inside tests, FCL), and
iterations and segment checks per second; with ``--seeds N``, the medians of seeds 1..N and the
FCL share's range (a run's split depends on what its seed makes it do). Targets: FCL share
>= 60 % for IB-RRT and IKN-RRT and >= 40 % for I-RRT*.

``--breakdown PLANNER`` also prints, for that planner on the first scene, the functions that take
the most time (cProfile, so slower than the plain run). Runs use ``--workers`` processes.
Run: ``python benchmarks/profile.py [--time 10] [--seeds 3] [--scenes default Easy] [--breakdown ib-rrt]``.
"""

from __future__ import annotations

import argparse
import io
import os
import statistics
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


def one(job: tuple[str, str, str | None, float, int]) -> tuple[str, str, dict]:
    scene_name, planner, optimiser, seconds, seed = job
    result = plan(scene_for(scene_name), planner, time_limit=seconds, seed=seed, optimiser=optimiser)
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
    parser.add_argument("--seeds", type=int, default=1, help="runs per planner and scene (seeds 1..N)")
    args = parser.parse_args()
    jobs = [
        (s, p, o, args.time, seed)
        for s in args.scenes
        for p, o, _ in planner_names()
        for seed in range(1, args.seeds + 1)
    ]
    with ProcessPoolExecutor(args.workers) as pool:
        rows = list(pool.map(one, jobs))
    runs: dict[tuple[str, str], list[dict]] = {}
    for scene_name, name, stats in rows:
        runs.setdefault((scene_name, name), []).append(stats)
    # How a run's time splits depends on what its seed makes it do (how many targets end at the
    # cost bound, how many segments reach advancement): with several seeds, medians and the
    # FCL share's range.
    print(f"{args.seeds} run(s) of {args.time:g} s per planner and scene, seeds 1..{args.seeds}; medians")
    print(
        f"{'scene':9s} {'planner':13s} {'FCL share':>9s} {'range':>9s} {'checker':>8s} {'iter/s':>8s} {'checks/s':>9s}"
    )
    for (scene_name, name), stats in runs.items():
        share = [s["backend_time"] / s["time"] for s in stats]
        checker = statistics.median(s["check_time"] / s["time"] for s in stats)
        rate = statistics.median(s["iterations"] / s["time"] for s in stats)
        checks = statistics.median(s["motion_checks"] / s["time"] for s in stats)
        spread = f"{min(share):.0%}-{max(share):.0%}" if len(share) > 1 else ""
        print(
            f"{scene_name:9s} {name:13s} {statistics.median(share):9.0%} {spread:>9s} {checker:8.0%} "
            f"{rate:8.0f} {checks:9.0f}"
        )
    if args.breakdown:
        print(f"\n{args.breakdown} on {args.scenes[0]}, by own time:")
        print(breakdown(args.scenes[0], args.breakdown, args.time))


if __name__ == "__main__":
    main()
