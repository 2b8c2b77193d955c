"""The report's section on timing: how long the robot needs within its limits, and how far
above them the human's timing is."""

from __future__ import annotations

TIMING_COLUMNS = (
    ("human_duration_s", "human s"),
    ("executable_duration_s", "executable s"),
    ("duration_ratio", "ratio"),
    ("velocity_limit_ratio", "human v"),
    ("acceleration_limit_ratio", "human a"),
    ("torque_limit_ratio", "human tau"),
    ("executable_velocity_limit_ratio", "exec. v"),
    ("executable_acceleration_limit_ratio", "exec. a"),
    ("executable_torque_limit_ratio", "exec. tau"),
)


def _num(value) -> str:
    return "n/a" if value is None else f"{value:.2f}" if abs(value) >= 0.01 or value == 0 else f"{value:.4f}"


def timing_section(results: dict, reference: str = "inv") -> list[str]:
    """Markdown lines: a table of both timings per experiment and variant, then one sentence
    per experiment on the duration ratio of the ``reference`` variant (or its first variant
    that was retimed)."""
    lines = [
        "## Executable timing",
        "",
        "The human timing executes each geodesic over the human segment's duration; the "
        "executable timing is the time-optimal one along the same path (TOPP-RA) within ARMAR-6's "
        "URDF velocity and effort limits and the configured acceleration limits, stopping at each "
        "key pose (velocity-continuous). Ratios: max over joints and samples of |value| / limit "
        "(v velocity, a acceleration, tau torque by inverse dynamics); `ratio` = executable / "
        "human duration. Path-only scores are the same for both timings.",
        "",
        "| experiment | variant | " + " | ".join(label for _, label in TIMING_COLUMNS) + " |",
        "|---|---|" + "---|" * len(TIMING_COLUMNS),
    ]
    sentences = []
    for name, variants in results.items():
        for v, scores in variants.items():
            if "human_duration_s" not in scores:
                continue
            lines.append(f"| {name} | {v} | " + " | ".join(_num(scores.get(k)) for k, _ in TIMING_COLUMNS) + " |")
        timed = [v for v, s in variants.items() if s.get("duration_ratio") is not None]
        if timed:
            v = reference if reference in timed else timed[0]
            s = variants[v]
            sentences.append(
                f"- **{name}** ({v}): the robot needs {s['duration_ratio']:.2f}x the human's time "
                f"({s['executable_duration_s']:.2f} s instead of {s['human_duration_s']:.2f} s) within its "
                f"limits; at the human's pace its peak joint speed would be {s['velocity_limit_ratio']:.1f}x, "
                f"its peak acceleration {s['acceleration_limit_ratio']:.1f}x and its peak torque "
                f"{_num(s['torque_limit_ratio'])}x the limit."
            )
    return lines + [""] + sentences + [""]
