import json
import os
import signal
import sqlite3
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from oracles import wait_for

from oirrt3d.benchmark.config import ConfigError, load_config
from oirrt3d.benchmark.database import RUN_COLUMNS, DatabaseError, load_run, open_database
from oirrt3d.benchmark.report import median_ratio_interval, read_experiment, run_median, write_report
from oirrt3d.benchmark.runner import run_benchmark
from oirrt3d.loader import load_scene
from oirrt3d.planners import DEFAULT, RIGID_BODY_DEFAULT
from oirrt3d.problem import verify_path

SMALL = """
name = "small"
time_limit = 1.0
runs = 3
seed = 1
progress_interval = 0.05
scenes = ["default", "ground.toml"]
[[planners]]
planner = "ib-rrt"
optimiser = "shortcut"
[[planners]]
planner = "i-rrt-star"
name = "I-RRT* (radius)"
[[planners]]
planner = "ompl:InformedRRTstar"
"""


@pytest.fixture
def small(tmp_path):
    (tmp_path / "ground.toml").write_text((load_scene("ground").path).read_text())
    (tmp_path / "meshes").symlink_to(load_scene("ground").path.parent / "meshes")
    path = tmp_path / "small.toml"
    path.write_text(SMALL)
    return path


def counts(db):
    conn = sqlite3.connect(db)
    try:
        rows = conn.execute("SELECT experimentid, plannerid, run_index FROM runs").fetchall()
        orphans = conn.execute("SELECT COUNT(*) FROM progress WHERE runid NOT IN (SELECT id FROM runs)").fetchone()[0]
        return rows, orphans
    finally:
        conn.close()


@pytest.mark.slow
def test_small_benchmark_end_to_end(small, tmp_path):
    config = load_config(small)
    assert [p.name for p in config.planners] == ["RS OIB-RRT", "I-RRT* (radius)", "InformedRRTstar"]
    db = tmp_path / "results.db"
    result = run_benchmark(config, str(db), workers=2, quiet=True)
    assert result == {"runs": 18, "done": 18, "failed": 0}
    rows, orphans = counts(db)
    assert len(rows) == 18 and len(set(rows)) == 18 and orphans == 0
    conn = open_database(db)
    cols = [r[1] for r in conn.execute("PRAGMA table_info(runs)")]
    assert cols[:3] == ["id", "experimentid", "plannerid"] and all(n in cols for n, _ in RUN_COLUMNS)
    assert [r[1] for r in conn.execute("PRAGMA table_info(progress)")][:2] == ["runid", "time"]
    assert conn.execute("SELECT COUNT(*) FROM enums WHERE name = 'status'").fetchone()[0] == 10
    assert conn.execute("SELECT COUNT(*) FROM experiments").fetchone()[0] == 2
    # every run solved, was re-checked, and its stored path really is valid and of its stored cost
    for run_id, solved, correct, cost in conn.execute("SELECT id, solved, correct_solution, best_cost FROM runs"):
        assert solved == 1 and correct == 1
        run = load_run(conn, run_id)
        scene = load_scene("default") if run["scene"] == "default" else load_scene(run["scene"])
        assert verify_path(scene.problem, run["path"])
        assert abs(scene.space.path_length(run["path"]) - cost) < 1e-9
        assert run["trace"][-1][1] == pytest.approx(cost)
    # seeds are derived per run and stored
    seeds = [r[0] for r in conn.execute("SELECT seed FROM runs")]
    assert len(set(seeds)) == 18
    # progress is sampled at the interval
    times = [r[0] for r in conn.execute("SELECT time FROM progress WHERE runid = 1 ORDER BY time")]
    grid = [round(0.05 * k, 9) for k in range(1, 21)]
    assert set(grid) <= set(round(t, 9) for t in times)
    conn.close()
    # Planner Arena's own reader sees the experiments, planners, attributes and progress
    from plannerarena.database import load_database

    pa = load_database(str(db))
    assert pa["problem_names"] == ["small: default", "small: ground"]
    assert {"time", "best cost", "solved", "status", "correct solution"} <= set(pa["attributes"])
    assert pa["runs"].height == 18 and pa["progress"].height > 18 * 19
    assert set(pa["runs"]["planner"].cast(str).to_list()) == {"RS OIB-RRT", "I-RRT* (radius)", "InformedRRTstar"}
    # a second run of the same command finds everything done
    assert run_benchmark(config, str(db), workers=2, quiet=True)["runs"] == 0
    # the report
    out = tmp_path / "report"
    files = write_report(db, out)
    names = {f.name for f in files}
    assert {"small-default-convergence.png", "small-ground-median.png", "summary.md", "summary.csv"} <= names
    text = (out / "summary.md").read_text()
    assert "Ranking at 1 s (most runs solved, then median cost)" in text and "InformedRRTstar" in text
    assert (out / "small-default-convergence.png").stat().st_size > 20000


