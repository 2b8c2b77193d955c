"""URDF parsing into exact float64 values.

Only what kinematics, dynamics and geometry need is read: joints (type, parent, child,
origin, axis, limits), link inertials and visual/collision geometry. Numbers are parsed
with Python's ``float`` so joint origins are exact to the text (pytorch-kinematics rounds
them to float32). Every error names the element and its line.
"""

from __future__ import annotations

import importlib.util
import re
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from lxml import etree

from geodesic_transfer.errors import RobotModelError
from geodesic_transfer.rotations import rpy_matrices

JOINT_TYPES = ("revolute", "continuous", "prismatic", "fixed")
MOVABLE_TYPES = ("revolute", "continuous", "prismatic")


@dataclass(frozen=True)
class UrdfGeometry:
    """One visual or collision element: ``T_link_geom`` (4, 4) and its shape."""

    kind: str  # "mesh", "box", "cylinder", "sphere"
    T_link_geom: np.ndarray
    filename: str | None = None  # resolved absolute path for meshes, else None
    scale: tuple[float, ...] = (1.0, 1.0, 1.0)  # (sx, sy, sz)
    size: tuple[float, ...] = ()  # box: (sx, sy, sz); cylinder: (radius, length); sphere: (r,)
    rgba: tuple[float, ...] | None = None  # (r, g, b, a)


@dataclass(frozen=True)
class UrdfInertial:
    """Rigid-body inertia of a link: mass (kg), CoM and inertia about the CoM in the link frame."""

    mass: float
    com: np.ndarray  # (3,) m, link frame
    inertia: np.ndarray  # (3, 3) kg m^2 about the CoM, axes of the link frame


@dataclass(frozen=True)
class UrdfLink:
    name: str
    inertial: UrdfInertial | None
    visuals: tuple[UrdfGeometry, ...]
    collisions: tuple[UrdfGeometry, ...]


@dataclass(frozen=True)
class UrdfJoint:
    name: str
    type: str
    parent: str
    child: str
    T_parent_joint: np.ndarray  # (4, 4) origin of the joint frame in the parent link frame
    axis: np.ndarray  # (3,) unit axis in the joint frame
    lower: float | None
    upper: float | None
    velocity: float | None
    effort: float | None
    line: int | None


@dataclass(frozen=True)
class UrdfModel:
    """A parsed URDF: a tree of links joined by joints."""

    name: str
    source: str
    links: dict[str, UrdfLink]
    joints: dict[str, UrdfJoint]

    @property
    def root_link(self) -> str:
        children = {j.child for j in self.joints.values()}
        roots = [name for name in self.links if name not in children]
        return roots[0]

    def parent_joint(self, link: str) -> UrdfJoint | None:
        """The joint whose child is ``link`` (None for the root)."""
        for joint in self.joints.values():
            if joint.child == link:
                return joint
        return None

    def path_to_root(self, link: str) -> list[UrdfJoint]:
        """Joints from ``link`` up to the root, nearest first."""
        by_child = {j.child: j for j in self.joints.values()}
        path = []
        while link in by_child:
            joint = by_child[link]
            path.append(joint)
            link = joint.parent
        return path

    def path_between(self, base_link: str, end_link: str) -> list[UrdfJoint] | None:
        """Joints from ``base_link`` down to ``end_link``, base first; None when ``end_link``
        is not below ``base_link``."""
        end_path = self.path_to_root(end_link)[::-1]  # root -> end
        base_path = self.path_to_root(base_link)[::-1]
        if [j.name for j in end_path[: len(base_path)]] != [j.name for j in base_path]:
            return None
        return end_path[len(base_path) :]


def rpy_to_matrix(roll: float, pitch: float, yaw: float) -> np.ndarray:
    """URDF fixed-axis roll-pitch-yaw: R = Rz(yaw) Ry(pitch) Rx(roll)."""
    return rpy_matrices(np.array([roll, pitch, yaw], dtype=np.float64))


def _where(element) -> str:
    return f"<{element.tag}> at line {element.sourceline}"


def _floats(element, attribute: str, count: int, default: str | None = None) -> tuple[float, ...]:
    text = element.get(attribute, default)
    if text is None:
        raise RobotModelError(f"URDF {_where(element)} has no '{attribute}' attribute; it needs {count} numbers.")
    parts = text.split()
    try:
        values = tuple(float(p) for p in parts)
    except ValueError:
        values = ()
    if len(values) != count or not all(np.isfinite(values)):
        raise RobotModelError(
            f"URDF {_where(element)}: {attribute}='{text}' is not {count} finite numbers separated by spaces."
        )
    return values


