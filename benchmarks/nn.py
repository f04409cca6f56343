"""Nearest-neighbour query times on growing trees of 1k, 10k and 100k nodes.

Prints microseconds per query (k = 1, k = 10, radius holding about 20 points) for the project's
index and for a brute-force numpy scan of the true distances, plus the amortised cost of an
insertion (with its rebuilds), in R^3, R^6 (weighted), SE(2) and SE(3): the last two under their
true metrics, through the refined kd-tree on the embedding. Run: ``python benchmarks/nn.py``.
"""

from __future__ import annotations

import time

import numpy as np

from oirrt3d.nn import NearestNeighbours
from oirrt3d.space import ConfigurationSpace, se2_space, se3_space


def per_call(fn, queries) -> float:
    t0 = time.perf_counter()
    for q in queries:
        fn(q)
    return (time.perf_counter() - t0) / len(queries) * 1e6


SPACES = (
    ("R^3", ConfigurationSpace(np.zeros(3), np.ones(3))),
    ("R^6", ConfigurationSpace(np.zeros(6), np.ones(6), [1, 1, 1, 5, 5, 5])),
    ("SE(2)", se2_space(np.zeros(2), np.ones(2), [1, 1, 0.2])),
    ("SE(3)", se3_space(np.zeros(3), np.ones(3), [1, 1, 1, 0.2])),
)


def main() -> None:
    columns = ("insert us", "k=1 us", "k=10 us", "radius us", "scan k=1 us")
    print(f"{'space':>6s} {'nodes':>7s} " + " ".join(f"{c:>11s}" for c in columns))
    for label, space in SPACES:
        rng = np.random.default_rng(0)
        for size in (1_000, 10_000, 100_000):
            pts = space.sample_uniform(rng, size)
            nn = NearestNeighbours(space)
            t0 = time.perf_counter()
            for p in pts:
                nn.add(p)
            insert = (time.perf_counter() - t0) / size * 1e6
            queries = space.sample_uniform(rng, 300)
            radius = float(np.median([np.sort(space.distances(q, pts))[20] for q in queries[:20]]))

            def scan(q, pts=pts, space=space):
                return np.argmin(space.distances(q, pts))

            times = (
                per_call(lambda q, nn=nn: nn.nearest(q, 1), queries),
                per_call(lambda q, nn=nn: nn.nearest(q, 10), queries),
                per_call(lambda q, nn=nn, r=radius: nn.within(q, r), queries),
                per_call(scan, queries),
            )
            print(f"{label:>6s} {size:7d} {insert:11.1f} " + " ".join(f"{t:11.1f}" for t in times))


if __name__ == "__main__":
    main()
