"""Results anyone can trust and repeat: seeds, self-describing results, databases that never mix
configurations, honest progress, durable files, and a command line that tells bugs from bad input.
"""

from __future__ import annotations

import json
import math
import os
import re
import sqlite3
import subprocess
import sys
import threading
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

import oirrt3d
from oirrt3d import Problem, load_scene, plan
from oirrt3d.benchmark.config import load_config
from oirrt3d.benchmark.database import ConfigurationClash, load_run, open_database, scene_changed
from oirrt3d.benchmark.runner import ProgressBar, run_benchmark, sample_progress
from oirrt3d.cli import main
from oirrt3d.files import write_atomic
from oirrt3d.results import cost_at, costs_at

PACKAGE = Path(oirrt3d.__file__).resolve().parent


def oirrt3d_cli(*args: str, cwd: Path | None = None) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "oirrt3d", *args], capture_output=True, text=True, cwd=cwd)


def plane() -> Problem:
    return Problem.from_functions([0, 0], [10, 10], [1, 1], [9, 9], lambda q: not (4 < q[0] < 6 and q[1] < 8))


def own_scene(folder: Path) -> Path:
    """A copy of the shipped ``default`` scene (a TOML file and its meshes) that a test may edit."""
    source = load_scene("default")
    (folder / "meshes").mkdir()
    for mesh in source.sources[1:]:
        (folder / "meshes" / mesh.name).write_bytes(mesh.read_bytes())
    scene = folder / "default.toml"
    scene.write_text(source.path.read_text())
    return scene


# ----------------------------------------------------------------------------- seeds
def test_a_run_without_a_seed_draws_one_and_can_be_repeated():
    first = plan(plane(), "ib-rrt", max_iterations=300)
    assert isinstance(first.seed, int)
    again = plan(plane(), "ib-rrt", max_iterations=300, seed=first.seed)
    assert np.array_equal(first.path, again.path) and first.cost == again.cost
    other = plan(plane(), "ib-rrt", max_iterations=300)
    assert other.seed != first.seed  # drawn afresh (a clash has odds of 1 in 2^31)


@pytest.mark.parametrize("optimiser", ["shortcut", "wrapping"])
def test_a_seeded_run_does_not_depend_on_when_the_optimiser_offered_its_path(monkeypatch, optimiser):
    """An optimiser offers its path so far at most every 20 ms, so when it does depends on the
    clock; the run must not: with offers at every chance and with none, the same path."""
    from oirrt3d.optimisers import base

    init = base.Deadline.__init__
    paths = []
    for interval in (0.0, math.inf):
        monkeypatch.setattr(base.Deadline, "__init__", lambda self, *a, interval=interval, **k: init(
            self, *a, **{**k, "interval": interval}))  # fmt: skip
        r = plan(load_scene("ur5_cell"), "i-rrt-star", max_iterations=300, seed=3, optimiser=optimiser)
        paths.append(r.path)
    assert np.array_equal(paths[0], paths[1])


def test_the_cli_prints_and_stores_the_seed_it_drew(tmp_path):
    out = tmp_path / "r.json"
    r = oirrt3d_cli("plan", "default", "--max-iterations", "200", "--out", str(out))
    # the drawn seed may or may not find a path in 200 iterations (exit 1 without one); either way
    # the result stores the seed and the same seed gives the same outcome
    assert r.returncode in (0, 1), r.stderr
    seed = json.loads(out.read_text())["seed"]
    assert isinstance(seed, int) and f"(seed {seed})" in r.stderr
    again = oirrt3d_cli("plan", "default", "--max-iterations", "200", "--seed", str(seed), "--out", "-")
    assert again.returncode == r.returncode, again.stderr
    assert json.loads(again.stdout)["path"] == json.loads(out.read_text())["path"]


# ----------------------------------------------------------------------------- self-describing results
def test_a_result_says_what_made_it_and_on_which_scene(tmp_path):
    scene_file = own_scene(tmp_path)
    out = tmp_path / "r.json"
    assert main(["plan", str(scene_file), "--max-iterations", "100", "--seed", "1", "--out", str(out)]) == 0
    data = json.loads(out.read_text())
    assert (data["format"], data["version"], data["oirrt3d"]) == ("oirrt3d-result", 1, oirrt3d.__version__)
    described = data["scene_file"]
    assert described["path"] == str(scene_file.resolve())
    assert described["coordinates"] == ["x", "y", "z"] and described["space"].startswith("R^3")
    scene = load_scene(scene_file)
    assert described["hash"] == scene.content_hash and described["hash"].startswith("sha256:")
    assert scene.sources[0] == scene_file.resolve() and len(scene.sources) > 1  # the meshes too
    mesh = scene.sources[1]
    mesh.write_bytes(mesh.read_bytes() + b"\n")
    assert load_scene(scene_file).content_hash != described["hash"]


