"""Time a planned arm path for a robot to follow, and write it for ROS and for a spreadsheet.

Plans the UR5 in its cell, then times the path under the scene's limits (the URDF's joint
velocities, the scene file's accelerations) twice: stopping at every waypoint, and with corner
blends that the certified motion checks re-check. Writes the blended trajectory as CSV and, with
the ``ros`` extra, as an MCAP file holding a ``trajectory_msgs/msg/JointTrajectory``.

Run: ``python examples/06_trajectory.py [--iterations 600] [--out ur5]``.
"""

import argparse

import numpy as np

import oirrt3d
from oirrt3d.trajectory_files import write_trajectory

parser = argparse.ArgumentParser(description=__doc__)
parser.add_argument("--iterations", type=int, default=600, help="planner iterations (a repeatable run)")
parser.add_argument("--out", default="ur5", help="file name stem of the CSV and MCAP files")
args = parser.parse_args()

scene = oirrt3d.load_scene("ur5_cell")
result = oirrt3d.plan(scene, max_iterations=args.iterations, seed=0)
print(f"{result.planner}: solved {result.solved}, {len(result.path)} waypoints")

limits = scene.limits()
print(f"velocity limits {limits.velocity.tolist()} rad/s (from the URDF)")
stopping = result.trajectory(scene, blend=0.0)
blended = result.trajectory(scene, blend=0.5)
print(f"stopping at every waypoint: {stopping.duration:.3f} s")
print(f"with blends: {blended.duration:.3f} s ({blended.shortened} blends shortened, {blended.stops} stops)")

_, v, a = blended.at(np.linspace(0.0, blended.duration, 1000))
print(f"peak |velocity| / limit {np.max(np.abs(v) / limits.velocity):.4f}")
print(f"every sample valid: {all(scene.is_valid(q) for q in blended.positions)}")

layout = scene.layout(blended.positions)
write_trajectory(f"{args.out}.csv", blended, layout)
print(f"wrote {args.out}.csv")
try:
    write_trajectory(f"{args.out}.mcap", blended, layout)
    print(f"wrote {args.out}.mcap")
except ValueError as exc:  # without the ros extra
    print(exc)
