"""Learning to forage (thesis chapters 7 and 8, Appendix A), ROS-free.

The pieces, by module:

* :mod:`.space` -- conditions (16, bit order of Table 8.1), behaviors (4),
  event columns, :func:`condition_index`, :func:`make_events`.
* :mod:`.config` -- :class:`LearnerParams` (declared with
  :func:`nerd_herd_ros.params.param`, so a ROS node can expose them).
* :mod:`.rewards` -- R_E, the Q-learning impulse reward, R_I, R_H.
* :mod:`.progress` -- the progress estimators' per-robot state.
* :mod:`.strategies` -- q_learning, heterogeneous, progress.
* :mod:`.learner` -- :class:`Learner`, the section 8.4 control algorithm.
* :mod:`.policy` -- Table 8.1 and the percent of the correct policy.
* :mod:`.persistence` -- atomic save / checked load of one robot's table.

Typical use (the behavior layer, every tick)::

    learner = Learner(n_robots, LearnerParams(strategy="progress"), rng)
    c = condition_index(near_intruder, have_puck, at_home, night_time)
    ev = make_events(grasped, dropped, woke_up, fell_asleep, at_home)
    behavior = learner.observe(t, c, ev, intruder_distance, home_distance)
"""

from .config import (
    STRATEGIES,
    EventRewardParams,
    LearnerParams,
    ProgressParams,
    QLearningParams,
)
from .learner import Learner, RobotSnapshot, StepReport
from .persistence import (
    CorruptLearnerFile,
    IncompatibleLearnerFile,
    LearnerFileError,
    ShapeMismatch,
    StrategyMismatch,
    VersionMismatch,
    load_robot,
    quarantine,
    restore_or_quarantine,
    save_robot,
)
from .policy import OPTIMAL_POLICY, TABLE_8_1, percent_correct, top_ranked
from .space import (
    BEHAVIORS,
    CONDITION_PREDICATES,
    EVENTS,
    N_BEHAVIORS,
    N_CONDITIONS,
    N_EVENTS,
    condition_index,
    condition_label,
    make_events,
)

__all__ = [
    "BEHAVIORS",
    "CONDITION_PREDICATES",
    "EVENTS",
    "N_BEHAVIORS",
    "N_CONDITIONS",
    "N_EVENTS",
    "OPTIMAL_POLICY",
    "STRATEGIES",
    "TABLE_8_1",
    "CorruptLearnerFile",
    "EventRewardParams",
    "IncompatibleLearnerFile",
    "Learner",
    "LearnerFileError",
    "LearnerParams",
    "ProgressParams",
    "QLearningParams",
    "RobotSnapshot",
    "ShapeMismatch",
    "StepReport",
    "StrategyMismatch",
    "VersionMismatch",
    "condition_index",
    "condition_label",
    "load_robot",
    "make_events",
    "percent_correct",
    "quarantine",
    "restore_or_quarantine",
    "save_robot",
    "top_ranked",
]
