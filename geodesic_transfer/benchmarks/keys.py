"""Smoothness of the key configurations (``geodesic-transfer benchmark --keys``).

The key-pose IK (:mod:`geodesic_transfer.retarget.ik`) picks, among the configurations that
reach a hand target, the one nearest in M to the previous key. Two settings of the
``retarget`` config section can pull consecutive keys closer still: ``nearness_regularization``
(kg m^2 on the diagonal of the IK's nearness metric, which holds the light wrist joints in
place) and ``joint_margin`` (rad, how far inside the joint limits the keys stay). This
benchmark retargets each motion of :data:`MOTIONS` under each setting of :data:`SETTINGS`
(orientation off and on) and reports, per motion and setting:

* ``wrist_travel_rad``: sum over consecutive keys and the wrist joints (the arm's last two,
  on ARMAR-6 t78 and t8) of |delta q|; ``wrist_step_max_rad`` the largest single |delta q|;
* ``keys_on_margin``: keys with a joint within :data:`ON_MARGIN` rad of the box
  [lower + margin, upper - margin] (or outside it), of ``keys``;
* ``keypose_position_error_mm`` and ``keypose_orientation_error_deg``: mean and max over the
  keys of the hand's distance from its target and of the angle between the hand's and the
  mapped human hand's orientation, in the final key configurations (after they were moved
  out of collision), orientation also where the IK did not target it;
* for the settings of :data:`SOLVED`: M's and the default strict variant ``inv``'s
  ``velocity_limit_ratio`` at the human's timing, ``inv``'s ``length_ratio_to_kinetic`` (its
  l_M over M's) and whether ``inv`` is certified. Only those two variants are solved, without
  the mesh check and without retiming.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Collection, Mapping, Sequence
from dataclasses import replace
from typing import Any

import torch

from geodesic_transfer.config.experiment import RetargetConfig
from geodesic_transfer.config.loading import load_shipped_experiment
from geodesic_transfer.pipeline.experiment import prepare_scene, run_experiment
from geodesic_transfer.pipeline.keys import motion_segmentation as segmentation_of
from geodesic_transfer.pipeline.keys import scene_motion
from geodesic_transfer.retarget.ik import rotation_error

MOTIONS = ("reaching", "waving_short", "waving_long", "hand_to_mouth")
#: Setting name -> ``retarget`` config fields (``orientation_weight`` at its default): orientation
#: off and on, each at 0.02 rad margin without regularisation, and with either lever.
SETTINGS: dict[str, dict[str, Any]] = {
    f"{side}{suffix}": {"orientation": side == "on", "joint_margin": 0.02, "nearness_regularization": 0.0, **levers}
    for side in ("off", "on")
    for suffix, levers in (
        ("", {}),
        ("+reg0.01", {"nearness_regularization": 0.01}),
        ("+reg0.03", {"nearness_regularization": 0.03}),
        ("+margin0.05", {"joint_margin": 0.05}),
    )
}
#: The settings also solved (M and inv): position only and with orientation at the old
#: defaults, and the adopted default.
SOLVED = ("off", "on", "off+reg0.01")
ON_MARGIN = 1e-3  # rad: a key this close to the margin's box counts as on it
SOLVED_VARIANTS = ("kinetic", "inv")


def key_figures(arm, keys, joint_margin: float) -> dict[str, Any]:
    """The retargeting figures of the module docstring for the key configurations ``keys``
    (a :class:`~geodesic_transfer.scene.KeyConfigurations` of a motion) on ``arm``."""
    q = torch.as_tensor(keys.q, dtype=torch.float64)
    wrist = list(range(arm.dof - 2, arm.dof))
    steps = (q[1:] - q[:-1])[:, wrist].abs()
    lo, hi = arm.lower + joint_margin, arm.upper - joint_margin
    on_margin = ((q - lo) < ON_MARGIN) | ((hi - q) < ON_MARGIN)
    T = arm.link_pose(q)
    position = 1e3 * (T[:, :3, 3] - keys.hand_targets).norm(dim=-1)
    targets = keys.info["keyposes"].orientations_robot
    orientation = torch.rad2deg(rotation_error(targets, T[:, :3, :3]).norm(dim=-1))
    return {
        "keys": int(q.shape[0]),
        "wrist_joints": [arm.joint_names[j] for j in wrist],
        "wrist_travel_rad": round(float(steps.sum()), 3),
        "wrist_step_max_rad": round(float(steps.max()), 3) if len(steps) else 0.0,
        "keys_on_margin": int(on_margin.any(-1).sum()),
        "keypose_position_error_mm": {
            "mean": round(float(position.mean()), 2),
            "max": round(float(position.max()), 2),
        },
        "keypose_orientation_error_deg": {
            "mean": round(float(orientation.mean()), 1),
            "max": round(float(orientation.max()), 1),
        },
    }


def measure(
    name: str, retarget: Mapping[str, Any], *, solve: bool = True, data_dir=None, segmentation=None
) -> dict[str, Any]:
    """The figures of motion ``name`` (a shipped config) with its ``retarget`` section set to
    ``retarget`` (fields of :class:`~geodesic_transfer.config.experiment.RetargetConfig`);
    ``segmentation``: the motion's (:func:`motion_segmentation`), when already made."""
    config = load_shipped_experiment(name, mesh_check=False, data_dir=data_dir)
    settings = RetargetConfig(**retarget)
    settings.validate("retarget")
    config = replace(
        config,
        retarget=settings,
        timing="human",
        variants={v: config.variants[v] for v in SOLVED_VARIANTS},
    )
    start = time.perf_counter()
    if not solve:
        scene = prepare_scene(config, log=lambda m: None, segmentation=segmentation)
        return {**key_figures(scene.arm, scene.keys, settings.joint_margin), "seconds": _seconds(start)}
    result = run_experiment(config, log=lambda m: None, segmentation=segmentation)
    kinetic, inv = result.variants["kinetic"].scores, result.variants["inv"].scores
    return {
        **key_figures(result.arm, result.keys, settings.joint_margin),
        "velocity_limit_ratio": {"kinetic": kinetic["velocity_limit_ratio"], "inv": inv["velocity_limit_ratio"]},
        "inv_length_ratio_to_kinetic": inv["length_ratio_to_kinetic"],
        "inv_certified": inv["certified"],
        "seconds": _seconds(start),
    }


