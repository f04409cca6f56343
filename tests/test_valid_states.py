import numpy as np
import pytest

from oirrt3d import ConfigurationSpace, load_scene
from oirrt3d.planners import plan
from oirrt3d.problem import verify_path
from oirrt3d.valid_states import ValidStateSampler

SPACE = ConfigurationSpace([0.0, 0.0], [10.0, 10.0])


def in_wall(q):
    """A wall 1 m thick at x = 5 with a 0.4 m gap at y = 5: the only invalid states."""
    return abs(q[0] - 5.0) <= 0.5 and not abs(q[1] - 5.0) <= 0.2


def valid(q):
    return not in_wall(q)


def draw(kind, count=300, spread=0.5, seed=1):
    sampler = ValidStateSampler(SPACE, valid, kind, spread, attempts=50000)
    rng = np.random.default_rng(seed)
    out = [sampler.sample(rng) for _ in range(count)]
    assert all(q is not None for q in out)
    return np.array(out)


def test_every_kind_returns_valid_states_near_the_wall():
    for kind in ("gaussian", "bridge", "obstacle"):
        Q = draw(kind, count=60)
        assert not any(in_wall(q) for q in Q), kind
        assert np.all(Q >= SPACE.lower) and np.all(Q <= SPACE.upper), kind
    # uniform states are 5 m from the wall on average; these are within a few spreads of it
    assert np.quantile(np.abs(draw("gaussian")[:, 0] - 5.0), 0.95) < 0.5 + 4 * 0.5
    # obstacle-based: the last valid state of a bisection toward the wall, within 2^-10 of a
    # segment no longer than the box's diagonal
    assert np.all(np.abs(draw("obstacle")[:, 0] - 5.0) < 0.5 + np.hypot(10, 10) / 1024 + 1e-9)


def test_the_bridge_test_finds_the_gap():
    # both ends in the wall (convex in x), the midpoint valid: it can only be in the gap
    Q = draw("bridge", count=60)
    assert np.all(np.abs(Q[:, 0] - 5.0) <= 0.5) and np.all(np.abs(Q[:, 1] - 5.0) <= 0.2)


def test_a_sampler_that_finds_nothing_says_so():
    sampler = ValidStateSampler(SPACE, lambda q: True, "bridge", 0.3, attempts=20)  # no obstacle to bridge
    assert sampler.sample(np.random.default_rng(0)) is None


@pytest.mark.parametrize(
    "kwargs, message",
    [
        ({"kind": "ring"}, "kind: expected one of gaussian, bridge, obstacle"),
        ({"spread": 0.0}, "spread: expected a positive"),
        ({"spread": float("nan")}, "spread: expected a positive"),
        ({"attempts": 0}, "attempts: expected a positive"),
    ],
)
def test_bad_sampler_arguments(kwargs, message):
    args = {"kind": "gaussian", "spread": 0.3, "attempts": 10} | kwargs
    with pytest.raises(ValueError, match=message):
        ValidStateSampler(SPACE, valid, **args)


def test_rrt_connect_with_a_valid_state_sampler_plans_and_repeats():
    scene = load_scene("trap")
    runs = [
        plan(scene, "ib-rrt", max_iterations=3000, seed=4, first_tree="connect", first_sampler=kind)
        for kind in ("bridge", "bridge", "gaussian")
    ]
    assert all(r.solved and verify_path(scene.problem, r.path) for r in runs)
    assert runs[0].cost == runs[1].cost and np.array_equal(runs[0].path, runs[1].path)
    plain = plan(scene, "ib-rrt", max_iterations=3000, seed=4, first_tree="connect")
    assert plain.cost != runs[0].cost  # the sampler changed the run (here plain RRT-Connect has no path yet)
    star = plan(scene, "i-rrt-star", max_iterations=3000, seed=4, first_tree="connect", first_sampler="gaussian")
    assert star.solved and verify_path(scene.problem, star.path)
    lazy = plan(scene, "ib-rrt", max_iterations=3000, seed=4, first_tree="lazy-connect", first_sampler="gaussian")
    assert lazy.solved and verify_path(scene.problem, lazy.path)
    with pytest.raises(ValueError, match="first_sampler: needs first_tree='connect' or 'lazy-connect'"):
        plan(scene, "ib-rrt", max_iterations=10, first_sampler="bridge")
    with pytest.raises(ValueError, match="first_sampler: expected one of"):
        plan(scene, "ib-rrt", max_iterations=10, first_tree="connect", first_sampler="uniform")
