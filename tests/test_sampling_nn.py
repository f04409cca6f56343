import math

import numpy as np
import pytest

from oirrt3d import ConfigurationSpace
from oirrt3d.nn import NearestNeighbours
from oirrt3d.sampling import InformedSampler, unit_ball_volume


def _reference(space, start, goal, cost, rng, count):
    """Uniform samples of the informed set by plain rejection from the box (independent)."""
    out = []
    while len(out) < count:
        q = space.sample_uniform(rng, 20000)
        h = space.distances(start, q) + space.distances(q, goal)
        out.extend(q[h <= cost])
    return np.array(out[:count])


def _regions(space, start, goal):
    centre = 0.5 * (start + goal)
    return [
        ("below centre on axis 0", lambda Q: Q[:, 0] < centre[0]),
        ("below centre on last axis", lambda Q: Q[:, -1] < centre[-1]),
        ("near the centre", lambda Q: space.distances(centre, Q) < 0.3 * space.distance(start, goal)),
        ("near the start", lambda Q: space.distances(start, Q) < 0.4 * space.distance(start, goal)),
        ("upper quarter of axis 1", lambda Q: Q[:, 1] > space.lower[1] + 0.6 * (space.upper[1] - space.lower[1])),
    ]


CASES = [
    # 2-D, PHS well inside the box: direct sampling
    ([0, 0], [10, 10], None, [2, 5], [8, 5], 6.5),
    # 2-D, PHS clipped by the box but smaller than it: direct sampling with bounds rejection
    ([0, 0], [10, 10], None, [1, 1], [9, 9], 12.5),
    # 2-D, PHS larger than the box: box sampling with PHS rejection
    ([0, 0], [10, 10], None, [2, 5], [8, 5], 14.0),
    # 6-D with weights: direct sampling (c = 6), then box sampling (c = 9, 14)
    ([0] * 6, [4] * 6, [1, 2, 1, 0.5, 1, 3], [1, 1, 1, 1, 1, 1], [3, 2, 3, 3, 3, 2], 6.0),
    ([0] * 6, [4] * 6, [1, 2, 1, 0.5, 1, 3], [1, 1, 1, 1, 1, 1], [3, 2, 3, 3, 3, 2], 9.0),
    ([0] * 6, [4] * 6, [1, 2, 1, 0.5, 1, 3], [1, 1, 1, 1, 1, 1], [3, 2, 3, 3, 3, 2], 14.0),
]


@pytest.mark.parametrize("lower, upper, weights, start, goal, cost", CASES)
def test_informed_samples_are_uniform_in_the_informed_set(lower, upper, weights, start, goal, cost):
    space = ConfigurationSpace(lower, upper, weights)
    start, goal = np.array(start, float), np.array(goal, float)
    sampler = InformedSampler(space, start, goal)
    rng = np.random.default_rng(42)
    draws = [sampler.sample(rng, cost) for _ in range(6000)]
    samples = np.array([q for q in draws if q is not None])
    assert len(samples) > 5000
    assert space.contains(samples).all()
    assert np.all(sampler.heuristic(samples) <= cost + 1e-9)
    ref = _reference(space, start, goal, cost, np.random.default_rng(7), 6000)
    for label, region in _regions(space, start, goal):
        p1, p2 = region(samples).mean(), region(ref).mean()
        sigma = math.sqrt(max(p2 * (1 - p2), 1e-3) * (1 / len(samples) + 1 / len(ref)))
        assert abs(p1 - p2) < 4.5 * sigma, (label, p1, p2)


def test_uniform_without_a_solution_and_goal_tolerance():
    space = ConfigurationSpace([0, 0], [10, 10])
    sampler = InformedSampler(space, np.array([2.0, 5]), np.array([8.0, 5]), goal_tolerance=0.5)
    rng = np.random.default_rng(0)
    q = np.array([sampler.sample(rng) for _ in range(3000)])
    assert abs((q[:, 0] < 5).mean() - 0.5) < 0.04 and abs((q[:, 1] < 2).mean() - 0.2) < 0.04
    # the admissible set with a goal region of radius r uses c + r
    q = np.array([sampler.sample(rng, 6.5) for _ in range(2000)])
    h = sampler.heuristic(q)
    assert h.max() <= 7.0 + 1e-9 and h.max() > 6.8
    # an informed set that is empty gives no sample
    tight = InformedSampler(space, np.array([2.0, 5]), np.array([8.0, 5]))
    assert tight.sample(rng, 5.9) is None


def test_phs_measure():
    space = ConfigurationSpace([-100, -100, -100], [100, 100, 100])
    sampler = InformedSampler(space, np.zeros(3), np.array([3.0, 4.0, 0.0]))
    assert sampler.c_min == pytest.approx(5.0)
    c = 7.0
    expected = 4 / 3 * math.pi * (c / 2) * (math.sqrt(c * c - 25) / 2) ** 2
    assert sampler.phs_measure(c) == pytest.approx(expected)
    assert sampler.informed_measure(1e9) == pytest.approx(200.0**3)
    assert unit_ball_volume(2) == pytest.approx(math.pi)


@pytest.mark.parametrize("n, weights", [(2, [1.0, 3.0]), (6, [1, 1, 1, 5, 5, 5])])
def test_nearest_neighbours_match_brute_force(n, weights):
    rng = np.random.default_rng(3)
    w = np.array(weights, float)
    nn = NearestNeighbours(ConfigurationSpace(np.zeros(n), np.ones(n), w), capacity=8, min_tail=16)
    pts = []
    for step in range(1500):
        q = rng.random(n)
        assert nn.add(q) == step
        pts.append(q)
        if step % 97 == 0 or step == 1499:
            P = np.array(pts)
            for _ in range(5):
                x = rng.random(n)
                d = np.sqrt((((P - x) * w) ** 2).sum(axis=1))
                for k in (1, 3, 12):
                    idx, dist = nn.nearest(x, k)
                    assert np.allclose(dist, np.sort(d)[: min(k, len(P))])
                    assert np.allclose(d[idx], dist)
                ds = np.sort(d)
                m = len(ds) // 20
                r = 0.5 * (ds[m] + ds[m + 1]) if m + 1 < len(ds) else ds[-1] + 1.0  # off any boundary
                idx, dist = nn.within(x, r)
                assert set(idx.tolist()) == set(np.flatnonzero(d <= r).tolist())
                assert np.all(np.diff(dist) >= 0)
            X = rng.random((7, n))
            D = np.sqrt((((P[None] - X[:, None]) * w) ** 2).sum(axis=2))
            for k in (1, 4):
                idx, dist = nn.nearest_many(X, k)
                assert idx.shape == (7, min(k, len(P)))
                assert np.allclose(dist, np.sort(D, axis=1)[:, : min(k, len(P))])
                assert np.allclose(np.take_along_axis(D, idx, 1), dist)
    nn.reset(np.array(pts[:10]))
    assert len(nn) == 10
    idx, _ = nn.nearest(pts[3], 1)
    assert idx[0] == 3
