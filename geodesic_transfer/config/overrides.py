"""``--set KEY=VALUE``: one field of a config changed from the command line.

``KEY`` is the field's YAML path (``solver.starts``, ``variants.inv.sigma``,
``robot.limits.arm_t12_joint_r1``); ``VALUE`` is read as YAML with the config loader's own
syntax (``4``, ``0.1``, ``1e-3``, ``true``, ``[0.1, 0.2]``, ``{metric: kinetic}``). The
changed mapping is then loaded by the same strict loader as a file, so a wrong key or type
is refused with the YAML path of the field (``variants.inv: unknown key(s) sigmaa; ...``).
"""

from __future__ import annotations

import copy
import re

import yaml

from geodesic_transfer.config.strict import _UniqueKeyLoader
from geodesic_transfer.errors import ConfigFileError

_KEY = re.compile(r"^[A-Za-z_][A-Za-z0-9_]*(\.[A-Za-z0-9_]+)*$")


def parse_set(given: str) -> tuple[list[str], object]:
    """``KEY=VALUE`` -> (the key's path as a list, the value read as YAML)."""
    key, sep, text = given.partition("=")
    key = key.strip()
    if not sep or not _KEY.match(key):
        raise ConfigFileError(
            f"--set {given!r}: give KEY=VALUE with KEY a config field's YAML path, e.g. "
            "--set solver.starts=4 or --set variants.inv.sigma=0.1."
        )
    try:
        value = yaml.load(text, Loader=_UniqueKeyLoader)  # noqa: S506 - a SafeLoader
    except yaml.YAMLError as error:
        raise ConfigFileError(f"--set {key}: the value {text!r} is not valid YAML ({error.problem}).") from None
    return key.split("."), value


def apply_overrides(data: dict, sets: list[str] | tuple[str, ...] | None) -> dict:
    """A copy of the config mapping ``data`` with each ``KEY=VALUE`` of ``sets`` set (mappings
    on the way are created); the result is for the strict loader to validate."""
    if not sets:
        return data
    if not isinstance(data, dict):
        raise ConfigFileError("--set: the config is not a mapping.")
    data = copy.deepcopy(data)
    for given in sets:
        path, value = parse_set(given)
        holder = data
        for i, key in enumerate(path[:-1]):
            inner = holder.get(key)
            if inner is None:
                inner = holder[key] = {}
            if not isinstance(inner, dict):
                where = ".".join(path[: i + 1])
                raise ConfigFileError(
                    f"--set {'.'.join(path)}: {where} is {inner!r} in the config, not a mapping with fields."
                )
            holder = inner
        holder[path[-1]] = value
    return data


__all__ = ["apply_overrides", "parse_set"]
