"""OMPL's planners on our problems, side by side with ours.

The same problem in every respect that matters: the configuration space and bounds, with the
weights folded into the coordinates (OMPL works in ``y = w q``, so its Euclidean metric is our
weighted one and its path length is our cost), the same certified state and segment checks (a
Python ``MotionValidator`` subclass calling our checker), the same time limit and the same
independent re-check of the path. Each run is a fresh process (``python -m
oirrt3d.benchmark.ompl_harness``, a job as JSON on stdin, the record as JSON on stdout), so a crash
in OMPL's bindings is recorded as a crash and loses nothing else.

Traps of OMPL 2.0.1's Python bindings handled here: cost over time cannot be reported by callback,
so ``bestCost()`` is polled from a thread; solution paths are copied before anything is cleared;
every planner is set up exactly once before ``solve`` (AORRTC crashes without it, BIT* returns at
once with no solution after a second ``setup()``) and kept alive to the end of the process; the
straight start-goal segment is checked first (AORRTC reports "Invalid goal" when it is free);
states are indexed, never iterated.
"""

from __future__ import annotations

import json
import math
import sys
import threading
import time
from dataclasses import asdict
from typing import Any

import numpy as np

from oirrt3d.benchmark.config import PlannerEntry
from oirrt3d.benchmark.database import EXACT, TIMEOUT, RunRecord
from oirrt3d.benchmark.runner import Job, crash_record, peak_memory_mb, sample_progress, scene_for

_KEEP_ALIVE: list = []  # AORRTC segfaults when destroyed in some states: keep every planner


_SETTERS = {
    "range": "setRange",
    "goal_bias": "setGoalBias",
    "rewire_factor": "setRewireFactor",
    "k_nearest": "setKNearest",
    "prune_threshold": "setPruneThreshold",
    "samples_per_batch": "setSamplesPerBatch",
    "delay_collision_checking": "setDelayCC",
}


def _space_information(ob: Any, space: Any, checker: Any) -> tuple[Any, Any, Any]:
    """OMPL's space information for our space (weights folded into the coordinates) with our
    checker as its state validity checker and motion validator; and the maps ``q_of(state)``
    and ``state_of(q)``.
    """
    n, w = space.dimension, space.weights
    state_space = ob.RealVectorStateSpace(n)
    bounds = ob.RealVectorBounds(n)
    for i in range(n):
        bounds.setLow(i, float(w[i] * space.lower[i]))
        bounds.setHigh(i, float(w[i] * space.upper[i]))
    state_space.setBounds(bounds)
    si = ob.SpaceInformation(state_space)

    def q_of(s: Any) -> np.ndarray:
        return np.array([s[i] for i in range(n)]) / w

    si.setStateValidityChecker(lambda s: bool(checker.is_valid(q_of(s))))

    class Motion(ob.MotionValidator):
        def __init__(self, info: Any) -> None:
            super().__init__(info)

        def checkMotion(self, s1: Any, s2: Any) -> bool:  # noqa: N802 (OMPL's name)
            return bool(checker.check_motion(q_of(s1), q_of(s2)))

    motion = Motion(si)
    _KEEP_ALIVE.append(motion)
    si.setMotionValidator(motion)
    si.setup()

    def state_of(q: np.ndarray) -> Any:
        s = si.allocState()
        for i in range(n):
            s[i] = float(w[i] * q[i])
        return s

    return si, q_of, state_of


