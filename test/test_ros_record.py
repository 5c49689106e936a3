"""The recorder over real DDS, checked with the independent reader ``rosbags``.

* no message dropped: 3 topics x 200 messages published = received = in the bag;
* QoS adapted to the publishers (best effort, latched) and stored as offered;
* sim_node and the recorder in one executor: the fleet's topics, types, rates on sim time;
* ``nerd_herd record`` as a process: SIGKILL leaves a recoverable file, SIGINT/SIGTERM finish the bag;
* unwritable path and full disk: non-zero exit, message naming the path;
* ``play``: republishes raw messages, with /clock.
"""

from __future__ import annotations

import errno
import os
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parent.parent

rosbags_rosbag2 = pytest.importorskip("rosbags.rosbag2")
rosbags_highlevel = pytest.importorskip("rosbags.highlevel")


def _spin_until(executor, cond, timeout: float) -> bool:
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        if cond():
            return True
        executor.spin_once(timeout_sec=0.01)
    return cond()


@pytest.fixture()
def executor(ros):
    from rclpy.executors import SingleThreadedExecutor

    ex = SingleThreadedExecutor()
    yield ex
    for node in list(ex.get_nodes()):
        ex.remove_node(node)
        node.destroy_node()
    ex.shutdown()


def _bag_messages(bag: Path) -> dict[str, list[tuple[int, object]]]:
    """topic -> [(log time, deserialized message)] read with rosbags."""
    out: dict[str, list[tuple[int, object]]] = {}
    with rosbags_highlevel.AnyReader([bag]) as ar:
        for conn, t, raw in ar.messages():
            out.setdefault(conn.topic, []).append((t, ar.deserialize(raw, conn.msgtype)))
    return out


def _stamp_ns(msg) -> int:
    return msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec


def test_no_message_dropped_and_qos_adapted(ros, executor, tmp_path: Path) -> None:
    from rclpy.node import Node
    from rclpy.qos import QoSDurabilityPolicy, QoSProfile, QoSReliabilityPolicy
    from rosgraph_msgs.msg import Clock
    from sensor_msgs.msg import LaserScan
    from std_msgs.msg import String, UInt8MultiArray

    from nerd_herd_ros.commands.record import _default_include
    from nerd_herd_ros.ros.recorder import DEFAULT_INCLUDE, Recorder
    from nerd_herd_ros.ros.stamps import to_time

    assert _default_include() == DEFAULT_INCLUDE  # the CLI's --help copy of the default topic set

    pub_node = Node("record_test_pub")
    executor.add_node(pub_node)
    reliable = QoSProfile(depth=10, reliability=QoSReliabilityPolicy.RELIABLE)
    ir = pub_node.create_publisher(LaserScan, "/robot_0/ir", reliable)
    sw = pub_node.create_publisher(UInt8MultiArray, "/robot_0/switches", reliable)
    clock = pub_node.create_publisher(Clock, "/clock", reliable)
    rx = pub_node.create_publisher(UInt8MultiArray, "/robot_0/radio/rx",
                                   QoSProfile(depth=10, reliability=QoSReliabilityPolicy.BEST_EFFORT))
    latched = pub_node.create_publisher(String, "/robot_0/behavior", QoSProfile(
        depth=1, reliability=QoSReliabilityPolicy.RELIABLE, durability=QoSDurabilityPolicy.TRANSIENT_LOCAL))
    other = pub_node.create_publisher(String, "/not/recorded", reliable)
    latched.publish(String(data="wander"))  # before the recorder exists: only transient local gets it

    bag = tmp_path / "bag"
    rec = Recorder.in_executor(executor, bag, use_sim_time=False, discovery_period=0.1)
    rec.start()
    pubs = (ir, sw, clock, rx, latched)
    assert _spin_until(executor, lambda: all(p.get_subscription_count() > 0 for p in pubs), 10.0), rec.topics
    assert "/not/recorded" not in rec.topics and "/rosout" not in rec.topics
    n = 200
    for i in range(n):
        t = to_time(i * 0.1)
        scan = LaserScan()
        scan.header.stamp = t
        scan.ranges = [float(i), 0.5]
        ir.publish(scan)
        sw.publish(UInt8MultiArray(data=bytes([i % 2] * 11)))
        c = Clock()
        c.clock = t
        clock.publish(c)
        if i % 10 == 0:
            rx.publish(UInt8MultiArray(data=bytes(9)))
        other.publish(String(data="x"))
        executor.spin_once(timeout_sec=0)
    want = {"/robot_0/ir": n, "/robot_0/switches": n, "/clock": n}
    assert _spin_until(executor, lambda: all(rec.received.get(k, 0) >= v for k, v in want.items())
                       and rec.received.get("/robot_0/behavior", 0) >= 1, 10.0), rec.received
    meta = rec.stop()
    assert rec.node not in executor.get_nodes()  # its own node left the executor

    # The recorder's counters, the bag's own metadata and the independent reader agree, with nothing dropped.
    for topic, count in want.items():
        assert rec.received[topic] == rec.recorded[topic] == count, topic
    assert rec.counts == rec.received
    assert {t.name: t.message_count for t in meta.topics}["/robot_0/ir"] == n
    with rosbags_rosbag2.Reader(bag) as r:
        conns = {c.topic: c for c in r.connections}
        assert conns["/robot_0/ir"].msgtype == "sensor_msgs/msg/LaserScan"
        assert conns["/robot_0/switches"].msgtype == "std_msgs/msg/UInt8MultiArray"
        assert conns["/clock"].msgtype == "rosgraph_msgs/msg/Clock"
        assert {t: conns[t].msgcount for t in want} == want
        assert conns["/robot_0/behavior"].msgcount == 1
        assert conns["/robot_0/radio/rx"].msgcount == rec.received["/robot_0/radio/rx"] >= 15
        # QoS: stored as offered by the publishers.
        (q_rx,) = conns["/robot_0/radio/rx"].ext.offered_qos_profiles
        assert q_rx.reliability.name == "BEST_EFFORT"
        (q_latched,) = conns["/robot_0/behavior"].ext.offered_qos_profiles
        assert q_latched.durability.name == "TRANSIENT_LOCAL" and q_latched.reliability.name == "RELIABLE"
        assert conns["/robot_0/ir"].digest.startswith("RIHS01_")
    msgs = _bag_messages(bag)
    scans = msgs["/robot_0/ir"]
    assert [m.ranges[0] for _, m in scans] == [float(i) for i in range(n)]  # in order, none missing
    for topic, items in msgs.items():
        times = [t for t, _ in items]
        assert times == sorted(times), f"log times of {topic} not monotonic"
    assert [_stamp_ns(m) for _, m in scans] == [i * 100_000_000 for i in range(n)]
    assert msgs["/robot_0/behavior"][0][1].data == "wander"


