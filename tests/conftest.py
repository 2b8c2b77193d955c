"""Shared pytest fixtures.

``shared_data``: the real-data directory, ``$GEODESIC_TRANSFER_DATA``; where that is not set,
the tests set it to this checkout's development default, ``../shared/data`` next to the
repository root (the installed package has no default). Tests that use it are skipped when it
is absent, except under ``CI=true``, where a missing data directory is a failure.
"""

from __future__ import annotations

import os
from pathlib import Path

import pytest

from geodesic_transfer.config.data_dir import DATA_ENV, default_data_dir
from geodesic_transfer.runtime import configure_threads

configure_threads()  # one torch thread: see geodesic_transfer/runtime.py

REPO_ROOT = Path(__file__).resolve().parents[1]
if not os.environ.get(DATA_ENV):  # the checkout's, for development (the package has no default)
    os.environ[DATA_ENV] = str(REPO_ROOT.parent / "shared" / "data")


def _in_ci() -> bool:
    return os.environ.get("CI", "").strip().lower() in {"true", "1", "yes"}


def shared_data_dir() -> Path:
    """The real-data directory; skips the calling test when absent (fails when ``CI=true``)."""
    path = default_data_dir().expanduser().resolve()
    if not (path / "kit").is_dir():
        msg = (
            f"real data not found: expected a 'kit' folder in {path} "
            f"(set {DATA_ENV} to the directory holding kit/ and mmm/)"
        )
        if _in_ci():
            pytest.fail(f"{msg}; CI=true requires the real-data tests to run.", pytrace=False)
        pytest.skip(msg)
    return path


@pytest.fixture(scope="session")
def shared_data() -> Path:
    """Path of the shared real-data directory (see :func:`shared_data_dir`)."""
    return shared_data_dir()
