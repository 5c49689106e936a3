"""The fleet runner: a short recorded lockstep run in one process, timed from the first to the last tick;
a multi-process run's summary."""

from __future__ import annotations

from pathlib import Path

import pytest


@pytest.mark.parametrize(("heard", "recorded", "records", "expected"), [
    ([3, 1], {"/robot_0/cmd_vel", "/robot_1/cmd_vel"}, None, []),
    ([3, 1], None, None, []),  # no recorder
    ([3, 0], None, None, [r"^/robot_1: its behavior was never heard; this process never discovered"]),
    ([3, 2], {"/robot_0/cmd_vel", "/clock"}, None, [r"^/robot_1: the bag has no /robot_1/cmd_vel \(nor"]),
    ([0, 2], {"/robot_1/cmd_vel"}, None, [r"^/robot_0: its behavior was never heard and the bag has no "
                                          r"/robot_0/cmd_vel"]),
    ([3, 2], {"/clock"}, r"/clock|.*/ir", []),  # cmd_vel not among the recorded topics: not missing
])
def test_a_robot_the_fleet_never_heard_from_is_said(heard: list[int], recorded: set[str] | None, records: str | None,
                                                    expected: list[str]) -> None:
    """In multi-process fleets (under load, on a domain ID in the ephemeral port range) this process sometimes
    never discovered one robot's behavior_node: the bag lacked all its controller's topics and the summary
    counted its time as '(none)', exit 0, without a word."""
    import re

    from nerd_herd_ros.ros.fleet import FleetResult, unheard_robots

    match = (lambda _t: True) if records is None else (lambda t: re.fullmatch(records, t) is not None)
    lines = unheard_robots(heard, recorded, match)
    assert len(lines) == len(expected)
    for line, pattern in zip(lines, expected, strict=True):
        assert re.search(pattern, line), line
    text = FleetResult(sim_time=1.0, warnings=lines).text()
    assert all(f"WARNING: {line}" in text for line in lines)


@pytest.mark.parametrize("executor", ["events", "single_threaded"])
def test_one_process_fleet_records_every_tick(ros, tmp_path: Path, executor: str) -> None:
    from nerd_herd_ros.bag.reader import iter_messages
    from nerd_herd_ros.fleet import load_fleet
    from nerd_herd_ros.ros.fleet import Fleet

    n, duration = 2, 2.0
    bag = tmp_path / "bag"
    ff = load_fleet(None, {"robots": n, "task": "learned", "duration": duration, "processes": "one",
                           "executor": executor, "record": str(bag), "learners": "yes", "lockstep_timeout": 5.0})
    result = Fleet(ff, progress=False, table_dir=str(tmp_path / "tables")).run()

    assert not result.failures and not result.interrupted and not result.warnings  # every robot heard
    assert result.sim_time == pytest.approx(duration)
    assert result.tables == str(tmp_path / "tables") and f"learned tables: {tmp_path / 'tables'}" in result.text()
    # Timed from the first simulated tick (t = dt) to the last (t = duration), inside the whole wall time.
    dt = 1.0 / ff.world_config().sensors.rate
    assert result.timed_sim == pytest.approx(duration - dt)
    assert 0.0 < result.timed_wall <= result.wall_time
    assert result.real_time_factor == pytest.approx(result.timed_sim / result.timed_wall)
    assert result.timed_cpu > 0.0
    # Every robot's IR of every tick 1..duration/dt is in the bag, once.
    ticks = round(duration / dt)
    names = {f"/robot_{i}/ir" for i in range(n)}
    seen: dict[str, set[int]] = {name: set() for name in names}
    for msg in iter_messages(bag, topics=names):
        if msg.publish_time > 0:
            seen[msg.topic].add(msg.publish_time)
    for name in names:
        assert len(seen[name]) == ticks, name


