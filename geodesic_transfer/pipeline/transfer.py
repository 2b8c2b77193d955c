"""One motion transfer, the flow of ``geodesic-transfer transfer`` (and of each motion of
``geodesic-transfer batch``): given the transfer config of a motion (built by
:func:`geodesic_transfer.config.transfer.transfer_mapping`), one run per arm into its run
directory (``--arm both``: ``OUT/right``, ``OUT/left``, the joint trajectories
``OUT/joint_trajectory_<variant>.csv`` and ``OUT/two_arms.json``; ``sequential``: each arm on
its own, then a check of the two).

Nothing here prints: the caller reports the returned :class:`TransferOutcome`.
"""

from __future__ import annotations

import json
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

from geodesic_transfer.config.transfer import arm_configs
from geodesic_transfer.errors import EXIT_OK, EXIT_SOLVER_FAILURE
from geodesic_transfer.files import write_atomic
from geodesic_transfer.pipeline import experiment, outputs
from geodesic_transfer.pipeline.joint_arms import TwoArmResult, run_two_arms
from geodesic_transfer.pipeline.outputs import (
    TWO_ARMS_REPORT,
    prepare_output_dir,
    remove_run_files,
    write_joint_trajectories,
)
from geodesic_transfer.pipeline.two_arms import two_arm_report


@dataclass(frozen=True)
class TransferOptions:
    """How runs are made and written: ``data_dir`` that motions resolve against, ``overwrite``
    a non-empty OUT, ``record`` a recording.rrd, ``log`` of stage lines, ``progress`` bars."""

    data_dir: str | None = None
    overwrite: bool = False
    record: bool = True
    log: Callable[[str], None] = field(default=lambda message: None)
    progress: bool = False
    sequential: bool = False  # --arm both: each arm alone (the other at rest), not both at once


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

    ``both``: both arms as one geodesic per common segment (:mod:`.joint_arms`): the views of
    each arm into OUT/right and OUT/left, the joint trajectories and the joint certificate
    (OUT/two_arms.json). ``both`` with ``options.sequential``: each arm is transferred on its
    own (the other held at its rest configuration, as in a single-arm run); then the two
    executed trajectories are checked together for arm-arm contact (OUT/two_arms.json).
    Every run is solved before anything is written: a failure leaves no half a result."""
    out = Path(out)
    configs = arm_configs(base, arm, options.data_dir)
    prepare_output_dir(out, options.overwrite, create=False)  # refused before any work
    if arm == "both" and not options.sequential:
        return _run_joint(configs, out, options)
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


def _run_joint(configs: dict, out: Path, options: TransferOptions) -> TransferOutcome:
    """Both arms solved together, written as one-arm views, joint trajectories and report."""
    return write_two_arm_run(run_two_arms(configs, log=options.log, progress=options.progress), out, options)


def write_two_arm_run(joint: TwoArmResult, out: Path, options: TransferOptions) -> TransferOutcome:
    """A joint two-arm run into ``out``: the views in ``right/`` and ``left/``, the joint
    trajectories and ``two_arms.json``."""
    (out / TWO_ARMS_REPORT).unlink(missing_ok=True)
    scores = {
        side: outputs.write_run(view, out / side, overwrite=options.overwrite, record=options.record)
        for side, view in joint.views.items()
    }
    remove_run_files(out)
    write_joint_trajectories(out, joint.model, joint.variants)
    write_atomic(out / TWO_ARMS_REPORT, json.dumps(joint.report, indent=2) + "\n")
    uncertified = {joint.views["right"].config.name.removesuffix("_right"): joint.uncertified()}
    return TransferOutcome(scores, joint.report, uncertified)
