import json
import os
import subprocess
import sys

import numpy as np

from oirrt3d import load_scene
from oirrt3d.problem import verify_path


def cli(*args, timeout=300):
    return subprocess.run([sys.executable, "-m", "oirrt3d", *args], capture_output=True, text=True, timeout=timeout)


def test_plan_writes_json_and_picture(tmp_path):
    out, png = tmp_path / "result.json", tmp_path / "path.png"
    r = cli(
        "plan",
        "default",
        "--planner",
        "ikn-rrt",
        "--max-iterations",
        "400",
        "--seed",
        "3",
        "--out",
        str(out),
        "--png",
        str(png),
        "--option",
        "k=4",
    )
    assert r.returncode == 0, r.stderr
    assert "cost" in r.stdout and "IKN-RRT" in r.stdout
    data = json.loads(out.read_text())
    for key in ("scene", "planner", "optimiser", "seed", "time_limit", "solved", "cost", "path", "trace", "stats"):
        assert key in data
    assert data["solved"] and data["optimiser"] is None and data["seed"] == 3 and data["scene"] == "default"
    scene = load_scene("default")
    path = np.array(data["path"])
    assert verify_path(scene.problem, path)
    assert abs(scene.space.path_length(path) - data["cost"]) < 1e-9
    assert data["trace"][-1][1] == data["cost"] and data["stats"]["iterations"] == 400
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and png.stat().st_size > 10000


def test_plan_unsolved_exits_1_and_still_writes(tmp_path):
    out = tmp_path / "r.json"
    r = cli("plan", "windows", "--max-iterations", "20", "--seed", "0", "--out", str(out))
    assert r.returncode == 1
    assert "no path found" in r.stderr
    data = json.loads(out.read_text())
    assert data["solved"] is False and data["cost"] is None and data["path"] is None


def test_plan_bad_arguments_exit_2_one_line(tmp_path):
    keep = tmp_path / "keep.json"
    keep.write_text("precious")
    for args, word in [
        (["plan", "default", "--planner", "rrt"], "--planner"),
        (["plan", "default", "--time", "-1"], "--time"),
        (["plan", "default", "--max-iterations", "0"], "--max-iterations"),
        (["plan", "default", "--option", "k"], "--option"),
        (["plan", "default", "--option", "bogus=1"], "bogus"),
        (["plan", "default", "--out", str(tmp_path / "no" / "x.json")], "--out"),
        (["plan", "default", "--out", str(tmp_path)], "--out"),
        (["plan", "nowhere"], "nowhere"),
        (["plan", "default", "--time", "abc"], "--time"),
        (["frobnicate"], "frobnicate"),
    ]:
        r = cli(*args)
        assert r.returncode == 2, (args, r.stderr)
        assert r.stderr.count("\n") == 1 and "Traceback" not in r.stderr, (args, r.stderr)
        assert word in r.stderr, (args, r.stderr)
    r = cli("plan", "default", "--option", "bogus=1", "--out", str(keep))
    assert r.returncode == 2 and keep.read_text() == "precious"


def test_plan_with_an_optimiser_and_list_planners(tmp_path):
    out = tmp_path / "r.json"
    r = cli(
        "plan",
        "default",
        "--planner",
        "i-rrt-star",
        "--optimiser",
        "gradient",
        "--max-iterations",
        "2000",
        "--optimiser-option",
        "alpha_init=0.1",
        "--out",
        str(out),
    )
    assert r.returncode == 0, r.stderr
    data = json.loads(out.read_text())
    assert data["planner"] == "GB OI-RRT*" and data["optimiser"] == "gradient"
    assert data["raw_trace"] and data["stats"]["optimiser_calls"] >= 1
    r = cli("plan", "default", "--optimiser-option", "eps=1")
    assert r.returncode == 2 and "--optimiser-option" in r.stderr
    r = cli("plan", "default", "--optimiser", "gradient", "--optimiser-option", "bogus=1")
    assert r.returncode == 2 and "bogus" in r.stderr
    r = cli("planners")
    lines = r.stdout.strip().splitlines()
    assert r.returncode == 0 and len(lines) == 18 and any(line.startswith("RS OIB-RRT") for line in lines)
    assert lines[0].startswith(
        "default: WP OIB-RRT (first_tree=connect, informed_cost=planner) = --planner ib-rrt --optimiser wrapping"
    )
    assert lines[1] == (
        "default for a rigid body (se2, se3, r3-so2):"
        " WP OIB-RRT (first_tree=lazy-connect, first_greedy_after=3000, first_lazy_depth=6,"
        " tree_iterations_factor=5, informed_cost=planner, prune_first=True)"
        " = --planner ib-rrt --optimiser wrapping --option first_tree=lazy-connect --option first_greedy_after=3000"
        " --option first_lazy_depth=6 --option tree_iterations_factor=5 --option informed_cost=planner"
        " --optimiser-option prune_first=True"
    )
    assert lines[2] == (
        "default for a car that drives forward only (dubins): RS OIB-RRT (informed_cost=planner)"
        " = --planner ib-rrt --optimiser shortcut --option informed_cost=planner"
    )


