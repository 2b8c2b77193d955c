"""Ablation of the region-avoiding metric on the motion transfers: why a strict path leaves
M's geodesics, and which construction keeps to them.

Each row is one variant, run on every motion experiment beside M (``kinetic``) with the
motion's own key poses; the scores are those of :mod:`geodesic_transfer.evaluation.scores`
with the comparison to M. Rows:

* the paper's setting (inverse barrier, sigma = 1, one term per region pair, from the
  straight line) with all terms, joint limits alone and self-collision alone;
* the same with sigma swept (0.1, 0.01, 0.001), with the softmin aggregation, from M's
  geodesics;
* relative to M (``scale: kinetic``) with a small inverse barrier, summed or softmin;
* the compact inverse barrier, absolute and relative to M, summed or softmin, from M's
  geodesics or from the straight line (the default strict variant is ``compact, rel. M``).

The exponential-barrier grid runs ``exp`` over (sigma, lambda) and records the joint-limit
and self-collision percentages, to test the paper's statement that b_exp barely reduces the
excursions whatever sigma and lambda.
"""

from __future__ import annotations

import json
import time
from collections.abc import Callable
from pathlib import Path

from geodesic_transfer.config.experiment import ExperimentConfig
from geodesic_transfer.config.loading import load_experiment
from geodesic_transfer.config.strict import to_plain
from geodesic_transfer.files import write_atomic
from geodesic_transfer.pipeline.experiment import run_experiment

MOTIONS = ("reaching", "waving_short", "waving_long", "hand_to_mouth")
EXP_GRID_MOTIONS = ("reaching", "hand_to_mouth")
EXP_SIGMAS = (0.1, 1.0, 10.0)
EXP_LAMBDAS = (0.02, 0.05, 0.2)

_PAPER = {"metric": "barrier", "barrier": "inv", "sigma": 1.0}
_COMPACT = {"metric": "barrier", "barrier": "compact", "sigma": 0.1, "d0": 0.2}
_REGIONS_D0 = {"self_collision": {"d0": 0.05}, "obstacles": {"d0": 0.05}}
_OFF = {"enabled": False}

#: name -> (what the row changes, variant mapping)
ROWS: dict[str, tuple[str, dict]] = {
    "paper": ("the paper's setting: inv, sigma 1, per-pair sum", _PAPER),
    "paper_joint_limits_only": ("joint-limit term alone", {**_PAPER, "self_collision": _OFF, "obstacles": _OFF}),
    "paper_self_only": ("self-collision term alone", {**_PAPER, "joint_limits": _OFF, "obstacles": _OFF}),
    "paper_sigma_0p1": ("sigma 0.1", {**_PAPER, "sigma": 0.1}),
    "paper_sigma_0p01": ("sigma 0.01", {**_PAPER, "sigma": 0.01}),
    "paper_sigma_0p001": ("sigma 0.001", {**_PAPER, "sigma": 0.001}),
    "paper_softmin": ("softmin over pairs (tau 5 mm)", {**_PAPER, "aggregation": "softmin"}),
    "paper_from_m": ("from M's geodesics", {**_PAPER, "initial_guess": "kinetic"}),
    "inv_rel_m": (
        "inv, sigma 0.02, rel. M, from M",
        {**_PAPER, "sigma": 0.02, "scale": "kinetic", "initial_guess": "kinetic"},
    ),
    "inv_rel_m_softmin": (
        "inv, sigma 0.02, rel. M, softmin, from M",
        {**_PAPER, "sigma": 0.02, "scale": "kinetic", "aggregation": "softmin", "initial_guess": "kinetic"},
    ),
    "compact_absolute": ("compact, absolute, from M", {**_COMPACT, **_REGIONS_D0, "initial_guess": "kinetic"}),
    "compact_rel_m": (
        "compact, rel. M, from M (default)",
        {**_COMPACT, **_REGIONS_D0, "scale": "kinetic", "initial_guess": "kinetic"},
    ),
    "compact_rel_m_softmin": (
        "compact, rel. M, softmin, from M",
        {**_COMPACT, **_REGIONS_D0, "scale": "kinetic", "aggregation": "softmin", "initial_guess": "kinetic"},
    ),
    "compact_rel_m_line": ("compact, rel. M, from the straight line", {**_COMPACT, **_REGIONS_D0, "scale": "kinetic"}),
}

