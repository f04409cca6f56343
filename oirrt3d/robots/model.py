"""Robot descriptions: URDF (through yourdfpy) and SRDF read into one immutable model.

The model keeps what planning needs and nothing of the file's XML: links with their collision
geometry (meshes loaded, in the link frame), joints with their origins, axes, limits and mimic
rules, and the SRDF's groups, group states and disabled collision pairs. Visual meshes are not
read: the collision geometry is what is checked and drawn.
"""

from __future__ import annotations

import io
import math
import xml.etree.ElementTree as ET
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np
import trimesh

from oirrt3d.files import InputTooLarge, note_read, read_bytes_limited
from oirrt3d.meshes import MeshFileError, read_mesh

JOINT_KINDS = ("revolute", "continuous", "prismatic", "fixed")
"""The joint kinds of an arm's tree (a planar or floating base is the scene's ``base``)."""


class RobotFileError(ValueError):
    """A URDF or SRDF that cannot be used; the message names the file and what is wrong."""


@dataclass(frozen=True, eq=False)
class Geometry:
    """One collision shape of a link.

    Attributes
    ----------
    kind : {"mesh", "box", "cylinder", "sphere"}
    size : (k,) float
        Box sides (3), cylinder radius and length (2), sphere radius (1); empty for a mesh.
    origin : (4, 4) float
        Pose of the shape in the link frame.
    mesh : trimesh.Trimesh
        The shape as triangles in the link frame (a mesh's own, scaled; a tessellation for a
        primitive, for drawing and for bounds).
    convex : bool
        A mesh checked as a convex shape (FCL's GJK, whatever its triangle count): true for a
        mesh replaced by its hull (:func:`with_collision`).
    padding : float
        How far the shape as given may lie outside ``mesh`` (a simplified mesh's bound,
        :func:`with_collision`): the checks count it as touching within this distance.
    """

    kind: str
    size: np.ndarray
    origin: np.ndarray
    mesh: trimesh.Trimesh
    convex: bool = False
    padding: float = 0.0


@dataclass(frozen=True, eq=False)
class Link:
    """A link and its collision shapes (none for a frame-only link such as a tool point)."""

    name: str
    geometries: tuple[Geometry, ...]


@dataclass(frozen=True, eq=False)
class Joint:
    """A joint of the tree.

    Attributes
    ----------
    name, kind, parent, child : str
    origin : (4, 4) float
        The child frame at joint value 0, in the parent link's frame.
    axis : (3,) float
        Unit axis in the child frame (revolute, continuous, prismatic).
    lower, upper : float
        Limits (radians or metres); ``-pi, pi`` for a continuous joint, 0 for a fixed one.
    velocity : float
        The URDF's velocity limit (``inf`` when not given).
    mimic : (str, float, float) or None
        ``(joint, multiplier, offset)``: this joint's value is ``multiplier * q[joint] + offset``.
    limits_from : {"urdf", "continuous", "scene"}
        Where ``lower, upper`` come from: the URDF's ``<limit>``, a continuous joint's full turn,
        or the scene's ``joint_limits`` (:func:`with_joint_limits`).
    """

    name: str
    kind: str
    parent: str
    child: str
    origin: np.ndarray
    axis: np.ndarray
    lower: float
    upper: float
    velocity: float
    mimic: tuple[str, float, float] | None = None
    limits_from: str = "urdf"


@dataclass(frozen=True, eq=False)
class Semantics:
    """What an SRDF adds: groups (joint names, in order), named states, and the link pairs not
    to test for self-collision.

    A group or state the URDF cannot give (a joint or link it calls otherwise) is not refused
    with the whole file: it is left out, with the reason, in ``bad_groups`` / ``bad_states``;
    only a scene that uses it is an error. ``warnings`` says, line by line, what was left out
    (``oirrt3d check`` prints them).
    """

    groups: Mapping[str, tuple[str, ...]] = field(default_factory=dict)
    group_states: Mapping[str, dict[str, float]] = field(default_factory=dict)
    disabled: frozenset[frozenset[str]] = frozenset()
    bad_groups: Mapping[str, str] = field(default_factory=dict)
    bad_states: Mapping[str, str] = field(default_factory=dict)
    warnings: tuple[str, ...] = ()


