"""Compiled kernels (numba) for the sphere broad phases: an arm's forward kinematics, which
shapes and self pairs a state check must still ask FCL about, conservative advancement of a
segment on the sphere bounds (among clouds of cells also on the nearby boxes' bounds,
:func:`boxes_near_part`), and the gaps to the obstacles' boxes; a rigid body's bounds at the cuts
of a segment (:func:`rigid_bounds`).

The arrays are built once per checker (:class:`ArmKernels`). The kernels only ever *clear*: a
shape, a pair or a segment item they cannot clear goes to the exact checks
(:class:`~oirrt3d.collision.arm.ArmChecker`). Clearing rests on the covers and boxes holding what
they stand for (:mod:`oirrt3d.collision.spheres`, tested), and a segment's certificate on a
margin of twice the contact tolerance, so the verdicts are the exact checks' (tested against
them, state by state and segment by segment).

Threads: the kernels are pure functions of their arguments (each allocates its own scratch
arrays); an :class:`ArmKernels` holds only read-only arrays and may be shared.
"""

from __future__ import annotations

import math

import numba
import numpy as np

_HELD, _TURNING, _SLIDING = 0, 1, 2


@numba.njit(cache=True)
def _matmul4(A, B, out):
    for i in range(4):
        for j in range(4):
            acc = 0.0
            for k in range(4):
                acc += A[i, k] * B[k, j]
            out[i, j] = acc


@numba.njit(cache=True)
def place(q, base, kind, parent, child, source, multiplier, offset, origin, d1, d2, part_link, part_origin,
          links, parts):  # fmt: skip
    """Link poses ``links (L, 4, 4)`` and part poses ``parts (P, 4, 4)`` at the state ``q``."""
    local = np.empty((4, 4))
    links[0] = base
    for s in range(len(kind)):
        if kind[s] == _HELD:
            _matmul4(links[parent[s]], origin[s], links[child[s]])
            continue
        v = multiplier[s] * q[source[s]] + offset[s]
        if kind[s] == _SLIDING:
            for i in range(4):
                for j in range(4):
                    local[i, j] = origin[s, i, j] + v * d1[s, i, j]
        else:
            sv, cv = math.sin(v), 1.0 - math.cos(v)
            for i in range(4):
                for j in range(4):
                    local[i, j] = origin[s, i, j] + sv * d1[s, i, j] + cv * d2[s, i, j]
        _matmul4(links[parent[s]], local, links[child[s]])
    for p in range(len(part_link)):
        _matmul4(links[part_link[p]], part_origin[p], parts[p])


@numba.njit(cache=True)
def _box_distance(x, y, z, R, c, h):
    """Distance from a point to a box (rotation ``R``, centre ``c``, half sides ``h``)."""
    dx, dy, dz = x - c[0], y - c[1], z - c[2]
    acc = 0.0
    for i in range(3):
        e = abs(dx * R[0, i] + dy * R[1, i] + dz * R[2, i]) - h[i]
        if e > 0.0:
            acc += e * e
    return math.sqrt(acc)


@numba.njit(cache=True)
def _cloud_bound(x, y, z, r, best, enough, f, field_meta, field_values):
    """``best`` or, if lower, the gap between a sphere (centre, radius ``r``) and the cloud of
    field ``f``: the larger of its gap to the cloud's boxes and its field's value there (0
    outside its grid), the field read only where the boxes' gap is below both ``best`` and
    ``enough``. ``field_meta (f, 20 + 6 m)``, ``field_values``: :func:`field_arrays`.
    """
    m = field_meta[f]
    g0 = m[0] * x + m[1] * y + m[2] * z + m[3]  # the point's grid coordinates
    g1 = m[4] * x + m[5] * y + m[6] * z + m[7]
    g2 = m[8] * x + m[9] * y + m[10] * z + m[11]
    least = math.inf
    for b in range(int(m[19])):
        o = 20 + 6 * b
        e0 = max(max(m[o] - g0, g0 - m[o + 3]), 0.0)
        e1 = max(max(m[o + 1] - g1, g1 - m[o + 4]), 0.0)
        e2 = max(max(m[o + 2] - g2, g2 - m[o + 5]), 0.0)
        least = min(least, e0 * e0 + e1 * e1 + e2 * e2)
    d = m[17] * math.sqrt(least) - r
    if d >= min(best, enough):
        return min(best, d)
    k0, k1, k2 = math.floor(g0), math.floor(g1), math.floor(g2)
    n0, n1, n2 = int(m[12]), int(m[13]), int(m[14])
    if k0 < 0 or k0 >= n0 or k1 < 0 or k1 >= n1 or k2 < 0 or k2 >= n2:
        return d
    return min(best, max(d, field_values[int(m[15]) + (k0 * n1 + k1) * n2 + k2] - r))


