"""Loading an experiment config: a YAML file, a shipped config's name or a mapping, validated.

:func:`load_experiment` parses and validates the schema (:mod:`geodesic_transfer.config.experiment`),
writes the barrier defaults into the config and resolves the motion's data directory
(:func:`with_data_dir`); :func:`load_experiment_file` adds the ``--set`` overrides and refuses a
transfer config, :func:`load_shipped_experiment` reads a config shipped with the package.
"""

from __future__ import annotations

from dataclasses import MISSING, fields, replace
from pathlib import Path

from geodesic_transfer.config.data_dir import default_data_dir, no_data_dir_message
from geodesic_transfer.config.experiment import ExperimentConfig
from geodesic_transfer.config.overrides import apply_overrides
from geodesic_transfer.config.strict import load_yaml, parse_dataclass
from geodesic_transfer.config.variants import BARRIER_PARAMS, VariantConfig
from geodesic_transfer.errors import ConfigFileError
from geodesic_transfer.metrics.barriers import BARRIER_KINDS
from geodesic_transfer.resources import config_file, shipped_config


def with_data_dir(config: ExperimentConfig, data_dir: str | Path | None = None) -> ExperimentConfig:
    """``config`` with the data directory its motion resolves against made absolute:
    ``data_dir`` (``--data-dir``), else the config's own ``data_dir``, else
    :func:`default_data_dir` (``$GEODESIC_TRANSFER_DATA``); with none of them, the folder of
    an absolute motion file, and a relative one is refused, naming the three ways. The one
    place a motion path is resolved (:func:`load_experiment` calls it); the config records
    the directory, so a run's config.yaml reproduces it. A scene without a motion is
    returned as it is."""
    if config.scene.motion is None:
        return config
    given = data_dir or config.data_dir or default_data_dir()
    if given:
        return replace(config, data_dir=str(Path(given).expanduser().resolve()))
    file = Path(config.scene.motion.file)
    if file.is_absolute():
        return replace(config, data_dir=str(file.parent))
    raise ConfigFileError(no_data_dir_message(f"scene.motion.file: '{file}'"))


def load_experiment(source: str | Path | dict, *, data_dir: str | Path | None = None) -> ExperimentConfig:
    """Load and validate an experiment from a YAML file or a mapping. Barrier parameters left
    out take the barrier's default (the compact barrier's n), written into the config, so a
    run's config.yaml keeps reproducing it if a default changes. A motion's data directory is
    resolved here (:func:`with_data_dir`; ``data_dir``, e.g. ``--data-dir``,
    wins over the config's)."""
    data = load_yaml(source) if not isinstance(source, dict) else source
    config = parse_dataclass(ExperimentConfig, data)
    config = replace(config, variants={name: _with_barrier_defaults(v) for name, v in config.variants.items()})
    return with_data_dir(config, data_dir)


def _with_barrier_defaults(variant: VariantConfig) -> VariantConfig:

    if variant.metric != "barrier" or variant.barrier is None:
        return variant
    kind = variant.barrier
    defaults = {
        f.name: f.default
        for f in fields(BARRIER_KINDS[kind])
        if f.name in BARRIER_PARAMS[kind] and f.default is not MISSING and getattr(variant, f.name) is None
    }
    return replace(variant, **defaults) if defaults else variant


def load_shipped_experiment(name: str, *, mesh_check: bool | None = None, data_dir=None) -> ExperimentConfig:
    """The shipped config ``name``, with ``evaluation.mesh_check`` set when given (benchmarks
    leave the slow mesh check out), its motion resolved against ``data_dir`` when given."""
    data = load_yaml(shipped_config(name))
    if mesh_check is not None:
        data.setdefault("evaluation", {})["mesh_check"] = mesh_check
    return load_experiment(data, data_dir=data_dir)


def load_experiment_file(
    given: str | Path, overrides: list[str] | tuple[str, ...] | None = None, *, data_dir=None
) -> ExperimentConfig:
    """The experiment of a config file (``given``: a path, or a shipped config's name) with
    the ``--set KEY=VALUE`` ``overrides`` applied and its motion resolved against ``data_dir``
    (``--data-dir``) when given; a transfer config (its motion file left
    for ``transfer`` to set) is refused with a pointer to that command."""

    path = config_file(given)
    data = load_yaml(path)
    scene = data.get("scene") if isinstance(data, dict) else None
    motion = scene.get("motion") if isinstance(scene, dict) else None
    if isinstance(motion, dict) and not motion.get("file"):
        raise ConfigFileError(
            f"{given}: this is a transfer config (its scene.motion.file is empty: `transfer` sets it from "
            f"its MOTION argument), not an experiment config; use `geodesic-transfer transfer MOTION.xml "
            f"--config {given}`."
        )
    return load_experiment(apply_overrides(data, overrides), data_dir=data_dir)
