"""A point cloud's occupied cells (:class:`~oirrt3d.obstacles.Cells`) in the collision layer:
one FCL octree for the exact queries, a distance field for the sphere broad phase, and the
cells' merged boxes listed by buckets (:class:`BoxGrid`) for the distances near them.

The octree is FCL's own (python-fcl's ``OcTree``, built from octomap's binary tree format
written here), so a state check asks FCL once per shape however many cells there are, and its
cells are solid boxes: a shape inside one touches it.

The field holds, for each cell of a grid about the cloud, a lower bound on the distance from any
point of that cell to every occupied cell: the distance between the two cubes, found exactly as
the Euclidean distance transform (scipy) of the occupied cells grown by one cell each way. It
only ever clears, as the obstacles' boxes do. With it come a few boxes that hold the cells
(:func:`cell_boxes`: a scanned shelf's boards, a box each): the distance to them bounds a point's
beyond the grid, and within it too where larger, as it is along a board's face; they also tell
the sphere broad phase which links are near the cloud at all, where the cloud's one box would
hold the whole arm.

Threads: a field and a grid are read-only once built.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import fcl
import numpy as np
from scipy import ndimage

from oirrt3d.obstacles import CELLS_SPAN

DEPTH = CELLS_SPAN.bit_length()
"""Octomap's tree depth: keys run over 2^16 cells a side, centred on the cloud's origin."""

FIELD_MAX = 8_000_000
"""Most cells in a distance field; a cloud whose grid would hold more gets a coarser field."""

FIELD_PAD = 0.3
"""How far (metres) the field reaches beyond the occupied cells' box: farther out, the distance
to the cells' boxes (:func:`cell_boxes`) is the bound."""

CELL_BOXES = 12
"""Most boxes :func:`cell_boxes` splits a cloud's cells into."""

FULL = 0.5
""":func:`cell_boxes` cuts no box its cells fill this share of."""

THIN = 5
""":func:`cell_boxes` cuts no box this many cells thin or thinner: a scan's sparse surface can
fill little of the box it spans, but no cell is far from the box's faces."""

FREED = 0.1
"""A cut by least volume frees at least this share of the box (:func:`_cut`)."""


