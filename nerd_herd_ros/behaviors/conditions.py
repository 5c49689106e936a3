"""Condition predicates on what each robot senses and knows (Table 5.1, section 8.2, Algorithm 5.2).

Every predicate is an ``(n,)`` boolean array computed once per tick from the
robot-side state; none reads ground truth.  Kin are the robots with the same
puck state, learned from the radio (section 5.1.2).

===================  ==========================================================
at-home?             own position estimate inside the home region, ``home.margin`` in from its edges
have-puck?           the gripper holds a puck
crowded?             at least ``crowded_count`` known robots within ``crowded_radius``
behind-kin?          a kin robot ahead (bearing within ±``behind_kin_angle``) within ``behind_kin_range``
sense-puck?          a loose puck between the prongs: jaw beam broken, or throat beam without a held puck
near-intruder?       any known robot within ``intruder_radius`` (section 8.2)
night-time?          the circadian clock says night
ground-lost?         a down-pointing IR does not see the floor (Algorithm 5.2)
obstacle-near?       IR within ``avoid.ir_threshold``, or a bump / fork-tip contact
position-known?      an accepted position fix within ``position.timeout``
alone?               no other robot is known (nothing fresh heard on the radio)
===================  ==========================================================
"""

from __future__ import annotations

import numpy as np

from nerd_herd_ros.behaviors.following import leader
from nerd_herd_ros.behaviors.operators import Neighbors
from nerd_herd_ros.behaviors.params import BehaviorParams, HomeParams
from nerd_herd_ros.behaviors.state import RobotState
from nerd_herd_ros.behaviors.wander import obstacle_sides
from nerd_herd_ros.contract import BEAM_JAW, BEAM_THROAT

#: Every condition, in the column order of :attr:`Controller.conditions`.
CONDITIONS: tuple[str, ...] = (
    "at-home?",
    "have-puck?",
    "crowded?",
    "behind-kin?",
    "sense-puck?",
    "near-intruder?",
    "night-time?",
    "ground-lost?",
    "obstacle-near?",
    "position-known?",
    "alone?",
)


def at_home(xy: np.ndarray, known: np.ndarray, home: HomeParams) -> np.ndarray:
    """``(n,)``: the estimate lies inside the home region shrunk by ``home.margin``."""
    x0, y0, x1, y1 = home.region
    m = home.margin
    with np.errstate(invalid="ignore"):
        inside = (xy[:, 0] >= x0 + m) & (xy[:, 0] <= x1 - m) & (xy[:, 1] >= y0 + m) & (xy[:, 1] <= y1 - m)
    return known & inside


def home_distance(xy: np.ndarray, known: np.ndarray, params: BehaviorParams) -> np.ndarray:
    """Estimated distance to p_home ``(n,)`` (``nan`` where the position is unknown)."""
    hx, hy = params.home_point()
    d = np.hypot(xy[:, 0] - hx, xy[:, 1] - hy)
    return np.where(known, d, np.nan)


def nearest_distance(nb: Neighbors, known: np.ndarray) -> np.ndarray:
    """Distance to the nearest known robot ``(n,)``: ``inf`` if none known, ``nan`` if own position unknown."""
    d = nb.dist.min(axis=1) if nb.dist.shape[1] else np.full(nb.n, np.inf)
    return np.where(known, d, np.nan)


def evaluate(state: RobotState, params: BehaviorParams) -> dict[str, np.ndarray]:
    """All predicates of :data:`CONDITIONS` for this tick."""
    sensors = state.sensors
    if sensors is None:
        raise RuntimeError("conditions.evaluate() before the first RobotState.update()")
    c = params.conditions
    nb = state.neighbors
    known = state.position_known
    holding = sensors.holding
    crowd = (nb.known & (nb.dist <= c.crowded_radius)).sum(axis=1) >= c.crowded_count
    idx, _ = leader(nb, state.heading, holding, c.behind_kin_range, c.behind_kin_angle)
    with np.errstate(invalid="ignore"):
        near = nearest_distance(nb, known) <= c.intruder_radius  # nan (own position unknown) compares False
    left, right, _ = obstacle_sides(sensors, params.avoid.ir_threshold)
    return {
        "at-home?": at_home(state.xy, known, params.home),
        "have-puck?": holding.copy(),
        "crowded?": crowd,
        "behind-kin?": idx >= 0,
        "sense-puck?": sensors.beam[:, BEAM_JAW] | (sensors.beam[:, BEAM_THROAT] & ~holding),
        "near-intruder?": near,
        "night-time?": state.night.copy(),
        "ground-lost?": ~sensors.ground.all(axis=1),
        "obstacle-near?": left | right,
        "position-known?": known.copy(),
        "alone?": ~nb.known.any(axis=1),
    }


def as_matrix(conditions: dict[str, np.ndarray]) -> np.ndarray:
    """``(n, len(CONDITIONS))`` bool in :data:`CONDITIONS` order."""
    return np.column_stack([conditions[name] for name in CONDITIONS])
