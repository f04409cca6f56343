"""MPlib's side of benchmarks/trajectories.py: run in a Python that has MPlib (see
mplib_worker.py), with nothing of oirrt3d's.

Reads one job as JSON on stdin: the robot (URDF with absolute mesh paths, SRDF, the move group's
end link), the joint velocity and acceleration limits, the paths to time and the sample step.
Times each with ``Planner.TOPP`` (TOPP-RA over a cubic spline through the waypoints, as MPlib's
``plan_qpos`` does) and writes one JSON line per path: duration, seconds taken, and the samples
(times, positions, velocities, accelerations).
"""

from __future__ import annotations

import json
import sys
import time

import numpy as np
from mplib import Planner


def main() -> None:
    job = json.load(sys.stdin)
    planner = Planner(
        job["urdf"],
        job["move_group"],
        srdf=job["srdf"],
        joint_vel_limits=np.array(job["velocity"]),
        joint_acc_limits=np.array(job["acceleration"]),
    )
    for path in job["paths"]:
        t0 = time.perf_counter()
        times, q, v, a, duration = planner.TOPP(np.array(path, dtype=float), step=job["step"])
        seconds = time.perf_counter() - t0
        record = {
            "duration": float(duration),
            "seconds": seconds,
            "times": np.asarray(times).tolist(),
            "positions": np.asarray(q).tolist(),
            "velocities": np.asarray(v).tolist(),
            "accelerations": np.asarray(a).tolist(),
        }
        print(json.dumps(record), flush=True)


if __name__ == "__main__":
    main()
