"""State spaces with rotations (SO(2), SO(3), SE(2), SE(3)) through the library: the spaces
themselves, exact nearest neighbours, informed sampling, certified motions along geodesics, scene
files, every planner and optimiser, and OMPL's own spaces."""

import dataclasses
import math

import numpy as np
import pytest
import trimesh
from oracles import SCENES, vertex_travel
from scipy.spatial.transform import Rotation
from scipy.stats import ks_2samp

from oirrt3d import SceneError, load_scene, plan, verify_path
from oirrt3d.nn import NearestNeighbours
from oirrt3d.omplapp import load_path, write_path
from oirrt3d.planners import OPTIMISERS, PLANNERS
from oirrt3d.robot import Robot
from oirrt3d.rotations import matrix_xyzw, quaternion_matrix, rotation_angles, rpy_matrix, to_wxyz, to_xyzw
from oirrt3d.sampling import InformedSampler
from oirrt3d.space import (
    CompoundSpace,
    ConfigurationSpace,
    SE3Space,
    SO2Space,
    SO3Space,
    r3_so2_space,
    se2_space,
    se3_space,
    wrap_angle,
)

LO3, HI3, ID = "[0, 0, 0]", "[10, 4, 2]", "0, 0, 0, 1"  # bounds of the rigid test scenes, identity rotation
SPACES = {
    "SO2": SO2Space(1.7),
    "SO3": SO3Space(2.5),
    "SE2": se2_space([0, 0], [4, 3], [1.0, 2.0, 0.8]),
    "R3xSO2": r3_so2_space([0, 0, 0], [4, 3, 2], [1, 1, 1, 1.5]),
    "SE3": se3_space([0, 0, 0], [4, 3, 2], [1, 2, 1, 3.0]),
    "SO3xSO2": CompoundSpace([SO3Space(), SO2Space(0.5)], [2.0, 1.0]),
    # URDF robots' joint spaces: a continuous joint before two bounded ones; a planar base, two
    # continuous joints and two bounded ones; a planar base and a run of four bounded joints
    "joints": CompoundSpace([SO2Space(), ConfigurationSpace([-1.5, -2.0], [1.5, 2.0])]),
    "base+joints": CompoundSpace(
        [ConfigurationSpace([0, 0], [3, 2]), SO2Space(), SO2Space(), ConfigurationSpace([-1.5, -2.0], [1.5, 2.0])]
    ),
    "mobile": CompoundSpace([ConfigurationSpace([0, 0], [4, 3]), SO2Space(), ConfigurationSpace([-2] * 4, [2] * 4)]),
}


def _pairs(space, rng, m=200):
    return space.sample_uniform(rng, m), space.sample_uniform(rng, m)


@pytest.mark.parametrize("name", list(SPACES))
def test_metric_is_a_metric_and_interpolation_is_its_geodesic(name):
    space, rng = SPACES[name], np.random.default_rng(0)
    a, b = _pairs(space, rng)
    c = space.sample_uniform(rng, len(a))
    d_ab = space.distances(a, b)
    assert np.allclose(d_ab, space.distances(b, a)) and np.all(space.distances(a, a) < 1e-7)
    assert np.all(d_ab <= space.distances(a, c) + space.distances(c, b) + 1e-9)
    assert np.all(d_ab <= space.extent + 1e-9)
    assert np.allclose(d_ab, [space.distance(x, y) for x, y in zip(a, b, strict=True)])
    for t in (0.0, 0.25, 0.5, 0.9, 1.0):
        single = np.array([space.interpolate(x, y, t) for x, y in zip(a, b, strict=True)])
        rows = space.interpolate(a, b, np.full(len(a), t))
        assert np.allclose(single, rows, atol=1e-12)
        assert np.all(space.contains(rows))
        # constant speed along the shortest way: d(a, q(t)) = t d(a, b), d(q(t), b) = (1 - t) d(a, b)
        assert np.allclose(space.distances(a, rows), t * d_ab, atol=1e-9)
        assert np.allclose(space.distances(rows, b), (1 - t) * d_ab, atol=1e-9)
    along = space.interpolate(a[0], b[0], np.linspace(0, 1, 5))
    assert along.shape == (5, space.dimension) and space.distance(along[-1], b[0]) < 1e-9


@pytest.mark.parametrize("name", list(SPACES))
def test_chart_embedding_and_bounds(name):
    space, rng = SPACES[name], np.random.default_rng(1)
    a, b = _pairs(space, rng, 100)
    for x, y in zip(a, b, strict=True):
        v = space.log(x, y)
        assert v.shape == (space.tangent_dimension,)
        assert space.distance(space.exp(x, v), y) < 1e-9
        small = 1e-4 * rng.normal(size=space.tangent_dimension)
        moved = space.exp(x, small)
        # the chart's weights are the metric's, near the base state
        expected = sum(
            np.linalg.norm((space.tangent_weights * small)[s])
            for s in (space.tangent_slices if isinstance(space, CompoundSpace) else [slice(None)])
        )
        assert space.distance(x, moved) == pytest.approx(expected, rel=1e-6)
    # the embedding never stretches a distance: a query is within d of one of the stored copies
    stored = space.embed_stored(b).reshape(len(b), space.embedding_copies, -1)
    assert np.allclose(stored[:, 0], space.embed(b))
    e = np.linalg.norm(space.embed(a)[:, None, :] - stored, axis=2).min(axis=1)
    d = space.distances(a, b)
    assert np.all(e <= d + 1e-12)
    if name == "SO3":  # and, for a rotation alone, never below 90 % of it
        assert np.all(e >= 0.9 * d)
    wild = a + rng.normal(0, 5.0, a.shape)
    assert np.all(space.contains(space.enforce_bounds(wild)))