#: the scores each cell of the exponential grid keeps (the first two also M's)
GRID_KEYS = ("joint_limit_violation_pct", "self_collision_pct", "length_ratio_to_kinetic")
#: the scores each row keeps, per motion
KEPT = (
    "joint_limit_violation_pct",
    "self_collision_pct",
    "obstacle_collision_pct",
    "length_kinetic",
    "length_ratio_to_kinetic",
    "hand_path_deviation_m",
    "hand_deviation_ratio_to_kinetic",
    "joint_deviation_from_kinetic_rad",
    "min_distance_m",
    "certified",
    "solve_seconds",
)


def _with_variants(config: ExperimentConfig, variants: dict[str, dict]) -> ExperimentConfig:
    """The experiment with M and the given variants only (no mesh check, no paper numbers);
    the rest as ``config`` (its ``--set`` overrides included)."""
    raw = to_plain(config)
    raw["variants"] = {"kinetic": {"metric": "kinetic"}, **variants}
    raw.pop("paper", None)
    raw["evaluation"] = {**(raw.get("evaluation") or {}), "mesh_check": False}
    return load_experiment(raw, data_dir=config.data_dir)


def run_ablation(configs: dict[str, ExperimentConfig], out: Path, *, log: Callable[[str], None] = print) -> dict:
    """Run :data:`ROWS` and the exponential grid on the motion experiments among ``configs``
    and write ``OUT/ablation.json``; returns its content (empty when no motion is among them)."""
    motions = [name for name in MOTIONS if name in configs]
    started = time.perf_counter()
    rows: dict[str, dict] = {name: {"label": label, "motions": {}} for name, (label, _) in ROWS.items()}
    kinetic: dict[str, dict] = {}
    for motion in motions:
        log(f"[ablation] {motion}: {len(ROWS)} variants")
        config = _with_variants(configs[motion], {name: spec for name, (_, spec) in ROWS.items()})
        result = run_experiment(config, log=lambda message: None)
        kinetic[motion] = {k: result.variants["kinetic"].scores.get(k) for k in KEPT}
        for name in ROWS:
            rows[name]["motions"][motion] = {k: result.variants[name].scores.get(k) for k in KEPT}
    grid: dict[str, dict] = {}
    for motion in [m for m in EXP_GRID_MOTIONS if m in configs]:
        log(f"[ablation] {motion}: exponential barrier over {len(EXP_SIGMAS) * len(EXP_LAMBDAS)} (sigma, lambda)")
        names = {(s, lam): f"exp_{i}_{j}" for i, s in enumerate(EXP_SIGMAS) for j, lam in enumerate(EXP_LAMBDAS)}
        variants = {
            name: {"metric": "barrier", "barrier": "exp", "sigma": s, "lam": lam} for (s, lam), name in names.items()
        }
        result = run_experiment(_with_variants(configs[motion], variants), log=lambda m: None)
        grid[motion] = {
            "kinetic": {
                k: result.variants["kinetic"].scores[k] for k in ("joint_limit_violation_pct", "self_collision_pct")
            },
            "cells": [
                {
                    "sigma": s,
                    "lam": lam,
                    **{k: result.variants[names[s, lam]].scores.get(k) for k in GRID_KEYS},
                }
                for s in EXP_SIGMAS
                for lam in EXP_LAMBDAS
            ],
        }
    if not motions and not grid:
        return {}
    content = {
        "motions": motions,
        "kinetic": kinetic,
        "rows": rows,
        "exp_grid": grid,
        "seconds": round(time.perf_counter() - started, 1),
    }
    out.mkdir(parents=True, exist_ok=True)
    write_atomic(out / "ablation.json", json.dumps(content, indent=2))
    return content


def _f(value, digits: int = 2) -> str:
    if value is None:
        return "n/a"
    if isinstance(value, bool):
        return "yes" if value else "no"
    return f"{value:.{digits}f}"


def _violations(scores: dict) -> float:
    keys = ("joint_limit_violation_pct", "self_collision_pct", "obstacle_collision_pct")
    return max(scores.get(k) or 0.0 for k in keys)


