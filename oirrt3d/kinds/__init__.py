"""Robot kinds and their registry: each kind of robot in one module, behind one protocol
(:class:`~oirrt3d.kinds.base.RobotKind`).

The scene reader asks the registry which kind reads a ``[robot]`` table, and a scene asks it
for the kind of its robot; nothing else in the package asks which kind a robot is. A new kind is
a module here and one line in :data:`KINDS`.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from oirrt3d.kinds.arm import ArmKind
from oirrt3d.kinds.base import Handle, KindBase, Loaded, RobotKind, WorldChecker
from oirrt3d.kinds.car import CarKind
from oirrt3d.kinds.rigid import RigidKind
from oirrt3d.space import StateSpace
from oirrt3d.tables import TableReader

KINDS: tuple[Any, ...] = (
    ArmKind,
    CarKind,
    RigidKind,
)
"""Every robot kind, most specific first (the first whose model a robot is an instance of, or
that reads a ``[robot]`` table, is its kind)."""


def kind_of(robot: Any, space: StateSpace) -> RobotKind:
    """The kind of ``robot`` (planned in ``space``), wrapping it."""
    for kind in KINDS:
        if isinstance(robot, kind.model):
            return kind(robot, space)
    known = ", ".join(k.model.__name__ for k in KINDS)
    raise TypeError(f"robot: expected one of {known}, got {type(robot).__name__}")


def read_robot(path: Path, top: TableReader) -> Loaded:
    """The robot of a scene file, read by the kind its ``[robot]`` table names (``shape``, and
    for the kinds that share shapes, ``dofs``).
    """
    table = top.required("robot")
    if not isinstance(table, dict):
        raise top.error("robot", "expected a table")
    for kind in KINDS:
        if kind.reads(table):
            return kind.read(path, top)
    rob = TableReader(path, table, "robot", set().union(*(k.table_keys for k in KINDS)))
    shapes = tuple(dict.fromkeys(s for k in KINDS for s in k.shapes))
    shape = rob.string("shape", choices=shapes)
    dofs = rob.string("dofs", choices=tuple(d for k in KINDS for d in k.dofs_values))
    raise rob.error("dofs", f"{dofs!r} does not go with shape {shape!r}")


def robot_label(table: dict) -> str:
    """A ``[robot]`` table in a word or two, without reading its files (``"se3"``, ``"urdf
    panda.urdf"``; ``"?"`` for a table no kind reads).
    """
    kind = next((k for k in KINDS if k.reads(table)), None)
    return "?" if kind is None else kind.label(table)


__all__ = ["KINDS", "Handle", "KindBase", "Loaded", "RobotKind", "kind_of", "read_robot", "robot_label", "WorldChecker"]
