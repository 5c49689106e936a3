"""Read rosbag2 MCAP bags without ROS: summarise, iterate, recover truncated files.

A bag is a directory with ``metadata.yaml`` naming its ``.mcap`` files, a
directory with ``.mcap`` files but no ``metadata.yaml`` (a recorder that was
killed), or a bare ``.mcap`` file.  Finished files are read through their
summary with the ``mcap`` library; a file without a summary (truncated by a
crash) is scanned record by record, keeping every complete record, including
the complete messages of a chunk cut off in the middle.
"""

from __future__ import annotations

import functools
import logging
import os
import struct
import zlib
from collections.abc import Iterable, Iterator
from dataclasses import dataclass, field
from pathlib import Path

import yaml

from nerd_herd_ros.bag import writer as w
from nerd_herd_ros.bag.metadata import BagMetadata, load_qos

_log = logging.getLogger(__name__)


class BagReadError(RuntimeError):
    """Not a bag, or unreadable; the message names the path."""


@dataclass
class ChannelInfo:
    id: int
    topic: str
    type: str
    message_encoding: str
    schema_encoding: str
    schema: str
    metadata: dict[str, str]
    _qos_warned: bool = field(default=False, init=False, repr=False, compare=False)

    @functools.cached_property
    def _qos(self) -> tuple[list[dict], str | None]:
        try:
            return load_qos(self.metadata.get("offered_qos_profiles", "")), None
        except ValueError as exc:
            return [], str(exc)

    @property
    def qos_error(self) -> str | None:
        """Why the channel's ``offered_qos_profiles`` metadata is unreadable (None: readable or absent)."""
        return self._qos[1]

    @property
    def qos_note(self) -> str | None:
        """One line for a note or a warning when the offered QoS is unreadable (treated as unknown)."""
        err = self.qos_error
        return None if err is None else f"{self.topic}: offered QoS unreadable, treated as unknown ({err})"

    @property
    def offered_qos_profiles(self) -> list[dict]:
        """The offered QoS profiles; ``[]`` (unknown) when the metadata is unreadable, logged once per channel."""
        profiles, err = self._qos
        if err is not None and not self._qos_warned:
            self._qos_warned = True
            _log.warning("%s", self.qos_note)
        return profiles

    @property
    def type_hash(self) -> str:
        return self.metadata.get("topic_type_hash", "")


@dataclass
class TopicSummary:
    name: str
    type: str
    message_count: int
    serialization_format: str = "cdr"
    offered_qos_profiles: list[dict] = field(default_factory=list)


@dataclass
class BagSummary:
    path: Path
    files: list[Path]
    size_bytes: int
    storage_identifier: str
    ros_distro: str
    start_ns: int
    end_ns: int
    message_count: int
    topics: list[TopicSummary]
    complete: bool  # every file has its summary section (finished cleanly)
    notes: list[str] = field(default_factory=list)

    @property
    def duration_ns(self) -> int:
        return max(0, self.end_ns - self.start_ns) if self.message_count else 0


@dataclass
class BagMessage:
    channel: ChannelInfo
    log_time: int
    publish_time: int
    data: bytes

    @property
    def topic(self) -> str:
        return self.channel.topic


# -- locating the files ---------------------------------------------------------------------------------
def bag_files(path: str | os.PathLike[str]) -> tuple[list[Path], BagMetadata | None]:
    """The ``.mcap`` files of a bag and its metadata.yaml (None if absent or unreadable)."""
    p = Path(path)
    if p.is_file():
        if p.name == "metadata.yaml":
            p = p.parent
        else:
            return [p], None
    if not p.is_dir():
        raise BagReadError(f"no bag at {p}: not a file or directory")
    meta = None
    mfile = p / "metadata.yaml"
    if mfile.is_file():
        from nerd_herd_ros.files import read_small_file
        from nerd_herd_ros.params import MAX_YAML_BYTES, yaml_error_text

        try:
            meta = BagMetadata.from_yaml(read_small_file(mfile, MAX_YAML_BYTES).decode("utf-8"))
        except yaml.YAMLError as exc:
            raise BagReadError(f"cannot read {mfile}: {yaml_error_text(exc)}") from exc
        except (OSError, ValueError) as exc:  # a FileRefused (too big) and a UnicodeDecodeError are ValueErrors
            raise BagReadError(f"cannot read {mfile}: {' '.join(str(exc).split())}") from exc
        except (TypeError, AttributeError, KeyError) as exc:  # valid YAML, wrong structure
            raise BagReadError(f"cannot read {mfile}: not a rosbag2 metadata document "
                               f"({type(exc).__name__}: {exc})") from exc
    if meta is not None and meta.files:
        files = [p / f.path for f in meta.files]
        missing = [f for f in files if not f.is_file()]
        if missing:
            raise BagReadError(f"bag {p}: metadata.yaml lists missing file(s) {', '.join(map(str, missing))}")
        return files, meta
    files = sorted(f for f in p.glob("*.mcap") if f.is_file())
    if not files:
        raise BagReadError(f"no bag at {p}: no metadata.yaml and no .mcap file")
    return files, meta