@numba.njit(cache=True)
def box_gaps(boxes, p):
    """The distance from the point ``p (3,)`` to each of the boxes ``boxes (k, 6)`` (lower then
    upper corner): ``(k,) float``.
    """
    out = np.empty(len(boxes))
    for k in range(len(boxes)):
        acc = 0.0
        for i in range(3):
            e = max(max(boxes[k, i] - p[i], p[i] - boxes[k, 3 + i]), 0.0)
            acc += e * e
        out[k] = math.sqrt(acc)
    return out


@numba.njit(cache=True)
def cloud_gaps(p, field_meta, field_values, obstacles, gaps):
    """Raise ``gaps[obstacles[f]]`` to cloud ``f``'s bound at the point ``p (3,)`` (world),
    where larger (``field_*``, ``obstacles``: :func:`field_arrays`).
    """
    for f in range(len(obstacles)):
        k = obstacles[f]
        gaps[k] = max(gaps[k], _cloud_bound(p[0], p[1], p[2], 0.0, math.inf, math.inf, f, field_meta, field_values))


@numba.njit(cache=True)
def rigid_bounds(quats, origins, centres, radii, box_R, box_c, box_h, out):
    """A lower bound on a rigid body's distance to each obstacle at each of ``m`` placements:
    ``out (m, k)``, the least over the cover (``centres (s, 3)``, ``radii (s,)``, body frame)
    of a sphere's distance to the obstacle's box less its radius. ``quats (m, 4)`` are
    ``w, x, y, z``, ``origins (m, 3)`` the frame's.
    """
    for m in range(len(quats)):
        w, x, y, z = quats[m, 0], quats[m, 1], quats[m, 2], quats[m, 3]
        r00, r01, r02 = 1.0 - 2.0 * (y * y + z * z), 2.0 * (x * y - z * w), 2.0 * (x * z + y * w)
        r10, r11, r12 = 2.0 * (x * y + z * w), 1.0 - 2.0 * (x * x + z * z), 2.0 * (y * z - x * w)
        r20, r21, r22 = 2.0 * (x * z - y * w), 2.0 * (y * z + x * w), 1.0 - 2.0 * (x * x + y * y)
        for k in range(len(box_c)):
            out[m, k] = math.inf
        for s in range(len(radii)):
            a, b, c = centres[s, 0], centres[s, 1], centres[s, 2]
            px = r00 * a + r01 * b + r02 * c + origins[m, 0]
            py = r10 * a + r11 * b + r12 * c + origins[m, 1]
            pz = r20 * a + r21 * b + r22 * c + origins[m, 2]
            for k in range(len(box_c)):
                d = _box_distance(px, py, pz, box_R[k], box_c[k], box_h[k]) - radii[s]
                if d < out[m, k]:
                    out[m, k] = d


@numba.njit(cache=True)
def _centres(parts, cover_part, cover_centres, out):
    for s in range(len(cover_part)):
        T = parts[cover_part[s]]
        x, y, z = cover_centres[s, 0], cover_centres[s, 1], cover_centres[s, 2]
        for i in range(3):
            out[s, i] = T[i, 0] * x + T[i, 1] * y + T[i, 2] * z + T[i, 3]


@numba.njit(cache=True)
def _part_bound(
    p, parts, radii, cover_start, centres, cover_radii, box_R, box_c, box_h, field_meta, field_values, stop, clouds=True
):
    """A lower bound on part ``p``'s distance to the obstacles (without ``clouds``, to those not
    clouds of cells): its bounding sphere's, then (if that is below ``stop``) its cover's,
    whichever is larger. A cloud of cells is bounded by its few boxes and its distance field
    (:func:`_cloud_bound`; ``field_meta``, ``field_values``: :func:`field_arrays`).
    """
    x, y, z = parts[p, 0, 3], parts[p, 1, 3], parts[p, 2, 3]
    plain = len(box_c)  # the obstacles not clouds of cells (those have their fields' few boxes)
    fields = len(field_meta) if clouds else 0
    coarse = math.inf
    for k in range(plain):
        coarse = min(coarse, _box_distance(x, y, z, box_R[k], box_c[k], box_h[k]) - radii[p])
    for f in range(fields):
        coarse = _cloud_bound(x, y, z, radii[p], coarse, 0.0, f, field_meta, field_values)
    if coarse >= stop:
        return coarse
    fine = math.inf
    for s in range(cover_start[p], cover_start[p + 1]):
        cx, cy, cz, r = centres[s, 0], centres[s, 1], centres[s, 2], cover_radii[s]
        for k in range(plain):
            fine = min(fine, _box_distance(cx, cy, cz, box_R[k], box_c[k], box_h[k]) - r)
        for f in range(fields):
            fine = _cloud_bound(cx, cy, cz, r, fine, 0.0, f, field_meta, field_values)
    return max(coarse, fine)


