"""Timing paths: ours (stopping at corners, and with certified blends) against MPlib's TOPP-RA.

The same planned path goes to both (seeded default-planner runs on the arm scenes, under the
scene's limits: the URDF's joint velocities and the scene's accelerations). MPlib's
``Planner.TOPP`` fits a cubic spline through the waypoints and times it with TOPP-RA; it is
given the waypoints as planned and the path resampled every 0.05 rad, which is how its own
``plan_qpos`` hands it a dense path. Printed per scene: median duration, median seconds the timing
took, the worst limit ratio (ours over samples every 10 ms, MPlib's over its own 10 ms samples),
and how many of the timed trajectories' samples leave the certified path: a sample in collision,
or a segment between samples off the planned segments (all of MPlib's, our blends') that fails
our certified motion check.

Run: ``python benchmarks/trajectories.py --mplib-python mplib-env/bin/python [--runs 10]``
(MPlib 0.2.1 pins numpy < 2: ``python -m venv mplib-env && mplib-env/bin/pip install mplib==0.2.1``).
"""

from __future__ import annotations

import argparse
import json
import subprocess
import tempfile
import time
from pathlib import Path

import numpy as np
from vs_mplib import mplib_srdf, mplib_urdf

from oirrt3d import load_scene, plan
from oirrt3d.trajectory import resample, time_parameterise

WORKER = Path(__file__).with_name("mplib_topp_worker.py")
STEP = 0.01  # seconds between MPlib's samples


def leaves_path(scene, positions: np.ndarray, curved: np.ndarray | None = None) -> bool:
    """Is any sample in collision, or any segment between samples uncertified? ``curved`` marks
    the samples off the planned segments (ours: on blends); samples on a planned segment are on
    the certified path by construction, and a sub-segment need not pass the conservative check
    again.
    """
    if not all(scene.is_valid(q) for q in positions):
        return True
    pairs = range(len(positions) - 1)
    if curved is not None:
        pairs = [i for i in pairs if curved[i] or curved[i + 1]]
    return not all(scene.check_motion(positions[i], positions[i + 1]) for i in pairs)


def worst_ratio(limits, velocities, accelerations) -> float:
    return float(max(np.max(np.abs(velocities) / limits.velocity), np.max(np.abs(accelerations) / limits.acceleration)))


def run_mplib(python: str, scene, limits, paths: list[np.ndarray]) -> list[dict]:
    with tempfile.TemporaryDirectory() as folder:
        arm = scene.robot
        job = {
            "urdf": str(mplib_urdf(scene, Path(folder))),
            "srdf": str(mplib_srdf(scene, Path(folder))),
            "move_group": arm.link_names[arm.tool_link],
            "velocity": limits.velocity.tolist(),
            "acceleration": limits.acceleration.tolist(),
            "paths": [p.tolist() for p in paths],
            "step": STEP,
        }
        done = subprocess.run([python, str(WORKER)], input=json.dumps(job), capture_output=True, text=True, check=False)
    if done.returncode != 0:
        raise SystemExit(f"MPlib worker failed:\n{done.stderr[-2000:]}")
    return [json.loads(line) for line in done.stdout.splitlines() if line.startswith("{")]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--mplib-python", required=True, help="a Python that imports mplib")
    parser.add_argument("--runs", type=int, default=10)
    parser.add_argument("--scenes", nargs="*", default=["ur5_cell", "panda_shelf"])
    args = parser.parse_args()
    print(f"{'scene':12s} {'timing':28s} {'duration s':>10s} {'took ms':>8s} {'worst limit':>11s} {'leaves path':>11s}")
    for name in args.scenes:
        scene = load_scene(name)
        limits = scene.limits()
        paths = []
        for seed in range(args.runs):
            result = plan(scene, max_iterations=600, seed=seed)
            if result.solved:
                paths.append(result.path)
        rows: dict[str, list[tuple[float, float, float, bool]]] = {}
        for blend in (0.0, 0.5):
            key = "ours, stops at corners" if blend == 0.0 else "ours, blends 0.5 (checked)"
            for path in paths:
                t0 = time.perf_counter()
                traj = time_parameterise(scene.space, scene.checker, path, limits, blend=blend)
                took = time.perf_counter() - t0
                _, v, a = traj.at(np.arange(0.0, traj.duration, STEP))
                curved = traj.blend_corners(traj.times) >= 0
                rows.setdefault(key, []).append(
                    (traj.duration, took, worst_ratio(limits, v, a), leaves_path(scene, traj.positions, curved))
                )
        dense = [resample(scene.space, p, 0.05) for p in paths]
        for key, given in (("MPlib TOPP, waypoints", paths), ("MPlib TOPP, every 0.05 rad", dense)):
            for rec in run_mplib(args.mplib_python, scene, limits, given):
                q = np.array(rec["positions"])
                rows.setdefault(key, []).append(
                    (
                        rec["duration"],
                        rec["seconds"],
                        worst_ratio(limits, np.array(rec["velocities"]), np.array(rec["accelerations"])),
                        leaves_path(scene, q),
                    )
                )
        for key, values in rows.items():
            d, took, worst, leaves = (np.array(c) for c in zip(*values, strict=True))
            print(
                f"{name:12s} {key:28s} {np.median(d):10.3f} {1000 * np.median(took):8.1f} "
                f"{np.max(worst):11.4f} {int(np.sum(leaves)):5d} of {len(values)}"
            )


if __name__ == "__main__":
    main()
