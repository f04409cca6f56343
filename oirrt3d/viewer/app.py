"""The browser viewer: a viser server where each tab is its own planning session."""

from __future__ import annotations

import json
import socket
import threading
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import viser

from oirrt3d.loader import load_scene, resolve_scene, scene_name, shipped_scenes
from oirrt3d.planners import planner_names, resolve_default
from oirrt3d.results import PlanResult, result_json
from oirrt3d.sampling import informed_sampler
from oirrt3d.scene import Scene, SceneError
from oirrt3d.viewer.access import AccessGuard, guarded_server, is_loopback, new_token
from oirrt3d.viewer.controls import Controls
from oirrt3d.viewer.drawing import COLOURS, RobotDrawing, WorldDrawing, draw_world, view_box
from oirrt3d.viewer.ends import EndControls
from oirrt3d.viewer.playback import PathPlayer
from oirrt3d.viewer.run_view import RunView
from oirrt3d.viewer.session import (
    PlanningJob,
    SceneRoot,
)
from oirrt3d.viewer.world_controls import WorldControls
from oirrt3d.world import World

DEFAULT_LABEL = "Default: WP OIB-RRT, planner cost"
"""The picker's first entry: the open scene's robot kind's default
(:meth:`~oirrt3d.kinds.base.RobotKind.default_planner`)."""

NAMES: dict[str, tuple[str | None, str | None, dict]] = {DEFAULT_LABEL: (None, None, {})}
NAMES.update({name: (planner, optimiser, {}) for planner, optimiser, name in planner_names()})
"""What the planner picker offers: the default first (None: chosen by the space), then the
fifteen, each ``(planner, optimiser, options)``."""


def picked(label: str, scene: Scene) -> tuple[str, str | None, dict, dict]:
    """``(planner, optimiser, options, optimiser_options)`` that the picker's ``label`` runs on
    ``scene``.
    """
    planner, optimiser, options = NAMES[label]
    return resolve_default(planner, optimiser, options, scene.space, default=scene.kind.default_planner())


@dataclass
class Replay:
    """A stored benchmark run to show: its scene, path and convergence curve."""

    scene: str
    planner: str
    path: np.ndarray | None
    trace: list
    raw_trace: list


PAST = {"add": "added", "remove": "removed", "move": "moved"}


