"""behavior_node over real DDS: wandering stays in the arena, foraging delivers, bad input is survived."""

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


def _fleet(executor, n: int, task: str, world: dict[str, object], duration: float,
           behavior: dict[str, object] | None = None):
    from behavior_node.node import BehaviorNode
    from sim_node.node import SimNode

    sim = SimNode(parameter_overrides=_params({"robots.count": n, "duration": duration, "mode": "lockstep",
                                               "lockstep_timeout": 2.0, **world}))
    executor.add_node(sim)
    nodes = []
    for i in range(n):
        node = BehaviorNode(namespace=f"robot_{i}",
                            parameter_overrides=_params({"task": task, "use_sim_time": True, **(behavior or {})}))
        executor.add_node(node)
        nodes.append(node)
    return sim, nodes


def _run(executor, sim, wall: float, every=None) -> None:
    end = time.monotonic() + wall
    while not sim.done and time.monotonic() < end:
        executor.spin_once(timeout_sec=0.05)
        if every is not None:
            every()


def test_wandering_robots_stay_in_the_arena(ros, executor) -> None:
    sim, nodes = _fleet(executor, 3, "safe_wander", {"pucks.count": 0, "seed": 4}, duration=40.0)
    inside = []
    start = sim.sim.ground_truth().poses.copy()
    moved = np.zeros(3)

    def check() -> None:
        p = sim.sim.ground_truth().poses
        inside.append(bool(np.all((p[:, :2] > 0) & (p[:, :2] < 5.0))))
        moved[:] = np.maximum(moved, np.linalg.norm(p[:, :2] - start[:, :2], axis=1))

    _run(executor, sim, 120.0, check)
    assert sim.done, f"only {sim.sim.t} s simulated"
    assert all(inside)
    ticks = np.array([n.ticks for n in nodes])
    assert np.all(ticks >= 390)  # every robot answered (almost) every one of the 400 ticks
    assert sim.lockstep_timeouts == 0
    assert np.all(moved > 0.5), moved  # every robot kept moving (safe-wandering's specification)


def test_foraging_delivers_a_puck(ros, executor) -> None:
    world = {"arena.width": 3.0, "arena.height": 3.0, "arena.home": [0.0, 0.0, 1.0, 1.0],
             "pucks.count": 12, "pucks.pile": [1.9, 1.9, 0.3], "robots.start": "region",
             "robots.start_region": [0.2, 1.2, 1.4, 2.8], "seed": 2}
    # The robots' own knowledge of where home is (a parameter, never ground truth).
    sim, _ = _fleet(executor, 3, "forage", world, duration=240.0, behavior={"home.region": [0.0, 0.0, 1.0, 1.0]})
    _run(executor, sim, 150.0, None)
    delivered = int(sim.sim.ground_truth().delivered.sum())
    assert delivered >= 1, f"no puck delivered in {sim.sim.t:.0f} s"


def test_bad_radio_payload_and_nan_position_are_dropped(ros, executor) -> None:
    from geometry_msgs.msg import PoseWithCovarianceStamped
    from rclpy.node import Node
    from std_msgs.msg import UInt8MultiArray

    from behavior_node.node import BehaviorNode

    node = BehaviorNode(namespace="robot_0", parameter_overrides=_params({"task": "safe_wander"}))
    executor.add_node(node)
    pub = Node("bad_input")
    executor.add_node(pub)
    rx = pub.create_publisher(UInt8MultiArray, "/robot_0/radio/rx", 10)
    pose = pub.create_publisher(PoseWithCovarianceStamped, "/robot_0/position", 10)
    end = time.monotonic() + 10.0
    while time.monotonic() < end and (node.rejected["radio"] == 0 or node.rejected["position"] == 0):
        bad = UInt8MultiArray()
        bad.data = b"\x01\x02\x03\x04"
        rx.publish(bad)
        msg = PoseWithCovarianceStamped()
        msg.pose.pose.position.x = math.nan
        msg.pose.pose.orientation.w = 1.0
        pose.publish(msg)
        executor.spin_once(timeout_sec=0.05)
    assert node.rejected["radio"] >= 1
    assert node.rejected["position"] >= 1


