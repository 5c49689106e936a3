"""Ground truth from a recorded bag, without ROS.

Reads a rosbag2 directory (``metadata.yaml`` + ``.mcap`` files) or a bare
``.mcap`` with the ``mcap`` library and decodes the CDR messages with
``mcap-ros2-support`` (which parses the ros2msg schemas embedded in the file),
so no rclpy or message packages are needed.

The file is read front to back record by record, not through its summary
index, so a bag whose recorder was killed (no summary, no footer, a last chunk
cut short) yields everything up to the last complete chunk; the result then
says ``truncated``.

From sim_node's topics (see :mod:`nerd_herd_ros.topics`):

* ``/ground_truth/poses`` (PoseArray, index = robot id, yaw in quaternion z/w) -> ``poses (T, n, 3)``;
* ``/ground_truth/pucks`` (PoseArray, ``position.z`` = 1 + carrier id while carried) -> ``pucks``, carriers;
* ``/ground_truth/markers`` (MarkerArray): the first one with the ``walls`` strip gives the arena
  (walls, home, obstacles, edges), the robots' CUBE scale their length and width, the ``robot_ids``
  texts their labels, the ``pucks`` SPHERE_LIST scale the puck size;
* ``/ground_truth/status`` (DiagnosticArray) key/values over time (``pucks_delivered`` ...).
"""

from __future__ import annotations

import contextlib
import io
import math
from collections.abc import Iterable, Iterator
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from nerd_herd_ros.viz.rtv import ArenaGeometry, RunData, carrying_state

GT_POSES = "/ground_truth/poses"
GT_PUCKS = "/ground_truth/pucks"
GT_MARKERS = "/ground_truth/markers"
GT_STATUS = "/ground_truth/status"
GT_TOPICS = (GT_POSES, GT_PUCKS, GT_MARKERS, GT_STATUS)

#: Header stamps above this many seconds are wall-clock time: elapsed time then counts from the first frame.
_WALL_CLOCK = 1.0e6


class BagError(RuntimeError):
    """The bag cannot be read or holds no ground truth."""


@dataclass
class BagGroundTruth:
    """What :func:`read_ground_truth` found."""

    arena: ArenaGeometry
    run: RunData
    status_times: np.ndarray  # (S,) elapsed seconds
    status: list[dict[str, str]]  # (S,) key/values of the first DiagnosticStatus
    files: list[Path]
    counts: dict[str, int]  # messages seen per ground-truth topic
    truncated: bool  # a file ended without its footer (crash-recovered bag)
    notes: list[str] = field(default_factory=list)  # what had to be guessed
    time_origin: float = 0.0  # stamp (s) that elapsed time 0 stands for
    skipped: dict[str, int] = field(default_factory=dict)  # messages per topic that could not be decoded

    def status_series(self, key: str) -> tuple[np.ndarray, list[str]]:
        """Times and values of one status key (frames without it are skipped)."""
        keep = [(t, s[key]) for t, s in zip(self.status_times, self.status, strict=True) if key in s]
        return np.array([t for t, _ in keep], dtype=float), [v for _, v in keep]


def mcap_files(path: str | Path) -> list[Path]:
    """The .mcap files of a bag: a directory (metadata order if readable, else sorted) or one file."""
    path = Path(path)
    if path.is_file():
        return [path]
    if not path.is_dir():
        if path.exists():  # a named pipe would block the reader until a writer appears, a device never end
            raise BagError(f"{path}: {_kind(path)}, not a bag (directory or .mcap file)")
        raise BagError(f"{path}: no such bag (directory or .mcap file)")
    files: list[Path] = []
    meta = path / "metadata.yaml"
    if meta.is_file():
        try:
            import yaml

            info = (yaml.safe_load(meta.read_text()) or {}).get("rosbag2_bagfile_information", {})
            files = [path / f for f in info.get("relative_file_paths", []) if (path / f).is_file()]
        except Exception:  # a half-written metadata.yaml: fall back to the directory listing
            files = []
    if not files:
        found = sorted(path.glob("*.mcap"))
        files = [f for f in found if f.is_file()]  # not a named pipe called x.mcap (it would hang the read)
        if not files and found:
            raise BagError(f"{path}: no .mcap file in the bag directory ({found[0].name} is {_kind(found[0])})")
    if not files:
        raise BagError(f"{path}: no .mcap file in the bag directory")
    return files


def _kind(path: Path) -> str:
    from nerd_herd_ros.files import file_kind

    try:
        return file_kind(path.stat().st_mode)
    except OSError:  # a dangling symlink
        return "not a regular file"


