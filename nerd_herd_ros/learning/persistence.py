"""Saving and restoring one robot's learned table.

File format: UTF-8 JSON ::

    {"format": "nerd_herd_ros.learning.robot-table", "version": 1,
     "payload": {"strategy": ..., "conditions": [...], "behaviors": [...],
                 "table": 16 x 4 numbers, "selections": 16 x 4 integers,
                 "visits": 16 integers},
     "sha256": hex digest of the payload serialised canonically}

The condition and behavior name lists pin the table layout (see
:mod:`.space`).  Only the learned state is stored -- the table, how often
each behavior was tried in each condition, the ticks spent in each
condition and the strategy -- not the running behavior: a restored robot
selects afresh on its next tick.

Writes are atomic: a temporary file in the target's directory is written,
fsynced and ``os.replace``-d over the target (then the directory is
fsynced), so a crash leaves either the old or the new file.  Reading checks
everything and raises a :class:`LearnerFileError` subclass naming the file
and the problem; :func:`quarantine` moves a rejected file aside as
``<name>.corrupt-<UTC timestamp>`` instead of letting the next save
overwrite it, and :func:`restore_or_quarantine` combines the two for a node
starting up.
"""

from __future__ import annotations

import contextlib
import hashlib
import json
import math
import os
import tempfile
from dataclasses import dataclass
from datetime import datetime, timezone
from pathlib import Path
from typing import Any

import numpy as np

from nerd_herd_ros.files import FileRefused, read_small_file

from .config import STRATEGIES
from .learner import Learner, RobotSnapshot
from .space import BEHAVIORS, CONDITION_PREDICATES, N_BEHAVIORS, N_CONDITIONS

FORMAT = "nerd_herd_ros.learning.robot-table"
FORMAT_VERSION = 1


class LearnerFileError(Exception):
    """A saved learner file cannot be used."""

    def __init__(self, path: str | os.PathLike[str], problem: str) -> None:
        self.path = Path(path)
        self.problem = problem
        super().__init__(f"{self.path}: {problem}")


class CorruptLearnerFile(LearnerFileError):
    """Unreadable, truncated, not JSON, wrong checksum or invalid contents."""


class IncompatibleLearnerFile(LearnerFileError):
    """An intact file that does not fit this learner."""


class VersionMismatch(IncompatibleLearnerFile):
    """Written by another version of the file format."""


class StrategyMismatch(IncompatibleLearnerFile):
    """Holds the table of another strategy."""


class ShapeMismatch(IncompatibleLearnerFile):
    """Table, counters or layout (conditions, behaviors) of the wrong shape."""


def _canonical(payload: Any) -> bytes:
    return json.dumps(payload, sort_keys=True, separators=(",", ":"), allow_nan=False).encode("utf-8")


def encode(snap: RobotSnapshot) -> bytes:
    """The file contents for ``snap``; ``ValueError`` for a snapshot :func:`decode` would refuse.

    The contents are decoded again before they are returned, so nothing is
    ever written that cannot be read back (an unknown strategy, negative or
    misshapen counts).
    """
    table = np.asarray(snap.table, dtype=np.float64)
    if table.shape != (N_CONDITIONS, N_BEHAVIORS) or not np.isfinite(table).all():
        raise ValueError(f"snapshot table must be finite and ({N_CONDITIONS}, {N_BEHAVIORS})")
    for name in ("selections", "visits"):
        counts = np.asarray(getattr(snap, name))
        if counts.dtype.kind not in "iu" and not (np.isfinite(counts).all() and (counts == np.round(counts)).all()):
            raise ValueError(f"snapshot {name} must be whole numbers")
    payload = {
        "strategy": snap.strategy,
        "conditions": list(CONDITION_PREDICATES),
        "behaviors": list(BEHAVIORS),
        "table": table.tolist(),
        "selections": np.asarray(snap.selections, dtype=np.int64).tolist(),
        "visits": np.asarray(snap.visits, dtype=np.int64).tolist(),
    }
    doc = {
        "format": FORMAT,
        "version": FORMAT_VERSION,
        "payload": payload,
        "sha256": hashlib.sha256(_canonical(payload)).hexdigest(),
    }
    data = (json.dumps(doc, indent=1, allow_nan=False) + "\n").encode("utf-8")
    try:
        decode(data)
    except LearnerFileError as exc:
        raise ValueError(f"snapshot would not read back: {exc}") from exc
    return data


