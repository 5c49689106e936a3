"""``nerd_herd config``: print or check a world configuration."""

from __future__ import annotations

import argparse
import sys


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("config", help="print the default world config, or validate a params file",
                       description="Without FILE, print the embedded default world as a ROS 2 params YAML "
                       "(the file installed as share/nerd_herd_ros/config/world.yaml). With FILE, validate it "
                       "against every node of the package: each name must be one some node declares (in a node's "
                       "own section, one of that node's), and the world's, the behaviors' and the learner's values "
                       "must be in range. Exit 2 if not.")
    p.add_argument("file", nargs="?", help="a params YAML to validate")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from nerd_herd_ros.paramsfile import check_params_file, core_parameters
    from nerd_herd_ros.worldfile import RCLPY_PARAMETERS, default_world_yaml

    if args.file is None:
        sys.stdout.write(default_world_yaml())
        return 0
    try:  # every node's own parameters (task, table_file, ...) are declared in the node modules, with rclpy
        from nerd_herd_ros.ros.params import package_parameters

        owners, note = package_parameters(), ""
    except ImportError:
        owners = core_parameters()
        note = (" (without ROS only the world's, sim_node's, the behaviors' and the learner's parameters are "
                "known: a node-level one such as task would be refused)")
    nodes = sorted({n for ns in owners.values() for n in ns})
    owners = {**owners, **{name: tuple(nodes) for name in RCLPY_PARAMETERS}}  # rclpy declares them on every node
    try:
        check = check_params_file(args.file, owners)
    except Exception:
        if note:
            print(f"nerd_herd config: note{note}", file=sys.stderr)
        raise
    cfg = check.world
    others = "; ".join(f"{node}: {', '.join(names)}" for node, names in check.names.items() if node != "sim_node")
    print(f"{args.file}: valid: {cfg.robots.count} robots, {cfg.pucks.count} pucks, "
          f"arena {cfg.arena.width} x {cfg.arena.height} m" + (f"; also for {others}" if others else ""))
    return 0