@numba.njit(cache=True)
def _pair_bound(a, b, parts, radii, cover_start, centres, cover_radii, stop):
    """A lower bound on the distance between parts ``a`` and ``b`` (as :func:`_part_bound`)."""
    dx = parts[a, 0, 3] - parts[b, 0, 3]
    dy = parts[a, 1, 3] - parts[b, 1, 3]
    dz = parts[a, 2, 3] - parts[b, 2, 3]
    coarse = math.sqrt(dx * dx + dy * dy + dz * dz) - radii[a] - radii[b]
    if coarse >= stop:
        return coarse
    fine = math.inf
    for s in range(cover_start[a], cover_start[a + 1]):
        for t in range(cover_start[b], cover_start[b + 1]):
            dx = centres[s, 0] - centres[t, 0]
            dy = centres[s, 1] - centres[t, 1]
            dz = centres[s, 2] - centres[t, 2]
            fine = min(fine, math.sqrt(dx * dx + dy * dy + dz * dz) - cover_radii[s] - cover_radii[t])
    return max(coarse, fine)


@numba.njit(cache=True)
def todo_at(parts, radii, pads, margin, boxes, cover_part, cover_start, cover_centres, cover_radii, box_R, box_c,
            box_h, field_meta, field_values, pair_a,
            pair_b, inner, part_solid, settled, pair_settled, clear, part_todo, pair_todo):  # fmt: skip
    """What the exact state check must still ask FCL at ``parts (P, 4, 4)``.

    ``part_todo (P,)``: 0 nothing, 1 whether an obstacle piece lies inside the part (its surface
    is clear), 2 the surface and the inside tests: for each part whose box (its bounding sphere
    grown by ``margin``) meets one of the world boxes ``boxes (k, 6)`` that hold the obstacles
    (:attr:`~oirrt3d.collision.arm.ArmWorld.near_boxes`, within those the exact check selects
    by). A part clear of every obstacle by more than its padding plus ``clear`` touches
    none; and then none of its pieces can lie inside one either (each sphere holds a vertex of it,
    so a sphere about a vertex inside an obstacle's box reaches that box). ``pair_todo (p,)``:
    the self pairs whose bounding spheres come within ``margin`` and whose covers are not clear.
    Pieces of a cloud of cells are not in ``inner``: the cloud's distance field at the part's
    origin tells whether any lies within the part's radius. Parts and pairs marked ``settled
    (P,)``, ``pair_settled (p,)`` (found free once, and never moved by any state) are skipped.
    """
    centres = np.empty((len(cover_part), 3))
    _centres(parts, cover_part, cover_centres, centres)
    for p in range(len(radii)):
        x, y, z = parts[p, 0, 3], parts[p, 1, 3], parts[p, 2, 3]
        r = radii[p] + margin
        near = False
        for k in range(len(boxes)):
            if (x - r <= boxes[k, 3] and x + r >= boxes[k, 0] and y - r <= boxes[k, 4] and y + r >= boxes[k, 1]
                    and z - r <= boxes[k, 5] and z + r >= boxes[k, 2]):  # fmt: skip
                near = True
                break
        part_todo[p] = 0
        if not near or settled[p]:
            continue
        stop = pads[p] + clear
        bound = _part_bound(p, parts, radii, cover_start, centres, cover_radii, box_R, box_c, box_h, field_meta,
                            field_values, stop)  # fmt: skip
        if bound <= stop:
            part_todo[p] = 2
        elif part_solid[p]:
            for m in range(len(inner)):
                dx, dy, dz = inner[m, 0] - x, inner[m, 1] - y, inner[m, 2] - z
                if math.sqrt(dx * dx + dy * dy + dz * dz) <= radii[p]:
                    part_todo[p] = 1
                    break
            for f in range(len(field_meta)):  # an unlisted cloud's piece inside the part is within its radius
                if part_todo[p] == 0 and field_meta[f, 16] > 0.0:
                    d = _cloud_bound(x, y, z, radii[p], math.inf, 0.0, f, field_meta, field_values)
                    if d <= 0.0:
                        part_todo[p] = 1
    for k in range(len(pair_a)):
        a, b = pair_a[k], pair_b[k]
        dx = parts[a, 0, 3] - parts[b, 0, 3]
        dy = parts[a, 1, 3] - parts[b, 1, 3]
        dz = parts[a, 2, 3] - parts[b, 2, 3]
        pair_todo[k] = False
        if pair_settled[k]:
            continue
        if math.sqrt(dx * dx + dy * dy + dz * dz) - (radii[a] + radii[b]) <= margin:
            stop = pads[a] + pads[b] + clear
            pair_todo[k] = _pair_bound(a, b, parts, radii, cover_start, centres, cover_radii, stop) <= stop