@dataclass(frozen=True, eq=False)
class RobotModel:
    """A robot description: its links and joints in tree order from the root.

    Attributes
    ----------
    name : str
    root : str
        The link no joint leads to.
    links : dict of str to Link
    joints : tuple of Joint
        Every joint, parents before children.
    semantics : Semantics
    source : pathlib.Path or None
    """

    name: str
    root: str
    links: Mapping[str, Link]
    joints: tuple[Joint, ...]
    semantics: Semantics
    source: Path | None = None

    def joint(self, name: str) -> Joint:
        """The joint called ``name`` (KeyError otherwise)."""
        for j in self.joints:
            if j.name == name:
                return j
        raise KeyError(name)

    @property
    def joint_names(self) -> tuple[str, ...]:
        """Every joint's name, parents first."""
        return tuple(j.name for j in self.joints)


def resolve_uri(uri: str, base: Path, packages: Mapping[str, Path], source: Path) -> Path:
    """The file a URDF's mesh ``filename`` names.

    ``package://NAME/rest`` goes to ``packages[NAME]/rest``; without an entry for ``NAME``, to
    the first folder above the URDF named ``NAME`` (how a ROS package is laid out), then to
    ``rest`` beside the URDF's folder's parent. ``file://`` and plain paths are taken relative to
    the URDF's folder. Raises :class:`RobotFileError` naming the URI when nothing is found.
    """
    if uri.startswith("package://"):
        name, _, rest = uri[len("package://") :].partition("/")
        candidates = []
        if name in packages:
            candidates.append(Path(packages[name]) / rest)
        else:
            candidates += [parent / rest for parent in base.parents if parent.name == name]
            candidates.append(base.parent / rest)
        for c in candidates:
            if c.is_file():
                return c
        where = f"packages.{name} = {packages[name]}" if name in packages else f"no packages entry for {name!r}"
        raise RobotFileError(f"{source}: cannot find {uri} ({where}; see docs/scene-format.md)")
    path = Path(uri[len("file://") :] if uri.startswith("file://") else uri)
    path = path if path.is_absolute() else base / path
    if not path.is_file():
        raise RobotFileError(f"{source}: collision mesh {uri} does not exist ({path})")
    return path


def _geometry(collision, base: Path, packages: Mapping[str, Path], source: Path, link: str) -> Geometry:
    g = collision.geometry
    origin = np.eye(4) if collision.origin is None else np.asarray(collision.origin, dtype=float)
    if g.box is not None:
        size = np.asarray(g.box.size, dtype=float)
        return Geometry("box", size, origin, trimesh.creation.box(extents=size))
    if g.cylinder is not None:
        size = np.array([g.cylinder.radius, g.cylinder.length], dtype=float)
        return Geometry("cylinder", size, origin, trimesh.creation.cylinder(radius=size[0], height=size[1]))
    if g.sphere is not None:
        size = np.array([g.sphere.radius], dtype=float)
        return Geometry("sphere", size, origin, trimesh.creation.icosphere(subdivisions=2, radius=size[0]))
    if g.mesh is not None:
        path = resolve_uri(g.mesh.filename, base, packages, source)
        try:
            mesh = read_mesh(path)
        except MeshFileError as exc:
            raise RobotFileError(f"{source}: link {link}: {exc}") from None
        if g.mesh.scale is not None:
            mesh.apply_scale(np.broadcast_to(np.asarray(g.mesh.scale, dtype=float), 3))
        return Geometry("mesh", np.zeros(0), origin, mesh)
    raise RobotFileError(f"{source}: link {link}: a collision element with no geometry")


