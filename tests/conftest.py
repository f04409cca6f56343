"""Shared fixtures."""

from __future__ import annotations

import os
import textwrap
from pathlib import Path

import pytest
from hypothesis import settings
from oracles import SCENES

import oirrt3d

# Property tests draw the same examples on every run (the suite is deterministic); set
# HYPOTHESIS_PROFILE=explore to search with fresh random examples, many more of them.
settings.register_profile("repeatable", derandomize=True, deadline=None, print_blob=True)
settings.register_profile("explore", deadline=None, max_examples=1000, print_blob=True)
settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "repeatable"))


@pytest.fixture
def write_scene(tmp_path):
    """Write a TOML scene (dedented) into a temporary folder that also holds the shipped meshes."""
    (tmp_path / "meshes").symlink_to(SCENES / "meshes")

    def write(text: str, name: str = "scene.toml") -> Path:
        path = tmp_path / name
        path.write_text(textwrap.dedent(text))
        return path

    return write


@pytest.fixture(scope="session")
def scene_cache():
    cache: dict[str, oirrt3d.Scene] = {}

    def get(name: str) -> oirrt3d.Scene:
        if name not in cache:
            cache[name] = oirrt3d.load_scene(name)
        return cache[name]

    return get


OWN_SCENE = """
{name_line}
description = "a user's own scene, outside scenes/"
[robot]
shape = "sphere"
radius = 0.2
dofs = "xyz"
[space]
lower = [0.0, 0.0, 0.0]
upper = [10.0, 10.0, 4.0]
[problem]
start = [1.0, 1.0, 1.0]
goal = [9.0, 9.0, 1.0]
[[obstacles]]  # a wall at x = 5 with a doorway at 7 < y < 9
box = [0.3, 7.0, 4.0]
position = [5.0, 3.5, 2.0]
[[obstacles]]
box = [0.3, 1.0, 4.0]
position = [5.0, 9.5, 2.0]
[[obstacles]]
mesh = "meshes/block.stl"
position = [2.5, 6.0, 0.0]
"""


@pytest.fixture
def own_scenes(tmp_path):
    """Scene files laid out as users lay them out: one folder per scene, each a ``scene.toml``
    with its ``meshes/`` beside it, the same file names in every folder but other meshes (a
    pillar in ``a``, a plank in ``b``). ``c`` and ``d`` have no name key, so both are called
    "scene". Returns the folder and, per scene, its path and triangle count."""
    import shutil

    import trimesh

    out = {"root": tmp_path}
    for folder, name, mesh in (("a", "alpha", "pillar.stl"), ("b", "beta", "plank.stl"), ("c", None, "pillar.stl"),
                               ("d", None, "plank.stl")):  # fmt: skip
        (tmp_path / folder / "meshes").mkdir(parents=True)
        shutil.copy(SCENES / "meshes" / mesh, tmp_path / folder / "meshes" / "block.stl")
        text = OWN_SCENE.format(name_line=f'name = "{name}"' if name else "")
        (tmp_path / folder / "scene.toml").write_text(text)
        triangles = len(trimesh.load(SCENES / "meshes" / mesh, force="mesh").faces)
        out[folder] = (tmp_path / folder / "scene.toml", triangles)
    return out


@pytest.fixture(autouse=True)
def _user_data_folder(tmp_path_factory, monkeypatch):
    """Each test sees an empty user data folder: a model refitted by the developer's own
    ``oirrt3d calibrate`` must not change what the tests plan."""
    monkeypatch.setenv("XDG_DATA_HOME", str(tmp_path_factory.mktemp("data")))