_NO_CELLS = (np.zeros((0, 14)), np.zeros((6, 0)), np.zeros((3, 0)), np.zeros((3, 0)), np.zeros((0, 3, 3)),
             np.zeros(0, dtype=np.int64), np.zeros(0, dtype=np.int64), np.zeros((3, 0), dtype=np.int64),
             np.zeros((0, 6)), np.zeros((0, 3)), np.zeros((0, 0)))  # fmt: skip
"""The clouds' arrays of :func:`advance_among_cells` in a world without clouds (read-only
constants of the compiled code)."""


@numba.njit(cache=True)
def advance_spheres(a, delta, speeds, pair_speeds, margin, resume, max_places, progress, horizon, need,
                    base, kind, parent, child, source, multiplier, offset, origin, d1, d2, part_link, part_origin,
                    radii, pads, cover_part, cover_start, cover_centres, cover_radii, box_R, box_c, box_h, field_meta,
                    field_values, pair_a,
                    pair_b):  # fmt: skip
    """:func:`advance_among_cells` with no clouds' boxes to clear a part with."""
    return advance_among_cells(a, delta, speeds, pair_speeds, margin, resume, max_places, progress, horizon, need,
                               base, kind, parent, child, source, multiplier, offset, origin, d1, d2, part_link,
                               part_origin, radii, pads, cover_part, cover_start, cover_centres, cover_radii, box_R,
                               box_c, box_h, field_meta, field_values, pair_a, pair_b, *_NO_CELLS, 0.0,
                               0.0)  # fmt: skip


@numba.njit(cache=True)
def advance_among_cells(a, delta, speeds, pair_speeds, margin, resume, max_places, progress, horizon, need,
                        base, kind, parent, child, source, multiplier, offset, origin, d1, d2, part_link, part_origin,
                        radii, pads, cover_part, cover_start, cover_centres, cover_radii, box_R, box_c, box_h,
                        field_meta, field_values, pair_a, pair_b, cell_meta, cell_bounds, cell_centres, cell_halves,
                        cell_rotations, grid_start, grid_boxes, grid_first, part_boxes, directions, part_slabs,
                        cells_within, cells_reach):  # fmt: skip
    """Conservative advancement of every moving part and self pair along ``a -> a + delta`` on
    the sphere bounds, for as long as they carry it; a part whose bound falls to ``margin``
    near a cloud of cells is first bounded by the cloud's nearby boxes (:func:`_cells_bound`;
    the clouds' arrays: :class:`ArmKernels`), as the exact distance would begin.

    Items are the parts (against the obstacles) then the self pairs; ``speeds (P,)`` and
    ``pair_speeds (p,)`` bound how far each moves along the whole segment (0: not at all).
    ``horizon (P + p,)`` holds how far each is known free and ``progress`` the fraction placed
    and the one before; with ``resume`` the current placement's horizons are all set and the
    advancement goes on from them, else it starts at ``a``.

    Returns 1 when every item's horizon reaches the end, each bound measured above ``margin``
    (then nothing along the segment comes within ``margin / 2`` of touching); 0 when at the
    placement ``progress[0]`` some due items' bounds fall to ``margin``: those are marked in
    ``need`` for an exact distance, the others' horizons set; 2 when ``max_places`` placements do
    not suffice.
    """
    P, p = len(radii), len(pair_a)
    links = np.empty((len(kind) + 1, 4, 4))
    parts = np.empty((P, 4, 4))
    centres = np.empty((len(cover_part), 3))
    q = np.empty(len(a))
    index, gaps = np.empty(cell_centres.shape[1], dtype=np.int64), np.empty(cell_centres.shape[1])
    if not resume:
        progress[0] = progress[1] = 0.0
        for i in range(P + p):
            still = speeds[i] <= 0.0 or len(box_c) + len(field_meta) == 0 if i < P else pair_speeds[i - P] <= 0.0
            horizon[i] = math.inf if still else 0.0
    s, last = progress[0], progress[1]
    for _ in range(max_places):
        if resume:
            resume = False
        else:
            for j in range(len(a)):
                q[j] = a[j] + s * delta[j]
            place(q, base, kind, parent, child, source, multiplier, offset, origin, d1, d2, part_link, part_origin,
                  links, parts)  # fmt: skip
            _centres(parts, cover_part, cover_centres, centres)
            rest, due = 1.0 - s, s + (s - last)
            handed = False
            for i in range(P + p):
                need[i] = False
                if horizon[i] > due:
                    continue
                if i < P:
                    speed = speeds[i]
                    reach = rest * speed + pads[i]
                    d = _part_bound(i, parts, radii, cover_start, centres, cover_radii, box_R, box_c, box_h,
                                    field_meta, field_values, reach)  # fmt: skip
                    d -= pads[i]
                    if d <= margin and len(cell_meta) > 0:
                        plain = _part_bound(i, parts, radii, cover_start, centres, cover_radii, box_R, box_c, box_h,
                                            field_meta, field_values, reach, False) - pads[i]  # fmt: skip
                        if plain > margin:
                            cells = _cells_bound(i, parts, radii, field_meta, field_values,
                                                 cell_meta, cell_bounds, cell_centres, cell_halves, cell_rotations,
                                                 grid_start, grid_boxes, grid_first, part_boxes, directions,
                                                 part_slabs, cells_within + pads[i], cells_reach + pads[i], index,
                                                 gaps)  # fmt: skip
                            d = max(d, min(plain, cells - pads[i]))
                else:
                    k = i - P
                    speed = pair_speeds[k]
                    pad = pads[pair_a[k]] + pads[pair_b[k]]
                    reach = rest * speed + pad
                    d = _pair_bound(pair_a[k], pair_b[k], parts, radii, cover_start, centres, cover_radii, reach)
                    d -= pad
                if d >= rest * speed:
                    horizon[i] = math.inf
                elif d <= margin:
                    need[i] = handed = True
                    horizon[i] = s
                else:
                    horizon[i] = s + d / speed
            if handed:
                progress[0], progress[1] = s, last
                return 0
        last = s
        s = horizon.min()
        if s >= 1.0:
            return 1
    return 2


