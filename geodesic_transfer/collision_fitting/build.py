"""The whole robot's collision model: every link with collision geometry fitted
(:mod:`.fitting`), then every arm's self-collision pair set derived (:mod:`.pairs`). The robot
is a registry name or a robot entry file (:mod:`geodesic_transfer.robot.entry`); this is what
``geodesic-transfer fit-collision ROBOT --out FILE`` runs."""

from __future__ import annotations

import importlib.metadata
from pathlib import Path
from typing import Any

from geodesic_transfer.collision.robot_geometry import BoxShape, CapsuleShape, CollisionModel, CompoundShape, Shape
from geodesic_transfer.collision_fitting import pairs as sc
from geodesic_transfer.collision_fitting.fitting import ENCLOSURE_PAD, fit_links, fit_record
from geodesic_transfer.errors import CollisionModelError
from geodesic_transfer.robot.registry import load_robot, robot_spec


def build_collision_model(
    robot: str | Path = "armar6",
    *,
    seed: int = 0,
    samples: int | None = None,
    margin: float | None = None,
    mesh_margin: float | None = 0.02,
    box_factor: float | None = None,
    max_boxes: int | None = None,
    split_gain: float | None = None,
    progress=None,
):
    """Fit every link with collision geometry (and the entry's ``collision_from_visual`` links),
    then derive every arm's self-collision pairs. ``box_factor``, ``max_boxes`` and
    ``split_gain`` (None: the robot entry's ``fit``) are the shape rules of
    :func:`~geodesic_transfer.collision_fitting.fitting.fit_link`.

    Returns a :class:`~geodesic_transfer.collision.robot_geometry.CollisionModel` ready for
    :func:`~geodesic_transfer.collision.robot_geometry.save_collision_model`.
    """
    say = progress or (lambda msg: None)
    spec = robot_spec(robot)
    box_factor = spec.fit.box_factor if box_factor is None else box_factor
    max_boxes = spec.fit.max_boxes if max_boxes is None else max_boxes
    split_gain = spec.fit.split_gain if split_gain is None else split_gain
    if max_boxes < 1 or not 0 < split_gain < 1 or box_factor <= 0:
        raise CollisionModelError(
            f"shape rules box_factor {box_factor}, max_boxes {max_boxes}, split_gain {split_gain}: "
            "give box_factor > 0, max_boxes >= 1 and 0 < split_gain < 1."
        )
    arms = {side: load_robot(robot, side) for side in spec.arms}
    urdf = next(iter(arms.values())).urdf
    for link in spec.collision_from_visual:
        if link not in urdf.links:
            raise CollisionModelError(
                f"{spec.source or spec.name}: collision_from_visual: '{link}' is not a link of {urdf.source}."
            )
    moving = {n for a in arms.values() for n in a.moving_links()}
    visual = set(spec.collision_from_visual)
    links = [n for n, link in urdf.links.items() if link.collisions or (n in visual and link.visuals)]
    skipped = [n for n in urdf.links if n not in links]
    static = [n for n in links if n not in moving]
    say(f"fitting {len(links)} links ({len(static)} static: {', '.join(static)})")
    fits = fit_links(
        urdf,
        links,
        static,
        seed=seed,
        box_factor=box_factor,
        max_boxes=max_boxes,
        split_gain=split_gain,
        visual_links=visual,
        link_rules=spec.fit.links,
    )
    bodies: dict[str, Shape] = {}
    for name, fit in fits.items():
        record = fit_record(fit)
        if fit.shape == "capsule":
            bodies[name] = CapsuleShape(name, fit.capsule.a, fit.capsule.b, fit.capsule.radius, record)
        elif fit.shape == "box":
            assert fit.box is not None  # a box is chosen only where one was fitted
            bodies[name] = BoxShape(name, fit.box.center, fit.box.rotation, fit.box.half_size, record)
        else:
            assert fit.compound is not None  # a compound is chosen only where one was fitted
            bodies[name] = CompoundShape(
                name, tuple(BoxShape(name, b.center, b.rotation, b.half_size) for b in fit.compound), record
            )
        say(f"  {name:16s} {fit.shape:8s} volume / hull = {fit.volume_ratio:.3f}")

    def version(dist):
        try:
            return importlib.metadata.version(dist)
        except importlib.metadata.PackageNotFoundError:
            return None

    package = spec.urdf.package
    provenance = {
        "generated_by": "geodesic-transfer fit-collision (geodesic_transfer.collision_fitting)",
        "urdf_package": package,
        "urdf_package_version": version(package) if package else None,
        "urdf": Path(spec.urdf_path()).name,
        "trimesh_version": version("trimesh"),
        "scipy_version": version("scipy"),
        "fit_seed": seed,
        "capsule_fit": "PCA axes + seeded random starts, Nelder-Mead over axis direction, "
        "axis offset and radius surplus; segment shrunk to enclosure; radius "
        f"+{ENCLOSURE_PAD:g} m",
        "box_fit": "link-frame AABB, or trimesh.bounds.oriented_bounds if >= 5 % smaller",
        "compound_fit": f"greedy axis-aligned splits of the clipped mesh edges, <= {max_boxes} boxes, "
        f"each split lowering the total volume by >= {100 * (1 - split_gain):.3g} %"
        + "".join(f"; {link}: <= {n} boxes, >= {100 * (1 - g):.3g} %" for link, (n, g) in spec.fit.links.items()),
        "box_rule": f"static links only; box if volume <= {box_factor} x capsule volume; "
        f"compound if volume <= {box_factor} x the better single shape",
        "primitives": "a link whose only collision element is a sphere or a cylinder is the capsule of it "
        "(a sphere: zero length; a cylinder: its axis segment and radius), a box on a static link the box itself; "
        "other primitives enter fits as enclosing polyhedra",
        "links_fitted_to_visual_meshes": [n for n in links if n in visual and not urdf.links[n].collisions],
        "links_without_collision_geometry": skipped,
    }
    model = CollisionModel(spec.name, bodies, {}, {}, provenance, {})
    kw: dict[str, Any] = {"mesh_margin": mesh_margin}
    if samples is not None:
        kw["samples"] = samples
    if margin is not None:
        kw["margin"] = margin
    say(f"sampling self-collision pairs ({kw.get('samples', sc.DEFAULT_SAMPLES)} samples)")
    kept, excluded, record = sc.derive_pair_sets(arms, model, seed=seed, progress=say, torso=spec.torso, **kw)
    return CollisionModel(spec.name, bodies, kept, excluded, provenance, record)
