"""The package's layers: every import points down, and no module imports itself round a cycle.

The layers are in docs/architecture.md. Every import statement counts, those inside functions
included (a lazy import is still a dependency).
"""

from __future__ import annotations

import ast
import re
import subprocess
import sys
from pathlib import Path

import pytest

PACKAGE = Path(__file__).resolve().parent.parent / "oirrt3d"

# Each layer and the layers it may import (its own is always allowed).
LAYERS: dict[str, set[str]] = {
    "base": set(),
    "problem": {"base"},
    "search": {"base", "problem"},
    "optimisers": {"base", "problem"},
    "planners": {"base", "problem", "search", "optimisers"},
    "world": {"base"},
    "collision": {"base", "problem", "world"},
    # a robot kind names its default planner
    "scenes": {"base", "problem", "planners", "world", "collision"},
    "app": {"base", "problem", "search", "optimisers", "planners", "world", "collision", "scenes"},
    "cli": {"base", "problem", "search", "optimisers", "planners", "world", "collision", "scenes", "app"},
}
MODULES = {
    "oirrt3d.version": "base",
    "oirrt3d.files": "base",
    "oirrt3d.space": "base",
    "oirrt3d.rotations": "base",
    "oirrt3d.spaces": "base",
    "oirrt3d.validity": "problem",
    "oirrt3d.problem": "problem",
    "oirrt3d.results": "problem",
    "oirrt3d.goals": "problem",
    "oirrt3d.trajectory": "problem",
    "oirrt3d.trajectory_files": "problem",
    "oirrt3d.sampling": "search",
    "oirrt3d.nn": "search",
    "oirrt3d.valid_states": "search",
    "oirrt3d.optimisers": "optimisers",
    "oirrt3d.planners": "planners",
    "oirrt3d.meshes": "world",
    "oirrt3d.robot": "world",
    "oirrt3d.robots": "world",
    "oirrt3d.obstacles": "world",
    "oirrt3d.collision": "collision",
    "oirrt3d.tables": "scenes",
    "oirrt3d.kinds": "scenes",
    "oirrt3d.scene": "scenes",
    "oirrt3d.scene_toml": "scenes",
    "oirrt3d.omplapp": "scenes",
    "oirrt3d.moveit": "scenes",
    "oirrt3d.moveit_messages": "scenes",
    "oirrt3d.loader": "scenes",
    "oirrt3d.world": "scenes",
    "oirrt3d.pointcloud": "scenes",
    "oirrt3d.render": "app",
    "oirrt3d.cartesian": "app",
    "oirrt3d.calibration": "app",
    "oirrt3d.benchmark": "app",
    "oirrt3d.viewer": "app",
    "oirrt3d.cli": "cli",
    "oirrt3d.__main__": "cli",
}


def module_name(path: Path) -> str:
    parts = path.relative_to(PACKAGE.parent).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def layer_of(module: str) -> str:
    best = max((m for m in MODULES if module == m or module.startswith(m + ".")), key=len, default=None)
    assert best is not None, f"{module}: no layer; add it to MODULES (and to docs/architecture.md)"
    return MODULES[best]


def imports_of(path: Path) -> set[str]:
    """The oirrt3d modules a file imports (``from a.b import c`` counts as ``a.b.c`` when that is
    a module, else ``a.b``)."""
    tree = ast.parse(path.read_text(), filename=str(path))
    found = set()
    for node in ast.walk(tree):
        names: list[str] = []
        if isinstance(node, ast.Import):
            names = [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            names = [f"{node.module}.{a.name}" for a in node.names]
            names = [n if n in ALL else node.module for n in names]
        found.update(n for n in names if n == "oirrt3d" or n.startswith("oirrt3d."))
    return found


ALL = {module_name(p) for p in PACKAGE.rglob("*.py")}


def graph() -> dict[str, set[str]]:
    """Module -> the oirrt3d modules it imports; the package root's lazy re-exports count as its
    imports (``import oirrt3d`` loads none, but ``oirrt3d.plan`` loads the planners)."""
    import oirrt3d

    edges = {}
    for path in PACKAGE.rglob("*.py"):
        name = module_name(path)
        edges[name] = {m for m in imports_of(path) if m != name}
    edges["oirrt3d"] |= set(oirrt3d._EXPORTS.values())
    return edges


def test_every_import_points_down():
    upward = []
    for source, targets in graph().items():
        if source == "oirrt3d":  # the lazy re-exports of the package's front door
            continue
        for target in targets:
            if target == "oirrt3d":  # the front door is the top: nothing inside may import it
                upward.append(f"{source} -> {target}")
                continue
            a, b = layer_of(source), layer_of(target)
            if a != b and b not in LAYERS[a]:
                upward.append(f"{source} ({a}) -> {target} ({b})")
    assert not upward, "imports against the layers:\n" + "\n".join(sorted(upward))


def test_no_import_cycles():
    edges = {k: {t for t in v if t in ALL} for k, v in graph().items()}
    state: dict[str, int] = {}
    stack: list[str] = []

    def visit(node: str) -> list[str] | None:
        state[node] = 1
        stack.append(node)
        for nxt in sorted(edges.get(node, ())):
            if state.get(nxt) == 1:
                return [*stack[stack.index(nxt) :], nxt]
            if nxt not in state and (cycle := visit(nxt)):
                return cycle
        stack.pop()
        state[node] = 2
        return None

    for node in sorted(edges):
        if node not in state and (cycle := visit(node)):
            pytest.fail("import cycle: " + " -> ".join(cycle))


@pytest.mark.parametrize(
    "module", ["oirrt3d", "oirrt3d.planners", "oirrt3d.optimisers", "oirrt3d.problem", "oirrt3d.results"]
)
def test_planning_without_a_collision_library(module):
    """Planning on your own checker never loads FCL, trimesh or the viewer."""
    code = (
        f"import sys, {module}\n"
        "heavy = sorted(m for m in ('fcl', 'trimesh', 'viser', 'matplotlib') if m in sys.modules)\n"
        "print(','.join(heavy))"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == "", f"import {module} loaded {out.stdout.strip()}"


# What asks which kind a robot is: a test on its class, its shape or its dofs string.
KIND_TESTS = re.compile(
    r"isinstance\([^)]*\b(Robot|ArmRobot|CarRobot|FCLChecker|ArmChecker)\b"
    r"|\.shape\s*[!=]=|\bdofs\s*[!=]=|\bbase\s*[!=]=\s*\"planar\"|\bkind\.name\s*[!=]=|==\s*\"urdf\""
)
# The kinds and the robot models themselves, which are where such tests belong.
KIND_HOMES = ("kinds/", "robot.py", "robots/")


def test_no_module_outside_the_kinds_asks_which_kind_a_robot_is():
    found = []
    for path in sorted(PACKAGE.rglob("*.py")):
        rel = path.relative_to(PACKAGE).as_posix()
        if rel.startswith(KIND_HOMES):
            continue
        for number, line in enumerate(path.read_text().splitlines(), 1):
            if KIND_TESTS.search(line.split("#")[0]):
                found.append(f"{rel}:{number}: {line.strip()}")
    assert not found, "ask the robot kind (oirrt3d.kinds) instead:\n" + "\n".join(found)
