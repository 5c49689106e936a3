"""The three reinforcement strategies of thesis section 8.5 behind one interface.

========================  =====================================================
name                      what it is
========================  =====================================================
``q_learning``            one-step Q-learning (Appendix A) over the same
                          conditions and behaviors, with an impulse reward for
                          dropping a puck at home only
``heterogeneous``         A(c, b) = sum of u R_E (section 8.3)
``progress``              A(c, b) = sum of u R_E + v R_I + w R_H
========================  =====================================================

All three run inside the same event-driven control algorithm of section 8.4
(:class:`nerd_herd_ros.learning.learner.Learner`): a Q-learning "step" is one
behavior, from its selection in condition ``c`` to the next event, after which
the robot is in condition ``c'``.  The thesis describes its Q-learning as "a
simplified version of the second algorithm", which this mirrors.

Selection
    The summation strategies follow section 8.4 exactly: an untried behavior of
    the condition if there is one (the lowest-indexed), otherwise the one with
    the highest A(c, b), ties to the lowest behavior index.  No randomness.

    Q-learning gets what a practitioner would give a fair baseline: the same
    untried-first sweep (configurable), then epsilon-greedy with ties among
    the greedy behaviors broken uniformly at random -- both from the injected
    generator.  Appendix A notes that with Q initialised to 0 "random actions
    must be added to guarantee that the entire action space is explored".
"""

from __future__ import annotations

from typing import Protocol

import numpy as np

from .config import LearnerParams
from .rewards import event_reward, impulse_reward
from .space import N_BEHAVIORS, N_CONDITIONS


class Strategy(Protocol):
    """How a strategy initialises, reinforces and reads its table.

    ``rows``, ``conditions``, ``behaviors`` and ``next_conditions`` are ``(k,)``
    integer arrays naming ``k`` distinct robots and their pairs.
    """

    name: str
    uses_progress: bool
    bootstraps: bool  #: the update propagates value itself (Q-learning): events credit one pair only

    def initial_table(self, n: int) -> np.ndarray:
        """The ``(n, 16, 4)`` table every robot starts with."""

    def event_reward(self, events: np.ndarray) -> np.ndarray:
        """Weighted reinforcement ``(k,)`` for the pair that was running when ``events`` ``(k, N_EVENTS)`` occurred."""

    def reinforce(
        self,
        table: np.ndarray,
        rows: np.ndarray,
        conditions: np.ndarray,
        behaviors: np.ndarray,
        reward: np.ndarray,
        next_conditions: np.ndarray,
    ) -> None:
        """Apply a learning signal to ``table[rows, conditions, behaviors]`` in place."""

    def select(self, table: np.ndarray, selections: np.ndarray, rows: np.ndarray, conditions: np.ndarray) -> np.ndarray:
        """Behavior ``(k,)`` to start for each robot in ``rows`` in its condition."""


def untried_or_best(table: np.ndarray, selections: np.ndarray, rows: np.ndarray, conditions: np.ndarray) -> np.ndarray:
    """Section 8.4's rule: the lowest-indexed untried behavior, else the highest value (ties: lowest index)."""
    untried = selections[rows, conditions] == 0
    best = np.argmax(table[rows, conditions], axis=1)  # argmax returns the first maximum
    return np.where(untried.any(axis=1), np.argmax(untried, axis=1), best).astype(np.int64)


class SummationStrategy:
    """``A(c, b) = sum R(c, t)``, with or without the progress estimators."""

    def __init__(self, params: LearnerParams, uses_progress: bool) -> None:
        self.params = params
        self.uses_progress = uses_progress
        self.bootstraps = False
        self.name = "progress" if uses_progress else "heterogeneous"

    def initial_table(self, n: int) -> np.ndarray:
        return np.full((n, N_CONDITIONS, N_BEHAVIORS), self.params.initial_value)

    def event_reward(self, events: np.ndarray) -> np.ndarray:
        p = self.params
        return p.weight_events * event_reward(events, p.events, p.reward_values)

    def reinforce(
        self,
        table: np.ndarray,
        rows: np.ndarray,
        conditions: np.ndarray,
        behaviors: np.ndarray,
        reward: np.ndarray,
        next_conditions: np.ndarray,
    ) -> None:
        value = table[rows, conditions, behaviors] + reward
        if self.params.clip_values:
            value = np.clip(value, self.params.value_min, self.params.value_max)
        table[rows, conditions, behaviors] = value

    def select(self, table: np.ndarray, selections: np.ndarray, rows: np.ndarray, conditions: np.ndarray) -> np.ndarray:
        return untried_or_best(table, selections, rows, conditions)


class QLearningStrategy:
    """One-step Q-learning: ``Q(s,a) += beta (r + gamma max_a' Q(s',a') - Q(s,a))``."""

    name = "q_learning"
    uses_progress = False
    bootstraps = True

    def __init__(self, params: LearnerParams, rng: np.random.Generator) -> None:
        if not isinstance(rng, np.random.Generator):
            raise ValueError("q_learning explores at random and needs an injected numpy.random.Generator")
        self.params = params
        self.rng = rng

    def initial_table(self, n: int) -> np.ndarray:
        return np.full((n, N_CONDITIONS, N_BEHAVIORS), self.params.q_learning.initial_value)

    def event_reward(self, events: np.ndarray) -> np.ndarray:
        return impulse_reward(events, self.params.q_learning.reward)

    def reinforce(
        self,
        table: np.ndarray,
        rows: np.ndarray,
        conditions: np.ndarray,
        behaviors: np.ndarray,
        reward: np.ndarray,
        next_conditions: np.ndarray,
    ) -> None:
        q = self.params.q_learning
        utility = table[rows, next_conditions].max(axis=1)  # E(s') = max_a Q(s', a)
        old = table[rows, conditions, behaviors]
        table[rows, conditions, behaviors] = old + q.learning_rate * (reward + q.discount * utility - old)

    def select(self, table: np.ndarray, selections: np.ndarray, rows: np.ndarray, conditions: np.ndarray) -> np.ndarray:
        q = self.params.q_learning
        k = rows.shape[0]
        values = table[rows, conditions]
        is_max = values == values.max(axis=1, keepdims=True)
        greedy = np.argmax(np.where(is_max, self.rng.random((k, N_BEHAVIORS)), -1.0), axis=1)
        explore = self.rng.random(k) < q.epsilon
        choice = np.where(explore, self.rng.integers(0, N_BEHAVIORS, size=k), greedy)
        if q.untried_first:
            untried = selections[rows, conditions] == 0
            choice = np.where(untried.any(axis=1), np.argmax(untried, axis=1), choice)
        return choice.astype(np.int64)


def make_strategy(params: LearnerParams, rng: np.random.Generator | None) -> Strategy:
    """The strategy named by ``params.strategy``."""
    if params.strategy == "q_learning":
        if rng is None:
            raise ValueError("strategy q_learning needs an injected numpy.random.Generator (rng=...)")
        return QLearningStrategy(params, rng)
    if params.strategy in ("heterogeneous", "progress"):
        return SummationStrategy(params, uses_progress=params.strategy == "progress")
    raise ValueError(f"unknown strategy {params.strategy!r} (known: q_learning, heterogeneous, progress)")
