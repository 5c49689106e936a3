"""sim_node: the simulator as a ROS 2 node, emulating every robot's hardware.

For each robot ``robot_<i>`` it publishes the emulated sensors (``ir``,
``switches``, ``position``, ``radio/rx``) and subscribes the actuators
(``cmd_vel``, ``gripper``, ``radio/tx``); it is the radio medium between the
robots; it publishes ``/clock`` so the fleet runs on simulation time, and the
ground truth for recording and visualisation only.  All simulation logic lives
in :class:`nerd_herd_ros.sim.simulator.Simulator`; this file converts messages.

Modes: ``lockstep`` (default) waits, bounded by ``lockstep_timeout``, for every
live robot's command answering the latest sensor stamp before stepping, so a
run is reproducible and as fast as the nodes allow; ``free`` steps on a wall
timer at ``real_time_factor``.
"""

from __future__ import annotations

import argparse
import math
import sys
import time
from functools import partial

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from geometry_msgs.msg import Pose, PoseArray, TwistStamped
from rclpy.node import Node
from rclpy.qos import QoSDurabilityPolicy, QoSProfile, QoSReliabilityPolicy
from rclpy.task import Future
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import LaserScan
from std_msgs.msg import Bool, UInt8MultiArray
from visualization_msgs.msg import MarkerArray

from nerd_herd_ros import topics
from nerd_herd_ros.contract import Command, Observation
from nerd_herd_ros.params import leaf_specs
from nerd_herd_ros.radio import PACKET_LEN
from nerd_herd_ros.ros import convert, markers
from nerd_herd_ros.ros.params import declare, declare_value, read, warn_undeclared
from nerd_herd_ros.ros.run import run_node, user_args
from nerd_herd_ros.ros.simclock import guard_sim_clock
from nerd_herd_ros.ros.stamps import to_seconds, to_time
from nerd_herd_ros.sim.config import SimConfig
from nerd_herd_ros.sim.simulator import Simulator
from nerd_herd_ros.sim.watchdog import CommandWatchdog

FRAME = topics.ARENA_FRAME
SENSOR_PUB_QOS = QoSProfile(depth=10, reliability=QoSReliabilityPolicy.RELIABLE)
COMMAND_QOS = QoSProfile(depth=10, reliability=QoSReliabilityPolicy.RELIABLE)
# Reliable so that both best-effort (rclpy's TimeSource) and reliable subscribers match.
CLOCK_QOS = QoSProfile(depth=1, reliability=QoSReliabilityPolicy.RELIABLE)
LATCHED_QOS = QoSProfile(depth=1, reliability=QoSReliabilityPolicy.RELIABLE,
                         durability=QoSDurabilityPolicy.TRANSIENT_LOCAL)


