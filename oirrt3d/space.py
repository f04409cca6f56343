"""State spaces, OMPL's decomposition: a bounded weighted real vector space, SO(2), SO(3) and
compound spaces of them (SE(2) = R^2 x SO(2), SE(3) = R^3 x SO(3)).

A state is always a flat float vector of :attr:`StateSpace.dimension` coordinates: angles in
radians in ``[-pi, pi)`` for SO(2), unit quaternions ``(x, y, z, w)`` (w last, OMPL's ``.path``
order) for SO(3). Everything above this module goes through a space's methods (distance,
interpolate, sample, chart) and never does arithmetic on states itself, so the planners and
optimisers run on any of them. Every space is immutable, so any number of threads may share one.

Metrics are OMPL's: SO(2)'s distance is the shorter arc, SO(3)'s the rotation angle between two
rotations (``q`` and ``-q`` are the same rotation), a compound space's the weighted *sum* of its
components' distances, so a path's cost here equals OMPL's for the same weights (OMPL's SO(3)
distance is half the rotation angle, so OMPL's SO(3) weight is twice ours).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any, cast

import numpy as np
from numpy.typing import ArrayLike
from scipy.spatial.distance import cdist

TWO_PI = 2.0 * math.pi


def as_vector(value, n: int | None, name: str) -> np.ndarray:
    """Return ``value`` as a finite float vector of length ``n``.

    Raises ``ValueError`` naming ``name`` when the shape or values are wrong.
    """
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise ValueError(f"{name}: expected a list of numbers, got {value!r}") from None
    if arr.ndim != 1 or (n is not None and arr.shape[0] != n):
        want = f"{n} numbers" if n is not None else "a 1-D list of numbers"
        raise ValueError(f"{name}: expected {want}, got shape {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name}: expected finite numbers, got {arr.tolist()}")
    return arr


def wrap_angle(theta):
    """Angles moved into ``[-pi, pi)``: a float for a float, an array for an array."""
    if isinstance(theta, float):
        return (theta + math.pi) % TWO_PI - math.pi
    return (np.asarray(theta) + math.pi) % TWO_PI - math.pi


def _broadcast_t(t) -> np.ndarray | float:
    """An interpolation fraction as the float it is, or an array with a trailing axis so it
    broadcasts against states: ``(k,) -> (k, 1)``.
    """
    if isinstance(t, float):
        return t
    t = np.asarray(t, dtype=float)
    return t[..., None] if t.ndim else float(t)


class StateSpace:
    """What every state space offers; see the module docstring for the conventions.

    Attributes
    ----------
    dimension : int
        Coordinates of a state vector, n (7 for SE(3)).
    tangent_dimension : int
        Dimension of the manifold, d (6 for SE(3)): the chart's and the RRT* radius's.
    lower, upper : (n,) float
        A box containing every valid state's coordinates (for SO(2) ``[-pi, pi]``, for SO(3)
        ``[-1, 1]``): the cheap first test of :meth:`contains`.
    tangent_weights : (d,) float
        The metric's weight on each chart coordinate: near a state, ``d(q, exp(q, v))`` is
        ``|w * v|`` for a real vector space and a sum of such norms for a compound one.
    euclidean : bool
        True for a real vector space: states are points of R^n and the chart is the identity,
        which the accelerated code paths rely on.
    symmetric : bool
        ``d(a, b) == d(b, a)`` and the motion from ``b`` to ``a`` is the one from ``a`` to ``b``
        reversed (every space here but a forward-only car's, :mod:`oirrt3d.kinds.car_space`).
        Where it is False, distances are taken in the direction of motion (from a tree's node to
        a new state), only one tree grows, and the accelerators for symmetric metrics stand aside.
    position_bound : slice or None
        Coordinates whose Euclidean distance never exceeds the space's own (a car's ``x, y``: no
        curve is shorter than its chord), for informed sampling in a space that is no product;
        None elsewhere.
    straight_in_chart : bool
        :meth:`interpolate` is the chart's straight line, ``exp(a, t log(a, b))``, which timing a
        path relies on (False for a car's curves).
    """

    dimension: int
    tangent_dimension: int
    lower: np.ndarray
    upper: np.ndarray
    tangent_weights: np.ndarray
    euclidean: bool = False
    symmetric: bool = True
    position_bound: slice | None = None
    straight_in_chart: bool = True

    def __setattr__(self, name: str, value: object) -> None:
        raise AttributeError(f"{type(self).__name__} is immutable (cannot set {name})")

    def _freeze(self, **arrays: ArrayLike) -> None:
        for name, arr in arrays.items():
            arr = np.asarray(arr, dtype=float)
            arr.setflags(write=False)
            object.__setattr__(self, name, arr)

    def describe(self) -> str:
        """One line about the space, for summaries."""
        return repr(self)

    # -------------------------------------------------------------- checks
    def check(self, q, name: str = "q") -> np.ndarray:
        """Validate one state's shape and values; return it as a float vector."""
        return as_vector(q, self.dimension, name)

    def check_many(self, qs, name: str = "configurations") -> np.ndarray:
        """Validate an ``(m, n)`` stack of states."""
        arr = np.asarray(qs, dtype=float)
        if arr.ndim != 2 or arr.shape[1] != self.dimension:
            raise ValueError(f"{name}: expected shape (m, {self.dimension}), got {arr.shape}")
        if not np.all(np.isfinite(arr)):
            raise ValueError(f"{name}: expected finite numbers")
        return arr

    def contains(self, q: np.ndarray) -> np.ndarray | bool:
        """True where ``q`` (``(n,)`` or ``(m, n)``) is a valid state inside the bounds."""
        inside = np.all((q >= self.lower) & (q <= self.upper), axis=-1)
        return bool(inside) if np.ndim(inside) == 0 else inside

    # -------------------------------------------------------------- metric
    def distance(self, a: np.ndarray, b: np.ndarray) -> float:
        """Distance between two states ``(n,)``."""
        return float(self.distances(a, b))

    def distances(self, a: np.ndarray, b: np.ndarray) -> np.ndarray:
        """Distances of stacks, broadcasting: ``(m, n)`` with ``(n,)`` or ``(m, n)`` gives ``(m,)``."""
        raise NotImplementedError

    def distances_to(self, a: np.ndarray, b: np.ndarray) -> np.ndarray:
        """All distances between two stacks: ``(m, n)`` and ``(k, n)`` give ``(m, k)``."""
        a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
        return self.distances(a[:, None, :], b[None, :, :])

    def path_length(self, path: np.ndarray) -> float:
        """Cost of a ``(m, n)`` path: the sum of its segments' lengths along the space's geodesics."""
        path = np.asarray(path, dtype=float)
        if len(path) < 2:
            return 0.0
        return float(np.sum(self.distances(path[:-1], path[1:])))

    @property
    def extent(self) -> float:
        """The largest possible distance between two states."""
        raise NotImplementedError

    @property
    def measure(self) -> float:
        """Volume of the space under its metric (what the RRT* radius is computed from)."""
        raise NotImplementedError

    # -------------------------------------------------------------- moving
    def interpolate(self, a: np.ndarray, b: np.ndarray, t) -> np.ndarray:
        """States at fractions ``t`` along the geodesic from ``a`` to ``b``.

        Broadcasting: ``t`` a float gives ``(n,)`` for one pair; ``t (k,)`` gives ``(k, n)``;
        stacks ``a, b (..., n)`` with ``t (...)`` interpolate row by row.
        """
        raise NotImplementedError

    def sample_uniform(self, rng: np.random.Generator, count: int | None = None) -> np.ndarray:
        """Uniform samples: ``(n,)`` when ``count`` is None, else ``(count, n)``."""
        raise NotImplementedError

    def enforce_bounds(self, q: np.ndarray) -> np.ndarray:
        """``q`` made a valid state: real coordinates clipped, angles wrapped, quaternions
        normalised (OMPL's ``enforceBounds``).
        """
        raise NotImplementedError

    has_balls: bool = False
    """True when :meth:`sample_ball` and :meth:`ball_measure` are offered (the rotation spaces)."""

    def sample_ball(self, rng: np.random.Generator, centre: np.ndarray, radius: float, count: int) -> np.ndarray:
        """Uniform samples of the ball of ``radius`` about ``centre``, ``(count, n)`` (only where
        :attr:`has_balls`; informed sampling uses them as supersets).
        """
        raise NotImplementedError

    def ball_measure(self, radius: float) -> float:
        """Measure of the ball of ``radius`` (see :meth:`sample_ball`)."""
        raise NotImplementedError

    def clip(self, q: np.ndarray) -> np.ndarray:
        """:meth:`enforce_bounds` (the name the viewer's drags use)."""
        return self.enforce_bounds(q)

    # -------------------------------------------------------------- the chart
    def log(self, a: np.ndarray, b: np.ndarray) -> np.ndarray:
        """Chart coordinates of ``b`` around ``a``: the tangent vector ``(d,)`` with
        ``exp(a, log(a, b)) == b`` (world-frame rotation vectors for SO(3)).
        """
        raise NotImplementedError

    def exp(self, a: np.ndarray, v: np.ndarray) -> np.ndarray:
        """The state reached from ``a`` along the tangent vector ``v (d,)``."""
        raise NotImplementedError

    def develop(self, path: np.ndarray) -> np.ndarray:
        """A path laid out in chart coordinates, ``(m, n) -> (m, d)``: the first state at the
        origin (the identity chart for a real vector space: the path itself) and each next one
        displaced by ``log`` of its segment, so a path of segments shorter than half a turn is
        unrolled (for SO(2) exactly: the angles unwrapped).
        """
        path = np.asarray(path, dtype=float)
        steps = [self.log(a, b) for a, b in zip(path[:-1], path[1:], strict=True)]
        return np.vstack([np.zeros(self.tangent_dimension), *steps]).cumsum(axis=0)

    def envelop(self, path: np.ndarray, developed: np.ndarray, moved: np.ndarray) -> np.ndarray:
        """The states of a developed path after its chart coordinates moved: ``developed (m, d)``
        is :meth:`develop` of ``path (m, n)``, ``moved (m, d)`` the new coordinates; each state is
        its old one moved along its own displacement, ``exp(path_k, moved_k - developed_k)``.
        """
        # an unmoved state stays bit for bit (a path's ends must stay its start and goal)
        return np.array([self.exp(q, v) if v.any() else q for q, v in zip(path, moved - developed, strict=True)])

    # -------------------------------------------------------------- nearest neighbours
    def embed(self, qs: np.ndarray) -> np.ndarray:
        """Points of a Euclidean space for queries, ``(m, n) -> (m, e)``: a query's point is never
        further from the nearest of a state's stored points (:meth:`embed_stored`) than ``d``
        between them, with equality for a real vector space, whose one copy is the weighted
        point itself. Nearest-neighbour search runs a kd-tree on them and refines with
        :meth:`distances`.
        """
        raise NotImplementedError

    exact_embedding: bool = False
    """True when :meth:`embed` preserves distances exactly (no refinement needed)."""

    def contains_segment(self, a: np.ndarray, b: np.ndarray) -> bool:
        """Does the segment from ``a`` to ``b``, both inside the bounds, stay inside them? Always,
        where :attr:`straight_in_chart` (a straight line between two points of a box stays in
        it; rotations have no bounds); a space that moves along curves says so itself. The
        checkers ask only where :attr:`straight_in_chart` is False.
        """
        return True

    def ompl_space(self, ob: Any) -> tuple[Any, Any, Any] | None:
        """OMPL's own space for this one, when OMPL has it under its own name (``ob``: the
        ``ompl.base`` module): ``(state_space, q_of(state), set_state(state, q))``; None for the
        spaces the OMPL harness builds from their parts.
        """
        return None

    embedding_copies: int = 1
    """How many points :meth:`embed_stored` gives each state."""

    def embed_stored(self, qs: np.ndarray) -> np.ndarray:
        """The embedding of states to be searched, ``(m, n) -> (m * embedding_copies, e)``, each
        state's copies together, the first of them :meth:`embed`'s: a query's embedding is within
        ``d(a, b)`` of at least one of ``b``'s copies (so a state can be stored as all the points
        that stand for it, as a rotation is by ``q`` and ``-q``).
        """
        return self.embed(qs)


MAX_BOUND = 1e12
"""The largest bound a space takes: beyond it, spans and squared distances lose their meaning in
floats long before they overflow to infinity (which sampling would then draw)."""


class ConfigurationSpace(StateSpace):
    """An axis-aligned box ``[lower, upper]`` in R^n with a diagonal weighted metric (OMPL's
    ``RealVectorStateSpace``, with weights).

    The distance is ``d(a, b) = sqrt(sum_i (w_i (b_i - a_i))^2)`` and interpolation is linear.

    Parameters
    ----------
    lower, upper : (n,) float
        Bounds, ``lower < upper`` in every dimension.
    weights : (n,) float, optional
        Positive per-dimension weights, default all ones.
    """

    __slots__ = ("lower", "upper", "weights", "tangent_weights")
    euclidean = True
    exact_embedding = True
    lower: np.ndarray
    upper: np.ndarray
    weights: np.ndarray

    def __init__(self, lower: ArrayLike, upper: ArrayLike, weights: ArrayLike | None = None) -> None:
        low = as_vector(lower, None, "lower")
        n = low.shape[0]
        if n < 1:
            raise ValueError("lower: expected at least one dimension")
        high = as_vector(upper, n, "upper")
        for name, v in (("lower", low), ("upper", high)):
            if np.any(np.abs(v) > MAX_BOUND):
                raise ValueError(f"{name}: expected numbers within ±{MAX_BOUND:g}, got {v.tolist()}")
        if np.any(low >= high):
            i = int(np.argmax(low >= high))
            raise ValueError(
                f"lower/upper: expected lower < upper in every dimension, dimension {i} has {low[i]} >= {high[i]}"
            )
        w = np.ones(n) if weights is None else as_vector(weights, n, "weights")
        if np.any(w <= 0):
            raise ValueError(f"weights: expected positive numbers, got {w.tolist()}")
        self._freeze(lower=low, upper=high, weights=w, tangent_weights=w)

    def __repr__(self) -> str:
        lo, hi, w = self.lower.tolist(), self.upper.tolist(), self.weights.tolist()
        return f"ConfigurationSpace(lower={lo}, upper={hi}, weights={w})"

    def describe(self) -> str:
        """``R^n [lower .. upper] weights [...]``."""
        lo, hi, w = (", ".join(f"{x:.4g}" for x in v) for v in (self.lower, self.upper, self.weights))
        return f"R^{self.dimension} [{lo}] .. [{hi}], weights [{w}]"

    @property
    def dimension(self) -> int:  # type: ignore[override]
        """The configuration dimension n."""
        return int(self.lower.shape[0])

    @property
    def tangent_dimension(self) -> int:  # type: ignore[override]
        """n: the chart is the identity."""
        return int(self.lower.shape[0])

    @property
    def extent(self) -> float:
        """Weighted length of the box diagonal: the largest possible distance."""
        return float(np.linalg.norm(self.weights * (self.upper - self.lower)))

    @property
    def measure(self) -> float:
        """Volume of the box in the weighted coordinates ``w * q``."""
        return float(np.prod(self.weights * (self.upper - self.lower)))

    def distance(self, a: np.ndarray, b: np.ndarray) -> float:
        """Weighted distance between two configurations ``(n,)``."""
        v = self.weights * (np.asarray(b) - np.asarray(a))
        return math.sqrt(float(v @ v))

    def distances(self, a: np.ndarray, b: np.ndarray) -> np.ndarray:
        """Weighted distances of stacks, broadcasting: ``(m, n)`` with ``(n,)`` or ``(m, n)`` gives
        ``(m,)``.
        """
        v = self.weights * (np.asarray(b) - np.asarray(a))
        return np.sqrt(np.einsum("...i,...i->...", v, v))

    def distances_to(self, a: np.ndarray, b: np.ndarray) -> np.ndarray:
        """All distances between ``(m, n)`` and ``(k, n)``: ``(m, k)`` (one ``cdist``)."""
        return cdist(np.asarray(a) * self.weights, np.asarray(b) * self.weights)

    def interpolate(self, a: np.ndarray, b: np.ndarray, t) -> np.ndarray:
        """Points ``a + t (b - a)``; see :meth:`StateSpace.interpolate` for the shapes."""
        if isinstance(t, float):  # also numpy's float64: the hot case, one point
            return a + t * (b - a)
        return a + _broadcast_t(t) * (b - a)

    def sample_uniform(self, rng: np.random.Generator, count: int | None = None) -> np.ndarray:
        """Uniform samples in the box: ``(n,)`` when ``count`` is None, else ``(count, n)``."""
        size = self.dimension if count is None else (count, self.dimension)
        return self.lower + rng.random(size) * (self.upper - self.lower)

    def enforce_bounds(self, q: np.ndarray) -> np.ndarray:
        """``q`` moved into the bounds, per coordinate."""
        return np.clip(q, self.lower, self.upper)

    def log(self, a: np.ndarray, b: np.ndarray) -> np.ndarray:
        """``b - a``."""
        return np.asarray(b, dtype=float) - a

    def exp(self, a: np.ndarray, v: np.ndarray) -> np.ndarray:
        """``a + v``."""
        return a + v

    def develop(self, path: np.ndarray) -> np.ndarray:
        """The identity chart: the path itself (a copy)."""
        return np.array(path, dtype=float)

    def envelop(self, path: np.ndarray, developed: np.ndarray, moved: np.ndarray) -> np.ndarray:
        """The identity chart: ``moved`` itself."""
        return moved

    def embed(self, qs: np.ndarray) -> np.ndarray:
        """``w * q``: Euclidean distances are the weighted ones."""
        return np.asarray(qs) * self.weights


RealVectorSpace = ConfigurationSpace
"""OMPL's name for it."""


def _positive(value: float, name: str) -> float:
    try:
        w = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{name}: expected a positive number, got {value!r}") from None
    if not (math.isfinite(w) and w > 0):
        raise ValueError(f"{name}: expected a positive number, got {value!r}")
    return w


class SO2Space(StateSpace):
    """Planar rotations: one angle in ``[-pi, pi)`` that wraps (OMPL's ``SO2StateSpace``).

    The distance is ``weight`` times the shorter arc, ``|wrap(b - a)|``, and interpolation turns
    the short way, through the seam at ``+-pi`` when that is shorter.

    Parameters
    ----------
    weight : float
        Cost of one radian.
    """

    __slots__ = ("weight", "lower", "upper", "tangent_weights")
    has_balls = True
    dimension = 1
    tangent_dimension = 1
    weight: float

    def __init__(self, weight: float = 1.0) -> None:
        object.__setattr__(self, "weight", _positive(weight, "weight"))
        self._freeze(lower=[-math.pi], upper=[math.pi], tangent_weights=[self.weight])

    def __repr__(self) -> str:
        return f"SO2Space(weight={self.weight})"

    def describe(self) -> str:
        """``SO(2), weight w``."""
        return f"SO(2), weight {self.weight:.4g}"

    @property
    def extent(self) -> float:
        """Half a turn."""
        return math.pi * self.weight

    @property
    def measure(self) -> float:
        """A full turn."""
        return TWO_PI * self.weight

    def distance(self, a: np.ndarray, b: np.ndarray) -> float:
        """Weighted shorter arc between two angles ``(1,)``."""
        return self.weight * abs(wrap_angle(float(b[0]) - float(a[0])))

    def distances(self, a: np.ndarray, b: np.ndarray) -> np.ndarray:
        """Weighted shorter arcs: ``(..., 1)`` stacks give ``(...)``."""
        return self.weight * np.abs(wrap_angle(np.asarray(b)[..., 0] - np.asarray(a)[..., 0]))

    def interpolate(self, a: np.ndarray, b: np.ndarray, t) -> np.ndarray:
        """The short arc from ``a`` toward ``b``, wrapped into ``[-pi, pi)``."""
        return wrap_angle(a + _broadcast_t(t) * wrap_angle(np.asarray(b) - a))

    def sample_uniform(self, rng: np.random.Generator, count: int | None = None) -> np.ndarray:
        """Uniform angles in ``[-pi, pi)``."""
        size = 1 if count is None else (count, 1)
        return rng.uniform(-math.pi, math.pi, size)

    def enforce_bounds(self, q: np.ndarray) -> np.ndarray:
        """The angle wrapped into ``[-pi, pi)``."""
        return wrap_angle(np.asarray(q, dtype=float))

    def sample_ball(self, rng: np.random.Generator, centre: np.ndarray, radius: float, count: int) -> np.ndarray:
        """Uniform angles within ``radius / weight`` of ``centre`` (the whole circle beyond pi)."""
        half = min(radius / self.weight, math.pi)
        return wrap_angle(float(centre[0]) + rng.uniform(-half, half, (count, 1)))

    def ball_measure(self, radius: float) -> float:
        """The arc's length, at most a full turn."""
        return min(2.0 * radius, self.measure)

    def log(self, a: np.ndarray, b: np.ndarray) -> np.ndarray:
        """The signed shorter turn from ``a`` to ``b``."""
        return wrap_angle(np.asarray(b, dtype=float) - a)

    def exp(self, a: np.ndarray, v: np.ndarray) -> np.ndarray:
        """``a`` turned by ``v``, wrapped."""
        return wrap_angle(a + v)

    def embed(self, qs: np.ndarray) -> np.ndarray:
        """``weight (cos, sin)``: the chord ``2 sin(arc / 2)`` is at most the arc."""
        theta = np.asarray(qs)[..., 0]
        return self.weight * np.stack([np.cos(theta), np.sin(theta)], axis=-1)


def quaternion_multiply(p: np.ndarray, q: np.ndarray) -> np.ndarray:
    """Hamilton products ``p q`` of ``(..., 4)`` quaternions ``(x, y, z, w)``."""
    px, py, pz, pw = np.moveaxis(np.asarray(p, dtype=float), -1, 0)
    qx, qy, qz, qw = np.moveaxis(np.asarray(q, dtype=float), -1, 0)
    return np.stack(
        [
            pw * qx + px * qw + py * qz - pz * qy,
            pw * qy - px * qz + py * qw + pz * qx,
            pw * qz + px * qy - py * qx + pz * qw,
            pw * qw - px * qx - py * qy - pz * qz,
        ],
        axis=-1,
    )


def rotation_vector_quaternion(v: np.ndarray) -> np.ndarray:
    """Unit quaternions ``(x, y, z, w)`` of rotation vectors ``(..., 3)`` (axis times angle)."""
    v = np.asarray(v, dtype=float)
    angle = np.linalg.norm(v, axis=-1, keepdims=True)
    half = 0.5 * angle
    # sin(half) / angle, with its limit 1/2 at zero
    scale = np.where(angle > 1e-12, np.sin(half) / np.where(angle > 1e-12, angle, 1.0), 0.5 - angle**2 / 48.0)
    return np.concatenate([v * scale, np.cos(half)], axis=-1)


def quaternion_rotation_vector(q: np.ndarray) -> np.ndarray:
    """Rotation vectors ``(..., 3)`` of unit quaternions ``(..., 4)``, angles in ``[0, pi]``."""
    q = np.asarray(q, dtype=float)
    q = np.where(q[..., 3:] < 0, -q, q)
    s = np.linalg.norm(q[..., :3], axis=-1, keepdims=True)
    angle = 2.0 * np.arctan2(s, q[..., 3:])
    scale = np.where(s > 1e-12, angle / np.where(s > 1e-12, s, 1.0), 2.0)
    return q[..., :3] * scale


def rotation_angles(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Rotation angles in ``[0, pi]`` between unit quaternions ``(..., 4)``: ``2 acos |a . b|``,
    computed as ``4 atan2(|a - s b|, |a + s b|)`` with ``s`` the sign of ``a . b``, which keeps its
    precision for small angles (``acos`` near 1 loses half the digits).
    """
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    flip = np.einsum("...i,...i->...", a, b) < 0
    # For a flipped b, a - (-b) and a + (-b) are a + b and a - b to the bit (IEEE subtraction
    # adds the negation), so the two squared norms swap instead of b being negated.
    minus, plus = a - b, a + b
    mm, pp = np.einsum("...i,...i->...", minus, minus), np.einsum("...i,...i->...", plus, plus)
    return 4.0 * np.arctan2(np.sqrt(np.where(flip, pp, mm)), np.sqrt(np.where(flip, mm, pp)))


def quaternion_angle(a: list[float], b: list[float]) -> float:
    """:func:`rotation_angles` of two quaternions given as Python floats (numpy costs more on one
    pair), written out term by term: the same operations in the same order, so the same bits.
    """
    a0, a1, a2, a3 = a
    b0, b1, b2, b3 = b
    if a0 * b0 + a1 * b1 + a2 * b2 + a3 * b3 < 0:
        b0, b1, b2, b3 = -b0, -b1, -b2, -b3
    return 4.0 * _half_turns(a0, a1, a2, a3, b0, b1, b2, b3)


def _half_turns(a0: float, a1: float, a2: float, a3: float, b0: float, b1: float, b2: float, b3: float) -> float:
    """``atan2(|a - b|, |a + b|)`` for quaternions already on the same side (``a . b >= 0``)."""
    minus = math.sqrt((a0 - b0) ** 2 + (a1 - b1) ** 2 + (a2 - b2) ** 2 + (a3 - b3) ** 2)
    plus = math.sqrt((a0 + b0) ** 2 + (a1 + b1) ** 2 + (a2 + b2) ** 2 + (a3 + b3) ** 2)
    return math.atan2(minus, plus)


def _slerp(a: list[float], b: list[float], t: float) -> list[float]:
    """:meth:`SO3Space.interpolate` of one pair, in Python floats."""
    a0, a1, a2, a3 = a
    b0, b1, b2, b3 = b
    if a0 * b0 + a1 * b1 + a2 * b2 + a3 * b3 < 0:
        b0, b1, b2, b3 = -b0, -b1, -b2, -b3
    omega = 0.5 * (4.0 * _half_turns(a0, a1, a2, a3, b0, b1, b2, b3))  # the angle between a and b on S^3
    sin_omega = math.sin(omega)
    if sin_omega < 1e-9:
        wa, wb = 1.0 - t, t
    else:
        wa, wb = math.sin((1.0 - t) * omega) / sin_omega, math.sin(t * omega) / sin_omega
    q0, q1, q2, q3 = wa * a0 + wb * b0, wa * a1 + wb * b1, wa * a2 + wb * b2, wa * a3 + wb * b3
    norm = math.sqrt(q0 * q0 + q1 * q1 + q2 * q2 + q3 * q3)
    return [q0 / norm, q1 / norm, q2 / norm, q3 / norm]


def normalise_quaternion(q, name: str, tolerance: float = 1e-3) -> np.ndarray:
    """A quaternion ``(x, y, z, w)`` as a unit one.

    Raises ``ValueError`` naming ``name`` for NaN, infinite or zero-length quaternions and for
    lengths further than ``tolerance`` from 1 (a typo rather than rounding). One whose length is
    1 to within rounding is returned as it is, so that normalising twice (a path written and read
    back) changes nothing: ``q / |q|`` of a unit ``q`` may move it by an ulp.
    """
    arr = as_vector(q, 4, name)
    norm = float(np.linalg.norm(arr))
    if norm == 0.0:
        raise ValueError(f"{name}: expected a unit quaternion (x, y, z, w), got one of length 0")
    if abs(norm - 1.0) > tolerance:
        raise ValueError(
            f"{name}: expected a unit quaternion (x, y, z, w), got one of length {norm:.6g} "
            f"(lengths within {tolerance:g} of 1 are normalised)"
        )
    if abs(norm - 1.0) <= 4 * np.finfo(float).eps:
        return arr
    return arr / norm


class SO3Space(StateSpace):
    """Spatial rotations as unit quaternions ``(x, y, z, w)`` (OMPL's ``SO3StateSpace``).

    The distance is ``weight`` times the rotation angle between the two rotations, in ``[0, pi]``
    (``q`` and ``-q`` are the same rotation, at distance 0); interpolation is slerp the short way,
    a turn about one fixed axis at constant speed; samples are uniform (Haar) rotations. The chart
    at ``a`` is the world-frame rotation vector ``v``: ``exp(a, v) = quat(v) a``.

    Parameters
    ----------
    weight : float
        Cost of one radian of rotation.
    """

    __slots__ = ("weight", "lower", "upper", "tangent_weights")
    has_balls = True
    dimension = 4
    tangent_dimension = 3
    weight: float

    def __init__(self, weight: float = 1.0) -> None:
        object.__setattr__(self, "weight", _positive(weight, "weight"))
        self._freeze(lower=[-1.0] * 4, upper=[1.0] * 4, tangent_weights=[self.weight] * 3)

    def __repr__(self) -> str:
        return f"SO3Space(weight={self.weight})"

    def describe(self) -> str:
        """``SO(3), weight w``."""
        return f"SO(3), weight {self.weight:.4g}"

    @property
    def extent(self) -> float:
        """Half a turn."""
        return math.pi * self.weight

    @property
    def measure(self) -> float:
        """``8 pi^2 weight^3``: SO(3)'s volume when distance is the rotation angle."""
        return 8.0 * math.pi**2 * self.weight**3

    def contains(self, q: np.ndarray) -> np.ndarray | bool:
        """True where ``q`` is a unit quaternion (to 1e-6)."""
        unit = np.abs(np.linalg.norm(q, axis=-1) - 1.0) <= 1e-6
        return bool(unit) if np.ndim(unit) == 0 else unit

    def distance(self, a: np.ndarray, b: np.ndarray) -> float:
        """Weighted rotation angle between two quaternions ``(4,)``."""
        return self.weight * quaternion_angle(a.tolist(), b.tolist())

    def distances(self, a: np.ndarray, b: np.ndarray) -> np.ndarray:
        """Weighted rotation angles between stacks of quaternions."""
        return self.weight * rotation_angles(a, b)

    def interpolate(self, a: np.ndarray, b: np.ndarray, t) -> np.ndarray:
        """Slerp from ``a`` toward whichever of ``b``, ``-b`` is nearer; unit results."""
        if isinstance(t, float) and np.ndim(a) == 1 and np.ndim(b) == 1:  # the hot case, one state
            return np.array(_slerp(a.tolist(), b.tolist(), t))
        a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
        t = _broadcast_t(t)
        dot = np.einsum("...i,...i->...", a, b)[..., None]
        b = np.where(dot < 0, -b, b)
        omega = 0.5 * rotation_angles(a, b)[..., None]  # the angle between a and b on S^3
        sin_omega = np.sin(omega)
        small = sin_omega < 1e-9
        safe = np.where(small, 1.0, sin_omega)
        wa = np.where(small, 1.0 - t, np.sin((1.0 - t) * omega) / safe)
        wb = np.where(small, t, np.sin(t * omega) / safe)
        q = wa * a + wb * b
        return q / np.linalg.norm(q, axis=-1, keepdims=True)

    def sample_uniform(self, rng: np.random.Generator, count: int | None = None) -> np.ndarray:
        """Uniform rotations: normalised 4-D Gaussians are uniform on the sphere of quaternions."""
        g = rng.standard_normal(4 if count is None else (count, 4))
        return g / np.linalg.norm(g, axis=-1, keepdims=True)

    def enforce_bounds(self, q: np.ndarray) -> np.ndarray:
        """``q`` normalised."""
        q = np.asarray(q, dtype=float)
        return q / np.linalg.norm(q, axis=-1, keepdims=True)

    def sample_ball(self, rng: np.random.Generator, centre: np.ndarray, radius: float, count: int) -> np.ndarray:
        """Uniform rotations within the angle ``radius / weight`` of ``centre``: a uniform axis
        and an angle of Haar density ``sin^2(angle / 2)``, by rejection from a uniform angle.
        """
        top = min(radius / self.weight, math.pi)
        if top >= math.pi:
            return self.sample_uniform(rng, count)
        angles = np.empty(0)
        ceiling = math.sin(0.5 * top) ** 2
        while len(angles) < count:
            draw = rng.uniform(0.0, top, 2 * count + 8)
            angles = np.concatenate([angles, draw[rng.random(len(draw)) * ceiling <= np.sin(0.5 * draw) ** 2]])
        axes = rng.standard_normal((count, 3))
        axes /= np.linalg.norm(axes, axis=1, keepdims=True)
        return self.exp(np.asarray(centre, dtype=float), axes * angles[:count, None])

    def ball_measure(self, radius: float) -> float:
        """``8 pi^2 w^3 (a - sin a) / pi`` for the angle ``a = radius / weight`` (Haar measure)."""
        a = min(radius / self.weight, math.pi)
        return self.measure * (a - math.sin(a)) / math.pi

    def log(self, a: np.ndarray, b: np.ndarray) -> np.ndarray:
        """The world-frame rotation vector taking ``a`` to ``b`` (the short way)."""
        conj = np.asarray(a, dtype=float) * np.array([-1.0, -1.0, -1.0, 1.0])
        return quaternion_rotation_vector(quaternion_multiply(b, conj))

    def exp(self, a: np.ndarray, v: np.ndarray) -> np.ndarray:
        """``a`` turned by the world-frame rotation vector ``v``."""
        q = quaternion_multiply(rotation_vector_quaternion(v), a)
        return q / np.linalg.norm(q, axis=-1, keepdims=True)

    embedding_copies = 2

    def embed(self, qs: np.ndarray) -> np.ndarray:
        """``2 weight q``: within ``4 weight sin(a / 4)`` of the stored copy ``2 weight (+-p)`` on
        ``q``'s side, ``a`` the rotation angle: at most the weighted angle, and never below 90 % of
        it (a 4-D embedding, with the sign ambiguity left to the two stored copies).
        """
        return (2.0 * self.weight) * np.asarray(qs, dtype=float)

    def embed_stored(self, qs: np.ndarray) -> np.ndarray:
        """``2 weight q`` and ``-2 weight q`` for each state."""
        e = self.embed(qs)
        return np.stack([e, -e], axis=-2).reshape(-1, 4)


class CompoundSpace(StateSpace):
    """A product of spaces (OMPL's ``CompoundStateSpace``): states are the components' states
    side by side, and the distance is the weighted sum of the components' distances.

    Parameters
    ----------
    components : sequence of StateSpace
    weights : sequence of float, optional
        Each component's weight, default all ones (a component's own weights apply inside it).
    fused : bool
        For SE(3) (R^3 then SO(3)), interpolate one state in Python floats in one call (default)
        rather than through the components: the same operations in the same order, so the same
        state to the last bit, for the planners' steering steps and probes; distances likewise
        (one pair in Python floats, stacks in fewer numpy calls). False runs the components' own
        methods, the reference.
    """

    __slots__ = (
        "components", "component_weights", "slices", "tangent_slices", "lower", "upper", "tangent_weights", "parts",
        "fused", "_se3", "_se3_scales", "_se3_box_weights",
    )  # fmt: skip
    components: tuple[StateSpace, ...]
    component_weights: tuple[float, ...]
    parts: tuple[tuple[StateSpace, float, slice], ...]
    """``(component, weight, slice of the state)`` of each component."""
    slices: tuple[slice, ...]
    tangent_slices: tuple[slice, ...]
    fused: bool
    _se3: bool  # fused, and the components are R^3 then SO(3)
    _se3_scales: tuple[float, ...]  # SE(3): the two components' weights, then SO(3)'s own
    _se3_box_weights: np.ndarray | None  # SE(3): the box's weights

    def __init__(
        self, components: Sequence[StateSpace], weights: Sequence[float] | None = None, fused: bool = True
    ) -> None:
        parts = tuple(components)
        if not parts or not all(isinstance(c, StateSpace) for c in parts):
            raise ValueError("components: expected one or more StateSpace objects")
        ws = tuple(1.0 for _ in parts) if weights is None else tuple(weights)
        if len(ws) != len(parts):
            raise ValueError(f"weights: expected {len(parts)} numbers, got {len(ws)}")
        ws = tuple(_positive(w, f"weights[{i}]") for i, w in enumerate(ws))
        slices, tangent, start, tstart = [], [], 0, 0
        for c in parts:
            slices.append(slice(start, start + c.dimension))
            tangent.append(slice(tstart, tstart + c.tangent_dimension))
            start, tstart = start + c.dimension, tstart + c.tangent_dimension
        for name, value in (
            ("components", parts),
            ("component_weights", ws),
            ("slices", tuple(slices)),
            ("tangent_slices", tuple(tangent)),
            ("parts", tuple(zip(parts, ws, slices, strict=True))),
            ("fused", bool(fused)),
            ("_se3", fused and _is_se3(parts)),
            *_se3_constants(parts, ws),
        ):
            object.__setattr__(self, name, value)
        self._freeze(
            lower=np.concatenate([c.lower for c in parts]),
            upper=np.concatenate([c.upper for c in parts]),
            tangent_weights=np.concatenate([w * c.tangent_weights for w, c in zip(ws, parts, strict=True)]),
        )

    def __repr__(self) -> str:
        fused = "" if self.fused else ", fused=False"
        return f"CompoundSpace({list(self.components)!r}, weights={list(self.component_weights)}{fused})"

    def describe(self) -> str:
        """The components' descriptions joined by ``x`` (with their weights when not 1)."""
        parts = [c.describe() + (f" (times {w:.4g})" if w != 1.0 else "") for c, w, _ in self.parts]
        return " x ".join(parts)

    @property
    def dimension(self) -> int:  # type: ignore[override]
        """Sum of the components' coordinates."""
        return self.slices[-1].stop

    @property
    def tangent_dimension(self) -> int:  # type: ignore[override]
        """Sum of the components' manifold dimensions."""
        return self.tangent_slices[-1].stop

    @property
    def extent(self) -> float:
        """The weighted sum of the components' extents."""
        return float(sum(w * c.extent for c, w, _ in self.parts))

    @property
    def measure(self) -> float:
        """The product of the components' measures, each scaled by its weight to its dimension."""
        return float(np.prod([w**c.tangent_dimension * c.measure for c, w, _ in self.parts]))

    def contains(self, q: np.ndarray) -> np.ndarray | bool:
        """Every component contains its part."""
        q = np.asarray(q)
        inside = np.all([np.asarray(c.contains(q[..., s])) for c, _, s in self.parts], axis=0)
        return bool(inside) if np.ndim(inside) == 0 else inside

    def distance(self, a: np.ndarray, b: np.ndarray) -> float:
        """The weighted sum of the components' distances."""
        if self._se3:
            return self._se3_distance(a, b)
        total = 0.0
        for c, w, s in self.parts:
            total += w * c.distance(a[s], b[s])
        return total

    def _se3_distance(self, a: np.ndarray, b: np.ndarray) -> float:
        """:meth:`distance` in SE(3) in one call: the translation's dot product in numpy, as the
        box computes it (BLAS may order its sum otherwise than Python), the angle in floats.
        """
        w0, w1, w_rotation = self._se3_scales
        v = self._se3_box_weights * (b[:3] - a[:3])
        angle = quaternion_angle(a[3:].tolist(), b[3:].tolist())
        return w0 * math.sqrt(float(v @ v)) + w1 * (w_rotation * angle)

    def distances(self, a: np.ndarray, b: np.ndarray) -> np.ndarray:
        """The weighted sums of the components' distances, for stacks."""
        a, b = np.asarray(a), np.asarray(b)
        if self._se3:
            return self._se3_distances(a, b)
        (c0, w0, s0), *rest = self.parts
        total = w0 * c0.distances(a[..., s0], b[..., s0])
        for c, w, s in rest:
            total = total + w * c.distances(a[..., s], b[..., s])
        return total

    def _se3_distances(self, a: np.ndarray, b: np.ndarray) -> np.ndarray:
        """:meth:`distances` in SE(3): the components' numpy operations in their order, without
        the calls around them (the nearest-neighbour refinement's hot case).
        """
        w0, w1, w_rotation = self._se3_scales
        v = self._se3_box_weights * (b[..., :3] - a[..., :3])
        angles = rotation_angles(a[..., 3:], b[..., 3:])
        return w0 * np.sqrt(np.einsum("...i,...i->...", v, v)) + w1 * (w_rotation * angles)

    def interpolate(self, a: np.ndarray, b: np.ndarray, t) -> np.ndarray:
        """Each component along its own geodesic."""
        if isinstance(t, float) and a.ndim == 1 and b.ndim == 1:  # the hot case, one state
            if self._se3:
                x0, x1, x2, *r = a.tolist()
                y0, y1, y2, *s = b.tolist()
                return np.array([x0 + t * (y0 - x0), x1 + t * (y1 - x1), x2 + t * (y2 - x2), *_slerp(r, s, t)])
            return np.concatenate([c.interpolate(a[s], b[s], t) for c, _, s in self.parts])
        a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
        return np.concatenate([c.interpolate(a[..., s], b[..., s], t) for c, _, s in self.parts], axis=-1)

    def sample_uniform(self, rng: np.random.Generator, count: int | None = None) -> np.ndarray:
        """Each component uniform, independently."""
        return np.concatenate([c.sample_uniform(rng, count) for c, _, _ in self.parts], axis=-1)

    def enforce_bounds(self, q: np.ndarray) -> np.ndarray:
        """Each component's own."""
        q = np.asarray(q, dtype=float)
        return np.concatenate([c.enforce_bounds(q[..., s]) for c, _, s in self.parts], axis=-1)

    def log(self, a: np.ndarray, b: np.ndarray) -> np.ndarray:
        """The components' chart coordinates side by side."""
        return np.concatenate([c.log(a[..., s], b[..., s]) for c, _, s in self.parts], axis=-1)

    def exp(self, a: np.ndarray, v: np.ndarray) -> np.ndarray:
        """Each component moved along its part of ``v``."""
        parts = zip(self.components, self.slices, self.tangent_slices, strict=True)
        return np.concatenate([c.exp(a[..., s], v[..., ts]) for c, s, ts in parts], axis=-1)

    def embed(self, qs: np.ndarray) -> np.ndarray:
        """The components' weighted embeddings side by side: the Euclidean norm of the parts is
        at most their sum, so the bound holds for the sum of the distances.
        """
        qs = np.asarray(qs, dtype=float)
        return np.concatenate([w * c.embed(qs[..., s]) for c, w, s in self.parts], axis=-1)

    @property
    def embedding_copies(self) -> int:  # type: ignore[override]
        """The product of the components' copies."""
        return int(np.prod([c.embedding_copies for c in self.components]))

    def embed_stored(self, qs: np.ndarray) -> np.ndarray:
        """Every combination of the components' stored copies, side by side (the first copy of
        each first, so the first combination is :meth:`embed`'s).
        """
        qs = np.atleast_2d(np.asarray(qs, dtype=float))
        m = len(qs)
        out = np.empty((m, 1, 0))
        for c, w, s in self.parts:
            part = (w * c.embed_stored(qs[:, s])).reshape(m, c.embedding_copies, -1)
            k, j = out.shape[1], part.shape[1]
            out = np.concatenate([np.repeat(out, j, axis=1), np.tile(part, (1, k, 1))], axis=2)
        return out.reshape(m * out.shape[1], -1)


def se2_space(lower: ArrayLike, upper: ArrayLike, weights: ArrayLike | None = None) -> CompoundSpace:
    """SE(2) = R^2 x SO(2), states ``(x, y, yaw)``: ``weights = (wx, wy, w_yaw)``, default ones."""
    return _rigid(lower, upper, weights, 2, SO2Space)


def _is_se3(parts: tuple[StateSpace, ...]) -> bool:
    """Are ``parts`` R^3 then SO(3)?"""
    return (
        len(parts) == 2
        and type(parts[0]) is ConfigurationSpace
        and parts[0].dimension == 3
        and type(parts[1]) is SO3Space
    )


def _se3_constants(parts: tuple[StateSpace, ...], ws: tuple[float, ...]) -> tuple[tuple[str, object], ...]:
    """A compound space's fused SE(3) constants (empty ones unless ``parts`` are R^3, SO(3))."""
    if not _is_se3(parts):
        return ("_se3_scales", ()), ("_se3_box_weights", None)
    box, rotations = cast(ConfigurationSpace, parts[0]), cast(SO3Space, parts[1])
    scales = (ws[0], ws[1], rotations.weight)
    return ("_se3_scales", scales), ("_se3_box_weights", box.weights)


def se3_space(lower: ArrayLike, upper: ArrayLike, weights: ArrayLike | None = None) -> CompoundSpace:
    """SE(3) = R^3 x SO(3), states ``(x, y, z, qx, qy, qz, qw)``: ``weights = (wx, wy, wz,
    w_rot)``, default ones; ``w_rot`` is the cost of one radian of rotation.
    """
    return _rigid(lower, upper, weights, 3, SO3Space)


def r3_so2_space(lower: ArrayLike, upper: ArrayLike, weights: ArrayLike | None = None) -> CompoundSpace:
    """R^3 x SO(2), states ``(x, y, z, yaw)``: ``weights = (wx, wy, wz, w_yaw)``, default ones."""
    return _rigid(lower, upper, weights, 3, SO2Space)


def is_rigid_body(space: StateSpace) -> bool:
    """Whether ``space`` moves one rigid body as OMPL's SE(2), SE(3) and R^3 x SO(2) do: a
    translation of 3 coordinates and one rotation, or of 2 and a turn in the plane, as
    :func:`se2_space`, :func:`se3_space` and :func:`r3_so2_space` build (an arm's joints, a mobile
    base with joints, boxes with roll, pitch, yaw coordinates and R^2 x SO(3) are not).
    """
    if not isinstance(space, CompoundSpace) or len(space.components) != 2:
        return False
    translation, rotation = space.components
    if type(translation) is not ConfigurationSpace:
        return False
    return (translation.dimension == 3 and isinstance(rotation, (SO2Space, SO3Space))) or (
        translation.dimension == 2 and isinstance(rotation, SO2Space)
    )


def _rigid(lower, upper, weights, n: int, rotation) -> CompoundSpace:
    w = np.ones(n + 1) if weights is None else as_vector(weights, n + 1, "weights")
    if np.any(w <= 0):
        raise ValueError(f"weights: expected positive numbers, got {w.tolist()}")
    translation = ConfigurationSpace(as_vector(lower, n, "lower"), as_vector(upper, n, "upper"), w[:n])
    return CompoundSpace([translation, rotation(float(w[n]))])
