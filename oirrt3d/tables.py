"""Reading the tables of a TOML scene file: typed values with errors that name the file and the
field, shared by the scene reader and each robot kind's own table.

Unknown keys are errors, not warnings: a misspelt ``postion`` that silently put an obstacle at
the origin would be worse.
"""

from __future__ import annotations

import math
import tomllib
from pathlib import Path
from typing import Any

import numpy as np
import trimesh

from oirrt3d.files import InputTooLarge, note_read, read_text_limited
from oirrt3d.meshes import MeshFileError, read_mesh
from oirrt3d.space import StateSpace
from oirrt3d.trajectory import limit_vector, norm_limits

TOP_KEYS = {"name", "description", "robot", "space", "problem", "obstacles", "attached", "limits"}
PROBLEM_KEYS = {"start", "goal", "goal_tolerance"}
SPACE_KEYS = {"lower", "upper", "weights"}
RIGID_LIMITS = ("linear_velocity", "linear_acceleration", "angular_velocity", "angular_acceleration")
DEFAULT_LIMITS = ("default_velocity", "default_acceleration")
LIMIT_KEYS = {"velocity", "acceleration", *RIGID_LIMITS, *DEFAULT_LIMITS}


class SceneError(ValueError):
    """A scene file that cannot be loaded; the message names the file and the field."""


def fmt(v: Any) -> str:
    """A vector for messages: ``[1, 2.5, 3]``."""
    return "[" + ", ".join(f"{x:.4g}" for x in v) + "]"


class TableReader:
    """Typed access to one TOML table, with errors that name the file and the field.

    Parameters
    ----------
    path : Path
        The scene file (for messages).
    table : dict
    prefix : str
        The table's dotted name (``"robot"``, ``"obstacles[2]"``; empty for the top level).
    allowed : set of str
        Its keys; any other is refused.
    """

    def __init__(self, path: Path, table: Any, prefix: str, allowed: set[str]) -> None:
        if not isinstance(table, dict):
            raise SceneError(f"{path}: {prefix}: expected a table")
        self.path, self.table, self.prefix = path, table, prefix
        unknown = sorted(set(table) - allowed)
        if unknown:
            raise self.error(unknown[0], f"unknown key (expected one of {', '.join(sorted(allowed))})")

    def error(self, key: str, message: str) -> SceneError:
        """A :class:`SceneError` about ``key`` of this table."""
        field = f"{self.prefix}.{key}" if self.prefix else key
        return SceneError(f"{self.path}: {field}: {message}")

    def sub(self, key: str, allowed: set[str], required: bool = True) -> TableReader:
        """The table under ``key`` (empty when absent and not ``required``)."""
        table = self.required(key) if required else self.table.get(key, {})
        return TableReader(self.path, table, f"{self.prefix}.{key}" if self.prefix else key, allowed)

    def has(self, key: str) -> bool:
        """Is ``key`` given?"""
        return key in self.table

    def required(self, key: str) -> Any:
        """The value of ``key``, which must be given."""
        if key not in self.table:
            raise self.error(key, "missing required key")
        return self.table[key]

    def string(self, key: str, default: str | None = None, choices=None) -> str:
        """A string (one of ``choices`` when given)."""
        value = self.table.get(key, default) if default is not None else self.required(key)
        if not isinstance(value, str):
            raise self.error(key, f"expected a string, got {value!r}")
        if choices is not None and value not in choices:
            raise self.error(key, f"expected one of {', '.join(map(repr, choices))}, got {value!r}")
        return value

    def number(
        self, key: str, default: float | None = None, positive: bool = False, minimum: float | None = None
    ) -> float:
        """A finite number."""
        value = self.table.get(key, default) if default is not None else self.required(key)
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
            raise self.error(key, f"expected a finite number, got {value!r}")
        if positive and value <= 0:
            raise self.error(key, f"expected a positive number, got {value!r}")
        if minimum is not None and value < minimum:
            raise self.error(key, f"expected a number >= {minimum}, got {value!r}")
        return float(value)

    def vector(self, key: str, n: int | tuple[int, ...], default=None, positive: bool = False) -> np.ndarray:
        """A list of ``n`` numbers (``n`` a tuple: of any of those lengths)."""
        value = self.table.get(key, default) if default is not None else self.required(key)
        lengths = n if isinstance(n, tuple) else (n,)
        count = " or ".join(map(str, lengths))
        if not isinstance(value, list) or len(value) not in lengths:
            raise self.error(key, f"expected a list of {count} numbers, got {value!r}")
        for v in value:
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
                raise self.error(key, f"expected {count} finite numbers, got {value!r}")
        arr = np.array(value, dtype=float)
        if positive and np.any(arr <= 0):
            raise self.error(key, f"expected {count} positive numbers, got {value!r}")
        return arr

    def boolean(self, key: str, default: bool) -> bool:
        """``true`` or ``false``."""
        value = self.table.get(key, default)
        if not isinstance(value, bool):
            raise self.error(key, f"expected true or false, got {value!r}")
        return value


