"""The timing suite of ``geodesic-transfer benchmark``: per scene, geodesics solved, median
wall time per geodesic and for the whole transfer, peak memory (resident set size); and the
spread of the table scene's inverse-barrier energy over initial guesses
(:mod:`~geodesic_transfer.benchmarks.sensitivity`)."""

from __future__ import annotations

import dataclasses
import resource
import statistics
import time
from pathlib import Path

from geodesic_transfer.benchmarks import geodesic as geodesic_bench
from geodesic_transfer.benchmarks import retiming, sensitivity, speed
from geodesic_transfer.benchmarks import robot as robot_bench
from geodesic_transfer.config.experiment import continuation_sources
from geodesic_transfer.config.loading import load_shipped_experiment
from geodesic_transfer.pipeline.experiment import run_experiment

_STATUS, _CLEAR_REFS = Path("/proc/self/status"), Path("/proc/self/clear_refs")


def _reset_peak() -> bool:
    """Restart the kernel's peak-RSS record (Linux: VmHWM); False where that is not possible."""
    try:
        _CLEAR_REFS.write_text("5")
        return True
    except OSError:
        return False


def _peak_mb(since_reset: bool) -> float:
    """The process's peak resident memory (MiB): since :func:`_reset_peak` when it worked,
    else over the whole process (getrusage cannot be reset)."""
    if since_reset:
        for line in _STATUS.read_text().splitlines():
            if line.startswith("VmHWM:"):
                return round(int(line.split()[1]) / 1024, 1)
    return round(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024, 1)


def time_scene(name: str, *, data_dir=None, repeats: int = 1, mesh_check: bool = False) -> dict:
    # the solver's time: retiming is measured on its own (benchmarks/retiming.py)
    config = load_shipped_experiment(name, mesh_check=mesh_check, data_dir=data_dir)
    config = dataclasses.replace(config, timing="human")
    own_peak = _reset_peak()  # the peak of this scene's runs, not of the process so far
    totals: list[float] = []
    per_variant: dict[str, list[float]] = {}
    geodesics = 0
    for _ in range(repeats):
        start = time.perf_counter()
        result = run_experiment(config, log=lambda m: None)
        totals.append(time.perf_counter() - start)
        for v, r in result.variants.items():
            per_variant.setdefault(v, []).append(r.scores["solve_seconds"])
            geodesics = max(geodesics, r.scores["geodesics"])
    return {
        "geodesics": geodesics,
        # a variant with initial_guess starts from that variant's geodesics: its seconds are its
        # own solve's, the target check adds the source's (variant_seconds_with_initial_guess)
        "initial_guess": config.initial_guesses,
        "transfer_seconds_median": round(statistics.median(totals), 3),
        "variant_seconds_median": {v: round(statistics.median(t), 3) for v, t in per_variant.items()},
        "seconds_per_geodesic_median": {
            v: round(statistics.median(t) / max(geodesics, 1), 4) for v, t in per_variant.items()
        },
        "peak_rss_mb": _peak_mb(own_peak),
        "peak_rss_scope": "scene" if own_peak else "process",
        "repeats": repeats,
    }


def run_suite(*, data_dir=None, log=print, quick: bool = False) -> dict:
    """Every benchmark as one JSON-ready mapping (``quick``: the speed section as a smoke run)."""
    report = {"robot": robot_bench.run(), "geodesic": geodesic_bench.run()}
    log("benchmark: robot and geodesic done")
    scenes = {}
    for name in ("table", "arms_crossing", "reaching"):
        try:
            # the table scene's medians decide a target: three runs, not one noisy run
            scenes[name] = time_scene(name, data_dir=data_dir, repeats=3 if name == "table" else 1)
        except Exception as error:  # noqa: BLE001 - a missing data file must not stop the suite
            scenes[name] = {"error": str(error)}
        log(f"benchmark: {name} done")
    report["scenes"] = scenes
    report["sensitivity"] = sensitivity.energy_spread("table", "inv")
    log("benchmark: sensitivity done")
    try:
        report["retiming"] = retiming.run(data_dir=data_dir)
    except Exception as error:  # noqa: BLE001 - a missing data file must not stop the suite
        report["retiming"] = {"error": str(error)}
    log("benchmark: retiming done")
    report["speed"] = speed.run(data_dir=data_dir, quick=quick)  # medians, the plain reference beside
    log("benchmark: speed done")
    targets = {"reaching_transfer_all_variants_s": 30.0, "table_per_variant_s": 1.0}
    report["targets"] = targets
    met: dict = {}
    if "transfer_seconds_median" in scenes.get("reaching", {}):
        met["reaching_transfer_all_variants"] = (
            scenes["reaching"]["transfer_seconds_median"] < targets["reaching_transfer_all_variants_s"]
        )
    if "variant_seconds_median" in scenes.get("table", {}):
        table = scenes["table"]
        table["variant_seconds_with_initial_guess"] = with_sources = _with_initial_guess(
            table["variant_seconds_median"], table["initial_guess"]
        )
        met["table_per_variant"] = {v: t < targets["table_per_variant_s"] for v, t in with_sources.items()}
    report["targets_met"] = met  # measured medians against the targets, on this machine
    return report


def _with_initial_guess(seconds: dict, sources: dict) -> dict:
    """Per variant, its seconds plus those of the variants it continues from (initial_guess)."""
    return {v: round(t + sum(seconds[u] for u in continuation_sources(sources, v)), 3) for v, t in seconds.items()}
