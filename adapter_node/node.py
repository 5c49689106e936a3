"""adapter_node: a standard ROS mobile base (TurtleBot3-class) on the nerd_herd topic contract.

Runs in the robot's namespace (``robot_<i>``) next to behavior_node (and
learner_node) and turns what an ordinary laser-scanner base provides into the
topics sim_node would publish, so the controllers cannot tell the difference:

* ``scan`` (sensor_msgs/LaserScan, remappable) -> ``ir``: the two forward IRs
  as a 2-beam scan (:func:`nerd_herd_ros.ros.convert.ir_scan`).  Each IR is the
  nearest valid laser return in a sector (``left_angle`` / ``right_angle``
  centre, ``left_half_width`` / ``right_half_width``, radians in the robot's
  frame, CCW, 0 = straight ahead), less ``range_offset`` (the distance from the
  laser to the robot's front, because the thesis's IRs measure from the fork
  tips), reported as +inf when nothing is within ``max_range`` (0.30 m: the
  thesis's IR range).  Returns read as REP 117 defines them: -inf (too close)
  is an obstacle at range_min; NaN, +inf and returns outside the scan's
  [range_min, range_max] (the laser's own body, say) are no return.  ``laser_yaw`` is the yaw of the laser
  frame in the robot's frame (0 for TurtleBot3's LDS).  The stamp is the scan's (the
  adapter's clock for an unstamped scan: behavior_node ticks once per new ir stamp).
  A scan without ranges, with a non-finite angle_min / angle_increment, or with
  range limits not 0 <= range_min <= range_max (NaN included) is dropped and
  counted (it would read as free space).
* ``scan`` -> ``switches`` (one message per scan, 11 elements 0/1):

  ======================  ====================================================
  element                 what a laser base gives
  ======================  ====================================================
  bump_left / bump_right  a valid laser return closer than ``bump_distance``
                          (from the laser, metres; 0 = never) in the front-left
                          quadrant [0, 90 deg] / front-right [-90, 0) deg:
                          TurtleBot3 has no bumpers
  bump_rear_left / _right the same in the rear-left (90, 180) / rear-right
                          [-180, -90) quadrant (180 = -180 deg)
  fork_tip_left / _right  0: no fork
  beam_jaw / beam_throat  0; with ``gripper_state_topic`` (std_msgs/Bool) both
                          equal the gripper state (a held puck breaks both beams)
  ground_left / _right    1 (floor seen); with ``cliff_topic`` (std_msgs/Bool,
                          true = drop-off) both 0 while the cliff sensor fires
  holding                 0; with ``gripper_state_topic`` its value
  ======================  ====================================================

* ``odom`` (nav_msgs/Odometry, ``pose_source: odometry``) or ``pose``
  (geometry_msgs/PoseStamped, ``pose_source: pose``, or
  PoseWithCovarianceStamped, ``pose_source: pose_with_covariance``; all
  remappable) -> ``position`` (PoseWithCovarianceStamped, frame ``arena``) at
  ``position_rate`` Hz (0 = on every estimate; a timer tick without a new
  estimate publishes nothing), transformed by the pose of the source frame's
  origin in the arena frame (``arena_x``, ``arena_y``, ``arena_yaw``); the
  covariance is ``position_sigma`` / ``heading_sigma`` (the controllers treat
  positions as the thesis's noisy radio fixes).  Non-finite poses are dropped
  and counted.
* ``cmd_vel`` (geometry_msgs/TwistStamped, ours) -> ``base_cmd_vel``
  (remappable) as geometry_msgs/Twist (``base_cmd_stamped: false``, TurtleBot3
  Humble-style bringup) or TwistStamped (``true``, Jazzy / nav2-style, stamped
  with the adapter's clock and ``base_frame``), with linear.x clamped to
  ``max_speed`` and angular.z to ``max_turn_rate``; every other component is 0
  (a differential base).  Commands with a NaN or inf are dropped, counted and
  reported in a throttled warning.  A watchdog publishes one zero command
  when no command arrived for ``command_timeout`` seconds.

``gripper`` and ``radio/*`` are not touched: a gripper driver subscribes
``gripper`` directly, and the radio is a bridge of its own (docs/real_robots.md;
``adapter_node --radio-relay`` runs the simple relay of :mod:`adapter_node.radio_relay`).
"""

