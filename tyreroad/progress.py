"""Progress reporting for long work: a callable ``progress(done, total, message)``.

Stage functions accept ``progress=None`` (silent) or any such callable; the CLI passes a
:class:`TerminalProgress` that draws one updating line on stderr (only when stderr is a terminal,
otherwise a line every 10 %).
"""

from __future__ import annotations

import sys
import time
from collections.abc import Callable

ProgressCallback = Callable[[int, int, str], None]


def silent(done: int, total: int, message: str = "") -> None:
    """The do-nothing progress callback.

    Parameters
    ----------
    done, total : int
        Work done and in all.
    message : str, optional
        What is being done.
    """


class TerminalProgress:
    """Draw progress of long work on stderr."""

    def __init__(self, stream=None, min_interval: float = 0.2):
        self.stream = stream or sys.stderr
        self.tty = hasattr(self.stream, "isatty") and self.stream.isatty()
        self.min_interval = min_interval
        self._last = 0.0
        self._last_decile: dict[str, int] = {}
        self._start: dict[str, float] = {}

    def __call__(self, done: int, total: int, message: str = "") -> None:
        now = time.monotonic()
        start = self._start.setdefault(message, now)
        frac = done / total if total else 1.0
        if self.tty:
            if done < total and now - self._last < self.min_interval:
                return
            self._last = now
            bar = "#" * int(30 * frac)
            line = f"\r{message:<28s} [{bar:<30s}] {done}/{total} {now - start:6.1f} s"
            self.stream.write(line + ("\n" if done >= total else ""))
            self.stream.flush()
        else:
            decile = int(10 * frac)
            if decile > self._last_decile.get(message, -1) or done >= total:
                self._last_decile[message] = decile
                self.stream.write(f"{message}: {done}/{total} ({now - start:.1f} s)\n")
                self.stream.flush()
