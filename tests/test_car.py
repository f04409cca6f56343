"""The car-like robot: Dubins and Reeds–Shepp curves against OMPL's, certified curve segments
against an independent dense check, planning on the shipped car park, and the one-way rules."""

from __future__ import annotations

import math

import fcl
import numpy as np
import pytest
from oracles import SCENES

import oirrt3d
from oirrt3d.kinds.car_space import DubinsSpace, ReedsSheppSpace, dubins_path, reeds_shepp_path, walk
from oirrt3d.nn import NearestNeighbours
from oirrt3d.planners import ONE_WAY_DEFAULT, default_for, make_planner
from oirrt3d.problem import verify_path
from oirrt3d.sampling import InformedSampler
from oirrt3d.scene import SceneError

ob = pytest.importorskip("ompl.base")

SPACES = {"dubins": (DubinsSpace, "DubinsStateSpace"), "reeds-shepp": (ReedsSheppSpace, "ReedsSheppStateSpace")}


def _ompl_states(theirs, *qs):
    out = []
    for q in qs:
        s = theirs.allocState()
        s.setX(float(q[0]))
        s.setY(float(q[1]))
        s.setYaw(float(q[2]))
        out.append(s)
    return out


def _pairs(space, rng, count):
    """Random pairs, a tenth of them nearly on top of each other (the words' degenerate cases)."""
    for _ in range(count):
        a, b = space.sample_uniform(rng), space.sample_uniform(rng)
        if rng.random() < 0.1:
            b[:2] = a[:2] + rng.normal(scale=1e-3, size=2)
        yield a, b


@pytest.mark.parametrize("dofs", list(SPACES))
@pytest.mark.parametrize("rho", [0.4, 1.0, 2.5])
def test_distances_are_ompls_on_1000_random_pairs(dofs, rho):
    ours_class, name = SPACES[dofs]
    ours, theirs = ours_class([-5.0, -5.0], [5.0, 5.0], rho), getattr(ob, name)(rho)
    rng = np.random.default_rng(7)
    worst = 0.0
    for a, b in _pairs(ours, rng, 1000):
        sa, sb = _ompl_states(theirs, a, b)
        worst = max(worst, abs(ours.distance(a, b) - theirs.distance(sa, sb)))
    assert worst < 1e-9


@pytest.mark.parametrize("dofs", list(SPACES))
def test_curves_end_at_their_goal_and_are_shortest_at_every_fraction(dofs):
    ours_class, name = SPACES[dofs]
    rho = 1.3
    ours, theirs = ours_class([-5.0, -5.0], [5.0, 5.0], rho), getattr(ob, name)(rho)
    find = dubins_path if dofs == "dubins" else reeds_shepp_path
    rng = np.random.default_rng(3)
    same = total = 0
    for a, b in _pairs(ours, rng, 300):
        path = find(a, b, rho)
        x, y, yaw = walk(0.0, 0.0, float(a[2]), path, path.length)
        assert np.allclose([a[0] + rho * x, a[1] + rho * y], b[:2], atol=1e-9)
        assert abs(math.remainder(yaw - b[2], 2 * math.pi)) < 1e-9
        d = ours.distance(a, b)
        for t in (0.0, 0.3, 0.77, 1.0):
            q = ours.interpolate(a, b, t)
            assert ours.contains(ours.enforce_bounds(q))
            # a part of a shortest curve is a shortest curve: the state splits the length t : 1 - t
            # (to OMPL's own tolerance of 1e-6 radii on a word's arcs)
            assert ours.distance(a, q) == pytest.approx(t * d, abs=1e-6)
            assert ours.distance(q, b) == pytest.approx((1 - t) * d, abs=1e-6)
            sa, sb, sc = _ompl_states(theirs, a, b, a)
            theirs.interpolate(sa, sb, t, sc)
            total += 1
            same += np.allclose([sc.getX(), sc.getY()], q[:2], atol=1e-9)
    # Where two curves are equally short, rounding may pick either; they are rare.
    assert same >= 0.97 * total
    assert np.array_equal(ours.interpolate(a, b, 1.0), b) and np.array_equal(ours.interpolate(a, b, 0.0), a)


