"""``geodesic-transfer batch``: every motion of a database transferred as one Ray task, each
into ``DIR/<out>/`` exactly as ``transfer`` writes it (:func:`~.transfer.run_transfer`).

``DIR/manifest.jsonl`` holds one line per motion: status (``done`` or ``failed``), seconds,
the node and worker process that ran it, a scores summary, the error, and the hash of the
motion's resolved config and file. A rerun skips the motions done with the same hash (and,
without ``--retry-failed``, those failed with it). Lines are appended as motions finish (a
killed batch keeps them) and rewritten once per motion, in input order, at the end.

Exit codes: 0 every motion done; 2 bad input of the batch itself (nothing run); 3 every motion
done but a strict-barrier variant is not certified; 4 some motions failed (the others are
written; see the manifest); 130 interrupted (finished motions stay, the others leave nothing).
"""

from __future__ import annotations

import hashlib
import json
import os
import shutil
import signal
import sys
import threading
import time
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from types import FrameType
from typing import Any

import ray

from geodesic_transfer.config.strict import to_plain
from geodesic_transfer.config.transfer import arm_configs, transfer_mapping
from geodesic_transfer.errors import EXIT_INTERRUPTED, EXIT_OK, EXIT_SOLVER_FAILURE, ConfigFileError
from geodesic_transfer.files import write_atomic
from geodesic_transfer.pipeline.batch_inputs import BatchItem
from geodesic_transfer.pipeline.batch_summary import write_summaries
from geodesic_transfer.pipeline.batch_worker import transfer_motion
from geodesic_transfer.pipeline.outputs import STAGING_PREFIX, TWO_ARMS_REPORT, prepare_output_dir
from geodesic_transfer.progress import ProgressBar
from geodesic_transfer.resources import TRANSFER_CONFIG, shipped_config

EXIT_SOME_FAILED = 4
MANIFEST = "manifest.jsonl"


@dataclass(frozen=True)
class BatchOptions:
    """The command line of a batch: the defaults of every motion (arm, config YAML, tolerance
    in rad, variant names), where and how runs are written, and the Ray cluster: ``workers``
    tasks at a time (None: every CPU of the cluster), ``address`` of an existing cluster
    (None: a local Ray with ``workers`` CPUs, started and stopped here)."""

    out: Path
    arm: str = "right"
    config: Path | None = None
    tolerance: float | None = None
    variants: str | None = None
    overrides: tuple[str, ...] = ()  # --set KEY=VALUE of every motion's config
    data_dir: str | None = None
    record: bool = True
    overwrite: bool = False
    retry_failed: bool = False
    workers: int | None = None
    address: str | None = None
    log: Callable[[str], None] = print
    progress: bool = True


@dataclass(frozen=True)
class Job:
    """One motion ready to run: its item, arm, transfer config (plain mapping) and hash."""

    item: BatchItem
    arm: str
    base: dict
    config_hash: str


def plan(items: list[BatchItem], options: BatchOptions) -> list[Job]:
    """Each motion's transfer config, checked before any work (bad input), and its hash: the
    sha256 of the resolved configs of its runs, the arm, the recording flag and the file."""
    jobs = []
    for item in items:
        where = item.config or options.config or shipped_config(TRANSFER_CONFIG)
        tolerance = item.tolerance if item.tolerance is not None else options.tolerance
        variants = list(item.variants) if item.variants is not None else options.variants
        arm = item.arm or options.arm
        try:
            base = transfer_mapping(
                where, item.motion, tolerance=tolerance, variants=variants, overrides=options.overrides
            )
            configs = {k: to_plain(c) for k, c in arm_configs(base, arm, options.data_dir).items()}
        except ConfigFileError as error:
            raise ConfigFileError(f"{item.motion} (DIR/{item.out}): {error}") from None
        digest = hashlib.sha256(item.motion.read_bytes()).hexdigest()
        identity = {"configs": configs, "arm": arm, "record": options.record, "motion_sha256": digest}
        config_hash = hashlib.sha256(json.dumps(identity, sort_keys=True, default=str).encode()).hexdigest()[:16]
        jobs.append(Job(item, arm, base, config_hash))
    return jobs


