"""Progress reporting for long work (experiments, variants, geodesic solves): one clear line
per stage, and a progress bar that redraws in place on a terminal (plain lines otherwise)."""

from __future__ import annotations

import os
import shutil
import sys
import time


class ProgressBar:
    """``with ProgressBar("solving", total=150) as bar: bar.update(i, "E=1.23")``.

    Draws to stderr; silent when ``enabled`` is False (``--quiet``). On a non-terminal stream
    it prints only the final line, so logs stay readable.
    """

    def __init__(self, label: str, total: int, *, enabled: bool = True, stream=None, width: int = 28):
        self.label, self.total, self.enabled, self.width = label, max(int(total), 1), enabled, width
        self.stream = stream or sys.stderr
        self.tty = hasattr(self.stream, "isatty") and self.stream.isatty()
        self.started = time.perf_counter()
        self.value, self.note = 0, ""

    def __enter__(self) -> ProgressBar:
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def _line(self) -> str:
        filled = int(self.width * min(self.value, self.total) / self.total)
        bar = "#" * filled + "-" * (self.width - filled)
        elapsed = time.perf_counter() - self.started
        return f"{self.label} [{bar}] {self.value}/{self.total} {elapsed:5.1f}s {self.note}".rstrip()

    def _columns(self) -> int:
        """The width, less one, of the terminal the bar is drawn on (stderr, also when stdout
        is redirected): a longer line would wrap, and a carriage return then redraws only its
        last row (stacking bars on screen)."""
        try:
            columns = os.get_terminal_size(self.stream.fileno()).columns
        except (AttributeError, OSError, ValueError):
            columns = shutil.get_terminal_size(fallback=(120, 24)).columns
        return max(20, columns - 1)

    def update(self, value: int, note: str = "") -> None:
        self.value, self.note = value, note
        if self.enabled and self.tty:
            self.stream.write("\r\x1b[K" + self._line()[: self._columns()])  # erase to the line's end
            self.stream.flush()

    def close(self) -> None:
        """The final line; work that ended before ``total`` (a solver that converged early)
        shows as complete."""
        if not self.enabled:
            return
        self.total = max(min(self.total, self.value), 1)
        line = self._line()
        self.stream.write(("\r\x1b[K" + line[: self._columns()]) if self.tty else line)
        self.stream.write("\n")
        self.stream.flush()
        self.enabled = False
