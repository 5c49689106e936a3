"""``nerd_herd``: the project's command line (one entry point, one subcommand per job).

Each subcommand lives in its own module under :mod:`nerd_herd_ros.commands`
exposing ``register(subparsers)``, which adds its parser and sets ``func`` to a
callable ``(args) -> int``.  Modules import their heavy dependencies (rclpy,
matplotlib) inside ``func`` so ``nerd_herd --help`` stays fast.
"""

from __future__ import annotations

import argparse
import contextlib
import importlib
import signal
import sys

from nerd_herd_ros.bag.reader import BagReadError
from nerd_herd_ros.bag.writer import BagError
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


def main(argv: list[str] | None = None, program: bool = False) -> int:
    """Run ``nerd_herd`` with ``argv`` (default: the command line) and return its exit status.

    ``program``: this is the process's own command (the console script, ``python -m``), about to exit.
    """
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return int(args.func(args) or 0)
    except ConfigError as exc:
        print(f"nerd_herd {args.command}: invalid configuration: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt as exc:  # Ctrl-C, or SIGTERM where a command maps it (exit_code 143)
        code = int(getattr(exc, "exit_code", 130))
        print(f"nerd_herd {args.command}: {'terminated' if code == 143 else 'interrupted'}", file=sys.stderr)
        if program:  # the process's own command (not a library caller): it has stopped and only exits now
            # A further Ctrl-C (a terminal's second one) would find the exiting interpreter's default
            # action and end it as killed by SIGINT instead of with this exit status.
            with contextlib.suppress(ValueError):  # not the main thread
                signal.signal(signal.SIGINT, signal.SIG_IGN)
        return code
    except (BagError, BagReadError) as exc:  # the message names the bag / file
        print(f"nerd_herd {args.command}: {exc}", file=sys.stderr)
        return 1
    except OSError as exc:  # an unwritable output path, a full disk, ...
        print(f"nerd_herd {args.command}: {_os_error(exc)}", file=sys.stderr)
        return 1


def _os_error(exc: OSError) -> str:
    """One line naming the file: ``/proc/nope/x.png: No such file or directory``."""
    if exc.filename is not None and exc.strerror:
        return f"{exc.filename}: {exc.strerror}"
    return str(exc) or type(exc).__name__


def console() -> int:
    """The ``nerd_herd`` console script."""
    try:
        return main(program=True)
    except KeyboardInterrupt:  # before the command ran: while its modules were imported, or the parsing
        print("nerd_herd: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(console())