@pytest.mark.parametrize("space_class", [DubinsSpace, ReedsSheppSpace])
def test_a_curve_is_inside_the_bounds_exactly_when_every_state_on_it_is(space_class):
    space = space_class([0.0, 0.0], [6.0, 4.0], 1.5)
    rng = np.random.default_rng(8)
    inside = outside = 0
    for _ in range(400):
        a, b = space.sample_uniform(rng), space.sample_uniform(rng)
        a[:2] = np.clip(a[:2] + rng.choice([-1, 1], 2) * 2.0, [0, 0], [6, 4])  # ends near the walls
        dense = space.interpolate(a, b, np.linspace(0.0, 1.0, 3001))
        lo = dense[:, :2].min(axis=0) - space.lower[:2]
        hi = space.upper[:2] - dense[:, :2].max(axis=0)
        if space.contains_segment(a, b):
            inside += 1
            assert np.all(lo >= -1e-9) and np.all(hi >= -1e-9), (a, b)
        else:
            outside += 1
            # off the box by more than the sampling can miss (an arc's bulge between samples)
            assert min(lo.min(), hi.min()) < 1e-5, (a, b)
    assert inside > 50 and outside > 50


def test_a_car_that_would_reverse_out_of_its_bounds_is_stopped(scene_cache):
    scene = scene_cache("parking")
    # from the start, reverse round to the north: both ends inside the bounds, the curve is not
    # (OMPL's RRTConnect returned this segment when the checker missed it)
    a, b = scene.start, np.array([43.1881277, 13.01176561, 1.55541083])
    assert scene.is_valid(a) and scene.is_valid(b)
    states = scene.space.interpolate(a, b, np.linspace(0, 1, 501))
    assert states[:, 0].max() > scene.space.upper[0]
    assert not scene.check_motion(a, b) and not scene.checker.check_motions(a[None], b[None])[0]


def test_the_embedding_never_exceeds_the_distance():
    rng = np.random.default_rng(5)
    for space in (DubinsSpace([0, 0], [6, 6], 2.0), ReedsSheppSpace([0, 0], [6, 6], 0.7)):
        a, b = space.sample_uniform(rng, 500), space.sample_uniform(rng, 500)
        embedded = np.linalg.norm(space.embed(a) - space.embed(b), axis=1)
        assert np.all(embedded <= space.distances(a, b) + 1e-12)
        assert np.all(np.linalg.norm(a[:, :2] - b[:, :2], axis=1) <= space.distances(a, b) + 1e-12)


def test_nearest_neighbours_measure_from_the_tree_to_the_query():
    space = DubinsSpace([0, 0], [10, 10], 1.5)
    rng = np.random.default_rng(2)
    nodes = space.sample_uniform(rng, 300)
    nn = NearestNeighbours(space, scan_limit=0)
    for q in nodes:
        nn.add(q)
    for q in space.sample_uniform(rng, 20):
        forward = space.distances(nodes, q)  # from each node to q, the way the car drives
        (i,), (d,) = nn.nearest(q)
        assert d == pytest.approx(forward.min()) and forward[i] == pytest.approx(forward.min())
        idx, dist = nn.nearest_many(q[None], 5)
        assert np.allclose(np.sort(dist[0]), np.sort(forward)[:5])


def test_informed_samples_are_admissible_and_inside_the_set():
    space = ReedsSheppSpace([0, 0], [20, 20], 2.0)
    start, goal = np.array([2.0, 2.0, 0.0]), np.array([15.0, 12.0, 1.0])
    sampler = InformedSampler(space, start, goal)
    c = 1.3 * space.distance(start, goal)
    rng = np.random.default_rng(0)
    samples = sampler.sample_many(rng, c, 300)
    assert len(samples) > 250 and np.all(sampler.heuristic(samples) <= c)
    # Every informed state has its x, y in the chord's ellipse, so the superset misses none:
    # states drawn over the whole space that pass the heuristic are all inside it.
    everything = space.sample_uniform(rng, 4000)
    inside = everything[sampler.heuristic(everything) <= c]
    chord = np.linalg.norm(inside[:, :2] - start[:2], axis=1) + np.linalg.norm(inside[:, :2] - goal[:2], axis=1)
    assert len(inside) and np.all(chord <= c + 1e-12)
    assert 0 < sampler.informed_measure(c) < space.measure


# ----------------------------------------------------------------------------- the car park


def _dubins_scene(write_scene):
    return oirrt3d.load_scene("parking_forward")


