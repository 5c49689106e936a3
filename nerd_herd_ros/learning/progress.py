"""The progress estimators I and H of thesis section 8.3 as per-robot state.

Both estimators measure the *current behavior* in the *current condition*:

* I (intruder avoidance) is active while ``near-intruder?`` is part of the
  condition.  Every ``period`` it compares the distance to the intruder with
  the one a period before: grown -> ``m``, otherwise -> ``n`` (R_I).
* H (homing) is active while ``have-puck?`` is part of the condition (it "is
  initiated whenever a puck is grasped"): nearer home -> positive, farther ->
  negative, status quo -> 0 (R_H).

Each also raises a termination event "after a fixed time period of no
progress" (section 8.3): when ``patience`` seconds have passed since the
behavior started or since the estimator last saw progress.  The thesis writes
the trigger as ``R_I(c, t) < intruder-threshold``; since every evaluation
without progress contributes ``n``, a threshold on the reinforcement summed
since the last progress is the same as a threshold on the time without it,
which is how it is configured here (``intruder_patience``,
``homing_patience``).  For H "no progress" means "not nearer", so sitting
still with a puck also ends the behavior, as the section 7.2.2 example has it
("if it fails to do so in a given time interval, the behavior is terminated").

The estimators are restarted whenever a behavior starts; the learner does
that on every event, so a condition never changes under a running
estimator.  A distance that is not finite counts as not measured: no
reinforcement, the reference is kept, and the patience clock keeps running.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .config import ProgressParams
from .rewards import homing_reward, intruder_reward
from .space import HAVE_PUCK, NEAR_INTRUDER

_EPS = 1e-9


@dataclass
class ProgressStep:
    """What the estimators produced in one tick (``(n,)`` arrays, 0/False where inactive)."""

    intruder: np.ndarray
    homing: np.ndarray
    terminate_intruder: np.ndarray
    terminate_homing: np.ndarray

    @property
    def terminate(self) -> np.ndarray:
        return self.terminate_intruder | self.terminate_homing


class ProgressEstimators:
    """R_I and R_H for ``n`` robots."""

    def __init__(self, n: int, params: ProgressParams, mode: str = "real") -> None:
        self.params = params
        self.mode = mode
        self.ref_intruder = np.full(n, np.nan)
        self.ref_home = np.full(n, np.nan)
        self.last_eval = np.full(n, np.nan)
        self.intruder_since = np.full(n, np.nan)
        self.home_since = np.full(n, np.nan)

    def restart(self, rows: np.ndarray, t: float, intruder_distance: np.ndarray, home_distance: np.ndarray) -> None:
        """A behavior starts for the robots in boolean mask ``rows`` at time ``t``."""
        self.ref_intruder[rows] = np.where(np.isfinite(intruder_distance[rows]), intruder_distance[rows], np.nan)
        self.ref_home[rows] = np.where(np.isfinite(home_distance[rows]), home_distance[rows], np.nan)
        self.last_eval[rows] = t
        self.intruder_since[rows] = t
        self.home_since[rows] = t

    def step(
        self,
        t: float,
        rows: np.ndarray,
        conditions: np.ndarray,
        intruder_distance: np.ndarray,
        home_distance: np.ndarray,
    ) -> ProgressStep:
        """Evaluate the estimators of the robots in mask ``rows`` whose period has elapsed."""
        p = self.params
        due = rows & (t - self.last_eval >= p.period - _EPS)
        if not due.any():  # between evaluations (most ticks): no reinforcement, no state change
            none = np.zeros(due.shape[0])
            stop = np.zeros(due.shape[0], dtype=bool)
            return ProgressStep(intruder=none, homing=none.copy(), terminate_intruder=stop,
                                terminate_homing=stop.copy())
        active_i = due & ((conditions & NEAR_INTRUDER) != 0)
        active_h = due & ((conditions & HAVE_PUCK) != 0)

        d_i = np.where(np.isfinite(intruder_distance), intruder_distance, np.nan)
        d_h = np.where(np.isfinite(home_distance), home_distance, np.nan)
        r_i, progress_i = intruder_reward(d_i - self.ref_intruder, p, self.mode)
        r_h, progress_h = homing_reward(self.ref_home - d_h, p, self.mode)
        r_i = np.where(active_i, r_i, 0.0)
        r_h = np.where(active_h, r_h, 0.0)

        self.intruder_since[active_i & progress_i] = t
        self.home_since[active_h & progress_h] = t
        stop_i = active_i & (t - self.intruder_since >= p.intruder_patience - _EPS)
        stop_h = active_h & (t - self.home_since >= p.homing_patience - _EPS)

        self.ref_intruder = np.where(due & np.isfinite(d_i), d_i, self.ref_intruder)
        self.ref_home = np.where(due & np.isfinite(d_h), d_h, self.ref_home)
        self.last_eval[due] = t
        return ProgressStep(intruder=r_i, homing=r_h, terminate_intruder=stop_i, terminate_homing=stop_h)

    def final(self, t: float, rows: np.ndarray, conditions: np.ndarray, intruder_distance: np.ndarray,
              home_distance: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Evaluate the partial period of the robots in mask ``rows`` whose behavior an event ends.

        ``conditions`` are the conditions the ending behaviors were selected in
        (which predicates the estimators were active for).  The status-quo band
        ``min_change`` is scaled by the elapsed share of a period.  Returns
        ``(r_intruder, r_homing)`` and changes no state: a restart follows.
        """
        p = self.params
        share = np.clip((t - self.last_eval) / p.period, 0.0, 1.0)
        ok = rows & (share > _EPS)
        band = p.min_change * share
        d_i = np.where(np.isfinite(intruder_distance), intruder_distance, np.nan)
        d_h = np.where(np.isfinite(home_distance), home_distance, np.nan)
        r_i, _ = intruder_reward(d_i - self.ref_intruder, p, self.mode, band)
        r_h, _ = homing_reward(self.ref_home - d_h, p, self.mode, band)
        active_i = ok & ((conditions & NEAR_INTRUDER) != 0)
        active_h = ok & ((conditions & HAVE_PUCK) != 0)
        return np.where(active_i, r_i, 0.0), np.where(active_h, r_h, 0.0)
