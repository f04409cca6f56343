"""Shared fixtures."""

from __future__ import annotations

import textwrap
from pathlib import Path

import pytest
from oracles import SCENES

import oirrt3d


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
