"""Saving and restoring one robot: round trip, atomic writes, rejected files moved aside."""

from __future__ import annotations

import hashlib
import json
import os
from collections.abc import Callable
from datetime import datetime, timezone
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from nerd_herd_ros.learning import Learner, RobotSnapshot
from nerd_herd_ros.learning.persistence import (
    FORMAT_VERSION,
    MAX_FILE_BYTES,
    CorruptLearnerFile,
    IncompatibleLearnerFile,
    LearnerFileError,
    ShapeMismatch,
    StrategyMismatch,
    VersionMismatch,
    encode,
    load_robot,
    quarantine,
    restore_or_quarantine,
    save_robot,
    write_snapshot,
)
from nerd_herd_ros.learning.space import E_BW, E_GD, E_P, N_EVENTS


def trained(strategy: str = "progress", n: int = 3) -> Learner:
    """A learner whose robots have seen some events."""
    learner = Learner(n, strategy=strategy, rng=np.random.default_rng(1))
    rng = np.random.default_rng(2)
    for k in range(300):
        running = np.maximum(learner.active_conditions, 0)
        c = rng.integers(0, 16, n) if k % 7 == 0 else running
        ev = np.zeros((n, N_EVENTS), dtype=bool)
        ev[:, E_P] = rng.random(n) < 0.1
        ev[:, E_GD] = rng.random(n) < 0.1
        ev[:, E_BW] = rng.random(n) < 0.05
        learner.observe(0.5 * k, c, ev, rng.uniform(0, 1, n), rng.uniform(0, 3, n))
    return learner


def assert_same(a: RobotSnapshot, b: RobotSnapshot) -> None:
    assert a.strategy == b.strategy
    np.testing.assert_array_equal(a.table, b.table)
    np.testing.assert_array_equal(a.selections, b.selections)
    np.testing.assert_array_equal(a.visits, b.visits)


@pytest.mark.parametrize("strategy", ["progress", "heterogeneous", "q_learning"])
def test_round_trip(tmp_path: Path, strategy: str) -> None:
    source = trained(strategy)
    assert not np.all(source.table()[1] == source.table()[1, 0, 0])  # something was learned
    path = tmp_path / "robot1.json"
    save_robot(source, 1, path)
    target = Learner(1, strategy=strategy, rng=np.random.default_rng(9))
    load_robot(target, 0, path)
    assert_same(target.snapshot(0), source.snapshot(1))
    assert target.behaviors.tolist() == [-1]  # selects afresh on its next tick
    assert sorted(os.listdir(tmp_path)) == ["robot1.json"]  # no temporary files left behind


def test_a_restored_robot_continues_with_its_tried_flags(tmp_path: Path) -> None:
    source = Learner(1, strategy="heterogeneous")
    ev = np.zeros((1, N_EVENTS), dtype=bool)
    t = 0.0
    for c in [0, 8, 0, 8, 0, 8, 0]:  # tries all four behaviors in condition 0, ends running resting there
        source.observe(t, np.array([c]), ev, np.ones(1), np.ones(1))
        t += 1.0
    grasp = ev.copy()
    grasp[0, E_P] = True
    source.observe(t, np.array([4]), grasp, np.ones(1), np.ones(1))  # credits resting in 0000
    save_robot(source, 0, tmp_path / "r.json")
    fresh = Learner(1, strategy="heterogeneous")
    load_robot(fresh, 0, tmp_path / "r.json")
    assert fresh.observe(0.0, np.array([0]), ev, np.ones(1), np.ones(1)).tolist() == [3]  # best, not untried


