"""Trajectory files: CSV, JSON, OMPL's state matrix (and OMPL.app ``.path``), and MCAP for ROS.

========  ===============================================================================
suffix    what is written
========  ===============================================================================
``.csv``  a header ``t, <coordinates>, v_<tangent>..., a_<tangent>...`` and one row per sample
``.json`` ``{"format": "oirrt3d-trajectory", "version": 1, "times", "positions", ...}``
``.txt``  OMPL's ``printAsMatrix``: one state per line, coordinates separated by spaces
``.path`` the same matrix, as OMPL.app writes and reads rigid-body paths (any rigid-body space)
``.mcap`` ROS 2 messages (the ``ros`` extra, ``mcap-ros2-support``): an arm's
          ``trajectory_msgs/msg/JointTrajectory`` on ``/trajectory``, a rigid body's
          ``nav_msgs/msg/Path`` (each pose stamped with its time) on ``/path``; each object
          the robot holds, a ``moveit_msgs/msg/AttachedCollisionObject`` on
          ``/attached_collision_object``
========  ===============================================================================

Every file is written whole or not at all (:func:`oirrt3d.files.write_atomic`). In the CSV, JSON
and MCAP forms a coordinate that wraps (an arm's continuous joint, a planar base's yaw:
:attr:`Layout.wraps`) is written unwrapped, each sample within half a turn of the one before,
from the start's value, as ROS joint trajectories expect; the state matrices keep the states.
"""

from __future__ import annotations

import io
import json
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from oirrt3d.files import write_atomic
from oirrt3d.trajectory import Trajectory

SUFFIXES = (".csv", ".json", ".txt", ".path", ".mcap")


@dataclass(frozen=True)
class Layout:
    """What a trajectory's numbers are: the names of the state's and the chart's coordinates,
    and for a rigid body its frame's poses (what ROS's ``nav_msgs/Path`` carries).

    Attributes
    ----------
    coordinates : tuple of str, n names
    tangent : tuple of str, d names
    rigid : bool
        A rigid body (``.path`` files and a ``nav_msgs/Path``), not an arm.
    positions, quaternions : (k, 3) float and (k, 4) float (x, y, z, w), or None
        The frame's pose at each sample (rigid bodies, for MCAP).
    wraps : tuple of int
        The coordinates that wrap, written unwrapped (see the module docstring).
    attached : tuple of dict
        The objects the robot holds, as ``moveit_msgs/AttachedCollisionObject`` messages
        (:func:`oirrt3d.moveit_messages.attached_object`), for MCAP.
    """

    coordinates: tuple[str, ...]
    tangent: tuple[str, ...]
    rigid: bool = False
    positions: np.ndarray | None = None
    quaternions: np.ndarray | None = None
    wraps: tuple[int, ...] = ()
    attached: tuple[dict, ...] = ()


def unwrapped(positions: np.ndarray, wraps: tuple[int, ...]) -> np.ndarray:
    """``positions (k, n)`` with the columns ``wraps`` made continuous: each sample moved by whole
    turns to within half a turn of the one before (the first as it is).
    """
    out = np.array(positions, dtype=float)
    if wraps and len(out) > 1:
        cols = list(wraps)
        steps = np.diff(out[:, cols], axis=0)
        steps = (steps + math.pi) % (2.0 * math.pi) - math.pi
        out[1:, cols] = out[0, cols] + np.cumsum(steps, axis=0)
    return out


def write_trajectory(out: str | Path, traj: Trajectory, layout: Layout) -> None:
    """Write ``traj`` in the format its suffix names (see the module docstring)."""
    out = Path(out)
    suffix = out.suffix.lower()
    if suffix == ".csv":
        write_atomic(out, csv_text(traj, layout))
    elif suffix == ".json":
        write_atomic(out, json.dumps(trajectory_json(traj, layout), indent=1) + "\n")
    elif suffix in (".txt", ".path"):
        if suffix == ".path" and not layout.rigid:
            raise ValueError(f"{out}: a .path file holds a rigid body's states; use .txt for this robot's matrix")
        write_atomic(out, matrix_text(traj.positions))
    elif suffix == ".mcap":
        write_atomic(out, mcap_bytes(traj, layout))
    else:
        raise ValueError(f"{out}: expected a file ending in {', '.join(SUFFIXES)}")


def csv_text(traj: Trajectory, layout: Layout) -> str:
    """The CSV form: header, then ``t, state..., velocity..., acceleration...`` rows."""
    header = ["t", *layout.coordinates, *(f"v_{n}" for n in layout.tangent), *(f"a_{n}" for n in layout.tangent)]
    table = np.column_stack([traj.times, unwrapped(traj.positions, layout.wraps), traj.velocities, traj.accelerations])
    return ",".join(header) + "\n" + "".join(",".join(repr(float(x)) for x in row) + "\n" for row in table)