def _cut(keys: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``keys (c, 3)`` (more than one cell along some axis) in two by a plane across one axis:
    the cut whose two sides' boxes hold the least volume, or where none frees :data:`FREED` of
    the box (every cut of a hollow box frees about nothing), the one that leaves the fullest
    boxes, the most ``n^2 / v`` summed over the two sides (``n`` cells in a box of volume
    ``v``): that peels off a wall.
    """
    whole = float(np.prod(keys.max(axis=0) - keys.min(axis=0) + 1.0))
    n = np.arange(1, len(keys), dtype=float)  # cells below each cut
    cuts = []  # (volume, fullness, sorted keys, row) of each axis's best cuts by either
    for axis in range(3):
        s = keys[np.argsort(keys[:, axis], kind="stable")]
        cut = np.flatnonzero(s[1:, axis] != s[:-1, axis])  # after row i: whole cells each side
        if not len(cut):
            continue
        below = np.prod(np.maximum.accumulate(s, axis=0) - np.minimum.accumulate(s, axis=0) + 1.0, axis=1)[cut]
        r = s[::-1]
        ahead = np.prod(np.maximum.accumulate(r, axis=0) - np.minimum.accumulate(r, axis=0) + 1.0, axis=1)[::-1]
        ahead = ahead[cut + 1]
        full = n[cut] ** 2 / below + (len(keys) - n[cut]) ** 2 / ahead
        i, j = int(np.argmin(below + ahead)), int(np.argmax(full))
        cuts.append((float(below[i] + ahead[i]), -math.inf, s, cut[i]))
        cuts.append((math.inf, float(full[j]), s, cut[j]))
    least = min(cuts, key=lambda c: c[0])
    _, _, s, row = least if least[0] <= (1.0 - FREED) * whole else max(cuts, key=lambda c: c[1])
    return s[: row + 1], s[row + 1 :]


def cell_boxes(keys: np.ndarray, most: int = CELL_BOXES) -> tuple[np.ndarray, np.ndarray]:
    """A few boxes that together hold the cells ``keys (c, 3) int``, each the box of its own
    cells: ``(lower (m, 3), upper (m, 3))`` int, upper exclusive, ``m <= most``. The box with the
    most empty volume is cut in two (:func:`_cut`) until there are ``most`` or every box is
    :data:`FULL`: the boards of a scanned shelf come out a box each.
    """
    groups = [np.asarray(keys, dtype=np.int64).reshape(-1, 3)]
    while len(groups) < most:
        sides = [g.max(axis=0) - g.min(axis=0) + 1.0 for g in groups]
        empty = [float(np.prod(d)) - len(g) if len(g) < FULL * np.prod(d) and d.min() > THIN else -1.0
                 for g, d in zip(groups, sides, strict=True)]  # fmt: skip
        j = int(np.argmax(empty))
        if empty[j] < 0.0:
            break
        one, other = _cut(groups.pop(j))
        groups += [one, other]
    return np.array([g.min(axis=0) for g in groups]), np.array([g.max(axis=0) + 1 for g in groups])


def _morton(keys: np.ndarray) -> np.ndarray:
    """Interleaved bits of ``keys (c, 3)`` (non-negative, < 2^16): x in bit 0 of each triple,
    y in bit 1, z in bit 2, as octomap numbers a node's children.
    """
    code = np.zeros(len(keys), dtype=np.int64)
    for bit in range(DEPTH):
        for axis in range(3):
            code |= ((keys[:, axis] >> bit) & 1) << (3 * bit + axis)
    return code


def octomap_data(keys: np.ndarray) -> bytes:
    """Octomap's binary tree data of the occupied cells ``keys (c, 3) int`` (cell ``k`` spans
    ``k * resolution`` to ``(k + 1) * resolution``; within :data:`~oirrt3d.obstacles.CELLS_SPAN`
    of 0, as :class:`~oirrt3d.obstacles.Cells` holds them): each inner node, in depth-first
    order, as two bytes of two bits a child (occupied leaf 2, inner node 3, nothing 0); eight
    occupied children are pruned into one occupied node, as octomap keeps its trees.
    """
    shifted = np.asarray(keys, dtype=np.int64) + CELLS_SPAN
    full = [np.unique(_morton(shifted))]  # occupied nodes of each level that have no children
    for _ in range(DEPTH):
        parents, counts = np.unique(full[-1] >> 3, return_counts=True)
        merged = parents[counts == 8]
        full[-1] = full[-1][~np.isin(full[-1] >> 3, merged)]
        full.append(merged)
    inner = [np.zeros(0, dtype=np.int64)]  # nodes with children, by level
    for level in range(1, DEPTH + 1):
        inner.append(np.unique(np.concatenate([full[level - 1] >> 3, inner[level - 1] >> 3])))
    words, starts, levels = [], [], []
    for level in range(1, DEPTH + 1):
        nodes = inner[level]
        word = np.zeros(len(nodes), dtype=np.uint16)
        for children, bits in ((full[level - 1], 2), (inner[level - 1], 3)):
            at = np.searchsorted(nodes, children >> 3)
            np.bitwise_or.at(word, at, (bits << (2 * (children & 7))).astype(np.uint16))
        words.append(word)
        starts.append(nodes << (3 * level))  # the first leaf a node holds
        levels.append(np.full(len(nodes), level))
    order = np.lexsort((-np.concatenate(levels), np.concatenate(starts)))  # depth-first: parents first
    return np.concatenate(words)[order].astype("<u2").tobytes()


def octree(keys: np.ndarray, resolution: float) -> fcl.OcTree:
    """FCL's octree of the occupied cells ``keys (c, 3) int`` of side ``resolution``, in the
    cloud's frame.
    """
    data = np.frombuffer(octomap_data(keys), dtype=np.int8).tolist()
    return fcl.OcTree(float(resolution), data=data)


@dataclass(frozen=True, eq=False)
class DistanceField:
    """Lower bounds on the distance to a cloud's occupied cells, on a grid in the cloud's frame.

    Attributes
    ----------
    values : (nx, ny, nz) float32
        For grid cell ``(i, j, k)`` (the cube from ``origin + (i, j, k) * spacing`` to one
        ``spacing`` further), the distance from any point in it to any occupied cell.
    origin : (3,) float
    spacing : float
        A multiple of the cloud's resolution (itself, unless the grid would be too large).
    lower, upper : (m, 3) float
        A few boxes that hold the occupied cells (:func:`cell_boxes`), cloud frame: beyond the
        grid the distance to them is the bound, and within it, where larger than the field's.
    """

    values: np.ndarray
    origin: np.ndarray
    spacing: float
    lower: np.ndarray
    upper: np.ndarray

    @classmethod
    def of(cls, keys: np.ndarray, resolution: float) -> DistanceField:
        """The field of the occupied cells ``keys (c, 3) int`` of side ``resolution``."""
        keys = np.asarray(keys, dtype=np.int64)
        pad = max(int(np.ceil(FIELD_PAD / resolution)), 2)
        lo, hi = keys.min(axis=0) - pad, keys.max(axis=0) + pad + 1
        factor = 1
        while np.prod(-(-(hi - lo) // factor)) > FIELD_MAX:
            factor *= 2
        coarse = (keys - lo) // factor
        occupied = np.zeros(tuple(-(-(hi - lo) // factor)), dtype=bool)
        occupied[tuple(coarse.T)] = True
        grown = ndimage.binary_dilation(occupied, structure=np.ones((3, 3, 3), dtype=bool))
        spacing = factor * resolution
        # single precision, rounded down: a smaller field, and still a lower bound
        exact = ndimage.distance_transform_edt(~grown) * spacing
        values = exact.astype(np.float32)
        values = np.where(values > exact, np.nextafter(values, np.float32(0.0)), values)
        values.setflags(write=False)
        lower, upper = cell_boxes(keys)
        return cls(values, lo * resolution, spacing, lower * resolution, upper * resolution)

    def bound(self, points: np.ndarray) -> np.ndarray:
        """A lower bound on each point's distance to the occupied cells, ``points (m, 3)`` in the
        cloud's frame: ``(m,) float`` (0 in and about them).
        """
        points = np.asarray(points, dtype=float).reshape(-1, 3)
        outside = np.maximum(np.maximum(self.lower[None] - points[:, None], points[:, None] - self.upper[None]), 0.0)
        box = np.sqrt((outside * outside).sum(axis=2).min(axis=1))
        index = np.floor((points - self.origin) / self.spacing).astype(np.int64)
        inside = np.all((index >= 0) & (index < self.values.shape), axis=1)
        out = box.copy()
        out[inside] = np.maximum(box[inside], self.values[tuple(index[inside].T)])
        return out


GRID_CELLS = 1_000_000
"""Most buckets in a :class:`BoxGrid`; a wider spread of boxes gets larger buckets."""


@dataclass(frozen=True, eq=False)
class BoxGrid:
    """Boxes listed by the buckets of a uniform grid that their bounds overlap, so that those
    near a point are found without reading the rest.

    Attributes
    ----------
    origin : (3,) float
        The grid's lower corner.
    side : float
        A bucket's side.
    shape : (3,) int
    start : (n + 1,) int64
        Bucket ``u``'s boxes are ``boxes[start[u]:start[u + 1]]``, buckets numbered last axis
        fastest.
    boxes : (m,) int64
    first : (3, b) int64
        Each box's first bucket along each axis: a box listed in several buckets of a query is
        taken in the first of them only.
    """

    origin: np.ndarray
    side: float
    shape: np.ndarray
    start: np.ndarray
    boxes: np.ndarray
    first: np.ndarray

    @classmethod
    def of(cls, bounds: np.ndarray, side: float) -> BoxGrid:
        """The grid of the boxes of bounds ``(6, b)`` (lower then upper corner, rows), in
        buckets of ``side`` (or larger, to keep within :data:`GRID_CELLS`).
        """
        lower, upper = bounds[:3], bounds[3:]
        origin = lower.min(axis=1) if bounds.shape[1] else np.zeros(3)
        span = (upper.max(axis=1) - origin) if bounds.shape[1] else np.zeros(3)
        while np.prod(np.floor(span / side) + 1) > GRID_CELLS:
            side *= 2.0
        shape = (np.floor(span / side) + 1).astype(np.int64)
        first = np.clip(np.floor((lower - origin[:, None]) / side).astype(np.int64), 0, shape[:, None] - 1)
        last = np.clip(np.floor((upper - origin[:, None]) / side).astype(np.int64), 0, shape[:, None] - 1)
        sides = last - first + 1
        counts = sides.prod(axis=0)
        owner = np.repeat(np.arange(bounds.shape[1]), counts)
        # each box's buckets in turn: an entry's offset within its box's block, as (i, j, k)
        offset = np.arange(counts.sum()) - np.repeat(np.cumsum(counts) - counts, counts)
        ny, nz = sides[1, owner], sides[2, owner]
        i, j, k = offset // (ny * nz), offset // nz % ny, offset % nz
        bucket = ((first[0, owner] + i) * shape[1] + first[1, owner] + j) * shape[2] + first[2, owner] + k
        order = np.argsort(bucket, kind="stable")
        start = np.searchsorted(bucket[order], np.arange(int(np.prod(shape)) + 1)).astype(np.int64)
        return cls(origin, float(side), shape, start, owner[order].astype(np.int64), first)