def _check_magic(f, path: Path) -> None:
    head = f.read(8)
    if head != w.MAGIC:
        raise BagReadError(f"{path} is not an MCAP file (bad magic)")


# -- tolerant linear scan ---------------------------------------------------------------------------------
@dataclass
class ScanResult:
    """What a linear scan found; ``truncated`` when the file ends inside a record or has no footer."""

    channels: dict[int, ChannelInfo] = field(default_factory=dict)
    messages: int = 0
    truncated: bool = False
    bad_chunks: int = 0
    #: file offsets of the damaged (top-level) records counted in bad_chunks
    bad_chunk_offsets: list[int] = field(default_factory=list)
    #: complete messages whose channel was never declared (its Channel record was in a damaged part): not yielded
    unknown_channel_messages: int = 0
    #: top-level chunk records met (damaged ones included)
    chunks: int = 0
    footer: bool = False
    rosbag2_metadata: str | None = None
    #: one line each about what was read with a default (a channel's unreadable QoS), filled by :func:`recover`
    notes: list[str] = field(default_factory=list)


def _read_str(b: bytes | memoryview, o: int) -> tuple[str, int]:
    (n,) = struct.unpack_from("<I", b, o)
    o += 4
    if o + n > len(b):
        raise ValueError("string runs past the record")
    return bytes(b[o:o + n]).decode("utf-8"), o + n


def _read_map(b: bytes | memoryview, o: int) -> tuple[dict[str, str], int]:
    (n,) = struct.unpack_from("<I", b, o)
    o += 4
    end = o + n
    out = {}
    while o < end:
        k, o = _read_str(b, o)
        v, o = _read_str(b, o)
        out[k] = v
    return out, end


