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
Without a checker that offers ``clearance_gradient``, the row is the direction from the colliding
to the free configuration.
"""

from __future__ import annotations

import math

import numpy as np
from scipy.linalg import solveh_banded
from scipy.optimize import lsq_linear

from oirrt3d.optimisers.base import Deadline, OptimiseResult, PathListener, run
from oirrt3d.problem import Problem


def gradient(
    problem: Problem,
    path,
    deadline: float = math.inf,
    alpha_init: float = 0.25,
    eps: float = 1e-5,
    max_iterations: int = 200,
    bisections: int = 10,
    constraints: str = "inequality",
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
        Steps of the search for the first colliding fraction of a segment.
    constraints : {"inequality", "equality"}
        ``"inequality"`` (default): a constrained point may move away from the obstacle but not
        toward it, ``g . (q(tau) - q_free) >= 0``. ``"equality"``: HPP's original, it may move
        neither way along the normal.
    listener : callable, optional
        Gets ``(path, cost)`` for shorter paths along the way (:class:`~oirrt3d.optimisers.base.Deadline`).
    """
    if not 0 < alpha_init < 1:
        raise ValueError(f"alpha_init: expected a number in (0, 1), got {alpha_init!r}")
    if constraints not in ("inequality", "equality"):
        raise ValueError(f"constraints: expected 'inequality' or 'equality', got {constraints!r}")
    inequality = constraints == "inequality"
    space, checker = problem.space, problem.checker
    w2 = space.weights**2
    margin = 1e-3 * space.extent

    def body(P: np.ndarray, clock: Deadline) -> tuple[np.ndarray, int]:
        wp, m = len(P) - 2, P.shape[1]
        if wp == 0:
            return P, 0
        N = wp * m
        lengths = space.distance(P[:-1], P[1:])
        lmax = float(lengths.max())
        lam = np.where(lengths > 1e-6 * lmax, 1.0 / np.maximum(lengths, 1e-300), 1e6 / lmax)
        K = np.diag(lam[:-1] + lam[1:]) - np.diag(lam[1:-1], 1) - np.diag(lam[1:-1], -1)
        K_banded = np.vstack([np.r_[0.0, -lam[1:-1]], lam[:-1] + lam[1:]])  # upper form for solveh_banded
        H = np.kron(K, np.diag(w2))

        def full(X: np.ndarray) -> np.ndarray:
            return np.vstack([P[:1], X, P[-1:]])

        def grad(X: np.ndarray) -> np.ndarray:
            D = np.diff(full(X), axis=0)
            return (w2 * (lam[:-1, None] * D[:-1] - lam[1:, None] * D[1:])).ravel()

        rows: list[np.ndarray] = []
        rhs: list[float] = []

        def newton(X: np.ndarray) -> np.ndarray:
            g = grad(X)
            # H = K (x) W^2, so H^-1 g = K^-1 G W^-2 with G the gradient as (wp, m): banded.
            p_free = -solveh_banded(K_banded, g.reshape(wp, m) / w2).ravel()
            if not rows:
                return p_free
            J = np.array(rows)
            b = np.array(rhs) - J @ X.ravel()  # zero but for rounding drift
            if inequality:
                return inequality_step(J, b, p_free)
            U, S, Vt = np.linalg.svd(J)
            p0 = Vt[: len(S)].T @ ((U.T @ b) / S)
            V = Vt[len(S) :].T
            if V.shape[1] == 0:
                return p0
            z = np.linalg.solve(V.T @ H @ V, -V.T @ (g + H @ p0))
            return p0 + V @ z

        H_inv = None

        def inequality_step(J: np.ndarray, b: np.ndarray, p_free: np.ndarray) -> np.ndarray:
            """min 1/2 p'Hp + g'p subject to J p >= b, through its dual: a non-negative least
            squares problem in one multiplier per constraint (J has full row rank, so the
            dual's matrix J H^-1 J' is positive definite)."""
            nonlocal H_inv
            if np.all(J @ p_free >= b - 1e-12):
                return p_free
            if H_inv is None:
                K_inv = solveh_banded(K_banded, np.eye(wp))
                H_inv = np.kron(K_inv, np.diag(1.0 / w2))
            HJ = H_inv @ J.T
            M = J @ HJ
            L = np.linalg.cholesky(M + 1e-14 * np.trace(M) * np.eye(len(M)))
            r = b - J @ p_free
            # 1/2 mu'M mu - r'mu = 1/2 |L' mu - L^-1 r|^2 + const
            mu = lsq_linear(L.T, np.linalg.solve(L, r), bounds=(0.0, np.inf), method="bvls").x
            return p_free + HJ @ mu

        def independent(row: np.ndarray) -> bool:
            norm = np.linalg.norm(row)
            if norm == 0 or len(rows) >= N - 1:
                return False
            if not rows:
                return True
            J = np.array(rows)
            coef, *_ = np.linalg.lstsq(J.T, row, rcond=None)
            return np.linalg.norm(row - J.T @ coef) > 1e-6 * norm

        def first_collision(a: np.ndarray, b: np.ndarray) -> tuple[float, float]:
            """Fractions (free, colliding) bracketing the first contact along a -> b."""
            lo, hi = 0.0, 1.0
            for _ in range(bisections):
                mid = 0.5 * (lo + hi)
                if checker.check_motion(a, a + mid * (b - a)):
                    lo = mid
                else:
                    hi = mid
            return lo, hi

        def constraint(Q0: np.ndarray, Q1: np.ndarray, k: int) -> tuple[np.ndarray, float]:
            tau, tau_coll = first_collision(Q1[k], Q1[k + 1])
            q_free = Q0[k] + tau * (Q0[k + 1] - Q0[k])
            q_coll = Q1[k] + tau_coll * (Q1[k + 1] - Q1[k])
            found = checker.clearance_gradient(q_free) if checker.specs.clearance_gradient else None
            if found is not None:
                clearance, g = found
            else:
                clearance, g = 0.0, q_free - q_coll
                g = g / np.linalg.norm(g) if np.linalg.norm(g) > 0 else g
            row = np.zeros(N)
            if 1 <= k <= wp:
                row[(k - 1) * m : k * m] = (1.0 - tau) * g
            if 1 <= k + 1 <= wp:
                row[k * m : (k + 1) * m] = tau * g
            # Inequalities may use the clearance: the point may approach the obstacle until the
            # linearised clearance is down to the margin.
            slack = max(clearance - margin, 0.0) if inequality else 0.0
            return row, slack

        X0 = P[1:-1].copy()
        best, best_cost = X0.copy(), space.path_length(P)
        tiny = eps * best_cost
        alpha, min_reached, no_collision = alpha_init, False, True
        iterations = 0
        while not (no_collision and min_reached) and iterations < max_iterations and not clock.passed():
            iterations += 1
            s = alpha * newton(X0)
            size = float(np.linalg.norm(s))
            min_reached = size < tiny or alpha == 1.0
            if size == 0.0:
                break
            X1 = X0 + s.reshape(wp, m)
            Q0, Q1 = full(X0), full(X1)
            colliding = []
            for k in range(wp + 1):
                if clock.passed():
                    break
                if not checker.check_motion(Q1[k], Q1[k + 1]):
                    colliding.append(k)
            if clock.hit:
                break
            if colliding:
                no_collision = False
                if alpha != 1.0:
                    added = 0
                    for k in colliding:
                        row, slack = constraint(Q0, Q1, k)
                        if independent(row):
                            rows.append(row)
                            rhs.append(float(row @ X0.ravel()) - slack)
                            added += 1
                    if added:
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
                cost = space.path_length(Q1)
                if cost < best_cost:
                    best, best_cost = X1.copy(), cost
                    clock.offer(lambda b=best: full(b))
        return full(best), iterations

    return run(problem, path, body, deadline, listener)
