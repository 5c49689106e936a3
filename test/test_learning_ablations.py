"""Readings of the control algorithm: which condition changes are events, and the final estimator
evaluation (``home_changes``, default ``arrival``; ``intruder_changes`` and ``final_evaluation``, ablations
off by default)."""

from __future__ import annotations

import numpy as np
import pytest

from nerd_herd_ros.learning import Learner, LearnerParams
from nerd_herd_ros.learning.space import E_GD, E_P, N_EVENTS, SAFE_WANDERING, parse_condition
from nerd_herd_ros.params import ConfigError, build

W = SAFE_WANDERING
C = parse_condition


class One:
    """Drive a one-robot learner tick by tick."""

    def __init__(self, strategy: str = "heterogeneous", **params: object) -> None:
        lp = build(LearnerParams, dict(params))
        self.learner = Learner(1, lp, np.random.default_rng(0), strategy=strategy)
        self.t = 0.0

    def tick(self, c: str, *ev: int, di: float = np.nan, dh: float = np.nan, dt: float = 0.1) -> int:
        events = np.zeros((1, N_EVENTS), dtype=bool)
        events[0, list(ev)] = True
        b = self.learner.observe(self.t, np.array([C(c)]), events, np.array([di]), np.array([dh]))
        self.t += dt
        return int(b[0])

    def changed_pairs(self) -> dict[tuple[str, int], float]:
        table = self.learner.table()[0]
        rows, cols = np.nonzero(table != 50.0)
        return {(format(r, "04b"), int(b)): round(float(table[r, b]), 6) for r, b in zip(rows, cols, strict=True)}


GD = 60.0 / 3.0  # u * gd with the default magnitudes and weights
P = 30.0 / 3.0


@pytest.mark.parametrize(
    ("home_changes", "expected"),
    [
        ("event", {("0110", W): 50.0 + GD}),  # the at-home change ended the carrying behavior unrewarded
        ("arrival", {("0100", W): 50.0 + GD}),  # the drop credits the pair that carried the puck home
        ("never", {("0100", W): 50.0 + GD}),
    ],
)
def test_the_drop_at_home_credits_the_pair_the_reading_names(home_changes: str, expected: dict) -> None:
    one = One(home_changes=home_changes)
    one.tick("0100")  # carrying, away: safe-wandering (untried first)
    one.tick("0110")  # reaches home
    one.tick("0010", E_GD)  # the drop reflex fired
    assert one.changed_pairs() == expected


@pytest.mark.parametrize(
    ("home_changes", "reselected", "expected"),
    [
        ("event", True, {}),  # leaving home ends the behavior; the grasp credits (0000, W)
        ("arrival", True, {}),  # only arrival with a puck is exempt
        ("never", False, {("0010", W): 50.0 + P}),  # the behavior selected at home runs on and finds the puck
    ],
)
def test_leaving_home_without_a_puck(home_changes: str, reselected: bool, expected: dict) -> None:
    one = One(home_changes=home_changes)
    one.tick("0010")
    one.tick("0000")
    assert bool(one.learner.last.started[0]) is reselected
    one.tick("0100", E_P)
    pairs = one.changed_pairs()
    if home_changes != "never":
        expected = {("0000", W): 50.0 + P}
    assert pairs == expected


@pytest.mark.parametrize(("intruder_changes", "reselected"), [("event", True), ("never", False)])
def test_intruder_changes_as_events(intruder_changes: str, reselected: bool) -> None:
    one = One(strategy="progress", intruder_changes=intruder_changes)
    one.tick("0000", di=np.inf)
    one.tick("1000", di=0.8)
    assert bool(one.learner.last.started[0]) is reselected
    assert bool(one.learner.last.terminated[0]) is reselected


@pytest.mark.parametrize(
    ("final", "growth", "expected"),
    [
        (False, 0.2, {}),  # the partial period is dropped
        (True, 0.2, {("1000", W): 50.0 + 1.0}),  # v * m: the distance grew before the intruder left
        (True, 0.0, {("1000", W): 50.0 - 1.0}),  # v * n: it did not
    ],
)
def test_final_evaluation_of_the_partial_period(final: bool, growth: float, expected: dict) -> None:
    one = One(strategy="progress", final_evaluation=final)
    one.tick("1000", di=0.8, dt=0.5)
    one.tick("0000", di=0.8 + growth, dt=0.5)  # half a period later the intruder is out of range
    assert one.changed_pairs() == expected


@pytest.mark.parametrize("strategy", ["q_learning", "heterogeneous", "progress"])
def test_defaults_are_arrival_credit_with_every_other_change_an_event(strategy: str) -> None:
    rng = np.random.default_rng(7)
    n, ticks = 3, 400
    conds = rng.integers(0, 16, size=(ticks, n))
    conds[1::2] = conds[::2]  # conditions hold for two ticks
    which = rng.integers(0, N_EVENTS, size=(ticks, n))
    events = (np.arange(N_EVENTS) == which[..., None]) & (rng.random((ticks, n, 1)) < 0.05)  # at most one
    di = rng.uniform(0.2, 1.0, size=(ticks, n))
    dh = rng.uniform(0.0, 3.0, size=(ticks, n))
    tables = []
    for params in ({}, {"home_changes": "arrival", "intruder_changes": "event", "final_evaluation": False}):
        learner = Learner(n, build(LearnerParams, params), np.random.default_rng(1), strategy=strategy)
        for k in range(ticks):
            learner.observe(0.25 * k, conds[k], events[k], di[k], dh[k])
        tables.append(learner.table())
    np.testing.assert_array_equal(tables[0], tables[1])


@pytest.mark.parametrize(
    ("field", "value"), [("home_changes", "sometimes"), ("intruder_changes", "arrival")]
)
def test_unknown_readings_are_rejected(field: str, value: str) -> None:
    with pytest.raises(ConfigError, match=field):
        build(LearnerParams, {field: value})
