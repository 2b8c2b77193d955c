"""The robot's collision model: one capsule or box per link, and the self-collision pair set.

The model lives in a project-owned JSON file per robot, ``<robot>_collision.json`` of the
package data (``geodesic_transfer/resources/data``; the robot entry names it), written by
``geodesic-transfer fit-collision ROBOT --out FILE`` (see :mod:`geodesic_transfer.collision_fitting.fitting` and
:mod:`geodesic_transfer.collision_fitting.pairs`). Format (lengths in metres, every shape
in its link's frame)::

    {
      "format": "geodesic_transfer.collision_model", "version": 1,
      "robot": "armar6", "units": "m",
      "provenance": {"armar_version": "1.1.0", "urdf": "armar6.urdf", ...},
      "bodies": {
        "<link>": {"type": "capsule", "a": [x, y, z], "b": [x, y, z], "radius": r, "fit": {...}},
        "<link>": {"type": "box", "center": [x, y, z], "rotation": [[3x3]],
                   "half_size": [hx, hy, hz], "fit": {...}},
        "<link>": {"type": "compound", "parts": [{"type": "box", ...}, ...], "fit": {...}},
      },
      "self_collision": {
        "samples": 20000, "seed": 0, "margin_m": 0.05, ...,
        "arms": {"right": {"kept": [{"link_a": ..., "link_b": ..., ...}],
                           "excluded": [{"link_a": ..., "link_b": ..., "reason": ...}]},
                 "left": {...}}
      }
    }

``link_a`` of a pair is always a moving link of that arm (the capsule on the robot side),
``link_b`` any other body. A compound body (several boxes/capsules, e.g. ARMAR-6's platform:
base and column) gives one region per part in the providers; its distance is the minimum
over its parts. ``rotation`` maps box coordinates to link coordinates (columns
are the box axes). :func:`load_collision_model` validates every field and raises
:class:`~geodesic_transfer.errors.CollisionModelError` naming it.

One concept, the collision model file: its format, its shapes and pair sets, and the loader
that checks every field of it.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import torch

from geodesic_transfer.collision.primitives import Box, Capsule
from geodesic_transfer.errors import CollisionModelError
from geodesic_transfer.resources import data_file
from geodesic_transfer.robot.registry import ROBOTS
from geodesic_transfer.robot.urdf import load_urdf

FORMAT = "geodesic_transfer.collision_model"
VERSION = 1
ARM_SIDES = ("right", "left", "arm")  # "arm": the one arm of a single-arm robot
TWO_ARM_SIDES = ("right", "left")  # the arms of a two-arm model
EXCLUSION_REASONS = ("adjacent", "always_touching", "never_close", "mesh_never_close")


def default_model_path(robot: str = "armar6") -> Path:
    """The collision model file of ``robot``: the file its entry names
    (:mod:`geodesic_transfer.robot.entry`), else ``<robot>_collision.json`` of the package's
    data (geodesic_transfer.resources)."""
    spec = ROBOTS.get(robot)
    path = spec.collision_path() if spec is not None else None
    return path if path is not None else data_file(f"{robot}_collision.json")


# --------------------------------------------------------------------------- shapes


def capsule_volume(length: float, radius: float) -> float:
    """pi r^2 L + 4/3 pi r^3 (m^3)."""
    return math.pi * radius**2 * length + 4.0 / 3.0 * math.pi * radius**3


def segment_distances(points: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Distances (N,) of points (N, 3) to the segment [a, b]."""
    d = b - a
    dd = float(d @ d)
    t = np.zeros(len(points)) if dd < 1e-24 else np.clip((points - a) @ d / dd, 0.0, 1.0)
    return np.linalg.norm(points - (a + t[:, None] * d), axis=1)


