"""Nearest-neighbour query times on growing trees of 1k, 10k and 100k nodes.

Prints microseconds per query (k = 1, k = 10, radius holding about 20 points) for the project's
index and for a brute-force numpy scan, plus the amortised cost of an insertion (with its
rebuilds). Run: ``python benchmarks/nn.py``.
"""

from __future__ import annotations

import time

import numpy as np

from oirrt3d.nn import NearestNeighbours
from oirrt3d.space import ConfigurationSpace


def per_call(fn, queries) -> float:
    t0 = time.perf_counter()
    for q in queries:
        fn(q)
    return (time.perf_counter() - t0) / len(queries) * 1e6


def main() -> None:
    columns = ("insert us", "k=1 us", "k=10 us", "radius us", "scan k=1 us")
    print(f"{'n':>2s} {'nodes':>7s} " + " ".join(f"{c:>11s}" for c in columns))
    for dim, weights in ((3, [1.0, 1.0, 1.0]), (6, [1, 1, 1, 5, 5, 5])):
        w = np.array(weights, float)
        rng = np.random.default_rng(0)
        for size in (1_000, 10_000, 100_000):
            pts = rng.random((size, dim))
            nn = NearestNeighbours(ConfigurationSpace(np.zeros(dim), np.ones(dim), w))
            t0 = time.perf_counter()
            for p in pts:
                nn.add(p)
            insert = (time.perf_counter() - t0) / size * 1e6
            queries = rng.random((300, dim))
            radius = float((20 / size) ** (1 / dim) * np.prod(w) ** (1 / dim) * 0.6)
            scaled = pts * w

            def scan(q, scaled=scaled, w=w):
                diff = scaled - w * q
                return np.argmin(np.einsum("ij,ij->i", diff, diff))

            times = (
                per_call(lambda q, nn=nn: nn.nearest(q, 1), queries),
                per_call(lambda q, nn=nn: nn.nearest(q, 10), queries),
                per_call(lambda q, nn=nn, r=radius: nn.within(q, r), queries),
                per_call(scan, queries),
            )
            print(f"{dim:2d} {size:7d} {insert:11.1f} " + " ".join(f"{t:11.1f}" for t in times))


if __name__ == "__main__":
    main()
