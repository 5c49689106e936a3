"""A ``/clock`` message rclpy cannot hold must not end a node on sim time.

rclpy's ``TimeSource`` turns each ``/clock`` message into a ``Time``, which
refuses negative seconds with a ``ValueError`` raised out of the executor's
spin: one such message (a garbled bag, a stray publisher) ended every node
with ``use_sim_time``, and a supervisor restarting them met it again.
:func:`guard_sim_clock` wraps the time source's subscription so that such a
message is dropped, counted and logged (throttled) instead.
"""

from __future__ import annotations

from typing import Any

from rclpy.node import Node


class SimClockGuard:
    """Counts the ``/clock`` messages rejected for a node (see :func:`guard_sim_clock`)."""

    def __init__(self, node: Node, inner: Any) -> None:
        self.node = node
        self.rejected = 0
        self._inner = inner

    def __call__(self, msg: Any) -> None:
        stamp = msg.clock
        if stamp.sec < 0:  # builtin_interfaces/Time.sec is an int32; nanosec is unsigned
            self.rejected += 1
            self.node.get_logger().warning(
                f"/clock: dropped a message with a negative time ({stamp.sec} s, {stamp.nanosec} ns; "
                f"{self.rejected} so far); sim time keeps its last value", throttle_duration_sec=5.0)
            return
        self._inner(msg)


def guard_sim_clock(node: Node) -> SimClockGuard | None:
    """Wrap ``node``'s ``/clock`` subscription, if it has one (``use_sim_time`` is on); returns the guard.

    Call it once ``use_sim_time`` has its final value: rclpy creates the subscription when the parameter
    becomes true.  Calling it again returns the guard already installed.
    """
    source = getattr(node, "_time_source", None)
    sub = getattr(source, "_clock_sub", None)
    if sub is None:
        return None
    if isinstance(sub.callback, SimClockGuard):
        return sub.callback
    guard = SimClockGuard(node, sub.callback)
    sub.callback = guard
    return guard
