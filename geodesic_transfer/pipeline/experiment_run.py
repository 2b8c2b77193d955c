"""One experiment into its run directory, the flow of ``geodesic-transfer experiment``: the
directory is checked before any work, the experiment solved, then its files written (nothing is
written when the solve fails).

Nothing here prints: the caller reports the returned
:class:`~geodesic_transfer.pipeline.transfer.TransferOutcome`, as for a transfer (one run
directory, no two-arm report; an experiment of both arms, ``robot.arm: both``, is written as
``transfer --arm both`` writes its joint run).
"""

from __future__ import annotations

from pathlib import Path

from geodesic_transfer.config.experiment import ExperimentConfig
from geodesic_transfer.pipeline import experiment, outputs
from geodesic_transfer.pipeline.joint_arms import run_two_arms, split_config
from geodesic_transfer.pipeline.transfer import TransferOptions, TransferOutcome, write_two_arm_run


def run_experiment_into(config: ExperimentConfig, out: Path, options: TransferOptions) -> TransferOutcome:
    """Run ``config`` and write it into ``out`` (``options``: overwrite, record, log, progress;
    its ``data_dir`` is not used, the config's motion being resolved when it loaded)."""
    out = Path(out)
    outputs.prepare_output_dir(out, options.overwrite, create=False)  # refused before any work
    if config.robot.arm == "both":  # both arms as one geodesic: written as `transfer --arm both`
        joint = run_two_arms(split_config(config), log=options.log, progress=options.progress)
        return write_two_arm_run(joint, out, options)
    result = experiment.run_experiment(config, log=options.log, progress=options.progress)
    scores = outputs.write_run(result, out, overwrite=options.overwrite, record=options.record)
    return TransferOutcome({"": scores}, None, {result.config.name: result.uncertified()})