@dataclass(frozen=True)
class CapsuleShape:
    """Capsule fixed on ``link``: axis a-b (link frame, m) swept by a ball of ``radius``."""

    link: str
    a: np.ndarray
    b: np.ndarray
    radius: float
    fit: dict = field(default_factory=dict, compare=False, repr=False)
    kind = "capsule"

    @property
    def volume(self) -> float:
        return capsule_volume(float(np.linalg.norm(self.b - self.a)), self.radius)

    def outside_distance(self, points: np.ndarray) -> np.ndarray:
        """Per point (link frame): distance to the axis minus radius (<= 0 inside), m."""
        return segment_distances(np.asarray(points, dtype=np.float64), self.a, self.b) - self.radius

    def in_frame(self, T: torch.Tensor) -> Capsule:
        """The capsule under the pose(s) ``T`` (..., 4, 4) (link -> target frame)."""
        a = torch.as_tensor(self.a, dtype=T.dtype, device=T.device)
        b = torch.as_tensor(self.b, dtype=T.dtype, device=T.device)
        R, p = T[..., :3, :3], T[..., :3, 3]
        r = torch.full(T.shape[:-2], self.radius, dtype=T.dtype, device=T.device)
        return Capsule(R @ a + p, R @ b + p, r)

    def to_json(self) -> dict:
        out = {"type": "capsule", "a": self.a.tolist(), "b": self.b.tolist(), "radius": self.radius}
        if self.fit:
            out["fit"] = self.fit
        return out


@dataclass(frozen=True)
class BoxShape:
    """Box fixed on ``link``: ``{center + rotation y : |y_i| <= half_size_i}`` (link frame)."""

    link: str
    center: np.ndarray
    rotation: np.ndarray
    half_size: np.ndarray
    fit: dict = field(default_factory=dict, compare=False, repr=False)
    kind = "box"

    @property
    def volume(self) -> float:
        return float(8.0 * np.prod(self.half_size))

    def outside_distance(self, points: np.ndarray) -> np.ndarray:
        """Per point (link frame): max over axes of |y_i| - h_i (<= 0 inside), m."""
        local = (np.asarray(points, dtype=np.float64) - self.center) @ self.rotation
        return (np.abs(local) - self.half_size).max(axis=1)

    def in_frame(self, T: torch.Tensor) -> Box:
        c = torch.as_tensor(self.center, dtype=T.dtype, device=T.device)
        Rb = torch.as_tensor(self.rotation, dtype=T.dtype, device=T.device)
        h = torch.as_tensor(self.half_size, dtype=T.dtype, device=T.device)
        R, p = T[..., :3, :3], T[..., :3, 3]
        return Box(R @ c + p, R @ Rb, h.expand(*T.shape[:-2], 3))

    def to_json(self) -> dict:
        out = {
            "type": "box",
            "center": self.center.tolist(),
            "rotation": self.rotation.tolist(),
            "half_size": self.half_size.tolist(),
        }
        if self.fit:
            out["fit"] = self.fit
        return out


@dataclass(frozen=True)
class CompoundShape:
    """Several shapes fixed on ``link`` (their union); only for bodies that do not move with
    an arm (the providers need a single capsule on the robot side)."""

    link: str
    parts: tuple[CapsuleShape | BoxShape, ...]
    fit: dict = field(default_factory=dict, compare=False, repr=False)
    kind = "compound"

    @property
    def volume(self) -> float:
        """Sum of the parts' volumes (their union's volume when they do not overlap)."""
        return float(sum(p.volume for p in self.parts))

    def outside_distance(self, points: np.ndarray) -> np.ndarray:
        return np.min(np.stack([p.outside_distance(points) for p in self.parts]), axis=0)

    def to_json(self) -> dict:
        out: dict[str, Any] = {"type": "compound", "parts": [p.to_json() for p in self.parts]}
        if self.fit:
            out["fit"] = self.fit
        return out


Shape = CapsuleShape | BoxShape | CompoundShape


def body_parts(body: Shape) -> tuple[CapsuleShape | BoxShape, ...]:
    """The simple shapes of a body (itself unless compound)."""
    return body.parts if isinstance(body, CompoundShape) else (body,)