def load_urdf(
    path: str | Path, packages: Mapping[str, str | Path] | None = None, srdf: str | Path | None = None
) -> RobotModel:
    """Read a URDF (and optionally its SRDF) into a :class:`RobotModel`.

    Parameters
    ----------
    path : path
        The URDF file.
    packages : mapping of str to path, optional
        Where each ROS package named in a ``package://`` URI lies (see :func:`resolve_uri`).
    srdf : path, optional
        The robot's SRDF: groups, group states and the link pairs not to test for
        self-collision.

    Raises :class:`RobotFileError` (a ``ValueError``) for malformed XML, no links, a link with two
    parents or a cycle, an unsupported joint kind, a mesh that cannot be found or read, and a bad
    SRDF.
    """
    import yourdfpy  # the URDF parser; only robot files need it

    path = Path(path)
    if not path.is_file():
        raise RobotFileError(f"{path}: no such URDF file")
    # yourdfpy would recover from broken XML and read what it could: refuse it instead. The
    # file is parsed once, from its bytes (expat fed in pieces is quadratic in a long comment),
    # and yourdfpy gets it without comments (lxml refuses a comment over 10 MB)
    document = _xml_root(path)
    try:
        urdf = yourdfpy.URDF.load(
            io.BytesIO(ET.tostring(document)), build_scene_graph=False, load_meshes=False, load_collision_meshes=False
        )
    except Exception as exc:  # lxml and yourdfpy raise their own types for bad files
        raise RobotFileError(f"{path}: not a URDF file yourdfpy can read: {exc}") from None
    robot = urdf.robot
    for tag, read in (("link", robot.links), ("joint", robot.joints)):
        count = len(document.findall(tag))
        if len(read) != count:  # yourdfpy fell back to a lenient parse, as when lxml gives up
            raise RobotFileError(
                f"{path}: yourdfpy read {len(read)} of the {count} {tag}s (a text node of over 10 MB, which its"
                " XML parser refuses?)"
            )
    if not robot.links:
        raise RobotFileError(f"{path}: the URDF has no links")
    pkgs = {k: Path(v) for k, v in (packages or {}).items()}
    links = {}
    for link in robot.links:
        geoms = tuple(_geometry(c, path.parent, pkgs, path, link.name) for c in link.collisions)
        links[link.name] = Link(link.name, geoms)
    joints = [_joint(j, path, links) for j in robot.joints]
    root, ordered = _tree_order(joints, links, path)
    names = {j.name for j in ordered}
    for j in ordered:
        if j.mimic is not None and j.mimic[0] not in names:
            raise RobotFileError(f"{path}: joint {j.name} mimics {j.mimic[0]!r}, which is not a joint of the URDF")
    model = RobotModel(robot.name, root, links, ordered, Semantics(), path)
    if srdf is not None:
        model = RobotModel(robot.name, root, links, ordered, load_srdf(srdf, model), path)
    return model


def _joint(j, path: Path, links: Mapping[str, Link]) -> Joint:
    if j.type not in JOINT_KINDS:
        raise RobotFileError(
            f"{path}: joint {j.name}: type {j.type!r} is not supported inside the tree "
            f"(expected one of {', '.join(JOINT_KINDS)}; a moving base is the scene's robot.base)"
        )
    for end in (j.parent, j.child):
        if end not in links:
            raise RobotFileError(f"{path}: joint {j.name}: link {end!r} is not defined")
    origin = np.eye(4) if j.origin is None else np.asarray(j.origin, dtype=float)
    axis = np.array([1.0, 0.0, 0.0]) if j.axis is None else np.asarray(j.axis, dtype=float)
    if j.type != "fixed":
        norm = float(np.linalg.norm(axis))
        if not norm > 0:
            raise RobotFileError(f"{path}: joint {j.name}: axis is zero")
        axis = axis / norm
    lower = upper = 0.0
    velocity = math.inf
    if j.limit is not None and j.limit.velocity is not None:
        velocity = float(j.limit.velocity)
    if j.type == "continuous":
        lower, upper = -math.pi, math.pi
    elif j.type in ("revolute", "prismatic"):
        if j.limit is None or j.limit.lower is None or j.limit.upper is None:
            raise RobotFileError(f"{path}: joint {j.name}: a {j.type} joint needs <limit lower upper>")
        lower, upper = float(j.limit.lower), float(j.limit.upper)
        if not lower <= upper:
            raise RobotFileError(f"{path}: joint {j.name}: limit lower {lower} > upper {upper}")
    mimic = None
    if j.mimic is not None:
        mult = 1.0 if j.mimic.multiplier is None else float(j.mimic.multiplier)
        offset = 0.0 if j.mimic.offset is None else float(j.mimic.offset)
        mimic = (str(j.mimic.joint), mult, offset)
    limits_from = "continuous" if j.type == "continuous" else "urdf"
    return Joint(j.name, j.type, j.parent, j.child, origin, axis, lower, upper, velocity, mimic, limits_from)


