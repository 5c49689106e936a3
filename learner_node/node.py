"""learner_node: one robot's learner of thesis chapter 8, in the robot's namespace ``robot_<i>``.

It turns what the robot's behavior_node reports into calls of the ROS-free
:class:`nerd_herd_ros.learning.Learner` (``n == 1``) and publishes the result:

* subscribes ``conditions`` (the four predicates), ``events`` (grasp, drop,
  waking up, falling asleep) and ``progress`` (distances to home and to the
  nearest intruder) -- layouts in :mod:`nerd_herd_ros.ros.learning_convert`;
* calls ``Learner.observe`` on every tick of a timer at ``control_rate`` (node
  clock, i.e. simulation time under ``use_sim_time``) and on every event;
* publishes ``selected_behavior`` whenever the learner (re)selects a behavior
  and every ``behavior_period``, and ``learner/table`` (A(c, b), 16 x 4,
  labelled) on every change and every ``publish_period``; both transient local.

Events and condition changes are paired.  In the thesis's foraging every
learning event comes with a change of the predicates (a grasp sets
have-puck?, waking up clears night-time?), and the reinforcement belongs to
the condition-behavior pair that was running *before* the change.  The two
arrive on different topics in either order, so a condition change or an event
that arrives alone is held for up to ``event_window`` seconds; when its
partner arrives within the window both go to the learner in one ``observe``
call (credit to the running pair, new behavior chosen for the new condition),
otherwise it is applied alone when the window closes.  ``event_window: 0``
applies everything on arrival.

Persistence (learning is continuous over a robot's life, section 8.4): the
learned state is saved atomically to ``table_file`` every ``save_period`` and
on shutdown, and restored on start.  A file that cannot be used (corrupt,
another format version, another strategy, wrong layout) is reported as an
error naming the file and the problem, left untouched, and the node refuses
to start (exit code 3), so restarting it can never silently replace a robot's
learning with a fresh table.  ``start_fresh: true`` is the explicit way out: an
existing file is moved aside (``<name>.corrupt-<UTC time>`` if unusable,
``<name>.set-aside-<UTC time>`` if valid), said so in a warning, and the robot
starts from Table 8.2.  A lock file (``<table_file>.lock``) stops two learners
from sharing one table file.

The circadian clock runs in behavior_node (its ``clock.*`` parameters), which
reports its transitions as the night_time predicate and the woke_up_* /
fell_asleep events; the learner keeps no clock of its own.

Malformed input (a conditions message of the wrong size, label or values, an
unknown event name, NaN or negative distances) is dropped, counted in
:attr:`LearnerNode.dropped` and reported in a throttled warning.
"""

from __future__ import annotations

import argparse
import contextlib
import fcntl
import math
import os
import re
import sys
from pathlib import Path
from typing import Any

import numpy as np
from rclpy.node import Node
from rclpy.qos import QoSDurabilityPolicy, QoSProfile, QoSReliabilityPolicy
from std_msgs.msg import Float32MultiArray, String, UInt8MultiArray

from nerd_herd_ros import topics
from nerd_herd_ros.learning import Learner, LearnerFileError, LearnerParams, load_robot, quarantine, save_robot
from nerd_herd_ros.learning.persistence import read_snapshot, set_aside
from nerd_herd_ros.learning.space import N_EVENTS
from nerd_herd_ros.params import ConfigError, leaf_specs
from nerd_herd_ros.rng import robot_stream
from nerd_herd_ros.ros import learning_convert as lc
from nerd_herd_ros.ros.params import declare, declare_value, read, warn_undeclared
from nerd_herd_ros.ros.run import run_node, user_args
from nerd_herd_ros.ros.simclock import guard_sim_clock
from nerd_herd_ros.ros.stamps import seconds_reader

NODE_NAME = "learner_node"
EXIT_CONFIG = 2
EXIT_TABLE_FILE = 3

INPUT_QOS = QoSProfile(depth=10, reliability=QoSReliabilityPolicy.RELIABLE)
LATCHED_QOS = QoSProfile(depth=1, reliability=QoSReliabilityPolicy.RELIABLE,
                         durability=QoSDurabilityPolicy.TRANSIENT_LOCAL)

