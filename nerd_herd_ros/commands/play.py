"""``nerd_herd play``: republish a bag's messages onto their topics, on the bag's (sim) time."""

from __future__ import annotations

import argparse
import sys

from nerd_herd_ros.commands.argtypes import non_negative_float, positive_float


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "play", help="republish a bag onto its topics on sim time",
        description="Publish every message of a bag (directory or .mcap) on its topic with the QoS its "
        "publishers offered, serialized as recorded, at the pace of the bag's log times. A /clock topic in the "
        "bag is replayed with the rest, so nodes with use_sim_time follow the recorded sim time; --clock "
        "publishes /clock from the log times instead.")
    p.add_argument("bag", help="bag directory or .mcap file")
    p.add_argument("-r", "--rate", type=positive_float, default=1.0, help="playback speed factor (default 1.0)")
    p.add_argument("--topics", nargs="+", metavar="PATTERN", help="only these topics (patterns as for record)")
    p.add_argument("--clock", action="store_true",
                   help="publish /clock from the messages' log times (a recorded /clock is then not replayed)")
    p.add_argument("--delay", type=non_negative_float, default=0.5, metavar="SECONDS",
                   help="wait this long after creating the publishers, for subscribers to match (default 0.5)")
    p.add_argument("--loop", action="store_true", help="play again and again until interrupted")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    try:
        from nerd_herd_ros.ros.bag_cli import play
    except ImportError as exc:
        print(f"nerd_herd play: needs ROS 2 (rclpy and the message packages): {exc}", file=sys.stderr)
        return 2
    return play(args)
