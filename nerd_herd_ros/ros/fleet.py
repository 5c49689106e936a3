"""Bring a fleet up: sim_node plus a behavior_node (and learner_node) per robot.

Two ways, as :class:`~nerd_herd_ros.fleet.FleetConfig.processes` says:

* ``one``: every node in this process on one executor (``FleetConfig.executor``:
  the EventsExecutor by default, or the ``SingleThreadedExecutor``), cheapest
  on CPU: one interpreter, one DDS participant, deliveries within the process;
* ``multi``: one OS process per node, started exactly as ``ros2 run
  nerd_herd_ros <node> --ros-args ...`` would start them (``python -m <pkg>.node``),
  with the same parameters.

Either way a :class:`FleetMonitor` node in this process follows ``/clock``,
``/ground_truth/status`` and every robot's ``behavior`` topic, draws the
progress bar and builds the summary; an optional recorder writes the bag.
Ctrl-C stops everything cleanly; a node process that dies is reported.
"""

from __future__ import annotations

import os
import shutil
import signal
import subprocess
import sys
import tempfile
import threading
import time
from collections import defaultdict
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml
from diagnostic_msgs.msg import DiagnosticArray
from rclpy.executors import Executor, ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import QoSDurabilityPolicy, QoSProfile, QoSReliabilityPolicy
from rclpy.signals import SignalHandlerOptions
from rclpy.task import Future
from rosgraph_msgs.msg import Clock
from std_msgs.msg import String

from nerd_herd_ros import topics
from nerd_herd_ros.fleet import FleetFile
from nerd_herd_ros.headless import behavior_time_lines
from nerd_herd_ros.params import flatten
from nerd_herd_ros.ros.run import StopRequest

#: processes=multi: longest wall wait for the simulator's topics before the robots start (below its startup_timeout).
SIM_TOPICS_WAIT = 20.0
#: processes=one: wall seconds between two looks at the stop request while the executor runs the fleet.
STOP_CHECK = 0.1
#: processes=multi: wall seconds the node processes get to stop after SIGINT at the end of a run.
STOP_GRACE = 10.0
#: After the last tick: the wall seconds without a message that end the drain, and its longest wall time.
DRAIN_QUIET = 0.25
DRAIN_LONGEST = 5.0
#: Wall seconds a node that did not stop then gets to print its stacks (SIGUSR1), and again after SIGTERM.
DUMP_WAIT = 2.0

LATCHED = QoSProfile(depth=1, reliability=QoSReliabilityPolicy.RELIABLE, durability=QoSDurabilityPolicy.TRANSIENT_LOCAL)


@dataclass
class FleetResult:
    sim_time: float = 0.0
    wall_time: float = 0.0
    #: Simulated and wall seconds between the first and the last simulated tick the monitor saw (start-up and
    #: the grace period after the run excluded): what :attr:`real_time_factor` is computed from.
    timed_sim: float = 0.0
    timed_wall: float = 0.0
    #: CPU seconds of this process (all its threads, not child processes) over that interval.
    timed_cpu: float = 0.0
    delivered: int = 0
    in_home: int = 0
    collisions: int = 0
    behavior_time: dict[str, float] = field(default_factory=dict)
    status: dict[str, str] = field(default_factory=dict)
    failures: list[str] = field(default_factory=list)
    #: What the run lacks though no node failed (a robot this process never discovered).
    warnings: list[str] = field(default_factory=list)
    interrupted: bool = False
    #: The signal that stopped the run early ("SIGINT", "SIGTERM"; "" if none did).
    stopped_by: str = ""
    bag: str = ""
    recorded: dict[str, int] = field(default_factory=dict)
    tables: str = ""  #: directory of the learners' saved tables ("" without learners)

    @property
    def real_time_factor(self) -> float:
        if self.timed_wall > 0:
            return self.timed_sim / self.timed_wall
        return self.sim_time / self.wall_time if self.wall_time > 0 else 0.0

    def text(self) -> str:
        lines = [f"simulated {self.sim_time:.1f} s in {self.wall_time:.1f} s wall ({self.real_time_factor:.2f}x "
                 f"real time from the first to the last tick)",
                 f"pucks delivered: {self.delivered} (in the home region now: {self.in_home})",
                 f"robot-robot collisions: {self.collisions}"]
        lines += behavior_time_lines(self.behavior_time)
        if self.bag:
            lines.append(f"bag: {self.bag} ({sum(self.recorded.values())} messages)")
        if self.tables:
            lines.append(f"learned tables: {self.tables}")
        for warning in self.warnings:
            lines.append(f"WARNING: {warning}")
        for failure in self.failures:
            lines.append(f"FAILED: {failure}")
        if self.interrupted:
            lines.append("interrupted before the end of the run")
        elif self.stopped_by:
            lines.append(f"{self.stopped_by} while the fleet shut down, after the run had ended: these results "
                         "are complete")
        return "\n".join(lines)


