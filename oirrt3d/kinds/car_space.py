"""The state spaces of a car-like robot: shortest Dubins (forward only) and Reeds–Shepp (forward
and reverse) curves of a bounded turning radius.

A state is ``(x, y, yaw)``; the car drives along arcs of radius ``rho`` and straight lines, and
the distance from ``a`` to ``b`` is the length of the shortest such curve (world units, as OMPL's
``DubinsStateSpace`` and ``ReedsSheppStateSpace`` give it). Interpolation walks that curve by arc
length, so the state a fraction ``t`` along is ``t`` of the way in distance.

* Dubins: the six words LSL, RSR, LSR, RSL, RLR, LRL (Shkel & Lumelsky 2001). The distance is
  not symmetric (driving from ``b`` back to ``a`` is another curve): :attr:`StateSpace.symmetric`
  is False, and the planners grow one tree from the start.
* Reeds–Shepp: the 48 words of Reeds & Shepp (1990), formulas 8.1 to 8.11 with their time-flip
  and reflection; the distance is symmetric.

Both are bounded below by the straight-line distance of ``x, y`` (no curve is shorter than the
chord), which is what keeps informed sampling admissible
(:attr:`~oirrt3d.space.StateSpace.position_bound`), and by ``rho`` times the heading change (the
arcs turn it).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from oirrt3d.space import MAX_BOUND, StateSpace, as_vector, wrap_angle

TWO_PI = 2.0 * math.pi
_HALF_PI = 0.5 * math.pi
_ZERO = 10.0 * np.finfo(float).eps  # a segment this short (in radii) is none
_DUBINS_EPS = 1e-6
_DUBINS_ZERO = -1e-7  # a squared straight or an angle this far below 0 is 0 (a word at its edge)


@dataclass(frozen=True)
class CarPath:
    """A shortest curve in units of the turning radius.

    Attributes
    ----------
    segments : str
        One letter per segment: ``L`` (turn left), ``S`` (straight), ``R`` (turn right).
    lengths : tuple of float
        Each segment's signed length in radii (negative: driven in reverse).
    """

    segments: str
    lengths: tuple[float, ...]

    @property
    def length(self) -> float:
        """Total length in radii."""
        return sum(abs(v) for v in self.lengths)

    @property
    def turning(self) -> float:
        """Total length of the arcs in radii: the angle the car turns through."""
        return sum(abs(v) for s, v in zip(self.segments, self.lengths, strict=True) if s != "S")


def walk(x: float, y: float, yaw: float, path: CarPath, distance: float) -> tuple[float, float, float]:
    """The pose ``distance`` radii along ``path`` from ``(x, y, yaw)`` (in radii too)."""
    left = distance
    for kind, v in zip(path.segments, path.lengths, strict=True):
        if left <= 0.0:
            break
        step = max(-left, min(left, v))  # the part of this segment within reach, with its sign
        left -= abs(step)
        if kind == "L":
            x, y = x + math.sin(yaw + step) - math.sin(yaw), y - math.cos(yaw + step) + math.cos(yaw)
            yaw += step
        elif kind == "R":
            x, y = x - math.sin(yaw - step) + math.sin(yaw), y + math.cos(yaw - step) - math.cos(yaw)
            yaw -= step
        else:
            x, y = x + step * math.cos(yaw), y + step * math.sin(yaw)
    return x, y, yaw


# ---------------------------------------------------------------------- Dubins


def _mod2pi(x: float) -> float:
    """``x`` in ``[0, 2 pi)``, tiny negatives and near-full turns as 0 (the words' lengths)."""
    if _DUBINS_ZERO < x < 0.0:
        return 0.0
    xm = x - TWO_PI * math.floor(x / TWO_PI)
    return 0.0 if TWO_PI - xm < 0.5 * _DUBINS_EPS else xm


def dubins_path(a: ArrayLike, b: ArrayLike, rho: float) -> CarPath:
    """The shortest forward curve from the pose ``a = (x, y, yaw)`` to ``b`` (radius ``rho``)."""
    x1, y1, th1 = (float(v) for v in np.asarray(a)[:3])
    x2, y2, th2 = (float(v) for v in np.asarray(b)[:3])
    dx, dy = x2 - x1, y2 - y1
    d = math.hypot(dx, dy) / rho
    th = math.atan2(dy, dx)
    alpha, beta = _mod2pi(th1 - th), _mod2pi(th2 - th)
    if d < _DUBINS_EPS and abs(alpha - beta) < _DUBINS_EPS:
        return CarPath("LSL", (0.0, d, 0.0))
    sa, sb, ca, cb = math.sin(alpha), math.sin(beta), math.cos(alpha), math.cos(beta)
    cab = math.cos(alpha - beta)
    best: CarPath | None = None
    for word in _dubins_words(d, alpha, beta, sa, sb, ca, cb, cab):
        if word is not None and (best is None or word.length < best.length):
            best = word
    assert best is not None  # LSL and RSR always exist
    return best


def _dubins_words(d, alpha, beta, sa, sb, ca, cb, cab):
    # LSL
    p2 = 2.0 + d * d - 2.0 * cab + 2.0 * d * (sa - sb)
    if p2 >= _DUBINS_ZERO:
        tmp = math.atan2(cb - ca, d + sa - sb)
        yield CarPath("LSL", (_mod2pi(tmp - alpha), math.sqrt(max(p2, 0.0)), _mod2pi(beta - tmp)))
    else:
        yield None
    # RSR
    p2 = 2.0 + d * d - 2.0 * cab + 2.0 * d * (sb - sa)
    if p2 >= _DUBINS_ZERO:
        tmp = math.atan2(ca - cb, d - sa + sb)
        yield CarPath("RSR", (_mod2pi(alpha - tmp), math.sqrt(max(p2, 0.0)), _mod2pi(tmp - beta)))
    else:
        yield None
    # RSL
    p2 = d * d - 2.0 + 2.0 * cab - 2.0 * d * (sa + sb)
    if p2 >= _DUBINS_ZERO:
        p = math.sqrt(max(p2, 0.0))
        tmp = math.atan2(ca + cb, d - sa - sb) - math.atan2(2.0, p)
        yield CarPath("RSL", (_mod2pi(alpha - tmp), p, _mod2pi(beta - tmp)))
    else:
        yield None
    # LSR
    p2 = -2.0 + d * d + 2.0 * cab + 2.0 * d * (sa + sb)
    if p2 >= _DUBINS_ZERO:
        p = math.sqrt(max(p2, 0.0))
        tmp = math.atan2(-ca - cb, d + sa + sb) - math.atan2(-2.0, p)
        yield CarPath("LSR", (_mod2pi(tmp - alpha), p, _mod2pi(tmp - beta)))
    else:
        yield None
    # RLR
    tmp = 0.125 * (6.0 - d * d + 2.0 * cab + 2.0 * d * (sa - sb))
    if abs(tmp) < 1.0:
        p = TWO_PI - math.acos(tmp)
        t = _mod2pi(alpha - math.atan2(ca - cb, d - sa + sb) + 0.5 * p)
        yield CarPath("RLR", (t, p, _mod2pi(alpha - beta - t + p)))
    else:
        yield None
    # LRL
    tmp = 0.125 * (6.0 - d * d + 2.0 * cab + 2.0 * d * (sb - sa))
    if abs(tmp) < 1.0:
        p = TWO_PI - math.acos(tmp)
        t = _mod2pi(-alpha - math.atan2(ca - cb, d + sa - sb) + 0.5 * p)
        yield CarPath("LRL", (t, p, _mod2pi(beta - alpha - t + p)))
    else:
        yield None


# ---------------------------------------------------------------------- Reeds-Shepp

_RS_WORDS = (
    "LRL", "RLR", "LRLR", "RLRL", "LRSL", "RLSR", "LSRL", "RSLR", "LRSR", "RLSL", "RSRL", "LSLR", "LSR",
    "RSL", "LSL", "RSR", "LRSLR", "RLSRL",
)  # fmt: skip
"""Reeds and Shepp's base words; each formula below gives one, its reflection the next."""


def _mod_pi(x: float) -> float:
    """``x`` in ``[-pi, pi]``."""
    v = math.fmod(x, TWO_PI)
    if v < -math.pi:
        v += TWO_PI
    elif v > math.pi:
        v -= TWO_PI
    return v


def _polar(x: float, y: float) -> tuple[float, float]:
    return math.hypot(x, y), math.atan2(y, x)


def _tau_omega(u: float, v: float, xi: float, eta: float, phi: float) -> tuple[float, float]:
    delta = _mod_pi(u - v)
    A = math.sin(u) - math.sin(delta)
    B = math.cos(u) - math.cos(delta) - 1.0
    t1 = math.atan2(eta * A - xi * B, xi * A + eta * B)
    t2 = 2.0 * (math.cos(delta) - math.cos(v) - math.cos(u)) + 3.0
    tau = _mod_pi(t1 + math.pi) if t2 < 0 else _mod_pi(t1)
    return tau, _mod_pi(tau - u + v - phi)


def _lp_sp_lp(x, y, phi):  # 8.1
    u, t = _polar(x - math.sin(phi), y - 1.0 + math.cos(phi))
    if t >= -_ZERO:
        v = _mod_pi(phi - t)
        if v >= -_ZERO:
            return t, u, v
    return None


def _lp_sp_rp(x, y, phi):  # 8.2
    u1, t1 = _polar(x + math.sin(phi), y - 1.0 - math.cos(phi))
    u1 = u1 * u1
    if u1 >= 4.0:
        u = math.sqrt(u1 - 4.0)
        t = _mod_pi(t1 + math.atan2(2.0, u))
        v = _mod_pi(t - phi)
        if t >= -_ZERO and v >= -_ZERO:
            return t, u, v
    return None


def _lp_rm_l(x, y, phi):  # 8.3, 8.4
    u1, theta = _polar(x - math.sin(phi), y - 1.0 + math.cos(phi))
    if u1 <= 4.0:
        u = -2.0 * math.asin(0.25 * u1)
        t = _mod_pi(theta + 0.5 * u + math.pi)
        v = _mod_pi(phi - t + u)
        if t >= -_ZERO and u <= _ZERO:
            return t, u, v
    return None


def _lp_rup_lum_rm(x, y, phi):  # 8.7
    xi, eta = x + math.sin(phi), y - 1.0 - math.cos(phi)
    rho = 0.25 * (2.0 + math.hypot(xi, eta))
    if rho <= 1.0:
        u = math.acos(rho)
        t, v = _tau_omega(u, -u, xi, eta, phi)
        if t >= -_ZERO and v <= _ZERO:
            return t, u, v
    return None


def _lp_rum_lum_rp(x, y, phi):  # 8.8
    xi, eta = x + math.sin(phi), y - 1.0 - math.cos(phi)
    rho = (20.0 - xi * xi - eta * eta) / 16.0
    if 0.0 <= rho <= 1.0:
        u = -math.acos(rho)
        if u >= -_HALF_PI:
            t, v = _tau_omega(u, u, xi, eta, phi)
            if t >= -_ZERO and v >= -_ZERO:
                return t, u, v
    return None


def _lp_rm_sm_lm(x, y, phi):  # 8.9
    rho, theta = _polar(x - math.sin(phi), y - 1.0 + math.cos(phi))
    if rho >= 2.0:
        r = math.sqrt(rho * rho - 4.0)
        u = 2.0 - r
        t = _mod_pi(theta + math.atan2(r, -2.0))
        v = _mod_pi(phi - _HALF_PI - t)
        if t >= -_ZERO and u <= _ZERO and v <= _ZERO:
            return t, u, v
    return None


def _lp_rm_sm_rm(x, y, phi):  # 8.10
    xi, eta = x + math.sin(phi), y - 1.0 - math.cos(phi)
    rho, theta = _polar(-eta, xi)
    if rho >= 2.0:
        t, u = theta, 2.0 - rho
        v = _mod_pi(t + _HALF_PI - phi)
        if t >= -_ZERO and u <= _ZERO and v <= _ZERO:
            return t, u, v
    return None


def _lp_rm_s_lm_rp(x, y, phi):  # 8.11
    xi, eta = x + math.sin(phi), y - 1.0 - math.cos(phi)
    rho, _ = _polar(xi, eta)
    if rho >= 2.0:
        u = 4.0 - math.sqrt(rho * rho - 4.0)
        if u <= _ZERO:
            t = _mod_pi(math.atan2((4.0 - u) * xi - 2.0 * eta, -2.0 * xi + (u - 4.0) * eta))
            v = _mod_pi(t - phi)
            if t >= -_ZERO and v >= -_ZERO:
                return t, u, v
    return None


def _four_ways(formula, x, y, phi):
    """``formula`` at the pose, its time-flip, its reflection and both: ``(sign, reflected, (t,
    u, v))`` of each that exists (a time-flip drives every segment the other way).
    """
    for sign, reflected, args in ((1.0, False, (x, y, phi)), (-1.0, False, (-x, y, -phi)),
                                  (1.0, True, (x, -y, -phi)), (-1.0, True, (-x, -y, phi))):  # fmt: skip
        found = formula(*args)
        if found is not None:
            yield sign, reflected, found


def _csc(x, y, phi, xb, yb):
    for word, formula in ((14, _lp_sp_lp), (12, _lp_sp_rp)):
        for s, refl, (t, u, v) in _four_ways(formula, x, y, phi):
            yield word + refl, (s * t, s * u, s * v), abs(t) + abs(u) + abs(v)


def _ccc(x, y, phi, xb, yb):
    for s, refl, (t, u, v) in _four_ways(_lp_rm_l, x, y, phi):
        yield refl, (s * t, s * u, s * v), abs(t) + abs(u) + abs(v)
    for s, refl, (t, u, v) in _four_ways(_lp_rm_l, xb, yb, phi):  # backwards
        yield refl, (s * v, s * u, s * t), abs(t) + abs(u) + abs(v)


def _cccc(x, y, phi, xb, yb):
    for s, refl, (t, u, v) in _four_ways(_lp_rup_lum_rm, x, y, phi):
        yield 2 + refl, (s * t, s * u, -s * u, s * v), abs(t) + 2.0 * abs(u) + abs(v)
    for s, refl, (t, u, v) in _four_ways(_lp_rum_lum_rp, x, y, phi):
        yield 2 + refl, (s * t, s * u, s * u, s * v), abs(t) + 2.0 * abs(u) + abs(v)


def _ccsc(x, y, phi, xb, yb):
    for base, formula in ((4, _lp_rm_sm_lm), (8, _lp_rm_sm_rm)):
        for s, refl, (t, u, v) in _four_ways(formula, x, y, phi):
            yield base + refl, (s * t, -s * _HALF_PI, s * u, s * v), abs(t) + abs(u) + abs(v)
    for base, formula in ((6, _lp_rm_sm_lm), (10, _lp_rm_sm_rm)):  # backwards
        for s, refl, (t, u, v) in _four_ways(formula, xb, yb, phi):
            yield base + refl, (s * v, s * u, -s * _HALF_PI, s * t), abs(t) + abs(u) + abs(v)


def _ccscc(x, y, phi, xb, yb):
    for s, refl, (t, u, v) in _four_ways(_lp_rm_s_lm_rp, x, y, phi):
        yield 16 + refl, (s * t, -s * _HALF_PI, s * u, -s * _HALF_PI, s * v), abs(t) + abs(u) + abs(v)


_FAMILIES = ((0.0, _csc), (0.0, _ccc), (0.0, _cccc), (_HALF_PI, _ccsc), (math.pi, _ccscc))
"""Reeds and Shepp's five families of words, in OMPL's order, each with the length it leaves out
of the comparison (its fixed quarter turns). Each gives the words that reach ``(x, y, phi)`` from
the origin as ``(word index, lengths, compared length)``; comparing as OMPL does picks the same
word where two are equally short."""


def reeds_shepp_path(a: ArrayLike, b: ArrayLike, rho: float) -> CarPath:
    """The shortest forward-and-reverse curve from the pose ``a = (x, y, yaw)`` to ``b``."""
    x1, y1, th1 = (float(v) for v in np.asarray(a)[:3])
    x2, y2, th2 = (float(v) for v in np.asarray(b)[:3])
    dx, dy = x2 - x1, y2 - y1
    c, s = math.cos(th1), math.sin(th1)
    x, y, phi = (c * dx + s * dy) / rho, (-s * dx + c * dy) / rho, th2 - th1
    xb, yb = x * math.cos(phi) + y * math.sin(phi), x * math.sin(phi) - y * math.cos(phi)
    best, total = None, math.inf
    for left_out, family in _FAMILIES:
        least = total - left_out
        for word, lengths, compared in family(x, y, phi, xb, yb):
            if least > compared:
                best, least = (word, lengths), compared
                total = sum(abs(v) for v in lengths)
    assert best is not None  # some word reaches every pose
    return CarPath(_RS_WORDS[best[0]], best[1])


# ---------------------------------------------------------------------- the spaces


class CarSpace(StateSpace):
    """Poses ``(x, y, yaw)`` of a car in a box, the metric the length of the shortest curve.

    Parameters
    ----------
    lower, upper : (2,) float
        The box of ``x, y``; yaw wraps and has no bounds.
    turning_radius : float
        The car's smallest turning radius, ``rho`` (world units).

    Subclasses give the curves (:meth:`path`).
    """

    __slots__ = ("lower", "upper", "tangent_weights", "turning_radius", "_area")
    euclidean = False
    dimension = 3
    tangent_dimension = 3
    position_bound = slice(0, 2)
    straight_in_chart = False
    name = "car"
    turning_radius: float
    _area: float

    def __init__(self, lower: ArrayLike, upper: ArrayLike, turning_radius: float = 1.0) -> None:
        lo, hi = as_vector(lower, 2, "lower"), as_vector(upper, 2, "upper")
        if np.any(lo >= hi):
            raise ValueError(f"upper: expected upper > lower, got {lo.tolist()} .. {hi.tolist()}")
        if np.any(np.abs(np.concatenate([lo, hi])) > MAX_BOUND):
            raise ValueError(f"lower, upper: expected numbers within ±{MAX_BOUND:g}")
        rho = float(turning_radius)
        if not math.isfinite(rho) or rho <= 0:
            raise ValueError(f"turning_radius: expected a positive number, got {turning_radius!r}")
        object.__setattr__(self, "turning_radius", rho)
        object.__setattr__(self, "_area", float(np.prod(hi - lo)))
        self._freeze(lower=[*lo, -math.pi], upper=[*hi, math.pi], tangent_weights=[1.0, 1.0, rho])

    def __repr__(self) -> str:
        lo, hi = self.lower[:2].tolist(), self.upper[:2].tolist()
        return f"{type(self).__name__}({lo}, {hi}, turning_radius={self.turning_radius})"

    def describe(self) -> str:
        """``"Reeds-Shepp curves (turning radius 1) in [0, 0] .. [10, 10]"``."""
        lo, hi = self.lower[:2], self.upper[:2]
        return (
            f"{self.name} curves (turning radius {self.turning_radius:g}) in "
            f"[{lo[0]:g}, {lo[1]:g}] .. [{hi[0]:g}, {hi[1]:g}]"
        )

    ompl_name = ""
    """The name of OMPL's own space for this one."""

    def path(self, a: np.ndarray, b: np.ndarray) -> CarPath:
        """The shortest curve from ``a`` to ``b`` (in radii)."""
        raise NotImplementedError

    def ompl_space(self, ob: Any) -> tuple[Any, Any, Any]:
        """OMPL's ``DubinsStateSpace`` or ``ReedsSheppStateSpace`` of the same radius and box:
        the same distance (tested to 1e-9) and the same curves.
        """
        space = getattr(ob, self.ompl_name)(self.turning_radius)
        bounds = ob.RealVectorBounds(2)
        for i in range(2):
            bounds.setLow(i, float(self.lower[i]))
            bounds.setHigh(i, float(self.upper[i]))
        space.setBounds(bounds)

        def q_of(s: Any) -> np.ndarray:
            return np.array([s.getX(), s.getY(), s.getYaw()])

        def set_state(s: Any, q: np.ndarray) -> None:
            s.setX(float(q[0]))
            s.setY(float(q[1]))
            s.setYaw(float(q[2]))

        return space, q_of, set_state

    # ---------------------------------------------------------- metric
    def distance(self, a: np.ndarray, b: np.ndarray) -> float:
        """The length of the shortest curve from ``a`` to ``b``."""
        return self.turning_radius * self.path(a, b).length

    def distances(self, a: np.ndarray, b: np.ndarray) -> np.ndarray:
        """:meth:`distance` of each broadcast pair of rows."""
        a, b = np.broadcast_arrays(np.asarray(a, dtype=float), np.asarray(b, dtype=float))
        flat_a, flat_b = a.reshape(-1, 3), b.reshape(-1, 3)
        out = np.array([self.distance(p, q) for p, q in zip(flat_a, flat_b, strict=True)])
        return out.reshape(a.shape[:-1])

    def distance_bounds(self, a: np.ndarray, b: np.ndarray) -> np.ndarray:
        """``max(chord, rho |heading change|)``: no curve is shorter than its chord in ``x, y``,
        and its arcs turn the heading by at least the change between its ends, at ``1 / rho`` per
        unit of length.
        """
        a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
        chord = np.sqrt(np.sum((b[..., :2] - a[..., :2]) ** 2, axis=-1))
        return np.maximum(chord, self.turning_radius * np.abs(wrap_angle(b[..., 2] - a[..., 2])))

    @property
    def extent(self) -> float:
        """The box's diagonal plus a full turn's circle: about the longest shortest curve."""
        return float(np.linalg.norm(self.upper[:2] - self.lower[:2])) + TWO_PI * self.turning_radius

    @property
    def measure(self) -> float:
        """The box's area times a full turn weighted by the radius."""
        return self._area * TWO_PI * self.turning_radius

    # ---------------------------------------------------------- moving
    def interpolate(self, a: np.ndarray, b: np.ndarray, t) -> np.ndarray:
        """The pose a fraction ``t`` of the curve's length from ``a`` toward ``b``."""
        a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
        if a.ndim == 1 and b.ndim == 1:
            ts = np.asarray(t, dtype=float)
            if ts.ndim == 0:
                return self._along(a, b, self.path(a, b), float(ts))
            path = self.path(a, b)
            return np.array([self._along(a, b, path, float(s)) for s in ts])
        a, b = np.broadcast_arrays(a, b)
        ts = np.broadcast_to(np.asarray(t, dtype=float), a.shape[:-1])
        flat = zip(a.reshape(-1, 3), b.reshape(-1, 3), ts.reshape(-1), strict=True)
        return np.array([self._along(p, q, self.path(p, q), float(s)) for p, q, s in flat]).reshape(a.shape)

    def _along(self, a: np.ndarray, b: np.ndarray, path: CarPath, t: float) -> np.ndarray:
        if t <= 0.0:
            return a.copy()
        if t >= 1.0:
            return b.copy()
        rho = self.turning_radius
        x, y, yaw = walk(0.0, 0.0, float(a[2]), path, t * path.length)
        return np.array([a[0] + rho * x, a[1] + rho * y, wrap_angle(yaw)])

    def contains_segment(self, a: np.ndarray, b: np.ndarray) -> bool:
        """Does the curve from ``a`` to ``b`` (both inside the bounds) stay inside the ``x, y``
        box? Exactly, from each arc's extremes: a turn reaches its furthest ``x`` or ``y`` where
        its heading passes a multiple of a quarter turn, or at its ends.
        """
        path, rho = self.path(a, b), self.turning_radius
        x0, y0 = float(a[0]), float(a[1])
        (xl, yl), (xh, yh) = self.lower[:2].tolist(), self.upper[:2].tolist()
        slack = 1e-9 * max(1.0, abs(xl), abs(yl), abs(xh), abs(yh))  # rounding of the far end
        x = y = 0.0
        yaw = float(a[2])
        points: list[tuple[float, float]] = []
        for kind, v in zip(path.segments, path.lengths, strict=True):
            if kind == "S":
                x, y = x + v * math.cos(yaw), y + v * math.sin(yaw)
                points.append((x, y))
                continue
            side = 1.0 if kind == "L" else -1.0
            cx, cy = x - side * math.sin(yaw), y + side * math.cos(yaw)  # the turn's centre
            end = yaw + side * v
            k = math.ceil(min(yaw, end) / _HALF_PI)
            while k * _HALF_PI <= max(yaw, end):
                phi = k * _HALF_PI
                points.append((cx + side * math.sin(phi), cy - side * math.cos(phi)))
                k += 1
            x, y, yaw = cx + side * math.sin(end), cy - side * math.cos(end), end
            points.append((x, y))
        return all(
            xl - slack <= x0 + rho * px <= xh + slack and yl - slack <= y0 + rho * py <= yh + slack for px, py in points
        )

    def sample_uniform(self, rng: np.random.Generator, count: int | None = None) -> np.ndarray:
        """``x, y`` uniform in the box, yaw uniform."""
        shape = (3,) if count is None else (count, 3)
        return rng.uniform(self.lower, self.upper, size=shape)

    def enforce_bounds(self, q: np.ndarray) -> np.ndarray:
        """``x, y`` clipped into the box, yaw wrapped."""
        q = np.array(q, dtype=float)
        q[..., :2] = np.clip(q[..., :2], self.lower[:2], self.upper[:2])
        q[..., 2] = wrap_angle(q[..., 2])
        return q

    # ---------------------------------------------------------- the chart (SE(2)'s)
    def log(self, a: np.ndarray, b: np.ndarray) -> np.ndarray:
        """``(dx, dy, dyaw)``, the yaw the short way round (the pose's chart, not a curve's)."""
        d = np.asarray(b, dtype=float) - np.asarray(a, dtype=float)
        d[..., 2] = wrap_angle(d[..., 2])
        return d

    def exp(self, a: np.ndarray, v: np.ndarray) -> np.ndarray:
        """``a`` moved by ``v`` in the chart, yaw wrapped."""
        q = np.asarray(a, dtype=float) + np.asarray(v, dtype=float)
        q[..., 2] = wrap_angle(q[..., 2])
        return q

    # ---------------------------------------------------------- nearest neighbours
    def embed(self, qs: np.ndarray) -> np.ndarray:
        """``(x, y, rho cos yaw, rho sin yaw) / sqrt 2``: no curve is shorter than its chord in
        ``x, y`` nor than ``rho`` times its heading change, so the embedded distance, at most
        ``sqrt 2`` times the larger of the two, never exceeds the curve's length.
        """
        qs = np.asarray(qs, dtype=float)
        rho = self.turning_radius
        yaw = qs[..., 2]
        out = np.stack([qs[..., 0], qs[..., 1], rho * np.cos(yaw), rho * np.sin(yaw)], axis=-1)
        return out / math.sqrt(2.0)


class DubinsSpace(CarSpace):
    """A car that drives forward only (OMPL's ``DubinsStateSpace``, not symmetric)."""

    __slots__ = ()
    symmetric = False
    name = "Dubins"
    ompl_name = "DubinsStateSpace"

    def path(self, a: np.ndarray, b: np.ndarray) -> CarPath:
        """The shortest forward curve."""
        return dubins_path(a, b, self.turning_radius)


class ReedsSheppSpace(CarSpace):
    """A car that drives forward and in reverse (OMPL's ``ReedsSheppStateSpace``)."""

    __slots__ = ()
    name = "Reeds-Shepp"
    ompl_name = "ReedsSheppStateSpace"

    def path(self, a: np.ndarray, b: np.ndarray) -> CarPath:
        """The shortest curve, reverse allowed."""
        return reeds_shepp_path(a, b, self.turning_radius)
