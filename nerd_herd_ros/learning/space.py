"""The learning space of thesis section 8.2: conditions, behaviors and events.

Conditions
    The power set of four predicates.  A condition is an integer in ``0..15``
    whose binary digits, most significant first, are the columns of Tables 8.1,
    8.2 and 8.4 in the thesis's order::

        bit 3 (8)  near-intruder?
        bit 2 (4)  have-puck?
        bit 1 (2)  at-home?
        bit 0 (1)  night-time?

    so the thesis's row label ``"0110"`` (no intruder, carrying a puck, at home,
    day) is condition ``0b0110 == 6`` and condition ``k`` is row ``k`` of every
    table in chapter 8.  The order is part of the saved-file format: do not
    change it.

Behaviors
    The learned repertoire in the column order of Tables 8.2 and 8.4:
    safe-wandering (0), homing (1), dispersion (2), resting (3).  Grasping,
    dropping and avoiding are reflexes outside the learner (section 8.2).

Events
    One column per learning event the behavior layer reports each tick
    (section 8.3 and 8.4): the five reinforced events ``E_p``, ``E_gd``,
    ``E_gw``, ``E_bd``, ``E_bw`` and the unreinforced internal event of falling
    asleep (the clock's onset of night-time).  Waking up is reported as
    ``E_gw`` or ``E_bw`` depending on where the robot is; :func:`make_events`
    builds the array from the raw happenings.
"""

from __future__ import annotations

import numpy as np

#: Condition predicates, most significant bit first (Table 8.1's columns).
CONDITION_PREDICATES: tuple[str, ...] = ("near-intruder?", "have-puck?", "at-home?", "night-time?")
NEAR_INTRUDER: int = 8
HAVE_PUCK: int = 4
AT_HOME: int = 2
NIGHT_TIME: int = 1
N_CONDITIONS: int = 16

#: Learned behaviors in the column order of Tables 8.2 and 8.4.
BEHAVIORS: tuple[str, ...] = ("safe-wandering", "homing", "dispersion", "resting")
SAFE_WANDERING, HOMING, DISPERSION, RESTING = 0, 1, 2, 3
N_BEHAVIORS: int = 4

#: Event columns of the ``events`` array given to :meth:`Learner.observe`.
EVENTS: tuple[str, ...] = (
    "grasped-puck",  # E_p   (external, positive)
    "dropped-puck-at-home",  # E_gd  (external, positive)
    "woke-up-at-home",  # E_gw  (internal, positive)
    "dropped-puck-away-from-home",  # E_bd  (external, negative)
    "woke-up-away-from-home",  # E_bw  (internal, negative)
    "fell-asleep",  # onset of night-time (internal, no reinforcement)
)
E_P, E_GD, E_GW, E_BD, E_BW, E_SLEEP = range(6)
N_EVENTS: int = len(EVENTS)


def _as_flags(name: str, value: object) -> np.ndarray:
    """A 1-D boolean array from bools or 0/1 integers; anything else is an error."""
    arr = np.asarray(value)
    if arr.ndim != 1:
        raise ValueError(f"{name}: expected a 1-D array (one entry per robot), got shape {arr.shape}")
    if arr.dtype == np.bool_:
        return arr
    if np.issubdtype(arr.dtype, np.integer):
        if arr.size and (arr.min() < 0 or arr.max() > 1):
            raise ValueError(f"{name}: integer flags must be 0 or 1, got values {np.unique(arr)}")
        return arr.astype(bool)
    raise ValueError(f"{name}: expected booleans (or 0/1 integers), got dtype {arr.dtype}")


def condition_index(near_intruder: object, have_puck: object, at_home: object, night_time: object) -> np.ndarray:
    """Condition index per robot from the four predicate arrays (each ``(n,)`` bool).

    Returns an ``(n,)`` int64 array in ``0..15`` (see the module docstring for
    the bit order).
    """
    flags = [
        _as_flags("near_intruder", near_intruder),
        _as_flags("have_puck", have_puck),
        _as_flags("at_home", at_home),
        _as_flags("night_time", night_time),
    ]
    shapes = {f.shape for f in flags}
    if len(shapes) != 1:
        raise ValueError(f"condition predicates have different shapes: {[f.shape for f in flags]}")
    ni, hp, ah, nt = (f.astype(np.int64) for f in flags)
    return ni * NEAR_INTRUDER + hp * HAVE_PUCK + ah * AT_HOME + nt * NIGHT_TIME


