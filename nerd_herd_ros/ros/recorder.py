"""The recorder: every matching topic of a running graph into a rosbag2-compatible MCAP bag.

Use it on its own (``nerd_herd record``) or inside another program::

    rec = Recorder(node_or_context, "runs/bag1", include=DEFAULT_INCLUDE)
    executor.add_node(rec.node)   # only if the recorder created its own node
    rec.start()
    ...                           # spin the executor
    meta = rec.stop()             # finishes the bag (summary, metadata.yaml)
    rec.received, rec.recorded    # per-topic counters, for "no message dropped" checks

How it records: a wall-clock timer discovers topics
(``get_topic_names_and_types``) that match the include patterns and not the
exclude patterns and have at least one publisher; each gets one raw
subscription (``raw=True``: the CDR bytes as DDS delivered them, never
decoded) with a QoS adapted to the publishers' offers, as rosbag2 does:
reliable if every publisher is reliable, else best effort; transient local if
every publisher is (latched topics), else volatile; a deep history so that a
busy executor does not lose messages.  Per message the callback takes the
receive time from the node's clock (sim time when the node uses sim time),
reads the header stamp straight out of the CDR bytes for stamped types
(``publish_time``; the receive time for others), and appends to the open chunk.
On sim time, an unstamped message that arrives before time has started (a
latched topic delivered on subscription, before the first /clock) is held and
logged at the first time reading rather than at 0 (held at most
``chunk_interval`` seconds, then written at 0).

Patterns: ``*`` matches within one name segment, ``**`` across segments,
``?`` one character; a pattern without wildcards is an exact topic name.
"""

from __future__ import annotations

import importlib
import re
import struct
import threading
import time
from collections.abc import Callable, Iterable
from pathlib import Path
from typing import Any

from rclpy.callback_groups import MutuallyExclusiveCallbackGroup
from rclpy.clock import Clock, ClockType
from rclpy.context import Context
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import (
    QoSDurabilityPolicy,
    QoSHistoryPolicy,
    QoSLivelinessPolicy,
    QoSProfile,
    QoSReliabilityPolicy,
)

from nerd_herd_ros.bag import metadata as md
from nerd_herd_ros.bag import msgdefs
from nerd_herd_ros.bag.writer import DEFAULT_CHUNK_INTERVAL, DEFAULT_CHUNK_SIZE, BagError, BagWriter
from nerd_herd_ros.ros.simclock import guard_sim_clock

#: Everything of the fleet: all robots' topics (sensors, commands, behavior, learner tables), /clock, ground truth.
DEFAULT_INCLUDE: tuple[str, ...] = ("/robot_*/**", "/clock", "/ground_truth/**", "/**/learner/table")

#: Discovery runs every FAST_DISCOVERY_PERIOD s during the first FAST_DISCOVERY_WINDOW s after start().
FAST_DISCOVERY_PERIOD = 0.05
FAST_DISCOVERY_WINDOW = 3.0

#: First field types whose value is the message's time stamp (at CDR offset 0).
_STAMP_FIELDS = frozenset({"std_msgs/Header", "builtin_interfaces/Time"})
_LE, _BE = struct.Struct("<iI"), struct.Struct(">iI")


def compile_patterns(patterns: Iterable[str]) -> re.Pattern[str] | None:
    """Topic glob patterns -> one regex (None for no patterns)."""
    parts = []
    for p in patterns:
        p = p.strip()
        if not p:
            continue
        if not p.startswith("/"):
            p = "/" + p
        rx = ""
        i = 0
        while i < len(p):
            if p.startswith("**", i):
                rx += ".*"
                i += 2
            elif p[i] == "*":
                rx += "[^/]*"
                i += 1
            elif p[i] == "?":
                rx += "[^/]"
                i += 1
            else:
                rx += re.escape(p[i])
                i += 1
        parts.append(rx)
    if not parts:
        return None
    return re.compile("^(?:" + "|".join(parts) + ")$")


def message_class(type_name: str) -> Any:
    """``pkg/msg/Type`` -> the generated Python message class."""
    pkg, ns, name = msgdefs.split_type(type_name)
    return getattr(importlib.import_module(f"{pkg}.{ns}"), name)


