"""Benchmark results in SQLite, in OMPL's Planner Arena schema.

The tables ``experiments``, ``plannerConfigs``, ``enums``, ``runs`` and ``progress`` follow the
schema OMPL's ``ompl_benchmark_statistics`` writes, so Planner Arena opens our results next to
OMPL's own: one experiment per scene, one planner configuration per planner entry, one run row per
run (``id, experimentid, plannerid`` first, then the attributes Planner Arena plots), and progress
rows (``runid, time`` first) sampled at the benchmark's interval. One extra table, ``paths``,
keeps each run's path and exact cost traces for reports and replay; Planner Arena ignores it.

Each run is written in one transaction, together with its progress rows and path, so a benchmark
killed at any moment leaves only whole runs; a unique index on (experiment, planner, run index)
makes a resumed benchmark skip what is there.

Concurrency: any number of readers (``report``, ``view --run``) may open a database while one
benchmark writes it. A second benchmark on the same file is refused (:func:`lock_for_writing`,
:class:`DatabaseInUse`); and should two writers meet anyway (a lock that a network file system
does not honour), unique indexes on experiment names, planner settings and runs, with
insert-or-ignore and a 30 s busy timeout, make them store each run at most once.
"""

from __future__ import annotations

import json
import math
import platform
import socket
import sqlite3
import time
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path

STATUS = [
    "Unknown status",
    "Invalid start",
    "Invalid goal",
    "Unrecognized goal type",
    "Timeout",
    "Approximate solution",
    "Exact solution",
    "Crash",
    "Abort",
    "Infeasible",
]
TIMEOUT, EXACT, CRASH = 4, 6, 7

RUN_COLUMNS = [
    ("run_index", "INTEGER"),
    ("seed", "INTEGER"),
    ("time", "REAL"),
    ("memory", "REAL"),
    ("status", "ENUM"),
    ("solved", "BOOLEAN"),
    ("approximate_solution", "BOOLEAN"),
    ("correct_solution", "BOOLEAN"),
    ("solution_length", "REAL"),
    ("solution_segments", "INTEGER"),
    ("best_cost", "REAL"),
    ("first_solution_time", "REAL"),
    ("iterations", "INTEGER"),
    ("graph_states", "INTEGER"),
    ("trees", "INTEGER"),
    ("state_collision_checks", "INTEGER"),
    ("edge_collision_checks", "INTEGER"),
    ("collision_checking_time", "REAL"),
    ("fcl_time", "REAL"),
    ("optimiser_calls", "INTEGER"),
    ("optimiser_time", "REAL"),
    ("simplification_time", "REAL"),
]
PROGRESS_COLUMNS = [("best_cost", "REAL"), ("raw_cost", "REAL"), ("iterations", "INTEGER")]

SCHEMA = f"""
CREATE TABLE IF NOT EXISTS experiments (id INTEGER PRIMARY KEY AUTOINCREMENT, name VARCHAR(512),
  totaltime REAL, timelimit REAL, memorylimit REAL, runcount INTEGER, version VARCHAR(128),
  hostname VARCHAR(1024), cpuinfo TEXT, date DATETIME, seed VARCHAR(24), setup TEXT,
  scene VARCHAR(512), dimension INTEGER);
CREATE TABLE IF NOT EXISTS plannerConfigs (id INTEGER PRIMARY KEY AUTOINCREMENT,
  name VARCHAR(512) NOT NULL, settings TEXT);
CREATE TABLE IF NOT EXISTS enums (name VARCHAR(512), value INTEGER, description TEXT,
  PRIMARY KEY (name, value));
CREATE TABLE IF NOT EXISTS runs (id INTEGER PRIMARY KEY AUTOINCREMENT, experimentid INTEGER,
  plannerid INTEGER, {", ".join(f"{n} {t}" for n, t in RUN_COLUMNS)},
  FOREIGN KEY (experimentid) REFERENCES experiments(id) ON DELETE CASCADE,
  FOREIGN KEY (plannerid) REFERENCES plannerConfigs(id) ON DELETE CASCADE);
CREATE UNIQUE INDEX IF NOT EXISTS runs_unique ON runs (experimentid, plannerid, run_index);
CREATE UNIQUE INDEX IF NOT EXISTS experiments_unique ON experiments (name);
CREATE UNIQUE INDEX IF NOT EXISTS planners_unique ON plannerConfigs (name, settings);
CREATE TABLE IF NOT EXISTS progress (runid INTEGER, time REAL, {", ".join(f"{n} {t}" for n, t in PROGRESS_COLUMNS)},
  PRIMARY KEY (runid, time), FOREIGN KEY (runid) REFERENCES runs(id) ON DELETE CASCADE);
CREATE TABLE IF NOT EXISTS paths (runid INTEGER PRIMARY KEY, path TEXT, trace TEXT, raw_trace TEXT,
  error TEXT, FOREIGN KEY (runid) REFERENCES runs(id) ON DELETE CASCADE);
"""