def read_manifest(out: Path) -> dict[str, dict]:
    """The last line of each motion in ``out/manifest.jsonl`` (a torn last line is ignored)."""
    records: dict[str, dict] = {}
    path = out / MANIFEST
    if path.is_file():
        for line in path.read_text().splitlines():
            try:
                record = json.loads(line)
            except json.JSONDecodeError:
                continue
            if isinstance(record, dict) and "motion" in record:
                records[record["motion"]] = record
    return records


def is_complete(out: Path, record: dict) -> bool:
    """Whether the run directory of a done motion still holds its whole output."""
    run = out / record["motion"]
    if record.get("arm") == "both":
        return (run / TWO_ARMS_REPORT).is_file() and all((run / s / "scores.json").is_file() for s in ("right", "left"))
    return (run / "scores.json").is_file()


def _append(path: Path, record: dict) -> None:
    with open(path, "a") as handle:
        handle.write(json.dumps(record) + "\n")
        handle.flush()
        os.fsync(handle.fileno())


def _prepare(out: Path, overwrite: bool) -> None:
    """A batch directory: new, empty, or an earlier batch's (it has a manifest)."""
    if (out / MANIFEST).is_file():
        return
    prepare_output_dir(out, overwrite)


def _discard_partial(run: Path, out: Path) -> None:
    """Remove what an interrupted or crashed task left in ``run``: staging directories, then
    the directories it created that are now empty (up to ``out``)."""
    for staging in run.rglob(f"{STAGING_PREFIX}*") if run.is_dir() else ():
        shutil.rmtree(staging, ignore_errors=True)
    for directory in [*(sorted(run.rglob("*"), reverse=True) if run.is_dir() else ()), run, *run.parents]:
        if directory == out or out not in directory.parents:
            break
        try:
            directory.rmdir()
        except OSError:
            pass


def _node_names() -> dict[str, str]:
    """Each Ray node's id -> 'ip' plus its custom resources (e.g. '127.0.0.1 nodeA')."""
    names = {}
    for node in ray.nodes():
        own = sorted(k for k in node.get("Resources", {}) if k not in ("CPU", "GPU", "memory", "object_store_memory"))
        own = [k for k in own if not k.startswith(("node:", "accelerator_type"))]
        names[node["NodeID"]] = " ".join([node.get("NodeManagerAddress", "?"), *own])
    return names


def start_ray(address: str | None, workers: int | None) -> int:
    """Connect to the Ray cluster at ``address``, or start a local Ray of ``workers`` CPUs
    (None: every core); returns the number of tasks to keep running at once."""
    quiet: dict[str, Any] = {"include_dashboard": False, "log_to_driver": False, "logging_level": "WARNING"}
    if address:
        ray.init(address=address, **quiet)
    else:
        # Ray runs its workers at niceness 15 (to keep a driver responsive); ours only waits,
        # and at 15 the motions lose to anything else on the machine
        config = {"worker_niceness": 0}
        # a Ray of its own, on this machine only: its services listen on the loopback address,
        # and "local" starts it even where another Ray runs here (which ray.init would join)
        ray.init(
            address="local",
            num_cpus=workers or os.cpu_count() or 1,
            _system_config=config,
            _node_ip_address="127.0.0.1",
            **quiet,
        )
    return workers or max(1, int(ray.cluster_resources().get("CPU", 1)))


def expected_work(job: Job) -> float:
    """A motion's expected solve work, to run the longest first (so that no long motion is
    left alone at the end): its file size (proportional to its frames) times its runs (arms)
    and variants. A file that cannot be read counts as no work (it fails at once)."""
    try:
        size = job.item.motion.stat().st_size
    except OSError:
        return 0.0
    runs = 2 if job.arm == "both" else 1
    return float(size * runs * max(1, len(job.base.get("variants") or {})))