def _independent_body(scene):
    """The car's body and the obstacles in FCL, built here and not by the checker."""
    mesh = scene.robot.mesh
    body = fcl.BVHModel()
    body.beginModel(len(mesh.vertices), len(mesh.faces))
    body.addSubModel(mesh.vertices, mesh.faces)
    body.endModel()
    obstacles = []
    for o in scene.obstacles:
        m = fcl.BVHModel()
        m.beginModel(len(o.mesh.vertices), len(o.mesh.faces))
        m.addSubModel(o.mesh.vertices, o.mesh.faces)
        m.endModel()
        obstacles.append(fcl.CollisionObject(m, fcl.Transform()))
    return fcl.CollisionObject(body, fcl.Transform()), obstacles


def _touches(car, obstacles, q, z):
    yaw = float(q[2])
    R = np.array([[math.cos(yaw), -math.sin(yaw), 0], [math.sin(yaw), math.cos(yaw), 0], [0, 0, 1]])
    car.setTransform(fcl.Transform(R, [float(q[0]), float(q[1]), z]))
    request, result = fcl.CollisionRequest(), fcl.CollisionResult()
    return any(fcl.collide(car, o, request, result) for o in obstacles)


def _dense(theirs, a, b, spacing):
    """States along OMPL's own curve from ``a`` to ``b``, ``spacing`` apart (an independent
    interpolation)."""
    sa, sb, sc = _ompl_states(theirs, a, b, a)
    steps = max(2, math.ceil(theirs.distance(sa, sb) / spacing))
    for k in range(steps + 1):
        theirs.interpolate(sa, sb, k / steps, sc)
        yield np.array([sc.getX(), sc.getY(), sc.getYaw()])


@pytest.mark.parametrize("dofs", list(SPACES))
def test_certified_curves_never_clip_an_obstacle(dofs, write_scene, scene_cache):
    scene = scene_cache("parking") if dofs == "reeds-shepp" else _dubins_scene(write_scene)
    theirs = getattr(ob, SPACES[dofs][1])(scene.space.turning_radius)
    car, obstacles = _independent_body(scene)
    rng = np.random.default_rng(11)
    free = blocked = 0
    valid = [q for q in scene.space.sample_uniform(rng, 2000) if scene.is_valid(q)]
    for a in valid:
        if free >= 20 and blocked >= 5:
            break
        # partners a few metres ahead, turned a little: curves a car drives, past the parked cars
        ahead = 5.0 * np.array([np.cos(a[2]), np.sin(a[2]), 0.0])
        b = scene.space.enforce_bounds(a + ahead + rng.normal(scale=[2.0, 2.0, 0.6]))
        if not scene.is_valid(b):
            continue
        if scene.check_motion(a, b):
            free += 1
            lo, hi = scene.space.lower[:2], scene.space.upper[:2]
            for q in _dense(theirs, a, b, 0.01):
                assert not _touches(car, obstacles, q, scene.robot.z), (a, b, q)
                assert np.all(q[:2] >= lo - 1e-9) and np.all(q[:2] <= hi + 1e-9), (a, b, q)  # in the bounds too
        else:
            blocked += 1
    assert free >= 20 and blocked >= 5  # both verdicts were tried


@pytest.mark.slow
@pytest.mark.parametrize("dofs", list(SPACES))
def test_a_car_plans_into_its_parking_space(dofs, write_scene, scene_cache):
    scene = scene_cache("parking") if dofs == "reeds-shepp" else _dubins_scene(write_scene)
    result = oirrt3d.plan(scene, max_iterations=1500, seed=4)
    assert result.solved
    assert verify_path(scene.problem.with_checker(scene.checker.clone()), result.path)
    assert result.cost == pytest.approx(scene.space.path_length(result.path))
    assert result.cost >= scene.space.distance(scene.start, scene.goal) - 1e-9
    theirs = getattr(ob, SPACES[dofs][1])(scene.space.turning_radius)
    car, obstacles = _independent_body(scene)
    for a, b in zip(result.path[:-1], result.path[1:], strict=True):
        assert not any(_touches(car, obstacles, q, scene.robot.z) for q in _dense(theirs, a, b, 0.02))


def test_a_forward_only_car_grows_one_tree(write_scene):
    scene = _dubins_scene(write_scene)
    assert not scene.space.symmetric and default_for(scene.space) is ONE_WAY_DEFAULT
    assert scene.kind.default_planner() is ONE_WAY_DEFAULT
    with pytest.raises(ValueError, match="first_tree: 'connect' grows a tree from the goal.*first_tree='rrt'"):
        make_planner(scene, "ib-rrt", first_tree="connect")
    with pytest.raises(ValueError, match="first_tree: 'lazy-connect'"):
        make_planner(scene, "i-rrt-star", first_tree="lazy-connect")
    # plan, the CLI and make_planner without a planner all take the kind's default
    assert make_planner(scene).options.first.tree == "rrt"


