"""sim_node over real DDS: sensor topics at their rates, commands move robots, bad input is survived."""

from __future__ import annotations

import math
import os
import subprocess
import sys
import time
from collections import defaultdict
from pathlib import Path

import numpy as np
import pytest

REPO = Path(__file__).resolve().parent.parent


def _make(ros, overrides: dict[str, object]):
    from rclpy.parameter import Parameter

    from sim_node.node import SimNode

    return SimNode(parameter_overrides=[Parameter(k, value=v) for k, v in overrides.items()])


class Probe:
    """A test node: counts messages on robot topics and drives robot_0."""

    def __init__(self, ros, n: int, lockstep_answer: bool = False, v: float = 0.0) -> None:
        from geometry_msgs.msg import PoseArray, PoseWithCovarianceStamped, TwistStamped
        from rclpy.node import Node
        from rclpy.qos import qos_profile_sensor_data
        from rosgraph_msgs.msg import Clock
        from sensor_msgs.msg import LaserScan
        from std_msgs.msg import UInt8MultiArray

        self.node = Node("probe")
        self.counts: dict[str, int] = defaultdict(int)
        self.poses: list[np.ndarray] = []
        self.gt: list[np.ndarray] = []
        self.clock = 0.0
        self.v = v
        self.lockstep_answer = lockstep_answer
        self.cmd_pubs = [self.node.create_publisher(TwistStamped, f"/robot_{i}/cmd_vel", 10) for i in range(n)]
        self.tx_pub = self.node.create_publisher(UInt8MultiArray, "/robot_0/radio/tx", 10)
        qos = qos_profile_sensor_data
        for i in range(n):
            self.node.create_subscription(LaserScan, f"/robot_{i}/ir", self._count(f"ir{i}", i), qos)
            self.node.create_subscription(UInt8MultiArray, f"/robot_{i}/switches", self._count(f"sw{i}"), qos)
            self.node.create_subscription(PoseWithCovarianceStamped, f"/robot_{i}/position", self._pose(i), qos)
            self.node.create_subscription(UInt8MultiArray, f"/robot_{i}/radio/rx", self._count(f"rx{i}"), qos)
        self.node.create_subscription(Clock, "/clock", self._clock, 10)
        self.node.create_subscription(PoseArray, "/ground_truth/poses", self._gt, 10)
        self.send = True

    def _count(self, key: str, robot: int | None = None):
        def cb(msg) -> None:
            self.counts[key] += 1
            if robot is not None and self.send:
                from nerd_herd_ros.ros.convert import twist_stamped

                self.cmd_pubs[robot].publish(twist_stamped(msg.header.stamp, "base_link", self.v, 0.0))

        return cb

    def _pose(self, i: int):
        from nerd_herd_ros.ros.convert import pose_from_msg

        def cb(msg) -> None:
            self.counts[f"pose{i}"] += 1
            if i == 0:
                self.poses.append(pose_from_msg(msg))

        return cb

    def _clock(self, msg) -> None:
        self.clock = msg.clock.sec + msg.clock.nanosec * 1e-9

    def _gt(self, msg) -> None:
        self.gt.append(np.array([[p.position.x, p.position.y] for p in msg.poses]))


def _spin_until(executor, cond, wall_timeout: float) -> None:
    end = time.monotonic() + wall_timeout
    while time.monotonic() < end and not cond():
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


def test_free_mode_rates_and_motion(ros, executor) -> None:
    sim = _make(ros, {"mode": "free", "real_time_factor": 5.0, "robots.count": 2, "pucks.count": 0,
                      "robots.start": "region", "robots.start_region": [1.5, 1.5, 3.5, 3.5],
                      "radio.loss": 0.0, "radio.corruption": 0.0})
    probe = Probe(ros, 2, v=0.15)
    executor.add_node(sim)
    executor.add_node(probe.node)
    _spin_until(executor, lambda: probe.clock >= 8.0, 60.0)
    t = probe.clock
    assert t >= 8.0, f"sim time only reached {t}"
    # Sensor topics at their configured rates (10 Hz IR/switches, 1 Hz position fixes).
    for key in ("ir0", "sw0", "ir1", "sw1"):
        assert probe.counts[key] == pytest.approx(10 * t, rel=0.15), (key, probe.counts[key], t)
    assert probe.counts["pose0"] == pytest.approx(t, abs=2)
    # robot_0 was driven forward: its true and estimated positions moved.
    assert len(probe.gt) >= 2
    moved = np.linalg.norm(probe.gt[-1][0] - probe.gt[0][0])
    assert moved > 0.3, moved
    est = np.linalg.norm(probe.poses[-1][:2] - probe.poses[0][:2])
    assert est > 0.2, est


def test_lockstep_follows_commands(ros, executor) -> None:
    sim = _make(ros, {"mode": "lockstep", "robots.count": 3, "lockstep_timeout": 2.0, "duration": 3.0})
    probe = Probe(ros, 3, v=0.1)
    # The probe answers every robot's IR message with a command stamped like it (a minimal controller).
    executor.add_node(sim)
    executor.add_node(probe.node)
    _spin_until(executor, lambda: sim.done, 60.0)
    assert sim.done
    assert sim.sim.t == pytest.approx(3.0)
    assert sim.lockstep_timeouts == 0
    # Lockstep: one IR message per tick (31 ticks; tick 0 may be lost before discovery or sent again,
    # the last may still be in flight when the run ends).
    assert 29 <= probe.counts["ir0"] <= 32