@dataclass
class _Reader:
    """Linear, truncation-tolerant walk over the messages of some topics."""

    topics: frozenset[str]
    truncated: bool = False
    errors: list[str] = field(default_factory=list)
    _ids: int = 0  # schema ids handed out: unique over all files (mcap_ros2 caches decoders by schema id)

    def messages(self, file: Path) -> Iterator[tuple[str, object, object, bytes]]:
        """``(topic, schema, channel, data)`` in file order for the wanted topics.

        The walk is :func:`nerd_herd_ros.bag.reader.scan`: chunk CRCs checked, a
        damaged chunk skipped (and named here), a cut-off tail tolerated.
        ``schema`` and ``channel`` are mcap records, what ``mcap_ros2``'s
        decoders take.
        """
        from mcap.records import Channel, Schema

        from nerd_herd_ros.bag.reader import BagReadError, ScanResult, scan

        res = ScanResult()
        records: dict[int, tuple[Schema, Channel]] = {}
        lost = 0
        try:
            for m in scan(file, res):
                ch = m.channel
                if ch.topic not in self.topics:
                    continue
                if not ch.schema_encoding:
                    lost += 1  # its schema was in a damaged chunk
                    continue
                rec = records.get(ch.id)
                if rec is None:
                    self._ids += 1
                    schema = Schema(id=self._ids, name=ch.type, encoding=ch.schema_encoding, data=ch.schema.encode())
                    rec = records[ch.id] = (schema, Channel(id=ch.id, schema_id=self._ids, topic=ch.topic,
                                                            message_encoding=ch.message_encoding,
                                                            metadata=dict(ch.metadata)))
                yield ch.topic, rec[0], rec[1], m.data
        except (BagReadError, OSError) as exc:
            self.truncated = True
            self.errors.append(f"{file.name}: stopped at a damaged or cut-off record ({exc})")
        self.errors += [f"{file.name}: skipped a damaged chunk at byte offset {off}" for off in res.bad_chunk_offsets]
        lost += res.unknown_channel_messages
        if lost:
            self.errors.append(f"{file.name}: {lost} message(s) skipped: their schema or channel was in a damaged "
                               "chunk")
        if res.truncated:
            self.truncated = True
            self.errors.append(f"{file.name}: stopped at a cut-off record (recorder did not finish the file)")
        elif not res.footer:
            self.truncated = True
            self.errors.append(f"{file.name}: no footer (recorder did not finish the file)")


#: How many MarkerArrays with robots to decode at most, looking for one whose stamp has poses.
_ROBOT_MARKS = 8

#: The message type each ground-truth topic must have.
_EXPECTED = {GT_POSES: ("geometry_msgs/msg/PoseArray",), GT_PUCKS: ("geometry_msgs/msg/PoseArray",),
             GT_MARKERS: ("visualization_msgs/msg/MarkerArray",), GT_STATUS: ("diagnostic_msgs/msg/DiagnosticArray",)}


class _Undecodable(Exception):
    """One message that cannot be decoded (``str()`` says why)."""


def _one_line(exc: BaseException, limit: int = 160) -> str:
    mod, name = type(exc).__module__, type(exc).__name__
    kind = name if mod == "builtins" or "._" in mod else f"{mod}.{name}"  # struct.error, InvalidResourceName
    text = " ".join(f"{kind}: {exc}".split())
    return text if len(text) <= limit else text[: limit - 3] + "..."


def _channel_problem(channel: object, schema: object) -> str | None:
    """Why messages on ``channel`` are not what its topic needs (a wrong type), or None."""
    name = str(getattr(schema, "name", ""))
    want = _EXPECTED.get(channel.topic)  # type: ignore[attr-defined]
    if want is None or name in want or name.replace("/msg/", "/") in (w.replace("/msg/", "/") for w in want):
        return None
    return f"type {name!r}, not {want[0]}"


def _stamp(header: object) -> float:
    st = header.stamp  # type: ignore[attr-defined]
    return float(st.sec) + 1e-9 * float(st.nanosec)


def _yaw(q: object) -> float:
    return math.atan2(2.0 * (q.w * q.z + q.x * q.y), 1.0 - 2.0 * (q.y * q.y + q.z * q.z))  # type: ignore[attr-defined]


def _pad(rows: list[np.ndarray], width: int, fill: float = np.nan) -> np.ndarray:
    m = max((r.shape[0] for r in rows), default=0)
    out = np.full((len(rows), m, width), fill)
    for k, r in enumerate(rows):
        out[k, : r.shape[0]] = r
    return out


