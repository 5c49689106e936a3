"""Reinforcement functions R_E, the impulse reward, R_I, R_H and the progress estimators."""

from __future__ import annotations

import numpy as np
import pytest

from nerd_herd_ros.learning.config import EventRewardParams, ProgressParams
from nerd_herd_ros.learning.progress import ProgressEstimators
from nerd_herd_ros.learning.rewards import (
    combine,
    event_reward,
    event_values,
    homing_reward,
    impulse_reward,
    intruder_reward,
)
from nerd_herd_ros.learning.space import E_BD, E_BW, E_GD, E_GW, E_P, E_SLEEP, HAVE_PUCK, N_EVENTS, NEAR_INTRUDER

EV = EventRewardParams(
    grasped_puck=3.0, dropped_puck_at_home=7.0, woke_up_at_home=2.0, dropped_puck_away=-5.0, woke_up_away=-1.5
)


def events(*cols: int) -> np.ndarray:
    out = np.zeros((1, N_EVENTS), dtype=bool)
    out[0, list(cols)] = True
    return out


@pytest.mark.parametrize(
    ("cols", "real", "binary"),
    [
        ((), 0.0, 0.0),
        ((E_P,), 3.0, 1.0),
        ((E_GD,), 7.0, 1.0),
        ((E_GW,), 2.0, 1.0),
        ((E_BD,), -5.0, -1.0),
        ((E_BW,), -1.5, -1.0),
        ((E_SLEEP,), 0.0, 0.0),  # an event, but not reinforced
        ((E_P, E_BW), 1.5, 0.0),  # simultaneous events are summed (section 7.2.1)
        ((E_GD, E_GW), 9.0, 2.0),
    ],
)
def test_event_reward(cols: tuple[int, ...], real: float, binary: float) -> None:
    assert event_reward(events(*cols), EV, "real").tolist() == [real]
    assert event_reward(events(*cols), EV, "binary").tolist() == [binary]


def test_event_reward_is_vectorised_and_rejects_unknown_modes() -> None:
    ev = np.zeros((3, N_EVENTS), dtype=bool)
    ev[0, E_P] = ev[2, E_BD] = True
    assert event_reward(ev, EV).tolist() == [3.0, 0.0, -5.0]
    with pytest.raises(ValueError, match="unknown reward mode"):
        event_values(EV, "fuzzy")


@pytest.mark.parametrize(("cols", "expected"), [((E_GD,), 4.0), ((E_P,), 0.0), ((E_GW,), 0.0), ((E_BD,), 0.0)])
def test_impulse_reward_only_for_dropping_at_home(cols: tuple[int, ...], expected: float) -> None:
    assert impulse_reward(events(*cols), 4.0).tolist() == [expected]


PP = ProgressParams(
    period=1.0,
    min_change=0.05,
    intruder_progress=2.0,
    intruder_no_progress=-3.0,
    intruder_patience=3.0,
    homing_nearer=4.0,
    homing_farther=-6.0,
    homing_patience=2.0,
)


@pytest.mark.parametrize(
    ("change", "real", "binary", "progress"),
    [
        (0.2, 2.0, 1.0, True),  # distance to the intruder grew: m
        (0.05, -3.0, -1.0, False),  # within the noise band: no progress, n
        (0.0, -3.0, -1.0, False),
        (-0.3, -3.0, -1.0, False),  # R_I is two-valued: regress is also just "no progress"
        (np.nan, 0.0, 0.0, False),  # not measured
    ],
)
def test_intruder_reward(change: float, real: float, binary: float, progress: bool) -> None:
    r, p = intruder_reward(np.array([change]), PP, "real")
    assert r.tolist() == [real] and p.tolist() == [progress]
    r, _ = intruder_reward(np.array([change]), PP, "binary")
    assert r.tolist() == [binary]


@pytest.mark.parametrize(
    ("change", "real", "binary", "progress"),
    [
        (0.2, 4.0, 1.0, True),  # nearer home
        (0.04, 0.0, 0.0, False),  # status quo
        (-0.2, -6.0, -1.0, False),  # farther
        (np.nan, 0.0, 0.0, False),
    ],
)
def test_homing_reward(change: float, real: float, binary: float, progress: bool) -> None:
    r, p = homing_reward(np.array([change]), PP, "real")
    assert r.tolist() == [real] and p.tolist() == [progress]
    r, _ = homing_reward(np.array([change]), PP, "binary")
    assert r.tolist() == [binary]


