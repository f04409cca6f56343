"""OMPL's planners on our problems, side by side with ours.

The same problem in every respect that matters: the state space in OMPL's own kind, with our
weights (a real vector space with the weights folded into the coordinates: OMPL works in ``y = w
q``, so its Euclidean metric is our weighted one; ``se3`` in an ``SE3StateSpace``, ``xy-yaw`` in
an ``SE2StateSpace``, ``xyz-yaw`` in a compound R^3 x SO(2), the translation weights folded the
same way and the rotation's as its subspace weight, twice ours for SO(3) since OMPL's SO(3)
distance is half the rotation angle), so OMPL's distance and path length are our metric and
cost; the same certified state and segment checks (a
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
from oirrt3d.benchmark.runner import Job, crash_record, exit_with_parent, peak_memory_mb, sample_progress, scene_for
from oirrt3d.space import ConfigurationSpace, SO2Space, SO3Space, is_rigid_body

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


def _state_space(ob: Any, space: Any) -> tuple[Any, Any, Any]:
    """OMPL's state space for ours, and the maps ``q_of(state)`` and ``set_state(state, q)``."""
    own = space.ompl_space(ob)
    if own is not None:
        return own
    if space.euclidean:
        return _real_vector(ob, space)
    if not is_rigid_body(space):
        return _compound(ob, space)
    translation, rotation = space.components
    c_t, c_r = space.component_weights
    w = c_t * translation.weights  # folded into OMPL's coordinates
    bounds = _bounds(ob, w * translation.lower, w * translation.upper)
    if rotation.dimension == 4:  # SO(3): OMPL's distance is half the angle
        return _se3(ob, bounds, w, 2.0 * c_r * rotation.weight)
    if translation.dimension == 2:
        return _se2(ob, bounds, w, c_r * rotation.weight)
    return _rn_so2(ob, bounds, w, c_r * rotation.weight)


def _compound(ob: Any, space: Any) -> tuple[Any, Any, Any]:
    """Any other product of real vector, SO(2) and SO(3) parts (a URDF robot's joint space: runs
    of bounded joints, continuous joints, a planar base) as OMPL's compound space of the same
    parts: the real parts' weights folded into their coordinates, each part's weight as its
    subspace weight (twice ours for SO(3)), so OMPL's distance is ours.
    """
    state_space = ob.CompoundStateSpace()
    layout: list[tuple[str, slice, np.ndarray]] = []
    for part, weight, where in space.parts:
        if isinstance(part, ConfigurationSpace):
            w = weight * part.weights
            sub = ob.RealVectorStateSpace(part.dimension)
            sub.setBounds(_bounds(ob, w * part.lower, w * part.upper))
            state_space.addSubspace(sub, 1.0)
            layout.append(("rn", where, w))
        elif isinstance(part, SO2Space):
            state_space.addSubspace(ob.SO2StateSpace(), weight * part.weight)
            layout.append(("so2", where, np.ones(1)))
        elif isinstance(part, SO3Space):
            state_space.addSubspace(ob.SO3StateSpace(), 2.0 * weight * part.weight)
            layout.append(("so3", where, np.ones(4)))
        else:
            raise ValueError(f"OMPL: no OMPL state space for the part {part.describe()} of {space.describe()}")

    def q_of(s: Any) -> np.ndarray:
        out: list[float] = []
        for k, (kind, _, w) in enumerate(layout):
            sub = s[k]
            if kind == "rn":
                out.extend(sub[i] / w[i] for i in range(len(w)))
            elif kind == "so2":
                out.append(sub.value)
            else:
                out.extend((sub.x, sub.y, sub.z, sub.w))
        return np.array(out)

    def set_state(s: Any, q: np.ndarray) -> None:
        for k, (kind, where, w) in enumerate(layout):
            sub, values = s[k], q[where]
            if kind == "rn":
                for i in range(len(w)):
                    sub[i] = float(w[i] * values[i])
            elif kind == "so2":
                sub.value = float(values[0])
            else:
                sub.x, sub.y, sub.z, sub.w = (float(v) for v in values)

    return state_space, q_of, set_state


def _bounds(ob: Any, lower: np.ndarray, upper: np.ndarray) -> Any:
    bounds = ob.RealVectorBounds(len(lower))
    for i, (lo, hi) in enumerate(zip(lower.tolist(), upper.tolist(), strict=True)):
        bounds.setLow(i, lo)
        bounds.setHigh(i, hi)
    return bounds


