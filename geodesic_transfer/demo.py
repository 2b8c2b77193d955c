"""The main job on an embedded default: the table and arms-crossing scenes and the transfer
of a short MMM clip, written to ``OUT/`` with a ``report.md``.

Without a motion file the clip is the project's own SYNTHETIC reach
(``synthetic_reach.xml`` of the package's data, made by ``scripts/make_synthetic_motion.py``); given a KIT
recording (e.g. ``kit/take_book_from_shelf_right_arm_01.xml`` in the data directory) the same
command transfers that instead.
"""

from __future__ import annotations

from pathlib import Path

from geodesic_transfer.config.loading import load_experiment
from geodesic_transfer.config.strict import load_yaml
from geodesic_transfer.errors import ConfigFileError
from geodesic_transfer.motion import load_motion
from geodesic_transfer.pipeline.reproduce import run_many
from geodesic_transfer.resources import SYNTHETIC_CLIP, TRANSFER_CONFIG, shipped_config


def _transfer_name(motion: Path | None) -> str:
    """The demo's transfer experiment (and run directory) name."""
    return f"transfer_{(Path(motion) if motion else SYNTHETIC_CLIP).stem}"


def demo_configs(motion: Path | None = None, arm: str = "right", data_dir=None) -> dict:
    name = _transfer_name(motion)
    motion = Path(motion) if motion else SYNTHETIC_CLIP
    if not motion.is_file():
        raise ConfigFileError(f"motion file '{motion}' does not exist.")
    load_motion(motion)  # a file that is not an MMM motion is refused before the scenes run
    transfer = load_yaml(shipped_config(TRANSFER_CONFIG))
    transfer["name"] = name
    transfer["robot"]["arm"] = arm
    transfer["scene"]["motion"].update(file=str(motion.resolve()), arm=arm)
    return {
        "table": load_experiment(shipped_config("table")),
        "arms_crossing": load_experiment(shipped_config("arms_crossing")),
        name: load_experiment(transfer, data_dir=data_dir),
    }


def run_demo(
    out: Path,
    motion: Path | None = None,
    *,
    arm: str = "right",
    data_dir=None,
    overwrite=False,
    log=print,
    record: bool = True,
    progress: bool = False,
) -> int:
    configs = demo_configs(motion, arm, data_dir)
    transfer = _transfer_name(motion)
    if motion is None:
        what = "a transfer of the project's SYNTHETIC clip `synthetic_reach.xml`, which has no paper numbers"
    else:
        what = (
            f"a transfer of `{Path(motion).name}` with the transfer defaults; its cells show ours only "
            "(`reproduce` sets the paper's recordings, with their configs, beside the paper's numbers)"
        )
    note = (
        f"This demo runs two of `geodesic-transfer reproduce`'s experiments (table, arms crossing) "
        f"and `{transfer}`, {what}. The differences from the paper listed at the end are those of "
        "the reproduction; the ones about motions and segmentation concern the transfer rows of "
        "`reproduce`."
    )
    return run_many(
        configs,
        out,
        overwrite=overwrite,
        log=log,
        record=record,
        progress=progress,
        paper_only_rows=False,
        title="geodesic-transfer demo: table, arms crossing and a transfer",
        note=note,
    )
