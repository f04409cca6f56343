"""oirrt3d: optimised informed RRTs for path planning in 3-D mesh worlds."""

from oirrt3d.collision import Contact, FCLChecker
from oirrt3d.optimisers import optimise
from oirrt3d.planners import PlanResult, make_planner, plan
from oirrt3d.problem import Checker, CheckStats, FunctionChecker, Problem
from oirrt3d.robot import Robot
from oirrt3d.scene import Scene, SceneError, load_scene, shipped_scenes
from oirrt3d.space import ConfigurationSpace

__all__ = [
    "CheckStats",
    "Checker",
    "ConfigurationSpace",
    "Contact",
    "FCLChecker",
    "FunctionChecker",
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
]
__version__ = "0.1.0"
