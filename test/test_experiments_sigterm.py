"""SIGTERM during ``nerd_herd experiment`` unwinds like Ctrl-C: no hidden partial directory is left."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


@pytest.mark.parametrize("jobs", [1, 2])
def test_sigterm_during_a_run_leaves_no_partial_directory(tmp_path: Path, jobs: int) -> None:
    out = tmp_path / "out"
    env = dict(os.environ, PYTHONPATH=str(ROOT) + os.pathsep + os.environ.get("PYTHONPATH", ""))
    proc = subprocess.Popen(
        [sys.executable, "-m", "nerd_herd_ros.cli", "experiment", "following", "--out", str(out), "--trials", "50",
         "--duration", "300", "--jobs", str(jobs), "--quiet"],
        env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
    )
    try:
        deadline = time.monotonic() + 60.0
        while not list(out.glob(".following.partial-*")):  # the run has started writing
            assert proc.poll() is None, proc.communicate()
            assert time.monotonic() < deadline, "the run never started"
            time.sleep(0.05)
        proc.send_signal(signal.SIGTERM)
        _, err = proc.communicate(timeout=120)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    assert proc.returncode == 143, err
    assert "nerd_herd experiment: terminated" in err and "Traceback" not in err
    assert list(out.iterdir()) == [] if out.exists() else True  # no partial, no half-written result


def _long_run_in_its_own_group(out: Path) -> subprocess.Popen[str]:
    """``nerd_herd experiment following`` with two workers, long enough to be stopped, in a new process group."""
    env = dict(os.environ, PYTHONPATH=str(ROOT) + os.pathsep + os.environ.get("PYTHONPATH", ""))
    return subprocess.Popen(
        [sys.executable, "-m", "nerd_herd_ros.cli", "experiment", "following", "--out", str(out), "--trials", "50",
         "--duration", "300", "--jobs", "2", "--quiet"],
        env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, start_new_session=True,
    )


def _group_alive(pgid: int) -> bool:
    try:
        os.killpg(pgid, 0)
    except ProcessLookupError:
        return False
    return True


@pytest.mark.parametrize(("signals", "code", "word"), [
    ([signal.SIGTERM], 143, "terminated"),  # timeout(1), systemd, kill -- -PGID: the workers get it too
    ([signal.SIGINT, signal.SIGINT], 130, "interrupted"),  # Ctrl-C twice at a terminal
    ([signal.SIGINT, signal.SIGINT, signal.SIGINT], 130, "interrupted"),
], ids=["group-sigterm", "double-ctrl-c", "triple-ctrl-c"])
def test_signals_to_the_whole_process_group_stop_the_run_and_its_workers(tmp_path: Path, signals: list[int],
                                                                        code: int, word: str) -> None:
    """SIGTERM to the group gave a BrokenProcessPool traceback and exit 1; a second Ctrl-C during the pool's
    shutdown hung the process for ever (a third left an orphaned worker)."""
    out = tmp_path / "out"
    proc = _long_run_in_its_own_group(out)
    pgid = proc.pid
    try:
        deadline = time.monotonic() + 60.0
        while not list(out.glob(".following.partial-*")):
            assert proc.poll() is None, proc.communicate()
            assert time.monotonic() < deadline, "the run never started"
            time.sleep(0.05)
        time.sleep(1.5)  # the workers are running trials
        for k, sig in enumerate(signals):
            if k:
                time.sleep(0.3)
            os.killpg(pgid, sig)
        _, err = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            os.killpg(pgid, signal.SIGKILL)
            proc.wait()
    assert proc.returncode == code, err
    assert f"nerd_herd experiment: {word}" in err and "Traceback" not in err, err
    deadline = time.monotonic() + 10.0
    while _group_alive(pgid) and time.monotonic() < deadline:  # the workers are gone too
        time.sleep(0.05)
    assert not _group_alive(pgid), "a worker process outlived the run"
    assert not out.exists() or list(out.iterdir()) == []


def _children(pid: int) -> list[int]:
    out = []
    for entry in Path("/proc").iterdir():
        if entry.name.isdigit():
            try:
                stat = (entry / "stat").read_text()
            except OSError:
                continue
            if int(stat.rsplit(")", 1)[1].split()[1]) == pid:
                out.append(int(entry.name))
    return out


@pytest.mark.skipif(not Path("/proc/self/stat").exists(), reason="needs /proc to find the workers")
def test_a_worker_killed_from_outside_ends_the_run_with_one_line(tmp_path: Path) -> None:
    """A worker killed by the OOM killer (here SIGKILL) gave a BrokenProcessPool traceback."""
    out = tmp_path / "out"
    proc = _long_run_in_its_own_group(out)
    try:
        deadline = time.monotonic() + 60.0
        while not (list(out.glob(".following.partial-*")) and _children(proc.pid)):
            assert proc.poll() is None, proc.communicate()
            assert time.monotonic() < deadline, "the run never started"
            time.sleep(0.05)
        time.sleep(1.0)
        os.kill(_children(proc.pid)[0], signal.SIGKILL)
        _, err = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait()
    assert proc.returncode == 1, err
    assert "a trial worker process died abruptly" in err and "Traceback" not in err, err
    deadline = time.monotonic() + 10.0
    while _group_alive(proc.pid) and time.monotonic() < deadline:
        time.sleep(0.05)
    assert not _group_alive(proc.pid)
    assert not out.exists() or list(out.iterdir()) == []


def test_a_library_caller_keeps_its_ctrl_c(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """main() interrupted returns 130 and leaves SIGINT as it found it (the console script alone ignores a
    further SIGINT while the process exits)."""
    import threading

    from nerd_herd_ros.cli import main

    before = signal.getsignal(signal.SIGINT)
    timer = threading.Timer(2.0, lambda: os.kill(os.getpid(), signal.SIGINT))
    timer.start()
    try:
        monkeypatch.setattr(sys, "argv", ["nerd_herd", "experiment", "following", "--out", str(tmp_path / "out"),
                                          "--trials", "50", "--duration", "300", "--jobs", "1", "--quiet"])
        code = main()  # the command line from sys.argv, as a script embedding it would call it
    finally:
        timer.cancel()
    assert code == 130
    assert signal.getsignal(signal.SIGINT) is before


_CALLBACK_SCRIPT = r'''
import ctypes, ctypes.util, os, signal, sys, time
import numba
from nerd_herd_ros.commands.experiment import stop_signals

sig = getattr(signal, sys.argv[1])
linger = float(sys.argv[2])  # seconds the with-block goes on after the "compiler" returned
# a ctypes callback whose code is numba's own, as llvmlite's object-cache callback is while a kernel compiles
source = """
import os
def compare(a, b, sig=None, sent=[]):
    if not sent:
        sent.append(1)
        os.kill(os.getpid(), sig)
        total = 0
        for i in range(100000):  # the handler runs here, inside the callback
            total += i
    return a[0] - b[0]
