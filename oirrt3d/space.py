"""Configuration spaces: boxes in R^n with a weighted Euclidean metric."""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike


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


class ConfigurationSpace:
    """An axis-aligned box ``[lower, upper]`` in R^n with a diagonal weighted metric.

    The distance is ``d(a, b) = sqrt(sum_i (w_i (b_i - a_i))^2)``, the path-length metric of the
    scene format. Immutable (its arrays are read-only), so any number of threads may share it.

    Parameters
    ----------
    lower, upper : (n,) float
        Bounds, ``lower < upper`` in every dimension.
    weights : (n,) float, optional
        Positive per-dimension weights, default all ones.
    """

    __slots__ = ("lower", "upper", "weights")
    lower: np.ndarray
    upper: np.ndarray
    weights: np.ndarray

    def __init__(self, lower: ArrayLike, upper: ArrayLike, weights: ArrayLike | None = None) -> None:
        low = as_vector(lower, None, "lower")
        n = low.shape[0]
        if n < 1:
            raise ValueError("lower: expected at least one dimension")
        high = as_vector(upper, n, "upper")
        if np.any(low >= high):
            i = int(np.argmax(low >= high))
            raise ValueError(
                f"lower/upper: expected lower < upper in every dimension, dimension {i} has {low[i]} >= {high[i]}"
            )
        w = np.ones(n) if weights is None else as_vector(weights, n, "weights")
        if np.any(w <= 0):
            raise ValueError(f"weights: expected positive numbers, got {w.tolist()}")
        for name, arr in (("lower", low), ("upper", high), ("weights", w)):
            arr.setflags(write=False)
            object.__setattr__(self, name, arr)

    def __setattr__(self, name: str, value: object) -> None:
        raise AttributeError(f"ConfigurationSpace is immutable (cannot set {name})")

    def __repr__(self) -> str:
        lo, hi, w = self.lower.tolist(), self.upper.tolist(), self.weights.tolist()
        return f"ConfigurationSpace(lower={lo}, upper={hi}, weights={w})"

    @property
    def dimension(self) -> int:
        """The configuration dimension n."""
        return int(self.lower.shape[0])

    @property
    def extent(self) -> float:
        """Weighted length of the box diagonal: the largest possible distance."""
        return float(np.linalg.norm(self.weights * (self.upper - self.lower)))

    @property
    def measure(self) -> float:
        """Volume of the box in the weighted coordinates ``w * q``."""
        return float(np.prod(self.weights * (self.upper - self.lower)))

    def check(self, q, name: str = "q") -> np.ndarray:
        """Validate one configuration's shape and values; return it as a float vector."""
        return as_vector(q, self.dimension, name)

    def check_many(self, qs, name: str = "configurations") -> np.ndarray:
        """Validate an ``(m, n)`` stack of configurations."""
        arr = np.asarray(qs, dtype=float)
        if arr.ndim != 2 or arr.shape[1] != self.dimension:
            raise ValueError(f"{name}: expected shape (m, {self.dimension}), got {arr.shape}")
        if not np.all(np.isfinite(arr)):
            raise ValueError(f"{name}: expected finite numbers")
        return arr

    def contains(self, q: np.ndarray) -> np.ndarray | bool:
        """True where ``q`` (``(n,)`` or ``(m, n)``) lies inside the closed box."""
        inside = np.all((q >= self.lower) & (q <= self.upper), axis=-1)
        return bool(inside) if np.ndim(inside) == 0 else inside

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

    def path_length(self, path: np.ndarray) -> float:
        """Cost of a ``(m, n)`` piecewise-linear path: the sum of its weighted segment lengths."""
        path = np.asarray(path, dtype=float)
        if len(path) < 2:
            return 0.0
        return float(np.sum(self.distances(path[:-1], path[1:])))

    def interpolate(self, a: np.ndarray, b: np.ndarray, t) -> np.ndarray:
        """Points ``a + t (b - a)``; ``t`` a scalar or ``(k,)`` array gives ``(n,)`` or ``(k, n)``."""
        if isinstance(t, float):  # also numpy's float64: the hot case, one point
            return a + t * (b - a)
        t = np.asarray(t, dtype=float)
        return a + t[..., None] * (b - a) if t.ndim else a + float(t) * (b - a)

    def sample_uniform(self, rng: np.random.Generator, count: int | None = None) -> np.ndarray:
        """Uniform samples in the box: ``(n,)`` when ``count`` is None, else ``(count, n)``."""
        size = self.dimension if count is None else (count, self.dimension)
        return self.lower + rng.random(size) * (self.upper - self.lower)

    def clip(self, q: np.ndarray) -> np.ndarray:
        """``q`` moved into the bounds, per coordinate."""
        return np.clip(q, self.lower, self.upper)
