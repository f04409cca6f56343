"""Your own problem in any dimension, with your own collision checks and no collision library.

A 7-dimensional box ``[-pi, pi]^7`` (think of an arm's joint angles) with a slab of forbidden
configurations across the middle that has one window. The state check and the exact segment
check are plain Python functions; the planners see only them. With an exact ``check_motion`` the
paths are certified; without one, segments would be checked at states ``resolution`` apart.

Run: ``python examples/02_own_problem_nd.py [--iterations 4000]``.
"""

import argparse

import numpy as np

from oirrt3d import Problem, plan, verify_path

N = 7
SLAB = (np.r_[-0.3, [-np.inf] * (N - 1)], np.r_[0.3, [np.inf] * (N - 1)])  # -0.3 <= q0 <= 0.3 ...
WINDOW = (np.r_[-np.inf, 1.0, [-np.inf] * (N - 2)], np.r_[np.inf, 2.0, [np.inf] * (N - 2)])  # ... but for 1 < q1 < 2


def blocked(q: np.ndarray) -> bool:
    in_slab = np.all((q >= SLAB[0]) & (q <= SLAB[1]))
    in_window = np.all((q > WINDOW[0]) & (q < WINDOW[1]))
    return bool(in_slab and not in_window)


def is_valid(q: np.ndarray) -> bool:
    return not blocked(q)


def check_motion(a: np.ndarray, b: np.ndarray) -> bool:
    """Exact for this slab: the part of the segment with -0.3 <= q0 <= 0.3 must lie in the window."""
    d = b - a
    if d[0] == 0.0:
        t0, t1 = (0.0, 1.0) if abs(a[0]) <= 0.3 else (1.0, 0.0)
    else:
        t0, t1 = sorted(((-0.3 - a[0]) / d[0], (0.3 - a[0]) / d[0]))
    t0, t1 = max(t0, 0.0), min(t1, 1.0)
    if t0 > t1:
        return True  # never in the slab
    q1_lo, q1_hi = sorted((a[1] + t0 * d[1], a[1] + t1 * d[1]))
    return q1_lo > 1.0 and q1_hi < 2.0


parser = argparse.ArgumentParser(description=__doc__)
parser.add_argument("--iterations", type=int, default=4000)
args = parser.parse_args()

problem = Problem.from_functions(
    lower=-np.pi * np.ones(N),
    upper=np.pi * np.ones(N),
    start=np.r_[-2.0, [0.0] * (N - 1)],
    goal=np.r_[2.0, [0.0] * (N - 1)],
    is_valid=is_valid,
    check_motion=check_motion,
)
for planner in ("ib-rrt", "i-rrt-star", None):
    result = plan(problem, planner, max_iterations=args.iterations, seed=0)
    print(f"{result.planner:34s} solved {result.solved}  cost {result.cost:.4f}  ", end="")
    print(f"re-checked {result.solved and verify_path(problem, result.path)}")
