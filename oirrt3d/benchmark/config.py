"""Benchmark configuration files (TOML).

```toml
name = "smoke"
time_limit = 1.0                 # seconds per run
runs = 3                         # runs per planner and scene
seed = 1                         # base seed
progress_interval = 0.05         # seconds between cost samples
scenes = ["forest", "path/to/scene.toml", "path/to/Easy.cfg"]   # shipped names or paths (relative to this file)
                                 # each scene is labelled by its own name key (else its file's stem)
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
import tomllib
import zlib
from dataclasses import dataclass, field
from pathlib import Path

from oirrt3d.loader import resolve_scene, scene_name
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
    """

    planner: str
    optimiser: str | None
    name: str
    options: dict = field(default_factory=dict)
    optimiser_options: dict = field(default_factory=dict)
    simplify: bool = False

    @property
    def is_ompl(self) -> bool:
        return self.planner.startswith("ompl:")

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
        return "\n;".join(f"{k} = {v}" for k, v in sorted(items.items()))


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
        names (not their order in the file), so adding a planner changes no other run."""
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


_TOP = {"name", "time_limit", "runs", "seed", "progress_interval", "scenes", "planners"}
_ENTRY = {"planner", "optimiser", "name", "options", "optimiser_options", "simplify"}


def load_config(path: str | Path, runs: int | None = None, time_limit: float | None = None) -> BenchmarkConfig:
    """Read and check a benchmark file; ``runs`` and ``time_limit`` override the file's."""
    path = Path(path)
    try:
        data = tomllib.loads(path.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise ConfigError(f"{path}: no such benchmark file") from None
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(f"{path}: malformed TOML: {exc}") from None

    def err(field_name: str, message: str) -> ConfigError:
        return ConfigError(f"{path}: {field_name}: {message}")

    unknown = sorted(set(data) - _TOP)
    if unknown:
        raise err(unknown[0], f"unknown key (expected one of {', '.join(sorted(_TOP))})")
    for key in ("time_limit", "runs", "scenes", "planners"):
        if key not in data:
            raise err(key, "missing required key")

    def number(key: str, value, integer: bool = False, positive: bool = True):
        ok = isinstance(value, int) if integer else isinstance(value, (int, float))
        if isinstance(value, bool) or not ok or not math.isfinite(value) or (positive and value <= 0):
            kind = "a positive integer" if integer else "a positive number"
            raise err(key, f"expected {kind}, got {value!r}")
        return value

    name = data.get("name", path.stem)
    if not isinstance(name, str) or not name:
        raise err("name", f"expected a non-empty string, got {name!r}")
    limit = float(number("time_limit", time_limit if time_limit is not None else data["time_limit"]))
    count = number("runs", runs if runs is not None else data["runs"], integer=True)
    seed = number("seed", data.get("seed", 0), integer=True, positive=False)
    interval = float(number("progress_interval", data.get("progress_interval", 0.05)))

    scenes = data["scenes"]
    if not isinstance(scenes, list) or not scenes or not all(isinstance(s, str) for s in scenes):
        raise err("scenes", "expected a non-empty list of scene names or paths")
    resolved: list[str] = []
    labels: list[str] = []
    for i, s in enumerate(scenes):
        candidate = path.parent / s  # an absolute s stays itself
        target = str(candidate.resolve()) if candidate.is_file() else s
        try:
            resolve_scene(target)
            label = scene_name(target)
        except SceneError:
            if not candidate.is_file():
                exc = SceneError(f"{s!r} is neither a file (relative to the benchmark) nor a shipped scene")
            raise err(f"scenes[{i}]", str(exc)) from None
        if label in labels:
            j = labels.index(label)
            if target == resolved[j]:
                raise err(f"scenes[{i}]", f"{target} is the same scene as scenes[{j}]")
            clash = f"{target} and scenes[{j}] ({resolved[j]}) are both named {label!r}"
            raise err(f"scenes[{i}]", f"{clash}; give one a different name key")
        resolved.append(target)
        labels.append(label)

    entries = data["planners"]
    if not isinstance(entries, list) or not entries:
        raise err("planners", "expected one or more [[planners]] tables")
    planners = []
    for i, e in enumerate(entries):
        where = f"planners[{i}]"
        if not isinstance(e, dict):
            raise err(where, "expected a table")
        bad = sorted(set(e) - _ENTRY)
        if bad:
            raise err(f"{where}.{bad[0]}", f"unknown key (expected one of {', '.join(sorted(_ENTRY))})")
        planner = e.get("planner")
        if planner is None:
            raise err(f"{where}.planner", "missing required key")
        optimiser = e.get("optimiser")
        if isinstance(planner, str) and planner.startswith("ompl:"):
            if planner[5:] not in OMPL_PLANNERS:
                raise err(f"{where}.planner", f"expected ompl:<one of {', '.join(OMPL_PLANNERS)}>, got {planner!r}")
            if optimiser is not None:
                raise err(f"{where}.optimiser", "OMPL planners take simplify = true instead of an optimiser")
            default_name = planner[5:] + (" + simplify" if e.get("simplify", planner == "ompl:RRTConnect") else "")
        else:
            if planner not in PLANNERS:
                raise err(f"{where}.planner", f"expected one of {', '.join(PLANNERS)} or ompl:<Class>, got {planner!r}")
            if optimiser is not None and optimiser not in OPTIMISERS:
                raise err(f"{where}.optimiser", f"expected one of {', '.join(OPTIMISERS)}, got {optimiser!r}")
            if "simplify" in e:
                raise err(f"{where}.simplify", "only for OMPL planners")
            base = PLANNERS[planner]
            default_name = f"{OPTIMISERS[optimiser]} O{base}" if optimiser else base
        display = e.get("name", default_name)
        if not isinstance(display, str) or not display:
            raise err(f"{where}.name", f"expected a non-empty string, got {display!r}")
        for key in ("options", "optimiser_options"):
            if not isinstance(e.get(key, {}), dict):
                raise err(f"{where}.{key}", "expected a table, e.g. { step_size = 0.5 }")
        simplify = e.get("simplify", planner == "ompl:RRTConnect")
        if not isinstance(simplify, bool):
            raise err(f"{where}.simplify", f"expected true or false, got {simplify!r}")
        planners.append(
            PlannerEntry(
                planner, optimiser, display, dict(e.get("options", {})), dict(e.get("optimiser_options", {})), simplify
            )
        )
    names = [p.name for p in planners]
    if len(set(names)) != len(names):
        dup = next(n for n in names if names.count(n) > 1)
        raise err("planners", f"two planners are named {dup!r}; give one a different name")
    # Build each of our planners once so bad options fail now, not in a worker an hour later.
    from oirrt3d.planners import make_planner
    from oirrt3d.problem import Problem

    probe = Problem.from_functions([0.0] * 3, [1.0] * 3, [0.1] * 3, [0.9] * 3, lambda q: True)
    for i, p in enumerate(planners):
        if not p.is_ompl:
            try:
                make_planner(probe, p.planner, p.optimiser, p.optimiser_options or None, **p.options)
            except ValueError as exc:
                raise err(f"planners[{i}]", str(exc)) from None
    return BenchmarkConfig(
        name, limit, count, seed, interval, tuple(resolved), tuple(planners), str(path.resolve()), tuple(labels)
    )