def test_multi_process_fleet_summary_covers_the_whole_run(ros, tmp_path: Path, monkeypatch) -> None:
    """--processes multi: the robots (whose first commands start a lockstep run) are spawned only once the
    fleet monitor hears sim_node, so even a run shorter than DDS discovery is summarised (it used to report
    'simulated 0.0 s' now and then)."""
    from nerd_herd_ros.fleet import load_fleet
    from nerd_herd_ros.ros import fleet as rf

    monitors: list[rf.FleetMonitor] = []

    class Monitor(rf.FleetMonitor):
        def __init__(self, n: int) -> None:
            super().__init__(n)
            monitors.append(self)

    matched_at_spawn: list[bool] = []
    spawn = rf._spawn

    def spawn_and_note(package: str, *args, **kwargs):
        if package != "sim_node":
            matched_at_spawn.append(monitors[-1].hears_simulator())
        return spawn(package, *args, **kwargs)

    made: list[str] = []
    mkdtemp = rf.tempfile.mkdtemp

    def mkdtemp_and_note(*args, **kwargs) -> str:
        made.append(mkdtemp(*args, **kwargs))
        return made[-1]

    monkeypatch.setattr(rf, "FleetMonitor", Monitor)
    monkeypatch.setattr(rf, "_spawn", spawn_and_note)
    monkeypatch.setattr(rf.tempfile, "mkdtemp", mkdtemp_and_note)
    duration = 3.0
    ff = load_fleet(None, {"robots": 2, "duration": duration, "processes": "multi"})
    result = rf.Fleet(ff, progress=False, table_dir=str(tmp_path / "tables")).run()

    assert not result.failures and not result.interrupted, result.failures
    assert matched_at_spawn == [True, True]
    assert made and not any(Path(d).exists() for d in made)  # the nodes' parameter files are removed
    assert result.tables == ""  # (no learners for safe-wandering)
    assert result.sim_time == pytest.approx(duration)
    assert result.status.get("sim_time") is not None


def test_fleet_command_draws_the_picture_it_was_asked_for(ros, tmp_path: Path) -> None:
    from nerd_herd_ros.cli import main

    bag, picture = tmp_path / "bag", tmp_path / "run.png"
    code = main(["fleet", "--robots", "2", "--duration", "1", "--task", "safe_wander", "--quiet",
                 "--record", str(bag), "--picture", str(picture)])
    assert code == 0
    assert picture.stat().st_size > 0  # fleet.picture was accepted and then silently never drawn


def test_multi_process_fleet_records_and_reports_the_whole_run(ros, tmp_path: Path, monkeypatch) -> None:
    """The simulator must not run ahead of the monitor and the recorder: a short run used to end before they
    had discovered its topics (simulated 0.0 s, an empty bag, exit 0)."""
    from nerd_herd_ros.bag.reader import iter_messages
    from nerd_herd_ros.fleet import load_fleet
    from nerd_herd_ros.ros import fleet as rf
    from nerd_herd_ros.ros.fleet import Fleet

    n, duration = 2, 2.0
    bag = tmp_path / "bag"
    ff = load_fleet(None, {"robots": n, "task": "safe_wander", "duration": duration, "processes": "multi",
                           "record": str(bag)})
    fleet = Fleet(ff, progress=False, table_dir=str(tmp_path / "tables"))
    recorded_at_spawn: list[set[str]] = []
    spawn = rf._spawn

    def spawn_and_note(package: str, *args, **kwargs):
        if package != "sim_node":
            recorded_at_spawn.append(set(fleet.recorder.topics))
        return spawn(package, *args, **kwargs)

    monkeypatch.setattr(rf, "_spawn", spawn_and_note)
    result = fleet.run()

    assert not result.failures and not result.interrupted
    # The robots start only once the recorder takes the simulator's per-robot topics (the wait compared
    # relative names with the recorder's absolute ones, so it waited for /clock and the status only).
    sensors = {f"/robot_{i}/{name}" for i in range(n) for name in ("ir", "switches")}
    assert len(recorded_at_spawn) == n and all(sensors <= seen for seen in recorded_at_spawn), recorded_at_spawn
    assert result.sim_time == pytest.approx(duration)
    dt = 1.0 / ff.world_config().sensors.rate
    names = {f"/robot_{i}/ir" for i in range(n)} | {"/clock"}
    seen: dict[str, set[int]] = {name: set() for name in names}
    for msg in iter_messages(bag, topics=names):
        if msg.publish_time > 0:
            seen[msg.topic].add(msg.publish_time)
    ticks = round(duration / dt)
    for name in sorted(names):
        got = sorted(round(t * 1e-9, 3) for t in seen[name])  # sim seconds: which ones went missing
        if name == "/clock":  # reliable: every tick, from the first to the last
            assert len(got) == ticks, (name, got)
        else:
            # Best effort (sensor data QoS), as on a robot: a starved recorder may lose some (seen once in 40
            # runs on two cores with three CPU hogs: the last 8 of 20), but never the start of the run.
            assert got[:1] == [round(dt, 3)] and len(got) >= ticks // 2, (name, got)


