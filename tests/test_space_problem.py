import numpy as np
import pytest

from oirrt3d import ConfigurationSpace, FunctionChecker, Problem


def test_weighted_distance_and_vectorised_forms():
    space = ConfigurationSpace([0, 0, 0], [10, 10, 10], [1, 2, 3])
    a, b = np.array([1.0, 1, 1]), np.array([2.0, 3, 4])
    assert space.distance(a, b) == pytest.approx(np.sqrt(1 + 16 + 81))
    Q = np.array([a, b, a])
    assert np.allclose(space.distances(a, Q), [0, np.sqrt(98), 0])
    assert space.path_length(Q) == pytest.approx(2 * np.sqrt(98))
    assert np.allclose(space.interpolate(a, b, 0.5), [1.5, 2, 2.5])
    assert space.interpolate(a, b, np.array([0.0, 1.0])).shape == (2, 3)
    assert space.contains(a) is True
    assert list(space.contains(np.array([a, [11, 0, 0]]))) == [True, False]
    assert space.extent == pytest.approx(np.sqrt(100 + 400 + 900))


def test_uniform_sampling_is_seeded_and_in_bounds():
    space = ConfigurationSpace([-1, 0], [1, 5])
    s1 = space.sample_uniform(np.random.default_rng(3), 5000)
    s2 = space.sample_uniform(np.random.default_rng(3), 5000)
    assert np.array_equal(s1, s2)
    assert s1.shape == (5000, 2) and space.contains(s1).all()
    # roughly uniform: each half of each axis holds about half the samples
    assert abs(np.mean(s1[:, 0] < 0) - 0.5) < 0.03
    assert abs(np.mean(s1[:, 1] < 2.5) - 0.5) < 0.03
    assert space.sample_uniform(np.random.default_rng(0)).shape == (2,)


@pytest.mark.parametrize(
    "lower, upper, weights, message",
    [
        ([0, 0], [1], None, "upper"),
        ([0, 1], [1, 1], None, "lower < upper"),
        ([0, 0], [1, 1], [1, 0], "weights"),
        ([0, 0], [1, 1], [1, -2], "weights"),
        ([0, np.nan], [1, 1], None, "lower"),
        ([0, 0], [1, np.inf], None, "upper"),
        ([], [], None, "dimension"),
        ("ab", [1, 1], None, "lower"),
    ],
)
def test_space_rejects_bad_input(lower, upper, weights, message):
    with pytest.raises(ValueError, match=message):
        ConfigurationSpace(lower, upper, weights)


def test_check_shapes():
    space = ConfigurationSpace([0, 0, 0], [1, 1, 1])
    with pytest.raises(ValueError, match="3 numbers"):
        space.check([0.5, 0.5])
    with pytest.raises(ValueError, match=r"\(m, 3\)"):
        space.check_many(np.zeros((4, 2)))


def _arm_problem(n=7, **kw):
    """A 'joint space' problem with a hyper-box obstacle in the middle of the first two joints."""

    def valid(q):
        return not (abs(q[0]) < 0.5 and abs(q[1]) < 0.5)

    lower, upper = -np.pi * np.ones(n), np.pi * np.ones(n)
    start, goal = np.full(n, -1.0), np.full(n, 1.0)
    return Problem.from_functions(lower, upper, start, goal, valid, **kw), valid


def test_problem_from_user_functions_any_dimension():
    problem, _ = _arm_problem(7)
    assert problem.dimension == 7
    c = problem.checker
    assert c.is_valid(problem.start) and c.is_valid(problem.goal)
    assert not c.is_valid(np.zeros(7))
    assert not c.is_valid(np.full(7, 4.0))  # out of bounds
    # the discrete motion check finds the box in the middle of the straight segment
    assert not c.check_motion(problem.start, problem.goal)
    detour = np.full(7, -1.0)
    detour[0] = 1.0
    assert c.check_motion(problem.start, detour) and c.check_motion(detour, problem.goal)
    assert c.stats.state_checks > 0 and c.stats.motion_checks == 3


def test_user_motion_check_is_used():
    calls = []

    def motion(a, b):
        calls.append((a, b))
        return False

    problem = Problem.from_functions([0, 0], [1, 1], [0.1, 0.1], [0.9, 0.9], lambda q: True, motion)
    assert not problem.checker.check_motion(problem.start, problem.goal)
    assert len(calls) == 1


def test_problem_rejects_bad_input():
    with pytest.raises(ValueError, match="start"):
        Problem.from_functions([0, 0], [1, 1], [0.1], [0.9, 0.9], lambda q: True)
    with pytest.raises(ValueError, match="goal.*outside"):
        Problem.from_functions([0, 0], [1, 1], [0.1, 0.1], [1.9, 0.9], lambda q: True)
    with pytest.raises(ValueError, match="goal_tolerance"):
        Problem.from_functions([0, 0], [1, 1], [0.1, 0.1], [0.9, 0.9], lambda q: True, goal_tolerance=-1)
    with pytest.raises(ValueError, match="is_valid"):
        Problem.from_functions([0, 0], [1, 1], [0.1, 0.1], [0.9, 0.9], "not callable")
    with pytest.raises(ValueError, match="resolution"):
        FunctionChecker(ConfigurationSpace([0], [1]), lambda q: True, resolution=0)
    with pytest.raises(ValueError, match="checker"):
        Problem(ConfigurationSpace([0], [1]), [0.5], [0.6], checker=object())