class FleetMonitor(Node):
    """Follows the run from the outside: sim time, ground-truth status, each robot's active behavior."""

    def __init__(self, n: int) -> None:
        super().__init__("fleet_monitor")
        self.t = 0.0
        #: (wall, sim, process CPU) time of the first and of the latest /clock message after time zero.
        self.first: tuple[float, float, float] | None = None
        self.last: tuple[float, float, float] | None = None
        self.status: dict[str, str] = {}
        self.current = [""] * n
        #: Behavior messages heard from each robot.
        self.behavior_heard = [0] * n
        self.time_in: dict[str, float] = defaultdict(float)
        #: Messages this monitor received (clock, status, behavior): what the drain after a run watches.
        self.received = 0
        self._last_t = 0.0
        self._clock_sub = self.create_subscription(Clock, topics.CLOCK, self._on_clock, 10)
        self._status_sub = self.create_subscription(DiagnosticArray, topics.GT_STATUS, self._on_status, 10)
        for i in range(n):
            self.create_subscription(String, topics.robot_topic(i, topics.BEHAVIOR),
                                     lambda msg, i=i: self._on_behavior(i, msg), LATCHED)

    def hears_simulator(self) -> bool:
        """Whether the /clock and status subscriptions have matched sim_node's publishers."""
        return self._clock_sub.get_publisher_count() > 0 and self._status_sub.get_publisher_count() > 0

    def _on_clock(self, msg: Clock) -> None:
        self.received += 1
        t = msg.clock.sec + msg.clock.nanosec * 1e-9
        dt = t - self._last_t
        if dt > 0:
            for name in self.current:
                self.time_in[name] += dt
        self._last_t = self.t = t
        if t > 0:
            self.last = (time.monotonic(), t, time.process_time())
            if self.first is None:
                self.first = self.last

    def _on_status(self, msg: DiagnosticArray) -> None:
        self.received += 1
        for st in msg.status:
            self.status.update({kv.key: kv.value for kv in st.values})

    def _on_behavior(self, i: int, msg: String) -> None:
        self.received += 1
        self.behavior_heard[i] += 1
        self.current[i] = msg.data


def unheard_robots(behavior_heard: list[int], recorded: set[str] | None,
                   records: Callable[[str], bool] = lambda _topic: True) -> list[str]:
    """One line per robot the fleet's process never heard from: no behavior message reached its monitor, or
    (``recorded``: the recorder's topics, None without one) no ``cmd_vel`` of the robot is in the bag though
    the recorder takes it.  Seen when DDS discovery between this process and one node process failed."""
    lines = []
    for i, heard in enumerate(behavior_heard):
        cmd = topics.robot_topic(i, topics.CMD_VEL, absolute=True)
        missing_in_bag = recorded is not None and records(cmd) and cmd not in recorded
        if heard and not missing_in_bag:
            continue
        what = [text for text, lacking in ((f"its {topics.BEHAVIOR} was never heard", not heard),
                                           (f"the bag has no {cmd} (nor the rest of its controller's topics)",
                                            missing_in_bag)) if lacking]
        lines.append(f"/{topics.robot_namespace(i)}: {' and '.join(what)}; this process never discovered its "
                     "behavior node (DDS discovery), so the summary's behavior times count it as (none)")
    return lines


