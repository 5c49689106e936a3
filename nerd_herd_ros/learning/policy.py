"""The optimal foraging policy (Table 8.1) and the "percent of the correct policy" (section 8.5).

Table 8.1 is transcribed row by row below as (condition label, top-ranked
behavior) with the label's digits in the table's column order near-intruder?,
have-puck?, at-home?, night-time?.  The thesis lists exactly one behavior for
each of the 16 conditions and scores a learner by "the ratio of correct
condition-behavior pairings according to the optimal policy"; this module
does the same:

* every condition has one correct behavior, also where section 8.5.2 says the
  alternatives are "often as effective" (an intruder met with or without a
  puck): the thesis reports those conditions as oscillating, not as
  acceptable either way, so they are scored strictly;
* the four have-puck? and at-home? conditions (0110, 0111, 1110, 1111) are
  transient in practice -- the drop reflex releases the puck as soon as home
  is reached -- but Table 8.1 gives them behaviors and Table 8.4 learned
  values, so they are part of the 16;
* a condition counts as correct only if Table 8.1's behavior is the *strict*
  maximum of its row.  The thesis defines convergence as "a relative ordering
  of condition-behavior pairs"; a tie is no ordering, so the all-equal initial
  table of Table 8.2 scores 0 %, not the 6/16 that lowest-index tie-breaking
  would hand it for free.

``percent_correct(table, visited)`` restricts the score to the conditions a
robot has visited (robots cannot learn conditions they never meet; section
8.5.2 blames the incomplete policy on rare conditions); a robot that has
visited none gets ``nan``.  An ``acceptable`` mask can score against a
different notion of correctness for analysis.
"""

from __future__ import annotations

import numpy as np

from .space import AT_HOME, BEHAVIORS, HAVE_PUCK, N_BEHAVIORS, N_CONDITIONS, behavior_index, parse_condition

#: Table 8.1, transcribed (thesis lines 2036-2054).
TABLE_8_1: tuple[tuple[str, str], ...] = (
    ("0000", "safe-wandering"),
    ("0001", "homing"),
    ("0010", "safe-wandering"),
    ("0011", "resting"),
    ("0100", "homing"),
    ("0101", "homing"),
    ("0110", "safe-wandering"),
    ("0111", "resting"),
    ("1000", "safe-wandering"),
    ("1001", "safe-wandering"),
    ("1010", "dispersion"),
    ("1011", "resting"),
    ("1100", "homing"),
    ("1101", "homing"),
    ("1110", "safe-wandering"),
    ("1111", "resting"),
)


def _optimal() -> np.ndarray:
    out = np.full(N_CONDITIONS, -1, dtype=np.int64)
    for label, behavior in TABLE_8_1:
        out[parse_condition(label)] = behavior_index(behavior)
    if (out < 0).any():
        raise AssertionError("Table 8.1 transcription does not cover every condition")
    return out


#: ``(16,)`` Table 8.1's behavior index for each condition index.
OPTIMAL_POLICY: np.ndarray = _optimal()
OPTIMAL_POLICY.setflags(write=False)

#: ``(16, 4)`` bool: the behaviors that count as correct (one per condition).
OPTIMAL_MASK: np.ndarray = np.eye(N_BEHAVIORS, dtype=bool)[OPTIMAL_POLICY]
OPTIMAL_MASK.setflags(write=False)

#: ``(16,)`` bool: have-puck? and at-home? together, which the drop reflex makes transient.
TRANSIENT_CONDITIONS: np.ndarray = np.array(
    [(c & HAVE_PUCK) != 0 and (c & AT_HOME) != 0 for c in range(N_CONDITIONS)], dtype=bool
)
TRANSIENT_CONDITIONS.setflags(write=False)


def _check_table(table: np.ndarray) -> np.ndarray:
    arr = np.asarray(table, dtype=np.float64)
    if arr.ndim == 2:
        arr = arr[None]
    if arr.ndim != 3 or arr.shape[1:] != (N_CONDITIONS, N_BEHAVIORS):
        raise ValueError(f"table: expected shape (n, {N_CONDITIONS}, {N_BEHAVIORS}) or (16, 4), got {np.shape(table)}")
    if not np.isfinite(arr).all():
        raise ValueError("table: contains nan or infinite values")
    return arr


def top_ranked(table: np.ndarray) -> np.ndarray:
    """``(n, 16)`` the strictly highest behavior of each row, ``-1`` where the top is tied."""
    arr = _check_table(table)
    best = np.argmax(arr, axis=2)
    top = arr.max(axis=2, keepdims=True)
    tied = (arr == top).sum(axis=2) > 1
    return np.where(tied, -1, best).astype(np.int64)


def correct_conditions(table: np.ndarray, acceptable: np.ndarray = OPTIMAL_MASK) -> np.ndarray:
    """``(n, 16)`` bool: the condition's strict top-ranked behavior is acceptable."""
    acc = np.asarray(acceptable, dtype=bool)
    if acc.shape != (N_CONDITIONS, N_BEHAVIORS):
        raise ValueError(f"acceptable: expected shape ({N_CONDITIONS}, {N_BEHAVIORS}), got {acc.shape}")
    top = top_ranked(table)
    return np.where(top >= 0, acc[np.arange(N_CONDITIONS)[None, :], np.maximum(top, 0)], False)


def percent_correct(
    table: np.ndarray, visited: np.ndarray | None = None, acceptable: np.ndarray = OPTIMAL_MASK
) -> np.ndarray:
    """Percent of the correct policy per robot, ``(n,)`` in ``[0, 100]``.

    ``visited`` (``(n, 16)`` bool or counts) restricts the share to the
    conditions each robot has been in; ``nan`` where a robot visited none.
    """
    correct = correct_conditions(table, acceptable)
    if visited is None:
        return 100.0 * correct.mean(axis=1)
    vis = np.asarray(visited)
    if vis.ndim == 1:
        vis = vis[None]
    if vis.shape != correct.shape:
        raise ValueError(f"visited: expected shape {correct.shape}, got {np.shape(visited)}")
    vis = vis.astype(bool)
    count = vis.sum(axis=1)
    hits = (correct & vis).sum(axis=1)
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(count > 0, 100.0 * hits / np.maximum(count, 1), np.nan)


def policy_names(policy: np.ndarray) -> list[str]:
    """Behavior names of a ``(16,)`` policy (``"-"`` for a tie)."""
    return [BEHAVIORS[b] if b >= 0 else "-" for b in np.asarray(policy).tolist()]
