"""Plan a rigid body in SE(3), with your own space and checker or an OMPL.app problem.

First a problem of your own in SE(3) = R^3 x SO(3): a unit cube must pass through a square hole
in a wall, and turned 45 degrees about its long diagonal it does not fit, so the path has to
straighten it first. States are ``(x, y, z, qx, qy, qz, qw)``; the space's distance is the
position's length plus ``w_rot`` times the rotation angle, and every segment is checked along
the space's own geodesic (straight in position, slerp in rotation). Then OMPL.app's ``Easy``
problem, whose solution is written as an OMPL.app ``.path`` file.

Run: ``python examples/05_rigid_body_se3.py [--seconds 2 | --iterations N] [--out easy.path]``.
"""

import argparse

import numpy as np
from scipy.spatial.transform import Rotation

import oirrt3d
from oirrt3d.omplapp import load_path, write_path
from oirrt3d.space import se3_space
from oirrt3d.validity import FunctionChecker

parser = argparse.ArgumentParser(description=__doc__)
parser.add_argument("--seconds", type=float, default=2.0, help="time limit of each run")
parser.add_argument("--iterations", type=int, default=None, help="iteration cap instead (a repeatable run)")
parser.add_argument("--out", default="easy.path", help="where to write Easy's path")
args = parser.parse_args()

# A cube of side 1 (corners at +-0.5) must cross the wall x in [-0.1, 0.1] through the hole
# |y|, |z| < 0.7: it fits only when turned little, since a turned cube is wider.
corners = np.array([[x, y, z] for x in (-0.5, 0.5) for y in (-0.5, 0.5) for z in (-0.5, 0.5)])
edges = np.linspace(0.0, 1.0, 9)
samples = np.array([a + t * (b - a) for a in corners for b in corners for t in edges])  # edges and diagonals


def is_valid(q: np.ndarray) -> bool:
    body = Rotation.from_quat(q[3:]).apply(samples) + q[:3]
    in_wall = np.abs(body[:, 0]) < 0.1
    return not np.any(in_wall & ((np.abs(body[:, 1]) > 0.7) | (np.abs(body[:, 2]) > 0.7)))


space = se3_space([-2, -0.8, -0.8], [2, 0.8, 0.8], weights=[1, 1, 1, 0.5])  # a radian costs 0.5
turned = Rotation.from_rotvec(np.pi / 4 * np.ones(3) / np.sqrt(3)).as_quat()
start = np.r_[-1.5, 0.0, 0.0, turned]
goal = np.r_[1.5, 0.0, 0.0, turned]
problem = oirrt3d.Problem(space, start, goal, FunctionChecker(space, is_valid, resolution=0.01))
print(f"cube: straight through the hole is {'free' if problem.checker.check_motion(start, goal) else 'blocked'}")
budget = {"max_iterations": args.iterations} if args.iterations else {"time_limit": args.seconds}
result = oirrt3d.plan(problem, seed=1, **budget)
straight = space.distance(start, goal)
print(f"cube: {result.planner} solved {result.solved}, cost {result.cost:.3f} (straight line {straight:.3f})")
if result.solved:
    segments = list(zip(result.path[:-1], result.path[1:], strict=True))
    turning = sum(space.components[1].distance(a[3:], b[3:]) for a, b in segments)
    rechecked = oirrt3d.verify_path(problem, result.path, resolution=0.01)
    print(f"cube: turned {np.degrees(turning / 0.5):.0f} degrees in all, re-checked {rechecked}")

easy = oirrt3d.load_scene("Easy")
print(easy.summary())
result = oirrt3d.plan(easy, seed=1, **budget)
print(f"Easy: {result.planner} solved {result.solved}, cost {result.cost:.2f}")
if result.solved:
    write_path(args.out, result.path)
    back = load_path(args.out)
    print(
        f"Easy: wrote {len(back)} states to {args.out}, every segment valid: "
        f"{all(easy.check_motion(a, b) for a, b in zip(back[:-1], back[1:], strict=True))}"
    )
