"""The ROS-free bag writer/reader: rosbag2-compatible MCAP, checked with the independent readers (mcap, rosbags).

No rclpy here: messages are serialized and message definitions generated with
rosbags' own type store, so these tests also run where ROS is not installed.
"""

from __future__ import annotations

import errno
import shutil
import struct
import zlib
from pathlib import Path

import pytest
import yaml

from nerd_herd_ros.bag import metadata as md
from nerd_herd_ros.bag import msgdefs, reader
from nerd_herd_ros.bag.writer import BagError, BagWriter

rosbags_typesys = pytest.importorskip("rosbags.typesys")
TS = rosbags_typesys.get_typestore(rosbags_typesys.Stores.ROS2_JAZZY)

STRING = "std_msgs/msg/String"
SCAN = "sensor_msgs/msg/LaserScan"
LATCHED = [md.qos_profile(reliability="reliable", durability="transient_local")]
RELIABLE = [md.qos_profile(reliability="reliable")]
BEST_EFFORT = [md.qos_profile(reliability="best_effort")]


def definition(t: str) -> str:
    return TS.generate_msgdef(t, ros_version=2)[0]


def string_cdr(text: str) -> bytes:
    return bytes(TS.serialize_cdr(TS.types[STRING](data=text), STRING))


def scan_cdr(t_ns: int) -> bytes:
    Time, Header, Scan = TS.types["builtin_interfaces/msg/Time"], TS.types["std_msgs/msg/Header"], TS.types[SCAN]
    import numpy as np

    h = Header(stamp=Time(sec=t_ns // 10**9, nanosec=t_ns % 10**9), frame_id="base_link")
    msg = Scan(header=h, angle_min=-0.5, angle_max=0.5, angle_increment=1.0, time_increment=0.0, scan_time=0.1,
               range_min=0.0, range_max=0.3, ranges=np.array([0.1, 0.2], dtype=np.float32),
               intensities=np.array([], dtype=np.float32))
    return bytes(TS.serialize_cdr(msg, SCAN))


def write_bag(path: Path, n: int = 200, chunk_size: int = 4096, close: bool = True) -> BagWriter:
    w = BagWriter(path, chunk_size=chunk_size, custom_data={"test": "yes"})
    a = w.add_topic("/robot_0/behavior", STRING, definition(STRING), offered_qos_profiles=LATCHED,
                    type_hash=TS.hash_rihs01(STRING))
    b = w.add_topic("/robot_0/ir", SCAN, definition(SCAN), offered_qos_profiles=RELIABLE + BEST_EFFORT)
    for i in range(n):
        t = 1_000_000_000 + i * 10_000_000
        w.write(a, t, t, string_cdr(f"msg {i}"))
        w.write(b, t + 1, t, scan_cdr(t))
    if close:
        w.close()
    return w


def test_bag_layout_and_metadata_yaml(tmp_path: Path) -> None:
    bag = tmp_path / "run1"
    write_bag(bag)
    assert sorted(p.name for p in bag.iterdir()) == ["metadata.yaml", "run1_0.mcap"]
    info = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert info["version"] == 9
    assert info["storage_identifier"] == "mcap"
    assert info["ros_distro"] == "jazzy"
    assert info["relative_file_paths"] == ["run1_0.mcap"]
    assert info["message_count"] == 400
    assert info["starting_time"]["nanoseconds_since_epoch"] == 1_000_000_000
    assert info["duration"]["nanoseconds"] == 199 * 10_000_000 + 1
    assert info["compression_format"] == "" and info["compression_mode"] == ""
    assert info["custom_data"] == {"test": "yes"}
    assert info["files"] == [{"path": "run1_0.mcap", "starting_time": {"nanoseconds_since_epoch": 1_000_000_000},
                              "duration": {"nanoseconds": 199 * 10_000_000 + 1}, "message_count": 400}]
    topics = {t["topic_metadata"]["name"]: t for t in info["topics_with_message_count"]}
    beh = topics["/robot_0/behavior"]
    assert beh["message_count"] == 200
    tm = beh["topic_metadata"]
    assert tm["type"] == STRING and tm["serialization_format"] == "cdr"
    assert tm["type_description_hash"] == TS.hash_rihs01(STRING)
    (q,) = tm["offered_qos_profiles"]  # v9: a YAML list of named policies, not a string
    assert q["reliability"] == "reliable" and q["durability"] == "transient_local"
    assert q["deadline"] == {"sec": 9223372036, "nsec": 854775807}
    assert list(q) == ["history", "depth", "reliability", "durability", "deadline", "lifespan", "liveliness",
                       "liveliness_lease_duration", "avoid_ros_namespace_conventions"]
    assert len(topics["/robot_0/ir"]["topic_metadata"]["offered_qos_profiles"]) == 2
    assert "&id" not in (bag / "metadata.yaml").read_text()  # no YAML anchors


def test_mcap_structure_with_the_mcap_library(tmp_path: Path) -> None:
    from mcap.reader import make_reader
    from mcap.stream_reader import StreamReader

    bag = tmp_path / "b"
    write_bag(bag, chunk_size=2048)
    f = bag / "b_0.mcap"
    with open(f, "rb") as fh:
        r = make_reader(fh)
        assert r.get_header().profile == "ros2"
        s = r.get_summary()
        assert s.statistics.message_count == 400
        assert s.statistics.channel_count == 2 and s.statistics.schema_count == 2
        assert s.statistics.metadata_count == 1
        assert s.statistics.chunk_count == len(s.chunk_indexes) > 5  # small chunks
        assert sorted(s.statistics.channel_message_counts.values()) == [200, 200]
        assert all(ci.message_index_offsets for ci in s.chunk_indexes)
        schemas = {sc.name: sc for sc in s.schemas.values()}
        assert schemas[SCAN].encoding == "ros2msg"
        text = schemas[SCAN].data.decode()
        assert "MSG: std_msgs/Header" in text and "MSG: builtin_interfaces/Time" in text
        chans = {c.topic: c for c in s.channels.values()}
        assert all(c.message_encoding == "cdr" for c in chans.values())
        meta = chans["/robot_0/behavior"].metadata
        assert set(meta) == {"offered_qos_profiles", "topic_type_hash"}
        assert yaml.safe_load(meta["offered_qos_profiles"])[0]["durability"] == "transient_local"
        assert [m.name for m in s.metadata_indexes] == ["rosbag2"]
        (rosbag2_md,) = list(r.iter_metadata())
        inner = yaml.safe_load(rosbag2_md.metadata["serialized_metadata"])
        assert inner["version"] == 9 and inner["message_count"] == 400 and inner["ros_distro"] == "jazzy"
        times = [m.log_time for _, _, m in r.iter_messages(log_time_order=True)]
        assert times == sorted(times) and len(times) == 400
    # Chunk CRCs (and everything else) validate in a linear read; the summary CRC matches.
    recs = list(StreamReader(open(f, "rb"), validate_crcs=True).records)  # noqa: SIM115
    assert sum(type(x).__name__ == "Message" for x in recs) == 400
    data = f.read_bytes()
    (summary_start,) = struct.unpack_from("<Q", data, len(data) - 8 - 4 - 8 - 8)
    (crc,) = struct.unpack_from("<I", data, len(data) - 8 - 4)
    assert crc == zlib.crc32(data[summary_start:len(data) - 8 - 4])


def test_rosbags_reads_and_deserializes(tmp_path: Path) -> None:
    from rosbags.highlevel import AnyReader
    from rosbags.rosbag2 import Reader

    bag = tmp_path / "b"
    write_bag(bag)
    with Reader(bag) as r:
        conns = {c.topic: c for c in r.connections}
        assert conns["/robot_0/ir"].msgtype == SCAN and conns["/robot_0/ir"].msgcount == 200
        assert conns["/robot_0/behavior"].ext.offered_qos_profiles[0].durability.name == "TRANSIENT_LOCAL"
    with AnyReader([bag]) as ar:
        got = [(c.topic, t, ar.deserialize(raw, c.msgtype)) for c, t, raw in ar.messages()]
    assert len(got) == 400
    scans = [m for topic, _, m in got if topic == "/robot_0/ir"]
    assert scans[5].header.stamp.nanosec == 50_000_000 and list(scans[5].ranges) == pytest.approx([0.1, 0.2])
    texts = [m.data for topic, _, m in got if topic == "/robot_0/behavior"]
    assert texts == [f"msg {i}" for i in range(200)]


def test_time_based_chunks(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    clock = [100.0]
    monkeypatch.setattr("nerd_herd_ros.bag.writer.time.monotonic", lambda: clock[0])
    w = BagWriter(tmp_path / "b", chunk_size=1 << 30, chunk_interval=1.0)
    cid = w.add_topic("/x", STRING, definition(STRING))
    for i in range(30):
        w.write(cid, i, i, string_cdr("x"))
        clock[0] += 0.1
    assert len(w._chunk_indexes) == 2  # by age, not size
    clock[0] += 5
    assert w.flush_due() and len(w._chunk_indexes) == 3
    w.close()
    assert reader.summarize(tmp_path / "b").message_count == 30


def _crash_copy(w: BagWriter, dst: Path) -> Path:
    """What a SIGKILL leaves: the file as written so far, no summary, no metadata.yaml."""
    dst.mkdir()
    shutil.copy(w.path, dst / w.path.name)
    return dst / w.path.name


def test_truncated_file_scan_and_recover(tmp_path: Path) -> None:
    from rosbags.rosbag2 import Reader

    w = write_bag(tmp_path / "live", n=500, chunk_size=8192, close=False)
    on_disk = w.message_count  # messages in completed (flushed) chunks
    assert 0 < on_disk < 1000
    crashed = _crash_copy(w, tmp_path / "crashed")
    w.close()
    s = reader.summarize(crashed.parent)
    assert not s.complete and s.message_count == on_disk and any("truncated" in n for n in s.notes)
    meta, res = reader.recover(crashed.parent, tmp_path / "fixed")
    assert res.truncated and meta.message_count == on_disk
    with Reader(tmp_path / "fixed") as r:
        assert r.message_count == on_disk
        assert {c.topic for c in r.connections} == {"/robot_0/behavior", "/robot_0/ir"}
    # Cut in the middle of a chunk: its complete messages are still recovered.
    data = (tmp_path / "live" / "live_0.mcap").read_bytes()
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(data[: len(data) // 2 + 1234])
    res = reader.ScanResult()
    n = sum(1 for _ in reader.scan(cut, res))
    assert res.truncated and 0 < n == res.messages
    meta, _ = reader.recover(cut, tmp_path / "fixed2")
    assert meta.message_count == n
    assert reader.summarize(tmp_path / "fixed2").complete


def test_mcap_stream_reader_reads_a_truncated_file(tmp_path: Path) -> None:
    from mcap.exceptions import EndOfFile
    from mcap.stream_reader import StreamReader

    w = write_bag(tmp_path / "live", n=300, chunk_size=4096, close=False)
    crashed = _crash_copy(w, tmp_path / "crashed")
    count = 0
    with pytest.raises(EndOfFile):  # noqa: PT012 -- the reader runs out mid-file, after the last complete chunk
        for rec in StreamReader(open(crashed, "rb")).records:  # noqa: SIM115
            count += type(rec).__name__ == "Message"
    assert count == w.message_count
    w.close()


def test_unwritable_path_is_a_clear_error(tmp_path: Path) -> None:
    blocker = tmp_path / "file"
    blocker.write_text("not a directory")
    with pytest.raises(BagError) as e:
        BagWriter(blocker / "bag")
    assert str(blocker / "bag") in str(e.value) and e.value.errno == errno.ENOTDIR
    (tmp_path / "full").mkdir()
    (tmp_path / "full" / "x").write_text("")
    with pytest.raises(BagError, match="not empty"):
        BagWriter(tmp_path / "full")


def test_full_disk_is_a_clear_error_and_leaves_a_recoverable_file(tmp_path: Path,
                                                                 monkeypatch: pytest.MonkeyPatch) -> None:
    w = BagWriter(tmp_path / "b", chunk_size=2048)
    cid = w.add_topic("/x", STRING, definition(STRING))
    for i in range(100):
        w.write(cid, i, i, string_cdr(f"{i}"))
    good = w.message_count
    assert good > 0

    real_file = w._file

    class Full:
        def write(self, data: bytes) -> int:
            raise OSError(errno.ENOSPC, "No space left on device")

        def __getattr__(self, name: str):
            return getattr(real_file, name)

    monkeypatch.setattr(w, "_file", Full())  # the disk fills up: every write raises ENOSPC
    with pytest.raises(BagError) as e:
        for i in range(100):
            w.write(cid, 1000 + i, 1000 + i, string_cdr(f"{i}"))
    assert e.value.errno == errno.ENOSPC
    assert str(w.path) in str(e.value) and "No space left" in str(e.value)
    with pytest.raises(BagError):  # dead after the error
        w.write(cid, 5000, 5000, b"\x00\x01\x00\x00")
    assert w.close() is None
    assert not (tmp_path / "b" / "metadata.yaml").exists()
    assert reader.summarize(tmp_path / "b").message_count == good


def test_info_command_without_ros(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    from nerd_herd_ros.commands import info

    bag = tmp_path / "b"
    write_bag(bag)
    import argparse

    for target in (bag, bag / "b_0.mcap"):
        assert info.run(argparse.Namespace(bag=str(target), recover=None, json=False)) == 0
        out = capsys.readouterr().out
        assert "Duration:          1.990 s" in out and "Messages:          400" in out
        assert "/robot_0/ir" in out and SCAN in out and "100.50 Hz" in out
    assert info.run(argparse.Namespace(bag=str(tmp_path / "nothing"), recover=None, json=False)) == 1
    assert "nothing" in capsys.readouterr().err
    w = write_bag(tmp_path / "live", n=300, chunk_size=4096, close=False)
    crashed = _crash_copy(w, tmp_path / "crashed")
    on_disk = reader.summarize(crashed.parent).message_count
    w.close()
    assert info.run(argparse.Namespace(bag=str(crashed.parent), recover="", json=False)) == 0
    out = capsys.readouterr().out
    assert f"recovered {on_disk} messages on 2 topics" in out and "truncated" in out
    assert (tmp_path / "crashed_recovered" / "metadata.yaml").is_file()
    import json

    assert info.run(argparse.Namespace(bag=str(tmp_path / "crashed_recovered"), recover=None, json=True)) == 0
    data = json.loads(capsys.readouterr().out)
    assert data["complete"] and data["message_count"] == on_disk


def test_qos_round_trip_and_old_versions() -> None:
    q = md.qos_profile(history="keep_last", depth=10, reliability="best_effort", durability="volatile",
                       deadline_ns=1_500_000_000)
    assert md.load_qos(md.dump_qos([q])) == [q]
    assert q["deadline"] == {"sec": 1, "nsec": 500_000_000}
    # Pre-v9 bags stored the rmw enum values.
    old = "- history: 1\n  depth: 5\n  reliability: 2\n  durability: 1\n  liveliness: 1\n"
    (p,) = md.load_qos(old)
    assert (p["history"], p["reliability"], p["durability"], p["liveliness"]) == \
        ("keep_last", "best_effort", "transient_local", "automatic")
    with pytest.raises(ValueError, match="reliability"):
        md.qos_profile(reliability="sometimes")


def test_message_definition_concatenation(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    share = tmp_path / "share"
    (share / "pkg_a" / "msg").mkdir(parents=True)
    (share / "pkg_b" / "msg").mkdir(parents=True)
    (share / "pkg_a" / "msg" / "Outer.msg").write_text(
        "# comment mentioning pkg_b/Nope\nuint8 KIND=1\npkg_b/Leaf[] leaves\nInner inner  # same package\n"
        "string<=8 name\nint32[3] xs\n")
    (share / "pkg_a" / "msg" / "Inner.msg").write_text("pkg_b/Leaf leaf\nfloat64 v\n")
    (share / "pkg_b" / "msg" / "Leaf.msg").write_text("bool on\n")
    monkeypatch.setenv("AMENT_PREFIX_PATH", str(tmp_path))
    msgdefs.interface_file.cache_clear()
    msgdefs._msg_text.cache_clear()
    try:
        text = msgdefs.message_definition("pkg_a/msg/Outer")
    finally:
        msgdefs.interface_file.cache_clear()
        msgdefs._msg_text.cache_clear()
    bar = "=" * 80
    assert text == ((share / "pkg_a/msg/Outer.msg").read_text()
                    + f"\n{bar}\nMSG: pkg_a/Inner\n" + "pkg_b/Leaf leaf\nfloat64 v\n"
                    + f"\n{bar}\nMSG: pkg_b/Leaf\n" + "bool on\n")
    assert msgdefs.normalise_type("pkg_a/Outer") == "pkg_a/msg/Outer"
    with pytest.raises(msgdefs.DefinitionNotFound):
        msgdefs.message_definition("pkg_a/msg/Missing")


def test_installed_definitions_when_available() -> None:
    if msgdefs.interface_file(SCAN) is None:
        pytest.skip("sensor_msgs .msg files not installed")
    text = msgdefs.message_definition(SCAN)
    assert text.count("MSG: std_msgs/Header") == 1 and text.count("MSG: builtin_interfaces/Time") == 1
    # rosbags parses our text into the same fields as its own definition.
    from rosbags.typesys import get_types_from_msg

    types = get_types_from_msg(text, SCAN)
    assert [f[0] for f in types[SCAN][1]] == [f[0] for f in TS.fielddefs[SCAN][1]]
    assert msgdefs.type_description_hash(SCAN).startswith("RIHS01_")
    assert msgdefs.type_description_hash(SCAN) == TS.hash_rihs01(SCAN)


# -- damaged files: self-contained chunks, CRCs, impossible lengths, bad metadata.yaml -------------------
def _chunk_offsets(mcap: Path) -> list[tuple[int, int]]:
    """(offset, length) of every chunk record, from the summary's chunk index."""
    from mcap.reader import make_reader

    with open(mcap, "rb") as fh:
        return [(c.chunk_start_offset, c.chunk_length) for c in make_reader(fh).get_summary().chunk_indexes]


def _damage(src: Path, dst: Path, chunk: int, truncate: bool = False) -> int:
    """Copy ``src`` to ``dst`` with 10 bytes XORed in the middle of chunk ``chunk``; returns that chunk's offset."""
    data = bytearray(src.read_bytes())
    off, length = _chunk_offsets(src)[chunk]
    mid = off + length // 2
    for i in range(mid, mid + 10):
        data[i] ^= 0xFF
    if truncate:  # and cut off the summary (a crash after the damage)
        del data[_chunk_offsets(src)[-1][0] + 20:]
    dst.write_bytes(bytes(data))
    return off


def _messages_per_chunk(mcap: Path) -> list[int]:
    from mcap.records import Chunk, Message
    from mcap.stream_reader import StreamReader, breakup_chunk

    out = []
    with open(mcap, "rb") as fh:
        for rec in StreamReader(fh, emit_chunks=True).records:
            if isinstance(rec, Chunk):
                out.append(sum(isinstance(r, Message) for r in breakup_chunk(rec)))
    return out


def test_every_chunk_declares_the_channels_it_uses(tmp_path: Path) -> None:
    from mcap.records import Channel, Chunk, Message, Schema
    from mcap.stream_reader import StreamReader, breakup_chunk

    write_bag(tmp_path / "b", n=300, chunk_size=2048)
    chunks = 0
    with open(tmp_path / "b" / "b_0.mcap", "rb") as fh:
        for rec in StreamReader(fh, emit_chunks=True).records:
            if not isinstance(rec, Chunk):
                continue
            chunks += 1
            schemas, chans = set(), set()
            for r in breakup_chunk(rec, validate_crc=True):
                if isinstance(r, Schema):
                    schemas.add(r.id)
                elif isinstance(r, Channel):
                    assert r.schema_id in schemas  # schema before channel, in the same chunk
                    chans.add(r.id)
                elif isinstance(r, Message):
                    assert r.channel_id in chans  # channel before its first message, in the same chunk
    assert chunks > 10


@pytest.mark.parametrize(("chunk", "truncate"), [(0, False), (1, False), (5, False), (0, True), (1, True),
                                                 (-1, False)])
def test_a_damaged_chunk_loses_only_its_own_messages(tmp_path: Path, chunk: int, truncate: bool) -> None:
    from rosbags.rosbag2 import Reader

    write_bag(tmp_path / "b", n=300, chunk_size=4096)
    src = tmp_path / "b" / "b_0.mcap"
    per_chunk = _messages_per_chunk(src)
    expected = 600 - per_chunk[chunk]
    if truncate:
        expected -= per_chunk[-1]  # the last chunk is cut off
    bad = tmp_path / "bad.mcap"
    _damage(src, bad, chunk, truncate=truncate)
    meta, res = reader.recover(bad, tmp_path / "fixed")
    assert res.bad_chunks == 1 and res.unknown_channel_messages == 0
    assert meta.message_count == res.messages == expected
    with Reader(tmp_path / "fixed") as r:  # the independent reader agrees
        assert r.message_count == expected
        assert {c.topic for c in r.connections} == {"/robot_0/behavior", "/robot_0/ir"}


def _raw_mcap(path: Path, records: list[bytes], chunked: bool) -> None:
    """A file without summary: header, then ``records`` (in one chunk when ``chunked``)."""
    from nerd_herd_ros.bag import writer as wr

    body = b"".join(records)
    if chunked:
        head = struct.pack("<QQQI", 0, 0, len(body), zlib.crc32(body)) + wr._U32.pack(0) + wr._U64.pack(len(body))
        body = wr._record(wr.OP_CHUNK, head + body)
    path.write_bytes(wr.MAGIC + wr._record(wr.OP_HEADER, wr._str("ros2") + wr._str("t")) + body)


def _message(cid: int, t: int) -> bytes:
    from nerd_herd_ros.bag import writer as wr

    return wr._record(wr.OP_MESSAGE, struct.pack("<HIQQ", cid, 1, t, t) + string_cdr("x"))


@pytest.mark.parametrize(("compression", "damage"), [
    ("zstd", None), ("lz4", None), ("zstd", "crc"), ("lz4", "crc"), ("zstd", "size"), ("lz4", "size")])
def test_a_compressed_chunk_is_crc_checked_after_decompression(tmp_path: Path, compression: str,
                                                                damage: str | None) -> None:
    """Other recorders compress their chunks (rosbag2 and mcap_ros2 default to zstd); the CRC is of the records."""
    from nerd_herd_ros.bag import writer as wr

    pytest.importorskip("zstandard" if compression == "zstd" else "lz4")
    recs = b"".join([wr.schema_record(1, STRING, "ros2msg", definition(STRING).encode()),
                     wr.channel_record(1, 1, "/t", "cdr", {})] + [_message(1, t) for t in (1, 2, 3)])
    if compression == "zstd":
        import zstandard

        packed = zstandard.ZstdCompressor().compress(recs)
    else:
        import lz4.frame

        packed = lz4.frame.compress(recs)
    crc = zlib.crc32(recs) ^ (1 if damage == "crc" else 0)
    usize = len(recs) + (1 if damage == "size" else 0)
    head = struct.pack("<QQQI", 1, 3, usize, crc) + wr._str(compression) + wr._U64.pack(len(packed))
    f = tmp_path / "z.mcap"
    f.write_bytes(wr.MAGIC + wr._record(wr.OP_HEADER, wr._str("ros2") + wr._str("t"))
                  + wr._record(wr.OP_CHUNK, head + packed))
    res = reader.ScanResult()
    got = [m.data for m in reader.scan(f, res)]
    if damage is None:
        assert len(got) == res.messages == 3 and res.bad_chunks == 0
    else:  # none of a damaged chunk's messages is yielded; the chunk is counted, at its offset
        assert got == [] and res.messages == 0
        assert res.bad_chunks == 1 and res.bad_chunk_offsets == [len(wr.MAGIC) + 9 + 4 + 4 + 4 + 1]


@pytest.mark.parametrize(("declared", "chunked", "messages", "unknown"), [
    ((1,), False, 3, 0), ((1,), True, 3, 0), ((), False, 0, 3), ((), True, 0, 3), ((2,), True, 0, 3)])
def test_messages_of_undeclared_channels_are_counted_and_reported(tmp_path: Path, declared: tuple[int, ...],
                                                                  chunked: bool, messages: int, unknown: int) -> None:
    from nerd_herd_ros.bag import writer as wr

    recs = [wr.schema_record(1, STRING, "ros2msg", definition(STRING).encode())]
    recs += [wr.channel_record(c, 1, f"/t{c}", "cdr", {}) for c in declared]
    recs += [_message(1, t) for t in (1, 2, 3)]
    f = tmp_path / "x.mcap"
    _raw_mcap(f, recs, chunked)
    res = reader.ScanResult()
    assert sum(1 for _ in reader.scan(f, res)) == messages == res.messages
    assert res.unknown_channel_messages == unknown
    s = reader.summarize(f)
    assert s.message_count == messages
    assert any(f"{unknown} complete message(s) skipped" in n for n in s.notes) == bool(unknown)
    _, rres = reader.recover(f, tmp_path / "fixed")
    assert rres.unknown_channel_messages == unknown


@pytest.mark.parametrize("chunk", [0, 1, -1])
def test_a_finished_bag_with_a_corrupt_chunk_is_an_error_naming_file_and_offset(tmp_path: Path, chunk: int) -> None:
    write_bag(tmp_path / "b", n=300, chunk_size=4096)
    src = tmp_path / "b" / "b_0.mcap"
    bad = tmp_path / "bad.mcap"
    off = _damage(src, bad, chunk)
    assert sum(1 for _ in reader.iter_messages(src)) == 600  # the undamaged one still reads
    with pytest.raises(reader.BagReadError) as e:
        for _ in reader.iter_messages(bad):
            pass
    assert str(bad) in str(e.value) and f"offset {off}" in str(e.value) and "crc" in str(e.value).lower()


@pytest.mark.parametrize("chunk", [0, 3, -1])
def test_info_verify_finds_a_damaged_chunk_that_the_summary_hides(tmp_path: Path, chunk: int,
                                                                  capsys: pytest.CaptureFixture[str]) -> None:
    import json

    from nerd_herd_ros import cli

    write_bag(tmp_path / "b", n=300, chunk_size=4096)
    src = tmp_path / "b" / "b_0.mcap"
    n_chunks = len(_chunk_offsets(src))
    bad_dir = tmp_path / "bad"
    shutil.copytree(tmp_path / "b", bad_dir)
    off = _damage(src, bad_dir / "b_0.mcap", chunk)
    lost = _messages_per_chunk(src)[chunk]
    # Without --verify the finished bag's summary is trusted: nothing looks wrong.
    assert cli.main(["info", str(bad_dir)]) == 0
    assert "Verify" not in capsys.readouterr().out
    # The sound bag verifies.
    assert cli.main(["info", str(tmp_path / "b"), "--verify"]) == 0
    out = capsys.readouterr().out
    assert f"Verify:            b_0.mcap: OK, {n_chunks} chunks read, 600 messages" in out
    # The damaged one: the chunk named by offset, exit code 1.
    assert cli.main(["info", str(bad_dir), "--verify"]) == 1
    cap = capsys.readouterr()
    assert "b_0.mcap: DAMAGED" in cap.out
    assert f"1 damaged chunk(s) (CRC, length or decompression) at byte offset {off}" in cap.out
    assert f"the summary section claims 600 messages, {600 - lost} are readable" in cap.out
    assert "damaged" in cap.err and str(bad_dir) in cap.err
    assert cli.main(["info", str(bad_dir / "b_0.mcap"), "--verify", "--json"]) == 1
    data = json.loads(capsys.readouterr().out)
    assert data["message_count"] == 600  # the summary's claim, still shown
    (f,) = data["verify"]["files"]
    assert not data["verify"]["ok"] and f["damaged_chunk_offsets"] == [off] and f["chunks"] == n_chunks
    assert f["messages"] == 600 - lost and f["summary_messages"] == 600


def test_verify_of_a_truncated_bag_reports_damage_but_not_the_cut(tmp_path: Path) -> None:
    w = write_bag(tmp_path / "live", n=300, chunk_size=4096, close=False)
    crashed = _crash_copy(w, tmp_path / "crashed")
    w.close()
    (check,) = reader.verify(crashed.parent)
    assert check.truncated and check.ok and check.summary_messages is None and check.chunks > 0
    _damage(tmp_path / "live" / "live_0.mcap", tmp_path / "both.mcap", 1, truncate=True)
    (check,) = reader.verify(tmp_path / "both.mcap")
    assert check.truncated and not check.ok and len(check.bad_chunk_offsets) == 1


@pytest.mark.parametrize("claimed", [2**39, 2**40 - 1, 2**40, 2**63, "size+1", "size+100"])
@pytest.mark.parametrize("op", ["chunk", "metadata"])
def test_a_record_longer_than_the_file_is_truncation(tmp_path: Path, claimed: int | str, op: str) -> None:
    from nerd_herd_ros.bag import writer as wr

    w = write_bag(tmp_path / "b", n=20, chunk_size=1 << 20, close=False)
    w.flush()
    good = w.message_count
    data = bytearray((tmp_path / "b" / "b_0.mcap").read_bytes())
    w.close()
    tail = b"\x00" * 60
    length = len(tail) + int(claimed[5:]) if isinstance(claimed, str) else claimed
    data += struct.pack("<BQ", wr.OP_CHUNK if op == "chunk" else wr.OP_METADATA, length) + tail
    f = tmp_path / "huge.mcap"
    f.write_bytes(bytes(data))
    res = reader.ScanResult()
    assert sum(1 for _ in reader.scan(f, res)) == good and res.truncated
    assert reader.summarize(f).message_count == good
    meta, _ = reader.recover(f, tmp_path / "fixed")
    assert meta.message_count == good and reader.summarize(tmp_path / "fixed").complete


def test_a_failed_recovery_leaves_no_output(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    write_bag(tmp_path / "b", n=20)

    def broken(*_a, **_k):
        raise OSError(errno.EIO, "Input/output error")
        yield

    monkeypatch.setattr(reader, "scan", broken)
    for out in (tmp_path / "new", tmp_path / "empty"):
        if out.name == "empty":
            out.mkdir()
        with pytest.raises(OSError):
            reader.recover(tmp_path / "b", out)
        assert not out.exists() if out.name == "new" else not any(out.iterdir())


@pytest.mark.parametrize("text", [
    "rosbag2_bagfile_information:\n  version: 9\n  files: [\n",
    "rosbag2_bagfile_information:\n  version: 9\n  topics_with_message_count: [1, 2]\n",
    "rosbag2_bagfile_information:\n  version: 9\n  files: \"abc\"\n",
    "rosbag2_bagfile_information:\n  version: 9\n  files: [{path: x, message_count: many}]\n",
    "rosbag2_bagfile_information:\n  version: 9\n  custom_data: [1]\n",
    "rosbag2_bagfile_information:\n  version: 9\n  starting_time: 5\n",
    "rosbag2_bagfile_information: [1]\n",
    "- 1\n",
    "\tkey: value\n",
])
def test_a_damaged_metadata_yaml_is_an_error_naming_it(tmp_path: Path, text: str) -> None:
    bag = tmp_path / "b"
    write_bag(bag, n=5)
    (bag / "metadata.yaml").write_text(text)
    for call in (reader.summarize, reader.channels, lambda p: list(reader.iter_messages(p))):
        with pytest.raises(reader.BagReadError, match="metadata.yaml"):
            call(bag)


@pytest.mark.parametrize(("exc", "code", "words"), [
    (BagError("cannot create bag directory /tmp/x/bag: exists and is not empty", "/tmp/x/bag"), 1,
     ["/tmp/x/bag", "not empty"]),
    (reader.BagReadError("/tmp/x.mcap: damaged chunk (chunk at byte offset 53)"), 1, ["/tmp/x.mcap", "offset 53"]),
    (FileNotFoundError(errno.ENOENT, "No such file or directory", "/proc/nope/x.png"), 1,
     ["/proc/nope/x.png", "No such file"]),
    (PermissionError(errno.EACCES, "Permission denied"), 1, ["Permission denied"]),
    (OSError("disk on fire"), 1, ["disk on fire"]),
    (KeyboardInterrupt(), 130, ["interrupted"]),
])
def test_cli_turns_bag_and_os_errors_into_one_line(monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str],
                                                   exc: BaseException, code: int, words: list[str]) -> None:
    from nerd_herd_ros import cli
    from nerd_herd_ros.commands import info

    def boom(_args) -> int:
        raise exc

    monkeypatch.setattr(info, "run", boom)
    assert cli.main(["info", "somewhere"]) == code
    err = capsys.readouterr().err
    assert err.startswith("nerd_herd info: ") and err.count("\n") == 1 and "Traceback" not in err
    assert all(w in err for w in words), err


@pytest.mark.parametrize(("argv", "out"), [
    (["info", "{bag}", "--recover"], "crashed_recovered"),
    (["info", "--recover", "{bag}"], "crashed_recovered"),
    (["info", "{bag}", "--recover", "{tmp}/elsewhere"], "elsewhere"),
    (["info", "--recover", "{tmp}/elsewhere", "{bag}"], "elsewhere"),
    (["info", "--recover", "{bag}", "{tmp}/elsewhere"], "elsewhere"),  # was: "no bag at .../elsewhere"
])
def test_info_recover_parses_unambiguously(tmp_path: Path, capsys: pytest.CaptureFixture[str], argv: list[str],
                                           out: str) -> None:
    from nerd_herd_ros import cli

    w = write_bag(tmp_path / "live", n=300, chunk_size=4096, close=False)
    crashed = _crash_copy(w, tmp_path / "crashed")
    w.close()
    argv = [a.format(bag=crashed.parent, tmp=tmp_path) for a in argv]
    assert cli.main(argv) == 0
    assert f"into {tmp_path / out}" in capsys.readouterr().out
    assert reader.summarize(tmp_path / out).complete
    assert not (tmp_path / "crashed" / "crashed_recovered").exists()


def test_info_without_a_bag_is_a_usage_error(capsys: pytest.CaptureFixture[str]) -> None:
    from nerd_herd_ros import cli

    assert cli.main(["info"]) == 2
    assert "bag" in capsys.readouterr().err


@pytest.mark.parametrize(("argv", "code", "message"), [
    (["info", "--recover", "{tmp}/missing", "{tmp}/out"], 1, "no bag at {tmp}/missing or at {tmp}/out"),
    # a second run: OUT now exists, and the bag was taken as OUT ("cannot create bag directory ...")
    (["info", "--recover", "{bag}", "{tmp}/done"], 2, "both {tmp}/done and {bag} exist"),
])
def test_info_recover_with_an_unclear_order_names_both_paths(tmp_path: Path, capsys: pytest.CaptureFixture[str],
                                                             argv: list[str], code: int, message: str) -> None:
    from nerd_herd_ros import cli

    w = write_bag(tmp_path / "live", n=50, chunk_size=4096, close=False)
    crashed = _crash_copy(w, tmp_path / "crashed")
    w.close()
    (tmp_path / "done").mkdir()
    (tmp_path / "done" / "x.mcap").write_bytes(b"")
    argv = [a.format(bag=crashed.parent, tmp=tmp_path) for a in argv]
    assert cli.main(argv) == code
    err = capsys.readouterr().err
    assert message.format(bag=crashed.parent, tmp=tmp_path) in err and err.count("\n") == 1, err
