"""sim_node + behavior_node + learner_node over DDS: reinforcement changes the selection and the table."""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np


def _params(d: dict[str, object]):
    from rclpy.parameter import Parameter

    return [Parameter(k, value=v) for k, v in d.items()]


def test_events_reinforce_and_change_the_selected_behavior(ros, tmp_path: Path) -> None:
    from rclpy.experimental.events_executor import EventsExecutor
    from rclpy.node import Node
    from rclpy.qos import QoSDurabilityPolicy, QoSProfile, QoSReliabilityPolicy
    from std_msgs.msg import Float32MultiArray, String

    from behavior_node.node import BehaviorNode
    from learner_node.node import LearnerNode
    from nerd_herd_ros.ros.learning_convert import table_from_msg
    from sim_node.node import SimNode

    latched = QoSProfile(depth=1, reliability=QoSReliabilityPolicy.RELIABLE,
                         durability=QoSDurabilityPolicy.TRANSIENT_LOCAL)
    executor = EventsExecutor()
    # A short day so that the robot falls asleep and wakes up (events E_gw / E_bw) within the test.
    sim = SimNode(parameter_overrides=_params({"robots.count": 1, "duration": 30.0, "pucks.count": 0, "seed": 1}))
    behavior = BehaviorNode(namespace="robot_0", parameter_overrides=_params(
        {"task": "learned", "use_sim_time": True, "clock.day_length": 6.0, "clock.night_length": 3.0}))
    learner = LearnerNode(namespace="robot_0", parameter_overrides=_params(
        {"use_sim_time": True, "table_file": str(tmp_path / "table.json"), "strategy": "heterogeneous"}))
    probe = Node("learning_probe")
    selected: list[str] = []
    tables: list[np.ndarray] = []
    events: list[str] = []
    probe.create_subscription(String, "/robot_0/selected_behavior", lambda m: selected.append(m.data), latched)
    probe.create_subscription(Float32MultiArray, "/robot_0/learner/table",
                              lambda m: tables.append(table_from_msg(m)), latched)
    probe.create_subscription(String, "/robot_0/events", lambda m: events.append(m.data), 10)
    nodes = [sim, behavior, learner, probe]
    for node in nodes:
        executor.add_node(node)
    try:
        end = time.monotonic() + 90.0
        while not sim.done and time.monotonic() < end:
            executor.spin_once(timeout_sec=0.05)
        # Let the last table and selection arrive.
        settle = time.monotonic() + 1.0
        while time.monotonic() < settle:
            executor.spin_once(timeout_sec=0.05)
    finally:
        for node in nodes:
            executor.remove_node(node)
            node.destroy_node()
        executor.shutdown()
    assert sim.done, f"only {sim.sim.t:.1f} s simulated"
    assert "woke_up_at_home" in events or "woke_up_away" in events, events
    assert len(set(selected)) >= 2, selected  # the selection changed
    assert tables, "no table published"
    assert not np.allclose(tables[-1], 50.0), "the table was not reinforced"
    assert np.allclose(tables[0], 50.0) or len(tables) > 1
