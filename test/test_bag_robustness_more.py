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
