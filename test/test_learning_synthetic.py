"""A short learning run in a tiny scripted foraging world, and determinism.

The world is abstract (a distance to home, a puck flag, an intruder distance
and the clock) and is scripted so that Table 8.1's behaviors are the ones that
pay off: safe-wandering away from home finds pucks in the day, homing brings a
carried puck home (dropped there by the reflex) and gets a robot home before
waking up, resting keeps a robot at home through the night, wandering or
dispersing with a puck sometimes loses it, dispersion is what clears an
intruder at home, and safe-wandering (avoidance) also does so away from home.
"""

from __future__ import annotations

import numpy as np
import pytest

from nerd_herd_ros.behaviors.clock import CircadianClock
from nerd_herd_ros.behaviors.params import ClockParams
from nerd_herd_ros.learning import (
    Learner,
    LearnerParams,
    condition_index,
    make_events,
)
from nerd_herd_ros.learning.space import DISPERSION, HOMING, RESTING, SAFE_WANDERING

HOME_RADIUS = 0.5
FAR = 5.0
PILE = 2.5  # pucks lie beyond this distance from home


class ToyForaging:
    """``n`` independent robots in the scripted world (rates are per second)."""

    def __init__(self, n: int, rng: np.random.Generator, dt: float = 0.5) -> None:
        self.n, self.rng, self.dt = n, rng, dt
        self.home = rng.uniform(0.0, FAR, n)
        self.puck = np.zeros(n, dtype=bool)
        self.intruder = np.full(n, np.inf)
        self.clock = CircadianClock(n, ClockParams(day_length=60.0, night_length=20.0), rng)
        self.t = 0.0
        self.events = np.zeros((n, 6), dtype=bool)
        self.clock.update(self.t)
        self.night = self.clock.night

    def sense(self) -> tuple[float, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        at_home = self.home < HOME_RADIUS
        near = np.isfinite(self.intruder)
        c = condition_index(near, self.puck, at_home, self.night)
        return self.t, c, self.events, self.intruder.copy(), self.home.copy()

    def act(self, behavior: np.ndarray) -> None:
        rng, dt, n = self.rng, self.dt, self.n
        at_home = self.home < HOME_RADIUS
        sw, hm, dp, rs = (behavior == b for b in (SAFE_WANDERING, HOMING, DISPERSION, RESTING))

        # motion relative to home
        # (homing inside home chases noisy position fixes and jitters across the boundary)
        step = np.where(hm & ~at_home, -0.4, 0.0) + np.where(sw, 0.1, 0.0)
        noise = np.where(sw | dp, 0.3, 0.0) + np.where(hm & at_home, 0.5, 0.0)
        self.home = np.clip(self.home + (step + noise * rng.standard_normal(n)) * dt, 0.0, FAR)

        # intruders: appear at random, cleared by the right behavior
        near = np.isfinite(self.intruder)
        appear = ~near & (rng.random(n) < 0.03 * dt)
        self.intruder[appear] = 0.3
        away = np.where(dp, 0.2, 0.0) + np.where(sw & ~at_home, 0.2, 0.0) - np.where(rs, 0.05, 0.0)
        moved = near & ~appear
        self.intruder[moved] += (away[moved] + 0.02 * rng.standard_normal(int(moved.sum()))) * dt
        self.intruder[moved & (self.intruder > 1.0)] = np.inf
        self.intruder[moved & (self.intruder < 0.1)] = 0.1

        # pucks
        now_home = self.home < HOME_RADIUS
        grasped = ~self.puck & sw & ~self.night & (self.home > PILE) & (rng.random(n) < 0.2 * dt)
        lost = self.puck & (sw | dp) & ~now_home & (rng.random(n) < 0.05 * dt)
        dropped_home = self.puck & now_home
        self.puck = (self.puck | grasped) & ~lost & ~dropped_home

        self.t += dt
        self.clock.update(self.t)
        self.night, woke, slept = self.clock.night, self.clock.woke_up, self.clock.fell_asleep
        self.events = make_events(grasped, lost | dropped_home, woke, slept, now_home)


def run(strategy: str, seed: int, seconds: float = 900.0, n: int = 4) -> tuple[np.ndarray, np.ndarray, Learner]:
    """Run ``seconds`` (the thesis's 15 minutes by default); percent correct (visited) at start and end."""
    world = ToyForaging(n, np.random.default_rng(seed))
    learner = Learner(n, LearnerParams(strategy=strategy), np.random.default_rng(seed + 1))
    start = learner.percent_correct()
    for _ in range(int(seconds / world.dt)):
        behavior = learner.observe(*world.sense())
        world.act(behavior)
    return start, learner.percent_correct(visited_only=True), learner


@pytest.mark.parametrize("strategy", ["progress", "heterogeneous", "q_learning"])
def test_learning_improves_over_the_initial_table(strategy: str) -> None:
    start, end, learner = run(strategy, seed=3)
    assert np.all(start == 0.0)  # Table 8.2: all equal, no ordering yet
    assert np.all(end > start)
    assert learner.visits().sum() == 4 * 1800


def test_strategies_rank_as_in_the_thesis() -> None:
    """Section 8.5: Q-learning learns least, the progress estimators most (here over the visited conditions)."""
    strategies = ("progress", "heterogeneous", "q_learning")
    results = {s: np.mean([run(s, seed)[1].mean() for seed in (1, 2, 3)]) for s in strategies}
    assert results["progress"] >= 50.0
    assert results["progress"] > results["q_learning"] + 15.0
    assert results["heterogeneous"] > results["q_learning"] + 15.0


def test_runs_are_deterministic_given_the_seeds() -> None:
    for strategy in ("progress", "q_learning"):
        _, end_a, a = run(strategy, seed=7, seconds=300.0)
        _, end_b, b = run(strategy, seed=7, seconds=300.0)
        np.testing.assert_array_equal(a.table(), b.table())
        np.testing.assert_array_equal(a.selections(), b.selections())
        np.testing.assert_array_equal(end_a, end_b)


def test_q_learning_depends_on_its_generator_only() -> None:
    """Same world, different learner generator: Q-learning's choices differ; the summation learner has none."""
    tables = {}
    for strategy in ("q_learning", "heterogeneous"):
        for learner_seed in (10, 11):
            world = ToyForaging(3, np.random.default_rng(0))
            learner = Learner(3, LearnerParams(strategy=strategy), np.random.default_rng(learner_seed))
            chosen = []
            for _ in range(400):
                b = learner.observe(*world.sense())
                chosen.append(b.copy())
                world.act(b)
            tables[strategy, learner_seed] = np.array(chosen)
    assert not np.array_equal(tables["q_learning", 10], tables["q_learning", 11])
    np.testing.assert_array_equal(tables["heterogeneous", 10], tables["heterogeneous", 11])
