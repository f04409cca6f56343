import math
import threading

import numpy as np
import pytest
from oracles import segment_hits_box

import oirrt3d
from oirrt3d import Problem
from oirrt3d.optimisers import OPTIMISERS
from oirrt3d.planners import PLANNERS, InformedRRTOptions, make_planner, plan, planner_names
from oirrt3d.problem import verify_path
from oirrt3d.results import cost_at
from oirrt3d.sampling import InformedSampler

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
    "Easy": (1, 8000),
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


def hyperbox_checks(n):
    """[0, 10]^n with a wall across axis 0 (a slot at 7 < q1 < 9.5 goes through) and a hyper-cube
    near the start, as boxes: the user's own exact state and segment checks."""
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

    return valid, motion


def hyperbox_problem(n, motion=None):
    valid, exact = hyperbox_checks(n)
    start, goal = np.full(n, 1.0), np.full(n, 9.0)
    return Problem.from_functions(np.zeros(n), np.full(n, 10.0), start, goal, valid, motion or exact)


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


@pytest.mark.slow
def test_irrt_star_converges_where_ib_rrt_does_not(scene_cache):
    """Over ten seeds: I-RRT*'s cost keeps falling with more iterations and ends below IB-RRT's
    (the paper's non-converging benchmark) at the same iteration count, at the median."""
    scene = scene_cache("default")
    star = [plan(scene, "i-rrt-star", max_iterations=3000, seed=s) for s in range(10)]
    rrt = [plan(scene, "ib-rrt", max_iterations=3000, seed=s) for s in range(10)]
    assert all(r.solved for r in star + rrt)
    assert np.median([len(r.trace) for r in star]) >= 5, "I-RRT* improves its path many times"
    assert np.median([r.cost for r in star]) < np.median([r.cost for r in rrt])
    early = [cost_at(r.trace, r.trace[0][0]) for r in star]
    assert np.median([r.cost for r in star]) < np.median(early)


def test_tree_pruning_removes_what_cannot_improve(scene_cache):
    """Pruning removes the nodes whose d(start, v) + d(v, goal) exceeds the best cost (unless a
    descendant is kept). A prune follows whenever the best cost falls by ``prune_threshold``, so at
    the end few nodes lie outside final cost / (1 - prune_threshold); with a threshold that prunes
    only at the first path, many more do."""
    scene = scene_cache("forest")

    def outside(threshold: float, seed: int) -> tuple[float, list[int]]:
        planner = make_planner(scene, "i-rrt-star", prune_threshold=threshold)
        sizes: list[int] = []
        result = planner.solve(
            max_iterations=4000, seed=seed, progress=lambda p: sizes.append(p.nodes), progress_interval=0.0
        )
        assert result.solved
        h = planner.sampler.heuristic(planner.tree.points)
        return float(np.mean(h > result.cost / (1.0 - 0.05) + 1e-9)), sizes

    for seed in range(3):
        pruned, sizes = outside(0.05, seed)
        assert any(b < a for a, b in zip(sizes, sizes[1:], strict=False)), "the tree never shrank"
        once, _ = outside(0.999, seed)
        assert pruned < 0.5 * once, (pruned, once)


def test_stop_from_another_thread(scene_cache):
    """stop() from another thread ends a solve that would otherwise run for an hour, and the
    request is used up by it: the next solve runs to its own limit."""
    scene = scene_cache("maze")
    planner = make_planner(scene, "i-rrt-star")
    started = threading.Event()
    stopper = threading.Thread(target=lambda: (started.wait(60), planner.stop()))
    stopper.start()
    result = planner.solve(time_limit=3600.0, seed=0, progress=lambda p: started.set(), progress_interval=0.0)
    stopper.join()
    assert result.stats["time"] < 3600.0
    again = planner.solve(max_iterations=300, seed=0)
    assert again.stats["iterations"] == 300


