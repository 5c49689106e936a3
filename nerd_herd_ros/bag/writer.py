"""A rosbag2-compatible bag writer: one chunked MCAP file plus ``metadata.yaml``.

The MCAP file is what rosbag2's MCAP storage plugin writes on Jazzy: profile
``ros2``, one schema per message type (encoding ``ros2msg``, the full
definition text), one channel per topic (message encoding ``cdr``, metadata
``offered_qos_profiles`` and ``topic_type_hash``), messages in uncompressed
chunks each followed by its message indexes (every chunk starts each of its
channels with that channel's Schema and Channel records, so chunks can be read
on their own), a ``rosbag2`` metadata record
carrying the serialised bag metadata, and a summary (schemas, channels,
statistics, metadata index, chunk indexes, summary offsets) with a CRC.

Crash safety: messages accumulate in memory in the open chunk; a chunk is
written and flushed to the OS as soon as it holds ``chunk_size`` bytes or has
been open ``chunk_interval`` seconds (checked on every write and by
:meth:`BagWriter.flush_due`, which a timer should call).  A process killed
with SIGKILL therefore leaves every chunk but the open one on disk, i.e. all
but the last ``chunk_interval`` seconds; :func:`nerd_herd_ros.bag.reader.recover`
turns such a file back into a complete bag.  (SIGKILL does not lose the OS page
cache; pass ``fsync=True`` to also survive power loss, at a cost per chunk.)

Errors (unwritable directory, full disk, ...) raise :class:`BagError`, whose
message names the path; after a write error the writer is dead: it writes
nothing more, and :meth:`close` only releases the file, leaving a truncated
but recoverable MCAP file and no metadata.yaml.

Not thread-safe: callers serialise calls (the recorder holds a lock).
"""

from __future__ import annotations

import contextlib
import errno as _errno
import math
import os
import struct
import time
import zlib
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from nerd_herd_ros.bag.metadata import ROS_DISTRO, BagMetadata, FileInfo, TopicInfo, dump_qos

MAGIC = b"\x89MCAP0\r\n"
PROFILE = "ros2"
LIBRARY = "nerd_herd_ros bag writer"

OP_HEADER, OP_FOOTER, OP_SCHEMA, OP_CHANNEL, OP_MESSAGE, OP_CHUNK = 0x01, 0x02, 0x03, 0x04, 0x05, 0x06
OP_MESSAGE_INDEX, OP_CHUNK_INDEX, OP_STATISTICS, OP_METADATA = 0x07, 0x08, 0x0B, 0x0C
OP_METADATA_INDEX, OP_SUMMARY_OFFSET, OP_DATA_END = 0x0D, 0x0E, 0x0F

_MSG_HEAD = struct.Struct("<BQHIQQ")  # opcode, record length, channel id, sequence, log time, publish time
_MSG_FIXED = 2 + 4 + 8 + 8
_U16, _U32, _U64 = struct.Struct("<H"), struct.Struct("<I"), struct.Struct("<Q")
_REC = struct.Struct("<BQ")

DEFAULT_CHUNK_SIZE = 1 << 20
DEFAULT_CHUNK_INTERVAL = 1.0


class BagError(RuntimeError):
    """A bag could not be created or written; the message names the path."""

    def __init__(self, message: str, path: str | os.PathLike[str] | None = None, errno: int | None = None) -> None:
        super().__init__(message)
        self.path = None if path is None else str(path)
        self.errno = errno


def _str(s: str) -> bytes:
    b = s.encode("utf-8")
    return _U32.pack(len(b)) + b


def _map_str(d: dict[str, str]) -> bytes:
    body = b"".join(_str(k) + _str(v) for k, v in sorted(d.items()))
    return _U32.pack(len(body)) + body


def _map_u16_u64(d: dict[int, int]) -> bytes:
    body = b"".join(struct.pack("<HQ", k, v) for k, v in sorted(d.items()))
    return _U32.pack(len(body)) + body


def _record(op: int, body: bytes) -> bytes:
    return _REC.pack(op, len(body)) + body


