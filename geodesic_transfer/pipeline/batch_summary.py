"""What a researcher reads of a batch: ``DIR/summary.csv`` (one row per motion, run and
variant, every score), ``DIR/summary.md`` (per variant: motions, certified count, violation
percentages mean/max, length ratio to M, hand deviation; failures with reasons) and
``DIR/summary.png`` (their distributions per variant).

The length ratio of a variant is l_M(variant) / l_M(M) on the same motion and arm, l_M the
kinetic-energy length (rad, in the metric M) and M the run's ``kinetic`` variant.
"""

from __future__ import annotations

import csv
import io
import json
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from geodesic_transfer.config.strict import load_yaml  # noqa: E402
from geodesic_transfer.evaluation.style import variant_style  # noqa: E402
from geodesic_transfer.files import write_atomic  # noqa: E402
from geodesic_transfer.metrics.barriers import BARRIER_KINDS  # noqa: E402

VIOLATIONS = ("joint_limit_violation_pct", "self_collision_pct", "obstacle_collision_pct")
RECORD_COLUMNS = ("motion", "run", "variant", "status", "seconds", "node", "error")


def variant_rows(out: Path, records: list[dict]) -> list[dict]:
    """One row per motion, run ('' or the arm of an ``--arm both`` run) and variant: the
    record's status, seconds and node, every score of its scores.json and ``length_ratio_M``;
    a failed motion is one row with its error, a done one whose files are gone one 'missing'."""
    rows = []
    for record in records:
        common = {k: record.get(k) for k in ("motion", "status", "seconds", "node", "error")}
        runs = ("right", "left") if record.get("arm") == "both" else ("",)
        if record["status"] == "done" and not all((out / record["motion"] / r / "scores.json").is_file() for r in runs):
            common.update(status="missing", error="the run directory no longer holds its scores.json")
        if common["status"] != "done":
            rows.append({**common, "run": "", "variant": ""})
            continue
        for run in runs:
            directory = out / record["motion"] / run
            scores = json.loads((directory / "scores.json").read_text())["variants"]
            config = load_yaml(directory / "config.yaml")
            reference = next(
                (s["length_kinetic"] for n, s in scores.items() if config["variants"][n]["metric"] == "kinetic"), None
            )
            for name, s in scores.items():
                ratio = s["length_kinetic"] / reference if reference else None
                row = {**common, "run": run, "variant": name, **s, "length_ratio_M": ratio}
                row["strict"] = _is_strict(config["variants"][name])
                rows.append(row)
    return rows


def _is_strict(variant: dict) -> bool:
    return variant.get("metric") == "barrier" and BARRIER_KINDS[variant["barrier"]].is_strict


def write_summaries(out: Path, records: list[dict]) -> None:
    """Write summary.csv, summary.md and summary.png of ``records`` (manifest lines) into ``out``."""
    rows = variant_rows(out, records)
    write_atomic(out / "summary.csv", _csv(rows))
    write_atomic(out / "summary.md", _markdown(rows, records))
    write_atomic(out / "summary.png", _figure(rows))


def _csv(rows: list[dict]) -> str:
    columns = list(RECORD_COLUMNS)
    for row in rows:
        columns += [k for k in row if k not in columns]
    text = io.StringIO()
    writer = csv.DictWriter(text, fieldnames=columns, extrasaction="ignore")
    writer.writeheader()
    for row in rows:
        writer.writerow({k: "" if row.get(k) is None else row[k] for k in columns})
    return text.getvalue()


def _by_variant(rows: list[dict]) -> dict[str, list[dict]]:
    groups: dict[str, list[dict]] = {}
    for row in rows:
        if row["variant"]:
            groups.setdefault(row["variant"], []).append(row)
    return groups


def _mean_max(values: list) -> str:
    values = [v for v in values if v is not None]
    return f"{np.mean(values):.2f} / {np.max(values):.2f}" if values else "n/a"


def _millimetres(row: dict) -> float | None:
    """The row's hand-path deviation in mm (None without one)."""
    value = row.get("hand_path_deviation_m")
    return None if value is None else 1e3 * value


def _markdown(rows: list[dict], records: list[dict]) -> str:
    done = sum(r["status"] == "done" for r in records)
    failed = [r for r in records if r["status"] != "done"]
    durations = sorted({k for row in rows for k in row if "duration" in k})
    lines = [
        "# Batch summary",
        "",
        f"{len(records)} motion(s): {done} done, {len(failed)} failed. Percentages are of the executed "
        "trajectory's samples; l_M / M is the kinetic length over the M variant's on the same motion.",
        "",
        "| variant | runs | certified | joint limits % mean / max | self-collision % mean / max "
        "| obstacle % mean / max | l_M / M mean / max | hand deviation mm mean / max |"
        + "".join(f" {k} mean / max |" for k in durations),
        "|---|---|---|---|---|---|---|---|" + "---|" * len(durations),
    ]
    for name, group in _by_variant(rows).items():
        strict = all(r["strict"] for r in group)
        certified = f"{sum(bool(r['certified']) for r in group)} of {len(group)}" if strict else "no strict barrier"
        deviation = [
            None if r.get("hand_path_deviation_m") is None else 1e3 * r["hand_path_deviation_m"] for r in group
        ]
        cells = [_mean_max([r.get(k) for r in group]) for k in VIOLATIONS]
        cells += [_mean_max([r["length_ratio_M"] for r in group]), _mean_max(deviation)]
        cells += [_mean_max([r.get(k) for r in group]) for k in durations]
        lines.append(f"| {name} | {len(group)} | {certified} | " + " | ".join(cells) + " |")
    if not durations:
        lines += ["", "Duration ratios: not in these scores (no duration score)."]
    lines += ["", "## Failures", ""]
    if failed:
        lines += ["| motion | reason |", "|---|---|"]
        lines += [f"| {r['motion']} | {str(r['error']).replace('|', '/')} |" for r in failed]
    else:
        lines.append("None.")
    return "\n".join(lines) + "\n"


def _figure(rows: list[dict]) -> bytes:
    groups = _by_variant(rows)
    names = list(groups)
    panels = [
        ("joint-limit violation (%)", lambda r: r.get("joint_limit_violation_pct")),
        ("self-collision (%)", lambda r: r.get("self_collision_pct")),
        ("l_M / l_M(M)", lambda r: r.get("length_ratio_M")),
        (
            "hand deviation (mm)",
            lambda r: None if r.get("hand_path_deviation_m") is None else 1e3 * r["hand_path_deviation_m"],
        ),
    ]
    fig, axes = plt.subplots(1, len(panels), figsize=(3.2 * len(panels), 3.4), squeeze=False)
    rng = np.random.default_rng(0)  # horizontal jitter of the points only
    for ax, (label, value) in zip(axes[0], panels, strict=True):
        for i, name in enumerate(names):
            values = np.array([v for v in map(value, groups[name]) if v is not None], dtype=float)
            if not len(values):
                continue
            style = variant_style(name, names)
            ax.boxplot([values], positions=[i], widths=0.5, showfliers=False)
            ax.scatter(i + rng.uniform(-0.15, 0.15, len(values)), values, s=12, color=style["color"], zorder=3)
        ax.set_xticks(range(len(names)), [variant_style(n, names)["label"] for n in names], rotation=30)
        ax.set_title(label, fontsize=10)
    fig.suptitle(f"{len({r['motion'] for r in rows if r['variant']})} motion(s) per variant", fontsize=10)
    fig.tight_layout()
    buffer = io.BytesIO()
    try:
        fig.savefig(buffer, format="png", dpi=100)
    finally:
        plt.close(fig)
    return buffer.getvalue()