def _real_vector(ob: Any, space: Any) -> tuple[Any, Any, Any]:
    n, w = space.dimension, space.weights
    state_space = ob.RealVectorStateSpace(n)
    state_space.setBounds(_bounds(ob, w * space.lower, w * space.upper))

    def q_of(s: Any) -> np.ndarray:
        return np.array([s[i] for i in range(n)]) / w

    def set_state(s: Any, q: np.ndarray) -> None:
        for i in range(n):
            s[i] = float(w[i] * q[i])

    return state_space, q_of, set_state


def _se3(ob: Any, bounds: Any, w: np.ndarray, rotation_weight: float) -> tuple[Any, Any, Any]:
    state_space = ob.SE3StateSpace()
    state_space.setBounds(bounds)
    state_space.setSubspaceWeight(1, rotation_weight)

    def q_of(s: Any) -> np.ndarray:
        r = s.rotation()
        return np.array([s.getX() / w[0], s.getY() / w[1], s.getZ() / w[2], r.x, r.y, r.z, r.w])

    def set_state(s: Any, q: np.ndarray) -> None:
        s.setXYZ(float(w[0] * q[0]), float(w[1] * q[1]), float(w[2] * q[2]))
        r = s.rotation()
        r.x, r.y, r.z, r.w = (float(v) for v in q[3:7])

    return state_space, q_of, set_state


def _se2(ob: Any, bounds: Any, w: np.ndarray, rotation_weight: float) -> tuple[Any, Any, Any]:
    state_space = ob.SE2StateSpace()
    state_space.setBounds(bounds)
    state_space.setSubspaceWeight(1, rotation_weight)

    def q_of(s: Any) -> np.ndarray:
        return np.array([s.getX() / w[0], s.getY() / w[1], s.getYaw()])

    def set_state(s: Any, q: np.ndarray) -> None:
        s.setXY(float(w[0] * q[0]), float(w[1] * q[1]))
        s.setYaw(float(q[2]))

    return state_space, q_of, set_state


def _rn_so2(ob: Any, bounds: Any, w: np.ndarray, rotation_weight: float) -> tuple[Any, Any, Any]:
    nt = len(w)
    state_space = ob.CompoundStateSpace()
    translation = ob.RealVectorStateSpace(nt)
    translation.setBounds(bounds)
    state_space.addSubspace(translation, 1.0)
    state_space.addSubspace(ob.SO2StateSpace(), rotation_weight)

    def q_of(s: Any) -> np.ndarray:
        p = s[0]
        return np.array([p[i] / w[i] for i in range(nt)] + [s[1].value])

    def set_state(s: Any, q: np.ndarray) -> None:
        p = s[0]
        for i in range(nt):
            p[i] = float(w[i] * q[i])
        s[1].value = float(q[nt])

    return state_space, q_of, set_state


def _space_information(ob: Any, space: Any, checker: Any) -> tuple[Any, Any, Any]:
    """OMPL's space information for our space (:func:`_state_space`) with our checker as its
    state validity checker and motion validator; and the maps ``q_of(state)`` and
    ``state_of(q)``.
    """
    state_space, q_of, set_state = _state_space(ob, space)
    si = ob.SpaceInformation(state_space)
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
        set_state(s, q)
        return s

    return si, q_of, state_of


def _straight_goal(problem: Any) -> np.ndarray | None:
    """The nearest goal, if the start reaches it in a straight segment: the run's path then needs
    no planner. (A farther goal reached straight is no such answer: a curve to a nearer goal may
    be shorter.)
    """
    nearest = problem.goals[int(np.argmin(problem.goal_distances(problem.start)))]
    return nearest if problem.checker.check_motion(problem.start, nearest) else None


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
    threshold = max(problem.goal_tolerance, 1e-9)
    if len(problem.goals) == 1:
        setup.setStartAndGoalStates(state_of(problem.start), state_of(problem.goal), threshold)
    else:  # the same goal set as ours (OMPL samples it for the goal tree and goal bias)
        goal = ob.GoalStates(si)
        for q in problem.goals:
            goal.addState(state_of(q))
        goal.setThreshold(threshold)
        _KEEP_ALIVE.append(goal)
        setup.setStartState(state_of(problem.start))
        setup.setGoal(goal)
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
    straight = _straight_goal(problem)
    if straight is not None:
        path = np.array([problem.start, straight])
    else:
        poller = threading.Thread(target=poll, daemon=True)
        poller.start()
        status = setup.solve(job.time_limit)
        stop.set()
        poller.join()
        if bool(status) and setup.haveExactSolutionPath():
            solution = og.PathGeometric(setup.getSolutionPath())  # a copy: the original dies with clear()
            found_at = time.perf_counter() - t0
            raw_cost = float(solution.length())  # the same metric: this is our cost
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
    import os

    exit_with_parent(os.getppid())  # the worker that started it may be killed mid-run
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