def test_a_position_without_orientation_is_dropped(ros) -> None:
    """A zero quaternion (e.g. a localisation that fills in only x and y) has no heading: rejected and
    counted, as adapter_node does, instead of taken as heading 0."""
    from geometry_msgs.msg import PoseWithCovarianceStamped

    from behavior_node.node import BehaviorNode

    node = BehaviorNode(namespace="robot_0", parameter_overrides=_params({"task": "safe_wander"}))
    try:
        msg = PoseWithCovarianceStamped()
        msg.pose.pose.position.x, msg.pose.pose.position.y = 1.0, 2.0
        msg.pose.pose.orientation.w = 0.0
        node._on_pose(msg)
        assert node.rejected["position"] == 1 and not node.pose_new
        assert np.isnan(node.pose).all()
        msg.pose.pose.orientation.w = 1.0
        node._on_pose(msg)
        assert node.rejected["position"] == 1 and node.pose_new
    finally:
        node.destroy_node()


def test_radio_backlog_without_sensor_ticks_is_bounded_and_counted(ros) -> None:
    """The radio keeps delivering while the sensors are silent: what waits for the next tick is bounded
    (the oldest messages are dropped and counted), not a list that grows for as long as the outage lasts."""
    from behavior_node.node import RX_BACKLOG, BehaviorNode
    from nerd_herd_ros import radio
    from nerd_herd_ros.ros import convert

    node = BehaviorNode(namespace="robot_0", parameter_overrides=_params({"task": "safe_wander"}))
    try:
        packet = radio.encode([1], [(1.0, 1.0)], [0])[0].tobytes()
        for _ in range(RX_BACKLOG + 50):
            node._on_rx(convert.bytes_msg(packet))
        assert len(node.rx) == RX_BACKLOG
        assert node.rejected["radio_backlog"] == 50
        _sensor_tick(node, 1.0)
        assert node.rx == [] and node.ticks == 1
    finally:
        node.destroy_node()


def test_namespace_gives_the_robot_id(ros) -> None:
    from behavior_node.node import robot_id_from_namespace

    assert robot_id_from_namespace("/robot_12") == 12
    assert robot_id_from_namespace("/fleet/robot_3/") == 3
    assert robot_id_from_namespace("/") is None


class _Spy:
    """Stands in for a publisher: records what would have been published."""

    def __init__(self) -> None:
        self.msgs: list[object] = []

    def publish(self, msg: object) -> None:
        self.msgs.append(msg)


def _sensor_tick(node, t: float) -> None:
    import numpy as np

    from nerd_herd_ros.ros import convert
    from nerd_herd_ros.ros.stamps import to_time

    sw = np.zeros(11, dtype=np.uint8)
    sw[8:10] = 1  # ground sensed
    node._on_ir(convert.ir_scan(to_time(t), "base_link", np.array([math.inf, math.inf]), 0.3, 0.3))
    node._on_switches(convert.switches_msg(sw))


def test_time_going_backwards_restarts_the_controller_and_keeps_the_selection(ros) -> None:
    import numpy as np
    from std_msgs.msg import String

    from behavior_node.node import BehaviorNode
    from nerd_herd_ros.radio import PACKET_LEN
    from nerd_herd_ros.ros import convert

    node = BehaviorNode(namespace="robot_0", parameter_overrides=_params({"task": "learned"}))
    try:
        node._on_selected(String(data="homing"))
        garbled = np.random.default_rng(1).integers(0, 256, 3 * PACKET_LEN, dtype=np.uint8).tobytes()
        for k in range(50):
            if k % 10 == 0:
                node._on_rx(convert.bytes_msg(garbled))  # three packets that fail their CRC
            _sensor_tick(node, 100.0 + 0.1 * k)
        assert node.ticks == 50 and node.clock_jumps == 0
        rejected = node._packets()[1]
        assert rejected == 15
        _sensor_tick(node, 104.9)  # the same stamp again (a re-sent tick) is not answered twice
        _sensor_tick(node, 104.5)  # nor a late one
        assert node.ticks == 50 and node.clock_jumps == 0
        assert node.repeated_stamps == 2 and "2 sensor pairs with an answered stamp" in node.summary()  # counted
        old = node.ctrl
        for k in range(20):  # the simulator restarted: time begins again at 0
            _sensor_tick(node, 0.1 * k)
        assert node.ticks == 70 and node.clock_jumps == 1
        assert node.ctrl is not old and node.ctrl.state.t == pytest.approx(1.9)  # a controller in the new time base
        assert node.ctrl.state.counters.clock_faults == 0
        assert node.ctrl._external[0].selected.tolist() == [1]  # the learner's homing (index 1), kept
        assert node._packets()[1] == rejected and f"rejected {rejected}," in node.summary()  # totals survive
    finally:
        node.destroy_node()