def _tree_order(joints: list[Joint], links: Mapping[str, Link], path: Path) -> tuple[str, tuple[Joint, ...]]:
    """The root link and the joints parents first; a link with two parents, several roots or a
    cycle is refused.
    """
    by_child: dict[str, Joint] = {}
    for j in joints:
        if j.child in by_child:
            raise RobotFileError(f"{path}: link {j.child} has two parent joints ({by_child[j.child].name}, {j.name})")
        by_child[j.child] = j
    roots = [name for name in links if name not in by_child]
    if not roots:
        raise RobotFileError(f"{path}: the joints form a cycle (every link has a parent)")
    if len(roots) > 1:
        raise RobotFileError(f"{path}: the URDF is not one tree: links {', '.join(roots)} have no parent joint")
    children: dict[str, list[Joint]] = {}
    for j in joints:
        children.setdefault(j.parent, []).append(j)
    ordered, frontier = [], [roots[0]]
    while frontier:
        link = frontier.pop(0)
        for j in children.get(link, []):
            ordered.append(j)
            frontier.append(j.child)
    if len(ordered) != len(joints):
        looped = sorted({j.name for j in joints} - {j.name for j in ordered})
        raise RobotFileError(f"{path}: joints {', '.join(looped)} form a cycle not reached from the root")
    return roots[0], tuple(ordered)


def _xml_root(path: Path) -> ET.Element:
    """The root element of an XML file (under the input size cap), parsed in one call: linear
    in the file's size, whatever its comments.
    """
    note_read(path)
    try:
        data = read_bytes_limited(path)
    except InputTooLarge as exc:
        raise RobotFileError(str(exc)) from None
    try:
        return ET.fromstring(data)
    except ET.ParseError as exc:
        raise RobotFileError(f"{path}: malformed XML: {exc}") from None


def load_srdf(path: str | Path, model: RobotModel) -> Semantics:
    """Read an SRDF's groups (``<joint>``, ``<chain base_link tip_link>`` and nested
    ``<group>`` entries, in file order), group states and ``disable_collisions`` pairs, checked
    against ``model``. What the URDF cannot give is left out with a warning (see
    :class:`Semantics`); a file that is not XML, or missing, is refused.
    """
    path = Path(path)
    if not path.is_file():
        raise RobotFileError(f"{path}: no such SRDF file")
    root = _xml_root(path)
    groups, bad_groups = _groups(root, model)
    joint_names = set(model.joint_names)
    states: dict[str, dict[str, float]] = {}
    bad_states: dict[str, str] = {}
    for s in root.findall("group_state"):
        try:
            states[s.get("name", "")] = _group_state(s, joint_names)
        except RobotFileError as exc:
            bad_states[s.get("name", "")] = str(exc)
    disabled, skipped = _disabled(root, model)
    warnings = [f"{path}: group {g!r} left out: {why}" for g, why in bad_groups.items()]
    warnings += [f"{path}: group_state {s!r} left out: {why}" for s, why in bad_states.items()]
    warnings += [f"{path}: {why}" for why in skipped]
    return Semantics(groups, states, disabled, bad_groups, bad_states, tuple(warnings))


