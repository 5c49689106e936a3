"""The section 8.4 control algorithm: events, crediting, untried-first, best, ties, estimators."""

from __future__ import annotations

import numpy as np
import pytest

from nerd_herd_ros.learning import Learner, LearnerParams
from nerd_herd_ros.learning.config import ProgressParams
from nerd_herd_ros.learning.space import (
    DISPERSION,
    E_BW,
    E_GD,
    E_P,
    E_SLEEP,
    HOMING,
    N_EVENTS,
    RESTING,
    SAFE_WANDERING,
    parse_condition,
)
from nerd_herd_ros.params import ConfigError

C0000, C0100, C1000 = parse_condition("0000"), parse_condition("0100"), parse_condition("1000")
NONE = np.full(1, np.nan)


class One:
    """Drive a one-robot learner tick by tick."""

    def __init__(self, strategy: str = "heterogeneous", params: LearnerParams | None = None) -> None:
        self.learner = Learner(1, params, np.random.default_rng(0), strategy=strategy)
        self.t = 0.0

    def tick(self, c: int, *ev: int, di: float = np.nan, dh: float = np.nan, dt: float = 0.5) -> int:
        events = np.zeros((1, N_EVENTS), dtype=bool)
        events[0, list(ev)] = True
        b = self.learner.observe(self.t, np.array([c]), events, np.array([di]), np.array([dh]))
        self.t += dt
        return int(b[0])

    def value(self, c: int, b: int) -> float:
        return float(self.learner.table()[0, c, b])


def test_first_tick_selects_the_first_untried_behavior_for_every_robot() -> None:
    learner = Learner(3, strategy="progress")
    b = learner.observe(0.0, np.array([0, 5, 15]), np.zeros((3, N_EVENTS), bool), np.full(3, np.inf), np.ones(3))
    assert b.tolist() == [SAFE_WANDERING] * 3
    assert learner.last.started.all() and not learner.last.terminated.any()
    assert np.all(learner.table() == 50.0)  # Table 8.2
    assert learner.selections()[np.arange(3), [0, 5, 15], SAFE_WANDERING].tolist() == [1, 1, 1]


def test_no_event_keeps_the_behavior_and_the_table() -> None:
    one = One()
    first = one.tick(C0000)
    assert [one.tick(C0000) for _ in range(20)] == [first] * 20
    assert not one.learner.last.started.any()
    assert np.all(one.learner.table() == 50.0)
    assert one.learner.selections()[0, C0000].tolist() == [1, 0, 0, 0]
    assert one.learner.visits()[0, C0000] == 21


def test_untried_behaviors_come_first_then_ties_go_to_the_lowest_index() -> None:
    """Each change of condition is an event; condition 0000 is re-entered every other tick."""
    one = One()
    chosen = []
    for _ in range(6):
        chosen.append(one.tick(C0000))
        one.tick(C1000)
    assert chosen == [SAFE_WANDERING, HOMING, DISPERSION, RESTING, SAFE_WANDERING, SAFE_WANDERING]
    assert one.learner.tried()[0, C0000].all()


def test_the_best_behavior_is_chosen_once_all_are_tried() -> None:
    one = One()
    assert one.tick(C0000) == SAFE_WANDERING
    assert one.tick(C0000, E_SLEEP) == HOMING  # an unreinforced event still re-selects
    assert one.tick(C0000, E_P) == DISPERSION  # homing is credited with the grasp
    assert one.tick(C0000, E_SLEEP) == RESTING
    assert one.tick(C0000, E_BW) == HOMING  # resting punished; homing is best
    assert one.value(C0000, HOMING) == pytest.approx(60.0)
    assert one.value(C0000, RESTING) == pytest.approx(40.0)
    assert one.tick(C0000, E_SLEEP) == HOMING


def test_an_event_credits_the_pair_that_was_running_not_the_new_condition() -> None:
    one = One()
    assert one.tick(C0000) == SAFE_WANDERING
    assert one.tick(C0100, E_P) == SAFE_WANDERING  # grasped: new condition, its first untried behavior
    assert one.value(C0000, SAFE_WANDERING) == pytest.approx(50.0 + 30.0 / 3)
    assert np.all(one.learner.table()[0, C0100] == 50.0)
    assert one.learner.last.reward.tolist() == pytest.approx([10.0])
    assert one.learner.active_conditions.tolist() == [C0100]


def test_a_condition_change_without_reward_reselects_without_learning() -> None:
    one = One()
    one.tick(C0000)
    assert one.tick(C1000) == SAFE_WANDERING
    assert one.learner.last.terminated.tolist() == [True]
    assert one.learner.last.reward.tolist() == [0.0]
    assert np.all(one.learner.table() == 50.0)


