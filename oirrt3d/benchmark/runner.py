"""Running a benchmark: one fresh, seeded planner per run, on local processes or a Dask cluster."""

from __future__ import annotations

import json
import logging
import math
import os
import resource
import socket
import subprocess
import sys
import time
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from dataclasses import asdict, dataclass

import numpy as np

from oirrt3d.benchmark.config import BenchmarkConfig, PlannerEntry
from oirrt3d.benchmark.database import (
    CRASH,
    EXACT,
    TIMEOUT,
    RunRecord,
    database_errors,
    done_runs,
    ensure_experiment,
    ensure_planner,
    insert_run,
    lock_for_writing,
    open_database,
)
from oirrt3d.results import costs_at
from oirrt3d.scene import SceneError

log = logging.getLogger(__name__)

_SCENES: dict[str, object] = {}  # per worker process: loading a big mesh once is enough


def scene_for(path: str):
    """The scene of a job, loaded once per process. A scene this process cannot find is an error
    that names the worker and the path it looked for.
    """
    from oirrt3d.loader import load_scene, resolve_scene

    if path not in _SCENES:
        try:
            resolve_scene(path)
        except SceneError:
            raise SceneError(
                f"worker {worker_name()}: scene {path}: no such file here (a benchmark's scene files must exist"
                " at the same absolute path on every worker)"
            ) from None
        _SCENES[path] = load_scene(path)
    return _SCENES[path]


def worker_name() -> str:
    """Name the process running this, for messages: its Dask worker address, else host and pid."""
    try:
        from dask.distributed import get_worker

        return get_worker().address
    except (ImportError, ValueError):
        return f"{socket.gethostname()} (pid {os.getpid()})"


@dataclass(frozen=True)
class Job:
    """One run to do; small and picklable, for process pools and Dask alike."""

    scene: str
    label: str
    entry: PlannerEntry
    run_index: int
    seed: int
    time_limit: float
    progress_interval: float


def sample_progress(trace, raw_trace, iteration_samples, time_limit: float, interval: float) -> list:
    """Progress rows ``(time, best_cost, raw_cost, iterations)`` at every ``interval`` and at every
    improvement, as OMPL's benchmark samples them.
    """
    times = set(np.round(np.arange(interval, time_limit + 1e-9, interval), 9).tolist())
    times.update(round(t, 9) for t, _ in trace)
    grid = sorted(times)
    it_times = [t for t, _ in iteration_samples]
    steps = np.searchsorted(it_times, grid, side="right") - 1
    best, raw = costs_at(trace, grid), costs_at(raw_trace, grid)
    return [
        (t, float(b), float(r), iteration_samples[k][1] if k >= 0 else 0)
        for t, b, r, k in zip(grid, best, raw, steps, strict=True)
    ]


def peak_memory_mb() -> float:
    """Peak resident memory of this process, MB."""
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0


def execute(job: Job) -> RunRecord:
    """Run one job in this process (ours) or in a child process (OMPL's, which may crash)."""
    if job.entry.is_ompl:
        return execute_isolated(job)
    from oirrt3d.planners import make_planner
    from oirrt3d.problem import verify_path

    scene = scene_for(job.scene)
    e = job.entry
    planner = make_planner(scene, e.planner, e.optimiser, e.optimiser_options or None, **e.options)
    samples: list[tuple[float, int]] = []
    result = planner.solve(
        time_limit=job.time_limit,
        seed=job.seed,
        progress=lambda p: samples.append((p.elapsed, p.iterations)),
        progress_interval=job.progress_interval,
    )
    s = result.stats
    # on a clone: runs in the threads of one Dask worker share the cached scene, and a checker
    # serves one thread at a time
    checked = scene.problem.with_checker(scene.checker.clone())
    correct = bool(result.solved and verify_path(checked, result.path))
    values = {
        "time": s["time"],
        "memory": peak_memory_mb(),
        "solved": result.solved,
        "approximate_solution": False,
        "correct_solution": correct,
        "solution_length": result.cost if result.solved else None,
        "solution_segments": len(result.path) - 1 if result.path is not None else None,
        "best_cost": result.cost,
        "first_solution_time": result.first_solution_time,
        "iterations": s["iterations"],
        "graph_states": s["nodes"],
        "trees": s["trees"],
        "state_collision_checks": s["state_checks"],
        "edge_collision_checks": s["motion_checks"],
        "collision_checking_time": s["check_time"],
        "fcl_time": s["backend_time"],
        "optimiser_calls": s["optimiser_calls"],
        "optimiser_time": s["optimiser_time"],
    }
    trace, raw = [list(p) for p in result.trace], [list(p) for p in result.raw_trace]
    return RunRecord(
        job.label,
        e.name,
        job.run_index,
        job.seed,
        EXACT if result.solved else TIMEOUT,
        values,
        sample_progress(trace, raw, samples, job.time_limit, job.progress_interval),
        result.path.tolist() if result.path is not None else None,
        trace,
        raw,
    )


