"""MoveIt planning scenes in: the ``.scene`` text format and ``moveit_msgs/PlanningScene`` YAML,
read into obstacles, and a ``MotionPlanRequest``'s start state and joint goal.

YAML comes in two flavours, both read: ROS message dumps (``position: {x:, y:, z:}``,
``orientation: {x:, y:, z:, w:}``, integer primitive ``type`` and ``operation``) and robowflex's
compact form, which MotionBenchMaker writes (``position: [x, y, z]``, ``orientation: [x, y, z,
w]``, ``type: box``, ``operation: add``). Quaternions are ``x, y, z, w`` in every format.

A shape's world pose is ``pose * primitive_pose`` (a missing pose is the identity, as in messages
older than the ``pose`` field); every header frame is taken as the world frame, where the robot's
root link stands unless the scene file moves its base. Primitive sizes follow the message:
``box [x, y, z]`` full sides, ``sphere [r]``, ``cylinder [height, radius]``, ``cone [height,
radius]`` (a mesh here, centred on its box like FCL's, tip toward +z); in ``.scene`` text a
cylinder is ``radius length``. Anything else (planes, prisms, octomaps, MOVE operations) is
refused in one line naming the object and the field.

Errors are :class:`MoveItFileError` (a ``ValueError``) naming the file.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import trimesh

from oirrt3d.files import InputTooLarge, note_read, read_text_limited, write_atomic
from oirrt3d.moveit_messages import PRIMITIVES, attached_object, collision_object, objects_of, shape_in
from oirrt3d.obstacles import Obstacle, make_mesh, make_primitive
from oirrt3d.rotations import matrix_xyzw, quaternion_matrix
from oirrt3d.scene import Scene, SceneError

"""``shape_msgs/SolidPrimitive`` type codes this reader takes (5, the prism, it refuses)."""
OPERATIONS = {0: "add", 1: "remove", 2: "append", 3: "move"}


class MoveItFileError(ValueError):
    """A MoveIt scene or request that cannot be read; the message names the file and field."""


@dataclass(frozen=True)
class HeldObject:
    """An attached collision object of a planning scene's robot state: its shapes in its link's
    frame (``in_link``) or the world's.
    """

    name: str
    link: str
    shapes: tuple[Obstacle, ...]
    touch_links: tuple[str, ...]
    in_link: bool


@dataclass(frozen=True)
class MoveItScene:
    """A planning scene: its name, its world's obstacles (labelled with their object ids), the
    robot state's joint values and the objects it holds.
    """

    name: str
    obstacles: tuple[Obstacle, ...]
    joints: Mapping[str, float] = field(default_factory=dict)
    held: tuple[HeldObject, ...] = ()


@dataclass(frozen=True)
class PlanRequest:
    """What a ``MotionPlanRequest`` asks: its group, the start state's joints and the first goal's
    joint constraints (``{joint: position}``).
    """

    group: str | None
    start: Mapping[str, float]
    goal: Mapping[str, float]

    def goal_vector(self, joint_names: Sequence[str]) -> np.ndarray:
        """The goal in ``joint_names`` order ``(n,)``; ``ValueError`` naming a joint it lacks."""
        return _vector(self.goal, joint_names, "goal")

    def start_vector(self, joint_names: Sequence[str], default: Mapping[str, float] | None = None) -> np.ndarray:
        """The start in ``joint_names`` order, joints it lacks from ``default``."""
        return _vector({**(default or {}), **self.start}, joint_names, "start")


def _vector(values: Mapping[str, float], names: Sequence[str], what: str) -> np.ndarray:
    missing = [n for n in names if n not in values]
    if missing:
        raise ValueError(f"{what}: no value for joint {missing[0]!r} (the request gives {', '.join(values) or 'none'})")
    return np.array([float(values[n]) for n in names])


def with_moveit(
    scene: Scene, world: str | Path | None = None, request: str | Path | None = None, **checker_options: Any
) -> Scene:
    """``scene`` (its robot from a scene file) with a MoveIt planning scene's obstacles added
    (``world``: a ``.scene`` or PlanningScene YAML file) and a request's ends (``request``: a
    MotionPlanRequest YAML file). The request's joints are taken in the scene's coordinate order;
    the start joints it leaves out come from the planning scene's robot state, then the scene's
    own start. ``checker_options`` go to the new checker, as :func:`~oirrt3d.loader.load_scene`'s
    do (its motion mode is ``scene``'s unless they say). Raises :class:`~oirrt3d.scene.SceneError`
    naming the file when an end is missing a joint or lies outside the bounds.
    """
    obstacles, joints, sources = list(scene.obstacles), {}, list(scene.sources)
    held: tuple[HeldObject, ...] = ()
    if world is not None:
        world = Path(world)
        read = read_scene_text(world) if world.suffix == ".scene" else read_planning_scene(world)
        obstacles += read.obstacles
        joints, sources, held = dict(read.joints), [*sources, world], read.held
    start, goal = scene.start, scene.goal
    if request is not None:
        request = Path(request)
        asked = read_request(request)
        names = scene.coordinate_names
        own = {**dict(zip(names, scene.start.tolist(), strict=True)), **joints}
        try:
            start, goal = asked.start_vector(names, own), asked.goal_vector(names)
        except ValueError as exc:
            raise SceneError(f"{request}: {exc}") from None
        for what, q in (("start", start), ("goal", goal)):
            if not scene.space.contains(q):
                raise SceneError(f"{request}: {what} is outside the bounds: {_outside(scene.space, names, q)}")
        sources.append(request)
    elif joints:
        names = scene.coordinate_names
        start = np.array([joints.get(n, v) for n, v in zip(names, scene.start.tolist(), strict=True)])
    motion = "certified" if scene.checker.specs.certified_motions else "discrete"
    checker = scene.kind.checker(obstacles, **{"motion": motion, **checker_options})
    out = Scene(scene.name, scene.description, scene.path, scene.robot, scene.space, start, goal, scene.goal_tolerance,
                obstacles, checker, scene.velocity_limits, scene.acceleration_limits, tuple(sources),
                attached=scene.attached)  # fmt: skip
    for h in held:
        try:
            if h.in_link:
                out.attach(list(h.shapes), h.link, touch_links=h.touch_links, name=h.name)
            else:  # in the world's frame: held where it is with the robot at the start
                out.world.add(h.name, list(h.shapes))
                out.attach(h.name, h.link, touch_links=h.touch_links)
        except (ValueError, KeyError) as exc:
            raise SceneError(f"{world}: robot_state.attached_collision_objects ({h.name}): {exc}") from None
    return out


# ---------------------------------------------------------------------------- .scene text
def _outside(space, names: Sequence[str], q: np.ndarray) -> str:
    """The coordinates of ``q`` outside the space's bounds, by name, with the bounds."""
    lower, upper = np.broadcast_to(space.lower, q.shape), np.broadcast_to(space.upper, q.shape)
    out = [
        f"{n} = {v:.9g} not in [{lo:.9g}, {hi:.9g}]"
        for n, v, lo, hi in zip(names, q.tolist(), lower.tolist(), upper.tolist(), strict=True)
        if not lo <= v <= hi
    ]
    return "; ".join(out) or f"{q.tolist()} ({', '.join(names)})"


def read_scene_text(path: str | Path) -> MoveItScene:
    """A MoveIt ``.scene`` file (either version: with object poses and subframes, or without)."""
    path = Path(path)
    numbered = [(n, line.strip()) for n, line in enumerate(_text(path).splitlines(), 1) if line.strip()]
    if not numbered:
        raise MoveItFileError(f"{path}: empty, expected a scene name on the first line")
    lines = [line for _, line in numbered]
    reader = _Lines(path, lines, [n for n, _ in numbered])
    name = reader.next()
    first = next((i for i, line in enumerate(lines) if line.startswith("*")), None)
    new_format = first is not None and first + 1 < len(lines) and " " in lines[first + 1]
    obstacles: list[Obstacle] = []
    while reader.more():
        line = reader.next()
        if line == ".":
            break
        if not line.startswith("*"):
            raise MoveItFileError(f"{path}: line {reader.at}: expected '* object id' or '.', got {line!r}")
        oid = line[1:].strip()
        pose = reader.pose() if new_format else np.eye(4)
        for k in range(int(reader.numbers(1, f"object {oid}: shape count")[0])):
            kind = reader.next().lower()
            what = f"object {oid}: shape {k}"
            shape: tuple[str, Any]
            if kind == "mesh":
                nv, nt = (int(v) for v in reader.numbers(2, f"{what}: mesh counts"))
                vertices = [reader.numbers(3, f"{what}: vertex") for _ in range(nv)]
                faces = [reader.numbers(3, f"{what}: triangle") for _ in range(nt)]
                shape = ("mesh", trimesh.Trimesh(np.array(vertices), np.array(faces, dtype=int), process=False))
            elif kind in ("box", "sphere", "cylinder", "cone"):
                count = {"box": 3, "sphere": 1, "cylinder": 2, "cone": 2}[kind]
                size = reader.numbers(count, f"{what}: {kind} size")
                shape = (kind, tuple(size))  # cylinder and cone: radius, length
            else:
                raise MoveItFileError(f"{path}: line {reader.at}: {what}: shape {kind!r} is not supported")
            local = reader.pose()
            reader.numbers(4, f"{what}: colour")
            obstacles.append(_obstacle(shape, pose @ local, oid, pose))
        if new_format:
            for _ in range(int(reader.numbers(1, f"object {oid}: subframe count")[0])):
                reader.next()
                reader.pose()
    return MoveItScene(name, tuple(obstacles))


def _numbers(values) -> str:
    return " ".join(repr(float(v)) for v in values)


def scene_text(name: str, obstacles: Sequence[Obstacle]) -> str:
    """The ``.scene`` text (the format with object poses) of ``obstacles``: one object per world
    name (:attr:`~oirrt3d.obstacles.Obstacle.key`) at its frame, each shape at its pose in that
    frame; a cylinder as radius and length, a mesh as its triangles in its frame.
    """
    out = [name]
    for oid, shapes in objects_of(obstacles).items():
        frame = shapes[0].pose
        out += [f"* {oid}", _numbers(frame[:3, 3]), _numbers(matrix_xyzw(frame[:3, :3])), str(len(shapes))]
        for o in shapes:
            kind, value, T = shape_in(o, frame)
            if kind == "mesh":
                out += ["mesh", f"{len(value.vertices)} {len(value.faces)}"]
                out += [_numbers(row) for row in value.vertices]
                out += [" ".join(str(int(v)) for v in row) for row in value.faces]
            else:
                out += [kind, _numbers(value)]
            out += [_numbers(T[:3, 3]), _numbers(matrix_xyzw(T[:3, :3])), "0 0 0 0"]
        out.append("0")
    out.append(".")
    return "\n".join(out) + "\n"


def planning_scene_yaml(scene: Scene) -> str:
    """A ``moveit_msgs/PlanningScene`` (ROS message form, YAML) of the scene as it is now: its
    world's objects, the robot's start (a URDF robot's joints) and the objects it holds (each in
    its link's frame, with its touch links).
    """
    import yaml

    world = [collision_object(oid, shapes, "world") for oid, shapes in objects_of(scene.obstacles).items()]
    state: dict[str, Any] = {}
    if hasattr(scene.robot, "joint_names"):
        names = list(scene.coordinate_names)
        state["joint_state"] = {"name": names, "position": [float(v) for v in scene.start]}
    if scene.attached:
        state["attached_collision_objects"] = [attached_object(a) for a in scene.attached]
    doc = {"name": scene.name, "world": {"collision_objects": world}, "robot_state": state, "is_diff": False}
    return yaml.safe_dump(doc, sort_keys=False, default_flow_style=None, width=120)


def write_moveit(scene: Scene, path: str | Path) -> None:
    """Write the scene's world (and, in YAML, its start and held objects) for MoveIt: ``.scene``
    text or planning-scene YAML (``.yaml``, ``.yml``), by the file's suffix.
    """
    path = Path(path)
    if path.suffix == ".scene":
        if scene.attached:
            raise ValueError(f"{path}: a .scene file has no place for held objects (write .yaml)")
        write_atomic(path, scene_text(scene.name, scene.obstacles))
    elif path.suffix in (".yaml", ".yml"):
        write_atomic(path, planning_scene_yaml(scene))
    else:
        raise ValueError(f"{path}: expected a .scene or .yaml file")


class _Lines:
    """The lines of a ``.scene`` file, read in order; errors name the file and line."""

    def __init__(self, path: Path, lines: list[str], numbers: list[int]) -> None:
        self.path, self.lines, self._numbers, self._next = path, lines, numbers, 0

    @property
    def at(self) -> int:
        """The file's line number of the line read last."""
        return self._numbers[self._next - 1] if self._next else 0

    def more(self) -> bool:
        return self._next < len(self.lines)

    def next(self) -> str:
        if not self.more():
            raise MoveItFileError(f"{self.path}: ends early (no '.' line)")
        self._next += 1
        return self.lines[self._next - 1]

    def numbers(self, count: int, what: str) -> list[float]:
        line = self.next()
        try:
            values = [float(v) for v in line.split()]
        except ValueError:
            values = []
        if len(values) != count or not np.all(np.isfinite(values)):
            raise MoveItFileError(f"{self.path}: line {self.at}: {what}: expected {count} numbers, got {line!r}")
        return values

    def pose(self) -> np.ndarray:
        position = self.numbers(3, "position")
        return _pose(position, self.numbers(4, "orientation"))


# ---------------------------------------------------------------------------- YAML
def read_planning_scene(path: str | Path) -> MoveItScene:
    """A ``moveit_msgs/PlanningScene`` as YAML (either flavour; see the module docstring)."""
    path = Path(path)
    doc = _yaml(path)
    world = doc.get("world") or {}
    objects: dict[str, list[Obstacle]] = {}
    for n, obj in enumerate(world.get("collision_objects") or []):
        _apply(path, obj, n, objects)
    if world.get("octomap"):
        raise MoveItFileError(f"{path}: world.octomap: octomaps are not supported")
    state = doc.get("robot_state") or {}
    joints = _joint_state(path, state.get("joint_state"), "robot_state.joint_state")
    held = []
    for n, a in enumerate(state.get("attached_collision_objects") or []):
        where = f"robot_state.attached_collision_objects[{n}]"
        if not isinstance(a, dict) or not a.get("link_name") or not isinstance(a.get("object"), dict):
            raise MoveItFileError(f"{path}: {where}: expected link_name and object")
        link, obj, shapes = str(a["link_name"]), a["object"], {}  # type: ignore[var-annotated]
        _apply(path, {**obj, "operation": "add"}, n, shapes)
        frame_id = str((obj.get("header") or {}).get("frame_id", link) or link)
        touch = [str(t) for t in a.get("touch_links") or []]
        for oid, found in shapes.items():
            held.append(HeldObject(oid, link, tuple(found), tuple(touch), frame_id in (link, "")))
    objects_list = tuple(o for group in objects.values() for o in group)
    return MoveItScene(str(doc.get("name", path.stem)), objects_list, joints, tuple(held))


def read_request(path: str | Path) -> PlanRequest:
    """A ``moveit_msgs/MotionPlanRequest`` as YAML: its group, start state and the first of its
    goal constraints, which must be joint constraints (pose goals are not read yet).
    """
    path = Path(path)
    doc = _yaml(path)
    start = _joint_state(path, (doc.get("start_state") or {}).get("joint_state"), "start_state.joint_state")
    goals = doc.get("goal_constraints") or []
    if not goals:
        raise MoveItFileError(f"{path}: goal_constraints: expected at least one")
    first = goals[0]
    for kind in ("position_constraints", "orientation_constraints", "visibility_constraints"):
        if first.get(kind):
            raise MoveItFileError(f"{path}: goal_constraints[0].{kind}: only joint goals are read")
    goal = {}
    for k, c in enumerate(first.get("joint_constraints") or []):
        try:
            goal[str(c["joint_name"])] = float(c["position"])
        except (KeyError, TypeError, ValueError):
            raise MoveItFileError(
                f"{path}: goal_constraints[0].joint_constraints[{k}]: expected joint_name and position"
            ) from None
    if not goal:
        raise MoveItFileError(f"{path}: goal_constraints[0].joint_constraints: expected at least one")
    group = doc.get("group_name")
    return PlanRequest(str(group) if group else None, start, goal)


def _text(path: Path) -> str:
    """A file's text, under the input size cap, recorded as read (a result's provenance)."""
    try:
        text = read_text_limited(path)
    except InputTooLarge as exc:
        raise MoveItFileError(str(exc)) from None
    except UnicodeDecodeError:
        raise MoveItFileError(f"{path}: not a text file") from None
    note_read(path)
    return text


def _yaml(path: Path) -> dict:
    import yaml

    try:
        doc = yaml.safe_load(_text(path))
    except yaml.YAMLError as exc:
        raise MoveItFileError(f"{path}: not YAML: {str(exc).splitlines()[0]}") from None
    if not isinstance(doc, dict):
        raise MoveItFileError(f"{path}: expected a mapping at the top, got {type(doc).__name__}")
    return doc


def _apply(path: Path, obj: dict, n: int, objects: dict[str, list[Obstacle]]) -> None:
    """Carry out one collision object's operation on ``objects`` (id to its obstacles)."""
    oid = str(obj.get("id", f"object{n}"))
    where = f"{path}: world.collision_objects[{n}] ({oid})"
    op = obj.get("operation", 0)
    op = OPERATIONS.get(op, op) if isinstance(op, int) else str(op).lower()
    if op == "remove":  # without an id: every object
        if obj.get("id"):
            objects.pop(oid, None)
        else:
            objects.clear()
        return
    if op not in ("add", "append"):
        raise MoveItFileError(f"{where}: operation: {op!r} is not supported (add, append, remove)")
    if obj.get("planes"):
        raise MoveItFileError(f"{where}: planes: planes are not supported")
    pose = _yaml_pose(obj.get("pose"), where + ": pose")
    shapes: list[Obstacle] = []
    primitives, poses = obj.get("primitives") or [], obj.get("primitive_poses") or []
    if len(poses) > len(primitives):
        raise MoveItFileError(f"{where}: primitive_poses: more poses than primitives")
    for k, prim in enumerate(primitives):
        local = _yaml_pose(poses[k] if k < len(poses) else None, f"{where}: primitive_poses[{k}]")
        shapes.append(_obstacle(_primitive(prim, f"{where}: primitives[{k}]"), pose @ local, oid, pose))
    meshes, mesh_poses = obj.get("meshes") or [], obj.get("mesh_poses") or []
    for k, mesh in enumerate(meshes):
        local = _yaml_pose(mesh_poses[k] if k < len(mesh_poses) else None, f"{where}: mesh_poses[{k}]")
        shapes.append(_obstacle(("mesh", _yaml_mesh(mesh, f"{where}: meshes[{k}]")), pose @ local, oid, pose))
    if op == "add":
        objects[oid] = shapes
    else:
        objects.setdefault(oid, []).extend(shapes)


def _primitive(prim: dict, where: str) -> tuple[str, Any]:
    code = prim.get("type")
    kind = PRIMITIVES.get(code, "") if isinstance(code, int) else str(code).lower()
    if kind not in PRIMITIVES.values():
        raise MoveItFileError(f"{where}.type: expected box, sphere, cylinder or cone (1-4), got {prim.get('type')!r}")
    dims = prim.get("dimensions") or []
    count = {"box": 3, "sphere": 1, "cylinder": 2, "cone": 2}[kind]
    try:
        dims = [float(d) for d in dims]
    except (TypeError, ValueError):
        dims = []
    if len(dims) != count or not all(d > 0 and np.isfinite(d) for d in dims):
        raise MoveItFileError(
            f"{where}.dimensions: a {kind} needs {count} positive numbers, got {prim.get('dimensions')!r}"
        )
    if kind in ("cylinder", "cone"):
        return kind, (dims[1], dims[0])  # messages give [height, radius]; here radius, length
    return kind, tuple(dims)


def _yaml_mesh(mesh: dict, where: str) -> trimesh.Trimesh:
    try:
        vertices = np.array([_xyz(v) for v in mesh["vertices"]], dtype=float)
        faces = np.array([t["vertex_indices"] if isinstance(t, dict) else t for t in mesh["triangles"]], dtype=int)
    except (KeyError, TypeError, ValueError):
        raise MoveItFileError(f"{where}: expected vertices and triangles (vertex_indices)") from None
    if faces.ndim != 2 or faces.shape[1] != 3 or faces.min(initial=0) < 0 or faces.max(initial=0) >= len(vertices):
        raise MoveItFileError(f"{where}.triangles: expected three vertex indices each, within the vertices")
    return trimesh.Trimesh(vertices, faces, process=False)


def _xyz(value: Any) -> list[float]:
    if isinstance(value, dict):
        return [float(value.get(k, 0.0)) for k in "xyz"]
    return [float(v) for v in value]


def _yaml_pose(pose: Any, where: str) -> np.ndarray:
    if not pose:
        return np.eye(4)
    try:
        position = _xyz(pose.get("position", [0, 0, 0]))
        q = pose.get("orientation", [0, 0, 0, 1])
        quat = (
            [float(q.get(k, 0.0 if k != "w" else 1.0)) for k in "xyzw"]
            if isinstance(q, dict)
            else [float(v) for v in q]
        )
    except (AttributeError, TypeError, ValueError):
        raise MoveItFileError(f"{where}: expected position and orientation") from None
    if len(position) != 3 or len(quat) != 4 or not np.linalg.norm(quat) > 0:
        raise MoveItFileError(f"{where}: expected position [x, y, z] and orientation [x, y, z, w]")
    return _pose(position, quat)


def _pose(position: Sequence[float], quat: Sequence[float]) -> np.ndarray:
    T = np.eye(4)
    T[:3, :3], T[:3, 3] = quaternion_matrix(quat), position
    return T


def _joint_state(path: Path, state: Any, where: str) -> dict[str, float]:
    if not state:
        return {}
    names, positions = state.get("name") or [], state.get("position") or []
    if len(names) != len(positions):
        raise MoveItFileError(f"{path}: {where}: {len(names)} names but {len(positions)} positions")
    return {str(n): float(p) for n, p in zip(names, positions, strict=True)}


def _obstacle(shape: tuple[str, Any], T: np.ndarray, oid: str, frame: np.ndarray) -> Obstacle:
    """One shape of object ``oid`` (whose pose is ``frame``), placed at ``T``."""
    kind, value = shape
    R, t = T[:3, :3], T[:3, 3]
    if kind == "mesh":
        return make_mesh(value, R, t, 1.0, bool(value.is_watertight), oid, oid, frame)
    if kind == "cone":  # trimesh's cone stands on z = 0; MoveIt's (and FCL's) is centred
        radius, length = value
        cone = trimesh.creation.cone(radius=radius, height=length)
        cone.apply_translation((0, 0, -0.5 * length))
        return make_mesh(cone, R, t, 1.0, True, oid, oid, frame)
    return dataclasses.replace(make_primitive(kind, value, R, t, oid, oid), frame=frame.copy())
