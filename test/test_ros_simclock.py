"""A /clock message with a negative time is dropped and counted by every node on sim time, over real DDS.

rclpy's TimeSource raised ValueError ("Seconds value must not be negative") out of the executor's spin:
behavior_node, learner_node and `nerd_herd record --use-sim-time` each died of one such message.
"""

from __future__ import annotations

import time
from pathlib import Path
from typing import Any

import pytest


def _behavior() -> Any:
    from rclpy.parameter import Parameter

    from behavior_node.node import BehaviorNode

    return BehaviorNode(namespace="robot_0", parameter_overrides=[Parameter("use_sim_time", value=True)])


def _learner() -> Any:
    from rclpy.parameter import Parameter

    from learner_node.node import LearnerNode

    return LearnerNode(namespace="robot_0", parameter_overrides=[Parameter("use_sim_time", value=True),
                                                                  Parameter("table_file", value="")])


def _recorder(tmp: Path) -> Any:
    from nerd_herd_ros.ros.recorder import Recorder

    rec = Recorder(None, tmp / "bag", use_sim_time=True, include=["/clock"])
    rec.start()
    return rec


class ClockDriver:
    """A /clock publisher and an executor spinning it with ``node``, connected."""

    def __init__(self, node: Any, name: str) -> None:
        from rclpy.executors import SingleThreadedExecutor
        from rclpy.node import Node
        from rosgraph_msgs.msg import Clock

        self.node, self.driver = node, Node(name)
        self.pub = self.driver.create_publisher(Clock, "/clock", 10)
        self.executor = SingleThreadedExecutor()
        for n in (node, self.driver):
            self.executor.add_node(n)
        deadline = time.monotonic() + 10.0
        while self.pub.get_subscription_count() == 0 and time.monotonic() < deadline:
            self.executor.spin_once(timeout_sec=0.05)

    def publish(self, sec: int, nanosec: int = 0) -> None:
        """Publish one clock message and spin half a second (rclpy's ValueError escaped here)."""
        from rosgraph_msgs.msg import Clock

        msg = Clock()
        msg.clock.sec, msg.clock.nanosec = sec, nanosec
        self.pub.publish(msg)
        end = time.monotonic() + 0.5
        while time.monotonic() < end:
            self.executor.spin_once(timeout_sec=0.05)

    def close(self, destroy_node: bool = True) -> None:
        for n in (self.node, self.driver):
            self.executor.remove_node(n)
        if destroy_node:
            self.node.destroy_node()
        self.driver.destroy_node()
        self.executor.shutdown()


@pytest.mark.parametrize("kind", ["behavior_node", "learner_node", "recorder"])
def test_a_negative_clock_time_is_dropped_and_counted(ros, tmp_path: Path, kind: str) -> None:
    from nerd_herd_ros.ros.simclock import SimClockGuard, guard_sim_clock

    rec = _recorder(tmp_path) if kind == "recorder" else None
    node = rec.node if rec is not None else (_behavior() if kind == "behavior_node" else _learner())
    guard = node._time_source._clock_sub.callback  # rclpy's TimeSource subscription
    assert isinstance(guard, SimClockGuard)  # installed by the node (or the recorder)
    assert guard_sim_clock(node) is guard  # once
    clock = ClockDriver(node, "clock_driver")
    try:
        clock.publish(7)
        clock.publish(-5, 3)
        assert guard.rejected == 1
        assert node.get_clock().now().nanoseconds == 7_000_000_000  # sim time keeps the last good value
        if kind == "behavior_node":
            assert "1 /clock messages with a negative time dropped" in node.summary()
        elif kind == "learner_node":
            assert "1 /clock (negative time)" in node.summary()
    finally:
        clock.close(destroy_node=rec is None)
        if rec is not None:
            rec.close()


@pytest.mark.parametrize("toggles", [("off", "on"), ("on",)], ids=["sim-time-off-and-on", "started-on-wall-time"])
def test_sim_time_turned_on_later_is_guarded_too(ros, toggles: tuple[str, ...]) -> None:
    """rclpy re-creates its /clock subscription with its own callback when use_sim_time becomes true again
    (ros2 param set): the guard installed on the first subscription was gone, and the ValueError back."""
    from rclpy.parameter import Parameter

    from nerd_herd_ros.ros.simclock import SimClockGuard

    node = _behavior() if toggles[0] == "off" else _wall_time_behavior()
    guard = node.clock_guard
    assert isinstance(guard, SimClockGuard)
    for state in toggles:
        node.set_parameters([Parameter("use_sim_time", value=state == "on")])
    assert node._time_source._clock_sub.callback is guard
    clock = ClockDriver(node, "clock_driver_toggle")
    try:
        clock.publish(-5)
        assert guard.rejected == 1
    finally:
        clock.close()


def _wall_time_behavior() -> Any:
    from behavior_node.node import BehaviorNode

    return BehaviorNode(namespace="robot_0")
