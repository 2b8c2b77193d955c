"""The one check of the config schema: a condition on a YAML path, refused as a ConfigFileError.

Every section's ``validate(path)`` states its conditions with :func:`require`, so a refusal
names the offending key's YAML path (``variants.inv.sigma: must be ...``).
"""

from __future__ import annotations

from geodesic_transfer.errors import ConfigFileError


def require(condition: bool, path: str, message: str) -> None:
    """Refuse the config at YAML ``path`` with ``message`` (what is wrong, how to fix it) unless ``condition``."""
    if not condition:
        raise ConfigFileError(f"{path}: {message}")
