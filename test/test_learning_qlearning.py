"""The Q-learning baseline (Appendix A) against hand computations, and its exploration."""

from __future__ import annotations

import numpy as np
import pytest

from nerd_herd_ros.learning import Learner, LearnerParams
from nerd_herd_ros.learning.config import QLearningParams
from nerd_herd_ros.learning.space import (
    DISPERSION,
    E_GD,
    E_P,
    E_SLEEP,
    HOMING,
    N_BEHAVIORS,
    N_CONDITIONS,
    N_EVENTS,
    RESTING,
    SAFE_WANDERING,
    parse_condition,
)
from nerd_herd_ros.learning.strategies import QLearningStrategy

C0000, C0100, C1000 = parse_condition("0000"), parse_condition("0100"), parse_condition("1000")


def make(seed: int = 0, **q: object) -> Learner:
    params = LearnerParams(strategy="q_learning", q_learning=QLearningParams(**q))  # type: ignore[arg-type]
    return Learner(1, params, np.random.default_rng(seed))


def tick(learner: Learner, t: float, c: int, *ev: int) -> int:
    events = np.zeros((1, N_EVENTS), dtype=bool)
    events[0, list(ev)] = True
    return int(learner.observe(t, np.array([c]), events, np.full(1, np.inf), np.ones(1))[0])


def test_update_matches_a_hand_computation() -> None:
    beta, gamma, r = 0.5, 0.9, 2.0
    q = make(learning_rate=beta, discount=gamma, reward=r, initial_value=0.0, epsilon=0.0)
    assert tick(q, 0.0, C0100) == SAFE_WANDERING  # untried first
    # dropped at home: Q(0100, sw) = 0 + b (r + g max Q(0000, .) - 0)
    assert tick(q, 1.0, C0000, E_GD) == SAFE_WANDERING
    q1 = beta * (r + gamma * 0.0)
    assert q.table()[0, C0100, SAFE_WANDERING] == pytest.approx(q1)
    assert q.last.reward.tolist() == [r]
    # grasped: no impulse, only the discounted utility of 0100
    assert tick(q, 2.0, C0100, E_P) == HOMING
    q2 = beta * (0.0 + gamma * q1)
    assert q.table()[0, C0000, SAFE_WANDERING] == pytest.approx(q2)
    assert q.last.reward.tolist() == [0.0]
    # home again with homing
    tick(q, 3.0, C0000, E_GD)
    assert q.table()[0, C0100, HOMING] == pytest.approx(beta * (r + gamma * q2))
    # a second update of a pair moves it part of the way to the new target
    before = q.table()[0, C0000, HOMING]
    tick(q, 4.0, C0100, E_P)
    utility = q.table()[0, C0100].max()
    assert q.table()[0, C0000, HOMING] == pytest.approx(before + beta * (gamma * utility - before))


def choices_in(learner: Learner, c: int, k: int) -> list[int]:
    """Enter condition ``c`` ``k`` times (alternating with 1000) and record the selections."""
    out = []
    for j in range(k):
        out.append(tick(learner, 2.0 * j, c))
        tick(learner, 2.0 * j + 1.0, C1000)
    return out


def select_many(k: int, row: list[float], **q: object) -> list[int]:
    """``k`` robots, all with the same table and everything tried, select in condition 0000 (no learning)."""
    params = LearnerParams(strategy="q_learning", q_learning=QLearningParams(**q))  # type: ignore[arg-type]
    strategy = QLearningStrategy(params, np.random.default_rng(3))
    table = np.zeros((k, N_CONDITIONS, N_BEHAVIORS))
    table[:, C0000] = row
    tried = np.ones((k, N_CONDITIONS, N_BEHAVIORS), dtype=np.int64)
    return strategy.select(table, tried, np.arange(k), np.full(k, C0000)).tolist()


def test_greedy_selection_breaks_ties_at_random_among_the_best() -> None:
    got = select_many(400, [0.0, 3.0, 1.0, 3.0], epsilon=0.0)
    assert set(got) == {HOMING, RESTING}
    assert 150 < got.count(HOMING) < 250


def test_greedy_selection_without_ties_is_the_maximum() -> None:
    assert set(select_many(100, [0.0, 3.0, 1.0, 2.0], epsilon=0.0)) == {HOMING}


def test_epsilon_greedy_explores_every_behavior() -> None:
    got = select_many(800, [5.0, 0.0, 0.0, 0.0], epsilon=0.4)
    counts = [got.count(b) for b in range(N_BEHAVIORS)]
    # greedy 60 % + 40 % / 4 each: about 560, 80, 80, 80
    assert 480 < counts[SAFE_WANDERING] < 640
    assert all(40 < c < 130 for c in counts[1:])


def test_untried_behaviors_come_first() -> None:
    q = make(epsilon=1.0)
    assert choices_in(q, C0000, 4) == [SAFE_WANDERING, HOMING, DISPERSION, RESTING]


def test_q_learning_credits_a_delayed_pair_through_discounting() -> None:
    """A scripted two-condition loop: wander to grasp (no reward), home to drop (the impulse)."""
    q = make(seed=1)
    c, t = C0000, 0.0
    b = tick(q, t, c)
    for _ in range(600):
        t += 1.0
        if c == C0000 and b == SAFE_WANDERING:
            c, ev = C0100, (E_P,)
        elif c == C0100 and b == HOMING:
            c, ev = C0000, (E_GD,)
        else:
            ev = (E_SLEEP,)  # an event that ends the step without progress
        b = tick(q, t, c, *ev)
    table = q.table()[0]
    assert int(np.argmax(table[C0100])) == HOMING
    assert int(np.argmax(table[C0000])) == SAFE_WANDERING
    assert q.percent_correct(visited_only=True).tolist() == [100.0]


def test_same_seed_same_choices() -> None:
    runs = []
    for _ in range(2):
        q = make(seed=42, epsilon=0.5)
        runs.append(choices_in(q, C0000, 50))
    assert runs[0] == runs[1]