def _progress(t: float, total: float, wall: float, stream: Any = sys.stderr) -> None:
    frac = min(max(t / total, 0.0), 1.0) if total > 0 else 1.0
    width = 30
    bar = "#" * int(frac * width) + "." * (width - int(frac * width))
    rtf = t / wall if wall > 0 else 0.0
    stream.write(f"\r[{bar}] {t:7.1f}/{total:.0f} s sim  {rtf:5.1f}x ")
    stream.flush()


def sim_parameters(ff: FleetFile) -> dict[str, Any]:
    world = flatten(ff.world_config())
    f = ff.fleet
    world.update({"mode": f.mode, "real_time_factor": f.real_time_factor, "duration": f.duration,
                  "lockstep_timeout": f.lockstep_timeout})
    return world


def behavior_parameters(ff: FleetFile, i: int) -> dict[str, Any]:
    from nerd_herd_ros.behaviors.params import BehaviorParams
    from nerd_herd_ros.params import build

    out = flatten(build(BehaviorParams, ff.behavior))
    out.update({"task": ff.fleet.task, "robot_id": i, "seed": ff.fleet.seed, "use_sim_time": True})
    return out


def learner_parameters(ff: FleetFile, i: int, table_dir: str) -> dict[str, Any]:
    from nerd_herd_ros.learning.config import LearnerParams
    from nerd_herd_ros.params import build

    out = flatten(build(LearnerParams, ff.learner))
    out.update({"strategy": ff.fleet.learning_strategy, "robot_id": i, "seed": ff.fleet.seed, "use_sim_time": True,
                "table_file": str(Path(table_dir) / f"robot_{i}_learner.json"), "start_fresh": False})
    return out


def _overrides(params: dict[str, Any]) -> list[Parameter]:
    return [Parameter(k, value=v) for k, v in params.items()]