def test_time_limit_ends_the_run(scene_cache):
    """A run with only a time limit ends by it (how promptly is measured by
    benchmarks/deadlines.py, not here)."""
    scene = scene_cache("windows")
    result = plan(scene, "ikn-rrt", time_limit=0.3, seed=0)
    assert result.stats["time"] >= 0.3 and result.stats["iterations"] > 0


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
        ({"planner": "i-rrt-star", "first_tree": "bit"}, "first_tree: expected one of"),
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


@pytest.mark.slow
@pytest.mark.parametrize("planner, optimiser", OPTIMISED)
@pytest.mark.parametrize("name", list(SCENES))
def test_every_optimised_planner_solves_every_scene(scene_cache, name, planner, optimiser):
    seed, cap = SCENES[name]
    if planner == "ikn-rrt":
        cap //= 3
    if (name, planner) == ("Easy", "i-rrt-star"):
        cap //= 2  # its first path comes at 2549; the rest of 8000 cost 30 s of rewiring per optimiser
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
    result = plan(scene, "ib-rrt", time_limit=1.0, seed=0, optimiser="gradient", first_tree="connect")
    assert result.solved and 0 < result.stats["optimiser_time"] <= result.stats["time"]


@pytest.mark.slow
def test_optimised_planners_converge_faster(scene_cache):
    """The paper's claim at small scale: over eight seeds each optimised IB-RRT ends below the
    plain IB-RRT at the median, at the same iteration count."""
    scene = scene_cache("default")
    seeds = range(8)
    base = np.median([plan(scene, "ib-rrt", max_iterations=2000, seed=s).cost for s in seeds])
    for optimiser in ("shortcut", "wrapping", "gradient"):
        costs = [plan(scene, "ib-rrt", max_iterations=2000, seed=s, optimiser=optimiser).cost for s in seeds]
        assert np.median(costs) < base, optimiser


def test_optimiser_arguments(scene_cache):
    with pytest.raises(ValueError, match="optimiser: expected one of"):
        plan(scene_cache("default"), "ib-rrt", max_iterations=10, optimiser="smooth")
    with pytest.raises(ValueError, match="optimiser_options: given without an optimiser"):
        plan(scene_cache("default"), "ib-rrt", max_iterations=10, optimiser_options={"eps": 1.0})
    names = planner_names()
    assert len(names) == 15 and len({n for _, _, n in names}) == 15
    assert ("i-rrt-star", "gradient", "GB OI-RRT*") in names and ("ib-rrt", "shortcut", "RS OIB-RRT") in names


@pytest.mark.parametrize("optimiser", [None, "shortcut"])
def test_stop_when_solved_returns_at_the_first_path(scene_cache, optimiser):
    scene = scene_cache("windows")
    first = plan(scene, "ib-rrt", max_iterations=20000, seed=1, optimiser=optimiser)
    p = make_planner(scene, "ib-rrt", optimiser)
    quick = p.solve(max_iterations=20000, seed=1, stop_when_solved=True)
    check_result(scene.problem, quick)
    assert len(quick.raw_trace) == 1 and quick.trace[0] == quick.raw_trace[0]
    if optimiser is None:
        assert len(quick.trace) == 1
    else:  # its optimisation, whose shorter paths on the way (offered at most every 20 ms) count too
        costs = [c for _, c in quick.trace]
        assert len(costs) >= 2 and np.all(np.diff(costs) < 0) and costs[-1] == quick.cost
    # the same run up to its first path, then stopped there
    assert quick.raw_trace[0][1] == first.raw_trace[0][1]
    assert quick.stats["iterations"] < first.stats["iterations"]
    assert p.solve(max_iterations=20000, seed=1).stats["iterations"] == first.stats["iterations"]


