"""The files shipped inside the package, found through :mod:`importlib.resources` (so an
installed wheel finds them as a source checkout does):

- ``configs/``: the experiment configs (``table``, ``reaching``, ..., and ``transfer``, the
  defaults of ``geodesic-transfer transfer``), and those of other robots in a folder per robot
  (``g1/table``, ...); ``geodesic-transfer configs`` lists them and
  ``configs --copy DIR`` copies them for editing;
- ``data/``: the synthetic MMM clip ``synthetic_reach.xml`` (``scripts/make_synthetic_motion.py``)
  and the collision models ``<robot>_collision.json`` (``geodesic-transfer fit-collision``);
- ``robots/``: the robot entries ``<robot>.yaml`` (:mod:`geodesic_transfer.robot.entry`).

A config is named either by a path (a file) or by the bare name of a shipped one (``table``
or ``table.yaml``): :func:`config_file`. The KIT recordings are not shipped; they are found in
the data directory (see :func:`geodesic_transfer.config.data_dir.default_data_dir`).
"""

from __future__ import annotations

import shutil
from importlib.resources import files
from pathlib import Path

from geodesic_transfer.errors import ConfigFileError

CONFIG_SUFFIX = ".yaml"
TRANSFER_CONFIG = "transfer"  # the config of `transfer` and `batch` when --config is not given


def _folder(name: str) -> Path:
    """A shipped folder as a file-system path (the package is installed unzipped)."""
    return Path(str(files(__name__) / name))


CONFIG_DIR = _folder("configs")
DATA_DIR = _folder("data")
ROBOT_DIR = _folder("robots")
SYNTHETIC_CLIP = DATA_DIR / "synthetic_reach.xml"


def data_file(name: str) -> Path:
    """The shipped data file ``name`` (e.g. ``armar6_collision.json``)."""
    return DATA_DIR / name


def shipped_robot_entries() -> dict[str, Path]:
    """File stem -> file of every shipped robot entry, sorted by name."""
    return {path.stem: path for path in sorted(ROBOT_DIR.glob(f"*{CONFIG_SUFFIX}"))}


def shipped_configs() -> dict[str, Path]:
    """Name -> file of every shipped config, sorted by name."""
    return {path.stem: path for path in sorted(CONFIG_DIR.glob(f"*{CONFIG_SUFFIX}"))}


def shipped_config(name: str) -> Path:
    """The shipped config ``name`` (without ``.yaml``); an unknown name is refused."""
    path = CONFIG_DIR / f"{name}{CONFIG_SUFFIX}"
    if not path.is_file():
        raise ConfigFileError(
            f"no shipped config '{name}'; the shipped configs are {', '.join(shipped_configs())} "
            "(`geodesic-transfer configs` lists them)."
        )
    return path


def config_file(given: str | Path) -> Path:
    """A config argument as a file: the path as given when that file exists, else the shipped
    config of that name (``table`` or ``table.yaml``; a robot's folder of configs:
    ``g1/table``). A path that
    names no file is returned as given, for the YAML loader to refuse with its message."""
    path = Path(given)
    if path.exists() or path.is_absolute() or ".." in path.parts:
        return path
    name = str(path.as_posix()).removesuffix(CONFIG_SUFFIX)
    shipped = CONFIG_DIR / f"{name}{CONFIG_SUFFIX}"
    return shipped if shipped.is_file() else path


def config_name(path: str | Path) -> str:
    """How to name the config file ``path`` on a command line: a shipped config by its bare
    name, any other by its path."""
    path = Path(path)
    if path.suffix == CONFIG_SUFFIX and path.parent == CONFIG_DIR:
        return path.stem
    if path.suffix == CONFIG_SUFFIX and path.parent.parent == CONFIG_DIR:
        return f"{path.parent.name}/{path.stem}"
    return str(path)


def copy_configs(destination: str | Path, *, overwrite: bool = False) -> list[Path]:
    """Copy every shipped config into ``destination`` (created) for editing; an existing file
    there is refused unless ``overwrite``. Returns the files written."""
    destination = Path(destination)
    if destination.exists() and not destination.is_dir():
        raise ConfigFileError(f"configs --copy: '{destination}' is a file; give a directory.")
    sources = shipped_configs()
    clashes = [name for name, path in sources.items() if (destination / path.name).exists()]
    if clashes and not overwrite:
        raise ConfigFileError(
            f"configs --copy: {destination} already holds {', '.join(f'{n}{CONFIG_SUFFIX}' for n in clashes)}; "
            "pass --overwrite to replace them or choose another directory."
        )
    try:
        destination.mkdir(parents=True, exist_ok=True)
        return [Path(shutil.copyfile(path, destination / path.name)) for path in sources.values()]
    except OSError as error:
        raise ConfigFileError(f"configs --copy: cannot write to {destination}: {error.strerror}.") from None


__all__ = [
    "CONFIG_DIR",
    "DATA_DIR",
    "ROBOT_DIR",
    "SYNTHETIC_CLIP",
    "config_file",
    "config_name",
    "copy_configs",
    "data_file",
    "shipped_config",
    "shipped_configs",
    "shipped_robot_entries",
]