def test_combine_weights_the_three_sources() -> None:
    got = combine(np.array([3.0]), np.array([-6.0]), np.array([9.0]), 0.5, 0.25, 0.25)
    assert got.tolist() == [1.5 - 1.5 + 2.25]


def run_estimator(cond: int, distances: list[tuple[float, float, float]]) -> list[tuple[float, float, bool, bool]]:
    """Feed (t, intruder, home) ticks to one robot's estimators started at the first tick."""
    est = ProgressEstimators(1, PP)
    t0, di0, dh0 = distances[0]
    every = np.array([True])
    est.restart(every, t0, np.array([di0]), np.array([dh0]))
    out = []
    for t, di, dh in distances[1:]:
        s = est.step(t, every, np.array([cond]), np.array([di]), np.array([dh]))
        out.append(
            (float(s.intruder[0]), float(s.homing[0]), bool(s.terminate_intruder[0]), bool(s.terminate_homing[0]))
        )
    return out


def test_intruder_estimator_rewards_each_period_and_terminates_without_progress() -> None:
    ticks = [
        (0.0, 0.30, 2.0),
        (0.5, 0.50, 2.0),  # not yet a period: nothing
        (1.0, 0.60, 2.0),  # grew by 0.3 since t=0: m
        (2.0, 0.60, 2.0),  # no progress: n
        (3.0, 0.58, 2.0),  # no progress
        (4.0, 0.55, 2.0),  # no progress; 3 s since the last progress -> terminate
    ]
    got = run_estimator(NEAR_INTRUDER, ticks)
    assert got == [
        (0.0, 0.0, False, False),
        (2.0, 0.0, False, False),
        (-3.0, 0.0, False, False),
        (-3.0, 0.0, False, False),
        (-3.0, 0.0, True, False),
    ]


def test_homing_estimator_is_three_valued_and_ends_on_status_quo() -> None:
    ticks = [
        (0.0, np.inf, 3.0),
        (1.0, np.inf, 2.8),  # nearer
        (2.0, np.inf, 3.0),  # farther
        (3.0, np.inf, 3.0),  # status quo; 2 s without getting nearer -> terminate
    ]
    got = run_estimator(HAVE_PUCK, ticks)
    assert got == [(0.0, 4.0, False, False), (0.0, -6.0, False, False), (0.0, 0.0, False, True)]


def test_estimators_are_inactive_outside_their_conditions() -> None:
    ticks = [(0.0, 0.3, 3.0), (1.0, 0.1, 4.0), (2.0, 0.1, 5.0), (3.0, 0.1, 6.0), (4.0, 0.1, 7.0)]
    assert all(r == (0.0, 0.0, False, False) for r in run_estimator(0, ticks))


def test_unmeasured_distances_give_no_reward_but_patience_runs() -> None:
    ticks = [(0.0, np.nan, np.nan), (1.0, np.nan, np.nan), (2.0, np.nan, 3.0), (3.0, np.nan, 2.5)]
    got = run_estimator(NEAR_INTRUDER | HAVE_PUCK, ticks)
    assert got == [
        (0.0, 0.0, False, False),
        (0.0, 0.0, False, True),  # 2 s without homing progress (no fix at all)
        (0.0, 4.0, True, False),  # first comparable pair of fixes: nearer; 3 s without intruder progress
    ]


def test_estimators_are_vectorised_per_robot() -> None:
    est = ProgressEstimators(3, PP)
    rows = np.array([True, True, False])
    est.restart(np.ones(3, dtype=bool), 0.0, np.array([0.3, 0.3, 0.3]), np.array([2.0, 2.0, 2.0]))
    s = est.step(1.0, rows, np.array([NEAR_INTRUDER, HAVE_PUCK, NEAR_INTRUDER]), np.full(3, 0.6), np.full(3, 1.0))
    assert s.intruder.tolist() == [2.0, 0.0, 0.0]  # robot 2 is not being evaluated
    assert s.homing.tolist() == [0.0, 4.0, 0.0]