def test_a_urdf_scene_hashes_its_robot_files():
    scene = load_scene("ur5_cell")
    suffixes = {p.suffix.lower() for p in scene.sources}
    assert {".toml", ".urdf", ".srdf"} <= suffixes and len(scene.sources) > 5


# ----------------------------------------------------------------------------- databases
CONFIG = """
name = "clash"
time_limit = 0.2
runs = 1
seed = 1
scenes = ["{scene}"]
[[planners]]
planner = "ib-rrt"
name = "mine"
{options}
"""


def one_run_stored(tmp_path: Path) -> tuple[Path, Path]:
    """A scene of the test's own and a database holding one benchmark run on it."""
    scene = own_scene(tmp_path)
    config = tmp_path / "a.toml"
    config.write_text(CONFIG.format(scene=scene, options=""))
    db = tmp_path / "r.db"
    run_benchmark(load_config(config), str(db), workers=1, quiet=True)
    return scene, db


def test_a_database_never_mixes_two_configurations_under_one_name(tmp_path):
    scene, db = one_run_stored(tmp_path)
    second = tmp_path / "b.toml"
    second.write_text(
        CONFIG.format(scene=scene, options="options = { goal_bias = 0.2 }").replace("runs = 1", "runs = 2")
    )
    with pytest.raises(ConfigurationClash, match="'mine' is in this database already with other settings") as info:
        run_benchmark(load_config(second), str(db), workers=1, quiet=True)
    assert "goal_bias" in str(info.value)
    r = oirrt3d_cli("bench", str(second), "--db", str(db), "--workers", "1")
    assert r.returncode == 2 and r.stderr.count("\n") == 1 and "'mine'" in r.stderr, r.stderr
    conn = sqlite3.connect(db)
    assert conn.execute("SELECT COUNT(*) FROM plannerConfigs").fetchone()[0] == 1
    assert conn.execute("SELECT COUNT(*) FROM runs").fetchone()[0] == 1


def test_a_report_and_a_replay_warn_when_the_scene_changed(tmp_path):
    scene, db = one_run_stored(tmp_path)
    run = load_run(open_database(db), 1)
    assert run["scene_hash"] == load_scene(scene).content_hash
    assert scene_changed(run["scene"], run["scene_hash"]) is None
    quiet = oirrt3d_cli("report", str(db), "--out", str(tmp_path / "report"))
    assert quiet.returncode == 0 and "changed" not in quiet.stderr
    scene.write_text(scene.read_text().replace("goal = ", "# moved\ngoal = "))
    warning = scene_changed(run["scene"], run["scene_hash"])
    assert warning is not None and "changed since the run was stored" in warning
    loud = oirrt3d_cli("report", str(db), "--out", str(tmp_path / "report"))
    assert loud.returncode == 0 and "the scene's files changed since the run was stored" in loud.stderr


# ----------------------------------------------------------------------------- progress
def test_the_time_left_comes_from_slots_then_from_the_measured_rate(monkeypatch):
    clock = [100.0]
    monkeypatch.setattr("oirrt3d.benchmark.runner.time.perf_counter", lambda: clock[0])
    bar = ProgressBar(total=10, slots=4, time_limit=30.0, quiet=True)
    assert bar.seconds_left() == 3 * 30.0  # 10 runs, 4 at a time: three rounds
    clock[0] += 12.0
    bar.update()
    bar.update()
    assert bar.seconds_left() == pytest.approx(12.0 / 2 * 8)  # measured: 6 s a run, 8 to go


def test_progress_in_a_log_is_logging_lines_not_a_bar(caplog):
    bar = ProgressBar(total=2, slots=1, time_limit=1.0)
    assert not bar.live  # pytest's stderr is not a terminal
    with caplog.at_level("INFO", logger="oirrt3d.benchmark.runner"):
        bar.update()
        bar.update(failed=True, final=True)
    assert any("2/2 runs, 1 failed" in r.getMessage() for r in caplog.records)


def test_library_code_reports_through_logging():
    printing = [
        str(p.relative_to(PACKAGE))
        for p in PACKAGE.rglob("*.py")
        if p.name != "cli.py" and re.search(r"(?<![\w.])print\(", p.read_text(encoding="utf-8"))
    ]
    assert printing == []


