import math
import time

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from oracles import segment_hits_box

from oirrt3d import Problem, load_scene
from oirrt3d.optimisers import OPTIMISERS, optimise
from oirrt3d.optimisers.base import discretise
from oirrt3d.optimisers.shortcut_budget import ShortcutModel, features, fit, load_model
from oirrt3d.planners import make_planner, plan
from oirrt3d.problem import verify_path
from oirrt3d.results import cost_at

# The point robot's shortest way past the box [4, 6] x [1, 7] x [2, 8] from (2, 5, 5) to (8, 5, 5)
# goes round the edge x in [4, 6], y = 7 (or over z = 8): 2 sqrt(8) + 2.
BOX_3D = """
[robot]
shape = "point"
dofs = "xyz"
[space]
lower = [0.0, 0.0, 0.0]
upper = [10.0, 10.0, 10.0]
[problem]
start = [2.0, 5.0, 5.0]
goal = [8.0, 5.0, 5.0]
[[obstacles]]
box = [2.0, 6.0, 6.0]
position = [5.0, 4.0, 5.0]
"""
OPT_3D = 2 * math.sqrt(8) + 2
DETOUR_3D = [[2, 5, 5], [2, 8.5, 5], [3, 9.5, 5.5], [5, 9.2, 5], [7, 9.5, 4.5], [8, 8.5, 5], [8, 5, 5]]

# In 2-D, a point passing the box [4, 6] x [2, 8] from (2, 5) to (8, 5): 2 sqrt(13) + 2, with the
# user's own exact checks (no FCL).
OPT_2D = 2 * math.sqrt(13) + 2
DETOUR_2D = [[2, 5], [2, 1], [3, 0.5], [5, 0.8], [7, 0.5], [8, 1], [8, 5]]


def box_2d() -> Problem:
    lo, hi = np.array([4.0, 2.0]), np.array([6.0, 8.0])
    return Problem.from_functions(
        [0, 0],
        [10, 10],
        [2, 5],
        [8, 5],
        lambda q: not np.all((q >= lo) & (q <= hi)),
        lambda a, b: not segment_hits_box(a, b, lo, hi),
    )


@pytest.fixture(scope="module")
def box_3d(tmp_path_factory):
    path = tmp_path_factory.mktemp("box") / "box.toml"
    path.write_text(BOX_3D)
    return load_scene(path).problem


def check(problem, path_in, result):
    assert verify_path(problem, result.path)
    assert all(problem.checker.check_motion(a, b) for a, b in zip(result.path[:-1], result.path[1:], strict=True))
    assert np.array_equal(result.path[0], path_in[0]) and np.array_equal(result.path[-1], path_in[-1])
    assert result.cost <= problem.space.path_length(path_in) + 1e-12
    assert result.cost == pytest.approx(problem.space.path_length(result.path))
    assert result.time > 0 and result.motion_checks > 0


@pytest.mark.parametrize(
    "name, tolerance",
    [("wrapping", 0.005), ("gradient", 0.02), ("shortcut", 0.02)],
)
def test_optimisers_reach_the_known_optimum_in_3d(box_3d, name, tolerance):
    detour = discretise(box_3d, np.array(DETOUR_3D, float), 0.7)
    result = optimise(box_3d, detour, name, seed=0, **({"max_attempts": 2000} if name == "shortcut" else {}))
    check(box_3d, detour, result)
    assert result.cost <= OPT_3D * (1 + tolerance), result.cost / OPT_3D - 1
    assert result.cost >= OPT_3D - 1e-6


@pytest.mark.parametrize("name, tolerance", [("wrapping", 0.005), ("shortcut", 0.02)])
def test_optimisers_reach_the_known_optimum_in_2d_with_user_checks(name, tolerance):
    problem = box_2d()
    detour = discretise(problem, np.array(DETOUR_2D, float), 0.7)
    result = optimise(problem, detour, name, seed=0, **({"max_attempts": 2000} if name == "shortcut" else {}))
    check(problem, detour, result)
    assert OPT_2D - 1e-6 <= result.cost <= OPT_2D * (1 + tolerance)


def test_gradient_with_user_checks_and_equality_constraints(box_3d):
    problem = box_2d()  # no clearance_gradient: rows from the collision direction
    detour = discretise(problem, np.array(DETOUR_2D, float), 0.7)
    result = optimise(problem, detour, "gradient")
    check(problem, detour, result)
    assert result.cost < 0.75 * problem.space.path_length(detour)
    detour = discretise(box_3d, np.array(DETOUR_3D, float), 0.7)
    eq = optimise(box_3d, detour, "gradient", constraints="equality", alpha_init=0.1)
    check(box_3d, detour, eq)
    assert eq.cost <= OPT_3D * 1.05


