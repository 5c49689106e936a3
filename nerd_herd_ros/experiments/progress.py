"""A text progress bar on stderr: trials done, elapsed time and an estimate of the time left.

On a terminal the bar is redrawn in place; when stderr is a file or a pipe it
prints one line per tenth of the work, so logs stay short.
"""

from __future__ import annotations

import sys
import time
from typing import TextIO


def clock(seconds: float) -> str:
    """``83.2 -> "1:23"``, ``3725 -> "1:02:05"``."""
    s = int(round(max(seconds, 0.0)))
    h, rest = divmod(s, 3600)
    m, s = divmod(rest, 60)
    return f"{h}:{m:02d}:{s:02d}" if h else f"{m}:{s:02d}"


class ProgressBar:
    """``[#########...........] 9/20 trials  0:41 elapsed  ~0:50 left  label``."""

    def __init__(self, total: int, label: str = "", stream: TextIO | None = None, enabled: bool = True,
                 width: int = 28) -> None:
        self.total = max(int(total), 0)
        self.label = label
        self.stream = sys.stderr if stream is None else stream
        self.enabled = enabled
        self.width = width
        self.done = 0
        self.start = time.monotonic()
        self._tty = bool(getattr(self.stream, "isatty", lambda: False)())
        self._last_decile = -1
        if enabled:
            self._draw()

    def line(self) -> str:
        total = max(self.total, 1)
        frac = min(self.done / total, 1.0)
        filled = int(round(frac * self.width))
        elapsed = time.monotonic() - self.start
        left = f"  ~{clock(elapsed / self.done * (self.total - self.done))} left" if 0 < self.done < self.total else ""
        label = f"  {self.label}" if self.label else ""
        return (f"[{'#' * filled}{'.' * (self.width - filled)}] {self.done}/{self.total} trials  "
                f"{clock(elapsed)} elapsed{left}{label}")

    def _draw(self, final: bool = False) -> None:
        if self._tty:
            self.stream.write("\r" + self.line() + ("\n" if final else ""))
            self.stream.flush()
            return
        decile = int(10 * self.done / max(self.total, 1))
        if decile != self._last_decile or final:
            self._last_decile = decile
            self.stream.write(self.line() + "\n")
            self.stream.flush()

    def advance(self, k: int = 1) -> None:
        self.done += k
        if self.enabled and self.done < self.total:
            self._draw()

    def close(self) -> None:
        if self.enabled:
            self._draw(final=True)
            self.enabled = False
