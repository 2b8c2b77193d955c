"""How each metric variant is drawn, in every figure and in the Rerun recording: purple M,
blue exponential barrier, red inverse barrier (dark red dash-dot: the paper's setting),
orange CollisionIK; any other variant takes
the next colour of :data:`OTHER_COLORS` (none of them close to those four, nor to the grey of
the human reference) in the order the run lists its other variants, with the next line style
each time the colours run out."""

from __future__ import annotations

from collections.abc import Sequence

STYLE = {
    "kinetic": dict(color="#7b2d8e", linestyle="--", label="M"),
    "exp": dict(color="#4682b4", linestyle="--", label="G, b_exp"),
    "inv": dict(color="#c0392b", linestyle="-", label="G, b_inv rel. M"),
    "inv_paper": dict(color="#6b0f1a", linestyle="-.", label="G, b_inv (paper)"),
    "collision_ik": dict(color="#f39c12", linestyle="-", label="CollisionIK"),
}
#: green, cyan, brown, pink, olive (matplotlib's tab10 without its blue, orange, red, purple, grey)
OTHER_COLORS = ("#2ca02c", "#17becf", "#8c564b", "#e377c2", "#bcbd22")
OTHER_LINESTYLES = ("-", "-.", ":")


def variant_style(name: str, names: Sequence[str]) -> dict:
    """Line style of variant ``name`` among the run's variants ``names`` (matplotlib kwargs)."""
    if name in STYLE:
        return STYLE[name]
    others = [n for n in dict.fromkeys(names) if n not in STYLE]
    i = others.index(name) if name in others else len(others)
    turn, k = divmod(i, len(OTHER_COLORS))
    return dict(color=OTHER_COLORS[k], linestyle=OTHER_LINESTYLES[turn % len(OTHER_LINESTYLES)], label=name)


def rgba(name: str, names: Sequence[str] = ()) -> tuple[int, int, int, int]:
    """The RGBA (uint8) colour of :func:`variant_style`."""
    h = variant_style(name, names)["color"]
    return (int(h[1:3], 16), int(h[3:5], 16), int(h[5:7], 16), 255)
