"""Forward kinematics of a robot tree for a planning group: link poses for batches of states,
point Jacobians, and per-link bounds on how far a joint step can move a link.

A state is the group's joint values in group order; every other joint is held at its fixed value,
and a mimic joint follows its leader. The kinematics is a list of joints in tree order, each
reading its value from the state (``group``), from its leader (``mimic``) or from a constant.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from oirrt3d.robots.model import HELD, RobotModel
from oirrt3d.rotations import cross_matrix


@dataclass(frozen=True, eq=False)
class _Step:
    """One joint of the tree as the kinematics evaluates it."""

    name: str
    parent: int  # link index
    child: int
    origin: np.ndarray  # (4, 4)
    axis: np.ndarray  # (3,)
    kind: str
    source: int  # the group coordinate it reads, or -1 for a constant
    multiplier: float
    offset: float  # value = multiplier * q[source] + offset (the constant when source < 0)
    held: np.ndarray | None  # the local transform (4, 4) of a fixed or held joint, else None
    d1: np.ndarray  # local = origin + sin(v) d1 + (1 - cos(v)) d2 (turning), origin + v d1 (sliding)
    d2: np.ndarray


class Kinematics:
    """Forward kinematics of ``model`` for the joints ``group`` (state order), the others held at
    ``fixed`` (default 0, or the nearest limit when 0 lies outside them).

    Parameters
    ----------
    model : RobotModel
    group : sequence of str
        The planned joints: revolute, continuous or prismatic.
    fixed : mapping of str to float, optional
        Values of joints outside the group.
    base : (4, 4) float, optional
        The root link's pose in the world.

    Attributes
    ----------
    link_names : tuple of str
        Link order of :meth:`link_poses` (the root first, then tree order).
    """

    def __init__(
        self,
        model: RobotModel,
        group: Sequence[str],
        fixed: Mapping[str, float] | None = None,
        base: np.ndarray | None = None,
    ) -> None:
        fixed = dict(fixed or {})
        index = {name: i for i, name in enumerate(group)}
        self.model, self.group = model, tuple(group)
        self.base = np.eye(4) if base is None else np.asarray(base, dtype=float)
        self.link_names = (model.root, *(j.child for j in model.joints))
        link_index = {name: i for i, name in enumerate(self.link_names)}
        steps = []
        for j in model.joints:
            if j.name in index:
                source, mult, offset = index[j.name], 1.0, 0.0
            elif j.mimic is not None and j.mimic[0] in index:
                source, mult, offset = index[j.mimic[0]], j.mimic[1], j.mimic[2]
            else:
                if j.mimic is not None:
                    leader = model.joint(j.mimic[0])
                    value = j.mimic[1] * fixed.get(leader.name, _rest(leader.lower, leader.upper)) + j.mimic[2]
                else:
                    value = fixed.get(j.name, _rest(j.lower, j.upper))
                source, mult, offset = -1, 0.0, float(value)
            R, d1, d2 = j.origin[:3, :3], np.zeros((4, 4)), np.zeros((4, 4))
            if j.kind == "prismatic":
                d1[:3, 3] = R @ j.axis
            elif j.kind != "fixed":
                K = cross_matrix(j.axis)
                d1[:3, :3], d2[:3, :3] = R @ K, R @ K @ K
            held = None
            if j.kind == "fixed" or source < 0:
                v = offset if j.kind != "fixed" else 0.0
                held = j.origin + (v * d1 if j.kind == "prismatic" else math.sin(v) * d1 + (1 - math.cos(v)) * d2)
            child, parent = link_index[j.child], link_index[j.parent]
            steps.append(_Step(j.name, parent, child, j.origin, j.axis, j.kind, source, mult, offset, held, d1, d2))
        self._steps = tuple(steps)
        self._moving = tuple(s for s in steps if s.kind != "fixed")
        self._parent_step = {s.child: s for s in steps}
        self._above = self._ancestors()
        self._jacobian_steps = self._jacobians_above()

    def _single(self, q: list[float], T: np.ndarray) -> np.ndarray:
        """:meth:`link_poses` of one state (Python floats for the joint values, the same sums
        as the batch: tested equal), into ``T (L, 4, 4)`` whose root is set.
        """
        sin, cos = math.sin, math.cos
        for s in self._steps:
            if s.held is not None:
                T[s.child] = T[s.parent] @ s.held
                continue
            v = s.multiplier * q[s.source] + s.offset
            local = s.origin + v * s.d1 if s.kind == "prismatic" else s.origin + sin(v) * s.d1 + (1.0 - cos(v)) * s.d2
            T[s.child] = T[s.parent] @ local
        return T

    @property
    def steps(self) -> tuple[_Step, ...]:
        """The joints in tree order as :meth:`link_poses` evaluates them (for compiled kernels:
        :mod:`oirrt3d.collision.sphere_kernels`); joint ``k``'s child is link ``k + 1``.
        """
        return self._steps

    @property
    def dimension(self) -> int:
        """Joints in the group, n."""
        return len(self.group)

    @property
    def held_values(self) -> dict[str, float]:
        """Each moving joint outside the group (a mimic of a held leader included) -> the value it
        is held at: with the state's joints, a full configuration for other tools.
        """
        return {s.name: s.offset for s in self._steps if s.source < 0 and s.kind != "fixed"}

    def link_poses(self, qs: np.ndarray, bases: np.ndarray | None = None) -> np.ndarray:
        """World poses of every link: ``(m, n) -> (m, L, 4, 4)`` (``(n,) -> (L, 4, 4)``), in
        :attr:`link_names` order; ``bases (m, 4, 4)``, the root's pose per state, replaces
        :attr:`base` (a mobile base).
        """
        qs = np.asarray(qs, dtype=float)
        single = qs.ndim == 1
        qs = np.atleast_2d(qs)
        m = len(qs)
        T = np.empty((m, len(self.link_names), 4, 4))
        T[:, 0] = self.base if bases is None else bases
        if m == 1:
            return self._single(qs[0].tolist(), T[0]) if single else self._single(qs[0].tolist(), T[0])[None]
        for s in self._steps:
            if s.held is not None:
                np.matmul(T[:, s.parent], s.held, out=T[:, s.child])
                continue
            v = s.multiplier * qs[:, s.source] + s.offset
            if s.kind == "prismatic":
                local = s.origin + v[:, None, None] * s.d1
            else:
                local = s.origin + np.sin(v)[:, None, None] * s.d1 + (1.0 - np.cos(v))[:, None, None] * s.d2
            np.matmul(T[:, s.parent], local, out=T[:, s.child])
        return T[0] if single else T

    def joint_frames(self, q: np.ndarray, base: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """At one state ``q (n,)`` (the root at ``base``, default :attr:`base`): the world pose of
        every link ``(L, 4, 4)``, and each moving joint's world axis ``(k, 3)`` and a point on it
        ``(k, 3)``.
        """
        T = self.link_poses(q[None], None if base is None else base[None])[0]
        axes = np.array([T[s.child, :3, :3] @ s.axis for s in self._moving]).reshape(-1, 3)
        points = np.array([T[s.child, :3, 3] for s in self._moving]).reshape(-1, 3)
        return T, axes, points

    def jacobian(self, q: np.ndarray, link: int, point: np.ndarray, base: np.ndarray | None = None) -> np.ndarray:
        """``(3, n)``: how the world point ``point``, fixed to link ``link``, moves per unit of each
        group coordinate at ``q`` (the positional Jacobian; mimic joints add their share).
        """
        T, axes, points = self.joint_frames(q, base)
        J = np.zeros((3, self.dimension))
        above = self._above[link]
        for k, s in enumerate(self._moving):
            if s.source < 0 or s.child not in above:
                continue
            if s.kind == "prismatic":
                J[:, s.source] += s.multiplier * axes[k]
            else:
                J[:, s.source] += s.multiplier * np.cross(axes[k], point - points[k])
        return J

    def frame_jacobians(
        self, qs: np.ndarray, link: int, bases: np.ndarray | None = None
    ) -> tuple[np.ndarray, np.ndarray]:
        """At each state of ``qs (m, n)`` (the root at ``bases (m, 4, 4)``, default :attr:`base`):
        link ``link``'s world pose ``(m, 4, 4)`` and its frame Jacobian ``(m, 6, n)``, how its
        origin moves (rows 0-2) and how it turns (rows 3-5, world angular velocity) per unit of
        each group coordinate (mimic joints add their share).
        """
        qs = np.atleast_2d(np.asarray(qs, dtype=float))
        T = self.link_poses(qs, bases)
        children, axes, turns, share = self._jacobian_steps[link]
        moving = T[:, children]
        axis = np.einsum("mkij,kj->mki", moving[..., :3, :3], axes)
        lever = T[:, link, None, :3, 3] - moving[..., :3, 3]
        linear = np.where(turns[:, None], np.cross(axis, lever), axis)
        columns = np.concatenate([linear, axis * turns[:, None]], axis=2)
        return T[:, link], np.einsum("mkr,kn->mrn", columns, share)

    def _jacobians_above(self) -> list[tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]]:
        """For each link, the group joints that move it, as :meth:`frame_jacobians` sums them:
        their child links ``(k,)``, axes ``(k, 3)``, which turn (not slide) ``(k,)`` and each one's
        share of each group coordinate ``(k, n)`` (1, or a mimic's multiplier).
        """
        out = []
        for link in range(len(self.link_names)):
            steps = [s for s in self._moving if s.source >= 0 and s.child in self._above[link]]
            share = np.zeros((len(steps), self.dimension))
            for k, s in enumerate(steps):
                share[k, s.source] = s.multiplier
            out.append((
                np.array([s.child for s in steps], dtype=int),
                np.array([s.axis for s in steps], dtype=float).reshape(-1, 3),
                np.array([s.kind != "prismatic" for s in steps], dtype=bool),
                share,
            ))  # fmt: skip
        return out

    def _ancestors(self) -> list[set[int]]:
        """For each link, the child links of the joints above it (itself included)."""
        parent = {child: s.parent for child, s in self._parent_step.items()}
        out = []
        for i in range(len(self.link_names)):
            chain, link = {i}, i
            while link in parent:
                link = parent[link]
                chain.add(link)
            out.append(chain)
        return out

    def motion_coefficients(self, radii: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``C (L, n)`` such that along a straight joint-space step ``dq`` no point of link ``l``
        moves further than ``C[l] @ |dq|`` (continuous joints: the short arc), and each link's
        reach from the root's origin ``(L,)``.

        ``radii (L,)`` is each link's geometry's largest distance from its frame origin. A joint
        ``j`` above link ``l`` turns every point of it about an axis through joint ``j``'s frame
        origin, so by at most ``|dq_j|`` times that point's distance from the origin, which is at
        most the lengths of the joint offsets from ``j`` down to ``l`` (with the prismatic
        joints between at their longest) plus ``radii[l]``; a prismatic joint moves it by
        ``|dq_j|``. A mimic joint adds ``|multiplier|`` times its share to its leader's column.
        """
        rows = [self._coefficients(link, float(radii[link]), 0) for link in range(len(self.link_names))]
        return np.array([r for r, _ in rows]).reshape(-1, self.dimension), np.array([reach for _, reach in rows])

    def relative_coefficients(self, radii: np.ndarray, a: int, b: int) -> np.ndarray:
        """``(n,)``: along a step ``dq``, the distance between links ``a`` and ``b`` changes by at
        most this ``@ |dq|``. Seen from their deepest common ancestor link, only the joints
        below it move either, so only those count (a link and its gripper finger: the finger's
        own joints, not the whole arm's).
        """
        common = self.common_ancestor(a, b)
        row_a, _ = self._coefficients(a, float(radii[a]), common)
        row_b, _ = self._coefficients(b, float(radii[b]), common)
        return row_a + row_b

    def common_ancestor(self, a: int, b: int) -> int:
        """The deepest link above (or equal to) both ``a`` and ``b``."""
        above_b = self._above[b]
        link = a
        while link not in above_b:
            link = self._parent_step[link].parent
        return link

    def _coefficients(self, link: int, radius: float, stop: int) -> tuple[np.ndarray, float]:
        """The joints from ``link`` up to the link ``stop``: their coefficients ``(n,)`` (see
        :meth:`motion_coefficients`) and the reach from ``stop``'s origin.
        """
        parent_step = self._parent_step
        row = np.zeros(self.dimension)
        reach, node = radius, link
        while node != stop and node in parent_step:
            s = parent_step[node]
            if s.source >= 0:
                row[s.source] += abs(s.multiplier) * (1.0 if s.kind == "prismatic" else reach)
            # how far the parent's frame origin can be from the points of the link
            reach += float(np.linalg.norm(s.origin[:3, 3]))
            if s.kind == "prismatic":
                reach += self._longest_slide(s)
            node = s.parent
        return row, reach

    def relative_coefficients_to(self, link: int, radius: float, frame: int) -> np.ndarray:
        """``(n,)``: along a step ``dq`` no point of link ``link`` (within ``radius`` of its
        frame's origin) moves further than this ``@ |dq|`` relative to the frame of link
        ``frame`` above it (only the joints between them count).
        """
        row, _ = self._coefficients(link, radius, frame)
        return row

    def turning_joints(self) -> list[tuple[int, np.ndarray, int, float]]:
        """The revolute and continuous joints a group coordinate drives (mimics included): for
        each, its child link, its axis in that link's frame (the joint turns the link about its
        own origin, so the axis goes through it), the coordinate, and ``|multiplier|``.
        """
        return [
            (s.child, s.axis, s.source, abs(s.multiplier))
            for s in self._moving
            if s.source >= 0 and s.kind != "prismatic"
        ]

    def sliding_joints(self) -> list[tuple[int, int, float]]:
        """The prismatic joints a group coordinate drives: child link, coordinate, ``|multiplier|``."""
        return [(s.child, s.source, abs(s.multiplier)) for s in self._moving if s.source >= 0 and s.kind == "prismatic"]

    def carries(self, child: int, link: int) -> bool:
        """Does the joint whose child link is ``child`` move link ``link``?"""
        return child in self._above[link]

    def moving_joints_above(self) -> list[frozenset[int]]:
        """For each link, the group coordinates that move it: two links with the same set keep
        their relative pose at every state.
        """
        parent_step = self._parent_step
        out = []
        for link in range(len(self.link_names)):
            found, node = set(), link
            while node in parent_step:
                s = parent_step[node]
                if s.source >= 0:
                    found.add(s.source)
                node = s.parent
            out.append(frozenset(found))
        return out

    @property
    def tool_link(self) -> int:
        """The deepest link the group's last joint carries through fixed joints (a tool point)."""
        last = next(s for s in self._steps if s.name == self.group[-1])
        link = last.child
        while True:
            nxt = [s for s in self._steps if s.parent == link and s.kind == "fixed" and not s.name.startswith(HELD)]
            if not nxt:
                return link
            link = nxt[0].child

    def _longest_slide(self, s: _Step) -> float:
        if s.source < 0:
            return abs(s.offset)
        j = next(j for j in self.model.joints if j.name == self.group[s.source])
        return abs(s.multiplier) * max(abs(j.lower), abs(j.upper)) + abs(s.offset)


def _rest(lower: float, upper: float) -> float:
    """A held joint's default: 0, or the nearest limit when 0 is outside them."""
    return float(min(max(0.0, lower), upper))
