"""radio_relay: the robots' radio emulated over the network, with range-limited forwarding.

Real robots without the thesis's radio transceivers can still recognise kin
if something delivers every robot's broadcasts to the others.  This node is
the simplest such bridge, run once anywhere on the fleet's DDS domain (e.g. on
a base station over Wi-Fi): for robots ``robot_0 .. robot_<n-1>`` it
subscribes each ``radio/tx`` (one 9-byte packet, see
:mod:`nerd_herd_ros.radio`) and ``position`` (the arena-frame estimate the
adapter or any localisation publishes) and republishes every packet on the
``radio/rx`` of every *other* robot within ``range`` metres of the sender
(both positions known and no older than ``position_timeout`` seconds; ``range:
0`` forwards to everyone regardless).  Packets
of the wrong length are dropped and counted; packets are forwarded as they
are (the receivers check magic and CRC themselves, as with a real radio).

Start it with ``ros2 run nerd_herd_ros adapter_node --radio-relay --ros-args
-p robots:=5 -p range:=3.0`` (or ``python -m adapter_node.radio_relay``).
"""

from __future__ import annotations

import argparse
import math
import sys
from functools import partial
from typing import Any

import numpy as np
from geometry_msgs.msg import PoseWithCovarianceStamped
from rclpy.node import Node
from rclpy.qos import QoSProfile, QoSReliabilityPolicy, qos_profile_sensor_data
from std_msgs.msg import UInt8MultiArray

from nerd_herd_ros import topics
from nerd_herd_ros.radio import PACKET_LEN
from nerd_herd_ros.ros import convert
from nerd_herd_ros.ros.params import declare_value, warn_undeclared
from nerd_herd_ros.ros.run import run_node, user_args
from nerd_herd_ros.ros.simclock import guard_sim_clock

QOS = QoSProfile(depth=10, reliability=QoSReliabilityPolicy.RELIABLE)

PARAMETERS: dict[str, tuple[Any, str, float | None, float | None]] = {
    "robots": (5, "Number of robots: namespaces robot_0 .. robot_<n-1>.", 1, 10000),
    "range": (3.0, "Radio range, m: packets reach only robots this close to the sender; 0 = everyone.", 0.0, 1e6),
    "position_timeout": (5.0, "Seconds (node clock) after which a robot's last position no longer counts: it "
                         "then neither sends nor receives until a new one arrives, as with no position; 0 = "
                         "positions never expire.", 0.0, 1e6),
}


class RadioRelay(Node):
    def __init__(self, **kwargs: Any) -> None:
        super().__init__("radio_relay", **kwargs)
        self.clock_guard = guard_sim_clock(self)  # under use_sim_time: a negative /clock time is dropped
        values = {}
        for name, (default, description, low, high) in PARAMETERS.items():
            values[name] = declare_value(self, name, default, description, low=low, high=high)
        self.n = int(values["robots"])
        self.range = float(values["range"])
        self.position_timeout = float(values["position_timeout"])
        self.xy = np.full((self.n, 2), np.nan)
        self.fix_t = np.full(self.n, -np.inf)  # node-clock seconds of each robot's last position
        self.pub_rx = [self.create_publisher(UInt8MultiArray, topics.robot_topic(i, topics.RADIO_RX), QOS)
                       for i in range(self.n)]
        for i in range(self.n):
            self.create_subscription(UInt8MultiArray, topics.robot_topic(i, topics.RADIO_TX), partial(self._on_tx, i),
                                     QOS)
            self.create_subscription(PoseWithCovarianceStamped, topics.robot_topic(i, topics.POSITION),
                                     partial(self._on_pose, i), qos_profile_sensor_data)
        self.forwarded = 0
        self.out_of_range = 0
        self.rejected = 0
        self.ignored_parameters = warn_undeclared(self)
        self.get_logger().info(f"relaying radio/tx -> radio/rx for {self.n} robots, range "
                               f"{self.range if self.range > 0 else 'unlimited'} m")

    def _on_pose(self, i: int, msg: PoseWithCovarianceStamped) -> None:
        p = msg.pose.pose.position
        if math.isfinite(p.x) and math.isfinite(p.y):
            self.xy[i] = (p.x, p.y)
            self.fix_t[i] = self._now()

    def _now(self) -> float:
        return self.get_clock().now().nanoseconds * 1e-9

    def receivers(self, sender: int, now: float | None = None) -> np.ndarray:
        """Robots that hear ``sender`` at node-clock time ``now`` (default: the clock's now)."""
        others = np.arange(self.n) != sender
        if self.range <= 0:
            return np.flatnonzero(others)
        xy = self.xy
        if self.position_timeout > 0:  # a stale position is no position (a clock that went back: still fresh)
            age = (self._now() if now is None else now) - self.fix_t
            xy = np.where((age <= self.position_timeout)[:, None], xy, np.nan)
        d = np.linalg.norm(xy - xy[sender], axis=1)  # nan where a position is unknown or stale
        with np.errstate(invalid="ignore"):
            return np.flatnonzero(others & (d <= self.range))

    def _on_tx(self, i: int, msg: UInt8MultiArray) -> None:
        data = bytes(msg.data)
        if len(data) != PACKET_LEN:
            self.rejected += 1
            self.get_logger().warning(f"robot_{i}: radio/tx of {len(data)} bytes dropped (expected {PACKET_LEN}); "
                                      f"{self.rejected} dropped so far", throttle_duration_sec=5.0)
            return
        to = self.receivers(i)
        self.out_of_range += self.n - 1 - len(to)
        for j in to:
            self.pub_rx[j].publish(convert.bytes_msg(data))
        self.forwarded += len(to)

    def summary(self) -> str:
        return (f"radio_relay: {self.forwarded} copies forwarded, {self.out_of_range} not delivered (out of range "
                f"or position unknown), {self.rejected} malformed packets dropped")


def main(args: list[str] | None = None) -> int:
    argv = sys.argv if args is None else args
    argparse.ArgumentParser(
        prog="adapter_node --radio-relay",
        description="Forward every robot's radio/tx packet to the radio/rx of the other robots within range.",
        epilog="ROS parameters:\n" + "\n".join(f"  {k} (default {v[0]!r}): {v[1]}" for k, v in PARAMETERS.items()),
        formatter_class=argparse.RawDescriptionHelpFormatter,
    ).parse_args(user_args("radio_relay", argv))
    return run_node("radio_relay", argv, RadioRelay)


if __name__ == "__main__":
    sys.exit(main())