_ROBOT_NS = re.compile(r"(?:^|/)robot_(\d+)$")

#: Node-level parameters (besides the LearnerParams leaves): name -> (default, description, low, high).
#: ``robot_id`` and ``table_file`` get namespace-dependent defaults at construction.
NODE_PARAMETERS: dict[str, tuple[Any, str, float | None, float | None]] = {
    "robot_id": (0, "This robot's id (seeds its random stream, names it in logs); default: <i> of the namespace "
                 "robot_<i>, else 0.", 0, 1_000_000),
    "seed": (0, "Seed of the learner's random stream (only q_learning draws from it); the stream is "
             "nerd_herd_ros.rng.robot_stream(seed, 'learners', robot_id).", 0, 2**62),
    "control_rate": (10.0, "Rate of the learner's tick (node clock: sim time under use_sim_time), Hz; every tick "
                     "feeds the latest condition and distances to the progress estimators.", 0.1, 1000.0),
    "event_window": (0.1, "Seconds an event or a condition change waits for its partner on the other topic, so "
                     "both reach the learner together (0 = apply on arrival).", 0.0, 10.0),
    "progress_timeout": (2.0, "Distances older than this many seconds count as unknown (0 = never).", 0.0, 3600.0),
    "behavior_period": (1.0, "Republish selected_behavior at least this often, seconds.", 0.01, 3600.0),
    "publish_period": (10.0, "Publish learner/table at least this often, seconds (besides on every change; at most "
                       "30 s, i.e. at least twice per sim-minute).", 0.01, 30.0),
    "save_period": (60.0, "Save the table at least this often while it changes, seconds (0 = only on shutdown).",
                    0.0, 1e9),
    "table_file": ("", "Where the learned table is saved and restored; '' disables persistence (in a shell: "
                   "-p \"table_file:=''\"). Default: "
                   "$ROS_HOME/nerd_herd/<namespace>_learner.json ($ROS_HOME defaults to ~/.ros).", None, None),
    "start_fresh": (False, "Start from the initial table (Table 8.2) and move an existing table file aside instead "
                    "of restoring it; without it an unusable file stops the node.", None, None),
}


class TableFileRejected(Exception):
    """The table file exists but cannot be used (or is in use) and start_fresh is false."""


def namespace_robot_id(namespace: str) -> int | None:
    """``<i>`` of a namespace ending in ``robot_<i>``, else None."""
    m = _ROBOT_NS.search(namespace.rstrip("/"))
    return int(m.group(1)) if m else None


def default_table_file(namespace: str) -> str:
    """``$ROS_HOME/nerd_herd/<namespace>_learner.json`` (namespace ``/a/b`` -> ``a_b``, root -> ``root``)."""
    name = namespace.strip("/").replace("/", "_") or "root"
    home = os.environ.get("ROS_HOME") or os.path.join("~", ".ros")
    return os.path.join(home, "nerd_herd", f"{name}_learner.json")


def _due(now: float, last: float | None, period: float) -> bool:
    """A periodic action is due (also when the clock went backwards since ``last``)."""
    return last is None or now - last >= period - 1e-9 or now < last


