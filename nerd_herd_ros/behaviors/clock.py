"""The robot-side circadian clock of section 8.2: cyclic day-time and shorter night-time.

Each robot runs its own clock from the time it started (its first
observation), optionally offset per robot.  Transitions are reported as the
internal events the learner needs: falling asleep (onset of night) and
waking up (onset of day).
"""

from __future__ import annotations

import numpy as np

from nerd_herd_ros.behaviors.params import ClockParams


class CircadianClock:
    """Day/night state of ``n`` robots."""

    def __init__(self, n: int, params: ClockParams, rng: np.random.Generator) -> None:
        self.params = params
        self.n = n
        spread = params.phase_spread
        offsets = rng.uniform(0.0, spread, size=n) if spread > 0 else np.zeros(n)
        self.offset = params.start_phase + offsets
        self.t0: float | None = None
        self.night = np.zeros(n, dtype=bool)
        self.fell_asleep = np.zeros(n, dtype=bool)
        self.woke_up = np.zeros(n, dtype=bool)

    @property
    def cycle(self) -> float:
        return self.params.day_length + self.params.night_length

    def phase(self, t: float) -> np.ndarray:
        """Seconds into the current day-night cycle ``(n,)``."""
        t0 = t if self.t0 is None else self.t0
        return np.mod(t - t0 + self.offset, self.cycle)

    def update(self, t: float) -> None:
        """Advance to robot time ``t``; sets :attr:`night` and the transition flags."""
        first = self.t0 is None
        if first:
            self.t0 = t
        night = self.phase(t) >= self.params.day_length
        if first:
            self.fell_asleep = np.zeros(self.n, dtype=bool)
            self.woke_up = np.zeros(self.n, dtype=bool)
        else:
            self.fell_asleep = night & ~self.night
            self.woke_up = ~night & self.night
        self.night = night
