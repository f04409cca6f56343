"""Every entry point that takes a scene, on the user's own files: outside scenes/, one folder per
scene, the same file name in every folder and meshes beside each (see the ``own_scenes``
fixture). Commands run from the folder above them, with relative paths, as a user types them."""

from __future__ import annotations

import json
import os
import re
import sqlite3
import subprocess
import sys

import numpy as np
import pytest

from oirrt3d import load_scene
from oirrt3d.benchmark.config import ConfigError, load_config
from oirrt3d.benchmark.database import load_run, open_database
from oirrt3d.benchmark.runner import Job, execute, run_benchmark
from oirrt3d.loader import shipped_scenes
from oirrt3d.problem import verify_path
from oirrt3d.scene import SceneError


def cli(*args, cwd, timeout=300):
    command = [sys.executable, "-m", "oirrt3d", *map(str, args)]
    return subprocess.run(command, capture_output=True, text=True, timeout=timeout, cwd=cwd)


def test_check_and_plan_load_each_folders_own_meshes(own_scenes):
    root = own_scenes["root"]
    for folder, name in (("a", "alpha"), ("b", "beta")):
        _, triangles = own_scenes[folder]
        r = cli("check", f"{folder}/scene.toml", cwd=root)
        assert r.returncode == 0, r.stderr
        assert f"scene      {name}" in r.stdout and f"({triangles} mesh triangles)" in r.stdout
        out = root / f"{folder}.json"
        r = cli("plan", f"{folder}/scene.toml", "--max-iterations", "1500", "--seed", "1", "--out", out, cwd=root)
        assert r.returncode == 0, r.stderr
        data = json.loads(out.read_text())
        assert data["scene"] == name and data["solved"]
        assert verify_path(load_scene(root / folder / "scene.toml").problem, np.array(data["path"]))
    assert own_scenes["a"][1] != own_scenes["b"][1], "the two meshes must differ for this test to mean anything"


BENCH = """
name = "own"
time_limit = 0.4
runs = 1
seed = 2
scenes = [{scenes}]
[[planners]]
planner = "ib-rrt"
"""


def test_bench_labels_scenes_by_their_names_and_resolves_paths(own_scenes, tmp_path, monkeypatch):
    root = own_scenes["root"]
    (root / "bench").mkdir()
    config_file = root / "bench" / "own.toml"
    config_file.write_text(BENCH.format(scenes='"../a/scene.toml", "../b/scene.toml"'))
    config = load_config(config_file)
    assert config.labels == ("alpha", "beta")
    assert all(p.startswith("/") and p.endswith("scene.toml") for p in config.scenes), "absolute before workers"
    # run from another directory: the paths are the benchmark file's, not the working directory's
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    r = cli("bench", config_file, "--db", root / "own.db", "--workers", "1", cwd=elsewhere)
    assert r.returncode == 0, r.stderr
    conn = open_database(root / "own.db")
    names = [n for (n,) in conn.execute("SELECT name FROM experiments ORDER BY id")]
    assert names == ["own: alpha", "own: beta"]
    assert all(load_run(conn, i)["path"] for i in (1, 2))
    conn.close()
    # the report names the scenes
    r = cli("report", root / "own.db", "--out", root / "report", cwd=elsewhere)
    assert r.returncode == 0, r.stderr
    summary = (root / "report" / "summary.md").read_text()
    assert "own: alpha" in summary and "own: beta" in summary
    # two files that are both called "scene" (no name key) are refused, naming both
    config_file.write_text(BENCH.format(scenes='"../c/scene.toml", "../d/scene.toml"'))
    with pytest.raises(ConfigError) as info:
        load_config(config_file)
    message = str(info.value)
    assert "scenes[1]" in message and str(root / "c" / "scene.toml") in message
    assert str(root / "d" / "scene.toml") in message and "'scene'" in message
    config_file.write_text(BENCH.format(scenes='"../a/scene.toml", "../a/./scene.toml"'))
    with pytest.raises(ConfigError, match=r"scenes\[1\].*same scene as scenes\[0\]"):
        load_config(config_file)


@pytest.mark.slow
def test_dask_workers_started_elsewhere_find_the_scenes(own_scenes, tmp_path, monkeypatch):
    pytest.importorskip("dask.distributed")
    from dask.distributed import Client, LocalCluster

    root = own_scenes["root"]
    config_file = root / "own.toml"
    config_file.write_text(BENCH.format(scenes='"a/scene.toml", "b/scene.toml"'))
    config = load_config(config_file)
    elsewhere = tmp_path / "workers"
    elsewhere.mkdir()
    monkeypatch.chdir(elsewhere)  # the workers' processes start here
    with LocalCluster(n_workers=1, threads_per_worker=1, processes=True, dashboard_address=None) as cluster:
        result = run_benchmark(config, str(root / "d.db"), scheduler=cluster.scheduler_address, quiet=True)
        assert result == {"runs": 2, "done": 2, "failed": 0}
        # a worker that cannot find a scene says which worker and which absolute path
        missing = str(root / "gone" / "scene.toml")
        job = Job(missing, "gone", config.planners[0], 0, 1, 0.1, 0.05)
        with Client(cluster.scheduler_address) as client:
            with pytest.raises(SceneError) as info:
                client.submit(execute, job, pure=False).result()
            address = next(iter(client.scheduler_info()["workers"]))
    assert f"worker {address}" in str(info.value) and missing in str(info.value)
    # and the same message from a local process, with its host and process id
    with pytest.raises(SceneError, match=r"worker .* \(pid \d+\): scene .*gone/scene\.toml"):
        execute(job)


