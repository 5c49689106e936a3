"""Hostile or damaged bags: each gives a clear one-line error or a noted, counted rejection, never a traceback,
a blow-up or a silently wrong answer (inputs built here, as the review's crafted bags were)."""

from __future__ import annotations

import logging
from pathlib import Path

import pytest

from nerd_herd_ros.bag import reader

STRING = "std_msgs/msg/String"
STRING_DEF = "string data\n"
HELLO = b"\x00\x01\x00\x00\x03\x00\x00\x00hi\x00"  # CDR std_msgs/String "hi"


def other_tool_mcap(path: Path, qos: str) -> Path:
    """A finished one-message MCAP written by the mcap library, its channel's offered_qos_profiles ``qos``."""
    from mcap.writer import Writer

    with open(path, "wb") as f:
        w = Writer(f)
        w.start(profile="ros2", library="other-tool")
        sid = w.register_schema(STRING, "ros2msg", STRING_DEF.encode())
        cid = w.register_channel("/robot_0/behavior", "cdr", sid, metadata={"offered_qos_profiles": qos})
        w.add_message(cid, log_time=5, publish_time=5, data=HELLO)
        w.finish()
    return path


BAD_QOS = ["- history: [unclosed", "- history: keep_last\n  depth: \x07", "[" * 20000]


@pytest.mark.parametrize("qos", BAD_QOS, ids=["parser", "reader", "deep"])
def test_unreadable_qos_metadata_is_unknown_qos_noted_once(tmp_path: Path, qos: str,
                                                           capsys: pytest.CaptureFixture[str],
                                                           caplog: pytest.LogCaptureFixture) -> None:
    from nerd_herd_ros import cli

    f = other_tool_mcap(tmp_path / "other.mcap", qos)
    s = reader.summarize(f)
    assert s.message_count == 1 and [t.offered_qos_profiles for t in s.topics] == [[]]
    notes = [n for n in s.notes if "QoS" in n]
    assert len(notes) == 1 and "/robot_0/behavior" in notes[0] and "\n" not in notes[0]

    ch = reader.channels(f)["/robot_0/behavior"]  # what play uses: unknown QoS, a warning once
    with caplog.at_level(logging.WARNING):
        assert ch.offered_qos_profiles == [] and ch.offered_qos_profiles == []
    assert [r.getMessage() for r in caplog.records] == [ch.qos_note]

    assert cli.main(["info", str(f)]) == 0
    out = capsys.readouterr()
    assert "Traceback" not in out.err and out.out.count("offered QoS unreadable") == 1

    assert cli.main(["info", str(f), "--recover", str(tmp_path / "rec")]) == 0
    out = capsys.readouterr()
    assert "Traceback" not in out.err and out.out.count("offered QoS unreadable") == 1
    assert reader.summarize(tmp_path / "rec").message_count == 1


BOMB_BYTES = 256 << 20  # what a bomb chunk expands to; it declares len(records) (a few hundred bytes)


def zstd_bomb() -> bytes:
    zstandard = pytest.importorskip("zstandard")
    c = zstandard.ZstdCompressor(level=1).compressobj(size=BOMB_BYTES)  # the frame states its (huge) size
    zeros = bytes(1 << 20)
    return b"".join(c.compress(zeros) for _ in range(BOMB_BYTES >> 20)) + c.flush()


def lz4_bomb() -> bytes:
    lz4_frame = pytest.importorskip("lz4.frame")
    c = lz4_frame.LZ4FrameCompressor()
    zeros = bytes(1 << 20)
    return c.begin(source_size=BOMB_BYTES) + b"".join(c.compress(zeros) for _ in range(BOMB_BYTES >> 20)) + c.flush()


def bomb_mcap(path: Path, compression: str, monkeypatch: pytest.MonkeyPatch) -> Path:
    """A finished MCAP (summary, chunk index) whose one chunk declares its true size but expands to 256 MiB."""
    import mcap.writer
    from mcap.writer import CompressionType, Writer

    bomb = zstd_bomb() if compression == "zstd" else lz4_bomb()
    with monkeypatch.context() as m:
        if compression == "zstd":
            m.setattr(mcap.writer.zstandard, "compress", lambda _data: bomb)
        else:
            m.setattr(mcap.writer.lz4.frame, "compress", lambda _data: bomb)
        with open(path, "wb") as f:
            w = Writer(f, compression=CompressionType.ZSTD if compression == "zstd" else CompressionType.LZ4)
            w.start(profile="ros2", library="bomb")
            sid = w.register_schema(STRING, "ros2msg", STRING_DEF.encode())
            cid = w.register_channel("/robot_0/behavior", "cdr", sid)
            for t in range(3):
                w.add_message(cid, log_time=t, publish_time=t, data=HELLO)
            w.finish()
    return path