def _eta(seconds: float) -> str:
    minutes, s = divmod(int(round(seconds)), 60)
    return f"{minutes // 60}h{minutes % 60:02d}m" if minutes >= 60 else f"{minutes}m{s:02d}s"


def run_batch(jobs: list[Job], options: BatchOptions) -> int:
    """Run the jobs not already done into ``options.out``; write the manifest and summaries;
    returns the exit code (see the module docstring)."""
    out = Path(options.out)
    _prepare(out, options.overwrite)
    earlier = read_manifest(out)
    todo, skipped = [], 0
    for job in jobs:
        record = earlier.get(job.item.out)
        same = record is not None and record.get("config_hash") == job.config_hash
        if same and record is not None and record["status"] == "done" and is_complete(out, record):
            skipped += 1
        elif same and record is not None and record["status"] == "failed" and not options.retry_failed:
            skipped += 1
        else:
            todo.append(job)
    options.log(
        f"batch: {len(jobs)} motion(s): {len(todo)} to run, {skipped} skipped (done, or failed without --retry-failed)"
    )
    interrupted = False
    try:
        if todo:
            interrupted = _run_on_ray(todo, out, options)
    finally:
        records = {**earlier}
        records.update(read_manifest(out))
        order = [j.item.out for j in jobs] + [m for m in records if m not in {j.item.out for j in jobs}]
        write_atomic(out / MANIFEST, "".join(json.dumps(records[m]) + "\n" for m in order if m in records))
        write_summaries(out, [records[j.item.out] for j in jobs if j.item.out in records])
    if interrupted:
        return EXIT_INTERRUPTED
    mine = [records.get(j.item.out) for j in jobs]
    failed = [r for r in mine if r is None or r["status"] != "done"]
    for r in failed:
        if r is not None:
            print(f"failed: {r['motion']}: {r['error']}", file=sys.stderr)
    if failed:
        return EXIT_SOME_FAILED
    return EXIT_SOLVER_FAILURE if any(r is not None and r.get("uncertified") for r in mine) else EXIT_OK


class _CtrlC:
    """A SIGINT handler that only records the request: the driver polls it between short
    waits, so that a Ctrl-C cannot be lost inside Ray's own callbacks (a KeyboardInterrupt
    raised there is swallowed), and restores the previous handler on exit."""

    def __init__(self) -> None:
        self.requested = False
        self._installed = False
        self._previous: Callable[[int, FrameType | None], Any] | int | None = None

    def __enter__(self) -> _CtrlC:
        if threading.current_thread() is threading.main_thread():
            self._previous = signal.signal(signal.SIGINT, self._record)
            self._installed = True
        return self

    def _record(self, signum, frame) -> None:
        self.requested = True

    def check(self) -> None:
        if self.requested:
            raise KeyboardInterrupt

    def __exit__(self, *exc) -> None:
        if self._installed:  # the handler before (None: one not set from Python)
            signal.signal(signal.SIGINT, signal.SIG_DFL if self._previous is None else self._previous)


def _run_on_ray(todo: list[Job], out: Path, options: BatchOptions) -> bool:
    """Run ``todo`` as Ray tasks, at most ``workers`` at a time; returns whether Ctrl-C
    stopped it (the running tasks are cancelled and what they left is removed)."""
    workers = start_ray(options.address, options.workers)
    with _CtrlC() as ctrl_c:  # installed after ray.init, which sets handlers of its own
        return _run_tasks(todo, out, options, workers, ctrl_c)


