"""Atomic writes: shared file modes, no temporary left behind, nothing replaced on failure."""

import os
import stat

import numpy as np
import pytest

from geodesic_transfer.evaluation.plots import plot_hand_paths
from geodesic_transfer.files import write_atomic


def test_new_files_are_0644_and_replaced_files_keep_their_mode(tmp_path):
    old = os.umask(0o022)
    try:
        path = write_atomic(tmp_path / "a.txt", "one")
        assert stat.S_IMODE(path.stat().st_mode) == 0o644
        path.chmod(0o600)
        write_atomic(path, b"two")
        assert path.read_bytes() == b"two" and stat.S_IMODE(path.stat().st_mode) == 0o600
    finally:
        os.umask(old)
    assert [p.name for p in tmp_path.iterdir()] == ["a.txt"]


def test_a_failed_write_leaves_the_old_file_and_no_temporary(tmp_path):
    path = write_atomic(tmp_path / "a.txt", "kept")
    with pytest.raises(TypeError):
        write_atomic(path, 3.0)  # not bytes or str
    assert path.read_text() == "kept" and [p.name for p in tmp_path.iterdir()] == ["a.txt"]


def test_figures_are_written_with_the_shared_mode(tmp_path):
    """Figures used to be written with mkstemp's 0600 while the other outputs were 0644."""
    out = tmp_path / "h.png"
    plot_hand_paths(out, {"inv": np.zeros((3, 3))})
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert stat.S_IMODE(out.stat().st_mode) == 0o644


def test_missing_parent_directories_are_created(tmp_path):
    target = tmp_path / "a" / "b" / "out.json"
    write_atomic(target, "{}")
    assert target.read_text() == "{}"
