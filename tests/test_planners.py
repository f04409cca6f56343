import math
import threading
import time

import numpy as np
import pytest
from oracles import segment_hits_box

import oirrt3d
from oirrt3d import Problem
from oirrt3d.optimisers import OPTIMISERS
from oirrt3d.planners import PLANNERS, make_planner, plan, planner_names
from oirrt3d.problem import verify_path

# scene -> (seed, iteration cap): the cap is several times what the seed needs for a first path
SCENES = {
    "default": (1, 3000),
    "forest": (1, 3000),
    "windows": (1, 15000),
    "trap": (3, 15000),
    "maze": (1, 20000),
    "clutter": (1, 2000),
    "ground": (1, 3000),
    "piano": (1, 5000),
    "Easy": (1, 2000),
}


def check_result(problem, result):
    assert result.solved, result.planner
    path = result.path
    assert path.shape[1] == problem.dimension
    assert np.array_equal(path[0], problem.start)
    assert problem.space.distance(path[-1], problem.goal) <= problem.goal_tolerance + 1e-9
    assert result.cost == pytest.approx(problem.space.path_length(path))
    assert all(problem.checker.check_motion(a, b) for a, b in zip(path[:-1], path[1:], strict=True))
    assert verify_path(problem, path)
    costs = [c for _, c in result.trace]
    times = [t for t, _ in result.trace]
    assert costs and all(b <= a for a, b in zip(costs, costs[1:], strict=False))
    assert all(b >= a for a, b in zip(times, times[1:], strict=False))
    assert costs[-1] == pytest.approx(result.cost)
    assert result.cost >= problem.space.distance(problem.start, problem.goal) - 1e-9


@pytest.mark.parametrize("planner", list(PLANNERS))
@pytest.mark.parametrize("name", list(SCENES))
def test_every_planner_solves_every_scene(scene_cache, name, planner):
    seed, cap = SCENES[name]
    if planner == "ikn-rrt":
        cap //= 3  # it tries up to k parents an iteration, and needs fewer iterations
    scene = scene_cache(name)
    result = plan(scene, planner, max_iterations=cap, seed=seed)
    check_result(scene.problem, result)
    stats = result.stats
    assert stats["iterations"] == cap
    assert stats["motion_checks"] > 0 and stats["check_time"] > 0 and stats["backend_time"] > 0
    assert stats["trees"] >= 1 and stats["nodes"] >= 2


@pytest.mark.parametrize("planner", list(PLANNERS))
def test_runs_are_reproducible_bit_for_bit(scene_cache, planner):
    scene = scene_cache("default")
    a = plan(scene, planner, max_iterations=1500, seed=7)
    b = plan(scene, planner, max_iterations=1500, seed=7)
    assert np.array_equal(a.path, b.path) and a.cost == b.cost
    assert [c for _, c in a.trace] == [c for _, c in b.trace]
    assert a.stats["motion_checks"] == b.stats["motion_checks"] and a.stats["nodes"] == b.stats["nodes"]
    c = plan(scene, planner, max_iterations=1500, seed=8)
    assert not np.array_equal(a.path, c.path)


def hyperbox_problem(n):
    """[0, 10]^n with a wall across axis 0 (a slot at 7 < q1 < 9.5 goes through) and a hyper-cube
    near the start, as boxes with the user's own exact state and segment checks."""
    big = 1e9
    boxes = [
        (np.r_[4.5, -big, [-big] * (n - 2)], np.r_[5.5, 7.0, [big] * (n - 2)]),
        (np.r_[4.5, 9.5, [-big] * (n - 2)], np.r_[5.5, big, [big] * (n - 2)]),
        (np.full(n, 1.5), np.full(n, 3.5)),
    ]

    def valid(q):
        return not any(np.all((q >= lo) & (q <= hi)) for lo, hi in boxes)

    def motion(a, b):
        return not any(segment_hits_box(a, b, lo, hi) for lo, hi in boxes)

    start, goal = np.full(n, 1.0), np.full(n, 9.0)
    return Problem.from_functions(np.zeros(n), np.full(n, 10.0), start, goal, valid, motion)


