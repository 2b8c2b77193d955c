"""Progress bars: drawn in place on a terminal, one final line otherwise, silent when quiet."""

import io

from geodesic_transfer.progress import ProgressBar


class Terminal(io.StringIO):
    def isatty(self):
        return True


def test_progress_bar_on_a_terminal_and_in_a_log():
    tty = Terminal()
    with ProgressBar("solving", total=4, stream=tty) as bar:
        for i in range(1, 5):
            bar.update(i, f"energy {i}")
    frames = tty.getvalue().split("\r")
    assert len(frames) == 6 and "[" + "#" * 28 + "] 4/4" in frames[-1] and frames[-1].endswith("\n")
    log = io.StringIO()
    with ProgressBar("solving", total=10, stream=log) as bar:
        bar.update(5, "half")
    # work that ended early (a converged solver) closes as complete
    assert log.getvalue().count("\n") == 1 and "5/5" in log.getvalue() and "half" in log.getvalue()
    quiet = io.StringIO()
    with ProgressBar("solving", total=10, stream=quiet, enabled=False) as bar:
        bar.update(3)
    assert quiet.getvalue() == ""


def test_progress_bar_fits_a_narrow_terminal(monkeypatch):
    """On an 80- or 40-column terminal a wider line would wrap and the carriage return would
    then redraw only its last row; every frame is cut to the width less one and erases the
    rest of the line."""
    import os
    import shutil

    monkeypatch.setattr(shutil, "get_terminal_size", lambda fallback=None: os.terminal_size((40, 24)))
    tty = Terminal()
    with ProgressBar("  inv: 13 geodesic(s)", total=450, stream=tty) as bar:
        for i in range(1, 4):
            bar.update(i, f"energy {100.0 / i:.3f}")
    frames = [f for f in tty.getvalue().split("\r") if f]
    assert len(frames) == 4 and all(f.startswith("\x1b[K") for f in frames)
    assert all(len(f.rstrip("\n")) - len("\x1b[K") <= 39 for f in frames)
