"""learner_node over real DDS: reinforcement changes the selected behavior and the published table,
events and condition changes are paired whatever their order, bad input is dropped and counted, the table
survives restarts, an unusable table file is never overwritten, start_fresh sets it aside."""

from __future__ import annotations

import json
import math
import os
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

REPO = Path(__file__).resolve().parent.parent
INITIAL = 50.0  # Table 8.2
U = 1.0 / 3.0  # default weight of R_E


def _make(overrides: dict[str, object] | None = None, namespace: str = "robot_0"):
    from rclpy.parameter import Parameter

    from learner_node.node import LearnerNode

    params = {"table_file": ""}
    params.update(overrides or {})
    return LearnerNode(namespace=namespace, parameter_overrides=[Parameter(k, value=v) for k, v in params.items()])


class Driver:
    """Plays behavior_node for /robot_0: publishes conditions, events, progress; records the learner's output."""

    def __init__(self, robot: str = "/robot_0") -> None:
        from rclpy.node import Node
        from rclpy.qos import QoSDurabilityPolicy, QoSProfile, QoSReliabilityPolicy
        from rosgraph_msgs.msg import Clock
        from std_msgs.msg import Float32MultiArray, String, UInt8MultiArray

        from nerd_herd_ros.ros import learning_convert as lc

        self.lc = lc
        self.node = Node("driver")
        latched = QoSProfile(depth=1, reliability=QoSReliabilityPolicy.RELIABLE,
                             durability=QoSDurabilityPolicy.TRANSIENT_LOCAL)
        self.pub_conditions = self.node.create_publisher(UInt8MultiArray, f"{robot}/conditions", 10)
        self.pub_events = self.node.create_publisher(String, f"{robot}/events", 10)
        self.pub_progress = self.node.create_publisher(Float32MultiArray, f"{robot}/progress", 10)
        self.pub_clock = self.node.create_publisher(Clock, "/clock", 10)
        self.behaviors: list[str] = []
        self.tables: list[np.ndarray] = []
        self.node.create_subscription(String, f"{robot}/selected_behavior", lambda m: self.behaviors.append(m.data),
                                      latched)
        self.node.create_subscription(Float32MultiArray, f"{robot}/learner/table",
                                      lambda m: self.tables.append(lc.table_from_msg(m)), latched)

    def connected(self) -> bool:
        pubs = (self.pub_conditions, self.pub_events, self.pub_progress)
        return all(p.get_subscription_count() > 0 for p in pubs) and bool(self.tables)

    def condition(self, c: int) -> None:
        self.pub_conditions.publish(self.lc.condition_msg(c))

    def event(self, name: str) -> None:
        from std_msgs.msg import String

        self.pub_events.publish(String(data=name))

    def progress(self, home: float, intruder: float) -> None:
        self.pub_progress.publish(self.lc.progress_msg(home, intruder))


def _spin_until(executor, cond, wall_timeout: float = 10.0) -> bool:
    end = time.monotonic() + wall_timeout
    while time.monotonic() < end:
        if cond():
            return True
        executor.spin_once(timeout_sec=0.01)
    return bool(cond())


def _spin_for(executor, seconds: float) -> None:
    end = time.monotonic() + seconds
    while time.monotonic() < end:
        executor.spin_once(timeout_sec=0.01)


@pytest.fixture()
def executor(ros):
    from rclpy.executors import SingleThreadedExecutor

    ex = SingleThreadedExecutor()
    yield ex
    for node in list(ex.get_nodes()):
        ex.remove_node(node)
        node.destroy_node()
    ex.shutdown()


def _start(executor, learner) -> Driver:
    driver = Driver()
    executor.add_node(learner)
    executor.add_node(driver.node)
    assert _spin_until(executor, driver.connected), "driver and learner did not discover each other"
    return driver


def _expected(changes: dict[tuple[int, int], float]) -> np.ndarray:
    table = np.full((16, 4), INITIAL)
    for (c, b), v in changes.items():
        table[c, b] = v
    return table


