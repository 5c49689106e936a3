"""Reinforcement functions of thesis section 8.3, vectorised over robots.

* :func:`event_reward` -- the heterogeneous reward function R_E: the sum of
  the reinforcement of every event that occurred (section 7.2.1: simultaneous
  events are all rewarded).
* :func:`impulse_reward` -- the monolithic single-goal reward R_{E_gd} used by
  the Q-learning baseline (section 8.5, strategy 1).
* :func:`intruder_reward` -- R_I, two-valued (the R_p form of section 7.2.2):
  ``m`` if the distance to the intruder grew, ``n`` otherwise.
* :func:`homing_reward` -- R_H, three-valued (the R_s form): positive when
  nearer home, negative when farther, 0 for the status quo.
* :func:`combine` -- ``R = u R_E + v R_I + w R_H``.

``mode`` is ``"real"`` (configured magnitudes) or ``"binary"`` (only the sign
of each magnitude, i.e. +1/-1: the thesis's binary-valued variant).

A distance change of ``nan`` means "not measured" (no position estimate, or
no intruder distance): it gives no reinforcement and counts as no progress.
"""

from __future__ import annotations

import numpy as np

from .config import EventRewardParams, ProgressParams
from .space import E_BD, E_BW, E_GD, E_GW, E_P, N_EVENTS

REWARD_MODES: tuple[str, ...] = ("real", "binary")


def _value(magnitude: float, mode: str) -> float:
    if mode == "real":
        return float(magnitude)
    if mode == "binary":
        return float(np.sign(magnitude))
    raise ValueError(f"unknown reward mode {mode!r} (known: {', '.join(REWARD_MODES)})")


def event_values(params: EventRewardParams, mode: str) -> np.ndarray:
    """Reinforcement of each event column (:data:`~nerd_herd_ros.learning.space.EVENTS` order)."""
    values = np.zeros(N_EVENTS)
    values[E_P] = _value(params.grasped_puck, mode)
    values[E_GD] = _value(params.dropped_puck_at_home, mode)
    values[E_GW] = _value(params.woke_up_at_home, mode)
    values[E_BD] = _value(params.dropped_puck_away, mode)
    values[E_BW] = _value(params.woke_up_away, mode)
    return values  # falling asleep stays 0: an event that is not reinforced


def event_reward(events: np.ndarray, params: EventRewardParams, mode: str = "real") -> np.ndarray:
    """R_E per robot: ``(n, N_EVENTS)`` bool -> ``(n,)`` summed reinforcement."""
    return events.astype(np.float64) @ event_values(params, mode)


def impulse_reward(events: np.ndarray, reward: float) -> np.ndarray:
    """R_{E_gd} per robot: ``reward`` where a puck was dropped at home, else 0."""
    return np.where(events[:, E_GD], float(reward), 0.0)


def intruder_reward(
    change: np.ndarray, params: ProgressParams, mode: str = "real", band: np.ndarray | float | None = None
) -> tuple[np.ndarray, np.ndarray]:
    """R_I from ``change = distance_now - distance_before`` (``(n,)``, nan = unmeasured).

    Returns ``(reward, progress)``: progress where the distance grew by more
    than ``band`` (default ``params.min_change``).  Measured non-progress
    earns ``n``; an unmeasured change earns nothing.
    """
    band = params.min_change if band is None else band
    measured = np.isfinite(change)
    progress = measured & (np.where(measured, change, 0.0) > band)
    reward = np.where(
        progress,
        _value(params.intruder_progress, mode),
        np.where(measured, _value(params.intruder_no_progress, mode), 0.0),
    )
    return reward, progress


def homing_reward(
    change: np.ndarray, params: ProgressParams, mode: str = "real", band: np.ndarray | float | None = None
) -> tuple[np.ndarray, np.ndarray]:
    """R_H from ``change = home_distance_before - home_distance_now`` (``(n,)``, nan = unmeasured).

    Returns ``(reward, progress)``: nearer by more than ``band`` (default
    ``min_change``) earns the positive constant (progress), farther by more
    than it the negative one, anything else (status quo or unmeasured) 0.
    """
    band = params.min_change if band is None else band
    safe = np.where(np.isfinite(change), change, 0.0)
    nearer = safe > band
    farther = safe < -band
    reward = np.where(
        nearer, _value(params.homing_nearer, mode), np.where(farther, _value(params.homing_farther, mode), 0.0)
    )
    return reward, nearer


def combine(
    r_events: np.ndarray, r_intruder: np.ndarray, r_homing: np.ndarray, u: float, v: float, w: float
) -> np.ndarray:
    """``R = u R_E + v R_I + w R_H`` (section 8.3)."""
    return u * r_events + v * r_intruder + w * r_homing
