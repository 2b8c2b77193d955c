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
    assert log.getvalue().count("\n") == 1 and "5/10" in log.getvalue() and "half" in log.getvalue()
    quiet = io.StringIO()
    with ProgressBar("solving", total=10, stream=quiet, enabled=False) as bar:
        bar.update(3)
    assert quiet.getvalue() == ""