_IDL_TO_MSG = {"boolean": "bool", "octet": "byte", "float": "float32", "double": "float64"}


def _msg_field_type(idl: str) -> tuple[str, str | None]:
    """rosidl Python field type (``sequence<float, 3>``, ``int32[4]``, ``pkg/Type``) -> (.msg type, nested)."""
    array = ""
    m = re.fullmatch(r"sequence<(.+?)(?:, (\d+))?>", idl)
    if m:
        idl, array = m.group(1), f"[<={m.group(2)}]" if m.group(2) else "[]"
    m = re.fullmatch(r"(.+)\[(\d+)\]", idl)
    if m:
        idl, array = m.group(1), f"[{m.group(2)}]"
    m = re.fullmatch(r"(w?string)<(\d+)>", idl)
    if m:
        idl = f"{m.group(1)}<={m.group(2)}"
    base = _IDL_TO_MSG.get(idl, idl)
    nested = base if "/" in base else None
    return base + array, nested


def definition_from_class(type_name: str) -> str:
    """A ``ros2msg`` definition generated from the message class, for types without installed .msg files.

    Fields only (constants and comments are not available at runtime).
    """
    seen: set[str] = set()

    def text_of(name: str) -> tuple[str, list[str]]:
        cls = message_class(name)
        lines, deps = [], []
        for fname, ftype in cls.get_fields_and_field_types().items():
            t, nested = _msg_field_type(ftype)
            lines.append(f"{t} {fname}")
            if nested:
                deps.append(nested)
        return "\n".join(lines) + "\n", sorted(set(deps))

    def recurse(name: str) -> str:
        text, deps = text_of(name)
        for d in deps:
            if d not in seen:
                seen.add(d)
                text += "\n" + msgdefs.DELIMITER + f"MSG: {d}\n" + recurse(d)
        return text

    return recurse(type_name)


def offered_profile(qos: QoSProfile) -> dict[str, Any]:
    """An offered QoS profile (from ``get_publishers_info_by_topic``) in rosbag2's serialised form."""
    def name(policy: Any, names: tuple[str, ...]) -> str:
        n = getattr(policy, "name", str(policy)).lower()
        return n if n in names else "unknown"

    def ns(d: Any) -> int:
        return int(getattr(d, "nanoseconds", 0))

    return md.qos_profile(
        history=name(qos.history, md.HISTORY), depth=int(qos.depth),
        reliability=name(qos.reliability, md.RELIABILITY), durability=name(qos.durability, md.DURABILITY),
        deadline_ns=ns(qos.deadline), lifespan_ns=ns(qos.lifespan),
        liveliness=name(qos.liveliness, md.LIVELINESS),
        liveliness_lease_duration_ns=ns(qos.liveliness_lease_duration),
        avoid_ros_namespace_conventions=bool(qos.avoid_ros_namespace_conventions))


def subscription_qos(offered: list[QoSProfile], depth: int) -> QoSProfile:
    """A subscription QoS that matches every offering publisher (rosbag2's adapt_request_to_offers)."""
    reliable = bool(offered) and all(q.reliability == QoSReliabilityPolicy.RELIABLE for q in offered)
    latched = bool(offered) and all(q.durability == QoSDurabilityPolicy.TRANSIENT_LOCAL for q in offered)
    return QoSProfile(
        history=QoSHistoryPolicy.KEEP_LAST, depth=depth,
        reliability=QoSReliabilityPolicy.RELIABLE if reliable else QoSReliabilityPolicy.BEST_EFFORT,
        durability=QoSDurabilityPolicy.TRANSIENT_LOCAL if latched else QoSDurabilityPolicy.VOLATILE,
        liveliness=QoSLivelinessPolicy.AUTOMATIC)


