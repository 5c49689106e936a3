"""adapter_node over DDS: a TurtleBot3-like laser base turned into the nerd_herd topics; and the radio relay."""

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


def _spin_until(executor, cond, timeout: float = 5.0, every=None) -> bool:
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        if cond():
            return True
        if every is not None:
            every()
        executor.spin_once(timeout_sec=0.02)
    return bool(cond())


def _tb3_scan(stamp, obstacles: dict[float, float]):
    """A TurtleBot3 LDS-like scan: 360 beams from 0 to 2 pi, 2 m everywhere but at ``obstacles`` (deg -> m)."""
    from sensor_msgs.msg import LaserScan

    msg = LaserScan()
    msg.header.stamp = stamp
    msg.header.frame_id = "base_scan"
    msg.angle_min = 0.0
    msg.angle_increment = 2 * math.pi / 360
    msg.angle_max = msg.angle_min + 359 * msg.angle_increment
    msg.range_min, msg.range_max = 0.12, 3.5
    ranges = [2.0] * 360
    for deg, r in obstacles.items():
        ranges[int(round(deg)) % 360] = r
    msg.ranges = ranges
    return msg


def _probe(executor, ns: str, base_stamped: bool = False):
    """A node standing in for the base (scan, odom, base_cmd_vel) and the controller (ir, switches, position)."""
    from geometry_msgs.msg import PoseWithCovarianceStamped, Twist, TwistStamped
    from nav_msgs.msg import Odometry
    from rclpy.node import Node
    from sensor_msgs.msg import LaserScan
    from std_msgs.msg import Bool, UInt8MultiArray

    node = Node(f"probe_{ns}")
    executor.add_node(node)
    got: dict[str, list] = {"ir": [], "switches": [], "position": [], "base": []}
    node.create_subscription(LaserScan, f"/{ns}/ir", got["ir"].append, 10)
    node.create_subscription(UInt8MultiArray, f"/{ns}/switches", got["switches"].append, 10)
    node.create_subscription(PoseWithCovarianceStamped, f"/{ns}/position", got["position"].append, 10)
    node.create_subscription(TwistStamped if base_stamped else Twist, f"/{ns}/base_cmd_vel", got["base"].append, 10)
    pubs = {
        "scan": node.create_publisher(LaserScan, f"/{ns}/scan", 10),
        "odom": node.create_publisher(Odometry, f"/{ns}/odom", 10),
        "cmd": node.create_publisher(TwistStamped, f"/{ns}/cmd_vel", 10),
        "cliff": node.create_publisher(Bool, f"/{ns}/cliff", 10),
        "gripper_state": node.create_publisher(Bool, f"/{ns}/gripper_state", 10),
    }
    return node, got, pubs


def _cmd(v: float, w: float):
    from geometry_msgs.msg import TwistStamped

    msg = TwistStamped()
    msg.twist.linear.x = v
    msg.twist.angular.z = w
    return msg


def test_laser_sectors_wrap_and_laser_yaw(ros) -> None:
    from adapter_node.node import bumps_from_laser, ir_from_laser, wrap

    angles = wrap(np.deg2rad(np.arange(360.0)))
    ranges = np.full(360, np.inf)
    ranges[343] = 0.25  # -17 deg: the right sector, across the 0/2 pi seam of a TB3 scan
    ir = ir_from_laser(ranges, angles, (0.3, 0.3), (-0.3, 0.3), 0.30)
    assert ir[0] == math.inf and ir[1] == pytest.approx(0.25)
    # A laser mounted backwards: its beam at 180 deg looks straight ahead, into both sectors.
    ranges[:] = np.inf
    ranges[180] = 0.2
    ir = ir_from_laser(ranges, wrap(angles + math.pi), (0.3, 0.3), (-0.3, 0.3), 0.30, offset=0.05)
    assert ir == pytest.approx([0.15, 0.15])
    ranges[180] = 0.31
    assert np.all(np.isinf(ir_from_laser(ranges, angles, (0.3, 0.3), (-0.3, 0.3), 0.30)))
    near = np.full(360, np.inf)
    near[[45, 200]] = 0.1
    assert bumps_from_laser(near, angles, 0.15).tolist() == [True, False, False, True]
    assert bumps_from_laser(near, angles, 0.0).tolist() == [False] * 4


