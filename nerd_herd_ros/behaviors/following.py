"""Following (section 4.4.2): Algorithm 4.4 (IR tropotaxis) and the steer-to-leader law.

* ``ir``: if something is within d_follow of the forward IRs, turn toward the
  side that sees it (both sides: straight on), slowing down as the IR range
  closes to ``gap`` (Algorithm 4.4 gives no speed; a follower faster than its
  leader must not run into it).  This models tropotaxis on
  the binary state of the two IRs; like the thesis's robots it cannot tell a
  leader from a wall, so compounds gate it with the radio condition
  behind-kin?.
* ``steer``: ``command(v_0 (p_leader - p_follower) / ||p_leader - p_follower||)``
  with the leader's radio position; the leader is the nearest kin robot
  within δ_follow whose bearing is within ``leader_angle`` of the heading.
* ``combined`` (default): IR tropotaxis when the IRs see something, the
  steering law otherwise (radio positions are a second or more old; the IRs
  are current but short-ranged).
"""

from __future__ import annotations

import numpy as np

from nerd_herd_ros.behaviors.base import Behavior, Context
from nerd_herd_ros.behaviors.motion import Motion, heading_vector, toward
from nerd_herd_ros.behaviors.operators import Neighbors, gather, nearest


def leader(nb: Neighbors, heading: np.ndarray, holding: np.ndarray, distance: float,
           angle: float) -> tuple[np.ndarray, np.ndarray]:
    """The kin robot each row would follow: column index ``(n,)`` (-1: none) and its relative position.

    Computed once per tick per (distance, angle): behind-kin? and following share it.
    """
    key = ("leader", float(distance), float(angle), np.asarray(holding, dtype=bool).tobytes(),
           np.asarray(heading).tobytes())
    if key in nb.memo:
        return nb.memo[key]
    with np.errstate(invalid="ignore"):
        ahead = nb.kin(holding) & (np.abs(nb.bearing(heading)) <= angle)  # nan (unknown) compares False
    idx, _ = nearest(nb, 1, distance, ahead)
    rel = gather(nb.rel, idx)[:, 0]
    nb.memo[key] = (idx[:, 0], rel)
    return idx[:, 0], rel


class Following(Behavior):
    name = "following"
    sections = ("follow",)
    description = "Algorithm 4.4 (IR tropotaxis) and/or the steer-to-leader law."

    def step(self, ctx: Context, rows: np.ndarray) -> Motion:
        f = self.params.follow
        ir = ctx.sensors.ir
        left = ir[:, 0] < f.delta_follow_ir
        right = ir[:, 1] < f.delta_follow_ir
        sees = left | right
        turn = np.where(left & ~right, f.turn, np.where(right & ~left, -f.turn, 0.0))
        speed = np.full(ctx.n, f.speed)
        if f.gap > 0 and f.delta_follow_ir > f.gap:
            r = np.min(np.where(np.isfinite(ir), ir, f.delta_follow_ir), axis=1)
            crawl = 1.5 * self.params.motion.min_speed / max(f.speed, 1e-9)
            speed = f.speed * np.clip((r - f.gap) / (f.delta_follow_ir - f.gap), crawl, 1.0)
        ir_vec = heading_vector(ctx.heading, speed, turn)
        if f.variant == "ir":
            return Motion.vector(ir_vec, sees, self.source)
        idx, rel = leader(ctx.nb, ctx.heading, ctx.state.holding, f.delta_follow, f.leader_angle)
        has = idx >= 0
        steer = toward(rel, f.speed)
        if f.variant == "steer":
            return Motion.vector(steer, has, self.source)
        return Motion.vector(np.where(sees[:, None], ir_vec, steer), sees | has, self.source)