@dataclass(frozen=True)
class CollisionPair:
    """A self-collision pair of one arm: ``link_a`` moves with the arm; ``link_b`` is any other
    body. ``stats`` holds the sampling statistics (min/max distance, touching fraction)."""

    link_a: str
    link_b: str
    stats: dict = field(default_factory=dict, compare=False)


def both_arms(table: dict, of) -> tuple:
    """The pairs ``of(side)`` of the right and the left arm of ``table``, a pair (a, b) that
    both list (one link on each arm) once."""
    if not all(side in table for side in TWO_ARM_SIDES):
        raise CollisionModelError(
            f"a two-arm model needs the pairs of both arms; the collision model has: {', '.join(table) or 'none'}"
        )
    out, seen = [], set()
    for side in TWO_ARM_SIDES:
        for p in of(side):
            key = frozenset((p.link_a, p.link_b))
            if key not in seen:
                seen.add(key)
                out.append(p)
    return tuple(out)


@dataclass(frozen=True)
class ExcludedPair:
    link_a: str
    link_b: str
    reason: str  # one of EXCLUSION_REASONS
    stats: dict = field(default_factory=dict, compare=False)


@dataclass(frozen=True)
class CollisionModel:
    """Collision bodies per link and the kept/excluded self-collision pairs per arm."""

    robot: str
    bodies: dict[str, Shape]
    pairs: dict[str, tuple[CollisionPair, ...]]
    excluded: dict[str, tuple[ExcludedPair, ...]]
    provenance: dict = field(default_factory=dict)
    sampling: dict = field(default_factory=dict)
    path: Path | None = None

    def body(self, link: str) -> Shape:
        if link not in self.bodies:
            raise CollisionModelError(
                f"link '{link}' has no collision body in the model; bodies are: {', '.join(self.bodies)}"
            )
        return self.bodies[link]

    def self_pairs(self, side: str) -> tuple[CollisionPair, ...]:
        """The kept pairs of arm ``side``; ``"both"`` (a two-arm model): both arms' pairs,
        a pair between the two arms once (as the right arm lists it), unless the model gives
        a ``both`` set of its own."""
        if side == "both" and side not in self.pairs:
            return both_arms(self.pairs, self.self_pairs)
        if side not in self.pairs:
            raise CollisionModelError(
                f"the collision model has no self-collision pairs for arm '{side}'; "
                f"arms are: {', '.join(self.pairs) or 'none'}"
            )
        return self.pairs[side]

    def excluded_pairs(self, side: str) -> tuple[ExcludedPair, ...]:
        """The excluded pairs of arm ``side`` (``"both"``: of both arms, each pair once)."""
        if side == "both" and side not in self.excluded:
            return both_arms(self.excluded, lambda s: self.excluded.get(s, ()))
        return self.excluded.get(side, ())

    def to_json(self) -> dict:
        arms = {}
        for side in self.pairs:
            arms[side] = {
                "kept": [{"link_a": p.link_a, "link_b": p.link_b, **p.stats} for p in self.pairs[side]],
                "excluded": [
                    {"link_a": p.link_a, "link_b": p.link_b, "reason": p.reason, **p.stats}
                    for p in self.excluded.get(side, ())
                ],
            }
        return {
            "format": FORMAT,
            "version": VERSION,
            "robot": self.robot,
            "units": "m",
            "provenance": self.provenance,
            "bodies": {name: body.to_json() for name, body in self.bodies.items()},
            "self_collision": {**self.sampling, "arms": arms},
        }


def save_collision_model(model: CollisionModel, path: str | Path) -> Path:
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(model.to_json(), indent=1) + "\n")
    return path


# --------------------------------------------------------------------------- loading


def _fail(where: str, field_name: str, message: str) -> CollisionModelError:
    return CollisionModelError(f"{where}: {field_name}: {message}")


def _vector(where, name, value, n=3) -> np.ndarray:
    ok = (
        isinstance(value, list)
        and len(value) == n
        and all(isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v) for v in value)
    )
    if not ok:
        raise _fail(where, name, f"must be a list of {n} finite numbers (m), got {value!r}")
    return np.asarray(value, dtype=np.float64)


