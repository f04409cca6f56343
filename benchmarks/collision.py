"""Collision-query throughput on the shipped scenes.

Prints, per scene, state checks, certified segment checks (one at a time, and in ``check_motions``
batches of 64) and distance queries per second, and the share of the single calls spent inside
FCL. Segments are random, 5 % of the space's extent long (about a planner's step).
Run: ``python benchmarks/collision.py [--seconds S] [scene ...]``.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from oirrt3d import load_scene, shipped_scenes


def rate(fn, items, budget: float) -> float:
    """Calls per second of ``fn`` over ``items`` (cycled) for about ``budget`` seconds."""
    done, t0 = 0, time.perf_counter()
    while time.perf_counter() - t0 < budget:
        for item in items:
            fn(*item)
        done += len(items)
    return done / (time.perf_counter() - t0)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("scenes", nargs="*", help="scene names (default: all shipped)")
    parser.add_argument("--seconds", type=float, default=0.5, help="time per measurement")
    args = parser.parse_args()
    names = args.scenes or list(shipped_scenes())
    columns = ("states/s", "segments/s", "batched/s", "distance/s", "FCL share")
    print(f"{'scene':13s} {'n':>2s} {'tris':>6s} " + " ".join(f"{c:>11s}" for c in columns))
    for name in names:
        scene = load_scene(name)
        space, checker = scene.space, scene.checker
        rng = np.random.default_rng(0)
        states = [(q,) for q in space.sample_uniform(rng, 500)]
        free = [q for (q,) in states if checker.is_valid(q)]
        step = 0.05 * (space.upper - space.lower)
        segments = [(a, space.clip(a + rng.uniform(-1, 1, space.dimension) * step)) for a in free[:200]]
        checker.stats.reset()
        s_rate = rate(checker.is_valid, states, args.seconds)
        m_rate = rate(checker.check_motion, segments, args.seconds)
        d_rate = rate(checker.clearance, [(q,) for q in free[:200]], args.seconds)
        share = checker.stats.backend_time / checker.stats.check_time
        a, b = np.array([x for x, _ in segments]), np.array([y for _, y in segments])
        batches = [(a[i : i + 64], b[i : i + 64]) for i in range(0, len(a), 64)]
        b_rate = rate(checker.check_motions, batches, args.seconds) * len(a) / len(batches)
        rates = " ".join(f"{r:11.0f}" for r in (s_rate, m_rate, b_rate, d_rate))
        print(f"{name:13s} {scene.dimension:2d} {scene.triangles:6d} {rates} {share:11.0%}")


if __name__ == "__main__":
    main()