# (planner, scene, iterations, seed, options): each exercises part of the batched stream: targets
# scanned afresh in small trees (every IB-RRT run starts so), trees that outgrow the scans before
# a path (windows), targets passed over at the cost bound (Easy: most iterations after a first
# path) or blocked when checked ahead (windows, trap), checks ahead in batches (sphere robots),
# k = 10, I-RRT*'s pruning, an optimiser, RRT-Connect's first path, and a user's own 10-D checks.
EQUAL_RUNS = [
    ("ib-rrt", "default", 3000, 1, {}),
    ("ib-rrt", "windows", 20000, 3, {}),
    ("ib-rrt", "trap", 15000, 3, {}),
    ("ib-rrt", "Easy", 30000, 4, {}),
    ("ikn-rrt", "windows", 4000, 3, {}),
    ("ikn-rrt", "Easy", 4000, 4, {}),
    ("i-rrt-star", "default", 3000, 6, {}),
    ("i-rrt-star", "piano", 3000, 1, {}),
    ("ib-rrt", "forest", 3000, 1, {"optimiser": "wrapping", "first_tree": "connect", "informed_cost": "planner"}),
    ("ikn-rrt", "hyperbox-10", 3000, 3, {}),
]


@pytest.mark.parametrize("planner, name, iterations, seed, options", EQUAL_RUNS)
def test_batched_targets_run_as_the_plain_iteration(scene_cache, planner, name, iterations, seed, options):
    """The batched target stream is an accelerator of the plain iteration (sample, k nearest,
    steer, bound, check): an iteration-capped run is the same with ``batched_targets=False``:
    the same paths, costs, trees and iterations, and the same segment checks but for those the
    stream checked ahead for targets that changed before their use."""
    problem = hyperbox_problem(10) if name == "hyperbox-10" else scene_cache(name)
    kw = {"max_iterations": iterations, "seed": seed, **options}
    fast, plain = plan(problem, planner, **kw), plan(problem, planner, batched_targets=False, **kw)
    assert fast.solved and plain.solved
    assert np.array_equal(fast.path, plain.path) and fast.cost == plain.cost
    assert [c for _, c in fast.raw_trace] == [c for _, c in plain.raw_trace]
    for key in ("iterations", "nodes", "trees", "state_checks"):
        assert fast.stats[key] == plain.stats[key], key
    assert plain.stats["passed_over"] == 0
    checker = problem.problem.checker if hasattr(problem, "problem") else problem.checker
    if checker.specs.batched_motions:
        assert plain.stats["motion_checks"] <= fast.stats["motion_checks"] <= 1.2 * plain.stats["motion_checks"]
    else:
        assert fast.stats["motion_checks"] == plain.stats["motion_checks"]
    if planner == "ib-rrt" and name in ("windows", "Easy"):
        assert fast.stats["passed_over"] > iterations // 4, "the run must exercise the pass-over"


def test_rrt_connect_grows_a_tree_from_each_end():
    """RRT-Connect's first path: a user's own segment check sees segments leave both the start
    and the goal, and the run then goes on with the paper's informed trees."""
    _, exact = hyperbox_checks(3)
    seen = []

    def motion(a, b):
        seen.append((tuple(a), tuple(b)))
        return exact(a, b)

    problem = hyperbox_problem(3, motion)
    first = make_planner(problem, "ib-rrt", first_tree="connect").solve(
        max_iterations=5000, seed=2, stop_when_solved=True
    )
    check_result(problem, first)
    assert first.stats["trees"] == 1 and len(first.raw_trace) == 1
    starts = {a for a, _ in seen}
    assert tuple(problem.start) in starts and tuple(problem.goal) in starts


@pytest.mark.parametrize("planner", ["ib-rrt", "ikn-rrt", "i-rrt-star"])
def test_rrt_connect_first_tree(scene_cache, planner):
    """The RRTs then grow the paper's informed trees; I-RRT* grows its one tree from the path."""
    scene = scene_cache("trap")
    p = make_planner(scene, planner, first_tree="connect")
    first = p.solve(max_iterations=20000, seed=2, stop_when_solved=True)
    check_result(scene.problem, first)
    assert first.stats["trees"] == 1 and len(first.raw_trace) == 1
    # after the first path the paper's informed trees take over and improve it
    longer = p.solve(max_iterations=first.stats["iterations"] + 16000, seed=2)
    check_result(scene.problem, longer)
    assert longer.raw_trace[0][1] == first.raw_trace[0][1] and longer.cost < first.cost
    assert longer.stats["trees"] == 1 if planner == "i-rrt-star" else longer.stats["trees"] > 1
    again = plan(scene, planner, first_tree="connect", max_iterations=first.stats["iterations"] + 16000, seed=2)
    assert np.array_equal(again.path, longer.path)


