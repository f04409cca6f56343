"""Benchmark configuration files (TOML).

```toml
name = "smoke"
time_limit = 1.0                 # seconds per run
runs = 3                         # runs per planner and scene
seed = 1                         # base seed
progress_interval = 0.05         # seconds between cost samples
scenes = ["forest", "path/to/scene.toml", "path/to/Easy.cfg"]   # shipped names or paths (relative to this file)
                                 # each scene is labelled by its own name key (else its file's stem)
[[moveit]]                       # optional, repeatable: a folder of MoveIt problems
robot = "panda.toml"             # the scene file that gives the robot (and any obstacles of its own)
problems = "problems/cage_panda" # sceneNNNN.yaml (or .scene) and requestNNNN.yaml, paired by number
label = "cage"                   # optional: problems are labelled "cage/0001" ... (default: the folder's name)
first = 10                       # optional: only the first 10 problems (in number order)
[[planners]]
planner = "ib-rrt"               # ours: ib-rrt | ikn-rrt | i-rrt-star ...
optimiser = "shortcut"           # optional
name = "RS OIB-RRT"              # optional display name
options = { step_size = 0.5 }    # optional planner options
optimiser_options = {}           # optional optimiser options
[[planners]]
planner = "ompl:InformedRRTstar" # ... or an OMPL planner class
options = { range = 0.0 }        # optional: OMPL setters (range, goal_bias, rewire_factor, ...)
simplify = true                  # optional: OMPL's PathSimplifier afterwards (default: RRTConnect only)
```
"""

from __future__ import annotations

import hashlib
import json
import math
import re
import tomllib
import zlib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from oirrt3d.benchmark.database import RESOLVED
from oirrt3d.loader import MOVEIT_JOIN, moveit_reference, resolve_scene, scene_name
from oirrt3d.optimisers import OPTIMISERS
from oirrt3d.planners import PLANNERS
from oirrt3d.scene import SceneError

OMPL_PLANNERS = ("InformedRRTstar", "RRTstar", "BITstar", "AORRTC", "RRTConnect", "RRT", "SORRTstar", "PRMstar", "FMT")
"""OMPL planner classes the harness runs (those OMPL 2.0.1's Python bindings expose)."""


class ConfigError(ValueError):
    """A benchmark file that cannot be used; the message names the file and the field."""


@dataclass(frozen=True)
class PlannerEntry:
    """One planner configuration of a benchmark.

    Attributes
    ----------
    planner : str
        ``"ib-rrt"`` ... or ``"ompl:<Class>"``.
    optimiser : str or None
    name : str
        Display name, unique within the benchmark.
    options, optimiser_options : dict
    simplify : bool
        OMPL planners only: run OMPL's PathSimplifier on the result.
    default_of : str or None
        The default it was resolved from (:meth:`resolved`), by name; None for an entry that
        names its planner.
    given : str or None
        A resolved default's :meth:`settings` as the file gave it (``planner = default`` and
        its options).
    """

    planner: str
    optimiser: str | None
    name: str
    options: dict = field(default_factory=dict)
    optimiser_options: dict = field(default_factory=dict)
    simplify: bool = False
    default_of: str | None = None
    given: str | None = None

    @property
    def is_ompl(self) -> bool:
        """True for an OMPL planner (``"ompl:<Class>"``)."""
        return self.planner.startswith("ompl:")

    def resolved(self, default: Any) -> PlannerEntry:
        """The entry as it runs on a scene whose robot kind recommends ``default`` (a
        :class:`~oirrt3d.planners.Recommended`): for ``planner = "default"`` its planner,
        optimiser and options under those given, remembered in :meth:`settings`; any other entry
        as it is.
        """
        if self.planner != "default":
            return self
        from oirrt3d.planners import resolve_default

        planner, optimiser, options, optimiser_options = resolve_default(
            None, None, dict(self.options), None, dict(self.optimiser_options), default
        )
        return PlannerEntry(planner, optimiser, self.name, options, optimiser_options, False, default.name,
                            self.settings())  # fmt: skip

    def settings(self) -> str:
        """The configuration as text (Planner Arena's ``plannerConfigs.settings``)."""
        items = {
            "planner": self.planner,
            "optimiser": self.optimiser,
            **{f"option.{k}": v for k, v in self.options.items()},
        }
        items.update({f"optimiser.{k}": v for k, v in self.optimiser_options.items()})
        if self.is_ompl:
            items["simplify"] = self.simplify
        if self.default_of is not None:
            items["default"] = self.default_of
        text = "\n;".join(f"{k} = {v}" for k, v in sorted(items.items()))
        # a resolved default: what the file gave, then what it ran as (RESOLVED and after)
        return text if self.given is None else f"{self.given}{RESOLVED}{text}"