class Fleet:
    """Starts, runs and stops one fleet; :meth:`run` returns the :class:`FleetResult`."""

    def __init__(self, ff: FleetFile, progress: bool = True, table_dir: str | None = None) -> None:
        self.ff = ff
        self.progress = progress
        # the learners' tables (a fleet without learners makes no directory)
        self.table_dir = table_dir or (tempfile.mkdtemp(prefix="nerd_herd_tables_") if ff.with_learners else "")
        self.result = FleetResult()
        #: Wall seconds the drain after the last tick took (see :meth:`_drain`).
        self.drain_time = 0.0
        self._stop = StopRequest()
        self.recorder: Any = None

    # -- recording ------------------------------------------------------------------------------------
    def _start_recorder(self, executor: SingleThreadedExecutor) -> None:
        if not self.ff.fleet.record:
            return
        from nerd_herd_ros.ros.recorder import Recorder

        self.recorder = Recorder.in_executor(executor, self.ff.fleet.record)
        self.recorder.start()

    def _stop_recorder(self) -> None:
        if self.recorder is None:
            return
        self.recorder.close()
        self.result.bag = str(self.ff.fleet.record)
        self.result.recorded = dict(self.recorder.counts)

    # -- running --------------------------------------------------------------------------------------
    def run(self) -> FleetResult:
        import rclpy

        # SIGINT and SIGTERM request a stop: the loops below end between callbacks (a signal never cuts an
        # in-process learner's callback in half), and the teardown (stopping the node processes, the
        # learners' saves, the bag) is not cut short by a second one; the third aborts.
        self._stop = StopRequest()
        previous = self._stop.install() if threading.current_thread() is threading.main_thread() else None
        own_context = False
        try:
            own_context = not rclpy.ok()
            if own_context:
                # No rclpy signal handlers: they would shut the context down (ExternalShutdownException)
                # while the nodes still have to stop and save.
                rclpy.init(signal_handler_options=SignalHandlerOptions.NO)
            if self.ff.with_learners:
                self.result.tables = self.table_dir
            if self.ff.fleet.processes == "one":
                self._run_one_process()
            else:
                self._run_multi_process()
        finally:
            if own_context:
                rclpy.try_shutdown()
            if previous is not None:
                StopRequest.restore(previous)
        if self._stop.first is not None:
            self.result.stopped_by = signal.Signals(self._stop.first).name
        return self.result

    def _finish(self, monitor: FleetMonitor, wall: float) -> None:
        r = self.result
        r.sim_time = monitor.t
        r.wall_time = wall
        if monitor.first is not None and monitor.last is not None and monitor.last[0] > monitor.first[0]:
            r.timed_wall = monitor.last[0] - monitor.first[0]
            r.timed_sim = monitor.last[1] - monitor.first[1]
            r.timed_cpu = monitor.last[2] - monitor.first[2]
        r.status = dict(monitor.status)
        r.delivered = int(monitor.status.get("pucks_delivered", 0))
        r.in_home = int(monitor.status.get("pucks_in_home", 0))
        r.collisions = int(monitor.status.get("robot_collisions", 0))
        r.behavior_time = dict(monitor.time_in)
        if not r.interrupted and r.sim_time > 0:
            rec = self.recorder
            if rec is None:
                r.warnings.extend(unheard_robots(monitor.behavior_heard, None))
            else:
                r.warnings.extend(unheard_robots(monitor.behavior_heard, set(rec.topics), rec.matches))

    def _run_one_process(self) -> None:
        from behavior_node.node import BehaviorNode
        from sim_node.node import SimNode

        ff = self.ff
        n = ff.fleet.robots
        executor = make_executor(ff.fleet.executor)
        monitor = FleetMonitor(n)
        executor.add_node(monitor)
        self._start_recorder(executor)
        nodes: list[Node] = []
        try:
            sim = SimNode(parameter_overrides=_overrides(sim_parameters(ff)))
            nodes.append(sim)
            for i in range(n):
                nodes.append(BehaviorNode(namespace=topics.robot_namespace(i),
                                          parameter_overrides=_overrides(behavior_parameters(ff, i))))
            if ff.with_learners:
                from learner_node.node import LearnerNode

                for i in range(n):
                    nodes.append(LearnerNode(namespace=topics.robot_namespace(i),
                                             parameter_overrides=_overrides(learner_parameters(ff, i, self.table_dir))))
            for node in nodes:
                executor.add_node(node)
            if self.recorder is not None:
                # Subscribe to the nodes' topics now, before the first tick is published.
                self.recorder.discover()
            start = time.monotonic()
            try:
                # Spin inside the executor until the simulator's last tick (no return to this loop per
                # message); wake every half second only for the progress bar.
                # Under lockstep load the EventsExecutor does not return from spin_until_future_complete at
                # its timeout (there is always another callback), so a stop must complete the future too.
                until: Future = Future()
                sim.finished.add_done_callback(lambda _f: until.done() or until.set_result(None))
                check = monitor.create_timer(
                    STOP_CHECK, lambda: self._stop.requested and not until.done() and until.set_result(None))
                while not sim.done and not self._stop.requested:
                    executor.spin_until_future_complete(until, timeout_sec=0.5)
                    if self.progress:
                        _progress(sim.sim.t, ff.fleet.duration, time.monotonic() - start)
                monitor.destroy_timer(check)
                if self._stop.requested:
                    self.result.interrupted = True
                else:  # let the last status and behavior messages arrive
                    sim.publish_status_now()
                    self._drain(executor, monitor, minimum=0.3)
            except (KeyboardInterrupt, ExternalShutdownException):
                self.result.interrupted = True
            if self.progress:
                _progress(sim.sim.t, ff.fleet.duration, time.monotonic() - start)
                sys.stderr.write("\n")
            self._finish(monitor, time.monotonic() - start)
            monitor.t = sim.sim.t
            self.result.sim_time = sim.sim.t
        finally:
            try:
                self._stop_recorder()
            finally:  # a recorder that fails to close must not keep the learners from saving their tables
                for node in [*nodes, monitor]:
                    executor.remove_node(node)
                    node.destroy_node()
                executor.shutdown()

    def _drain(self, executor: Executor, monitor: FleetMonitor, minimum: float) -> None:
        """After the simulator's last tick: spin until the messages still in flight have arrived.

        At least ``minimum`` wall seconds, then until neither the monitor nor the recorder has received a
        message for :data:`DRAIN_QUIET` s, at most :data:`DRAIN_LONGEST` s: on a busy machine the last
        ticks' messages can take longer than a fixed grace to reach this process, and would be missing
        from the bag.
        """
        def arrivals() -> int:
            rec = sum(self.recorder.counts.values()) if self.recorder is not None else 0
            return monitor.received + rec

        start = last = time.monotonic()
        seen = arrivals()
        while True:
            executor.spin_once(timeout_sec=0.02)
            now = time.monotonic()
            count = arrivals()
            if count != seen:
                seen, last = count, now
            if now - start >= DRAIN_LONGEST or (now - start >= minimum and now - last >= DRAIN_QUIET):
                self.drain_time = now - start
                return

    def _await_topics(self, executor: Executor, monitor: FleetMonitor, sim_proc: subprocess.Popen[bytes],
                      n: int) -> None:
        """Spin until the monitor sees the simulator's /clock and status and the recorder (if any) has
        subscribed to every simulator topic it records, or the simulator exited, or SIM_TOPICS_WAIT s passed."""
        wanted = [topics.CLOCK, topics.GT_STATUS, *(topics.robot_topic(i, topics.IR, absolute=True) for i in range(n)),
                  *(topics.robot_topic(i, topics.SWITCHES, absolute=True) for i in range(n))]
        deadline = time.monotonic() + SIM_TOPICS_WAIT
        while sim_proc.poll() is None and time.monotonic() < deadline and not self._stop.requested:
            executor.spin_once(timeout_sec=0.05)
            if not monitor.hears_simulator():
                continue
            if self.recorder is not None:
                self.recorder.discover()
                if not {t for t in wanted if self.recorder.matches(t)} <= set(self.recorder.topics):
                    continue
            break

    def _run_multi_process(self) -> None:
        ff = self.ff
        n = ff.fleet.robots
        tmp = Path(tempfile.mkdtemp(prefix="nerd_herd_fleet_"))
        procs: list[tuple[str, subprocess.Popen[bytes]]] = []
        executor = SingleThreadedExecutor()
        monitor = FleetMonitor(n)
        executor.add_node(monitor)
        self._start_recorder(executor)
        start = time.monotonic()
        try:
            procs.append(("sim_node", _spawn("sim_node", tmp / "sim.yaml", "sim_node", None, sim_parameters(ff))))
            # The simulator waits in start-up for every robot's first command, not for this process: only once
            # the monitor and the recorder see its topics may the robots start (else a short run can be over
            # before they discover it: nothing recorded, "simulated 0.0 s").
            self._await_topics(executor, monitor, procs[0][1], n)
            for i in range(0 if self._stop.requested else n):  # stopped while the simulator started: no robots
                ns = topics.robot_namespace(i)
                procs.append((f"{ns}/behavior_node", _spawn("behavior_node", tmp / f"behavior_{i}.yaml",
                                                            "behavior_node", ns, behavior_parameters(ff, i))))
                if ff.with_learners:
                    procs.append((f"{ns}/learner_node", _spawn("learner_node", tmp / f"learner_{i}.yaml",
                                                               "learner_node", ns,
                                                               learner_parameters(ff, i, self.table_dir))))
            sim_proc = procs[0][1]
            last_bar = 0.0
            reported: set[str] = set()
            try:
                while sim_proc.poll() is None and not self._stop.requested:
                    executor.spin_once(timeout_sec=0.05)
                    if monitor.t <= 0.0:
                        start = time.monotonic()  # the run starts when simulated time does (after start-up)
                        if self.recorder is not None:
                            self.recorder.discover()  # the robots' topics, as soon as their nodes are up
                    for name, p in procs[1:]:
                        if p.poll() is not None and name not in reported:
                            reported.add(name)
                            self.result.failures.append(f"{name} exited with code {p.returncode} during the run")
                    now = time.monotonic()
                    if self.progress and now - last_bar > 0.5:
                        _progress(monitor.t, ff.fleet.duration, now - start)
                        last_bar = now
                if self._stop.requested:
                    self.result.interrupted = True
                else:
                    self._drain(executor, monitor, minimum=0.5)
            except (KeyboardInterrupt, ExternalShutdownException):
                self.result.interrupted = True
            if self.progress:
                _progress(monitor.t, ff.fleet.duration, time.monotonic() - start)
                sys.stderr.write("\n")
            if sim_proc.returncode not in (0, None):
                self.result.failures.append(f"sim_node exited with code {sim_proc.returncode}")
            self._finish(monitor, time.monotonic() - start)
        finally:
            try:
                self.result.failures.extend(stop_processes(procs))
            finally:
                shutil.rmtree(tmp, ignore_errors=True)  # the nodes' parameter files
                try:
                    self._stop_recorder()
                finally:
                    executor.remove_node(monitor)
                    monitor.destroy_node()
                    executor.shutdown()