@pytest.mark.parametrize("n", [2, 5, 10])
@pytest.mark.parametrize("planner", list(PLANNERS))
def test_dimension_generic_with_user_checks(n, planner):
    problem = hyperbox_problem(n)
    assert not problem.checker.check_motion(problem.start, problem.goal)
    result = plan(problem, planner, max_iterations=3000, seed=3)
    check_result(problem, result)


def test_goal_tolerance_region():
    # An exact segment test: a sampled one may clip the wall's corner, which verify_path would catch.
    wall_lo, wall_hi = np.array([4.0, -1.0]), np.array([6.0, 8.0])
    problem = Problem.from_functions(
        [0, 0],
        [10, 10],
        [1, 1],
        [9, 9],
        lambda q: not (4 <= q[0] <= 6 and q[1] <= 8),
        lambda a, b: not segment_hits_box(a, b, wall_lo, wall_hi),
        goal_tolerance=0.5,
    )
    for planner in PLANNERS:
        result = oirrt3d.plan(problem, planner, max_iterations=3000, seed=1)  # the top-level API
        assert result.solved
        assert problem.space.distance(result.path[-1], problem.goal) <= 0.5 + 1e-9
        assert verify_path(problem, result.path)


def test_an_obvious_problem_stops_at_the_optimum():
    problem = Problem.from_functions([0, 0], [10, 10], [1, 1], [9, 9], lambda q: True)
    result = plan(problem, "ib-rrt", max_iterations=100000, seed=0)
    assert result.cost == pytest.approx(8 * math.sqrt(2))
    assert result.stats["iterations"] < 10000  # stopped early: nothing left to improve


def test_irrt_star_converges_and_beats_ib_rrt(scene_cache):
    scene = scene_cache("default")
    star = plan(scene, "i-rrt-star", max_iterations=6000, seed=1)
    assert len(star.trace) >= 5
    assert star.cost < 1.1 * scene.space.distance(scene.start, scene.goal) * 1.2
    rrt = plan(scene, "ib-rrt", max_iterations=6000, seed=1)
    assert star.cost < rrt.cost


def test_tree_pruning_shrinks_the_tree(scene_cache):
    scene = scene_cache("forest")
    planner = make_planner(scene, "i-rrt-star")
    sizes = []
    planner.solve(max_iterations=4000, seed=2, progress=lambda p: sizes.append(p.nodes), progress_interval=0.0)
    assert any(b < a for a, b in zip(sizes, sizes[1:], strict=False)), "the tree never shrank"
    unpruned = make_planner(scene, "i-rrt-star", prune_threshold=0.0)
    assert unpruned.options.prune_threshold == 0.0


def test_stop_from_another_thread(scene_cache):
    scene = scene_cache("maze")
    planner = make_planner(scene, "i-rrt-star")
    timer = threading.Timer(0.3, planner.stop)
    t0 = time.perf_counter()
    timer.start()
    result = planner.solve(time_limit=30.0, seed=0)
    assert time.perf_counter() - t0 < 2.0
    assert result.stats["time"] < 2.0


def test_time_limit_is_respected(scene_cache):
    scene = scene_cache("windows")
    t0 = time.perf_counter()
    result = plan(scene, "ikn-rrt", time_limit=0.5, seed=0)
    assert time.perf_counter() - t0 < 1.5
    assert result.stats["time"] < 1.2


def test_progress_reports_are_bounded_and_complete(scene_cache):
    scene = scene_cache("default")
    for planner in PLANNERS:
        reports = []
        p = make_planner(scene, planner)
        result = p.solve(time_limit=1.0, seed=1, progress=reports.append)
        assert 3 <= len(reports) <= 1.0 / 0.1 + 3
        gaps = np.diff([r.elapsed for r in reports[:-1]])
        assert np.all(gaps >= 0.09)
        assert reports[-1].best_cost == result.cost
        assert any(r.best_path is not None for r in reports)
        # replaying the reports rebuilds the final tree's edges
        edges = []
        for r in reports:
            if r.tree_edges is not None:
                edges = list(r.tree_edges)
            edges.extend(r.new_edges)
        assert len(edges) == reports[-1].nodes - 1 or planner == "i-rrt-star"
        assert r.stats["motion_checks"] > 0