def peak_bytes(call) -> int:
    import tracemalloc

    tracemalloc.start()
    try:
        call()
        return tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()


@pytest.mark.parametrize("compression", ["zstd", "lz4"])
def test_a_decompression_bomb_is_a_damaged_chunk_not_a_blow_up(tmp_path: Path, compression: str,
                                                               monkeypatch: pytest.MonkeyPatch) -> None:
    f = bomb_mcap(tmp_path / "bomb.mcap", compression, monkeypatch)
    limit = 16 << 20

    checks: list = []
    assert peak_bytes(lambda: checks.extend(reader.verify(f))) < limit  # the linear scan
    assert len(checks[0].bad_chunk_offsets) == 1 and checks[0].messages == 0 and not checks[0].ok

    def iterate() -> None:  # the finished file's indexed, log-time ordered read (what play and view use)
        with pytest.raises(reader.BagReadError, match=r"bomb\.mcap: damaged chunk \(chunk at byte offset \d+"):
            for _ in reader.iter_messages(f):
                pass

    assert peak_bytes(iterate) < limit

    # A footer whose summary start points at the bomb chunk: the summary is not read through it.
    import struct

    from nerd_herd_ros.bag import writer as wr

    data = bytearray(f.read_bytes())
    chunk_at = len(wr.MAGIC)
    while data[chunk_at] != wr.OP_CHUNK:  # the first chunk record
        chunk_at += 9 + struct.unpack_from("<Q", data, chunk_at + 1)[0]
    footer_at = len(data) - len(wr.MAGIC) - 29
    struct.pack_into("<Q", data, footer_at + 9, chunk_at)
    g = tmp_path / "bomb_summary.mcap"
    g.write_bytes(bytes(data))
    got: list = []
    assert peak_bytes(lambda: got.append(reader.summarize(g))) < limit
    assert got[0].message_count == 0


@pytest.mark.parametrize("compression", ["zstd", "lz4", "zstandard"])
def test_decompression_stops_at_the_declared_size(compression: str) -> None:
    bomb = lz4_bomb() if compression == "lz4" else zstd_bomb()
    if compression == "zstandard":  # the fallback without compression.zstd / backports.zstd
        assert peak_bytes(lambda: reader._zstandard_frames(bomb, 100)) < 4 << 20
        assert reader._zstandard_frames(bomb, 100) is None
        return
    assert peak_bytes(lambda: reader._decompress(compression, bomb, 100)) < 4 << 20
    assert reader._decompress(compression, bomb, 100) is None


@pytest.mark.parametrize("compression", ["zstd", "lz4"])
def test_a_chunk_declaring_more_than_a_gibibyte_is_not_expanded(compression: str) -> None:
    """The cap trusted the declared size: a few kB of zeros that honestly declared 16 GiB took that much."""
    bomb = lz4_bomb() if compression == "lz4" else zstd_bomb()
    assert peak_bytes(lambda: reader._decompress(compression, bomb, 16 << 30)) < 4 << 20
    assert reader._decompress(compression, bomb, reader.MAX_CHUNK_BYTES + 1) is None


def finished_bag(path: Path) -> Path:
    """A small bag directory written by the project's own writer (metadata.yaml + one .mcap)."""
    from nerd_herd_ros.bag.writer import BagWriter

    w = BagWriter(path, chunk_size=4096)
    cid = w.add_topic("/robot_0/behavior", STRING, STRING_DEF)
    for i in range(20):
        w.write(cid, 1_000_000_000 + i, 1_000_000_000 + i, HELLO)
    w.close()
    return path


@pytest.mark.parametrize("text", ["[" * 20000, "- " * 5000 + "x",
                                  "{" * 5000 + "}" * 5000])