def test_scan_odom_and_commands(ros, executor) -> None:
    from adapter_node.node import AdapterNode

    adapter = AdapterNode(namespace="robot_0", parameter_overrides=_params({
        "position_rate": 20.0, "arena_x": 0.5, "arena_y": 0.5, "arena_yaw": math.pi / 2, "command_timeout": 0.3}))
    executor.add_node(adapter)
    probe, got, pubs = _probe(executor, "robot_0")

    # Left sector (centre +0.3 rad = 17 deg): an obstacle at 0.2 m.  Right sector: only an invalid 0.0 return
    # (below range_min) and a NaN.  Rear left (150 deg): something 0.13 m away, a "bump".
    stamp = probe.get_clock().now().to_msg()
    scan = _tb3_scan(stamp, {17: 0.2, 343: 0.0, 340: math.nan, 150: 0.13})
    assert _spin_until(executor, lambda: got["ir"] and got["switches"], every=lambda: pubs["scan"].publish(scan))
    ir = got["ir"][-1]
    assert len(ir.ranges) == 2 and ir.header.stamp == stamp and ir.header.frame_id == "base_link"
    assert ir.ranges[1] == pytest.approx(0.2)  # ranges[1] = left
    assert math.isinf(ir.ranges[0])
    assert ir.range_max == pytest.approx(0.30)
    from nerd_herd_ros.ros import convert

    left, right = convert.ir_from_scan(ir)
    assert left == pytest.approx(0.2) and math.isinf(right)
    sw = convert.switches_from_msg(got["switches"][-1]).astype(int).tolist()
    assert sw == [0, 0, 1, 0, 0, 0, 0, 0, 1, 1, 0]

    # Odometry -> position in the arena frame (the odom origin sits at (0.5, 0.5), rotated by +90 deg).
    from nav_msgs.msg import Odometry

    odom = Odometry()
    odom.header.stamp = stamp
    odom.header.frame_id = "odom"
    odom.pose.pose.position.x, odom.pose.pose.position.y = 1.0, 2.0
    odom.pose.pose.orientation.z, odom.pose.pose.orientation.w = math.sin(math.pi / 8), math.cos(math.pi / 8)
    assert _spin_until(executor, lambda: got["position"], every=lambda: pubs["odom"].publish(odom))
    pos = got["position"][-1]
    assert pos.header.frame_id == "arena" and pos.header.stamp == stamp
    x, y, yaw = convert.pose_from_msg(pos)
    assert (x, y) == (pytest.approx(-1.5), pytest.approx(1.5))
    assert yaw == pytest.approx(math.pi / 4 + math.pi / 2)
    nan_odom = Odometry()
    nan_odom.pose.pose.position.x = math.nan
    nan_odom.pose.pose.orientation.w = 1.0
    assert _spin_until(executor, lambda: adapter.dropped_poses >= 1, every=lambda: pubs["odom"].publish(nan_odom))

    # cmd_vel -> base Twist, clamped to max_speed 0.15 / max_turn_rate 1.2.
    assert _spin_until(executor, lambda: got["base"], every=lambda: pubs["cmd"].publish(_cmd(1.0, -5.0)))
    base = got["base"][-1]
    assert base.linear.x == pytest.approx(0.15) and base.angular.z == pytest.approx(-1.2)
    assert adapter.clamped_commands >= 1
    # A NaN command is dropped (counted), never forwarded.
    n_before = len(got["base"])
    pubs["cmd"].publish(_cmd(math.nan, 0.0))
    assert _spin_until(executor, lambda: adapter.dropped_commands == 1, timeout=3.0)
    assert all(math.isfinite(m.linear.x) for m in got["base"])
    # The watchdog: commands stop -> one zero command.
    pubs["cmd"].publish(_cmd(0.1, 0.5))
    assert _spin_until(executor, lambda: len(got["base"]) > n_before and got["base"][-1].linear.x == pytest.approx(0.1))
    t_last = time.monotonic()
    stops = adapter.watchdog_stops
    assert _spin_until(executor, lambda: got["base"][-1].linear.x == 0.0, timeout=3.0)
    assert time.monotonic() - t_last >= 0.15  # command_timeout 0.3 s after the last command arrived
    assert adapter.watchdog_stops == stops + 1
    assert got["base"][-1].angular.z == 0.0
    # ... and driving resumes with the next command.
    assert _spin_until(executor, lambda: got["base"][-1].linear.x == pytest.approx(0.05),
                       every=lambda: pubs["cmd"].publish(_cmd(0.05, 0.0)))
    assert not adapter.watchdog_stopped


