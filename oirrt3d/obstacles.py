"""Obstacles: solid primitives, triangle meshes and a point cloud's occupied cells placed in the
world, each in a named object that may be moved as one (:func:`placed`).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from functools import cached_property

import numpy as np
import trimesh
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components

KINDS = ("mesh", "box", "sphere", "cylinder", "cells")

CELLS_SPAN = 1 << 15
"""A cloud's cells lie within this many cells of its frame's origin along each axis (an octree
of 2^16 cells a side, as octomap's)."""


def merge_cells(cells: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Boxes whose union is the cells ``(c, 3) int``: ``(lower (b, 3) int, upper (b, 3) int)``,
    in cells, ``upper`` exclusive. Runs along x, then equal runs in consecutive rows of y, then
    equal rectangles in consecutive layers of z.
    """
    if not len(cells):
        return np.zeros((0, 3), np.int64), np.zeros((0, 3), np.int64)
    boxes = np.column_stack([cells, cells + 1])  # x0, y0, z0, x1, y1, z1
    for axis in (0, 1, 2):
        boxes = _merge_along(boxes, axis)
    return boxes[:, :3], boxes[:, 3:]


def _merge_along(boxes: np.ndarray, axis: int) -> np.ndarray:
    """Join boxes that meet face to face along ``axis`` and agree on every other side."""
    others = [k for k in range(6) if k % 3 != axis]
    lo, hi = axis, axis + 3
    order = np.lexsort([boxes[:, lo]] + [boxes[:, k] for k in others])
    b = boxes[order]
    same = np.all(b[1:, others] == b[:-1, others], axis=1) & (b[1:, lo] == b[:-1, hi])
    starts = np.flatnonzero(np.concatenate([[True], ~same]))
    ends = np.concatenate([starts[1:], [len(b)]]) - 1
    out = b[starts].copy()
    out[:, hi] = b[ends, hi]
    return out


@dataclass(frozen=True, eq=False)
class Cells:
    """The occupied cells of a cloud: the shape of an obstacle of kind ``"cells"``.

    Attributes
    ----------
    keys : (c, 3) int
        Cell ``k`` spans ``k * resolution`` to ``(k + 1) * resolution`` in the cloud's frame
        (read-only, sorted by z, y, x, each once).
    resolution : float
    """

    keys: np.ndarray
    resolution: float

    def __post_init__(self) -> None:
        keys = np.asarray(self.keys, dtype=np.int64).reshape(-1, 3)
        if not len(keys):
            raise ValueError("points: a cloud needs at least one occupied cell")
        order = np.lexsort((keys[:, 0], keys[:, 1], keys[:, 2]))
        keys = keys[order]
        keys = keys[np.concatenate([[True], np.any(keys[1:] != keys[:-1], axis=1)])]  # each once
        if keys.min() < -CELLS_SPAN or keys.max() >= CELLS_SPAN:
            raise ValueError(
                f"points: a cloud reaches at most {CELLS_SPAN} cells ({CELLS_SPAN * float(self.resolution):g} m) "
                "from its frame's origin along each axis; use a coarser resolution or a frame nearer the points"
            )
        keys.setflags(write=False)
        object.__setattr__(self, "keys", keys)
        object.__setattr__(self, "resolution", float(self.resolution))

    def __len__(self) -> int:
        return len(self.keys)

    @cached_property
    def boxes(self) -> tuple[np.ndarray, np.ndarray]:
        """:func:`merge_cells` in metres: ``(lower (b, 3), upper (b, 3))``, cloud frame."""
        lower, upper = merge_cells(self.keys)
        return lower * self.resolution, upper * self.resolution

    @property
    def bounds(self) -> np.ndarray:
        """The cells' box in the cloud's frame, ``(2, 3) float``."""
        return np.array([self.keys.min(axis=0), self.keys.max(axis=0) + 1]) * self.resolution

    def mesh(self) -> trimesh.Trimesh:
        """The merged boxes' surfaces as one mesh, cloud frame (for drawing)."""
        lower, upper = self.boxes
        corners = np.array([[x, y, z] for x in (0, 1) for y in (0, 1) for z in (0, 1)], dtype=float)
        vertices = lower[:, None, :] + corners[None] * (upper - lower)[:, None, :]
        box = trimesh.creation.box(bounds=[[0, 0, 0], [1, 1, 1]])
        # the unit box's faces, renumbered onto the corner order above
        order = np.lexsort((box.vertices[:, 2], box.vertices[:, 1], box.vertices[:, 0]))
        rank = np.empty(8, dtype=np.int64)
        rank[order] = np.arange(8)
        faces = rank[box.faces][None] + 8 * np.arange(len(lower))[:, None, None]
        return trimesh.Trimesh(vertices.reshape(-1, 3), faces.reshape(-1, 3), process=False)

    @cached_property
    def pieces(self) -> tuple[np.ndarray, np.ndarray]:
        """One point in each connected piece of the cells (cubes that share a corner are
        connected) and each piece's extent: ``(points (m, 3), sides (m, 3))``, cloud frame (found
        when first asked for).
        """
        keys = self.keys
        lo = keys.min(axis=0)
        span = keys.max(axis=0) - lo + 3  # room for a neighbour on every side
        local = keys - lo + 1

        def code(k: np.ndarray) -> np.ndarray:
            return (k[:, 2] * span[1] + k[:, 1]) * span[0] + k[:, 0]

        codes = code(local)  # increasing: the keys are sorted by z, y, x
        rows, cols = [], []
        steps = [(dx, dy, dz) for dx in (-1, 0, 1) for dy in (-1, 0, 1) for dz in (-1, 0, 1)]
        for step in steps[: len(steps) // 2]:  # half the 26 neighbours: each pair once
            near = code(local + step)
            at = np.minimum(np.searchsorted(codes, near), len(codes) - 1)
            hit = codes[at] == near
            rows.append(np.flatnonzero(hit))
            cols.append(at[hit])
        edges = np.concatenate(rows), np.concatenate(cols)
        graph = coo_matrix((np.ones(len(edges[0]), dtype=np.int8), edges), shape=(len(keys), len(keys)))
        count, labels = connected_components(graph, directed=False)
        first = np.unique(labels, return_index=True)[1]
        low = np.full((count, 3), np.iinfo(np.int64).max)
        high = np.full((count, 3), np.iinfo(np.int64).min)
        np.minimum.at(low, labels, keys)
        np.maximum.at(high, labels, keys)
        return (keys[first] + 0.5) * self.resolution, (high - low + 1).astype(float) * self.resolution


@dataclass(frozen=True, eq=False)
class Obstacle:
    """One obstacle.

    Attributes
    ----------
    kind : {"mesh", "box", "sphere", "cylinder", "cells"}
    mesh : trimesh.Trimesh
        The obstacle's surface in world coordinates (for meshes, the collision geometry itself;
        for primitives and cells, a tessellation or the merged boxes, for drawing only).
    rotation : (3, 3) float
        Orientation of a primitive or of a cloud's frame (identity for meshes, whose vertices are
        already in the world).
    position : (3,) float
        Centre of a primitive, origin of a cloud's frame (zero for meshes).
    size : tuple of float
        Box full extents (3), sphere radius (1) or cylinder (radius, height); empty for meshes.
    solid : bool
        False only for a mesh declared a surface (``solid = false``).
    label : str
        Where it came from, for messages: ``"obstacles[2] (meshes/pillar.stl)"``.
    name : str
        The object it belongs to in the scene's world (:class:`oirrt3d.world.World`); obstacles
        of one name (a MoveIt object's shapes) move together. Empty: the label stands for it.
    frame : (4, 4) float or None
        Where its object's frame is (the file's ``position`` and ``rpy``; a MoveIt object's
        pose). None: a primitive's own pose, or the identity for a mesh.
    local : trimesh.Trimesh or None
        A mesh's surface in its object's frame (``mesh`` is ``frame`` applied to it); None: the
        frame is the identity and ``mesh`` is the surface.
    cells : Cells or None
        The occupied cells of a ``"cells"`` obstacle, in the frame ``rotation``, ``position``.
    """

    kind: str
    mesh: trimesh.Trimesh
    rotation: np.ndarray
    position: np.ndarray
    size: tuple[float, ...] = ()
    solid: bool = True
    label: str = "obstacle"
    name: str = ""
    frame: np.ndarray | None = None
    local: trimesh.Trimesh | None = None
    cells: Cells | None = None

    @property
    def key(self) -> str:
        """The name of its object in the world (``name``, or ``label`` without one)."""
        return self.name or self.label

    @property
    def pose(self) -> np.ndarray:
        """Its object's frame, ``(4, 4) float`` (see ``frame``)."""
        if self.frame is not None:
            return self.frame.copy()
        return _transform(self.rotation, self.position) if self.kind != "mesh" else np.eye(4)

    @property
    def triangles(self) -> int:
        """Mesh triangles of the collision geometry (0 for primitives)."""
        return int(len(self.mesh.faces)) if self.kind == "mesh" else 0

    @property
    def bounds(self) -> np.ndarray:
        """World axis-aligned bounds, ``(2, 3) float``."""
        return self.mesh.bounds

    def reference_points(self) -> np.ndarray:
        """Points of every connected part of the obstacle, ``(k, 3) float``, world frame.

        A robot that touches no obstacle surface but contains one of these points contains that
        whole part of the obstacle.
        """
        if self.kind == "cells":
            assert self.cells is not None
            return self.cells.pieces[0] @ self.rotation.T + self.position
        if self.kind != "mesh":
            return self.position[None, :].copy()
        from oirrt3d.meshes import component_points

        return component_points(self.mesh)


@dataclass(frozen=True, eq=False)
class Attached:
    """An object the robot holds (MoveIt's attached collision object).

    Attributes
    ----------
    name : str
    link : str
        The robot link it moves with.
    shapes : tuple of Obstacle
        Its shapes placed in ``link``'s frame (not the world's).
    touch_links : tuple of str
        Links it may touch besides ``link`` (a gripper's fingers).
    """

    name: str
    link: str
    shapes: tuple[Obstacle, ...]
    touch_links: tuple[str, ...] = ()


def _transform(rotation: np.ndarray, position: np.ndarray) -> np.ndarray:
    T = np.eye(4)
    T[:3, :3], T[:3, 3] = rotation, position
    return T


def make_primitive(kind: str, size, rotation: np.ndarray, position: np.ndarray, label: str, name: str = "") -> Obstacle:
    """A box (full extents), sphere (radius) or cylinder (radius, height along local z)."""
    size = tuple(float(s) for s in np.atleast_1d(size))
    if kind == "box":
        mesh = trimesh.creation.box(extents=size)
    elif kind == "sphere":
        mesh = trimesh.creation.icosphere(subdivisions=3, radius=size[0])
    elif kind == "cylinder":
        mesh = trimesh.creation.cylinder(radius=size[0], height=size[1], sections=32)
    else:
        raise ValueError(f"unknown primitive kind {kind!r}")
    mesh.apply_transform(_transform(rotation, position))
    return Obstacle(kind, mesh, rotation.copy(), position.copy(), size, True, label, name)


def make_mesh(
    mesh: trimesh.Trimesh,
    rotation: np.ndarray,
    position: np.ndarray,
    scale,
    solid: bool,
    label: str,
    name: str = "",
    frame: np.ndarray | None = None,
) -> Obstacle:
    """A mesh obstacle: vertices scaled, then rotated, then moved, into world coordinates.

    Its object's frame is ``frame`` (default: the rotation and position), and the mesh in that
    frame is kept (:attr:`Obstacle.local`) so that the object can move.
    """
    T = _transform(rotation, position)
    world = mesh.copy()
    world.apply_scale(scale)
    scaled = world.copy()
    world.apply_transform(T)
    F = T if frame is None else np.asarray(frame, dtype=float)
    if frame is not None:
        scaled.apply_transform(np.linalg.inv(F) @ T)
    return Obstacle("mesh", world, np.eye(3), np.zeros(3), (), solid, label, name, F, scaled)


def make_cells(cells: Cells, pose: np.ndarray, label: str, name: str = "") -> Obstacle:
    """A point cloud's occupied cells, the cloud's frame at ``pose (4, 4)``."""
    pose = np.asarray(pose, dtype=float)
    local = cells.mesh()
    mesh = local.copy()
    mesh.apply_transform(pose)
    return Obstacle("cells", mesh, pose[:3, :3].copy(), pose[:3, 3].copy(), (), True, label, name, pose.copy(), local,
                    cells)  # fmt: skip


def cells_as_boxes(ob: Obstacle) -> list[Obstacle]:
    """A ``"cells"`` obstacle's merged boxes (:attr:`Cells.boxes`)
    as box obstacles of its object, for formats without cells (MoveIt's); any other obstacle as
    itself.
    """
    if ob.cells is None:
        return [ob]
    out = []
    for lo, hi in zip(*ob.cells.boxes, strict=True):
        box = make_primitive("box", hi - lo, ob.rotation, ob.rotation @ (0.5 * (lo + hi)) + ob.position, ob.label,
                             ob.name)  # fmt: skip
        out.append(dataclasses.replace(box, frame=ob.pose))
    return out


def placed(ob: Obstacle, pose: np.ndarray) -> Obstacle:
    """``ob`` with its object's frame at ``pose (4, 4)``: its shape where the frame takes it."""
    pose = np.asarray(pose, dtype=float)
    if ob.kind == "cells":
        W = pose @ np.linalg.inv(ob.pose) @ _transform(ob.rotation, ob.position)
        local = ob.local if ob.local is not None else ob.mesh
        mesh = local.copy()
        mesh.apply_transform(W)
        return dataclasses.replace(ob, mesh=mesh, rotation=W[:3, :3].copy(), position=W[:3, 3].copy(),
                                   frame=pose.copy())  # fmt: skip
    if ob.kind == "mesh":
        local = ob.local if ob.local is not None else ob.mesh
        mesh = local.copy()
        mesh.apply_transform(pose)
        return dataclasses.replace(ob, mesh=mesh, frame=pose.copy(), local=local)
    W = pose @ np.linalg.inv(ob.pose) @ _transform(ob.rotation, ob.position)
    moved = make_primitive(ob.kind, ob.size, W[:3, :3], W[:3, 3], ob.label, ob.name)
    return dataclasses.replace(moved, frame=pose.copy())
