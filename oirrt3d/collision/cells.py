"""A point cloud's occupied cells (:class:`~oirrt3d.obstacles.Cells`) in the collision layer:
one FCL octree for the exact queries, a distance field for the sphere broad phase, and the
cells' merged boxes listed by buckets (:class:`BoxGrid`) for the distances near them.

The octree is FCL's own (python-fcl's ``OcTree``, built from octomap's binary tree format
written here), so a state check asks FCL once per shape however many cells there are, and its
cells are solid boxes: a shape inside one touches it.

The field holds, for each cell of a grid about the cloud, a lower bound on the distance from any
point of that cell to every occupied cell: the distance between the two cubes, found exactly as
the Euclidean distance transform (scipy) of the occupied cells grown by one cell each way. It
only ever clears, as the obstacles' boxes do; a point outside the grid is bounded by its
distance to the cells' box instead.

Threads: a field and a grid are read-only once built (the field's cached lists are pure).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cached_property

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
to that box is the bound."""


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
    lower, upper : (3,) float
        The occupied cells' box, cloud frame.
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
        return cls(values, lo * resolution, spacing, keys.min(axis=0) * resolution, (keys.max(axis=0) + 1) * resolution)

    def at(self, x: float, y: float, z: float) -> float:
        """:meth:`bound` of one point (cloud frame), in Python floats: for one point, numpy's
        cost per call is most of the query's.
        """
        (lx, ly, lz), (ux, uy, uz) = self._box
        ex, ey, ez = max(lx - x, x - ux, 0.0), max(ly - y, y - uy, 0.0), max(lz - z, z - uz, 0.0)
        box = math.sqrt(ex * ex + ey * ey + ez * ez)
        (ox, oy, oz), (nx, ny, nz), h = self._grid
        i, j, k = math.floor((x - ox) / h), math.floor((y - oy) / h), math.floor((z - oz) / h)
        if 0 <= i < nx and 0 <= j < ny and 0 <= k < nz:
            return max(box, float(self.values[i, j, k]))
        return box

    @cached_property
    def _box(self) -> tuple[list[float], list[float]]:
        return self.lower.tolist(), self.upper.tolist()

    @cached_property
    def _grid(self) -> tuple[list[float], tuple[int, ...], float]:
        return self.origin.tolist(), self.values.shape, self.spacing

    def bound(self, points: np.ndarray) -> np.ndarray:
        """A lower bound on each point's distance to the occupied cells, ``points (m, 3)`` in the
        cloud's frame: ``(m,) float`` (0 in and about them).
        """
        points = np.asarray(points, dtype=float).reshape(-1, 3)
        outside = np.maximum(np.maximum(self.lower - points, points - self.upper), 0.0)
        box = np.sqrt((outside * outside).sum(axis=1))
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
