"""Robot body geometry and per-robot hardware variation.

The body frame has its origin at the chassis centre, x forward, y to the left.
A Nerd Herd robot (thesis Figures 4-2, 4-3) is a chassis with a two-pronged fork
in front: the forward IRs sit at the prong tips, the jaw break-beam across the
prongs, the throat break-beam at the chassis front, the down-pointing IRs on
the prongs.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from nerd_herd_ros.sim.config import SimConfig


@dataclass(frozen=True)
class BodyGeometry:
    chassis_length: float
    width: float
    fork_length: float
    fork_gap: float
    prong_width: float
    puck_radius: float

    @classmethod
    def from_config(cls, cfg: SimConfig) -> BodyGeometry:
        r = cfg.robots
        return cls(
            chassis_length=r.length - r.fork_length,
            width=r.width,
            fork_length=r.fork_length,
            fork_gap=r.fork_gap,
            prong_width=(r.width - r.fork_gap) / 2.0,
            puck_radius=cfg.pucks.radius,
        )

    @property
    def front(self) -> float:
        """x of the chassis front (the throat)."""
        return self.chassis_length / 2.0

    @property
    def tip(self) -> float:
        """x of the fork tips."""
        return self.front + self.fork_length

    @property
    def prong_y(self) -> float:
        """|y| of the prong centre lines."""
        return self.fork_gap / 2.0 + self.prong_width / 2.0

    @property
    def ir_origins(self) -> np.ndarray:
        """Body-frame origins of the [left, right] forward IRs ``(2, 2)``."""
        return np.array([[self.tip, self.prong_y], [self.tip, -self.prong_y]])

    @property
    def jaw_x(self) -> float:
        return self.front + 0.6 * self.fork_length

    @property
    def throat_x(self) -> float:
        return self.front + self.puck_radius

    @property
    def carry_offset(self) -> np.ndarray:
        """Body-frame position of a carried puck."""
        return np.array([self.throat_x, 0.0])

    @property
    def ir_footprint(self) -> tuple[float, float]:
        """Circle (x offset, radius) that stands for this body when another robot's IR looks at it."""
        length = self.chassis_length + self.fork_length
        return (self.fork_length / 2.0, 0.5 * max(length, self.width))

    @property
    def footprint(self) -> tuple[float, float]:
        """Circle (x offset, radius) containing the whole body, chassis and fork, whatever its heading.

        The body spans x from the chassis back to the fork tips and y across its width, so the smallest
        such circle sits half the fork length ahead of the origin, its radius half the body's diagonal.
        """
        back = -self.chassis_length / 2.0
        return ((back + self.tip) / 2.0, float(np.hypot((self.tip - back) / 2.0, self.width / 2.0)))

    @property
    def reach(self) -> float:
        """Distance from the body origin to its farthest point."""
        return float(np.hypot(self.tip, self.width / 2.0))


@dataclass
class Hardware:
    """Per-robot variation drawn once per run (thesis 4.2.4: no two robots alike)."""

    ir_range: np.ndarray  # (n, 2) [left, right] max ranges, metres
    steer_gain: np.ndarray  # (n,)
    drift: np.ndarray  # (n,) rad per metre
    speed_gain: np.ndarray  # (n,)
    fix_phase: np.ndarray  # (n,) seconds: when each robot's first position fix arrives

    @classmethod
    def draw(cls, cfg: SimConfig, n: int, rng: np.random.Generator) -> Hardware:
        s = cfg.sensors.ir_sensitivity_spread
        a = cfg.actuation
        return cls(
            ir_range=cfg.sensors.ir_range * rng.uniform(1.0 - s, 1.0 + s, size=(n, 2)),
            steer_gain=rng.uniform(1.0 - a.steering_gain_spread, 1.0 + a.steering_gain_spread, size=n),
            drift=rng.uniform(-a.drift, a.drift, size=n),
            speed_gain=rng.uniform(1.0 - a.speed_bias_spread, 1.0 + a.speed_bias_spread, size=n),
            fix_phase=rng.uniform(0.0, 1.0 / cfg.radio.position_rate, size=n),
        )
