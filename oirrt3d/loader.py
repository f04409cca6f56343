"""Finding and loading scenes: shipped names, TOML scene files, OMPL.app ``.cfg`` problems, and
MoveIt problems (a robot's scene file with a planning scene and a request, joined by
:data:`MOVEIT_JOIN`).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from oirrt3d.files import reading
from oirrt3d.omplapp import cfg_scene_header, cfg_scene_name, load_cfg
from oirrt3d.scene import Scene, SceneError, fmt
from oirrt3d.scene_toml import load_toml, toml_scene_header, toml_scene_name


def scenes_dir() -> Path:
    """The shipped scenes: inside the installed package, or the repository's ``scenes/``."""
    here = Path(__file__).resolve().parent
    for candidate in (here / "scenes", here.parent / "scenes"):
        if candidate.is_dir():
            return candidate
    raise FileNotFoundError("the shipped scenes folder is missing from this installation")


MOVEIT_JOIN = "::"
"""Joins a robot's scene file, a MoveIt planning scene and a motion plan request into one scene
reference, ``"robot.toml::scene0001.yaml::request0001.yaml"`` (what a benchmark's ``[[moveit]]``
folders expand to): the robot and its own obstacles from the first, the world's objects added from
the second, the ends from the third (:func:`oirrt3d.moveit.with_moveit`)."""


def moveit_reference(robot: str | Path, world: str | Path, request: str | Path) -> str:
    """The scene reference of a MoveIt problem (see :data:`MOVEIT_JOIN`)."""
    return MOVEIT_JOIN.join(str(p) for p in (robot, world, request))


def moveit_parts(reference: str | Path) -> tuple[Path, Path, Path] | None:
    """``(robot, world, request)`` of a MoveIt problem's reference; None for any other scene."""
    parts = str(reference).split(MOVEIT_JOIN)
    if len(parts) != 3:
        return None
    robot, world, request = (Path(p) for p in parts)
    return robot, world, request


def shipped_scenes() -> dict[str, Path]:
    """Name -> file of every shipped scene: the TOML scenes, then the OMPL.app problems."""
    root = scenes_dir()
    found = {p.stem: p for p in sorted(root.glob("*.toml"))}
    found.update({p.stem: p for p in sorted((root / "omplapp").glob("*.cfg"))})
    return found


def resolve_scene(name_or_path: str | Path) -> Path:
    """A path to an existing file, or the file of a shipped scene named without its path (a
    MoveIt problem's robot scene file, once its other two files are found too).
    """
    parts = moveit_parts(name_or_path)
    if parts is not None:
        for p in parts[1:]:
            if not p.is_file():
                raise SceneError(f"{p}: no such file (in the MoveIt problem {name_or_path})")
        return resolve_scene(parts[0])
    p = Path(name_or_path)
    if p.is_file():
        return p
    shipped = shipped_scenes()
    if str(name_or_path) in shipped:
        return shipped[str(name_or_path)]
    raise SceneError(f"{name_or_path}: no such file or shipped scene (see 'oirrt3d scenes')")


def scene_header(name_or_path: str | Path) -> tuple[str, str, str]:
    """``(name, robot, description)`` of a scene, read without loading meshes or building a
    checker (what ``oirrt3d scenes`` lists).
    """
    path = resolve_scene(name_or_path)
    return cfg_scene_header(path) if path.suffix.lower() == ".cfg" else toml_scene_header(path)


def scene_name(name_or_path: str | Path) -> str:
    """The name a scene calls itself (its ``name`` key, else its file's stem), without loading
    its meshes: what benchmarks label it by. A MoveIt problem is named by its planning scene's
    folder and file: ``"cage_panda/scene0001"``.
    """
    parts = moveit_parts(name_or_path)
    if parts is not None:
        resolve_scene(name_or_path)
        return f"{parts[1].parent.name}/{parts[1].stem}"
    path = resolve_scene(name_or_path)
    return cfg_scene_name(path) if path.suffix.lower() == ".cfg" else toml_scene_name(path)


_ROBOT_SCENES: dict[tuple, tuple[Scene, tuple]] = {}
"""The robot scene files of MoveIt problems loaded in this process, with the size and time of
every file each was read from."""


def _stamps(files) -> tuple:
    out = []
    for f in files:
        try:
            st = Path(f).stat()
        except OSError:
            return ()
        out.append((str(f), st.st_mtime_ns, st.st_size))
    return tuple(out)


def _robot_scene(path: Path, checker_options: dict) -> Scene:
    """The scene file that gives a MoveIt problem its robot, loaded once per process while none
    of the files it was read from changes: a folder of problems shares one robot, and reading its
    URDF and meshes costs more than a problem's world. ``with_moveit`` builds each problem a new
    scene and checker, so the shared one is only read. Threads: any may call it; two that race
    each load the robot, and the last one stored stays.
    """
    key = (str(Path(path).resolve()), tuple(sorted(checker_options.items())))
    held = _ROBOT_SCENES.get(key)
    if held is not None and held[1] and _stamps(s for s, _, _ in held[1]) == held[1]:
        return held[0]
    scene = load_scene(path, validate=False, **checker_options)
    if len(_ROBOT_SCENES) >= 8:
        _ROBOT_SCENES.clear()
    _ROBOT_SCENES[key] = (scene, _stamps(scene.sources))
    return scene


def load_scene(name_or_path: str | Path, *, validate: bool = True, **checker_options: Any) -> Scene:
    """Load a TOML scene or an OMPL.app ``.cfg`` problem, by path or by shipped name, or a MoveIt
    problem by its reference (:data:`MOVEIT_JOIN`).

    Parameters
    ----------
    name_or_path : str or Path
    validate : bool
        Raise :class:`~oirrt3d.scene.SceneError` when the start or goal is in collision
        (default True).
    **checker_options
        Passed to :class:`~oirrt3d.collision.FCLChecker` (``motion``, ``resolution``,
        ``contact_tolerance``).
    """
    parts = moveit_parts(name_or_path)
    if parts is not None:
        from oirrt3d.moveit import MoveItFileError, with_moveit

        resolve_scene(name_or_path)
        try:
            robot = _robot_scene(parts[0], checker_options)
            scene = with_moveit(robot, parts[1], parts[2], **checker_options)
        except MoveItFileError as exc:
            raise SceneError(str(exc)) from None
        path = parts[2]
    else:
        path = resolve_scene(name_or_path)
        with reading() as files:
            scene = (
                load_cfg(path, **checker_options)
                if path.suffix.lower() == ".cfg"
                else load_toml(path, **checker_options)
            )
        object.__setattr__(scene, "sources", tuple(dict.fromkeys(files)))
    if validate:
        for key, q in (("start", scene.start), ("goal", scene.goal)):
            why = scene.why_invalid(q)
            if why:
                raise SceneError(f"{path}: problem.{key}: {fmt(q)} is {why}")
    return scene
