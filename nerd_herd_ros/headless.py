"""A fleet in one process without ROS: the simulator and one batch controller for every robot.

The same core code the ROS nodes run (``Simulator`` and ``Controller``), in a
plain loop ``obs = sim.step(controller.step(obs))``; used by ``nerd_herd demo
--headless`` and as the reference the DDS runs are compared with.  The
``learned`` task also runs one :class:`~nerd_herd_ros.learning.Learner` row per
robot (what the learner nodes do over ROS), selecting each robot's behavior.
"""

from __future__ import annotations

import math
import numbers
import sys
import time
from collections import Counter
from dataclasses import dataclass, field

from nerd_herd_ros import rng as rngmod
from nerd_herd_ros.behaviors.controller import make_controller
from nerd_herd_ros.behaviors.params import BehaviorParams
from nerd_herd_ros.learning import Learner, LearnerParams
from nerd_herd_ros.sim.config import SimConfig
from nerd_herd_ros.sim.simulator import GroundTruth, Simulator


@dataclass
class HeadlessResult:
    sim_time: float
    wall_time: float
    ground_truth: GroundTruth
    behavior_time: dict[str, float] = field(default_factory=dict)
    trajectory: list[GroundTruth] = field(default_factory=list)
    learner: Learner | None = None  #: the learners of the ``learned`` task, after the run

    def text(self) -> str:
        gt = self.ground_truth
        rtf = self.sim_time / self.wall_time if self.wall_time > 0 else 0.0
        lines = [f"simulated {self.sim_time:.1f} s in {self.wall_time:.1f} s wall ({rtf:.1f}x), headless",
                 f"pucks delivered: {int(gt.delivered.sum())} (in the home region now: {int(gt.puck_in_home.sum())})",
                 f"robot-robot collisions: {gt.robot_collisions}"]
        if self.learner is not None:
            pc = self.learner.percent_correct()
            lines.append(f"learned ({self.learner.strategy}): {pc.mean():.1f} % of Table 8.1 on average "
                         f"(robots: {', '.join(f'{v:.0f}' for v in pc)} %)")
        return "\n".join(lines + behavior_time_lines(self.behavior_time))


def behavior_time_lines(behavior_time: dict[str, float]) -> list[str]:
    """The "time per behavior" table of a run summary (headless or over DDS); none if no time was counted."""
    total = sum(behavior_time.values())
    if total <= 0:
        return []
    width = max(18, *(len(name) for name in behavior_time))
    return ["time per behavior (robot-seconds):"] + [
        f"  {name or '(none)':<{width}} {t:8.1f} s  {100 * t / total:5.1f} %"
        for name, t in sorted(behavior_time.items(), key=lambda kv: -kv[1])]


def run_headless(world: SimConfig, task: str, duration: float, behavior: BehaviorParams | None = None,
                 progress: bool = False, record_every: float = 0.0,
                 learner: LearnerParams | None = None) -> HeadlessResult:
    """Run ``task`` on every robot of ``world`` for ``duration`` simulated seconds.

    ``record_every > 0`` keeps a ground-truth snapshot at that period (for pictures).  For the
    ``learned`` task a learner per robot (``learner``, default :class:`LearnerParams` ``()``)
    selects the behaviors, as learner_node does over ROS.
    """
    for name, value in (("duration", duration), ("record_every", record_every)):
        if isinstance(value, bool) or not isinstance(value, numbers.Real) or not 0 <= value < math.inf:
            raise ValueError(f"run_headless: {name} must be a finite number of seconds >= 0, got {value!r}")
    sim = Simulator(world)
    obs = sim.reset(world.seed)
    streams = rngmod.streams(world.seed)
    ctrl = make_controller(task, sim.n, params=behavior, rng=streams["controllers"])
    learners = Learner(sim.n, learner, streams["learners"]) if task == "learned" else None
    ticks = int(round(duration / sim.dt))
    every = max(1, int(round(record_every / sim.dt))) if record_every > 0 else 0
    counts: Counter[str] = Counter()
    frames: list[GroundTruth] = [sim.ground_truth()] if every else []
    start = time.monotonic()
    for k in range(ticks):
        cmd = ctrl.step(obs)  # executes the behaviors selected last tick
        if learners is not None:
            ctrl.select(learners.observe(obs.t, ctrl.learning_condition, ctrl.events, ctrl.intruder_distance,
                                         ctrl.home_distance))
        obs = sim.step(cmd)
        counts.update(ctrl.active_behavior)
        if every and (k + 1) % every == 0:
            frames.append(sim.ground_truth())
        if progress and k % 50 == 0:
            frac = (k + 1) / ticks
            sys.stderr.write(f"\r[{'#' * int(30 * frac):<30}] {sim.t:7.1f}/{duration:.0f} s sim ")
            sys.stderr.flush()
    if progress:
        sys.stderr.write("\n")
    return HeadlessResult(sim_time=sim.t, wall_time=time.monotonic() - start, ground_truth=sim.ground_truth(),
                          behavior_time={name: c * sim.dt for name, c in counts.items()}, trajectory=frames,
                          learner=learners)