def test_a_recorder_that_fails_to_close_still_lets_the_learners_save(ros, tmp_path: Path, monkeypatch) -> None:
    from nerd_herd_ros.bag.writer import BagError
    from nerd_herd_ros.fleet import load_fleet
    from nerd_herd_ros.ros import recorder as rec
    from nerd_herd_ros.ros.fleet import Fleet

    def fail(self) -> None:
        raise BagError("disk full (test)")

    monkeypatch.setattr(rec.Recorder, "close", fail)
    ff = load_fleet(None, {"robots": 2, "task": "learned", "duration": 1.0, "processes": "one",
                           "record": str(tmp_path / "bag"), "learners": "yes"})
    with pytest.raises(BagError, match="disk full"):
        Fleet(ff, progress=False, table_dir=str(tmp_path / "tables")).run()
    assert sorted(p.name for p in (tmp_path / "tables").glob("*.json")) == ["robot_0_learner.json",
                                                                          "robot_1_learner.json"]


STUBBORN = """
import faulthandler, signal, sys, time
signal.signal(signal.SIGINT, signal.SIG_IGN)
if sys.argv[1] == "dumps":
    faulthandler.register(signal.SIGUSR1, all_threads=True)
if sys.argv[2] == "ignores-term":
    signal.signal(signal.SIGTERM, signal.SIG_IGN)
print("ready", flush=True)
def stuck_in_shutdown():
    time.sleep(60)
stuck_in_shutdown()
"""


@pytest.mark.parametrize("dumps, term, how", [
    ("dumps", "obeys-term", "ended on SIGTERM"),
    ("dumps", "ignores-term", "was killed"),
    ("silent", "obeys-term", "ended on SIGUSR1"),
])
def test_a_node_that_ignores_sigint_prints_its_stacks_and_is_stopped(ros, monkeypatch, dumps: str, term: str,
                                                                   how: str) -> None:
    """A node process that does not stop on SIGINT is asked for its stacks (where it hangs), then stopped and
    reported; a process that stops on SIGINT is not reported."""
    import subprocess
    import sys

    from nerd_herd_ros.ros import fleet

    monkeypatch.setattr(fleet, "DUMP_WAIT", 1.0)
    stubborn = subprocess.Popen([sys.executable, "-c", STUBBORN, dumps, term], stdout=subprocess.PIPE,
                                stderr=subprocess.PIPE)
    polite = subprocess.Popen([sys.executable, "-c", "import time; print('ready', flush=True); time.sleep(60)"],
                              stdout=subprocess.PIPE, stderr=subprocess.DEVNULL)
    for p in (stubborn, polite):
        assert p.stdout is not None and p.stdout.readline() == b"ready\n"
    failures = fleet.stop_processes([("polite", polite), ("robot_0/behavior_node", stubborn)], grace=0.5)

    assert failures == [f"robot_0/behavior_node did not stop within 0.5 s of SIGINT and {how} "
                        "(its Python stacks, if it printed them, are on stderr)"]
    assert polite.returncode is not None and stubborn.returncode is not None
    assert stubborn.stderr is not None
    err = stubborn.stderr.read().decode()
    assert ("in stuck_in_shutdown" in err) == (dumps == "dumps"), err



