"""How a node executable ends on a signal (nerd_herd_ros.ros.run): SIGINT and SIGTERM stop it at once with
exit 0, even while its spin has nothing to wake it (simulated time with no /clock); SIGUSR1 prints its
stacks and does not stop it."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time

import pytest


def _start(*ros_args: str) -> subprocess.Popen[bytes]:
    node = subprocess.Popen([sys.executable, "-m", "behavior_node.node", "--ros-args", "-r", "__ns:=/robot_0",
                             *ros_args], env=dict(os.environ), stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    assert node.stderr is not None
    line = node.stderr.readline().decode()  # its start-up line: the node is spinning
    assert "behavior_node" in line, line
    return node


def _stop(node: subprocess.Popen[bytes]) -> str:
    assert node.stderr is not None
    try:
        node.wait(timeout=20)
    finally:
        if node.poll() is None:
            node.kill()
            node.wait()
    return node.stderr.read().decode()


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM], ids=["SIGINT", "SIGTERM"])
@pytest.mark.parametrize("sim_time", [False, True], ids=["wall_time", "sim_time_without_clock"])
def test_a_signal_stops_a_node_at_once_even_with_nothing_due(ros, sig: signal.Signals, sim_time: bool) -> None:
    """On simulated time with no /clock the node's timers never come due and its spin waits without a
    timeout: only the signal can wake it (rclpy's own handlers are off, see nerd_herd_ros.ros.run)."""
    node = _start("-p", f"use_sim_time:={str(sim_time).lower()}")
    time.sleep(0.5)
    t0 = time.monotonic()
    node.send_signal(sig)
    err = _stop(node)
    assert node.returncode == 0, err
    assert time.monotonic() - t0 < 10.0  # at once, not never: without the waker it waits for ever
    assert "Traceback" not in err, err


def test_a_node_started_ignoring_sigint_still_stops_on_it(ros) -> None:
    """A background job starts with SIGINT ignored; Ctrl-C and the fleet stop nodes with SIGINT all the same."""
    node = subprocess.Popen([sys.executable, "-m", "behavior_node.node", "--ros-args", "-r", "__ns:=/robot_0"],
                            env=dict(os.environ), stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
                            preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_IGN))
    assert node.stderr is not None
    assert "behavior_node" in node.stderr.readline().decode()
    node.send_signal(signal.SIGINT)
    err = _stop(node)
    assert node.returncode == 0, err


def test_every_node_prints_its_stacks_on_sigusr1_and_still_stops_on_sigint(ros) -> None:
    node = _start()
    node.send_signal(signal.SIGUSR1)
    time.sleep(1.0)
    assert node.poll() is None  # the dump does not end the node
    node.send_signal(signal.SIGINT)
    err = _stop(node)
    assert node.returncode == 0, err
    assert "most recent call first" in err and "in run_node" in err, err


@pytest.mark.parametrize("second", [signal.SIGINT, signal.SIGTERM], ids=["SIGINT", "SIGTERM"])
def test_a_second_signal_does_not_cut_the_teardown_short(ros, tmp_path, second: signal.Signals) -> None:
    """A learner_node that gets a second signal 2 ms after the first still saves its table and exits 0 (the
    second used to raise KeyboardInterrupt inside destroy_node: exit -2, a traceback, no table file)."""
    table = tmp_path / "robot_0_learner.json"
    node = subprocess.Popen([sys.executable, "-m", "learner_node.node", "--ros-args", "-r", "__ns:=/robot_0",
                             "-p", f"table_file:={table}"], env=dict(os.environ), stdout=subprocess.DEVNULL,
                            stderr=subprocess.PIPE)
    assert node.stderr is not None
    deadline = time.monotonic() + 30
    while time.monotonic() < deadline:  # up: its start-up line names the table file
        line = node.stderr.readline().decode()
        if not line or "strategy" in line:
            break
    node.send_signal(signal.SIGINT)
    time.sleep(0.002)
    node.send_signal(second)
    err = _stop(node)
    assert node.returncode == 0, err
    assert "Traceback" not in err, err
    assert table.exists(), err


def test_the_third_signal_aborts_a_teardown_that_hangs(ros) -> None:
    from nerd_herd_ros.ros.run import StopRequest

    stop = StopRequest()
    stop(signal.SIGINT, None)
    assert stop.requested
    stop(signal.SIGTERM, None)  # the second: still only a request
    with pytest.raises(KeyboardInterrupt):
        stop(signal.SIGINT, None)
    for first, code in ((signal.SIGTERM, 143), (signal.SIGINT, 130)):  # the exit status of the first signal
        stop = StopRequest()
        for _ in range(StopRequest.ABORT - 1):
            stop(first, None)
        with pytest.raises(KeyboardInterrupt) as info:
            stop(signal.SIGINT, None)
        assert getattr(info.value, "exit_code", None) == code


HANGING_DESTROY = """
import sys, time
import rclpy.node
from nerd_herd_ros.ros import run
run.TEARDOWN_LIMIT = 1.0
def hang(self):
    time.sleep(60)  # as rcl's node destruction was seen to hang in the DDS layer
rclpy.node.Node.destroy_node = hang
from behavior_node.node import main
sys.exit(main([sys.argv[0], "--ros-args", "-r", "__ns:=/robot_97"]))
"""
# robot_97: the process exits without destroying its DDS participant, whose topics other participants keep
# seeing until its lease runs out; no other test uses that namespace.


def test_a_teardown_that_hangs_prints_its_stacks_and_exits(ros) -> None:
    """Past TEARDOWN_LIMIT a node whose ROS teardown hangs prints where and exits 1 instead of waiting to be
    killed (CI saw a behavior_node stuck in rclpy's destroy_node for the fleet's whole 10 s grace)."""
    node = subprocess.Popen([sys.executable, "-c", HANGING_DESTROY], env=dict(os.environ),
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    assert node.stderr is not None
    assert "behavior_node" in node.stderr.readline().decode()
    t0 = time.monotonic()
    node.send_signal(signal.SIGINT)
    err = _stop(node)
    assert node.returncode == 1, err
    assert time.monotonic() - t0 < 15.0
    assert "in hang" in err and "in run_node" in err, err