class _Spy:
    """Stands in for a publisher: records what would have been published."""

    def __init__(self) -> None:
        self.msgs: list[object] = []

    def publish(self, msg: object) -> None:
        self.msgs.append(msg)


def test_watchdog_still_stops_the_base_after_the_clock_went_backwards(ros) -> None:
    from adapter_node.node import AdapterNode

    adapter = AdapterNode(namespace="robot_8", parameter_overrides=_params({"command_timeout": 0.3}))
    try:
        adapter.pub_base = _Spy()
        now = [1000.0]
        adapter._now = lambda: now[0]
        adapter._on_cmd(_cmd(0.1, 0.0))
        now[0] = 10.0  # the clock was stepped back (NTP, a restarted simulator, a looping bag)
        adapter._check_watchdog()
        now[0] = 10.5  # and then no command for longer than command_timeout
        adapter._check_watchdog()
        assert adapter.watchdog_stops == 1 and adapter.watchdog_stopped
        assert adapter.pub_base.msgs[-1].linear.x == 0.0
    finally:
        adapter.destroy_node()


def test_stamped_base_cliff_gripper_and_pose_topic(ros, executor) -> None:
    from geometry_msgs.msg import PoseStamped
    from std_msgs.msg import Bool

    from adapter_node.node import AdapterNode
    from nerd_herd_ros.ros import convert

    adapter = AdapterNode(namespace="robot_1", parameter_overrides=_params({
        "base_cmd_stamped": True, "base_frame": "base_footprint", "cliff_topic": "cliff",
        "gripper_state_topic": "gripper_state", "pose_source": "pose", "position_rate": 0.0,
        "range_offset": 0.05}))
    executor.add_node(adapter)
    probe, got, pubs = _probe(executor, "robot_1", base_stamped=True)
    pose_pub = probe.create_publisher(PoseStamped, "/robot_1/pose", 10)

    assert _spin_until(executor, lambda: got["base"], every=lambda: pubs["cmd"].publish(_cmd(0.1, 0.2)))
    base = got["base"][-1]
    assert base.header.frame_id == "base_footprint" and base.header.stamp.sec > 0
    assert base.twist.linear.x == pytest.approx(0.1) and base.twist.angular.z == pytest.approx(0.2)

    scan = _tb3_scan(probe.get_clock().now().to_msg(), {0: 0.3})

    def cliff_and_grip() -> None:
        pubs["cliff"].publish(Bool(data=True))
        pubs["gripper_state"].publish(Bool(data=True))
        pubs["scan"].publish(scan)

    def switched() -> bool:
        return bool(got["switches"]) and convert.switches_from_msg(got["switches"][-1])[10]

    assert _spin_until(executor, switched, every=cliff_and_grip)
    assert convert.switches_from_msg(got["switches"][-1]).astype(int).tolist() == [0, 0, 0, 0, 0, 0, 1, 1, 0, 0, 1]
    # 0.30 m straight ahead (in both sectors) less the 0.05 m laser-to-front offset.
    assert convert.ir_from_scan(got["ir"][-1]) == pytest.approx([0.25, 0.25])

    pose = PoseStamped()
    pose.header.frame_id = "map"
    pose.pose.position.x, pose.pose.position.y = 2.0, 3.0
    pose.pose.orientation.w = 1.0
    assert _spin_until(executor, lambda: got["position"], every=lambda: pose_pub.publish(pose))
    assert convert.pose_from_msg(got["position"][-1]) == pytest.approx([2.0, 3.0, 0.0])
    assert got["position"][-1].header.stamp.sec > 0  # an unstamped pose gets the adapter's clock


def test_bad_parameters_are_config_errors(ros) -> None:
    from adapter_node.node import AdapterNode
    from nerd_herd_ros.params import ConfigError

    with pytest.raises(ConfigError, match="pose_source"):
        AdapterNode(namespace="robot_9", parameter_overrides=_params({"pose_source": "gps"}))
    with pytest.raises(ConfigError, match="max_speed"):
        AdapterNode(namespace="robot_9", parameter_overrides=_params({"max_speed": -1.0}))


