"""Gradient-based path optimisation (Campana, Lamiraux & Laumond 2016; the paper's Section 3.2).

The interior waypoints ``x = (q_1 .. q_wp)`` minimise the lambda-weighted squared length
``C(x) = 1/2 sum_k lambda_k ||q_{k+1} - q_k||_W^2`` with ``lambda_k = 1 / l_k`` from the input's
segment lengths (so the optimum keeps their ratios). C is quadratic: its Hessian ``H = K (x) W^2``
is constant and block tridiagonal (K the weighted path Laplacian), and the Newton step
``p = -H^-1 grad C`` reaches the unconstrained optimum, the straight line, in one step.

The loop (HPP's, with caps): take steps ``alpha p`` with ``alpha = alpha_init`` until a step makes
a segment collide. Then, for each colliding segment k, find the first colliding fraction tau along
it, take the same fraction of the last valid path's segment, ``q_free``, and linearise there: the
clearance gradient ``g = n^T J_p(q_free)`` (closest points and normal in the world frame, through
the robot's pose Jacobian, rotations included) gives a constraint row on the two waypoints of the
segment, weights ``1 - tau`` and ``tau``. Then try ``alpha = 1``: the full step to the minimum under
all constraints; if that collides, back to ``alpha_init``. When no new row is independent of the
old ones, halve alpha instead (down to ``alpha_init / 4``). Stop when a full or negligible step is
collision-free, or at the iteration cap, the deadline, or the smallest alpha.

The constrained step is a **quadratic program with equality constraints**, ``min 1/2 p^T H p +
g^T p`` subject to ``J p = b``, solved exactly by the null-space method: an SVD of J gives the
particular solution ``p0 = J^+ b`` and a basis V of its null space, then ``p = p0 + V z`` with
``(V^T H V) z = -V^T (g + H p0)`` (the same solution as the KKT system). Equalities, as in Campana
et al. and HPP: the constrained point may move neither toward nor away from the obstacle along the
normal. A new row that is linearly dependent on the rows already there is dropped (a rank test on
its residual), so J always has full row rank.
**Rotations.** The variables are chart coordinates (:meth:`~oirrt3d.space.StateSpace.develop`):
the path laid out segment by segment in the tangent space, as HPP's optimiser works on Lie
groups, with each waypoint's state its own moved along its displacement
(:meth:`~oirrt3d.space.StateSpace.envelop`); for R^n the chart is the identity. ``W`` is then the
metric's weight per chart coordinate, the clearance gradient is taken in the chart (world-frame
rotation vectors), and every step's cost and collisions are those of the real states.
Without a checker that offers ``clearance_gradient``, the row is the direction from the colliding
to the free configuration. The first colliding fraction is the checker's
:meth:`~oirrt3d.validity.Checker.last_valid` query, to ``2^-bisections`` of the segment.

The steps, as :class:`GradientDescent`'s methods: :meth:`~GradientDescent.cost_gradient` and
:meth:`~GradientDescent.newton_step` (the unconstrained step), :meth:`~GradientDescent.qp_step`
(the constrained one), :meth:`~GradientDescent.constraint_row` (a collision linearised), and
:meth:`~GradientDescent.run` (the step-size schedule: the line search).
"""

from __future__ import annotations

import math
from functools import partial

import numpy as np
from scipy.linalg import solveh_banded
from scipy.optimize import lsq_linear

from oirrt3d.optimisers.base import Deadline, OptimiseResult, PathListener, discretise, run
from oirrt3d.problem import Problem