def test_reinforcement_changes_selection_and_published_table(ros, executor) -> None:
    learner = _make()
    d = _start(executor, learner)
    np.testing.assert_allclose(d.tables[-1], _expected({}))
    d.condition(0)  # 0000: no intruder, no puck, away from home, day
    assert _spin_until(executor, lambda: d.behaviors[-1:] == ["safe_wandering"])
    # Unreinforced events (no condition change, so each waits event_window for one) try every behavior once.
    for nxt in ("homing", "dispersion", "resting", "safe_wandering"):
        d.event("fell_asleep")
        assert _spin_until(executor, lambda nxt=nxt: d.behaviors[-1:] == [nxt]), (nxt, d.behaviors)
    np.testing.assert_allclose(d.tables[-1], _expected({}))
    # A negative event credits (0000, safe_wandering) and the learner turns to the best remaining behavior.
    d.event("dropped_puck_away")
    assert _spin_until(executor, lambda: d.behaviors[-1:] == ["homing"]), d.behaviors
    assert _spin_until(executor, lambda: d.tables[-1][0, 0] < INITIAL)
    np.testing.assert_allclose(d.tables[-1], _expected({(0, 0): INITIAL - 60 * U}), rtol=1e-6)
    # A positive one credits (0000, homing), which stays selected (republished as a fresh selection).
    n = len(d.behaviors)
    d.event("grasped_puck")
    assert _spin_until(executor, lambda: d.tables[-1][0, 1] > INITIAL)
    np.testing.assert_allclose(d.tables[-1], _expected({(0, 0): INITIAL - 60 * U, (0, 1): INITIAL + 30 * U}),
                               rtol=1e-6)
    assert _spin_until(executor, lambda: len(d.behaviors) > n and d.behaviors[-1] == "homing")
    np.testing.assert_allclose(learner.learner.table()[0], d.tables[-1], rtol=1e-6)
    assert learner.events_applied == 6


@pytest.mark.parametrize("event_first", [False, True], ids=["condition-first", "event-first"])
def test_event_and_condition_change_are_paired(ros, executor, event_first: bool) -> None:
    learner = _make({"event_window": 0.5, "strategy": "heterogeneous"})
    d = _start(executor, learner)
    d.condition(0)
    assert _spin_until(executor, lambda: d.behaviors[-1:] == ["safe_wandering"])

    def both(event: str, condition: int) -> None:
        first, second = ((lambda: d.event(event)), (lambda: d.condition(condition)))
        if not event_first:
            first, second = second, first
        first()
        _spin_for(executor, 0.1)  # the first half arrives and waits for its partner
        second()

    # Grasp: have-puck? becomes true.  The credit goes to the pair that was running, (0000, safe_wandering).
    both("grasped_puck", 0b0100)
    assert _spin_until(executor, lambda: not np.allclose(d.tables[-1], INITIAL))
    _spin_for(executor, 0.2)
    np.testing.assert_allclose(d.tables[-1], _expected({(0, 0): INITIAL + 30 * U}), rtol=1e-6)
    assert learner.learner.active_conditions[0] == 0b0100
    # Drop at home: have-puck? false, at-home? true; credit to (0100, safe_wandering), selected after the grasp.
    both("dropped_puck_at_home", 0b0010)
    assert _spin_until(executor, lambda: d.tables[-1][4, 0] > INITIAL)
    _spin_for(executor, 0.2)
    np.testing.assert_allclose(d.tables[-1], _expected({(0, 0): INITIAL + 30 * U, (4, 0): INITIAL + 60 * U}),
                               rtol=1e-6)
    assert learner.learner.active_conditions[0] == 0b0010
    # Each pair reached the learner as one observation: one selection per condition, no spurious ones.
    sel = learner.learner.selections()[0]
    assert sel.sum() == 3 and sel[0, 0] == sel[4, 0] == sel[2, 0] == 1, sel


def test_progress_estimator_reinforces_through_the_node(ros, executor) -> None:
    learner = _make({"progress.period": 0.2})
    d = _start(executor, learner)
    d.progress(3.0, math.inf)
    d.condition(0b0100)  # carrying a puck: the homing estimator R_H is active
    assert _spin_until(executor, lambda: d.behaviors[-1:] == ["safe_wandering"])
    home = 3.0
    end = time.monotonic() + 1.0
    while time.monotonic() < end:
        home -= 0.02  # 0.4 m/s towards home, well above progress.min_change per period
        d.progress(home, math.inf)
        _spin_for(executor, 0.05)
    assert _spin_until(executor, lambda: d.tables[-1][4, 0] > INITIAL)
    assert d.tables[-1][4, 0] >= INITIAL + 2 * 3.0 * U - 1e-4  # at least two periods of +n, weighted by w
    assert np.count_nonzero(d.tables[-1] != INITIAL) == 1


