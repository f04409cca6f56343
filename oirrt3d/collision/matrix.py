"""A self-collision matrix for a robot that comes without one, as MoveIt's Setup Assistant
computes it, written as an SRDF (``oirrt3d srdf``).

Every pair of links that have collision geometry gets a reason to be left out of self-collision
checks, or none:

* ``Adjacent``: joined by a joint (links without geometry are passed through, so their
  neighbours count as joined). The checker leaves these out anyway.
* ``Default``: touching at the default state (each joint at 0, or its limits' middle where 0
  is outside them).
* ``Always``: touching in more than ``always_fraction`` of a round of 200 random states (rounds
  repeat until one adds nothing). Such pairs overlap by construction (a link built into another),
  and testing them would make most states invalid.
* ``Never``: touching in none of ``samples`` random states. A sampling claim, not a proof: a pair
  that touches in a fraction ``p`` of the joint space is missed with probability ``(1 - p)**N``
  after ``N`` samples, so with 95 % confidence a ``Never`` pair touches in less than ``3 / N`` of
  it (10 000 samples: 0.03 %). ``never=False`` writes none, and the checker tests those pairs.

Links that no joint of the group moves relative to each other are not written (oirrt3d never
tests them; their relation never changes). States are drawn uniformly within the joint limits.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, replace
from xml.sax.saxutils import quoteattr

import numpy as np

from oirrt3d.collision.arm import ArmChecker
from oirrt3d.robots.arm import build_arm
from oirrt3d.robots.model import RobotModel, Semantics

REASONS = ("Adjacent", "Default", "Always", "Never")
ROUND = 200  # states per round of the "Always" test, as MoveIt's


@dataclass(frozen=True)
class CollisionMatrix:
    """The link pairs to leave out of self-collision checks, each with its reason.

    Attributes
    ----------
    reasons : dict of (str, str) to str
        ``(link1, link2)`` (in name order) to one of :data:`REASONS`.
    joints : tuple of str
        The joints sampled (the group the SRDF writes).
    default : dict of str to float
        The default state's joint values.
    samples : int
        Random states of the ``Never`` test.
    touched : dict of (str, str) to int
        For each pair tested, in how many of those states it touched.
    """

    reasons: dict[tuple[str, str], str]
    joints: tuple[str, ...]
    default: dict[str, float]
    samples: int
    touched: dict[tuple[str, str], int]

    def count(self, reason: str) -> int:
        """How many pairs have ``reason``."""
        return sum(1 for r in self.reasons.values() if r == reason)


def collision_matrix(
    model: RobotModel,
    joints: Sequence[str] | None = None,
    samples: int = 10_000,
    always_fraction: float = 0.95,
    seed: int = 0,
    never: bool = True,
) -> CollisionMatrix:
    """The self-collision matrix of ``model`` (its URDF only; an SRDF it carries is not read),
    sampling ``joints`` (default every moving joint; see the module docstring).

    Raises ``ValueError`` for ``samples < 1`` or ``always_fraction`` outside ``(0, 1]``.
    """
    if not isinstance(samples, int) or samples < 1:
        raise ValueError(f"samples: expected a whole number >= 1, got {samples!r}")
    if not 0.0 < always_fraction <= 1.0:
        raise ValueError(f"always_fraction: expected a number in (0, 1], got {always_fraction!r}")
    bare = replace(model, semantics=Semantics())
    arm = build_arm(bare, None if joints is None else list(joints))
    checker = ArmChecker(arm, [])
    lower, upper = arm.space.lower, arm.space.upper
    default = np.where((lower <= 0) & (upper >= 0), 0.0, 0.5 * (lower + upper))
    reasons: dict[tuple[str, str], str] = {}
    for pair in _adjacent(model):
        reasons.setdefault(pair, "Adjacent")
    for pair in _pairs(checker.contacts(default)):
        reasons.setdefault(pair, "Default")
    tested = {_key(arm.link_names[arm.parts[i].link], arm.link_names[arm.parts[j].link]) for i, j in arm.self_pairs}
    rng = np.random.default_rng(seed)
    while True:  # rounds of the "Always" test, until one adds nothing
        counts = _touch_counts(checker, rng.uniform(lower, upper, (ROUND, len(lower))))
        new = [p for p, c in counts.items() if c > math.floor(ROUND * always_fraction) and p not in reasons]
        for pair in new:
            reasons[pair] = "Always"
        if not new:
            break
    touched = _touch_counts(checker, rng.uniform(lower, upper, (samples, len(lower))))
    if never:
        for pair in sorted(tested):
            if pair not in reasons and touched.get(pair, 0) == 0:
                reasons[pair] = "Never"
    touched = {p: touched.get(p, 0) for p in sorted(tested)}
    values = dict(zip(arm.joint_names, default.tolist(), strict=True))
    return CollisionMatrix(dict(sorted(reasons.items())), arm.joint_names, values, samples, touched)


def srdf_text(model: RobotModel, matrix: CollisionMatrix, group: str = "all") -> str:
    """An SRDF for ``model``: one group of ``matrix.joints`` named ``group``, its ``default``
    group state and the matrix's ``disable_collisions``.
    """
    lines = ['<?xml version="1.0"?>', f"<robot name={quoteattr(model.name)}>"]
    lines.append(f"  <group name={quoteattr(group)}>")
    lines += [f"    <joint name={quoteattr(j)}/>" for j in matrix.joints]
    lines.append("  </group>")
    lines.append(f'  <group_state name="default" group={quoteattr(group)}>')
    lines += [f'    <joint name={quoteattr(j)} value="{v!r}"/>' for j, v in matrix.default.items()]
    lines.append("  </group_state>")
    for (a, b), reason in matrix.reasons.items():
        lines.append(f"  <disable_collisions link1={quoteattr(a)} link2={quoteattr(b)} reason={quoteattr(reason)}/>")
    lines.append("</robot>")
    return "\n".join(lines) + "\n"


def _key(a: str, b: str) -> tuple[str, str]:
    return (a, b) if a <= b else (b, a)


def _pairs(contacts: Sequence[tuple[str, str | int]]) -> set[tuple[str, str]]:
    return {_key(a, b) for a, b in contacts if isinstance(b, str)}


def _touch_counts(checker, states: np.ndarray) -> dict[tuple[str, str], int]:
    """In how many of ``states`` each pair of links touches."""
    counts: dict[tuple[str, str], int] = {}
    for q in states:
        for pair in _pairs(checker.contacts(q)):
            counts[pair] = counts.get(pair, 0) + 1
    return counts


def _adjacent(model: RobotModel) -> set[tuple[str, str]]:
    """Pairs of links with geometry joined by a joint, passing through links without geometry."""
    neighbours: dict[str, set[str]] = {name: set() for name in model.links}
    for j in model.joints:
        neighbours[j.parent].add(j.child)
        neighbours[j.child].add(j.parent)
    out = set()
    for name, link in model.links.items():
        if not link.geometries:
            continue
        seen, frontier = {name}, list(neighbours[name])
        while frontier:
            other = frontier.pop()
            if other in seen:
                continue
            seen.add(other)
            if model.links[other].geometries:
                out.add(_key(name, other))
            else:
                frontier += list(neighbours[other])
    return out