@pytest.mark.slow
def test_a_killed_benchmark_resumes_exactly(small, tmp_path):
    db = tmp_path / "r.db"
    cmd = [sys.executable, "-m", "oirrt3d", "bench", str(small), "--db", str(db), "--workers", "2", "--runs", "4"]
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True)
    deadline = time.time() + 120
    while time.time() < deadline:
        time.sleep(0.3)
        if db.exists():
            try:
                if len(counts(db)[0]) >= 5:
                    break
            except sqlite3.OperationalError:
                pass
    os.killpg(proc.pid, signal.SIGKILL)
    proc.wait()
    done, orphans = counts(db)
    assert 5 <= len(done) < 24 and orphans == 0
    out = subprocess.run(cmd, capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stderr
    rows, orphans = counts(db)
    assert len(rows) == 24 and len(set(rows)) == 24 and orphans == 0
    assert f"{24 - len(done)} runs done now" in out.stdout


def test_a_planner_added_later_joins_the_database(tmp_path):
    """A config with more planners (the same name, seed, limit and interval) runs only the new
    planner's runs into an existing database and leaves the stored runs as they were."""
    head = 'name = "grow"\ntime_limit = 0.3\nruns = 2\nseed = 3\nprogress_interval = 0.1\nscenes = ["default"]\n'
    first = '[[planners]]\nplanner = "ib-rrt"\n'
    second = '[[planners]]\nplanner = "ib-rrt"\noptimiser = "pruning"\n'
    (tmp_path / "one.toml").write_text(head + first)
    (tmp_path / "two.toml").write_text(head + first + second)
    db = str(tmp_path / "g.db")
    assert run_benchmark(load_config(tmp_path / "one.toml"), db, workers=1, quiet=True)["done"] == 2
    query = "SELECT c.name, r.run_index, r.seed, r.best_cost FROM runs r JOIN plannerConfigs c ON r.plannerid = c.id"
    conn = sqlite3.connect(db)
    before = sorted(conn.execute(query).fetchall())
    conn.close()
    two = load_config(tmp_path / "two.toml")
    assert run_benchmark(two, db, workers=1, quiet=True) == {"runs": 2, "done": 2, "failed": 0}
    conn = sqlite3.connect(db)
    after = sorted(conn.execute(query).fetchall())
    conn.close()
    assert [r for r in after if r[0] == "IB-RRT"] == before
    added = [r for r in after if r[0] == "PP OIB-RRT"]
    assert [(r[1], r[2]) for r in added] == [(i, two.run_seed("default", "PP OIB-RRT", i)) for i in range(2)]


@pytest.mark.slow
def test_dask_local_cluster(small, tmp_path):
    pytest.importorskip("dask.distributed")
    from dask.distributed import LocalCluster

    config = load_config(small, runs=1, time_limit=0.5)
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None) as cluster:
        result = run_benchmark(config, str(tmp_path / "d.db"), scheduler=cluster.scheduler_address, quiet=True)
    assert result["done"] == 6 and result["failed"] == 0
    rows, _ = counts(tmp_path / "d.db")
    assert len(rows) == 6