def test_sim_node_and_recorder_in_one_executor(ros, executor, tmp_path: Path) -> None:
    from rclpy.parameter import Parameter

    from nerd_herd_ros.ros.recorder import Recorder
    from sim_node.node import SimNode

    bag = tmp_path / "sim"
    rec = Recorder.in_executor(executor, bag, discovery_period=0.1)  # sim time
    rec.start()
    sim = SimNode(parameter_overrides=[Parameter("mode", value="free"), Parameter("real_time_factor", value=10.0),
                                       Parameter("robots.count", value=3)])
    executor.add_node(sim)
    rec.discover()  # subscribe right away rather than at the next discovery tick
    assert _spin_until(executor, lambda: (rec.sim_elapsed() or 0.0) >= 4.0, 30.0), rec.received
    meta = rec.stop()
    assert meta is not None and meta.custom_data["log_time"] == "sim"
    sim_seconds = meta.duration_ns * 1e-9
    assert 3.9 <= sim_seconds <= 4.6, sim_seconds
    expected = {
        "/robot_0/ir": ("sensor_msgs/msg/LaserScan", 10.0),
        "/robot_2/ir": ("sensor_msgs/msg/LaserScan", 10.0),
        "/robot_0/switches": ("std_msgs/msg/UInt8MultiArray", 10.0),
        "/robot_0/position": ("geometry_msgs/msg/PoseWithCovarianceStamped", 1.0),
        "/clock": ("rosgraph_msgs/msg/Clock", 10.0),
        "/ground_truth/poses": ("geometry_msgs/msg/PoseArray", 2.0),
        "/ground_truth/markers": ("visualization_msgs/msg/MarkerArray", 2.0),
    }
    with rosbags_rosbag2.Reader(bag) as r:
        conns = {c.topic: c for c in r.connections}
        for topic, (msgtype, hz) in expected.items():
            assert topic in conns, (topic, sorted(conns))
            assert conns[topic].msgtype == msgtype
            assert conns[topic].msgcount == pytest.approx(hz * sim_seconds, abs=max(2.0, 0.15 * hz * sim_seconds)), \
                topic
            assert conns[topic].msgcount == rec.received[topic]
        assert r.start_time < 100 * 10**9  # log times are sim time, not the epoch
    msgs = _bag_messages(bag)
    ir = msgs["/robot_0/ir"]
    assert all(t2 >= t1 for (t1, _), (t2, _) in zip(ir, ir[1:], strict=False))
    stamps = [_stamp_ns(m) for _, m in ir]
    assert all(b - a == 100_000_000 for a, b in zip(stamps, stamps[1:], strict=False))  # every tick, in order
    assert len(msgs["/ground_truth/poses"][-1][1].poses) == 3