def scan(path: str | os.PathLike[str], result: ScanResult | None = None) -> Iterator[BagMessage]:
    """Every complete message of an MCAP file in file order, tolerating a truncated or damaged tail.

    Fills ``result`` (channels seen, counts, whether the file was truncated).
    Chunks must be uncompressed (as this package writes them) or lz4/zstd if
    those modules are installed; a chunk whose CRC does not match is skipped.
    """
    res = result if result is not None else ScanResult()
    path = Path(path)
    schemas: dict[int, tuple[str, str, str]] = {}
    here = [0]  # file offset of the top-level record being read

    def damaged() -> None:
        res.bad_chunks += 1
        res.bad_chunk_offsets.append(here[0])

    def records(buf: bytes | memoryview, partial: bool) -> Iterator[BagMessage]:
        try:
            for op, body in _records_in(buf):
                yield from handle(op, body, inner=True)
        except _RecordCut:
            if not partial:
                damaged()

    def handle(op: int, body: memoryview, inner: bool) -> Iterator[BagMessage]:
        if op == w.OP_SCHEMA:
            (sid,) = struct.unpack_from("<H", body, 0)
            name, o = _read_str(body, 2)
            enc, o = _read_str(body, o)
            (dn,) = struct.unpack_from("<I", body, o)
            schemas[sid] = (name, enc, bytes(body[o + 4:o + 4 + dn]).decode("utf-8", "replace"))
        elif op == w.OP_CHANNEL:
            cid, sid = struct.unpack_from("<HH", body, 0)
            topic, o = _read_str(body, 4)
            enc, o = _read_str(body, o)
            meta, o = _read_map(body, o)
            name, senc, text = schemas.get(sid, ("", "", ""))
            res.channels.setdefault(cid, ChannelInfo(cid, topic, name, enc, senc, text, meta))
        elif op == w.OP_MESSAGE:
            cid, _seq, log, pub = struct.unpack_from("<HIQQ", body, 0)
            ch = res.channels.get(cid)
            if ch is None:
                res.unknown_channel_messages += 1
            else:
                res.messages += 1
                yield BagMessage(ch, log, pub, bytes(body[22:]))
        elif op == w.OP_CHUNK and not inner:
            res.chunks += 1
            yield from chunk(body, partial=False)
        elif op == w.OP_METADATA:
            name, o = _read_str(body, 0)
            meta, _ = _read_map(body, o)
            if name == "rosbag2":
                res.rosbag2_metadata = meta.get("serialized_metadata")

    def chunk(body: memoryview, partial: bool) -> Iterator[BagMessage]:
        if not partial:
            try:
                data = _open_chunk(body)
            except (struct.error, ValueError, UnicodeDecodeError):
                damaged()
                return
            yield from records(data, partial=False)
            return
        if len(body) < 8 + 8 + 8 + 4 + 4:
            return
        comp, o = _read_str(body, 28)
        if comp:  # a cut-off compressed chunk cannot be decompressed
            return
        (rlen,) = struct.unpack_from("<Q", body, o) if o + 8 <= len(body) else (0,)
        yield from records(body[o + 8:o + 8 + rlen], partial=True)

    with open(path, "rb") as f:
        size = os.fstat(f.fileno()).st_size
        _check_magic(f, path)
        while True:
            here[0] = f.tell()
            head = f.read(9)
            if len(head) < 9:
                res.truncated = True
                return
            op, length = w._REC.unpack(head)
            left = size - f.tell()
            # A length beyond the end of the file is a cut-off (or damaged) record: read only what is there.
            body = f.read(min(length, left))
            if len(body) < length:
                res.truncated = True
                if op == w.OP_CHUNK:
                    res.chunks += 1
                    try:
                        yield from chunk(memoryview(body), partial=True)
                    except (struct.error, ValueError, UnicodeDecodeError):
                        pass
                return
            if op == w.OP_FOOTER:
                res.footer = True
                return
            if op == w.OP_DATA_END:
                continue
            try:
                yield from handle(op, memoryview(body), inner=False)
            except (struct.error, ValueError, UnicodeDecodeError):
                damaged()


class _RecordCut(ValueError):
    """A record of a chunk runs past the chunk's end."""


def _records_in(buf: bytes | memoryview, whole: bool = False) -> Iterator[tuple[int, memoryview]]:
    """``(opcode, body)`` of each record in a chunk's records; :class:`_RecordCut` if the last runs past them
    (with ``whole``, also if bytes too few for a record header are left at the end)."""
    view = memoryview(buf)
    o, n = 0, len(view)
    while o + 9 <= n:
        op, length = w._REC.unpack_from(view, o)
        body_start = o + 9
        if body_start + length > n:
            raise _RecordCut("a record runs past the chunk")
        yield op, view[body_start:body_start + length]
        o = body_start + length
    if whole and o < n:
        raise _RecordCut("a record runs past the chunk")


def _open_chunk(body: bytes | memoryview) -> bytes | memoryview:
    """The records of a complete Chunk record's body: decompressed (never past the declared size), CRC-checked.

    Raises ``ValueError`` (or ``struct.error``) saying what is wrong with a damaged chunk.
    """
    _start, _end, usize, crc = struct.unpack_from("<QQQI", body, 0)
    comp, o = _read_str(body, 28)
    (rlen,) = struct.unpack_from("<Q", body, o)
    if o + 8 + rlen > len(body):
        raise ValueError("chunk records run past the chunk")
    data: bytes | memoryview = memoryview(body)[o + 8:o + 8 + rlen]
    if comp:
        data = _decompress(comp, bytes(data), usize)
        if data is None or len(data) != usize:
            raise ValueError(f"{comp} data does not decompress to the declared {usize} bytes")
    if crc and zlib.crc32(data) != crc:  # the CRC is of the uncompressed records
        raise ValueError("CRC mismatch")
    return data


