"""The robots' internal circadian clock (thesis section 8.2).

"The internal clock imposed a cyclic 'circadian' schedule consisting of
periods of 'day-time' and shorter periods of 'night-time'."  Its transitions
are the internal events of section 8.4: waking up (end of night, reinforced
as E_gw or E_bw depending on where the robot is) and falling asleep (onset of
night, which changes the night-time? predicate).

Each robot's cycle starts with day-time at ``t = -offset``; offsets default to
0 (all clocks synchronised, as the robots started together and, in Figure
8-9, rest together).
"""

from __future__ import annotations

import math

import numpy as np

from .config import ClockParams


class DayNightClock:
    """Day/night state and transitions for ``n`` robots."""

    def __init__(self, n: int, params: ClockParams, offsets: np.ndarray | None = None) -> None:
        if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < 0:
            raise ValueError(f"n: expected a non-negative integer, got {n!r}")
        self.params = params
        self.offsets = np.zeros(n) if offsets is None else np.asarray(offsets, dtype=np.float64)
        if self.offsets.shape != (n,) or not np.isfinite(self.offsets).all():
            raise ValueError(f"offsets: expected {n} finite numbers, got {offsets!r}")
        self._night: np.ndarray | None = None

    @property
    def cycle(self) -> float:
        return self.params.day_length + self.params.night_length

    def is_night(self, t: float) -> np.ndarray:
        """``(n,)`` bool: night-time at time ``t``."""
        if not math.isfinite(t):
            raise ValueError(f"t: expected a finite time, got {t!r}")
        phase = np.mod(t + self.offsets, self.cycle)
        return phase >= self.params.day_length

    def step(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(night, woke_up, fell_asleep)`` at this tick, transitions relative to the previous call.

        The first call reports no transitions.
        """
        night = self.is_night(t)
        prev = night if self._night is None else self._night
        self._night = night
        return night, prev & ~night, ~prev & night
