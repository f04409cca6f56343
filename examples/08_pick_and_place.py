"""Pick and place with a Panda: plan to an object, hold it, carry it to a pose, put it down.

Loads the shipped ``panda_shelf`` scene and adds a 4 cm cube on a pedestal in the shelf's lower
bay (``scene.world.add``). The first plan reaches the cube with the hand's tool frame (a pose
goal). ``scene.attach`` then makes the cube part of the robot, on the tool link, allowed to touch
the fingers: from here on every certified check takes it along, against the shelf and against
the arm's own links. The second plan carries it out of the bay to a pose above the table, and
``scene.detach`` puts it back into the world where the hand lets go.

Run: ``python examples/08_pick_and_place.py [--seconds 2 | --iterations N]``.
"""

import argparse

import numpy as np

import oirrt3d
from oirrt3d.goals import PoseGoal

parser = argparse.ArgumentParser(description=__doc__)
parser.add_argument("--seconds", type=float, default=2.0, help="time limit of each plan")
parser.add_argument("--iterations", type=int, default=None, help="iteration cap instead (a repeatable run)")
args = parser.parse_args()
limits = {"max_iterations": args.iterations} if args.iterations else {"time_limit": args.seconds}
FINGERS = ["panda_leftfinger", "panda_rightfinger"]

scene = oirrt3d.load_scene("panda_shelf")
scene.world.add("pedestal", ("box", (0.04, 0.04, 0.16)), [0.66, 0.05, 0.10])  # on the bay's board
scene.world.add("cube", ("box", (0.04, 0.04, 0.04)), [0.66, 0.05, 0.201])  # a millimetre above it
print(f"world      {', '.join(scene.world.names())}")

# 1. To the cube: the tool frame, pointing into the bay, a centimetre short of its face (the model's
# fingers are fixed, closer than the cube is wide: they touch it once it is held, as they may).
grasp_pose = PoseGoal.from_rpy("panda_hand_tcp", [0.63, 0.05, 0.201], [0.0, np.pi / 2, 0.0])
to_cube = oirrt3d.plan(scene.with_pose_goal(grasp_pose, seed=1), seed=1, **limits)
print(f"grasp      solved {to_cube.solved}, cost {to_cube.cost:.4f}")
grasp = to_cube.path[-1]

# 2. Hold it: the cube moves with the tool link and may touch the fingers.
scene.attach("cube", touch_links=FINGERS, at=grasp)
print(f"holding    {', '.join(a.name for a in scene.attached)} on {scene.attached[0].link}")

# 3. Carry it out of the bay to a pose above the table.
place_pose = PoseGoal.from_rpy("panda_hand_tcp", [0.45, -0.4, 0.35], [np.pi, 0.0, 0.0])
carrying = scene.with_start(grasp).with_pose_goal(place_pose, seed=1)
to_place = oirrt3d.plan(carrying, seed=1, **limits)
print(f"place      solved {to_place.solved}, cost {to_place.cost:.4f}")
print(f"re-checked {oirrt3d.verify_path(carrying.problem, to_place.path)} (with the cube in the hand)")

# 4. Let go: the cube goes back into the world where the hand holds it.
scene.detach("cube", at=to_place.path[-1])
where = scene.world.pose("cube")[:3, 3]
print(f"put down   cube at ({where[0]:.3f}, {where[1]:.3f}, {where[2]:.3f})")
print(f"the robot holds nothing: {scene.attached == ()}")
