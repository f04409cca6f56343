"""A viewer session's logic, apart from the browser: planning off the event loop, tree chunks,
and what to draw where. The viser wiring in :mod:`viewer.app` calls these.
"""

from __future__ import annotations

import math
import threading
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from oirrt3d.loader import scenes_dir, shipped_scenes
from oirrt3d.planners import Progress, make_planner
from oirrt3d.results import PlanResult
from oirrt3d.space import ConfigurationSpace

CHUNK = 2000
"""Edges per tree chunk: a growing ("hot") chunk is resent while it fills, then frozen, so the
traffic follows the new edges, not the tree's size."""


class CheckRate:
    """Collision checks per second over windows of at least ``window`` seconds.

    Progress reports come every 0.1 s, and one segment of an arm near contact can take longer
    than that: a rate per report would read 0 between checks. Until the first window has passed
    it is the run's average so far.
    """

    def __init__(self, window: float = 1.0) -> None:
        self.window = window
        self.restart(0.0)

    def restart(self, now: float) -> None:
        """A run starts at ``now`` (seconds, any clock); its planner counts on a fresh checker."""
        self._start = self._mark = now
        self._marked = 0
        self._rate: float | None = None

    def update(self, now: float, checks: int) -> float:
        """The rate to show at ``now``, with ``checks`` made since the run started."""
        if now - self._mark >= self.window:
            self._rate = (checks - self._marked) / (now - self._mark)
            self._mark, self._marked = now, checks
        if self._rate is not None:
            return self._rate
        return checks / (now - self._start) if now > self._start else 0.0


@dataclass(frozen=True)
class ChunkUpdate:
    """Draw ``points`` ``(k, 2, 3)`` as chunk ``index`` (replacing that chunk's old points)."""

    index: int
    points: np.ndarray


class EdgeChunker:
    """Splits a stream of tree edges into append-only chunks of at most ``size`` edges."""

    def __init__(self, size: int = CHUNK) -> None:
        self.size = size
        self.chunks: list[np.ndarray] = []

    @property
    def edges(self) -> int:
        """Edges held in all chunks."""
        return sum(len(c) for c in self.chunks)

    def reset(self, edges: np.ndarray) -> tuple[int, list[ChunkUpdate]]:
        """Replace everything with ``edges``; returns (old chunk count, updates to draw)."""
        old = len(self.chunks)
        self.chunks = []
        return old, self.append(edges)

    def append(self, edges: np.ndarray) -> list[ChunkUpdate]:
        """Add edges; returns the chunks that changed (the hot one and any new ones)."""
        updates: list[ChunkUpdate] = []
        edges = np.asarray(edges, dtype=np.float32).reshape(-1, 2, 3)
        while len(edges):
            if not self.chunks or len(self.chunks[-1]) >= self.size:
                self.chunks.append(np.empty((0, 2, 3), dtype=np.float32))
            room = self.size - len(self.chunks[-1])
            self.chunks[-1] = np.concatenate([self.chunks[-1], edges[:room]])
            edges = edges[room:]
            index = len(self.chunks) - 1
            if updates and updates[-1].index == index:
                updates[-1] = ChunkUpdate(index, self.chunks[-1])
            else:
                updates.append(ChunkUpdate(index, self.chunks[-1]))
        return updates


def to_world(kind, qs: np.ndarray) -> np.ndarray:
    """Where the robot's traced point is for each configuration: ``(m, n) -> (m, 3)`` (``kind``:
    the scene's :class:`~oirrt3d.kinds.base.RobotKind`, or any robot model with ``translation``).
    """
    return kind.translation(np.atleast_2d(qs)).astype(np.float32)


def edges_to_world(kind, edges: np.ndarray) -> np.ndarray:
    """Configuration-space edges ``(k, 2, n)`` as world segments ``(k, 2, 3)``: the chords
    between their ends' traced points (a tree has too many edges to draw each along its curve).
    """
    if len(edges) == 0:
        return np.empty((0, 2, 3), dtype=np.float32)
    flat = to_world(kind, edges.reshape(-1, edges.shape[-1]))
    return flat.reshape(-1, 2, 3)


def path_segments(kind, path: np.ndarray | None) -> np.ndarray:
    """A path ``(m, n)`` as world segments ``(k, 2, 3)`` of the traced point, each segment on the
    space's own interpolation (:meth:`~oirrt3d.kinds.base.RobotKind.trace`).
    """
    if path is None or len(path) < 2:
        return np.empty((0, 2, 3), dtype=np.float32)
    xyz = kind.trace(np.asarray(path, dtype=float)).astype(np.float32)
    return np.stack([xyz[:-1], xyz[1:]], axis=1)


def state_along(space, path: np.ndarray, fraction: float) -> np.ndarray:
    """The state ``fraction`` of the way along ``path`` ``(m, n)``, by length in the space's
    metric, on the space's own interpolation of the segment it falls in: ``(n,)``.
    """
    path = np.asarray(path, dtype=float)
    if len(path) == 1:
        return path[0].copy()
    lengths = space.distances(path[:-1], path[1:])
    total = float(lengths.sum())
    if total <= 0.0:
        return path[0].copy()
    at = min(max(float(fraction), 0.0), 1.0) * total
    ends = np.cumsum(lengths)
    i = min(int(np.searchsorted(ends, at)), len(lengths) - 1)
    before = ends[i] - lengths[i]
    t = 0.0 if lengths[i] <= 0.0 else min(max((at - before) / lengths[i], 0.0), 1.0)
    return space.interpolate(path[i], path[i + 1], t)