"""
space = {}
exec(compile(source, os.path.join(os.path.dirname(numba.__file__), "_nerd_herd_test_callback.py"), "exec"), space)
COMPARE = ctypes.CFUNCTYPE(ctypes.c_int, ctypes.POINTER(ctypes.c_int), ctypes.POINTER(ctypes.c_int))
compare = COMPARE(lambda a, b: space["compare"](a, b, sig))
libc = ctypes.CDLL(ctypes.util.find_library("c"))
values = (ctypes.c_int * 2)(2, 1)
try:
    with stop_signals():
        libc.qsort(values, 2, ctypes.sizeof(ctypes.c_int), compare)
        print("returned from C", list(values), flush=True)
        time.sleep(linger)
    print("not stopped", flush=True)
except KeyboardInterrupt as exc:  # Terminated is one
    print(type(exc).__name__, flush=True)
'''


@pytest.mark.parametrize("linger", [5.0, 0.0], ids=["retried", "held-to-the-end"])
@pytest.mark.parametrize(("name", "stopped_by"), [("SIGTERM", "Terminated"), ("SIGINT", "KeyboardInterrupt")])
def test_a_stop_signal_during_kernel_compilation_is_held_until_the_compiler_returns(name: str, stopped_by: str,
                                                                                    linger: float) -> None:
    """SIGTERM while numba compiled a kernel raised Terminated inside llvmlite's ctypes callback: printed as
    'Exception ignored ...' with a traceback and dropped (a Ctrl-C there did nothing at all).  Held, it must
    not be lost either when the run ends before the retry (linger 0)."""
    env = dict(os.environ, PYTHONPATH=str(ROOT) + os.pathsep + os.environ.get("PYTHONPATH", ""))
    proc = subprocess.run([sys.executable, "-c", _CALLBACK_SCRIPT, name, str(linger)], env=env, capture_output=True,
                          text=True, timeout=60)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.splitlines() == ["returned from C [1, 2]", stopped_by], (proc.stdout, proc.stderr)
    assert "Exception ignored" not in proc.stderr and "Traceback" not in proc.stderr, proc.stderr


def test_ctrl_c_before_the_command_runs_is_one_line(monkeypatch: pytest.MonkeyPatch,
                                                    capsys: pytest.CaptureFixture[str]) -> None:
    """Ctrl-C in the first few tenths of a second (the commands' modules being imported) gave a
    KeyboardInterrupt traceback through build_parser."""
    from nerd_herd_ros import cli

    def interrupted_import() -> None:
        raise KeyboardInterrupt

    monkeypatch.setattr(cli, "build_parser", interrupted_import)
    assert cli.console() == 130
    assert capsys.readouterr().err == "nerd_herd: interrupted\n"


def test_a_callers_alarm_timer_is_left_alone() -> None:
    """stop_signals retried held signals with SIGALRM: a caller's own timer was swallowed and cancelled."""
    from nerd_herd_ros.commands.experiment import stop_signals

    class Alarm(Exception):
        pass

    def on_alarm(signum: int, frame: object) -> None:
        raise Alarm

    previous = signal.signal(signal.SIGALRM, on_alarm)
    try:
        signal.setitimer(signal.ITIMER_REAL, 0.2)
        with pytest.raises(Alarm), stop_signals():
            time.sleep(5.0)
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0.0)
        signal.signal(signal.SIGALRM, previous)
