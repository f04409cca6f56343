"""One run as a viewer tab shows it: the run's state (its result, traces and paths) and its
drawing (the tree, the planner's and the optimised path, the informed set, the counters and the
convergence plot).

Threads: the planning thread reports progress and its result, and viser's threads toggle what is
shown, export and replay; every method here runs with the session's drawing lock held (the lock
is the session's, passed in, since the start and goal handles and the path player draw under it
too). The :class:`RunView` is the only writer of its state; the session reads it under the lock.
"""

from __future__ import annotations

import math
import threading
import time
from dataclasses import dataclass
from typing import Any

import numpy as np

from oirrt3d.results import PlanResult, costs_at
from oirrt3d.sampling import GoalSetSampler, InformedSampler
from oirrt3d.viewer.drawing import COLOURS
from oirrt3d.viewer.session import CheckRate, EdgeChunker, edges_to_world, ellipsoid_mesh, path_segments, to_world


def _checks(stats: dict[str, float]) -> int:
    """State and segment checks in a checker's counters."""
    return int(stats.get("motion_checks", 0) + stats.get("state_checks", 0))


@dataclass(frozen=True)
class ShowBoxes:
    """The page's "Show" checkboxes (viser GUI handles, each with a ``value``)."""

    tree: Any
    samples: Any
    ellipsoid: Any
    raw: Any
    best: Any


