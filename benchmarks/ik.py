"""Inverse kinematics: ours (``oirrt3d.robots.ik.solve_ik``) against ikpy, on the shipped arms.

For each arm, ``--poses`` poses of its tool link, each where the link is at a uniform collision-free
state (so every pose is reachable without collision), solved by both with the same budget: the
same ``--attempts`` starts, uniform in the joint limits (seeded per pose). A solution counts when
our forward kinematics puts the link within 1 mm and 0.01 rad of the pose, our state check passes
and it is 0.1 from the solutions already counted (the space's distance), for ikpy as for ours.
Prints per arm and solver: the share of poses with at least one solution, the median time per
pose, the median distinct solutions per pose, and the time per solution (all time over all
solutions).

ikpy (``pip install ikpy``; its ``inverse_kinematics_frame`` from each start, orientation and
position) is not a dependency of oirrt3d; without it only ours runs. Run:
``python benchmarks/ik.py [--poses 200] [--attempts 32] [--solvers ours,ikpy] [scene ...]`` (default
panda_shelf, ur5_cell).
"""

from __future__ import annotations

import argparse
import statistics
import time

import numpy as np

from oirrt3d import load_scene
from oirrt3d.robots.ik import IKOptions, pose_errors, solve_ik

OPTIONS = IKOptions()


def targets(scene, count: int, seed: int) -> list[np.ndarray]:
    robot, rng, out = scene.robot, np.random.default_rng(seed), []
    while len(out) < count:
        q = scene.space.sample_uniform(rng)
        if scene.checker.is_valid(q):
            out.append(robot.link_pose_array(q)[robot.tool_link])
    return out


def counted(scene, states, target) -> int:
    """How many of ``states`` are distinct collision-free solutions at ``target``."""
    robot, kept = scene.robot, []
    for q in states:
        e = pose_errors(robot.link_pose_array(q)[robot.tool_link], target)[0]
        if np.linalg.norm(e[:3]) > OPTIONS.position_tolerance or np.linalg.norm(e[3:]) > OPTIONS.angle_tolerance:
            continue
        if not scene.space.contains(q) or not scene.checker.is_valid(q):
            continue
        if all(scene.space.distance(q, k) >= OPTIONS.separation for k in kept):
            kept.append(q)
    return len(kept)


def ours(scene, target, starts_seed: int, attempts: int) -> tuple[int, float]:
    robot = scene.robot
    link = robot.link_names[robot.tool_link]
    t0 = time.perf_counter()
    found = solve_ik(robot, link, target, np.random.default_rng(starts_seed), IKOptions(attempts=attempts),
                     is_valid=scene.checker.is_valid)  # fmt: skip
    elapsed = time.perf_counter() - t0  # the count below is the benchmark's, not the solver's
    return counted(scene, found.states, target), elapsed


class Ikpy:
    """ikpy's chain of the scene's URDF, from the root link to the tool link."""

    def __init__(self, scene) -> None:
        from ikpy.chain import Chain

        robot = scene.robot
        urdf = next(str(p) for p in scene.sources if str(p).endswith(".urdf"))
        self.chain = Chain.from_urdf_file(urdf, base_elements=[robot.model.root])
        names = [link.name for link in self.chain.links]
        self.index = [names.index(j) for j in robot.joint_names]
        mask = [link.joint_type != "fixed" for link in self.chain.links]
        self.chain.active_links_mask = np.array(mask)
        self.root = np.linalg.inv(robot.base_pose)

    def solve(self, scene, target, starts_seed: int, attempts: int) -> tuple[int, float]:
        starts = scene.space.sample_uniform(np.random.default_rng(starts_seed), attempts)
        local, states = self.root @ target, []
        t0 = time.perf_counter()
        for start in starts:
            full = np.zeros(len(self.chain.links))
            full[self.index] = start
            got = self.chain.inverse_kinematics_frame(local, initial_position=full, orientation_mode="all")
            states.append(np.asarray(got)[self.index])
        elapsed = time.perf_counter() - t0
        return counted(scene, states, target), elapsed


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("scenes", nargs="*", default=["panda_shelf", "ur5_cell"])
    parser.add_argument("--poses", type=int, default=200)
    parser.add_argument("--attempts", type=int, default=32)
    parser.add_argument("--solvers", default="ours,ikpy", help="comma-separated: ours, ikpy")
    args = parser.parse_args()
    print("| arm | solver | poses solved | median time per pose | median solutions per pose | time per solution |")
    print("| --- | --- | --- | --- | --- | --- |")
    for name in args.scenes:
        scene = load_scene(name)
        wanted = args.solvers.split(",")
        solvers = [("ours", ours)] if "ours" in wanted else []
        if "ikpy" in wanted:
            try:
                solvers.append(("ikpy", Ikpy(scene).solve))
            except ImportError:
                print(f"(ikpy is not installed: not run on {name})")
        poses = targets(scene, args.poses, 1)
        for label, solve in solvers:
            results = [solve(scene, target, 1000 + k, args.attempts) for k, target in enumerate(poses)]
            found = [n for n, _ in results]
            seconds = [t for _, t in results]
            per = sum(seconds) / max(sum(found), 1)
            print(
                f"| {name} | {label} | {sum(n > 0 for n in found)} of {len(poses)} | "
                f"{statistics.median(seconds) * 1000:.0f} ms | {statistics.median(found):g} | {per * 1000:.1f} ms |",
                flush=True,
            )


if __name__ == "__main__":
    main()
