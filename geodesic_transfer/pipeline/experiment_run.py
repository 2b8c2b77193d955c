"""One experiment into its run directory, the flow of ``geodesic-transfer experiment``: the
directory is checked before any work, the experiment solved, then its files written (nothing is
written when the solve fails).

Nothing here prints: the caller reports the returned
:class:`~geodesic_transfer.pipeline.transfer.TransferOutcome`, as for a transfer (one run
directory, no two-arm report).
"""

from __future__ import annotations

from pathlib import Path

from geodesic_transfer.config.experiment import ExperimentConfig
from geodesic_transfer.pipeline import experiment, outputs
from geodesic_transfer.pipeline.transfer import TransferOptions, TransferOutcome


def run_experiment_into(config: ExperimentConfig, out: Path, options: TransferOptions) -> TransferOutcome:
    """Run ``config`` and write it into ``out`` (``options``: overwrite, record, log, progress;
    its ``data_dir`` is not used, the config's motion being resolved when it loaded)."""
    out = Path(out)
    outputs.prepare_output_dir(out, options.overwrite, create=False)  # refused before any work
    result = experiment.run_experiment(config, log=options.log, progress=options.progress)
    scores = outputs.write_run(result, out, overwrite=options.overwrite, record=options.record)
    return TransferOutcome({"": scores}, None, {result.config.name: result.uncertified()})