def stop_processes(procs: list[tuple[str, subprocess.Popen[bytes]]], grace: float = STOP_GRACE) -> list[str]:
    """Stop node processes as Ctrl-C would; return one failure line per process that needed more than that.

    Every process still running gets SIGINT, and together they get ``grace`` wall seconds to end. One still
    running then is asked for its Python stacks (SIGUSR1: :func:`~nerd_herd_ros.ros.run.run_node` makes every
    node print them to stderr, which the fleet's node processes share), given :data:`DUMP_WAIT` s to print
    them, then SIGTERM and :data:`DUMP_WAIT` s more, then SIGKILL. Every process is reaped.
    """
    try:
        return _stop_processes(procs, grace)
    except KeyboardInterrupt:  # the signal that aborts a stop that hangs: nothing is left running
        for _, p in procs:
            if p.poll() is None:
                p.kill()
            p.wait()
        raise


def _stop_processes(procs: list[tuple[str, subprocess.Popen[bytes]]], grace: float) -> list[str]:
    for _, p in procs:
        if p.poll() is None:
            p.send_signal(signal.SIGINT)
    deadline = time.monotonic() + grace
    failures: list[str] = []
    for name, p in procs:
        try:
            p.wait(timeout=max(0.1, deadline - time.monotonic()))
            continue
        except subprocess.TimeoutExpired:
            pass
        how = "was killed"
        for sig in (signal.SIGUSR1, signal.SIGTERM):
            p.send_signal(sig)
            try:
                p.wait(timeout=DUMP_WAIT)
                how = f"ended on {sig.name}"
                break
            except subprocess.TimeoutExpired:
                continue
        else:
            p.kill()
            p.wait()
        failures.append(f"{name} did not stop within {grace:g} s of SIGINT and {how} "
                        "(its Python stacks, if it printed them, are on stderr)")
    return failures


