"""``nerd_herd``: the project's command line (one entry point, one subcommand per job).

Each subcommand lives in its own module under :mod:`nerd_herd_ros.commands`
exposing ``register(subparsers)``, which adds its parser and sets ``func`` to a
callable ``(args) -> int``.  Modules import their heavy dependencies (rclpy,
matplotlib) inside ``func`` so ``nerd_herd --help`` stays fast.
"""

from __future__ import annotations

import argparse
import importlib
import sys

from nerd_herd_ros.params import ConfigError

#: Subcommand name -> module, in the order ``--help`` lists them.
COMMANDS: dict[str, str] = {
    "demo": "nerd_herd_ros.commands.demo",
    "fleet": "nerd_herd_ros.commands.fleet",
    "config": "nerd_herd_ros.commands.config",
    "topics": "nerd_herd_ros.commands.topics",
    "record": "nerd_herd_ros.commands.record",
    "info": "nerd_herd_ros.commands.info",
    "play": "nerd_herd_ros.commands.play",
    "view": "nerd_herd_ros.commands.view",
    "experiment": "nerd_herd_ros.commands.experiment",
}


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="nerd_herd",
        description="Robot fleets after Mataric (1994): simulate, run, record and evaluate the Nerd Herd.",
    )
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    for module in COMMANDS.values():
        importlib.import_module(module).register(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return int(args.func(args) or 0)
    except ConfigError as exc:
        print(f"nerd_herd {args.command}: invalid configuration: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"nerd_herd {args.command}: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
