"""Independent geometric oracles for the tests (no oirrt3d code), and waiting on a condition."""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np
import trimesh

REPO = Path(__file__).resolve().parent.parent
SCENES = REPO / "scenes"


def ray_parity_inside(triangles: np.ndarray, point: np.ndarray, rng: np.random.Generator) -> bool:
    """Independent point-in-closed-mesh test: odd number of crossings of a random ray."""
    d = rng.normal(size=3)
    d /= np.linalg.norm(d)
    v0, v1, v2 = triangles[:, 0], triangles[:, 1], triangles[:, 2]
    e1, e2 = v1 - v0, v2 - v0
    h = np.cross(d, e2)
    a = np.einsum("ij,ij->i", e1, h)
    ok = np.abs(a) > 1e-12
    f = np.where(ok, 1.0 / np.where(ok, a, 1.0), 0.0)
    s = point - v0
    u = f * np.einsum("ij,ij->i", s, h)
    q = np.cross(s, e1)
    v = f * (q @ d)
    t = f * np.einsum("ij,ij->i", e2, q)
    hits = ok & (u >= 0) & (v >= 0) & (u + v <= 1) & (t > 0)
    return bool(np.count_nonzero(hits) % 2)


def point_mesh_distance(triangles: np.ndarray, point: np.ndarray) -> float:
    """Brute-force distance from a point to a triangle soup."""
    closest = trimesh.triangles.closest_point(triangles, np.repeat(point[None], len(triangles), axis=0))
    return float(np.min(np.linalg.norm(closest - point, axis=1)))


def segment_hits_box(a: np.ndarray, b: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> bool:
    """Slab test: does the segment a -> b meet the closed box [lo, hi]?"""
    t0, t1 = 0.0, 1.0
    for ai, bi, low, high in zip(a, b, lo, hi, strict=True):
        d = bi - ai
        if abs(d) < 1e-15:
            if ai < low or ai > high:
                return False
            continue
        ta, tb = sorted(((low - ai) / d, (high - ai) / d))
        t0, t1 = max(t0, ta), min(t1, tb)
        if t0 > t1:
            return False
    return True


def vertex_travel(robot, space, a: np.ndarray, b: np.ndarray, steps: int = 2000) -> float:
    """Longest path any vertex of a mesh robot travels along ``a -> b`` (the space's
    interpolation, sampled: a lower bound)."""
    total, last = np.zeros(len(robot.mesh.vertices)), None
    for s in np.linspace(0.0, 1.0, steps):
        R, t = robot.pose(space.interpolate(a, b, s))
        world = robot.mesh.vertices @ R.T + t
        if last is not None:
            total += np.linalg.norm(world - last, axis=1)
        last = world
    return float(total.max())


def wait_for(condition, timeout=120.0):
    """Poll ``condition`` until it holds; the timeout only ends a test that would never pass."""
    deadline = time.time() + timeout
    while time.time() < deadline:
        if condition():
            return True
        time.sleep(0.1)
    return False