class Session:
    """One browser tab: its own scene nodes, GUI, planner thread, tree and path.

    The tab's parts, each in its own module and each the one owner of its state: the world and
    robots drawn (:mod:`.drawing`), the start and goal handles (:mod:`.ends`), the run shown
    (:class:`~oirrt3d.viewer.run_view.RunView`: its result, traces, paths, tree, informed set
    and plot), moving along the path (:mod:`.playback`) and the planning thread
    (:class:`~oirrt3d.viewer.session.PlanningJob`); this class builds the GUI, opens scenes and
    starts and stops runs.

    Threads: viser calls the callbacks from its own threads and the planning thread reports
    progress; drawing holds :attr:`lock` (re-entrant), state checks hold :attr:`check_lock` (the
    scene's checker serves one thread; planning works on a clone of it). Starting and stopping
    runs holds :attr:`plan_lock`: a tab has at most one planning thread, the newest request wins
    (a burst of Plan clicks, or a click and the replan timer, starts one run), a new run starts
    only once the old one's thread has ended, and a report or result of an older run is dropped.
    """

    def __init__(self, app: ViewerApp, client: viser.ClientHandle) -> None:
        self.app, self.client = app, client
        self.scene: Scene | None = None
        self.job: PlanningJob | None = None
        self.ends: EndControls | None = None
        self.player: PathPlayer | None = None
        self.world_drawing: WorldDrawing | None = None
        self.world_controls: WorldControls | None = None
        self._unsubscribe: Callable[[], None] | None = None
        self.lock = threading.RLock()
        self.check_lock = threading.RLock()
        self.plan_lock = threading.Lock()
        self._generation = 0
        """Counts runs asked for; a job's callbacks act only while theirs is the newest."""
        self._requests = 0
        self._request_lock = threading.Lock()
        self.jobs_started = 0
        """Planning threads this tab has started (each ended before the next began)."""
        self._catalogue = app.catalogue()
        """This tab's picker: the app's scenes and the files this tab opened."""
        self.closed = False
        self.ready = threading.Event()
        """Set once the tab's first scene (or replay) has been opened and sent: from then on
        :attr:`scene` is the scene shown, unless opening it failed."""
        self.progress_interval = 0.1
        """Seconds between the planning thread's progress reports (each redraws the tree)."""
        self._replan_timer: threading.Timer | None = None
        self.controls = Controls(
            client.gui, list(self._catalogue), app.initial, app.scene_root.root, list(NAMES), DEFAULT_LABEL
        )
        """The tab's widgets."""
        c = self.controls
        self.run = RunView(client.scene, self.lock, c.show, c.counters, c.plot)
        """The run shown: its result, traces and paths, and their drawing."""
        self._wire()

    @property
    def result(self) -> PlanResult | None:
        """The finished run's result (None while a run goes, or for a replay)."""
        return self.run.result

    @property
    def best_path(self) -> np.ndarray | None:
        """The optimised path shown."""
        return self.run.best_path

    @property
    def trace(self) -> list:
        """``(seconds, cost)`` of the run shown."""
        return self.run.trace

    @property
    def nodes(self) -> dict:
        """The scene nodes of the paths and the informed set shown."""
        return self.run.nodes

    # ----------------------------------------------------------------- GUI
    def _wire(self) -> None:
        """The widgets' callbacks."""
        c = self.controls
        c.open_button.on_click(lambda _: self._open_clicked())
        c.plan_button.on_click(lambda _: self.plan())
        c.stop_button.on_click(lambda _: self.stop())
        for box in (c.show.tree, c.show.samples, c.show.ellipsoid, c.show.raw, c.show.best):
            box.on_update(lambda _: self.run.apply_visibility())
        c.html_button.on_click(lambda _: self.export_html())
        c.json_button.on_click(lambda _: self.export_json())

    def set_status(self, text: str) -> None:
        """Show ``text`` (Markdown) as the page's status line."""
        self.controls.set_status(text)

    # ----------------------------------------------------------------- scene
    def _not_opened(self, what: str, reason: Exception | str) -> bool:
        self.set_status(f"cannot open **{what}**: {reason}")
        self.client.add_notification("Scene not loaded", str(reason), color="red", auto_close_seconds=10.0)
        return False

    def _open_clicked(self) -> None:
        self.open_from_page()

    @property
    def current(self) -> Scene:
        """The open scene (a session always has one once its tab has connected)."""
        if self.scene is None:
            raise RuntimeError("no scene is open in this session")
        return self.scene

    @property
    def start(self) -> np.ndarray:
        """The start shown (where it was dragged to, or the scene's)."""
        assert self.ends is not None, "no scene is open"
        return self.ends.q["start"]

    @property
    def goal(self) -> np.ndarray:
        """The goal shown."""
        assert self.ends is not None, "no scene is open"
        return self.ends.q["goal"]

    def open_from_page(self) -> bool:
        """The "Open scene" button: the file typed in the box (only under the scene root), or else
        the scene picked. A file opened joins the picker.
        """
        pick = self.controls.scene_pick
        text = self.controls.scene_file.value.strip()
        if not text:
            return self.open_scene(self._catalogue[pick.value])
        try:
            target = self.app.scene_root.resolve(text)
        except ValueError as exc:
            return self._not_opened(text, exc)
        label = self.app.label(target)
        if not self.open_scene(str(target)):
            return False
        self._catalogue.setdefault(label, str(target))
        pick.options = tuple(self._catalogue)
        pick.value = label
        return True

    def catalogue(self) -> dict[str, str]:
        """The picker of this tab: label -> scene file, in the order added."""
        return dict(self._catalogue)

    def open_scene(self, name: str) -> bool:
        """Load and draw a scene (a shipped name or a path; the caller has checked where it may
        come from); an error is shown in the page and the old scene stays.
        """
        with self.plan_lock:  # no run may start on the old scene while the new one opens
            self._end_job()
            self._generation += 1  # drop whatever the old run still reports
            self.controls.running(False)
            return self._open(name)

    def _open(self, name: str) -> bool:
        try:
            scene = load_scene(name, validate=False)
        except (SceneError, ValueError, OSError) as exc:
            return self._not_opened(str(name), exc)
        with self.lock:
            if self.player is not None:
                self.player.remove()
            if self.ends is not None:
                self.ends.remove()
            if self.world_controls is not None:
                self.world_controls.remove()
            if self._unsubscribe is not None:
                self._unsubscribe()
            self.scene = scene
            self.client.scene.reset()
            self.world_drawing = draw_world(self.client.scene, scene)
            lo, hi = view_box(scene)
            extent = float(np.max(hi - lo))
            self.handle_scale = 0.12 * extent
            self.ends = EndControls(self.client, scene, self.handle_scale, self._end_moved)
            for key in ("start", "goal"):
                self.ends.draw(key, valid=not self._why_invalid(self.ends.q[key]))
            self.player = PathPlayer(self.client, scene, 0.08 * self.handle_scale, self.lock)
            self.world_controls = WorldControls(self.client, scene, self.handle_scale, self.edit_world)
            self._unsubscribe = scene.world.on_change(self._world_changed)
            self.view = (tuple(0.5 * (lo + hi) + np.array([0.6, -1.0, 0.8]) * extent), tuple(0.5 * (lo + hi)))
            self.look()
            self.run.new_scene(scene.kind, self.handle_scale, self.player)
        self.set_status(f"scene **{scene.name}** ({scene.dimension}-D, {scene.kind.describe()})")
        return True

    def look(self) -> None:
        """Point this tab's camera at the scene, from above one corner."""
        position, target = self.view
        self.client.camera.position = position
        self.client.camera.look_at = target

    def _end_moved(self, key: str, phase: str) -> None:
        """The start or goal moved (``phase``: ``"drag"`` while a gizmo moves, ``"end"`` when it
        is let go, ``"slider"`` for a slider's new value).
        """
        assert self.ends is not None
        if phase in ("pose", "mode"):
            self._goal_pose_changed(phase)
            return
        q = self.ends.q[key]
        if phase == "drag":
            with self.lock:
                self.ends.draw(key, valid=self.ends.valid[key])
            return
        reason = self._why_invalid(q)
        with self.lock:
            self.ends.draw(key, valid=not reason)
        if reason:
            self.stop()
            self.set_status(f"the {key} is **{reason}**: move it to plan")
            return
        self.set_status(f"{key} moved")
        other = self.goal if key == "start" else self.start
        if self.controls.replan.value and not self._why_invalid(other):
            if phase == "slider":
                self._replan_soon()
            else:
                self.plan()

    def _goal_pose_changed(self, phase: str) -> None:
        """The goal pose was let go (``"pose"``: solve its goal set) or the goal went between a
        state and a pose (``"mode"``).
        """
        assert self.ends is not None and self.scene is not None
        if phase == "mode" and not (self.ends.pose_mode is not None and self.ends.pose_mode.value):
            self._end_moved("goal", "end")  # the goal state shown is the goal again
            return
        pose = self.ends.goal_pose()
        with self.check_lock:
            found = self.scene.kind.goal_states(pose, self.scene.checker.is_valid, np.random.default_rng(0), self.start)
        if not len(found):
            self.ends.show_goal_set(None)
            with self.lock:
                self.ends.draw("goal", valid=False)
            self.stop()
            self.set_status(f"the goal pose is **{found.why_none}**: move it to plan")
            return
        self.ends.show_goal_set(found.states)
        with self.lock:
            self.ends.draw("goal", valid=True)
        self.set_status(f"goal pose: {len(found)} inverse kinematics solutions, a path to any of them will do")
        if self.controls.replan.value and not self._why_invalid(self.start):
            self.plan()

    # ----------------------------------------------------------------- the world
    def edit_world(self, change: Callable[[World], str | None]) -> None:
        """Change the open scene's world with ``change(world)`` (see :class:`~oirrt3d.world.World`),
        from any thread: under :attr:`check_lock`, as every use of the scene's checker. The page
        then shows the new world and the ends' validity in it and, with "Replan" on, plans again;
        a run going keeps the world it started in. An error (a taken name, a bad pose) is shown
        in the page. What ``change`` returns, if anything, is the status line.
        """
        with self.check_lock:
            if self.scene is None:
                return
            try:
                said = change(self.scene.world)
            except (ValueError, KeyError) as exc:
                self.set_status(f"cannot change the world: {exc}")
                return
        if said and self.scene is not None and not any(self._why_invalid(q) for q in (self.start, self.goal)):
            self.set_status(said)

    def _world_changed(self, change: str, name: str) -> None:
        """The open scene's world changed (the scene has its new checker): redraw and re-check."""
        scene, ends = self.scene, self.ends
        if scene is None or ends is None or self.world_drawing is None or self.world_controls is None:
            return
        with self.lock:
            self.world_drawing.show(scene.obstacles)
            self.world_controls.refresh()
        reasons = {key: self._why_invalid(ends.q[key]) for key in ("start", "goal")}
        with self.lock:
            for key, reason in reasons.items():
                ends.draw(key, valid=not reason)
        said = f"{name}: {PAST.get(change, change)}"
        for key, reason in reasons.items():
            if reason:
                said += f"; the {key} is **{reason}**"
        self.set_status(said)
        if ends.pose_mode is not None and ends.pose_mode.value:
            self._goal_pose_changed("pose")  # its goal set, in the new world (and a run, with replan)
        elif self.controls.replan.value and not any(reasons.values()):
            self._replan_soon(0.0)

    def _replan_soon(self, delay: float = 0.5) -> None:
        """Plan once the sliders have rested for ``delay`` seconds (each change restarts it)."""
        with self.plan_lock:
            if self.closed:
                return
            if self._replan_timer is not None:
                self._replan_timer.cancel()
            self._replan_timer = threading.Timer(delay, self.plan)
            self._replan_timer.daemon = True
            self._replan_timer.start()

    def _why_invalid(self, q: np.ndarray) -> str:
        """Why ``q`` is not a valid state, in words (empty when valid), from any of viser's
        callback threads.
        """
        with self.check_lock:
            return "" if self.scene is None else self.scene.why_invalid(q)

    # ----------------------------------------------------------------- planning
    def problem(self):
        """The scene's problem between the start and goal shown (which may have been moved), to
        the goal pose's goal set when the goal is a pose.
        """
        problem = self.current.problem.with_ends(self.start, self.goal)
        goal_set = None if self.ends is None else self.ends.goal_set
        return problem if goal_set is None else problem.with_goals(goal_set)

    def plan(self) -> None:
        """Plan with the page's settings, in the planning thread (an error is shown in the page).

        Any thread may call it. A run already going is stopped, and its thread has ended, before
        the new one starts; of several calls that overlap, only the newest plans.
        """
        with self._request_lock:  # not plan_lock, held by the run being started: overlapping
            self._requests += 1  # calls all take a ticket at once, and only the newest plans
            ticket = self._requests
        with self.plan_lock:
            if ticket != self._requests or self.scene is None or self.closed:
                return  # a newer request supersedes this one, or the tab is gone
            self._end_job()
            self._start_job()

    def _start_job(self) -> None:
        """Under :attr:`plan_lock`, with no run going: start one with the page's settings."""
        assert self.scene is not None
        ends = self.ends
        if ends is not None and ends.pose_mode is not None and ends.pose_mode.value and ends.goal_set is None:
            self.set_status("the goal pose has no collision-free solution: not planning")
            return
        for key in ("start", "goal"):
            reason = self._why_invalid(getattr(self, key))
            if reason:
                self.set_status(f"the {key} is **{reason}**: not planning")
                return
        label = self.controls.planner_pick.value
        planner, optimiser, preset, optimiser_preset = picked(label, self.scene)
        self._generation += 1
        generation = self._generation
        try:
            asked = self.controls.settings()
            if asked.optimiser_options and optimiser is None:
                raise ValueError(f"{label} has no optimiser to take options")
            problem = self.problem()
            job = PlanningJob(
                problem,
                planner,
                optimiser,
                asked.time_limit,
                asked.seed,
                lambda p: self._progress(generation, p),
                lambda result, error: self._done(generation, result, error),
                interval=self.progress_interval,
                optimiser_options={**optimiser_preset, **asked.optimiser_options},
                planner_options={**preset, **asked.planner_options},
                max_iterations=asked.max_iterations,
            )
        except ValueError as exc:
            self.set_status(f"cannot plan: {exc}")
            return
        self.run.new_run(informed_sampler(problem.space, problem.start, problem.goals, problem.goal_tolerance))
        self.job = job
        self.controls.running(True)
        self.set_status(f"planning with **{label}** ...")
        self.jobs_started += 1
        job.start()

    def _end_job(self) -> None:
        """Under :attr:`plan_lock`: stop the run, if any, and wait for its thread to end."""
        job = self.job
        if job is not None and job.running:
            job.stop(wait=None)
            job.thread.join()

    def stop(self) -> None:
        """Stop the planning run, if any, and wait until its thread has ended (any thread but the
        planning thread itself may call it).
        """
        with self.plan_lock:
            self._end_job()

    def _current(self, generation: int) -> bool:
        """Is ``generation`` the newest run, in a tab still open?"""
        return generation == self._generation and not self.closed

    def _progress(self, generation: int, p) -> None:
        """From the planning thread, at most every :attr:`progress_interval` seconds."""
        if not self._current(generation):
            return
        with self.lock, self.client.atomic():
            if self._current(generation):
                self.run.progress(p)

    def _done(self, generation: int, result, error) -> None:
        with self.lock:
            if not self._current(generation):
                return
            self._finished(result, error)

    def _finished(self, result, error) -> None:
        self.controls.running(False)
        self.set_status(f"planning failed: {error}" if error is not None else self.run.finish(result))

    # ----------------------------------------------------------------- replay and export
    def show_replay(self, replay: Replay) -> None:
        """Open a stored run's scene and show its path and convergence curve."""
        if not self.open_scene(replay.scene):
            return
        self.run.replay(replay.path, replay.trace, replay.raw_trace)
        self.set_status(f"replay: **{replay.planner}** on {self.current.name}")

    def result_json(self) -> dict:
        """The shown result in the form of ``oirrt3d plan --out`` (a replay's path and trace only)."""
        result, job = self.result, self.job
        if result is None or job is None:
            return {
                "scene": self.scene.name if self.scene else None,
                "solved": self.best_path is not None,
                "path": None if self.best_path is None else np.asarray(self.best_path).tolist(),
                "trace": [list(x) for x in self.trace],
            }
        # the run behind the result, whatever the GUI shows now
        optimiser = None if job.planner.optimiser is None else job.planner.optimiser.name
        return result_json(
            self.current.name, result, optimiser, job.seed, job.time_limit, None, self.current.provenance()
        )

    def export_json(self) -> None:
        """Send the result to the browser as a JSON download."""
        if self.scene is None:
            return
        self.client.send_file_download("path.json", (json.dumps(self.result_json(), indent=1) + "\n").encode())

    def snapshot_html(self) -> str:
        """A standalone HTML page of the current view (obstacles, tree, paths, the robot at the
        start and the goal).
        """
        # a server of its own only to serialise the scene: guarded by a token nobody is told
        server = guarded_server("127.0.0.1", 0, AccessGuard(new_token(), loopback=True))
        try:
            ser = server.get_scene_serializer()
            s = server.scene
            scene = self.current
            draw_world(s, scene)
            with self.lock:
                self.run.add_tree(s)
                self.run.add_paths(s, visible=False)
            for key in ("start", "goal"):
                drawing = RobotDrawing(s, scene.kind, f"/{key}", 0.08 * self.handle_scale)
                drawing.show(getattr(self, key), COLOURS[key])
            return ser.as_html()
        finally:
            server.stop()

    def export_html(self) -> None:
        """Send a standalone HTML snapshot of the view to the browser as a download."""
        if self.scene is not None:
            self.client.send_file_download("snapshot.html", self.snapshot_html().encode())

    def close(self) -> None:
        """The tab closed: stop its planner (its thread has ended when this returns) and player,
        and drop its state.
        """
        with self.plan_lock:
            self.closed = True
            if self._replan_timer is not None:
                self._replan_timer.cancel()
            self._end_job()
        if self.player is not None:
            self.player.pause()
        self.job = None
        self.run.forget()
        if self._unsubscribe is not None:
            self._unsubscribe()
        self.scene = None