def read_csv(path: str | Path) -> tuple[list[str], np.ndarray]:
    """A trajectory CSV's header and its ``(k, 1 + n + 2d)`` numbers."""
    lines = Path(path).read_text().splitlines()
    if not lines:
        raise ValueError(f"{path}: empty file, expected a header line")
    header = lines[0].split(",")
    rows = [[float(x) for x in line.split(",")] for line in lines[1:] if line.strip()]
    return header, np.array(rows).reshape(len(rows), len(header))


def trajectory_json(traj: Trajectory, layout: Layout) -> dict:
    """The JSON form (format ``oirrt3d-trajectory``, version 1)."""
    return {
        "format": "oirrt3d-trajectory",
        "version": 1,
        "coordinates": list(layout.coordinates),
        "tangent": list(layout.tangent),
        "duration": traj.duration,
        "limits": {"velocity": traj.limits.velocity.tolist(), "acceleration": traj.limits.acceleration.tolist()},
        "blend": traj.blend,
        "stops": traj.stops,
        "times": traj.times.tolist(),
        "positions": unwrapped(traj.positions, layout.wraps).tolist(),
        "velocities": traj.velocities.tolist(),
        "accelerations": traj.accelerations.tolist(),
    }


def matrix_text(states: np.ndarray) -> str:
    """OMPL's ``printAsMatrix``: a state per line, full precision."""
    return "".join(" ".join(repr(float(v)) for v in row) + "\n" for row in np.asarray(states, dtype=float))


def read_matrix(path: str | Path, dimension: int) -> np.ndarray:
    """A state matrix (``.txt`` or ``.path``) as ``(m, dimension)``; errors name the file and line."""
    rows = []
    for lineno, line in enumerate(Path(path).read_text().splitlines(), 1):
        if not line.strip():
            continue
        try:
            values = [float(v) for v in line.split()]
        except ValueError:
            raise ValueError(f"{path}:{lineno}: expected {dimension} numbers, got {line.strip()!r}") from None
        if len(values) != dimension or not all(map(math.isfinite, values)):
            raise ValueError(f"{path}:{lineno}: expected {dimension} finite numbers, got {line.strip()!r}")
        rows.append(values)
    return np.array(rows).reshape(len(rows), dimension)


# --------------------------------------------------------------------------- ROS 2 (MCAP)
_SEPARATOR = "=" * 80 + "\n"
_TIME = "int32 sec\nuint32 nanosec\n"
_HEADER = "builtin_interfaces/Time stamp\nstring frame_id\n"
_TYPES = {
    "std_msgs/Header": _HEADER,
    "builtin_interfaces/Time": _TIME,
    "builtin_interfaces/Duration": _TIME,
    "trajectory_msgs/JointTrajectory": "std_msgs/Header header\nstring[] joint_names\nJointTrajectoryPoint[] points\n",
    "trajectory_msgs/JointTrajectoryPoint": (
        "float64[] positions\nfloat64[] velocities\nfloat64[] accelerations\nfloat64[] effort\n"
        "builtin_interfaces/Duration time_from_start\n"
    ),
    "geometry_msgs/PoseStamped": "std_msgs/Header header\nPose pose\n",
    "geometry_msgs/Pose": "Point position\nQuaternion orientation\n",
    "geometry_msgs/Point": "float64 x\nfloat64 y\nfloat64 z\n",
    "geometry_msgs/Quaternion": "float64 x 0\nfloat64 y 0\nfloat64 z 0\nfloat64 w 1\n",
    "nav_msgs/Path": "std_msgs/Header header\ngeometry_msgs/PoseStamped[] poses\n",
    "moveit_msgs/AttachedCollisionObject": (
        "string link_name\nmoveit_msgs/CollisionObject object\nstring[] touch_links\n"
        "trajectory_msgs/JointTrajectory detach_posture\nfloat64 weight\n"
    ),
    "moveit_msgs/CollisionObject": (
        "std_msgs/Header header\ngeometry_msgs/Pose pose\nstring id\nobject_recognition_msgs/ObjectType type\n"
        "shape_msgs/SolidPrimitive[] primitives\ngeometry_msgs/Pose[] primitive_poses\n"
        "shape_msgs/Mesh[] meshes\ngeometry_msgs/Pose[] mesh_poses\nshape_msgs/Plane[] planes\n"
        "geometry_msgs/Pose[] plane_poses\nstring[] subframe_names\ngeometry_msgs/Pose[] subframe_poses\n"
        "byte ADD=0\nbyte REMOVE=1\nbyte APPEND=2\nbyte MOVE=3\nbyte operation\n"
    ),
    "object_recognition_msgs/ObjectType": "string key\nstring db\n",
    "shape_msgs/SolidPrimitive": (
        "uint8 BOX=1\nuint8 SPHERE=2\nuint8 CYLINDER=3\nuint8 CONE=4\nuint8 type\nfloat64[<=3] dimensions\n"
    ),
    "shape_msgs/Mesh": "MeshTriangle[] triangles\ngeometry_msgs/Point[] vertices\n",
    "shape_msgs/MeshTriangle": "uint32[3] vertex_indices\n",
    "shape_msgs/Plane": "float64[4] coef\n",
}
"""Each message type's text, by name."""

