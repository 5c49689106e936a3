"""``nerd_herd config``: print or check a world configuration."""

from __future__ import annotations

import argparse
import sys


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("config", help="print the default world config, or validate a config file",
                       description="Without FILE, print the embedded default world as a ROS 2 params YAML "
                       "(the file installed as share/nerd_herd_ros/config/world.yaml). With FILE, validate it.")
    p.add_argument("file", nargs="?", help="a params YAML to validate")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from nerd_herd_ros.worldfile import default_world_yaml, load_world

    if args.file is None:
        sys.stdout.write(default_world_yaml())
        return 0
    cfg = load_world(args.file)
    print(f"{args.file}: valid: {cfg.robots.count} robots, {cfg.pucks.count} pucks, "
          f"arena {cfg.arena.width} x {cfg.arena.height} m")
    return 0