def test_lazy_rrt_connect_returns_only_certified_paths():
    """Every state is valid and only the segment check sees the wall (x = 5, y < 7): the lazy
    trees grow straight through it, and the path returned is one whose every segment passed the
    segment check, through the slot above the wall, after cutting the trees where they crossed."""
    wall = (np.array([4.99, -1.0]), np.array([5.01, 7.0]))
    problem = Problem.from_functions(
        [0, 0], [10, 10], [1, 1], [9, 1], lambda q: True, lambda a, b: not segment_hits_box(a, b, *wall)
    )
    kw = {"max_iterations": 5000, "seed": 1, "stop_when_solved": True}
    lazy = make_planner(problem, "ib-rrt", first_tree="lazy-connect").solve(**kw)
    check_result(problem, lazy)
    assert np.max(lazy.path[:, 1]) > 7.0, "the only way is through the slot"
    assert lazy.stats["lazy_cuts"] > 0
    plain = make_planner(problem, "ib-rrt", first_tree="connect").solve(**kw)
    check_result(problem, plain)
    assert plain.stats["lazy_cuts"] == 0


def test_the_lazy_depth_defers_certification_and_still_returns_certified_paths(scene_cache):
    """With ``first_lazy_depth=K`` a node of the lazy trees grows children on up to K - 1
    uncertified segments above it. Where segments that pass the probes mostly pass the check
    (OMPL.app's Easy, SE(3)) that is fewer segment checks than certifying each node before it
    grows (K = 1, the default); through a wall only the segment check sees, the trees are cut
    as before; every path returned is certified. The other first trees do not read it."""
    wall = (np.array([4.99, -1.0]), np.array([5.01, 7.0]))
    problem = Problem.from_functions(
        [0, 0], [10, 10], [1, 1], [9, 1], lambda q: True, lambda a, b: not segment_hits_box(a, b, *wall)
    )
    kw = {"max_iterations": 20000, "stop_when_solved": True}

    def first(scene, seed, tree="lazy-connect", **options):
        return make_planner(scene, "ib-rrt", first_tree=tree, **options).solve(seed=seed, **kw)

    for seed in range(1, 4):
        deep = first(problem, seed, first_lazy_depth=6)
        check_result(problem, deep)
        assert np.max(deep.path[:, 1]) > 7.0 and deep.stats["lazy_cuts"] > 0
        assert np.array_equal(first(problem, seed, first_lazy_depth=1).path, first(problem, seed).path)
    assert np.array_equal(first(problem, 1, "connect", first_lazy_depth=6).path, first(problem, 1, "connect").path)
    easy, checks = scene_cache("Easy"), {1: 0, 6: 0}
    for seed in range(1, 5):
        for depth in checks:
            run = first(easy, seed, first_lazy_depth=depth)
            check_result(easy.problem, run)
            checks[depth] += run.stats["motion_checks"]
    assert checks[6] < 0.8 * checks[1]
    for bad in (0, -2, 2.5, True, "6"):
        with pytest.raises(ValueError, match=f"first_lazy_depth: expected a number of segments >= 1, got {bad!r}"):
            make_planner(problem, "ib-rrt", first_tree="lazy-connect", first_lazy_depth=bad)
        with pytest.raises(ValueError, match="first_lazy_depth: expected"):
            make_planner(problem, "i-rrt-star", first_tree="lazy-connect", first_lazy_depth=bad)


