"""The start and the goal in a viewer tab: the robot drawn at each, and the handles that move
them.

The robot kind says how an end moves (:meth:`~oirrt3d.kinds.base.RobotKind.handle`): a rigid
robot gets a transform gizmo per end (``/start``, ``/goal``) with rotation rings where its dofs
turn it (about z for yaw, about every axis for ``xyz-rpy`` and ``se3``); a URDF robot gets a
slider per state coordinate (the base's ``x, y, yaw``, then the joints) in a folder per end, and
``/start`` and ``/goal`` mark its tool link. Either way the robot is drawn at each end, red where
the state is invalid.

Threads: viser calls the handles' callbacks from its own threads; the session draws under its
lock.
"""

from __future__ import annotations

from collections.abc import Callable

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
        ``"end"`` when it is let go and ``"slider"`` for a slider's new value.

    Attributes
    ----------
    q : dict
        ``"start"`` and ``"goal"`` -> the state ``(n,)`` shown.
    gizmos : dict
        The transform gizmos (a gizmo handle), or the frames that mark the handle's pose (sliders).
    sliders : dict
        ``"start"`` and ``"goal"`` -> one slider per state coordinate (a sliders handle).
    """

    def __init__(self, client, scene: Scene, handle_scale: float, on_change: Callable[[str, str], None]) -> None:
        self.client, self.scene, self.on_change = client, scene, on_change
        self.q = {"start": scene.start.copy(), "goal": scene.goal.copy()}
        self.valid = {"start": True, "goal": True}
        self.gizmos: dict = {}
        self.sliders: dict[str, list] = {}
        self.folders: list = []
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
        q = self.q[key].copy()
        q[i] = float(self.sliders[key][i].value)
        self.q[key] = self.scene.space.clip(q)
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

    def remove(self) -> None:
        """Take the sliders' folders out of the page (the scene nodes go with ``scene.reset``)."""
        for folder in self.folders:
            folder.remove()
        self.folders = []