def _positive(where, name, value) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value) or value <= 0:
        raise _fail(where, name, f"must be a positive number (m), got {value!r}")
    return float(value)


def _body(where: str, link: str, spec: Any, key: str | None = None, allow_compound: bool = True) -> Shape:
    key = key or f"bodies.{link}"
    if not isinstance(spec, dict):
        raise _fail(where, key, f"must be an object with a 'type', got {type(spec).__name__}")
    kind = spec.get("type")
    fit = spec.get("fit", {})
    if not isinstance(fit, dict):
        raise _fail(where, f"{key}.fit", "must be an object")
    if kind == "capsule":
        for k in ("a", "b", "radius"):
            if k not in spec:
                raise _fail(where, f"{key}.{k}", "is missing (capsules need a, b, radius)")
        return CapsuleShape(
            link,
            _vector(where, f"{key}.a", spec["a"]),
            _vector(where, f"{key}.b", spec["b"]),
            _positive(where, f"{key}.radius", spec["radius"]),
            fit,
        )
    if kind == "box":
        for k in ("center", "rotation", "half_size"):
            if k not in spec:
                raise _fail(where, f"{key}.{k}", "is missing (boxes need center, rotation, half_size)")
        rot = spec["rotation"]
        if not isinstance(rot, list) or len(rot) != 3:
            raise _fail(where, f"{key}.rotation", "must be a 3x3 list of rows")
        R = np.stack([_vector(where, f"{key}.rotation[{i}]", row) for i, row in enumerate(rot)])
        if np.abs(R.T @ R - np.eye(3)).max() > 1e-6 or np.linalg.det(R) <= 0:
            raise _fail(where, f"{key}.rotation", "must be a proper rotation matrix (R^T R = I within 1e-6, det +1)")
        half = _vector(where, f"{key}.half_size", spec["half_size"])
        for i, h in enumerate(half):
            _positive(where, f"{key}.half_size[{i}]", float(h))
        return BoxShape(link, _vector(where, f"{key}.center", spec["center"]), R, half, fit)
    if kind == "compound" and allow_compound:
        parts = spec.get("parts")
        if not isinstance(parts, list) or not parts:
            raise _fail(where, f"{key}.parts", "must be a non-empty list of capsules/boxes")
        return CompoundShape(
            link,
            tuple(_part(where, link, part, f"{key}.parts[{i}]") for i, part in enumerate(parts)),
            fit,
        )
    allowed = "'capsule', 'box' or 'compound'" if allow_compound else "'capsule' or 'box'"
    raise _fail(where, f"{key}.type", f"must be {allowed}, got {kind!r}")


def _part(where, link, spec, key) -> CapsuleShape | BoxShape:
    """One part of a compound body: a capsule or a box."""
    shape = _body(where, link, spec, key, allow_compound=False)
    assert not isinstance(shape, CompoundShape)  # allow_compound=False never builds one
    return shape


def _pair_list(where, key, items, bodies, excluded: bool):
    if not isinstance(items, list):
        raise _fail(where, key, "must be a list of pairs")
    out: list[CollisionPair | ExcludedPair] = []
    for i, item in enumerate(items):
        k = f"{key}[{i}]"
        if not isinstance(item, dict):
            raise _fail(where, k, "must be an object with link_a and link_b")
        for end in ("link_a", "link_b"):
            name = item.get(end)
            if not isinstance(name, str):
                raise _fail(where, f"{k}.{end}", f"must be a link name, got {name!r}")
            if name not in bodies:
                raise _fail(where, f"{k}.{end}", f"unknown link '{name}' (not in bodies)")
        if item["link_a"] == item["link_b"]:
            raise _fail(where, k, f"pairs a link with itself ('{item['link_a']}')")
        stats = {n: v for n, v in item.items() if n not in ("link_a", "link_b", "reason")}
        if excluded:
            reason = item.get("reason")
            if reason not in EXCLUSION_REASONS:
                raise _fail(where, f"{k}.reason", f"must be one of {', '.join(EXCLUSION_REASONS)}, got {reason!r}")
            out.append(ExcludedPair(item["link_a"], item["link_b"], reason, stats))
        else:
            out.append(CollisionPair(item["link_a"], item["link_b"], stats))
    return tuple(out)