class LearnerNode(Node):
    """The learner of one robot; see the module docstring."""

    def __init__(self, **kwargs: Any) -> None:
        super().__init__(NODE_NAME, **kwargs)
        self.clock_guard = guard_sim_clock(self)  # a negative /clock time is dropped, not fatal
        self._started = False
        self._destroyed = False
        self._lock_fd: int | None = None
        try:
            self._setup()
        except BaseException:
            self._release_lock()
            self._destroyed = True
            super().destroy_node()
            raise

    # -- configuration ------------------------------------------------------------------------------
    def _param(self, name: str, default: Any | None = None) -> Any:
        spec_default, description, low, high = NODE_PARAMETERS[name]
        default = spec_default if default is None else default
        return declare_value(self, name, default, description, low=low, high=high)

    def _setup(self) -> None:
        self._read_clock = seconds_reader(self.get_clock())
        ns = self.get_namespace()
        from_ns = namespace_robot_id(ns)
        self.robot_id: int = self._param("robot_id", 0 if from_ns is None else from_ns)
        if from_ns is not None and self.robot_id != from_ns:
            self.get_logger().warning(f"robot_id {self.robot_id} differs from the namespace {ns}")
        declare(self, LearnerParams)
        self.params: LearnerParams = read(self, LearnerParams)
        self.seed: int = self._param("seed")
        self.control_rate: float = self._param("control_rate")
        self.event_window: float = self._param("event_window")
        self.progress_timeout: float = self._param("progress_timeout")
        self.behavior_period: float = self._param("behavior_period")
        self.publish_period: float = self._param("publish_period")
        self.save_period: float = self._param("save_period")
        table_file: str = self._param("table_file", default_table_file(ns)).strip()
        if "\x00" in table_file:
            raise ConfigError(f"table_file: {table_file!r} contains a NUL byte, which no path can hold")
        self.start_fresh: bool = self._param("start_fresh")
        self.ignored_parameters = warn_undeclared(self)
        # The file itself, links followed: its lock, its directory's checks and its saves all concern it, so
        # two learners cannot share one table through a symbolic link.
        self.table_path: Path | None = Path(os.path.realpath(os.path.expanduser(table_file))) if table_file else None

        self.rng = robot_stream(self.seed, "learners", self.robot_id)
        self.learner = Learner(1, self.params, self.rng)
        self.restored = self._open_table()

        # State of the pairing of events and condition changes (see the module docstring).
        self._applied: int | None = None  # condition the learner last saw
        self._pending_condition: tuple[int, float] | None = None  # (condition, since)
        self._pending_event: tuple[int, float] | None = None  # (event column, since)
        self._home = math.inf
        self._intruder = math.inf
        self._progress_t: float | None = None
        self._learner_t: float | None = None
        # Counters (read by tests and the shutdown summary).
        self.dropped: dict[str, int] = {"conditions": 0, "events": 0, "progress": 0, "events_before_conditions": 0}
        self.rejected_by_learner = 0
        self.clock_jumps = 0
        self.ticks = 0
        self.events_applied = 0
        self.saves = 0
        self.save_failures = 0
        self._dirty = False
        self._last_save_t: float | None = None
        self._behavior_pub_t: float | None = None
        self._table_pub_t: float | None = None
        self._published_table: np.ndarray | None = None

        self.pub_behavior = self.create_publisher(String, topics.SELECTED_BEHAVIOR, LATCHED_QOS)
        self.pub_table = self.create_publisher(Float32MultiArray, topics.LEARNER_TABLE, LATCHED_QOS)
        # events before conditions: when both are ready in one executor wait, the event is handled first.
        self.create_subscription(String, topics.EVENTS, self._on_event, INPUT_QOS)
        self.create_subscription(UInt8MultiArray, topics.CONDITIONS, self._on_conditions, INPUT_QOS)
        self.create_subscription(Float32MultiArray, topics.PROGRESS, self._on_progress, INPUT_QOS)
        self.timer = self.create_timer(1.0 / self.control_rate, self._tick)
        self._started = True
        now = self._now()
        self._publish_table(now)
        self._last_save_t = now
        self.get_logger().info(
            f"robot {self.robot_id}: strategy {self.learner.strategy}, control {self.control_rate:g} Hz, "
            f"table file {self.table_path or 'none (persistence disabled)'} ({self.restored})")

    # -- the table file -----------------------------------------------------------------------------
    def _open_table(self) -> str:
        """Lock, then restore or set aside the table file; returns a phrase for the start-up log."""
        path = self.table_path
        log = self.get_logger()
        if path is None:
            return "fresh table, not saved"
        try:
            path.parent.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise ConfigError(f"table_file: cannot create the directory {path.parent}: {exc.strerror}") from exc
        if not os.access(path.parent, os.W_OK | os.X_OK):
            raise ConfigError(f"table_file: the directory {path.parent} is not writable")
        lock = path.with_name(path.name + ".lock")
        try:
            fd = os.open(lock, os.O_RDWR | os.O_CREAT, 0o644)
        except OSError as exc:  # e.g. left by another user without write permission
            raise TableFileRejected(f"{path}: cannot open the lock file {lock} ({exc.strerror})") from None
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            os.close(fd)
            raise TableFileRejected(f"{path}: in use by another learner (lock {lock} is held)") from None
        self._lock_fd = fd

        if self.start_fresh:
            if not (path.exists() or path.is_symlink()):
                log.warning(f"start_fresh: no table file at {path}; starting with a fresh table")
                return "start_fresh, no previous file"
            try:
                snap = read_snapshot(path)  # any strategy: a valid table of another one is set aside, not "corrupt"
            except FileNotFoundError:
                return "start_fresh, no previous file"
            except LearnerFileError as exc:
                moved = self._move_aside(path, quarantine)
                log.warning(f"start_fresh: the table file {path} was unusable ({exc.problem}); "
                            f"quarantined it as {moved.name}; STARTING WITH A FRESH TABLE")
                return f"start_fresh, unusable file quarantined as {moved.name}"
            moved = self._move_aside(path, lambda p: set_aside(p, "set-aside"))
            log.warning(f"start_fresh: set the existing {snap.strategy} table ({int(snap.visits.sum())} ticks of "
                        f"learning) aside as {moved.name}; STARTING WITH A FRESH TABLE")
            return f"start_fresh, previous table set aside as {moved.name}"

        try:
            load_robot(self.learner, 0, path)
        except FileNotFoundError:
            log.info(f"no table file at {path} yet: starting with a fresh table (Table 8.2)")
            return "new file"
        except LearnerFileError as exc:
            text = (f"cannot restore the learned table: {exc}. The file is left untouched. "
                    f"Set start_fresh:=true to move it aside (as {path.name}.corrupt-<time>) and start with a "
                    f"fresh table, or fix or remove the file.")
            log.error(text)
            raise TableFileRejected(text) from exc
        pc = float(self.learner.percent_correct()[0])
        visits = int(self.learner.visits()[0].sum())
        log.info(f"restored the learned table from {path}: {visits} ticks of learning, {pc:.0f} % of Table 8.1")
        return f"restored, {pc:.0f} % correct"

    @staticmethod
    def _move_aside(path: Path, move: Any) -> Path:
        """``move(path)`` for start_fresh; a file that cannot be moved (e.g. another user's in a sticky
        directory) stops the node with the file untouched."""
        try:
            return move(path)
        except OSError as exc:
            raise TableFileRejected(f"start_fresh: cannot move the table file {path} aside ({exc.strerror}); "
                                    f"it is left untouched") from None

    def _release_lock(self) -> None:
        if self._lock_fd is not None:
            with contextlib.suppress(OSError):
                fcntl.flock(self._lock_fd, fcntl.LOCK_UN)
                os.close(self._lock_fd)
            self._lock_fd = None

    def save(self, now: float | None = None) -> bool:
        """Write the table to ``table_file`` now (atomic); False if disabled or it failed (logged)."""
        if self.table_path is None:
            return False
        try:
            save_robot(self.learner, 0, self.table_path)
        except (OSError, ValueError) as exc:
            self.save_failures += 1
            text = f"saving the table to {self.table_path} failed: {exc} ({self.save_failures} failures)"
            if self.context.ok():
                self.get_logger().error(text, throttle_duration_sec=10.0)
            else:
                print(f"{NODE_NAME}: {text}", file=sys.stderr, flush=True)
            return False
        self.saves += 1
        self._dirty = False
        self._last_save_t = self._now() if now is None else now
        return True

    # -- input --------------------------------------------------------------------------------------
    def _now(self) -> float:
        return self._read_clock()

    def _drop(self, kind: str, problem: object) -> None:
        self.dropped[kind] += 1
        self.get_logger().warning(f"dropped a malformed {kind} message: {problem} "
                                  f"({self.dropped[kind]} {kind} messages dropped so far)", throttle_duration_sec=5.0)

    def _expired(self, since: float, now: float) -> bool:
        return now - since >= self.event_window - 1e-9 or now < since

    def _on_conditions(self, msg: UInt8MultiArray) -> None:
        try:
            c = lc.condition_from_msg(msg)
        except ValueError as exc:
            self._drop("conditions", exc)
            return
        now = self._now()
        if self._applied is None:  # the first condition: nothing is running, start at once
            self._observe(now, c, None)
            return
        if c == self._applied:  # unchanged, or changed back before the change was applied
            self._pending_condition = None
            return
        if self._pending_event is not None:
            e = self._pending_event[0]
            self._pending_event = None
            self._observe(now, c, e)
            return
        if self.event_window <= 0:
            self._observe(now, c, None)
            return
        since = now if self._pending_condition is None else self._pending_condition[1]
        self._pending_condition = (c, since)

    def _on_event(self, msg: String) -> None:
        try:
            e = lc.event_from_msg(msg)
        except ValueError as exc:
            self._drop("events", exc)
            return
        now = self._now()
        if self._applied is None:
            self.dropped["events_before_conditions"] += 1
            self.get_logger().warning(f"event {msg.data} before any conditions message: no behavior is running to "
                                      f"credit, ignored", throttle_duration_sec=5.0)
            return
        if self._pending_event is not None:  # the earlier event found no condition change: it goes first, alone
            self._apply_pending_event(now)
        if self._pending_condition is not None:
            c = self._pending_condition[0]
            self._pending_condition = None
            self._observe(now, c, e)
            return
        if self.event_window <= 0:
            self._observe(now, self._applied, e)
            return
        self._pending_event = (e, now)

    def _apply_pending_event(self, now: float) -> None:
        assert self._pending_event is not None and self._applied is not None
        e = self._pending_event[0]
        self._pending_event = None
        self._observe(now, self._applied, e)

    def _on_progress(self, msg: Float32MultiArray) -> None:
        try:
            home, intruder = lc.progress_from_msg(msg)
        except ValueError as exc:
            self._drop("progress", exc)
            return
        self._home, self._intruder = home, intruder
        self._progress_t = self._now()

    # -- learning -----------------------------------------------------------------------------------
    def _distances(self, t: float) -> tuple[float, float]:
        if self._progress_t is None:
            return math.inf, math.inf
        if self.progress_timeout > 0 and (t - self._progress_t > self.progress_timeout or t < self._progress_t):
            return math.inf, math.inf
        return self._home, self._intruder

    def _observe(self, t: float, condition: int, event: int | None) -> None:
        if self._learner_t is not None and t < self._learner_t:
            self._restart_after_clock_jump(t)
        home, intruder = self._distances(t)
        events = lc.event_row(event) if event is not None else np.zeros((1, N_EVENTS), dtype=bool)
        try:
            behavior = int(self.learner.observe(t, np.array([condition]), events, np.array([intruder]),
                                                np.array([home]))[0])
        except ValueError as exc:  # defensive: the inputs were validated above
            self.rejected_by_learner += 1
            self.get_logger().error(f"the learner rejected an observation: {exc}", throttle_duration_sec=5.0)
            return
        self._learner_t = t
        self._applied = condition
        self._dirty = True
        if event is not None:
            self.events_applied += 1
        if self.learner.last.started[0]:
            self._publish_behavior(t, behavior)
        if self._published_table is None or not np.array_equal(self.learner.table()[0], self._published_table):
            self._publish_table(t)

    def _restart_after_clock_jump(self, t: float) -> None:
        """Time went backwards (a simulation restart, a looping bag): keep the learning, restart the selection."""
        self.clock_jumps += 1
        self.get_logger().warning(f"time went backwards from {self._learner_t:.3f} s to {t:.3f} s: keeping the "
                                  f"learned table, selecting a behavior afresh")
        snap = self.learner.snapshot(0)
        self.learner = Learner(1, self.params, self.rng)
        self.learner.restore(0, snap)
        self._learner_t = None

    def _tick(self) -> None:
        now = self._now()
        self.ticks += 1
        if self._pending_condition is not None and self._expired(self._pending_condition[1], now):
            c = self._pending_condition[0]
            self._pending_condition = None
            self._observe(now, c, None)
        elif self._pending_event is not None and self._expired(self._pending_event[1], now):
            self._apply_pending_event(now)
        elif self._applied is not None:
            self._observe(now, self._applied, None)
        behavior = int(self.learner.behaviors[0])
        if behavior >= 0 and _due(now, self._behavior_pub_t, self.behavior_period):
            self._publish_behavior(now, behavior)
        if _due(now, self._table_pub_t, self.publish_period):
            self._publish_table(now)
        if self._dirty and self.save_period > 0 and _due(now, self._last_save_t, self.save_period):
            self.save(now)

    # -- output -------------------------------------------------------------------------------------
    def _publish_behavior(self, t: float, behavior: int) -> None:
        self.pub_behavior.publish(lc.behavior_msg(behavior))
        self._behavior_pub_t = t

    def _publish_table(self, t: float) -> None:
        table = self.learner.table()[0]
        self.pub_table.publish(lc.table_msg(table))
        self._published_table = table
        self._table_pub_t = t

    def summary(self) -> str:
        pc = float(self.learner.percent_correct()[0])
        pcv = float(self.learner.percent_correct(visited_only=True)[0])
        visited = f"{pcv:.0f} % over visited conditions" if math.isfinite(pcv) else "no condition visited"
        counts = dict(self.dropped)
        if self.clock_guard is not None and self.clock_guard.rejected:
            counts["/clock (negative time)"] = self.clock_guard.rejected
        dropped = ", ".join(f"{v} {k}" for k, v in counts.items() if v) or "none"
        return (f"learner_node robot {self.robot_id}: {self.events_applied} events, {pc:.0f} % of Table 8.1 "
                f"({visited}), {self.saves} saves ({self.save_failures} failed), dropped input: {dropped}")

    def _final_log(self, text: str) -> None:
        """Log at shutdown; once the context is gone (Ctrl-C, SIGTERM) /rosout is too, so print instead."""
        if self.context.ok():
            self.get_logger().info(text)
        else:
            print(f"[{self.get_namespace().rstrip('/')}/{NODE_NAME}] {text}", flush=True)

    def destroy_node(self) -> None:
        """Save the table (if persistence is on), release the file lock and destroy the node."""
        if self._destroyed:
            return
        self._destroyed = True
        if self._started:
            self._started = False
            if self.save():
                self._final_log(f"saved the learned table to {self.table_path}")
            self._final_log(self.summary())
        self._release_lock()
        super().destroy_node()


