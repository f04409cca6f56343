"""Moving along the shown path: a slider from the start (0) to the goal (1), a play button, and
the robot drawn at that point of the path, for every kind of robot (points, rigid bodies with
their orientation, arms with their links).

With "Real time" on, the slider is the fraction of the timed trajectory's duration (the path
timed under the scene's ``[limits]``, :func:`oirrt3d.trajectory.time_parameterise`), play runs it
at real time times the chosen speed, and a plot shows each coordinate's velocity against time.

Threads: the slider's callback runs on viser's threads and play runs in a thread of its own; both
draw under the session's lock, which the constructor takes. The trajectory is timed on first
use after the path changes, under the player's own lock, with a checker of the player's own.
"""

from __future__ import annotations

import threading
import time
from contextlib import AbstractContextManager

import numpy as np
import viser

from oirrt3d.trajectory import Trajectory, time_parameterise
from oirrt3d.validity import Checker
from oirrt3d.viewer.drawing import COLOURS, RobotDrawing
from oirrt3d.viewer.session import state_along

SPEEDS = ("0.25x", "0.5x", "1x", "2x", "4x")
"""Playback speeds of a timed trajectory, against real time."""

PLAY_SECONDS = 4.0
"""How long play takes from the start of the path to its goal."""


class PathPlayer:
    """The "Path" folder of a tab: where along the path, and play.

    Parameters
    ----------
    client
        The tab's viser client.
    scene
        The open scene (its robot, space, checker and ``[limits]``).
    marker_radius : float
        A point robot's sphere radius.
    lock : threading.RLock
        The session's lock, held while drawing.

    Attributes
    ----------
    path : (m, n) float or None
        The path played (the best one shown).
    """

    def __init__(self, client, scene, marker_radius: float, lock: AbstractContextManager) -> None:
        self.client, self.scene, self.space, self.lock = client, scene, scene.space, lock
        self.path: np.ndarray | None = None
        self._trajectory: Trajectory | None = None
        self._timing_lock = threading.Lock()
        self._checker: Checker | None = None  # cloned on first use: this tab's own, for the blends' checks
        self.drawing = RobotDrawing(client.scene, scene.kind, "/robots/along", marker_radius, opacity=0.8)
        self.folder = client.gui.add_folder("Path")
        with self.folder:
            self.slider = client.gui.add_slider("Along the path", min=0.0, max=1.0, step=0.001, initial_value=0.0)
            self.play_button = client.gui.add_button("Play", disabled=True)
            self.real_time = client.gui.add_checkbox("Real time", False, hint="time the path under the scene's limits")
            self.speed = client.gui.add_dropdown("Speed", SPEEDS, initial_value="1x")
            self.timing = client.gui.add_markdown("")
            names = scene.tangent_names
            self.velocity_plot = client.gui.add_uplot(
                data=(np.zeros(1), *(np.zeros(1) for _ in names)),
                series=(viser.uplot.Series(label="s"), *(viser.uplot.Series(label=n, width=1.5) for n in names)),
                scales={"x": viser.uplot.Scale(time=False, auto=True), "y": viser.uplot.Scale(auto=True)},
                title="Velocity",
                aspect=1.6,
                visible=False,
            )
        self.slider.on_update(lambda _: self.show(float(self.slider.value)))
        self.play_button.on_click(lambda _: self.play())
        self.real_time.on_update(lambda _: self._real_time_changed())
        self._thread: threading.Thread | None = None
        self._stop = threading.Event()

    def set_path(self, path: np.ndarray | None) -> None:
        """Play ``path`` from now on (``None``: nothing to play); the robot is drawn where the
        slider stands on it.
        """
        with self._timing_lock:
            self.path = None if path is None or len(path) == 0 else np.asarray(path, dtype=float)
            self._trajectory = None
        self.play_button.disabled = self.path is None
        if self.real_time.value:
            self._real_time_changed()
        else:
            self.show(float(self.slider.value))

    def trajectory(self) -> Trajectory | None:
        """The shown path timed under the scene's limits (None without a path or limits; the
        reason is then shown under the speed).
        """
        with self._timing_lock:
            if self._trajectory is None and self.path is not None:
                try:
                    limits = self.scene.limits(names=("velocity", "acceleration"))
                    checker = self._checker = self._checker or self.scene.checker.clone()
                    self._trajectory = time_parameterise(self.space, checker, self.path, limits)
                except ValueError as exc:
                    self.timing.content = f"Real time needs limits: {exc}"
                    return None
                traj = self._trajectory
                self.timing.content = (
                    f"Trajectory: **{traj.duration:.3g} s**, {len(traj.times)} samples, "
                    f"stops at {traj.stops} of {max(len(self.path) - 2, 0)} corners"
                )
                self.velocity_plot.data = (traj.times, *traj.velocities.T)
            return self._trajectory

    def _real_time_changed(self) -> None:
        timed = bool(self.real_time.value) and self.trajectory() is not None
        self.velocity_plot.visible = timed
        if not self.real_time.value:
            self.timing.content = ""
        self.show(float(self.slider.value))

    def state(self, fraction: float) -> np.ndarray | None:
        """The state ``fraction`` of the way along the path, or with "Real time" of the
        trajectory's duration (None without a path).
        """
        if self.path is None:
            return None
        if self.real_time.value:
            traj = self.trajectory()
            if traj is not None:
                return traj.at(fraction * traj.duration)[0][0]
        return state_along(self.space, self.path, fraction)

    def show(self, fraction: float) -> None:
        """Draw the robot ``fraction`` of the way along the path (hidden without a path)."""
        with self.lock:
            q = self.state(fraction)
            if q is None:
                self.drawing.hide()
            else:
                self.drawing.show(q, COLOURS["along"])

    def play(self, seconds: float | None = None) -> None:
        """Move the slider from the start to the goal over ``seconds``, in a thread of its own
        (default: the trajectory's duration over the speed with "Real time", else
        :data:`PLAY_SECONDS`).
        """
        self.pause()
        if self.path is None:
            return
        if seconds is None:
            traj = self.trajectory() if self.real_time.value else None
            speed = float(str(self.speed.value).rstrip("x"))
            seconds = PLAY_SECONDS if traj is None else max(traj.duration, 1e-3) / speed
        self._stop.clear()
        self._thread = threading.Thread(target=self._play, args=(seconds,), daemon=True, name="oirrt3d-play")
        self._thread.start()

    def _play(self, seconds: float) -> None:
        t0 = time.perf_counter()
        while not self._stop.is_set():
            fraction = min((time.perf_counter() - t0) / seconds, 1.0)
            self.slider.value = fraction  # its callback draws
            if fraction >= 1.0:
                return
            self._stop.wait(1.0 / 30.0)

    def pause(self) -> None:
        """Stop playing, leaving the slider where it is (from any thread but the player's)."""
        self._stop.set()
        thread = self._thread
        if thread is not None and thread is not threading.current_thread():
            thread.join(5.0)
        self._thread = None

    @property
    def playing(self) -> bool:
        """Is play running?"""
        return self._thread is not None and self._thread.is_alive()

    def remove(self) -> None:
        """Stop playing and take the folder out of the page."""
        self.pause()
        self.folder.remove()