def test_bad_input_is_dropped_and_counted(ros, executor) -> None:
    from std_msgs.msg import Float32MultiArray, UInt8MultiArray

    learner = _make({"event_window": 0.0})
    d = _start(executor, learner)
    d.event("grasped_puck")  # before any condition: nothing to credit
    short = UInt8MultiArray()
    short.data = [1, 0, 0]
    d.pub_conditions.publish(short)
    wide = UInt8MultiArray()
    wide.data = [0, 3, 0, 0]
    d.pub_conditions.publish(wide)
    d.event("bump")
    d.event("grasped-puck")
    nan = Float32MultiArray()
    nan.data = [math.nan, 1.0]
    d.pub_progress.publish(nan)
    expect = {"conditions": 2, "events": 2, "progress": 1, "events_before_conditions": 1}
    assert _spin_until(executor, lambda: learner.dropped == expect), learner.dropped
    assert learner.events_applied == 0
    np.testing.assert_allclose(learner.learner.table()[0], INITIAL)
    # Still working.
    d.condition(0)
    assert _spin_until(executor, lambda: d.behaviors[-1:] == ["safe_wandering"])
    d.event("woke_up_away")
    assert _spin_until(executor, lambda: d.tables[-1][0, 0] < INITIAL)


def test_periodic_publication(ros, executor) -> None:
    learner = _make({"publish_period": 0.2, "behavior_period": 0.2})
    d = _start(executor, learner)
    d.condition(0)
    assert _spin_until(executor, lambda: d.behaviors[-1:] == ["safe_wandering"])
    nb, nt = len(d.behaviors), len(d.tables)
    _spin_for(executor, 1.0)
    assert len(d.behaviors) - nb >= 3 and len(d.tables) - nt >= 3
    assert set(d.behaviors) == {"safe_wandering"}


def test_follows_sim_time(ros, executor) -> None:
    from rosgraph_msgs.msg import Clock

    from nerd_herd_ros.ros.stamps import to_time

    learner = _make({"use_sim_time": True})
    d = _start(executor, learner)
    t = 1000.0

    def advance(seconds: float) -> None:
        nonlocal t
        end = t + seconds
        while t < end - 1e-9:
            t += 0.05
            d.pub_clock.publish(Clock(clock=to_time(t)))
            _spin_for(executor, 0.01)

    advance(0.5)
    d.condition(0)
    ticks = learner.ticks
    advance(3.0)
    assert learner._learner_t is not None and 1000.0 < learner._learner_t <= t + 1e-6
    assert learner.ticks - ticks == pytest.approx(30, abs=6)  # 10 Hz of simulated time


# -- persistence ------------------------------------------------------------------------------------------

def _drive_directly(node, condition: int, event: str | None = None) -> None:
    """Feed a message to the node's callbacks without DDS (event_window 0 applies it at once)."""
    from nerd_herd_ros.ros import learning_convert as lc

    node._on_conditions(lc.condition_msg(condition))
    if event is not None:
        node._on_event(lc.event_msg(event))


def test_table_survives_a_restart(ros, executor, tmp_path: Path) -> None:
    from nerd_herd_ros.learning.persistence import read_snapshot

    path = tmp_path / "robot_0_learner.json"
    first = _make({"table_file": str(path), "event_window": 0.0})
    assert first.restored == "new file"
    _drive_directly(first, 0, "dropped_puck_away")
    _drive_directly(first, 0b0100, "grasped_puck")
    learned = first.learner.table()[0]
    visits = first.learner.visits()[0]
    assert not np.allclose(learned, INITIAL)
    first.destroy_node()  # saves
    snap = read_snapshot(path, "progress")
    np.testing.assert_array_equal(snap.table, learned)
    np.testing.assert_array_equal(snap.visits, visits)

    second = _make({"table_file": str(path)})
    assert second.restored.startswith("restored")
    np.testing.assert_array_equal(second.learner.table()[0], learned)
    np.testing.assert_array_equal(second.learner.selections()[0], snap.selections)
    d = _start(executor, second)  # the restored table is published at start (transient local)
    np.testing.assert_allclose(d.tables[-1], learned, rtol=1e-6)


def test_periodic_save(ros, tmp_path: Path) -> None:
    path = tmp_path / "t.json"
    node = _make({"table_file": str(path), "event_window": 0.0, "save_period": 0.3})
    try:
        _drive_directly(node, 0, "woke_up_away")
        node._tick()
        assert node.saves == 0 and not path.exists()  # not due yet
        time.sleep(0.35)
        node._tick()
        assert node.saves == 1 and path.exists()
        node._tick()
        assert node.saves == 1
    finally:
        node.destroy_node()
    assert node.saves >= 2  # and once more on shutdown


