"""Plan a Panda to a gripper pose: inverse kinematics gives a goal set, the planner takes the best.

Loads the shipped ``panda_shelf`` scene, asks for the hand's tool frame (``panda_hand_tcp``) at
a pose in the shelf's lower bay, pointing forward, and plans to it. The pose becomes a goal set:
the distinct collision-free inverse kinematics solutions, nearest the start first. The planner
keeps the shortest path to any of them and says which it reached and how far the hand is from
the pose. A pose out of reach is refused in one line that says so.

Run: ``python examples/07_pose_goal.py [--seconds 2 | --iterations N]``.
"""

import argparse

import numpy as np

import oirrt3d
from oirrt3d.goals import PoseGoal

parser = argparse.ArgumentParser(description=__doc__)
parser.add_argument("--seconds", type=float, default=2.0, help="time limit of the run")
parser.add_argument("--iterations", type=int, default=None, help="iteration cap instead (a repeatable run)")
args = parser.parse_args()
limits = {"max_iterations": args.iterations} if args.iterations else {"time_limit": args.seconds}

scene = oirrt3d.load_scene("panda_shelf")
# The tool frame's z axis forward (+x of the world), 0.66 m out, 0.2 m up: into the lower bay.
goal = PoseGoal.from_rpy("panda_hand_tcp", [0.66, 0.05, 0.2], [0.0, np.pi / 2, 0.3])
posed = scene.with_pose_goal(goal, seed=1)
print(f"goal       {goal.describe()}")
print(f"goal set   {len(posed.goals)} inverse kinematics solutions, each collision-free")

result = oirrt3d.plan(posed, seed=1, **limits)
print(f"{result.planner}: solved {result.solved}, cost {result.cost:.4f}")
if result.solved:
    metres, radians = posed.pose_error(result.path[-1])
    print(f"reached    goal {result.goal_index + 1} of {len(posed.goals)}")
    print(f"pose error {1000 * metres:.2f} mm, {radians:.4f} rad")
    print(f"re-checked {oirrt3d.verify_path(posed.problem, result.path)}")

try:
    scene.with_pose_goal(PoseGoal("panda_hand_tcp", [2.5, 0.0, 0.5]))
except ValueError as exc:
    print(f"refused    {exc}")