def check_conditions(conditions: object, n: int | None = None, name: str = "conditions") -> np.ndarray:
    """Validate an ``(n,)`` array of condition indices and return it as int64."""
    arr = np.asarray(conditions)
    if arr.ndim != 1 or (n is not None and arr.shape[0] != n):
        want = f"({n},)" if n is not None else "(n,)"
        raise ValueError(f"{name}: expected shape {want}, got {arr.shape}")
    if not (np.issubdtype(arr.dtype, np.integer) and arr.dtype != np.bool_):
        raise ValueError(f"{name}: expected integer condition indices, got dtype {arr.dtype}")
    if arr.size and (arr.min() < 0 or arr.max() >= N_CONDITIONS):
        raise ValueError(f"{name}: condition indices must lie in 0..{N_CONDITIONS - 1}, got {np.unique(arr)}")
    return arr.astype(np.int64)


def condition_bits(conditions: object) -> np.ndarray:
    """``(n, 4)`` bool predicates (Table 8.1 column order) of condition indices."""
    c = check_conditions(conditions)
    masks = np.array([NEAR_INTRUDER, HAVE_PUCK, AT_HOME, NIGHT_TIME], dtype=np.int64)
    return (c[:, None] & masks[None, :]) != 0


def condition_label(condition: int) -> str:
    """The thesis's row label of one condition, e.g. ``6 -> "0110"``."""
    if isinstance(condition, bool) or not isinstance(condition, (int, np.integer)):
        raise ValueError(f"condition must be an integer, got {condition!r}")
    if not 0 <= int(condition) < N_CONDITIONS:
        raise ValueError(f"condition must lie in 0..{N_CONDITIONS - 1}, got {condition}")
    return format(int(condition), "04b")


def parse_condition(label: str) -> int:
    """Inverse of :func:`condition_label`: ``"0110" -> 6``."""
    if not isinstance(label, str) or len(label) != 4 or set(label) - {"0", "1"}:
        raise ValueError(f"condition label must be four 0/1 digits like '0110', got {label!r}")
    return int(label, 2)


def behavior_index(name: str) -> int:
    """Index of a behavior by its thesis name (``"homing" -> 1``)."""
    try:
        return BEHAVIORS.index(name)
    except ValueError:
        raise ValueError(f"unknown behavior {name!r} (known: {', '.join(BEHAVIORS)})") from None


def make_events(grasped: object, dropped: object, woke_up: object, fell_asleep: object, at_home: object) -> np.ndarray:
    """Build the ``(n, N_EVENTS)`` event array from what happened this tick.

    ``dropped`` and ``woke_up`` are classified by ``at_home`` (where the robot
    was when it happened) into the good and bad events of section 8.3.
    """
    g = _as_flags("grasped", grasped)
    d = _as_flags("dropped", dropped)
    w = _as_flags("woke_up", woke_up)
    s = _as_flags("fell_asleep", fell_asleep)
    h = _as_flags("at_home", at_home)
    if len({g.shape, d.shape, w.shape, s.shape, h.shape}) != 1:
        raise ValueError("make_events: all arguments must have the same shape (n,)")
    if np.any(w & s):
        raise ValueError("make_events: a robot cannot wake up and fall asleep in the same tick")
    out = np.zeros((g.shape[0], N_EVENTS), dtype=bool)
    out[:, E_P] = g
    out[:, E_GD] = d & h
    out[:, E_BD] = d & ~h
    out[:, E_GW] = w & h
    out[:, E_BW] = w & ~h
    out[:, E_SLEEP] = s
    return out


def check_events(events: object, n: int) -> np.ndarray:
    """Validate an ``(n, N_EVENTS)`` event array (bool or 0/1) and return it as bool."""
    arr = np.asarray(events)
    if arr.shape != (n, N_EVENTS):
        raise ValueError(f"events: expected shape ({n}, {N_EVENTS}) with columns {EVENTS}, got {arr.shape}")
    if arr.dtype != np.bool_:
        if not np.issubdtype(arr.dtype, np.integer) or (arr.size and (arr.min() < 0 or arr.max() > 1)):
            raise ValueError(f"events: expected booleans (or 0/1 integers), got dtype {arr.dtype}")
        arr = arr.astype(bool)
    if not arr.any():  # the usual tick: nothing happened, nothing can contradict
        return arr
    for a, b in ((E_GD, E_BD), (E_GW, E_BW), (E_GW, E_SLEEP), (E_BW, E_SLEEP)):
        bad = np.flatnonzero(arr[:, a] & arr[:, b])
        if bad.size:
            raise ValueError(f"events: robot {int(bad[0])} reports both {EVENTS[a]} and {EVENTS[b]} in one tick")
    return arr