@pytest.mark.parametrize("name", ["cliff_topic", "gripper_state_topic"])
@pytest.mark.parametrize("topic", [" ", "my cliff", "1cliff", "{nope}"])
def test_an_invalid_topic_name_parameter_is_a_config_error(ros, name: str, topic: str) -> None:
    from adapter_node.node import AdapterNode
    from nerd_herd_ros.params import ConfigError

    with pytest.raises(ConfigError, match=name):  # was rclpy's InvalidTopicNameException, a traceback
        AdapterNode(namespace="robot_9", parameter_overrides=_params({name: topic}))


def test_a_position_rate_too_low_for_a_timer_is_a_config_error(ros) -> None:
    from adapter_node.node import AdapterNode
    from nerd_herd_ros.params import ConfigError

    # In range [0, 1000], but 1e12 s does not fit a ROS timer's int64 nanoseconds (was a TypeError traceback).
    with pytest.raises(ConfigError, match="position_rate"):
        AdapterNode(namespace="robot_9", parameter_overrides=_params({"position_rate": 1e-12}))


def test_radio_relay_forwards_within_range(ros, executor) -> None:
    from geometry_msgs.msg import PoseWithCovarianceStamped
    from rclpy.node import Node
    from std_msgs.msg import UInt8MultiArray

    from adapter_node.radio_relay import RadioRelay
    from nerd_herd_ros import radio
    from nerd_herd_ros.ros import convert

    relay = RadioRelay(parameter_overrides=_params({"robots": 3, "range": 1.0}))
    executor.add_node(relay)
    probe = Node("relay_probe")
    executor.add_node(probe)
    rx: dict[int, list[bytes]] = {i: [] for i in range(3)}
    for i in range(3):
        probe.create_subscription(UInt8MultiArray, f"/robot_{i}/radio/rx",
                                  lambda m, i=i: rx[i].append(bytes(m.data)), 10)
    pose_pubs = [probe.create_publisher(PoseWithCovarianceStamped, f"/robot_{i}/position", 10) for i in range(3)]
    tx0 = probe.create_publisher(UInt8MultiArray, "/robot_0/radio/tx", 10)
    where = [(0.0, 0.0), (0.5, 0.0), (3.0, 0.0)]
    packet = radio.encode([0], [where[0]], [0])[0].tobytes()
    stamp = probe.get_clock().now().to_msg()

    def send() -> None:
        for i, xy in enumerate(where):
            pose_pubs[i].publish(convert.pose_msg(stamp, "arena", np.array([*xy, 0.0]), 0.05, 0.05))
        tx0.publish(convert.bytes_msg(packet))

    assert _spin_until(executor, lambda: rx[1], every=send)
    assert rx[1][-1] == packet
    _spin_until(executor, lambda: False, timeout=0.3)
    assert rx[2] == [] and rx[0] == []  # out of range, and never back to the sender
    assert relay.out_of_range >= 1
    tx0.publish(convert.bytes_msg(b"\x01\x02\x03"))
    assert _spin_until(executor, lambda: relay.rejected == 1)


@pytest.mark.parametrize(("field", "value"), [("angle_min", math.nan), ("angle_increment", math.nan),
                                            ("range_min", math.nan), ("range_max", math.nan),
                                            ("range_min", 5.0),  # above range_max: every return discarded
                                            ("range_min", -0.1)])
def test_a_scan_with_a_bad_geometry_is_dropped_not_read_as_free_space(ros, field: str, value: float) -> None:
    from builtin_interfaces.msg import Time

    from adapter_node.node import AdapterNode

    adapter = AdapterNode(namespace="robot_6")
    try:
        adapter.pub_ir, adapter.pub_sw = _Spy(), _Spy()
        scan = _tb3_scan(Time(sec=1), {d: 0.05 for d in range(0, 30)})  # an obstacle right in front, left
        setattr(scan, field, value)
        adapter._on_scan(scan)
        assert adapter.dropped_scans == 1 and adapter.scans == 0
        assert adapter.pub_ir.msgs == [] and adapter.pub_sw.msgs == []  # not "nothing near"
    finally:
        adapter.destroy_node()


@pytest.mark.parametrize(("xyz", "quat"), [((1.7e308, 1.7e308), (0.0, 0.0, 0.0, 1.0)),
                                          ((1.0, 1.0), (1e200, -1e200, 1e200, 1e200))])
