"""The runnable examples: each runs to the end at a small budget and prints what it promises."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

EXAMPLES = Path(__file__).resolve().parent.parent / "examples"

# script, arguments for a short run, text the output must hold
RUNS = [
    (
        "01_plan_shipped_scene.py",
        ["--seconds", "0.5"],
        ["scene      forest", "WP OIB-RRT: solved True", "re-checked: True"],
    ),
    ("02_own_problem_nd.py", ["--iterations", "3000"], ["IB-RRT", "I-RRT*", "WP OIB-RRT", "re-checked True"]),
    (
        "03_embed_viewer.py",
        ["--seconds", "0.5", "--port", "0"],
        ["viewer on http://127.0.0.1:", "it serves its page", "refuses a request without the token (HTTP 403)"],
    ),
    (
        "04_benchmark_vs_ompl.py",
        ["--seconds", "0.3", "--runs", "1"],
        ["8 runs, 0 failed", "default planner", "RRTConnect"],
    ),
    (
        "05_rigid_body_se3.py",
        ["--iterations", "1000", "--out", "easy.path"],
        [
            "straight through the hole is blocked",
            "cube: WP OIB-RRT solved True",
            "re-checked True",
            "dimension  7 (se3)",
            "every segment valid: True",
        ],
    ),
    (
        "06_trajectory.py",
        ["--iterations", "300", "--out", "ur5"],
        ["solved True", "stopping at every waypoint:", "every sample valid: True", "wrote ur5.csv", "wrote ur5.mcap"],
    ),
    (
        "07_pose_goal.py",
        ["--iterations", "300"],
        ["inverse kinematics solutions, each collision-free", "solved True", "re-checked True", "refused    goal:"],
    ),
    (
        "08_pick_and_place.py",
        ["--iterations", "300"],
        [
            "grasp      solved True",
            "holding    cube on panda_hand_tcp",
            "place      solved True",
            "re-checked True (with the cube in the hand)",
            "the robot holds nothing: True",
        ],
    ),
]


def test_every_example_is_run_here():
    assert sorted(p.name for p in EXAMPLES.glob("*.py")) == sorted(name for name, _, _ in RUNS)


@pytest.mark.parametrize("name, args, expected", RUNS, ids=[r[0] for r in RUNS])
def test_example_runs(name, args, expected, tmp_path):
    if name.startswith("03"):
        pytest.importorskip("viser")
    if name.startswith("04"):
        pytest.importorskip("ompl")
    out = subprocess.run(
        [sys.executable, str(EXAMPLES / name), *args], capture_output=True, text=True, timeout=600, cwd=tmp_path
    )
    assert out.returncode == 0, out.stderr
    for text in expected:
        assert text in out.stdout, (text, out.stdout)
    source = (EXAMPLES / name).read_text()
    assert source.startswith('"""'), "every example opens with its docstring"
