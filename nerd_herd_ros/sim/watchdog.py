"""Command watchdog: stop a robot whose commands stop arriving, resume when they return."""

from __future__ import annotations

import operator

import numpy as np


class CommandWatchdog:
    """Tracks when each robot last sent a command (in simulation time)."""

    def __init__(self, n: int, timeout: float) -> None:
        self.timeout = float(timeout)
        self.last = np.full(n, -np.inf)
        self._was_expired = np.ones(n, dtype=bool)

    def feed(self, i: int, t: float) -> None:
        """Robot ``i`` sent a command at time ``t``.

        ``i`` must be an integer in ``[0, n)``: a negative index would otherwise feed
        another robot through numpy's negative indexing (and a ``bool`` every robot).
        The sim node binds ``i`` to each robot's own subscription, never to message
        content, so an out-of-range index is a programming error and raises.
        """
        if isinstance(i, bool | np.bool_):
            raise IndexError(f"robot index must be an integer, not {i!r}")
        k = operator.index(i)
        if not 0 <= k < self.last.size:
            raise IndexError(f"robot index {k} out of range for {self.last.size} robots")
        self.last[k] = t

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