def test_a_pose_that_overflows_in_the_arena_frame_is_dropped(ros, xyz, quat) -> None:
    """Finite in the source frame, inf (a huge position rotated) or NaN (a huge quaternion's yaw) after the
    transform: dropped and counted here, not published as a non-finite position."""
    from nav_msgs.msg import Odometry

    from adapter_node.node import AdapterNode

    adapter = AdapterNode(namespace="robot_6", parameter_overrides=_params({"position_rate": 0.0,
                                                                          "arena_yaw": math.pi / 4}))
    try:
        adapter.pub_pose = _Spy()
        odom = Odometry()
        odom.pose.pose.position.x, odom.pose.pose.position.y = xyz
        o = odom.pose.pose.orientation
        o.x, o.y, o.z, o.w = quat
        adapter._on_pose(odom.header, odom.pose.pose)
        assert adapter.pub_pose.msgs == [] and adapter.dropped_poses == 1
    finally:
        adapter.destroy_node()


def test_unstamped_scans_keep_behavior_node_ticking(ros) -> None:
    """A laser driver that leaves the stamp at zero: the ir carries the adapter's clock (as an unstamped pose
    does), so behavior_node, which ticks once per new ir stamp, does not answer the first scan only."""
    from builtin_interfaces.msg import Time

    from adapter_node.node import AdapterNode
    from behavior_node.node import BehaviorNode

    adapter = AdapterNode(namespace="robot_7")
    behavior = BehaviorNode(namespace="robot_7", parameter_overrides=_params({"task": "safe_wander"}))
    try:
        adapter.pub_ir, adapter.pub_sw = _Spy(), _Spy()
        for _ in range(3):
            adapter._on_scan(_tb3_scan(Time(), {}))
            time.sleep(0.01)
        stamps = [(m.header.stamp.sec, m.header.stamp.nanosec) for m in adapter.pub_ir.msgs]
        assert all(s != (0, 0) for s in stamps) and stamps == sorted(set(stamps))
        for ir, sw in zip(adapter.pub_ir.msgs, adapter.pub_sw.msgs, strict=True):
            behavior._on_ir(ir)
            behavior._on_switches(sw)
        assert behavior.ticks == 3
    finally:
        adapter.destroy_node()
        behavior.destroy_node()


def test_turtlebot_like_base_drives_behavior_node_through_the_adapter(ros, executor) -> None:
    """Base topics in /robot_2/base (as the docs' TurtleBot3 example), adapter + behavior_node, no simulator:
    a laser return on the front left makes the base turn right."""
    from geometry_msgs.msg import Twist
    from nav_msgs.msg import Odometry
    from rclpy.node import Node
    from sensor_msgs.msg import LaserScan

    from adapter_node.node import AdapterNode
    from behavior_node.node import BehaviorNode

    base = Node("fake_turtlebot", namespace="robot_2/base")
    executor.add_node(base)
    twists: list[Twist] = []
    base.create_subscription(Twist, "cmd_vel", twists.append, 10)
    scan_pub = base.create_publisher(LaserScan, "scan", 10)
    odom_pub = base.create_publisher(Odometry, "odom", 10)
    # Remapped as in docs/real_robots.md: -r scan:=base/scan -r odom:=base/odom -r base_cmd_vel:=base/cmd_vel
    adapter = AdapterNode(namespace="robot_2", cli_args=[
        "--ros-args", "-r", "scan:=base/scan", "-r", "odom:=base/odom", "-r", "base_cmd_vel:=base/cmd_vel"],
        parameter_overrides=_params({"range_offset": 0.07}))
    behavior = BehaviorNode(namespace="robot_2", parameter_overrides=_params({"task": "safe_wander"}))
    executor.add_node(adapter)
    executor.add_node(behavior)

    def publish() -> None:
        stamp = base.get_clock().now().to_msg()
        scan_pub.publish(_tb3_scan(stamp, {d: 0.17 for d in range(10, 25)}))  # 0.10 m from the front, left
        odom = Odometry()
        odom.header.stamp = stamp
        odom.pose.pose.position.x, odom.pose.pose.position.y = 2.0, 2.0
        odom.pose.pose.orientation.w = 1.0
        odom_pub.publish(odom)

    last = [0.0]

    def every() -> None:
        if time.monotonic() - last[0] >= 0.1:
            publish()
            last[0] = time.monotonic()

    assert _spin_until(executor, lambda: len(twists) >= 8, timeout=10.0, every=every)
    assert behavior.ticks >= 8 and adapter.commands >= 8
    assert all(t.angular.z <= 0.0 for t in twists), [t.angular.z for t in twists]
    assert any(t.angular.z < 0.0 for t in twists)


