"""Iterations per second of RRT-Connect in SE(3) against the legacy ``xyz-rpy`` box.

Loads an OMPL.app problem (SE(3), as shipped), builds the same robot, world, volume and ends in
the ``xyz-rpy`` box (angles interpolated linearly, the Euclidean metric with the rotation weight
on each angle), and runs IB-RRT's plain RRT-Connect (``first_tree="connect"``) in each to its
first path or ``--limit`` seconds, the two spaces taking turns seed by seed in one process.
The trees differ (another metric and sampler), so this compares the cost of an iteration, not
the runs. Prints per space and seed the iterations, the seconds and iterations per second.
Run: ``python benchmarks/rpy_rate.py [problem] [--seeds 3] [--limit 20]``.
"""

from __future__ import annotations

import argparse

import numpy as np
from scipy.spatial.transform import Rotation

from oirrt3d.benchmark.runner import scene_for
from oirrt3d.planners import make_planner
from oirrt3d.robot import Robot
from oirrt3d.scene import Scene, build_scene


def rpy_twin(scene: Scene) -> Scene:
    """``scene`` (a rigid body in SE(3)) with the robot's dofs and the space as ``xyz-rpy``."""
    robot = Robot("mesh", "xyz-rpy", scene.robot.radius, scene.robot.mesh, solid=scene.robot.solid)
    (box, w_box, _), (so3, w_so3, _) = scene.space.parts
    rotation_weight = float(so3.weight * w_so3)
    lower = np.concatenate([box.lower, [-np.pi] * 3])
    upper = np.concatenate([box.upper, [np.pi] * 3])
    space = robot.kind.space(lower, upper, np.concatenate([w_box * box.weights, [rotation_weight] * 3]))

    def ends(q: np.ndarray) -> np.ndarray:
        return np.concatenate([q[:3], Rotation.from_quat(q[3:]).as_euler("xyz")])

    return build_scene(
        f"{scene.name} (xyz-rpy)", scene.description, None, robot, space, ends(scene.start), ends(scene.goal),
        0.0, scene.obstacles,
    )  # fmt: skip


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("problem", nargs="?", default="Home")
    parser.add_argument("--seeds", type=int, default=3)
    parser.add_argument("--first-seed", type=int, default=1)
    parser.add_argument("--limit", type=float, default=20.0, help="seconds per run")
    args = parser.parse_args()
    se3 = scene_for(args.problem)
    scenes = {"se3": se3, "xyz-rpy": rpy_twin(se3)}
    for name, scene in scenes.items():
        if not (scene.is_valid(scene.start) and scene.is_valid(scene.goal)):
            raise SystemExit(f"{args.problem}: the {name} ends are not valid")
    rates: dict[str, list[float]] = {name: [] for name in scenes}
    print(f"{'space':8s} {'seed':>4s} {'iterations':>10s} {'seconds':>8s} {'it/s':>7s} solved")
    for seed in range(args.first_seed, args.first_seed + args.seeds):
        for name, scene in scenes.items():
            planner = make_planner(scene, "ib-rrt", first_tree="connect")
            result = planner.solve(time_limit=args.limit, seed=seed, stop_when_solved=True)
            n, t = result.stats["iterations"], result.stats["time"]
            rates[name].append(n / t)
            print(f"{name:8s} {seed:4d} {n:10.0f} {t:8.2f} {n / t:7.0f} {result.solved}")
    for name, r in rates.items():
        print(f"{name:8s} iterations/s: median {np.median(r):.0f}, range {min(r):.0f}-{max(r):.0f}")


if __name__ == "__main__":
    main()