def test_corrupt_file_is_never_overwritten(ros, tmp_path: Path) -> None:
    from learner_node.node import TableFileRejected
    from nerd_herd_ros.learning.persistence import read_snapshot

    path = tmp_path / "robot_0_learner.json"
    garbage = b'{"format": "nerd_herd_ros.learning.robot-table", "version": 1, "payl'
    path.write_bytes(garbage)
    with pytest.raises(TableFileRejected, match="start_fresh") as info:
        _make({"table_file": str(path)})
    assert str(path) in str(info.value)
    assert path.read_bytes() == garbage  # left in place, untouched: the next start refuses again
    with pytest.raises(TableFileRejected):
        _make({"table_file": str(path)})
    assert sorted(p.name for p in tmp_path.iterdir()) == [path.name, path.name + ".lock"]

    # The explicit way out: quarantined (kept, renamed), then a fresh table.
    node = _make({"table_file": str(path), "start_fresh": True})
    assert "quarantined" in node.restored
    aside = [p for p in tmp_path.iterdir() if ".corrupt-" in p.name]
    assert len(aside) == 1 and aside[0].read_bytes() == garbage
    np.testing.assert_allclose(node.learner.table()[0], INITIAL)
    node.destroy_node()
    np.testing.assert_allclose(read_snapshot(path).table, INITIAL)
    assert aside[0].read_bytes() == garbage


def test_tampered_and_mismatched_files_are_refused(ros, tmp_path: Path) -> None:
    from learner_node.node import TableFileRejected

    path = tmp_path / "t.json"
    node = _make({"table_file": str(path), "strategy": "heterogeneous", "event_window": 0.0})
    _drive_directly(node, 0, "dropped_puck_away")
    node.destroy_node()
    saved = path.read_bytes()
    with pytest.raises(TableFileRejected, match="heterogeneous"):
        _make({"table_file": str(path), "strategy": "progress"})
    assert path.read_bytes() == saved
    fresh = _make({"table_file": str(path), "strategy": "progress", "start_fresh": True})
    fresh.destroy_node()  # a valid table of another strategy is set aside (not called corrupt)
    (aside,) = [p for p in tmp_path.iterdir() if ".set-aside-" in p.name]
    assert aside.read_bytes() == saved
    os.replace(aside, path)
    doc = json.loads(saved)
    doc["payload"]["table"][0][0] = 99.0  # checksum no longer matches
    path.write_text(json.dumps(doc))
    with pytest.raises(TableFileRejected, match="checksum"):
        _make({"table_file": str(path), "strategy": "heterogeneous"})


def test_start_fresh_sets_a_valid_table_aside(ros, tmp_path: Path) -> None:
    from nerd_herd_ros.learning.persistence import read_snapshot

    path = tmp_path / "t.json"
    node = _make({"table_file": str(path), "event_window": 0.0})
    _drive_directly(node, 0, "dropped_puck_away")
    learned = node.learner.table()[0]
    node.destroy_node()
    fresh = _make({"table_file": str(path), "start_fresh": True})
    np.testing.assert_allclose(fresh.learner.table()[0], INITIAL)
    aside = [p for p in tmp_path.iterdir() if ".set-aside-" in p.name]
    assert len(aside) == 1
    np.testing.assert_array_equal(read_snapshot(aside[0]).table, learned)
    assert not path.exists()  # until the fresh node saves
    fresh.destroy_node()
    np.testing.assert_allclose(read_snapshot(path).table, INITIAL)


@pytest.mark.parametrize("contents", ["not json", None])
def test_start_fresh_that_cannot_move_the_file_aside_is_a_rejection(ros, tmp_path: Path, contents,
                                                                   monkeypatch: pytest.MonkeyPatch) -> None:
    """E.g. another user's table in a sticky /tmp: rename fails with EPERM; a clear refusal (exit 3),
    the file untouched, not an OSError traceback."""
    from learner_node.node import TableFileRejected

    path = tmp_path / "t.json"
    if contents is None:
        _make({"table_file": str(path)}).destroy_node()  # a valid table
    else:
        path.write_text(contents)
    before = path.read_bytes()

    def refuse(src, dst):  # noqa: ANN001, ANN202
        raise PermissionError(1, "Operation not permitted", str(src))

    monkeypatch.setattr(os, "rename", refuse)
    with pytest.raises(TableFileRejected, match="start_fresh"):
        _make({"table_file": str(path), "start_fresh": True})
    assert path.read_bytes() == before


def test_one_file_one_learner(ros, tmp_path: Path) -> None:
    from learner_node.node import TableFileRejected

    path = tmp_path / "t.json"
    node = _make({"table_file": str(path)})
    try:
        with pytest.raises(TableFileRejected, match="in use"):
            _make({"table_file": str(path)}, namespace="robot_1")
    finally:
        node.destroy_node()
    _make({"table_file": str(path)}).destroy_node()  # the lock went with the node