class ViewerApp:
    """The viewer server: every browser tab is its own :class:`Session`.

    Parameters
    ----------
    scene : str or path, optional
        The scene each new tab opens (a shipped name or any file; default ``"default"``).
    host, port
        Where to listen; 127.0.0.1 (this machine) unless another host is asked for. Whatever the
        host, a request must be same-origin and carry :attr:`token` (:mod:`.access`).
    replay : Replay, optional
        A stored benchmark run that each new tab shows instead.
    scene_root : path, optional
        The folder whose scene files the page's file box may open (and the shipped scenes);
        default the current directory. Scenes given here in Python or on the command line may be
        anywhere.
    token : str, optional
        The secret a page must hold (default: a fresh random one per app); open :attr:`url`.

    Threads: viser calls each session's callbacks from its own threads; planning runs in one more
    thread per session on a clone of the scene's checker, and the session's own queries (a dragged
    start or goal) hold the session's lock.
    """

    def __init__(
        self,
        scene: str | Path | None = None,
        host: str = "127.0.0.1",
        port: int = 8080,
        replay: Replay | None = None,
        scene_root: str | Path | None = None,
        token: str | None = None,
    ) -> None:
        self.replay = replay
        self.host = host
        self.token = token if token is not None else new_token()
        """The launch's secret: every request must carry it (see :mod:`.access`)."""
        self.scene_root = SceneRoot(Path.cwd() if scene_root is None else scene_root)
        self._lock = threading.Lock()
        self._stopped = False
        shipped = shipped_scenes()
        self._catalogue = {name: str(path.resolve()) for name, path in shipped.items()}
        self._shipped = {path.resolve(): name for name, path in shipped.items()}
        first = replay.scene if replay is not None else (scene or "default")
        load_scene(first, validate=False)  # fail now, on the command line, for a bad scene
        self.initial = self.add_scene(first)
        """The picker's label of the scene each new tab opens."""
        self.server = guarded_server(host, port, AccessGuard(self.token, is_loopback(host)))
        self.sessions: dict[int, Session] = {}
        self.server.on_client_connect(self._connect)
        self.server.on_client_disconnect(self._disconnect)

    @property
    def port(self) -> int:
        """The port the server listens on."""
        return self.server.get_port()

    @property
    def server_cookie(self) -> str:
        """The name of the cookie in which a page holds :attr:`token`."""
        return AccessGuard.cookie_name(self.port)

    @property
    def url(self) -> str:
        """The page's address, token included: what a browser opens. For a server on every
        interface (``0.0.0.0``, ``::``) it names this machine by its host name.
        """
        host = self.host
        if host in ("0.0.0.0", "::", ""):
            host = socket.gethostname()
        elif ":" in host:
            host = f"[{host}]"
        return f"http://{host}:{self.port}/?token={self.token}"

    def label(self, name_or_path: str | Path) -> str:
        """The picker's label of a scene: a shipped scene's name (given by name or by its file),
        or ``"NAME (path)"`` for another file (its path relative to the scene root where it lies
        there). A name is looked up as a path first, as ``oirrt3d view NAME`` does.
        """
        path = resolve_scene(name_or_path).resolve()
        if path in self._shipped:
            return self._shipped[path]
        shown = path.relative_to(self.scene_root.root) if path.is_relative_to(self.scene_root.root) else path
        return f"{scene_name(path)} ({shown})"

    def add_scene(self, name_or_path: str | Path) -> str:
        """Add a scene to the picker every new tab starts with; returns its label."""
        label = self.label(name_or_path)
        with self._lock:
            self._catalogue.setdefault(label, str(resolve_scene(name_or_path).resolve()))
        return label

    def catalogue(self) -> dict[str, str]:
        """The picker a new tab starts with: label -> scene file, in the order added (each tab
        then adds the files it opens to its own, :meth:`Session.catalogue`).
        """
        with self._lock:
            return dict(self._catalogue)

    def _connect(self, client: viser.ClientHandle) -> None:
        session = Session(self, client)
        with self._lock:
            stopped = self._stopped
            if not stopped:
                self.sessions[client.client_id] = session
        if stopped:  # a tab that connected while the app stopped
            session.close()
            return
        try:
            if self.replay is not None:
                session.show_replay(self.replay)
            else:
                session.open_scene(self.catalogue()[self.initial])
        finally:
            session.ready.set()

    def _disconnect(self, client: viser.ClientHandle) -> None:
        with self._lock:
            session = self.sessions.pop(client.client_id, None)
        if session is not None:
            session.close()

    def stop(self) -> None:
        """Close every session (each planning thread has ended when this returns) and stop the
        server.
        """
        with self._lock:
            self._stopped = True
            sessions = list(self.sessions.values())
            self.sessions.clear()
        for session in sessions:
            session.close()
        self.server.stop()