@pytest.mark.parametrize(
    "kwargs, message",
    [
        ({"planner": "rrt"}, "planner: expected one of"),
        ({"planner": "ib-rrt", "k": 3}, "k: IB-RRT uses k = 1"),
        ({"planner": "ikn-rrt", "k": 1}, "k: IKN-RRT needs an integer k >= 2"),
        ({"planner": "ib-rrt", "step_size": -1.0}, "step_size"),
        ({"planner": "ib-rrt", "goal_bias": 1.5}, "goal_bias"),
        ({"planner": "i-rrt-star", "neighbourhood": "all"}, "neighbourhood"),
        ({"planner": "ib-rrt", "first_tree": "bidirectional"}, "first_tree: expected one of"),
        ({"planner": "ikn-rrt", "informed_cost": "raw"}, "informed_cost: expected one of"),
        ({"planner": "i-rrt-star", "informed_cost": "planner"}, "informed_cost: not an option of i-rrt-star"),
        ({"planner": "i-rrt-star", "bogus": 1}, "bogus: not an option of i-rrt-star"),
        ({"planner": "ib-rrt", "time_limit": -1.0}, "time_limit"),
        ({"planner": "ib-rrt", "max_iterations": 0}, "max_iterations"),
    ],
)
def test_bad_planner_arguments(scene_cache, kwargs, message):
    with pytest.raises(ValueError, match=message):
        plan(scene_cache("default"), **kwargs)


def test_k_nearest_rewiring_and_literal_alg3(scene_cache):
    scene = scene_cache("default")
    check_result(scene.problem, plan(scene, "i-rrt-star", neighbourhood="k-nearest", max_iterations=2000, seed=1))
    literal = plan(scene, "ib-rrt", restart_on_improvement=False, tree_iterations=400, max_iterations=3000, seed=1)
    check_result(scene.problem, literal)
    assert literal.stats["trees"] >= 3


OPTIMISED = [(p, o) for p in PLANNERS for o in OPTIMISERS]


@pytest.mark.parametrize("planner, optimiser", OPTIMISED)
@pytest.mark.parametrize("name", list(SCENES))
def test_every_optimised_planner_solves_every_scene(scene_cache, name, planner, optimiser):
    seed, cap = SCENES[name]
    if planner == "ikn-rrt":
        cap //= 3
    scene = scene_cache(name)
    result = plan(scene, planner, max_iterations=cap, seed=seed, optimiser=optimiser)
    check_result(scene.problem, result)
    assert result.planner == f"{OPTIMISERS[optimiser]} O{PLANNERS[planner]}"
    assert result.stats["optimiser_calls"] >= 1 and result.stats["optimiser_time"] > 0
    # the incumbent is never worse than the planner's own path at the same moment
    # every planner path enters the incumbent trace when it is found, the optimiser's paths later
    assert result.raw_trace and result.trace[0] == result.raw_trace[0]
    assert set(result.raw_trace) <= set(result.trace)
    times, costs = np.array(result.trace).T
    assert np.all(np.diff(times) >= 0) and np.all(np.diff(costs) < 0)
    assert costs[-1] == result.cost


def test_optimised_runs_are_reproducible(scene_cache):
    scene = scene_cache("forest")
    runs = [(optimiser, "optimised") for optimiser in OPTIMISERS] + [("wrapping", "planner")]
    for optimiser, bound in runs:
        a, b = (
            plan(scene, "ib-rrt", max_iterations=800, seed=5, optimiser=optimiser, informed_cost=bound)
            for _ in range(2)
        )
        assert np.array_equal(a.path, b.path) and a.cost == b.cost, optimiser
        # the optimiser's paths on the way enter the trace at most every 20 ms of its running
        # time, so only those entries may differ; the planner's own paths may not
        assert [c for _, c in a.raw_trace] == [c for _, c in b.raw_trace], optimiser


def test_optimiser_time_counts_inside_the_time_limit(scene_cache):
    scene = scene_cache("Easy")
    t0 = time.perf_counter()
    result = plan(scene, "i-rrt-star", time_limit=1.0, seed=0, optimiser="gradient")
    assert time.perf_counter() - t0 < 1.6
    assert result.stats["optimiser_time"] <= result.stats["time"]