_POSE = ("geometry_msgs/Pose", "geometry_msgs/Point", "geometry_msgs/Quaternion")
_TRAJECTORY = ("std_msgs/Header", "builtin_interfaces/Time", "trajectory_msgs/JointTrajectoryPoint",
               "builtin_interfaces/Duration")  # fmt: skip
_DEFINITIONS = {
    "trajectory_msgs/msg/JointTrajectory": ("trajectory_msgs/JointTrajectory", _TRAJECTORY),
    "moveit_msgs/msg/AttachedCollisionObject": (
        "moveit_msgs/AttachedCollisionObject",
        (
            "moveit_msgs/CollisionObject",
            "std_msgs/Header",
            "builtin_interfaces/Time",
            *_POSE,
            "object_recognition_msgs/ObjectType",
            "shape_msgs/SolidPrimitive",
            "shape_msgs/Mesh",
            "shape_msgs/MeshTriangle",
            "shape_msgs/Plane",
            "trajectory_msgs/JointTrajectory",
            "trajectory_msgs/JointTrajectoryPoint",
            "builtin_interfaces/Duration",
        ),
    ),
    "nav_msgs/msg/Path": (
        "nav_msgs/Path",
        ("std_msgs/Header", "builtin_interfaces/Time", "geometry_msgs/PoseStamped", *_POSE),
    ),
}
"""Each topic's message type, and every type it names, in the order its definition lists them."""


def _definition(name: str) -> str:
    main, deps = _DEFINITIONS[name]
    return _TYPES[main] + "".join(f"{_SEPARATOR}MSG: {dep}\n{_TYPES[dep]}" for dep in deps)


def _stamp(seconds: float) -> dict:
    sec = math.floor(seconds)
    return {"sec": int(sec), "nanosec": min(int(round((seconds - sec) * 1e9)), 999_999_999)}


def mcap_bytes(traj: Trajectory, layout: Layout, frame_id: str = "world") -> bytes:
    """An MCAP file (ROS 2 CDR messages) holding the trajectory as one message, and then one
    message per object the robot holds.
    """
    try:
        from mcap_ros2.writer import Writer
    except ImportError:
        raise ValueError("MCAP output needs mcap-ros2-support: pip install 'oirrt3d[ros]'") from None
    buffer = io.BytesIO()
    writer = Writer(buffer)
    header = {"stamp": _stamp(0.0), "frame_id": frame_id}
    if layout.rigid:
        if layout.positions is None or layout.quaternions is None:
            raise ValueError("layout: a rigid body's MCAP needs the frame's positions and quaternions")
        name, topic = "nav_msgs/msg/Path", "/path"
        poses = [
            {
                "header": {"stamp": _stamp(float(t)), "frame_id": frame_id},
                "pose": {
                    "position": dict(zip("xyz", map(float, p), strict=True)),
                    "orientation": dict(zip("xyzw", map(float, q), strict=True)),
                },
            }
            for t, p, q in zip(traj.times, layout.positions, layout.quaternions, strict=True)
        ]
        message = {"header": header, "poses": poses}
    else:
        name, topic = "trajectory_msgs/msg/JointTrajectory", "/trajectory"
        points = [
            {
                "positions": q.tolist(),
                "velocities": v.tolist(),
                "accelerations": a.tolist(),
                "effort": [],
                "time_from_start": _stamp(float(t)),
            }
            for t, q, v, a in zip(
                traj.times, unwrapped(traj.positions, layout.wraps), traj.velocities, traj.accelerations, strict=True
            )
        ]
        message = {"header": header, "joint_names": list(layout.coordinates), "points": points}
    schema = writer.register_msgdef(name, _definition(name))
    writer.write_message(topic=topic, schema=schema, message=message, log_time=0, publish_time=0)
    if layout.attached:
        held = "moveit_msgs/msg/AttachedCollisionObject"
        schema = writer.register_msgdef(held, _definition(held))
        for obj in layout.attached:
            whole = {**obj, "object": {**obj["object"], "header": {**header, "frame_id": obj["link_name"]}},
                     "detach_posture": {"header": header, "joint_names": [], "points": []}, "weight": 0.0}  # fmt: skip
            writer.write_message(topic="/attached_collision_object", schema=schema, message=whole, log_time=0,
                                 publish_time=0)  # fmt: skip
    writer.finish()
    return buffer.getvalue()
