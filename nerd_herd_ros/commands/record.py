"""``nerd_herd record``: record a running graph's topics into a rosbag2-compatible MCAP bag."""

from __future__ import annotations

import argparse
import sys

from nerd_herd_ros.commands.argtypes import positive_float, positive_int


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "record", help="record the fleet's topics into an MCAP bag (rosbag2-compatible)",
        description="Record every matching topic of the running ROS 2 graph into a bag directory (metadata.yaml "
        "and one .mcap file) that `ros2 bag info`, `ros2 bag play` and Foxglove open. Messages are stored as they "
        "arrive, serialized. Ctrl-C (SIGINT) or SIGTERM stops and finishes the bag; a killed recorder leaves a "
        "file that `nerd_herd info --recover` repairs, losing at most the last chunk (about --chunk-interval "
        "seconds).",
        epilog="Default topics: " + " ".join(_default_include()) + ". Patterns: * = within one name segment, "
        "** = across segments; a name without wildcards is matched exactly.")
    p.add_argument("-o", "--output", metavar="DIR",
                   help="bag directory to create (must not exist or be empty); default rosbag2_<date>-<time>")
    p.add_argument("--topics", nargs="+", metavar="PATTERN", help="topics to record (replaces the default set)")
    p.add_argument("-a", "--all", action="store_true", help="record every topic of the graph")
    p.add_argument("--exclude", nargs="+", default=[], metavar="PATTERN", help="topics not to record")
    p.add_argument("--duration", type=positive_float, metavar="SIM_SECONDS",
                   help="stop after this much simulated time (as /clock advances; wall time without /clock)")
    clock = p.add_mutually_exclusive_group()
    clock.add_argument("--use-sim-time", dest="sim_time", action="store_const", const=True, default=None,
                       help="stamp receive (log) times with /clock time (default: if /clock is published)")
    clock.add_argument("--wall-time", dest="sim_time", action="store_const", const=False,
                       help="stamp receive (log) times with the system clock")
    p.add_argument("--chunk-size", type=positive_int, default=1 << 20, metavar="BYTES",
                   help="chunk size (default 1 MiB)")
    p.add_argument("--chunk-interval", type=positive_float, default=1.0, metavar="SECONDS",
                   help="write the open chunk at least this often (default 1 s): what a crash can lose")
    p.add_argument("--discovery-period", type=positive_float, default=0.5, metavar="SECONDS",
                   help="how often to look for new topics (default 0.5 s)")
    p.add_argument("--fsync", action="store_true", help="fsync every chunk (survives power loss; slower)")
    p.add_argument("-q", "--quiet", action="store_true", help="no progress line")
    p.set_defaults(func=run)


def _default_include() -> tuple[str, ...]:
    # Mirrors nerd_herd_ros.ros.recorder.DEFAULT_INCLUDE without importing rclpy for --help.
    return ("/robot_*/**", "/clock", "/ground_truth/**", "/**/learner/table")


def run(args: argparse.Namespace) -> int:
    try:
        from nerd_herd_ros.ros.bag_cli import record
    except ImportError as exc:
        print(f"nerd_herd record: needs ROS 2 (rclpy and the message packages): {exc}", file=sys.stderr)
        return 2
    return record(args)