def test_a_reader_that_goes_away_is_not_a_crash():
    """``oirrt3d planners | head -1``: the pipe closes before the output is written."""
    read, write = os.pipe()
    os.close(read)
    with os.fdopen(write, "w") as closed:
        r = subprocess.run(
            [sys.executable, "-m", "oirrt3d", "planners"], stdout=closed, stderr=subprocess.PIPE, text=True, timeout=300
        )
    assert r.returncode == 1 and r.stderr == ""


def test_plan_names_the_default_it_chose_for_the_space():
    r = cli("plan", "default", "--max-iterations", "300", "--seed", "1")
    assert r.returncode == 0, r.stderr
    assert (
        "planning on default with the default, WP OIB-RRT (first_tree=connect, informed_cost=planner), for" in r.stderr
    )
    r = cli("plan", "Easy", "--max-iterations", "300", "--seed", "1")
    assert r.returncode == 0, r.stderr
    assert (
        "with the default for a rigid body,"
        " WP OIB-RRT (first_tree=lazy-connect, first_greedy_after=3000, first_lazy_depth=6, tree_iterations_factor=5,"
        " informed_cost=planner, prune_first=True), for 300" in r.stderr
    )


def test_calibrate_writes_a_model(tmp_path):
    out = tmp_path / "model.json"
    r = cli("calibrate", "default", "ground", "--runs", "1", "--iterations", "400", "--out", str(out))
    assert r.returncode == 0, r.stderr
    assert "R^2" in r.stderr  # its progress is logged
    data = json.loads(out.read_text())
    assert len(data["rows"]) >= 4 and len(data["model"]["time_coef"]) == 4
    from oirrt3d.optimisers.shortcut_budget import load_model

    assert load_model(out).t_max > 0


def test_an_unwritable_out_is_refused_before_planning(tmp_path):
    """/sys refuses new files even to root: the error names the flag and the file, and comes
    before any planning (the banner "planning on" is never printed)."""
    for flag in ("--out", "--png", "--trajectory"):
        target = "/sys/oirrt3d-out.csv" if flag == "--trajectory" else "/sys/oirrt3d-out.json"
        r = cli("plan", "default", "--time", "30", flag, target)
        assert r.returncode == 2 and r.stderr.count("\n") == 1, r.stderr
        assert f"{flag}: {target}:" in r.stderr and ".tmp" not in r.stderr and "planning on" not in r.stderr


def test_outputs_honour_the_umask_and_write_through_a_link(tmp_path):
    target, link = tmp_path / "real.json", tmp_path / "link.json"
    target.write_text("old")
    link.symlink_to(target)
    png, csv = tmp_path / "p.png", tmp_path / "t.csv"
    args = ["plan", "default", "--max-iterations", "300", "--seed", "1"]
    args += ["--out", str(link), "--png", str(png), "--trajectory", str(csv), "--max-velocity", "1"]
    r = subprocess.run(
        [sys.executable, "-m", "oirrt3d", *args],
        capture_output=True,
        text=True,
        timeout=300,
        preexec_fn=lambda: os.umask(0o027),
    )
    assert r.returncode == 0, r.stderr
    assert link.is_symlink() and json.loads(target.read_text())["solved"]  # through the link, which stays
    assert (target.stat().st_mode & 0o777) == 0o644  # an existing file keeps its mode
    for new in (png, csv):
        assert (new.stat().st_mode & 0o777) == 0o640, new  # 0666 under the umask 027
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert sorted(p.name for p in tmp_path.iterdir()) == [
        "link.json",
        "p.png",
        "real.json",
        "t.csv",
    ]  # no temporary left