@pytest.mark.slow
def test_calibrate_on_own_scenes_writes_where_asked_and_to_the_user_folder(own_scenes, tmp_path):
    root = own_scenes["root"]
    out = root / "model.json"
    r = cli("calibrate", "a/scene.toml", "b/scene.toml", "--runs", "1", "--iterations", "800", "--out", out, cwd=root)
    assert r.returncode == 0, r.stderr
    rows = json.loads(out.read_text())["rows"]
    assert {row["scene"] for row in rows} == {"a/scene.toml", "b/scene.toml"} and len(rows) >= 4
    # without --out it goes to the user's data folder, never into the installed package
    from oirrt3d.optimisers.shortcut_budget import MODEL_FILE

    shipped = MODEL_FILE.read_bytes()
    data_home = tmp_path / "data"
    env_run = subprocess.run(
        [sys.executable, "-m", "oirrt3d", "calibrate", "a/scene.toml", "--runs", "2", "--iterations", "800"],
        capture_output=True,
        text=True,
        cwd=root,
        env={**os.environ, "XDG_DATA_HOME": str(data_home)},
        timeout=300,
    )
    assert env_run.returncode == 0, env_run.stderr
    assert (data_home / "oirrt3d" / "shortcut_model.json").is_file()
    assert MODEL_FILE.read_bytes() == shipped


def test_viewer_offers_a_scene_given_by_path(own_scenes, monkeypatch):
    pytest.importorskip("viser")
    from oirrt3d.viewer import ViewerApp

    root = own_scenes["root"]
    monkeypatch.chdir(root)
    app = ViewerApp("a/scene.toml", port=0)
    try:
        assert app.initial == "alpha (a/scene.toml)"
        catalogue = app.catalogue()
        assert catalogue[app.initial] == str(root / "a" / "scene.toml") and "default" in catalogue
        assert app.add_scene(root / "b" / "scene.toml") == "beta (b/scene.toml)"
        assert app.add_scene("forest") == "forest" and app.add_scene(catalogue["forest"]) == "forest"
    finally:
        app.stop()


def test_scene_root_refuses_everything_outside_it(own_scenes, tmp_path):
    from oirrt3d.viewer.session import SceneRoot

    root = own_scenes["root"] / "a"
    outside = own_scenes["root"] / "b" / "scene.toml"
    (root / "link.toml").symlink_to(outside)
    (root / "sub").mkdir()
    served = SceneRoot(root)
    assert served.resolve("scene.toml") == root / "scene.toml"
    assert served.resolve(str(root / "sub" / ".." / "scene.toml")) == root / "scene.toml"
    (root / "forest").write_text("not the shipped forest")
    assert served.resolve("forest") == shipped_scenes()["forest"].resolve()  # a name is a shipped scene
    for text in ("../b/scene.toml", str(outside), "link.toml", "sub/../../b/scene.toml", "/etc/passwd", "/nope.toml"):
        with pytest.raises(ValueError, match="outside the scene root"):
            served.resolve(text)
    with pytest.raises(ValueError, match="no such scene file"):
        served.resolve("missing.toml")
    with pytest.raises(ValueError, match="not a folder"):
        SceneRoot(root / "scene.toml")


def test_view_and_replay_commands_reject_a_bad_scene_root(own_scenes):
    r = cli("view", "a/scene.toml", "--scene-root", "nowhere", cwd=own_scenes["root"])
    assert r.returncode == 2 and "--scene-root" in r.stderr and r.stderr.count("\n") == 1


def test_replay_of_an_own_scene_from_its_database(own_scenes, tmp_path):
    pytest.importorskip("viser")
    from oirrt3d.viewer import Replay, ViewerApp

    root = own_scenes["root"]
    config_file = root / "own.toml"
    config_file.write_text(BENCH.format(scenes='"b/scene.toml"'))
    run_benchmark(load_config(config_file), str(root / "r.db"), workers=1, quiet=True)
    run = load_run(open_database(root / "r.db"), 1)
    assert run["scene"] == str(root / "b" / "scene.toml")
    replay = Replay(run["scene"], run["planner"], np.array(run["path"]), run["trace"], run["raw_trace"])
    app = ViewerApp(port=0, replay=replay, scene_root=tmp_path)  # a replay's scene needs no scene root
    try:
        assert app.initial.startswith("beta (")
    finally:
        app.stop()
    with sqlite3.connect(root / "r.db") as conn:
        assert conn.execute("SELECT name FROM experiments").fetchone()[0] == "own: beta"


def test_progress_line_names_the_default_planner(own_scenes):
    r = cli("plan", "a/scene.toml", "--max-iterations", "300", cwd=own_scenes["root"])
    assert r.returncode in (0, 1), r.stderr
    assert re.search(
        r"with the default, WP OIB-RRT \(first_tree=connect, informed_cost=planner\), for 300 iterations", r.stderr
    )
    assert "planner     WP OIB-RRT on alpha" in r.stdout
