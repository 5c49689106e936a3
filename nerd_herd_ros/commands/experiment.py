"""``nerd_herd experiment``: rerun the thesis's experiments headless, seeded, over the cores.

``nerd_herd experiment list`` names them; ``nerd_herd experiment <name>`` runs
one, ``nerd_herd experiment all`` runs every registered one and writes
``<out>/REPORT.md``.  Results go under ``<out>/<name>/`` (see
:mod:`nerd_herd_ros.experiments.runner`).
"""

from __future__ import annotations

import argparse
import contextlib
import os
import signal
import sys
import threading
from collections.abc import Iterator
from types import FrameType

from nerd_herd_ros.commands.argtypes import positive_int

#: Seconds between retries of a stop signal that arrived while numba was compiling (see :func:`stop_signals`).
STOP_RETRY_S = 0.02


def _compiler_dirs() -> tuple[str, ...]:
    dirs = []
    for name in ("numba", "llvmlite"):
        path = getattr(sys.modules.get(name), "__file__", None)
        if path:
            dirs.append(os.path.dirname(path) + os.sep)
    return tuple(dirs)


def in_compiler(frame: FrameType | None) -> bool:
    """Whether the interrupted Python code is numba's or llvmlite's (a kernel being compiled).

    There an exception raised by a signal handler may land inside a ctypes callback (llvmlite's object
    cache), which prints it as "Exception ignored ..." with a traceback and drops it.
    """
    dirs = _compiler_dirs()
    while dirs and frame is not None:
        if frame.f_code.co_filename.startswith(dirs):
            return True
        frame = frame.f_back
    return False


@contextlib.contextmanager
def stop_signals() -> Iterator[None]:
    """While running, SIGTERM unwinds this process like Ctrl-C (exit 143) instead of killing it outright.

    Killed outright, a run would leave its hidden ``.NAME.partial-PID`` directory behind.  Trial
    workers restore the default action as they start (``runner._worker_init``); a process forked
    before that, or by other code, that inherits the handler restores it and re-sends the signal,
    so it still just dies.

    SIGTERM, and Ctrl-C where Python's default handler has it, that arrive while numba compiles a kernel
    are held and re-sent to this thread every :data:`STOP_RETRY_S` (from a timer thread) until the
    compiler has returned: raised inside it, the exception could be printed as ignored and lost (a
    Ctrl-C then did nothing).  One still held when the block ends is raised as it ends.  No other
    signal or timer of the process is touched.
    """
    from nerd_herd_ros.experiments import runner

    if threading.current_thread() is not threading.main_thread():
        yield
        return
    pid = os.getpid()
    main = threading.get_ident()
    held: set[int] = set()
    closing = False
    retry: list[threading.Timer] = []

    def stop() -> None:
        terminate = signal.SIGTERM in held  # over a Ctrl-C held with it
        held.clear()
        if not terminate:
            raise KeyboardInterrupt
        runner.request_stop()  # raises Terminated, or (trials in workers) lets the waiting loop raise it

    def on_signal(signum: int, frame: FrameType | None) -> None:
        if os.getpid() != pid:
            signal.signal(signum, signal.SIG_DFL)
            os.kill(os.getpid(), signum)
            return
        if signum == signal.SIGTERM:
            runner.request_stop(now=False)  # the waiting loop, between trials, sees it even if held
        held.add(signum)
        if closing:
            return
        if in_compiler(frame):
            if not (retry and retry[0].is_alive()):
                again = signal.SIGTERM if signal.SIGTERM in held else signal.SIGINT
                retry[:] = [threading.Timer(STOP_RETRY_S, signal.pthread_kill, (main, again))]
                retry[0].daemon = True
                retry[0].start()
            return
        stop()

    runner.clear_stop()
    handlers = {signal.SIGTERM: on_signal}
    if signal.getsignal(signal.SIGINT) is signal.default_int_handler:
        handlers[signal.SIGINT] = on_signal
    previous = {signum: signal.signal(signum, handler) for signum, handler in handlers.items()}

    def close() -> None:
        nonlocal closing
        closing = True  # a retry landing now is only held
        for timer in retry:
            timer.cancel()
            timer.join()
        for signum, handler in previous.items():
            signal.signal(signum, handler)

    try:
        yield
    except BaseException:
        close()
        runner.clear_stop()
        raise
    close()
    try:
        if held:  # a stop that arrived in the last compile, as the block ended
            stop()
    finally:
        runner.clear_stop()


