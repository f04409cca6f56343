"""The state-space protocol and what every space shares: validation of state vectors, angle
wrapping and the bounds a space takes.

A state is always a flat float vector of :attr:`StateSpace.dimension` coordinates. Everything
above the spaces goes through a space's methods (distance, interpolate, sample, chart) and never
does arithmetic on states itself, so the planners and optimisers run on any of them. Every space
is immutable, so any number of threads may share one.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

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

    def distance_bounds(self, a: np.ndarray, b: np.ndarray) -> np.ndarray | None:
        """A lower bound of :meth:`distances` that costs far less, broadcasting as it does, or
        None where the distances are cheap themselves (informed sampling rules rows out with it
        before it measures them).
        """
        return None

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


def _positive(value: float, name: str) -> float:
    try:
        w = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{name}: expected a positive number, got {value!r}") from None
    if not (math.isfinite(w) and w > 0):
        raise ValueError(f"{name}: expected a positive number, got {value!r}")
    return w