def run_ompl(job: Job) -> RunRecord:
    """Run one job with an OMPL planner in this process (see the module docstring)."""
    from ompl import base as ob
    from ompl import geometric as og
    from ompl import util as ou

    from oirrt3d.problem import verify_path

    ou.setLogLevel(ou.LogLevel.LOG_NONE)
    ou.RNG.setSeed(job.seed)
    scene = scene_for(job.scene)
    problem = scene.problem
    space, checker = problem.space, problem.checker
    si, q_of, state_of = _space_information(ob, space, checker)

    setup = og.SimpleSetup(si)
    setup.setStartAndGoalStates(state_of(problem.start), state_of(problem.goal), max(problem.goal_tolerance, 1e-9))
    objective = ob.PathLengthOptimizationObjective(si)
    setup.setOptimizationObjective(objective)
    cls = job.entry.planner[5:]
    planner = getattr(og, cls)(si)
    _KEEP_ALIVE.append(planner)
    for key, value in job.entry.options.items():
        if key not in _SETTERS or not hasattr(planner, _SETTERS[key]):
            raise ValueError(f"option {key!r} is not settable on OMPL's {cls}")
        getattr(planner, _SETTERS[key])(value)
    setup.setPlanner(planner)
    # This sets the planner up, once: AORRTC crashes without it, and BIT* cannot plan after a
    # second setup().
    setup.setup()

    before = checker.stats.snapshot()  # a worker may run several jobs on one cached scene
    trace: list[list[float]] = []
    samples: list[tuple[float, int]] = []
    stop = threading.Event()
    t0 = time.perf_counter()

    def poll() -> None:
        while not stop.wait(job.progress_interval):
            elapsed = time.perf_counter() - t0
            cost = planner.bestCost().value() if hasattr(planner, "bestCost") else math.inf
            its = planner.numIterations() if hasattr(planner, "numIterations") else 0
            samples.append((elapsed, int(its)))
            if math.isfinite(cost) and (not trace or cost < trace[-1][1]):
                trace.append([elapsed, float(cost)])

    path = None
    simplification = 0.0
    if checker.check_motion(problem.start, problem.goal):
        path = np.array([problem.start, problem.goal])
    else:
        poller = threading.Thread(target=poll, daemon=True)
        poller.start()
        status = setup.solve(job.time_limit)
        stop.set()
        poller.join()
        if bool(status) and setup.haveExactSolutionPath():
            solution = og.PathGeometric(setup.getSolutionPath())  # a copy: the original dies with clear()
            found_at = time.perf_counter() - t0
            raw_cost = float(solution.length())  # the weights are folded in: this is our cost
            if not trace or raw_cost < trace[-1][1] - 1e-12:
                trace.append([found_at, raw_cost])
            remaining = job.time_limit - found_at
            if job.entry.simplify and remaining > 0 and solution.getStateCount() >= 3:
                simplifier = og.PathSimplifier(si, setup.getGoal(), objective)
                t1 = time.perf_counter()
                simplifier.simplify(solution, remaining)
                simplification = time.perf_counter() - t1
            states = solution.getStates()
            path = np.array([q_of(states[i]) for i in range(solution.getStateCount())])
    elapsed = time.perf_counter() - t0
    solved = path is not None
    cost = space.path_length(path) if solved else math.inf
    if solved and (not trace or cost < trace[-1][1] - 1e-12):
        trace.append([min(elapsed, job.time_limit), cost])
    correct = bool(solved and verify_path(problem, path))
    after = checker.stats.snapshot()
    s = {k: after[k] - before[k] for k in after}
    values = {
        "time": elapsed,
        "memory": peak_memory_mb(),
        "solved": solved,
        "approximate_solution": False,
        "correct_solution": correct,
        "solution_length": cost if solved else None,
        "solution_segments": len(path) - 1 if path is not None else None,
        "best_cost": cost,
        "first_solution_time": trace[0][0] if trace else math.inf,
        "iterations": samples[-1][1] if samples else 0,
        "state_collision_checks": s["state_checks"],
        "edge_collision_checks": s["motion_checks"],
        "collision_checking_time": s["check_time"],
        "fcl_time": s["backend_time"],
        "simplification_time": simplification,
    }
    return RunRecord(
        job.label,
        job.entry.name,
        job.run_index,
        job.seed,
        EXACT if solved else TIMEOUT,
        values,
        sample_progress(trace, trace, samples, job.time_limit, job.progress_interval),
        path.tolist() if path is not None else None,
        trace,
        list(trace),
    )


def main() -> None:
    """A job as JSON on stdin, its record as JSON on stdout (``python -m oirrt3d.benchmark.ompl_harness``)."""
    data = json.loads(sys.stdin.read())["job"]
    data["entry"] = PlannerEntry(**data["entry"])
    job = Job(**data)
    try:
        record = run_ompl(job)
    except ImportError:
        record = crash_record(job, "OMPL is not installed (pip install ompl==2.0.1)")
    except Exception as exc:  # recorded with the run, not lost
        record = crash_record(job, f"{type(exc).__name__}: {exc}")
    sys.stdout.write(json.dumps(asdict(record)) + "\n")
    sys.stdout.flush()


if __name__ == "__main__":
    main()
