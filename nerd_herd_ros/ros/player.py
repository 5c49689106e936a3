"""Replay a bag: republish its serialized messages on their topics, timed by their log times.

Messages are published raw (``Publisher.publish(bytes)``): never decoded.
Timing follows the bag's log times scaled by ``rate`` (2.0 = twice as fast).
Time for the subscribers: with ``clock=True`` a ``/clock`` message carrying
each message's log time is published before it (and a recorded ``/clock``
topic is not replayed, so there is one clock); otherwise a ``/clock`` topic
recorded in the bag is replayed like any other, which is the simulator's own
sim time.  Either way, nodes with ``use_sim_time`` run on the bag's sim time.

A message whose log time a ``builtin_interfaces/Time`` cannot carry (beyond
2^31 s: its ``sec`` is an int32) is corrupt: it is skipped, neither waited for
nor published (with ``clock=True`` its /clock would wrap to a negative time, or
fail the message's field check), and counted in :attr:`Player.rejected_times`
with a throttled warning.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Iterable
from pathlib import Path
from typing import Any

from rclpy.node import Node
from rclpy.qos import QoSDurabilityPolicy, QoSHistoryPolicy, QoSProfile, QoSReliabilityPolicy

from nerd_herd_ros.bag import reader
from nerd_herd_ros.ros.recorder import compile_patterns, message_class

CLOCK_TOPIC = "/clock"
#: The latest log time (ns) a builtin_interfaces/Time can carry (int32 sec); later ones are corrupt.
MAX_LOG_TIME_NS = (2**31 - 1) * 1_000_000_000 + 999_999_999


def publisher_qos(offered: list[dict]) -> QoSProfile:
    """The QoS to republish with: what the recorded publishers offered (reliable/latched when all were)."""
    reliable = not offered or all(p.get("reliability") == "reliable" for p in offered)
    latched = bool(offered) and all(p.get("durability") == "transient_local" for p in offered)
    return QoSProfile(
        history=QoSHistoryPolicy.KEEP_LAST, depth=1 if latched else 10,
        reliability=QoSReliabilityPolicy.RELIABLE if reliable else QoSReliabilityPolicy.BEST_EFFORT,
        durability=QoSDurabilityPolicy.TRANSIENT_LOCAL if latched else QoSDurabilityPolicy.VOLATILE)


class Player:
    """Republish bag ``bag`` through publishers created on ``node``."""

    def __init__(self, node: Node, bag: str | Path, *, rate: float = 1.0, topics: Iterable[str] | None = None,
                 clock: bool = False) -> None:
        if not rate > 0:
            raise ValueError(f"rate must be > 0, got {rate}")
        self.node = node
        self.bag = Path(bag)
        self.rate = float(rate)
        self.clock = clock
        rx = compile_patterns(topics) if topics else None
        chans = reader.channels(self.bag)
        self.skipped: dict[str, str] = {}
        self.publishers: dict[str, Any] = {}
        for topic, ch in sorted(chans.items()):
            if rx is not None and not rx.match(topic):
                continue
            if clock and topic == CLOCK_TOPIC:
                continue
            try:
                cls = message_class(ch.type)
            except (ImportError, AttributeError, ValueError) as exc:
                self.skipped[topic] = f"type {ch.type} not importable ({exc})"
                continue
            self.publishers[topic] = node.create_publisher(cls, topic, publisher_qos(ch.offered_qos_profiles))
        self._clock_pub = None
        if clock:
            from rosgraph_msgs.msg import Clock

            self._clock_cls = Clock
            self._clock_pub = node.create_publisher(Clock, CLOCK_TOPIC, QoSProfile(
                depth=1, reliability=QoSReliabilityPolicy.RELIABLE))
        self.published: dict[str, int] = dict.fromkeys(self.publishers, 0)
        #: Messages skipped for a log time beyond :data:`MAX_LOG_TIME_NS` (over every :meth:`play`).
        self.rejected_times = 0

    def _publish_clock(self, t_ns: int) -> None:
        from builtin_interfaces.msg import Time

        msg = self._clock_cls()
        msg.clock = Time(sec=t_ns // 1_000_000_000, nanosec=t_ns % 1_000_000_000)
        self._clock_pub.publish(msg)  # type: ignore[union-attr]

    def play(self, should_stop: Callable[[], bool] = lambda: False, delay: float = 0.0) -> dict[str, int]:
        """Publish every selected message at its time; returns messages published per topic."""
        topics = set(self.publishers)
        if not topics and self._clock_pub is None:
            return self.published
        t_wall0 = time.monotonic() + max(0.0, delay)
        first: int | None = None
        last_clock = -1
        pubs = self.publishers
        for m in reader.iter_messages(self.bag, topics=None if self._clock_pub else topics):
            if m.log_time > MAX_LOG_TIME_NS:
                self.rejected_times += 1
                self.node.get_logger().warning(
                    f"{m.topic}: log time {m.log_time} ns is beyond what a ROS time can carry (2^31 s): message "
                    f"skipped; {self.rejected_times} skipped so far", throttle_duration_sec=5.0)
                continue
            if first is None:
                first = m.log_time
            due = t_wall0 + (m.log_time - first) * 1e-9 / self.rate
            while True:
                if should_stop():
                    return self.published
                wait = due - time.monotonic()
                if wait <= 0:
                    break
                time.sleep(min(wait, 0.05))
            if self._clock_pub is not None and m.log_time > last_clock:
                self._publish_clock(m.log_time)
                last_clock = m.log_time
            pub = pubs.get(m.topic)
            if pub is not None:
                pub.publish(m.data)
                self.published[m.topic] += 1
        return self.published
