"""A single output file (``benchmark --out FILE``), checked before any work: not a directory, not
an existing file unless overwriting, in a directory that can be written. A run directory is
checked by :func:`geodesic_transfer.pipeline.outputs.prepare_output_dir`."""

from __future__ import annotations

from pathlib import Path

from geodesic_transfer.errors import ConfigFileError
from geodesic_transfer.pipeline.outputs import check_writable


def check_output_file(path: Path, overwrite: bool) -> None:
    """Refuse an output file that could not be written, or would silently replace one."""
    if path.is_dir():
        raise ConfigFileError(f"--out '{path}' is a directory; give a file name such as {path / 'benchmark.json'}.")
    if path.exists() and not overwrite:
        raise ConfigFileError(f"--out '{path}' exists; pass --overwrite to replace it or choose another file.")
    check_writable(path.parent, "--out")