def test_so2_wraps_through_the_seam():
    space = SO2Space()
    a, b = np.array([3.0]), np.array([-3.0])
    assert space.distance(a, b) == pytest.approx(2 * math.pi - 6.0)
    mid = space.interpolate(a, b, 0.5)
    assert abs(abs(mid[0]) - math.pi) < 1e-12
    assert space.interpolate(a, b, 0.25)[0] > 3.0  # turning up through +pi, not down through 0
    assert wrap_angle(3 * math.pi) == pytest.approx(-math.pi)
    developed = space.develop(np.array([[3.0], [-3.0], [-2.5]]))
    assert np.allclose(developed[:, 0], [0.0, 2 * math.pi - 6.0, 2 * math.pi - 5.5])


def test_so3_antipodes_and_slerp():
    space = SO3Space(2.0)
    rng = np.random.default_rng(2)
    q = space.sample_uniform(rng, 50)
    assert np.allclose(space.distances(q, -q), 0.0, atol=1e-7)
    r = Rotation.from_quat(q)
    other = Rotation.from_quat(space.sample_uniform(rng, 50))
    angles = (r.inv() * other).magnitude()
    assert np.allclose(space.distances(q, other.as_quat()), 2.0 * angles)
    # slerp the short way whichever sign the goal is stored with
    mid = space.interpolate(q[0], -other.as_quat()[0], 0.5)
    assert space.distance(q[0], mid) == pytest.approx(angles[0])
    assert space.measure == pytest.approx(8 * math.pi**2 * 8.0)


def test_rotation_angles_swap_norms_as_negating_the_far_quaternion_would():
    """``rotation_angles`` swaps ``|a - b|`` and ``|a + b|`` where ``a . b < 0`` instead of
    negating ``b``: the same bits, near the identity, at a half turn (``a . b`` about 0) and
    with ``b`` stored as ``-a``."""
    rng = np.random.default_rng(8)
    a = rng.normal(size=(3000, 4))
    a /= np.linalg.norm(a, axis=1, keepdims=True)
    b = rng.normal(size=(3000, 4))
    b[::4] = a[::4] + rng.normal(scale=1e-9, size=(750, 4))
    b[1::4] = -a[1::4] + rng.normal(scale=1e-9, size=(750, 4))
    b[2::4] -= np.einsum("ij,ij->i", b[2::4], a[2::4])[:, None] * a[2::4]  # a . b within rounding of 0
    b /= np.linalg.norm(b, axis=1, keepdims=True)
    near = np.where(np.einsum("...i,...i->...", a, b)[:, None] < 0, -b, b)
    minus, plus = a - near, a + near
    plain = 4.0 * np.arctan2(
        np.sqrt(np.einsum("...i,...i->...", minus, minus)), np.sqrt(np.einsum("...i,...i->...", plus, plus))
    )
    assert rotation_angles(a, b).tobytes() == plain.tobytes()
    assert rotation_angles(a[5], b).tobytes() == rotation_angles(np.broadcast_to(a[5], b.shape), b).tobytes()


def test_fused_se3_steps_and_distances_equal_the_components_to_the_bit(rigid_scenes):
    fused = SE3Space(*se3_space([0, 0, 0], [4, 3, 2], [1.0, 2.0, 1.0, 3.0]).components, [1.3, 0.7])
    plain = CompoundSpace(fused.components, [1.3, 0.7])
    assert type(plain) is CompoundSpace and repr(fused).startswith("SE3Space(")
    assert fused.describe() == plain.describe()
    rng = np.random.default_rng(5)
    a, b = _pairs(fused, rng)
    b[:20, 3:] = -a[:20, 3:]  # the same rotation stored with the other sign
    b[20:40, 3:] = a[20:40, 3:] * [1, 1, 1, -1]  # near-antipodal rotations
    b[40:60] = a[40:60]
    for t in (0.0, 0.25, 1.0, float(rng.random()), np.float64(0.6)):
        for i in range(0, 200, 7):
            assert np.array_equal(fused.interpolate(a[i], b[i], t), plain.interpolate(a[i], b[i], t))
    # distances: of one pair, of one state to a stack (the nearest neighbours' question), of stacks
    assert all(fused.distance(a[i], b[i]) == plain.distance(a[i], b[i]) for i in range(200))
    assert np.array_equal(fused.distances(a[3], b), plain.distances(a[3], b))
    assert np.array_equal(fused.distances(a, b), plain.distances(a, b))
    assert np.array_equal(fused.distances(a[:, None], b[:5]), plain.distances(a[:, None], b[:5]))
    # the Python-float slerp and angle of one pair agree with the numpy forms of stacks
    for t in (0.0, 0.3, 1.0):
        stacked = plain.components[1].interpolate(a[:, 3:], b[:, 3:], np.full(200, t))
        single = [plain.components[1].interpolate(a[i, 3:], b[i, 3:], t) for i in range(200)]
        assert np.allclose(single, stacked, rtol=0, atol=1e-14)
    angles = [plain.components[1].distance(a[i, 3:], b[i, 3:]) for i in range(200)]
    assert np.allclose(angles, plain.components[1].distances(a[:, 3:], b[:, 3:]), rtol=1e-13, atol=1e-15)
    # through a planner: the same run, state for state
    problem = rigid_scenes["se3"].problem
    space = problem.space
    runs = [
        plan(dataclasses.replace(problem, space=s), "ib-rrt", first_tree="lazy-connect", max_iterations=400, seed=3)
        for s in (space, CompoundSpace(space.components, space.component_weights))
    ]
    assert runs[0].solved and np.array_equal(runs[0].path, runs[1].path)
    assert runs[0].stats["state_checks"] == runs[1].stats["state_checks"]


