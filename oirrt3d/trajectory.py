"""Trajectories: a certified path made dense, and timed under velocity and acceleration limits.

A planner's path is a list of states joined by the space's geodesics (straight lines, the short
yaw arc, slerp). :func:`resample` puts states along it at a given spacing; every one lies on the
path. :func:`time_parameterise` times it under per-coordinate limits on the chart's velocity and
acceleration (joint velocities for an arm; linear velocity and the rotation vector's rate for a
rigid body), time-optimally along a fixed geometric path:

* ``blend=0``: the robot stops at every waypoint and moves along each segment with the fastest
  trapezoidal (or triangular) speed profile the limits allow. Exact: it follows the certified path
  and meets the limits everywhere.
* ``blend > 0`` (the default 0.5): each corner is rounded by a quadratic blend in the chart
  coordinates, which is then checked with the checker's certified motion checks, chord by chord
  (every chord within ``deviation`` of the curve), and so is every segment between two returned
  samples on a blend (what a controller joins them by); a blend that fails is halved, and after
  six halvings the robot stops at that corner instead. The timing along the smoothed path is TOPP-RA
  (the ``toppra`` package, its reachability analysis over a grid), with the robot at rest at both
  ends and at every stop. Limits hold at the grid points and, between them, up to the grid's
  discretisation (tested within 2 %).

Velocities and accelerations are in chart coordinates (the space's tangent: ``log``/``exp``).
For SO(3) this is the world-frame rotation vector's rate: on a straight segment the angular
velocity itself; on a blend the rate of the rotation vector about the corner's orientation,
whose norm bounds the angular velocity's.

Threads: everything here is pure computation on its arguments, except that the checker passed to
:func:`time_parameterise` is used, so the usual rule holds (one checker per thread).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from oirrt3d.space import CompoundSpace, SO2Space, SO3Space, StateSpace
from oirrt3d.validity import Checker

_BLEND_HALVINGS = 6
_REVERSAL = math.cos(math.radians(170.0))  # sharper corners than this are stops, never blends
_BLEND_INTERVALS = 12  # TOPP-RA grid intervals on each blend
_GRID = 400  # about this many grid intervals over a whole section


def resample(space: StateSpace, path: np.ndarray, resolution: float) -> np.ndarray:
    """States along ``path`` no more than ``resolution`` apart in the space's metric.

    Every waypoint is kept and each segment is cut into equal parts along the space's geodesic
    (OMPL's ``PathGeometric::interpolate``), so every state lies on the path.

    Parameters
    ----------
    space : StateSpace
    path : (m, n) float
    resolution : float
        Positive: the longest gap between consecutive states.

    Returns
    -------
    (k, n) float, k >= m
    """
    path = space.check_many(path, "path")
    resolution = _positive_number(resolution, "resolution")
    if len(path) < 2:
        return path.copy()
    out = [path[:1]]
    for a, b in zip(path[:-1], path[1:], strict=True):
        parts = max(1, math.ceil(space.distance(a, b) / resolution))
        out.append(space.interpolate(a, b, np.arange(1, parts + 1) / parts))
    result = np.vstack(out)
    result[-1] = path[-1]
    return result


def _positive_number(value: Any, name: str) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not (math.isfinite(value) and value > 0):
        raise ValueError(f"{name}: expected a positive finite number, got {value!r}")
    return float(value)


def tangent_groups(space: StateSpace) -> list[tuple[str, np.ndarray]]:
    """The tangent's parts as ``("linear" | "angular", indices)``: a rigid body's position and
    its rotation (a real vector space is all linear).
    """
    parts = space.components if isinstance(space, CompoundSpace) else (space,)
    out, start = [], 0
    for p in parts:
        d = p.tangent_dimension
        out.append(("angular" if isinstance(p, (SO2Space, SO3Space)) else "linear", np.arange(start, start + d)))
        start += d
    return out


@dataclass(frozen=True)
class Limits:
    """Velocity and acceleration limits on each tangent coordinate (symmetric: ``|v_i| <= velocity[i]``).

    Build with :meth:`per_coordinate` (an arm's joints, any R^n) or :meth:`rigid` (speed limits
    of a rigid body, linear and angular).

    Attributes
    ----------
    velocity, acceleration : (d,) float
        Positive and finite, in the chart's units per second (per second squared).
    """

    velocity: np.ndarray
    acceleration: np.ndarray

    @classmethod
    def per_coordinate(
        cls,
        space: StateSpace,
        velocity: float | Sequence[float] | np.ndarray,
        acceleration: float | Sequence[float] | np.ndarray,
        names: tuple[str, str] = ("velocity", "acceleration"),
    ) -> Limits:
        """Limits from one number for every coordinate or ``d`` numbers (``names`` label errors)."""
        d = space.tangent_dimension
        return cls(limit_vector(velocity, d, names[0]), limit_vector(acceleration, d, names[1]))

    @classmethod
    def rigid(
        cls,
        space: StateSpace,
        linear_velocity: float,
        linear_acceleration: float,
        angular_velocity: float | None = None,
        angular_acceleration: float | None = None,
    ) -> Limits:
        """Limits on a rigid body's speed (the norm of the linear velocity, of the angular one)
        and on the norms of its accelerations.

        Each group of ``k`` coordinates gets ``limit / sqrt(k)`` on each of them, so the norm can
        never exceed the limit (conservative by up to ``sqrt(k)`` along a diagonal).
        """
        velocity = norm_limits(space, linear_velocity, angular_velocity, "velocity")
        acceleration = norm_limits(space, linear_acceleration, angular_acceleration, "acceleration")
        for kind, index in tangent_groups(space):
            if not (np.all(np.isfinite(velocity[index])) and np.all(np.isfinite(acceleration[index]))):
                raise ValueError(f"{kind}_velocity, {kind}_acceleration: needed for {space.describe()}")
        return cls(velocity, acceleration)

    def __post_init__(self) -> None:
        for key in ("velocity", "acceleration"):
            arr = np.array(getattr(self, key), dtype=float)
            if arr.ndim != 1 or not np.all(np.isfinite(arr)) or np.any(arr <= 0):
                raise ValueError(f"{key}: expected positive finite numbers, got {getattr(self, key)!r}")
            arr.setflags(write=False)
            object.__setattr__(self, key, arr)
        if len(self.velocity) != len(self.acceleration):
            raise ValueError(f"acceleration: expected {len(self.velocity)} numbers, as many as velocity")


def norm_limits(space: StateSpace, linear: float | None, angular: float | None, quantity: str) -> np.ndarray:
    """Per-coordinate limits ``(d,)`` that keep the norm of each group (a rigid body's linear and
    angular parts, :func:`tangent_groups`) within ``linear`` or ``angular``: ``limit / sqrt(k)`` on
    each of a group's ``k`` coordinates, inf for a group whose limit is None.
    """
    out = np.full(space.tangent_dimension, math.inf)
    given = {"linear": linear, "angular": angular}
    for kind, index in tangent_groups(space):
        if given[kind] is not None:
            out[index] = _positive_number(given[kind], f"{kind}_{quantity}") / math.sqrt(len(index))
    return out


def limit_vector(value: Any, d: int, name: str) -> np.ndarray:
    """One positive number for every coordinate, or ``d`` of them, as ``(d,)`` (errors name ``name``)."""
    if isinstance(value, (int, float)) and not isinstance(value, bool):
        value = [value] * d
    try:
        arr = np.array(value, dtype=float)
    except (TypeError, ValueError):
        raise ValueError(f"{name}: expected one number or {d} numbers, got {value!r}") from None
    if arr.ndim != 1 or len(arr) != d:
        raise ValueError(f"{name}: expected one number or {d} numbers (one per coordinate), got {len(arr.ravel())}")
    if not np.all(np.isfinite(arr)) or np.any(arr <= 0):
        raise ValueError(f"{name}: expected positive finite numbers, got {arr.tolist()}")
    return arr


# --------------------------------------------------------------------------- the geometric path
@dataclass(frozen=True)
class _Piece:
    """A line or a quadratic blend in chart coordinates, over path positions ``[s0, s1]``.

    Its chart coordinates are ``c(s)``; its states ``exp(anchor, c(s) - anchor_c)``.
    """

    s0: float
    s1: float
    p0: np.ndarray  # the line's start, or the blend's first control point
    p1: np.ndarray  # the line's unit direction, or the blend's corner
    p2: np.ndarray | None  # None for a line, else the blend's last control point
    anchor: int  # the waypoint whose chart the piece is in


class _Section:
    """Lines and blends from one stop to the next: a C1 path in chart coordinates, in the form
    TOPP-RA takes (``__call__(s, order)``, ``dof``, ``path_interval``).
    """

    def __init__(self, pieces: list[_Piece], d: int) -> None:
        self.pieces = pieces
        self.starts = np.array([p.s0 for p in pieces])
        self.length = pieces[-1].s1
        self._dof = d

    @property
    def dof(self) -> int:
        return self._dof

    @property
    def path_interval(self) -> np.ndarray:
        return np.array([0.0, self.length])

    @property
    def waypoints(self) -> None:
        return None

    def piece_index(self, s: np.ndarray) -> np.ndarray:
        return np.clip(np.searchsorted(self.starts, s, side="right") - 1, 0, len(self.pieces) - 1)

    def __call__(self, s: float | np.ndarray, order: int = 0) -> np.ndarray:
        ss = np.atleast_1d(np.asarray(s, dtype=float))
        out = np.empty((len(ss), self._dof))
        idx = self.piece_index(ss)
        for k in np.unique(idx):
            rows = idx == k
            out[rows] = _evaluate(self.pieces[k], ss[rows], order)
        return out[0] if np.ndim(s) == 0 else out

    eval = __call__


def _evaluate(piece: _Piece, s: np.ndarray, order: int) -> np.ndarray:
    if piece.p2 is None:  # a line at unit speed
        if order == 0:
            return piece.p0 + (s - piece.s0)[:, None] * piece.p1
        return np.broadcast_to(piece.p1 if order == 1 else np.zeros_like(piece.p1), (len(s), len(piece.p1)))
    length = piece.s1 - piece.s0
    tau = ((s - piece.s0) / length)[:, None]
    a, b, c = piece.p0, piece.p1, piece.p2
    if order == 0:
        return (1 - tau) ** 2 * a + 2 * (1 - tau) * tau * b + tau**2 * c
    if order == 1:
        return (2 * (1 - tau) * (b - a) + 2 * tau * (c - b)) / length
    return np.broadcast_to(2 * (a - 2 * b + c) / length**2, (len(s), len(a)))


# --------------------------------------------------------------------------- timing
@dataclass(frozen=True)
class _Timed:
    """A section and its speed profile: path speeds ``speeds`` at grid positions ``grid``,
    constant path acceleration between them, reached at ``times`` (from the section's start).
    """

    section: _Section
    grid: np.ndarray
    speeds: np.ndarray
    times: np.ndarray

    @classmethod
    def from_speeds(cls, section: _Section, grid: np.ndarray, speeds: np.ndarray) -> _Timed:
        ds = np.diff(grid)
        dt = 2.0 * ds / np.maximum(speeds[:-1] + speeds[1:], 1e-300)
        return cls(section, grid, speeds, np.concatenate([[0.0], np.cumsum(dt)]))

    @property
    def duration(self) -> float:
        return float(self.times[-1])

    def at(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Path position, speed and acceleration at section times ``t``."""
        t = np.clip(t, 0.0, self.duration)
        i = np.clip(np.searchsorted(self.times, t, side="right") - 1, 0, len(self.grid) - 2)
        ds = self.grid[i + 1] - self.grid[i]
        u = (self.speeds[i + 1] ** 2 - self.speeds[i] ** 2) / (2.0 * np.maximum(ds, 1e-300))
        tau = t - self.times[i]
        sd = np.maximum(self.speeds[i] + u * tau, 0.0)
        s = np.minimum(self.grid[i] + self.speeds[i] * tau + 0.5 * u * tau**2, self.grid[i + 1])
        return s, sd, u

    def time_of(self, s: np.ndarray) -> np.ndarray:
        """The section times at which path positions ``s`` are reached."""
        i = np.clip(np.searchsorted(self.grid, s, side="right") - 1, 0, len(self.grid) - 2)
        ds = np.clip(s - self.grid[i], 0.0, None)
        step = self.grid[i + 1] - self.grid[i]
        u = (self.speeds[i + 1] ** 2 - self.speeds[i] ** 2) / (2.0 * np.maximum(step, 1e-300))
        root = np.sqrt(np.maximum(self.speeds[i] ** 2 + 2.0 * u * ds, 0.0))
        return self.times[i] + 2.0 * ds / np.maximum(self.speeds[i] + root, 1e-300)


def _trapezoid(section: _Section, limits: Limits) -> _Timed:
    """The fastest rest-to-rest profile along one line."""
    u = np.abs(section.pieces[0].p1)
    moving = u > 1e-12
    vmax = float(np.min(limits.velocity[moving] / u[moving]))
    amax = float(np.min(limits.acceleration[moving] / u[moving]))
    length = section.length
    ramp = vmax**2 / amax
    if length > ramp:
        grid = np.array([0.0, ramp / 2, length - ramp / 2, length])
        speeds = np.array([0.0, vmax, vmax, 0.0])
    else:
        grid = np.array([0.0, length / 2, length])
        speeds = np.array([0.0, math.sqrt(amax * length), 0.0])
    return _Timed.from_speeds(section, grid, speeds)


def _toppra(section: _Section, limits: Limits) -> _Timed:
    """TOPP-RA along a section with blends, at rest at both ends."""
    import toppra
    import toppra.algorithm
    import toppra.constraint

    grid = []
    for p in section.pieces:
        if p.p2 is None:
            grid.append(np.linspace(p.s0, p.s1, max(2, math.ceil(_GRID * (p.s1 - p.s0) / section.length)) + 1)[:-1])
        else:
            # TOPP-RA reads the path at a piece boundary from the piece that starts there, so the
            # blend's own curvature is checked just short of its end
            points = np.linspace(p.s0, p.s1, _BLEND_INTERVALS + 1)
            grid.append(np.append(points[:-1], p.s1 - 1e-4 * (p.s1 - p.s0)))
    gridpoints = np.concatenate([*grid, [section.length]])
    constraints = [
        toppra.constraint.JointVelocityConstraint(np.array(limits.velocity)),
        toppra.constraint.JointAccelerationConstraint(
            np.array(limits.acceleration), discretization_scheme=toppra.constraint.DiscretizationType.Interpolation
        ),
    ]
    algorithm = toppra.algorithm.TOPPRA(constraints, section, gridpoints=gridpoints, solver_wrapper="seidel")
    _sdd, sd, _v = algorithm.compute_parameterization(0.0, 0.0)
    if sd is None or not np.all(np.isfinite(sd)):
        raise RuntimeError("TOPP-RA found no parameterisation of a blended section (please report this)")
    return _Timed.from_speeds(section, gridpoints, np.maximum(sd, 0.0))


# --------------------------------------------------------------------------- the trajectory
@dataclass(frozen=True, eq=False)
class Trajectory:
    """A timed trajectory along a certified path, sampled and exact in between.

    Attributes
    ----------
    times : (k,) float
        Seconds from the start, rising, the first 0.
    positions : (k, n) float
        States: on the planned segments, or on blends where each pair of consecutive samples
        passed the certified motion check. (:meth:`at` and :meth:`sample` evaluate the exact curve
        anywhere; their samples are not re-checked.)
    velocities, accelerations : (k, d) float
        Chart rates (see the module docstring).
    limits : Limits
    blend : float
        The blend asked for (0: stop at every waypoint).
    stops : int
        Interior waypoints where the robot stops (every one with ``blend=0``; with blends, the
        corners too sharp to blend and those whose blend kept failing the checks).
    shortened : int
        Blends halved at least once because a chord failed the motion check.
    chords_checked : int
        Motion checks spent on the blends.
    """

    times: np.ndarray
    positions: np.ndarray
    velocities: np.ndarray
    accelerations: np.ndarray
    limits: Limits
    blend: float
    stops: int
    shortened: int
    chords_checked: int
    _space: StateSpace = field(repr=False)
    _path: np.ndarray = field(repr=False)
    _developed: np.ndarray = field(repr=False)
    _sections: tuple[_Timed, ...] = field(repr=False)
    _offsets: np.ndarray = field(repr=False)

    @property
    def duration(self) -> float:
        """Seconds from the start to the goal."""
        return float(self._offsets[-1])

    def at(self, times: float | Sequence[float] | np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """States ``(k, n)``, velocities and accelerations ``(k, d)`` at ``times`` (clamped to the
        trajectory's span), evaluated exactly rather than from the samples.
        """
        t = np.atleast_1d(np.asarray(times, dtype=float))
        q = np.empty((len(t), self._space.dimension))
        v = np.zeros((len(t), self._space.tangent_dimension))
        a = np.zeros_like(v)
        which = np.clip(np.searchsorted(self._offsets, t, side="right") - 1, 0, len(self._sections) - 1)
        for k in np.unique(which):
            rows = np.flatnonzero(which == k)
            timed = self._sections[k]
            s, sd, sdd = timed.at(t[rows] - self._offsets[k])
            q[rows], v[rows], a[rows] = self._states(timed.section, s, sd, sdd)
        return q, v, a

    def sample(self, time_step: float) -> Trajectory:
        """The same trajectory sampled every ``time_step`` seconds (and at its end)."""
        step = _positive_number(time_step, "time_step")
        count = max(1, math.ceil(self.duration / step))
        times = np.minimum(np.arange(count + 1) * step, self.duration)
        q, v, a = self.at(times)
        q[-1] = self._path[-1]
        return dataclasses.replace(self, times=times, positions=q, velocities=v, accelerations=a)

    def blend_corners(self, times: np.ndarray) -> np.ndarray:
        """The waypoint whose blend each of ``times (k,)`` falls on, ``(k,) int`` (-1 on a segment
        of the path as planned).
        """
        out = np.full(len(times), -1)
        which = np.clip(np.searchsorted(self._offsets, times, side="right") - 1, 0, len(self._sections) - 1)
        for k in np.unique(which):
            rows = np.flatnonzero(which == k)
            timed = self._sections[k]
            s = timed.at(times[rows] - self._offsets[k])[0]
            for row, index in zip(rows, timed.section.piece_index(s), strict=True):
                piece = timed.section.pieces[index]
                if piece.p2 is not None:
                    out[row] = piece.anchor
        return out

    def _states(self, section: _Section, s: np.ndarray, sd: np.ndarray, sdd: np.ndarray):
        c, dc, ddc = section(s, 0), section(s, 1), section(s, 2)
        idx = section.piece_index(s)
        q = np.empty((len(s), self._space.dimension))
        for row, k in enumerate(idx):
            anchor = section.pieces[k].anchor
            step = c[row] - self._developed[anchor]
            q[row] = self._path[anchor] if not step.any() else self._space.exp(self._path[anchor], step)
        return q, dc * sd[:, None], ddc * sd[:, None] ** 2 + dc * sdd[:, None]


def time_parameterise(
    space: StateSpace,
    checker: Checker,
    path: np.ndarray,
    limits: Limits,
    *,
    blend: float = 0.5,
    resolution: float | None = None,
    deviation: float = 1e-3,
) -> Trajectory:
    """Time ``path`` under ``limits``, fastest along the path (see the module docstring).

    Parameters
    ----------
    space : StateSpace
    checker : Checker
        Re-checks the path's segments and every blend's chords (certified motion checks).
    path : (m, n) float
        A path whose every segment passes ``checker.check_motion`` (else ``ValueError``).
    limits : Limits
    blend : float
        In [0, 1]: each corner's blend reaches this fraction of the way to the middle of the
        shorter of its two segments; 0 stops at every waypoint.
    resolution : float or None
        Sample spacing along the path in the space's metric (default: 1 % of the path's length);
        every timing breakpoint is sampled too.
    deviation : float
        Largest distance, in chart units, between a blend and the chords that were checked.

    Returns
    -------
    Trajectory
    """
    if not space.straight_in_chart:
        raise ValueError(f"path: timing follows straight lines in the chart, and {space.describe()} moves along curves")
    path = space.check_many(path, "path")
    if not len(path):
        raise ValueError("path: expected at least one state")
    if isinstance(blend, bool) or not isinstance(blend, (int, float)) or not 0.0 <= blend <= 1.0:
        raise ValueError(f"blend: expected a number in [0, 1], got {blend!r}")
    if len(limits.velocity) != space.tangent_dimension:
        raise ValueError(f"limits: expected {space.tangent_dimension} per coordinate, got {len(limits.velocity)}")
    deviation = _positive_number(deviation, "deviation")
    keep = [0] + [k for k in range(1, len(path)) if space.distance(path[k - 1], path[k]) > 0.0]
    path = path[keep] if len(keep) > 1 else path[:1]
    for k in range(len(path) - 1):
        if not checker.check_motion(path[k], path[k + 1]):
            raise ValueError(f"path: segment {k} (waypoints {k} to {k + 1}) is not collision-free")
    developed = space.develop(path)
    total = space.path_length(path)
    if resolution is None:
        resolution = total / 100.0 if total > 0 else 1.0
    resolution = _positive_number(resolution, "resolution")
    if len(path) == 1:
        zero = np.zeros((1, space.tangent_dimension))
        return Trajectory(np.zeros(1), path.copy(), zero, zero.copy(), limits, float(blend), 0, 0, 0,
                          space, path, developed, (), np.zeros(1))  # fmt: skip

    radii, shortened, checked = _blends(space, checker, path, developed, float(blend), deviation)
    # The samples are what a controller gets and joins by the space's geodesics, so the segments
    # between samples on blends pass the certified check too; a blend with a failing one is halved
    # (and after the last halving dropped, so that the final pass has no failing segment).
    initial = radii.copy()
    for attempt in range(_BLEND_HALVINGS + 2):
        traj = _timed(space, path, developed, radii, limits, float(blend))
        times = _sample_times(space, path, traj, resolution)
        q, v, a = traj.at(times)
        q[0], q[-1] = path[0], path[-1]
        failing, count = _failing_blends(checker, traj.blend_corners(times), q)
        checked += count
        if not failing:
            break
        for k in failing:
            shortened += int(radii[k] == initial[k])
            radii[k] = 0.0 if attempt >= _BLEND_HALVINGS - 1 else 0.5 * radii[k]
    return dataclasses.replace(
        traj, times=times, positions=q, velocities=v, accelerations=a, shortened=shortened, chords_checked=checked
    )


def _failing_blends(checker: Checker, corners: np.ndarray, q: np.ndarray) -> tuple[set[int], int]:
    """The corners whose blend has two consecutive samples ``q`` joined by a segment that fails
    the motion check, and how many segments were checked.
    """
    failing: set[int] = set()
    checked = 0
    for i in range(len(q) - 1):
        corner = int(max(corners[i], corners[i + 1]))
        if corner >= 0 and corner not in failing:
            checked += 1
            if not checker.check_motion(q[i], q[i + 1]):
                failing.add(corner)
    return failing, checked


def _timed(space, path, developed, radii, limits, blend) -> Trajectory:
    """The trajectory through sections cut at the stops, not yet sampled."""
    sections: list[_Timed] = []
    for section in _sections(developed, radii):
        single_line = len(section.pieces) == 1
        sections.append(_trapezoid(section, limits) if single_line else _toppra(section, limits))
    offsets = np.concatenate([[0.0], np.cumsum([s.duration for s in sections])])
    stops = int(np.count_nonzero(radii[1:-1] == 0.0))
    return Trajectory(np.zeros(0), np.zeros((0, space.dimension)), np.zeros(0), np.zeros(0), limits, blend,
                      stops, 0, 0, space, path, developed, tuple(sections), offsets)  # fmt: skip


def _corner_radii(developed: np.ndarray, blend: float) -> np.ndarray:
    """Each interior waypoint's blend radius in chart units (0: a stop)."""
    steps = np.diff(developed, axis=0)
    lengths = np.linalg.norm(steps, axis=1)
    radii = np.zeros(len(developed))
    if blend == 0.0:
        return radii
    for k in range(1, len(developed) - 1):
        u1, u2 = steps[k - 1] / lengths[k - 1], steps[k] / lengths[k]
        if float(u1 @ u2) > _REVERSAL:
            radii[k] = blend * 0.5 * min(lengths[k - 1], lengths[k])
    return radii


def _blend_states(space: StateSpace, path, developed, k: int, r: float, deviation: float) -> np.ndarray:
    """States along corner ``k``'s blend of radius ``r``, close enough that each chord is within
    ``deviation`` of the curve.
    """
    u1 = developed[k] - developed[k - 1]
    u2 = developed[k + 1] - developed[k]
    u1, u2 = u1 / np.linalg.norm(u1), u2 / np.linalg.norm(u2)
    bend = r * float(np.linalg.norm(u2 - u1))
    chords = max(4, math.ceil(math.sqrt(bend / (4.0 * deviation))))
    tau = np.linspace(0.0, 1.0, chords + 1)[:, None]
    a, b, c = developed[k] - r * u1, developed[k], developed[k] + r * u2
    curve = (1 - tau) ** 2 * a + 2 * (1 - tau) * tau * b + tau**2 * c
    return np.array([space.exp(path[k], point - developed[k]) for point in curve])


def _blends(space, checker, path, developed, blend, deviation) -> tuple[np.ndarray, int, int]:
    """Blend radii whose curves passed the certified checks chord by chord, how many blends were
    shortened and how many chords were checked.
    """
    radii = _corner_radii(developed, blend)
    shortened = checked = 0
    for k in np.flatnonzero(radii):
        for halving in range(_BLEND_HALVINGS + 1):
            states = _blend_states(space, path, developed, int(k), float(radii[k]), deviation)
            ok, count = _chain_passes(checker, states)
            checked += count
            if ok:
                break
            if halving == 0:
                shortened += 1
            radii[k] = 0.0 if halving == _BLEND_HALVINGS else radii[k] * 0.5
    return radii, shortened, checked


def _chain_passes(checker: Checker, states: np.ndarray) -> tuple[bool, int]:
    """Do the segments between consecutive ``states`` all pass the motion check? Also how many
    were checked (it stops at the first failure).
    """
    for i in range(len(states) - 1):
        if not checker.check_motion(states[i], states[i + 1]):
            return False, i + 1
    return True, len(states) - 1


def _sections(developed: np.ndarray, radii: np.ndarray) -> list[_Section]:
    """The path cut at its stops into sections of lines and blends, each with its own path
    positions from 0.
    """
    d = developed.shape[1]
    out: list[_Section] = []
    pieces: list[_Piece] = []
    s = 0.0
    m = len(developed)
    for k in range(m - 1):
        a, b = developed[k], developed[k + 1]
        length = float(np.linalg.norm(b - a))
        u = (b - a) / length
        start = a + radii[k] * u
        run = length - radii[k] - radii[k + 1]
        if run > 0.0:
            pieces.append(_Piece(s, s + run, start, u, None, k))
            s += run
        if k + 1 < m - 1 and radii[k + 1] > 0.0:
            r = radii[k + 1]
            nxt = developed[k + 2] - b
            u2 = nxt / np.linalg.norm(nxt)
            pieces.append(_Piece(s, s + 2 * r, b - r * u, b, b + r * u2, k + 1))
            s += 2 * r
        else:  # a stop (or the goal): the section ends here
            out.append(_Section(pieces, d))
            pieces, s = [], 0.0
    return out


def _sample_times(space: StateSpace, path: np.ndarray, traj: Trajectory, resolution: float) -> np.ndarray:
    """Times of samples no more than ``resolution`` apart along the path, and of every grid point."""
    times = [np.zeros(1)]
    for offset, timed in zip(traj._offsets[:-1], traj._sections, strict=True):
        section = timed.section
        ss = [timed.grid]
        for p in section.pieces:
            ends = traj._states(section, np.array([p.s0, p.s1]), np.zeros(2), np.zeros(2))[0]
            weight = float(np.max(space.tangent_weights))
            length = space.distance(ends[0], ends[1]) if p.p2 is None else (p.s1 - p.s0) * weight
            parts = max(1, math.ceil(length / resolution))
            ss.append(np.linspace(p.s0, p.s1, parts + 1))
        s = np.unique(np.concatenate(ss))
        times.append(offset + timed.time_of(s))
    t = np.unique(np.concatenate(times))
    return t[np.concatenate([[True], np.diff(t) > 1e-12])]
