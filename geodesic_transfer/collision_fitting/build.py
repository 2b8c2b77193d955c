"""The whole robot's collision model: every link with collision meshes fitted
(:mod:`.fitting`), then both arms' self-collision pair sets derived (:mod:`.pairs`)."""

from __future__ import annotations

import importlib.metadata
from pathlib import Path
from typing import Any

from geodesic_transfer.collision.robot_geometry import BoxShape, CapsuleShape, CollisionModel, CompoundShape, Shape
from geodesic_transfer.collision_fitting import pairs as sc
from geodesic_transfer.collision_fitting.fitting import BOX_FACTOR, ENCLOSURE_PAD, fit_links, fit_record
from geodesic_transfer.robot.registry import ROBOTS, load_robot


def build_collision_model(
    robot: str = "armar6",
    *,
    seed: int = 0,
    samples: int | None = None,
    margin: float | None = None,
    mesh_margin: float | None = 0.02,
    box_factor: float = BOX_FACTOR,
    progress=None,
):
    """Fit every link with collision meshes, then derive both arms' self-collision pairs.

    Returns a :class:`~geodesic_transfer.collision.robot_geometry.CollisionModel` ready for
    :func:`~geodesic_transfer.collision.robot_geometry.save_collision_model`.
    """
    say = progress or (lambda msg: None)
    spec = ROBOTS[robot]
    arms = {side: load_robot(robot, side) for side in spec.arms}
    urdf = next(iter(arms.values())).urdf
    moving = {n for a in arms.values() for n in a.moving_links()}
    links = [n for n, link in urdf.links.items() if link.collisions]
    skipped = [n for n in urdf.links if n not in links]
    static = [n for n in links if n not in moving]
    say(f"fitting {len(links)} links ({len(static)} static: {', '.join(static)})")
    fits = fit_links(urdf, links, static, seed=seed, box_factor=box_factor)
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

    provenance = {
        "generated_by": "scripts/fit_capsules.py (geodesic_transfer.collision_fitting)",
        "armar_version": version("armar") if robot == "armar6" else None,
        "urdf": Path(spec.urdf_path()).name,
        "trimesh_version": version("trimesh"),
        "scipy_version": version("scipy"),
        "fit_seed": seed,
        "capsule_fit": "PCA axes + seeded random starts, Nelder-Mead over axis direction, "
        "axis offset and radius surplus; segment shrunk to enclosure; radius "
        f"+{ENCLOSURE_PAD:g} m",
        "box_fit": "link-frame AABB, or trimesh.bounds.oriented_bounds if >= 5 % smaller",
        "compound_fit": "greedy axis-aligned splits of the clipped mesh edges, <= 3 boxes, "
        "each split lowering the total volume by >= 15 %",
        "box_rule": f"static links only; box if volume <= {box_factor} x capsule volume; "
        f"compound if volume <= {box_factor} x the better single shape",
        "links_without_collision_geometry": skipped,
    }
    model = CollisionModel(robot, bodies, {}, {}, provenance, {})
    kw: dict[str, Any] = {"mesh_margin": mesh_margin}
    if samples is not None:
        kw["samples"] = samples
    if margin is not None:
        kw["margin"] = margin
    say(f"sampling self-collision pairs ({kw.get('samples', sc.DEFAULT_SAMPLES)} samples)")
    kept, excluded, record = sc.derive_pair_sets(arms, model, seed=seed, progress=say, **kw)
    return CollisionModel(robot, bodies, kept, excluded, provenance, record)