class DatabaseError(ValueError):
    """A results file that cannot be used; the message names the file."""


class DatabaseInUse(DatabaseError):
    """Another benchmark is writing the database."""


def lock_for_writing(path: str | Path):
    """Hold the right to run a benchmark into ``path`` until the returned file is closed.

    An advisory ``flock`` on the database file itself (SQLite's own locks are POSIX record locks,
    which Linux keeps apart from it); it ends with the process, however it ends. Raises
    :class:`DatabaseInUse` when another process holds it.
    """
    import fcntl

    handle = open(path, "rb")  # noqa: SIM115  # held open for the lock's lifetime by the caller
    try:
        fcntl.flock(handle.fileno(), fcntl.LOCK_EX | fcntl.LOCK_NB)
    except BlockingIOError:
        handle.close()
        raise DatabaseInUse(
            f"{path}: another oirrt3d bench is writing this database; wait for it to finish or use another --db"
        ) from None
    return handle


@dataclass(frozen=True)
class RunRecord:
    """One finished run, as the workers return it.

    Attributes
    ----------
    experiment, planner : str
        Scene label and planner display name.
    run_index, seed : int
    status : int
        Index into :data:`STATUS` (6 exact solution, 4 timeout, 7 crash).
    values : dict
        Run attributes by :data:`RUN_COLUMNS` name (missing ones are NULL).
    progress : list of (time, best_cost, raw_cost, iterations)
    path : list of n-lists or None
    trace, raw_trace : list of [seconds, cost]
    error : str or None
    """

    experiment: str
    planner: str
    run_index: int
    seed: int
    status: int
    values: dict
    progress: list
    path: list | None
    trace: list
    raw_trace: list
    error: str | None = None


def _finite(x):
    return None if isinstance(x, float) and not math.isfinite(x) else x


def _row_id(cursor: sqlite3.Cursor) -> int:
    """The id of the row an INSERT just wrote."""
    if cursor.lastrowid is None:
        raise DatabaseError("an insert wrote no row")
    return int(cursor.lastrowid)


def open_database(path: str | Path) -> sqlite3.Connection:
    """Open (or create) a results database, checked whole (``PRAGMA quick_check``) before use.

    Raises
    ------
    DatabaseError
        Naming the file: not an SQLite database, another tool's, or damaged.
    """
    path = Path(path)
    if path.exists() and path.is_dir():
        raise DatabaseError(f"{path}: is a folder, expected a database file")
    try:
        conn = sqlite3.connect(path, timeout=30.0)
        conn.execute("PRAGMA foreign_keys = ON")
        tables = {r[0] for r in conn.execute("SELECT name FROM sqlite_master WHERE type='table'")}
        problems = [r[0] for r in conn.execute("PRAGMA quick_check")]
    except sqlite3.DatabaseError as exc:
        raise DatabaseError(f"{path}: not an SQLite database or damaged ({exc})") from None
    if problems != ["ok"]:
        conn.close()
        raise DatabaseError(
            f"{path}: the database is damaged ({' '.join(problems[0].split())}); restore it from a copy or use"
            " a new --db"
        )
    if tables and not {"experiments", "plannerConfigs", "runs", "progress"} <= tables:
        raise DatabaseError(f"{path}: an SQLite database, but not a Planner Arena results database")
    with database_errors(path):
        if "runs" in tables:
            have = {r[1] for r in conn.execute("PRAGMA table_info(runs)")}
            missing = [n for n, _ in RUN_COLUMNS if n not in have]
            if missing:
                raise DatabaseError(f"{path}: a results database from another tool (runs lacks {missing[0]})")
        with conn:
            try:
                conn.executescript(SCHEMA)
            except sqlite3.IntegrityError:
                raise DatabaseError(
                    f"{path}: holds experiments or planner configurations stored twice (by two benchmarks"
                    " that ran at once before oirrt3d 0.4); copy the runs you need into a new --db"
                ) from None
            conn.executemany(
                "INSERT OR IGNORE INTO enums (name, value, description) VALUES ('status', ?, ?)",
                list(enumerate(STATUS)),
            )
    return conn


