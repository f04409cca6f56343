"""SO(2): an angle that wraps (OMPL's ``SO2StateSpace``), the shorter arc its metric."""

from __future__ import annotations

import math

import numpy as np

from oirrt3d.spaces.base import TWO_PI, StateSpace, _broadcast_t, _positive, wrap_angle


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
