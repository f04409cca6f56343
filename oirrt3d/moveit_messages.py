"""MoveIt's collision objects in ROS message form (plain dicts, as YAML and MCAP carry them):
``moveit_msgs/CollisionObject`` of a world object and ``moveit_msgs/AttachedCollisionObject`` of
a held one (:mod:`oirrt3d.moveit` writes them to planning-scene YAML, and
:mod:`oirrt3d.trajectory_files` to MCAP beside a trajectory).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from oirrt3d.obstacles import Attached, Obstacle, cells_as_boxes
from oirrt3d.rotations import matrix_xyzw

PRIMITIVES = {1: "box", 2: "sphere", 3: "cylinder", 4: "cone"}
"""``shape_msgs/SolidPrimitive`` type codes."""


def objects_of(obstacles: Sequence[Obstacle]) -> dict[str, list[Obstacle]]:
    """The obstacles by object, in order; a point cloud's cells as their merged boxes (MoveIt's
    files have no cells).
    """
    out: dict[str, list[Obstacle]] = {}
    for o in obstacles:
        out.setdefault(o.key, []).extend(cells_as_boxes(o))
    return out


def shape_in(o: Obstacle, frame: np.ndarray) -> tuple[str, Any, np.ndarray]:
    """``(kind, size or mesh, pose in the object's frame)`` of one shape of an object at ``frame``."""
    if o.kind == "mesh":
        local = o.local if o.local is not None else o.mesh
        return "mesh", local, np.linalg.inv(frame) @ o.pose
    T = np.eye(4)
    T[:3, :3], T[:3, 3] = o.rotation, o.position
    return o.kind, o.size, np.linalg.inv(frame) @ T


def pose_message(T: np.ndarray) -> dict:
    """A ``geometry_msgs/Pose`` of the transform ``T (4, 4)``."""
    x, y, z = (float(v) for v in T[:3, 3])
    qx, qy, qz, qw = (float(v) for v in matrix_xyzw(T[:3, :3]))
    return {"position": {"x": x, "y": y, "z": z}, "orientation": {"x": qx, "y": qy, "z": qz, "w": qw}}


def collision_object(oid: str, shapes: Sequence[Obstacle], frame_id: str) -> dict:
    """A ``moveit_msgs/CollisionObject`` (ROS message form) of one object."""
    frame = shapes[0].pose
    obj: dict[str, Any] = {"id": oid, "header": {"frame_id": frame_id}, "pose": pose_message(frame)}
    codes = {v: k for k, v in PRIMITIVES.items()}
    for o in shapes:
        kind, value, T = shape_in(o, frame)
        if kind == "mesh":
            mesh = {"vertices": [dict(zip("xyz", map(float, v), strict=True)) for v in value.vertices],
                    "triangles": [{"vertex_indices": [int(i) for i in f]} for f in value.faces]}  # fmt: skip
            obj.setdefault("meshes", []).append(mesh)
            obj.setdefault("mesh_poses", []).append(pose_message(T))
        else:
            dims = [float(v) for v in value]
            if kind == "cylinder":
                dims = [dims[1], dims[0]]  # messages give height, radius
            obj.setdefault("primitives", []).append({"type": codes[kind], "dimensions": dims})
            obj.setdefault("primitive_poses", []).append(pose_message(T))
    obj["operation"] = 0
    return obj


def attached_object(held: Attached) -> dict:
    """A ``moveit_msgs/AttachedCollisionObject`` (ROS message form) of a held object, its shapes
    in its link's frame.
    """
    return {"link_name": held.link, "object": collision_object(held.name, held.shapes, held.link),
            "touch_links": list(held.touch_links)}  # fmt: skip
