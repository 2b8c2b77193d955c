"""Library entry points that compose pipeline stages, for :mod:`geodesic_transfer`'s public API.

:func:`transfer_motion` is ``geodesic-transfer transfer`` as a function: the transfer config
of one MMM motion, then one run per arm written to a run directory.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

from geodesic_transfer.config.experiment import CONFIG_DIR
from geodesic_transfer.pipeline.transfer import TransferOptions, TransferOutcome, run_transfer, transfer_mapping


def transfer_motion(
    motion: str | Path,
    out: str | Path,
    *,
    arm: str = "right",
    config: str | Path | None = None,
    variants: str | list[str] | None = None,
    tolerance: float | None = None,
    data_dir: str | Path | None = None,
    overwrite: bool = False,
    record: bool = False,
    log: Callable[[str], None] | None = None,
) -> TransferOutcome:
    """Transfer the human arm motion of the MMM file ``motion`` to the robot; the library form
    of ``geodesic-transfer transfer MOTION --out OUT``.

    Args:
        motion: path of an MMM ``.xml`` motion (KIT database or written by this library).
        out: run directory (``arm="both"``: ``out/right``, ``out/left`` and ``out/two_arms.json``).
        arm: "right", "left" or "both".
        config: transfer YAML (default: the shipped ``configs/transfer.yaml``).
        variants: the config's variants to run (comma-separated names or a list; default all).
        tolerance: segmentation tolerance (rad), overriding the config's.
        data_dir: the directory motions of the config resolve against.
        overwrite: replace a non-empty ``out``; record: also write ``recording.rrd`` (Rerun).
        log: called with each stage line (default: silent).

    Returns:
        the :class:`~geodesic_transfer.pipeline.transfer.TransferOutcome`: ``scores`` per run
        directory, the two-arm report, the uncertified variants and the exit ``code``.
    """
    where = Path(config) if config is not None else CONFIG_DIR / "transfer.yaml"
    base = transfer_mapping(where, Path(motion), tolerance=tolerance, variants=variants)
    options = TransferOptions(
        data_dir=None if data_dir is None else str(data_dir),
        overwrite=overwrite,
        record=record,
        log=log or (lambda message: None),
    )
    return run_transfer(base, arm, Path(out), options)