def test_saving_replaces_atomically_and_a_failed_write_keeps_the_old_file(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    path = tmp_path / "robot.json"
    first = trained("heterogeneous", 1)
    save_robot(first, 0, path)
    old = path.read_bytes()

    def broken(src: str, dst: str) -> None:
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(os, "replace", broken)
    with pytest.raises(OSError, match="No space"):
        save_robot(Learner(1, strategy="heterogeneous"), 0, path)
    monkeypatch.undo()
    assert path.read_bytes() == old
    assert sorted(os.listdir(tmp_path)) == ["robot.json"]
    save_robot(Learner(1, strategy="heterogeneous"), 0, path)
    assert path.read_bytes() != old


def good_doc() -> dict[str, Any]:
    return json.loads(encode(trained("progress", 1).snapshot(0)))


def forged(change: Callable[[dict[str, Any]], None]) -> bytes:
    """A document with a consistent checksum after ``change`` edits it."""
    doc = good_doc()
    change(doc)
    payload = json.dumps(doc["payload"], sort_keys=True, separators=(",", ":"), allow_nan=False).encode()
    doc["sha256"] = hashlib.sha256(payload).hexdigest()
    return json.dumps(doc).encode()


def altered_number() -> bytes:
    doc = good_doc()
    doc["payload"]["table"][0][0] += 1.0  # checksum left stale
    return json.dumps(doc).encode()


def nan_in_table() -> bytes:
    doc = good_doc()
    doc["payload"]["table"][0][0] = float("nan")
    return json.dumps(doc).encode()  # json writes NaN, which no checksum can cover


def overflowing_number() -> bytes:
    doc = good_doc()
    doc["payload"]["table"][0][0] = 12345.678
    return json.dumps(doc).encode().replace(b"12345.678", b"5e999")  # json reads it as inf


def set_path(*keys: Any, value: Any) -> Callable[[dict[str, Any]], None]:
    def change(doc: dict[str, Any]) -> None:
        node = doc
        for key in keys[:-1]:
            node = node[key]
        node[keys[-1]] = value

    return change


GOOD = encode(trained("progress", 1).snapshot(0))

BAD_FILES: list[tuple[str, Callable[[], bytes], type[LearnerFileError], str]] = [
    ("truncated", lambda: GOOD[: len(GOOD) // 2], CorruptLearnerFile, "truncated"),
    ("empty", lambda: b"", CorruptLearnerFile, "truncated"),
    ("binary", lambda: bytes(range(256)), CorruptLearnerFile, "damaged"),
    ("other json", lambda: b'{"hello": 1}', CorruptLearnerFile, "not a learner table file"),
    ("altered", altered_number, CorruptLearnerFile, "checksum"),
    ("nan", lambda: nan_in_table(), CorruptLearnerFile, "non-finite"),
    ("version", lambda: forged(set_path("version", value=FORMAT_VERSION + 1)), VersionMismatch, "version 2"),
    (
        "strategy",
        lambda: forged(set_path("payload", "strategy", value="heterogeneous")),
        StrategyMismatch,
        "'heterogeneous' table",
    ),
    (
        "unknown strategy",
        lambda: forged(set_path("payload", "strategy", value="sarsa")),
        CorruptLearnerFile,
        "unknown strategy",
    ),
    ("rows", lambda: forged(lambda d: d["payload"]["table"].pop()), ShapeMismatch, r"shape \(16, 4\)"),
    ("columns", lambda: forged(lambda d: d["payload"]["selections"][3].append(0)), ShapeMismatch, "selections"),
    ("visits", lambda: forged(set_path("payload", "visits", value=[1, 2])), ShapeMismatch, "visits"),
    (
        "layout",
        lambda: forged(set_path("payload", "behaviors", value=["homing", "safe-wandering", "dispersion", "resting"])),
        ShapeMismatch,
        "layout",
    ),
    ("text", lambda: forged(set_path("payload", "table", 2, 1, value="50")), CorruptLearnerFile, "expected a number"),
    ("negative", lambda: forged(set_path("payload", "visits", 0, value=-3)), CorruptLearnerFile, "negative"),
    ("float count", lambda: forged(set_path("payload", "selections", 0, 0, value=1.5)), CorruptLearnerFile, "integer"),
    # numbers json parses but a float or an int64 cannot hold, and nesting too deep to parse
    ("overflowing number", lambda: overflowing_number(), CorruptLearnerFile, "5e999 is too large for a float"),
    ("huge count", lambda: forged(set_path("payload", "visits", 0, value=10**30)), CorruptLearnerFile,
     "visits: a number too large"),
    ("huge table value", lambda: forged(set_path("payload", "table", 0, 0, value=10**400)), CorruptLearnerFile,
     "table: a number too large"),
    ("deep nesting", lambda: b'{"format": "x", "payload": ' + b"[" * 100_000 + b"]" * 100_000 + b"}",
     CorruptLearnerFile, "not a valid learner file"),
    (
        "out of range",
        lambda: forged(set_path("payload", "table", 0, 0, value=250.0)),
        IncompatibleLearnerFile,
        "outside",
    ),
]


@pytest.mark.parametrize(("name", "content", "error", "message"), BAD_FILES, ids=[b[0] for b in BAD_FILES])
def test_bad_files_raise_specific_errors_and_are_moved_aside(
    tmp_path: Path, name: str, content: Callable[[], bytes], error: type[LearnerFileError], message: str
) -> None:
    data = content()
    path = tmp_path / "robot.json"
    path.write_bytes(data)
    learner = Learner(1, strategy="progress")
    with pytest.raises(error, match=message) as info:
        load_robot(learner, 0, path)
    assert info.value.path == path and str(path) in str(info.value)
    assert np.all(learner.table() == 50.0)  # nothing half-loaded

    outcome = restore_or_quarantine(learner, 0, path)
    assert outcome.status == "quarantined" and isinstance(outcome.error, error)
    assert not path.exists()
    assert outcome.moved_to is not None and outcome.moved_to.name.startswith("robot.json.corrupt-")
    assert outcome.moved_to.read_bytes() == data  # moved, not rewritten
    save_robot(learner, 0, path)  # the next save does not touch the quarantined file
    assert outcome.moved_to.read_bytes() == data


def test_missing_file_is_not_quarantined(tmp_path: Path) -> None:
    learner = Learner(1, strategy="progress")
    with pytest.raises(FileNotFoundError):
        load_robot(learner, 0, tmp_path / "none.json")
    outcome = restore_or_quarantine(learner, 0, tmp_path / "none.json")
    assert outcome.status == "missing" and outcome.moved_to is None
    assert os.listdir(tmp_path) == []


def test_good_file_loads_through_restore_or_quarantine(tmp_path: Path) -> None:
    path = tmp_path / "r.json"
    save_robot(trained("progress", 1), 0, path)
    learner = Learner(1, strategy="progress")
    assert restore_or_quarantine(learner, 0, path).status == "loaded"
    assert path.exists()


def test_quarantine_never_overwrites_an_earlier_one(tmp_path: Path) -> None:
    now = datetime(2024, 5, 1, 12, 0, 0, tzinfo=timezone.utc)
    names = []
    for k in range(3):
        path = tmp_path / "r.json"
        path.write_text(f"bad {k}")
        names.append(quarantine(path, now=now).name)
    assert names == [
        "r.json.corrupt-20240501T120000Z",
        "r.json.corrupt-20240501T120000Z-1",
        "r.json.corrupt-20240501T120000Z-2",
    ]
    assert [(tmp_path / n).read_text() for n in names] == ["bad 0", "bad 1", "bad 2"]


def test_restore_checks_the_snapshot() -> None:
    learner = Learner(2, strategy="heterogeneous")
    snap = learner.snapshot(0)
    with pytest.raises(ValueError, match="strategy"):
        Learner(1, strategy="progress").restore(0, snap)
    with pytest.raises(ValueError, match="robot"):
        learner.restore(2, snap)
    bad = RobotSnapshot("heterogeneous", np.full((16, 4), np.nan), snap.selections, snap.visits)
    with pytest.raises(ValueError, match="nan"):
        learner.restore(0, bad)
    with pytest.raises(ValueError, match="finite"):
        encode(bad)


def _snap_with(**change: object) -> RobotSnapshot:
    snap = trained("progress", 1).snapshot(0)
    fields = {"strategy": snap.strategy, "table": snap.table, "selections": snap.selections, "visits": snap.visits}
    fields.update(change)
    return RobotSnapshot(**fields)  # type: ignore[arg-type]


@pytest.mark.parametrize(("change", "message"), [
    ({"strategy": "sarsa"}, "unknown strategy"),
    ({"visits": -np.ones(16, dtype=np.int64)}, "negative counts"),
    ({"selections": np.zeros((16, 3), dtype=np.int64)}, "selections: expected shape"),
    ({"visits": np.zeros(15, dtype=np.int64)}, "visits: expected shape"),
    ({"visits": np.full(16, 2.5)}, "visits must be whole numbers"),  # was truncated to 2 without a word
])
def test_encode_refuses_what_decode_would_refuse(change: dict[str, object], message: str) -> None:
    """Never write a table file that cannot be read back (it would be quarantined at the next start)."""
    with pytest.raises(ValueError, match=message):
        encode(_snap_with(**change))


def test_a_refused_snapshot_leaves_the_saved_file_alone(tmp_path) -> None:
    path = tmp_path / "t.json"
    write_snapshot(path, _snap_with())
    before = path.read_bytes()
    with pytest.raises(ValueError):
        write_snapshot(path, _snap_with(strategy="sarsa"))
    assert path.read_bytes() == before and sorted(p.name for p in tmp_path.iterdir()) == ["t.json"]


def _fifo(path: Path) -> None:
    os.mkfifo(path)


def _dev_zero(path: Path) -> None:
    path.symlink_to("/dev/zero")


def _directory(path: Path) -> None:
    path.mkdir()


def _too_large(path: Path) -> None:
    path.write_bytes(b" " * (MAX_FILE_BYTES + 1))


@pytest.mark.parametrize(("make", "message"), [
    (_fifo, "truncated"),  # no writer: read as empty (opening one blocked the node forever, deaf to SIGTERM)
    (_dev_zero, f"more than the {MAX_FILE_BYTES} bytes"),  # reading it ran the machine out of memory
    (_directory, "a directory, not a file"),
    (_too_large, f"{MAX_FILE_BYTES + 1} bytes, more than the {MAX_FILE_BYTES}"),
], ids=["fifo", "dev-zero", "directory", "too-large"])
def test_a_table_path_that_is_no_table_file_is_refused_unread(tmp_path: Path, make: Callable[[Path], None],
                                                               message: str) -> None:
    path = tmp_path / "robot.json"
    make(path)
    learner = Learner(1, strategy="progress")
    with pytest.raises(CorruptLearnerFile, match=message):
        load_robot(learner, 0, path)
    outcome = restore_or_quarantine(learner, 0, path)  # moved aside, whatever it is; the next save writes a file
    assert outcome.status == "quarantined" and not os.path.lexists(path)
    save_robot(learner, 0, path)
    assert restore_or_quarantine(Learner(1, strategy="progress"), 0, path).status == "loaded"


def test_a_symlinked_table_file_stays_a_link_to_the_saved_table(tmp_path: Path) -> None:
    """The save replaced the link with a regular file: the table the link pointed to went stale."""
    real = tmp_path / "store" / "robot_0.json"
    real.parent.mkdir()
    link = tmp_path / "robot_0.json"
    link.symlink_to(real)
    first = trained("progress", 1)
    save_robot(first, 0, link)  # a dangling link: its target is created
    assert link.is_symlink() and real.is_file()
    second = trained("progress", 1)
    second.observe(999.0, np.array([4]), np.zeros((1, N_EVENTS), dtype=bool), np.array([np.inf]), np.array([1.0]))
    save_robot(second, 0, link)
    assert link.is_symlink() and os.readlink(link) == str(real)
    back = Learner(1, strategy="progress")
    load_robot(back, 0, real)
    assert np.array_equal(back.table(), second.table()) and np.array_equal(back.visits(), second.visits())
    assert sorted(p.name for p in real.parent.iterdir()) == ["robot_0.json"]  # no temp file left