class SimNode(Node):
    def __init__(self, **kwargs: object) -> None:
        super().__init__("sim_node", **kwargs)  # type: ignore[arg-type]
        self.clock_guard = guard_sim_clock(self)  # under use_sim_time: a negative /clock time is dropped
        declare(self, SimConfig)
        self.mode: str = declare_value(self, "mode", "lockstep", "lockstep: wait for every robot's command each "
                                       "tick; free: step on a wall-clock timer at real_time_factor.",
                                       choices=("lockstep", "free"))
        self.rtf: float = declare_value(self, "real_time_factor", 1.0, "free mode: simulated seconds per wall second.",
                                        low=0.01, high=10000.0)
        self.lockstep_timeout: float = declare_value(
            self, "lockstep_timeout", 0.5, "lockstep: longest wall-clock wait for the robots' commands, seconds.",
            low=0.001, high=60.0)
        self.startup_timeout: float = declare_value(
            self, "startup_timeout", 30.0, "lockstep: longest wall-clock wait for every robot's first command.",
            low=0.0, high=3600.0)
        self.duration: float = declare_value(self, "duration", 0.0, "Simulated seconds to run, 0 = until stopped.",
                                             low=0.0, high=1e9)
        self.gt_rate: float = declare_value(self, "ground_truth_rate", 2.0,
                                            "Rate of ground truth and marker messages, Hz.", low=0.01, high=100.0)
        self.ignored_parameters = warn_undeclared(self)
        self.cfg = read(self, SimConfig)
        self.sim = Simulator(self.cfg)
        obs = self.sim.reset(self.cfg.seed)  # fails on an unplaceable world before any topic is created
        self.n = self.sim.n
        self.dt = self.sim.dt
        self._make_interfaces()
        self.watchdog = CommandWatchdog(self.n, self.cfg.actuation.command_timeout)
        self.watchdog_stops = np.zeros(self.n, dtype=np.int64)
        self.cmd = Command.zeros(self.n, PACKET_LEN)
        self.answered = np.zeros(self.n, dtype=bool)
        self._n_answered = 0  # robots answered this tick (count of self.answered)
        self._n_live_at_tick = 0  # robots live (see _live) when the current tick's sensor data went out
        self.ever_heard = np.zeros(self.n, dtype=bool)
        self.rejected_packets = 0
        self.rejected_commands = 0  # cmd_vel messages with a non-finite speed or turn rate
        self.lockstep_timeouts = 0
        self.done = False
        #: Completed (with the simulated time) when ``duration`` is reached, for spin_until_future_complete.
        self.finished: Future = Future()
        self._gt_every = max(1, int(round(1.0 / (self.gt_rate * self.dt))))
        self._status_every = max(1, int(round(1.0 / self.dt)))
        self._last_clamped = 0
        self.started_wall = time.monotonic()
        self.static_markers = markers.arena_markers(self.cfg, FRAME)
        self._publish(obs)
        if self.mode == "free":
            self.timer = self.create_timer(self.dt / self.rtf, self._advance)
        else:
            self.timer = self.create_timer(min(self.lockstep_timeout / 5.0, 0.02), self._lockstep_check)
        self.get_logger().info(
            f"{self.n} robots, {self.sim.p} pucks, arena {self.cfg.arena.width} x {self.cfg.arena.height} m, "
            f"{self.mode} mode, tick {self.dt:.3f} s, seed {self.cfg.seed}")

    # -- interfaces ---------------------------------------------------------------------------------
    def _make_interfaces(self) -> None:
        rt = topics.robot_topic
        n = self.n
        self.pub_ir = [self.create_publisher(LaserScan, rt(i, topics.IR), SENSOR_PUB_QOS) for i in range(n)]
        self.pub_sw = [self.create_publisher(UInt8MultiArray, rt(i, topics.SWITCHES), SENSOR_PUB_QOS) for i in range(n)]
        self.pub_pose = [self.create_publisher(convert.PoseWithCovarianceStamped, rt(i, topics.POSITION),
                                               SENSOR_PUB_QOS) for i in range(n)]
        self.pub_rx = [self.create_publisher(UInt8MultiArray, rt(i, topics.RADIO_RX), SENSOR_PUB_QOS) for i in range(n)]
        self.sub_cmd = [self.create_subscription(TwistStamped, rt(i, topics.CMD_VEL), partial(self._on_cmd, i),
                                                 COMMAND_QOS) for i in range(n)]
        self.sub_grip = [self.create_subscription(Bool, rt(i, topics.GRIPPER), partial(self._on_grip, i),
                                                  COMMAND_QOS) for i in range(n)]
        self.sub_tx = [self.create_subscription(UInt8MultiArray, rt(i, topics.RADIO_TX), partial(self._on_tx, i),
                                                COMMAND_QOS) for i in range(n)]
        self.pub_clock = self.create_publisher(Clock, topics.CLOCK, CLOCK_QOS)
        self._frames = [topics.robot_topic(i, "base_link") for i in range(n)]
        self.pub_gt_poses = self.create_publisher(PoseArray, topics.GT_POSES, 10)
        self.pub_gt_pucks = self.create_publisher(PoseArray, topics.GT_PUCKS, 10)
        self.pub_status = self.create_publisher(DiagnosticArray, topics.GT_STATUS, 10)
        self.pub_markers = self.create_publisher(MarkerArray, topics.GT_MARKERS, LATCHED_QOS)

    # -- commands -----------------------------------------------------------------------------------
    def _on_cmd(self, i: int, msg: TwistStamped) -> None:
        v, w = msg.twist.linear.x, msg.twist.angular.z
        if not (math.isfinite(v) and math.isfinite(w)):  # counted once per message, and the robot stops
            self.rejected_commands += 1
            self.get_logger().warning(
                f"robot_{i}: cmd_vel ({v}, {w}) is not finite: stopped until the next valid command; "
                f"{self.rejected_commands} rejected so far", throttle_duration_sec=5.0)
            v = w = 0.0
        self.cmd.v[i] = v
        self.cmd.w[i] = w
        self.watchdog.feed(i, self.sim.t)
        self.ever_heard[i] = True
        if to_seconds(msg.header.stamp) >= self.sim.t - 1e-6 and not self.answered[i]:
            self.answered[i] = True
            self._n_answered += 1
        # Answered robots are live, and the live set only grows within a tick: while fewer robots answered than
        # were live when the tick began, not every live robot has, and the full check can wait.
        if self.mode == "lockstep" and self._n_answered >= self._n_live_at_tick and self._all_answered():
            self._advance()

    def _on_grip(self, i: int, msg: Bool) -> None:
        self.cmd.grip[i] = bool(msg.data)

    def _on_tx(self, i: int, msg: UInt8MultiArray) -> None:
        data = bytes(msg.data)
        if len(data) != PACKET_LEN:
            self.rejected_packets += 1
            self.get_logger().warning(
                f"robot_{i}: radio/tx payload of {len(data)} bytes rejected (expected {PACKET_LEN}); "
                f"{self.rejected_packets} rejected so far", throttle_duration_sec=5.0)
            return
        self.cmd.tx[i] = True
        self.cmd.tx_packets[i] = np.frombuffer(data, dtype=np.uint8)

    # -- stepping -----------------------------------------------------------------------------------
    def _live(self) -> np.ndarray:
        """Robots lockstep waits for: heard from, and not silent past the watchdog."""
        return self.ever_heard & ~self.watchdog.expired(self.sim.t)

    def _all_answered(self) -> bool:
        if not self.ever_heard.all() and time.monotonic() - self.started_wall < self.startup_timeout:
            return False
        live = self._live()
        return bool(live.any() and self.answered[live].all())

    def _lockstep_check(self) -> None:
        if self._all_answered():
            self._advance()
            return
        waited = time.monotonic() - self._published_wall
        starting = not self.ever_heard.all() and time.monotonic() - self.started_wall < self.startup_timeout
        if starting and time.monotonic() - self._republished_wall > 0.25:
            # Controllers that joined after this tick's sensor data went out missed it: send it again.
            self._publish_sensors(self._last_obs, np.flatnonzero(~self.ever_heard), radio=False)
            self._republished_wall = time.monotonic()
        if not starting and waited > self.lockstep_timeout:
            self.lockstep_timeouts += 1
            self._advance()

    def _advance(self) -> None:
        if self.done:
            return
        expired = self.watchdog.expired(self.sim.t)
        stopped, resumed = self.watchdog.transitions(self.sim.t)
        for i in stopped:
            self.get_logger().warning(f"robot_{i}: no command for {self.watchdog.timeout} s, stopped")
            self.watchdog_stops[i] += 1
        for i in resumed:
            if self.watchdog_stops[i]:
                self.get_logger().info(f"robot_{i}: commands resumed")
        cmd = Command(
            v=np.where(expired, 0.0, self.cmd.v),
            w=np.where(expired, 0.0, self.cmd.w),
            grip=self.cmd.grip.copy(),
            tx=self.cmd.tx.copy(),
            tx_packets=self.cmd.tx_packets.copy(),
        )
        self.cmd.tx[:] = False
        obs = self.sim.step(cmd)
        self._report_rejections()
        self.answered[:] = False
        self._n_answered = 0
        self._n_live_at_tick = int(np.count_nonzero(self._live()))
        self._publish(obs)
        if self.duration > 0 and self.sim.t >= self.duration - 1e-9:
            self.done = True
            self.finished.set_result(self.sim.t)

    def _report_rejections(self) -> None:
        """Log the simulator's clamping (counted per tick and robot); non-finite cmd_vel never reaches it."""
        clamped = self.sim.command_stats.clamped
        if clamped != self._last_clamped:
            self.get_logger().warning(f"commands: {clamped} robot-ticks clamped to the speed limits so far",
                                      throttle_duration_sec=5.0)
            self._last_clamped = clamped

    # -- publishing ---------------------------------------------------------------------------------
    def _publish(self, obs: Observation) -> None:
        stamp = to_time(obs.t)
        clock = Clock()
        clock.clock = stamp
        self.pub_clock.publish(clock)
        self._publish_sensors(obs, np.arange(self.n), radio=True)
        if self.sim.tick % self._gt_every == 0:
            self._publish_ground_truth(stamp)
        if self.sim.tick % self._status_every == 0:
            self._publish_status(stamp)
        self._last_obs = obs
        self._published_wall = time.monotonic()
        self._republished_wall = self._published_wall

    def _publish_sensors(self, obs: Observation, robots: np.ndarray, radio: bool) -> None:
        stamp = to_time(obs.t)
        sw = obs.switches()
        sw = np.concatenate([sw, obs.holding[:, None].astype(np.uint8)], axis=1)
        half = self.cfg.sensors.ir_half_angle
        rmax = self.sim.hw.ir_range.max(axis=1) if self.n else np.empty(0)
        rcfg = self.cfg.radio
        rx_order = np.argsort(obs.rx_robot, kind="stable")
        rx_robot, rx_packets = obs.rx_robot[rx_order], obs.rx_packets[rx_order]
        bounds = np.searchsorted(rx_robot, np.arange(self.n + 1))
        for i in robots:
            # Position and radio first, ir and switches last: a controller ticks on ir + switches.
            if radio:
                if obs.pose_new[i]:
                    self.pub_pose[i].publish(convert.pose_msg(to_time(obs.pose_t[i]), FRAME, obs.pose[i],
                                                              rcfg.position_noise, rcfg.heading_noise))
                lo, hi = bounds[i], bounds[i + 1]
                if hi > lo:
                    self.pub_rx[i].publish(convert.bytes_msg(rx_packets[lo:hi].tobytes()))
            self.pub_ir[i].publish(convert.ir_scan(stamp, self._frames[i], obs.ir[i], half, rmax[i]))
            self.pub_sw[i].publish(convert.switches_msg(sw[i]))

    def _publish_ground_truth(self, stamp: object) -> None:
        gt = self.sim.ground_truth()
        poses = PoseArray()
        poses.header.stamp = stamp
        poses.header.frame_id = FRAME
        poses.poses = [_pose(x, y, th) for x, y, th in gt.poses]
        self.pub_gt_poses.publish(poses)
        pucks = PoseArray()
        pucks.header = poses.header
        pucks.poses = [_pose(x, y, 0.0, z=float(c + 1) if c >= 0 else 0.0) for (x, y), c in
                       zip(gt.puck_xy, gt.puck_carrier, strict=True)]
        self.pub_gt_pucks.publish(pucks)
        self.pub_markers.publish(markers.world_markers(self.static_markers, self.sim.geom, gt, FRAME, stamp))

    def _publish_status(self, stamp: object) -> None:
        gt = self.sim.ground_truth()
        med = self.sim.medium
        st = self.sim.command_stats
        values = {
            "sim_time": f"{gt.t:.3f}",
            "pucks_delivered": str(int(gt.delivered.sum())),
            "pucks_in_home": str(int(gt.puck_in_home.sum())),
            "delivered_per_robot": ",".join(str(int(d)) for d in gt.delivered),
            "robot_collisions": str(gt.robot_collisions),
            "wall_contacts": str(gt.wall_contacts),
            "fallen": str(int(gt.fallen.sum())),
            "commands_non_finite": str(self.rejected_commands),
            "commands_clamped": str(st.clamped),
            "radio_tx_rejected": str(self.rejected_packets),
            "radio_copies_sent": str(med.sent),
            "radio_lost": str(med.lost),
            "radio_corrupted": str(med.corrupted),
            "lockstep_timeouts": str(self.lockstep_timeouts),
            "watchdog_stops": str(int(self.watchdog_stops.sum())),
        }
        arr = DiagnosticArray()
        arr.header.stamp = stamp
        status = DiagnosticStatus(level=DiagnosticStatus.OK, name="nerd_herd_sim", hardware_id="sim_node",
                                  message="running")
        status.values = [KeyValue(key=k, value=v) for k, v in values.items()]
        arr.status = [status]
        self.pub_status.publish(arr)

    def publish_status_now(self) -> None:
        """Publish the ground-truth status of the current tick (e.g. once more at the end of a run)."""
        self._publish_status(to_time(self.sim.t))

    def summary(self) -> str:
        gt = self.sim.ground_truth()
        return (f"sim_node: {gt.t:.1f} s simulated, {int(gt.delivered.sum())} pucks delivered, "
                f"{gt.robot_collisions} robot collisions, {self.lockstep_timeouts} lockstep timeouts, "
                f"{self.rejected_commands} non-finite commands dropped, "
                f"{self.rejected_packets} radio packets rejected")


def _pose(x: float, y: float, th: float, z: float = 0.0) -> Pose:
    p = Pose()
    p.position.x, p.position.y, p.position.z = float(x), float(y), z
    p.orientation.z, p.orientation.w = float(np.sin(th / 2)), float(np.cos(th / 2))
    return p


def parse_args(argv: list[str]) -> argparse.Namespace:
    lines = [f"  {s.name} (default {s.default!r}): {s.description}" for s in leaf_specs(SimConfig)]
    parser = argparse.ArgumentParser(
        prog="sim_node",
        description="Simulated Nerd Herd: publishes every robot's sensors under /robot_<i>/ and /clock.",
        epilog="ROS parameters (set with --ros-args -p name:=value or --params-file FILE):\n"
        "  mode, real_time_factor, lockstep_timeout, startup_timeout, duration, ground_truth_rate\n"
        + "\n".join(lines),
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    return parser.parse_args(argv)


def main(args: list[str] | None = None) -> int:
    argv = sys.argv if args is None else args
    parse_args(user_args("sim_node", argv))

    return run_node("sim_node", argv, SimNode, done=lambda node: node.done)


if __name__ == "__main__":
    sys.exit(main())