def test_an_ompl_crash_is_recorded(small, tmp_path, monkeypatch):
    config = load_config(small, runs=1, time_limit=0.3)
    bad = type(config.planners[2])("ompl:RRTstar", None, "broken", {"no_such_option": 1.0})
    config = type(config)(config.name, 0.3, 1, 1, 0.05, config.scenes[:1], (bad,), config.source)
    result = run_benchmark(config, str(tmp_path / "c.db"), workers=1, quiet=True)
    assert result["failed"] == 1
    conn = sqlite3.connect(tmp_path / "c.db")
    status, error = conn.execute("SELECT r.status, p.error FROM runs r JOIN paths p ON p.runid = r.id").fetchone()
    assert status == 7 and "no_such_option" in error
    (counted,) = read_experiment(conn, 1)
    assert counted.name == "broken" and counted.crashed == 0 and np.isinf(counted.costs(np.array([0.3]))).all()
    assert read_experiment(conn, 1, completed_only=True) == []


def test_crashed_runs_can_be_left_out_and_are_then_named(small, tmp_path):
    config = load_config(small, runs=3, time_limit=0.2)
    config = type(config)(config.name, 0.2, 3, 1, 0.05, config.scenes[:1], config.planners[:1], config.source)
    run_benchmark(config, str(tmp_path / "m.db"), workers=1, quiet=True)
    conn = sqlite3.connect(tmp_path / "m.db")
    conn.execute("UPDATE runs SET status = 7 WHERE run_index = 1")
    (every,) = read_experiment(conn, 1)
    (completed,) = read_experiment(conn, 1, completed_only=True)
    assert len(every.traces) == 3 and every.label == "RS OIB-RRT"
    assert len(completed.traces) == 2 and completed.crashed == 1
    assert completed.label == "RS OIB-RRT (2 of 3 runs: 1 crashed)"
    assert completed.traces == [every.traces[0], every.traces[2]]


HEAD = "time_limit = 1\nruns = 1\nscenes = ['default']\n"
ONE = "[[planners]]\nplanner = 'ib-rrt'\n"


@pytest.mark.parametrize(
    "text, message",
    [
        ("runs = 1\nscenes = ['default']\n" + ONE, "time_limit: missing required key"),
        (HEAD.replace("= 1\n", "= -1\n", 1) + ONE, "time_limit: expected a positive"),
        (HEAD.replace("runs = 1", "runs = 1.5") + ONE, "runs: expected a positive integer"),
        (HEAD.replace("default", "nowhere") + ONE, r"scenes\[0\]"),
        (HEAD + ONE.replace("ib-rrt", "rrt"), r"planners\[0\]\.planner"),
        (HEAD + ONE.replace("ib-rrt", "ompl:Nope"), r"planners\[0\]\.planner: expected ompl"),
        (HEAD + ONE + "optimiser = 'x'\n", r"planners\[0\]\.optimiser"),
        (
            HEAD + ONE.replace("ib-rrt", "default") + "optimiser = 'shortcut'\n",
            r"planners\[0\]\.optimiser: the default",
        ),
        (HEAD + ONE.replace("ib-rrt", "default") + "options = { k = 3 }\n", r"planners\[0\]: k: IB-RRT"),
        (HEAD + ONE + ONE, "two planners are named"),
        (HEAD + ONE + "options = { k = 3 }\n", r"planners\[0\]: k: IB-RRT"),
        (
            HEAD + ONE + "optimiser = 'shortcut'\noptimiser_options = { budget_scale = 0 }\n",
            r"planners\[0\]: budget_scale: expected a positive number",
        ),
        (
            HEAD + ONE + "optimiser = 'gradient'\noptimiser_options = { waypoints = 2 }\n",
            r"planners\[0\]: waypoints: expected a whole number",
        ),
        (HEAD + "extra = 1\n" + ONE, "extra: unknown key"),
        ("time_limit = [1\n", "malformed TOML"),
    ],
)
def test_bad_benchmark_files(tmp_path, text, message):
    path = tmp_path / "b.toml"
    path.write_text(text)
    with pytest.raises(ConfigError, match=message) as info:
        load_config(path)
    assert str(path) in str(info.value)


