"""SO(3): unit quaternions ``(x, y, z, w)`` (OMPL's ``SO3StateSpace``), the rotation angle its
metric (``q`` and ``-q`` the same rotation); the quaternion algebra is :mod:`oirrt3d.rotations`'.
"""

from __future__ import annotations

import math

import numpy as np

from oirrt3d.rotations import (
    quaternion_angle,
    quaternion_multiply,
    quaternion_rotation_vector,
    rotation_angles,
    rotation_vector_quaternion,
    slerp,
)
from oirrt3d.spaces.base import StateSpace, _broadcast_t, _positive, as_vector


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
            return np.array(slerp(a.tolist(), b.tolist(), t))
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