@pytest.mark.parametrize("tree", ["connect", "lazy-connect"])
def test_the_greedy_phase_of_the_first_trees(tree):
    """A wall from floor to ceiling keeps the trees apart. An iteration grows the start tree one
    step toward its target; in the greedy phase (``first_greedy_after``) until it gets there, in
    shorter steps (``first_greedy_step``)."""
    wall = (np.array([4.99, -1.0]), np.array([5.01, 11.0]))
    problem = Problem.from_functions(
        [0, 0], [10, 10], [1, 5], [9, 5], lambda q: True, lambda a, b: not segment_hits_box(a, b, *wall)
    )

    def grown(iterations, seed, **options):
        p = make_planner(problem, "ib-rrt", first_tree=tree, **options)
        assert not p.solve(max_iterations=iterations, seed=seed).solved
        edges = p.tree.edges()
        return len(p.tree), np.linalg.norm(edges[:, 1] - edges[:, 0], axis=1), p.step

    seeds = range(1, 6)
    assert all(grown(1, seed)[0] == 2 for seed in seeds)
    greedy = [grown(1, seed, first_greedy_after=0) for seed in seeds]
    assert min(n for n, _, _ in greedy) >= 2 and max(n for n, _, _ in greedy) > 2
    assert all(lengths.max() <= 0.5 * step * (1 + 1e-12) for _, lengths, step in greedy)
    # before the phase every run is the plain one; in it, edges are at most the shorter step
    plain, later = grown(200, 1), grown(200, 1, first_greedy_after=100, first_greedy_step=0.25)
    assert plain[1].max() > 0.5 * plain[2]
    assert np.array_equal(grown(100, 1)[1], grown(100, 1, first_greedy_after=100)[1])
    assert np.sum(later[1] <= 0.25 * later[2] * (1 + 1e-12)) > np.sum(plain[1] <= 0.25 * plain[2] * (1 + 1e-12))
    for options, message in (
        ({"first_greedy_after": -1}, "first_greedy_after: expected a number of iterations >= 0 or None, got -1"),
        ({"first_greedy_after": 2.5}, "first_greedy_after: expected a number of iterations"),
        ({"first_greedy_step": 0.0}, r"first_greedy_step: expected a number in \(0, 1\], got 0.0"),
        ({"first_greedy_step": 1.5}, r"first_greedy_step: expected a number in \(0, 1\]"),
    ):
        with pytest.raises(ValueError, match=message):
            make_planner(problem, "ib-rrt", first_tree=tree, **options)
    for planner in ("ib-rrt", "i-rrt-star"):
        with pytest.raises(ValueError, match="needs first_tree='connect' or 'lazy-connect', got first_tree='rrt'"):
            make_planner(problem, planner, first_greedy_after=10)


@pytest.mark.parametrize("tree, seed", [("rrt", 3), ("lazy-connect", 7)])  # first paths after 500 iterations
def test_the_later_trees_budget_is_a_multiple_of_the_first_paths_iterations(tree, seed):
    """A tree may go ``tree_iterations_factor`` times the iterations the first path took (at
    least 500) without improving before a new one starts; a bigger budget, fewer trees."""
    slit = [(np.array([4.9, -1.0]), np.array([5.1, 4.8])), (np.array([4.9, 5.2]), np.array([5.1, 11.0]))]
    problem = Problem.from_functions(
        [0, 0], [10, 10], [1, 1], [9, 9], lambda q: True, lambda a, b: not any(segment_hits_box(a, b, *w) for w in slit)
    )

    def run(iterations, stop=False, **options):
        p = make_planner(problem, "ib-rrt", first_tree=tree, **options)
        return p.solve(max_iterations=iterations, seed=seed, stop_when_solved=stop)

    first = run(100000, stop=True).stats["iterations"]
    assert first > 500
    total = first + 30000
    twice, same_twice = run(total), run(total, tree_iterations=2 * first)
    assert twice.stats["trees"] == same_twice.stats["trees"] and np.array_equal(twice.path, same_twice.path)
    five, same_five = run(total, tree_iterations_factor=5), run(total, tree_iterations=5 * first)
    assert five.stats["trees"] == same_five.stats["trees"] and np.array_equal(five.path, same_five.path)
    assert five.stats["trees"] < twice.stats["trees"]
    for bad in (0, -1.0, math.inf, "5", True):
        with pytest.raises(ValueError, match=f"tree_iterations_factor: expected a positive number, got {bad!r}"):
            make_planner(problem, "ib-rrt", tree_iterations_factor=bad)


