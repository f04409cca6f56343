"""Point clouds as obstacles: the occupied cells of a grid, one obstacle per cloud.

A cloud of ``(n, 3)`` points at a ``resolution`` becomes the set of grid cells (cubes of that
side, aligned to the cloud's frame) that hold at least one point (:class:`~oirrt3d.obstacles.Cells`). The cloud is
one obstacle of kind ``"cells"``: the collision layer asks FCL's octree of the cells for exact
answers and a distance field of them for its broad phase
(:mod:`oirrt3d.collision.cells`), so a check costs about the same however many cells the cloud
has. The certified checks are certified against the cells. For drawing and for MoveIt, which
has no cells, neighbouring cells are merged into as few boxes as a greedy sweep finds (runs
along x, then rectangles in y, then blocks in z): their union is exactly the cells.

Points are read from PLY (any trimesh reads: a point cloud or a mesh's vertices) or PCD (``DATA
ascii`` or ``binary``, fields ``x``, ``y``, ``z`` of type ``F`` 4 or 8 bytes, any others
skipped; ``binary_compressed`` is refused).

The robot's own points (a depth camera sees the arm) are filtered out as MoveIt's self filter
does: :func:`self_filtered` drops every cell that the robot's body at a state, grown by a
padding, touches.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import trimesh

from oirrt3d.collision.world import spheres_touching
from oirrt3d.files import check_size, note_read
from oirrt3d.obstacles import Cells, Obstacle, make_cells

MAX_CELLS = 2_000_000
"""More occupied cells than this is refused (a resolution far below the cloud's spacing)."""


class PointFileError(ValueError):
    """A point file that cannot be used; the message names the file and says why."""


@dataclass(frozen=True, eq=False)
class PointCloud:
    """Points to plan around, as occupied cells of ``resolution`` (what :meth:`World.add
    <oirrt3d.world.World.add>` takes as a geometry).

    Attributes
    ----------
    points : (n, 3) float
        In the object's frame (the pose given with it places them).
    resolution : float
        The side of a cell.
    self_filter : bool
        Drop the cells the robot touches at the scene's start (:func:`self_filtered`).
    padding : float
        How far around the robot's body the self filter reaches (metres).
    """

    points: np.ndarray
    resolution: float
    self_filter: bool = True
    padding: float = 0.0

    def __post_init__(self) -> None:
        points = np.asarray(self.points, dtype=float)
        if points.ndim != 2 or points.shape[1] != 3 or not len(points):
            raise ValueError(f"points: expected an (n, 3) array with n >= 1, got shape {points.shape}")
        if not np.all(np.isfinite(points)):
            raise ValueError("points: expected finite numbers")
        r = self.resolution
        if isinstance(r, bool) or not isinstance(r, (int, float)) or not 0 < r < np.inf:
            raise ValueError(f"resolution: expected a number > 0, got {r!r}")
        if (
            isinstance(self.padding, bool)
            or not isinstance(self.padding, (int, float))
            or not 0 <= self.padding < np.inf
        ):
            raise ValueError(f"padding: expected a number >= 0, got {self.padding!r}")
        object.__setattr__(self, "points", points)
        object.__setattr__(self, "resolution", float(r))

    def cells(self) -> np.ndarray:
        """The occupied cells, ``(c, 3) int`` (cell ``k`` spans ``k * resolution`` to ``(k + 1) *
        resolution``), sorted by z, y, x.
        """
        cells, _ = binned(self.points, self.resolution)
        if len(cells) > MAX_CELLS:
            raise ValueError(
                f"resolution: {self.resolution:g} makes {len(cells)} occupied cells (at most {MAX_CELLS}); "
                "use a coarser one"
            )
        return cells


def binned(points: np.ndarray, resolution: float) -> tuple[np.ndarray, np.ndarray]:
    """The cells of side ``resolution`` that hold ``points (n, 3)``: ``(cells (c, 3) int``, sorted
    by z, y, x, and ``which (n,) int``, each point's row in ``cells``).
    """
    keys = np.floor(points / resolution).astype(np.int64)
    lo = keys.min(axis=0)
    span = keys.max(axis=0) - lo + 1
    if float(np.prod(span.astype(float))) >= 2.0**62:  # too wide to number the cells in one integer
        cells, which = np.unique(keys, axis=0, return_inverse=True)
        order = np.lexsort((cells[:, 0], cells[:, 1], cells[:, 2]))
        rank = np.empty(len(order), dtype=np.int64)
        rank[order] = np.arange(len(order))
        return cells[order], rank[which.reshape(-1)]
    local = keys - lo
    codes, which = np.unique((local[:, 2] * span[1] + local[:, 1]) * span[0] + local[:, 0], return_inverse=True)
    x, rest = codes % span[0], codes // span[0]
    cells = np.column_stack([x, rest % span[1], rest // span[1]]) + lo
    return cells, which.reshape(-1)


def cloud_obstacle(cloud: PointCloud, pose: np.ndarray, name: str, label: str) -> Obstacle:
    """The cloud's occupied cells as one obstacle of object ``name``, its frame at ``pose (4, 4)``."""
    return make_cells(Cells(cloud.cells(), cloud.resolution), pose, label, name)


def self_filtered(cloud: PointCloud, pose: np.ndarray, body: trimesh.Trimesh) -> PointCloud:
    """``cloud`` without the points of cells that ``body`` (the robot's mesh at a state, world
    frame), grown by the cloud's padding, touches or holds; the cloud's frame is at ``pose (4, 4)``.
    """
    padding = cloud.padding
    r = cloud.resolution
    cells, which = binned(cloud.points, r)
    centres = (cells + 0.5) * r @ pose[:3, :3].T + pose[:3, 3]
    reach = 0.5 * np.sqrt(3.0) * r + padding  # a sphere about the cell that holds it, grown
    lo, hi = body.bounds
    near = np.flatnonzero(np.all((centres >= lo - reach) & (centres <= hi + reach), axis=1))
    drop = np.zeros(len(cells), dtype=bool)
    if len(near):
        drop[near] = spheres_touching(body, centres[near], reach)
        if body.is_watertight:
            drop[near] |= body.contains(centres[near])
    kept = cloud.points[~drop[which]]
    if not len(kept):
        raise ValueError("points: every point is on the robot (the self filter left none)")
    return dataclasses.replace(cloud, points=kept, self_filter=False)


def read_points(path: str | Path) -> np.ndarray:
    """The points of a PLY or PCD file, ``(n, 3) float``, rows with a NaN left out (a depth camera's
    misses); :class:`PointFileError` naming the file.
    """
    path = Path(path)
    if not path.is_file():
        raise PointFileError(f"point file {path} does not exist")
    try:
        check_size(path)
    except ValueError as exc:
        raise PointFileError(str(exc)) from None
    note_read(path)
    if path.suffix.lower() == ".pcd":
        points = _read_pcd(path)
    else:
        try:
            loaded = trimesh.load(path, process=False)
        except Exception as exc:  # trimesh raises many types for unreadable files
            raise PointFileError(f"{path}: cannot read points: {exc}") from None
        vertices = getattr(loaded, "vertices", None)
        if vertices is None:
            raise PointFileError(f"{path}: holds no points (a {type(loaded).__name__})")
        points = np.asarray(vertices, dtype=float).reshape(-1, 3)
    if not len(points):
        raise PointFileError(f"{path}: holds no points")
    if not np.all(np.isfinite(points)):
        points = points[np.all(np.isfinite(points), axis=1)]  # a depth camera's misses are NaN
        if not len(points):
            raise PointFileError(f"{path}: no point is finite")
    return points


def _read_pcd(path: Path) -> np.ndarray:
    raw = path.read_bytes()
    header: dict[str, list[str]] = {}
    offset = 0
    while True:
        end = raw.find(b"\n", offset)
        if end < 0:
            raise PointFileError(f"{path}: the PCD header has no DATA line")
        line = raw[offset:end].decode("ascii", "replace").strip()
        offset = end + 1
        if not line or line.startswith("#"):
            continue
        key, *values = line.split()
        header[key.upper()] = values
        if key.upper() == "DATA":
            break
    fields = header.get("FIELDS", [])
    if not {"x", "y", "z"} <= set(fields):
        raise PointFileError(f"{path}: FIELDS: expected x, y and z, got {' '.join(fields) or 'none'}")
    count = int(header.get("POINTS", ["0"])[0])
    sizes = [int(s) for s in header.get("SIZE", [])]
    types = header.get("TYPE", [])
    counts = [int(c) for c in header.get("COUNT", ["1"] * len(fields))]
    if not len(sizes) == len(types) == len(counts) == len(fields):
        raise PointFileError(f"{path}: SIZE, TYPE and COUNT must name each of the {len(fields)} fields")
    data = header["DATA"][0].lower() if header["DATA"] else ""
    columns = [fields.index(a) for a in "xyz"]
    if data == "ascii":
        text = raw[offset:].decode("ascii", "replace").split()
        width = sum(counts)
        firsts = np.cumsum([0] + counts[:-1])
        try:
            table = np.array(text[: count * width], dtype=float).reshape(-1, width)
        except ValueError:
            raise PointFileError(f"{path}: DATA ascii: expected {count} rows of {width} numbers") from None
        return table[:, [firsts[c] for c in columns]]
    if data == "binary":
        kinds = {("F", 4): "<f4", ("F", 8): "<f8", ("I", 1): "i1", ("I", 2): "<i2", ("I", 4): "<i4",
                 ("U", 1): "u1", ("U", 2): "<u2", ("U", 4): "<u4", ("I", 8): "<i8", ("U", 8): "<u8"}  # fmt: skip
        try:
            dtype = np.dtype([(f"f{k}", kinds[(t.upper(), s)], (c,)) for k, (t, s, c) in
                              enumerate(zip(types, sizes, counts, strict=True))])  # fmt: skip
        except KeyError:
            raise PointFileError(f"{path}: TYPE/SIZE: a field of a type PCD does not define") from None
        if any(types[c].upper() != "F" for c in columns):
            raise PointFileError(f"{path}: x, y and z must be floating point (TYPE F)")
        if len(raw) - offset < count * dtype.itemsize:
            raise PointFileError(f"{path}: DATA binary: {count} points need {count * dtype.itemsize} bytes")
        rows = np.frombuffer(raw, dtype=dtype, count=count, offset=offset)
        return np.column_stack([rows[f"f{c}"][:, 0].astype(float) for c in columns])
    raise PointFileError(f"{path}: DATA {data or '(none)'} is not supported (ascii, binary)")
