"""Homing (section 4.4.5, Algorithm 4.8): greedy pursuit of p_home.

``command(v_0 (p_home - p_i) / ||p_home - p_i||)``; at home (at-home?) the
robot stops.  Unless ``settle_speed`` is 0 (the literal algorithm), a robot
that is at home first creeps on toward p_home until it is within
``arrive_radius`` of it or something is in front of it (IR within
``block_range``, or a contact), so the first robots home do not park on the
edge of the home region and keep the others out.  Without a position
estimate the behavior has no opinion.
"""

from __future__ import annotations

import numpy as np

from nerd_herd_ros.behaviors.base import Behavior, Context
from nerd_herd_ros.behaviors.conditions import at_home
from nerd_herd_ros.behaviors.motion import Motion, toward
from nerd_herd_ros.behaviors.wander import obstacle_sides


class Homing(Behavior):
    name = "homing"
    sections = ("homing", "home")
    description = "Algorithm 4.8: if at home stop, otherwise turn toward home and go."

    def step(self, ctx: Context, rows: np.ndarray) -> Motion:
        hx, hy = self.params.home_point()
        h = self.params.homing
        home = at_home(ctx.xy, ctx.known, self.params.home)
        rel = np.column_stack([hx - ctx.xy[:, 0], hy - ctx.xy[:, 1]])
        left, right, _ = obstacle_sides(ctx.sensors, h.block_range)
        arrived = np.hypot(rel[:, 0], rel[:, 1]) <= h.arrive_radius
        settle = home & ~(left | right | arrived)
        speed = np.where(home, np.where(settle, h.settle_speed, 0.0), h.speed)
        vec = toward(rel, speed)
        return Motion.vector(vec, ctx.known, self.source)
