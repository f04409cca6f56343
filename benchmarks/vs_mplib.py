"""Arms side by side with MPlib, the Python arm planner people use (OMPL's RRTConnect and MPlib's
own simplification and FCL checks, through ``Planner.plan_qpos``).

For each arm scene, ``--runs`` runs of ours (the default planner, one run per seed to the longest
time limit, one process per core, its cost at each limit read from its trace) and of MPlib (one
call per limit, with that ``planning_time``; it returns at its first path). Prints per scene and limit: the share
solved, the median time to the first path, and the median joint-space path length (MPlib's as it
returns it: the length of its time-parameterised positions), with the share of MPlib's paths that
pass our certified re-check (its own checks are discrete).

MPlib pins numpy < 2, so it lives in a Python of its own: ``--mplib-python`` (e.g. a virtual
environment made with ``python -m venv mplib-env && mplib-env/bin/pip install mplib``); it runs
``benchmarks/mplib_worker.py`` there, which needs nothing of oirrt3d. MPlib is handed the same
robot (the scene's URDF, its mesh paths resolved by our loader, visuals left out; an SRDF that
leaves it testing the self-collision pairs we test; the base pose; the held joints' values) and
the same obstacles (primitives as primitives, meshes as triangle meshes).

Run: ``python benchmarks/vs_mplib.py --mplib-python mplib-env/bin/python [--runs 20]
[--times 1,10] [--out vs-mplib.json] [scene ...]`` (default scenes: panda_shelf, ur5_cell).
"""

from __future__ import annotations

import argparse
import json
import math
import os
import re
import subprocess
import tempfile
import tomllib
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np

from oirrt3d import load_scene
from oirrt3d.planners import make_planner
from oirrt3d.results import cost_at
from oirrt3d.robots.model import resolve_uri
from oirrt3d.scene import Scene

WORKER = Path(__file__).with_name("mplib_worker.py")


def mplib_urdf(scene: Scene, folder: Path) -> Path:
    """The scene's URDF in ``folder``, every mesh path resolved as our loader does (relative to
    ``folder``) and the visual elements left out (the shipped copies carry collision meshes
    only).
    """
    source = scene.robot.model.source
    assert source is not None and scene.path is not None
    table = tomllib.loads(scene.path.read_text())["robot"].get("packages", {})
    packages = {name: scene.path.parent / folder_ for name, folder_ in table.items()}
    text = re.sub(r"<visual>.*?</visual>", "", source.read_text(), flags=re.S)

    def relative(m: re.Match) -> str:  # MPlib joins even an absolute mesh path to the URDF's folder
        mesh = resolve_uri(m.group(1), source.parent, packages, source).resolve()
        return f'<mesh filename="{os.path.relpath(mesh, folder.resolve())}"'

    text = re.sub(r'<mesh filename="([^"]+)"', relative, text)
    out = folder / source.name
    out.write_text(text)
    return out


def mplib_srdf(scene: Scene, folder: Path) -> Path:
    """An SRDF that tests the self-collision pairs we test and no others: every other pair of
    links with shapes disabled (our SRDF's pairs, and the rigidly joined links we skip).
    """
    arm = scene.robot
    names = arm.link_names
    tested = {frozenset((names[arm.parts[a].link], names[arm.parts[b].link])) for a, b in arm.self_pairs}
    shaped = sorted({names[p.link] for p in arm.parts})
    lines = [f'<robot name="{arm.model.name}">']
    for i, a in enumerate(shaped):
        for b in shaped[i + 1 :]:
            if frozenset((a, b)) not in tested:
                lines.append(f'  <disable_collisions link1="{a}" link2="{b}" reason="not tested by oirrt3d"/>')
    out = folder / "pairs.srdf"
    out.write_text("\n".join([*lines, "</robot>", ""]))
    return out


def mplib_job(scene: Scene, folder: Path, planning_time: float, runs: int) -> dict:
    """What the worker needs, as JSON."""
    arm = scene.robot
    obstacles = []
    for ob in scene.obstacles:
        item = {"kind": ob.kind, "size": list(ob.size), "rotation": ob.rotation.tolist()}
        item["position"] = ob.position.tolist()
        if ob.kind == "mesh":
            item.update(vertices=ob.mesh.vertices.tolist(), faces=ob.mesh.faces.tolist())
        obstacles.append(item)
    return {
        "urdf": str(mplib_urdf(scene, folder)),
        "srdf": str(mplib_srdf(scene, folder)),
        "move_group": arm.link_names[arm.tool_link],
        "base_pose": arm.base_pose.tolist(),
        "group": list(arm.joint_names),
        "held": arm.kinematics.held_values,
        "start": scene.start.tolist(),
        "goal": scene.goal.tolist(),
        "obstacles": obstacles,
        "planning_time": planning_time,
        "runs": runs,
        "time_step": 0.05,
    }