def test_the_cli_says_which_default_runs_on_a_car(capsys):
    from oirrt3d.cli import main

    main(["plan", "parking_forward", "--max-iterations", "20", "--seed", "1"])
    assert "the default for a car that drives forward only, RS OIB-RRT" in capsys.readouterr().err


def test_i_rrt_star_on_a_forward_only_car_keeps_true_costs(write_scene):
    scene = _dubins_scene(write_scene)
    result = oirrt3d.plan(scene, "i-rrt-star", max_iterations=600, seed=2)
    assert result.solved
    assert result.cost == pytest.approx(scene.space.path_length(result.path))
    assert verify_path(scene.problem.with_checker(scene.checker.clone()), result.path)


@pytest.mark.parametrize(
    ("change", "message"),
    [
        (("turning_radius = 5.0\n", ""), r"robot\.turning_radius: missing required key"),
        (("turning_radius = 5.0", "turning_radius = -1.0"), r"robot\.turning_radius: expected a positive number"),
        (
            ("upper = [44.0, 30.0]", "upper = [44.0, 30.0]\nweights = [1.0, 1.0, 1.0]"),
            r"space\.weights: a car's metric",
        ),
        (('dofs = "reeds-shepp"', 'dofs = "reeds-shep"'), r"robot\.dofs: expected one of .*'dubins', 'reeds-shepp'"),
        (("start = [41.5, 10.5, 3.141592653589793]", "start = [41.5, 10.5]"), r"problem\.start: expected a list of 3"),
        (
            ("start = [41.5, 10.5, 3.141592653589793]", "start = [50.0, 10.5, 0.0]"),
            r"problem\.start: .* outside the bounds",
        ),
    ],
)
def test_bad_car_tables_are_named(write_scene, change, message):
    text = (SCENES / "parking.toml").read_text()
    assert change[0] in text
    with pytest.raises(SceneError, match=message):
        oirrt3d.load_scene(write_scene(text.replace(change[0], change[1])))


def test_the_car_park_lists_and_describes_itself(scene_cache):
    scene = scene_cache("parking")
    assert scene.kind.name == "car" and scene.kind.dofs == "reeds-shepp"
    assert "Reeds-Shepp" in scene.summary() and "turning radius 5" in scene.summary()
    assert scene.coordinate_names == ("x", "y", "yaw")
    trace = scene.kind.trace(np.array([scene.start, scene.goal]))
    # the traced curve is as long as the shortest curve (the chords of a fine polyline)
    assert np.linalg.norm(np.diff(trace[:, :2], axis=0), axis=1).sum() == pytest.approx(
        scene.space.distance(scene.start, scene.goal), rel=1e-3
    )


def test_timing_a_car_path_is_refused_in_one_line(scene_cache, tmp_path, capsys):
    from oirrt3d.cli import main

    scene = scene_cache("parking")
    result = oirrt3d.plan(scene, max_iterations=50, seed=1)
    if result.solved:
        with pytest.raises(ValueError, match="path: timing follows straight lines in the chart.*curves"):
            result.trajectory(scene)
    out = tmp_path / "car.csv"
    assert main(["plan", "parking", "--max-iterations", "10", "--trajectory", str(out)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--trajectory: parking moves along curves" in err[0]
    assert not out.exists()


def test_the_cheap_bound_spares_samples_but_keeps_the_same_ones():
    space = DubinsSpace([0, 0], [30, 20], 3.0)
    rng = np.random.default_rng(6)
    a, b = space.sample_uniform(rng, 400), space.sample_uniform(rng, 400)
    assert np.all(space.distance_bounds(a, b) <= space.distances(a, b) + 1e-12)  # a lower bound
    start, goal = np.array([2.0, 2.0, 0.0]), np.array([25.0, 15.0, 2.0])
    sampler = InformedSampler(space, start, goal)
    c = 1.2 * space.distance(start, goal)
    q = space.sample_uniform(rng, 2000)
    kept = sampler._within(q, c)
    assert np.array_equal(kept, sampler.heuristic(q) <= c) and 0 < kept.sum() < len(q)
