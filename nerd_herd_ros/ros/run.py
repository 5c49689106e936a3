"""The Jazzy ``main()`` every node executable shares: init, build the node, spin, report, shut down.

A node's ``main()`` parses its ``--help`` (outside ROS arguments) and then
calls :func:`run_node`, which follows ros2/demos: ``rclpy.init``; the node is
built and spun; Ctrl-C and an external shutdown end it quietly; whatever
happens, the node is destroyed and the context shut down with
``try_shutdown``.  Errors the node declares as expected (a bad configuration,
a rejected file) print one line and give the exit code, never a traceback.

Signals: SIGINT and SIGTERM request a stop (:class:`StopRequest`); they
raise nothing in the code that happens to run, so a callback is never cut in
half (a learner between building a fresh learner and restoring its table
would save the fresh one).  The spin ends between callbacks, and the
teardown (``before_destroy``, the summary, ``destroy_node``, which saves the
learner's table) runs to its end, also when a second signal follows at once
(a terminal's Ctrl-C reaches every node of a fleet, and then the fleet's own
SIGINT does); the third signal aborts with ``KeyboardInterrupt``, for a
teardown that hangs.  rclpy's own signal handlers are not installed: they
would also shut the context down from a thread of their own while the main
thread destroys the node.  The spin must still wake at once even when no
timer or message is due (a node on simulated time whose ``/clock`` has
stopped waits with no timeout), so :class:`SignalWaker` triggers a guard
condition of the node from Python's signal wakeup fd.
``kill -USR1 <pid>`` makes a running node print every thread's Python stack
to stderr (``faulthandler``) and go on: what the fleet does to a node that
does not stop on SIGINT, before it kills it.
"""

from __future__ import annotations

import faulthandler
import os
import signal
import sys
import threading
from collections.abc import Callable, Mapping
from types import FrameType
from typing import Any, TypeVar

import rclpy
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy
from rclpy.node import Node
from rclpy.signals import SignalHandlerOptions
from rclpy.utilities import remove_ros_args

from nerd_herd_ros.params import ConfigError

#: Exit code of a node whose configuration was rejected.
EXIT_CONFIG = 2
#: Longest wall wait of one spin step (a signal or any work wakes it at once): a backstop only.
SPIN_BACKSTOP = 1.0
#: Wall seconds the teardown (destroying the node, shutting ROS down, exiting) may take before the process
#: prints its stacks and exits with status 1 (below the fleet's 10 s grace after SIGINT).
TEARDOWN_LIMIT = 6.0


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


class SignalWaker:
    """Wakes ``node``'s executor when a signal arrives, so Python's handler runs in the main thread at once.

    Python's C-level signal handler writes the signal number to the wakeup fd
    (:func:`signal.set_wakeup_fd`); a daemon thread reads it and triggers a
    guard condition of the node, which ends the executor's wait; the main
    thread then runs the Python handler (:class:`StopRequest`) and the spin
    loop sees the request.
    """

    def __init__(self, node: Node) -> None:
        self._read, self._write = os.pipe()
        os.set_blocking(self._write, False)
        self._previous = signal.set_wakeup_fd(self._write, warn_on_full_buffer=False)
        self._gc = node.create_guard_condition(lambda: None)
        self._thread = threading.Thread(target=self._run, name="signal_waker", daemon=True)
        self._thread.start()

    def _run(self) -> None:
        while True:
            try:
                data = os.read(self._read, 64)
            except OSError:
                return
            if not data:  # the write end closed: the node is going away
                return
            try:
                self._gc.trigger()
            except Exception:  # the guard condition was destroyed with the node
                return

    def close(self) -> None:
        """Restore the previous wakeup fd and end the thread (before the node is destroyed)."""
        signal.set_wakeup_fd(self._previous)
        os.close(self._write)
        self._thread.join(timeout=1.0)
        os.close(self._read)


class Aborted(KeyboardInterrupt):
    """The signal that aborts a stop (see :class:`StopRequest`); ``exit_code`` 143 after SIGTERM, else 130."""

    def __init__(self, exit_code: int) -> None:
        super().__init__()
        self.exit_code = exit_code