# ----------------------------------------------------------------------------- files
def test_write_atomic_syncs_and_leaves_the_umask_alone(tmp_path, monkeypatch):
    synced = []
    real_fsync = os.fsync
    monkeypatch.setattr(os, "fsync", lambda fd: synced.append(fd) or real_fsync(fd))

    def no_umask(mask):
        raise AssertionError("write_atomic changed the process-wide umask")

    monkeypatch.setattr(os, "umask", no_umask)
    target = tmp_path / "a.txt"
    write_atomic(target, "one")
    assert target.read_text() == "one" and synced
    target.chmod(0o640)
    write_atomic(target, b"two")
    assert target.read_bytes() == b"two" and (target.stat().st_mode & 0o777) == 0o640
    assert [p.name for p in tmp_path.iterdir()] == ["a.txt"]


def test_write_atomic_from_many_threads_leaves_whole_files(tmp_path):
    def write(i: int) -> None:
        for _ in range(20):
            write_atomic(tmp_path / f"f{i % 3}.txt", str(i) * 10_000)

    threads = [threading.Thread(target=write, args=(i,)) for i in range(6)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    for f in tmp_path.iterdir():
        text = f.read_text()
        assert len(text) == 10_000 and len(set(text)) == 1


# ----------------------------------------------------------------------------- the command line
def test_version_and_a_bare_command(capsys):
    assert main(["--version"]) == 0
    assert capsys.readouterr().out.strip() == f"oirrt3d {oirrt3d.__version__}"
    assert main([]) == 0
    assert "usage: oirrt3d" in capsys.readouterr().out


def test_quiet_and_verbose(capsys):
    assert main(["-q", "plan", "default", "--max-iterations", "400", "--seed", "1"]) == 0
    captured = capsys.readouterr()
    assert captured.err == "" and "planner     " in captured.out
    assert main(["-v", "plan", "default", "--max-iterations", "400", "--seed", "1"]) == 0
    assert "planning on default" in capsys.readouterr().err


def test_out_dash_writes_the_json_to_standard_output():
    r = oirrt3d_cli("plan", "default", "--max-iterations", "100", "--seed", "2", "--out", "-")
    assert r.returncode == 0, r.stderr
    data = json.loads(r.stdout)
    assert data["seed"] == 2 and data["solved"] and "planner     " in r.stderr


def test_an_internal_error_is_a_bug_with_its_traceback_not_bad_input(monkeypatch, capsys):
    def broken(*args, **kwargs):
        raise ValueError("an internal inconsistency")

    monkeypatch.setattr("oirrt3d.cli.result_json", broken)
    assert main(["plan", "default", "--max-iterations", "50", "--seed", "1", "--out", "-"]) == 3
    err = capsys.readouterr().err
    assert "Traceback (most recent call last)" in err and "internal error" in err and "an internal inconsistency" in err
    assert main(["plan", "default", "--option", "goal_bias=7"]) == 2  # the user's input stays exit 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "goal_bias" in err[0]


def test_scenes_lists_without_building_a_checker(monkeypatch, capsys):
    def no_checker(*args, **kwargs):
        raise AssertionError("oirrt3d scenes built a collision checker")

    from oirrt3d.kinds import KINDS

    for kind in KINDS:
        monkeypatch.setattr(kind, "checker", no_checker)
    assert main(["scenes"]) == 0
    lines = capsys.readouterr().out.splitlines()
    names = [line.split()[0] for line in lines]
    assert names == list(oirrt3d.shipped_scenes())
    assert any(" urdf " in line for line in lines) and any(" se3 " in line for line in lines)


# ----------------------------------------------------------------------------- cost at grid times
traces = st.lists(st.tuples(st.floats(0, 100), st.floats(0, 1000)), max_size=30).map(
    lambda pairs: tuple(zip(sorted(t for t, _ in pairs), sorted((c for _, c in pairs), reverse=True), strict=True))
)


@given(traces, st.lists(st.floats(-1, 120), max_size=40))
def test_costs_at_is_cost_at_at_every_time(trace, times):
    assert np.array_equal(costs_at(trace, times), [cost_at(trace, t) for t in times])


def test_progress_rows_at_the_grid_and_every_improvement():
    trace = ((0.3, 10.0), (0.75, 8.0))
    rows = sample_progress(trace, ((0.3, 12.0),), [(0.2, 100), (0.6, 300)], 1.0, 0.5)
    assert rows == [(0.3, 10.0, 12.0, 100), (0.5, 10.0, 12.0, 100), (0.75, 8.0, 12.0, 300), (1.0, 8.0, 12.0, 300)]
    assert math.isinf(costs_at((), [1.0])[0])
