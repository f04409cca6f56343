"""Articulated robots: a URDF tree planned in the joint space of one group, optionally on a
planar mobile base.

A state is the group's joint values in group order; with a planar base it starts with the base's
``x, y, yaw`` (an SE(2) part, yaw wrapping). Revolute and prismatic joints are bounded real
coordinates; a continuous joint is an SO(2) coordinate (it wraps). Every other joint is held at a
fixed value and mimic joints follow their leaders.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field, replace
from functools import cached_property
from typing import Any

import numpy as np
import trimesh

from oirrt3d.robot import placed
from oirrt3d.robots.kinematics import Kinematics
from oirrt3d.robots.model import HELD, Geometry, RobotFileError, RobotModel, with_held
from oirrt3d.space import CompoundSpace, ConfigurationSpace, SO2Space, StateSpace

BASES = ("fixed", "planar")
"""How the root link is placed: at the fixed ``base`` pose, or by ``x, y, yaw`` at the start of
the state (on the plane of the base pose)."""


@dataclass(frozen=True, eq=False)
class Part:
    """One collision shape of the robot, as the checks see it.

    Attributes
    ----------
    link : int
        Index into the kinematics' ``link_names``.
    geometry : Geometry
    radius : float
        The largest distance of a point of the shape from its own origin (the centre of the box
        that holds it wherever it is).
    reach : float
        The largest distance of a point of the shape from its link's frame origin.
    """

    link: int
    geometry: Geometry
    radius: float
    reach: float


@dataclass(frozen=True, eq=False)
class _PoseTerms:
    """What :meth:`ArmRobot.pose_bound` needs of the tree, per turning joint ``k`` (a
    planar base's yaw first) and part ``i``.
    """

    child: np.ndarray  # (K,) int: the joint's child link (its origin lies on the axis)
    axis: np.ndarray  # (K, 3): the axis in that link's frame, unit
    coordinate: np.ndarray  # (K,) int: the state coordinate driving it
    multiplier: np.ndarray  # (K,): |mimic multiplier| (1 for the joint itself)
    carried: np.ndarray  # (P, K): 1 where the joint moves the part
    radius: np.ndarray  # (P,): the part's points lie within this of its origin
    growth: np.ndarray  # (P, K, n): how fast the joints below k move the part's points
    sliding: np.ndarray  # (P, n): prismatic joints and a base's x, y move the part by |dq|


class PoseBound:
    """:meth:`ArmRobot.pose_bound` along one segment: what depends on its step alone is worked
    out once, and :meth:`at` adds the levers of each pose.
    """

    def __init__(self, terms: _PoseTerms, step: np.ndarray) -> None:
        self._terms = terms
        self._rate = terms.carried * (terms.multiplier * step[terms.coordinate])  # (P, K)
        self._sliding = terms.sliding @ step
        self._growth = (self._rate * (terms.growth @ step)).sum(axis=1)

    def at(self, links: np.ndarray, centres: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``(A (P,), B (P,))`` at the pose of ``links (L, 4, 4)`` with the parts' origins at
        ``centres (P, 3)``.
        """
        t = self._terms
        axes = np.einsum("kij,kj->ki", links[t.child, :3, :3], t.axis)
        offsets = centres[:, None, :] - links[t.child, :3, 3][None]  # (P, K, 3)
        along = np.einsum("pki,ki->pk", offsets, axes)
        # the distance from each axis: |offset x axis|, with a unit axis
        lever = np.sqrt(np.maximum(np.einsum("pki,pki->pk", offsets, offsets) - along * along, 0.0))
        return (self._rate * (lever + t.radius[:, None])).sum(axis=1) + self._sliding, self._growth


def _shape_radius(g: Geometry) -> float:
    """The largest distance of a point of the exact shape from its origin."""
    if g.kind == "box":
        return 0.5 * float(np.linalg.norm(g.size))
    if g.kind == "sphere":
        return float(g.size[0])
    if g.kind == "cylinder":
        return float(math.hypot(g.size[0], 0.5 * g.size[1]))
    return float(np.linalg.norm(g.mesh.vertices, axis=1).max())


@dataclass(frozen=True, eq=False)
class ArmRobot:
    """A robot tree from a URDF, planned in a group's joint space.

    Attributes
    ----------
    model : RobotModel
    kinematics : Kinematics
    space : StateSpace
    base : {"fixed", "planar"}
    base_pose : (4, 4) float
        The root's pose (fixed base), or the plane and height the planar base moves on.
    parts : tuple of Part
        Every collision shape, link by link.
    self_pairs : (p, 2) int
        Pairs of :attr:`parts` tested for self-collision.
    self_pairs_from : str
        Which rules left pairs out, in words: links joined by a joint always (as MoveIt and
        MPlib skip them), then the SRDF's ``disable_collisions`` and the scene's ``disable``
        where given (``"adjacent links, 97 SRDF pairs"``).
    pair_motion : (p, n) float
        The same for the distance between the two parts of each self pair: only the joints
        between the pair's links and their common ancestor count.
    reach : float
        How far a point of the robot can be from the root link's origin.
    recipe : mapping
        What :func:`build_arm` was given (the model without held objects), for :func:`holding`.
    held : tuple of Held
        The objects it holds, each a link of its own (``held:name``) among ``parts``.
    motion : (P, n) float
        :meth:`motion_bound`'s coefficients: no point of part ``i`` moves further than
        ``motion[i] @ |dq|`` along a straight step ``dq`` (the chart's: the short arc for
        wrapping coordinates).
    """

    model: RobotModel
    kinematics: Kinematics
    space: StateSpace
    base: str
    base_pose: np.ndarray
    parts: tuple[Part, ...]
    self_pairs: np.ndarray
    self_pairs_from: str
    motion: np.ndarray
    pair_motion: np.ndarray
    reach: float
    recipe: Mapping[str, Any] = field(default_factory=dict, repr=False)
    held: tuple[Held, ...] = ()

    @property
    def dofs(self) -> str:
        """``"joints"``, or ``"planar+joints"`` on a planar base: the kind of state."""
        return "joints" if self.base == "fixed" else "planar+joints"

    @property
    def dimension(self) -> int:
        """Coordinates of a state, n."""
        return self.space.dimension

    @property
    def joint_names(self) -> tuple[str, ...]:
        """The planned joints, in state order (after the base's three coordinates)."""
        return self.kinematics.group

    @property
    def coordinate_names(self) -> tuple[str, ...]:
        """Every state coordinate's name: the base's ``x, y, yaw`` if any, then the joints."""
        return (("x", "y", "yaw") if self.base == "planar" else ()) + self.joint_names

    @property
    def velocity_limits(self) -> np.ndarray:
        """Each coordinate's URDF ``<limit velocity>`` ``(n,)`` (inf for the base's and where the
        URDF gives none).
        """
        by_name = {j.name: j.velocity for j in self.model.joints}
        base = (math.inf,) * 3 if self.base == "planar" else ()
        return np.array([*base, *(by_name[name] for name in self.joint_names)], dtype=float)

    @property
    def link_names(self) -> tuple[str, ...]:
        """Every link, the root first (the order of :meth:`link_pose_array`)."""
        return self.kinematics.link_names

    def _joints(self, qs: np.ndarray) -> np.ndarray:
        return qs[:, 3:] if self.base == "planar" else qs

    def _bases(self, qs: np.ndarray) -> np.ndarray | None:
        if self.base != "planar":
            return None
        c, s = np.cos(qs[:, 2]), np.sin(qs[:, 2])
        B = np.zeros((len(qs), 4, 4))
        B[:, 0, 0], B[:, 0, 1], B[:, 1, 0], B[:, 1, 1] = c, -s, s, c
        B[:, 2, 2] = B[:, 3, 3] = 1.0
        B[:, 0, 3], B[:, 1, 3] = qs[:, 0], qs[:, 1]
        return self.base_pose @ B

    def link_pose_array(self, qs: np.ndarray) -> np.ndarray:
        """World pose of every link: ``(m, n) -> (m, L, 4, 4)``, ``(n,) -> (L, 4, 4)``."""
        qs = np.asarray(qs, dtype=float)
        single = qs.ndim == 1
        qs = np.atleast_2d(qs)
        T = self.kinematics.link_poses(self._joints(qs), self._bases(qs))
        return T[0] if single else T

    def link_poses(self, q) -> dict[str, np.ndarray]:
        """Link name -> world pose ``(4, 4)`` at the state ``q``."""
        T = self.link_pose_array(self.space.check(q, "q"))
        return dict(zip(self.link_names, T, strict=True))

    def part_poses(self, q: np.ndarray) -> np.ndarray:
        """World pose of each part's shape at ``q``: ``(P, 4, 4)``."""
        return self.parts_at(self.link_pose_array(q))

    def parts_at(self, links: np.ndarray) -> np.ndarray:
        """World pose of each part's shape ``(P, 4, 4)`` from the links' poses ``(L, 4, 4)``."""
        return np.matmul(links[self.part_links], self.part_origins)

    @cached_property
    def part_links(self) -> np.ndarray:
        """``(P,) int``: each part's link."""
        return np.array([p.link for p in self.parts], dtype=int)

    @cached_property
    def part_origins(self) -> np.ndarray:
        """``(P, 4, 4)``: each part's pose in its link's frame."""
        return np.array([p.geometry.origin for p in self.parts]).reshape(-1, 4, 4)

    def translation(self, qs: np.ndarray) -> np.ndarray:
        """Where the last link of the group's chain is, per state: ``(m, n) -> (m, 3)`` (what a
        picture of a path draws).
        """
        T = self.link_pose_array(np.atleast_2d(qs))
        return T[:, self.tool_link, :3, 3]

    @property
    def tool_link(self) -> int:
        """The link drawn as the path's trace: the deepest link moved by the group's last joint."""
        return self.kinematics.tool_link

    def point_jacobian(self, q: np.ndarray, link: int, point: np.ndarray) -> np.ndarray:
        """``(3, n)``: how the world point ``point`` fixed to link ``link`` moves per unit of each
        state coordinate at ``q`` (a planar base's ``x, y`` slide it along the base plane's
        axes and its yaw turns it about the plane's normal through the root).
        """
        q = np.asarray(q, dtype=float)
        bases = self._bases(q[None])
        base = None if bases is None else bases[0]
        J = self.kinematics.jacobian(self._joints(q[None])[0], link, point, base)
        if base is None:
            return J
        R = self.base_pose[:3, :3]
        yaw = np.cross(R[:, 2], point - base[:3, 3])
        return np.hstack([R[:, :1], R[:, 1:2], yaw[:, None], J])

    def frame_jacobians(self, qs: np.ndarray, link: int) -> tuple[np.ndarray, np.ndarray]:
        """At each state of ``qs (m, n)``: link ``link``'s world pose ``(m, 4, 4)`` and its frame
        Jacobian ``(m, 6, n)`` per state coordinate, rows 0-2 its origin's velocity and 3-5 its
        angular velocity (a planar base's ``x, y`` slide it, its yaw turns it about the plane's
        normal).
        """
        qs = np.atleast_2d(np.asarray(qs, dtype=float))
        bases = self._bases(qs)
        poses, J = self.kinematics.frame_jacobians(self._joints(qs), link, bases)
        if bases is None:
            return poses, J
        R = self.base_pose[:3, :3]
        base = np.zeros((len(qs), 6, 3))
        base[:, :3, 0], base[:, :3, 1] = R[:, 0], R[:, 1]
        base[:, :3, 2] = np.cross(R[:, 2], poses[:, :3, 3] - bases[:, :3, 3])
        base[:, 3:, 2] = R[:, 2]
        return poses, np.concatenate([base, J], axis=2)

    def motion_bound(self, a: np.ndarray, b: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Along the segment ``a -> b``: how far each part can move at most ``(P,)``, and how much
        the distance within each self pair can change at most ``(p,)``.
        """
        step = np.abs(self.space.log(a, b))
        return self.motion @ step, self.pair_motion @ step

    def pose_bound(self, step: np.ndarray) -> PoseBound:
        """A bound from the pose at a state on a segment, for the segment's ``step (n,)``
        (``|log(a, b)|``): :meth:`PoseBound.at` a state's pose gives ``A, B (P,)`` such that over
        a further fraction ``h`` of the segment no point of part ``i`` moves further than
        ``A[i] h + B[i] h^2 / 2``.

        A point turns about each joint's axis at its distance from that axis, which at this pose
        is at most the part's centre's distance plus its radius (``A``); the joints below can
        carry the part away from the axis no faster than their own :attr:`motion` coefficients
        allow (``B``). Tighter than :meth:`motion_bound` wherever the arm is not stretched out
        from a joint's axis.
        """
        return PoseBound(self._pose_terms, step)

    @cached_property
    def _pose_terms(self) -> _PoseTerms:
        kin, parts, n = self.kinematics, self.parts, self.dimension
        offset = 3 if self.base == "planar" else 0
        turning = [(c, a, j + offset, m) for c, a, j, m in kin.turning_joints()]
        if self.base == "planar":  # the yaw turns everything about the root's z axis
            turning.insert(0, (0, np.array([0.0, 0.0, 1.0]), 2, 1.0))
        child = np.array([t[0] for t in turning], dtype=int)
        carried = np.array([[c == 0 or kin.carries(c, p.link) for c in child] for p in parts], dtype=float)
        growth = np.zeros((len(parts), len(turning), n))
        sliding = np.zeros((len(parts), n))
        if self.base == "planar":
            sliding[:, :2] = 1.0
        for i, p in enumerate(parts):
            for k, c in enumerate(child):
                if carried[i, k]:
                    growth[i, k, offset:] = kin.relative_coefficients_to(p.link, p.reach, int(c))
            for c, j, m in kin.sliding_joints():
                if kin.carries(c, p.link):
                    sliding[i, j + offset] += m
        axes = np.array([t[1] for t in turning], dtype=float).reshape(-1, 3)
        return _PoseTerms(
            child=child,
            axis=axes / np.linalg.norm(axes, axis=1, keepdims=True),
            coordinate=np.array([t[2] for t in turning], dtype=int),
            multiplier=np.array([t[3] for t in turning], dtype=float),
            carried=carried.reshape(len(parts), len(turning)),
            radius=np.array([p.radius for p in parts]),
            growth=growth,
            sliding=sliding,
        )

    def reach_box(self) -> tuple[np.ndarray, np.ndarray]:
        """A box of the world that holds the robot at every state: ``(lo (3,), hi (3,))``."""
        base = self.base_pose[:3, 3]
        lo, hi = base - self.reach, base + self.reach
        if self.base == "planar":
            corners = np.array([[*self.space.lower[:2], 0.0], [*self.space.upper[:2], 0.0]])
            world = corners @ self.base_pose[:3, :3].T + base
            lo, hi = np.minimum(lo, world.min(axis=0) - self.reach), np.maximum(hi, world.max(axis=0) + self.reach)
        return lo, hi

    def body_meshes(self) -> tuple[trimesh.Trimesh, ...]:
        """Every part's shape in its own frame, for drawing (:meth:`body_poses` places them)."""
        return tuple(part.geometry.mesh for part in self.parts)

    def body_poses(self, q: np.ndarray) -> np.ndarray:
        """World pose of each of :meth:`body_meshes` at ``q``: ``(P, 4, 4)``."""
        return self.part_poses(q)

    def world_mesh(self, q: np.ndarray) -> trimesh.Trimesh:
        """Every part placed at ``q``, as one mesh (for pictures)."""
        return placed(self.body_meshes(), self.body_poses(q))

    def describe(self) -> str:
        """One line about the robot, for summaries."""
        base = "" if self.base == "fixed" else ", planar base"
        return (
            f"urdf {self.model.name}: {len(self.joint_names)} joints{base}, {len(self.link_names)} links, "
            f"{len(self.parts)} collision shapes, {len(self.self_pairs)} self-collision pairs ({self.self_pairs_from})"
        )


def joint_space(
    model: RobotModel, group: Sequence[str], base: str = "fixed", base_bounds=None, weights=None
) -> StateSpace:
    """The state space of ``group``: runs of bounded joints as real boxes, each continuous joint
    an SO(2) part, in group order; a planar base puts SE(2)'s ``x, y`` box and yaw first.
    ``weights`` (one per coordinate, default ones) weigh the metric.
    """
    n = len(group) + (3 if base == "planar" else 0)
    w = np.ones(n) if weights is None else np.asarray(weights, dtype=float)
    if w.shape != (n,):
        raise ValueError(f"weights: expected {n} numbers, got {w.size}")
    parts: list[StateSpace] = []
    run: list[int] = []
    lower = [model.joint(g).lower for g in group]
    upper = [model.joint(g).upper for g in group]
    first = n - len(group)

    def close_run() -> None:
        if run:
            parts.append(
                ConfigurationSpace([lower[i] for i in run], [upper[i] for i in run], w[[first + i for i in run]])
            )
            run.clear()

    if base == "planar":
        lo, hi = base_bounds
        parts += [ConfigurationSpace(lo, hi, w[:2]), SO2Space(float(w[2]))]
    for i, name in enumerate(group):
        if model.joint(name).kind == "continuous":
            close_run()
            parts.append(SO2Space(float(w[first + i])))
        else:
            run.append(i)
    close_run()
    if len(parts) == 1 and isinstance(parts[0], ConfigurationSpace):
        return parts[0]
    return CompoundSpace(parts)


def build_arm(
    model: RobotModel,
    group: str | Sequence[str] | None = None,
    fixed: Mapping[str, float] | None = None,
    base_pose: np.ndarray | None = None,
    base: str = "fixed",
    base_bounds: tuple[Sequence[float], Sequence[float]] | None = None,
    weights: Sequence[float] | None = None,
    disable: Sequence[Sequence[str]] = (),
) -> ArmRobot:
    """An :class:`ArmRobot` for a planning group of ``model``.

    Parameters
    ----------
    model : RobotModel
    group : str or sequence of str, optional
        An SRDF group's name or a list of joint names; default every revolute, continuous and
        prismatic joint that mimics no other and is not locked (``lower == upper``: held at that
        value), in tree order.
    fixed : mapping of str to float, optional
        Values of the joints outside the group (default the SRDF's group state ``"default"``
        where it has one, else 0 or the nearest limit).
    base_pose : (4, 4) float, optional
        Where the root link is (fixed base) or the frame the planar base moves in.
    base : {"fixed", "planar"}
    base_bounds : ((2,), (2,)), optional
        The planar base's ``x, y`` bounds (required for a planar base).
    weights : (n,) float, optional
        The metric's weight on each state coordinate (default ones).
    disable : sequence of (str, str)
        Link pairs not to test for self-collision, besides links joined by a joint and the
        SRDF's ``disable_collisions``.

    Raises :class:`~oirrt3d.robots.model.RobotFileError` (a ``ValueError``) naming an unknown
    group or joint, a fixed joint in the group, or a joint listed twice.
    """
    if base not in BASES:
        raise ValueError(f"base: expected one of {BASES}, got {base!r}")
    names = _group_joints(model, group)
    held = _held_values(model, names, fixed)
    if base == "planar" and base_bounds is None:
        raise ValueError("base_bounds: a planar base needs its x, y bounds")
    kin = Kinematics(model, names, held, np.eye(4) if base_pose is None else base_pose)
    space = joint_space(model, names, base, base_bounds, weights)
    parts = []
    for i, link_name in enumerate(kin.link_names):
        for g in model.links[link_name].geometries:
            r = _shape_radius(g) + g.padding  # the shape as given lies within its padding
            parts.append(Part(i, g, r, r + float(np.linalg.norm(g.origin[:3, 3]))))
    link_reach = _by_link(parts, np.array([p.reach for p in parts]), len(kin.link_names))
    joint_coeffs, base_reach = kin.motion_coefficients(link_reach)
    if base == "planar":
        # x, y move every point by |dxy| <= |dx| + |dy|; yaw turns it about the base's z axis
        # through the base origin, no further than its distance from that origin.
        base_coeffs = np.column_stack([np.ones(len(link_reach)), np.ones(len(link_reach)), base_reach])
        joint_coeffs = np.hstack([base_coeffs, joint_coeffs])
    motion = np.array([joint_coeffs[p.link] for p in parts]).reshape(len(parts), space.dimension)
    pairs, origin = _self_pairs(model, kin, parts, _link_pairs(model, disable))
    pair_motion = np.array(
        [kin.relative_coefficients(link_reach, parts[i].link, parts[j].link) for i, j in pairs.tolist()]
    ).reshape(len(pairs), len(names))  # fmt: skip
    if base == "planar":  # the base moves both links alike
        pair_motion = np.hstack([np.zeros((len(pairs), 3)), pair_motion])
    reach = float(max((base_reach[p.link] for p in parts), default=0.0))
    recipe = {"model": model, "group": names, "fixed": fixed, "base_pose": base_pose, "base": base,
              "base_bounds": base_bounds, "weights": weights, "disable": tuple(disable)}  # fmt: skip
    return ArmRobot(model, kin, space, base, kin.base, tuple(parts), pairs, origin, motion, pair_motion, reach,
                    recipe)  # fmt: skip


@dataclass(frozen=True, eq=False)
class Held:
    """An object a robot holds (MoveIt's attached collision object).

    Attributes
    ----------
    name : str
    link : str
        The link it moves with.
    geometries : tuple of Geometry
        Its shapes, their origins in ``link``'s frame.
    touch_links : tuple of str
        Links it may touch (a gripper's fingers); ``link`` always may.
    """

    name: str
    link: str
    geometries: tuple[Geometry, ...]
    touch_links: tuple[str, ...] = ()


def holding(arm: ArmRobot, held: Sequence[Held]) -> ArmRobot:
    """``arm`` holding exactly ``held`` (none: as built): each object a link fixed to its link
    (:func:`~oirrt3d.robots.model.with_held`), checked against the world like any link and
    against the other links but its own and its touch links; the same group, base and weights.
    """
    recipe = dict(arm.recipe)
    bare = recipe.pop("model")
    for h in held:
        for link in (h.link, *h.touch_links):
            if link not in bare.links:
                raise RobotFileError(f"{h.name}: link {link!r} is not a link of {bare.name}")
    model = with_held(bare, [(h.name, h.link, h.geometries) for h in held])
    touching = [(HELD + h.name, link) for h in held for link in h.touch_links]
    built = build_arm(model, **{**recipe, "disable": (*recipe["disable"], *touching)})
    return replace(built, recipe={**built.recipe, "model": bare, "disable": recipe["disable"]}, held=tuple(held))


def _link_pairs(model: RobotModel, pairs: Sequence[Sequence[str]]) -> frozenset[frozenset[str]]:
    """``pairs`` of link names, checked against the model (``disable`` of :func:`build_arm`)."""
    out = set()
    for pair in pairs:
        if isinstance(pair, str) or len(pair) != 2 or not all(isinstance(x, str) for x in pair):
            raise RobotFileError(f"{model.source}: disable: expected pairs of link names, got {pair!r}")
        for link in pair:
            if link not in model.links:
                raise RobotFileError(f"{model.source}: disable: link {link!r} is not in the URDF")
        out.add(frozenset(pair))
    return frozenset(out)


def _locked(joint) -> bool:
    """A revolute or prismatic joint whose limits allow one value only (common in published
    URDFs for a joint held still).
    """
    return joint.kind in ("revolute", "prismatic") and joint.lower == joint.upper


def _group_joints(model: RobotModel, group: str | Sequence[str] | None) -> tuple[str, ...]:
    """The planned joints of ``group`` (see :func:`build_arm`), checked against the model."""
    source, sem = model.source, model.semantics
    if group is None:  # a locked joint (lower == upper) is held at its one value
        names = tuple(j.name for j in model.joints if j.kind != "fixed" and j.mimic is None and not _locked(j))
    elif isinstance(group, str):
        if group in sem.bad_groups:
            raise RobotFileError(f"{source}: group {group!r} cannot be used: {sem.bad_groups[group]}")
        if group not in sem.groups:
            known = ", ".join(sem.groups) or "none: no SRDF given"
            raise RobotFileError(f"{source}: group {group!r} is not an SRDF group (groups: {known})")
        names = tuple(n for n in sem.groups[group] if model.joint(n).kind != "fixed" and model.joint(n).mimic is None)
    else:
        names = tuple(group)
    known_joints = set(model.joint_names)
    for n in names:
        if n not in known_joints:
            raise RobotFileError(f"{source}: group: joint {n!r} is not in the URDF")
        if model.joint(n).kind == "fixed":
            raise RobotFileError(f"{source}: group: joint {n!r} is fixed and cannot be planned")
        if model.joint(n).mimic is not None:
            raise RobotFileError(f"{source}: group: joint {n!r} mimics another joint and cannot be planned")
        if _locked(model.joint(n)):
            j = model.joint(n)
            raise RobotFileError(
                f"{source}: group: joint {n!r} is locked (limit lower = upper = {j.lower:g}) and cannot be planned;"
                " leave it out of the group, where it is held at that value"
            )
    if len(set(names)) != len(names):
        raise RobotFileError(f"{source}: group: a joint is listed twice in {list(names)}")
    if not names:
        raise RobotFileError(f"{source}: group: no joints to plan")
    return names


def _held_values(model: RobotModel, group: Sequence[str], fixed: Mapping[str, float] | None) -> dict[str, float]:
    """Values of the joints outside the group: the SRDF's "default" group state, then ``fixed``."""
    source = model.source
    held = dict(model.semantics.group_states.get("default", {}))
    known_joints = set(model.joint_names)
    for n, v in (fixed or {}).items():
        if n not in known_joints:
            raise RobotFileError(f"{source}: fixed: joint {n!r} is not in the URDF")
        if n in group:
            raise RobotFileError(f"{source}: fixed: joint {n!r} is in the planning group")
        j = model.joint(n)
        if j.kind != "continuous" and not j.lower - 1e-12 <= v <= j.upper + 1e-12:
            raise RobotFileError(f"{source}: fixed: joint {n} = {v} is outside its limits {j.lower} .. {j.upper}")
        held[n] = float(v)
    return held


def _by_link(parts: Sequence[Part], reach: np.ndarray, links: int) -> np.ndarray:
    """Each link's largest part reach ``(L,)`` (0 for a link without parts)."""
    out = np.zeros(links)
    for p, r in zip(parts, reach, strict=True):
        out[p.link] = max(out[p.link], r)
    return out


def _self_pairs(
    model: RobotModel, kin: Kinematics, parts: Sequence[Part], disable: frozenset[frozenset[str]] = frozenset()
) -> tuple[np.ndarray, str]:
    """Part pairs to test for self-collision, and in words which rules left pairs out: links
    joined by a joint never (they touch at the joint), nor the SRDF's disabled pairs, nor
    ``disable`` (the scene's), nor links that cannot move relative to each other.
    """
    adjacent = {frozenset((j.parent, j.child)) for j in model.joints}
    srdf = model.semantics.disabled
    left_out = adjacent | srdf | disable
    movers = kin.moving_joints_above()
    names = kin.link_names
    pairs = []
    for a in range(len(parts)):
        for b in range(a + 1, len(parts)):
            la, lb = parts[a].link, parts[b].link
            if la == lb or frozenset((names[la], names[lb])) in left_out or movers[la] == movers[lb]:
                continue
            pairs.append((a, b))
    rules = ["adjacent links"]
    if srdf:
        rules.append(f"{len(srdf)} SRDF pairs")
    if disable:
        rules.append(f"{len(disable)} scene pairs")
    return np.array(pairs, dtype=int).reshape(-1, 2), ", ".join(rules)