@numba.njit(cache=True)
def _cells_bound(i, parts, radii, field_meta, field_values, cell_meta, cell_bounds, cell_centres,
                 cell_halves, cell_rotations, grid_start, grid_boxes, grid_first, part_boxes, directions, part_slabs,
                 within, reach, index, gaps):  # fmt: skip
    """A lower bound on part ``i``'s hull's distance to the clouds of cells, as the exact
    distance begins (:meth:`~oirrt3d.collision.arm.ArmChecker._distance_to_cells`): for each
    cloud, its bound at the part's origin (:func:`_cloud_bound`) less the part's radius, and
    where that is below ``reach``, the least gap of its nearby boxes (:func:`boxes_near_part`)
    if larger; ``-inf`` where a cloud's least gap is below ``within`` (there FCL must measure).

    ``cell_meta (f, 14)``: each cloud's first and end box, bucket and bucket entry in the arrays
    that follow, its buckets' corner (3), side and shape (3); ``cell_bounds (6, b)``,
    ``cell_centres``, ``cell_halves (3, b)``, ``grid_first (3, b)``: the clouds' boxes end to end;
    ``cell_rotations (f, 3, 3)``; ``grid_start``, ``grid_boxes``: the buckets' lists (each
    cloud's own box numbers). ``part_boxes (P, 6)``: each part's box (centre, half sides);
    ``part_slabs (P, K)``: its supports along ``directions (K, 3)``.
    """
    x, y, z = parts[i, 0, 3], parts[i, 1, 3], parts[i, 2, 3]
    bound = math.inf
    for f in range(len(cell_meta)):
        c = _cloud_bound(x, y, z, radii[i], math.inf, reach, f, field_meta, field_values)
        if c < reach:
            m = cell_meta[f]
            b0, b1, u0, u1, e0, e1 = int(m[0]), int(m[1]), int(m[2]), int(m[3]), int(m[4]), int(m[5])
            shape = np.array([int(m[10]), int(m[11]), int(m[12])], dtype=np.int64)
            n = boxes_near_part(cell_bounds[:, b0:b1], cell_centres[:, b0:b1], cell_halves[:, b0:b1],
                                cell_rotations[f], m[6:9], m[9], shape, grid_start[u0:u1], grid_boxes[e0:e1],
                                grid_first[:, b0:b1], parts[i], part_boxes[i, :3], part_boxes[i, 3:], directions,
                                part_slabs[i], reach, within, index, gaps)  # fmt: skip
            least = reach
            for j in range(n):
                least = min(least, gaps[j])
            if least < within:
                return -math.inf
            c = max(c, least)
        bound = min(bound, c)
    return bound


