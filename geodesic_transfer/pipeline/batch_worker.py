"""The Ray task of ``geodesic-transfer batch``: one motion's transfer in a worker process,
returned as its manifest record (a failure is a record too, never an exception).

A Ray worker process runs many motions one after another: the imported modules and every
cache built for the first motion (meshes, spline bases) serve the next ones (the
record's ``worker_pid`` and ``worker_motions`` show which process ran it and how many
motions that process had run, this one included).
"""

from __future__ import annotations

import os
import time
import warnings
from pathlib import Path

import ray

from geodesic_transfer.errors import GeodesicTransferError, SolverError
from geodesic_transfer.pipeline.transfer import TransferOptions, run_transfer
from geodesic_transfer.runtime import configure_threads

#: the scores of each variant that the manifest keeps (scores.json has them all)
SUMMARY_KEYS = (
    "certified",
    "joint_limit_violation_pct",
    "self_collision_pct",
    "obstacle_collision_pct",
    "length_kinetic",
    "hand_path_deviation_m",
)
_MOTIONS_RUN = [0]  # motions this worker process has run


def one_line(error: BaseException) -> str:
    """An error as one line: its message's lines joined."""
    text = " ".join(line.strip() for line in str(error).splitlines() if line.strip())
    return text or type(error).__name__


def transfer_motion(job: dict, out: str, settings: dict) -> dict:
    """Transfer ``job`` ({motion, arm, base, hash}) into ``out`` (overwriting an earlier run of
    it) with ``settings`` ({data_dir, record}); returns its manifest record."""
    configure_threads()  # one torch thread per worker (GEODESIC_TRANSFER_THREADS overrides)
    _MOTIONS_RUN[0] += 1
    started, started_unix = time.perf_counter(), time.time()
    record = {
        "motion": job["motion"],
        "file": job["base"]["scene"]["motion"]["file"],
        "arm": job["arm"],
        "config_hash": job["hash"],
        "status": "failed",
        "error": None,
        "exit_code": None,
        "scores": None,
        "uncertified": None,
        "warnings": [],
    }
    # a batch keeps the one-arm solves of `--arm both` (each arm alone, then the two-arm check)
    options = TransferOptions(
        data_dir=settings.get("data_dir"), overwrite=True, record=settings.get("record", True), sequential=True
    )
    try:
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            outcome = run_transfer(job["base"], job["arm"], Path(out), options)
        record["warnings"] = list(dict.fromkeys(str(w.message) for w in caught))
        record["status"] = "done"
        record["exit_code"] = outcome.code
        record["scores"] = {
            f"{where}/{name}" if where else name: {k: v.get(k) for k in SUMMARY_KEYS}
            for where, scores in outcome.scores.items()
            for name, v in scores["variants"].items()
        }
        record["uncertified"] = {k: v for k, v in outcome.uncertified.items() if v} or None
    except SolverError as error:
        record["error"], record["exit_code"] = f"solver failure: {one_line(error)}", 3
    except GeodesicTransferError as error:
        record["error"], record["exit_code"] = f"bad input: {one_line(error)}", 2
    except Exception as error:  # an isolated failure of this motion, reported in the manifest
        record["error"], record["exit_code"] = f"unexpected error: {type(error).__name__}: {one_line(error)}", 1
    record["seconds"] = round(time.perf_counter() - started, 3)
    record["node_id"] = _node_id()
    record["worker_pid"] = os.getpid()
    record["worker_motions"] = _MOTIONS_RUN[0]
    record["worker_niceness"] = os.nice(0)  # Ray's default for workers is 15
    record["finished_at"] = time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime())
    record["started_unix"], record["finished_unix"] = round(started_unix, 3), round(time.time(), 3)
    return record


def _node_id() -> str | None:
    """The Ray node running this task; None outside Ray (asking would start a Ray)."""
    return ray.get_runtime_context().get_node_id() if ray.is_initialized() else None
