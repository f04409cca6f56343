"""The start and the goal in a viewer tab: the robot drawn at each, and the handles that move
them.

The robot kind says how an end moves (:meth:`~oirrt3d.kinds.base.RobotKind.handle`): a rigid
robot gets a transform gizmo per end (``/start``, ``/goal``) with rotation rings where its dofs
turn it (about z for yaw, about every axis for ``xyz-rpy`` and ``se3``); a URDF robot gets a
slider per state coordinate (the base's ``x, y, yaw``, then the joints) in a folder per end, and
``/start`` and ``/goal`` mark its tool link. Either way the robot is drawn at each end, red where
the state is invalid.

A URDF robot's goal may also be a pose: the "Goal as a pose" checkbox shows a transform gizmo
(``/goal_pose``) at the goal's tool link. While it is dragged the goal arm follows it (one
inverse kinematics descent from the goal shown); when it is let go the session solves the pose's
goal set (:meth:`~oirrt3d.scene.Scene.with_pose_goal`'s states) and plans to all of it.

Threads: viser calls the handles' callbacks from its own threads; the session draws under its
lock.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np

from oirrt3d.goals import PoseGoal
from oirrt3d.rotations import quaternion_matrix, to_xyzw
from oirrt3d.scene import Scene
from oirrt3d.viewer.drawing import COLOURS, RobotDrawing, wxyz

ENDS = ("start", "goal")


class EndControls:
    """The start and goal of the open scene, drawn and movable.

    Parameters
    ----------
    client
        The tab's viser client (its ``scene`` and ``gui``).
    scene : Scene
    handle_scale : float
        The gizmos' size and a point robot's marker radius scale (world units).
    on_change : callable(key, phase)
        Called after ``key``'s state changed, with ``phase`` ``"drag"`` while a gizmo moves,
        ``"end"`` when it is let go and ``"slider"`` for a slider's new value; for the goal pose,
        ``"pose"`` when its gizmo is let go and ``"mode"`` when the checkbox changes.

    Attributes
    ----------
    q : dict
        ``"start"`` and ``"goal"`` -> the state ``(n,)`` shown.
    gizmos : dict
        The transform gizmos (a gizmo handle), or the frames that mark the handle's pose (sliders).
    sliders : dict
        ``"start"`` and ``"goal"`` -> one slider per state coordinate (a sliders handle).
    pose_mode, pose_gizmo
        The "Goal as a pose" checkbox and the goal pose's gizmo (a sliders handle), else None.
    goal_set : (g, n) float or None
        The goal pose's states, set by the session once it has solved them (None: the goal is
        the state shown).
    """

    def __init__(self, client, scene: Scene, handle_scale: float, on_change: Callable[[str, str], None]) -> None:
        self.client, self.scene, self.on_change = client, scene, on_change
        self.q = {"start": scene.start.copy(), "goal": scene.goal.copy()}
        self.valid = {"start": True, "goal": True}
        self.gizmos: dict = {}
        self.sliders: dict[str, list] = {}
        self.folders: list = []
        self.pose_mode: Any = None
        self.pose_gizmo: Any = None
        self.goal_set: np.ndarray | None = None
        self._showing = False
        kind = scene.kind
        self.handle = kind.handle()
        self.drawings = {key: RobotDrawing(client.scene, kind, f"/robots/{key}", 0.08 * handle_scale) for key in ENDS}
        if self.handle.kind == "gizmo":
            self._add_gizmos(handle_scale)
        else:
            self._add_sliders(scene)
            for key in ENDS:
                self.gizmos[key] = client.scene.add_frame(
                    f"/{key}", show_axes=True, axes_length=0.6 * handle_scale, axes_radius=0.02 * handle_scale
                )
            self._add_pose_handle(handle_scale)

    # ----------------------------------------------------------------- handles
    def _add_gizmos(self, scale: float) -> None:
        for key in ENDS:
            R, t = self.scene.kind.handle_pose(self.q[key])
            gizmo = self.client.scene.add_transform_controls(
                f"/{key}",
                scale=scale,
                disable_rotations=not self.handle.rotations,
                # on the plane: the x and y arrows and the ring about z only
                active_axes=(True, True, not self.handle.planar),
                depth_test=False,
                position=tuple(t),
                wxyz=wxyz(R),
            )
            gizmo.on_update(lambda event, key=key: self.dragged(key, getattr(event, "phase", "end")))
            self.gizmos[key] = gizmo

    def _add_sliders(self, scene: Scene) -> None:
        names = scene.coordinate_names
        lower, upper = scene.space.lower, scene.space.upper
        for key in ENDS:
            folder = self.client.gui.add_folder(f"{key.capitalize()} state", expand_by_default=False)
            self.folders.append(folder)
            row = []
            with folder:
                for i, name in enumerate(names):
                    span = float(upper[i] - lower[i])
                    slider = self.client.gui.add_slider(
                        name,
                        min=float(lower[i]),
                        max=float(upper[i]),
                        step=span / 1000.0,
                        initial_value=float(self.q[key][i]),
                    )
                    slider.on_update(lambda _, key=key, i=i: self._slid(key, i))
                    row.append(slider)
            self.sliders[key] = row

    def _add_pose_handle(self, scale: float) -> None:
        R, t = self.scene.kind.handle_pose(self.q["goal"])
        with self.folders[-1]:  # the goal's folder
            self.pose_mode = self.client.gui.add_checkbox("Goal as a pose", False)
        self.pose_gizmo = self.client.scene.add_transform_controls(
            "/goal_pose", scale=scale, depth_test=False, position=tuple(t), wxyz=wxyz(R), visible=False
        )
        self.pose_mode.on_update(lambda _: self._mode_changed())
        self.pose_gizmo.on_update(lambda event: self.pose_dragged(getattr(event, "phase", "end")))

    def _mode_changed(self) -> None:
        on = bool(self.pose_mode.value)
        if on:  # the gizmo starts where the goal's tool link is
            R, t = self.scene.kind.handle_pose(self.q["goal"])
            self.pose_gizmo.position, self.pose_gizmo.wxyz = tuple(t), wxyz(R)
        self.pose_gizmo.visible = on
        self.goal_set = None
        self.on_change("goal", "mode")

    def goal_pose(self) -> PoseGoal:
        """The pose the goal gizmo stands at, for the tool link."""
        return PoseGoal(None, np.asarray(self.pose_gizmo.position), to_xyzw(self.pose_gizmo.wxyz))

    def pose_dragged(self, phase: str) -> None:
        """The goal pose's gizmo moved: the goal arm follows while it is dragged (one descent from
        the goal shown, not checked); ``"end"`` asks the session for the pose's goal set.
        """
        if phase != "end":
            q = self.scene.kind.solve_near(self.goal_pose(), self.q["goal"])
            if q is not None:
                self.q["goal"] = q
            self.on_change("goal", "drag")
            return
        self.on_change("goal", "pose")

    def dragged(self, key: str, phase: str) -> None:
        """A gizmo moved: the robot follows while it is dragged; ``"end"`` settles the state."""
        gizmo = self.gizmos[key]
        kind = self.scene.kind
        turn = quaternion_matrix(to_xyzw(gizmo.wxyz))
        q = self.scene.space.clip(kind.with_pose(self.q[key], gizmo.position, turn))
        self.q[key] = q
        if phase == "end":
            R, t = kind.handle_pose(q)  # snap the gizmo to the state it stands for
            gizmo.position, gizmo.wxyz = tuple(t), wxyz(R)
        self.on_change(key, "end" if phase == "end" else "drag")

    def _slid(self, key: str, i: int) -> None:
        if self._showing:
            return  # the sliders being set to a pose's goal state: not a move
        q = self.q[key].copy()
        q[i] = float(self.sliders[key][i].value)
        self.q[key] = self.scene.space.clip(q)
        if key == "goal" and self.pose_mode is not None and self.pose_mode.value:
            self.pose_mode.value = False  # a joint moved by hand: the goal is a state again
        self.on_change(key, "slider")

    # ----------------------------------------------------------------- state
    def draw(self, key: str, valid: bool) -> None:
        """Draw the robot at ``key``'s state, in its colour or red when ``valid`` is false."""
        self.valid[key] = valid
        q = self.q[key]
        self.drawings[key].show(q, COLOURS[key] if valid else COLOURS["invalid"])
        if self.handle.kind == "sliders":
            R, t = self.scene.kind.handle_pose(q)
            self.gizmos[key].position, self.gizmos[key].wxyz = tuple(t), wxyz(R)

    def show_goal_set(self, states: np.ndarray | None) -> None:
        """Take ``states`` as the goal pose's goal set (None: none found): the goal shown becomes
        its first state, and the goal sliders say so.
        """
        self.goal_set = states
        if states is None:
            return
        self.q["goal"] = states[0].copy()
        self._showing = True
        try:
            for slider, value in zip(self.sliders["goal"], states[0], strict=True):
                slider.value = float(value)
        finally:
            self._showing = False

    def remove(self) -> None:
        """Take the sliders' folders out of the page (the scene nodes go with ``scene.reset``)."""
        for folder in self.folders:
            folder.remove()
        self.folders = []