from __future__ import annotations

import argparse
import math
import sys
from typing import Any

import numpy as np
import rclpy
from geometry_msgs.msg import PoseStamped, PoseWithCovarianceStamped, Twist, TwistStamped
from nav_msgs.msg import Odometry
from rclpy.exceptions import InvalidTopicNameException
from rclpy.node import Node
from rclpy.qos import QoSProfile, QoSReliabilityPolicy, qos_profile_sensor_data
from sensor_msgs.msg import LaserScan
from std_msgs.msg import Bool, UInt8MultiArray

from nerd_herd_ros import topics
from nerd_herd_ros.params import ConfigError
from nerd_herd_ros.ros import convert
from nerd_herd_ros.ros.params import declare_value, warn_undeclared
from nerd_herd_ros.ros.run import run_node, user_args
from nerd_herd_ros.ros.simclock import guard_sim_clock

ARENA_FRAME = topics.ARENA_FRAME
SENSOR_PUB_QOS = QoSProfile(depth=10, reliability=QoSReliabilityPolicy.RELIABLE)
COMMAND_QOS = QoSProfile(depth=10, reliability=QoSReliabilityPolicy.RELIABLE)
POSE_SOURCES = ("odometry", "pose", "pose_with_covariance")
#: Topic names of the base's side (relative, remap them with -r scan:=/my/scan ...).
SCAN, ODOM, POSE, BASE_CMD_VEL = "scan", "odom", "pose", "base_cmd_vel"

#: name -> (default, description, low, high); declared in this order.
PARAMETERS: dict[str, tuple[Any, str, float | None, float | None]] = {
    "left_angle": (0.3, "Centre of the left IR's laser sector, rad in the robot frame (CCW, 0 = ahead).", -math.pi,
                   math.pi),
    "left_half_width": (0.3, "Half-width of the left IR's laser sector, rad.", 0.0, math.pi),
    "right_angle": (-0.3, "Centre of the right IR's laser sector, rad.", -math.pi, math.pi),
    "right_half_width": (0.3, "Half-width of the right IR's laser sector, rad.", 0.0, math.pi),
    "max_range": (0.30, "IR range, m: nearer returns are reported, farther ones read as +inf (nothing).", 0.01,
                  100.0),
    "range_offset": (0.0, "Subtracted from laser ranges for the IRs: laser-to-front distance, m (the thesis's IRs "
                     "measure from the fork tips).", 0.0, 10.0),
    "laser_yaw": (0.0, "Yaw of the laser frame in the robot frame, rad.", -math.pi, math.pi),
    "bump_distance": (0.15, "A laser return nearer than this (m, from the laser) sets the bump switch of its "
                      "quadrant; 0 = never bump.", 0.0, 10.0),
    "ir_frame": ("base_link", "frame_id of the published ir scan.", None, None),
    "cliff_topic": ("", "std_msgs/Bool cliff sensor topic (true = drop-off): ground switches 0 while true; "
                    "'' = none, ground always 1.", None, None),
    "gripper_state_topic": ("", "std_msgs/Bool gripper state topic (true = holding a puck): holding and both beams; "
                            "'' = none, all 0.", None, None),
    "pose_source": ("odometry", "Position input: odometry (nav_msgs/Odometry on odom), pose (PoseStamped on pose), "
                    "pose_with_covariance (PoseWithCovarianceStamped on pose).", None, None),
    "position_rate": (1.0, "Rate of the position topic, Hz (the thesis's radio fixes: 1 Hz); 0 = every estimate.",
                      0.0, 1000.0),
    "arena_x": (0.0, "x of the pose source frame's origin in the arena frame, m.", -1e6, 1e6),
    "arena_y": (0.0, "y of the pose source frame's origin in the arena frame, m.", -1e6, 1e6),
    "arena_yaw": (0.0, "Yaw of the pose source frame in the arena frame, rad.", -2 * math.pi, 2 * math.pi),
    "position_sigma": (0.05, "Position standard deviation written into the covariance, m.", 0.0, 100.0),
    "heading_sigma": (0.05, "Heading standard deviation written into the covariance, rad.", 0.0, 10.0),
    "base_cmd_stamped": (False, "Publish base_cmd_vel as TwistStamped (Jazzy/nav2 style) instead of Twist "
                         "(TurtleBot3 Humble-style).", None, None),
    "base_frame": ("base_link", "frame_id of a stamped base_cmd_vel.", None, None),
    "max_speed": (0.15, "Clamp |linear.x| to this, m/s (default: the simulated robots' limit).", 0.0, 10.0),
    "max_turn_rate": (1.2, "Clamp |angular.z| to this, rad/s.", 0.0, 100.0),
    "command_timeout": (0.5, "Watchdog: stop the base when no cmd_vel arrived for this long, s.", 0.01, 60.0),
}


