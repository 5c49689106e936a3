"""Learner parameters (ROS-declarable)."""

from __future__ import annotations

import dataclasses

import pytest

from nerd_herd_ros.learning import Learner, LearnerParams
from nerd_herd_ros.params import ConfigError, build, flatten, leaf_specs


def test_defaults_are_valid_and_follow_the_thesis_constraints() -> None:
    p = build(LearnerParams, {})
    assert p.strategy == "progress"
    assert p.initial_value == 50.0  # Table 8.2
    assert p.weight_events + p.weight_intruder + p.weight_homing == pytest.approx(1.0)
    assert p.events.grasped_puck > 0 and p.events.dropped_puck_away < 0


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
        ({"clock": {"day_length": 120.0}}, "unknown parameter"),  # the clock is the behavior layer's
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