def ablation_markdown(content: dict) -> list[str]:
    """The report's ablation section: one row per variant, per motion its l_M ratio and
    hand-deviation ratio to M; over the motions the largest joint deviation from M on M's
    free samples, the largest violation percentage and whether every path was certified."""
    if not content:
        return []
    motions = content["motions"]
    lines = [
        "## Ablation: why strict paths leave M's geodesics",
        "",
        "Each cell: l_M ratio to M / hand-deviation ratio to M, on the motion's own key poses. "
        "`joint dev.`: the largest over motions and joints of the mean |q - q_M| (rad) on the "
        "samples where M's path is inside every limit and free of collision; `viol. %`: the "
        "largest joint-limit, self- or obstacle-collision percentage over the motions. "
        "The paper reports neither ratio; its claim is that its inverse-barrier paths "
        "'closely resemble' M's (Sec. VI-A).",
        "",
        "| variant | " + " | ".join(motions) + " | joint dev. | viol. % | certified |",
        "|---|" + "---|" * (len(motions) + 3),
    ]
    for row in content["rows"].values():
        per = row["motions"]
        cells = [
            f"{_f(per[m]['length_ratio_to_kinetic'])} / {_f(per[m]['hand_deviation_ratio_to_kinetic'])}"
            for m in motions
        ]
        deviation = max((per[m]["joint_deviation_from_kinetic_rad"] or 0.0) for m in motions)
        violations = max(_violations(per[m]) for m in motions)
        certified = all(per[m]["certified"] for m in motions)
        lines.append(
            f"| {row['label']} | " + " | ".join(cells) + f" | {_f(deviation, 3)} | {_f(violations)} | {_f(certified)} |"
        )
    lines.append("")
    grid = content.get("exp_grid") or {}
    if grid:
        lines += [
            "### The exponential barrier over (sigma, lambda)",
            "",
            "% of samples beyond a joint limit / in self-collision (`exp_grid.png`); M's in the header. "
            "The paper found that b_exp barely reduces joint-limit excursions 'independently of "
            "the values of sigma and lambda'.",
            "",
        ]
        for motion, data in grid.items():
            m = data["kinetic"]
            lams = sorted({c["lam"] for c in data["cells"]})
            lines += [
                f"**{motion}** (M: {_f(m['joint_limit_violation_pct'])} / {_f(m['self_collision_pct'])})",
                "",
                "| sigma \\ lambda | " + " | ".join(f"{lam:g}" for lam in lams) + " |",
                "|---|" + "---|" * len(lams),
            ]
            for sigma in sorted({c["sigma"] for c in data["cells"]}):
                by_lam = {c["lam"]: c for c in data["cells"] if c["sigma"] == sigma}
                lines.append(
                    f"| {sigma:g} | "
                    + " | ".join(
                        f"{_f(by_lam[lam]['joint_limit_violation_pct'])} / {_f(by_lam[lam]['self_collision_pct'])}"
                        for lam in lams
                    )
                    + " |"
                )
            lines.append("")
        lines += [exp_grid_verdict(grid), ""]
    return lines


def exp_grid_verdict(grid: dict) -> str:
    """Where the paper's statement on b_exp holds on our grid, in one paragraph (computed)."""
    parts = []
    for motion, data in grid.items():
        m = data["kinetic"]["joint_limit_violation_pct"] or 0.0
        if m == 0:
            parts.append(f"{motion}: M has no joint-limit excursion, so there is nothing to reduce")
            continue
        kept = [c for c in data["cells"] if (c["joint_limit_violation_pct"] or 0.0) >= 0.5 * m]
        removed = [c for c in data["cells"] if (c["joint_limit_violation_pct"] or 0.0) == 0]
        where = ", ".join(f"(sigma {c['sigma']:g}, lambda {c['lam']:g})" for c in kept)
        parts.append(
            f"{motion}: it holds for {len(kept)} of {len(data['cells'])} settings, which keep at least half of "
            f"M's {_f(m)} %" + (f" {where}" if kept else "") + f"; {len(removed)} settings remove every excursion"
        )
    return (
        "The paper's statement, tested on our grid: "
        + "; ".join(parts)
        + ". A soft barrier guarantees nothing either way; only the strict variants are certified."
    )
