"""The Jazzy ``main()`` every node executable shares: init, build the node, spin, report, shut down.

A node's ``main()`` parses its ``--help`` (outside ROS arguments) and then
calls :func:`run_node`, which follows ros2/demos: ``rclpy.init``; the node is
built and spun; Ctrl-C and an external shutdown end it quietly; whatever
happens, the node is destroyed and the context shut down with
``try_shutdown``.  Errors the node declares as expected (a bad configuration,
a rejected file) print one line and give the exit code, never a traceback.
``kill -USR1 <pid>`` makes a running node print every thread's Python stack
to stderr (``faulthandler``) and go on: what the fleet does to a node that
does not stop on SIGINT, before it kills it.
"""

from __future__ import annotations

import faulthandler
import signal
import sys
from collections.abc import Callable, Mapping
from typing import TypeVar

import rclpy
from rclpy.executors import ExternalShutdownException
from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy
from rclpy.node import Node
from rclpy.signals import SignalHandlerOptions
from rclpy.utilities import remove_ros_args

from nerd_herd_ros.params import ConfigError

#: Exit code of a node whose configuration was rejected.
EXIT_CONFIG = 2


N = TypeVar("N", bound=Node)


def user_args(name: str, argv: list[str]) -> list[str]:
    """``argv`` without the program name and the ROS arguments, for the node's argparse.

    rcl parses the ROS arguments here, params files included: one that is
    missing or not valid YAML, or a malformed ``-p`` rule, prints one line and
    exits with :data:`EXIT_CONFIG` instead of a traceback.
    """
    try:
        return remove_ros_args(argv)[1:]
    except _rclpy.RCLInvalidROSArgsError as exc:
        print(f"{name}: invalid configuration: {str(exc).splitlines()[0]}", file=sys.stderr)
        raise SystemExit(EXIT_CONFIG) from None


def run_node(
    name: str,
    argv: list[str],
    make: Callable[[], N],
    *,
    spin: Callable[[N], None] = rclpy.spin,
    errors: Mapping[type[Exception], int] | None = None,
    before_destroy: Callable[[N], None] | None = None,
    summary: bool = True,
) -> int:
    """Run the node ``make()`` builds until it finishes or is interrupted; return the exit code.

    Args:
        name: the executable's name, prefixed to error lines.
        argv: the full command line including ROS arguments (given to ``rclpy.init``).
        make: builds the node (its constructor declares and validates the parameters).
        spin: spins the node until it is done; ``rclpy.spin`` by default.
        errors: expected exception types and their exit codes; a ``ConfigError``
            prints as "invalid configuration", others as their message.
            Defaults to ``{ConfigError: EXIT_CONFIG}``.
        before_destroy: called with the node before it is destroyed (e.g. stop the base), with the context
            still up: SIGINT and SIGTERM then end the spin as a KeyboardInterrupt instead of through rclpy's
            signal handler, which shuts the context down first (nothing could be published any more).
        summary: print the node's ``summary()`` when it ends.
    """
    expected = dict(errors) if errors is not None else {ConfigError: EXIT_CONFIG}
    faulthandler.register(signal.SIGUSR1, all_threads=True)
    if before_destroy is None:
        rclpy.init(args=argv)
    else:
        rclpy.init(args=argv, signal_handler_options=SignalHandlerOptions.NO)
        signal.signal(signal.SIGTERM, signal.default_int_handler)
    node: N | None = None
    code = 0
    try:
        node = make()
        spin(node)
    except tuple(expected) as exc:
        code = next(c for kind, c in expected.items() if isinstance(exc, kind))
        text = f"invalid configuration: {exc}" if isinstance(exc, ConfigError) else str(exc)
        print(f"{name}: {text}", file=sys.stderr)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        if node is not None:
            if before_destroy is not None:
                before_destroy(node)
            if summary:
                print(node.summary())  # type: ignore[attr-defined]
            node.destroy_node()
        rclpy.try_shutdown()
    return code
