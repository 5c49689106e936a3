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
    """Guard ``node``'s ``/clock`` handling, now and whenever ``use_sim_time`` is turned on later; the guard.

    rclpy's time source subscribes with its ``clock_callback`` when ``use_sim_time`` becomes true and
    destroys the subscription when it becomes false: the guard replaces that method on the node's time
    source (so a later subscription gets it too) and the callback of the subscription there is now.
    Calling it again returns the guard already installed; None for a node without a time source.
    """
    source = getattr(node, "_time_source", None)
    if source is None:
        return None
    current = vars(source).get("clock_callback")
    if isinstance(current, SimClockGuard):
        return current
    guard = SimClockGuard(node, source.clock_callback)
    source.clock_callback = guard
    sub = getattr(source, "_clock_sub", None)
    if sub is not None:
        sub.callback = guard
    return guard