def _frames(make, data: bytes, size: int) -> bytes | None:
    """Decompress the frames of ``data`` with decompressor objects from ``make()``, at most ``size`` bytes.

    None when the output would exceed ``size`` (a decompression bomb: a chunk declaring a small size that
    expands without end is never expanded past it) or a frame is cut off.
    """
    out = bytearray()
    while True:
        d = make()
        out += d.decompress(data, max_length=size + 1 - len(out))
        if len(out) > size or not d.eof:
            return None
        data = d.unused_data
        if not data:
            return bytes(out)


def _zstandard_frames(data: bytes, size: int) -> bytes | None:
    import io

    import zstandard

    out = bytearray()
    with zstandard.ZstdDecompressor().stream_reader(io.BytesIO(data), read_across_frames=True) as r:
        while len(out) <= size:
            got = r.read(size + 1 - len(out))
            if not got:
                break
            out += got
    return None if len(out) > size else bytes(out)


#: A chunk declaring more uncompressed bytes than this is a damaged one, never expanded: writers cut chunks
#: at a few MiB (this package's default is far below), and a few kB of zeros that honestly declare 16 GiB
#: would otherwise take that much memory.
MAX_CHUNK_BYTES = 1 << 30


def _decompress(comp: str, data: bytes, size: int) -> bytes | None:
    """The records of a compressed chunk, never more than its declared uncompressed ``size``.

    None when the compression is unknown or its module missing, the data is not valid, it expands
    beyond ``size``, or ``size`` is above :data:`MAX_CHUNK_BYTES` (all of these make the chunk a damaged one).
    """
    if size > MAX_CHUNK_BYTES:
        return None
    try:
        if comp == "lz4":
            import lz4.frame

            return _frames(lz4.frame.LZ4FrameDecompressor, data, size)
        if comp == "zstd":
            try:
                from compression import zstd  # Python 3.14
            except ImportError:
                try:
                    from backports import zstd  # type: ignore[no-redef]
                except ImportError:
                    return _zstandard_frames(data, size)
            return _frames(zstd.ZstdDecompressor, data, size)
    except Exception:  # noqa: BLE001 -- any decoder failure is a bad chunk
        return None
    return None


# -- summaries --------------------------------------------------------------------------------------------
def _summary_of_file(path: Path):
    """The mcap library's Summary of a finished file, or None when it has none or it is damaged."""
    return _summary_and_problem(path)[0]


def _summary_and_problem(path: Path):
    """(Summary or None, what is wrong with the file's summary section or None).

    The summary is None without a problem when the file has none to use (truncated by a crash, no
    footer, or no statistics): it is then scanned.  A summary section that fails its CRC (the footer's
    ``summary_crc``, checked when not 0), holds anything but summary records, or that the mcap library
    cannot parse is a problem: it is not trusted either, so the data is scanned instead and the problem
    reported (by :func:`summarize` as a note, by :func:`verify` as damage).
    """
    from mcap.exceptions import McapError
    from mcap.reader import make_reader

    try:
        with open(path, "rb") as f:
            _check_magic(f, path)
            present, problem = _summary_problem(f)
            if not present or problem is not None:
                return None, problem
            f.seek(0)
            summary = make_reader(f).get_summary()
    except OSError:
        return None, None
    except (McapError, struct.error, ValueError, EOFError) as exc:
        return None, _unparsable(exc)
    except Exception as exc:  # noqa: BLE001 -- mcap raises assorted errors on damaged summaries
        return None, _unparsable(exc)
    if summary is None or summary.statistics is None:
        return None, None
    return summary, None


def _unparsable(exc: BaseException) -> str:
    return f"not readable ({' '.join(str(exc).split()) or type(exc).__name__})"


#: What a summary section may hold (no Chunk, Message or Attachment: nothing to decompress or to load big).
_SUMMARY_OPS = frozenset({w.OP_SCHEMA, w.OP_CHANNEL, w.OP_CHUNK_INDEX, 0x0A, w.OP_STATISTICS, w.OP_METADATA_INDEX,
                          w.OP_SUMMARY_OFFSET})
_FOOTER = struct.Struct("<BQQQI")