@pytest.mark.parametrize("planner", ["ib-rrt", "i-rrt-star"])
def test_lazy_rrt_connect_on_a_rigid_body(scene_cache, planner):
    """In SE(3) among meshes (OMPL.app's Easy) the lazy trees motion-check a fraction of the
    segments the plain ones do, the path is certified, and the run repeats from its seed; the
    planners then go on from it as after the plain RRT-Connect."""
    scene = scene_cache("Easy")

    def first(tree, seed=1):
        return make_planner(scene, planner, first_tree=tree).solve(
            max_iterations=20000, seed=seed, stop_when_solved=True
        )

    lazy, plain = first("lazy-connect"), first("connect")
    check_result(scene.problem, lazy)
    check_result(scene.problem, plain)
    assert lazy.stats["motion_checks"] < plain.stats["motion_checks"] / 2
    assert np.array_equal(first("lazy-connect").path, lazy.path)
    longer = plan(scene, planner, first_tree="lazy-connect", max_iterations=lazy.stats["iterations"] + 3000, seed=1)
    check_result(scene.problem, longer)
    assert longer.raw_trace[0][1] == lazy.raw_trace[0][1] and longer.cost <= lazy.cost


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


def test_first_path_options_nest_and_read_as_keywords():
    """The first path's options are their own class, nested as ``first``; keywords spell them
    ``first_*`` both ways, and an unknown one is refused by name with the planner's options."""
    from oirrt3d.planners.first_path import FirstPathOptions

    opts = InformedRRTOptions.from_keywords({"first_tree": "lazy-connect", "first_lazy_depth": 3, "goal_bias": 0.1})
    assert opts.first == FirstPathOptions(tree="lazy-connect", lazy_depth=3) and opts.goal_bias == 0.1
    assert opts.keywords() == {"first_tree": "lazy-connect", "first_lazy_depth": 3, "goal_bias": 0.1}
    assert InformedRRTOptions.from_keywords(opts.keywords()) == opts
    assert InformedRRTOptions().keywords() == {}
    with pytest.raises(ValueError, match="first_trees: not an option of ib-rrt .*first_tree"):
        InformedRRTOptions.from_keywords({"first_trees": "connect"}, "ib-rrt")
    with pytest.raises(ValueError, match="first_lazy_depth: expected a number of segments >= 1"):
        InformedRRTOptions.from_keywords({"first_tree": "lazy-connect", "first_lazy_depth": 0})
    with pytest.raises(ValueError, match="first: expected FirstPathOptions"):
        InformedRRTOptions(first={"tree": "connect"})


def test_the_defaults_are_typed_and_named_from_what_they_set():
    """A default is checked when defined and its name lists what it sets."""
    from oirrt3d.optimisers.options import ShortcutOptions, WrappingOptions
    from oirrt3d.planners import DEFAULT, RIGID_BODY_DEFAULT, Recommended

    assert DEFAULT.options == {"first_tree": "connect", "informed_cost": "planner"}
    assert RIGID_BODY_DEFAULT.optimiser_options == {"prune_first": True}
    assert RIGID_BODY_DEFAULT.name.startswith("WP OIB-RRT (first_tree=lazy-connect")
    assert RIGID_BODY_DEFAULT.name.endswith("prune_first=True)")
    with pytest.raises(ValueError, match="planner_options: expected InformedRRTStarOptions"):
        Recommended("i-rrt-star", "wrapping", InformedRRTOptions())
    with pytest.raises(ValueError, match="optimiser_settings: expected WrappingOptions"):
        Recommended("ib-rrt", "wrapping", InformedRRTOptions(), ShortcutOptions())
    assert Recommended("ib-rrt", "wrapping", InformedRRTOptions(), WrappingOptions()).optimiser_options == {}


