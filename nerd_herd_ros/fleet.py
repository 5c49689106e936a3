"""The fleet configuration: which nodes to bring up, for how long, and what to record.

A fleet file is YAML with up to four sections::

    fleet:     FleetConfig fields (robots, task, duration, seed, mode, ...)
    world:     SimConfig overrides (arena, pucks, radio, ...)
    behavior:  BehaviorParams overrides for every behavior_node
    learner:   LearnerParams overrides for every learner_node

The installed default is ``config/fleet.yaml``; every ``fleet`` field is also a
``nerd_herd fleet`` flag.  This module is ROS-free; the runner that starts the
nodes is :mod:`nerd_herd_ros.ros.fleet`.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from nerd_herd_ros.behaviors.params import BehaviorParams
from nerd_herd_ros.learning.config import LearnerParams
from nerd_herd_ros.params import ConfigError, build, load_yaml, merge_overrides, param
from nerd_herd_ros.sim.config import SimConfig

TASKS = ("safe_wander", "follow", "disperse", "aggregate", "home", "flock", "surround", "herd", "forage", "dock",
         "learned")


@dataclass
class FleetConfig:
    robots: int = param(7, "Number of robots (one behavior_node each).", low=1, high=500)
    task: str = param("forage", "Task every behavior_node runs.", choices=TASKS)
    duration: float = param(180.0, "Simulated seconds to run.", low=0.1, high=1e7)
    seed: int = param(0, "Seed of the run: the world and every robot's streams derive from it.", low=0, high=2**62)
    mode: str = param("lockstep", "lockstep: the simulator waits for every robot's command each tick; "
                      "free: it runs at real_time_factor.", choices=("lockstep", "free"))
    real_time_factor: float = param(1.0, "free mode: simulated seconds per wall second.", low=0.01, high=10000.0)
    learners: str = param("auto", "Start a learner_node per robot: auto (only for task learned), yes, no.",
                          choices=("auto", "yes", "no"))
    learning_strategy: str = param("progress", "Learner strategy: q_learning, heterogeneous, progress.",
                                   choices=("q_learning", "heterogeneous", "progress"))
    processes: str = param("one", "one: every node in this process on one executor (cheapest); "
                           "multi: one OS process per node, as ros2 run / ros2 launch start them.",
                           choices=("one", "multi"))
    executor: str = param("events", "processes=one: rclpy executor, events (rclpy.experimental EventsExecutor, about "
                          "twice as fast) or single_threaded (the classic SingleThreadedExecutor).",
                          choices=("events", "single_threaded"))
    record: str = param("", "Record a bag into this directory ('' = do not record).")
    picture: str = param("", "Render the recorded run to this PNG ('' = no picture; needs record).")
    lockstep_timeout: float = param(2.0, "lockstep: longest wall wait for the robots' commands, s.", low=0.01,
                                    high=60.0)


@dataclass
class FleetFile:
    fleet: FleetConfig = field(default_factory=FleetConfig)
    world: dict[str, Any] = field(default_factory=dict)
    behavior: dict[str, Any] = field(default_factory=dict)
    learner: dict[str, Any] = field(default_factory=dict)

    def world_config(self) -> SimConfig:
        """The world with the fleet's robot count and seed applied."""
        world = merge_overrides(self.world, {"robots.count": self.fleet.robots, "seed": self.fleet.seed})
        return build(SimConfig, world)

    @property
    def with_learners(self) -> bool:
        f = self.fleet
        return f.learners == "yes" or (f.learners == "auto" and f.task == "learned")


def load_fleet(path: str | Path | None, overrides: dict[str, Any] | None = None) -> FleetFile:
    """Read a fleet file (``None``: the defaults) and apply ``fleet`` field overrides."""
    doc: Any = {} if path is None else (load_yaml(path) or {})
    if not isinstance(doc, dict):
        raise ConfigError(f"{path}: a fleet file is a mapping with fleet/world/behavior/learner sections")
    unknown = sorted(set(doc) - {"fleet", "world", "behavior", "learner"})
    if unknown:
        raise ConfigError(f"{unknown[0]}: unknown section (known: fleet, world, behavior, learner)")
    for section in ("world", "behavior", "learner"):
        if not isinstance(doc.get(section, {}) or {}, dict):
            raise ConfigError(f"{section}: expected a mapping")
    fleet_data = merge_overrides(doc.get("fleet") or {}, {k: v for k, v in (overrides or {}).items() if v is not None})
    out = FleetFile(
        fleet=build(FleetConfig, fleet_data, "fleet."),
        world=dict(doc.get("world") or {}),
        behavior=dict(doc.get("behavior") or {}),
        learner=dict(doc.get("learner") or {}),
    )
    # Validate every section now, so a bad value fails before any node starts.
    out.world_config()
    build(BehaviorParams, out.behavior, "behavior.")
    build(LearnerParams, out.learner, "learner.")
    if out.fleet.picture and not out.fleet.record:
        raise ConfigError("fleet.picture: rendering a picture needs fleet.record (the bag it is drawn from)")
    return out