def _origin(element) -> np.ndarray:
    T = np.eye(4)
    origin = element.find("origin")
    if origin is not None:
        xyz = _floats(origin, "xyz", 3, "0 0 0")
        rpy = _floats(origin, "rpy", 3, "0 0 0")
        T[:3, :3] = rpy_to_matrix(*rpy)
        T[:3, 3] = xyz
    return T


def resolve_mesh_path(filename: str, urdf_dir: Path) -> str:
    """Resolve ``package://pkg/rest`` (Python package or cmeel share dir) or a relative path."""
    if filename.startswith("file://"):
        return filename[len("file://") :]
    if filename.startswith("package://"):
        package, _, rest = filename[len("package://") :].partition("/")
        spec = importlib.util.find_spec(package.replace("-", "_"))
        candidates = []
        if spec is not None and spec.submodule_search_locations:
            candidates += [Path(p) / rest for p in spec.submodule_search_locations]
        # cmeel-packaged data (example-robot-data) lives under cmeel.prefix/share/<package>/
        for parent in urdf_dir.parents:
            if parent.name == "share":
                candidates.append(parent / package / rest)
        for parent in urdf_dir.parents:
            candidates.append(parent / rest)
        for candidate in candidates:
            if candidate.exists():
                return str(candidate)
        return str(candidates[0]) if candidates else filename
    path = Path(filename)
    return str(path if path.is_absolute() else urdf_dir / path)


def _geometry(element, urdf_dir: Path, materials: dict) -> UrdfGeometry:
    T = _origin(element)
    geometry = element.find("geometry")
    if geometry is None or len(geometry) == 0:
        raise RobotModelError(f"URDF {_where(element)} has no <geometry> with a shape inside.")
    shape = geometry[0]
    rgba = None
    material = element.find("material")
    if material is not None:
        color = material.find("color")
        if color is not None:
            rgba = _floats(color, "rgba", 4)
        elif material.get("name") in materials:
            rgba = materials[material.get("name")]
    if shape.tag == "mesh":
        filename = shape.get("filename")
        if not filename:
            raise RobotModelError(f"URDF {_where(shape)} has no 'filename' attribute.")
        scale = _floats(shape, "scale", 3, "1 1 1")
        return UrdfGeometry("mesh", T, resolve_mesh_path(filename, urdf_dir), scale, (), rgba)
    if shape.tag == "box":
        return UrdfGeometry("box", T, size=_floats(shape, "size", 3), rgba=rgba)
    if shape.tag == "cylinder":
        size = (_floats(shape, "radius", 1)[0], _floats(shape, "length", 1)[0])
        return UrdfGeometry("cylinder", T, size=size, rgba=rgba)
    if shape.tag == "sphere":
        return UrdfGeometry("sphere", T, size=_floats(shape, "radius", 1), rgba=rgba)
    raise RobotModelError(f"URDF {_where(shape)}: unknown geometry; allowed are <mesh>, <box>, <cylinder>, <sphere>.")


def _inertial(element) -> UrdfInertial | None:
    inertial = element.find("inertial")
    if inertial is None:
        return None
    T = _origin(inertial)
    mass_el = inertial.find("mass")
    if mass_el is None:
        raise RobotModelError(f"URDF {_where(inertial)} has no <mass value=...>.")
    mass = _floats(mass_el, "value", 1)[0]
    if mass < 0:
        raise RobotModelError(f"URDF {_where(mass_el)}: negative mass {mass}; masses are >= 0 kg.")
    inertia_el = inertial.find("inertia")
    I = np.zeros((3, 3))
    if inertia_el is not None:
        names = ("ixx", "ixy", "ixz", "iyy", "iyz", "izz")
        ixx, ixy, ixz, iyy, iyz, izz = (_floats(inertia_el, n, 1, "0")[0] for n in names)
        I = np.array([[ixx, ixy, ixz], [ixy, iyy, iyz], [ixz, iyz, izz]])
    R = T[:3, :3]
    return UrdfInertial(mass, T[:3, 3].copy(), R @ I @ R.T)


# The ARMAR-6 file (armar 1.1.0) writes rpy="a, b c": a stray comma that every parser rejects.
_STRAY_COMMA = re.compile(r'(rpy|xyz)="([^"]*)"')


def sanitize_urdf_text(text: str) -> str:
    """Repair known defects of published URDF files: commas inside ``xyz``/``rpy`` lists."""
    return _STRAY_COMMA.sub(lambda m: f'{m.group(1)}="{m.group(2).replace(",", " ")}"', text)


