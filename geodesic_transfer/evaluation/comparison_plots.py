"""Figures of a reproduction: every variant's path beside M's geodesics, and the
exponential barrier's violations over its (sigma, lambda) grid."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from geodesic_transfer.evaluation.plots import _save, plt
from geodesic_transfer.evaluation.style import variant_style

PANELS = (
    ("length_ratio_to_kinetic", "l_M / l_M of M"),
    ("hand_deviation_ratio_to_kinetic", "hand deviation / M's"),
    ("joint_deviation_from_kinetic_rad", "joint deviation from M (rad)"),
)


def plot_paths_against_kinetic(results: dict[str, dict[str, dict]], path: Path) -> None:
    """Grouped bars per experiment: each variant's length ratio, hand-deviation ratio and
    joint deviation against M (scores of :func:`~geodesic_transfer.evaluation.scores.compare_to_kinetic`)."""
    experiments = list(results)
    variants = [v for v in dict.fromkeys(v for r in results.values() for v in r) if v != "kinetic"]
    fig, axes = plt.subplots(1, len(PANELS), figsize=(5.2 * len(PANELS), 3.8))
    width = 0.8 / max(len(variants), 1)
    x = np.arange(len(experiments))
    for ax, (key, title) in zip(axes, PANELS, strict=True):
        for i, variant in enumerate(variants):
            values = [results[e].get(variant, {}).get(key) for e in experiments]
            heights = [np.nan if v is None else v for v in values]
            style = variant_style(variant, variants)
            ax.bar(
                x + (i - (len(variants) - 1) / 2) * width, heights, width, color=style["color"], label=style["label"]
            )
        if key != "joint_deviation_from_kinetic_rad":
            ax.axhline(1.0, color="#7b2d8e", linestyle="--", linewidth=1)
        ax.set_xticks(x, experiments, rotation=30, ha="right", fontsize=8)
        ax.set_title(title, fontsize=10)
        ax.grid(axis="y", alpha=0.3)
    axes[0].legend(fontsize=7, loc="upper left")
    fig.suptitle("Paths beside M's geodesics (purple dashed: M itself)", fontsize=11)
    fig.tight_layout()
    _save(fig, path)


def plot_exp_grid(grid: dict[str, dict], path: Path) -> None:
    """Heat maps per motion of the exponential barrier's joint-limit and self-collision
    percentages over (sigma, lambda), M's percentages in the titles."""
    motions = list(grid)
    fig, axes = plt.subplots(len(motions), 2, figsize=(9.0, 3.4 * len(motions)), squeeze=False)
    for row, motion in zip(axes, motions, strict=True):
        cells = grid[motion]["cells"]
        sigmas = sorted({c["sigma"] for c in cells})
        lams = sorted({c["lam"] for c in cells})
        for ax, key, title in zip(
            row, ("joint_limit_violation_pct", "self_collision_pct"), ("joint limits", "self-collision"), strict=True
        ):
            values = np.full((len(sigmas), len(lams)), np.nan)
            for c in cells:
                v = c.get(key)
                values[sigmas.index(c["sigma"]), lams.index(c["lam"])] = np.nan if v is None else v
            top = max(
                float(np.nanmax(values)) if np.isfinite(values).any() else 0.0, grid[motion]["kinetic"][key] or 0.0, 1.0
            )
            image = ax.imshow(values, cmap="Reds", vmin=0.0, vmax=top, origin="lower")
            for (i, j), v in np.ndenumerate(values):
                ax.text(j, i, "n/a" if np.isnan(v) else f"{v:.1f}", ha="center", va="center", fontsize=8)
            ax.set_xticks(range(len(lams)), [f"{lam:g}" for lam in lams])
            ax.set_yticks(range(len(sigmas)), [f"{s:g}" for s in sigmas])
            ax.set_xlabel("lambda (m or rad)")
            ax.set_ylabel("sigma")
            ax.set_title(f"{motion}: % beyond {title} (M: {grid[motion]['kinetic'][key]})", fontsize=9)
            fig.colorbar(image, ax=ax, shrink=0.8)
    fig.tight_layout()
    _save(fig, path)
