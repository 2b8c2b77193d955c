"""Throughput of `geodesic-transfer batch`: motions per minute with 1 and 2 Ray workers, and
Ray's overhead against transferring the same motions one after another in one process.

    python scripts/bench_batch.py --out docs/bench_batch.json [--variants kinetic,exp,inv]

Every measurement is a fresh process (imports, Ray start and summaries included), timed by
wall clock; the motions are the KIT recordings of $GEODESIC_TRANSFER_DATA/kit except the two long
Trial_* ones. ``overhead_vs_one_process`` is wall / (one-process wall / workers) - 1: 0 would
be a perfect split of the one-process work over the workers (the cores must be free for it).
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

REPO_ROOT = Path(__file__).resolve().parents[1]
KIT = Path(os.environ.get("GEODESIC_TRANSFER_DATA", REPO_ROOT.parent / "shared" / "data")) / "kit"  # checkout default


def motions() -> list[Path]:
    return sorted(p.resolve() for p in KIT.glob("*.xml") if not p.name.startswith("Trial_"))


def one_process(files: list[str], out: str, variants: str) -> None:
    """Transfer ``files`` one after another in this process (the baseline)."""
    from geodesic_transfer.cli import main
    from geodesic_transfer.runtime import configure_threads

    configure_threads()
    for f in files:
        code = main(["--quiet", "transfer", f, "--variants", variants, "--no-record", "--out", f"{out}/{Path(f).stem}"])
        assert code in (0, 3), (f, code)


def _timed(command: list[str]) -> float:
    env = dict(os.environ, PYTHONPATH=str(REPO_ROOT))
    started = time.perf_counter()
    subprocess.run(command, env=env, check=False, capture_output=True)
    return time.perf_counter() - started


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--out", help="JSON file (default: print)")
    parser.add_argument("--variants", default="kinetic,exp,inv")
    parser.add_argument("--one-process", nargs="+", help=argparse.SUPPRESS)
    parser.add_argument("--into", help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.one_process:
        return one_process(args.one_process, args.into, args.variants)
    files = [str(p) for p in motions()]
    n = len(files)
    report = {
        "motions": [Path(f).stem for f in files],
        "variants": args.variants,
        "cpus": os.cpu_count(),
        "load_average_before": os.getloadavg(),
    }
    with tempfile.TemporaryDirectory() as tmp:
        baseline = [sys.executable, __file__, "--variants", args.variants, "--into", f"{tmp}/one"]
        base = _timed([*baseline, "--one-process", *files])
        report["one_process"] = {"seconds": round(base, 2), "motions_per_minute": round(60 * n / base, 2)}
        for workers in (1, 2):
            out = f"{tmp}/ray{workers}"
            command = [sys.executable, "-m", "geodesic_transfer.cli", "batch", *files, "--out", out]
            wall = _timed([*command, "--variants", args.variants, "--no-record", "--workers", str(workers)])
            records = [json.loads(line) for line in Path(out, "manifest.jsonl").read_text().splitlines()]
            first = [r["seconds"] for r in records if r["worker_motions"] == 1]
            later = [r["seconds"] for r in records if r["worker_motions"] > 1]
            report[f"ray_{workers}_workers"] = {
                "seconds": round(wall, 2),
                "motions_per_minute": round(60 * n / wall, 2),
                "done": sum(r["status"] == "done" for r in records),
                "task_seconds_sum": round(sum(r["seconds"] for r in records), 2),
                "mean_seconds_first_motion_of_a_worker": round(sum(first) / len(first), 2) if first else None,
                "mean_seconds_later_motions_of_a_worker": round(sum(later) / len(later), 2) if later else None,
                "overhead_vs_one_process": round(wall / (base / workers) - 1, 3),
            }
            rerun = _timed([*command, "--variants", args.variants, "--no-record", "--workers", str(workers)])
            report[f"ray_{workers}_workers"]["rerun_all_skipped_seconds"] = round(rerun, 2)
    report["load_average_after"] = os.getloadavg()
    text = json.dumps(report, indent=2)
    if args.out:
        Path(args.out).parent.mkdir(parents=True, exist_ok=True)
        Path(args.out).write_text(text + "\n")
    print(text)


if __name__ == "__main__":
    main()