def test_optimised_planners_converge_faster(scene_cache):
    scene = scene_cache("default")
    base = plan(scene, "ib-rrt", max_iterations=2000, seed=3)
    for optimiser in ("shortcut", "wrapping", "gradient"):
        opt = plan(scene, "ib-rrt", max_iterations=2000, seed=3, optimiser=optimiser)
        assert opt.cost < base.cost, optimiser


def test_optimiser_arguments(scene_cache):
    with pytest.raises(ValueError, match="optimiser: expected one of"):
        plan(scene_cache("default"), "ib-rrt", max_iterations=10, optimiser="smooth")
    with pytest.raises(ValueError, match="optimiser_options: given without an optimiser"):
        plan(scene_cache("default"), "ib-rrt", max_iterations=10, optimiser_options={"eps": 1.0})
    names = planner_names()
    assert len(names) == 15 and len({n for _, _, n in names}) == 15
    assert ("i-rrt-star", "gradient", "GB OI-RRT*") in names and ("ib-rrt", "shortcut", "RS OIB-RRT") in names


@pytest.mark.parametrize("planner", list(PLANNERS))
def test_batched_targets_match_a_fresh_computation_every_iteration(scene_cache, planner):
    """The target stream draws ahead; every target it hands out must be what computing it afresh
    against the current tree and best cost gives: the k nearest nodes, the steered points, their
    costs, (for samples) membership of the current informed set, and the segment check it did
    ahead of use, if any. (Targets passed over, see the test below, are never handed out.)"""
    scene = scene_cache("windows")
    p = make_planner(scene, planner)
    stream, space, checked, prechecked, passed, exhausted = p.targets, scene.space, [], [], [], []
    original = stream.next

    def next_checked(tree, rng, cost, *bound_and_limit):
        t = original(tree, rng, cost, *bound_and_limit)
        passed.append(stream.passed)
        if t is None:
            return t
        d = space.distance(tree.points, t.point)
        k = min(stream.k, len(tree))
        assert sorted(d[t.parents].tolist()) == pytest.approx(np.sort(d)[:k].tolist())
        for c, i in enumerate(t.parents):
            a, d = tree.points[i], space.distance(tree.points[i], t.point)
            expected = t.point if d <= p.step else a + (p.step / d) * (t.point - a)
            assert np.allclose(t.new[c], expected)
            assert t.length[c] == pytest.approx(space.distance(tree.points[i], expected))
            assert t.to_goal[c] == pytest.approx(space.distance(expected, scene.goal))
            assert t.from_start[c] == pytest.approx(space.distance(expected, scene.start))
        costs = tree.cost[t.parents] + np.array(t.length)
        assert np.all(np.diff(costs) >= -1e-12)
        if not np.array_equal(t.point, scene.goal):
            assert p.sampler.heuristic(t.point) <= cost + 1e-9
        if t.checked is not None:  # checked ahead: the segment as it is now
            assert t.checked == scene.checker.check_motion(tree.points[t.parents[0]], t.new[0])
            prechecked.append(t.checked)
            if not t.checked:  # for IB-RRT, only when the pass-over limit was used up
                exhausted.append(bound_and_limit[1:] == (stream.passed,))
        checked.append(len(tree))
        return t

    stream.next = next_checked
    result = p.solve(max_iterations=4000, seed=3)
    assert result.solved and len(checked) + sum(passed) > 3000 and max(checked) > 100
    if planner == "ib-rrt":  # a lone candidate checked ahead and found blocked is passed over
        assert len(prechecked) > 500 and all(exhausted) and len(exhausted) < 5
    else:
        assert len(prechecked) > 1000 and 0 < np.mean(prechecked) < 1