def test_bad_databases_and_cli_errors(small, tmp_path):
    junk = tmp_path / "junk.db"
    junk.write_text("this is not sqlite" * 100)
    with pytest.raises(DatabaseError, match="not an SQLite database"):
        open_database(junk)
    other = tmp_path / "other.db"
    sqlite3.connect(other).execute("CREATE TABLE stuff (x)").connection.commit()
    with pytest.raises(DatabaseError, match="not a Planner Arena results database"):
        open_database(other)
    # a resumed benchmark with another time limit is refused, and the database is left as it was
    db = tmp_path / "r.db"
    run_benchmark(load_config(small, runs=1, time_limit=0.3), str(db), workers=2, quiet=True)
    before = db.read_bytes()
    with pytest.raises(DatabaseError, match="another time limit"):
        run_benchmark(load_config(small, runs=1, time_limit=0.6), str(db), workers=2, quiet=True)
    assert db.read_bytes() == before
    for args, word in [
        (["bench", str(tmp_path / "none.toml"), "--db", str(db)], "no such benchmark file"),
        (["bench", str(small), "--db", str(junk)], "not an SQLite database"),
        (["bench", str(small), "--db", str(db), "--workers", "0"], "--workers"),
        (["report", str(tmp_path / "none.db"), "--out", str(tmp_path / "o")], "no such results database"),
        (["report", str(db), "--out", str(tmp_path / "o"), "--times", "x"], "--times"),
    ]:
        r = subprocess.run([sys.executable, "-m", "oirrt3d", *args], capture_output=True, text=True, timeout=120)
        assert r.returncode == 2 and word in r.stderr and r.stderr.count("\n") == 1, (args, r.stderr)
    assert json.loads(json.dumps(load_run(open_database(db), 1)))["solved"] == 1


@pytest.mark.slow
def test_each_ompl_planner_solves_and_is_rechecked(tmp_path):
    pytest.importorskip("ompl")
    text = "time_limit = 0.5\nruns = 1\nscenes = ['default']\n"
    for cls in ("InformedRRTstar", "RRTstar", "BITstar", "AORRTC", "RRTConnect", "RRT"):
        text += f"[[planners]]\nplanner = 'ompl:{cls}'\n"
    path = tmp_path / "o.toml"
    path.write_text(text)
    db = tmp_path / "o.db"
    result = run_benchmark(load_config(path), str(db), workers=2, quiet=True)
    assert result == {"runs": 6, "done": 6, "failed": 0}
    conn = sqlite3.connect(db)
    rows = conn.execute(
        "SELECT c.name, r.solved, r.correct_solution, r.edge_collision_checks FROM runs r"
        " JOIN plannerConfigs c ON c.id = r.plannerid"
    ).fetchall()
    assert len(rows) == 6
    for name, solved, correct, checks in rows:
        assert solved == 1 and correct == 1 and checks > 0, name


def test_the_ompl_harness_counts_each_runs_own_checks(tmp_path):
    """A worker may run several OMPL jobs on one cached scene (benchmarks/first_solution.py
    does): each record must count its own checks, not the scene checker's running total."""
    pytest.importorskip("ompl")
    code = """
import json
from oirrt3d.benchmark.config import PlannerEntry
from oirrt3d.benchmark.ompl_harness import run_ompl
from oirrt3d.benchmark.runner import Job, scene_for
entry = PlannerEntry("ompl:RRT", None, "RRT", options={"goal_bias": 0.05})
stats = scene_for("windows").problem.checker.stats
out = []
for seed in (1, 2):
    before = stats.motion_checks
    record = run_ompl(Job("windows", "windows", entry, seed, seed, 5.0, 10.0))
    out.append([record.values["edge_collision_checks"], stats.motion_checks - before, record.status])
print(json.dumps(out))
"""
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    runs = json.loads(r.stdout.strip().splitlines()[-1])
    for own, delta, _ in runs:
        assert own == delta > 0


