"""Names of the topic contract (nerd_herd_ros.topics)."""

from __future__ import annotations

import pytest

from nerd_herd_ros import topics


@pytest.mark.parametrize(("i", "topic", "absolute", "name"), [
    (0, "ir", False, "robot_0/ir"),
    (3, "cmd_vel", True, "/robot_3/cmd_vel"),  # as the ROS graph and the recorder name it
    (12, "radio/tx", True, "/robot_12/radio/tx"),
])
def test_robot_topic_names(i: int, topic: str, absolute: bool, name: str) -> None:
    assert topics.robot_topic(i, topic, absolute=absolute) == name


@pytest.mark.parametrize(("i", "topic"), [(-1, "ir"), (0, "/ir"), (0, "")])
def test_robot_topic_refuses_what_is_not_a_robot_topic(i: int, topic: str) -> None:
    with pytest.raises(ValueError):
        topics.robot_topic(i, topic)
