"""The certified segment check: the sphere broad phases against the reference, verdict by verdict.

For each scene, random segments as a planner makes them are checked by the scene's checker with
``broad_phase="spheres"`` (the default) and ``broad_phase="bounding"`` (the reference). An arm's
segment starts at a valid state and moves each joint by up to 5 % of its range (every tenth up
to 20 %, so that blocked ones come too); a rigid body's goes from a valid state 5 % (every tenth
20 %) of the way to a uniform sample. Prints per scene the median and mean time per segment of
each, FCL's share of the checking time and its distance queries per segment, and the segments on
which the verdicts differ (free by one, blocked by the other); exits 1 if any do.

Scenes: the shipped arms, and MotionBenchMaker Panda problems when ``benchmarks/mbm.py`` has
fetched them (``--per-scenario`` of each of its seven scenarios); with ``--rigid``, the shipped
mesh robots among several obstacles instead (piano, parking, parking_forward). Segments are
shared evenly. Run: ``python benchmarks/segment_check.py [--segments 100000] [--per-scenario 2]
[--rigid]``.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time

import numpy as np
from mbm import ROBOTS, SCENARIOS  # this folder is first on the path of a script run from it

from oirrt3d import load_scene
from oirrt3d.loader import moveit_reference
from oirrt3d.space import ConfigurationSpace

RIGID = ("piano", "parking", "parking_forward")


def scenes(per_scenario: int, rigid: bool) -> list[tuple[str, str]]:
    if rigid:
        return [(name, name) for name in RIGID]
    out = [(name, name) for name in ("panda_shelf", "ur5_cell", "mobile_room")]
    panda = ROBOTS["panda"]
    problems = panda.cache / "problems"
    if not problems.is_dir():
        print(f"no MotionBenchMaker problems in {problems} (run benchmarks/mbm.py once): shipped arms only")
        return out
    for scenario in SCENARIOS:
        for k in range(1, per_scenario + 1):
            folder = problems / f"{scenario}_panda"
            ref = moveit_reference(panda.scene, folder / f"scene{k:04d}.yaml", folder / f"request{k:04d}.yaml")
            out.append((f"{scenario}/{k:04d}", ref))
    return out


def segments(scene, count: int, seed: int) -> list[tuple[np.ndarray, np.ndarray]]:
    space, checker = scene.space, scene.checker
    rng = np.random.default_rng(seed)
    free: list[np.ndarray] = []
    while len(free) < min(count, 2000):
        free += [q for q in space.sample_uniform(rng, 500) if checker.is_valid(q)]
    out = []
    for k in range(count):
        a, step = free[k % len(free)], 0.2 if k % 10 == 0 else 0.05
        if isinstance(space, ConfigurationSpace):  # a joint box: each joint by up to step of its range
            b = space.clip(a + rng.uniform(-1, 1, space.dimension) * (space.upper - space.lower) * step)
        else:
            b = space.interpolate(a, space.sample_uniform(rng), step)
        out.append((a, b))
    return out


def timed(checker, work) -> tuple[list[bool], list[float]]:
    verdicts, times = [], []
    clock = time.perf_counter
    for a, b in work:
        t0 = clock()
        verdicts.append(checker.check_motion(a, b))
        times.append(clock() - t0)
    return verdicts, times


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--segments", type=int, default=100_000, help="segments in all, shared evenly")
    parser.add_argument("--per-scenario", type=int, default=2, help="MotionBenchMaker problems per scenario")
    parser.add_argument("--rigid", action="store_true", help="the shipped mesh robots among several obstacles")
    args = parser.parse_args()
    chosen = scenes(args.per_scenario, args.rigid)
    each = max(1, args.segments // len(chosen))
    head = f"{'scene':22s} {'segments':>8s} {'free':>6s}  {'median us':>17s}  {'mean us':>17s}  {'FCL share':>11s}"
    print(head + f"  {'FCL dist/seg':>12s}  differ")
    print(
        f"{'':22s} {'':8s} {'':6s}  {'ref':>8s} {'spheres':>8s}  {'ref':>8s} {'spheres':>8s}  {'ref':>5s} {'sph':>5s}"
    )
    differ_total = total = 0
    medians: dict[str, list[float]] = {"ref": [], "spheres": []}
    for k, (label, ref) in enumerate(chosen):
        scene = load_scene(ref, validate=False)
        fast = scene.checker
        reference = load_scene(ref, validate=False, broad_phase="bounding").checker
        work = segments(scene, each, k)
        for checker in (reference, fast):  # compile (or load) the kernels before the clock runs
            checker.check_motion(*work[0])
        fast.stats.reset()
        reference.stats.reset()
        v_ref, t_ref = timed(reference, work)
        v_fast, t_fast = timed(fast, work)
        differ = sum(x != y for x, y in zip(v_ref, v_fast, strict=True))
        differ_total += differ
        total += len(work)
        medians["ref"] += t_ref
        medians["spheres"] += t_fast
        share = [c.stats.backend_time / max(c.stats.check_time, 1e-12) for c in (reference, fast)]
        dist = [c.stats.backend_distances / len(work) for c in (reference, fast)]
        print(
            f"{label:22s} {len(work):8d} {sum(v_ref):6d}  {statistics.median(t_ref) * 1e6:8.0f} "
            f"{statistics.median(t_fast) * 1e6:8.0f}  {statistics.fmean(t_ref) * 1e6:8.0f} "
            f"{statistics.fmean(t_fast) * 1e6:8.0f}  {share[0]:5.0%} {share[1]:5.0%}  "
            f"{dist[0]:5.1f} {dist[1]:5.1f}  {differ}",
            flush=True,
        )
    ref_all, fast_all = medians["ref"], medians["spheres"]
    print(
        f"all: {total} segments, verdicts differ on {differ_total}; median {statistics.median(ref_all) * 1e6:.0f} -> "
        f"{statistics.median(fast_all) * 1e6:.0f} us, mean {statistics.fmean(ref_all) * 1e6:.0f} -> "
        f"{statistics.fmean(fast_all) * 1e6:.0f} us"
    )
    sys.exit(1 if differ_total else 0)


if __name__ == "__main__":
    main()