def test_gradient_handles_rotations(scene_cache):
    for name in ("piano", "Easy"):
        scene = scene_cache(name)
        # The first path: longer ones leave the optimiser little to do on Easy.
        path = make_planner(scene, "ib-rrt").solve(max_iterations=3000, seed=1, stop_when_solved=True).path
        result = optimise(scene, path, "gradient")
        check(scene.problem, path, result)
        assert result.cost < 0.97 * scene.space.path_length(path)
        assert scene.checker.clearance_gradient(path[1]) is not None


def test_gradient_single_segment_and_rank_deficient_constraints(box_3d):
    straight = np.array([[2.0, 8.0, 5.0], [8.0, 8.0, 5.0]])
    r = optimise(box_3d, straight, "gradient")
    assert np.array_equal(r.path, straight) and r.iterations == 0
    # One interior waypoint (a 1 x 1 system): it moves toward the straight line, staying valid.
    bent = np.array([[2.0, 5.0, 5.0], [5.0, 9.5, 5.0], [8.0, 5.0, 5.0]])
    r = optimise(box_3d, bent, "gradient")
    check(box_3d, bent, r)
    assert r.iterations > 0 and r.cost < 0.9 * box_3d.space.path_length(bent)
    # Two coincident interior waypoints give identical constraint rows: the dependent one is
    # dropped and the optimiser still ends with a valid, shorter path.
    detour = np.array(DETOUR_3D, float)
    doubled = np.insert(detour, 3, detour[3], axis=0)
    result = optimise(box_3d, doubled, "gradient", max_iterations=50)
    check(box_3d, doubled, result)


def test_gradient_on_a_resampled_path_bends_where_a_sparse_one_cannot(box_3d):
    # Three straight legs round the box: with two interior waypoints, whose length ratios the
    # optimiser keeps, the path cannot take the box's edge; resampled first, it nearly does.
    sparse = np.array([[2.0, 5.0, 5.0], [2.0, 9.5, 5.0], [8.0, 9.5, 5.0], [8.0, 5.0, 5.0]])
    plain = optimise(box_3d, sparse, "gradient")
    dense = optimise(box_3d, sparse, "gradient", waypoints=40)
    check(box_3d, sparse, plain)
    check(box_3d, sparse, dense)
    assert len(plain.path) == 4 and len(dense.path) >= 40
    assert plain.cost > OPT_3D * 1.02  # measured 7.885 against 7.657
    assert dense.cost < OPT_3D * 1.01  # 7.691
    # A path with as many waypoints as asked is left as it is.
    assert np.array_equal(optimise(box_3d, sparse, "gradient", waypoints=4).path, plain.path)


def test_shortcut_budget_scale_multiplies_the_model_budget(scene_cache):
    scene = scene_cache("default")
    path = plan(scene, "ib-rrt", max_iterations=300, seed=2).path
    budget = load_model().check_budget(scene.problem, path)
    for scale in (1, 3.0):
        scaled = optimise(scene, path, "shortcut", seed=5, budget_scale=scale)
        fixed = optimise(scene, path, "shortcut", seed=5, max_checks=round(scale * budget))
        assert np.array_equal(scaled.path, fixed.path)
    for bad in (0, -1.0, math.inf, math.nan, True, "2"):
        with pytest.raises(ValueError, match="budget_scale: expected a positive number"):
            optimise(scene, path, "shortcut", seed=5, budget_scale=bad)
    with pytest.raises(ValueError, match="budget_scale: scales the regressed budget, so not with time_budget"):
        optimise(scene, path, "shortcut", seed=5, budget_scale=2.0, time_budget=0.1)


def test_pruning_reaches_its_fixed_point(scene_cache):
    scene = scene_cache("forest")
    path = plan(scene, "ib-rrt", max_iterations=500, seed=4).path
    once = optimise(scene, path, "pruning")
    check(scene.problem, path, once)
    twice = optimise(scene, once.path, "pruning")
    assert np.array_equal(once.path, twice.path)
    p = once.path
    assert not any(scene.check_motion(p[i], p[i + 2]) for i in range(len(p) - 2))


