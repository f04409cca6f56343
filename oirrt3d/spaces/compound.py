"""Compound spaces (OMPL's ``CompoundStateSpace``): products of spaces, the weighted sum of
their distances the metric (SE(2) = R^2 x SO(2), a URDF robot's runs of joints and its planar base).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from oirrt3d.spaces.base import StateSpace, _positive


class CompoundSpace(StateSpace):
    """A product of spaces (OMPL's ``CompoundStateSpace``): states are the components' states
    side by side, and the distance is the weighted sum of the components' distances.

    Parameters
    ----------
    components : sequence of StateSpace
    weights : sequence of float, optional
        Each component's weight, default all ones (a component's own weights apply inside it).

    Its methods go through the components': the reference that the fused spaces
    (:class:`~oirrt3d.spaces.se3.SE3Space`) are tested equal to, bit for bit.
    """

    __slots__ = (
        "components", "component_weights", "slices", "tangent_slices", "lower", "upper", "tangent_weights", "parts",
    )  # fmt: skip
    components: tuple[StateSpace, ...]
    component_weights: tuple[float, ...]
    parts: tuple[tuple[StateSpace, float, slice], ...]
    """``(component, weight, slice of the state)`` of each component."""
    slices: tuple[slice, ...]
    tangent_slices: tuple[slice, ...]

    def __init__(self, components: Sequence[StateSpace], weights: Sequence[float] | None = None) -> None:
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
        ):
            object.__setattr__(self, name, value)
        self._freeze(
            lower=np.concatenate([c.lower for c in parts]),
            upper=np.concatenate([c.upper for c in parts]),
            tangent_weights=np.concatenate([w * c.tangent_weights for w, c in zip(ws, parts, strict=True)]),
        )

    def __repr__(self) -> str:
        return f"{type(self).__name__}({list(self.components)!r}, weights={list(self.component_weights)})"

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
        total = 0.0
        for c, w, s in self.parts:
            total += w * c.distance(a[s], b[s])
        return total

    def distances(self, a: np.ndarray, b: np.ndarray) -> np.ndarray:
        """The weighted sums of the components' distances, for stacks."""
        a, b = np.asarray(a), np.asarray(b)
        (c0, w0, s0), *rest = self.parts
        total = w0 * c0.distances(a[..., s0], b[..., s0])
        for c, w, s in rest:
            total = total + w * c.distances(a[..., s], b[..., s])
        return total

    def interpolate(self, a: np.ndarray, b: np.ndarray, t) -> np.ndarray:
        """Each component along its own geodesic."""
        if isinstance(t, float) and a.ndim == 1 and b.ndim == 1:  # the hot case, one state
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
