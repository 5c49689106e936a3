"""Real robots on the same topics: behavior_node driven by a scripted fake robot driver, no simulator.

The fake driver stands where a robot's own driver (or adapter_node) would be:
in the robot's namespace it publishes ``ir``, ``switches`` (10 Hz, stamped
with its own wall clock) and ``position`` (2 Hz), delivers a neighbour's
radio packets on ``radio/rx``, and moves a kinematic robot with the
``cmd_vel`` it receives.  Its world is one scripted obstacle: the IR on one
side sees something 0.1 m away until the robot has turned 0.4 rad away from
it.  No sim_node and no /clock are in the graph.
"""

from __future__ import annotations

import math
import time

import numpy as np
import pytest


def _params(d: dict[str, object]):
    from rclpy.parameter import Parameter

    return [Parameter(k, value=v) for k, v in d.items()]


@pytest.fixture()
def executor(ros):
    from rclpy.executors import SingleThreadedExecutor

    ex = SingleThreadedExecutor()
    yield ex
    for node in list(ex.get_nodes()):
        ex.remove_node(node)
        node.destroy_node()
    ex.shutdown()


def _make_driver(ns: str, side: str, neighbour: tuple[int, float, float] | None = None):
    """A fake robot driver in ``ns`` with an obstacle on ``side`` ('left' or 'right')."""
    from geometry_msgs.msg import TwistStamped
    from rclpy.node import Node
    from std_msgs.msg import UInt8MultiArray

    from nerd_herd_ros import radio, topics
    from nerd_herd_ros.ros import convert
    from nerd_herd_ros.ros.stamps import to_seconds

    class FakeDriver(Node):
        def __init__(self) -> None:
            super().__init__("fake_driver", namespace=ns)
            self.side = side
            self.pose = np.array([2.0, 2.0, 0.0])
            self.v = self.w = 0.0
            self.sent: dict[tuple[int, int], bool] = {}  # sensor stamp -> obstacle seen then
            self.commands: list[tuple[tuple[int, int], float, float]] = []
            self.tx: list[bytes] = []
            self.cleared_at: float | None = None
            self.ticks = 0
            self.pub_ir = self.create_publisher(convert.LaserScan, topics.IR, 10)
            self.pub_sw = self.create_publisher(UInt8MultiArray, topics.SWITCHES, 10)
            self.pub_pose = self.create_publisher(convert.PoseWithCovarianceStamped, topics.POSITION, 10)
            self.pub_rx = self.create_publisher(UInt8MultiArray, topics.RADIO_RX, 10)
            self.create_subscription(TwistStamped, topics.CMD_VEL, self._on_cmd, 10)
            self.create_subscription(UInt8MultiArray, topics.RADIO_TX, lambda m: self.tx.append(bytes(m.data)), 10)
            self.neighbour = neighbour
            self.timer = self.create_timer(0.1, self._tick)

        def obstacle(self) -> bool:
            turned = self.pose[2]  # CCW positive; away from a left obstacle is negative
            return turned > -0.4 if self.side == "left" else turned < 0.4

        def answered(self, stamp) -> tuple[int, int] | None:
            """The sensor stamp a command's stamp echoes, or None.

            behavior_node echoes the ir message's stamp itself, so even a wall-clock stamp (about 1.8e9 s)
            comes back to the nanosecond.
            """
            key = (stamp.sec, stamp.nanosec)
            return key if key in self.sent else None

        def _on_cmd(self, msg: TwistStamped) -> None:
            key = self.answered(msg.header.stamp)
            self.commands.append((key, msg.twist.linear.x, msg.twist.angular.z))
            self.v, self.w = msg.twist.linear.x, msg.twist.angular.z

        def _tick(self) -> None:
            dt = 0.1
            th = self.pose[2] + self.w * dt
            self.pose += [self.v * math.cos(th) * dt, self.v * math.sin(th) * dt, self.w * dt]
            stamp = self.get_clock().now().to_msg()
            seen = self.obstacle()
            if not seen and self.cleared_at is None:
                self.cleared_at = to_seconds(stamp)
            ir = np.array([np.inf, np.inf])  # contract order [left, right]
            ir[0 if self.side == "left" else 1] = 0.1 if seen else np.inf
            if self.ticks % 5 == 0:
                self.pub_pose.publish(convert.pose_msg(stamp, "arena", self.pose, 0.05, 0.05))
                if self.neighbour is not None:
                    rid, dx, dy = self.neighbour
                    packet = radio.encode([rid], [self.pose[:2] + (dx, dy)], [0])
                    self.pub_rx.publish(convert.bytes_msg(packet.tobytes()))
            self.sent[(stamp.sec, stamp.nanosec)] = seen
            self.pub_ir.publish(convert.ir_scan(stamp, "base_link", ir, 0.26, 0.30))
            row = np.zeros(11, dtype=np.uint8)
            row[8:10] = 1  # the floor is there
            self.pub_sw.publish(convert.switches_msg(row))
            self.ticks += 1

    return FakeDriver()


