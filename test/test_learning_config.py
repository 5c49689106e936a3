"""Learner parameters (ROS-declarable) and the internal day/night clock."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from nerd_herd_ros.learning import ClockParams, DayNightClock, Learner, LearnerParams
from nerd_herd_ros.params import ConfigError, build, flatten, leaf_specs


def test_defaults_are_valid_and_follow_the_thesis_constraints() -> None:
    p = build(LearnerParams, {})
    assert p.strategy == "progress"
    assert p.initial_value == 50.0  # Table 8.2
    assert p.weight_events + p.weight_intruder + p.weight_homing == pytest.approx(1.0)
    assert p.events.grasped_puck > 0 and p.events.dropped_puck_away < 0
    assert p.clock.night_length < p.clock.day_length


def test_every_leaf_is_documented_for_ros_parameter_declaration() -> None:
    specs = leaf_specs(LearnerParams)
    names = {s.name for s in specs}
    assert {"strategy", "progress.intruder_patience", "q_learning.learning_rate", "events.woke_up_away"} <= names
    assert all(s.description for s in specs)
    assert next(s for s in specs if s.name == "strategy").choices == ("q_learning", "heterogeneous", "progress")
    assert set(flatten(LearnerParams())) == names


@pytest.mark.parametrize(
    ("data", "message"),
    [
        ({"strategy": "sarsa"}, "strategy"),
        ({"reward_values": "fuzzy"}, "reward_values"),
        ({"weight_events": 1.0}, "u \\+ v \\+ w must be 1"),
        ({"value_min": 100.0}, "value_min"),
        ({"events": {"grasped_puck": 0.0}}, "events.grasped_puck: must be > 0"),
        ({"events": {"woke_up_away": 5.0}}, "events.woke_up_away"),
        ({"progress": {"intruder_no_progress": 0.0}}, "progress.intruder_no_progress"),
        ({"progress": {"homing_patience": 0.5}}, "progress.homing_patience"),
        ({"q_learning": {"discount": 1.5}}, "q_learning.discount"),
        ({"q_learning": {"learning_rate": 0.0}}, "q_learning.learning_rate"),
        ({"clock": {"night_length": 200.0}}, "clock.night_length"),
        ({"progress": {"period": "fast"}}, "progress.period"),
        ({"typo": 1}, "unknown parameter"),
    ],
)
def test_bad_parameters_name_the_field(data: dict[str, object], message: str) -> None:
    with pytest.raises(ConfigError, match=message):
        build(LearnerParams, data)


def test_learner_revalidates_directly_built_parameters() -> None:
    bad = dataclasses.replace(LearnerParams(), weight_homing=0.9)
    with pytest.raises(ConfigError, match="must be 1"):
        Learner(1, bad)
    assert Learner(1, LearnerParams(strategy="heterogeneous"), strategy="progress").strategy == "progress"


def test_clock_alternates_day_and_shorter_night() -> None:
    clock = DayNightClock(2, ClockParams(day_length=10.0, night_length=4.0), offsets=np.array([0.0, 5.0]))
    assert clock.cycle == 14.0
    times = [0.0, 9.9, 10.0, 13.9, 14.0]
    assert [clock.is_night(t)[0] for t in times] == [False, False, True, True, False]
    assert clock.is_night(5.0).tolist() == [False, True]  # robot 1's cycle started 5 s earlier


def test_clock_reports_transitions_once() -> None:
    clock = DayNightClock(1, ClockParams(day_length=10.0, night_length=4.0))
    log = []
    for t in np.arange(0.0, 30.0, 1.0):
        night, woke, slept = clock.step(float(t))
        log.append((float(t), bool(night[0]), bool(woke[0]), bool(slept[0])))
    assert [t for t, _, _, s in log if s] == [10.0, 24.0]
    assert [t for t, _, w, _ in log if w] == [14.0, 28.0]
    assert not log[0][2] and not log[0][3]  # the first call reports no transition


def test_clock_rejects_bad_input() -> None:
    with pytest.raises(ValueError, match="offsets"):
        DayNightClock(2, ClockParams(), offsets=np.array([0.0]))
    with pytest.raises(ValueError, match="finite"):
        DayNightClock(1, ClockParams()).is_night(float("nan"))