def parse_urdf(text: str, source: str = "<string>", urdf_dir: Path | None = None) -> UrdfModel:
    """Parse URDF text (already sanitised) into a :class:`UrdfModel`."""
    urdf_dir = urdf_dir or Path.cwd()
    try:
        root = etree.fromstring(text.encode(), parser=etree.XMLParser(remove_comments=True))
    except etree.XMLSyntaxError as error:
        raise RobotModelError(f"URDF {source} is not well-formed XML: {error}") from None
    if root.tag != "robot":
        raise RobotModelError(f"URDF {source}: the root element is <{root.tag}>, not <robot>.")
    materials = {}
    for material in root.findall("material"):
        color = material.find("color")
        if color is not None and material.get("name"):
            materials[material.get("name")] = _floats(color, "rgba", 4)
    links: dict[str, UrdfLink] = {}
    for element in root.findall("link"):
        name = element.get("name")
        if not name:
            raise RobotModelError(f"URDF {source}: {_where(element)} has no 'name'.")
        visuals = tuple(_geometry(v, urdf_dir, materials) for v in element.findall("visual"))
        collisions = tuple(_geometry(c, urdf_dir, materials) for c in element.findall("collision"))
        links[name] = UrdfLink(name, _inertial(element), visuals, collisions)
    joints: dict[str, UrdfJoint] = {}
    for element in root.findall("joint"):
        joints[element.get("name", "")] = _joint(element, links, source)
    if not links:
        raise RobotModelError(f"URDF {source} has no <link> elements.")
    model = UrdfModel(root.get("name", ""), source, links, joints)
    children = [j.child for j in joints.values()]
    if len(set(children)) != len(children):
        raise RobotModelError(f"URDF {source}: a link is the child of two joints; not a tree.")
    roots = [n for n in links if n not in set(children)]
    if len(roots) != 1:
        raise RobotModelError(f"URDF {source}: expected one root link, found {roots}.")
    return model


def _joint(element, links: dict[str, UrdfLink], source: str) -> UrdfJoint:
    name = element.get("name")
    if not name:
        raise RobotModelError(f"URDF {source}: {_where(element)} has no 'name'.")
    kind = element.get("type")
    if kind not in JOINT_TYPES:
        raise RobotModelError(
            f"URDF {source}: joint '{name}' ({_where(element)}) has type '{kind}'; "
            f"supported types are {', '.join(JOINT_TYPES)}."
        )
    ends = {}
    for tag in ("parent", "child"):
        el = element.find(tag)
        if el is None or not el.get("link"):
            raise RobotModelError(f"URDF {source}: joint '{name}' has no <{tag} link=...>.")
        if el.get("link") not in links:
            raise RobotModelError(
                f"URDF {source}: joint '{name}' <{tag}> names link '{el.get('link')}', which has no <link> element."
            )
        ends[tag] = el.get("link")
    axis = np.array([1.0, 0.0, 0.0])
    axis_el = element.find("axis")
    if axis_el is not None:
        axis = np.array(_floats(axis_el, "xyz", 3))
    norm = np.linalg.norm(axis)
    if kind != "fixed" and norm < 1e-12:
        raise RobotModelError(f"URDF {source}: joint '{name}' has a zero <axis>.")
    axis = axis / norm if norm > 0 else axis
    lower = upper = velocity = effort = None
    limit = element.find("limit")
    if limit is not None:
        lower = _floats(limit, "lower", 1, "0")[0]
        upper = _floats(limit, "upper", 1, "0")[0]
        velocity = _floats(limit, "velocity", 1, "0")[0] or None
        effort = _floats(limit, "effort", 1, "0")[0] or None
    elif kind in ("revolute", "prismatic"):
        raise RobotModelError(f"URDF {source}: {kind} joint '{name}' has no <limit> element.")
    if kind == "continuous":
        lower = upper = None  # the file gives none; limits come from configuration
    return UrdfJoint(
        name,
        kind,
        ends["parent"],
        ends["child"],
        _origin(element),
        axis,
        lower,
        upper,
        velocity,
        effort,
        element.sourceline,
    )


def load_urdf(path: str | Path) -> UrdfModel:
    """Read, sanitise and parse a URDF file."""
    path = Path(path)
    if not path.is_file():
        raise RobotModelError(f"URDF file '{path}' does not exist; pass the path of a .urdf file.")
    text = sanitize_urdf_text(path.read_text())
    return parse_urdf(text, source=str(path), urdf_dir=path.parent)