def test_bad_commands_are_dropped_and_counted(ros, executor) -> None:
    from std_msgs.msg import UInt8MultiArray

    sim = _make(ros, {"mode": "free", "real_time_factor": 5.0, "robots.count": 1, "pucks.count": 0})
    probe = Probe(ros, 1, v=math.nan)
    executor.add_node(sim)
    executor.add_node(probe.node)
    _spin_until(executor, lambda: probe.clock >= 1.0, 30.0)
    garbage = UInt8MultiArray()
    garbage.data = b"\x01\x02\x03"
    probe.tx_pub.publish(garbage)
    probe.v = 10.0  # far above the speed limit: clamped
    _spin_until(executor, lambda: probe.clock >= 2.0, 30.0)
    assert 0 < sim.rejected_commands <= probe.counts["ir0"]  # at most one per command sent
    assert sim.sim.command_stats.non_finite == 0  # the node never hands a nan to the simulator
    assert sim.sim.command_stats.clamped > 0
    assert sim.rejected_packets == 1
    assert probe.clock >= 2.0  # still running
    speed = np.linalg.norm(sim.sim.ground_truth().velocities[0, :2])
    assert speed <= sim.cfg.robots.max_speed * 1.5

    # one bad message is one rejection, however many ticks pass before the next command
    from rclpy.time import Time

    from nerd_herd_ros.ros.convert import twist_stamped

    probe.send = False
    _spin_until(executor, lambda: False, 0.3)  # let commands in flight arrive
    before = sim.rejected_commands
    probe.cmd_pubs[0].publish(twist_stamped(Time(seconds=probe.clock).to_msg(), "base_link", math.inf, 0.0))
    t0 = probe.clock
    _spin_until(executor, lambda: probe.clock >= t0 + 1.0, 30.0)
    assert sim.rejected_commands == before + 1
    assert sim.cmd.v[0] == 0.0  # stopped


def test_watchdog_stops_and_resumes(ros, executor) -> None:
    sim = _make(ros, {"mode": "free", "real_time_factor": 5.0, "robots.count": 1, "pucks.count": 0,
                      "robots.start": "region", "robots.start_region": [2.0, 2.0, 3.0, 3.0],
                      "actuation.command_timeout": 0.5, "actuation.turn_noise": 0.0})
    probe = Probe(ros, 1, v=0.1)
    executor.add_node(sim)
    executor.add_node(probe.node)
    _spin_until(executor, lambda: probe.clock >= 1.5, 30.0)
    assert np.linalg.norm(sim.sim.ground_truth().velocities[0, :2]) > 0.05
    probe.send = False
    _spin_until(executor, lambda: probe.clock >= 3.0, 30.0)
    assert np.linalg.norm(sim.sim.ground_truth().velocities[0, :2]) < 1e-6
    probe.send = True
    _spin_until(executor, lambda: probe.clock >= 4.0, 30.0)
    assert np.linalg.norm(sim.sim.ground_truth().velocities[0, :2]) > 0.05


def _run_node(*ros_args: str, timeout: float = 60.0) -> subprocess.CompletedProcess[str]:
    env = dict(os.environ, PYTHONPATH=str(REPO))
    cmd = [sys.executable, "-m", "sim_node.node", "--ros-args", *ros_args]
    return subprocess.run(cmd, env=env, capture_output=True, text=True, timeout=timeout)


@pytest.mark.parametrize(
    ("arg", "field"),
    [
        ("robots.count:=abc", "robots.count"),
        ("arena.width:=-3.0", "arena.width"),
        ("radio.loss:=1.5", "radio.loss"),
        ("robots.start:=sideways", "robots.start"),
        ("pucks.pile:=[1.0,2.0]", "pucks.pile"),
    ],
)
def test_bad_config_fails_naming_the_field(ros, arg: str, field: str) -> None:
    res = _run_node("-p", arg)
    assert res.returncode == 2, res.stderr
    assert field in res.stderr


@pytest.mark.parametrize("contents", [None, "x: [1, 2\n", "/**:\n  ros__parameters:\n    duration: [1, a]\n"])
def test_missing_or_unparsable_params_file_is_one_line_and_exit_2(ros, tmp_path, contents: str | None) -> None:
    path = tmp_path / "sim.yaml"
    if contents is not None:
        path.write_text(contents)
    res = _run_node("--params-file", str(path))
    assert res.returncode == 2, res.stderr
    assert "Traceback" not in res.stderr and str(path) in res.stderr
    assert res.stderr.startswith("sim_node: invalid configuration:")


def test_unplaceable_world_fails(ros) -> None:
    res = _run_node("-p", "robots.count:=400", "-p", "arena.width:=2.0", "-p", "arena.height:=2.0",
                    "-p", "arena.home:=[0.0,0.0,1.0,1.0]", "-p", "pucks.pile:=[1.5,1.5,0.3]")
    assert res.returncode == 2, res.stderr
    assert "robots.count" in res.stderr


def test_default_world_runs_from_the_executable(ros) -> None:
    res = _run_node("-p", "mode:=free", "-p", "real_time_factor:=50.0", "-p", "duration:=2.0")
    assert res.returncode == 0, res.stderr
    assert "2.0 s simulated" in res.stdout
