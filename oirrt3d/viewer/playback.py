"""Moving along the shown path: a slider from the start (0) to the goal (1), a play button, and
the robot drawn at that point of the path, for every kind of robot (points, rigid bodies with
their orientation, arms with their links).

Threads: the slider's callback runs on viser's threads and play runs in a thread of its own; both
draw under the session's lock, which the constructor takes.
"""

from __future__ import annotations

import threading
import time
from contextlib import AbstractContextManager

import numpy as np

from oirrt3d.viewer.drawing import COLOURS, RobotDrawing
from oirrt3d.viewer.session import state_along

PLAY_SECONDS = 4.0
"""How long play takes from the start of the path to its goal."""


class PathPlayer:
    """The "Path" folder of a tab: where along the path, and play.

    Parameters
    ----------
    client
        The tab's viser client.
    robot, space
        The open scene's robot and state space.
    marker_radius : float
        A point robot's sphere radius.
    lock : threading.RLock
        The session's lock, held while drawing.

    Attributes
    ----------
    path : (m, n) float or None
        The path played (the best one shown).
    """

    def __init__(self, client, robot, space, marker_radius: float, lock: AbstractContextManager) -> None:
        self.client, self.space, self.lock = client, space, lock
        self.path: np.ndarray | None = None
        self.drawing = RobotDrawing(client.scene, robot, "/robots/along", marker_radius, opacity=0.8)
        self.folder = client.gui.add_folder("Path")
        with self.folder:
            self.slider = client.gui.add_slider("Along the path", min=0.0, max=1.0, step=0.001, initial_value=0.0)
            self.play_button = client.gui.add_button("Play", disabled=True)
        self.slider.on_update(lambda _: self.show(float(self.slider.value)))
        self.play_button.on_click(lambda _: self.play())
        self._thread: threading.Thread | None = None
        self._stop = threading.Event()

    def set_path(self, path: np.ndarray | None) -> None:
        """Play ``path`` from now on (``None``: nothing to play); the robot is drawn where the
        slider stands on it.
        """
        self.path = None if path is None or len(path) == 0 else np.asarray(path, dtype=float)
        self.play_button.disabled = self.path is None
        self.show(float(self.slider.value))

    def state(self, fraction: float) -> np.ndarray | None:
        """The state ``fraction`` of the way along the path (None without a path)."""
        if self.path is None:
            return None
        return state_along(self.space, self.path, fraction)

    def show(self, fraction: float) -> None:
        """Draw the robot ``fraction`` of the way along the path (hidden without a path)."""
        with self.lock:
            q = self.state(fraction)
            if q is None:
                self.drawing.hide()
            else:
                self.drawing.show(q, COLOURS["along"])

    def play(self, seconds: float = PLAY_SECONDS) -> None:
        """Move the slider from the start to the goal over ``seconds``, in a thread of its own."""
        self.pause()
        if self.path is None:
            return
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
