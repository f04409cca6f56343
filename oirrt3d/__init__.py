"""oirrt3d: optimised informed RRTs for path planning in 3-D mesh worlds.

The names below are loaded on first use, so ``import oirrt3d.planners`` (planning on your own
checker) never loads FCL or trimesh.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

from oirrt3d.version import __version__ as __version__

_EXPORTS = {
    "CheckStats": "oirrt3d.validity",
    "Checker": "oirrt3d.validity",
    "CheckerBase": "oirrt3d.validity",
    "CheckerSpecs": "oirrt3d.validity",
    "ConfigurationSpace": "oirrt3d.space",
    "Contact": "oirrt3d.collision",
    "FCLChecker": "oirrt3d.collision",
    "FunctionChecker": "oirrt3d.validity",
    "LastValid": "oirrt3d.validity",
    "PlanResult": "oirrt3d.results",
    "Problem": "oirrt3d.problem",
    "Robot": "oirrt3d.robot",
    "Scene": "oirrt3d.scene",
    "World": "oirrt3d.world",
    "SceneError": "oirrt3d.scene",
    "load_scene": "oirrt3d.loader",
    "make_planner": "oirrt3d.planners",
    "optimise": "oirrt3d.optimisers",
    "plan": "oirrt3d.planners",
    "shipped_scenes": "oirrt3d.loader",
    "verify_path": "oirrt3d.problem",
}

__all__ = [
    "CheckStats",
    "Checker",
    "CheckerBase",
    "CheckerSpecs",
    "ConfigurationSpace",
    "Contact",
    "FCLChecker",
    "FunctionChecker",
    "LastValid",
    "PlanResult",
    "Problem",
    "Robot",
    "Scene",
    "SceneError",
    "load_scene",
    "make_planner",
    "optimise",
    "plan",
    "shipped_scenes",
    "verify_path",
]

if TYPE_CHECKING:
    from oirrt3d.collision import Contact, FCLChecker
    from oirrt3d.loader import load_scene, shipped_scenes
    from oirrt3d.optimisers import optimise
    from oirrt3d.planners import make_planner, plan
    from oirrt3d.problem import Problem, verify_path
    from oirrt3d.results import PlanResult
    from oirrt3d.robot import Robot
    from oirrt3d.scene import Scene, SceneError
    from oirrt3d.space import ConfigurationSpace
    from oirrt3d.validity import Checker, CheckerBase, CheckerSpecs, CheckStats, FunctionChecker, LastValid


def __getattr__(name: str) -> Any:
    module = _EXPORTS.get(name)
    if module is None:
        raise AttributeError(f"module 'oirrt3d' has no attribute {name!r}")
    value = getattr(importlib.import_module(module), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted([*globals(), *_EXPORTS])