def _groups(root: ET.Element, model: RobotModel) -> tuple[dict[str, tuple[str, ...]], dict[str, str]]:
    """The SRDF's groups the URDF can give (joint names in order), and why each other one cannot."""
    joint_names = set(model.joint_names)
    by_child = {j.child: j for j in model.joints}
    raw = {g.get("name", ""): g for g in root.findall("group")}
    groups: dict[str, tuple[str, ...]] = {}
    bad_groups: dict[str, str] = {}

    def expand(name: str, seen: tuple[str, ...]) -> tuple[str, ...]:
        if name in groups:
            return groups[name]
        if name in bad_groups:
            raise RobotFileError(bad_groups[name])
        if name not in raw:
            raise RobotFileError(f"group {name!r} is not defined")
        if name in seen:
            raise RobotFileError(f"group {name!r} contains itself")
        out: list[str] = []
        for item in raw[name]:
            if item.tag == "joint":
                j = item.get("name", "")
                if j not in joint_names:
                    raise RobotFileError(f"joint {j!r} is not in the URDF")
                out.append(j)
            elif item.tag == "chain":
                out += _chain(item.get("base_link", ""), item.get("tip_link", ""), by_child)
            elif item.tag == "group":
                try:
                    out += expand(item.get("name", ""), (*seen, name))
                except RobotFileError as exc:
                    raise RobotFileError(f"its group {item.get('name', '')!r}: {exc}") from None
        groups[name] = tuple(dict.fromkeys(out))
        return groups[name]

    for name in raw:
        try:
            expand(name, ())
        except RobotFileError as exc:
            bad_groups[name] = str(exc)
    return groups, bad_groups


def _disabled(root: ET.Element, model: RobotModel) -> tuple[frozenset[frozenset[str]], list[str]]:
    """The ``disable_collisions`` pairs of links the URDF has, and a line for each other one."""
    disabled, skipped = set(), []
    for d in root.findall("disable_collisions"):
        a, b = d.get("link1", ""), d.get("link2", "")
        unknown = [link for link in (a, b) if link not in model.links]
        if unknown:
            skipped.append(f"disable_collisions {a!r} {b!r} left out: link {unknown[0]!r} is not in the URDF")
            continue
        disabled.add(frozenset((a, b)))
    return frozenset(disabled), skipped


def _group_state(s: ET.Element, joint_names: set[str]) -> dict[str, float]:
    values = {}
    for item in s.findall("joint"):
        j = item.get("name", "")
        if j not in joint_names:
            raise RobotFileError(f"joint {j!r} is not in the URDF")
        try:
            values[j] = float(item.get("value", "").split()[0])
        except (ValueError, IndexError):
            raise RobotFileError(f"joint {j}: value is not a number") from None
    return values


def _chain(base: str, tip: str, by_child: Mapping[str, Joint]) -> list[str]:
    """The moving joints from ``base`` down to ``tip``."""
    out, link = [], tip
    while link != base:
        if link not in by_child:
            raise RobotFileError(f"no chain from {base!r} to {tip!r} in the URDF")
        j = by_child[link]
        if j.kind != "fixed":
            out.append(j.name)
        link = j.parent
    return out[::-1]


def with_joint_limits(
    model: RobotModel, limits: Mapping[str, Sequence[float]], where: str = "joint_limits"
) -> RobotModel:
    """``model`` with the limits of some joints replaced: ``{joint: (lower, upper)}``, radians or
    metres, as a scene's ``joint_limits`` gives them (``where`` names it in errors). A continuous
    joint given limits becomes a revolute joint within them; a locked joint (``lower == upper``)
    given a range can be planned. Refused, naming the joint: an unknown or fixed joint, a value
    that is not two finite numbers with ``lower <= upper``.
    """
    known = {j.name: j for j in model.joints}
    for name, value in limits.items():
        if name not in known:
            raise RobotFileError(f"{where}: joint {name!r} is not in the URDF (joints: {', '.join(known)})")
        if known[name].kind == "fixed":
            raise RobotFileError(f"{where}: joint {name!r} is fixed: it has no limits to set")
        ok = isinstance(value, (list, tuple)) and len(value) == 2
        ok = ok and all(isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v) for v in value)
        if not ok or not value[0] <= value[1]:
            raise RobotFileError(f"{where}: joint {name!r}: expected [lower, upper] with lower <= upper, got {value!r}")
    joints = tuple(
        replace(j, kind="revolute" if j.kind == "continuous" else j.kind, lower=float(limits[j.name][0]),
                upper=float(limits[j.name][1]), limits_from="scene") if j.name in limits else j
        for j in model.joints
    )  # fmt: skip
    return replace(model, joints=joints)