# -- pure reductions (tested without a graph) ------------------------------------------------------------
def wrap(a: np.ndarray | float) -> np.ndarray:
    return (np.asarray(a, dtype=float) + math.pi) % (2.0 * math.pi) - math.pi


def beam_angles(msg: LaserScan, laser_yaw: float = 0.0) -> np.ndarray:
    """Robot-frame angle of every beam of ``msg``, wrapped to [-pi, pi)."""
    k = np.arange(len(msg.ranges), dtype=float)
    return wrap(msg.angle_min + k * msg.angle_increment + laser_yaw)


def valid_ranges(msg: LaserScan) -> np.ndarray:
    """The scan's ranges as REP 117 defines them: ``-inf`` ("too close") is an obstacle at range_min;
    NaN (erroneous), +inf and returns outside [range_min, range_max] (a laser's own body, say) are
    discarded: +inf."""
    r = np.asarray(msg.ranges, dtype=float)
    ok = np.isfinite(r) & (r >= msg.range_min) & (r <= msg.range_max)
    return np.where(ok, r, np.where(r == -np.inf, float(msg.range_min), np.inf))


def sector_min(ranges: np.ndarray, angles: np.ndarray, centre: float, half_width: float) -> float:
    """Nearest range among the beams within ``half_width`` of ``centre`` (+inf if none)."""
    inside = np.abs(wrap(angles - centre)) <= half_width + 1e-12
    return float(ranges[inside].min()) if inside.any() else math.inf


def ir_from_laser(ranges: np.ndarray, angles: np.ndarray, left: tuple[float, float], right: tuple[float, float],
                  max_range: float, offset: float = 0.0) -> np.ndarray:
    """The two IR readings ``[left, right]`` (contract order) from valid ranges: sector minima, less ``offset``,
    +inf beyond ``max_range``."""
    out = np.array([sector_min(ranges, angles, *left), sector_min(ranges, angles, *right)]) - offset
    out = np.maximum(out, 0.0)
    return np.where(out <= max_range, out, np.inf)


def bumps_from_laser(ranges: np.ndarray, angles: np.ndarray, bump_distance: float) -> np.ndarray:
    """``[bump_left, bump_right, bump_rear_left, bump_rear_right]`` from returns nearer than ``bump_distance``."""
    near = ranges < bump_distance
    front = np.abs(angles) <= math.pi / 2
    left = angles >= 0.0
    return np.array([
        bool(np.any(near & front & left)), bool(np.any(near & front & ~left)),
        bool(np.any(near & ~front & left)), bool(np.any(near & ~front & ~left)),
    ])


def to_arena(x: float, y: float, yaw: float, origin: tuple[float, float, float]) -> np.ndarray:
    """Pose ``(x, y, yaw)`` of the source frame expressed in the arena frame, whose pose of the source frame's
    origin is ``origin``."""
    ox, oy, oth = origin
    c, s = math.cos(oth), math.sin(oth)
    return np.array([ox + c * x - s * y, oy + s * x + c * y, float(wrap(yaw + oth))])


def yaw_of(q: Any) -> float:
    return math.atan2(2.0 * (q.w * q.z + q.x * q.y), 1.0 - 2.0 * (q.y * q.y + q.z * q.z))