def test_a_deeply_nested_metadata_yaml_is_a_one_line_error(tmp_path: Path, text: str,
                                                           capsys: pytest.CaptureFixture[str]) -> None:
    from nerd_herd_ros import cli

    bag = finished_bag(tmp_path / "b")
    (bag / "metadata.yaml").write_text(text)
    for call in (reader.summarize, reader.channels, lambda p: list(reader.iter_messages(p))):
        with pytest.raises(reader.BagReadError, match="metadata.yaml: .*nested too deeply"):
            call(bag)
    assert cli.main(["info", str(bag)]) == 1
    err = capsys.readouterr().err
    assert err.startswith("nerd_herd info: ") and err.count("\n") == 1 and "metadata.yaml" in err


def test_an_oversized_metadata_yaml_is_refused_unread(tmp_path: Path) -> None:
    from nerd_herd_ros.params import MAX_YAML_BYTES

    bag = finished_bag(tmp_path / "b")
    with open(bag / "metadata.yaml", "wb") as f:
        f.truncate(MAX_YAML_BYTES + 1)  # sparse: no disk used
    with pytest.raises(reader.BagReadError, match="metadata.yaml: .*bytes"):
        reader.summarize(bag)


def test_recovering_a_finished_bag_says_finished(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    from nerd_herd_ros import cli

    bag = finished_bag(tmp_path / "b")
    _, res = reader.recover(bag, tmp_path / "r1")
    assert res.footer and not res.truncated
    assert cli.main(["info", str(bag), "--recover", str(tmp_path / "r2")]) == 0
    assert "(finished)" in capsys.readouterr().out

    cut = tmp_path / "cut"  # the same file without its footer and summary: unfinished, not finished
    cut.mkdir()
    data = (bag / "b_0.mcap").read_bytes()
    (cut / "b_0.mcap").write_bytes(data[:len(data) // 2])
    _, res = reader.recover(cut, tmp_path / "r3")
    assert not res.footer and res.truncated
    for names in (("a.mcap", "b.mcap"), ("b.mcap", "a.mcap")):  # two files, one of them cut: not finished
        two = tmp_path / f"two_{names[0]}"
        two.mkdir()
        (two / names[0]).write_bytes(data)
        (two / names[1]).write_bytes(data[:len(data) // 2])
        _, res = reader.recover(two, tmp_path / f"r_{names[0]}")
        assert not res.footer and res.messages > 20


def edit_statistics(src: Path, dst: Path) -> None:
    """A copy of ``src`` whose summary Statistics record claims 1000 messages fewer (the CRC left as it was)."""
    import struct

    from nerd_herd_ros.bag import writer as wr

    b = bytearray(src.read_bytes())
    _op, _ln, start, offsets, _crc = struct.unpack_from("<BQQQI", b, len(b) - 8 - 29)
    o = start
    while o < offsets:
        op, ln = struct.unpack_from("<BQ", b, o)
        if op == wr.OP_STATISTICS:
            (count,) = struct.unpack_from("<Q", b, o + 9)
            struct.pack_into("<Q", b, o + 9, count + 1000)
        o += 9 + ln
    dst.write_bytes(bytes(b))


def test_an_edited_summary_is_not_trusted(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    from nerd_herd_ros import cli

    bag = finished_bag(tmp_path / "b")
    good = reader.summarize(bag)
    assert good.complete and good.message_count == 20 and not good.notes
    bad = tmp_path / "bad.mcap"
    edit_statistics(bag / "b_0.mcap", bad)

    s = reader.summarize(bad)  # the counts are the data's, and the damage is said
    assert s.message_count == 20 and [t.message_count for t in s.topics] == [20] and not s.complete
    assert any("summary section damaged" in n and "CRC" in n for n in s.notes), s.notes
    (check,) = reader.verify(bad)
    assert not check.ok and any("summary section is damaged" in p for p in check.problems)
    assert [m.log_time for m in reader.iter_messages(bad)] == [1_000_000_000 + i for i in range(20)]

    assert cli.main(["info", str(bad)]) == 0
    out = capsys.readouterr().out
    assert "Messages:          20" in out and "summary section damaged" in out
    assert cli.main(["info", "--verify", str(bad)]) == 1
    assert "Traceback" not in capsys.readouterr().err
