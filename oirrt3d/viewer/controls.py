"""A viewer tab's GUI: its widgets in the page's order, and what they say as a run's settings.

The :class:`~oirrt3d.viewer.app.Session` owns its :class:`Controls`, wires their callbacks and
reads them; viser's threads set their values (a user's edits), so a value is read once, when
it is needed (:meth:`Controls.settings`).

Threads: viser calls the widgets' callbacks from its threads; reading or setting a widget's
value is safe from any thread (viser queues the update).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import viser
import viser.uplot

from oirrt3d.planners.options import parse_options
from oirrt3d.viewer.run_view import ShowBoxes
from oirrt3d.viewer.session import read_number

MAX_SECONDS = 3600.0
"""The longest time limit the page takes."""


@dataclass(frozen=True)
class RunSettings:
    """A run as the page asks for it.

    Attributes
    ----------
    label : str
        The planner picked (a key of :data:`~oirrt3d.viewer.app.NAMES`).
    time_limit : float
        Seconds (0: none, with an iteration cap).
    max_iterations : int or None
    seed : int
    planner_options, optimiser_options : dict
        Parsed from the page's boxes (``KEY=VALUE``, comma-separated).
    """

    label: str
    time_limit: float
    max_iterations: int | None
    seed: int
    planner_options: dict
    optimiser_options: dict


class Controls:
    """The widgets of one tab (see the module docstring).

    Parameters
    ----------
    gui
        The tab's viser GUI (``client.gui``).
    scenes : list of str
        The scene picker's entries; ``initial`` is picked.
    scene_root : path
        Shown in the file box's hint.
    planners : list of str
        The planner picker's entries; ``default`` is picked.
    """

    def __init__(self, gui, scenes: list[str], initial: str, scene_root, planners: list[str], default: str) -> None:
        with gui.add_folder("Scene"):
            self.scene_pick = gui.add_dropdown("Scene", scenes, initial_value=initial)
            self.scene_file = gui.add_text(
                "Or a file", "", hint=f"a scene file under {scene_root} (relative to it), or a name"
            )
            self.open_button = gui.add_button("Open scene")
        with gui.add_folder("Planner"):
            self.planner_pick = gui.add_dropdown("Planner", planners, initial_value=default)
            self.planner_options = gui.add_text(
                "Planner options", "", hint="KEY=VALUE, comma-separated, e.g. informed_cost=planner (docs/planners.md)"
            )
            self.optimiser_options = gui.add_text(
                "Optimiser options", "", hint="KEY=VALUE, comma-separated, e.g. alpha_init=0.1 (docs/optimisers.md)"
            )
            self.time_limit = gui.add_text("Time limit (s)", "10", hint=f"seconds, above 0 and at most {MAX_SECONDS:g}")
            self.iterations = gui.add_text(
                "Iterations", "", hint="empty: until the time limit; N: at most N (with the seed, the CLI's run)"
            )
            self.seed = gui.add_text("Seed", "0", hint="a whole number: the same seed, the same run")
            self.plan_button = gui.add_button("Plan", color="blue")
            self.stop_button = gui.add_button("Stop", disabled=True)
            self.replan = gui.add_checkbox("Replan when start or goal moves", True)
        with gui.add_folder("Show"):
            self.show = ShowBoxes(
                tree=gui.add_checkbox("Tree", True),
                samples=gui.add_checkbox("Informed samples", False),
                ellipsoid=gui.add_checkbox("Informed ellipsoid", False),
                raw=gui.add_checkbox("Planner's path", True),
                best=gui.add_checkbox("Optimised path", True),
            )
        self.status = gui.add_markdown("**Status:** idle")
        self.counters = gui.add_markdown("")
        self.plot = gui.add_uplot(
            data=(np.zeros(1), np.full(1, np.nan), np.full(1, np.nan)),
            series=(
                viser.uplot.Series(label="seconds"),
                viser.uplot.Series(label="optimised cost", stroke="#dc2878", width=2),
                viser.uplot.Series(label="planner cost", stroke="#f09628", width=1),
            ),
            scales={"x": viser.uplot.Scale(time=False, auto=True), "y": viser.uplot.Scale(auto=True)},
            title="Convergence",
            aspect=1.6,
        )
        with gui.add_folder("Export"):
            self.html_button = gui.add_button("Snapshot (HTML)")
            self.json_button = gui.add_button("Path (JSON)")

    def set_status(self, text: str) -> None:
        """Show ``text`` (Markdown) as the page's status line."""
        self.status.content = f"**Status:** {text}"

    def running(self, yes: bool) -> None:
        """Plan and Stop as a run goes (``yes``) or not."""
        self.plan_button.disabled, self.stop_button.disabled = yes, not yes

    def settings(self) -> RunSettings:
        """The run the page asks for; ``ValueError`` naming the field that is wrong."""
        time_limit = read_number(self.time_limit.value, "time limit (s)", 0.0, MAX_SECONDS)
        text = self.iterations.value.strip()
        iterations = int(read_number(text, "iterations", 1, 1e12, integer=True)) if text else None
        seed = int(read_number(self.seed.value, "seed", 0, 2**63 - 1, integer=True))
        return RunSettings(
            self.planner_pick.value,
            time_limit,
            iterations,
            seed,
            parse_options(self.planner_options.value, "planner options"),
            parse_options(self.optimiser_options.value, "optimiser options"),
        )