def _box(m: object) -> tuple[float, float, float, float]:
    p, s = m.pose.position, m.scale  # type: ignore[attr-defined]
    return (p.x - s.x / 2, p.y - s.y / 2, p.x + s.x / 2, p.y + s.y / 2)


def _parse_markers(markers: Iterable[object]) -> dict[str, object]:
    out: dict[str, object] = {"obstacles": [], "edges": [], "robots": {}, "labels": {}}
    for m in markers:
        if getattr(m, "action", 0) != 0:  # only ADD/MODIFY
            continue
        ns = m.ns  # type: ignore[attr-defined]
        if ns == "walls" and m.points:  # type: ignore[attr-defined]
            xs = [pt.x for pt in m.points]  # type: ignore[attr-defined]
            ys = [pt.y for pt in m.points]  # type: ignore[attr-defined]
            out["walls"] = (min(xs), min(ys), max(xs), max(ys))
        elif ns == "home":
            out["home"] = _box(m)
        elif ns == "obstacles":
            out["obstacles"].append(_box(m))  # type: ignore[union-attr]
        elif ns == "edges":
            out["edges"].append(_box(m))  # type: ignore[union-attr]
        elif ns == "robots":
            p, q = m.pose.position, m.pose.orientation  # type: ignore[attr-defined]
            out.setdefault("robots_t", _stamp(m.header))  # type: ignore[attr-defined]
            out["robots"][int(m.id)] = (p.x, p.y, _yaw(q), m.scale.x, m.scale.y)  # type: ignore[index,attr-defined]
        elif ns == "robot_ids":
            out["labels"][int(m.id)] = m.text  # type: ignore[index,attr-defined]
        elif ns == "pucks" and m.scale.x > 0:  # type: ignore[attr-defined]
            out["puck_diameter"] = float(m.scale.x)  # type: ignore[attr-defined]
    return out


