"""behavior_node: one robot's controller (thesis chapters 4-5) as a ROS 2 node.

Runs in the robot's namespace (``robot_<i>``).  It subscribes only what a real
robot has -- its own sensor topics (``ir``, ``switches``, ``position``) and the
radio packets it receives (``radio/rx``) -- and publishes the velocity and
gripper commands and its radio transmissions.  For the learner it publishes
the condition vector, the reinforcement events and what the progress
estimators need; in the ``learned`` task it executes the behavior its
learner selects (``selected_behavior``).

All behavior logic is :class:`nerd_herd_ros.behaviors.controller.Controller`
with one row (this robot); this file only converts messages.

A control tick runs when both ``ir`` and ``switches`` have arrived since the
previous tick (the simulator publishes them once per tick; a driver may publish
them at its own rate); the command carries the newest sensor stamp, which is
what the simulator's lockstep mode waits for.  Sensor data older than
``sensor_timeout`` stops the robot until data returns.
"""

from __future__ import annotations

import argparse
import math
import re
import sys

import numpy as np
from geometry_msgs.msg import PoseWithCovarianceStamped, TwistStamped
from rclpy.node import Node
from rclpy.qos import QoSDurabilityPolicy, QoSProfile, QoSReliabilityPolicy, qos_profile_sensor_data
from sensor_msgs.msg import LaserScan
from std_msgs.msg import Bool, Float32MultiArray, String, UInt8MultiArray

from nerd_herd_ros import rng as rngmod
from nerd_herd_ros import topics
from nerd_herd_ros.behaviors.controller import TASKS, make_controller
from nerd_herd_ros.behaviors.params import BehaviorParams
from nerd_herd_ros.contract import Observation
from nerd_herd_ros.params import ConfigError, leaf_specs
from nerd_herd_ros.radio import PACKET_LEN, split_payload
from nerd_herd_ros.ros import convert
from nerd_herd_ros.ros import learning_convert as lc
from nerd_herd_ros.ros.params import declare, declare_value, read, warn_undeclared
from nerd_herd_ros.ros.run import run_node, user_args
from nerd_herd_ros.ros.simclock import guard_sim_clock
from nerd_herd_ros.ros.stamps import seconds_reader, to_seconds, to_time

COMMAND_QOS = QoSProfile(depth=10, reliability=QoSReliabilityPolicy.RELIABLE)
LATCHED_QOS = QoSProfile(depth=1, reliability=QoSReliabilityPolicy.RELIABLE,
                         durability=QoSDurabilityPolicy.TRANSIENT_LOCAL)
_NS_ID = re.compile(r"robot_(\d+)$")
#: Sensor stamps this far (s) behind the last tick are a clock jump, not a re-sent or late message.
CLOCK_JUMP = 1.0

#: radio/rx messages kept for the next control tick; while no tick runs (sensors silent) older ones are dropped.
RX_BACKLOG = 1000
#: This many sensor pairs in a row with a stamp answered already: the driver does not stamp its ticks anew.
REPEATS_TO_WARN = 5


def robot_id_from_namespace(namespace: str) -> int | None:
    """``/robot_7`` -> 7; ``None`` if the namespace is not a robot's."""
    m = _NS_ID.search(namespace.rstrip("/"))
    return int(m.group(1)) if m else None


#: The node-level parameters besides BehaviorParams' fields (test_params checks them against the node).
NODE_PARAMETERS = ("task", "robot_id", "seed", "sensor_timeout", "progress_period")


