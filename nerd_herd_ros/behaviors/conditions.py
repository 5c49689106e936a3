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
near-intruder?       any known robot within ``intruder_radius``; once true, stays true until none is
                     within ``intruder_radius + intruder_hysteresis`` (section 8.2)
night-time?          the circadian clock says night
ground-lost?         a down-pointing IR does not see the floor (Algorithm 5.2)
obstacle-near?       IR within ``avoid.ir_threshold``, or a bump / fork-tip contact
position-known?      an accepted position fix within ``position.timeout``
alone?               no other robot is known (nothing fresh heard on the radio)
in-home-region?      own position estimate anywhere inside the home region (no margin)
===================  ==========================================================
"""

from __future__ import annotations

from collections.abc import Iterator, Mapping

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
    "in-home-region?",
)


def at_home(xy: np.ndarray, known: np.ndarray, home: HomeParams, margin: float | None = None) -> np.ndarray:
    """``(n,)``: the estimate lies inside the home region shrunk by ``margin`` (default ``home.margin``)."""
    x0, y0, x1, y1 = home.region
    m = home.margin if margin is None else margin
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


class Conditions(Mapping[str, np.ndarray]):
    """One tick's predicates by name; the ones that need the radio neighbours are computed on first access.

    Cheap predicates (sensors, clock, own estimate) are computed at once.  The
    neighbour predicates (crowded?, behind-kin?, near-intruder?, alone?) are
    computed from a snapshot of this tick's inputs when first read, so a task
    whose definition never reads them does not pay for them; a value is the
    same whenever it is read.
    """

    def __init__(self, values: dict[str, np.ndarray], nb: Neighbors, heading: np.ndarray, holding: np.ndarray,
                 known: np.ndarray, params: BehaviorParams, near_before: np.ndarray | None = None) -> None:
        self._values = values
        self._near_before = near_before
        self._nb = nb
        self._heading = heading
        self._holding = holding
        self._known = known
        self._params = params
        self._nearest: np.ndarray | None = None

    def nearest_distance(self) -> np.ndarray:
        """:func:`nearest_distance` of this tick (shared by near-intruder? and the controller)."""
        if self._nearest is None:
            self._nearest = nearest_distance(self._nb, self._known)
        return self._nearest

    def _compute(self, name: str) -> np.ndarray:
        c = self._params.conditions
        nb = self._nb
        if name == "crowded?":
            return np.add.reduce(nb.known & (nb.dist <= c.crowded_radius), axis=1) >= c.crowded_count
        if name == "behind-kin?":
            idx, _ = leader(nb, self._heading, self._holding, c.behind_kin_range, c.behind_kin_angle)
            return idx >= 0
        if name == "near-intruder?":
            d = self.nearest_distance()
            with np.errstate(invalid="ignore"):  # nan (own position unknown) compares False
                near = d <= c.intruder_radius
                if self._near_before is not None and c.intruder_hysteresis > 0:
                    near |= self._near_before & (d <= c.intruder_radius + c.intruder_hysteresis)
            return near
        if name == "alone?":
            return ~np.logical_or.reduce(nb.known, axis=1)
        raise KeyError(name)

    def computed(self, name: str) -> np.ndarray | None:
        """The predicate's value if something read it this tick, else ``None`` (nothing is computed)."""
        return self._values.get(name)

    def __getitem__(self, name: str) -> np.ndarray:
        v = self._values.get(name)
        if v is None:
            v = self._values[name] = self._compute(name)
        return v

    def __iter__(self) -> Iterator[str]:
        return iter(CONDITIONS)

    def __len__(self) -> int:
        return len(CONDITIONS)

    def __contains__(self, name: object) -> bool:
        return name in CONDITIONS


def evaluate(state: RobotState, params: BehaviorParams, near_before: np.ndarray | None = None) -> Conditions:
    """All predicates of :data:`CONDITIONS` for this tick (the neighbour ones on first access).

    ``near_before`` is the last computed near-intruder? (``(n,)`` bool), the
    state of its hysteresis; ``None`` evaluates it without.
    """
    sensors = state.sensors
    if sensors is None:
        raise RuntimeError("conditions.evaluate() before the first RobotState.update()")
    known = state.position_known
    holding = sensors.holding.copy()
    left, right, _ = obstacle_sides(sensors, params.avoid.ir_threshold)
    beam = sensors.beam
    values = {
        "at-home?": at_home(state.xy, known, params.home),
        "in-home-region?": at_home(state.xy, known, params.home, margin=0.0),
        "have-puck?": holding,
        "sense-puck?": beam[:, BEAM_JAW] | (beam[:, BEAM_THROAT] & ~holding),
        "night-time?": state.night.copy(),
        "ground-lost?": ~np.logical_and.reduce(sensors.ground, axis=1),
        "obstacle-near?": left | right,
        "position-known?": known.copy(),
    }
    return Conditions(values, state.neighbors, state.heading.copy(), holding, known, params, near_before)


def as_matrix(conditions: Mapping[str, np.ndarray]) -> np.ndarray:
    """``(n, len(CONDITIONS))`` bool in :data:`CONDITIONS` order."""
    return np.column_stack([conditions[name] for name in CONDITIONS])