def execute_isolated(job: Job) -> RunRecord:
    """Run an OMPL job in a fresh Python process: a segfault there is recorded as a crash."""
    payload = json.dumps({"job": asdict(job)})
    budget = 3.0 * job.time_limit + 60.0
    try:
        proc = subprocess.run(
            [sys.executable, "-m", "oirrt3d.benchmark.ompl_harness"],
            input=payload,
            capture_output=True,
            text=True,
            timeout=budget,
        )
        if proc.returncode == 0:
            for line in reversed(proc.stdout.splitlines()):
                if line.startswith("{"):
                    return RunRecord(**json.loads(line))
        error = f"exit status {proc.returncode}: {proc.stderr.strip().splitlines()[-1] if proc.stderr.strip() else ''}"
    except subprocess.TimeoutExpired:
        error = f"no answer within {budget:.0f} s"
    return crash_record(job, error)


def crash_record(job: Job, error: str) -> RunRecord:
    """A run that ended without a result: status Crash, with the reason."""
    return RunRecord(
        job.label, job.entry.name, job.run_index, job.seed, CRASH, {"solved": False}, [], None, [], [], error
    )


def plan_jobs(config: BenchmarkConfig, conn, version: str) -> tuple[list[Job], dict]:
    """Every run the database does not hold yet, interleaved (run 0 of everything first), and the
    (experiment id, planner id) of each (scene, planner).
    """
    from oirrt3d.loader import load_scene

    ids = {}
    jobs = []
    for scene in config.scenes:
        label = config.scene_label(scene)
        loaded = load_scene(scene, validate=False)
        exp = ensure_experiment(conn, config, scene, label, loaded.dimension, version, loaded.content_hash)
        for named in config.planners:
            # planner = "default" is the scene's robot kind's, stored with what it resolved to
            entry = named.resolved(loaded.kind.default_planner())
            pid = ensure_planner(conn, entry.name, entry.settings())
            ids[(label, entry.name)] = (exp, pid)
            have = done_runs(conn, exp, pid)
            for i in range(config.runs):
                if i not in have:
                    jobs.append(
                        Job(
                            scene,
                            label,
                            entry,
                            i,
                            config.run_seed(scene, entry.name, i),
                            config.time_limit,
                            config.progress_interval,
                        )
                    )
    names = [p.name for p in config.planners]
    jobs.sort(key=lambda j: (j.run_index, config.scenes.index(j.scene), names.index(j.entry.name)))
    return jobs, ids


class ProgressBar:
    """Runs done and failed, and the time left: a tqdm bar on a terminal; elsewhere (logs, CI) a
    ``logging`` line at most every 30 s.

    The time left comes from the measured rate once a run is done; before that, from the time
    limit and the number of runs that go at once (``slots``: local workers, or a Dask
    cluster's threads).
    """

    def __init__(self, total: int, slots: int, time_limit: float, quiet: bool = False) -> None:
        from tqdm import tqdm

        self.total, self.slots, self.time_limit = total, max(slots, 1), time_limit
        self.done = self.failed = 0
        self.t0 = time.perf_counter()
        self.quiet = quiet
        self.live = not quiet and sys.stderr.isatty()
        self.bar = tqdm(total=total, unit="run", file=sys.stderr, dynamic_ncols=True, disable=not self.live)
        self._last = -math.inf

    def seconds_left(self) -> float:
        """The estimate of the time left, in seconds."""
        left = self.total - self.done
        if self.done == 0:
            return math.ceil(left / self.slots) * self.time_limit
        return (time.perf_counter() - self.t0) / self.done * left

    def update(self, failed: bool = False, final: bool = False) -> None:
        """Count one run done (``failed``: it crashed) and report when due."""
        self.done += 1
        self.failed += failed
        if self.live:
            self.bar.update(1)
            self.bar.set_postfix(failed=self.failed, refresh=False)
            if final:
                self.bar.close()
            return
        now = time.perf_counter()
        if self.quiet or not (final or now - self._last >= 30.0):
            return
        self._last = now
        log.info(
            "%d/%d runs, %d failed, about %.1f min left", self.done, self.total, self.failed, self.seconds_left() / 60
        )


