"""The hierarchical (pecking-order) variant of section 4.5.2.

Robots are totally ordered by id; "within a small radius the agent with the
highest ID got to move" while the others wait.  A robot learns that a
higher-id neighbour is moving from bit 1 of its radio state byte
(:data:`~nerd_herd_ros.behaviors.operators.STATE_MOVING`), so a higher-id
robot that has reached its goal and stopped does not hold the others back;
the locally highest-id robot that wants to move always may, so the order
cannot deadlock.
"""

from __future__ import annotations

import numpy as np

from nerd_herd_ros.behaviors.base import Context


def must_wait(ctx: Context, radius: float) -> np.ndarray:
    """``(n,)``: a known higher-id robot within ``radius`` is moving, so this robot waits."""
    nb = ctx.nb
    if nb.known.shape[1] == 0:
        return np.zeros(ctx.n, dtype=bool)
    higher = nb.col_ids > ctx.state.ids[:, None]
    return (nb.known & higher & nb.moving & (nb.dist <= radius)).any(axis=1)
