"""Command watchdog: stop a robot whose commands stop arriving, resume when they return."""

from __future__ import annotations

import numpy as np


class CommandWatchdog:
    """Tracks when each robot last sent a command (in simulation time)."""

    def __init__(self, n: int, timeout: float) -> None:
        self.timeout = float(timeout)
        self.last = np.full(n, -np.inf)
        self._was_expired = np.ones(n, dtype=bool)

    def feed(self, i: int, t: float) -> None:
        self.last[i] = t

    def expired(self, t: float) -> np.ndarray:
        """``(n,)`` bool: robots whose last command is older than the timeout."""
        return (t - self.last) > self.timeout

    def transitions(self, t: float) -> tuple[np.ndarray, np.ndarray]:
        """Robots that just timed out and robots that just came back, since the last call."""
        now = self.expired(t)
        stopped = np.flatnonzero(now & ~self._was_expired)
        resumed = np.flatnonzero(~now & self._was_expired)
        self._was_expired = now
        return stopped, resumed
