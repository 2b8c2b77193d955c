"""Progress reporting for long work (experiments, variants, geodesic solves): one clear line
per stage, and a progress bar that redraws in place on a terminal (plain lines otherwise).

:class:`ProgressBar` counts work with a known total (motions of a batch); :class:`GeodesicProgress`
counts the geodesics of a run (every geodesic variant's segments, known once the motion is
segmented) with the stage (the variant being solved, its solver iteration) and the elapsed
time. On a stream that is not a terminal (a log file) only the final line is written, without
control characters; nothing at all when disabled (``--quiet``).
"""

from __future__ import annotations

import os
import shutil
import sys
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager


class ProgressBar:
    """``with ProgressBar("solving", total=150) as bar: bar.update(i, "E=1.23")``.

    Draws to stderr; silent when ``enabled`` is False (``--quiet``). On a non-terminal stream
    it prints only the final line, so logs stay readable.
    """

    def __init__(
        self, label: str, total: int, *, enabled: bool = True, stream=None, width: int = 28, exact: bool = False
    ):
        self.label, self.total, self.enabled, self.width = label, max(int(total), 1), enabled, width
        self.exact = exact  # the total is the work's own: a bar closed early shows what was done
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

    def clear(self) -> None:
        """Erase the bar from a terminal line (before other output); the next update redraws it."""
        if self.enabled and self.tty:
            self.stream.write("\r\x1b[K")
            self.stream.flush()

    def close(self) -> None:
        """The final line; work that ended before ``total`` (a solver that converged early)
        shows as complete, unless the total is ``exact``."""
        if not self.enabled:
            return
        if not self.exact:
            self.total = max(min(self.total, self.value), 1)
        line = self._line()
        self.stream.write(("\r\x1b[K" + line[: self._columns()]) if self.tty else line)
        self.stream.write("\n")
        self.stream.flush()
        self.enabled = False


class GeodesicProgress:
    """The geodesics of one run, done / total, with the stage and the elapsed time::

        [table] geodesics [##############--------------] 2/4   3.1s inv: iteration 42, energy 1.23

    ``total``: the run's geodesics (segments x geodesic variants). Each variant's solve is one
    :meth:`stage` (its geodesics are solved as one batch, so they complete together)."""

    def __init__(self, label: str, total: int, *, enabled: bool = True, stream=None):
        self.bar = ProgressBar(f"[{label}] geodesics", total, enabled=enabled and total > 0, stream=stream, exact=True)
        self.done = 0

    def __enter__(self) -> GeodesicProgress:
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    @contextmanager
    def stage(self, name: str, geodesics: int) -> Iterator[Callable[[int, str], None]]:
        """Solving ``geodesics`` of variant ``name``: yields ``update(iteration, note)``."""
        self.bar.update(self.done, f"{name}: solving {geodesics}")

        def update(iteration: int, note: str = "") -> None:
            self.bar.update(self.done, f"{name}: iteration {iteration}" + (f", {note}" if note else ""))

        yield update
        self.done += geodesics
        self.bar.update(self.done, f"{name}: solved, scoring")

    def logging(self, log: Callable[[str], None]) -> Callable[[str], None]:
        """``log`` that first erases the bar, so that a message gets a line of its own."""

        def logged(message: str) -> None:
            self.bar.clear()
            log(message)

        return logged

    def close(self) -> None:
        self.bar.value, self.bar.note = self.done, ""
        self.bar.close()
