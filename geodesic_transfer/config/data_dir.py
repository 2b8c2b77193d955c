"""The data directory, where motion paths of configs and command lines resolve (the KIT
recordings are not shipped with the package): ``--data-dir``, else the config's
``data_dir``, else the environment variable ``GEODESIC_TRANSFER_DATA``. Without one a
relative motion path is refused with a message naming the three."""

from __future__ import annotations

import os
from pathlib import Path

from geodesic_transfer.errors import ConfigFileError
from geodesic_transfer.resources import DATA_DIR

#: the environment variable naming the directory motion paths resolve against
DATA_ENV = "GEODESIC_TRANSFER_DATA"


def default_data_dir() -> Path | None:
    """The data directory when neither ``--data-dir`` nor a config's ``data_dir`` gives one:
    ``$GEODESIC_TRANSFER_DATA``, else none."""
    given = os.environ.get(DATA_ENV)
    return Path(given).expanduser() if given else None


def data_root(data_dir: str | Path | None = None) -> Path | None:
    """``data_dir`` (``--data-dir``), else :func:`default_data_dir`, resolved; None if neither."""
    given = data_dir or default_data_dir()
    return Path(given).expanduser().resolve() if given else None


def no_data_dir_message(what: str) -> str:
    """Why ``what`` (a path relative to the data directory) cannot be found: no data directory
    is set; names the three ways to set one."""
    return (
        f"{what} is relative to the data directory, and none is set: pass --data-dir DIR, set "
        f"data_dir in the config, or set the environment variable {DATA_ENV}=DIR (DIR: your KIT "
        "download, holding kit/ and mmm/); or give the file's path."
    )


def motion_file(given: str | Path, data_dir: str | Path | None = None) -> Path:
    """A motion argument as a file: the path as given (relative to the current directory),
    else relative to the data directory (``data_dir``, else :func:`default_data_dir`), else a
    motion shipped with the package by its bare name (``synthetic_reach.xml``)."""
    path = Path(given).expanduser()
    root = data_root(data_dir)
    searched = [path] if path.is_absolute() or root is None else [path, root / path]
    if len(path.parts) == 1 and path.suffix == ".xml" and (DATA_DIR / path).is_file():
        searched.append(DATA_DIR / path)
    for candidate in searched:
        if candidate.is_file():
            return candidate
    if any(candidate.is_dir() for candidate in searched):
        raise ConfigFileError(f"motion '{given}' is a directory; give an MMM .xml file.")
    if root is None and not path.is_absolute():
        raise ConfigFileError(f"motion file '{given}' not found in the current directory; " + no_data_dir_message("it"))
    raise ConfigFileError(
        f"motion file '{given}' not found (searched {' and '.join(str(c) for c in searched)}"
        + (f"; data directory {root}" if root is not None else "")
        + "); pass --data-dir pointing at your KIT download, or a path to the file."
    )


__all__ = ["DATA_ENV", "data_root", "default_data_dir", "motion_file", "no_data_dir_message"]