def _summary_problem(f) -> tuple[bool, str | None]:
    """Whether the open file ``f`` has a footer naming a summary section, and what is wrong with that section.

    Walks the records between the footer's summary start and the footer, reading them piecewise: a
    summary start outside the file, a record that is not a summary record (the mcap library would
    decompress a chunk found there, unbounded), one running past the footer, or a summary CRC that
    does not match is damage.
    """
    size = os.fstat(f.fileno()).st_size
    footer_at = size - len(w.MAGIC) - _FOOTER.size
    if footer_at < len(w.MAGIC):
        return False, None
    f.seek(footer_at)
    footer = f.read(_FOOTER.size)
    op, length, start, _offsets, want_crc = _FOOTER.unpack(footer)
    if op != w.OP_FOOTER or length != _FOOTER.size - 9 or start == 0:
        return False, None  # no footer (a truncated file) or no summary: not a damaged summary
    if not len(w.MAGIC) <= start <= footer_at:
        return True, f"the footer's summary start {start} is outside the file"
    crc = 0
    o = start
    f.seek(o)
    while o < footer_at:
        if o + 9 > footer_at:
            return True, f"a record at byte offset {o} runs past the footer"
        head = f.read(9)
        op, length = w._REC.unpack(head)
        if op not in _SUMMARY_OPS:
            return True, f"a record of opcode 0x{op:02x} at byte offset {o}, not a summary record"
        if length > footer_at - o - 9:
            return True, f"a record at byte offset {o} runs past the footer"
        crc = zlib.crc32(head, crc)
        left = length
        while left:
            piece = f.read(min(left, 1 << 20))
            if not piece:
                return True, f"the file ends inside the record at byte offset {o}"
            crc = zlib.crc32(piece, crc)
            left -= len(piece)
        o += 9 + length
    crc = zlib.crc32(footer[:-4], crc)  # the CRC covers the summary and the footer up to the CRC itself
    if want_crc and crc != want_crc:
        return True, "its CRC does not match (edited or damaged)"
    return True, None


def channels_of(summary) -> dict[int, ChannelInfo]:
    out = {}
    for cid, ch in summary.channels.items():
        sc = summary.schemas.get(ch.schema_id)
        out[cid] = ChannelInfo(cid, ch.topic, sc.name if sc else "", ch.message_encoding,
                               sc.encoding if sc else "", sc.data.decode("utf-8", "replace") if sc else "",
                               dict(ch.metadata))
    return out


def summarize(path: str | os.PathLike[str]) -> BagSummary:
    """Duration, message counts per topic, types, sizes of a bag (directory or ``.mcap`` file).

    A finished file is summarised from its summary section, cheaply, once that section's CRC (and
    structure) is checked; a file whose summary section is damaged -- edited counts, a flipped bit -- is
    scanned like one without a summary, so the counts are those of the data, and a note says the summary
    is damaged (``complete`` is then False; ``--verify`` reports it as damage).
    """
    files, meta = bag_files(path)
    topics: dict[str, TopicSummary] = {}
    start, end, count = None, 0, 0
    complete = True
    notes: list[str] = []
    for f in files:
        summary, problem = _summary_and_problem(f)
        if summary is not None:
            st = summary.statistics
            chans = channels_of(summary)
            per = dict(st.channel_message_counts)
            if st.message_count:
                start = st.message_start_time if start is None else min(start, st.message_start_time)
                end = max(end, st.message_end_time)
            count += st.message_count
        else:
            complete = False
            res = ScanResult()
            per = {}
            for m in scan(f, res):
                per[m.channel.id] = per.get(m.channel.id, 0) + 1
                start = m.log_time if start is None else min(start, m.log_time)
                end = max(end, m.log_time)
            count += res.messages
            chans = res.channels
            what = "truncated" if res.truncated else "without summary"
            what = f"summary section damaged, {problem}, not used" if problem else f"{what} (not finalised)"
            notes.append(f"{f.name}: {what}; {res.messages} complete messages found by scanning"
                         + (f", {res.bad_chunks} damaged chunk(s) skipped" if res.bad_chunks else "")
                         + "; `nerd_herd info --recover` rewrites it as a complete bag")
            if res.unknown_channel_messages:
                notes.append(f"{f.name}: {res.unknown_channel_messages} complete message(s) skipped: their "
                             "channel's definition was in a damaged part of the file")
        for cid, ch in chans.items():
            t = topics.get(ch.topic)
            if t is None:
                t = topics[ch.topic] = TopicSummary(ch.topic, ch.type, 0, ch.message_encoding, ch._qos[0])
                if ch.qos_note:
                    notes.append(ch.qos_note)
            t.message_count += per.get(cid, 0)
    size = sum(f.stat().st_size for f in files)
    distro = meta.ros_distro if meta else ""
    storage = meta.storage_identifier if meta else "mcap"
    if meta is None and Path(path).is_dir():
        notes.append("no metadata.yaml (the recorder did not finish)")
    return BagSummary(Path(path), files, size, storage, distro, start or 0, end, count,
                      sorted(topics.values(), key=lambda t: t.name), complete, notes)