def _reject_constant(name: str) -> float:
    raise ValueError(f"non-finite number {name} in file")


def _finite_float(text: str) -> float:
    value = float(text)
    if not math.isfinite(value):  # 5e999: json reads it as infinity
        raise ValueError(f"number {text} is too large for a float")
    return value


def _numbers(path: Path, name: str, value: Any, shape: tuple[int, ...], integer: bool) -> np.ndarray:
    def walk(v: Any, depth: int) -> Any:
        if depth == len(shape):
            ok = isinstance(v, int) if integer else isinstance(v, (int, float))
            if isinstance(v, bool) or not ok:
                kind = "an integer" if integer else "a number"
                raise CorruptLearnerFile(path, f"{name}: expected {kind}, found {v!r}")
            return v
        if not isinstance(v, list) or len(v) != shape[depth]:
            got = f"a list of {len(v)}" if isinstance(v, list) else type(v).__name__
            raise ShapeMismatch(path, f"{name}: expected shape {shape}, found {got} at depth {depth}")
        return [walk(x, depth + 1) for x in v]

    try:
        arr = np.asarray(walk(value, 0), dtype=np.int64 if integer else np.float64)
    except OverflowError as exc:  # an integer beyond int64 (or, for the table, beyond a float)
        raise CorruptLearnerFile(path, f"{name}: a number too large ({exc})") from exc
    if not integer and not np.isfinite(arr).all():
        raise CorruptLearnerFile(path, f"{name}: contains non-finite values")
    if integer and (arr < 0).any():
        raise CorruptLearnerFile(path, f"{name}: contains negative counts")
    return arr


def decode(data: bytes, path: str | os.PathLike[str] = "<memory>", strategy: str | None = None) -> RobotSnapshot:
    """Parse and check file contents; ``strategy`` is the one the caller expects.

    Every problem with the contents is a :class:`LearnerFileError`, including
    a number too large for a float (``5e999``), a count too large for an
    integer and JSON nested too deeply to parse.
    """
    p = Path(path)
    try:
        doc = json.loads(data.decode("utf-8"), parse_constant=_reject_constant, parse_float=_finite_float)
    except (UnicodeDecodeError, ValueError, RecursionError) as exc:
        raise CorruptLearnerFile(p, f"not a valid learner file (truncated or damaged JSON: {exc!r})") from exc
    if not isinstance(doc, dict) or doc.get("format") != FORMAT:
        raise CorruptLearnerFile(p, f"not a learner table file (missing format {FORMAT!r})")
    version = doc.get("version")
    if version != FORMAT_VERSION or isinstance(version, bool):
        raise VersionMismatch(p, f"file format version {version!r}, this software reads version {FORMAT_VERSION}")
    payload = doc.get("payload")
    digest = doc.get("sha256")
    if not isinstance(payload, dict) or not isinstance(digest, str):
        raise CorruptLearnerFile(p, "payload or checksum missing")
    if hashlib.sha256(_canonical(payload)).hexdigest() != digest:
        raise CorruptLearnerFile(p, "checksum mismatch: the contents were altered or damaged")
    name = payload.get("strategy")
    if name not in STRATEGIES:
        raise CorruptLearnerFile(p, f"unknown strategy {name!r}")
    if strategy is not None and name != strategy:
        raise StrategyMismatch(p, f"holds a {name!r} table, the learner runs {strategy!r}")
    if payload.get("conditions") != list(CONDITION_PREDICATES) or payload.get("behaviors") != list(BEHAVIORS):
        raise ShapeMismatch(
            p,
            f"table layout differs: conditions {payload.get('conditions')!r}, behaviors {payload.get('behaviors')!r}; "
            f"expected {list(CONDITION_PREDICATES)} and {list(BEHAVIORS)}",
        )
    return RobotSnapshot(
        strategy=name,
        table=_numbers(p, "table", payload.get("table"), (N_CONDITIONS, N_BEHAVIORS), integer=False),
        selections=_numbers(p, "selections", payload.get("selections"), (N_CONDITIONS, N_BEHAVIORS), integer=True),
        visits=_numbers(p, "visits", payload.get("visits"), (N_CONDITIONS,), integer=True),
    )