def test_the_default_is_chosen_by_the_space(scene_cache):
    from oirrt3d.planners import DEFAULT, RIGID_BODY_DEFAULT, default_for
    from oirrt3d.space import (
        CompoundSpace,
        ConfigurationSpace,
        SO2Space,
        SO3Space,
        is_rigid_body,
        r3_so2_space,
        se2_space,
        se3_space,
    )

    rigid = [se2_space([0, 0], [1, 1]), se3_space([0, 0, 0], [1, 1, 1]), r3_so2_space([0, 0, 0], [1, 1, 1])]
    others = [
        ConfigurationSpace([0, 0, 0], [1, 1, 1]),
        ConfigurationSpace(np.zeros(6), np.ones(6)),  # a box with roll, pitch and yaw coordinates
        CompoundSpace([ConfigurationSpace([0, 0], [1, 1]), SO2Space(), ConfigurationSpace(np.zeros(6), np.ones(6))]),
        CompoundSpace([ConfigurationSpace([0], [1]), SO2Space()]),
        CompoundSpace([ConfigurationSpace([0, 0], [1, 1]), SO3Space()]),  # R^2 x SO(3): no rigid body OMPL has
    ]
    assert all(is_rigid_body(s) and default_for(s) is RIGID_BODY_DEFAULT for s in rigid)
    assert not any(is_rigid_body(s) for s in others) and all(default_for(s) is DEFAULT for s in others)
    assert default_for(None) is DEFAULT
    easy, default = scene_cache("Easy"), scene_cache("default")
    assert make_planner(easy).options.first.tree == "lazy-connect"
    assert make_planner(easy).options.first.greedy_after == 3000
    assert make_planner(default).options.first.tree == "connect"
    # options given take precedence over the space's default; a named planner is left as it is
    assert make_planner(easy, first_tree="connect").options.first.tree == "connect"
    assert make_planner(easy, "ib-rrt").options.first.tree == "rrt"
    # the default's optimiser options go with its optimiser only, under those given
    assert make_planner(easy).optimiser.options == {"prune_first": True}
    assert make_planner(default).optimiser.options == {}
    assert make_planner(easy, optimiser="shortcut").optimiser.options == {}
    assert make_planner(easy, optimiser_options={"prune_first": False}).optimiser.options == {"prune_first": False}
    assert make_planner(easy, "ib-rrt", "wrapping").optimiser.options == {}
    result = make_planner(easy).solve(max_iterations=300, seed=1)
    assert result.planner == "WP OIB-RRT" and "lazy_cuts" in result.stats


def test_with_a_goal_region_the_early_stop_waits_for_the_regions_own_bound():
    """Paths into a goal region of radius r cost down to c_min - r, not c_min + r: a run that
    stopped at c_min + r ("nothing left to improve") could stop 2 r early."""
    import oirrt3d.planners.base as base

    problem = Problem.from_functions([0, 0], [10, 10], [1, 1], [9, 9], lambda q: True, goal_tolerance=0.5)
    c_min = 8 * math.sqrt(2)
    result = plan(problem, "ib-rrt", optimiser="shortcut", max_iterations=3000, seed=0)
    assert verify_path(problem, result.path) and c_min - 0.5 < result.cost <= c_min + 0.5
    assert result.stats["iterations"] == 3000  # not stopped: shorter paths were still possible
    planner = base.Planner.__new__(base.Planner)  # the stop rule alone, at the bounds that matter
    planner._run = base._Run(start=0.0, deadline=math.inf, max_iterations=math.inf)
    planner._stop, planner._stop_when_solved, planner._progress = threading.Event(), False, None
    planner.problem = problem
    planner.sampler = InformedSampler(problem.space, problem.start, problem.goal, 0.5)
    planner._incumbent = base._Incumbent()
    planner._incumbent.cost = c_min  # as short as the straight line to the goal itself: not optimal yet
    assert not planner._done()
    planner._incumbent.cost = c_min - 0.5
    assert planner._done()