def parse_collision_model(
    data: Any, where: str = "<collision model>", links=None, path: Path | None = None
) -> CollisionModel:
    """Validate a decoded JSON document. ``links``: the robot's link names (to check names)."""
    if not isinstance(data, dict):
        raise _fail(where, "<root>", f"must be a JSON object, got {type(data).__name__}")
    if data.get("format") != FORMAT:
        raise _fail(where, "format", f"must be '{FORMAT}', got {data.get('format')!r}")
    if data.get("version") != VERSION:
        raise _fail(where, "version", f"must be {VERSION}, got {data.get('version')!r}")
    robot = data.get("robot")
    if not isinstance(robot, str) or not robot:
        raise _fail(where, "robot", f"must be a robot name, got {robot!r}")
    if data.get("units", "m") != "m":
        raise _fail(where, "units", f"must be 'm', got {data.get('units')!r}")
    raw_bodies = data.get("bodies")
    if not isinstance(raw_bodies, dict) or not raw_bodies:
        raise _fail(where, "bodies", "must be a non-empty object link -> shape")
    if links is None:
        links = _robot_links(robot, where)
    links = set(links)
    bodies = {}
    for link, spec in raw_bodies.items():
        if link not in links:
            raise _fail(
                where,
                f"bodies.{link}",
                f"unknown link '{link}' (not a link of {robot}; links are: {', '.join(sorted(links))})",
            )
        bodies[link] = _body(where, link, spec)
    sc = data.get("self_collision")
    if not isinstance(sc, dict):
        raise _fail(where, "self_collision", "must be an object with 'arms'")
    arms = sc.get("arms")
    if not isinstance(arms, dict):
        raise _fail(where, "self_collision.arms", "must be an object arm -> {kept, excluded}")
    pairs, excluded = {}, {}
    for side, spec in arms.items():
        key = f"self_collision.arms.{side}"
        if side not in ARM_SIDES:
            raise _fail(where, key, f"unknown arm '{side}'; arms are: {', '.join(ARM_SIDES)}")
        if not isinstance(spec, dict) or "kept" not in spec:
            raise _fail(where, f"{key}.kept", "is missing")
        pairs[side] = _pair_list(where, f"{key}.kept", spec["kept"], bodies, False)
        excluded[side] = _pair_list(where, f"{key}.excluded", spec.get("excluded", []), bodies, True)
    provenance = data.get("provenance", {})
    if not isinstance(provenance, dict):
        raise _fail(where, "provenance", "must be an object")
    sampling = {k: v for k, v in sc.items() if k != "arms"}
    return CollisionModel(robot, bodies, pairs, excluded, provenance, sampling, path)


def _robot_links(robot: str, where: str) -> list[str]:
    if robot not in ROBOTS:
        raise _fail(where, "robot", f"unknown robot '{robot}'; known: {', '.join(ROBOTS)}")
    return list(load_urdf(ROBOTS[robot].urdf_path()).links)


def load_collision_model(path: str | Path | None = None, *, links=None, robot: str = "armar6") -> CollisionModel:
    """Load and validate a collision model (default: the file of ``robot``'s entry, for
    ARMAR-6 the shipped ``armar6_collision.json``).

    ``links``: the robot's link names used to check every link name (default: read from
    the robot's URDF).
    """
    path = Path(path) if path is not None else default_model_path(robot)
    where = str(path)
    if not path.is_file():
        raise CollisionModelError(
            f"{where}: collision model file does not exist; generate it with "
            "'geodesic-transfer fit-collision ROBOT --out FILE' or pass the path of an existing file."
        )
    try:
        data = json.loads(path.read_text())
    except json.JSONDecodeError as error:
        raise CollisionModelError(
            f"{where}: malformed JSON at line {error.lineno} column {error.colno}: {error.msg}"
        ) from None
    return parse_collision_model(data, where, links, path)
