"""Compare the scaled MMM arm with the C3D markers of the KIT recordings; print JSON, save PNGs.

    python scripts/validate_markers.py [--data $GEODESIC_TRANSFER_DATA] [--out runs/markers/] [--side right]

For each recording (take_book_from_shelf_right_arm_01, hand_to_mouth_right_arm_01) it writes
``<out>/<recording>_<side>.png``: the error over time per marker and the model vs marker hand
path (RHTS) in three views. The JSON holds median / 90th percentile errors per marker in metres.
"""

from __future__ import annotations

import argparse
import json
import os
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

from geodesic_transfer.human import validate_against_markers  # noqa: E402
from geodesic_transfer.motion import load_c3d_markers, load_motion  # noqa: E402

REPO = Path(__file__).resolve().parents[1]
RECORDINGS = ("take_book_from_shelf_right_arm_01", "hand_to_mouth_right_arm_01")


def figure(report: dict, title: str, path: Path) -> None:
    fig = plt.figure(figsize=(14, 8))
    ax = fig.add_subplot(2, 1, 1)
    t = report["timestamps"] - report["timestamps"][0]
    colours = plt.get_cmap("tab20").colors
    for k, (name, err) in enumerate(report["errors"].items()):
        hand = name == report["hand_marker"]
        ax.plot(
            t,
            err * 1e3,
            lw=2.5 if hand else 1.0,
            label=name,
            zorder=3 if hand else 2,
            color="k" if hand else colours[k % len(colours)],
        )
    ax.axhline(40, color="k", ls="--", lw=0.8)
    ax.set_xlabel("time (s)")
    ax.set_ylabel("model - marker (mm)")
    ax.set_title(
        f"{title}: hand {report['hand_marker']} median "
        f"{report['hand_median_m'] * 1e3:.1f} mm, all markers "
        f"{report['all_median_m'] * 1e3:.1f} mm"
    )
    ax.legend(ncol=9, fontsize=7, loc="upper right")
    hand = report["hand_marker"]
    model, measured = report["model"][hand], report["measured"][hand]
    for k, (i, j, label) in enumerate(((0, 1, "top (x, y)"), (0, 2, "front (x, z)"), (1, 2, "side (y, z)"))):
        ax = fig.add_subplot(2, 3, 4 + k)
        ax.plot(measured[:, i], measured[:, j], "k-", lw=1.5, label=f"C3D {hand}")
        ax.plot(model[:, i], model[:, j], "r--", lw=1.5, label=f"model {hand}")
        ax.plot(measured[0, i], measured[0, j], "ko", ms=4)
        ax.set_aspect("equal", adjustable="datalim")
        ax.set_title(f"hand path, {label}, world m")
        if k == 0:
            ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def main(argv=None) -> dict:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        "--data", type=Path, default=os.environ.get("GEODESIC_TRANSFER_DATA", REPO.parent / "shared" / "data")
    )
    parser.add_argument("--out", type=Path, default=REPO / "runs" / "markers")
    parser.add_argument("--side", choices=("right", "left"), default="right")
    args = parser.parse_args(argv)
    args.out.mkdir(parents=True, exist_ok=True)
    summary = {}
    for stem in RECORDINGS:
        motion = load_motion(args.data / "kit" / f"{stem}.xml")
        markers = load_c3d_markers(args.data / "kit" / f"{stem}.c3d")
        report = validate_against_markers(motion, markers, args.side)
        png = args.out / f"{stem}_{args.side}.png"
        figure(report, stem, png)
        summary[stem] = {
            "side": args.side,
            "frames": report["frames"],
            "hand_marker": report["hand_marker"],
            "hand_median_m": report["hand_median_m"],
            "hand_p90_m": report["hand_p90_m"],
            "all_median_m": report["all_median_m"],
            "all_p90_m": report["all_p90_m"],
            "markers": {n: {"median_m": s["median_m"], "p90_m": s["p90_m"]} for n, s in report["markers"].items()},
            "figure": str(png),
        }
    print(json.dumps(summary, indent=2))
    return summary


if __name__ == "__main__":
    main()