def test_values_stay_within_the_table_range() -> None:
    one = One()
    one.tick(C0000)
    for _ in range(10):
        one.tick(C0000, E_GD)  # +20 each time, clipped at 100
    assert one.value(C0000, SAFE_WANDERING) == 100.0
    assert one.learner.table().max() == 100.0


def test_progress_rewards_the_running_pair_and_terminates_after_patience() -> None:
    one = One("progress")
    assert one.tick(C1000, di=0.3, dt=0.5) == SAFE_WANDERING
    assert one.tick(C1000, di=0.4, dt=0.5) == SAFE_WANDERING  # half a period: no signal yet
    assert one.learner.last.reward.tolist() == [0.0]
    assert one.tick(C1000, di=0.6, dt=1.0) == SAFE_WANDERING  # one period, distance grew: v m
    assert one.learner.last.reward.tolist() == pytest.approx([1.0])
    assert not one.learner.last.terminated.any()
    for _ in range(4):  # the intruder keeps up: n per period, no termination yet
        assert one.tick(C1000, di=0.6, dt=1.0) == SAFE_WANDERING
        assert one.learner.last.reward.tolist() == pytest.approx([-1.0])
    assert one.tick(C1000, di=0.6, dt=1.0) == HOMING  # 5 s without progress: estimator event
    assert one.learner.last.by_estimator.tolist() == [True]
    assert one.value(C1000, SAFE_WANDERING) == pytest.approx(50.0 + 1.0 - 5.0)


def test_homing_progress_is_active_only_with_a_puck() -> None:
    one = One("progress")
    one.tick(C0000, dh=3.0, dt=1.0)
    one.tick(C0000, dh=2.0, dt=1.0)  # nearer home, but no puck: R_H inactive
    assert one.learner.last.reward.tolist() == [0.0]
    one.tick(C0100, E_P, dh=2.0, dt=1.0)
    one.tick(C0100, dh=1.5, dt=1.0)
    assert one.learner.last.reward.tolist() == pytest.approx([1.0])
    assert one.value(C0100, SAFE_WANDERING) == pytest.approx(51.0)


def test_heterogeneous_ignores_progress() -> None:
    one = One("heterogeneous")
    one.tick(C1000, di=0.3, dt=1.0)
    for _ in range(20):
        assert one.tick(C1000, di=0.3, dt=1.0) == SAFE_WANDERING
    assert np.all(one.learner.table() == 50.0)
    assert not one.learner.last.by_estimator.any()


def test_binary_mode_delivers_signs_only() -> None:
    one = One("heterogeneous", LearnerParams(reward_values="binary"))
    one.tick(C0000)
    one.tick(C0100, E_P)
    assert one.value(C0000, SAFE_WANDERING) == pytest.approx(50.0 + 1.0 / 3)


def test_a_batch_learner_equals_independent_single_learners() -> None:
    rng = np.random.default_rng(5)
    n, ticks = 5, 400
    conds = rng.integers(0, 16, size=(ticks, n))
    conds[rng.random((ticks, n)) < 0.8] = -1  # keep the previous condition most of the time
    conds[0] = np.where(conds[0] < 0, 0, conds[0])
    for k in range(1, ticks):
        conds[k] = np.where(conds[k] < 0, conds[k - 1], conds[k])
    ev = np.zeros((ticks, n, N_EVENTS), dtype=bool)
    ev[:, :, E_P] = rng.random((ticks, n)) < 0.02
    ev[:, :, E_BW] = rng.random((ticks, n)) < 0.02
    di = np.where(rng.random((ticks, n)) < 0.1, np.nan, rng.uniform(0, 1, (ticks, n)))
    dh = rng.uniform(0, 4, (ticks, n))
    batch = Learner(n, strategy="progress")
    singles = [Learner(1, strategy="progress") for _ in range(n)]
    for k in range(ticks):
        t = 0.25 * k
        got = batch.observe(t, conds[k], ev[k], di[k], dh[k])
        want = [
            s.observe(t, conds[k, i : i + 1], ev[k, i : i + 1], di[k, i : i + 1], dh[k, i : i + 1])[0]
            for i, s in enumerate(singles)
        ]
        assert got.tolist() == want
    np.testing.assert_array_equal(batch.table(), np.concatenate([s.table() for s in singles]))
    np.testing.assert_array_equal(batch.visits(), np.concatenate([s.visits() for s in singles]))


GOOD = dict(
    t=0.0,
    conditions=np.array([0]),
    events=np.zeros((1, N_EVENTS), bool),
    intruder_distance=NONE,
    home_distance=np.ones(1),
)