def clamp_command(v: float, w: float, max_speed: float, max_turn_rate: float) -> tuple[float, float, bool] | None:
    """``(v, w, clamped)`` within the limits, or None for a non-finite command."""
    if not (math.isfinite(v) and math.isfinite(w)):
        return None
    cv = min(max(v, -max_speed), max_speed)
    cw = min(max(w, -max_turn_rate), max_turn_rate)
    return cv, cw, (cv != v or cw != w)


def switches_row(bumps: np.ndarray, cliff: bool, holding: bool | None) -> np.ndarray:
    """The 11-element switches vector (see the module docstring for each mapping)."""
    row = np.zeros(11, dtype=np.uint8)
    row[0:4] = bumps
    if holding:
        row[6] = row[7] = 1  # beam_jaw, beam_throat
        row[10] = 1
    row[8] = row[9] = 0 if cliff else 1
    return row


class AdapterNode(Node):
    def __init__(self, **kwargs: Any) -> None:
        super().__init__("adapter_node", **kwargs)
        self.clock_guard = guard_sim_clock(self)  # under use_sim_time: a negative /clock time is dropped
        p = {name: self._declare(name, *spec) for name, spec in PARAMETERS.items()}
        self.p = p
        if p["pose_source"] not in POSE_SOURCES:
            raise ConfigError(f"pose_source: {p['pose_source']!r} is not one of {', '.join(POSE_SOURCES)}")
        self.left = (float(p["left_angle"]), float(p["left_half_width"]))
        self.right = (float(p["right_angle"]), float(p["right_half_width"]))
        self.origin = (float(p["arena_x"]), float(p["arena_y"]), float(p["arena_yaw"]))
        self.max_speed = float(p["max_speed"])
        self.max_turn_rate = float(p["max_turn_rate"])
        self.command_timeout = float(p["command_timeout"])
        self.stamped = bool(p["base_cmd_stamped"])

        # Contract side.
        self.pub_ir = self.create_publisher(LaserScan, topics.IR, SENSOR_PUB_QOS)
        self.pub_sw = self.create_publisher(UInt8MultiArray, topics.SWITCHES, SENSOR_PUB_QOS)
        self.pub_pose = self.create_publisher(PoseWithCovarianceStamped, topics.POSITION, SENSOR_PUB_QOS)
        self.create_subscription(TwistStamped, topics.CMD_VEL, self._on_cmd, COMMAND_QOS)
        # Base side.
        self.pub_base = self.create_publisher(TwistStamped if self.stamped else Twist, BASE_CMD_VEL, COMMAND_QOS)
        sensor = qos_profile_sensor_data
        self.create_subscription(LaserScan, SCAN, self._on_scan, sensor)
        source = p["pose_source"]
        if source == "odometry":
            self.create_subscription(Odometry, ODOM, lambda m: self._on_pose(m.header, m.pose.pose), sensor)
        elif source == "pose":
            self.create_subscription(PoseStamped, POSE, lambda m: self._on_pose(m.header, m.pose), sensor)
        else:
            self.create_subscription(PoseWithCovarianceStamped, POSE, lambda m: self._on_pose(m.header, m.pose.pose),
                                     sensor)
        self.cliff = False
        self.holding: bool | None = None
        for name, callback in (("cliff_topic", self._on_cliff), ("gripper_state_topic", self._on_gripper_state)):
            if p[name]:
                try:
                    self.create_subscription(Bool, p[name], callback, sensor)
                except (InvalidTopicNameException, ValueError) as exc:  # ValueError: an unknown {substitution}
                    raise ConfigError(f"{name}: {str(exc).splitlines()[0]} {p[name]!r}") from exc

        self.pose: np.ndarray | None = None
        self.pose_stamp = None
        self.pose_new = False
        rate = float(p["position_rate"])
        if rate > 0 and 1e9 / rate >= 2**63:
            raise ConfigError(f"position_rate: {rate!r} Hz is too low: its period does not fit a ROS timer "
                              "(0 publishes every estimate)")
        self.position_timer = self.create_timer(1.0 / rate, self._publish_position) if rate > 0 else None

        self.last_cmd: float | None = None
        self.watchdog_stopped = False
        self.watchdog = self.create_timer(min(0.1, self.command_timeout / 2.0), self._check_watchdog)
        # Counters (read by tests and the shutdown summary).
        self.scans = 0
        self.commands = 0
        self.dropped_commands = 0
        self.clamped_commands = 0
        self.dropped_poses = 0
        self.dropped_scans = 0
        self.watchdog_stops = 0
        self.ignored_parameters = warn_undeclared(self)
        self.get_logger().info(
            f"laser sectors left {self.left} right {self.right} rad, IR range {p['max_range']} m; position from "
            f"{source}; base_cmd_vel as {'TwistStamped' if self.stamped else 'Twist'}")

    def _declare(self, name: str, default: Any, description: str, low: float | None, high: float | None) -> Any:
        return declare_value(self, name, default, description, low=low, high=high)

    # -- laser -> ir + switches -----------------------------------------------------------------------
    def _on_scan(self, msg: LaserScan) -> None:
        problem = None
        if not msg.ranges:
            problem = "scan without ranges"
        elif not (math.isfinite(msg.angle_min) and math.isfinite(msg.angle_increment)):
            problem = f"scan with angle_min {msg.angle_min}, angle_increment {msg.angle_increment}"
        elif not convert.range_limits_ok(msg.range_min, msg.range_max):
            problem = f"scan with range_min {msg.range_min}, range_max {msg.range_max}"
        if problem is not None:
            self.dropped_scans += 1
            self.get_logger().warning(f"{problem} dropped; {self.dropped_scans} so far", throttle_duration_sec=5.0)
            return
        ranges = valid_ranges(msg)
        angles = beam_angles(msg, float(self.p["laser_yaw"]))
        ir = ir_from_laser(ranges, angles, self.left, self.right, float(self.p["max_range"]),
                           float(self.p["range_offset"]))
        half = 0.5 * abs(self.left[0] - self.right[0])
        stamp = msg.header.stamp
        stamp = stamp if (stamp.sec or stamp.nanosec) else self.get_clock().now().to_msg()
        self.pub_ir.publish(convert.ir_scan(stamp, self.p["ir_frame"], ir, half, float(self.p["max_range"])))
        bumps = bumps_from_laser(ranges, angles, float(self.p["bump_distance"]))
        self.pub_sw.publish(convert.switches_msg(switches_row(bumps, self.cliff, self.holding)))
        self.scans += 1

    def _on_cliff(self, msg: Bool) -> None:
        self.cliff = bool(msg.data)

    def _on_gripper_state(self, msg: Bool) -> None:
        self.holding = bool(msg.data)

    # -- pose -> position -----------------------------------------------------------------------------
    def _on_pose(self, header: Any, pose: Any) -> None:
        p, q = pose.position, pose.orientation
        values = (p.x, p.y, q.x, q.y, q.z, q.w)
        if not all(math.isfinite(v) for v in values) or (q.x, q.y, q.z, q.w) == (0.0, 0.0, 0.0, 0.0):
            self.dropped_poses += 1
            self.get_logger().warning(f"non-finite or invalid pose dropped; {self.dropped_poses} so far",
                                      throttle_duration_sec=5.0)
            return
        with np.errstate(over="ignore", invalid="ignore"):
            pose = to_arena(p.x, p.y, yaw_of(q), self.origin)
        if not np.all(np.isfinite(pose)):  # finite, but too large for the transform (inf / NaN after it)
            self.dropped_poses += 1
            self.get_logger().warning(f"pose {values} overflows in the arena frame, dropped; {self.dropped_poses} "
                                      f"so far", throttle_duration_sec=5.0)
            return
        self.pose = pose
        stamp = header.stamp
        self.pose_stamp = stamp if (stamp.sec or stamp.nanosec) else self.get_clock().now().to_msg()
        self.pose_new = True
        if self.position_timer is None:
            self._publish_position()

    def _publish_position(self) -> None:
        if not self.pose_new or self.pose is None:
            return
        self.pose_new = False
        self.pub_pose.publish(convert.pose_msg(self.pose_stamp, ARENA_FRAME, self.pose,
                                               float(self.p["position_sigma"]), float(self.p["heading_sigma"])))

    # -- cmd_vel -> base ------------------------------------------------------------------------------
    def _now(self) -> float:
        return self.get_clock().now().nanoseconds * 1e-9

    def _on_cmd(self, msg: TwistStamped) -> None:
        out = clamp_command(msg.twist.linear.x, msg.twist.angular.z, self.max_speed, self.max_turn_rate)
        if out is None:
            self.dropped_commands += 1
            self.get_logger().warning(
                f"non-finite cmd_vel dropped (linear.x {msg.twist.linear.x}, angular.z {msg.twist.angular.z}); "
                f"{self.dropped_commands} dropped so far", throttle_duration_sec=5.0)
            return
        v, w, clamped = out
        if clamped:
            self.clamped_commands += 1
        self.commands += 1
        self.last_cmd = self._now()
        if self.watchdog_stopped:
            self.get_logger().info("cmd_vel is back: driving again")
            self.watchdog_stopped = False
        self._send(v, w)

    def _send(self, v: float, w: float) -> None:
        twist = Twist()
        twist.linear.x = float(v)
        twist.angular.z = float(w)
        if self.stamped:
            msg = TwistStamped()
            msg.header.stamp = self.get_clock().now().to_msg()
            msg.header.frame_id = self.p["base_frame"]
            msg.twist = twist
            self.pub_base.publish(msg)
        else:
            self.pub_base.publish(twist)

    def _check_watchdog(self) -> None:
        if self.last_cmd is None or self.watchdog_stopped:
            return
        now = self._now()
        if now < self.last_cmd:  # the clock went backwards: count the silence from now
            self.last_cmd = now
        if now - self.last_cmd > self.command_timeout:
            self.watchdog_stopped = True
            self.watchdog_stops += 1
            self.get_logger().warning(f"no cmd_vel for {self.command_timeout} s: stopping the base")
            self._send(0.0, 0.0)

    def stop_base(self) -> None:
        """Send one zero command (on shutdown)."""
        if self.last_cmd is not None:
            self._send(0.0, 0.0)

    def summary(self) -> str:
        return (f"adapter_node: {self.scans} scans, {self.commands} commands passed ({self.clamped_commands} "
                f"clamped, {self.dropped_commands} non-finite dropped), {self.dropped_scans} scans and "
                f"{self.dropped_poses} poses dropped, {self.watchdog_stops} watchdog stops")