def test_wrapping_with_prune_first_wraps_the_pruned_path(scene_cache):
    """``prune_first`` is path pruning, then the wrapping process on what is left: the same path
    as the two optimisers in a row, and on a densely sampled path fewer segment checks than
    wrapping alone (the nodes a pruning removes are not pulled first)."""
    scene = scene_cache("forest")
    path = discretise(scene.problem, plan(scene, "ib-rrt", max_iterations=500, seed=4).path, 0.5)
    both = optimise(scene, path, "wrapping", prune_first=True)
    check(scene.problem, path, both)
    in_a_row = optimise(scene, optimise(scene, path, "pruning").path, "wrapping")
    assert np.array_equal(both.path, in_a_row.path)
    plain = optimise(scene, path, "wrapping")
    check(scene.problem, path, plain)
    assert both.motion_checks < plain.motion_checks
    assert np.array_equal(optimise(scene, path, "wrapping", prune_first=False).path, plain.path)
    with pytest.raises(ValueError, match="prune_first: expected True or False, got 'yes'"):
        optimise(scene, path, "wrapping", prune_first="yes")


def test_random_shortcut_improves_with_more_budget(scene_cache):
    scene = scene_cache("default")
    path = plan(scene, "ib-rrt", max_iterations=300, seed=2).path
    short = [optimise(scene, path, "shortcut", seed=s, max_attempts=5).cost for s in range(6)]
    long = [optimise(scene, path, "shortcut", seed=s, max_attempts=300).cost for s in range(6)]
    # the same seed's first attempts are a prefix of the longer run's: never worse, and better on average
    assert all(b <= a + 1e-12 for a, b in zip(short, long, strict=True))
    assert np.mean(long) < np.mean(short)
    a = optimise(scene, path, "shortcut", seed=9, max_attempts=100)
    b = optimise(scene, path, "shortcut", seed=9, max_attempts=100)
    assert np.array_equal(a.path, b.path)
    with pytest.raises(ValueError, match="no natural end"):
        from oirrt3d.optimisers import shortcut

        shortcut(scene.problem, path, np.random.default_rng(0))


@pytest.mark.parametrize("name", list(OPTIMISERS))
def test_deadline_interrupts_every_optimiser(name):
    """An optimiser whose work takes far longer than its deadline says it was interrupted, makes
    at most the checks of one step after the deadline (one bisection of a segment for the
    gradient-based one), and returns a valid path, never longer than its input (how promptly in
    seconds: benchmarks/deadlines.py)."""
    calls = []
    problem = slow_box_2d(0.002, calls)
    path = discretise(problem, np.array(DETOUR_2D, float), 0.25)
    deadline = time.perf_counter() + 0.05
    r = optimise(problem, path, name, seed=0, deadline=deadline)
    assert r.interrupted, name
    late = sum(t >= deadline for t in calls)
    assert late <= 12, f"{name}: {late} checks after the deadline"
    assert verify_path(problem, r.path) and r.cost <= problem.space.path_length(path)


def slow_box_2d(seconds_per_check: float, calls: list | None = None) -> Problem:
    """``box_2d`` with motion checks that take time, so an optimiser runs long enough to be seen
    on its way (and to be interrupted); ``calls`` collects the time of each check."""
    lo, hi = np.array([4.0, 2.0]), np.array([6.0, 8.0])

    def motion(a, b):
        if calls is not None:
            calls.append(time.perf_counter())
        time.sleep(seconds_per_check)
        return not segment_hits_box(a, b, lo, hi)

    return Problem.from_functions([0, 0], [10, 10], [2, 5], [8, 5], lambda q: not np.all((q >= lo) & (q <= hi)), motion)


@pytest.mark.parametrize("name", list(OPTIMISERS))
def test_listener_sees_the_path_shorten_while_the_optimiser_runs(name):
    problem = slow_box_2d(0.002)
    path = discretise(problem, np.array(DETOUR_2D, float), 0.25)
    offered = []
    options = {"max_attempts": 150} if name == "shortcut" else {}
    r = optimise(problem, path, name, seed=0, listener=lambda p, c: offered.append((p, c)), **options)
    assert len(offered) >= 2, name
    costs = [c for _, c in offered]
    assert costs[0] < problem.space.path_length(path) and np.all(np.diff(costs) < 0)
    assert r.cost <= costs[-1] * (1 + 1e-12)  # the end (dropping collinear points) may round
    for p, c in offered:
        assert c == pytest.approx(problem.space.path_length(p))
        assert np.array_equal(p[0], path[0]) and np.array_equal(p[-1], path[-1])
        assert all(not segment_hits_box(a, b, [4, 2], [6, 8]) for a, b in zip(p[:-1], p[1:], strict=True))