@pytest.mark.parametrize(
    "planner, scene_name", [("ib-rrt", "Easy"), ("ikn-rrt", "Easy"), ("ib-rrt", "forest"), ("ib-rrt", "windows")]
)
def test_targets_passed_over_change_nothing(scene_cache, planner, scene_name, monkeypatch):
    """The RRTs let the target stream pass over targets whose every candidate ends at the cost
    bound, and (k = 1) those whose one segment it checked ahead and found blocked. The run must
    be the one that tries each of them, iteration for iteration: same paths, checks, trees and
    iteration count, within the run's iteration limit and the trees'. On windows the first tree
    grows to thousands of nodes, most of whose targets' segments are blocked."""
    import oirrt3d.planners.rrt as rrt

    scene = scene_cache(scene_name)
    iterations = 30000 if planner == "ib-rrt" else 4000
    p = make_planner(scene, planner)
    passed, unsolved, original = [], [], p.targets.next

    def counting(tree, rng, cost, *args):
        t = original(tree, rng, cost, *args)
        passed.append(p.targets.passed)
        unsolved.append(cost == math.inf)
        return t

    p.targets.next = counting
    fast = p.solve(max_iterations=iterations, seed=4)
    monkeypatch.setattr(rrt, "_PASS_MAX", 0)
    slow = plan(scene, planner, max_iterations=iterations, seed=4)
    assert fast.solved and sum(passed) > iterations // 10, "targets must be passed over"
    if scene_name == "windows":
        assert sum(n for n, u in zip(passed, unsolved, strict=True) if u) > 2000, "blocked ones before a path"
    assert fast.stats["iterations"] == slow.stats["iterations"] == iterations
    for key in ("motion_checks", "nodes", "trees"):
        assert fast.stats[key] == slow.stats[key], key
    assert np.array_equal(fast.path, slow.path) and fast.raw_trace[-1][1] == slow.raw_trace[-1][1]
    assert [c for _, c in fast.raw_trace] == [c for _, c in slow.raw_trace]


@pytest.mark.parametrize(
    "planner, scene_name, iterations, seed",
    [("ib-rrt", "forest", 3000, 6), ("i-rrt-star", "default", 3000, 6), ("ib-rrt", "windows", 20000, 3)],
)
def test_targets_computed_afresh_in_small_trees_change_nothing(scene_cache, planner, scene_name, iterations, seed):
    """Before a first path, in trees under ``fresh_below`` nodes, the stream computes each target
    from a scan of the tree instead of keeping a batch up to date. The runs must be those of the
    batches: same samples, same nearest nodes, same paths (on windows the first tree outgrows
    the scans before it finds a path)."""
    scene = scene_cache(scene_name)
    fresh, kept = make_planner(scene, planner), make_planner(scene, planner)
    kept.targets.fresh_below = 0
    scans, original = [], fresh.targets._fresh_target

    def scanning(tree, r):
        scans.append(len(tree))
        return original(tree, r)

    fresh.targets._fresh_target = scanning
    a, b = fresh.solve(max_iterations=iterations, seed=seed), kept.solve(max_iterations=iterations, seed=seed)
    assert len(scans) > 20 and max(scans) < fresh.targets.fresh_below, "small trees must scan"
    if scene_name == "windows":
        assert max(scans) == fresh.targets.fresh_below - 1
    assert a.solved and np.array_equal(a.path, b.path)
    assert [c for _, c in a.raw_trace] == [c for _, c in b.raw_trace]
    assert a.stats["nodes"] == b.stats["nodes"] and a.stats["iterations"] == b.stats["iterations"]
    # checks done ahead of use may fall differently where the two part; no more than a few
    assert abs(a.stats["motion_checks"] - b.stats["motion_checks"]) <= 5


@pytest.mark.parametrize("optimiser", [None, "shortcut"])
def test_stop_when_solved_returns_at_the_first_path(scene_cache, optimiser):
    scene = scene_cache("windows")
    first = plan(scene, "ib-rrt", max_iterations=20000, seed=1, optimiser=optimiser)
    p = make_planner(scene, "ib-rrt", optimiser)
    quick = p.solve(max_iterations=20000, seed=1, stop_when_solved=True)
    check_result(scene.problem, quick)
    assert len(quick.raw_trace) == 1 and len(quick.trace) == (1 if optimiser is None else 2)
    # the same run up to its first path, then stopped there
    assert quick.raw_trace[0][1] == first.raw_trace[0][1]
    assert quick.stats["iterations"] < first.stats["iterations"]
    assert p.solve(max_iterations=20000, seed=1).stats["iterations"] == first.stats["iterations"]