def motion_segmentation(name: str, data_dir=None):
    """The segmentation of the shipped motion config ``name`` (the same under every retarget
    setting: made once per motion)."""
    config = load_shipped_experiment(name, mesh_check=False, data_dir=data_dir)
    return segmentation_of(config, scene_motion(config, config.existing_motion_path()))


def _seconds(start: float) -> float:
    return round(time.perf_counter() - start, 2)


def run_keys(
    motions: Sequence[str] | None = None,
    settings: Mapping[str, Mapping[str, Any]] | None = None,
    *,
    solved: Collection[str] | None = None,
    data_dir=None,
    log: Callable[[str], None] = print,
) -> dict[str, Any]:
    """Every motion of ``motions`` (default :data:`MOTIONS`) under every setting of
    ``settings`` (default :data:`SETTINGS`): the figures of :func:`measure`, as JSON-ready
    data. ``solved``: the settings also solved (M and ``inv``: velocity ratios, l_M ratio,
    certificate), default :data:`SOLVED` (those of them in ``settings``)."""
    motions = MOTIONS if motions is None else tuple(motions)
    settings = SETTINGS if settings is None else settings
    solved = [label for label in (SOLVED if solved is None else solved) if label in settings]
    start = time.perf_counter()
    per_motion: dict[str, dict[str, Any]] = {}
    for name in motions:
        per_motion[name] = {}
        segmentation = motion_segmentation(name, data_dir)
        for label, retarget in settings.items():
            per_motion[name][label] = measure(
                name, retarget, solve=label in solved, data_dir=data_dir, segmentation=segmentation
            )
            figures = per_motion[name][label]
            log(
                f"[keys] {name} {label}: wrist travel {figures['wrist_travel_rad']} rad, key-pose error "
                f"max {figures['keypose_position_error_mm']['max']} mm ({figures['seconds']} s)"
            )
    defaults = RetargetConfig()
    fields = ("orientation", "joint_margin", "nearness_regularization")
    default = {key: getattr(defaults, key) for key in fields}
    return {
        "benchmark": "keys",
        "defaults": {**default, "orientation_weight": defaults.orientation_weight},
        "default_setting": next(
            (label for label, s in settings.items() if {k: s.get(k) for k in fields} == default), None
        ),
        "settings": {label: dict(retarget) for label, retarget in settings.items()},
        "on_margin_rad": ON_MARGIN,
        "solved_variants": list(SOLVED_VARIANTS),
        "solved_settings": solved,
        "motions": per_motion,
        "seconds": _seconds(start),
    }