@numba.njit(cache=True)
def boxes_near_part(bounds, centres, halves, rotation, grid_origin, grid_side, grid_shape, grid_start, grid_boxes,  # noqa: C901 (one loop: numba calls out of it slowly)
                    grid_first, pose, middle, half, directions, support, below, beyond, index, gaps):  # fmt: skip
    """The boxes whose gap to a part's box and hull slabs is below ``below``: their indices into
    ``index`` and the gaps (a lower bound of their distance from anything in the part's hull)
    into ``gaps``; returns how many. A box's gap is measured only until it reaches both
    ``beyond`` and the least gap so far, where it can be neither: such a box may be listed with
    less than its gap (still a lower bound), but the least gap is exact, and so is every gap below
    ``beyond``.

    The part's box is ``middle``, ``half`` (centre and half sides, part frame) at ``pose (4,
    4)``; its slabs are ``directions (K, 3)`` (unit, part frame) with ``support (K,)``, the
    furthest its hull reaches along each. A box's gap is the larger of its distance from the
    part's box (their gaps along the part's axes, taken together) and how far it lies beyond the
    furthest slab (a separating plane). The boxes are ``centres (3, b)`` and ``halves (3, b)``
    along the axes of ``rotation (3, 3)``, with world bounds ``bounds (6, b)``, which first leave
    out every box clear of the world box of the part's box grown by ``below``; only the boxes
    listed in the buckets of that world box are read (``grid_*``:
    :class:`~oirrt3d.collision.cells.BoxGrid`).
    """
    x, y, z = pose[0, 3], pose[1, 3], pose[2, 3]
    near_lo = np.empty(3)  # the world box of the part's box grown by below
    near_hi = np.empty(3)
    for i in range(3):
        c = pose[i, 0] * middle[0] + pose[i, 1] * middle[1] + pose[i, 2] * middle[2] + pose[i, 3]
        r = abs(pose[i, 0]) * half[0] + abs(pose[i, 1]) * half[1] + abs(pose[i, 2]) * half[2] + below
        near_lo[i], near_hi[i] = c - r, c + r
    M = np.empty((3, 3))  # the boxes' axes in the part's frame
    for i in range(3):
        for j in range(3):
            M[i, j] = pose[0, i] * rotation[0, j] + pose[1, i] * rotation[1, j] + pose[2, i] * rotation[2, j]
    K = len(support)
    W = np.empty((K, 3))  # how far a box reaches along each slab's direction, per unit half side
    for k in range(K):
        for j in range(3):
            W[k, j] = abs(directions[k, 0] * M[0, j] + directions[k, 1] * M[1, j] + directions[k, 2] * M[2, j])
    local = np.empty(3)
    lo = np.empty(3, dtype=np.int64)
    hi = np.empty(3, dtype=np.int64)
    for i in range(3):
        lo[i] = max(int(math.floor((near_lo[i] - grid_origin[i]) / grid_side)), 0)
        hi[i] = min(int(math.floor((near_hi[i] - grid_origin[i]) / grid_side)), grid_shape[i] - 1)
    n, least = 0, math.inf
    for u in range(lo[0], hi[0] + 1):
        for v in range(lo[1], hi[1] + 1):
            for w in range(lo[2], hi[2] + 1):
                bucket = (u * grid_shape[1] + v) * grid_shape[2] + w
                for e in range(grid_start[bucket], grid_start[bucket + 1]):
                    b = grid_boxes[e]
                    if (max(grid_first[0, b], lo[0]) != u or max(grid_first[1, b], lo[1]) != v
                            or max(grid_first[2, b], lo[2]) != w):  # fmt: skip
                        continue  # taken in an earlier bucket
                    if (bounds[0, b] > near_hi[0] or bounds[3, b] < near_lo[0] or bounds[1, b] > near_hi[1]
                            or bounds[4, b] < near_lo[1] or bounds[2, b] > near_hi[2]
                            or bounds[5, b] < near_lo[2]):  # fmt: skip
                        continue
                    dx, dy, dz = centres[0, b] - x, centres[1, b] - y, centres[2, b] - z
                    acc = 0.0
                    for i in range(3):
                        local[i] = pose[0, i] * dx + pose[1, i] * dy + pose[2, i] * dz
                        span = abs(M[i, 0]) * halves[0, b] + abs(M[i, 1]) * halves[1, b] + abs(M[i, 2]) * halves[2, b]
                        acc += max(abs(local[i] - middle[i]) - span - half[i], 0.0) ** 2
                    gap, enough = math.sqrt(acc), min(below, max(beyond, least))
                    for k in range(K):  # until the gap is enough
                        if gap >= enough:
                            break
                        gap = max(gap, directions[k, 0] * local[0] + directions[k, 1] * local[1]
                                  + directions[k, 2] * local[2] - W[k, 0] * halves[0, b] - W[k, 1] * halves[1, b]
                                  - W[k, 2] * halves[2, b] - support[k])  # fmt: skip
                    if gap < below:
                        index[n], gaps[n] = b, gap
                        n += 1
                        least = min(least, gap)
    return n


