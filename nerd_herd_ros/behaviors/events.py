"""The per-robot events the behavior layer reports to the learner (sections 8.3, 8.4).

Columns, in the order of ``nerd_herd_ros.learning.space.EVENTS``:
grasped-puck (E_p), dropped-puck-at-home (E_gd), woke-up-at-home (E_gw),
dropped-puck-away-from-home (E_bd), woke-up-away-from-home (E_bw) and
fell-asleep (the clock's onset of night, not reinforced).  Where a wake-up
happened is the robot's own at-home? estimate at that tick (the clock and the
estimate are read together).  Where a drop happened is the at-home? estimate
of the tick whose command opened the gripper: the drop is seen one tick
later, when the puck is gone, and a fresh noisy position fix on that tick
would otherwise turn a drop the robot made at home (the drop reflex) into
E_bd.
"""

from __future__ import annotations

import numpy as np

EVENTS: tuple[str, ...] = (
    "grasped-puck",
    "dropped-puck-at-home",
    "woke-up-at-home",
    "dropped-puck-away-from-home",
    "woke-up-away-from-home",
    "fell-asleep",
)
GRASPED, DROPPED_HOME, WOKE_HOME, DROPPED_AWAY, WOKE_AWAY, FELL_ASLEEP = range(len(EVENTS))


def detect(was_holding: np.ndarray, holding: np.ndarray, at_home: np.ndarray, woke_up: np.ndarray,
           fell_asleep: np.ndarray, released_at_home: np.ndarray | None = None) -> np.ndarray:
    """``(n, len(EVENTS))`` bool events of one tick.

    ``at_home`` is this tick's at-home?; ``released_at_home`` the at-home? of
    the previous tick, whose command released a puck that is gone now
    (default: ``at_home``).
    """
    grasped = holding & ~was_holding
    dropped = was_holding & ~holding
    drop_home = at_home if released_at_home is None else released_at_home
    out = np.zeros((holding.shape[0], len(EVENTS)), dtype=bool)
    out[:, GRASPED] = grasped
    out[:, DROPPED_HOME] = dropped & drop_home
    out[:, DROPPED_AWAY] = dropped & ~drop_home
    out[:, WOKE_HOME] = woke_up & at_home
    out[:, WOKE_AWAY] = woke_up & ~at_home
    out[:, FELL_ASLEEP] = fell_asleep
    return out
