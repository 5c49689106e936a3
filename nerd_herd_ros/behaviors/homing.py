"""Homing (section 4.4.5, Algorithm 4.8): greedy pursuit of p_home.

``command(v_0 (p_home - p_i) / ||p_home - p_i||)``; at home (at-home?) the
robot stops.  Without a position estimate the behavior has no opinion.
"""

from __future__ import annotations

import numpy as np

from nerd_herd_ros.behaviors.base import Behavior, Context
from nerd_herd_ros.behaviors.conditions import at_home
from nerd_herd_ros.behaviors.motion import Motion, toward


class Homing(Behavior):
    name = "homing"
    sections = ("homing", "home")
    description = "Algorithm 4.8: if at home stop, otherwise turn toward home and go."

    def step(self, ctx: Context, rows: np.ndarray) -> Motion:
        hx, hy = self.params.home_point()
        home = at_home(ctx.xy, ctx.known, self.params.home)
        rel = np.column_stack([hx - ctx.xy[:, 0], hy - ctx.xy[:, 1]])
        vec = np.where(home[:, None], 0.0, toward(rel, self.params.homing.speed))
        return Motion.vector(vec, ctx.known, self.source)