class StopRequest:
    """The Python handler of SIGINT and SIGTERM: it counts, and the spin loop ends on the first.

    Installed for the whole life of a node process (and by the fleet for its
    run); the :attr:`ABORT` th signal raises ``KeyboardInterrupt`` instead (a
    teardown that hangs).
    """

    ABORT = 3

    def __init__(self) -> None:
        self.count = 0
        #: The signal that requested the stop (None: none yet).
        self.first: int | None = None

    def __call__(self, signum: int, frame: FrameType | None) -> None:
        self.count += 1
        if self.first is None:
            self.first = signum
        if self.count >= self.ABORT:
            raise Aborted(143 if self.first == signal.SIGTERM else 130)

    @property
    def requested(self) -> bool:
        return self.count > 0

    def install(self) -> tuple[Any, Any]:
        """Handle SIGINT and SIGTERM (main thread only); returns the previous handlers."""
        return signal.signal(signal.SIGINT, self), signal.signal(signal.SIGTERM, self)

    @staticmethod
    def restore(previous: tuple[Any, Any]) -> None:
        for sig, handler in zip((signal.SIGINT, signal.SIGTERM), previous, strict=True):
            signal.signal(sig, handler if handler is not None else signal.SIG_DFL)


def spin_until(node: Node, finished: Callable[[], bool]) -> None:
    """Spin ``node`` on its own executor until ``finished()``, checked between callbacks."""
    executor = SingleThreadedExecutor(context=node.context)
    executor.add_node(node)
    try:
        while not finished():
            executor.spin_once(timeout_sec=SPIN_BACKSTOP)
    finally:
        executor.remove_node(node)
        executor.shutdown(timeout_sec=0)


def run_node(
    name: str,
    argv: list[str],
    make: Callable[[], N],
    *,
    done: Callable[[N], bool] | None = None,
    errors: Mapping[type[Exception], int] | None = None,
    before_destroy: Callable[[N], None] | None = None,
    summary: bool = True,
) -> int:
    """Run the node ``make()`` builds until it finishes or is interrupted; return the exit code.

    Args:
        name: the executable's name, prefixed to error lines.
        argv: the full command line including ROS arguments (given to ``rclpy.init``).
        make: builds the node (its constructor declares and validates the parameters).
        done: the node has finished its work (the spin ends); by default it runs until stopped.
        errors: expected exception types and their exit codes; a ``ConfigError``
            prints as "invalid configuration", others as their message.
            Defaults to ``{ConfigError: EXIT_CONFIG}``.
        before_destroy: called with the node before it is destroyed (e.g. stop the base), with the context
            still up (a signal does not shut it down, see the module docstring).
        summary: print the node's ``summary()`` when it ends.
    """
    expected = dict(errors) if errors is not None else {ConfigError: EXIT_CONFIG}
    faulthandler.register(signal.SIGUSR1, all_threads=True)
    rclpy.init(args=argv, signal_handler_options=SignalHandlerOptions.NO)
    # Also when started ignoring SIGINT (a background job): Ctrl-C and the fleet stop nodes with SIGINT.
    stop = StopRequest()
    stop.install()
    # A fleet starts its nodes with these blocked (nerd_herd_ros.ros.fleet._spawn): one sent during the
    # start-up is delivered now, to the handler.
    signal.pthread_sigmask(signal.SIG_UNBLOCK, {signal.SIGINT, signal.SIGTERM})
    node: N | None = None
    waker: SignalWaker | None = None
    code = 0
    try:
        node = make()
        waker = SignalWaker(node)
        built = node
        spin_until(built, lambda: stop.requested or (done is not None and done(built)))
    except tuple(expected) as exc:
        code = next(c for kind, c in expected.items() if isinstance(exc, kind))
        text = f"invalid configuration: {exc}" if isinstance(exc, ConfigError) else str(exc)
        print(f"{name}: {text}", file=sys.stderr)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        if waker is not None:
            waker.close()
        if node is not None:
            if before_destroy is not None:
                before_destroy(node)
            if summary:
                print(node.summary())  # type: ignore[attr-defined]
            # From here on the process only tears ROS down (the learner's save comes first in its
            # destroy_node, in milliseconds). rcl's node destruction has been seen to hang in the DDS layer
            # (a behavior_node stuck in rclpy's destroy_node for 10 s while its fleet stopped): past
            # TEARDOWN_LIMIT the node prints its stacks and exits with status 1 instead of hanging.
            faulthandler.dump_traceback_later(TEARDOWN_LIMIT, exit=True)
            node.destroy_node()
        rclpy.try_shutdown()
    return code