class _Log:
    """Stands in for a node's logger: records the warnings."""

    def __init__(self) -> None:
        self.warnings: list[str] = []

    def warning(self, text: str, **_: object) -> None:
        self.warnings.append(text)

    def info(self, text: str, **_: object) -> None:
        pass


def _wandering_node_with_log():  # noqa: ANN202
    """A safe-wandering behavior_node whose warnings a :class:`_Log` records."""
    from behavior_node.node import BehaviorNode

    node = BehaviorNode(namespace="robot_0", parameter_overrides=_params({"task": "safe_wander"}))
    log = _Log()
    node.get_logger = lambda: log  # type: ignore[method-assign]
    return node, log


def test_a_driver_that_repeats_its_stamp_is_told_so(ros) -> None:
    """A driver publishing every tick with the same stamp (0, say) got one answer, then silence, and the only
    message blamed missing sensor data."""
    from behavior_node.node import REPEATS_TO_WARN

    node, log = _wandering_node_with_log()
    try:
        node.pub_cmd = _Spy()
        for _ in range(REPEATS_TO_WARN):
            _sensor_tick(node, 0.0)
        assert node.ticks == 1 and node.repeats_in_row == REPEATS_TO_WARN - 1 and log.warnings == []
        _sensor_tick(node, 0.0)
        assert node.ticks == 1 and len(log.warnings) == 1
        assert f"{REPEATS_TO_WARN} sensor pairs in a row stamped 0.000 s" in log.warnings[0]
        assert "increasing sensor time" in log.warnings[0]
        node.last_sensor_time = node._now() - 2 * node.sensor_timeout  # the watchdog then stops the robot
        node._check_stale()
        assert node.stopped_stale and node.pub_cmd.msgs[-1].twist.linear.x == 0.0
        assert f"{REPEATS_TO_WARN} sensor pairs arrived, every one stamped at or before" in log.warnings[-1]
        _sensor_tick(node, 0.1)  # a new stamp is answered, and the count starts again
        assert node.ticks == 2 and node.repeats_in_row == 0 and not node.stopped_stale
    finally:
        node.destroy_node()


def test_a_position_in_another_frame_is_read_and_reported_once(ros) -> None:
    import numpy as np

    from nerd_herd_ros.ros import convert
    from nerd_herd_ros.ros.stamps import to_time

    node, log = _wandering_node_with_log()
    try:
        node._on_pose(convert.pose_msg(to_time(1.0), "arena", np.array([1.0, 2.0, 0.5]), 0.05, 0.1))
        assert log.warnings == []
        for k in range(3):
            node._on_pose(convert.pose_msg(to_time(2.0 + k), "map", np.array([1.5, 2.5, 0.0]), 0.05, 0.1))
        assert len(log.warnings) == 1 and "frame 'map', not the contract's 'arena'" in log.warnings[0]
        assert node.pose[0].tolist() == pytest.approx([1.5, 2.5, 0.0]) and node.rejected["position"] == 0
    finally:
        node.destroy_node()