def read_top(path: Path) -> TableReader:
    """The file's top-level table (malformed or unreadable files raise SceneError)."""
    note_read(path)
    try:
        data = tomllib.loads(read_text_limited(path))
    except tomllib.TOMLDecodeError as exc:
        raise SceneError(f"{path}: malformed TOML: {exc}") from None
    except RecursionError:
        raise SceneError(f"{path}: malformed TOML: arrays or tables nested too deeply to read") from None
    except InputTooLarge as exc:
        raise SceneError(str(exc)) from None
    except (OSError, UnicodeDecodeError) as exc:
        raise SceneError(f"{path}: cannot read: {exc}") from None
    return TableReader(path, data, "", TOP_KEYS)


def load_mesh(path: Path, field_name: str, source: Path) -> trimesh.Trimesh:
    """Read any mesh format trimesh knows (COLLADA needs pycollada) as one triangle mesh.

    Errors name the scene file ``source`` and the field that gave the mesh's path.
    """
    if not path.is_file():
        raise SceneError(f"{source}: {field_name}: mesh file {path} does not exist")
    try:
        return read_mesh(path)
    except MeshFileError as exc:
        raise SceneError(f"{source}: {field_name}: {exc}") from None


def read_limits(
    top: TableReader, space: StateSpace, own_velocity: np.ndarray | None, rigid: bool
) -> tuple[np.ndarray | None, np.ndarray | None]:
    """The ``[limits]`` table: per-coordinate ``velocity``/``acceleration`` (a number or d), or
    for a rigid body speed limits ``linear_*``/``angular_*``; the velocity defaults to
    ``own_velocity`` (an arm's URDF limits). ``default_velocity``/``default_acceleration`` (one
    number) fill in every coordinate left without a positive finite limit (a URDF joint with no
    velocity, or velocity 0).
    """
    lim = top.sub("limits", LIMIT_KEYS, required=False)
    d = space.tangent_dimension
    norms = [k for k in RIGID_LIMITS if lim.has(k)]
    if norms and not rigid:
        raise lim.error(norms[0], "only for rigid bodies (an arm's limits are per joint: velocity, acceleration)")
    out: list[np.ndarray | None] = []
    for quantity in ("velocity", "acceleration"):
        keys = [k for k in norms if k.endswith(quantity)]
        if keys and lim.has(quantity):
            raise lim.error(quantity, f"give either {quantity} (per coordinate) or {', '.join(keys)}, not both")
        if lim.has(quantity):
            try:
                out.append(limit_vector(lim.table[quantity], d, quantity))
            except ValueError as exc:
                raise lim.error(quantity, str(exc).split(": ", 1)[1]) from None
        elif keys:  # a group without a limit stays inf: the CLI must give one
            linear, angular = (lim.number(f"{g}_{quantity}", positive=True) if lim.has(f"{g}_{quantity}") else None
                               for g in ("linear", "angular"))  # fmt: skip
            out.append(norm_limits(space, linear, angular, quantity))
        else:
            out.append(own_velocity if quantity == "velocity" else None)
        if lim.has(f"default_{quantity}"):
            fill = lim.number(f"default_{quantity}", positive=True)
            now = np.full(d, np.inf) if out[-1] is None else np.array(out[-1], dtype=float)
            out[-1] = np.where(np.isfinite(now) & (now > 0), now, fill)
    return out[0], out[1]