@pytest.mark.parametrize("planner", list(PLANNERS))
def test_checking_segments_ahead_changes_nothing_but_speed(scene_cache, planner):
    scene = scene_cache("windows")
    ahead = make_planner(scene, planner)
    alone = make_planner(scene, planner)
    assert ahead.targets.check_motions is not None
    alone.targets.check_motions = None
    a, b = (p.solve(max_iterations=6000, seed=3) for p in (ahead, alone))
    assert (
        a.solved
        and a.raw_trace[0][1] == b.raw_trace[0][1]
        and [c for _, c in a.raw_trace] == [c for _, c in b.raw_trace]
    )
    assert np.array_equal(a.path, b.path) and a.stats["nodes"] == b.stats["nodes"]
    # the checks done ahead and not used are the only extra ones
    assert b.stats["motion_checks"] <= a.stats["motion_checks"] <= 1.2 * b.stats["motion_checks"]


@pytest.mark.parametrize("planner", ["ib-rrt", "ikn-rrt"])
def test_rrt_connect_first_tree(scene_cache, planner):
    scene = scene_cache("trap")
    p = make_planner(scene, planner, first_tree="connect")
    grown = []
    original = p._extend

    def extend(tree, q, steps):  # which tree each extension grows
        grown.append(tree.points[0].tolist())
        return original(tree, q, steps)

    p._extend = extend
    first = p.solve(max_iterations=20000, seed=2, stop_when_solved=True)
    check_result(scene.problem, first)
    assert first.stats["trees"] == 1 and len(first.raw_trace) == 1
    # both trees grew: one rooted at the start, one at the goal
    assert {tuple(r) for r in grown} == {tuple(scene.start.tolist()), tuple(scene.goal.tolist())}
    # after the first path the paper's informed trees take over and improve it
    p._extend = original
    longer = p.solve(max_iterations=first.stats["iterations"] + 16000, seed=2)
    check_result(scene.problem, longer)
    assert longer.raw_trace[0][1] == first.raw_trace[0][1] and longer.cost < first.cost
    assert longer.stats["trees"] > 1
    again = plan(scene, planner, first_tree="connect", max_iterations=first.stats["iterations"] + 16000, seed=2)
    assert np.array_equal(again.path, longer.path)


@pytest.mark.parametrize("planner, iterations", [("ib-rrt", 20000), ("ikn-rrt", 5000)])
def test_informed_cost_of_the_planners_own_path(scene_cache, planner, iterations):
    scene = scene_cache("forest")
    space = scene.problem.space
    kw = {"max_iterations": iterations, "seed": 1, "optimiser": "wrapping"}
    paper = plan(scene, planner, **kw)
    reports = []
    own = plan(scene, planner, informed_cost="planner", progress=reports.append, **kw)
    check_result(scene.problem, own)
    assert own.raw_trace[0][1] == paper.raw_trace[0][1]  # the same first tree
    raw = [c for _, c in own.raw_trace]
    assert all(b < a for a, b in zip(raw, raw[1:], strict=False))
    # every improvement on the planner's own best is optimised, including tree paths longer than
    # the optimised incumbent when found, which the paper's bound would have cut off
    assert own.stats["optimiser_calls"] == len(raw) > paper.stats["optimiser_calls"]
    assert sum(c > min(ci for ti, ci in own.trace if ti <= t) for t, c in own.raw_trace[1:]) >= 2
    assert own.cost < raw[-1]
    # progress shows each incumbent with the planner path it was optimised from
    shown = [(r.best_path, r.raw_path) for r in reports if r.best_path is not None]
    assert shown
    for best, raw_path in shown:
        assert min(abs(space.path_length(raw_path) - c) for c in raw) < 1e-9
        assert space.path_length(best) <= space.path_length(raw_path) + 1e-9
    # without an optimiser the two bounds are one
    a = plan(scene, planner, max_iterations=3000, seed=2)
    b = plan(scene, planner, max_iterations=3000, seed=2, informed_cost="planner")
    assert np.array_equal(a.path, b.path) and [c for _, c in a.trace] == [c for _, c in b.trace]