@pytest.mark.parametrize("processes, target, mode", [
    ("one", "pid", "free"), ("one", "pid", "lockstep"), ("multi", "pid", "free"), ("multi", "group", "free"),
    ("multi", "twice", "free"), ("multi", "pid", "lockstep")])
@pytest.mark.parametrize("sig, code", [("SIGTERM", 143), ("SIGINT", 130)])
def test_a_signal_stops_the_fleet_command_cleanly(ros, tmp_path: Path, processes: str, target: str, mode: str,
                                                  sig: str, code: int) -> None:
    """SIGTERM (or Ctrl-C) to `nerd_herd fleet`: the nodes stop, the learners save their tables, the summary is
    printed, no traceback, no node process left; exit 143 (130). SIGTERM used to end a multi-process fleet
    with an ExternalShutdownException traceback, exit 1. target "group" is a terminal's Ctrl-C: every node gets
    the signal and then the fleet's own SIGINT a moment later, in the middle of its teardown (which used to
    be cut short: tracebacks, sometimes no table saved); "twice" sends the fleet a second signal while it
    stops them (it used to escape the stop, leaving node processes running). One process in lockstep (the
    demo's set-up): the EventsExecutor never returned to check the stop, the run went on to its end."""
    import os
    import signal
    import subprocess
    import sys
    import time

    cmd = [sys.executable, "-m", "nerd_herd_ros.cli", "fleet", "--robots", "2", "--duration", "3600",
           "--task", "learned", "--learners", "yes", "--processes", processes, "--mode", mode,
           "--real-time-factor", "1", "--quiet"]
    env = dict(os.environ, TMPDIR=str(tmp_path))
    proc = subprocess.Popen(cmd, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            start_new_session=True)
    assert proc.stderr is not None
    started = 0
    deadline = time.monotonic() + 60
    while started < 2 and time.monotonic() < deadline:  # both behavior nodes up: the run is under way
        line = proc.stderr.readline()
        if not line:
            break
        started += "behavior_node]: robot" in line
    assert started == 2
    time.sleep(1.0)
    signalled = time.monotonic()
    if target == "group":
        os.killpg(proc.pid, getattr(signal, sig))
    else:
        proc.send_signal(getattr(signal, sig))
    if target == "twice":  # a second one while the fleet stops its nodes: counted, not raised
        time.sleep(0.3)
        proc.send_signal(getattr(signal, sig))
    try:
        out, err = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
    time.sleep(0.5)
    with pytest.raises(ProcessLookupError):  # nothing of the fleet's session is left
        os.killpg(proc.pid, 0)
    assert proc.returncode == code, err
    assert time.monotonic() - signalled < 30.0  # at once, not at the end of the hour's run
    assert "Traceback" not in err and "Fatal Python error" not in err, err
    assert "simulated" in out
    saved = sorted(p.name for p in tmp_path.glob("nerd_herd_tables_*/*.json"))
    assert saved == ["robot_0_learner.json", "robot_1_learner.json"], (saved, err)



def test_fleet_run_restores_the_signal_handlers_even_when_it_fails(ros, monkeypatch) -> None:
    import signal

    from nerd_herd_ros.fleet import load_fleet
    from nerd_herd_ros.ros.fleet import Fleet

    def fail(self) -> None:
        raise RuntimeError("start-up failed (test)")

    monkeypatch.setattr(Fleet, "_run_one_process", fail)
    before = signal.getsignal(signal.SIGINT), signal.getsignal(signal.SIGTERM)
    with pytest.raises(RuntimeError, match="start-up failed"):
        Fleet(load_fleet(None, {"robots": 1, "processes": "one"}), progress=False).run()
    assert (signal.getsignal(signal.SIGINT), signal.getsignal(signal.SIGTERM)) == before


