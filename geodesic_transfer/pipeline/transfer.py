"""One motion transfer, the flow of ``geodesic-transfer transfer`` (and of each motion of
``geodesic-transfer batch``): the transfer config of a motion, then one run per arm into its
run directory (``--arm both``: ``OUT/right``, ``OUT/left`` and ``OUT/two_arms.json``).

Nothing here prints: the caller reports the returned :class:`TransferOutcome`.
"""

from __future__ import annotations

import copy
import json
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

from geodesic_transfer.config.experiment import load_experiment
from geodesic_transfer.config.strict import load_yaml
from geodesic_transfer.errors import EXIT_OK, EXIT_SOLVER_FAILURE, ConfigFileError
from geodesic_transfer.files import write_atomic
from geodesic_transfer.pipeline import experiment, outputs
from geodesic_transfer.pipeline.outputs import ARM_DIRECTORIES, TWO_ARMS_REPORT, prepare_output_dir, remove_run_files
from geodesic_transfer.pipeline.two_arms import two_arm_report

#: Variants that ``transfer --variants`` offers whatever the config defines: the
#: parameter-free CollisionIK baseline (the config's own entry of that name wins).
ALWAYS_AVAILABLE_VARIANTS = {"collision_ik": {"metric": "collision_ik"}}
ARMS = ("right", "left", "both")


def transfer_mapping(
    where: Path, motion: Path, *, tolerance: float | None = None, variants: str | list[str] | None = None
) -> dict:
    """The transfer config (a plain mapping) of the MMM file ``motion``: the YAML ``where``
    with the motion, its tolerance (rad) and the chosen variants (comma-separated names, in
    the config's order) set; bad input raises :class:`ConfigFileError`."""
    base = load_yaml(where)
    if not isinstance(base, dict):
        raise ConfigFileError(f"{where}: a transfer config is a mapping (name, robot, scene, variants, ...).")
    for key in ("scene", "variants", "robot"):
        if base.get(key) is not None and not isinstance(base[key], dict):
            raise ConfigFileError(f"{where}: '{key}' must be a mapping, got {type(base[key]).__name__}.")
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
    by its run directory below OUT ('' for a single arm, else 'right' and 'left'); ``data_dir``
    is recorded as the directory motion paths resolve against."""
    if arm not in ARMS:
        raise ConfigFileError(f"arm: '{arm}' is not one of {', '.join(ARMS)}.")
    if arm != "both":
        return {"": load_experiment(for_arm(base, arm, base["name"]), data_dir=data_dir)}
    return {
        side: load_experiment(for_arm(base, side, f"{base['name']}_{side}"), data_dir=data_dir)
        for side in ARM_DIRECTORIES
    }


@dataclass(frozen=True)
class TransferOptions:
    """How runs are made and written: ``data_dir`` that motions resolve against, ``overwrite``
    a non-empty OUT, ``record`` a recording.rrd, ``log`` of stage lines, ``progress`` bars."""

    data_dir: str | None = None
    overwrite: bool = False
    record: bool = True
    log: Callable[[str], None] = field(default=lambda message: None)
    progress: bool = False


@dataclass(frozen=True)
class TransferOutcome:
    """What a transfer wrote: ``scores`` per run directory ('' or 'right'/'left', each that
    run's scores.json), the two-arm report (``--arm both``), the uncertified variants per
    experiment name (a solver failure) and the exit code they mean."""

    scores: dict[str, dict]
    two_arms: dict | None
    uncertified: dict[str, dict[str, str]]

    @property
    def code(self) -> int:
        return EXIT_SOLVER_FAILURE if any(self.uncertified.values()) else EXIT_OK


def run_transfer(base: dict, arm: str, out: Path, options: TransferOptions) -> TransferOutcome:
    """Transfer the motion of ``base`` (:func:`transfer_mapping`) for ``arm`` into ``out``.

    ``both``: each arm is transferred on its own (the other held at its rest configuration,
    as in a single-arm run) into OUT/right and OUT/left; then the two executed trajectories
    are checked together for arm-arm contact (OUT/two_arms.json). Every run is solved before
    anything is written: a failure leaves no half a result."""
    out = Path(out)
    configs = arm_configs(base, arm, options.data_dir)
    prepare_output_dir(out, options.overwrite, create=False)  # refused before any work
    results = {
        where: experiment.run_experiment(config, log=options.log, progress=options.progress)
        for where, config in configs.items()
    }
    if arm != "both":
        scores = outputs.write_run(results[""], out, overwrite=options.overwrite, record=options.record)
        return TransferOutcome({"": scores}, None, {results[""].config.name: results[""].uncertified()})
    # an earlier pair report goes first (new arm directories must not pair with it); a single
    # run's files only once both arms are written (an interruption keeps that run whole)
    (out / TWO_ARMS_REPORT).unlink(missing_ok=True)
    scores = {
        side: outputs.write_run(results[side], out / side, overwrite=options.overwrite, record=options.record)
        for side in configs
    }
    remove_run_files(out)
    report = two_arm_report(results["right"], results["left"])
    write_atomic(out / TWO_ARMS_REPORT, json.dumps(report, indent=2) + "\n")
    return TransferOutcome(scores, report, {r.config.name: r.uncertified() for r in results.values()})