def test_median_ratio_interval():
    rng = np.random.default_rng(0)
    b = rng.lognormal(0.0, 0.5, 30)
    lo, hi = median_ratio_interval(2.0 * b, b, np.random.default_rng(1))
    assert 1.0 < lo < 2.0 < hi  # resampled separately, so it spreads around the true 2
    assert (lo, hi) == median_ratio_interval(2.0 * b, b, np.random.default_rng(1))  # seeded
    lo, hi = median_ratio_interval(b, b.copy(), np.random.default_rng(2))
    assert lo < 1.0 < hi  # the same runs cannot be told apart
    # more than half without a path: the resampled median is often inf, so the interval is open above
    a = np.where(np.arange(30) < 14, np.inf, b)
    assert median_ratio_interval(a, b, np.random.default_rng(3))[1] == np.inf
    assert all(np.isnan(median_ratio_interval(np.full(5, np.inf), np.full(5, np.inf), np.random.default_rng(4))))


def test_vs_ompl_sets_the_named_configuration_against_ompls(small, tmp_path):
    config = load_config(small)
    config = type(config)(config.name, 0.3, 2, 1, 0.05, config.scenes[:1], config.planners, config.source)
    db = tmp_path / "v.db"
    run_benchmark(config, str(db), workers=1, quiet=True)
    script = [sys.executable, "benchmarks/vs_ompl.py", str(db), "--config", str(small), "--times", "0.3"]
    root = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))

    def table(*extra: str) -> list[list[str]]:
        r = subprocess.run(script + list(extra), capture_output=True, text=True, cwd=root)
        assert r.returncode == 0, r.stderr
        rows = [line.strip("|").split("|") for line in r.stdout.splitlines() if line.startswith("| default")]
        return [[c.strip() for c in row] for row in rows]

    conn = sqlite3.connect(db)
    costs = {p.name: float(run_median(p.costs_by(0.3))) for p in read_experiment(conn, 1)}  # vs_ompl.py's median
    conn.close()
    ours = min(("RS OIB-RRT", "I-RRT* (radius)"), key=lambda name: (costs[name], name))
    other = ({"RS OIB-RRT", "I-RRT* (radius)"} - {ours}).pop()
    median, solved = table()
    assert f"({ours})" in median[2] and "(InformedRRTstar)" in median[3] and f"({ours})" in solved[1]
    median, solved = table("--ours", other)
    assert f"({other})" in median[2] and f"({other})" in solved[1] and "(InformedRRTstar)" in median[3]
    r = subprocess.run(script + ["--ours", "BITstar"], capture_output=True, text=True, cwd=root)
    assert r.returncode == 2 and "--ours: 'BITstar' is not one of our planners" in r.stderr.splitlines()[-1]


def test_the_shipped_studies_load_and_run_the_defaults_they_name():
    """Every study in benchmarks/ is a valid benchmark file, and the shipped defaults are among
    what they ran: change a default and this fails until the studies are run with the new one."""
    studies = sorted((Path(__file__).parent.parent / "benchmarks").glob("*.toml"))
    named = {DEFAULT.name: 0, RIGID_BODY_DEFAULT.name: 0}
    assert len(studies) >= 5
    for path in studies:
        config = load_config(path)
        for entry in config.planners:
            for default in (DEFAULT, RIGID_BODY_DEFAULT):
                ran = (entry.planner, entry.optimiser, entry.options, entry.optimiser_options)
                if ran == (default.planner, default.optimiser, default.options, default.optimiser_options):
                    named[default.name] += 1
    assert min(named.values()) >= 1 and sum(named.values()) >= 3, named


OURS = """
name = "ours"
time_limit = {time}
runs = {runs}
seed = 1
scenes = ["default"]
[[planners]]
planner = "ib-rrt"
"""


def bench_cmd(config, db, *extra):
    return [sys.executable, "-m", "oirrt3d", "bench", str(config), "--db", str(db), *extra]


def stored_runs(db) -> int:
    try:
        return len(counts(db)[0])
    except sqlite3.Error:
        return 0