class Recorder:
    """Record matching topics of the graph into the bag directory ``out_dir``.

    ``node_or_context``: an existing :class:`rclpy.node.Node` to create the
    subscriptions on (spun by its owner's executor), or a
    :class:`rclpy.context.Context` / None (the default context), in which case
    the recorder creates its own node ``node_name`` (with ``use_sim_time``),
    available as :attr:`node`, which the caller adds to an executor.

    Counters: :attr:`received` (topic -> messages delivered to the recorder)
    and :attr:`recorded` (topic -> messages written to the bag).  After a
    write error (full disk, ...) recording stops, :attr:`error` holds the
    :class:`BagError`, ``on_error`` is called, and :meth:`stop` raises it.
    """

    def __init__(self, node_or_context: Node | Context | None, out_dir: str | Path, *,
                 include: Iterable[str] = DEFAULT_INCLUDE, exclude: Iterable[str] = (),
                 discovery_period: float = 0.5, depth: int = 1000,
                 chunk_size: int = DEFAULT_CHUNK_SIZE, chunk_interval: float = DEFAULT_CHUNK_INTERVAL,
                 fsync: bool = False, node_name: str = "nerd_herd_recorder", use_sim_time: bool = False,
                 custom_data: dict[str, str] | None = None,
                 on_error: Callable[[BagError], None] | None = None) -> None:
        if isinstance(node_or_context, Node):
            self.node = node_or_context
            self._own_node = False
        else:
            self.node = Node(node_name, context=node_or_context,
                             parameter_overrides=[Parameter("use_sim_time", value=bool(use_sim_time))])
            self._own_node = True
        guard_sim_clock(self.node)  # a negative /clock time would end the recording (rclpy's TimeSource)
        self.out_dir = Path(out_dir)
        self.include = tuple(include)
        self.exclude = tuple(exclude)
        self._include_rx = compile_patterns(self.include)
        self._exclude_rx = compile_patterns(self.exclude)
        self.discovery_period = float(discovery_period)
        self.depth = int(depth)
        self.chunk_size = chunk_size
        self.chunk_interval = chunk_interval
        self.fsync = fsync
        self.custom_data = dict(custom_data or {})
        self.on_error = on_error
        self.error: BagError | None = None
        self.writer: BagWriter | None = None
        self.received: dict[str, int] = {}
        self.types: dict[str, str] = {}
        self.first_clock_ns: int | None = None
        self.last_clock_ns: int | None = None
        #: Unstamped messages that arrived while sim time had not started (the clock read 0 and no /clock was
        #: recorded yet), e.g. latched topics delivered on subscription: (channel, data, wall time received).
        #: They are written with the first time reading (see :meth:`_write_held`).
        self._held: list[tuple[int, bytes, float]] = []
        self._lock = threading.Lock()
        self._active = False
        self._stopped = False
        self._subs: dict[str, Any] = {}
        self._skipped: set[str] = set()
        self._warned: set[str] = set()
        self._timers: list[Any] = []
        self._group = MutuallyExclusiveCallbackGroup()
        self._result: md.BagMetadata | None = None
        self.started_wall: float | None = None
        self._clock = self.node.get_clock()

    @classmethod
    def in_executor(cls, executor: Any, out_dir: str | Path, *, use_sim_time: bool = True,
                    **kwargs: Any) -> Recorder:
        """A recorder with its own node (sim time by default) in ``executor``'s context, added to it."""
        rec = cls(executor.context, out_dir, use_sim_time=use_sim_time, **kwargs)
        executor.add_node(rec.node)
        return rec

    # -- lifecycle ------------------------------------------------------------------------------------
    def start(self) -> Recorder:
        """Create the bag (raises :class:`BagError` naming the path if it cannot) and start discovering."""
        if self.writer is not None:
            return self
        custom = {"recorder": "nerd_herd_ros.ros.recorder", "include": " ".join(self.include),
                  "exclude": " ".join(self.exclude),
                  "log_time": "sim" if getattr(self._clock, "ros_time_is_active", False) else "ros"}
        custom.update(self.custom_data)
        self.writer = BagWriter(self.out_dir, chunk_size=self.chunk_size, chunk_interval=self.chunk_interval,
                                fsync=self.fsync, custom_data=custom)
        self._active = True
        self.started_wall = time.monotonic()
        steady = Clock(clock_type=ClockType.STEADY_TIME)
        if self.discovery_period > 0:
            # Fast at first (nodes usually come up right after the recorder), then every discovery_period.
            self._next_discovery = 0.0
            self._timers.append(self.node.create_timer(min(self.discovery_period, FAST_DISCOVERY_PERIOD),
                                                       self._discovery_tick, callback_group=self._group,
                                                       clock=steady))
        self._timers.append(self.node.create_timer(min(0.25, self.chunk_interval / 2), self._flush_due,
                                                   callback_group=self._group, clock=steady))
        self.discover()
        return self

    def stop(self) -> md.BagMetadata | None:
        """Stop recording and finish the bag; returns its metadata. Raises the :class:`BagError` if any."""
        with self._lock:
            if self._stopped:
                if self.error is not None:
                    raise self.error
                return self._result
            self._stopped = True
            self._active = False
        for t in self._timers:
            self.node.destroy_timer(t)
        self._timers.clear()
        for sub in self._subs.values():
            self.node.destroy_subscription(sub)
        with self._lock:
            if self.writer is not None:
                try:
                    self._write_held(0)  # sim time never started: as received, at 0
                except BagError as exc:
                    self.error = self.error or exc
                if self.writer.error is not None and self.error is None:
                    self.error = self.writer.error
                try:
                    self._result = self.writer.close()
                except BagError as exc:
                    self.error = self.error or exc
        if self._own_node:
            executor = self.node.executor
            if executor is not None:
                executor.remove_node(self.node)
            self.node.destroy_node()
        if self.error is not None:
            raise self.error
        return self._result

    close = stop

    def __enter__(self) -> Recorder:
        return self.start()

    def __exit__(self, *exc: object) -> None:
        self.stop()

    @property
    def active(self) -> bool:
        return self._active

    @property
    def topics(self) -> list[str]:
        """Topics subscribed so far."""
        return sorted(self._subs)

    @property
    def counts(self) -> dict[str, int]:
        """Topic -> messages received so far (a copy of :attr:`received`)."""
        return dict(self.received)

    @property
    def recorded(self) -> dict[str, int]:
        """Topic -> messages written to the bag."""
        w = self.writer
        if w is None:
            return {}
        with self._lock:
            return {ch.topic: w.counts[cid] for cid, ch in w.channels.items()}

    def sim_elapsed(self) -> float | None:
        """Sim seconds between the first and the latest recorded /clock message (None without /clock)."""
        if self.first_clock_ns is None or self.last_clock_ns is None:
            return None
        return (self.last_clock_ns - self.first_clock_ns) * 1e-9

    def matches(self, topic: str) -> bool:
        if self._include_rx is None or not self._include_rx.match(topic):
            return False
        return not (self._exclude_rx is not None and self._exclude_rx.match(topic))

    # -- discovery ------------------------------------------------------------------------------------
    def _warn_once(self, key: str, text: str) -> None:
        if key not in self._warned:
            self._warned.add(key)
            self.node.get_logger().warning(text)

    def _discovery_tick(self) -> None:
        now = time.monotonic()
        if now - (self.started_wall or now) < FAST_DISCOVERY_WINDOW or now >= self._next_discovery:
            self._next_discovery = now + self.discovery_period
            self.discover()

    def discover(self) -> list[str]:
        """One discovery pass; returns the topics newly subscribed."""
        if not self._active:
            return []
        new = []
        node = self.node
        for name, types in node.get_topic_names_and_types():
            if name in self._subs or name in self._skipped or not self.matches(name):
                continue
            if not types:
                continue
            if len(types) > 1:
                self._warn_once(name + "#types", f"{name} has several types {types}; recording {types[0]}")
            type_name = msgdefs.normalise_type(types[0])
            if node.count_publishers(name) == 0:
                continue  # only subscribers so far: wait for a publisher to learn its QoS
            pubs = node.get_publishers_info_by_topic(name)
            pubs = [p for p in pubs if msgdefs.normalise_type(p.topic_type) == type_name] or pubs
            if not pubs:
                continue
            if self._subscribe(name, type_name, pubs):
                new.append(name)
        return new

    def _subscribe(self, name: str, type_name: str, pubs: list[Any]) -> bool:
        try:
            cls = message_class(type_name)
        except (ImportError, AttributeError, ValueError) as exc:
            self._skipped.add(name)
            self._warn_once(name, f"not recording {name}: message type {type_name} is not importable ({exc})")
            return False
        encoding = "ros2msg"
        try:
            definition = msgdefs.message_definition(type_name)
        except (msgdefs.DefinitionNotFound, OSError, RecursionError):
            try:
                definition = definition_from_class(type_name)
            except Exception as exc:  # noqa: BLE001 -- a schema problem must not stop the recording
                definition, encoding = "", "unknown"
                self._warn_once(name + "#def", f"{name}: no message definition for {type_name} ({exc})")
        offered = [p.qos_profile for p in pubs]
        type_hash = ""
        for p in pubs:
            h = str(getattr(p, "topic_type_hash", ""))
            if h.startswith("RIHS"):
                type_hash = h
                break
        type_hash = type_hash or msgdefs.type_description_hash(type_name)
        fields = list(cls.get_fields_and_field_types().values()) if hasattr(cls, "get_fields_and_field_types") \
            else []
        stamped = bool(fields) and fields[0] in _STAMP_FIELDS
        with self._lock:
            if not self._active or self.writer is None:
                return False
            try:
                cid = self.writer.add_topic(name, type_name, definition, encoding=encoding,
                                            offered_qos_profiles=[offered_profile(q) for q in offered],
                                            type_hash=type_hash)
            except BagError as exc:
                self._failed(exc)
                return False
        self.received[name] = 0
        self.types[name] = type_name
        callback = self._callback(name, cid, stamped, is_clock=(name == "/clock"))
        self._subs[name] = self.node.create_subscription(
            cls, name, callback, subscription_qos(offered, self.depth), raw=True, callback_group=self._group)
        return True

    # -- the per-message path -------------------------------------------------------------------------
    def _callback(self, topic: str, cid: int, stamped: bool, is_clock: bool) -> Callable[[bytes], None]:
        lock = self._lock
        write = self.writer.write  # type: ignore[union-attr]
        handle = getattr(self._clock, "handle", None)
        # The clock's rcl handle directly (0.7 us) rather than Clock.now(), which builds a Time (4 us).
        clock_now = handle.get_now if handle is not None and hasattr(handle, "get_now") else self._clock.now
        received = self.received
        le_unpack, be_unpack = _LE.unpack_from, _BE.unpack_from
        held = self._held
        clock = self._clock

        def on_message(data: bytes) -> None:
            now = clock_now().nanoseconds
            pub = now
            if stamped and len(data) >= 12:
                sec, nsec = le_unpack(data, 4) if data[1] else be_unpack(data, 4)
                stamp = sec * 1_000_000_000 + nsec
                if stamp > 0:
                    pub = stamp
                if now == 0:  # sim time not started yet: the stamp is the best receive-time estimate
                    now = pub
            received[topic] += 1
            if is_clock:
                if self.first_clock_ns is None:
                    self.first_clock_ns = pub
                self.last_clock_ns = pub
            with lock:
                if self._active:
                    try:
                        if held and (now or is_clock):
                            self._write_held(now)
                        if now == 0 and not stamped and self.first_clock_ns is None \
                                and getattr(clock, "ros_time_is_active", False):
                            # Sim time has not started (e.g. a latched message delivered on subscription before
                            # the first /clock): 0 is no receive time; hold it for the first time reading.
                            held.append((cid, data, time.monotonic()))
                            return
                        write(cid, now, pub, data)
                    except BagError as exc:
                        self._failed(exc)

        return on_message

    def _failed(self, exc: BagError) -> None:
        """Called with the lock held: stop writing, remember and report the error."""
        if self.error is None:
            self.error = exc
            self._active = False
            self.node.get_logger().error(f"recording stopped: {exc}")
            if self.on_error is not None:
                self.on_error(exc)

    def _write_held(self, t_ns: int) -> None:
        """Called with the lock held: write the held messages with log and publish time ``t_ns``."""
        if not self._held or self.writer is None:
            return
        held = list(self._held)
        self._held.clear()
        for cid, data, _ in held:
            self.writer.write(cid, t_ns, t_ns, data)

    def _flush_due(self) -> None:
        with self._lock:
            if self._active and self.writer is not None:
                try:
                    if self._held and time.monotonic() - self._held[0][2] > self.chunk_interval:
                        self._write_held(0)  # no time reading came: do not keep them out of the bag longer
                    self.writer.flush_due()
                except BagError as exc:
                    self._failed(exc)
