"""The shipped configs by name, each with its kind and the command that runs it.

A shipped config is a ``scene`` (one geodesic between a start and a goal, or obstacles), a
``motion`` (an experiment on a recorded motion it names) or a ``transfer`` config (its motion
file left empty, for ``transfer MOTION --config NAME`` to set). ``geodesic-transfer configs``
prints :func:`shipped_catalog`; reading it needs no torch.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Literal

from geodesic_transfer.config.strict import load_yaml
from geodesic_transfer.resources import shipped_configs


@dataclass(frozen=True)
class ShippedConfig:
    """One shipped config: its ``name``, ``kind``, the ``command`` (after ``geodesic-transfer``)
    that runs it, and its ``path``."""

    name: str
    kind: Literal["scene", "motion", "transfer"]
    command: str
    path: Path


def shipped_catalog() -> list[ShippedConfig]:
    """Every shipped config, in the order of :func:`~geodesic_transfer.resources.shipped_configs`."""
    catalog = []
    for name, path in shipped_configs().items():
        scene = load_yaml(path).get("scene") or {}
        motion = scene.get("motion") or {}
        kind: Literal["scene", "motion", "transfer"] = (
            "transfer" if "motion" in scene and not motion.get("file") else "motion" if motion else "scene"
        )
        command = f"transfer MOTION --config {name}" if kind == "transfer" else f"experiment {name}"
        catalog.append(ShippedConfig(name, kind, command, path))
    return catalog
