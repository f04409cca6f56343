"""The bounded, weighted real vector space R^n (OMPL's ``RealVectorStateSpace``)."""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike
from scipy.spatial.distance import cdist

from oirrt3d.spaces.base import MAX_BOUND, StateSpace, _broadcast_t, as_vector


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