def schema_record(schema_id: int, name: str, encoding: str, data: bytes) -> bytes:
    return _record(OP_SCHEMA, _U16.pack(schema_id) + _str(name) + _str(encoding) + _U32.pack(len(data)) + data)


def channel_record(channel_id: int, schema_id: int, topic: str, encoding: str, metadata: dict[str, str]) -> bytes:
    return _record(OP_CHANNEL, struct.pack("<HH", channel_id, schema_id) + _str(topic) + _str(encoding)
                   + _map_str(metadata))


@dataclass
class Channel:
    id: int
    topic: str
    type: str
    schema_id: int
    message_encoding: str
    metadata: dict[str, str]
    info: TopicInfo


@dataclass
class _ChunkIndex:
    start: int
    end: int
    offset: int
    length: int
    index_offsets: dict[int, int]
    index_length: int
    size: int


class BagWriter:
    """Write a bag directory ``out_dir`` with ``<name>_0.mcap`` and, on :meth:`close`, ``metadata.yaml``.

    ``out_dir`` must not exist or be an empty directory.  Use :meth:`add_topic`
    once per topic, then :meth:`write` serialized (CDR) messages with
    nanosecond times.
    """

    def __init__(self, out_dir: str | os.PathLike[str], *, chunk_size: int = DEFAULT_CHUNK_SIZE,
                 chunk_interval: float = DEFAULT_CHUNK_INTERVAL, fsync: bool = False,
                 custom_data: dict[str, str] | None = None, ros_distro: str = ROS_DISTRO,
                 library: str = LIBRARY) -> None:
        self.dir = Path(out_dir)
        if not (chunk_size > 0 and chunk_interval > 0) or not math.isfinite(chunk_interval):
            raise ValueError("chunk_size and chunk_interval must be positive (and chunk_interval finite)")
        self.chunk_size = int(chunk_size)
        self.chunk_interval = float(chunk_interval)
        self.fsync = fsync
        self.custom_data = dict(custom_data or {})
        self.ros_distro = ros_distro
        self._made_dir = False  # _prepare_dir created self.dir (discard removes it again)
        self._prepare_dir()
        self.path = self.dir / f"{self.dir.name}_0.mcap"
        self.metadata_path = self.dir / "metadata.yaml"
        try:
            self._file = open(self.path, "xb")  # noqa: SIM115 -- closed in close()
        except OSError as exc:
            raise BagError(f"cannot create bag file {self.path}: {exc.strerror or exc}", self.path, exc.errno) from exc
        self._pos = 0
        self._error: BagError | None = None
        self.closed = False
        self.channels: dict[int, Channel] = {}
        self._channel_by_topic: dict[str, int] = {}
        self._schemas: dict[str, tuple[int, str, bytes]] = {}  # type -> (id, encoding, data)
        self._schema_records: dict[int, bytes] = {}  # schema id -> its Schema record
        self._channel_records: dict[int, bytes] = {}  # channel id -> its Channel record
        self.message_count = 0
        self.counts: dict[int, int] = {}
        self.start_time: int | None = None
        self.end_time = 0
        self._chunk_indexes: list[_ChunkIndex] = []
        self._new_chunk()
        self._write(MAGIC + _record(OP_HEADER, _str(PROFILE) + _str(library)))
        self._flush()

    # -- setup --------------------------------------------------------------------------------------
    def _prepare_dir(self) -> None:
        d = self.dir
        try:
            if d.exists():
                if not d.is_dir():
                    raise BagError(f"cannot create bag directory {d}: exists and is not a directory", d,
                                   _errno.ENOTDIR)
                if any(d.iterdir()):
                    raise BagError(f"cannot create bag directory {d}: exists and is not empty", d, _errno.EEXIST)
            else:
                d.mkdir(parents=True)
                self._made_dir = True
            if not os.access(d, os.W_OK | os.X_OK):
                raise BagError(f"cannot write to bag directory {d}: permission denied", d, _errno.EACCES)
        except OSError as exc:
            raise BagError(f"cannot create bag directory {d}: {exc.strerror or exc}", d, exc.errno) from exc

    # -- file primitives (every byte goes through _write) ---------------------------------------------
    def _fail(self, exc: OSError, what: str) -> BagError:
        err = BagError(f"cannot {what} bag file {self.path}: {exc.strerror or exc}", self.path, exc.errno)
        self._error = err
        return err

    def _write(self, data: bytes | bytearray | memoryview) -> None:
        if self._error is not None:
            raise self._error
        try:
            self._file.write(data)
        except OSError as exc:
            raise self._fail(exc, "write") from exc
        self._pos += len(data)

    def _flush(self) -> None:
        try:
            self._file.flush()
            if self.fsync:
                os.fsync(self._file.fileno())
        except OSError as exc:
            raise self._fail(exc, "write") from exc

    @property
    def error(self) -> BagError | None:
        """The write error that killed this writer, if any."""
        return self._error

    # -- topics ---------------------------------------------------------------------------------------
    def add_topic(self, topic: str, msg_type: str, definition: str, *, encoding: str = "ros2msg",
                  offered_qos_profiles: list[dict[str, Any]] | None = None, type_hash: str = "",
                  serialization_format: str = "cdr") -> int:
        """Register ``topic`` (type ``pkg/msg/Type``, schema text ``definition``); returns its channel id."""
        if topic in self._channel_by_topic:
            return self._channel_by_topic[topic]
        if self._error is not None:
            raise self._error
        if msg_type not in self._schemas:
            sid = len(self._schemas) + 1
            data = definition.encode("utf-8")
            self._schemas[msg_type] = (sid, encoding, data)
            self._schema_records[sid] = schema_record(sid, msg_type, encoding, data)
        sid = self._schemas[msg_type][0]
        cid = len(self.channels) + 1
        qos = list(offered_qos_profiles or [])
        meta = {"offered_qos_profiles": dump_qos(qos), "topic_type_hash": type_hash}
        info = TopicInfo(name=topic, type=msg_type, serialization_format=serialization_format,
                         offered_qos_profiles=qos, type_description_hash=type_hash)
        self.channels[cid] = Channel(cid, topic, msg_type, sid, serialization_format, meta, info)
        self._channel_by_topic[topic] = cid
        self.counts[cid] = 0
        self._channel_records[cid] = channel_record(cid, sid, topic, serialization_format, meta)
        # In the open chunk, so that the topic is on disk (recoverable) even before its first message.
        self._declare(cid)
        return cid

    def _declare(self, cid: int) -> None:
        """Put channel ``cid``'s Schema and Channel records into the open chunk unless already there.

        Every chunk carries the definitions of the channels its messages use (as rosbag2's MCAP
        writer does), so a damaged chunk loses only its own messages, not every later message
        of the channels it happened to introduce.
        """
        sid = self.channels[cid].schema_id
        if sid not in self._chunk_schemas:
            self._chunk_schemas.add(sid)
            self._buf += self._schema_records[sid]
        self._chunk_channels.add(cid)
        self._buf += self._channel_records[cid]

    def channel_id(self, topic: str) -> int | None:
        return self._channel_by_topic.get(topic)

    # -- messages -------------------------------------------------------------------------------------
    def _new_chunk(self) -> None:
        self._buf = bytearray()
        self._index: dict[int, list[int]] = {}
        self._chunk_start = -1
        self._chunk_end = 0
        self._chunk_sorted = True
        self._last_log = -1
        self._chunk_opened = time.monotonic()
        self._chunk_messages = 0
        self._chunk_schemas: set[int] = set()  # schema / channel records already in the open chunk
        self._chunk_channels: set[int] = set()

    def write(self, channel_id: int, log_time: int, publish_time: int, data: bytes) -> None:
        """Append one serialized message (times in ns since the epoch, or sim time)."""
        if self._error is not None:
            raise self._error
        if channel_id not in self._chunk_channels:
            self._declare(channel_id)
        buf = self._buf
        offset = len(buf)
        n = self.counts[channel_id] + 1
        self.counts[channel_id] = n
        buf += _MSG_HEAD.pack(OP_MESSAGE, _MSG_FIXED + len(data), channel_id, n & 0xFFFFFFFF, log_time, publish_time)
        buf += data
        idx = self._index.get(channel_id)
        if idx is None:
            idx = self._index[channel_id] = []
        idx.append(log_time)
        idx.append(offset)
        if self._chunk_messages == 0:
            self._chunk_start = log_time
            self._chunk_opened = time.monotonic()
        elif log_time < self._chunk_start:
            self._chunk_start = log_time
        if log_time > self._chunk_end:
            self._chunk_end = log_time
        if log_time < self._last_log:
            self._chunk_sorted = False
        self._last_log = log_time
        self._chunk_messages += 1
        if len(buf) >= self.chunk_size or time.monotonic() - self._chunk_opened >= self.chunk_interval:
            self._close_chunk()

    def flush_due(self) -> bool:
        """Write the open chunk if it is older than ``chunk_interval``; True if a chunk was written."""
        if self._error is not None or self.closed:
            return False
        if self._chunk_messages and time.monotonic() - self._chunk_opened >= self.chunk_interval:
            self._close_chunk()
            return True
        return False

    def flush(self) -> None:
        """Write the open chunk now (if it holds anything)."""
        if self._error is None and not self.closed and (self._chunk_messages or self._buf):
            self._close_chunk()

    def _close_chunk(self) -> None:
        buf = self._buf
        if not buf:
            return
        start = self._chunk_start if self._chunk_messages else 0
        end = self._chunk_end if self._chunk_messages else 0
        crc = zlib.crc32(buf)
        head = (struct.pack("<BQQQQI", OP_CHUNK, 8 + 8 + 8 + 4 + 4 + 8 + len(buf), start, end, len(buf), crc)
                + _U32.pack(0) + _U64.pack(len(buf)))
        chunk_offset = self._pos
        index_offsets: dict[int, int] = {}
        pieces = []
        pos = chunk_offset + len(head) + len(buf)
        index_start = pos
        for cid in sorted(self._index):
            flat = self._index[cid]
            n = len(flat) // 2
            if not self._chunk_sorted:
                pairs = sorted(zip(flat[0::2], flat[1::2], strict=True))
                flat = [v for p in pairs for v in p]
            body = _U16.pack(cid) + _U32.pack(16 * n) + struct.pack(f"<{2 * n}Q", *flat)
            rec = _record(OP_MESSAGE_INDEX, body)
            index_offsets[cid] = pos
            pos += len(rec)
            pieces.append(rec)
        self._write(head)
        self._write(buf)
        self._write(b"".join(pieces))
        self._flush()
        if self._chunk_messages:
            if self.start_time is None or start < self.start_time:
                self.start_time = start
            self.end_time = max(self.end_time, end)
            self.message_count += self._chunk_messages
        self._chunk_indexes.append(_ChunkIndex(start, end, chunk_offset, len(head) + len(buf), index_offsets,
                                               pos - index_start, len(buf)))
        self._new_chunk()

    # -- finishing ------------------------------------------------------------------------------------
    def metadata(self) -> BagMetadata:
        """The bag metadata as of the last written chunk (plus the open one's counts)."""
        pending = self._chunk_messages
        start = self.start_time
        end = self.end_time
        if pending:
            start = self._chunk_start if start is None else min(start, self._chunk_start)
            end = max(end, self._chunk_end)
        start = start or 0
        count = self.message_count + pending
        topics = []
        for cid, ch in self.channels.items():
            ch.info.message_count = self.counts[cid]
            topics.append(ch.info)
        dur = max(0, end - start) if count else 0
        return BagMetadata(
            topics=topics,
            files=[FileInfo(self.path.name, start, dur, count)],
            starting_time_ns=start, duration_ns=dur, message_count=count,
            custom_data=self.custom_data, ros_distro=self.ros_distro)

    def close(self) -> BagMetadata | None:
        """Write the last chunk, the summary and metadata.yaml; returns the metadata (None after an error)."""
        if self.closed:
            return None if self._error else self.metadata()
        self.closed = True
        if self._error is not None:
            try:
                self._file.close()
            except OSError:
                pass
            return None
        try:
            self._close_chunk()
            meta = self.metadata()
            self._finish(meta)
        except BagError:
            try:
                self._file.close()
            except OSError:
                pass
            raise
        try:
            self._file.close()
        except OSError as exc:
            raise self._fail(exc, "close") from exc
        tmp = self._metadata_tmp
        try:
            tmp.write_text(meta.yaml(), encoding="utf-8")
            os.replace(tmp, self.metadata_path)
        except OSError as exc:
            err = BagError(f"cannot write {self.metadata_path}: {exc.strerror or exc}", self.metadata_path,
                           exc.errno)
            self._error = err
            raise err from exc
        return meta

    def _finish(self, meta: BagMetadata) -> None:
        md_offset = self._pos
        md = _record(OP_METADATA, _str("rosbag2") + _map_str({"serialized_metadata": meta.serialized()}))
        self._write(md)
        self._write(_record(OP_DATA_END, _U32.pack(0)))
        summary_start = self._pos
        groups: list[tuple[int, bytes]] = []
        groups.append((OP_SCHEMA, b"".join(schema_record(sid, name, enc, data)
                                           for name, (sid, enc, data) in self._schemas.items())))
        groups.append((OP_CHANNEL, b"".join(channel_record(c.id, c.schema_id, c.topic, c.message_encoding,
                                                           c.metadata) for c in self.channels.values())))
        start = self.start_time or 0
        stats = (struct.pack("<QHIIIIQQ", self.message_count, len(self._schemas), len(self.channels), 0, 1,
                             len(self._chunk_indexes), start if self.message_count else 0,
                             self.end_time if self.message_count else 0)
                 + _map_u16_u64(self.counts))
        groups.append((OP_STATISTICS, _record(OP_STATISTICS, stats)))
        groups.append((OP_METADATA_INDEX, _record(OP_METADATA_INDEX, _U64.pack(md_offset) + _U64.pack(len(md))
                                                  + _str("rosbag2"))))
        groups.append((OP_CHUNK_INDEX, b"".join(
            _record(OP_CHUNK_INDEX, struct.pack("<QQQQ", c.start, c.end, c.offset, c.length)
                    + _map_u16_u64(c.index_offsets) + _U64.pack(c.index_length) + _U32.pack(0)
                    + _U64.pack(c.size) + _U64.pack(c.size))
            for c in self._chunk_indexes)))
        summary = bytearray()
        offsets = bytearray()
        for op, data in groups:
            if not data:
                continue
            offsets += _record(OP_SUMMARY_OFFSET, struct.pack("<BQQ", op, summary_start + len(summary), len(data)))
            summary += data
        summary_offset_start = summary_start + len(summary)
        summary += offsets
        footer_head = struct.pack("<BQQQ", OP_FOOTER, 8 + 8 + 4, summary_start, summary_offset_start)
        crc = zlib.crc32(footer_head, zlib.crc32(summary))
        self._write(bytes(summary) + footer_head + _U32.pack(crc) + MAGIC)
        self._flush()

    def abort(self) -> None:
        """Release the file without finishing it (it stays recoverable)."""
        self.closed = True
        try:
            self._file.close()
        except OSError:
            pass

    @property
    def _metadata_tmp(self) -> Path:
        return self.metadata_path.with_name("metadata.yaml.tmp")

    def discard(self) -> None:
        """Release the file and remove everything this writer created (its files, and its directory if it
        made it): for output that must not be left half-written, such as a failed recovery."""
        self.abort()
        for p in (self.path, self._metadata_tmp, self.metadata_path):
            with contextlib.suppress(OSError):
                p.unlink(missing_ok=True)
        if self._made_dir:
            with contextlib.suppress(OSError):
                self.dir.rmdir()

    def __enter__(self) -> BagWriter:
        return self

    def __exit__(self, *exc: object) -> None:
        if not self.closed:
            self.close()
