"""How each metric variant is drawn, in every figure and in the Rerun recording: purple M,
blue exponential barrier, red inverse barrier, orange CollisionIK."""

from __future__ import annotations

STYLE = {
    "kinetic": dict(color="#7b2d8e", linestyle="--", label="M"),
    "exp": dict(color="#4682b4", linestyle="--", label="G, b_exp"),
    "inv": dict(color="#c0392b", linestyle="-", label="G, b_inv"),
    "collision_ik": dict(color="#f39c12", linestyle="-", label="CollisionIK"),
}


def rgba(name: str) -> tuple[int, int, int, int] | None:
    """The RGBA (uint8) colour of a known variant name, None for others."""
    style = STYLE.get(name)
    if style is None:
        return None
    h = style["color"]
    return (int(h[1:3], 16), int(h[3:5], 16), int(h[5:7], 16), 255)