def read_ground_truth(path: str | Path, *, start: float | None = None, end: float | None = None,
                      state: str | None = "carrying") -> BagGroundTruth:
    """Read the ground truth of a bag into arrays for :mod:`nerd_herd_ros.viz.rtv`.

    ``start``/``end`` keep the frames in that window of elapsed time (seconds).
    ``state="carrying"`` sets the run's state to "robot carries a puck" (from the
    pucks' carrier ids); ``None`` leaves it unset.  Raises :class:`BagError` when
    the bag has no ``/ground_truth/poses``.
    """
    from mcap_ros2.decoder import DecoderFactory

    files = mcap_files(path)
    reader = _Reader(frozenset(GT_TOPICS))
    factory = DecoderFactory()
    decoders: dict[tuple[str, int], object] = {}
    counts = {t: 0 for t in GT_TOPICS}
    pose_t: list[float] = []
    pose_rows: list[np.ndarray] = []
    puck_by_t: dict[float, np.ndarray] = {}
    status_t: list[float] = []
    status: list[dict[str, str]] = []
    markers: dict[str, object] | None = None
    # Robot markers measure the CUBE's offset from the pose point against the poses of the same stamp; the
    # first MarkerArray (stamp 0 in sim_node's bags) may come before any pose, so a few more are decoded.
    robot_marks: list[tuple[float, dict]] = []  # (stamp, robots) of up to _ROBOT_MARKS MarkerArrays
    pose_stamps: set[float] = set()
    matched = False  # one of robot_marks has poses at its stamp
    notes: list[str] = []

    skipped = {t: 0 for t in GT_TOPICS}  # messages that could not be decoded, per topic
    why: dict[str, str] = {}  # the first reason, per topic
    bad_channels: dict[tuple[str, int], str] = {}  # channels no decoder can be made for, and why

    def decode(schema: object, channel: object, message: object) -> object:
        key = (str(file), channel.id)  # type: ignore[attr-defined]
        fn = decoders.get(key)
        if fn is None:
            problem = bad_channels.get(key)
            if problem is None:
                try:
                    # (the schema parser prints its own complaint to stderr before it raises)
                    with contextlib.redirect_stderr(io.StringIO()):
                        fn = factory.decoder_for(channel.message_encoding, schema)  # type: ignore[attr-defined]
                except Exception as exc:  # noqa: BLE001 -- the schema text is the bag's: anything can be wrong
                    problem = f"its schema cannot be parsed: {_one_line(exc)}"
                else:
                    if fn is None:
                        problem = (f"cannot decode encoding {channel.message_encoding!r} "  # type: ignore[attr-defined]
                                   f"with schema {getattr(schema, 'encoding', None)!r} (need cdr + ros2msg)")
                    else:
                        problem = _channel_problem(channel, schema)
            if problem is not None:
                bad_channels[key] = problem
                raise _Undecodable(problem)
            decoders[key] = fn
        try:
            return fn(message)  # type: ignore[operator]
        except Exception as exc:  # noqa: BLE001 -- garbled bytes fail in struct, codecs, indexing, ...
            raise _Undecodable(f"bad message data: {_one_line(exc)}") from exc

    for file in files:
        for topic, schema, channel, message in reader.messages(file):
            counts[topic] += 1
            if topic == GT_MARKERS and markers is not None and (matched or len(robot_marks) >= _ROBOT_MARKS):
                continue  # the static arena is in the first one; skip decoding the rest
            try:
                msg = decode(schema, channel, message)
                # Each branch computes everything before it stores anything: a message that fails half-way
                # (a field missing, a wrong type) leaves no trace.
                if topic == GT_POSES:
                    t = _stamp(msg.header)  # type: ignore[attr-defined]
                    row = np.array([[p.position.x, p.position.y, _yaw(p.orientation)]
                                    for p in msg.poses], dtype=float).reshape(-1, 3)  # type: ignore[attr-defined]
                    pose_t.append(t)
                    pose_rows.append(row)
                    pose_stamps.add(t)
                    matched = matched or any(mt == t for mt, _ in robot_marks)
                elif topic == GT_PUCKS:
                    t = _stamp(msg.header)  # type: ignore[attr-defined]
                    puck_by_t[t] = np.array(
                        [[p.position.x, p.position.y, p.position.z] for p in msg.poses], dtype=float  # type: ignore[attr-defined]
                    ).reshape(-1, 3)
                elif topic == GT_STATUS:
                    t = _stamp(msg.header)  # type: ignore[attr-defined]
                    kv = {v.key: v.value for v in msg.status[0].values} if msg.status else {}  # type: ignore[attr-defined]
                    if t == 0.0 and "sim_time" in kv:
                        t = float(kv["sim_time"])
                    status_t.append(t)
                    status.append(kv)
                elif topic == GT_MARKERS:
                    parsed = _parse_markers(msg.markers)  # type: ignore[attr-defined]
                    if "walls" in parsed and markers is None:
                        markers = parsed
                    if parsed["robots"] and len(robot_marks) < _ROBOT_MARKS:
                        robot_marks.append((float(parsed["robots_t"]), parsed["robots"]))  # type: ignore[arg-type]
                        matched = matched or robot_marks[-1][0] in pose_stamps
            except _Undecodable as exc:
                skipped[topic] += 1
                why.setdefault(topic, str(exc))
            except (AttributeError, TypeError, ValueError, IndexError, KeyError) as exc:  # decoded, not as expected
                skipped[topic] += 1
                why.setdefault(topic, f"not a {_EXPECTED[topic][0]}: {_one_line(exc)}")

    for topic in GT_TOPICS:
        if skipped[topic]:
            notes.append(f"{topic}: skipped {skipped[topic]} of {counts[topic]} message(s) that could not be "
                         f"decoded ({why[topic]})")
    if not pose_t and skipped[GT_POSES]:
        raise BagError(f"{path}: none of the {counts[GT_POSES]} {GT_POSES} message(s) could be decoded "
                       f"({why[GT_POSES]})")
    if not pose_t:
        seen = ", ".join(f"{t} {c}" for t, c in counts.items())
        raise BagError(f"{path}: no {GT_POSES} messages (ground-truth counts: {seen})"
                       + ("; the file is truncated" if reader.truncated else "")
                       + "".join(f"; {e}" for e in reader.errors if "damaged" in e))

    order = np.argsort(np.asarray(pose_t), kind="stable")
    times_abs = np.asarray(pose_t)[order]
    poses = _pad([pose_rows[k] for k in order], 3)
    n = poses.shape[1]

    # Pucks at the same stamps as the poses (sim_node publishes both in one tick); else the latest before.
    puck_rows: list[np.ndarray] = []
    if puck_by_t:
        pk_t = np.array(sorted(puck_by_t))
        for t in times_abs:
            if t in puck_by_t:
                puck_rows.append(puck_by_t[t])
            else:
                j = int(np.searchsorted(pk_t, t, side="right")) - 1
                puck_rows.append(puck_by_t[pk_t[j]] if j >= 0 else np.zeros((0, 3)))
        pk = _pad(puck_rows, 3)
    else:
        pk = np.zeros((len(times_abs), 0, 3))
    puck_xy = pk[:, :, :2]
    z = np.nan_to_num(pk[:, :, 2], nan=0.0)
    carrier = np.where(z >= 0.5, np.round(z).astype(np.int64) - 1, -1)

    origin = float(times_abs[0]) if times_abs[0] > _WALL_CLOCK else 0.0
    times = times_abs - origin

    # Arena and body sizes.
    if markers is not None:
        wx0, wy0, wx1, wy1 = markers["walls"]  # type: ignore[misc]
        arena = ArenaGeometry(width=wx1 - wx0, height=wy1 - wy0, origin=(wx0, wy0),
                              home=markers.get("home"),  # type: ignore[arg-type]
                              obstacles=np.array(markers["obstacles"]).reshape(-1, 4),
                              edges=np.array(markers["edges"]).reshape(-1, 4))
    else:
        fin = poses[np.isfinite(poses[:, :, :2]).all(axis=2)]
        if not len(fin):
            raise BagError(f"{path}: no {GT_MARKERS} with walls and no finite robot position in the "
                           f"{len(times_abs)} {GT_POSES} message(s): nothing to draw the arena around")
        lo = fin[:, :2].min(axis=0) - 0.5
        hi = fin[:, :2].max(axis=0) + 0.5
        arena = ArenaGeometry(width=float(hi[0] - lo[0]), height=float(hi[1] - lo[1]), origin=(lo[0], lo[1]))
        notes.append(f"no {GT_MARKERS} with walls: arena drawn around the robots' paths, no home region")
    length, width, offset = 0.30, 0.20, 0.0
    labels: list[int | str] = list(range(n))
    puck_radius = 0.019
    robots = markers.get("robots", {}) if markers is not None else {}
    if robots:
        rid = min(robots)  # type: ignore[type-var]
        length, width = float(robots[rid][3]), float(robots[rid][4])  # type: ignore[index]
        # The CUBE's centre sits ahead of the pose point (the fork): measure it against the poses at the stamp
        # of the first robot markers that have poses at theirs.
        for markers_t, marks in robot_marks:
            k = int(np.argmin(np.abs(times_abs - markers_t)))
            if abs(times_abs[k] - markers_t) < 1e-6:
                offs = [(mx - poses[k, i, 0]) * math.cos(poses[k, i, 2])
                        + (my - poses[k, i, 1]) * math.sin(poses[k, i, 2])
                        for i, (mx, my, _yw, _sx, _sy) in marks.items() if i < n and np.isfinite(poses[k, i]).all()]
                if offs:
                    offset = float(np.median(offs))
                break
        else:
            notes.append("robot rectangle centred on the pose point (no poses at the markers' stamp)")
    else:
        notes.append("no robot markers: robots drawn 0.30 x 0.20 m")
    if markers is not None:
        for i, text in markers.get("labels", {}).items():  # type: ignore[union-attr]
            if 0 <= i < n:
                labels[i] = int(text) if str(text).isdigit() else str(text)
        if "puck_diameter" in markers:
            puck_radius = float(markers["puck_diameter"]) / 2  # type: ignore[arg-type]

    st_t = np.asarray(status_t, dtype=float) - origin if status_t else np.zeros(0)
    s_order = np.argsort(st_t, kind="stable")
    st_t = st_t[s_order]
    status = [status[k] for k in s_order]
    info = None
    if status:
        j = np.searchsorted(st_t, times + 1e-9, side="right") - 1
        info = [f"pucks delivered: {status[i].get('pucks_delivered', '?')}" if i >= 0 else "" for i in j]
    st = carrying_state(carrier, n) if state == "carrying" else None
    run = RunData(times=times, poses=poses, pucks=puck_xy, puck_carried=carrier >= 0, robot_ids=labels,
                  robot_length=length, robot_width=width, center_offset=offset, puck_radius=puck_radius,
                  state=st, state_label="carrying a puck" if st is not None else "state", info=info)
    if start is not None or end is not None:
        run = run.window(start, end)
    notes.extend(reader.errors)
    return BagGroundTruth(arena=arena, run=run, status_times=st_t, status=status, files=files, counts=counts,
                          truncated=reader.truncated, notes=notes, time_origin=origin,
                          skipped={t: k for t, k in skipped.items() if k})


__all__ = ["BagError", "BagGroundTruth", "GT_TOPICS", "mcap_files", "read_ground_truth"]