@dataclass(frozen=True)
class BenchmarkConfig:
    """A parsed benchmark file; see the module docstring."""

    name: str
    time_limit: float
    runs: int
    seed: int
    progress_interval: float
    scenes: tuple[str, ...]
    """Shipped names, or absolute paths (resolved against the benchmark file on the client, so
    that workers started anywhere find the same files)."""
    planners: tuple[PlannerEntry, ...]
    source: str = ""
    labels: tuple[str, ...] = ()
    """Each scene's label: its ``name`` key, else its file's stem (default: derived)."""

    def __post_init__(self) -> None:
        if not self.labels:
            object.__setattr__(self, "labels", tuple(scene_name(s) for s in self.scenes))
        if len(self.labels) != len(self.scenes):
            raise ValueError("labels: expected one per scene")

    def scene_label(self, scene: str) -> str:
        """The label of one of :attr:`scenes` (the experiment's name in the database)."""
        return self.labels[self.scenes.index(scene)]

    def run_seed(self, scene: str, planner: str, run: int) -> int:
        """The seed of run ``run`` of a planner on a scene: derived from the base seed and the
        names (not their order in the file), so adding a planner changes no other run.
        """
        key = f"{self.seed}|{self.scene_label(scene)}|{planner}|{run}".encode()
        return zlib.crc32(key) & 0x7FFFFFFF

    def fingerprint(self) -> str:
        """What must not change when a benchmark resumes into an existing database."""
        data = {
            "time_limit": self.time_limit,
            "seed": self.seed,
            "progress_interval": self.progress_interval,
        }
        return hashlib.sha256(json.dumps(data, sort_keys=True).encode()).hexdigest()[:16]


_TOP = {"name", "time_limit", "runs", "seed", "progress_interval", "scenes", "moveit", "planners"}
_MOVEIT = {"robot", "problems", "label", "first"}
_ENTRY = {"planner", "optimiser", "name", "options", "optimiser_options", "simplify"}


class _File:
    """A benchmark file's TOML, with errors that name the file and the field."""

    def __init__(self, path: Path) -> None:
        self.path = path
        try:
            self.data = tomllib.loads(path.read_text(encoding="utf-8"))
        except FileNotFoundError:
            raise ConfigError(f"{path}: no such benchmark file") from None
        except tomllib.TOMLDecodeError as exc:
            raise ConfigError(f"{path}: malformed TOML: {exc}") from None

    def error(self, field_name: str, message: str) -> ConfigError:
        return ConfigError(f"{self.path}: {field_name}: {message}")

    def number(self, key: str, value: Any, integer: bool = False, positive: bool = True) -> Any:
        ok = isinstance(value, int) if integer else isinstance(value, (int, float))
        if isinstance(value, bool) or not ok or not math.isfinite(value) or (positive and value <= 0):
            kind = "a positive integer" if integer else "a positive number"
            raise self.error(key, f"expected {kind}, got {value!r}")
        return value


def _scenes(f: _File) -> tuple[list[str], list[str]]:
    """The scenes (absolute paths, shipped names, MoveIt problems' references) and their labels."""
    scenes = f.data.get("scenes", [])
    if (
        not isinstance(scenes, list)
        or not all(isinstance(s, str) for s in scenes)
        or (not scenes and "moveit" not in f.data)
    ):
        raise f.error("scenes", "expected a non-empty list of scene names or paths")
    resolved, labels = _moveit_folders(f)
    first = len(resolved)  # scenes[k] is resolved[first + k]
    for i, s in enumerate(scenes):
        candidate = f.path.parent / s  # an absolute s stays itself
        target = str(candidate.resolve()) if candidate.is_file() else s
        try:
            resolve_scene(target)
            label = scene_name(target)
        except SceneError as exc:
            unknown = f"{s!r} is neither a file (relative to the benchmark) nor a shipped scene"
            raise f.error(f"scenes[{i}]", str(exc) if candidate.is_file() else unknown) from None
        if label in labels:
            j = labels.index(label)
            if MOVEIT_JOIN in resolved[j]:
                raise f.error(f"scenes[{i}]", f"{target} is named {label!r}, as a MoveIt problem is")
            if target == resolved[j]:
                raise f.error(f"scenes[{i}]", f"{target} is the same scene as scenes[{j - first}]")
            clash = f"{target} and scenes[{j - first}] ({resolved[j]}) are both named {label!r}"
            raise f.error(f"scenes[{i}]", f"{clash}; give one a different name key")
        resolved.append(target)
        labels.append(label)
    return resolved, labels