def read_number(text: str, what: str, low: float, high: float, integer: bool = False) -> float:
    """A number typed into a field, ``low < value <= high`` (``low <= value`` for integers).

    Raises
    ------
    ValueError
        Naming the field and what it holds, for text that is not such a number.
    """
    kind = "a whole number" if integer else "a number"
    try:
        value = float(text.strip())
    except (ValueError, AttributeError):
        raise ValueError(f"{what}: expected {kind} from {low:g} to {high:g}, got {text!r}") from None
    ok = math.isfinite(value) and value <= high and (value >= low if integer else value > low)
    if not ok or (integer and value != int(value)):
        raise ValueError(f"{what}: expected {kind} from {low:g} to {high:g}, got {text!r}")
    return value


def ellipsoid_mesh(sampler, cost: float, robot=None, subdivisions: int = 2) -> tuple[np.ndarray, np.ndarray] | None:
    """The informed set's boundary for ``cost`` as a mesh (vertices, faces) in world
    coordinates, or None where it is not a 3-D ellipsoid of the world: a space that is not
    R^3 (SE(2), rotations), or one whose state is not the robot frame's position (``robot``: the
    kind or model whose ``translation`` places states; a 3-joint arm's joint space would be drawn
    as if it were positions).
    """
    import trimesh

    if sampler.n != 3 or not math.isfinite(cost) or cost + sampler.tolerance <= sampler.c_min:
        return None
    if not isinstance(sampler.space, ConfigurationSpace):
        return None
    if robot is not None:
        probes = np.array([sampler.space.lower, sampler.space.upper, sampler.start, sampler.goal])
        if not np.allclose(to_world(robot, probes), probes, atol=1e-6):
            return None
    sphere = trimesh.creation.icosphere(subdivisions=subdivisions)
    vertices = sampler.boundary(cost, sphere.vertices)
    if len(vertices) != len(sphere.vertices):
        return None
    return vertices.astype(np.float32), sphere.faces.astype(np.int32)


class PlanningJob:
    """One planning run in its own thread (the page stays responsive), stoppable at any time.

    Parameters
    ----------
    problem : Scene or Problem
    planner, optimiser : str, str or None
    time_limit : float
    seed : int
    on_progress : callable(Progress)
        Called from the planning thread at most every ``interval`` seconds.
    on_done : callable(PlanResult or None, Exception or None)
    optimiser_options, planner_options : dict, optional
        The optimiser's and the planner's options (``make_planner``'s keywords). A bad option
        raises ValueError here, before any thread starts.
    max_iterations : int, optional
        Stop after this many iterations too: with the seed, the run ``plan(...,
        max_iterations=N, seed=S)`` makes, whatever the progress reports draw.
    """

    def __init__(
        self,
        problem,
        planner: str,
        optimiser: str | None,
        time_limit: float,
        seed: int,
        on_progress: Callable[[Progress], None],
        on_done: Callable[[PlanResult | None, Exception | None], None],
        interval: float = 0.1,
        optimiser_options: dict | None = None,
        planner_options: dict | None = None,
        max_iterations: int | None = None,
    ) -> None:
        self.planner = make_planner(problem, planner, optimiser, optimiser_options or None, **(planner_options or {}))
        self.result: PlanResult | None = None
        self.time_limit, self.seed, self.max_iterations = time_limit, seed, max_iterations
        self._args = (time_limit, seed, on_progress, on_done, interval)
        self.thread = threading.Thread(target=self._run, daemon=True, name="oirrt3d-plan")

    def start(self) -> PlanningJob:
        """Start planning in the job's thread; returns at once."""
        self.thread.start()
        return self

    def _run(self) -> None:
        time_limit, seed, on_progress, on_done, interval = self._args
        try:
            self.result = self.planner.solve(
                time_limit=time_limit,
                max_iterations=self.max_iterations,
                seed=seed,
                progress=on_progress,
                progress_interval=interval,
            )
        except Exception as exc:  # shown in the page, never lost in a thread
            on_done(None, exc)
            return
        on_done(self.result, None)

    def stop(self, wait: float | None = 5.0) -> None:
        """Ask the planner to stop and wait up to ``wait`` seconds for the thread (not from itself)."""
        self.planner.stop()
        if wait is not None and self.thread.is_alive() and threading.current_thread() is not self.thread:
            self.thread.join(wait)

    @property
    def running(self) -> bool:
        """Is the planning thread still running?"""
        return self.thread.is_alive()


class SceneRoot:
    """The folders whose scene files the page's file box may open: ``root`` (after resolving
    ``..`` and links) and the shipped scenes. Anything else is refused with the same message
    whether or not it exists, so the page learns nothing about the rest of the server.

    Parameters
    ----------
    root : path
        The folder served (``oirrt3d view --scene-root``; default the directory ``view`` was
        started in).
    """

    def __init__(self, root: str | Path) -> None:
        root = Path(root).expanduser()
        if not root.is_dir():
            raise ValueError(f"--scene-root: {root} is not a folder")
        self.root = root.resolve()
        self.shipped = scenes_dir().resolve()

    def resolve(self, text: str) -> Path:
        """The scene file a user typed: a shipped scene's name (only ever the shipped file, never a
        file of that name elsewhere), or a file under the root (relative paths are relative to
        it). Raises ValueError with the reason otherwise.
        """
        text = text.strip()
        if not text:
            raise ValueError("no file given")
        shipped = shipped_scenes()
        if text in shipped:
            return shipped[text].resolve()
        candidate = Path(text).expanduser()
        if not candidate.is_absolute():
            candidate = self.root / candidate
        real = candidate.resolve()
        if not (real.is_relative_to(self.root) or real.is_relative_to(self.shipped)):
            raise ValueError(f"{text}: outside the scene root {self.root}; the viewer opens files only there")
        if not real.is_file():
            raise ValueError(f"{text}: no such scene file under {self.root}")
        return real