@pytest.mark.parametrize(
    ("change", "message"),
    [
        ({"t": float("nan")}, "finite time"),
        ({"t": True}, "finite time"),
        ({"conditions": np.array([0, 1])}, r"shape \(1,\)"),
        ({"conditions": np.array([np.nan])}, "integer"),
        ({"conditions": np.array([16])}, "0..15"),
        ({"events": np.zeros((1, 3), bool)}, "events"),
        ({"intruder_distance": np.array([-1.0])}, "negative"),
        ({"home_distance": np.ones(2)}, "home_distance"),
        ({"home_distance": np.array(["far"])}, "numbers"),
    ],
)
def test_observe_rejects_bad_input(change: dict[str, object], message: str) -> None:
    learner = Learner(1, strategy="heterogeneous")
    with pytest.raises(ValueError, match=message):
        learner.observe(**{**GOOD, **change})  # type: ignore[arg-type]


def test_time_must_not_go_backwards() -> None:
    learner = Learner(1, strategy="heterogeneous")
    learner.observe(**{**GOOD, "t": 5.0})  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="backwards"):
        learner.observe(**{**GOOD, "t": 4.0})  # type: ignore[arg-type]


def test_construction_errors_are_clear() -> None:
    with pytest.raises(ValueError, match="Generator"):
        Learner(1, strategy="q_learning")
    with pytest.raises(ConfigError, match="strategy"):
        Learner(1, strategy="sarsa")
    with pytest.raises(ValueError, match="n_robots"):
        Learner(-1)
    with pytest.raises(ConfigError, match="patience"):
        Learner(1, LearnerParams(progress=ProgressParams(period=2.0, intruder_patience=1.0)))


# ----------------------------------------------------------------------------- run credit (credit="run")
C0010 = parse_condition("0010")


def _run_learner(**extra: object) -> One:
    from nerd_herd_ros.params import build

    return One(params=build(LearnerParams, {"strategy": "heterogeneous", "credit": "run", **extra}))


def test_run_credit_reaches_every_condition_the_behavior_ran_in() -> None:
    """Wandering out of home (0010) past another robot (1000) to a puck in 0000: all three pairs earn E_p."""
    one = _run_learner()
    for c in (C0010, C0000, C1000):  # first visits: safe-wandering is untried everywhere, so it keeps running
        assert one.tick(c) == SAFE_WANDERING
    one.tick(C0000)  # re-entered: every behavior of 0000 but wandering is still untried -> homing (a new run)
    assert one.learner.behaviors[0] == HOMING
    one.tick(C0000, E_P)  # homing's run holds only 0000
    p = one.learner.params
    assert one.value(C0000, HOMING) == pytest.approx(50.0 + p.weight_events * p.events.grasped_puck)
    assert one.value(C0010, SAFE_WANDERING) == one.value(C1000, SAFE_WANDERING) == 50.0


def test_run_credit_versus_pair_credit() -> None:
    def episode(credit: str) -> np.ndarray:
        from nerd_herd_ros.params import build

        one = One(params=build(LearnerParams, {"strategy": "heterogeneous", "credit": credit}))
        for c in (C0010, C0000, C1000):
            one.tick(c)
        one.tick(C1000, E_P)
        return one.learner.table()[0, :, SAFE_WANDERING]

    p = LearnerParams()
    gain = p.weight_events * p.events.grasped_puck
    run, pair = episode("run"), episode("pair")
    assert run[[C0010, C0000, C1000]] == pytest.approx(50.0 + gain)
    assert pair[C1000] == pytest.approx(50.0 + gain) and pair[C0010] == pair[C0000] == 50.0


@pytest.mark.parametrize(
    ("between", "why"),
    [((E_SLEEP,), "a day/night change of the clock starts a new run"),
     ((), "a condition left longer ago than credit_window gets nothing")],
)
def test_run_credit_is_cut_by_the_clock_and_the_window(between: tuple[int, ...], why: str) -> None:
    one = _run_learner(credit_window=2.0)
    one.tick(C0010)
    if between:
        one.tick(C0000, *between)  # the clock event ends the run; wandering is selected again for 0000
    else:
        one.tick(C0000)
        for _ in range(10):  # 5 s in 0000: 0010 is older than the 2 s window
            one.tick(C0000)
    one.tick(C0000, E_P)
    assert one.value(C0010, SAFE_WANDERING) == 50.0, why
    assert one.value(C0000, SAFE_WANDERING) > 50.0


def test_q_learning_ignores_run_credit() -> None:
    from nerd_herd_ros.params import build

    a = One("q_learning", build(LearnerParams, {"strategy": "q_learning", "credit": "run"}))
    b = One("q_learning", build(LearnerParams, {"strategy": "q_learning", "credit": "pair"}))
    for one in (a, b):
        for c in (C0010, C0000, C1000):
            one.tick(c)
        one.tick(C1000, E_GD)
    assert np.array_equal(a.learner.table(), b.learner.table())