def test_an_interrupted_optimiser_leaves_its_path_so_far_within_the_time_limit(monkeypatch):
    # On a clock that moves only with the checks, 2 ms each (so no outcome depends on how fast
    # or busy the machine is): the first path takes a few hundred checks, and wrapping it would
    # take longer than what is left of the limit, so the deadline interrupts it. What it had by
    # then counts at the limit: the trace has it, timed when it was offered, not when the
    # optimiser returned after the limit.
    now = [0.0]
    monkeypatch.setattr(time, "perf_counter", lambda: now[0])
    lo, hi = np.array([4.0, 2.0]), np.array([6.0, 8.0])

    def motion(a, b):
        now[0] += 0.002
        return not segment_hits_box(a, b, lo, hi)

    problem = Problem.from_functions(
        [0, 0], [10, 10], [2, 5], [8, 5], lambda q: not np.all((q >= lo) & (q <= hi)), motion
    )
    limit = 0.6
    r = plan(problem, "ib-rrt", time_limit=limit, seed=3, optimiser="wrapping", step_size=0.5)
    raw_first_time, raw_first = r.raw_trace[0]
    assert r.stats["optimiser_calls"] == 1  # the run ended inside its first optimisation,
    assert raw_first_time + r.stats["optimiser_time"] >= limit  # which returned at the limit
    assert cost_at(r.trace, limit) < raw_first  # with shorter paths offered on the way
    assert sum(1 for t, c in r.trace if t < limit and c < raw_first) >= 2
    assert r.trace[-1][1] == r.cost and verify_path(problem, r.path)


def test_bad_optimiser_arguments(box_3d):
    path = np.array(DETOUR_3D, float)
    with pytest.raises(ValueError, match="optimiser: expected one of"):
        optimise(box_3d, path, "smoothing")
    with pytest.raises(ValueError, match="bogus: not an option of the gradient optimiser"):
        optimise(box_3d, path, "gradient", bogus=1)
    with pytest.raises(ValueError, match="path: expected shape"):
        optimise(box_3d, path[:, :2], "pruning")
    with pytest.raises(ValueError, match="alpha_init"):
        optimise(box_3d, path, "gradient", alpha_init=1.5)
    with pytest.raises(ValueError, match="tolerance"):
        optimise(box_3d, path, "wrapping", tolerance=0.0)
    for bad in (2, 3.5, True, "40"):
        with pytest.raises(ValueError, match="waypoints: expected a whole number of at least 3"):
            optimise(box_3d, path, "gradient", waypoints=bad)


def test_shortcut_budget_model_is_stored_and_refits():
    model = load_model()
    assert model.time_r2 > 0.5
    import json

    from oirrt3d.optimisers.shortcut_budget import MODEL_FILE

    data = json.loads(MODEL_FILE.read_text())
    assert len(data["rows"]) >= 20 and "features" in data
    refit = fit(data["rows"])
    assert np.allclose(refit.time_coef, model.time_coef)
    # a longer path on a slower checker gets a longer budget
    problem = box_2d()
    short_path = np.array([[2, 5], [3, 9], [8, 5]], float)
    long_path = discretise(problem, np.array(DETOUR_2D, float), 0.2)
    assert model.time_budget(problem, long_path, 1e-3) >= model.time_budget(problem, short_path, 1e-3)
    assert model.time_budget(problem, long_path, 1e-2) >= model.time_budget(problem, long_path, 1e-4)
    assert model.t_min <= model.time_budget(problem, long_path, 1.0) <= model.t_max
    assert features(problem, long_path, 1e-3).shape == (4,)
    with pytest.raises(ValueError, match="at least 4 paths"):
        fit(data["rows"][:2])
    fake = ShortcutModel((0.0, 0.0, 0.0, 0.0), (math.log(77), 0.0, 0.0), 1.0, 1.0, checks_max=100)
    assert fake.check_budget(problem, long_path) == 77


PROPERTY = settings(max_examples=12)