COLLISION_MODES = ("mesh", "convex", "simplified")
"""How a robot's collision meshes are checked: as given, each as its convex hull, or each
decimated to at most :data:`SIMPLIFIED_FACES` triangles with its distance bound as padding."""

SIMPLIFIED_FACES = 1000
"""The triangles a mesh keeps with ``collision = "simplified"``."""


def with_collision(model: RobotModel, mode: str) -> RobotModel:
    """``model`` with its collision meshes as ``mode`` says (primitives are kept):

    * ``"mesh"``: as given;
    * ``"convex"``: each replaced by its convex hull (as MPlib does by default), checked as a
      convex shape. A hull holds its mesh, so what is free for the hulls is free for the meshes:
      the checks stay certified, a little conservative where a link is concave;
    * ``"simplified"``: each mesh over :data:`SIMPLIFIED_FACES` triangles decimated to that many
      (quadric decimation), with ``padding`` the largest distance of the given surface from the
      decimated one (:func:`simplified`). The checks count a shape as touching within its
      padding, so they stay certified for the meshes as given; concave links keep their shape.
    """
    if mode not in COLLISION_MODES:
        raise RobotFileError(f"collision: expected one of {', '.join(COLLISION_MODES)}, got {mode!r}")
    if mode == "mesh":
        return model

    def convert(g: Geometry) -> Geometry:
        if g.kind != "mesh":
            return g
        if mode == "convex":
            return replace(g, mesh=g.mesh.convex_hull, convex=True)
        if len(g.mesh.faces) <= SIMPLIFIED_FACES:
            return g
        mesh, padding = simplified(g.mesh, SIMPLIFIED_FACES)
        return replace(g, mesh=mesh, padding=padding)

    links = {
        name: replace(link, geometries=tuple(convert(g) for g in link.geometries)) for name, link in model.links.items()
    }
    return replace(model, links=links)


HELD = "held:"
"""The prefix of a held object's link and joint (:func:`with_held`): never a tool link."""


def with_held(model: RobotModel, held: Sequence[tuple[str, str, tuple[Geometry, ...]]]) -> RobotModel:
    """``model`` with each held object ``(name, link, geometries)`` as a link of its own,
    ``held:name``, fixed to ``link`` at its frame (the geometries' origins are in that frame).
    """
    links, joints = dict(model.links), list(model.joints)
    for name, link, geometries in held:
        if link not in links:
            raise RobotFileError(f"link: {link!r} is not a link of {model.name} (links: {', '.join(model.links)})")
        child = HELD + name
        if child in links:
            raise RobotFileError(f"name: the robot already holds {name!r}")
        links[child] = Link(child, tuple(geometries))
        joints.append(Joint(child, "fixed", link, child, np.eye(4), np.zeros(3), 0.0, 0.0, math.inf))
    return replace(model, links=links, joints=tuple(joints))


def simplified(mesh: trimesh.Trimesh, faces: int) -> tuple[trimesh.Trimesh, float]:
    """``mesh`` decimated to about ``faces`` triangles, and a bound on how far any point of
    ``mesh``'s surface lies from the decimated surface: over each triangle, its farthest
    vertex's distance plus its longest edge over sqrt(3) (no point of a triangle is farther than
    that from its nearest vertex, and the distance to a surface changes no faster than the point
    moves).
    """
    small = mesh.simplify_quadric_decimation(face_count=faces)
    _, distance, _ = trimesh.proximity.closest_point(small, mesh.vertices)
    corners = mesh.vertices[mesh.faces]  # (f, 3, 3)
    edges = np.linalg.norm(corners - np.roll(corners, 1, axis=1), axis=2).max(axis=1)
    return small, float(np.max(distance[mesh.faces].max(axis=1) + edges / math.sqrt(3.0)))


def triangle_counts(model: RobotModel) -> dict[str, int]:
    """Each link's collision triangles (meshes only; primitives are FCL's own shapes)."""
    return {
        name: sum(len(g.mesh.faces) for g in link.geometries if g.kind == "mesh") for name, link in model.links.items()
    }