def _moveit_folders(f: _File) -> tuple[list[str], list[str]]:
    """The problems of the ``[[moveit]]`` folders (references, see
    :data:`~oirrt3d.loader.MOVEIT_JOIN`) and their labels, ``"<label>/<number>"``.
    """
    tables = f.data.get("moveit", [])
    if not isinstance(tables, list) or not all(isinstance(t, dict) for t in tables):
        raise f.error("moveit", "expected [[moveit]] tables (robot, problems, label, first)")
    refs: list[str] = []
    labels: list[str] = []
    for i, t in enumerate(tables):
        where = f"moveit[{i}]"
        unknown = sorted(set(t) - _MOVEIT)
        if unknown:
            raise f.error(f"{where}.{unknown[0]}", f"unknown key (expected one of {', '.join(sorted(_MOVEIT))})")
        for key in ("robot", "problems"):
            if not isinstance(t.get(key), str):
                raise f.error(f"{where}.{key}", "expected a path (relative to the benchmark file)")
        robot = (f.path.parent / t["robot"]).resolve()
        if not robot.is_file():
            raise f.error(f"{where}.robot", f"{robot}: no such scene file")
        folder = (f.path.parent / t["problems"]).resolve()
        if not folder.is_dir():
            raise f.error(f"{where}.problems", f"{folder}: no such folder")
        label = t.get("label", folder.name)
        if not isinstance(label, str) or not label or label in {lab.split("/")[0] for lab in labels}:
            raise f.error(f"{where}.label", f"expected a label no other [[moveit]] folder has, got {label!r}")
        try:
            pairs = moveit_pairs(folder)
        except ConfigError as exc:
            raise f.error(f"{where}.problems", str(exc)) from None
        if not pairs:
            raise f.error(f"{where}.problems", f"{folder}: no sceneNNNN.yaml/.scene with requestNNNN.yaml in it")
        if "first" in t:
            pairs = pairs[: f.number(f"{where}.first", t["first"], integer=True)]
        for number, world, request in pairs:
            refs.append(moveit_reference(robot, world, request))
            labels.append(f"{label}/{number}")
    return refs, labels


def moveit_pairs(folder: Path) -> list[tuple[str, Path, Path]]:
    """``(number, planning scene, request)`` of each problem in a MotionBenchMaker-style folder
    (``sceneNNNN.yaml`` or ``.scene`` with ``requestNNNN.yaml``), in number order. A scene
    without its request, or a request without its scene, is an error naming it.
    """
    scenes = {p.stem[5:]: p for p in folder.iterdir() if re.fullmatch(r"scene\d+\.(ya?ml|scene)", p.name)}
    requests = {p.stem[7:]: p for p in folder.iterdir() if re.fullmatch(r"request\d+\.ya?ml", p.name)}
    for number in sorted(set(scenes) ^ set(requests)):
        lone = scenes.get(number) or requests[number]
        other = "request" if number in scenes else "scene"
        raise ConfigError(f"{lone}: no {other}{number} beside it")
    return [(n, scenes[n], requests[n]) for n in sorted(scenes, key=int)]


def _default_name(f: _File, where: str, planner: Any, optimiser: Any, e: dict) -> str:
    """The name an entry gets when it gives none, once its planner and optimiser are checked."""
    if isinstance(planner, str) and planner.startswith("ompl:"):
        if planner[5:] not in OMPL_PLANNERS:
            raise f.error(f"{where}.planner", f"expected ompl:<one of {', '.join(OMPL_PLANNERS)}>, got {planner!r}")
        if optimiser is not None:
            raise f.error(f"{where}.optimiser", "OMPL planners take simplify = true instead of an optimiser")
        return planner[5:] + (" + simplify" if e.get("simplify", planner == "ompl:RRTConnect") else "")
    if "simplify" in e:
        raise f.error(f"{where}.simplify", "only for OMPL planners")
    if planner == "default":
        if optimiser is not None:
            raise f.error(f"{where}.optimiser", "the default names its own optimiser: give options only")
        return "default"
    if planner not in PLANNERS:
        raise f.error(
            f"{where}.planner", f"expected one of {', '.join(PLANNERS)}, default or ompl:<Class>, got {planner!r}"
        )
    if optimiser is not None and optimiser not in OPTIMISERS:
        raise f.error(f"{where}.optimiser", f"expected one of {', '.join(OPTIMISERS)}, got {optimiser!r}")
    return f"{OPTIMISERS[optimiser]} O{PLANNERS[planner]}" if optimiser else PLANNERS[planner]