def field_arrays(fields) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The distance fields of :attr:`ArmWorld.fields <oirrt3d.collision.arm.ArmWorld.fields>`
    as the kernels read them (few arrays: numba types each argument at each call), and each
    field's obstacle index ``(f,) int``. ``field_meta (f, 20 + 6 m)``: for each field the affine
    map from a world point to its grid's coordinates (three rows of four, columns 0-11), the
    grid's shape (12-14), its first value in ``field_values`` (15; the flat values of all
    fields), 1 where the field stands for its cloud's pieces in the inside test (16), its
    spacing (17), how many boxes hold its cells (19), and those boxes in grid coordinates (from
    20, six each: lower then upper corner).
    """
    most = max((len(f.field.lower) for f in fields), default=0)
    meta = np.zeros((len(fields), 20 + 6 * most))
    start = 0
    for f, cloud in enumerate(fields):
        field, R, t = cloud.field, cloud.rotation, cloud.position
        # grid coordinates of a world point x: (R^T (x - t) - origin) / spacing, one row per axis
        A = np.asarray(R, dtype=float).T / field.spacing
        b = -(A @ np.asarray(t, dtype=float)) - field.origin / field.spacing
        meta[f, :12] = np.column_stack([A, b]).ravel()
        meta[f, 12:15], meta[f, 15], meta[f, 16] = field.values.shape, start, cloud.unlisted
        meta[f, 17], meta[f, 19] = field.spacing, len(field.lower)
        boxes = np.hstack([field.lower - field.origin, field.upper - field.origin]) / field.spacing
        meta[f, 20 : 20 + boxes.size] = boxes.ravel()
        start += field.values.size
    values = np.concatenate([f.field.values.ravel() for f in fields]) if fields else np.zeros(1, dtype=np.float32)
    return meta, values, np.array([f.obstacle for f in fields], dtype=np.int64)


def _cell_arrays(cells, part_boxes, directions, part_slabs) -> tuple[np.ndarray, ...]:
    """The clouds' boxes as :func:`_cells_bound` reads them, from each cloud's
    :class:`~oirrt3d.collision.arm.CloudBoxes` (in the order of their fields), and each part's
    box ``(P, 6)`` and slabs ``(P, K)`` along ``directions (K, 3)``.
    """
    meta = np.zeros((len(cells), 14))
    box = bucket = entry = 0
    for f, c in enumerate(cells):
        g, n = c.grid, c.bounds.shape[1]
        meta[f, :6] = box, box + n, bucket, bucket + len(g.start), entry, entry + len(g.boxes)
        meta[f, 6:9], meta[f, 9], meta[f, 10:13] = g.origin, g.side, g.shape
        box, bucket, entry = box + n, bucket + len(g.start), entry + len(g.boxes)
    return (
        meta,
        np.hstack([c.bounds for c in cells]),
        np.hstack([c.centres for c in cells]),
        np.hstack([c.halves for c in cells]),
        np.array([c.rotation for c in cells], dtype=float).reshape(-1, 3, 3),
        np.concatenate([c.grid.start for c in cells]),
        np.concatenate([c.grid.boxes for c in cells]),
        np.hstack([c.grid.first for c in cells]),
        np.asarray(part_boxes, dtype=float).reshape(-1, 6),
        np.asarray(directions, dtype=float),
        np.asarray(part_slabs, dtype=float),
    )


class ArmKernels:
    """The arrays the kernels read, for one arm among obstacles.

    Parameters
    ----------
    kinematics : Kinematics
    base : (4, 4) float
    part_links : (P,) int
    part_origins : (P, 4, 4) float
    radii, pads : (P,) float
        Each part's bounding radius about its origin, and its padding.
    covers : list of Cover
        One per part.
    boxes : ObstacleBoxes
    fields : tuple of arrays
        The clouds' distance fields (:func:`field_arrays`).
    pairs : (p, 2) int
    """

    def __init__(self, kinematics, base, part_links, part_origins, radii, pads, covers, boxes, fields, pairs,
                 cells=(), part_boxes=None, directions=None, part_slabs=None) -> None:  # fmt: skip
        steps = kinematics.steps
        self.kinematics = (
            np.asarray(base, dtype=float),
            np.array([_HELD if s.held is not None else _SLIDING if s.kind == "prismatic" else _TURNING for s in steps],
                     dtype=np.int64),
            np.array([s.parent for s in steps], dtype=np.int64),
            np.array([s.child for s in steps], dtype=np.int64),
            np.array([max(s.source, 0) for s in steps], dtype=np.int64),
            np.array([s.multiplier for s in steps], dtype=float),
            np.array([s.offset for s in steps], dtype=float),
            np.array([s.held if s.held is not None else s.origin for s in steps], dtype=float).reshape(-1, 4, 4),
            np.array([s.d1 for s in steps], dtype=float).reshape(-1, 4, 4),
            np.array([s.d2 for s in steps], dtype=float).reshape(-1, 4, 4),
            np.asarray(part_links, dtype=np.int64),
            np.asarray(part_origins, dtype=float),
        )  # fmt: skip
        counts = [len(c.radii) for c in covers]
        # the clouds of cells are bounded by their fields' few boxes, not by their one box each
        clouds = set(fields[2].tolist())
        order = np.array([k for k in range(len(boxes.centres)) if k not in clouds], dtype=np.int64)
        self.geometry = (
            np.asarray(radii, dtype=float),
            np.asarray(pads, dtype=float),
            np.repeat(np.arange(len(covers), dtype=np.int64), counts),
            np.concatenate([[0], np.cumsum(counts)]).astype(np.int64),
            np.vstack([c.centres for c in covers]).reshape(-1, 3),
            np.concatenate([c.radii for c in covers]) if covers else np.zeros(0),
            boxes.rotations[order],
            boxes.centres[order],
            boxes.halves[order],
            *fields[:2],
            np.asarray(pairs, dtype=np.int64).reshape(-1, 2)[:, 0].copy(),
            np.asarray(pairs, dtype=np.int64).reshape(-1, 2)[:, 1].copy(),
        )
        self.n_links = len(steps) + 1
        self.n_parts, self.n_pairs = len(radii), len(self.geometry[-1])
        self.cells = _cell_arrays(cells, part_boxes, directions, part_slabs) if len(cells) else None

    def place(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Fresh arrays of the link poses ``(L, 4, 4)`` and part poses ``(P, 4, 4)`` at ``q``."""
        links = np.empty((self.n_links, 4, 4))
        parts = np.empty((self.n_parts, 4, 4))
        place(np.asarray(q, dtype=float), *self.kinematics, links, parts)
        return links, parts

    def todo(self, parts: np.ndarray, margin: float, boxes: np.ndarray, inner: np.ndarray, part_solid: np.ndarray,
             settled: np.ndarray, pair_settled: np.ndarray, clear: float) -> tuple[np.ndarray, np.ndarray]:  # fmt: skip
        """:func:`todo_at`: ``part_todo (P,) int8``, ``pair_todo (p,) bool``."""
        r, pads, *shapes = self.geometry
        part_todo = np.empty(self.n_parts, dtype=np.int8)
        pair_todo = np.empty(self.n_pairs, dtype=np.bool_)
        todo_at(parts, r, pads, margin, boxes, *shapes, inner, part_solid, settled, pair_settled, clear,  # type: ignore[call-arg]
                part_todo, pair_todo)  # fmt: skip
        return part_todo, pair_todo

    def advance(
        self, a, delta, speeds, pair_speeds, margin: float, resume: bool, progress: np.ndarray,
        horizon: np.ndarray, need: np.ndarray, max_places: int = 1000, cells_within: float = 0.0,
        cells_reach: float = 0.0,
    ) -> int:  # fmt: skip
        """:func:`advance_spheres` of the segment ``a -> a + delta`` (:func:`advance_among_cells`
        among clouds of cells, ``cells_within`` and ``cells_reach`` as it takes them).
        """
        if self.cells is None:
            status = advance_spheres(a, delta, speeds, pair_speeds, margin, resume, max_places, progress, horizon,
                                     need, *self.kinematics, *self.geometry)  # fmt: skip
        else:
            status = advance_among_cells(a, delta, speeds, pair_speeds, margin, resume, max_places, progress,  # type: ignore[call-arg]
                                         horizon, need, *self.kinematics, *self.geometry, *self.cells, cells_within,
                                         cells_reach)  # fmt: skip
        return int(status)
