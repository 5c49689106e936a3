"""The behavior layer (thesis chapters 4 and 5, section 8.2): ROS-free, vectorised over robots.

Public API:

* :func:`make_controller` / :class:`Controller` -- the entry point
  (``step(obs) -> Command`` plus introspection);
* :class:`BehaviorParams` -- every threshold, documented with its thesis meaning;
* :class:`RobotState` -- what the controllers know (estimates, neighbours, clock, counters);
* the operators N, C, C_g (:mod:`~nerd_herd_ros.behaviors.operators`);
* the basic and utility behaviors (:data:`BEHAVIORS`) and conditions (:data:`CONDITIONS`);
* compound-behavior definitions (:func:`load_definition`, YAML files shipped in
  ``nerd_herd_ros/config/behaviors``).
"""

from nerd_herd_ros.behaviors.conditions import CONDITIONS
from nerd_herd_ros.behaviors.controller import LEARNED_BEHAVIORS, TASKS, Controller, make_controller
from nerd_herd_ros.behaviors.events import EVENTS
from nerd_herd_ros.behaviors.motion import Motion, to_command
from nerd_herd_ros.behaviors.operators import (
    STATE_MOVING,
    Neighbors,
    global_centroid,
    local_centroid,
    nearest,
    neighborhood,
)
from nerd_herd_ros.behaviors.params import BehaviorParams
from nerd_herd_ros.behaviors.registry import BASIC, BEHAVIORS
from nerd_herd_ros.behaviors.spec import Definition, DefinitionError, compile_definition, shipped_names
from nerd_herd_ros.behaviors.spec import load as load_definition
from nerd_herd_ros.behaviors.state import RobotState

__all__ = [
    "BASIC",
    "BEHAVIORS",
    "CONDITIONS",
    "EVENTS",
    "LEARNED_BEHAVIORS",
    "STATE_MOVING",
    "TASKS",
    "BehaviorParams",
    "Controller",
    "Definition",
    "DefinitionError",
    "Motion",
    "Neighbors",
    "RobotState",
    "compile_definition",
    "global_centroid",
    "load_definition",
    "local_centroid",
    "make_controller",
    "nearest",
    "neighborhood",
    "shipped_names",
    "to_command",
]
