"""What every planner shares: limits, stopping, progress reports, the incumbent and the result."""

from __future__ import annotations

import math
import secrets
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass, field, fields
from typing import Any

import numpy as np

from oirrt3d.planners.batched_targets import TargetStream
from oirrt3d.planners.first_path import FIRST_PREFIX, FirstPathOptions, TwoTrees
from oirrt3d.planners.options import changed_fields
from oirrt3d.planners.targets import ReferenceTargets, SampleBatches, Targets
from oirrt3d.planners.tree import Tree
from oirrt3d.problem import Problem
from oirrt3d.results import PlanResult
from oirrt3d.sampling import informed_sampler


@dataclass(frozen=True)
class Progress:
    """A progress report, sent at a bounded rate to the ``progress`` callback.

    Attributes
    ----------
    elapsed : float
        Seconds since planning started.
    iterations, trees, nodes : int
        Counters so far (``nodes`` in the current tree).
    best_cost : float
    new_edges : (k, 2, n) float
        Edges added to the current tree since the last report (append-only).
    tree_edges : (k, 2, n) float or None
        Every edge of the current tree, replacing what was shown: sent at once after the tree
        was restarted or pruned, and at most once per ``snapshot_interval`` after rewiring.
    best_path : (m, n) float or None
        The incumbent path when it changed since the last report.
    raw_path : (m, n) float or None
        The planner's own path behind that incumbent (before optimisation).
    stats : dict
        The checker's counters.
    """

    elapsed: float
    iterations: int
    trees: int
    nodes: int
    best_cost: float
    new_edges: np.ndarray
    tree_edges: np.ndarray | None
    best_path: np.ndarray | None
    raw_path: np.ndarray | None
    stats: dict[str, float]


ProgressCallback = Callable[[Progress], None]


GOAL_DRAWS_EVERY = 256
"""With a problem's ``goal_source``, the iterations between two draws of more goals (once a path
exists): counted, not timed, so a seeded run with an iteration limit repeats."""


def new_seed() -> int:
    """A seed drawn from the operating system's entropy (what a run without one uses)."""
    return secrets.randbelow(2**31)


@dataclass(frozen=True)
class TreeOptions:
    """What both planners' options take: the first path's (nested) and the trees'; None means
    derived from the problem. Built from keywords by :meth:`from_keywords`, written back by
    :meth:`keywords`.

    Attributes
    ----------
    first : FirstPathOptions
        How the first path is found (keywords ``first_tree``, ``first_sampler``, ...).
    step_size : float or None
        Longest edge (weighted distance); default 10 % of the bounds' weighted diagonal.
    goal_bias : float
        Probability of sampling the goal (with a goal set, one of its goals at random).
    batched_targets : bool
        Compute the iterations' targets in batches (:mod:`oirrt3d.planners.batched_targets`,
        default) rather than one by one (:class:`~oirrt3d.planners.targets.ReferenceTargets`, the
        plain iteration): the same run, iteration for iteration, only faster.
    """

    first: FirstPathOptions = field(default_factory=FirstPathOptions)
    step_size: float | None = None
    goal_bias: float = 0.05
    batched_targets: bool = True

    def __post_init__(self) -> None:
        if not isinstance(self.first, FirstPathOptions):
            raise ValueError(f"first: expected FirstPathOptions, got {self.first!r}")
        if self.step_size is not None and not (self.step_size > 0 and math.isfinite(self.step_size)):
            raise ValueError(f"step_size: expected a positive number, got {self.step_size!r}")
        if not 0.0 <= self.goal_bias < 1.0:
            raise ValueError(f"goal_bias: expected a number in [0, 1), got {self.goal_bias!r}")
        if not isinstance(self.batched_targets, bool):
            raise ValueError(f"batched_targets: expected true or false, got {self.batched_targets!r}")

    @classmethod
    def keyword_names(cls) -> list[str]:
        """Every option as a keyword: the first path's with the prefix ``first_``, then the rest."""
        first = [f"{FIRST_PREFIX}{f.name}" for f in fields(FirstPathOptions)]
        return first + [f.name for f in fields(cls) if f.name != "first"]

    @classmethod
    def from_keywords(cls, options: dict[str, Any], planner: str | None = None) -> Any:
        """The options from keywords (``first_tree="connect", step_size=2.0``), as ``plan`` and
        the command line take them; an unknown keyword is refused by name, with the list of
        ``planner``'s options.
        """
        names = cls.keyword_names()
        unknown = sorted(set(options) - set(names))
        if unknown:
            of = f" of {planner}" if planner else ""
            raise ValueError(f"{unknown[0]}: not an option{of} (options: {', '.join(sorted(names))})")
        n = len(FIRST_PREFIX)
        first = {k[n:]: v for k, v in options.items() if k.startswith(FIRST_PREFIX)}
        rest = {k: v for k, v in options.items() if not k.startswith(FIRST_PREFIX)}
        return cls(first=FirstPathOptions(**first), **rest)

    def keywords(self) -> dict[str, Any]:
        """The options that differ from the defaults, as keywords (the inverse of
        :meth:`from_keywords`).
        """
        first = {f"{FIRST_PREFIX}{k}": v for k, v in changed_fields(self.first).items()}
        return {**first, **changed_fields(self)}