def test_latched_message_before_the_first_clock_gets_sim_time_not_zero(ros, executor, tmp_path: Path) -> None:
    """A recorder joining a running sim-time graph: a latched, unstamped message (a behavior name) delivered
    before the first /clock is logged at the first clock reading, not at 0 (which made the bag start at 0)."""
    from rclpy.node import Node
    from rclpy.qos import QoSDurabilityPolicy, QoSProfile, QoSReliabilityPolicy
    from rosgraph_msgs.msg import Clock
    from std_msgs.msg import String

    from nerd_herd_ros.ros.recorder import Recorder
    from nerd_herd_ros.ros.stamps import to_time

    pub_node = Node("latched_before_clock")
    executor.add_node(pub_node)
    latched = QoSProfile(depth=1, reliability=QoSReliabilityPolicy.RELIABLE,
                         durability=QoSDurabilityPolicy.TRANSIENT_LOCAL)
    pub_behavior = pub_node.create_publisher(String, "/latched_t/behavior", latched)
    pub_clock = pub_node.create_publisher(Clock, "/clock", QoSProfile(depth=1,
                                                                      reliability=QoSReliabilityPolicy.RELIABLE))
    pub_behavior.publish(String(data="homing"))
    # chunk_interval bounds how long a message waits for the first time reading: long, for a loaded machine.
    rec = Recorder.in_executor(executor, tmp_path / "late", include=("/latched_t/**", "/clock"),
                               discovery_period=0.05, chunk_interval=10.0)
    rec.start()
    # The latched message arrives as soon as the recorder subscribes; /clock starts only afterwards.
    assert _spin_until(executor, lambda: rec.received.get("/latched_t/behavior", 0) == 1 and "/clock" in rec.topics,
                       20.0), rec.received
    t = 100.0
    end = time.monotonic() + 20.0
    while (rec.received.get("/clock", 0) < 5) and time.monotonic() < end:
        pub_clock.publish(Clock(clock=to_time(t)))
        t += 0.1
        _spin_until(executor, lambda: False, 0.02)
    meta = rec.stop()
    assert meta is not None and rec.received["/clock"] >= 5
    msgs = _bag_messages(tmp_path / "late")
    (log_time, msg), = msgs["/latched_t/behavior"]
    assert msg.data == "homing"
    assert log_time >= 100 * 10**9, log_time
    assert meta.starting_time_ns >= 100 * 10**9, meta.starting_time_ns