def run_benchmark(
    config: BenchmarkConfig,
    db_path: str,
    workers: int | None = None,
    scheduler: str | None = None,
    quiet: bool = False,
) -> dict:
    """Run every run the database at ``db_path`` does not hold yet; return counts.

    Local execution uses ``workers`` processes (default: one per core, never more, since runs are
    timed). ``scheduler`` (``tcp://host:8786``) sends the runs to a Dask distributed cluster
    instead; results are written here as they arrive, either way.
    """
    from oirrt3d.version import __version__

    conn = open_database(db_path)
    try:
        lock = lock_for_writing(db_path)
    except BaseException:
        conn.close()
        raise
    try:
        with database_errors(db_path):
            return _run_locked(config, conn, db_path, workers, scheduler, quiet, f"oirrt3d {__version__}")
    finally:
        conn.close()
        lock.close()


def _run_locked(config: BenchmarkConfig, conn, db_path: str, workers, scheduler, quiet: bool, version: str) -> dict:
    """:func:`run_benchmark` once the database is open and locked for this process."""
    jobs, ids = plan_jobs(config, conn, version)
    cores = os.cpu_count() or 1
    workers = min(workers or cores, cores)
    bar = ProgressBar(len(jobs), workers, config.time_limit, quiet)
    counts = {"runs": len(jobs), "done": 0, "failed": 0}
    if not jobs:
        return counts

    def store(record: RunRecord) -> None:
        exp, pid = ids[(record.experiment, record.planner)]
        insert_run(conn, exp, pid, record)
        failed = record.status == CRASH
        counts["done"] += 1
        counts["failed"] += failed
        bar.update(failed, final=counts["done"] == len(jobs))

    if scheduler:
        _run_dask(jobs, scheduler, store, bar)
    elif workers == 1:
        for job in jobs:
            store(execute(job))
    else:
        with ProcessPoolExecutor(workers, initializer=exit_with_parent, initargs=(os.getpid(),)) as pool:
            pending = {pool.submit(execute, job) for job in jobs[: 2 * workers]}
            queue = iter(jobs[2 * workers :])
            while pending:
                finished, pending = wait(pending, return_when=FIRST_COMPLETED)
                for fut in finished:
                    store(fut.result())
                    nxt = next(queue, None)
                    if nxt is not None:
                        pending.add(pool.submit(execute, nxt))
    return counts


def exit_with_parent(parent: int, interval: float = 0.5) -> None:
    """Watch from a daemon thread for the process ``parent`` to end, and then end this one.

    A local worker (or the OMPL harness's process) whose benchmark was killed (SIGKILL, which
    the pool cannot see coming) would otherwise run on for nobody, holding its memory; once its
    parent is gone the system re-parents it, and :func:`os.getppid` tells.
    """
    import threading

    def watch() -> None:
        while os.getppid() == parent:
            time.sleep(interval)
        os._exit(1)

    threading.Thread(target=watch, name="oirrt3d-exit-with-parent", daemon=True).start()


def _run_dask(jobs: list[Job], scheduler: str, store, bar: ProgressBar) -> None:
    try:
        from dask.distributed import Client, as_completed
    except ImportError:
        raise ValueError("--scheduler: needs dask[distributed] (pip install 'oirrt3d[bench]')") from None
    with Client(scheduler) as client:
        bar.slots = max(1, sum(client.nthreads().values()))  # the cluster's slots, not this machine's cores
        futures = client.map(execute, jobs, pure=False)
        for fut in as_completed(futures):
            store(fut.result())