def _option(text: str) -> tuple[str, object]:
    key, sep, value = text.partition("=")
    if not sep or not key:
        raise argparse.ArgumentTypeError(f"expected key=value, got {text!r}")
    import yaml

    from nerd_herd_ros.params import safe_load

    try:
        return key.strip(), safe_load(value)  # 1e-3 is a number, as in a ROS params file
    except (yaml.YAMLError, RecursionError) as exc:
        detail = (getattr(exc, "problem", None) or str(exc).splitlines()[0]) if isinstance(exc, yaml.YAMLError) \
            else "nested too deeply"
        raise argparse.ArgumentTypeError(f"{key.strip()}: the value {value!r} is not valid YAML ({detail})") from None


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "experiment", help="run a thesis experiment headless (or 'all', or 'list')",
        description="Run one of the thesis's experiments headless and seeded, trials spread over worker "
        "processes; writes results.csv, trials.jsonl, config.json, figures, section.md and summary.json under "
        "OUT/<name>/ ('all' also writes OUT/REPORT.md).")
    p.add_argument("name", help="experiment name, 'all' or 'list'")
    p.add_argument("--out", default="results", help="results directory (default: results)")
    p.add_argument("--trials", type=int, default=None, help="trials per cell (default: the thesis's protocol)")
    p.add_argument("--robots", type=int, default=None,
                   help="robots per trial (default: the protocol's); where the experiment compares group sizes "
                   "(following, aggregation, ...), the largest size run: smaller sizes are kept, larger ones dropped")
    p.add_argument("--duration", type=float, default=None, help="simulated seconds per trial")
    p.add_argument("--seed", type=int, default=None, help="seed of the run's SeedSequence (default 0)")
    p.add_argument("--jobs", type=positive_int, default=None,
                   help="worker processes (default 2; 1 runs in this process)")
    p.add_argument("--set", dest="options", type=_option, action="append", default=[], metavar="KEY=VALUE",
                   help="experiment-specific option, e.g. --set arena=4.5 (repeatable; 'list' shows them with "
                   "their allowed values; a value outside them is refused, exit 2)")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.add_argument("--reanalyse", action="store_true",
                   help="rerun only the analysis of the results already in OUT (figures, section, summary)")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from nerd_herd_ros.experiments import registry, runner

    if args.name == "list":
        from nerd_herd_ros.experiments.base import describe_range

        for name in registry.names():
            exp = registry.get(name)
            pr = exp.protocol
            print(f"{name}: {exp.title}\n    default: {pr.trials} trials per cell, {pr.robots} robots, "
                  f"{pr.duration:g} s" + ("; options (--set KEY=VALUE, allowed values):" if pr.options else ""))
            for key, value in pr.options.items():
                spec = exp.option_ranges.get(key)
                print(f"      {key}={value}" + (f"  ({describe_range(spec, value)})" if spec is not None else ""))
        return 0
    if args.reanalyse:  # the analysis reads the protocol and seed of the run in OUT: these would be ignored
        given = [flag for flag, value in (("--trials", args.trials), ("--robots", args.robots),
                                          ("--duration", args.duration), ("--seed", args.seed),
                                          ("--set", args.options or None)) if value is not None]
        if given:
            print(f"nerd_herd experiment: --reanalyse redoes the analysis of the run in {args.out} with that "
                  f"run's protocol and seed; {', '.join(given)} would have no effect (rerun without --reanalyse "
                  "to change them)", file=sys.stderr)
            return 2
    if args.seed is None:
        args.seed = 0
    names = registry.names() if args.name == "all" else [args.name]
    try:
        experiments = [registry.get(n) for n in names]
    except ValueError as exc:
        print(f"nerd_herd experiment: {exc}", file=sys.stderr)
        return 2
    kwargs = dict(out=args.out, seed=args.seed, jobs=args.jobs or runner.DEFAULT_JOBS, trials=args.trials,
                  robots=args.robots, duration=args.duration, options=dict(args.options), progress=not args.quiet)
    try:  # check the overrides before any trial runs
        known = {k for e in experiments for k in e.protocol.options}
        unknown = sorted(set(kwargs["options"]) - known)  # type: ignore[arg-type]
        if unknown:
            raise ValueError(f"unknown option(s) {', '.join(unknown)} (see 'nerd_herd experiment list')")
        for e in experiments:
            own = {k: v for k, v in kwargs["options"].items() if k in e.protocol.options}  # type: ignore[union-attr]
            runner.check(e, args.seed, args.trials, args.robots, args.duration, own)
    except ValueError as exc:
        print(f"nerd_herd experiment: {exc}", file=sys.stderr)
        return 2
    if args.reanalyse:
        try:
            results = [runner.reanalyse(e, out=args.out) for e in experiments]
        except runner.ResultsError as exc:
            print(f"nerd_herd experiment: cannot reanalyse: {exc}", file=sys.stderr)
            return 2
        if args.name == "all":
            from pathlib import Path

            total = sum(r.trials_elapsed for r in results)
            (Path(args.out) / "REPORT.md").write_text(runner.report_markdown(results, total))
        else:
            _refresh_report(args.out, args.name)
        return 0
    with stop_signals():
        try:
            if args.name == "all":
                runner.run_many(experiments, **kwargs)
            else:
                runner.run(experiments[0], **kwargs)
                _refresh_report(args.out, args.name)
        except runner.WorkerDied as exc:
            print(f"nerd_herd experiment: {exc}", file=sys.stderr)
            return 1
    return 0


def _refresh_report(out: str, name: str) -> None:
    """After one experiment ran alone into OUT: a REPORT.md there gets its new section and verdict."""
    from nerd_herd_ros.experiments import runner

    path = runner.refresh_report(out, name)
    if path is not None:
        print(f"{name}: {path} updated with the new section")
