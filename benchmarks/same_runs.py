"""Are fixed-iteration runs bit for bit what they were at an earlier commit?

Runs a fixed set of plans (every shipped rigid-body scene, or the scenes given; each planner
alone, with two optimisers, and the default planner; a seed and an iteration cap, no time limit,
so each run is reproducible) at ``REF`` (checked out in a temporary git worktree) and at the
working tree, and compares cost, path, iterations and state and segment checks run by run.
Prints one line per run and exits 1 if any differ. Use it before and after a refactor that
should change nothing.

Run: ``python benchmarks/same_runs.py REF [--iterations 1500] [scene ...]``.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
RIGID = ["default", "forest", "windows", "trap", "maze", "clutter", "ground", "piano", "Easy", "cubicles"]
RUNS = [
    ("ib-rrt", None, {}),
    ("ikn-rrt", None, {}),
    ("i-rrt-star", None, {}),
    ("ib-rrt", "wrapping", {}),
    ("i-rrt-star", "shortcut", {}),
    ("ib-rrt", "wrapping", {"first_tree": "connect", "informed_cost": "planner"}),  # the default
]

CHILD = """
import json, sys
import oirrt3d
from oirrt3d import load_scene
from oirrt3d.planners import plan
print(json.dumps({"package": oirrt3d.__file__}), flush=True)
scenes, runs, iterations = json.loads(sys.argv[1])
for name in scenes:
    scene = load_scene(name)
    for planner, optimiser, options in runs:
        cap = iterations // 3 if planner == "ikn-rrt" else iterations
        given = " ".join(f"{k}={v}" for k, v in options.items())
        run = f"{name} {planner} {optimiser or ''} {given}".strip()
        try:
            r = plan(scene, planner, max_iterations=cap, seed=3, optimiser=optimiser, **options)
        except ValueError as exc:  # a run the scene's kind refuses (a car's one-way curves)
            print(json.dumps({"run": run, "refused": str(exc)}), flush=True)
            continue
        print(json.dumps({
            "run": run,
            "cost": r.cost,
            "path": None if r.path is None else r.path.tolist(),
            "iterations": r.stats["iterations"],
            "state_checks": r.stats["state_checks"],
            "motion_checks": r.stats["motion_checks"],
        }), flush=True)
"""


def runs_at(code: Path, scenes: list[str], iterations: int) -> dict[str, dict]:
    """Each run's figures with the package at ``code``."""
    env = {**os.environ, "PYTHONPATH": str(code)}
    arg = json.dumps([scenes, RUNS, iterations])
    # Run in ``code``: ``python -c`` puts the working folder first on the path, ahead of PYTHONPATH.
    done = subprocess.run(
        [sys.executable, "-c", CHILD, arg], capture_output=True, text=True, env=env, check=False, cwd=code
    )
    if done.returncode != 0:
        raise SystemExit(f"runs at {code} failed:\n{done.stderr[-2000:]}")
    first, *records = map(json.loads, done.stdout.splitlines())
    if not Path(first["package"]).resolve().is_relative_to(code.resolve()):
        raise SystemExit(f"runs at {code} imported oirrt3d from {first['package']}")
    return {rec["run"]: rec for rec in records}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("ref", help="the commit to compare with (e.g. c778e5d, 0.3.0)")
    parser.add_argument("scenes", nargs="*", default=RIGID)
    parser.add_argument("--iterations", type=int, default=1500)
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as folder:
        old_tree = Path(folder) / "old"
        subprocess.run(["git", "-C", str(ROOT), "worktree", "add", "--detach", str(old_tree), args.ref], check=True,
                       capture_output=True)  # fmt: skip
        try:
            old = runs_at(old_tree, args.scenes, args.iterations)
        finally:
            subprocess.run(["git", "-C", str(ROOT), "worktree", "remove", "--force", str(old_tree)], check=False)
    new = runs_at(ROOT, args.scenes, args.iterations)
    differ = 0
    for key, a in old.items():
        b = new.get(key)
        same = b is not None and all(a[k] == b[k] for k in a)
        differ += not same
        figures = (
            f"refused: {a['refused'][:60]}"
            if "refused" in a
            else f"cost {a['cost']:.6g}, {a['iterations']} iterations, {a['motion_checks']} segment checks"
        )
        changed = "" if same else " -> " + (", ".join(f"{k}: {b[k]}" for k in a if a[k] != b[k]) if b else "missing")
        print(f"{'same  ' if same else 'DIFFER'} {key:48s} {figures}{changed}")
    print(f"{len(old) - differ} of {len(old)} runs the same as at {args.ref}")
    sys.exit(1 if differ else 0)


if __name__ == "__main__":
    main()