def parse_args(argv: list[str]) -> argparse.Namespace:
    lines = [f"  {name} (default {spec[0]!r}): {spec[1]}" for name, spec in PARAMETERS.items()]
    parser = argparse.ArgumentParser(
        prog="adapter_node",
        description="A laser-scanner mobile base (TurtleBot3-class) on the nerd_herd topics: scan -> ir + "
        "switches, odom/pose -> position, cmd_vel -> base_cmd_vel. Run it in the robot's namespace: "
        "--ros-args -r __ns:=/robot_0 -r base_cmd_vel:=/cmd_vel -r scan:=/scan -r odom:=/odom",
        epilog="ROS parameters (set with --ros-args -p name:=value or --params-file FILE):\n" + "\n".join(lines),
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument("--radio-relay", action="store_true",
                        help="run the radio relay instead (adapter_node/radio_relay.py; --radio-relay --help)")
    return parser.parse_args(argv)


def main(args: list[str] | None = None) -> int:
    argv = sys.argv if args is None else args
    if "--radio-relay" in user_args("adapter_node", argv):
        from adapter_node import radio_relay

        return radio_relay.main([a for a in argv if a != "--radio-relay"])
    parse_args(user_args("adapter_node", argv))

    def stop(node: AdapterNode) -> None:
        if rclpy.ok():
            node.stop_base()

    return run_node("adapter_node", argv, AdapterNode, before_destroy=stop)


if __name__ == "__main__":
    sys.exit(main())
