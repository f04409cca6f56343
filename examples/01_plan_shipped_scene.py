"""Plan on a shipped scene with the default planner, then with one of the paper's fifteen.

Loads the ``forest`` scene (a sphere robot among 25 mesh pillars), plans with the default planner
(WP OIB-RRT with RRT-Connect's first path and the planner's own cost as the informed bound), then
with GB OI-RRT* (I-RRT* with the gradient-based optimiser), and prints each result. Every path
returned has passed the certified segment check; ``verify_path`` re-checks it independently.

Run: ``python examples/01_plan_shipped_scene.py [--seconds 5]``.
"""

import argparse

import oirrt3d

parser = argparse.ArgumentParser(description=__doc__)
parser.add_argument("--seconds", type=float, default=5.0, help="time limit of each run")
args = parser.parse_args()

scene = oirrt3d.load_scene("forest")
print(scene.summary())

for planner, optimiser in ((None, None), ("i-rrt-star", "gradient")):
    result = oirrt3d.plan(scene, planner, optimiser=optimiser, time_limit=args.seconds, seed=1)
    print(f"\n{result.planner}: solved {result.solved}, cost {result.cost:.4f}")
    if result.solved:
        print(f"  first path after {result.first_solution_time:.3f} s, {len(result.trace)} improvements")
        print(f"  {len(result.path)} waypoints, re-checked: {oirrt3d.verify_path(scene.problem, result.path)}")