def write_snapshot(path: str | os.PathLike[str], snap: RobotSnapshot) -> None:
    """Atomically write ``snap`` to ``path`` (temp file, fsync, ``os.replace``).

    A ``path`` that is a symbolic link is followed: the file it points to is replaced (beside it, so the
    rename stays atomic) and the link is kept; replacing the link itself would leave its target stale.
    """
    target = Path(os.path.realpath(path))
    data = encode(snap)
    fd, tmp = tempfile.mkstemp(prefix=f".{target.name}.", suffix=".tmp", dir=target.parent)
    try:
        os.fchmod(fd, 0o644)  # mkstemp's 0600 would hide the table from other users (e.g. a monitoring tool)
        with os.fdopen(fd, "wb") as fh:
            fh.write(data)
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, target)
    except BaseException:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(tmp)
        raise
    with contextlib.suppress(OSError):  # make the rename durable where directories can be fsynced
        dfd = os.open(target.parent, os.O_RDONLY)
        try:
            os.fsync(dfd)
        finally:
            os.close(dfd)


#: No table file is anywhere near this size (one robot's is a few kB); a larger one is refused unread.
MAX_FILE_BYTES = 1 << 20


def _read_table_bytes(p: Path) -> bytes:
    """The bytes of the file ``p`` (:func:`~nerd_herd_ros.files.read_small_file`), at most MAX_FILE_BYTES."""
    try:
        return read_small_file(p, MAX_FILE_BYTES)
    except FileNotFoundError:
        raise
    except FileRefused as exc:
        raise CorruptLearnerFile(p, str(exc)) from exc
    except OSError as exc:
        raise CorruptLearnerFile(p, f"cannot read ({exc.strerror})") from exc


def read_snapshot(path: str | os.PathLike[str], strategy: str | None = None) -> RobotSnapshot:
    """Read and check a saved robot; ``FileNotFoundError`` if there is none."""
    p = Path(path)
    return decode(_read_table_bytes(p), p, strategy)


def save_robot(learner: Learner, robot: int, path: str | os.PathLike[str]) -> None:
    """Save robot ``robot`` of ``learner`` to ``path``."""
    write_snapshot(path, learner.snapshot(robot))


def load_robot(learner: Learner, robot: int, path: str | os.PathLike[str]) -> None:
    """Restore robot ``robot`` of ``learner`` from ``path`` (raises :class:`LearnerFileError`)."""
    snap = read_snapshot(path, learner.strategy)
    try:
        learner.restore(robot, snap)
    except ValueError as exc:
        raise IncompatibleLearnerFile(path, str(exc)) from exc


def set_aside(path: str | os.PathLike[str], tag: str, now: datetime | None = None) -> Path:
    """Rename ``path`` to ``<name>.<tag>-<UTC timestamp>[-k]`` (never over a file) and return the new path."""
    p = Path(path)
    stamp = (now or datetime.now(timezone.utc)).astimezone(timezone.utc).strftime("%Y%m%dT%H%M%SZ")
    target = p.with_name(f"{p.name}.{tag}-{stamp}")
    k = 0
    while target.exists():
        k += 1
        target = p.with_name(f"{p.name}.{tag}-{stamp}-{k}")
    os.rename(p, target)
    return target


def quarantine(path: str | os.PathLike[str], now: datetime | None = None) -> Path:
    """Move a rejected file aside to ``<name>.corrupt-<UTC timestamp>[-k]`` and return the new path."""
    return set_aside(path, "corrupt", now)


@dataclass
class RestoreOutcome:
    """Result of :func:`restore_or_quarantine`."""

    status: str  #: "loaded", "missing" or "quarantined"
    moved_to: Path | None = None
    error: LearnerFileError | None = None


def restore_or_quarantine(learner: Learner, robot: int, path: str | os.PathLike[str]) -> RestoreOutcome:
    """Load ``path`` into ``robot``; if it is rejected, move it aside and keep the fresh table."""
    try:
        load_robot(learner, robot, path)
    except FileNotFoundError:
        return RestoreOutcome("missing")
    except LearnerFileError as exc:
        return RestoreOutcome("quarantined", moved_to=quarantine(path), error=exc)
    return RestoreOutcome("loaded")


__all__ = [
    "FORMAT",
    "FORMAT_VERSION",
    "MAX_FILE_BYTES",
    "CorruptLearnerFile",
    "IncompatibleLearnerFile",
    "LearnerFileError",
    "RestoreOutcome",
    "ShapeMismatch",
    "StrategyMismatch",
    "VersionMismatch",
    "decode",
    "encode",
    "load_robot",
    "quarantine",
    "read_snapshot",
    "restore_or_quarantine",
    "save_robot",
    "write_snapshot",
]