def _run_tasks(todo: list[Job], out: Path, options: BatchOptions, workers: int, ctrl_c: _CtrlC) -> bool:
    task = ray.remote(num_cpus=1, max_retries=0)(transfer_motion)
    settings = {"data_dir": options.data_dir, "record": options.record}
    nodes = _node_names()
    pending: dict = {}
    submitted: dict = {}
    queue = deque(sorted(todo, key=expected_work, reverse=True))  # longest first
    done = failed = 0
    began = time.perf_counter()
    bar = ProgressBar("batch", total=len(todo), enabled=options.progress)

    def say(message: str) -> None:
        if bar.enabled and bar.tty:
            bar.stream.write("\r\x1b[K")
        options.log(message)

    try:
        while queue or pending:
            while queue and len(pending) < workers:
                job = queue.popleft()
                job_spec = {"motion": job.item.out, "arm": job.arm, "base": job.base, "hash": job.config_hash}
                ref = task.remote(job_spec, str(out / job.item.out), settings)
                pending[ref], submitted[ref] = job, time.perf_counter()
            ready, _ = ray.wait(list(pending), num_returns=1, timeout=0.25)
            ctrl_c.check()
            if not ready:
                continue
            job = pending.pop(ready[0])
            record = _result(ready[0], job, time.perf_counter() - submitted.pop(ready[0]))
            if record.get("node_id") not in nodes:
                nodes = _node_names()
            node_id = record.get("node_id")
            record["node"] = None if node_id is None else nodes.get(node_id, node_id)
            if record["status"] != "done":
                _discard_partial(out / job.item.out, out)
            _append(out / MANIFEST, record)
            done += record["status"] == "done"
            failed += record["status"] != "done"
            finished = done + failed
            eta = (time.perf_counter() - began) / finished * (len(todo) - finished)
            note = f"{done} done, {failed} failed, ETA {_eta(eta)}"
            what = "done" if record["status"] == "done" else f"FAILED ({record['error']})"
            timing = f"in {record['seconds']:.1f} s on {record['node']}; ETA {_eta(eta)}"
            say(f"[{finished}/{len(todo)}] {job.item.out}: {what} {timing}")
            bar.update(finished, note)
        return False
    except KeyboardInterrupt:
        say(f"batch: interrupted; stopping {len(pending)} running motion(s), finished ones stay")
        try:
            _cancel(pending, out, nodes)
        except Exception:  # a Ray that the Ctrl-C stopped too: what is left is cleaned below
            pass
        kept = read_manifest(out)
        for job in pending.values():
            if kept.get(job.item.out, {}).get("config_hash") != job.config_hash:
                _discard_partial(out / job.item.out, out)
        return True
    finally:
        bar.close()
        ray.shutdown()  # a local Ray stops; a cluster stays, this driver disconnects


def _cancel(pending: dict, out: Path, nodes: dict) -> None:
    """Cancel the running tasks (a KeyboardInterrupt in each: its run directory cleans up);
    record those that finished before the cancel reached them (their output is whole)."""
    for ref in pending:
        ray.cancel(ref)
    ready, _ = ray.wait(list(pending), num_returns=len(pending), timeout=20) if pending else ([], [])
    for ref in ready:
        record = _result(ref, pending[ref], 0.0)
        if record["status"] == "done":
            node_id = record.get("node_id")
            record["node"] = None if node_id is None else nodes.get(node_id, node_id)
            _append(out / MANIFEST, record)


def _result(ref, job: Job, seconds: float) -> dict:
    """A task's manifest record; a crashed worker or a cancelled task gives a failed one
    (``seconds`` since the task was submitted)."""
    try:
        return ray.get(ref)
    except (ray.exceptions.TaskCancelledError, KeyboardInterrupt):
        reason = "interrupted"
    except ray.exceptions.RayError as error:
        first = (str(error).strip().splitlines() or [type(error).__name__])[0]
        reason = f"worker crashed: {type(error).__name__}: {first}"
    return {
        "motion": job.item.out,
        "file": str(job.item.motion),
        "arm": job.arm,
        "status": "failed",
        "config_hash": job.config_hash,
        "seconds": round(seconds, 3),
        "node_id": None,
        "error": reason,
    }