def test_the_signal_that_aborts_a_stop_leaves_no_process_running(ros) -> None:
    import os
    import signal
    import subprocess
    import sys
    import threading

    from nerd_herd_ros.ros import fleet

    stubborn = subprocess.Popen([sys.executable, "-c", STUBBORN, "silent", "ignores-term"], stdout=subprocess.PIPE,
                                stderr=subprocess.DEVNULL)
    assert stubborn.stdout is not None and stubborn.stdout.readline() == b"ready\n"
    timer = threading.Timer(0.3, lambda: os.kill(os.getpid(), signal.SIGINT))  # pytest's handler: it raises
    timer.start()
    try:
        with pytest.raises(KeyboardInterrupt):
            fleet.stop_processes([("robot_0/behavior_node", stubborn)], grace=5.0)
    finally:
        timer.cancel()
    assert stubborn.returncode is not None  # killed and reaped, not left running


def test_a_node_signalled_while_it_starts_stops_cleanly(ros, tmp_path: Path) -> None:
    """The fleet starts its nodes with SIGINT and SIGTERM blocked: a stop sent while one is still importing
    waits for its handler (it used to be a KeyboardInterrupt traceback out of the interpreter's start-up,
    exit 1)."""
    import signal

    from nerd_herd_ros.ros import fleet

    node = fleet._spawn("behavior_node", tmp_path / "behavior.yaml", "behavior_node", "robot_0",
                        {"task": "safe_wander"})
    node.send_signal(signal.SIGINT)  # at once: the child is still starting its interpreter
    assert node.wait(timeout=60) == 0
    assert signal.SIGINT not in signal.pthread_sigmask(signal.SIG_BLOCK, [])  # this process: unblocked again


@pytest.mark.parametrize(("task", "learners", "made"), [("safe_wander", "no", False), ("learned", "yes", True)])
def test_a_fleet_makes_a_table_directory_only_for_learners(monkeypatch, task: str, learners: str, made: bool) -> None:
    """Every fleet or demo run left an empty /tmp/nerd_herd_tables_* behind, learners or not."""
    from nerd_herd_ros.fleet import load_fleet
    from nerd_herd_ros.ros import fleet as rf

    calls: list[str] = []
    monkeypatch.setattr(rf.tempfile, "mkdtemp", lambda prefix="", **_kw: calls.append(prefix) or f"/nowhere/{prefix}")
    ff = load_fleet(None, {"robots": 2, "task": task, "learners": learners})
    fleet = rf.Fleet(ff, progress=False)
    assert (calls == ["nerd_herd_tables_"]) is made and bool(fleet.table_dir) is made


@pytest.mark.parametrize(("result", "code", "line"), [
    ({}, 0, None),
    ({"interrupted": True, "stopped_by": "SIGINT"}, 130, "interrupted before the end of the run"),
    ({"interrupted": True, "stopped_by": "SIGTERM"}, 143, "interrupted before the end of the run"),
    # Ctrl-C while the nodes shut down after a complete run: exit 0 and the picture drawn, as if not pressed
    ({"stopped_by": "SIGINT"}, 130, "SIGINT while the fleet shut down, after the run had ended: these results are "
     "complete"),
    ({"stopped_by": "SIGINT", "failures": ["x"]}, 1, "FAILED: x"),
])
def test_fleet_exit_codes(result: dict, code: int, line: str | None) -> None:
    from nerd_herd_ros.commands.fleet import exit_code
    from nerd_herd_ros.ros.fleet import FleetResult

    r = FleetResult(**result)
    assert exit_code(r) == code
    if line is not None:
        assert line in r.text().splitlines()