def test_behavior_node_drives_a_fake_robot_without_the_simulator(ros, executor) -> None:
    from rclpy.node import Node

    from behavior_node.node import BehaviorNode
    from nerd_herd_ros import radio

    drivers, behaviors = [], []
    for i, side in enumerate(("left", "right")):
        drv = _make_driver(f"robot_{i}", side, neighbour=(5, 2.0, 0.0) if i == 0 else None)
        # A generous sensor_timeout: a test process stalled on a loaded machine is not a sensor outage.
        beh = BehaviorNode(namespace=f"robot_{i}",
                           parameter_overrides=_params({"task": "safe_wander", "sensor_timeout": 2.0}))
        executor.add_node(drv)
        executor.add_node(beh)
        drivers.append(drv)
        behaviors.append(beh)
    watcher = Node("graph_watcher")
    executor.add_node(watcher)

    start = time.monotonic()
    end = start + 12.0
    while time.monotonic() < end:
        executor.spin_once(timeout_sec=0.02)
        done = all(d.cleared_at is not None and d.tx and
                   sum(1 for s, v, _ in d.commands if not d.sent.get(s, True) and v > 0) >= 3 for d in drivers)
        if done and behaviors[0].ctrl.state.accepted_packets >= 1 and time.monotonic() - start > 2.5:
            break

    assert "sim_node" not in watcher.get_node_names()
    assert watcher.count_publishers("/clock") == 0

    for drv, beh, turn_sign in zip(drivers, behaviors, (-1.0, 1.0), strict=True):
        cmds = drv.commands
        assert len(cmds) >= 10, f"{drv.get_namespace()}: only {len(cmds)} commands"
        # Every command answers a sensor stamp the driver published (nothing else clocks the controller).
        assert all(s is not None for s, _, _ in cmds), "a cmd_vel stamp that no sensor message had"
        assert len({s for s, _, _ in cmds}) == len(cmds), "two commands answered the same sensor message"
        # While the obstacle was seen, the robot turned away from it, never toward it ...
        while_seen = [(v, w) for s, v, w in cmds if drv.sent[s]]
        assert while_seen and all(w * turn_sign >= 0 for _, w in while_seen), while_seen[:10]
        assert any(w * turn_sign > 0 for _, w in while_seen)
        # ... until it had turned far enough to clear it, and then wandered on forward.
        assert drv.cleared_at is not None, f"{drv.get_namespace()} never turned away: heading {drv.pose[2]:.2f}"
        assert drv.pose[2] * turn_sign >= 0.4
        assert sum(1 for s, v, _ in cmds if not drv.sent[s] and v > 0) >= 3
        assert beh.ticks >= len(cmds) - 1
        # Its radio broadcasts carry its id and the position the driver reported.
        assert drv.tx, f"{drv.get_namespace()}: no radio/tx"
        pkt = radio.decode(np.frombuffer(drv.tx[-1], dtype=np.uint8).reshape(1, -1))
        assert pkt.valid[0] and pkt.ids[0] == beh.robot_id
        assert np.linalg.norm(pkt.xy[0] - drv.pose[:2]) < 0.5
    # The neighbour's packets from the fake radio were accepted (kin recognition needs nothing else).
    assert behaviors[0].ctrl.state.accepted_packets >= 1
    assert behaviors[0].rejected["radio"] == 0



def test_learner_and_behavior_nodes_on_a_fake_robot(ros, executor) -> None:
    """task learned: learner_node selects a behavior, behavior_node runs it on the fake robot's sensors."""
    learner_mod = pytest.importorskip("learner_node.node")
    from rclpy.node import Node
    from rclpy.qos import QoSDurabilityPolicy, QoSProfile, QoSReliabilityPolicy
    from std_msgs.msg import Float32MultiArray, String, UInt8MultiArray

    from behavior_node.node import BehaviorNode

    drv = _make_driver("robot_3", "left")
    beh = BehaviorNode(namespace="robot_3",
                       parameter_overrides=_params({"task": "learned", "sensor_timeout": 2.0}))
    learner = learner_mod.LearnerNode(namespace="robot_3", parameter_overrides=_params({"table_file": ""}))
    watcher = Node("learner_watcher")
    latched = QoSProfile(depth=1, reliability=QoSReliabilityPolicy.RELIABLE,
                         durability=QoSDurabilityPolicy.TRANSIENT_LOCAL)
    selected: list[str] = []
    tables: list[Float32MultiArray] = []
    conditions: list[bytes] = []
    watcher.create_subscription(String, "/robot_3/selected_behavior", lambda m: selected.append(m.data), latched)
    watcher.create_subscription(Float32MultiArray, "/robot_3/learner/table", tables.append, latched)
    watcher.create_subscription(UInt8MultiArray, "/robot_3/conditions", lambda m: conditions.append(bytes(m.data)),
                                10)
    for node in (drv, beh, learner, watcher):
        executor.add_node(node)
    start = time.monotonic()
    while time.monotonic() - start < 10.0:
        executor.spin_once(timeout_sec=0.02)
        if selected and tables and len(drv.commands) >= 20:
            break
    assert "sim_node" not in watcher.get_node_names()
    assert conditions, "behavior_node published no conditions for the learner"
    assert selected, "learner_node selected no behavior"
    assert set(selected) <= {"safe_wandering", "homing", "dispersion", "resting"}
    assert tables and len(tables[-1].data) == 64
    assert len(drv.commands) >= 20
    assert all(s is not None for s, _, _ in drv.commands)
    assert all(math.isfinite(v) and math.isfinite(w) for _, v, w in drv.commands)
