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


def test_geodesic_progress_shows_stage_geodesics_and_time():
    """The run's geodesics done / total (known once the motion is segmented), the variant
    being solved with its iteration, and the elapsed time; a log file gets the final line
    only, without control characters."""
    import re

    from geodesic_transfer.progress import GeodesicProgress

    tty = Terminal()
    messages = []
    with GeodesicProgress("table", 6, stream=tty) as progress:
        log = progress.logging(lambda m: (tty.write(m + "\n"), messages.append(m)))
        for name in ("kinetic", "inv"):
            with progress.stage(name, 3) as update:
                update(1, "energy 2.5")
                update(2, "energy 1.5")
            log(f"[table] {name}: done")
    frames = [f for f in tty.getvalue().split("\r") if f]
    assert re.fullmatch(
        r"\x1b\[K\[table\] geodesics \[-{28}\] 0/6 +\d+\.\ds kinetic: iteration 2, energy 1.5", frames[2]
    )
    assert any(re.search(r"\] 3/6 +\d+\.\ds inv: iteration 1, energy 2.5$", f) for f in frames)
    assert any(re.search(r"\] 3/6 +\d+\.\ds kinetic: solved, scoring$", f) for f in frames)
    assert frames[-2] == "\x1b[K[table] inv: done\n"  # the bar erased before a message
    assert re.fullmatch(r"\x1b\[K\[table\] geodesics \[#{28}\] 6/6 +\d+\.\ds\n", frames[-1])
    log_file = io.StringIO()
    with GeodesicProgress("table", 6, stream=log_file) as progress:
        with progress.stage("kinetic", 3) as update:
            update(1, "energy 2.5")
    text = log_file.getvalue()
    assert re.fullmatch(r"\[table\] geodesics \[#{14}-{14}\] 3/6 +\d+\.\ds\n", text)  # stopped early: as it is
    assert not re.search(r"[\x00-\x09\x0b-\x1f\x7f]", text)
    quiet = io.StringIO()
    with GeodesicProgress("table", 6, stream=quiet, enabled=False) as progress:
        with progress.stage("kinetic", 3) as update:
            update(1)
    assert quiet.getvalue() == ""


def test_a_quiet_or_logged_run_writes_no_control_characters(tmp_path):
    """A run's stderr into a file (not a terminal): plain lines; -q: nothing."""
    import re
    import subprocess
    import sys

    argv = [sys.executable, "-m", "geodesic_transfer.cli", "transfer", "synthetic_reach.xml", "--variants", "kinetic"]
    argv += ["--no-record", "--set", "evaluation.mesh_check=false", "--set", "solver.max_iterations=5", "--out"]
    logged = subprocess.run([*argv, str(tmp_path / "a")], capture_output=True, text=True, check=True)
    assert re.search(r"^\[synthetic_reach\] geodesics \[#{28}\] (\d+)/\1 +\d+\.\ds$", logged.stderr, re.M)
    assert not re.search(r"[\x00-\x09\x0b-\x1f\x7f]", logged.stderr + logged.stdout)
    quiet = subprocess.run([*argv, str(tmp_path / "b"), "-q"], capture_output=True, text=True, check=True)
    assert quiet.stderr == "" and quiet.stdout == ""
