"""Test-wide setup: DDS isolation, the ``ros`` fixture and marker.

DDS discovery is global to a machine and a domain: two test runs (or a test run
and a developer's running nodes) on the same ROS_DOMAIN_ID see each other's
topics.  So, before anything imports rclpy, this picks a domain id unique to
this run (derived from the pid; CI may set its own) and keeps discovery on
localhost.  Subprocesses started by tests inherit both variables.

A run started from a script's background job (``cmd &``) inherits SIGINT
ignored, and Python then installs no KeyboardInterrupt handler, nor do the
programs the tests start.  The tests of what Ctrl-C does need it, so the
default handler is put back here (the tests' subprocesses then start with
SIGINT at its default action).
"""

from __future__ import annotations

import os
import signal
import time
from pathlib import Path

import pytest

# Domain ids 1..101: avoids 0 (the default that everything else uses) and stays
# within the range whose DDS ports are valid for every RMW.  pid and clock mixed,
# so that two runs started side by side rarely agree.
if not os.environ.get("ROS_DOMAIN_ID"):
    os.environ["ROS_DOMAIN_ID"] = str(1 + (os.getpid() + int(time.time())) % 101)
os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
if signal.getsignal(signal.SIGINT) is signal.SIG_IGN:
    signal.signal(signal.SIGINT, signal.default_int_handler)


def pytest_collection_modifyitems(config: pytest.Config, items: list[pytest.Item]) -> None:
    """Mark every test in a ``test_ros_*.py`` file with ``ros``."""
    for item in items:
        if Path(item.path).name.startswith("test_ros_"):
            item.add_marker(pytest.mark.ros)


@pytest.fixture(scope="session")
def ros():
    """rclpy, initialised once for the whole session; skips if rclpy is missing."""
    try:
        import rclpy
    except ImportError as exc:  # no ROS on this machine: skip, don't error
        pytest.skip(f"rclpy not importable: {exc}")
    rclpy.init()
    try:
        yield rclpy
    finally:
        rclpy.try_shutdown()