def _pair(node, t: float, bump: bool = False, scan_ok: bool = True, switches_ok: bool = True,
          switches_first: bool = False) -> None:
    import numpy as np

    from nerd_herd_ros.ros import convert
    from nerd_herd_ros.ros.stamps import to_time

    sw = np.zeros(11, dtype=np.uint8)
    sw[8:10] = 1  # ground sensed
    sw[0] = int(bump)
    scan = convert.ir_scan(to_time(t), "base_link", np.array([math.inf, math.inf]), 0.3, 0.3)
    if not scan_ok:
        scan.ranges = [0.1, 0.1, 0.1]  # three beams: dropped
    switches = convert.switches_msg(sw)
    if not switches_ok:
        switches.data = bytes(3)  # three elements: dropped
    first, second = (node._on_switches, node._on_ir) if switches_first else (node._on_ir, node._on_switches)
    first(switches if switches_first else scan)
    second(scan if switches_first else switches)


@pytest.mark.parametrize("case", ["scan", "switches", "scan-after-its-switches", "switches-before-their-scan"])
def test_a_dropped_message_does_not_shift_the_pairing(ros, case: str) -> None:
    """A tick whose scan (or switches) was dropped used to leave its other half to pair with the next tick's:
    every later tick then ran on the previous tick's switches (a bump answered a tick late)."""
    from behavior_node.node import BehaviorNode

    node = BehaviorNode(namespace="robot_0", parameter_overrides=_params({"task": "safe_wander"}))
    seen: list[tuple[float, bool]] = []
    step = node.ctrl.step

    def spy(obs):  # noqa: ANN001, ANN202
        seen.append((round(obs.t, 3), bool(obs.bump[0, 0])))
        return step(obs)

    try:
        node.ctrl.step = spy  # type: ignore[method-assign]
        drop_scan = case in ("scan", "scan-after-its-switches")
        first = case in ("scan-after-its-switches", "switches-before-their-scan")  # a driver publishing switches first
        _pair(node, 1.0, switches_first=first)
        _pair(node, 1.1, bump=True, scan_ok=not drop_scan, switches_ok=drop_scan, switches_first=first)
        for k, t in enumerate((1.2, 1.3, 1.4)):
            _pair(node, t, bump=k == 1, switches_first=first)
        assert seen == [(1.0, False), (1.2, False), (1.3, True), (1.4, False)]  # each tick with its own switches
        assert sum(node.rejected.values()) == 1
        assert node.unpaired_switches == (1 if case == "scan" else 0)
        assert node.unpaired_scans == (1 if case == "switches-before-their-scan" else 0)
    finally:
        node.destroy_node()


def test_silence_after_a_late_pair_is_reported_as_no_sensor_data(ros) -> None:
    """One late pair, then nothing: the stop blamed repeated stamps for what was silence."""

    node, log = _wandering_node_with_log()
    try:
        node.pub_cmd = _Spy()
        _sensor_tick(node, 5.0)
        _sensor_tick(node, 4.9)  # late: ignored
        node.last_sensor_time = node.last_repeat_time = node._now() - 2 * node.sensor_timeout
        node._check_stale()
        assert node.stopped_stale and "(no sensor data): stopping" in log.warnings[-1]
    finally:
        node.destroy_node()


def test_silence_is_reported_as_no_sensor_data(ros) -> None:

    node, log = _wandering_node_with_log()
    try:
        node.pub_cmd = _Spy()
        _sensor_tick(node, 5.0)
        node.last_sensor_time = node._now() - 2 * node.sensor_timeout
        node._check_stale()
        assert node.stopped_stale and "(no sensor data): stopping" in log.warnings[-1]
    finally:
        node.destroy_node()


def test_conditions_are_repeated_for_a_learner_that_starts_later(ros) -> None:
    from behavior_node.node import BehaviorNode

    node = BehaviorNode(namespace="robot_0",
                        parameter_overrides=_params({"task": "learned", "progress_period": 0.5}))
    try:
        node.pub_conditions = _Spy()
        for k in range(31):  # 3 s of ticks, the condition never changes
            _sensor_tick(node, 10.0 + 0.1 * k)
        assert len(node.pub_conditions.msgs) == 7  # at 10.0 (the first) and every 0.5 s after it
        assert len({bytes(m.data) for m in node.pub_conditions.msgs}) == 1
    finally:
        node.destroy_node()