@contextmanager
def database_errors(path: str | Path) -> Iterator[None]:
    """Turn SQLite's errors inside the block into a :class:`DatabaseError` naming ``path``."""
    try:
        yield
    except sqlite3.OperationalError as exc:
        if "locked" in str(exc) or "busy" in str(exc):
            raise DatabaseInUse(f"{path}: the database stayed locked by another process for 30 s ({exc})") from None
        raise DatabaseError(f"{path}: cannot use the database ({exc})") from None
    except sqlite3.DatabaseError as exc:
        raise DatabaseError(f"{path}: the database is damaged or unreadable ({exc})") from None


def ensure_experiment(
    conn: sqlite3.Connection,
    config,
    scene: str,
    label: str,
    dimension: int,
    version: str,
    scene_hash: str | None = None,
) -> int:
    """The experiment row of a scene, created on first use; a resumed benchmark must match it.

    ``scene_hash`` (:attr:`oirrt3d.scene.Scene.content_hash`) is stored in ``setup`` so that a
    replay or a report can tell when the scene's files changed since.
    """
    name = f"{config.name}: {label}"
    setup = json.dumps({"benchmark": config.source, "fingerprint": config.fingerprint(), "scene_hash": scene_hash})
    if conn.execute("SELECT id FROM experiments WHERE name = ?", (name,)).fetchone() is None:
        with conn:  # insert-or-ignore, then read: two writers that meet here share one row
            conn.execute(
                "INSERT INTO experiments (name, totaltime, timelimit, memorylimit, runcount, version, hostname,"
                " cpuinfo, date, seed, setup, scene, dimension) VALUES (?, 0, ?, 0, ?, ?, ?, ?, ?, ?, ?, ?, ?)"
                " ON CONFLICT (name) DO NOTHING",
                (
                    name,
                    config.time_limit,
                    config.runs,
                    version,
                    socket.gethostname(),
                    f"{platform.processor() or platform.machine()}",
                    time.strftime("%Y-%m-%d %H:%M:%S"),
                    str(config.seed),
                    setup,
                    scene,
                    dimension,
                ),
            )
    row_id, stored_setup = conn.execute("SELECT id, setup FROM experiments WHERE name = ?", (name,)).fetchone()
    stored = json.loads(stored_setup or "{}").get("fingerprint")
    if stored != config.fingerprint():
        raise DatabaseError(
            f"experiment {name!r} in the database was run with another time limit, seed or progress "
            "interval; use a new database file"
        )
    return int(row_id)


class ConfigurationClash(DatabaseError):
    """A planner entry whose name the database holds already with other settings."""


RESOLVED = "\n;resolved to:\n;"
"""In a resolved default's settings, where what the benchmark file gave ends and what ran begins."""


def ensure_planner(conn: sqlite3.Connection, name: str, settings: str) -> int:
    """The id of a planner configuration, created on first use.

    Reports group runs by name, so a name stored with other settings is refused
    (:class:`ConfigurationClash`, naming the entry and both settings) rather than merged; but
    ``planner = "default"`` as the same entry gave it may resolve to other settings on another
    robot kind's scene (the settings after :data:`RESOLVED`).
    """
    rows = conn.execute("SELECT id, settings FROM plannerConfigs WHERE name = ?", (name,)).fetchall()
    for row_id, stored in rows:
        if stored == settings:
            return int(row_id)
    given = settings.split(RESOLVED)[0]
    if any(RESOLVED not in stored or stored.split(RESOLVED)[0] != given for _, stored in rows) or (
        rows and RESOLVED not in settings
    ):
        stored, now = (" ".join(str(s).split()) for s in (rows[0][1], settings))
        raise ConfigurationClash(
            f"planner {name!r} is in this database already with other settings (stored: {stored}; "
            f"now: {now}); give this entry another name or use a new database"
        )
    with conn:  # as for experiments: the row is one, whoever inserts it
        conn.execute(
            "INSERT INTO plannerConfigs (name, settings) VALUES (?, ?) ON CONFLICT (name, settings) DO NOTHING",
            (name, settings),
        )
    row = conn.execute("SELECT id FROM plannerConfigs WHERE name = ? AND settings = ?", (name, settings)).fetchone()
    return int(row[0])


