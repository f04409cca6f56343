"""The "World" folder of a viewer tab: pick an object of the open scene's world, move it with a
gizmo (``/world_gizmo``), remove it, or add a box.

Each edit goes to the session as a function of the scene's :class:`~oirrt3d.world.World`
(:meth:`~oirrt3d.viewer.app.Session.edit_world`), which makes the change under its check lock,
redraws the obstacles and checks the ends again.

Threads: viser calls the widgets' callbacks from its own threads; :meth:`WorldControls.refresh`
is called by the session under its drawing lock.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from oirrt3d.rotations import quaternion_matrix, to_xyzw
from oirrt3d.scene import Scene
from oirrt3d.viewer.drawing import wxyz
from oirrt3d.world import World

NONE = "(none)"
Edit = Callable[[World], str]
"""A change of the world; it returns what it did, in words, for the status line."""


class WorldControls:
    """The open scene's objects, movable and removable from the page.

    Parameters
    ----------
    client
        The tab's viser client.
    scene : Scene
    handle_scale : float
        The gizmo's size, and the side of a box added (world units).
    edit : callable(Edit)
        Makes a change (the session's :meth:`~oirrt3d.viewer.app.Session.edit_world`).

    Attributes
    ----------
    pick, move_mode, remove_button, add_button
        The folder's widgets: the object picked, "Move it" (shows the gizmo at its frame),
        "Remove it" and "Add a box" (at the gizmo, or the middle of the view).
    gizmo
        The transform gizmo that moves the picked object when let go.
    """

    def __init__(self, client, scene: Scene, handle_scale: float, edit: Callable[[Edit], None]) -> None:
        self.client, self.scene, self.edit = client, scene, edit
        self.side = 0.5 * handle_scale
        self.added = 0
        self.folder = client.gui.add_folder("World", expand_by_default=False)
        with self.folder:
            names = scene.world.names()
            self.pick = client.gui.add_dropdown("Object", tuple(names) or (NONE,), initial_value=(names or [NONE])[0])
            self.move_mode = client.gui.add_checkbox("Move it", False)
            self.remove_button = client.gui.add_button("Remove it")
            self.add_button = client.gui.add_button("Add a box")
        self.gizmo = client.scene.add_transform_controls(
            "/world_gizmo", scale=handle_scale, depth_test=False, visible=False
        )
        self.pick.on_update(lambda _: self._picked())
        self.move_mode.on_update(lambda _: self._picked())
        self.remove_button.on_click(lambda _: self._remove())
        self.add_button.on_click(lambda _: self._add())
        self.gizmo.on_update(lambda event: self._dragged(getattr(event, "phase", "end")))

    @property
    def picked(self) -> str | None:
        """The object picked, or None when the world has none."""
        name = self.pick.value
        return None if name == NONE or name not in self.scene.world else name

    def _picked(self) -> None:
        name = self.picked
        show = bool(self.move_mode.value) and name is not None
        if name is not None and show:
            T = self.scene.world.pose(name)
            self.gizmo.position, self.gizmo.wxyz = tuple(T[:3, 3]), wxyz(T[:3, :3])
        self.gizmo.visible = show

    def gizmo_pose(self) -> np.ndarray:
        """Where the gizmo stands, ``(4, 4) float``."""
        T = np.eye(4)
        T[:3, :3] = quaternion_matrix(to_xyzw(self.gizmo.wxyz))
        T[:3, 3] = self.gizmo.position
        return T

    def _dragged(self, phase: str) -> None:
        name = self.picked
        if phase != "end" or name is None or not self.move_mode.value:
            return
        pose = self.gizmo_pose()

        def move(world: World) -> str:
            world.move(name, pose)
            return f"moved **{name}**"

        self.edit(move)

    def _remove(self) -> None:
        name = self.picked
        if name is None:
            return

        def remove(world: World) -> str:
            world.remove(name)
            return f"removed **{name}**"

        self.edit(remove)

    def _add(self) -> None:
        if self.gizmo.visible:
            where = np.asarray(self.gizmo.position, dtype=float)
        else:
            lo, hi = self.scene.kind.frame_box(self.scene.start, self.scene.goal, self.scene.obstacles)
            where = 0.5 * (lo + hi)
        side = self.side

        def add(world: World) -> str:
            self.added += 1
            name = f"box {self.added}"
            while name in world:
                self.added += 1
                name = f"box {self.added}"
            world.add(name, ("box", (side, side, side)), where)
            self.pick.options = tuple(world.names())
            self.pick.value = name
            return f"added **{name}**"

        self.edit(add)

    def refresh(self) -> None:
        """The picker and gizmo after a change of the world."""
        names = self.scene.world.names()
        current = self.pick.value
        self.pick.options = tuple(names) or (NONE,)
        if current not in names:
            self.pick.value = (names or [NONE])[0]
        self._picked()

    def remove(self) -> None:
        """Take the folder out of the page (the gizmo goes with ``scene.reset``)."""
        self.folder.remove()
