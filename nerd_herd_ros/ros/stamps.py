"""Simulation seconds <-> builtin_interfaces/Time."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from builtin_interfaces.msg import Time

_NS = 1_000_000_000


def to_time(t: float) -> Time:
    ns = int(round(t * _NS))
    return Time(sec=ns // _NS, nanosec=ns % _NS)


def to_seconds(stamp: Time) -> float:
    return stamp.sec + stamp.nanosec * 1e-9


def to_ns(t: float) -> int:
    return int(round(t * _NS))


def seconds_reader(clock: Any) -> Callable[[], float]:
    """A function returning ``clock``'s time in seconds, cheaply (several calls per control tick).

    Reads the clock's rcl handle directly (as ``rclpy.clock.Clock.now`` does, without building a ``Time``);
    falls back to ``now()`` for clocks without one.
    """
    handle = getattr(clock, "handle", None)
    get_now = getattr(handle, "get_now", None)
    if get_now is None:
        return lambda: clock.now().nanoseconds * 1e-9
    return lambda: get_now().nanoseconds * 1e-9