def done_runs(conn: sqlite3.Connection, experiment_id: int, planner_id: int) -> set[int]:
    """The run indices already stored for a planner on an experiment."""
    rows = conn.execute(
        "SELECT run_index FROM runs WHERE experimentid = ? AND plannerid = ?", (experiment_id, planner_id)
    )
    return {int(r[0]) for r in rows}


def insert_run(conn: sqlite3.Connection, experiment_id: int, planner_id: int, record: RunRecord) -> int | None:
    """Write one run with its progress and path in a single transaction; None (and nothing
    written) when the database holds that run already (another writer stored it).
    """
    values = {**record.values, "run_index": record.run_index, "seed": record.seed, "status": record.status}
    names = [n for n, _ in RUN_COLUMNS if n in values]
    with conn:
        marks = ", ".join("?" * len(names))
        cur = conn.execute(
            f"INSERT INTO runs (experimentid, plannerid, {', '.join(names)}) VALUES (?, ?, {marks})"
            " ON CONFLICT (experimentid, plannerid, run_index) DO NOTHING",
            (experiment_id, planner_id, *[_finite(values[n]) for n in names]),
        )
        if cur.rowcount == 0:
            return None
        run_id = _row_id(cur)
        conn.executemany(
            "INSERT OR IGNORE INTO progress (runid, time, best_cost, raw_cost, iterations) VALUES (?, ?, ?, ?, ?)",
            [(run_id, t, _finite(c), _finite(r), i) for t, c, r, i in record.progress],
        )
        conn.execute(
            "INSERT INTO paths (runid, path, trace, raw_trace, error) VALUES (?, ?, ?, ?, ?)",
            (run_id, json.dumps(record.path), json.dumps(record.trace), json.dumps(record.raw_trace), record.error),
        )
        conn.execute(
            "UPDATE experiments SET totaltime = totaltime + ?,"
            " runcount = (SELECT COUNT(*) FROM runs WHERE experimentid = ?) WHERE id = ?",
            (float(values.get("time") or 0.0), experiment_id, experiment_id),
        )
    return run_id


def stored_scene_hash(conn: sqlite3.Connection, experiment: str) -> tuple[str | None, str | None]:
    """``(scene path, content hash)`` an experiment was run on (None where it stored none)."""
    row = conn.execute("SELECT scene, setup FROM experiments WHERE name = ?", (experiment,)).fetchone()
    if row is None:
        return None, None
    return row[0], json.loads(row[1] or "{}").get("scene_hash")


def load_run(conn: sqlite3.Connection, run_id: int) -> dict:
    """One run's experiment, planner, path and traces (for replay)."""
    row = conn.execute(
        "SELECT e.name, e.scene, c.name, r.seed, r.solved, r.best_cost, p.path, p.trace, p.raw_trace, e.setup"
        " FROM runs r JOIN experiments e ON r.experimentid = e.id JOIN plannerConfigs c ON r.plannerid = c.id"
        " LEFT JOIN paths p ON p.runid = r.id WHERE r.id = ?",
        (run_id,),
    ).fetchone()
    if row is None:
        raise DatabaseError(f"run {run_id}: not in the database")
    keys = ("experiment", "scene", "planner", "seed", "solved", "cost", "path", "trace", "raw_trace", "setup")
    out = dict(zip(keys, row, strict=True))
    for k in ("path", "trace", "raw_trace"):
        out[k] = json.loads(out[k]) if out[k] else None
    out["scene_hash"] = json.loads(out.pop("setup") or "{}").get("scene_hash")
    return out


def scene_changed(scene: str | None, stored_hash: str | None) -> str | None:
    """A warning when the scene's files differ from those a run was stored with (None when they
    match, or when the run stored no hash).
    """
    if scene is None or stored_hash is None:
        return None
    from oirrt3d.loader import load_scene
    from oirrt3d.scene import SceneError

    try:
        now = load_scene(scene, validate=False).content_hash
    except (SceneError, OSError) as exc:
        return f"{scene}: cannot reload the scene to compare it with the stored run ({exc})"
    if now == stored_hash:
        return None
    return f"{scene}: the scene's files changed since the run was stored (stored {stored_hash[:19]}, now {now[:19]})"