class GradientDescent:
    """One optimisation of one path; see the module docstring.

    Parameters
    ----------
    problem : Problem
    path : (m, n) float
        The input path, ``m >= 3`` (its interior waypoints are the variables).
    alpha_init, eps, max_iterations, bisections, inequality
        As :func:`gradient`'s options (``inequality`` for ``constraints="inequality"``).
    """

    def __init__(
        self,
        problem: Problem,
        path: np.ndarray,
        alpha_init: float,
        eps: float,
        max_iterations: int,
        bisections: int,
        inequality: bool,
    ) -> None:
        self.space, self.checker = problem.space, problem.checker
        self.states = path
        self.P = self.space.develop(path)  # chart coordinates, (wp + 2, m)
        self.alpha_init, self.eps, self.max_iterations = alpha_init, eps, max_iterations
        self.bisections, self.inequality = bisections, inequality
        self.w2 = self.space.tangent_weights**2
        self.margin = 1e-3 * self.space.extent
        self.wp, self.m = len(path) - 2, self.P.shape[1]
        self.N = self.wp * self.m
        lengths = self.space.distances(path[:-1], path[1:])
        lmax = float(lengths.max())
        lam = np.where(lengths > 1e-6 * lmax, 1.0 / np.maximum(lengths, 1e-300), 1e6 / lmax)
        self.lam = lam
        K = np.diag(lam[:-1] + lam[1:]) - np.diag(lam[1:-1], 1) - np.diag(lam[1:-1], -1)
        self.K_banded = np.vstack([np.r_[0.0, -lam[1:-1]], lam[:-1] + lam[1:]])  # upper form for solveh_banded
        self.H = np.kron(K, np.diag(self.w2))
        self._H_inv: np.ndarray | None = None
        self.rows: list[np.ndarray] = []
        self.rhs: list[float] = []

    def full(self, X: np.ndarray) -> np.ndarray:
        """The path in chart coordinates with interior waypoints ``X (wp, m)``: ``(wp + 2, m)``."""
        return np.vstack([self.P[:1], X, self.P[-1:]])

    def path(self, X: np.ndarray) -> np.ndarray:
        """The states of the path with interior chart coordinates ``X``: ``(wp + 2, n)``."""
        return self.space.envelop(self.states, self.P, self.full(X))

    # ------------------------------------------------------------------ the unconstrained step
    def cost_gradient(self, X: np.ndarray) -> np.ndarray:
        """Gradient of ``C`` at waypoints ``X``, flattened: ``(N,)``."""
        D = np.diff(self.full(X), axis=0)
        lam = self.lam
        return (self.w2 * (lam[:-1, None] * D[:-1] - lam[1:, None] * D[1:])).ravel()

    def newton_step(self, g: np.ndarray) -> np.ndarray:
        """``-H^-1 g``: since ``H = K (x) W^2``, ``H^-1 g = K^-1 G W^-2`` with ``G = g`` as
        ``(wp, m)``, a banded solve.
        """
        return -self.solve_K(g.reshape(self.wp, self.m) / self.w2).ravel()

    def solve_K(self, B: np.ndarray) -> np.ndarray:
        """``K^-1 B`` for ``B (wp, k)``: a banded solve."""
        if self.wp == 1:  # LAPACK's banded solver refuses a system of one row
            return B / self.K_banded[1, 0]
        return solveh_banded(self.K_banded, B)

    # ------------------------------------------------------------------ the constrained step
    def qp_step(self, X: np.ndarray) -> np.ndarray:
        """The step from ``X`` to the minimum of ``C`` under the constraints so far: the QP
        ``min 1/2 p'Hp + g'p`` subject to ``J p = b`` (equalities) or ``J p >= b``.
        """
        g = self.cost_gradient(X)
        p_free = self.newton_step(g)
        if not self.rows:
            return p_free
        J = np.array(self.rows)
        b = np.array(self.rhs) - J @ X.ravel()  # zero but for rounding drift
        if self.inequality:
            return self._inequality_step(J, b, p_free)
        return self._equality_step(J, b, g)

    def _equality_step(self, J: np.ndarray, b: np.ndarray, g: np.ndarray) -> np.ndarray:
        """Null-space method: ``p = J^+ b + V z`` with V a basis of J's null space (SVD) and
        ``(V'HV) z = -V'(g + H J^+ b)``.
        """
        U, S, Vt = np.linalg.svd(J)
        p0 = Vt[: len(S)].T @ ((U.T @ b) / S)
        V = Vt[len(S) :].T
        if V.shape[1] == 0:
            return p0
        z = np.linalg.solve(V.T @ self.H @ V, -V.T @ (g + self.H @ p0))
        return p0 + V @ z

    def _inequality_step(self, J: np.ndarray, b: np.ndarray, p_free: np.ndarray) -> np.ndarray:
        """Through the QP's dual: a non-negative least-squares problem in one multiplier per
        constraint (J has full row rank, so the dual's matrix ``J H^-1 J'`` is positive definite).
        """
        if np.all(J @ p_free >= b - 1e-12):
            return p_free
        if self._H_inv is None:
            K_inv = self.solve_K(np.eye(self.wp))
            self._H_inv = np.kron(K_inv, np.diag(1.0 / self.w2))
        HJ = self._H_inv @ J.T
        M = J @ HJ
        L = np.linalg.cholesky(M + 1e-14 * np.trace(M) * np.eye(len(M)))
        r = b - J @ p_free
        # 1/2 mu'M mu - r'mu = 1/2 |L' mu - L^-1 r|^2 + const
        mu = lsq_linear(L.T, np.linalg.solve(L, r), bounds=(0.0, np.inf), method="bvls").x
        return p_free + HJ @ mu

    # ------------------------------------------------------------------ constraint rows
    def independent(self, row: np.ndarray) -> bool:
        """Is ``row`` non-zero and independent of the rows so far (a residual test), with room for
        it (at most N - 1 rows)?
        """
        norm = np.linalg.norm(row)
        if norm == 0 or len(self.rows) >= self.N - 1:
            return False
        if not self.rows:
            return True
        J = np.array(self.rows)
        coef, *_ = np.linalg.lstsq(J.T, row, rcond=None)
        return np.linalg.norm(row - J.T @ coef) > 1e-6 * norm

    def constraint_row(self, Q0: np.ndarray, Q1: np.ndarray, k: int) -> tuple[np.ndarray, float]:
        """The linearised collision of segment ``k`` of the colliding path ``Q1``, from the last
        valid path ``Q0``: ``(row (N,), slack)``, the row acting on the segment's two waypoints.
        """
        space, checker, m = self.space, self.checker, self.m
        span = space.distance(Q1[k], Q1[k + 1])
        tau = checker.last_valid(Q1[k], Q1[k + 1], tolerance=span / 2.0**self.bisections).fraction
        tau_coll = min(1.0, tau + 2.0**-self.bisections)
        q_free = space.interpolate(Q0[k], Q0[k + 1], tau)
        q_coll = space.interpolate(Q1[k], Q1[k + 1], tau_coll)
        found = checker.clearance_gradient(q_free) if checker.specs.clearance_gradient else None
        if found is not None:
            clearance, g = found
        else:
            clearance, g = 0.0, space.log(q_coll, q_free)
            g = g / np.linalg.norm(g) if np.linalg.norm(g) > 0 else g
        row = np.zeros(self.N)
        if 1 <= k <= self.wp:
            row[(k - 1) * m : k * m] = (1.0 - tau) * g
        if 1 <= k + 1 <= self.wp:
            row[k * m : (k + 1) * m] = tau * g
        # Inequalities may use the clearance: the point may approach the obstacle until the
        # linearised clearance is down to the margin.
        slack = max(clearance - self.margin, 0.0) if self.inequality else 0.0
        return row, slack

    def add_constraints(
        self, Q0: np.ndarray, Q1: np.ndarray, colliding: list[int], X0: np.ndarray, clock: Deadline
    ) -> int:
        """Add the independent rows of the colliding segments (until ``clock`` passes); returns
        how many.
        """
        added = 0
        for k in colliding:
            if clock.passed():
                break
            row, slack = self.constraint_row(Q0, Q1, k)
            if self.independent(row):
                self.rows.append(row)
                self.rhs.append(float(row @ X0.ravel()) - slack)
                added += 1
        return added

    # ------------------------------------------------------------------ the line search
    def colliding_segments(self, Q: np.ndarray, clock: Deadline) -> list[int]:
        """The segments of ``Q`` that collide (stops early when the deadline passes)."""
        out = []
        for k in range(self.wp + 1):
            if clock.passed():
                break
            if not self.checker.check_motion(Q[k], Q[k + 1]):
                out.append(k)
        return out

    def run(self, clock: Deadline) -> tuple[np.ndarray, int]:
        """Steps ``alpha p`` with ``alpha = alpha_init`` until one collides; then constraints and
        ``alpha = 1``; back to ``alpha_init`` when the full step collides; halving when no new row
        is independent. Returns the best valid path and the number of steps.
        """
        X0 = self.P[1:-1].copy()
        best, best_cost = X0.copy(), self.space.path_length(self.states)
        tiny = self.eps * best_cost
        alpha_init = self.alpha_init
        alpha, min_reached, no_collision = alpha_init, False, True
        iterations = 0
        while not (no_collision and min_reached) and iterations < self.max_iterations and not clock.passed():
            iterations += 1
            s = alpha * self.qp_step(X0)
            size = float(np.linalg.norm(s))
            min_reached = size < tiny or alpha == 1.0
            if size == 0.0:
                break
            X1 = X0 + s.reshape(self.wp, self.m)
            Q0, Q1 = self.path(X0), self.path(X1)
            colliding = self.colliding_segments(Q1, clock)
            if clock.hit:
                break
            if colliding:
                no_collision = False
                if alpha != 1.0:
                    if self.add_constraints(Q0, Q1, colliding, X0, clock):
                        alpha = 1.0
                    else:
                        # Every new row depends on the old ones: smaller steps find contacts
                        # elsewhere (as HPP's spline version does), up to a point.
                        alpha /= 2.0
                        if alpha < alpha_init / 4.0:
                            break
                else:
                    alpha = alpha_init
            else:
                X0, no_collision = X1, True
                cost = self.space.path_length(Q1)
                if cost < best_cost:
                    best, best_cost = X1.copy(), cost
                    clock.offer(partial(self.path, best))  # built only if a listener takes it
        return self.path(best), iterations