@pytest.fixture(scope="module")
def random_scenes(tmp_path_factory):
    """Random worlds of boxes and spheres, each with a path from a seeded planner run."""
    folder = tmp_path_factory.mktemp("random")
    out = []
    rng = np.random.default_rng(123)
    while len(out) < 4:
        lines = [BOX_3D.split("[[obstacles]]")[0].replace('shape = "point"', 'shape = "sphere"\nradius = 0.2')]
        for _ in range(8):
            c = rng.uniform(1, 9, 3)
            if min(np.linalg.norm(c - [2, 5, 5]), np.linalg.norm(c - [8, 5, 5])) < 2.0:
                continue
            if rng.random() < 0.5:
                size = ", ".join(f"{v:.2f}" for v in rng.uniform(0.5, 3, 3))
                rpy = ", ".join(f"{v:.2f}" for v in rng.uniform(-1, 1, 3))
                geometry = f"box = [{size}]\nrpy = [{rpy}]"
            else:
                geometry = f"sphere = {rng.uniform(0.5, 1.5):.2f}"
            lines.append(f"[[obstacles]]\n{geometry}\nposition = [{c[0]:.2f}, {c[1]:.2f}, {c[2]:.2f}]\n")
        path = folder / f"world{len(out)}.toml"
        path.write_text("\n".join(lines))
        try:
            scene = load_scene(path)
        except ValueError:
            continue
        result = plan(scene, "ib-rrt", max_iterations=400, seed=len(out))
        if result.solved:
            out.append((scene, result.path))
    return out


@PROPERTY
@given(world=st.integers(0, 3), name=st.sampled_from(list(OPTIMISERS)), seed=st.integers(0, 1000))
def test_property_valid_never_longer_same_endpoints(random_scenes, world, name, seed):
    scene, path = random_scenes[world]
    rng = np.random.default_rng(seed)
    # a random valid path: the planner's, with random extra points along its segments
    t = np.sort(rng.random(rng.integers(0, 6)))
    k = rng.integers(0, len(path) - 1, len(t))
    extra = path[k] + t[:, None] * (path[k + 1] - path[k])
    noisy = np.insert(path, k + 1, extra, axis=0) if len(t) else path
    assert verify_path(scene.problem, noisy)
    kw = {"max_attempts": 60} if name == "shortcut" else {}
    result = optimise(scene, noisy, name, seed=seed, **kw)
    check(scene.problem, noisy, result)


def test_each_optimisers_options_are_a_checked_frozen_dataclass():
    import dataclasses
    import inspect

    from oirrt3d.optimisers import OPTIONS, gradient, options_for, shortcut, wrap

    # the dataclasses' defaults are the functions' own, so a run without options is the same
    for name, function in (("shortcut", shortcut), ("wrapping", wrap), ("gradient", gradient)):
        defaults = {p.name: p.default for p in inspect.signature(function).parameters.values()}
        for field in dataclasses.fields(OPTIONS[name]):
            if field.name in defaults:
                assert defaults[field.name] == field.default, (name, field.name)
    settings = options_for("gradient", {"alpha_init": 0.1, "constraints": "equality"})
    assert (settings.alpha_init, settings.constraints, settings.max_iterations) == (0.1, "equality", 200)
    with pytest.raises(dataclasses.FrozenInstanceError):
        settings.eps = 1.0  # type: ignore[misc]
    for name, options, message in (
        ("wrapping", {"max_passes": 0}, "max_passes: expected a positive whole number"),
        ("wrapping", {"rel_tol": -1.0}, "rel_tol: expected a positive number"),
        ("wrapping", {"prune_first": "yes"}, "prune_first: expected True or False"),
        ("shortcut", {"max_checks": 2.5}, "max_checks: expected a positive whole number"),
        ("shortcut", {"budget_scale": 0}, "budget_scale: expected a positive number"),
        ("shortcut", {"budget_scale": 2.0, "max_checks": 10}, "budget_scale: scales the regressed budget"),
        ("gradient", {"alpha_init": 1.5}, r"alpha_init: expected a number in \(0, 1\)"),
        ("gradient", {"waypoints": 2}, "waypoints: expected a whole number of at least 3"),
        ("pruning", {"eps": 1.0}, "eps: not an option of the pruning optimiser"),
        ("sorting", {}, "optimiser: expected one of"),
    ):
        with pytest.raises(ValueError, match=message):
            options_for(name, options)


def test_random_shortcut_ends_on_a_path_that_is_already_straight():
    """A straight path has nothing to shortcut: every attempt is passed over without a check, so
    a budget of checks alone never ran out (the run hung). It returns the path now."""
    problem = Problem.from_functions([0, 0], [10, 10], [1, 1], [9, 9], lambda q: True)
    straight = np.array([[1.0, 1.0], [3.0, 3.0], [6.0, 6.0], [9.0, 9.0]])
    result = optimise(problem, straight, "shortcut", seed=0)  # no deadline: the check budget
    assert result.path[0].tolist() == [1, 1] and result.path[-1].tolist() == [9, 9]
    assert result.cost == pytest.approx(8 * math.sqrt(2))