def test_uniform_rotations_and_balls_have_haar_angles():
    """Uniform (Haar) rotations have angle density (1 - cos a) / pi; uniform ones in a ball of
    angle A the same density cut at A. Compared with scipy's uniform rotations."""
    space, rng = SO3Space(), np.random.default_rng(3)
    ours = space.distances(np.array([0, 0, 0, 1.0]), space.sample_uniform(rng, 4000))
    theirs = Rotation.random(4000, random_state=4).magnitude()
    assert ks_2samp(ours, theirs).pvalue > 1e-3
    centre = space.sample_uniform(rng)
    ball = space.sample_ball(rng, centre, 1.2, 4000)
    angles = space.distances(centre, ball)
    assert angles.max() <= 1.2 + 1e-9
    cut = theirs[theirs <= 1.2]
    assert ks_2samp(angles, cut).pvalue > 1e-3
    assert space.ball_measure(1.2) == pytest.approx(space.measure * (1.2 - math.sin(1.2)) / math.pi)
    arc = SO2Space(2.0).sample_ball(rng, np.array([3.0]), 1.0, 2000)
    assert np.all(SO2Space(2.0).distances(np.array([3.0]), arc) <= 1.0 + 1e-12)
    assert (arc[:, 0] < 0).mean() > 0.2  # half an arc of 0.5 rad about 3.0 lies across the seam