def test_one_file_one_learner_through_a_symlink_too(ros, tmp_path: Path) -> None:
    """The lock was taken beside the link while the saves went to its target: two learners wrote one file."""
    from learner_node.node import TableFileRejected

    real = tmp_path / "store" / "robot_0.json"
    real.parent.mkdir()
    link = tmp_path / "current.json"
    link.symlink_to(real)
    node = _make({"table_file": str(real)})
    try:
        with pytest.raises(TableFileRejected, match="in use"):
            _make({"table_file": str(link)}, namespace="robot_1")
    finally:
        node.destroy_node()
    other = _make({"table_file": str(link)})
    try:
        assert other.table_path == real
    finally:
        other.destroy_node()
    assert link.is_symlink() and real.is_file()  # saved through the link, the link kept


def test_an_unusable_lock_file_is_a_rejection_not_a_traceback(ros, tmp_path: Path) -> None:
    from learner_node.node import TableFileRejected

    path = tmp_path / "t.json"
    (tmp_path / "t.json.lock").mkdir()  # or a file another user left without write permission
    with pytest.raises(TableFileRejected, match="lock"):
        _make({"table_file": str(path)})


def test_a_table_file_with_a_nul_byte_is_a_config_error(ros) -> None:
    from nerd_herd_ros.params import ConfigError

    # A params file can write "a\0b" (YAML escape); os calls refuse it with a bare ValueError (a traceback).
    with pytest.raises(ConfigError, match="table_file"):
        _make({"table_file": "robot\x00.json"})


def test_defaults_from_the_namespace(ros, tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    from rclpy.parameter import Parameter

    from learner_node.node import LearnerNode

    monkeypatch.setenv("ROS_HOME", str(tmp_path))
    node = LearnerNode(namespace="robot_3", parameter_overrides=[Parameter("event_window", value=0.0)])
    try:
        assert node.robot_id == 3
        assert node.table_path == tmp_path / "nerd_herd" / "robot_3_learner.json"
        assert node.get_parameter("strategy").value == "progress"
        assert node.get_parameter("events.grasped_puck").value == 30.0
    finally:
        node.destroy_node()
    assert (tmp_path / "nerd_herd" / "robot_3_learner.json").exists()
    other = _make({"robot_id": 7, "table_file": ""}, namespace="fleet")
    try:
        assert other.robot_id == 7 and other.table_path is None
    finally:
        other.destroy_node()


def test_clock_jump_keeps_the_learning(ros) -> None:
    node = _make({"event_window": 0.0})
    try:
        _drive_directly(node, 0, "dropped_puck_away")
        learned = node.learner.table()[0]
        node._observe(node._learner_t - 100.0, 0, None)  # the simulation restarted
        assert node.clock_jumps == 1
        np.testing.assert_array_equal(node.learner.table()[0], learned)
        assert node.learner.behaviors[0] >= 0
    finally:
        node.destroy_node()


# -- the executable ---------------------------------------------------------------------------------------

def _run(*args: str, timeout: float = 30.0) -> subprocess.CompletedProcess[str]:
    env = dict(os.environ, PYTHONPATH=str(REPO))
    return subprocess.run([sys.executable, "-m", "learner_node.node", *args], env=env, capture_output=True,
                          text=True, timeout=timeout)


def test_help() -> None:
    res = _run("--help")
    assert res.returncode == 0, res.stderr
    for name in ("table_file", "start_fresh", "save_period", "publish_period", "strategy", "progress.period"):
        assert name in res.stdout


@pytest.mark.parametrize(
    ("arg", "field"),
    [("publish_period:=45.0", "publish_period"), ("strategy:=sarsa", "strategy"),
     ("robot_id:=abc", "robot_id"), ("weight_events:=0.9", "weight_events")],
)
def test_bad_config_exits_2_naming_the_field(ros, arg: str, field: str) -> None:
    res = _run("--ros-args", "-p", "table_file:=''", "-p", arg)
    assert res.returncode == 2, (res.returncode, res.stderr)
    assert field in res.stderr


def test_unusable_file_exits_3(ros, tmp_path: Path) -> None:
    path = tmp_path / "t.json"
    path.write_text("not json")
    res = _run("--ros-args", "-r", "__ns:=/robot_0", "-p", f"table_file:={path}")
    assert res.returncode == 3, (res.returncode, res.stderr)
    assert "start_fresh" in res.stderr and str(path) in res.stderr
    assert path.read_text() == "not json"