def mplib_paths(
    python: str, scene: Scene, planning_time: float, runs: int, goal_pose: list[float] | None = None
) -> list[tuple[float, np.ndarray | None]]:
    """MPlib's runs at one limit, to the scene's goal or to ``goal_pose`` (the end link's world
    position and quaternion w, x, y, z): each run's seconds and the path it returned (None: none).
    """
    with tempfile.TemporaryDirectory() as folder:
        job = mplib_job(scene, Path(folder), planning_time, runs)
        if goal_pose is not None:
            job["goal_pose"] = goal_pose
        done = subprocess.run([python, str(WORKER)], input=json.dumps(job), capture_output=True, text=True, check=False)
    if done.returncode != 0:
        raise SystemExit(f"MPlib worker failed:\n{done.stderr[-2000:]}")
    out = []
    for line in done.stdout.splitlines():
        if line.startswith("{"):  # the rest is MPlib's own messages
            rec = json.loads(line)
            path = np.array(rec["path"]) if len(rec["path"]) >= 2 else None
            out.append((rec["seconds"], path))
    return out


def run_mplib(python: str, scene: Scene, planning_time: float, runs: int) -> list[dict]:
    """MPlib's runs at one limit: status, seconds, path length and whether our re-check passes."""
    return [
        {
            "solved": path is not None,
            "seconds": seconds,
            "length": scene.space.path_length(path) if path is not None else math.inf,
            "certified": bool(
                path is not None and all(scene.check_motion(a, b) for a, b in zip(path[:-1], path[1:], strict=True))
            ),
        }
        for seconds, path in mplib_paths(python, scene, planning_time, runs)
    ]


def one_of_ours(job: tuple[str, float, int]) -> dict:
    """One run of our default planner on the scene ``name`` to ``limit``: its trace."""
    name, limit, seed = job
    result = make_planner(load_scene(name)).solve(time_limit=limit, seed=seed)
    return {"trace": [list(x) for x in result.trace], "first": result.first_solution_time}


def run_ours(name: str, limit: float, runs: int) -> list[dict]:
    """Our default planner's runs to ``limit``, one process per core (seeds 0 .. runs - 1)."""
    with ProcessPoolExecutor(max_workers=min(runs, os.cpu_count() or 1)) as pool:
        return list(pool.map(one_of_ours, [(name, limit, seed) for seed in range(runs)]))


def median(values: list[float]) -> float:
    finite = [v for v in values if math.isfinite(v)]
    return float(np.median(finite)) if finite else math.inf


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("scenes", nargs="*", default=["panda_shelf", "ur5_cell"])
    parser.add_argument("--mplib-python", required=True, help="a Python that imports mplib")
    parser.add_argument("--runs", type=int, default=20)
    parser.add_argument("--times", default="1,10", help="time limits in seconds, comma-separated")
    parser.add_argument("--out", help="write every run as JSON here")
    args = parser.parse_args()
    times = [float(t) for t in args.times.split(",")]
    report: dict = {}
    print(f"{'scene':12s} {'t':>4s} {'who':6s} {'solved':>7s} {'first (s)':>10s} {'length':>8s} {'certified':>9s}")
    for name in args.scenes:
        scene = load_scene(name)
        ours = run_ours(name, max(times), args.runs)
        report[name] = {"ours": ours, "mplib": {}}
        for t in times:
            costs = [cost_at([tuple(x) for x in r["trace"]], t) for r in ours]
            solved = sum(math.isfinite(c) for c in costs)
            firsts = [r["first"] for r in ours if r["first"] <= t]
            print(
                f"{name:12s} {t:4g} {'ours':6s} {solved:4d}/{len(ours):<2d} {median(firsts):10.3f} {median(costs):8.3f}"
                f" {'all':>9s}"
            )
            theirs = run_mplib(args.mplib_python, scene, t, args.runs)
            report[name]["mplib"][str(t)] = theirs
            ok = [r for r in theirs if r["solved"]]
            print(
                f"{name:12s} {t:4g} {'MPlib':6s} {len(ok):4d}/{len(theirs):<2d}"
                f" {median([r['seconds'] for r in ok]):10.3f} {median([r['length'] for r in ok]):8.3f}"
                f" {sum(r['certified'] for r in ok):5d}/{len(ok):<3d}"
            )
    if args.out:
        Path(args.out).write_text(json.dumps(report, indent=1) + "\n")


if __name__ == "__main__":
    main()