def default_step(problem: Problem) -> float:
    """The default steering step: 10 % of the space's extent (the weighted diagonal of R^n's bounds;
    with a rotation, plus its weight times half a turn).
    """
    return 0.1 * problem.space.extent


@dataclass
class _Incumbent:
    path: np.ndarray | None = None
    cost: float = math.inf
    changed: bool = False
    raw_path: np.ndarray | None = None


def _rate(now: tuple[int, int], before: tuple[int, int]) -> float:
    """Fraction of the superset draws since ``before`` that informed sampling kept (1.0 for none)."""
    drawn, kept = now[0] - before[0], now[1] - before[1]
    return kept / drawn if drawn else 1.0


@dataclass
class _Run:
    """Mutable state of one ``solve`` call."""

    start: float
    deadline: float
    max_iterations: float
    iterations: int = 0
    passed_over: int = 0
    trees: int = 0
    optimiser_calls: int = 0
    optimiser_time: float = 0.0
    lazy_cuts: int = 0
    trace: list[tuple[float, float]] = field(default_factory=list)
    raw_trace: list[tuple[float, float]] = field(default_factory=list)


class Planner:
    """Base of the planners: subclasses implement :meth:`_search`.

    Parameters
    ----------
    problem : Problem
    optimiser : PathOptimiser, optional
        Called as ``optimiser(path, deadline, rng, listener) -> OptimiseResult`` on every new or
        better path; the optimised path, when shorter, becomes the incumbent and its cost the best
        cost for informed sampling (the optimised informed framework). Its time counts inside the
        planner's time limit, and the planning deadline interrupts it. The paths it passes to
        ``listener`` on the way become the incumbent as they come (progress reports show them).
    """

    name = "planner"
    _run: _Run  # the solve in progress (or the last one)
    tree: Tree  # the current tree, set by the subclass
    step: float  # the steering step, set by the subclass
    informed_cost = "optimised"  # or "planner"; see best_cost

    def __init__(self, problem: Problem, optimiser=None) -> None:
        self.problem = problem
        self.space = problem.space
        self.checker = problem.checker
        self.optimiser = optimiser
        # The paper's names: "RS OIB-RRT", "GB OI-RRT*", ...
        self.display_name = f"{optimiser.short} O{self.name}" if optimiser is not None else self.name
        self.sampler = informed_sampler(self.space, problem.start, problem.goals, problem.goal_tolerance)
        self._given = problem  # the problem as given: a solve starts from its goal set
        self._retired_draws = (0, 0)  # the draws of the samplers a growing goal set replaced
        self._stop = threading.Event()
        self._incumbent = _Incumbent()
        self._planner_best: float = math.inf
        self._planner_path: np.ndarray | None = None

    # ----------------------------------------------------------------- public
    def stop(self) -> None:
        """Ask :meth:`solve` (running in another thread, or about to start) to return as soon as
        it can. The request is used up by the solve it ends.
        """
        self._stop.set()

    def solve(
        self,
        time_limit: float | None = None,
        max_iterations: int | None = None,
        seed: int | None = None,
        progress: ProgressCallback | None = None,
        progress_interval: float = 0.1,
        snapshot_interval: float = 1.0,
        stop_when_solved: bool = False,
    ) -> PlanResult:
        """Plan until the time limit, the iteration limit or :meth:`stop`, whichever comes first,
        or with ``stop_when_solved`` until the first path (after its optimiser, if any).

        With ``max_iterations`` and a ``seed`` (and no time limit) the run is reproducible bit
        for bit. Without a seed one is drawn (:func:`new_seed`), used and stored in the result,
        so any run can be repeated. Without either limit the time limit defaults to 5 s.
        """
        if time_limit is not None and not (time_limit > 0 and math.isfinite(time_limit)):
            raise ValueError(f"time_limit: expected a positive number of seconds, got {time_limit!r}")
        if max_iterations is not None and (not isinstance(max_iterations, (int, np.integer)) or max_iterations < 1):
            raise ValueError(f"max_iterations: expected a positive integer, got {max_iterations!r}")
        if time_limit is None and max_iterations is None:
            time_limit = 5.0
        self._incumbent = _Incumbent()
        self._planner_best, self._planner_path = math.inf, None
        if self.problem is not self._given:  # the goals an earlier solve drew are not this one's
            self._set_problem(self._given)
        self._next_goal_draw = GOAL_DRAWS_EVERY
        if seed is None:
            seed = new_seed()
        self.rng = np.random.default_rng(seed)
        self._progress = progress
        self._progress_interval = progress_interval
        self._snapshot_interval = snapshot_interval
        self._stop_when_solved = stop_when_solved
        self._last_report = -math.inf
        self._last_snapshot = -math.inf
        self._pending_edges: list[int] = []
        self._reset_due, self._rewired = True, False
        before = self.checker.stats.snapshot()
        drawn, kept = self._draws()
        t0 = time.perf_counter()
        self._run = _Run(
            start=t0,
            deadline=t0 + time_limit if time_limit is not None else math.inf,
            max_iterations=max_iterations if max_iterations is not None else math.inf,
        )
        try:
            self._search()
        finally:
            self._stop.clear()
        elapsed = time.perf_counter() - t0
        self._report(force=True)
        after = self.checker.stats.snapshot()
        stats = {k: after[k] - before[k] for k in after}
        run = self._run
        stats.update(
            iterations=run.iterations,
            passed_over=run.passed_over,
            trees=run.trees,
            nodes=self._node_count(),
            time=elapsed,
            optimiser_calls=run.optimiser_calls,
            optimiser_time=run.optimiser_time,
            lazy_cuts=run.lazy_cuts,
            informed_acceptance=_rate(self._draws(), (drawn, kept)),
        )
        inc = self._incumbent
        return PlanResult(
            planner=self.display_name,
            solved=inc.path is not None,
            path=None if inc.path is None else inc.path.copy(),
            cost=inc.cost,
            trace=tuple(self._run.trace),
            raw_trace=tuple(self._run.raw_trace),
            stats=stats,
            seed=seed,
            goal_index=None if inc.path is None else int(np.argmin(self.problem.goal_distances(inc.path[-1]))),
            goals=None if self.problem is self._given else self.problem.goals.copy(),
        )

    # ----------------------------------------------------------------- for subclasses
    def _one_way_check(self, first_tree: str) -> None:
        """Refuse RRT-Connect's two trees where the motions go one way: the goal tree's edges
        would be driven backwards.
        """
        if first_tree != "rrt" and not self.space.symmetric:
            raise ValueError(
                f"first_tree: {first_tree!r} grows a tree from the goal, which needs motions that can be "
                f"reversed; {self.space.describe()} drives one way: use first_tree='rrt'"
            )

    def _targets(self, goal_bias: float, step: float, k: int, batched: bool) -> Targets:
        """Where the iterations' targets come from: the plain :class:`ReferenceTargets`, or its
        batched accelerator (``batched``), which checks segments ahead in batches when the checker
        says batches pay (``specs.batched_motions``).
        """
        self._target_args = (goal_bias, step, k, batched)
        problem = self.problem
        samples = SampleBatches(self.sampler, problem.goals, goal_bias)
        if not batched or not self.space.symmetric:  # the stream measures both ways alike
            return ReferenceTargets(samples, problem.start, problem.goals, step, k)
        checker = self.checker
        ahead = checker.check_motions if checker.specs.batched_motions else None
        return TargetStream(samples, problem.start, problem.goals, step, k, check_motions=ahead)

    def _draws(self) -> tuple[int, int]:
        """Informed sampling's ``(drawn, kept)`` over this planner's samplers."""
        now = self.sampler.draws
        return now[0] + self._retired_draws[0], now[1] + self._retired_draws[1]

    def _set_problem(self, problem: Problem) -> None:
        """Plan to ``problem``'s goal set from here on: a new sampler and new targets for it."""
        drawn, kept = self._draws()
        self.problem = problem
        self.sampler = informed_sampler(self.space, problem.start, problem.goals, problem.goal_tolerance)
        self._retired_draws = (drawn - self.sampler.draws[0], kept - self.sampler.draws[1])
        if hasattr(self, "_target_args"):
            self.targets = self._targets(*self._target_args)

    def _draw_goals(self) -> None:
        """Ask the problem's goal source for more goals (every :data:`GOAL_DRAWS_EVERY`
        iterations once a path exists) and plan to the grown set; states within 1e-6 of a goal
        already there are left out.
        """
        self._next_goal_draw = self._run.iterations + GOAL_DRAWS_EVERY
        found = np.asarray(self.problem.goal_source(self.rng, self.checker.is_valid), dtype=float)
        found = found.reshape(-1, self.space.dimension)
        goals = self.problem.goals
        new = [q for q in found if self.problem.goal_distances(q).min() > 1e-6 and self.space.contains(q)]
        if new:
            self._set_problem(self.problem.with_goals(np.vstack([goals, *new])))

    def _nearest_goal(self, q: np.ndarray) -> np.ndarray:
        """The goal nearest ``q`` (in the direction of motion): the goal itself for one."""
        goals = self.problem.goals
        if len(goals) == 1:
            return self.problem.goal
        return goals[int(np.argmin(self.problem.goal_distances(q)))]

    def _search(self) -> None:
        raise NotImplementedError

    def _node_count(self) -> int:
        return 0

    def _tree_for_report(self):
        return None

    @property
    def best_cost(self) -> float:
        """The cost that bounds the search (informed set, cost bounds, pruning): the incumbent's,
        or with ``informed_cost = "planner"`` the planner's own best path's (see
        :meth:`_solution`).
        """
        return self._planner_best if self.informed_cost == "planner" else self._incumbent.cost

    def _elapsed(self) -> float:
        return time.perf_counter() - self._run.start

    def _done(self) -> bool:
        """Checked before each iteration (the RRTs' targets passed over, up to a few hundred, count
        as one): limits, stop requests, and a provably optimal path.
        """
        run = self._run
        if run.iterations >= run.max_iterations or self._stop.is_set():
            return True
        if (
            self.problem.goal_source is not None
            and run.iterations >= self._next_goal_draw
            and self._incumbent.path is not None
        ):
            self._draw_goals()
        if self._stop_when_solved and self._incumbent.path is not None:
            return True
        now = time.perf_counter()
        if now >= run.deadline:
            return True
        if self._progress is not None and now - self._last_report >= self._progress_interval:
            self._report()
        # No path costs less than the straight one to the goal region's nearest point, which can
        # be the nearest goal's distance less the tolerance: there is nothing left to improve.
        best = max(self.sampler.c_min - self.problem.goal_tolerance, 0.0)
        return self._incumbent.cost <= best * (1.0 + 1e-9)

    def _solution(self, path: np.ndarray, cost: float) -> bool:
        """Offer a new planner path; returns True when it improved on :attr:`best_cost`.

        The planner's path is the incumbent from the moment it is found, if shorter, and the
        optimiser's shorter paths replace it as they come (:meth:`_optimised`): a slow optimiser
        never leaves the run without the path it already has. With ``informed_cost = "planner"``
        a path need only beat the planner's own best to be optimised: a tree that does not rewire
        can rarely beat an optimised path with a raw one, but its raw paths in other homotopy
        classes may optimise to shorter ones.
        """
        if cost >= self.best_cost:
            return False
        inc, now = self._incumbent, self._elapsed()
        self._run.raw_trace.append((now, cost))
        self._planner_best, self._planner_path = cost, path
        if cost < inc.cost:
            inc.path, inc.cost, inc.raw_path, inc.changed = path, cost, path, True
            self._run.trace.append((now, cost))
        if self.optimiser is not None:
            before = inc.cost
            result = self.optimiser(path, self._run.deadline, self.rng, self._optimised)
            self._run.optimiser_calls += 1
            self._run.optimiser_time += result.time
            if result.cost <= inc.cost < before:
                # A path offered mid-run (at most every 20 ms: when, depends on the clock) costs
                # what the result does: keep the result, so that a seeded run is the same run.
                inc.path = result.path
            self._optimised(result.path, result.cost)
        return True

    def _optimised(self, path: np.ndarray, cost: float) -> None:
        """The optimiser's path so far (while it runs) or its result: the incumbent when shorter.
        Taken while it runs, a deadline that interrupts it finds the path it had then in the
        trace, not only the one it returns just after.
        """
        inc = self._incumbent
        if cost < inc.cost:
            inc.path, inc.cost, inc.raw_path, inc.changed = path, cost, self._planner_path, True
            self._run.trace.append((self._elapsed(), cost))
            if self._progress is not None and time.perf_counter() - self._last_report >= self._progress_interval:
                self._report()

    def _edge_added(self, child: int) -> None:
        if self._progress is not None:
            self._pending_edges.append(child)

    def _tree_reset(self) -> None:
        """The current tree was restarted or pruned: the next report sends all of it."""
        self._reset_due = True
        self._pending_edges.clear()

    def _tree_rewired(self) -> None:
        """Edges of the current tree changed: a full snapshot follows, at a bounded rate."""
        self._rewired = True

    def _report(self, force: bool = False) -> None:
        if self._progress is None:
            return
        now = time.perf_counter()
        tree = self._tree_for_report()
        tree_edges = None
        new_edges = np.empty((0, 2, self.space.dimension))
        if tree is not None:
            snapshot = self._reset_due or (
                self._rewired and (force or now - self._last_snapshot >= self._snapshot_interval)
            )
            if snapshot:
                tree_edges = tree.edges()
                self._reset_due = self._rewired = False
                self._last_snapshot = now
            elif self._pending_edges:
                new_edges = tree.edges_of(self._pending_edges)
            self._pending_edges.clear()
        inc = self._incumbent
        changed, inc.changed = inc.changed, False
        self._last_report = now
        self._progress(
            Progress(
                elapsed=now - self._run.start,
                iterations=self._run.iterations,
                trees=self._run.trees,
                nodes=self._node_count(),
                best_cost=inc.cost,
                new_edges=new_edges,
                tree_edges=tree_edges,
                best_path=inc.path.copy() if changed and inc.path is not None else None,
                raw_path=inc.raw_path.copy() if changed and inc.raw_path is not None else None,
                stats=self.checker.stats.snapshot(),
            )
        )

    # ------------------------------------------------------------------ RRT-Connect's first path

    def _connect(self, options: FirstPathOptions) -> np.ndarray | None:
        """RRT-Connect's first path (:class:`~oirrt3d.planners.first_path.TwoTrees`), offered as
        a solution and returned; None when the run ended first. The start tree becomes
        ``self.tree``.
        """
        return TwoTrees(self, options).grow()