def test_every_parameter_is_documented(ros) -> None:
    from pathlib import Path

    from adapter_node import node, radio_relay

    doc = (Path(__file__).resolve().parent.parent / "docs" / "real_robots.md").read_text(encoding="utf-8")
    missing = [name for name in (*node.PARAMETERS, *radio_relay.PARAMETERS) if f"`{name}`" not in doc]
    assert not missing, f"not in docs/real_robots.md: {missing}"


def test_ctrl_c_sends_the_base_one_zero_command(ros, executor) -> None:
    """adapter_node stops the base on shutdown; with rclpy's SIGINT handler the context was already shut
    down when that ran, so nothing was sent and the base kept its last command."""
    import os
    import signal
    import subprocess
    import sys
    from pathlib import Path

    from geometry_msgs.msg import Twist, TwistStamped
    from rclpy.node import Node

    probe = Node("sigint_probe")
    executor.add_node(probe)
    got: list[Twist] = []
    probe.create_subscription(Twist, "/robot_5/base_cmd_vel", got.append, 10)
    pub = probe.create_publisher(TwistStamped, "/robot_5/cmd_vel", 10)
    env = dict(os.environ, PYTHONPATH=str(Path(__file__).resolve().parent.parent))
    proc = subprocess.Popen([sys.executable, "-m", "adapter_node.node", "--ros-args", "-r", "__ns:=/robot_5",
                             "-p", "command_timeout:=30.0"], env=env, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)
    try:
        assert _spin_until(executor, lambda: got, timeout=20.0, every=lambda: pub.publish(_cmd(0.1, 0.0)))
        assert got[-1].linear.x == pytest.approx(0.1)
        _spin_until(executor, lambda: False, timeout=0.3)  # commands still in flight
        proc.send_signal(signal.SIGINT)
        assert _spin_until(executor, lambda: got[-1].linear.x == 0.0, timeout=5.0)
        assert proc.wait(timeout=10) == 0
    finally:
        if proc.poll() is None:
            proc.kill()
        proc.communicate()


def test_radio_relay_forgets_a_stale_position(ros) -> None:
    from adapter_node.radio_relay import RadioRelay

    relay = RadioRelay(parameter_overrides=_params({"robots": 3, "range": 1.0, "position_timeout": 2.0}))
    try:
        relay.xy[:] = [(0.0, 0.0), (0.5, 0.0), (0.0, 0.5)]
        relay.fix_t[:] = [10.0, 10.0, 7.0]
        assert relay.receivers(0, now=10.5).tolist() == [1]  # robot 2's position is 3.5 s old: not in range
        assert relay.receivers(2, now=10.5).tolist() == []  # nor does it reach anyone by it
        assert relay.receivers(0, now=12.5).tolist() == []  # now the sender's own is stale too
        relay.fix_t[2] = 10.4  # a new position arrives
        assert relay.receivers(0, now=10.5).tolist() == [1, 2]
    finally:
        relay.destroy_node()
    never = RadioRelay(parameter_overrides=_params({"robots": 2, "range": 1.0, "position_timeout": 0.0}))
    try:
        never.xy[:] = [(0.0, 0.0), (0.5, 0.0)]
        never.fix_t[:] = [0.0, 0.0]
        assert never.receivers(0, now=1e6).tolist() == [1]
    finally:
        never.destroy_node()


def test_valid_ranges_read_rep_117_too_close_as_an_obstacle() -> None:
    from builtin_interfaces.msg import Time

    from adapter_node.node import valid_ranges

    scan = _tb3_scan(Time(sec=1), {0: -math.inf, 1: math.inf, 2: math.nan, 3: 0.05, 4: 4.0, 5: 0.5})
    r = valid_ranges(scan)[:6]
    assert r[0] == pytest.approx(0.12)  # -inf: too close to measure, an obstacle at range_min
    assert (r[1:5] == np.inf).all() and r[5] == pytest.approx(0.5)  # NaN, +inf, out of limits: +inf