# -- verification -----------------------------------------------------------------------------------------
@dataclass
class FileCheck:
    """What :func:`verify` found in one ``.mcap`` file of a bag."""

    path: Path
    chunks: int
    messages: int  #: complete messages read from the undamaged records
    bad_chunk_offsets: list[int]
    unknown_channel_messages: int
    truncated: bool
    #: messages the file's summary section claims (None: no summary, a file the recorder did not finish)
    summary_messages: int | None
    #: what is wrong with the file's summary section (its CRC, its records), None when sound or absent
    summary_problem: str | None = None

    @property
    def problems(self) -> list[str]:
        """One line per kind of damage (empty: the file is sound)."""
        out = []
        if self.bad_chunk_offsets:
            out.append(f"{len(self.bad_chunk_offsets)} damaged chunk(s) (CRC, length or decompression) at byte "
                       f"offset {', '.join(map(str, self.bad_chunk_offsets))}")
        if self.unknown_channel_messages:
            out.append(f"{self.unknown_channel_messages} message(s) of channels never declared (their definition "
                       "was in a damaged part)")
        if self.summary_problem:
            out.append(f"the summary section is damaged: {self.summary_problem}")
        if self.summary_messages is not None and self.summary_messages != self.messages:
            out.append(f"the summary section claims {self.summary_messages} messages, "
                       f"{self.messages} are readable")
        return out

    @property
    def ok(self) -> bool:
        return not self.problems


def verify(path: str | os.PathLike[str]) -> list[FileCheck]:
    """Read every record of every file of a bag, checking each chunk's CRC (and decompression).

    Unlike :func:`summarize`, which trusts a finished file's summary section,
    this reads the whole data section; a file cut off by a crash
    (``truncated``) is not damage by itself.
    """
    files, _ = bag_files(path)
    out = []
    for f in files:
        summary, problem = _summary_and_problem(f)
        res = ScanResult()
        for _ in scan(f, res):
            pass
        out.append(FileCheck(f, res.chunks, res.messages, list(res.bad_chunk_offsets), res.unknown_channel_messages,
                             res.truncated, None if summary is None else int(summary.statistics.message_count),
                             problem))
    return out


# -- iteration --------------------------------------------------------------------------------------------
def iter_messages(path: str | os.PathLike[str], topics: Iterable[str] | None = None) -> Iterator[BagMessage]:
    """Every message of the bag in log-time order (file order for a file without summary).

    A finished file is read chunk by chunk through its chunk indexes, each chunk decompressed by
    :func:`_open_chunk` (never past its declared size) and CRC-checked; a damaged one is a
    :class:`BagReadError` naming the file and the chunk's offset.
    """
    files, _ = bag_files(path)
    want = None if topics is None else set(topics)
    for f in files:
        summary = _summary_of_file(f)
        if summary is None or not summary.chunk_indexes:
            for m in scan(f):
                if want is None or m.channel.topic in want:
                    yield m
            continue
        yield from _iter_indexed(f, summary, want)


