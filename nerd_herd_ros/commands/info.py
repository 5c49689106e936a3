"""``nerd_herd info``: summarise a bag (works without ROS); ``--recover`` repairs a truncated one, ``--verify``
reads every chunk and checks its CRC."""

from __future__ import annotations

import argparse
import datetime as _dt
import json
import sys

#: Times before this (1973) are sim time, not the epoch: printed as seconds.
_EPOCH_LIKE_NS = 100_000_000 * 1_000_000_000


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "info", help="summarise a bag: duration, topics, types, counts, rates, size",
        description="Summarise a bag directory (metadata.yaml + .mcap) or a bare .mcap file, finished or "
        "truncated by a crash. Reads the files with the mcap library only: no ROS needed.")
    p.add_argument("bag", nargs="?", help="bag directory or .mcap file")
    p.add_argument("--recover", nargs="?", const="", metavar="OUT",
                   help="rewrite every complete message of a truncated bag into a new, finished bag OUT "
                   "(default: BAG_recovered; `info --recover BAG` recovers BAG into BAG_recovered, "
                   "`info --recover BAG OUT` into OUT)")
    p.add_argument("--verify", action="store_true",
                   help="also read every chunk and check its CRC (the summary of a finished bag is otherwise "
                   "trusted): damaged chunks are listed and the exit code is 1")
    p.add_argument("--json", action="store_true", help="print the summary as JSON")
    p.set_defaults(func=run)


def _time(ns: int) -> str:
    if ns < _EPOCH_LIKE_NS:
        return f"{ns * 1e-9:.3f} s (sim time)"
    t = _dt.datetime.fromtimestamp(ns / 1e9, tz=_dt.timezone.utc)
    return f"{t.strftime('%Y-%m-%d %H:%M:%S.%f')[:-3]} UTC ({ns * 1e-9:.3f})"


def _size(n: int) -> str:
    for unit in ("B", "KiB", "MiB", "GiB"):
        if n < 1024 or unit == "GiB":
            return f"{n:.1f} {unit}" if unit != "B" else f"{n} B"
        n /= 1024
    return f"{n} B"


def run(args: argparse.Namespace) -> int:
    from pathlib import Path

    from nerd_herd_ros.bag import reader
    from nerd_herd_ros.bag.writer import BagError

    if args.bag is None:
        if not args.recover:
            print("nerd_herd info: a bag (directory or .mcap file) is required", file=sys.stderr)
            return 2
        args.bag, args.recover = args.recover, ""  # `info --recover BAG`: BAG is the bag, not the output
    elif args.recover:  # argparse cannot tell `info BAG --recover OUT` from `info --recover BAG OUT`
        bag, out = Path(args.bag), Path(args.recover)
        if not bag.exists() and out.exists():
            args.bag, args.recover = args.recover, args.bag  # `info --recover BAG OUT`: the order a user means
        elif not bag.exists():
            print(f"nerd_herd info: no bag at {args.recover} or at {args.bag}", file=sys.stderr)
            return 1
        elif out.exists() and not (out.is_dir() and not any(out.iterdir())):
            print(f"nerd_herd info: both {args.bag} and {args.recover} exist, so which is the bag is unclear: "
                  f"give it first and a new OUT (`nerd_herd info BAG --recover OUT`)", file=sys.stderr)
            return 2
    path = Path(args.bag)
    try:
        if args.recover is not None:
            if args.recover:
                out = Path(args.recover)
            else:
                base = path.parent / path.stem if path.is_file() else path
                out = base.with_name(base.name + "_recovered")
            meta, res = reader.recover(path, out)
            state = "truncated" if res.truncated else ("finished" if res.footer else "unfinished")
            print(f"recovered {meta.message_count} messages on {len(meta.topics)} topics from {path} ({state}"
                  + (f", {res.bad_chunks} damaged chunk(s) skipped" if res.bad_chunks else "")
                  + (f", {res.unknown_channel_messages} message(s) of undeclared channels skipped"
                     if res.unknown_channel_messages else "") + f") into {out}")
            for note in res.notes:
                print(f"Note: {note}")
            path = out
        s = reader.summarize(path)
        checks = reader.verify(path) if getattr(args, "verify", False) else None
    except (reader.BagReadError, BagError, OSError) as exc:
        print(f"nerd_herd info: {exc}", file=sys.stderr)
        return 1
    code = 0 if checks is None or all(c.ok for c in checks) else 1
    dur = s.duration_ns * 1e-9
    if args.json:
        print(json.dumps({
            "path": str(s.path), "files": [str(f) for f in s.files], "size_bytes": s.size_bytes,
            "storage_identifier": s.storage_identifier, "ros_distro": s.ros_distro, "complete": s.complete,
            "start_ns": s.start_ns, "end_ns": s.end_ns, "duration_s": dur, "message_count": s.message_count,
            "topics": [{"name": t.name, "type": t.type, "message_count": t.message_count,
                        "rate_hz": t.message_count / dur if dur > 0 else None,
                        "serialization_format": t.serialization_format} for t in s.topics],
            "notes": s.notes,
        } | ({} if checks is None else {"verify": {
            "ok": code == 0,
            "files": [{"file": str(c.path), "chunks": c.chunks, "messages": c.messages,
                       "damaged_chunk_offsets": c.bad_chunk_offsets, "truncated": c.truncated,
                       "summary_messages": c.summary_messages, "problems": c.problems} for c in checks],
        }}), indent=2))
        return code
    rate = f" ({s.message_count / dur:.1f} /s)" if dur > 0 else ""
    lines = [
        f"Files:             {', '.join(f.name for f in s.files)}",
        f"Bag size:          {_size(s.size_bytes)}",
        f"Storage id:        {s.storage_identifier or 'mcap'}" + (f"   ROS distro: {s.ros_distro}" if s.ros_distro
                                                                else ""),
        f"Duration:          {dur:.3f} s",
        f"Start:             {_time(s.start_ns)}",
        f"End:               {_time(s.end_ns)}",
        f"Messages:          {s.message_count}{rate}",
        f"Topics:            {len(s.topics)}",
    ]
    width = max((len(t.name) for t in s.topics), default=0)
    twidth = max((len(t.type) for t in s.topics), default=0)
    for t in s.topics:
        hz = f"{t.message_count / dur:8.2f} Hz" if dur > 0 else "       - Hz"
        lines.append(f"  {t.name:<{width}}  {t.type:<{twidth}}  {t.message_count:>8}  {hz}  {t.serialization_format}")
    for note in s.notes:
        lines.append(f"Note: {note}")
    for c in checks or []:
        state = "OK" if c.ok else "DAMAGED"
        lines.append(f"Verify:            {c.path.name}: {state}, {c.chunks} chunks read, {c.messages} messages"
                     + (" (truncated)" if c.truncated else ""))
        lines.extend(f"  {problem}" for problem in c.problems)
    print("\n".join(lines))
    if code:
        print(f"nerd_herd info: {path}: damaged (see Verify above)", file=sys.stderr)
    return code