def make_executor(kind: str) -> Executor:
    """The executor of a one-process fleet: ``events`` (experimental EventsExecutor) or ``single_threaded``."""
    if kind == "events":
        from rclpy.experimental.events_executor import EventsExecutor

        return EventsExecutor()
    return SingleThreadedExecutor()


def _spawn(package: str, params_file: Path, node: str, namespace: str | None,
           params: dict[str, Any]) -> subprocess.Popen[bytes]:
    """Start ``package.node`` as ``ros2 run nerd_herd_ros <package>`` would, with a params file."""
    params_file.write_text(yaml.safe_dump({"/**": {"ros__parameters": _plain(params)}}))
    cmd = [sys.executable, "-m", f"{package}.node", "--ros-args", "--params-file", str(params_file)]
    if namespace:
        cmd += ["-r", f"__ns:=/{namespace}"]
    env = dict(os.environ)
    # The child starts with SIGINT and SIGTERM blocked (a signal mask survives fork and exec): one that
    # arrives while it is still importing stays pending until run_node has its handler and unblocks them,
    # instead of a KeyboardInterrupt traceback out of the interpreter's start-up. Blocked here, in this
    # thread, only for the fork: a signal to the fleet meanwhile is delivered when they are unblocked.
    stopping = {signal.SIGINT, signal.SIGTERM}
    old = signal.pthread_sigmask(signal.SIG_BLOCK, stopping)
    try:
        return subprocess.Popen(cmd, env=env, stdout=subprocess.DEVNULL)  # stderr inherited: node errors show
    finally:
        signal.pthread_sigmask(signal.SIG_SETMASK, old)


def _plain(params: dict[str, Any]) -> dict[str, Any]:
    return {k: (list(v) if isinstance(v, (list, tuple)) else v) for k, v in params.items()}