class BehaviorNode(Node):
    def __init__(self, **kwargs: object) -> None:
        super().__init__("behavior_node", **kwargs)  # type: ignore[arg-type]
        self.clock_guard = guard_sim_clock(self)  # a negative /clock time is dropped, not fatal
        declare(self, BehaviorParams)
        self.task = declare_value(self, "task", "safe_wander", f"The compound behavior to run: {', '.join(TASKS)}.",
                                  choices=tuple(TASKS))
        rid = declare_value(self, "robot_id", -1, "Radio id of this robot; -1: from the namespace robot_<i>.",
                            low=-1, high=65535)
        if rid < 0:
            found = robot_id_from_namespace(self.get_namespace())
            if found is None:
                raise ConfigError(f"robot_id: not set and namespace {self.get_namespace()!r} is not robot_<i>")
            rid = found
        self.robot_id = rid
        seed = declare_value(self, "seed", 0, "Seed of the run (this robot's streams derive from it).",
                             low=0, high=2**62)
        self.sensor_timeout: float = declare_value(
            self, "sensor_timeout", 0.5, "Stop the robot when ir/switches are older than this, sim seconds.",
            low=0.01, high=60.0)
        self.progress_period: float = declare_value(
            self, "progress_period", 0.5, "Period of the progress message for the learner, sim seconds.",
            low=0.05, high=60.0)
        self.params = read(self, BehaviorParams)
        self._rng = rngmod.robot_stream(seed, "controllers", rid)
        try:
            self.ctrl = make_controller(self.task, 1, [rid], self.params, self._rng)
        except ValueError as exc:
            raise ConfigError(f"robot_id: {exc}") from exc
        self._selected: int | None = None  # the learner's last selection (learned task), kept over a restart
        self.clock_jumps = 0
        self.repeated_stamps = 0  # sensor pairs not answered: their stamp was answered already (or is late)
        self.repeats_in_row = 0  # of them since the last answered pair
        self.last_repeat_time = -math.inf  # when the last of them arrived (node clock)
        self.warned_frame = False  # a position in another frame than the arena's was reported
        self._switches_of_dropped_scan = False  # the next switches message belongs to a dropped ir scan
        self.unpaired_switches = 0  # switches messages dropped with their tick's scan
        self._scan_of_dropped_switches = False  # the next ir scan belongs to dropped switches (switches first)
        self.unpaired_scans = 0  # ir scans dropped with their tick's switches

        self.pub_cmd = self.create_publisher(TwistStamped, topics.CMD_VEL, COMMAND_QOS)
        self.pub_grip = self.create_publisher(Bool, topics.GRIPPER, COMMAND_QOS)
        self.pub_tx = self.create_publisher(UInt8MultiArray, topics.RADIO_TX, COMMAND_QOS)
        self.pub_behavior = self.create_publisher(String, topics.BEHAVIOR, LATCHED_QOS)
        self.pub_conditions = self.create_publisher(UInt8MultiArray, topics.CONDITIONS, COMMAND_QOS)
        self.pub_events = self.create_publisher(String, topics.EVENTS, COMMAND_QOS)
        self.pub_progress = self.create_publisher(Float32MultiArray, topics.PROGRESS, COMMAND_QOS)
        sensor = qos_profile_sensor_data
        self.sub_ir = self.create_subscription(LaserScan, topics.IR, self._on_ir, sensor)
        self.sub_sw = self.create_subscription(UInt8MultiArray, topics.SWITCHES, self._on_switches, sensor)
        self.sub_pose = self.create_subscription(PoseWithCovarianceStamped, topics.POSITION, self._on_pose, sensor)
        self.sub_rx = self.create_subscription(UInt8MultiArray, topics.RADIO_RX, self._on_rx, sensor)
        self.sub_sel = self.create_subscription(String, topics.SELECTED_BEHAVIOR, self._on_selected, LATCHED_QOS) \
            if self.task == "learned" else None

        self.ir: np.ndarray | None = None
        self.switches: np.ndarray | None = None
        self.ir_stamp = -math.inf
        self.pose = np.full((1, 3), np.nan)
        self.pose_t = np.full(1, np.nan)
        self.fresh_ir = self.fresh_sw = False
        self.last_tick = -math.inf
        self.last_sensor_time = -math.inf
        self.stopped_stale = False
        self.rejected = {"ir": 0, "switches": 0, "position": 0, "radio": 0, "radio_backlog": 0, "selected": 0}
        self.ticks = 0
        self._packets_before = (0, 0)  # radio packets accepted, rejected by controllers replaced after clock jumps
        self._fresh_state()
        self._now = seconds_reader(self.get_clock())
        self.watch = self.create_timer(0.1, self._check_stale)
        self.ignored_parameters = warn_undeclared(self)
        self.get_logger().info(f"robot {rid}: task {self.task}")

    # -- inputs ---------------------------------------------------------------------------------------
    def _reject(self, what: str, exc: Exception) -> None:
        self.rejected[what] += 1
        self.get_logger().warning(f"{what}: message dropped ({exc}); {self.rejected[what]} dropped so far",
                                  throttle_duration_sec=5.0)

    def _on_ir(self, msg: LaserScan) -> None:
        try:
            self.ir = convert.ir_from_scan(msg)[None, :]
        except ValueError as exc:
            self._reject("ir", exc)
            # The tick's switches must not pair with the next tick's scan: drop them if they came first,
            # else the next switches message (a driver publishes a tick's switches after its ir).
            self._switches_of_dropped_scan = not self.fresh_sw
            self._scan_of_dropped_switches = False  # if it was awaited, this is it
            self.fresh_ir = self.fresh_sw = False
            return
        self._switches_of_dropped_scan = False
        if self._scan_of_dropped_switches:  # this tick's switches were dropped: so is its scan
            self._scan_of_dropped_switches = False
            self.unpaired_scans += 1
            return
        self.ir_stamp = to_seconds(msg.header.stamp)
        self.ir_stamp_msg = msg.header.stamp  # echoed exactly in cmd_vel (a float loses ns at wall-clock times)
        self.fresh_ir = True
        self._maybe_tick()

    def _on_switches(self, msg: UInt8MultiArray) -> None:
        if self._switches_of_dropped_scan:  # this tick's scan was dropped: so are its switches
            self._switches_of_dropped_scan = False
            self.unpaired_switches += 1
            return
        try:
            self.switches = convert.switches_from_msg(msg)[None, :]
        except ValueError as exc:
            self._reject("switches", exc)
            # That tick's scan must not pair with the next tick's switches: drop it if it came first, else
            # the next scan (from a driver that publishes switches first).
            self._scan_of_dropped_switches = not self.fresh_ir
            self.fresh_ir = self.fresh_sw = False
            return
        self._scan_of_dropped_switches = False
        self.fresh_sw = True
        self._maybe_tick()

    def _on_pose(self, msg: PoseWithCovarianceStamped) -> None:
        pose = convert.pose_from_msg(msg)
        if not np.all(np.isfinite(pose)):
            self._reject("position", ValueError(f"non-finite pose {pose.tolist()}"))
            return
        q = msg.pose.pose.orientation
        if (q.x, q.y, q.z, q.w) == (0.0, 0.0, 0.0, 0.0):  # no heading (adapter_node drops these too)
            self._reject("position", ValueError("zero quaternion: the pose has no orientation"))
            return
        if msg.header.frame_id != topics.ARENA_FRAME and not self.warned_frame:
            self.warned_frame = True
            self.get_logger().warning(f"position arrives in frame {msg.header.frame_id!r}, not the contract's "
                                      f"{topics.ARENA_FRAME!r} (origin at the arena's lower-left corner): read as "
                                      "arena coordinates all the same (said once)")
        self.pose[0] = pose
        self.pose_t[0] = to_seconds(msg.header.stamp)
        self.pose_new = True

    def _on_rx(self, msg: UInt8MultiArray) -> None:
        packets, extra = split_payload(bytes(msg.data))
        if extra:
            self._reject("radio", ValueError(f"{extra} trailing bytes (packets are {PACKET_LEN} bytes)"))
        if packets.shape[0]:
            if len(self.rx) >= RX_BACKLOG:
                old = self.rx.pop(0)
                self._reject("radio_backlog", ValueError(f"{old.shape[0]} packets older than the last "
                                                         f"{RX_BACKLOG} radio messages, no control tick since"))
            self.rx.append(packets)

    def _on_selected(self, msg: String) -> None:
        try:
            behavior = lc.behavior_from_msg(msg)
        except ValueError as exc:
            self._reject("selected", exc)
            return
        self._selected = behavior
        self.ctrl.select(np.array([behavior]))

    # -- the control tick -----------------------------------------------------------------------------
    def _maybe_tick(self) -> None:
        if not (self.fresh_ir and self.fresh_sw) or self.ir is None or self.switches is None:
            return
        self.fresh_ir = self.fresh_sw = False
        stamp = self.ir_stamp
        if stamp <= self.last_tick:
            if stamp > self.last_tick - CLOCK_JUMP:
                self.repeated_stamps += 1  # the simulator re-sent a tick we answered already (or a late one came)
                self.repeats_in_row += 1
                self.last_repeat_time = self._now()
                if self.repeats_in_row >= REPEATS_TO_WARN:
                    self.get_logger().warning(
                        f"{self.repeats_in_row} sensor pairs in a row stamped {stamp:.3f} s or earlier, a tick "
                        f"answered already (the last at {self.last_tick:.3f} s): ignored. A driver must stamp each "
                        "tick's ir with its own, increasing sensor time", throttle_duration_sec=5.0)
                return
            self._restart_after_clock_jump(stamp)
        self.last_tick = stamp
        self.repeats_in_row = 0
        self.last_sensor_time = self._now()
        if self.stopped_stale:
            self.get_logger().info("sensor data is back: resuming")
            self.stopped_stale = False
        sw = self.switches[0]
        packets = np.concatenate(self.rx) if self.rx else np.empty((0, PACKET_LEN), dtype=np.uint8)
        self.rx = []
        obs = Observation(
            t=stamp, ir=self.ir, bump=sw[None, 0:4], fork_tip=sw[None, 4:6], beam=sw[None, 6:8],
            ground=sw[None, 8:10], holding=sw[None, 10], pose=self.pose.copy(), pose_t=self.pose_t.copy(),
            pose_new=np.array([self.pose_new]), rx_robot=np.zeros(packets.shape[0], dtype=np.int64),
            rx_packets=packets)
        self.pose_new = False
        cmd = self.ctrl.step(obs)
        self.ticks += 1
        header_stamp = self.ir_stamp_msg
        self.pub_cmd.publish(convert.twist_stamped(header_stamp, "base_link", float(cmd.v[0]), float(cmd.w[0])))
        grip = bool(cmd.grip[0])
        if grip != self._grip_sent or self.ticks % 10 == 0:
            self.pub_grip.publish(Bool(data=grip))
            self._grip_sent = grip
        if cmd.tx[0]:
            self.pub_tx.publish(convert.bytes_msg(cmd.tx_packets[0].tobytes()))
        self._publish_introspection(stamp)

    def _restart_after_clock_jump(self, stamp: float) -> None:
        """Sensor time went backwards (a simulator restart, a looping bag, a driver's clock step).

        The controller's state (position fixes, the radio's neighbour table,
        the day/night clock) is stamped in the old time base, so it starts
        afresh in the new one, with the same parameters, its random stream
        continuing and the learner's last selection kept.
        """
        self.clock_jumps += 1
        self.get_logger().warning(
            f"sensor time went backwards from {self.last_tick:.3f} s to {stamp:.3f} s: restarting the controller "
            f"({self.clock_jumps} clock jumps so far)")
        accepted, rejected = self._packets()
        self._packets_before = (accepted, rejected)
        self.ctrl = make_controller(self.task, 1, [self.robot_id], self.params, self._rng)
        if self._selected is not None:
            self.ctrl.select(np.array([self._selected]))
        self._fresh_state()

    def _fresh_state(self) -> None:
        """What the node keeps in the controller's time base: set at start-up and after a clock jump."""
        self.pose[:] = np.nan  # after a jump, a fix stamped in the old time base would lie in the future
        self.pose_t[:] = np.nan
        self.pose_new = False
        self.rx: list[np.ndarray] = []
        self._last_progress = -math.inf
        self._behavior = ""
        self._conditions: int | None = None
        self._grip_sent: bool | None = None

    def _packets(self) -> tuple[int, int]:
        """Radio packets accepted and rejected since the node started (over every controller it ran)."""
        st = self.ctrl.state
        return (self._packets_before[0] + int(st.accepted_packets), self._packets_before[1] + int(st.rejected_packets))

    def _publish_introspection(self, t: float) -> None:
        name = self.ctrl.active_behavior[0]
        if name != self._behavior:
            self.pub_behavior.publish(String(data=name))
            self._behavior = name
        index = int(self.ctrl.learning_condition[0])
        periodic = t - self._last_progress >= self.progress_period - 1e-9
        if index != self._conditions or periodic:  # repeated for a learner that starts (or restarts) later
            self.pub_conditions.publish(lc.condition_msg(index))
            self._conditions = index
        for col in np.flatnonzero(self.ctrl.events[0]):
            self.pub_events.publish(lc.event_msg(int(col)))
        if periodic:
            home = float(self.ctrl.home_distance[0])
            intruder = float(self.ctrl.intruder_distance[0])
            self.pub_progress.publish(lc.progress_msg(home if math.isfinite(home) else math.inf,
                                                      intruder if math.isfinite(intruder) else math.inf))
            self._last_progress = t

    def _check_stale(self) -> None:
        now = self._now()
        if self.last_tick == -math.inf or self.stopped_stale:
            return
        if now < self.last_sensor_time - CLOCK_JUMP:  # the clock went backwards: count the silence from now
            self.last_sensor_time = now
        if now - self.last_sensor_time > self.sensor_timeout:
            self.stopped_stale = True
            repeating = self.repeats_in_row and now - self.last_repeat_time <= self.sensor_timeout
            why = (f"{self.repeats_in_row} sensor pairs arrived, every one stamped at or before the last answered "
                   f"tick ({self.last_tick:.3f} s)" if repeating else "no sensor data")
            self.get_logger().warning(f"no new sensor tick for {self.sensor_timeout} s ({why}): stopping")
            self.pub_cmd.publish(convert.twist_stamped(to_time(now), "base_link", 0.0, 0.0))

    def summary(self) -> str:
        accepted, rejected = self._packets()
        return (f"behavior_node robot_{self.robot_id}: {self.ticks} ticks, radio packets accepted "
                f"{accepted} rejected {rejected}, dropped messages {self.rejected}, "
                f"{self.repeated_stamps} sensor pairs with an answered stamp ignored, {self.unpaired_switches} "
                f"switches and {self.unpaired_scans} scans dropped with their pair, {self.clock_jumps} clock jumps"
                + (f", {self.clock_guard.rejected} /clock messages with a negative time dropped"
                   if self.clock_guard is not None and self.clock_guard.rejected else ""))


def parse_args(argv: list[str]) -> argparse.Namespace:
    lines = [f"  {s.name} (default {s.default!r})" for s in leaf_specs(BehaviorParams)]
    parser = argparse.ArgumentParser(
        prog="behavior_node",
        description="One robot's controller: sensors and radio in, velocity/gripper/radio commands out. "
        "Run it in the robot's namespace: --ros-args -r __ns:=/robot_0",
        epilog="ROS parameters: task, robot_id, seed, sensor_timeout, progress_period and the behavior "
        "parameters:\n" + "\n".join(lines),
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    return parser.parse_args(argv)


def main(args: list[str] | None = None) -> int:
    argv = sys.argv if args is None else args
    parse_args(user_args("behavior_node", argv))
    return run_node("behavior_node", argv, BehaviorNode)


if __name__ == "__main__":
    sys.exit(main())