def _planner(f: _File, i: int, e: Any) -> PlannerEntry:
    """Entry ``i`` of ``[[planners]]``."""
    where = f"planners[{i}]"
    if not isinstance(e, dict):
        raise f.error(where, "expected a table")
    bad = sorted(set(e) - _ENTRY)
    if bad:
        raise f.error(f"{where}.{bad[0]}", f"unknown key (expected one of {', '.join(sorted(_ENTRY))})")
    planner = e.get("planner")
    if planner is None:
        raise f.error(f"{where}.planner", "missing required key")
    optimiser = e.get("optimiser")
    default_name = _default_name(f, where, planner, optimiser, e)
    display = e.get("name", default_name)
    if not isinstance(display, str) or not display:
        raise f.error(f"{where}.name", f"expected a non-empty string, got {display!r}")
    for key in ("options", "optimiser_options"):
        if not isinstance(e.get(key, {}), dict):
            raise f.error(f"{where}.{key}", "expected a table, e.g. { step_size = 0.5 }")
    simplify = e.get("simplify", planner == "ompl:RRTConnect")
    if not isinstance(simplify, bool):
        raise f.error(f"{where}.simplify", f"expected true or false, got {simplify!r}")
    options, optimiser_options = dict(e.get("options", {})), dict(e.get("optimiser_options", {}))
    return PlannerEntry(planner, optimiser, display, options, optimiser_options, simplify)


def _check_options(f: _File, planners: list[PlannerEntry]) -> None:
    """Build each of our planners once, so that bad options fail now, not in a worker an hour later."""
    from oirrt3d.planners import make_planner
    from oirrt3d.problem import Problem

    probe = Problem.from_functions([0.0] * 3, [1.0] * 3, [0.1] * 3, [0.9] * 3, lambda q: True)
    for i, p in enumerate(planners):
        if not p.is_ompl:
            try:
                planner = None if p.planner == "default" else p.planner
                make_planner(probe, planner, p.optimiser, p.optimiser_options or None, **p.options)
            except ValueError as exc:
                raise f.error(f"planners[{i}]", str(exc)) from None


def load_config(path: str | Path, runs: int | None = None, time_limit: float | None = None) -> BenchmarkConfig:
    """Read and check a benchmark file; ``runs`` and ``time_limit`` override the file's."""
    f = _File(Path(path))
    data = f.data
    unknown = sorted(set(data) - _TOP)
    if unknown:
        raise f.error(unknown[0], f"unknown key (expected one of {', '.join(sorted(_TOP))})")
    for key in ("time_limit", "runs", "planners"):
        if key not in data:
            raise f.error(key, "missing required key")
    name = data.get("name", f.path.stem)
    if not isinstance(name, str) or not name:
        raise f.error("name", f"expected a non-empty string, got {name!r}")
    limit = float(f.number("time_limit", time_limit if time_limit is not None else data["time_limit"]))
    count = f.number("runs", runs if runs is not None else data["runs"], integer=True)
    seed = f.number("seed", data.get("seed", 0), integer=True, positive=False)
    interval = float(f.number("progress_interval", data.get("progress_interval", 0.05)))
    scenes, labels = _scenes(f)
    entries = data["planners"]
    if not isinstance(entries, list) or not entries:
        raise f.error("planners", "expected one or more [[planners]] tables")
    planners = [_planner(f, i, e) for i, e in enumerate(entries)]
    names = [p.name for p in planners]
    if len(set(names)) != len(names):
        dup = next(n for n in names if names.count(n) > 1)
        raise f.error("planners", f"two planners are named {dup!r}; give one a different name")
    _check_options(f, planners)
    source = str(f.path.resolve())
    return BenchmarkConfig(name, limit, count, seed, interval, tuple(scenes), tuple(planners), source, tuple(labels))