# -- the command as a process -------------------------------------------------------------------------------
def _record_process(out: Path, topic: str) -> subprocess.Popen[str]:
    env = dict(os.environ, PYTHONPATH=str(REPO))
    return subprocess.Popen([sys.executable, "-m", "nerd_herd_ros.cli", "record", "-o", str(out), "--topics", topic,
                             "--wall-time", "-q", "--discovery-period", "0.1"],
                            env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


def test_signals_kill_and_recovery(ros, tmp_path: Path) -> None:
    from mcap.exceptions import McapError
    from mcap.stream_reader import StreamReader
    from rclpy.node import Node
    from rclpy.qos import QoSProfile, QoSReliabilityPolicy
    from std_msgs.msg import String

    from nerd_herd_ros import cli
    from nerd_herd_ros.bag import reader

    node = Node("record_signal_test")
    qos = QoSProfile(depth=100, reliability=QoSReliabilityPolicy.RELIABLE)
    how = ("kill", "int", "term")
    pubs = {k: node.create_publisher(String, f"/sig_{k}/seq", qos) for k in how}
    procs = {k: _record_process(tmp_path / k, f"/sig_{k}/seq") for k in how}
    try:
        end = time.monotonic() + 30
        while time.monotonic() < end and not all(p.get_subscription_count() for p in pubs.values()):
            time.sleep(0.05)
        assert all(p.get_subscription_count() for p in pubs.values()), "recorders did not subscribe"
        rate, seconds, extra = 200.0, 3.0, 0.7
        sent_at: list[float] = []
        t0 = time.monotonic()
        n = int(rate * seconds)
        for i in range(int(rate * (seconds + extra))):
            while time.monotonic() < t0 + i / rate:
                time.sleep(0.0005)
            if i == n:  # the graceful ones get n messages, then their signal; the other one gets killed mid-stream
                time.sleep(0.2)
                procs["int"].send_signal(signal.SIGINT)
                procs["term"].send_signal(signal.SIGTERM)
            for k, p in pubs.items():
                if i < n or k == "kill":
                    p.publish(String(data=str(i)))
            sent_at.append(time.monotonic())
        killed_at = time.monotonic()
        procs["kill"].send_signal(signal.SIGKILL)
        results = {k: p.communicate(timeout=20) for k, p in procs.items()}
    finally:
        for p in procs.values():
            if p.poll() is None:
                p.kill()
        node.destroy_node()

    # SIGINT / SIGTERM: a finished bag, every message in it.
    for k in ("int", "term"):
        assert procs[k].returncode == 0, results[k]
        assert (tmp_path / k / "metadata.yaml").is_file()
        s = reader.summarize(tmp_path / k)
        assert s.complete and s.message_count == n, (k, s.message_count, n)
        with rosbags_rosbag2.Reader(tmp_path / k) as r:
            assert r.message_count == n
        assert "stopped by signal" in results[k][0]

    # SIGKILL: no summary, no metadata.yaml, but every chunk but the last one is on disk.
    assert procs["kill"].returncode == -signal.SIGKILL
    killed = tmp_path / "kill"
    assert not (killed / "metadata.yaml").exists()
    (mcap_file,) = killed.glob("*.mcap")
    stream_count = 0
    try:
        for rec in StreamReader(open(mcap_file, "rb")).records:  # noqa: SIM115
            stream_count += type(rec).__name__ == "Message"
    except (McapError, EOFError, ValueError):
        pass  # the file ends mid-record or without a footer: the reader stops there
    assert cli.main(["info", str(killed), "--recover", str(tmp_path / "recovered")]) == 0
    got = [int(m.data) for _, m in _bag_messages(tmp_path / "recovered")["/sig_kill/seq"]]
    assert got == list(range(got[0], got[0] + len(got))), "recovered messages are not contiguous"
    assert got[0] == 0
    assert len(got) >= stream_count > 0
    # Lost at most about the last chunk interval (1 s) before the kill, plus scheduling slack.
    last = got[-1]
    lost_window = killed_at - sent_at[last] if last < len(sent_at) - 1 else 0.0
    print(f"SIGKILL: {len(sent_at)} sent, {len(got)} recovered ({stream_count} by mcap's StreamReader), "
          f"last {lost_window:.2f} s before the kill lost")
    assert lost_window < 1.6, (last, n, lost_window)
    assert reader.summarize(tmp_path / "recovered").complete


def test_unwritable_path_exits_non_zero_naming_it(ros, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    from nerd_herd_ros import cli

    blocker = tmp_path / "a_file"
    blocker.write_text("")
    assert cli.main(["record", "-o", str(blocker / "bag"), "--wall-time", "-q"]) == 1
    err = capsys.readouterr().err
    assert str(blocker / "bag") in err and "Not a directory" in err


def test_full_disk_exits_non_zero_naming_the_file(ros, tmp_path: Path, capsys: pytest.CaptureFixture[str],
                                                  monkeypatch: pytest.MonkeyPatch) -> None:
    from rclpy.node import Node
    from std_msgs.msg import String

    from nerd_herd_ros import cli
    from nerd_herd_ros.bag import reader, writer

    real_open = open

    class FillsUp:
        """A file that accepts the MCAP header, then fails every write with ENOSPC."""

        def __init__(self, f) -> None:
            self.f = f
            self.writes = 0

        def write(self, data: bytes) -> int:
            self.writes += 1
            if self.writes > 1:
                raise OSError(errno.ENOSPC, "No space left on device")
            return self.f.write(data)

        def __getattr__(self, name: str):
            return getattr(self.f, name)

    monkeypatch.setattr(writer, "open", lambda *a, **k: FillsUp(real_open(*a, **k)), raising=False)
    node = Node("record_enospc_pub")
    pub = node.create_publisher(String, "/enospc/x", 10)
    done = threading.Event()

    def publish() -> None:
        while not done.is_set():
            pub.publish(String(data="x" * 100))
            time.sleep(0.005)

    th = threading.Thread(target=publish, daemon=True)
    th.start()
    try:
        code = cli.main(["record", "-o", str(tmp_path / "bag"), "--topics", "/enospc/x", "--wall-time", "-q",
                         "--chunk-interval", "0.2", "--duration", "20"])
    finally:
        done.set()
        th.join()
        node.destroy_node()
    err = capsys.readouterr().err
    assert code == 1, err
    assert str(tmp_path / "bag" / "bag_0.mcap") in err and "No space left on device" in err
    assert not (tmp_path / "bag" / "metadata.yaml").exists()
    assert reader.summarize(tmp_path / "bag").message_count == 0  # the header survived, nothing else


def test_play_republishes_raw_with_clock(ros, executor, tmp_path: Path) -> None:
    from rclpy.node import Node
    from rclpy.serialization import serialize_message
    from rosgraph_msgs.msg import Clock
    from sensor_msgs.msg import LaserScan

    from nerd_herd_ros import cli
    from nerd_herd_ros.bag import metadata as md
    from nerd_herd_ros.bag import msgdefs
    from nerd_herd_ros.bag.writer import BagWriter
    from nerd_herd_ros.ros.player import Player
    from nerd_herd_ros.ros.stamps import to_time

    bag = tmp_path / "bag"
    w = BagWriter(bag)
    qos = [md.qos_profile(reliability="reliable")]
    scan_type = "sensor_msgs/msg/LaserScan"
    ir = w.add_topic("/robot_0/ir", scan_type, msgdefs.message_definition(scan_type), offered_qos_profiles=qos)
    clk = w.add_topic("/clock", "rosgraph_msgs/msg/Clock", msgdefs.message_definition("rosgraph_msgs/msg/Clock"),
                      offered_qos_profiles=qos)
    n = 40
    for i in range(n):
        t_ns = 5_000_000_000 + i * 100_000_000
        c = Clock()
        c.clock = to_time(t_ns * 1e-9)
        w.write(clk, t_ns, t_ns, serialize_message(c))
        s = LaserScan()
        s.header.stamp = c.clock
        s.ranges = [float(i)]
        w.write(ir, t_ns + 1, t_ns, serialize_message(s))
    w.close()

    got: dict[str, list] = {"ir": [], "clock": []}
    sub_node = Node("play_test_sub")
    sub_node.create_subscription(LaserScan, "/robot_0/ir", lambda m: got["ir"].append(m), 100)
    sub_node.create_subscription(Clock, "/clock", lambda m: got["clock"].append(m), 100)
    executor.add_node(sub_node)
    for clock_flag in (False, True):
        got["ir"].clear()
        got["clock"].clear()
        player_node = Node("play_test_player")
        player = Player(player_node, bag, rate=10.0, clock=clock_flag)
        assert _spin_until(executor, lambda p=player: all(x.get_subscription_count() for x in p.publishers.values()),
                           10.0)
        th = threading.Thread(target=player.play)
        th.start()
        want_clocks = 2 * n if clock_flag else n  # --clock: one per distinct log time
        _spin_until(executor, lambda th=th, want=want_clocks: not th.is_alive() and len(got["ir"]) >= n
                    and len(got["clock"]) >= want, 10.0)
        th.join()
        assert [m.ranges[0] for m in got["ir"]] == [float(i) for i in range(n)]
        clocks = [m.clock.sec * 10**9 + m.clock.nanosec for m in got["clock"]]
        assert clocks == sorted(clocks) and clocks[0] == 5_000_000_000
        assert len(clocks) == want_clocks
        assert player.published["/robot_0/ir"] == n
        player_node.destroy_node()
    # The command itself (nobody listening): plays the whole bag fast and reports it.
    assert cli.main(["play", str(bag), "--rate", "100", "--delay", "0"]) == 0


def test_play_skips_a_log_time_beyond_ros_time_counted_not_crashing(ros, executor, tmp_path: Path,
                                                                     capsys: pytest.CaptureFixture[str]) -> None:
    from rclpy.node import Node
    from rclpy.serialization import serialize_message
    from rosgraph_msgs.msg import Clock
    from std_msgs.msg import String

    from nerd_herd_ros import cli
    from nerd_herd_ros.bag import metadata as md
    from nerd_herd_ros.bag import msgdefs
    from nerd_herd_ros.bag.writer import BagWriter
    from nerd_herd_ros.ros.player import MAX_LOG_TIME_NS, Player

    assert MAX_LOG_TIME_NS == (2**31 - 1) * 1_000_000_000 + 999_999_999  # the largest builtin_interfaces/Time
    bag = tmp_path / "bag"
    w = BagWriter(bag)
    qos = [md.qos_profile(reliability="reliable")]
    string_type = "std_msgs/msg/String"
    ch = w.add_topic("/note", string_type, msgdefs.message_definition(string_type), offered_qos_profiles=qos)
    n = 5
    times = [1_000_000_000 + i * 10_000_000 for i in range(n)] + [MAX_LOG_TIME_NS + 1, 2**63]
    for i, t_ns in enumerate(times):
        w.write(ch, t_ns, t_ns, serialize_message(String(data=str(i))))
    w.close()

    got: dict[str, list] = {"note": [], "clock": []}
    sub_node = Node("play_bad_time_sub")
    sub_node.create_subscription(String, "/note", lambda m: got["note"].append(m.data), 100)
    sub_node.create_subscription(Clock, "/clock", lambda m: got["clock"].append(m), 100)
    executor.add_node(sub_node)
    player_node = Node("play_bad_time_player")
    try:
        player = Player(player_node, bag, rate=1.0, clock=True)
        assert _spin_until(executor, lambda: all(x.get_subscription_count() for x in player.publishers.values()),
                           10.0)
        result: dict[str, object] = {}

        def run() -> None:
            try:
                result["counts"] = player.play(should_stop=lambda: time.monotonic() > deadline)
            except BaseException as exc:  # the failure is asserted below
                result["error"] = exc

        deadline = time.monotonic() + 20.0
        th = threading.Thread(target=run)
        th.start()
        _spin_until(executor, lambda: not th.is_alive() and len(got["note"]) >= n and len(got["clock"]) >= n, 15.0)
        th.join()
        assert "error" not in result, result.get("error")
        assert time.monotonic() < deadline  # finished, not waiting for the corrupt log times
        assert got["note"] == [str(i) for i in range(n)]
        assert player.published["/note"] == n
        assert player.rejected_times == 2
        assert [c.clock.sec * 10**9 + c.clock.nanosec for c in got["clock"]] == times[:n]
    finally:
        player_node.destroy_node()
    # The command reports the skipped messages and still ends normally.
    capsys.readouterr()
    assert cli.main(["play", str(bag), "--clock", "--delay", "0"]) == 0
    out = capsys.readouterr()
    assert "published 5 messages" in out.out and "2 messages skipped" in out.out


@pytest.mark.parametrize(("flag", "value"), [
    ("--chunk-interval", "nan"), ("--chunk-interval", "inf"), ("--chunk-interval", "0"), ("--chunk-interval", "-1"),
    ("--duration", "nan"), ("--duration", "inf"), ("--duration", "0"), ("--duration", "x"),
    ("--discovery-period", "0"), ("--discovery-period", "nan"), ("--discovery-period", "-0.5"),
    ("--chunk-size", "0"), ("--chunk-size", "-5"), ("--chunk-size", "1.5"), ("--chunk-size", "nan"),
])
def test_record_flags_must_be_finite_and_in_range(flag: str, value: str, tmp_path: Path,
                                                  capsys: pytest.CaptureFixture[str]) -> None:
    """Checked while parsing (no ROS started): exit 2, the message names the flag."""
    from nerd_herd_ros import cli

    with pytest.raises(SystemExit) as e:
        cli.main(["record", "-o", str(tmp_path / "bag"), "--wall-time", "-q", f"{flag}={value}"])
    assert e.value.code == 2
    assert flag in capsys.readouterr().err
    assert not (tmp_path / "bag").exists()


@pytest.mark.parametrize(("chunk_size", "chunk_interval"), [(0, 1.0), (1, float("nan")), (1, float("inf")),
                                                            (1, 0.0), (-1, 1.0)])
def test_bag_writer_rejects_bad_chunking(tmp_path: Path, chunk_size: int, chunk_interval: float) -> None:
    from nerd_herd_ros.bag.writer import BagWriter

    with pytest.raises(ValueError, match="chunk"):
        BagWriter(tmp_path / "b", chunk_size=chunk_size, chunk_interval=chunk_interval)
