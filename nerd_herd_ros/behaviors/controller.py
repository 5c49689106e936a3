"""The one entry point of the behavior layer: a :class:`Controller` per task and batch of robots.

``make_controller(task, n_robots, robot_ids, params, rng)`` loads the task's
compound-behavior definition (``nerd_herd_ros/config/behaviors/<file>.yaml``),
builds its behavior DAG for the robots and returns a controller whose
``step(obs) -> Command`` runs one control tick:

1. fold the observation into the robot-side state (position estimate,
   neighbour table, clock, counters);
2. evaluate the condition predicates;
3. evaluate the DAG; its root output becomes (v, w) through the common
   converter (or directly, for motor programs); the gripper closes on a puck
   in the throat when a behavior (pickup) says so and keeps a held puck until
   a behavior (drop) releases it;
4. schedule the radio broadcast of position and state byte.

Introspection after each step: :attr:`active_behavior` (per robot, the name
of the node whose output drives it), :attr:`conditions`, :attr:`events`
(for the learner), :attr:`home_distance` and :attr:`intruder_distance`.
The ``learned`` task runs the behavior each robot's learner chose with
:meth:`select` (indices into :data:`LEARNED_BEHAVIORS`).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from nerd_herd_ros.behaviors import conditions as cond
from nerd_herd_ros.behaviors import events as ev
from nerd_herd_ros.behaviors.base import Context
from nerd_herd_ros.behaviors.combine import ExternalNode
from nerd_herd_ros.behaviors.motion import GRIP_CLOSE, GRIP_RELEASE, Motion, to_command
from nerd_herd_ros.behaviors.params import BehaviorParams
from nerd_herd_ros.behaviors.spec import Definition, build_graph, load
from nerd_herd_ros.behaviors.state import RobotState
from nerd_herd_ros.contract import BEAM_THROAT, Command, Observation
from nerd_herd_ros.params import build, to_mapping

#: Task name -> shipped definition file (stem).
TASKS: dict[str, str] = {
    "safe_wander": "safe_wander",
    "follow": "follow",
    "disperse": "disperse",
    "aggregate": "aggregate",
    "home": "home",
    "flock": "flock",
    "surround": "surround",
    "herd": "herd",
    "forage": "forage",
    "dock": "dock",
    "learned": "learned",
}

#: The learned repertoire of section 8.2, in the column order of Tables 8.2 and 8.4
#: (the same order as ``nerd_herd_ros.learning.space.BEHAVIORS``).
LEARNED_BEHAVIORS: tuple[str, ...] = ("safe-wandering", "homing", "dispersion", "resting")


class Controller:
    """Runs one compound behavior for a batch of robots (one row each)."""

    def __init__(self, task: str, definition: Definition, robot_ids: np.ndarray, params: BehaviorParams,
                 rng: np.random.Generator) -> None:
        self.task = task
        self.definition = definition
        self.params = params
        self.rng = rng
        self.robot_ids = np.asarray(robot_ids, dtype=np.int64).reshape(-1)
        self.n = int(self.robot_ids.shape[0])
        self.state = RobotState(self.robot_ids, params, rng)
        self.graph = build_graph(definition, self.n)
        self.node_names: list[str] = list(self.graph.names)
        self._external = [node for node in self.graph.nodes if isinstance(node, ExternalNode)]
        n = self.n
        self._v = np.zeros(n)
        self._w = np.zeros(n)
        self._was_holding = np.zeros(n, dtype=bool)
        self._was_at_home = np.zeros(n, dtype=bool)  # at-home? of the last tick, where its command dropped a puck
        self.active_index = np.full(n, -1, dtype=np.int64)
        self._conditions: np.ndarray | None = np.zeros((n, len(cond.CONDITIONS)), dtype=bool)
        self.condition_values: Mapping[str, np.ndarray] = {}
        self.events = np.zeros((n, len(ev.EVENTS)), dtype=bool)
        self._home_distance: np.ndarray | None = np.full(n, np.nan)
        self._home_inputs: tuple[np.ndarray, np.ndarray] | None = None
        self._intruder_distance: np.ndarray | None = np.full(n, np.nan)
        self._near_before = np.zeros(n, dtype=bool)  # near-intruder? when last computed (its hysteresis)
        self.output: Motion = Motion.idle(n)
        self.ticks = 0

    # -- names ----------------------------------------------------------------------------------------
    condition_names: tuple[str, ...] = cond.CONDITIONS
    event_names: tuple[str, ...] = ev.EVENTS

    # -- per-tick introspection, computed on first access ------------------------------------------------
    @property
    def conditions(self) -> np.ndarray:
        """``(n, len(CONDITIONS))`` bool: the condition predicates of the last tick, in :data:`CONDITIONS` order."""
        if self._conditions is None:
            self._conditions = cond.as_matrix(self.condition_values)
        return self._conditions

    @property
    def home_distance(self) -> np.ndarray:
        """Estimated distance to p_home per robot in the last tick (``nan`` where the position is unknown)."""
        if self._home_distance is None:
            assert self._home_inputs is not None
            self._home_distance = cond.home_distance(*self._home_inputs, self.params)
        return self._home_distance

    @property
    def intruder_distance(self) -> np.ndarray:
        """Distance to the nearest known robot in the last tick (``inf`` none known, ``nan`` own position unknown)."""
        if self._intruder_distance is None:
            values = self.condition_values
            assert isinstance(values, cond.Conditions)
            self._intruder_distance = values.nearest_distance()
        return self._intruder_distance

    @property
    def learning_condition(self) -> np.ndarray:
        """``(n,)`` int: the condition of thesis section 8.2 from this tick's predicates, the row of Tables 8.1,
        8.2 and 8.4 (near-intruder?, have-puck?, at-home?, night-time? as bits, most significant first)."""
        from nerd_herd_ros.learning.space import condition_index

        v = self.condition_values
        return condition_index(v["near-intruder?"], v["have-puck?"], v["at-home?"], v["night-time?"])

    @property
    def active_behavior(self) -> list[str]:
        """Per robot, the name of the graph node whose output drove it in the last tick ('' before the first)."""
        return [self.node_names[k] if k >= 0 else "" for k in self.active_index]

    # -- learned task ---------------------------------------------------------------------------------
    def select(self, behaviors: np.ndarray | Sequence[int]) -> None:
        """Choose, per robot, the learned behavior to execute from the next tick (indices into
        :data:`LEARNED_BEHAVIORS`, or into the options of the definition's external node)."""
        if not self._external:
            raise ValueError(f"task {self.task!r} has no externally chosen behavior (only 'learned' has)")
        for node in self._external:
            node.set_choice(np.asarray(behaviors))

    # -- the control tick -----------------------------------------------------------------------------
    def step(self, obs: Observation) -> Command:
        st = self.state
        st.update(obs, self._v, self._w)
        assert st.sensors is not None
        before = self.condition_values.computed("near-intruder?") if isinstance(
            self.condition_values, cond.Conditions) else None
        if before is not None:
            self._near_before = before
        values = cond.evaluate(st, self.params, self._near_before)
        ctx = Context(state=st, sensors=st.sensors, nb=st.neighbors, conditions=values, rng=self.rng, v_last=self._v)
        out = self.graph.step(ctx)
        v, w = self._command(out)
        self._v, self._w = v, w
        grip = self._gripper(out)
        st.moving = (np.abs(v) > 1e-6) | (np.abs(w) > 1e-6)
        tx, packets = st.broadcast()
        holding = st.holding
        at_home = values["at-home?"]
        self.events = ev.detect(self._was_holding, holding, at_home, st.clock.woke_up, st.clock.fell_asleep,
                                released_at_home=self._was_at_home)
        self._was_holding = holding.copy()
        self._was_at_home = at_home.copy()
        self.output = out
        self.active_index = out.source.copy()
        self.condition_values = values
        self._conditions = None
        self._home_distance = None
        self._home_inputs = (st.xy.copy(), st.position_known)
        self._intruder_distance = None
        self.ticks += 1
        return Command(v=v.copy(), w=w.copy(), grip=grip, tx=tx, tx_packets=packets)

    def _command(self, out: Motion) -> tuple[np.ndarray, np.ndarray]:
        m = self.params.motion
        v_vec, w_vec = to_command(out.vec, self.state.heading, m)
        v = np.where(out.direct, out.v, np.where(out.active, v_vec, 0.0))
        w = np.where(out.direct, out.w, np.where(out.active, w_vec, 0.0))
        ok = np.isfinite(v) & np.isfinite(w)
        # np.minimum(np.maximum(...)) is np.clip without its Python overhead (the same values)
        v = np.minimum(np.maximum(np.where(ok, v, 0.0), -m.max_speed), m.max_speed)
        w = np.minimum(np.maximum(np.where(ok, w, 0.0), -m.max_turn_rate), m.max_turn_rate)
        return v, w

    def _gripper(self, out: Motion) -> np.ndarray:
        """Grip: close on a puck in the throat when a behavior says so, keep a held puck unless told to release."""
        s = self.state.sensors
        assert s is not None
        close = (out.grip == GRIP_CLOSE) & s.beam[:, BEAM_THROAT]
        keep = s.holding & (out.grip != GRIP_RELEASE)
        return close | keep

    def introspect(self) -> dict[str, Any]:
        """A snapshot of the last tick for logging and the ROS diagnostics."""
        c = self.state.counters
        return {
            "task": self.task,
            "active_behavior": self.active_behavior,
            "conditions": {name: self.conditions[:, k].tolist() for k, name in enumerate(self.condition_names)},
            "events": {name: self.events[:, k].tolist() for k, name in enumerate(self.event_names)},
            "home_distance": self.home_distance.tolist(),
            "intruder_distance": self.intruder_distance.tolist(),
            "rejected_packets": self.state.rejected_packets,
            "accepted_packets": self.state.accepted_packets,
            "nonfinite_fixes": c.nonfinite_fixes,
            "gated_fixes": c.gated_fixes,
            "nonfinite_ir": c.nonfinite_ir,
            "clock_faults": c.clock_faults,
            "fix_age": self.state.fix_age.tolist(),
        }


def make_controller(task: str, n_robots: int, robot_ids: Sequence[int] | np.ndarray | None = None,
                    params: BehaviorParams | Mapping[str, Any] | None = None,
                    rng: np.random.Generator | None = None,
                    definition: str | Path | None = None) -> Controller:
    """A controller for ``n_robots`` robots running ``task`` (one of :data:`TASKS`).

    Args:
        task: the task name; selects the shipped definition unless ``definition`` is given.
        n_robots: how many robots (rows) this controller runs.
        robot_ids: their radio ids (default ``0 .. n_robots-1``).
        params: a :class:`BehaviorParams` or a nested mapping validated into one.
        rng: the generator all of the controller's randomness draws from (required).
        definition: a shipped definition name or a YAML path overriding the task's.
    """
    if rng is None:
        raise ValueError("make_controller: pass rng, a numpy.random.Generator (all randomness is injected)")
    if definition is None:
        if task not in TASKS:
            raise ValueError(f"unknown task {task!r} (known: {', '.join(TASKS)})")
        definition = TASKS[task]
    if params is None:
        params = BehaviorParams()
    elif isinstance(params, BehaviorParams):
        build(BehaviorParams, to_mapping(params))  # parameters made or changed in code get the checks a file gets
    else:
        params = build(BehaviorParams, params)
    ids = np.arange(n_robots) if robot_ids is None else np.asarray(robot_ids, dtype=np.int64).reshape(-1)
    if ids.shape[0] != n_robots:
        raise ValueError(f"make_controller: {ids.shape[0]} robot ids for {n_robots} robots")
    return Controller(task, load(definition, params), ids, params, rng)