def check_waypoints(waypoints: int | None) -> None:
    """Refuse a ``waypoints`` option that is not None or a whole number of at least 3."""
    if waypoints is not None and (isinstance(waypoints, bool) or not isinstance(waypoints, int) or waypoints < 3):
        raise ValueError(f"waypoints: expected a whole number of at least 3, got {waypoints!r}")


def gradient(
    problem: Problem,
    path,
    deadline: float = math.inf,
    alpha_init: float = 0.25,
    eps: float = 1e-5,
    max_iterations: int = 200,
    bisections: int = 10,
    constraints: str = "inequality",
    waypoints: int | None = None,
    listener: PathListener | None = None,
) -> OptimiseResult:
    """Gradient-based optimisation under linearised collision constraints; see the module docstring.

    Parameters
    ----------
    problem : Problem
    path : (m, n) float
    deadline : float
        A ``time.perf_counter()`` value; the best valid iterate so far is returned when it passes.
    alpha_init : float
        The small step fraction (HPP's final default, 0.25).
    eps : float
        A step shorter than ``eps`` times the path's length counts as converged.
    max_iterations : int
        Cap on steps.
    bisections : int
        The first colliding fraction of a segment is found to ``2^-bisections`` of it.
    constraints : {"inequality", "equality"}
        ``"inequality"`` (default): a constrained point may move away from the obstacle but not
        toward it, ``g . (q(tau) - q_free) >= 0``. ``"equality"``: HPP's original, it may move
        neither way along the normal.
    waypoints : int, optional
        Resample the input first so that it has at least this many waypoints, evenly spaced
        along each segment (its own waypoints kept). By default the input's waypoints are the
        variables, as in Campana et al.; a sparse path then keeps its corners' number, and
        with more waypoints the path can bend around obstacles where a detour had no corner.
    listener : callable, optional
        Gets ``(path, cost)`` for shorter paths along the way (:class:`~oirrt3d.optimisers.base.Deadline`).
    """
    if not 0 < alpha_init < 1:
        raise ValueError(f"alpha_init: expected a number in (0, 1), got {alpha_init!r}")
    if constraints not in ("inequality", "equality"):
        raise ValueError(f"constraints: expected 'inequality' or 'equality', got {constraints!r}")
    check_waypoints(waypoints)

    def body(P: np.ndarray, clock: Deadline) -> tuple[np.ndarray, int]:
        if waypoints is not None and len(P) < waypoints:
            length = problem.space.path_length(P)
            if length > 0:
                P = discretise(problem, P, length / (waypoints - 1))
        if len(P) < 3:  # no interior waypoint to move
            return P, 0
        descent = GradientDescent(
            problem, P, alpha_init, eps, max_iterations, bisections, inequality=constraints == "inequality"
        )
        return descent.run(clock)

    return run(problem, path, body, deadline, listener)