@pytest.mark.parametrize("name", ["SE2", "SE3", "SO3xSO2", "R3xSO2"])
def test_nearest_neighbours_are_exact_under_the_true_metric(name):
    space, rng = SPACES[name], np.random.default_rng(5)
    nn = NearestNeighbours(space, capacity=8, min_tail=16)
    pts = space.sample_uniform(rng, 900)
    # the hard cases: states on both sides of the SO(2) seam, quaternions stored with both signs
    if name in ("SE2", "R3xSO2"):
        pts[::3, -1] = np.where(rng.random(300) < 0.5, math.pi - 1e-3, -math.pi + 1e-3) * rng.uniform(0.99, 1, 300)
    if name == "SE3":
        pts[::2, 3:] *= -1.0
    for i, q in enumerate(pts):
        assert nn.add(q) == i
        if i % 150 == 149 or i == len(pts) - 1:
            P = pts[: i + 1]
            queries = space.sample_uniform(rng, 6)
            if name in ("SE2", "R3xSO2"):
                queries[:3, -1] = [math.pi - 1e-4, -math.pi + 1e-4, math.pi]
            if name == "SE3":
                queries[:3] = P[:3]
                queries[:3, 3:] *= -1.0  # the same rotations, stored antipodally
            for x in queries:
                d = space.distances(x, P)
                for k in (1, 3, 12):
                    idx, dist = nn.nearest(x, k)
                    assert np.allclose(dist, np.sort(d)[:k], atol=1e-12)
                    assert np.allclose(d[idx], dist, atol=1e-12)
                r = float(np.sort(d)[len(d) // 10])
                idx, dist = nn.within(x, r)
                assert set(idx.tolist()) == set(np.flatnonzero(d <= r).tolist())
                assert np.all(np.diff(dist) >= 0)
            idx, dist = nn.nearest_many(queries, 4)
            assert np.allclose(dist, np.sort(space.distances_to(queries, P), axis=1)[:, :4], atol=1e-12)


@pytest.mark.parametrize("name", ["SE3", "R3xSO2", "SO3xSO2", "mobile"])
def test_a_single_nearest_query_is_the_same_whether_scanned_or_searched(name):
    """One query, k = 1 (the RRTs' question), on each of its paths: every true distance (up to
    256 points), the scan of the embedding (up to ``scan_limit``) and the kd-trees. All three give
    the exact nearest under the true metric, the lower index on a tie, and its distance to the bit.
    """
    space, rng = SPACES[name], np.random.default_rng(17)
    pts = space.sample_uniform(rng, 1200)
    pts[300::7] = pts[299:-1:7]  # ties: some states twice, the copy at the higher index
    if name == "SE3":
        pts[1::3, 3:] *= -1.0  # quaternions stored with both signs
    scanned, searched = NearestNeighbours(space, scan_limit=800), NearestNeighbours(space, scan_limit=0)
    paths = set()
    for i, q in enumerate(pts):
        scanned.add(q)
        searched.add(q)
        if i % 97 != 96:
            continue
        P = pts[: i + 1]
        queries = np.vstack([space.sample_uniform(rng, 4), P[rng.integers(0, i + 1, 2)]])
        if name == "SE3":
            queries[-1, 3:] *= -1.0  # a stored rotation, asked for antipodally
        for x in queries:
            d = space.distances(x, P)
            best = int(np.lexsort((np.arange(len(P)), d))[0])
            for nn in (scanned, searched):
                idx, dist = nn.nearest(x)
                assert idx.tolist() == [best]
                assert dist.tolist() == [d[best]]
        paths.add("all" if i < 256 else "scan" if i < 800 else "kd-trees")
    assert paths == {"all", "scan", "kd-trees"}


@pytest.mark.parametrize("name", ["SE3", "R3xSO2"])
def test_batched_queries_far_from_a_clustered_tree_are_exact(name, monkeypatch):
    """Queries far from a tree bunched in a corner, as an RRT's early samples are: the
    embedding's candidates rarely settle them, and the balls that do, taken for all rows at once,
    give each row its exact k nearest (ties to the lower index)."""
    space, rng = SPACES[name], np.random.default_rng(11)
    nn = NearestNeighbours(space)
    pts = space.sample_uniform(rng, 1500)
    n = space.components[0].dimension
    lower = space.components[0].lower
    pts[:, :n] = lower + 0.05 * (pts[:, :n] - lower)
    pts[1::2] = pts[::2]  # every state twice: ties
    for q in pts:
        nn.add(q)
    balls = []
    real = NearestNeighbours._balls_points
    monkeypatch.setattr(
        NearestNeighbours, "_balls_points", lambda self, ys, r: balls.append(len(ys)) or real(self, ys, r)
    )
    queries = space.sample_uniform(rng, 200)
    for k in (1, 4):
        idx, dist = nn.nearest_many(queries, k)
        for row, x in enumerate(queries):
            d = space.distances(x, pts)
            best = np.lexsort((np.arange(len(pts)), d))[:k]
            assert idx[row].tolist() == best.tolist()
            assert dist[row].tolist() == d[best].tolist()
    assert sum(balls) > 50  # most rows went through the balls
    far = space.sample_uniform(rng)
    far[:n] = space.components[0].upper
    assert len(nn.within(far, 1e-3)[0]) == 0


@pytest.mark.parametrize(
    "name, start, goal, extra",
    [
        ("SE2", [0.5, 0.5, 3.0], [3.0, 2.0, -2.9], 1.6),
        ("SE3", [0.5, 0.5, 0.5, 0, 0, 0, 1], [3.0, 2.0, 1.5, 0, 0, 1, 0], 1.3),
        ("R3xSO2", [0.5, 0.5, 0.5, 0.1], [3.5, 2.5, 1.5, 2.0], 1.2),
        ("SO3xSO2", [0, 0, 0, 1, 0.2], [0, 1, 0, 0, 2.5], 1.15),
        ("joints", [2.0, 0.3, 0.5], [-2.6, -0.8, 1.5], 1.3),
        ("base+joints", [0.5, 0.5, 0.0, 2.0, 0.3, 0.5], [2.5, 1.5, 1.0, -2.6, -0.3, 1.0], 1.3),
        ("mobile", [0.5, 0.5, 0.0, 0.5, -0.5, 1.0, 0.2], [3.5, 2.5, 2.0, -0.5, 0.5, -1.0, 0.8], 1.25),
    ],
)
def test_informed_samples_are_uniform_on_the_true_informed_set(name, start, goal, extra):
    """Samples from the superset with rejection against plain rejection from the whole space:
    the same distribution, by two-sample tests on several statistics."""
    space = SPACES[name]
    start, goal = space.enforce_bounds(np.array(start, float)), space.enforce_bounds(np.array(goal, float))
    sampler = InformedSampler(space, start, goal)
    cost = extra * sampler.c_min
    rng = np.random.default_rng(6)
    ours = sampler.sample_many(rng, cost, 3000)
    assert len(ours) == 3000 and np.all(sampler.heuristic(ours) <= cost + 1e-9) and np.all(space.contains(ours))
    assert 0.0 < sampler.acceptance_rate <= 1.0
    ref = []
    ref_rng = np.random.default_rng(8)
    while sum(len(r) for r in ref) < 3000:
        q = space.sample_uniform(ref_rng, 50000)
        ref.append(q[sampler.heuristic(q) <= cost])
    reference = np.concatenate(ref)[:3000]
    # fraction of the draws the superset wastes is far below plain rejection's
    plain_rate = len(reference) / sum(50000 for _ in ref)
    assert sampler.acceptance_rate > plain_rate
    for stat in (
        lambda Q: space.distances(start, Q),
        lambda Q: space.distances(Q, goal),
        lambda Q: Q[:, 0],
        lambda Q: Q[:, -1],
    ):
        assert ks_2samp(stat(ours), stat(reference)).pvalue > 1e-3
    measure = sampler.informed_measure(cost)
    assert 0 < measure < space.measure


# ---------------------------------------------------------------------- motions and robots
def _bar_scene(write_scene, dofs, start, goal, lower, upper, weights=None, extra="", post=True):
    """The shipped plank (3 m long) between two walls at y = 0.4 and y = 3.6, and a post."""
    return write_scene(
        f"""
[robot]
shape = "mesh"
mesh = "meshes/plank.stl"
dofs = "{dofs}"
{"z = 1.0" if dofs == "xy-yaw" else ""}
[space]
lower = {lower}
upper = {upper}
{f"weights = {weights}" if weights else ""}
[problem]
start = {start}
goal = {goal}
[[obstacles]]
box = [10.0, 0.2, 4.0]
position = [5.0, 0.3, 1.0]
[[obstacles]]
box = [10.0, 0.2, 4.0]
position = [5.0, 3.7, 1.0]
{POST if post else ""}
{extra}
""",
    )


POST = """[[obstacles]]
cylinder = [0.3, 4.0]
position = [5.0, 2.0, 1.0]"""


@pytest.mark.parametrize("dofs", ["xy-yaw", "xyz-yaw", "se3"])
def test_the_motion_bound_holds_along_the_geodesic_across_the_seam(dofs):
    mesh = trimesh.creation.box(extents=[3.0, 0.4, 1.0]).apply_translation([0.5, 0.2, -0.1])
    robot = Robot("mesh", dofs, radius=float(np.linalg.norm(mesh.vertices, axis=1).max()), mesh=mesh)
    lower, upper = ([0, 0], [5, 5]) if dofs == "xy-yaw" else ([0, 0, 0], [5, 5, 5])
    space = {"xy-yaw": se2_space, "xyz-yaw": r3_so2_space, "se3": se3_space}[dofs](lower, upper)
    rng = np.random.default_rng(9)
    pairs = list(zip(*_pairs(space, rng, 10), strict=True))
    if dofs != "se3":  # across the seam: a short turn from just below +pi to just above -pi
        a, b = space.sample_uniform(rng), space.sample_uniform(rng)
        a[-1], b[-1] = math.pi - 0.2, -math.pi + 0.3
        pairs.append((a, b))
    for a, b in pairs:
        travelled, bound = vertex_travel(robot, space, a, b), robot.motion_bound(a, b)
        assert travelled <= bound * (1 + 1e-9)
        assert bound <= np.linalg.norm(robot.translation(b) - robot.translation(a)) + robot.radius * math.pi + 1e-9
    if dofs != "se3":  # the short way, 0.5 rad, not 2 pi - 0.5
        a, b = pairs[-1]
        turn = robot.motion_bound(a, b) - np.linalg.norm(robot.translation(b) - robot.translation(a))
        assert turn == pytest.approx(0.5 * robot.radius)


@pytest.mark.parametrize("dofs", ["xy-yaw", "se3"])
def test_certified_segments_agree_with_fine_sampling_of_the_geodesic(write_scene, dofs):
    if dofs == "se3":
        scene = load_scene(
            _bar_scene(
                write_scene,
                "se3",
                "[1.5, 2.0, 1.0, 0, 0, 0, 1]",
                "[8.5, 2.0, 1.0, 0, 0, 0, 1]",
                "[0, 0, 0]",
                "[10, 4, 2]",
            )
        )
    else:
        scene = load_scene(_bar_scene(write_scene, "xy-yaw", "[1.5, 2.0, 0.0]", "[8.5, 2.0, 0.0]", "[0, 0]", "[10, 4]"))
    space, rng = scene.space, np.random.default_rng(10)
    free = [q for q in space.sample_uniform(rng, 400) if scene.is_valid(q)]
    pairs = [(a, space.interpolate(a, b, 0.3)) for a, b in zip(free[:-1], free[1:], strict=True)]
    if dofs == "xy-yaw":  # turns through the seam: from just below +pi to just above -pi
        for q in free[:80]:
            a, b = q.copy(), q + np.r_[rng.normal(0.0, 0.3, 2), 0.0]
            a[2], b[2] = math.pi - rng.uniform(0.0, 0.4), -math.pi + rng.uniform(0.0, 0.4)
            pairs.append((a, space.enforce_bounds(b)))
    agree = blocked = seam = 0
    for a, b in pairs:
        fine = all(scene.is_valid(q) for q in space.interpolate(a, b, np.linspace(0, 1, 600)))
        certified = scene.checker.check_motion(a, b)
        assert not (certified and not fine), "a certified segment collides"
        agree += certified == fine
        blocked += not fine
        seam += dofs == "xy-yaw" and abs(b[2] - a[2]) > math.pi and certified
    assert blocked > 5 and agree > 0.9 * len(pairs)
    if dofs == "xy-yaw":
        assert seam > 10  # free turns through the seam are certified, not only refused


# ---------------------------------------------------------------------- scene files
def test_se3_scene_files_take_seven_or_six_numbers(write_scene):
    seven = load_scene(
        _bar_scene(
            write_scene,
            "se3",
            "[1.5, 2.0, 1.0, 0, 0, 0, 1.0004]",
            "[8.5, 2.0, 1.0, 0, 0, 0, -1]",
            "[0, 0, 0]",
            "[10, 4, 2]",
        )
    )
    assert seven.robot.dofs == "se3" and seven.dimension == 7
    assert np.array_equal(seven.start[3:], [0, 0, 0, 1])  # normalised: 1.0004 is within the tolerance
    assert seven.space.distance(seven.start, seven.goal) == pytest.approx(7.0)  # -q is the same rotation
    yaw = 0.3
    six = load_scene(
        _bar_scene(
            write_scene,
            "se3",
            f"[1.5, 2.0, 1.0, 0, 0, {yaw}]",
            "[8.5, 2.0, 1.0, 0.0, 0.0, 0.0]",
            "[0, 0, 0]",
            "[10, 4, 2]",
        )
    )
    assert np.allclose(six.start[3:], Rotation.from_euler("z", yaw).as_quat())
    assert np.allclose(six.space.components[1].weight, 1.0)


def test_yaw_scene_bounds_and_wrapping(write_scene):
    # translation bounds only, or the version-1 form with a full turn of yaw
    scene = load_scene(_bar_scene(write_scene, "xy-yaw", "[1.5, 2.0, 3.5]", "[8.5, 2.0, 0.0]", "[0, 0]", "[10, 4]"))
    assert scene.start[2] == pytest.approx(3.5 - 2 * math.pi)  # wrapped into [-pi, pi)
    legacy = load_scene(
        _bar_scene(write_scene, "xy-yaw", "[1.5, 2.0, 0.0]", "[8.5, 2.0, 0.0]", "[0, 0, -3.14159]", "[10, 4, 3.14159]")
    )
    assert legacy.space.components[0].dimension == 2


@pytest.mark.parametrize(
    "dofs, start, lower, upper, weights, message",
    [
        (
            "se3",
            "[1.5, 2.0, 1.0, 0, 0, 0, 0]",
            "[0, 0, 0]",
            "[10, 4, 2]",
            None,
            r"problem\.start: .*quaternion.* length 0",
        ),
        (
            "se3",
            "[1.5, 2.0, 1.0, 0, 0, 0, 2]",
            "[0, 0, 0]",
            "[10, 4, 2]",
            None,
            r"problem\.start: .*quaternion.* length 2",
        ),
        (
            "se3",
            "[1.5, 2.0, 1.0, nan, 0, 0, 1]",
            "[0, 0, 0]",
            "[10, 4, 2]",
            None,
            r"problem\.start: expected 7 or 6 finite",
        ),
        ("se3", "[1.5, 2.0, 1.0, 0, 0]", LO3, HI3, None, r"problem\.start: expected a list of 7 or 6"),
        (
            "se3",
            "[1.5, 2.0, 1.0, 0, 0, 0, 1]",
            "[0, 0, 0, -1, -1, -1, -1]",
            "[10, 4, 2, 1, 1, 1, 1]",
            None,
            r"space\.lower: expected a list of 3 numbers",
        ),
        (
            "se3",
            "[1.5, 2.0, 1.0, 0, 0, 0, 1]",
            "[0, 0, 0]",
            "[10, 4, 2]",
            "[1, 1, 1, 1, 1, 1, 1]",
            r"space\.weights: expected a list of 4",
        ),
        ("xy-yaw", "[1.5, 2.0, 0.0]", "[0, 0, -1]", "[10, 4, 1]", None, r"space\.lower: yaw wraps and has no bounds"),
        (
            "xy-yaw",
            "[1.5, 2.0, 0.0]",
            "[0, 0, 0, 0]",
            "[10, 4, 1, 1]",
            None,
            r"space\.lower: expected a list of 2 or 3",
        ),
    ],
)
def test_bad_rotation_input_is_refused_naming_the_field(write_scene, dofs, start, lower, upper, weights, message):
    goal = "[8.5, 2.0, 1.0, 0, 0, 0, 1]" if dofs == "se3" else "[8.5, 2.0, 0.0]"
    path = _bar_scene(write_scene, dofs, start, goal, lower, upper, weights)
    with pytest.raises(SceneError, match=message):
        load_scene(path)


# ---------------------------------------------------------------------- planners
def _seam_scene(write_scene):
    """A plank in a corridor too narrow for it to turn more than a little: start and goal yaw
    either side of the seam, so the only way is through it."""
    return _bar_scene(
        write_scene,
        "xy-yaw",
        f"[1.8, 2.0, {math.pi - 0.12}]",
        f"[8.2, 2.0, {-math.pi + 0.12}]",
        "[0, 0]",
        "[10, 4]",
        extra="""[[obstacles]]
box = [10.0, 0.2, 4.0]
position = [5.0, 1.45, 1.0]
[[obstacles]]
box = [10.0, 0.2, 4.0]
position = [5.0, 2.55, 1.0]""",
        post=False,
    )


def test_a_yaw_problem_is_solved_through_the_seam(write_scene):
    scene = load_scene(_seam_scene(write_scene))
    turned = scene.start.copy()
    turned[2] = math.pi / 2  # the plank across the corridor: blocked, so it cannot turn the long way
    assert not scene.is_valid(turned)
    result = plan(scene, "ib-rrt", max_iterations=3000, seed=1)
    assert result.solved and verify_path(scene.problem, result.path)
    yaw = result.path[:, 2]
    turns = wrap_angle(np.diff(yaw))
    assert np.abs(turns).sum() < 1.0  # a short turn in all, about 0.24 rad
    assert np.any(np.abs(np.diff(yaw)) > math.pi)  # some segment crosses the seam


@pytest.fixture(scope="module")
def rigid_scenes(tmp_path_factory):
    root = tmp_path_factory.mktemp("rigid")
    (root / "meshes").symlink_to(SCENES / "meshes")

    def write(text, name="scene.toml"):
        path = root / name
        path.write_text(text)
        return path

    scenes = {}
    for dofs, start, goal, lo, hi in [
        (
            "se3",
            "[1.5, 1.2, 1.0, 0, 0, 0, 1]",
            "[8.5, 2.8, 1.0, 0, 0, 0.1741081, 0.9847265]",
            "[0, 0, 0]",
            "[10, 4, 2]",
        ),
        ("xy-yaw", "[1.5, 1.2, 3.0]", "[8.5, 2.8, -3.0]", "[0, 0]", "[10, 4]"),
        ("xyz-yaw", "[1.5, 1.2, 1.0, 3.0]", "[8.5, 2.8, 1.0, -2.8]", LO3, HI3),
    ]:
        path = _bar_scene(write, dofs, start, goal, lo, hi)
        path = path.rename(root / f"{dofs}.toml")
        scenes[dofs] = load_scene(path)
    return scenes


@pytest.mark.parametrize("optimiser", [None, *OPTIMISERS])
@pytest.mark.parametrize("planner", list(PLANNERS))
@pytest.mark.parametrize("dofs", ["se3", "xy-yaw", "xyz-yaw"])
def test_all_fifteen_planners_on_rigid_bodies(rigid_scenes, dofs, planner, optimiser):
    scene = rigid_scenes[dofs]
    problem = scene.problem
    assert not scene.check_motion(scene.start, scene.goal)
    result = plan(scene, planner, optimiser=optimiser, max_iterations=1500 if planner != "ikn-rrt" else 500, seed=2)
    assert result.solved, (dofs, planner, optimiser)
    path = result.path
    assert np.array_equal(path[0], problem.start) and problem.space.distance(path[-1], problem.goal) < 1e-9
    assert np.all(problem.space.contains(path))
    assert result.cost == pytest.approx(problem.space.path_length(path))
    assert all(scene.checker.check_motion(a, b) for a, b in zip(path[:-1], path[1:], strict=True))
    assert verify_path(problem, path)
    if optimiser is not None:
        raw = plan(scene, planner, max_iterations=1500 if planner != "ikn-rrt" else 500, seed=2)
        assert result.cost <= raw.cost + 1e-9


def test_planned_se3_paths_write_as_ompl_app_path_files(rigid_scenes, tmp_path):
    scene = rigid_scenes["se3"]
    result = plan(scene, max_iterations=1500, seed=3)
    write_path(tmp_path / "out.path", result.path)
    back = load_path(tmp_path / "out.path")
    assert np.allclose(back, result.path, atol=1e-15)


# ---------------------------------------------------------------------- OMPL's own spaces
@pytest.mark.parametrize("name", ["SE3", "SE2", "R3xSO2"])
def test_ompl_distance_and_interpolation_equal_ours(name):
    ob = pytest.importorskip("ompl.base")
    from oirrt3d.benchmark.ompl_harness import _space_information
    from oirrt3d.validity import FunctionChecker

    space = SPACES[name]
    checker = FunctionChecker(space, lambda q: True)
    si, q_of, state_of = _space_information(ob, space, checker)
    ompl_space = si.getStateSpace()
    kind = {"SE3": "SE3StateSpace", "SE2": "SE2StateSpace", "R3xSO2": "CompoundStateSpace"}[name]
    assert type(ompl_space).__name__ == kind
    rng = np.random.default_rng(11)
    for a, b in zip(*_pairs(space, rng, 60), strict=True):
        sa, sb = state_of(a), state_of(b)
        assert np.allclose(q_of(sa), a, atol=1e-12)
        assert ompl_space.distance(sa, sb) == pytest.approx(space.distance(a, b), rel=1e-12, abs=1e-12)
        m = si.allocState()
        ompl_space.interpolate(sa, sb, 0.3, m)
        assert space.distance(q_of(m), space.interpolate(a, b, 0.3)) < 1e-9


def test_ompl_plans_in_se3_and_its_cost_is_ours(rigid_scenes):
    pytest.importorskip("ompl")
    from oirrt3d.benchmark.config import PlannerEntry
    from oirrt3d.benchmark.ompl_harness import run_ompl
    from oirrt3d.benchmark.runner import Job

    scene = rigid_scenes["se3"]
    entry = PlannerEntry("ompl:RRTConnect", None, "RRTConnect", {}, {}, simplify=True)
    job = Job(str(scene.path), "se3", entry, 0, 5, 5.0, 0.1)
    record = run_ompl(job)
    assert record.values["solved"] and record.values["correct_solution"]
    path = np.array(record.path)
    assert path.shape[1] == 7
    assert record.values["best_cost"] == pytest.approx(scene.space.path_length(path))
    assert all(scene.checker.check_motion(a, b) for a, b in zip(path[:-1], path[1:], strict=True))


def test_a_problem_refuses_states_that_are_not_states_of_its_space():
    from oirrt3d import Problem
    from oirrt3d.validity import FunctionChecker

    space = SPACES["SE3"]
    good = np.array([1.0, 1.0, 1.0, 0, 0, 0, 1])
    checker = FunctionChecker(space, lambda q: True)
    with pytest.raises(ValueError, match=r"start: .* is not a state of R\^3 .* quaternion not of unit length"):
        Problem(space, np.array([1.0, 1.0, 1.0, 0, 0, 0, 0]), good, checker)
    with pytest.raises(ValueError, match=r"goal: expected 7 numbers"):
        Problem(space, good, good[:6], checker)
    fixed = space.enforce_bounds(np.array([1.0, 1.0, 1.0, 0, 0, 0, 2.0]))
    assert Problem(space, good, fixed, checker).goal[6] == 1.0


def test_informed_sampling_takes_parts_without_balls_whole():
    """A compound space whose later part is a real vector space (an arm's prismatic joints, say):
    that part is sampled whole, and the samples are still in the informed set."""
    space = CompoundSpace([ConfigurationSpace([0, 0], [4, 4]), SO2Space(0.5), ConfigurationSpace([0], [1])])
    start, goal = np.array([0.5, 0.5, 3.0, 0.1]), np.array([3.5, 3.0, -3.0, 0.9])
    sampler = InformedSampler(space, start, goal)
    cost = 1.2 * sampler.c_min
    q = sampler.sample_many(np.random.default_rng(12), cost, 500)
    assert len(q) == 500 and np.all(sampler.heuristic(q) <= cost + 1e-9)
    assert 0 < sampler.informed_measure(cost) < space.measure


@pytest.mark.parametrize("dofs", ["se3", "xyz-yaw"])
def test_the_clearance_gradient_is_the_derivative_in_the_chart(rigid_scenes, dofs):
    """g[j] is d clearance / d v_j at v = 0 along space.exp(q, v): central differences agree
    wherever the closest pair stays the same (most states)."""
    scene = rigid_scenes[dofs]
    space, checker = scene.space, scene.checker
    rng, h = np.random.default_rng(13), 1e-5
    agree = tried = 0
    for q in space.sample_uniform(rng, 300):
        found = checker.clearance_gradient(q) if scene.is_valid(q) else None
        if found is None:
            continue
        _, g = found
        numeric = np.empty(space.tangent_dimension)
        for j in range(space.tangent_dimension):
            e = np.zeros(space.tangent_dimension)
            e[j] = h
            numeric[j] = (checker.clearance(space.exp(q, e)) - checker.clearance(space.exp(q, -e))) / (2 * h)
        tried += 1
        agree += np.allclose(g, numeric, rtol=1e-3, atol=1e-4)
        if tried == 40:
            break
    assert tried >= 20 and agree >= 0.8 * tried


def test_one_quaternion_convention_and_its_conversions():
    rng = np.random.default_rng(4)
    rotations = Rotation.random(300, random_state=9)
    for R, xyzw in zip(rotations.as_matrix(), rotations.as_quat(), strict=True):  # scipy: x, y, z, w
        q = matrix_xyzw(R)
        assert q[3] >= 0 and abs(np.linalg.norm(q) - 1.0) < 1e-15
        assert np.allclose(q, xyzw if xyzw[3] >= 0 else -xyzw, atol=1e-12)
        assert np.allclose(quaternion_matrix(q), R, atol=1e-12)
    assert np.array_equal(to_xyzw(to_wxyz([0.1, 0.2, 0.3, 0.9])), [0.1, 0.2, 0.3, 0.9])
    assert np.array_equal(to_wxyz([[1.0, 2.0, 3.0, 4.0]]), [[4.0, 1.0, 2.0, 3.0]])
    # at gimbal lock the matrix goes to the quaternion directly, without losing digits on the way
    for pitch in (np.pi / 2, -np.pi / 2, np.pi / 2 - 1e-9):
        R = rpy_matrix([float(rng.uniform(-3, 3)), pitch, float(rng.uniform(-3, 3))])
        assert np.abs(quaternion_matrix(matrix_xyzw(R)) - R).max() < 1e-14


def test_a_dragged_se3_handle_keeps_its_rotation_to_rounding(rigid_scenes):
    scene = rigid_scenes["se3"]
    q = scene.start.copy()
    for pitch in (np.pi / 2, 0.3, -np.pi / 2 + 1e-8):
        R = rpy_matrix([0.4, pitch, -1.1])
        moved = scene.kind.with_pose(q, np.array([1.0, 2.0, 3.0]), R)
        assert np.abs(scene.kind.handle_pose(moved)[0] - R).max() < 1e-14
