"""MPlib's side of benchmarks/vs_mplib.py: run in a Python that has MPlib (it pins numpy < 2, so
usually a virtual environment of its own), with nothing of oirrt3d's.

Reads one job as JSON on stdin: the robot (a URDF whose mesh paths are already absolute, an SRDF,
the move group's end link, the base pose), the obstacles (world-frame triangle meshes and
primitives with their poses), start, goal (joint values, or ``goal_pose``: the end link's world
position and quaternion w, x, y, z), the planning time and the number of runs. Plans each run with
``Planner.plan_qpos``, or ``Planner.plan_pose`` for a pose (MPlib's IK from random starts, then
RRTConnect to the solutions it found), with OMPL's RRTConnect and MPlib's simplification as MPlib's
users call them, and writes one JSON line per run on stdout: status, seconds, the joint positions
returned.
"""

from __future__ import annotations

import json
import sys
import time

import numpy as np
from mplib import Planner, Pose
from mplib.collision_detection import fcl


def _obstacle(i: int, ob: dict) -> fcl.FCLObject:
    pose = Pose(np.array(ob["position"], dtype=float), _wxyz(np.array(ob["rotation"], dtype=float)))
    if ob["kind"] == "box":
        geometry = fcl.Box(np.array(ob["size"], dtype=float))
    elif ob["kind"] == "sphere":
        geometry = fcl.Sphere(float(ob["size"][0]))
    elif ob["kind"] == "cylinder":
        geometry = fcl.Cylinder(float(ob["size"][0]), float(ob["size"][1]))
    else:
        geometry = fcl.BVHModel()
        geometry.begin_model()
        geometry.add_sub_model(
            vertices=np.array(ob["vertices"], dtype=float), faces=np.array(ob["faces"], dtype=np.int32)
        )
        geometry.end_model()
        pose = Pose()
    shape = fcl.CollisionObject(geometry, Pose())
    return fcl.FCLObject(f"obstacle_{i}", pose, [shape], [Pose()])


def _wxyz(R: np.ndarray) -> np.ndarray:
    """A rotation matrix as a unit quaternion (w, x, y, z)."""
    w = np.sqrt(max(0.0, 1.0 + R[0, 0] + R[1, 1] + R[2, 2])) / 2.0
    x = np.copysign(np.sqrt(max(0.0, 1.0 + R[0, 0] - R[1, 1] - R[2, 2])) / 2.0, R[2, 1] - R[1, 2])
    y = np.copysign(np.sqrt(max(0.0, 1.0 - R[0, 0] + R[1, 1] - R[2, 2])) / 2.0, R[0, 2] - R[2, 0])
    z = np.copysign(np.sqrt(max(0.0, 1.0 - R[0, 0] - R[1, 1] + R[2, 2])) / 2.0, R[1, 0] - R[0, 1])
    return np.array([w, x, y, z])


def main() -> None:
    job = json.load(sys.stdin)
    objects = [_obstacle(i, ob) for i, ob in enumerate(job["obstacles"])]
    planner = Planner(job["urdf"], job["move_group"], srdf=job["srdf"], objects=objects)
    planner.set_base_pose(Pose(np.array(job["base_pose"], dtype=float)))
    names = list(planner.user_joint_names)
    group = [names[i] for i in planner.move_group_joint_indices]
    if group != job["group"]:
        raise SystemExit(f"MPlib's move group {group} is not the scene's group {job['group']}")

    def full(q: list[float]) -> np.ndarray:
        values = {**job["held"], **dict(zip(job["group"], q, strict=True))}
        return np.array([values.get(name, 0.0) for name in names], dtype=float)

    start = full(job["start"])
    pose = job.get("goal_pose")
    for run in range(job["runs"]):
        np.random.seed(run)
        t0 = time.perf_counter()
        if pose is not None:
            target = Pose(np.array(pose[:3], dtype=float), np.array(pose[3:], dtype=float))
            result = planner.plan_pose(target, start, planning_time=job["planning_time"], time_step=job["time_step"])
        else:
            goal = full(job["goal"])
            result = planner.plan_qpos([goal], start, planning_time=job["planning_time"], time_step=job["time_step"])
        seconds = time.perf_counter() - t0
        ok = result["status"] == "Success"
        path = np.asarray(result["position"]).tolist() if ok else []
        print(json.dumps({"run": run, "status": result["status"], "seconds": seconds, "path": path}), flush=True)


if __name__ == "__main__":
    main()