@pytest.mark.slow
def test_a_second_bench_on_a_database_in_use_says_so_and_stores_nothing_twice(tmp_path):
    config = tmp_path / "ours.toml"
    config.write_text(OURS.format(time=0.4, runs=12))
    db = tmp_path / "r.db"
    first = subprocess.Popen(bench_cmd(config, db, "--workers", "1"), stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    try:
        assert wait_for(lambda: stored_runs(db) >= 1), "the first bench stored no run"
        second = subprocess.run(bench_cmd(config, db, "--workers", "1"), capture_output=True, text=True, timeout=300)
        assert first.poll() is None, "the first bench ended before the second started: make it longer"
        assert second.returncode == 2, second.stderr
        assert "another oirrt3d bench is writing this database" in second.stderr and second.stderr.count("\n") == 1
        assert str(db) in second.stderr and "Traceback" not in second.stderr
    finally:
        out, err = first.communicate(timeout=300)
    assert first.returncode == 0, err
    rows, orphans = counts(db)
    assert len(rows) == 12 and len(set(rows)) == 12 and orphans == 0
    conn = sqlite3.connect(db)
    assert conn.execute("SELECT COUNT(*), COUNT(DISTINCT name) FROM experiments").fetchone() == (1, 1)
    conn.close()


def test_two_writers_that_meet_share_the_experiment_and_store_a_run_once(tmp_path):
    """Without the benchmark's lock (a file system that does not honour it), the unique indexes
    keep one experiment, one planner row and one copy of each run."""
    from oirrt3d.benchmark.database import RunRecord, ensure_experiment, ensure_planner, insert_run

    path = tmp_path / "ours.toml"
    path.write_text(OURS.format(time=0.4, runs=2))
    config = load_config(path)
    db = tmp_path / "r.db"
    one, two = open_database(db), open_database(db)
    ids = [
        (ensure_experiment(c, config, "default", "default", 3, "v"), ensure_planner(c, "IB-RRT", "{}"))
        for c in (one, two)
    ]
    assert ids[0] == ids[1]
    record = RunRecord("default", "IB-RRT", 0, 7, 6, {"time": 0.1, "solved": True}, [(0.1, 1.0, 1.0, 5)], None, [], [])
    assert insert_run(one, *ids[0], record) is not None
    assert insert_run(two, *ids[1], record) is None  # stored already: nothing written
    rows, orphans = counts(db)
    assert rows == [(ids[0][0], ids[0][1], 0)] and orphans == 0
    assert one.execute("SELECT runcount FROM experiments").fetchone() == (1,)


def damage(db: Path, where: str) -> None:
    """Overwrite one page of an SQLite file with junk: a middle page or the last."""
    data = bytearray(db.read_bytes())
    page = int.from_bytes(data[16:18], "big")
    pages = len(data) // page
    index = pages // 2 if where == "middle" else pages - 1
    data[index * page : (index + 1) * page] = bytes(range(256)) * (page // 256)
    db.write_bytes(bytes(data))


@pytest.mark.parametrize("where", ["middle", "last"])
def test_a_damaged_database_is_one_line_and_exit_2_before_any_run(tmp_path, where):
    config = tmp_path / "ours.toml"
    config.write_text(OURS.format(time=0.2, runs=6))
    db = tmp_path / "r.db"
    run_benchmark(load_config(config), str(db), workers=1, quiet=True)
    damage(db, where)
    before = db.read_bytes()
    config.write_text(OURS.format(time=0.2, runs=60))
    for args in (
        bench_cmd(config, db),
        [sys.executable, "-m", "oirrt3d", "report", str(db), "--out", str(tmp_path / "o")],
    ):
        r = subprocess.run(args, capture_output=True, text=True, timeout=120)
        assert r.returncode == 2 and r.stderr.count("\n") == 1 and "Traceback" not in r.stderr, r.stderr
        assert str(db) in r.stderr and ("damaged" in r.stderr or "not an SQLite" in r.stderr), r.stderr
    assert db.read_bytes() == before


def alive(pid: int) -> bool:
    """Is ``pid`` a live process (not gone, not a zombie)?"""
    try:
        return Path(f"/proc/{pid}/stat").read_text().split(")")[-1].split()[0] != "Z"
    except OSError:
        return False


def children(pid: int) -> list[int]:
    found = []
    for task in Path(f"/proc/{pid}/task").glob("*"):
        try:
            found += [int(c) for c in (task / "children").read_text().split()]
        except OSError:
            pass
    return found


@pytest.mark.slow
def test_workers_of_a_killed_bench_exit_with_it(tmp_path):
    config = tmp_path / "ours.toml"
    config.write_text(OURS.format(time=30.0, runs=4))
    proc = subprocess.Popen(bench_cmd(config, tmp_path / "r.db", "--workers", "2"), stdout=subprocess.DEVNULL,
                            stderr=subprocess.DEVNULL)  # fmt: skip
    try:
        assert wait_for(lambda: len(children(proc.pid)) >= 2), "the bench started no workers"
        workers = children(proc.pid)
        os.kill(proc.pid, signal.SIGKILL)  # the parent alone, as a crash or the OOM killer would
        proc.wait()
        assert wait_for(lambda: not any(alive(w) for w in workers), timeout=60), "workers outlived their bench"
    finally:
        for w in children(proc.pid):
            os.kill(w, signal.SIGKILL)


def test_runs_on_a_threaded_dask_worker_recheck_on_their_own_checker(tmp_path):
    """Dask's workers run tasks in several threads: a run's re-check must not use the cached
    scene's checker, which another run may be using at the same moment."""
    pytest.importorskip("dask.distributed")
    from dask.distributed import LocalCluster

    from oirrt3d.benchmark import runner

    config = tmp_path / "ours.toml"
    config.write_text(OURS.format(time=0.3, runs=6))
    db = tmp_path / "r.db"
    with LocalCluster(n_workers=1, threads_per_worker=2, processes=False, dashboard_address=None) as cluster:
        run_benchmark(load_config(config), str(db), scheduler=cluster.scheduler_address, quiet=True)
        used = runner._SCENES["default"].checker.stats.snapshot()
        loaded = load_scene("default").checker.stats.snapshot()  # loading checks the start and goal
        for key in ("state_checks", "motion_checks"):
            assert used[key] == loaded[key], f"a run used the shared checker ({key})"
    conn = sqlite3.connect(db)
    assert conn.execute("SELECT COUNT(*), SUM(correct_solution) FROM runs WHERE solved = 1").fetchone() == (6, 6)
    conn.close()


def test_the_default_planner_resolves_per_robot_kind_and_is_stored_so(tmp_path):
    config = tmp_path / "defaults.toml"
    config.write_text(
        "time_limit = 0.5\nruns = 1\nseed = 2\nscenes = ['default', 'parking_forward']\n"
        "[[planners]]\nplanner = 'default'\n[[planners]]\nplanner = 'default'\nname = 'default, prune'\n"
        "options = { step_size = 4.0 }\n"
    )
    loaded = load_config(config)
    assert [p.name for p in loaded.planners] == ["default", "default, prune"]
    db = tmp_path / "d.db"
    assert run_benchmark(loaded, str(db), workers=1, quiet=True)["done"] == 4
    conn = sqlite3.connect(db)
    try:
        rows = conn.execute(
            "SELECT e.name, c.name, c.settings FROM runs r JOIN experiments e ON r.experimentid = e.id "
            "JOIN plannerConfigs c ON r.plannerid = c.id"
        ).fetchall()
    finally:
        conn.close()
    settings = {(scene.split(": ")[-1], name): text for scene, name, text in rows}
    assert len(settings) == 4
    # each run stores what the default resolved to on its scene: the R^3 default, the one-way car's
    from oirrt3d.planners import DEFAULT, ONE_WAY_DEFAULT

    point, car = settings[("default", "default")], settings[("parking_forward", "default")]
    assert "optimiser = wrapping" in point and "option.first_tree = connect" in point
    assert f"default = {DEFAULT.name}" in point
    assert "optimiser = shortcut" in car and "first_tree" not in car and f"default = {ONE_WAY_DEFAULT.name}" in car
    assert "option.step_size = 4.0" in settings[("parking_forward", "default, prune")]