def parse_args(argv: list[str]) -> argparse.Namespace:
    computed = ("robot_id", "table_file")  # their defaults depend on the namespace
    node_lines = [f"  {name} (default {'per namespace' if name in computed else repr(default)}): {desc}"
                  for name, (default, desc, _, _) in NODE_PARAMETERS.items()]
    learner_lines = [f"  {s.name} (default {s.default!r}): {s.description}" for s in leaf_specs(LearnerParams)]
    parser = argparse.ArgumentParser(
        prog=NODE_NAME,
        description="One robot's learner (Mataric 1994, chapter 8): subscribes conditions, events and progress "
        "from its behavior_node, publishes selected_behavior and learner/table, and keeps its table in a file. "
        "Run it in the robot's namespace: --ros-args -r __ns:=/robot_<i>. Exit codes: 2 invalid configuration, "
        "3 unusable table file (see start_fresh).",
        epilog="ROS parameters (set with --ros-args -p name:=value or --params-file FILE):\n"
        + "\n".join(node_lines) + "\nlearner (nerd_herd_ros.learning.LearnerParams):\n" + "\n".join(learner_lines),
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    return parser.parse_args(argv)


def main(args: list[str] | None = None) -> int:
    argv = sys.argv if args is None else args
    parse_args(user_args(NODE_NAME, argv))
    return run_node(NODE_NAME, argv, LearnerNode, summary=False,
                    errors={ConfigError: EXIT_CONFIG, TableFileRejected: EXIT_TABLE_FILE})


if __name__ == "__main__":
    sys.exit(main())
