"""The transfer config of one motion, built from the command line's options: the YAML of
``--config`` (default: the shipped ``transfer``) with the motion file, its tolerance, the
chosen variants and any ``--set KEY=VALUE`` overrides, validated by the strict loader for
each arm (:func:`arm_configs`). A scene config (one geodesic between ``scene.start`` and
``scene.goal``) is refused with a pointer to ``experiment``.
"""

from __future__ import annotations

import copy
from pathlib import Path

from geodesic_transfer.config.loading import load_experiment
from geodesic_transfer.config.overrides import apply_overrides
from geodesic_transfer.config.strict import load_yaml
from geodesic_transfer.errors import ConfigFileError
from geodesic_transfer.resources import config_name

SIDES = ("right", "left")  # the arms of `--arm both`, each into OUT/<side>
ARMS = (*SIDES, "both")


#: Variants that ``transfer --variants`` offers whatever the config defines: the
#: parameter-free CollisionIK baseline (the config's own entry of that name wins).
ALWAYS_AVAILABLE_VARIANTS = {"collision_ik": {"metric": "collision_ik"}}


def transfer_mapping(
    where: Path,
    motion: Path,
    *,
    tolerance: float | None = None,
    variants: str | list[str] | None = None,
    overrides: list[str] | tuple[str, ...] | None = None,
) -> dict:
    """The transfer config (a plain mapping) of the MMM file ``motion``: the YAML ``where``
    with the ``--set KEY=VALUE`` ``overrides`` applied, then the motion, its tolerance (rad)
    and the chosen variants (comma-separated names, in the config's order) set; bad input
    raises :class:`ConfigFileError`."""
    base = load_yaml(where)
    if not isinstance(base, dict):
        raise ConfigFileError(f"{where}: a transfer config is a mapping (name, robot, scene, variants, ...).")
    base = apply_overrides(base, overrides)
    for key in ("scene", "variants", "robot"):
        if base.get(key) is not None and not isinstance(base[key], dict):
            raise ConfigFileError(f"{where}: '{key}' must be a mapping, got {type(base[key]).__name__}.")
    scene = base.get("scene") or {}
    if "start" in scene or "goal" in scene:
        raise ConfigFileError(
            f"{config_name(where)}: this config is a scene/experiment config (one geodesic from scene.start "
            f"to scene.goal), not a transfer config; run it with `geodesic-transfer experiment {config_name(where)}`."
        )
    if tolerance is not None and not 0 < tolerance < float("inf"):
        raise ConfigFileError(f"--tolerance: must be a finite number > 0 (rad), got {tolerance}.")
    base["scene"] = base.get("scene") or {}
    given = base["scene"].get("motion") or {}
    if not isinstance(given, dict):
        raise ConfigFileError(f"{where}: 'scene.motion' must be a mapping.")
    base["scene"]["motion"] = dict(given, file=str(Path(motion).resolve()))
    if tolerance is not None:
        base["scene"]["motion"]["tolerance"] = tolerance
    base["name"] = base.get("name") or Path(motion).stem
    if variants is not None:
        base["variants"] = pick_variants(base.get("variants") or {}, variants)
    return base


def pick_variants(defined: dict, given: str | list[str]) -> dict:
    """The variants named in ``given`` (comma-separated or a list), in the config's order (a
    continuation's ``initial_guess`` names an earlier variant)."""
    names = given.split(",") if isinstance(given, str) else [str(v) for v in given]
    wanted = [v.strip() for v in names if v.strip()]
    if not wanted:
        raise ConfigFileError(
            f"--variants: {given!r} names no variant; give comma-separated names, or leave "
            "--variants out for all of the config's."
        )
    known = {**defined, **{k: v for k, v in ALWAYS_AVAILABLE_VARIANTS.items() if k not in defined}}
    unknown = [v for v in wanted if v not in known]
    if unknown:
        raise ConfigFileError(
            f"--variants: unknown {unknown}; the config defines {sorted(defined) or 'none'}, "
            f"and {', '.join(ALWAYS_AVAILABLE_VARIANTS)} is always available."
        )
    picked = {v: known[v] for v in known if v in wanted}
    for v, spec in picked.items():
        source = spec.get("initial_guess") if isinstance(spec, dict) else None
        if source is not None and source not in picked:
            raise ConfigFileError(
                f"--variants: '{v}' continues from '{source}' (its initial_guess); "
                f"add it: --variants {','.join([source, *picked])}."
            )
    return picked


def for_arm(base: dict, side: str, name: str) -> dict:
    """A copy of the transfer config ``base`` for one arm: robot and motion arm, run name."""
    config = copy.deepcopy(base)
    config["robot"] = dict(config.get("robot") or {}, arm=side)
    config["scene"]["motion"]["arm"] = side
    config["name"] = name
    return config


def arm_configs(base: dict, arm: str, data_dir=None) -> dict:
    """The loaded experiment config of each run of ``arm`` ('right', 'left' or 'both'), keyed
    by its run directory below OUT ('' for a single arm, else 'right' and 'left')."""
    if arm not in ARMS:
        raise ConfigFileError(f"arm: '{arm}' is not one of {', '.join(ARMS)}.")
    if arm != "both":
        return {"": load_experiment(for_arm(base, arm, base["name"]), data_dir=data_dir)}
    return {side: load_experiment(for_arm(base, side, f"{base['name']}_{side}"), data_dir=data_dir) for side in SIDES}
