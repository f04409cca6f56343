"""Valid-state samplers that favour narrow passages (OMPL's ``ValidStateSampler`` kinds).

A uniform sample rarely lands in a narrow passage, whose share of the space is tiny; these
samplers spend state checks to find valid states near obstacles instead, where passages are:

* ``"gaussian"`` (Boor, Overmars & van der Stappen 1999): a uniform state and a second one a
  normally distributed step away; when exactly one of the two is valid, that one.
* ``"bridge"`` (Hsu et al. 2003, the bridge test): two invalid states a normal step apart whose
  midpoint is valid: the midpoint, which then lies between two obstacles.
* ``"obstacle"`` (obstacle-based, Amato et al. 1998): a valid and an invalid uniform state, and
  the valid state nearest the obstacle along the segment between them, found by bisection.

Steps are taken in the space's chart (:meth:`~oirrt3d.space.StateSpace.exp`), scaled by its
tangent weights so that ``spread`` is a distance in the space's metric. Each sampler sees only the
space and a state check; it draws from the generator it is given (none of its own).
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from oirrt3d.space import StateSpace

VALID_STATE_SAMPLERS = ("gaussian", "bridge", "obstacle")
"""The kinds :class:`ValidStateSampler` takes."""

_BISECTIONS = 10
"""Halvings of the obstacle-based sampler's segment: the state found is within 2^-10 of its
length from the obstacle."""


class ValidStateSampler:
    """Valid states near obstacles, one kind of :data:`VALID_STATE_SAMPLERS`.

    Parameters
    ----------
    space : StateSpace
    is_valid : callable ``(n,) -> bool``
        The state check (inside the bounds and collision-free).
    kind : {"gaussian", "bridge", "obstacle"}
    spread : float
        Standard deviation of the Gaussian and bridge steps, in the space's metric (OMPL's
        default is a tenth of the space's extent).
    attempts : int
        Draws before :meth:`sample` gives up (OMPL's default is 100).
    """

    def __init__(
        self, space: StateSpace, is_valid: Callable[[np.ndarray], bool], kind: str, spread: float, attempts: int = 100
    ) -> None:
        if kind not in VALID_STATE_SAMPLERS:
            raise ValueError(f"kind: expected one of {', '.join(VALID_STATE_SAMPLERS)}, got {kind!r}")
        if not spread > 0.0:
            raise ValueError(f"spread: expected a positive distance, got {spread!r}")
        if attempts < 1:
            raise ValueError(f"attempts: expected a positive count, got {attempts!r}")
        self.space, self.is_valid, self.kind = space, is_valid, kind
        self.spread, self.attempts = float(spread), int(attempts)
        self._scale = 1.0 / np.asarray(space.tangent_weights, dtype=float)
        self._draw = {"gaussian": self._gaussian, "bridge": self._bridge, "obstacle": self._obstacle}[kind]

    def sample(self, rng: np.random.Generator) -> np.ndarray | None:
        """A valid state ``(n,)`` of this kind, or None when ``attempts`` draws found none."""
        for _ in range(self.attempts):
            q = self._draw(rng)
            if q is not None:
                return q
        return None

    def _near(self, rng: np.random.Generator, q: np.ndarray) -> np.ndarray:
        """A state a normally distributed step of ``spread`` from ``q``, inside the bounds."""
        v = rng.normal(0.0, self.spread, self._scale.shape) * self._scale
        return self.space.enforce_bounds(self.space.exp(q, v))

    def _gaussian(self, rng: np.random.Generator) -> np.ndarray | None:
        a = self.space.sample_uniform(rng)
        b = self._near(rng, a)
        va, vb = self.is_valid(a), self.is_valid(b)
        if va != vb:
            return a if va else b
        return None

    def _bridge(self, rng: np.random.Generator) -> np.ndarray | None:
        a = self.space.sample_uniform(rng)
        if self.is_valid(a):
            return None
        b = self._near(rng, a)
        if self.is_valid(b):
            return None
        mid = self.space.interpolate(a, b, 0.5)
        return mid if self.is_valid(mid) else None

    def _obstacle(self, rng: np.random.Generator) -> np.ndarray | None:
        a, b = self.space.sample_uniform(rng), self.space.sample_uniform(rng)
        va, vb = self.is_valid(a), self.is_valid(b)
        if va == vb:
            return None
        valid, invalid = (a, b) if va else (b, a)
        lo, hi = 0.0, 1.0  # valid at lo, invalid at hi, along valid -> invalid
        for _ in range(_BISECTIONS):
            mid = 0.5 * (lo + hi)
            if self.is_valid(self.space.interpolate(valid, invalid, mid)):
                lo = mid
            else:
                hi = mid
        return self.space.interpolate(valid, invalid, lo)