def _iter_indexed(f: Path, summary, want: set[str] | None) -> Iterator[BagMessage]:
    """The messages of the chunks a finished file's summary indexes, merged in log-time order."""
    import heapq

    chans = channels_of(summary)

    def fail(offset: int, why: str) -> BagReadError:
        return BagReadError(f"{f}: damaged chunk (chunk at byte offset {offset}): {why}; "
                            "`nerd_herd info --recover` keeps the undamaged chunks")

    # (time, 0 = a chunk to open | 1 = a message, chunk offset, index in the chunk, payload)
    queue: list[tuple[int, int, int, int, object]] = []
    for ci in summary.chunk_indexes:
        ids = ci.message_index_offsets
        if want is not None and ids and not any(cid not in chans or chans[cid].topic in want for cid in ids):
            continue
        queue.append((ci.message_start_time, 0, ci.chunk_start_offset, -1, ci))
    heapq.heapify(queue)
    with open(f, "rb") as fh:
        size = os.fstat(fh.fileno()).st_size
        while queue:
            t, kind, offset, _i, item = heapq.heappop(queue)
            if kind == 1:
                yield item  # type: ignore[misc]
                continue
            if not 0 < offset <= size - 9:
                raise fail(offset, "the chunk index points outside the file")
            fh.seek(offset)
            op, length = w._REC.unpack(fh.read(9))
            if op != w.OP_CHUNK or length > size - offset - 9:
                raise fail(offset, "no chunk record there")
            try:
                index = 0
                for op, body in _records_in(_open_chunk(memoryview(fh.read(length))), whole=True):
                    if op == w.OP_MESSAGE:
                        cid, _seq, log, pub = struct.unpack_from("<HIQQ", body, 0)
                        ch = chans.get(cid)
                        if ch is None:
                            raise ValueError(f"a message of channel {cid}, which the summary does not declare")
                        if want is None or ch.topic in want:
                            heapq.heappush(queue, (log, 1, offset, index, BagMessage(ch, log, pub, bytes(body[22:]))))
                            index += 1
            except (struct.error, ValueError, UnicodeDecodeError) as exc:
                raise fail(offset, str(exc) or type(exc).__name__) from exc


def channels(path: str | os.PathLike[str]) -> dict[str, ChannelInfo]:
    """Topic -> channel (type, schema, QoS metadata) of a bag."""
    files, _ = bag_files(path)
    out: dict[str, ChannelInfo] = {}
    for f in files:
        summary = _summary_of_file(f)
        if summary is not None:
            chans = channels_of(summary)
        else:
            res = ScanResult()
            for _ in scan(f, res):
                pass
            chans = res.channels
        for ch in chans.values():
            out.setdefault(ch.topic, ch)
    return out


# -- recovery ---------------------------------------------------------------------------------------------
def recover(src: str | os.PathLike[str], dst: str | os.PathLike[str]) -> tuple[BagMetadata, ScanResult]:
    """Rewrite the complete messages of a (truncated) bag into a new, finished bag at ``dst``.

    Keeps topics, types, schemas, QoS metadata and both timestamps of every
    message; the result has a summary, the rosbag2 metadata record and
    metadata.yaml.  A channel whose QoS metadata is unreadable is written
    with unknown QoS and named in the returned ``notes``.
    """
    files, meta = bag_files(src)
    custom = dict(meta.custom_data) if meta else {}
    custom["recovered_from"] = str(Path(src))
    bag = w.BagWriter(dst, chunk_size=4 << 20, chunk_interval=3600.0, custom_data=custom)
    total = ScanResult()

    def qos(ch: ChannelInfo) -> list[dict]:  # an unreadable QoS is written as unknown, noted once per topic
        if ch.qos_note and ch.qos_note not in total.notes:
            total.notes.append(ch.qos_note)
        return ch._qos[0]

    try:
        for f in files:
            res = ScanResult()
            ids: dict[int, int] = {}
            for m in scan(f, res):
                ch = m.channel
                cid = ids.get(ch.id)
                if cid is None:
                    cid = ids[ch.id] = bag.add_topic(
                        ch.topic, ch.type, ch.schema, encoding=ch.schema_encoding or "ros2msg",
                        offered_qos_profiles=qos(ch), type_hash=ch.type_hash,
                        serialization_format=ch.message_encoding)
                bag.write(cid, m.log_time, m.publish_time, m.data)
            for ch in res.channels.values():  # topics without any surviving message
                if ch.topic not in {c.topic for c in bag.channels.values()}:
                    bag.add_topic(ch.topic, ch.type, ch.schema, encoding=ch.schema_encoding or "ros2msg",
                                  offered_qos_profiles=qos(ch), type_hash=ch.type_hash,
                                  serialization_format=ch.message_encoding)
            total.messages += res.messages
            total.truncated |= res.truncated
            total.footer = res.footer and (total.footer or f == files[0])  # finished: every file has its footer
            total.bad_chunks += res.bad_chunks
            total.unknown_channel_messages += res.unknown_channel_messages
            total.channels.update({len(total.channels) + k: v for k, v in res.channels.items()})
        out = bag.close()
    except BaseException:
        bag.discard()  # no half-written output (the source is untouched; the user can run again)
        raise
    assert out is not None
    return out, total