class RunView:
    """The state and drawing of the run a tab shows (see the module docstring).

    Parameters
    ----------
    scene_api
        The tab's viser scene (``client.scene``).
    lock : threading.RLock
        The session's drawing lock.
    show : ShowBoxes
    counters, plot
        The page's counters (Markdown) and convergence plot (uPlot).

    Attributes
    ----------
    result : PlanResult or None
        The finished run's result (None while it runs, or for a replay).
    trace, raw_trace : list of (seconds, cost)
    best_path, raw_path : (m, n) float or None
        The optimised path shown and the planner's own behind it.
    nodes : dict
        The scene nodes of the paths and the informed set, by key.
    """

    def __init__(self, scene_api, lock: threading.RLock, show: ShowBoxes, counters, plot) -> None:
        self.scene_api, self.lock, self.show, self.counters, self.plot = scene_api, lock, show, counters, plot
        self.kind: Any = None
        self.player: Any = None
        self.handle_scale = 1.0
        self.informed: InformedSampler | GoalSetSampler | None = None
        self.check_rate = CheckRate()
        self.nodes: dict = {}
        self._reset()

    def _reset(self) -> None:
        self.result: PlanResult | None = None
        self.trace: list = []
        self.raw_trace: list = []
        self.best_path: np.ndarray | None = None
        self.raw_path: np.ndarray | None = None
        self.chunker = EdgeChunker()
        self.tree_nodes: list = []

    # ----------------------------------------------------------------- lifecycle
    def new_scene(self, kind, handle_scale: float, player) -> None:
        """A scene was opened (its nodes cleared): nothing of a run is shown."""
        with self.lock:
            self.kind, self.handle_scale, self.player = kind, handle_scale, player
            self.nodes = {}
            self._reset()
            self.plot.data = (np.zeros(1), np.full(1, np.nan), np.full(1, np.nan))

    def new_run(self, informed: InformedSampler | GoalSetSampler) -> None:
        """A run starts: the last one's tree and paths go; ``informed`` draws its informed set (the
        viewer's own sampler: drawing from the planner's would change its counters, and so the run).
        """
        with self.lock:
            self.informed = informed
            for handle in self.tree_nodes:
                handle.remove()
            self._reset()
            self._draw_paths()
        self.check_rate.restart(time.perf_counter())

    def forget(self) -> None:
        """The tab closed: drop the tree and the run."""
        with self.lock:
            self._reset()

    # ----------------------------------------------------------------- reports
    def progress(self, p) -> None:
        """Draw a progress report (:class:`~oirrt3d.planners.Progress`) of the run shown."""
        kind = self.kind
        if p.tree_edges is not None:
            _, updates = self.chunker.reset(edges_to_world(kind, p.tree_edges))
            self._draw_chunks(updates, drop_from=len(self.chunker.chunks))
        if len(p.new_edges):
            self._draw_chunks(self.chunker.append(edges_to_world(kind, p.new_edges)))
        if p.best_path is not None:
            self.best_path, self.raw_path = p.best_path, p.raw_path
            self.trace.append((p.elapsed, p.best_cost))
            self._draw_paths()
            self.draw_informed(p.best_cost)
        rate = self.check_rate.update(time.perf_counter(), _checks(p.stats))
        best = f"{p.best_cost:.4g}" if math.isfinite(p.best_cost) else "none yet"
        self.counters.content = (
            f"t = {p.elapsed:.1f} s · iterations {p.iterations} · trees {p.trees} · nodes {p.nodes} · "
            f"checks/s {rate:,.0f} · best {best}"
        )
        self._draw_plot(p.elapsed)

    def finish(self, result: PlanResult) -> str:
        """The run ended with ``result``: show its path and curve; returns the status line."""
        with self.lock:
            self.result = result
            self.trace = [tuple(x) for x in result.trace]
            self.raw_trace = [tuple(x) for x in result.raw_trace]
            if not result.solved:
                return f"done: **{result.planner}** found no path within the limit"
            self.best_path = result.path
            self._draw_paths()
            self._draw_plot(result.stats["time"])
        return (
            f"done: **{result.planner}** cost {result.cost:.5g}, first path after "
            f"{result.first_solution_time:.2f} s, {len(result.trace)} improvements"
        )

    def replay(self, path: np.ndarray | None, trace, raw_trace) -> None:
        """Show a stored run: its path and convergence curve."""
        with self.lock:
            self.trace, self.raw_trace = [tuple(x) for x in trace], [tuple(x) for x in raw_trace]
            self.best_path = self.raw_path = path
            if path is not None:
                self._draw_paths()
            if self.trace:
                self._draw_plot(self.trace[-1][0])

    # ----------------------------------------------------------------- drawing
    def _draw_chunks(self, updates, drop_from: int | None = None) -> None:
        if drop_from is not None:
            for handle in self.tree_nodes[drop_from:]:
                handle.remove()
            self.tree_nodes = self.tree_nodes[:drop_from]
        for u in updates:
            if u.index < len(self.tree_nodes):
                self.tree_nodes[u.index].points = u.points
            else:
                self.tree_nodes.append(
                    self.scene_api.add_line_segments(
                        f"/tree/{u.index:05d}",
                        u.points,
                        COLOURS["tree"],
                        thickness=1.0,
                        thickness_units="screen",
                        visible=self.show.tree.value,
                    )
                )

    def add_paths(self, scene_api, visible: bool = True) -> dict:
        """The planner's path and the optimised path as line segments in ``scene_api`` (``visible``
        False: as the page's checkboxes say).
        """
        handles = {}
        for key, path, width, box in (
            ("raw", self.raw_path, 3.0, self.show.raw),
            ("best", self.best_path, 5.0, self.show.best),
        ):
            handles[key] = scene_api.add_line_segments(
                f"/path/{key}",
                path_segments(self.kind, path),
                COLOURS[key],
                thickness=width,
                thickness_units="screen",
                visible=box.value if visible else True,
            )
        return handles

    def add_tree(self, scene_api) -> None:
        """The tree, as drawn now, in another scene (a snapshot's)."""
        for i, chunk in enumerate(self.chunker.chunks):
            scene_api.add_line_segments(
                f"/tree/{i:05d}", chunk, COLOURS["tree"], thickness=1.0, thickness_units="screen"
            )

    def _draw_paths(self) -> None:
        self.nodes.update(self.add_paths(self.scene_api))
        if self.player is not None:
            self.player.set_path(self.best_path)

    def draw_informed(self, cost: float) -> None:
        """The informed set for ``cost``: its ellipsoid and samples, as far as they are shown."""
        sampler = self.informed
        if sampler is None:
            return
        mesh = ellipsoid_mesh(sampler, cost, self.kind) if self.show.ellipsoid.value else None
        if mesh is not None:
            self.nodes["ellipsoid"] = self.scene_api.add_mesh_simple(
                "/informed/ellipsoid", mesh[0], mesh[1], color=(120, 200, 120), opacity=0.15, side="double"
            )
        if not self.show.samples.value:
            return
        pts = sampler.sample_many(np.random.default_rng(0), cost, 400)
        if len(pts):
            self.nodes["samples"] = self.scene_api.add_point_cloud(
                "/informed/samples",
                to_world(self.kind, pts),
                COLOURS["samples"],
                point_size=0.15 * self.handle_scale,
                precision="float32",
            )

    def _draw_plot(self, now: float) -> None:
        if not self.trace:
            return
        xs = [t for t, _ in self.trace] + [now]
        ys = [c for _, c in self.trace] + [self.trace[-1][1]]
        raw = costs_at(self.raw_trace, xs)
        raw[~np.isfinite(raw)] = np.nan  # uPlot leaves gaps for NaN, not inf
        self.plot.data = (np.array(xs), np.array(ys), raw)

    def apply_visibility(self) -> None:
        """Show and hide the tree, paths and informed set as the checkboxes say."""
        with self.lock:
            for handle in self.tree_nodes:
                handle.visible = self.show.tree.value
            for key, box in (("raw", self.show.raw), ("best", self.show.best)):
                if key in self.nodes:
                    self.nodes[key].visible = box.value
            for key, box in (("ellipsoid", self.show.ellipsoid), ("samples", self.show.samples)):
                if key in self.nodes and not box.value:
                    self.nodes.pop(key).remove()
            if self.trace and (self.show.ellipsoid.value or self.show.samples.value):
                self.draw_informed(self.trace[-1][1])
