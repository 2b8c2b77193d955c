"""Library entry points that compose pipeline stages, for :mod:`geodesic_transfer`'s public API.

:func:`transfer_motion` is ``geodesic-transfer transfer`` as a function: the transfer config
of one MMM motion, then one run per arm written to a run directory.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

from geodesic_transfer.config.data_dir import motion_file
from geodesic_transfer.config.transfer import transfer_mapping
from geodesic_transfer.pipeline.transfer import TransferOptions, TransferOutcome, run_transfer
from geodesic_transfer.resources import TRANSFER_CONFIG, config_file, shipped_config


def transfer_motion(
    motion: str | Path,
    out: str | Path,
    *,
    arm: str = "right",
    config: str | Path | None = None,
    variants: str | list[str] | None = None,
    tolerance: float | None = None,
    overrides: list[str] | None = None,
    data_dir: str | Path | None = None,
    overwrite: bool = False,
    record: bool = False,
    log: Callable[[str], None] | None = None,
) -> TransferOutcome:
    """Transfer the human arm motion of the MMM file ``motion`` to the robot; the library form
    of ``geodesic-transfer transfer MOTION --out OUT``.

    Args:
        motion: an MMM ``.xml`` motion (KIT database or written by this library): a path, a path
            relative to ``data_dir``, or the shipped ``synthetic_reach.xml``.
        out: run directory (``arm="both"``: ``out/right``, ``out/left`` and ``out/two_arms.json``).
        arm: "right", "left" or "both".
        config: transfer YAML, a path or a shipped config's name (default: the shipped ``transfer``).
        variants: the config's variants to run (comma-separated names or a list; default all).
        tolerance: segmentation tolerance (rad), overriding the config's.
        overrides: ``KEY=VALUE`` config overrides, as ``--set`` on the command line.
        data_dir: the directory motions of the config resolve against.
        overwrite: replace a non-empty ``out``; record: also write ``recording.rrd`` (Rerun).
        log: called with each stage line (default: silent).

    Returns:
        the :class:`~geodesic_transfer.pipeline.transfer.TransferOutcome`: ``scores`` per run
        directory, the two-arm report, the uncertified variants and the exit ``code``.
    """
    where = config_file(config) if config is not None else shipped_config(TRANSFER_CONFIG)
    path = motion_file(motion, data_dir)
    base = transfer_mapping(where, path, tolerance=tolerance, variants=variants, overrides=overrides)
    options = TransferOptions(
        data_dir=None if data_dir is None else str(data_dir),
        overwrite=overwrite,
        record=record,
        log=log or (lambda message: None),
    )
    return run_transfer(base, arm, Path(out), options)
