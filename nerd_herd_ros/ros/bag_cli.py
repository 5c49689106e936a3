"""The ROS side of ``nerd_herd record`` and ``nerd_herd play`` (argument parsing lives in nerd_herd_ros.commands)."""

from __future__ import annotations

import argparse
import signal
import sys
import time

import rclpy
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.signals import SignalHandlerOptions

from nerd_herd_ros.bag import reader
from nerd_herd_ros.bag.writer import BagError
from nerd_herd_ros.ros.player import Player
from nerd_herd_ros.ros.recorder import DEFAULT_INCLUDE, Recorder


def _clock_published(node, executor, stopped, timeout: float = 4.0, settle: float = 0.75) -> bool:
    """Whether the graph publishes /clock: wait for discovery (other nodes seen, then ``settle`` s more)."""
    start = time.monotonic()
    seen_others = None
    me = node.get_name()
    while time.monotonic() - start < timeout and not stopped():
        if node.count_publishers("/clock") > 0:
            return True
        if seen_others is None and any(n != me for n in node.get_node_names()):
            seen_others = time.monotonic()
        if seen_others is not None and time.monotonic() - seen_others > settle:
            return False
        executor.spin_once(timeout_sec=0.05)
    return node.count_publishers("/clock") > 0


def record(args: argparse.Namespace) -> int:
    """``nerd_herd record``: returns the exit code."""
    if args.duration is not None and args.duration <= 0:
        print("nerd_herd record: --duration must be > 0", file=sys.stderr)
        return 2
    include = ["/**"] if args.all else (args.topics or list(DEFAULT_INCLUDE))
    out = args.output or time.strftime("rosbag2_%Y_%m_%d-%H_%M_%S")

    stop = {"signal": None}

    def on_signal(signum: int, _frame: object) -> None:
        stop["signal"] = signum

    old = {s: signal.signal(s, on_signal) for s in (signal.SIGINT, signal.SIGTERM)}
    context = Context()
    rclpy.init(context=context, signal_handler_options=SignalHandlerOptions.NO)
    node = None
    executor = None
    code = 0
    try:
        node = Node("nerd_herd_recorder", context=context)
        executor = SingleThreadedExecutor(context=context)
        executor.add_node(node)
        sim_time = args.sim_time
        if sim_time is None:
            sim_time = _clock_published(node, executor, lambda: stop["signal"] is not None)
        if sim_time:
            node.set_parameters([Parameter("use_sim_time", value=True)])
        rec = Recorder(node, out, include=include, exclude=args.exclude, discovery_period=args.discovery_period,
                       chunk_size=args.chunk_size, chunk_interval=args.chunk_interval, fsync=args.fsync)
        try:
            rec.start()
        except BagError as exc:
            print(f"nerd_herd record: {exc}", file=sys.stderr)
            return 1
        if not args.quiet:
            print(f"recording to {rec.writer.path} ({'sim' if sim_time else 'wall'} time); Ctrl-C to stop",
                  file=sys.stderr)
        t0 = time.monotonic()
        next_report = t0 + 5.0
        while stop["signal"] is None and context.ok() and rec.error is None:
            executor.spin_once(timeout_sec=0.1)
            if args.duration is not None:
                elapsed = rec.sim_elapsed()
                if elapsed is None:
                    elapsed = time.monotonic() - t0
                if elapsed >= args.duration:
                    break
            if not args.quiet and time.monotonic() >= next_report:
                next_report += 5.0
                print(f"  {sum(rec.received.values())} messages on {len(rec.topics)} topics", file=sys.stderr)
        try:
            meta = rec.stop()
        except BagError as exc:
            print(f"nerd_herd record: {exc}", file=sys.stderr)
            return 1
        assert meta is not None
        dur = meta.duration_ns * 1e-9
        print(f"{rec.out_dir}: {meta.message_count} messages on {len(meta.topics)} topics, {dur:.3f} s"
              + (f" (stopped by signal {stop['signal']})" if stop["signal"] else ""))
    finally:
        if executor is not None:
            executor.shutdown(timeout_sec=0.5)
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown(context=context)
        for s, h in old.items():
            signal.signal(s, h)
    return code


def play(args: argparse.Namespace) -> int:
    """``nerd_herd play``: returns the exit code."""
    if not args.rate > 0:
        print("nerd_herd play: --rate must be > 0", file=sys.stderr)
        return 2
    stop = {"signal": None}

    def on_signal(signum: int, _frame: object) -> None:
        stop["signal"] = signum

    old = {s: signal.signal(s, on_signal) for s in (signal.SIGINT, signal.SIGTERM)}
    context = Context()
    rclpy.init(context=context, signal_handler_options=SignalHandlerOptions.NO)
    node = None
    try:
        node = Node("nerd_herd_player", context=context)
        try:
            player = Player(node, args.bag, rate=args.rate, topics=args.topics, clock=args.clock)
        except reader.BagReadError as exc:
            print(f"nerd_herd play: {exc}", file=sys.stderr)
            return 1
        for topic, why in player.skipped.items():
            print(f"nerd_herd play: skipping {topic}: {why}", file=sys.stderr)
        if not player.publishers and not args.clock:
            print(f"nerd_herd play: nothing to play in {args.bag}", file=sys.stderr)
            return 1
        delay = args.delay
        while True:
            counts = player.play(should_stop=lambda: stop["signal"] is not None or not context.ok(), delay=delay)
            delay = 0.0
            if not args.loop or stop["signal"] is not None:
                break
        skipped = (f", {player.rejected_times} messages skipped (log time beyond 2^31 s)"
                   if player.rejected_times else "")
        print(f"{args.bag}: published {sum(counts.values())} messages on {len(counts)} topics{skipped}"
              + (f" (stopped by signal {stop['signal']})" if stop["signal"] else ""))
    finally:
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown(context=context)
        for s, h in old.items():
            signal.signal(s, h)
    return 0
