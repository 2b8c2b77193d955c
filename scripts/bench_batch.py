"""Throughput of `geodesic-transfer batch`: motions per minute with 1 and 2 Ray workers, and
Ray's overhead against transferring the same motions without Ray.

    python scripts/bench_batch.py --out docs/bench_batch.json [--variants kinetic,exp,inv] [--repeats 3]

Every measurement is a fresh process (imports, Ray start and summaries included), timed by
wall clock; the motions are the KIT recordings of $GEODESIC_TRANSFER_DATA/kit except the two long
Trial_* ones (``--all``: those too). Per repeat, in this order:

* ``one_process``: every motion one after another in one process (no Ray);
* ``two_processes``: the motions split in two halves of equal expected work (longest first,
  each to the lighter half), the halves in two processes at once: the same parallelism as two
  workers, without Ray;
* ``ray_1_workers`` / ``ray_2_workers``: ``batch --workers N`` with the local Ray it starts;
* ``ray_2_workers_running_cluster``: ``batch --address`` on a Ray started beforehand with
  ``ray start --head --num-cpus 2`` (what a cluster user pays: no Ray start-up in the batch).

Figures are medians over the repeats. ``overhead_vs_one_process`` is wall / (one-process wall
/ workers) - 1 (0: a perfect split of the one-process work; it needs free cores, which the
two-process baseline measures); ``overhead_vs_two_processes`` is wall / two-process wall - 1,
Ray's own cost at the same parallelism. ``startup_s`` is from the command's start to the first
motion's start in a worker, ``tail_s`` from the last motion's end to the command's end
(summaries, Ray shutdown), both from the manifest's timestamps.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

REPO_ROOT = Path(__file__).resolve().parents[1]
KIT = Path(os.environ.get("GEODESIC_TRANSFER_DATA", REPO_ROOT.parent / "shared" / "data")) / "kit"  # checkout default
RAY_PORT = "6391"


def motions(everything: bool = False) -> list[Path]:
    return sorted(p.resolve() for p in KIT.glob("*.xml") if everything or not p.name.startswith("Trial_"))


def halves(files: list[str]) -> tuple[list[str], list[str]]:
    """Two halves of about equal expected work (file size: frames), longest first."""
    parts: tuple[list[str], list[str]] = ([], [])
    work = [0, 0]
    for f in sorted(files, key=lambda f: Path(f).stat().st_size, reverse=True):
        lighter = int(work[1] < work[0])
        parts[lighter].append(f)
        work[lighter] += Path(f).stat().st_size
    return parts


def one_process(files: list[str], out: str, variants: str) -> None:
    """Transfer ``files`` one after another in this process (the baseline)."""
    from geodesic_transfer.cli import main
    from geodesic_transfer.runtime import configure_threads

    configure_threads()
    for f in files:
        code = main(["--quiet", "transfer", f, "--variants", variants, "--no-record", "--out", f"{out}/{Path(f).stem}"])
        assert code in (0, 3), (f, code)


def _env() -> dict:
    return dict(os.environ, PYTHONPATH=str(REPO_ROOT))


def _timed(*commands: list[str]) -> float:
    """Wall seconds of ``commands`` run at once (each must succeed or report failed motions)."""
    started = time.perf_counter()
    running = [subprocess.Popen(c, env=_env(), stdout=subprocess.DEVNULL, stderr=subprocess.PIPE) for c in commands]
    for process in running:
        _, err = process.communicate()
        if process.returncode not in (0, 3):
            raise SystemExit(f"{process.args}: exit {process.returncode}: {err.decode()[-2000:]}")
    return time.perf_counter() - started


def _batch(files: list[str], out: str, variants: str, workers: int, address: str | None) -> dict:
    command = [sys.executable, "-m", "geodesic_transfer.cli", "batch", *files, "--out", out]
    command += ["--variants", variants, "--no-record", "--workers", str(workers)]
    if address:
        command += ["--address", address]
    began = time.time()
    wall = _timed(command)
    ended = time.time()
    records = [json.loads(line) for line in Path(out, "manifest.jsonl").read_text().splitlines()]
    first = [r["seconds"] for r in records if r["worker_motions"] == 1]
    later = [r["seconds"] for r in records if r["worker_motions"] > 1]
    return {
        "seconds": wall,
        "done": sum(r["status"] == "done" for r in records),
        "task_seconds_sum": sum(r["seconds"] for r in records),
        "first_motion_of_a_worker_s": statistics.mean(first) if first else None,
        "later_motions_of_a_worker_s": statistics.mean(later) if later else None,
        "startup_s": min(r["started_unix"] for r in records) - began,
        "tail_s": ended - max(r["finished_unix"] for r in records),
        "rerun_all_skipped_seconds": _timed(command),
    }


def _ray_head() -> subprocess.Popen:
    """A local Ray head of 2 CPUs in the foreground (`ray start --block`): it ends with this
    process, leaving any other Ray on the machine alone (`ray stop` would not)."""
    ray = [sys.executable, "-m", "ray.scripts.scripts"]
    options = ["--port", RAY_PORT, "--num-cpus", "2", "--include-dashboard", "false", "--disable-usage-stats"]
    options += ["--node-ip-address", "127.0.0.1", "--system-config", '{"worker_niceness": 0}']
    head = subprocess.Popen(
        [*ray, "start", "--head", "--block", *options], env=_env(), stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL
    )
    for _ in range(120):
        shown = subprocess.run([*ray, "status", f"--address=127.0.0.1:{RAY_PORT}"], capture_output=True, text=True)
        if "node_" in shown.stdout:
            return head
        time.sleep(0.5)
    head.terminate()
    raise SystemExit("the Ray head did not come up within 60 s")


def _median(runs: list[dict]) -> dict:
    keys = [k for k in runs[0] if all(isinstance(r[k], (int, float)) for r in runs)]
    return {k: round(statistics.median(r[k] for r in runs), 2) for k in keys}


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--out", help="JSON file (default: print)")
    parser.add_argument("--variants", default="kinetic,exp,inv")
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--all", action="store_true", help="the long Trial_* recordings too")
    parser.add_argument("--copies", type=int, default=1, help="each motion K times (distinct outputs): a longer batch")
    parser.add_argument("--skip", default="", help="comma-separated measurements to leave out, e.g. ray_1_workers")
    parser.add_argument("--limit", type=int, help="the first N motions only (a check of this script)")
    parser.add_argument("--one-process", nargs="+", help=argparse.SUPPRESS)
    parser.add_argument("--into", help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.one_process:
        return one_process(args.one_process, args.into, args.variants)
    files = [str(p) for p in motions(args.all)][: args.limit]
    skip = set(filter(None, args.skip.split(",")))
    report: dict = {
        "motions": [Path(f).stem for f in files],
        "variants": args.variants,
        "repeats": args.repeats,
        "cpus": os.cpu_count(),
        "load_average_before": os.getloadavg(),
    }
    runs: dict[str, list[dict]] = {}
    with tempfile.TemporaryDirectory() as tmp:
        if args.copies > 1:  # copy k of a motion is the file itself, under the name <stem>_k
            links = Path(tmp, "copies")
            links.mkdir()
            for f in list(files):
                for k in range(1, args.copies):
                    (links / f"{Path(f).stem}_{k}.xml").symlink_to(f)
            files += [str(p) for p in sorted(links.glob("*.xml"))]
        n = len(files)
        report["motion_count"] = n
        for r in range(args.repeats):
            base = [sys.executable, __file__, "--variants", args.variants]
            seconds = _timed([*base, "--into", f"{tmp}/one{r}", "--one-process", *files])
            runs.setdefault("one_process", []).append({"seconds": seconds})
            a, b = halves(files)
            both = _timed(
                [*base, "--into", f"{tmp}/two{r}", "--one-process", *a],
                [*base, "--into", f"{tmp}/two{r}", "--one-process", *b],
            )
            runs.setdefault("two_processes", []).append({"seconds": both})
            for workers in (1, 2):
                if f"ray_{workers}_workers" in skip:
                    continue
                measured = _batch(files, f"{tmp}/ray{workers}_{r}", args.variants, workers, None)
                runs.setdefault(f"ray_{workers}_workers", []).append(measured)
            if "ray_2_workers_running_cluster" not in skip:
                head = _ray_head()
                try:
                    measured = _batch(files, f"{tmp}/cluster{r}", args.variants, 2, f"127.0.0.1:{RAY_PORT}")
                finally:
                    head.terminate()
                    head.wait()
                runs.setdefault("ray_2_workers_running_cluster", []).append(measured)
    one, two = (statistics.median(r["seconds"] for r in runs[k]) for k in ("one_process", "two_processes"))
    for name, measured in runs.items():
        summary = _median(measured)
        summary["motions_per_minute"] = round(60 * n / summary["seconds"], 2)
        workers = 1 if name == "one_process" or name == "ray_1_workers" else 2
        summary["overhead_vs_one_process"] = round(summary["seconds"] / (one / workers) - 1, 3)
        if workers == 2:
            summary["overhead_vs_two_processes"] = round(summary["seconds"] / two - 1, 3)
        summary["all_seconds"] = [round(m["seconds"], 2) for m in measured]
        report[name] = summary
    report["load_average_after"] = os.getloadavg()
    text = json.dumps(report, indent=2)
    if args.out:
        Path(args.out).parent.mkdir(parents=True, exist_ok=True)
        Path(args.out).write_text(text + "\n")
    print(text)


if __name__ == "__main__":
    main()
