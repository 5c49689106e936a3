"""Parameters of the foraging learner (thesis chapter 8 and Appendix A).

The thesis gives the *signs* of every reinforcement constant (section 8.3:
``p, gd, gw > 0``, ``bd, bw < 0``, ``m > 0``, ``n < 0`` for R_I, ``n > 0``,
``f < 0`` for R_H) and the weighting ``R = u R_E + v R_I + w R_H`` with
``u, v, w >= 0`` and ``u + v + w = 1``, but no magnitudes, no estimator period
or patience and no Q-learning constants.  It does fix the table's range
indirectly: Table 8.2 initialises every entry "to the average of the minimum
and maximum A(c, b) value", i.e. 50, and every row of the learned Table 8.4
peaks at exactly 100, so A is read as bounded to ``[0, 100]``.

Every magnitude below is therefore a reproducer's choice, documented in its
description.  Their scale is set against that range: with the default equal
weights (1/3 each) one puck delivered home moves an entry by 20, one second of
progress by 1, so a few deliveries or a few tens of seconds of consistent
progress separate a behavior from the initial 50.  The thesis reports that
different weights "did not result in faster or more stable learning".
"""

from __future__ import annotations

from dataclasses import dataclass, field

from nerd_herd_ros.params import ConfigError, param

STRATEGIES: tuple[str, ...] = ("q_learning", "heterogeneous", "progress")


@dataclass
class EventRewardParams:
    """Magnitudes of the heterogeneous reward function R_E (section 8.3)."""

    grasped_puck: float = param(30.0, "p: reinforcement for E_p grasped-puck (> 0).", low=0.0, high=1e6)
    dropped_puck_at_home: float = param(
        60.0, "gd: reinforcement for E_gd dropped-puck-at-home, the top-level goal (> 0).", low=0.0, high=1e6
    )
    woke_up_at_home: float = param(30.0, "gw: reinforcement for E_gw woke-up-at-home (> 0).", low=0.0, high=1e6)
    dropped_puck_away: float = param(
        -60.0, "bd: reinforcement for E_bd dropped-puck-away-from-home (< 0).", low=-1e6, high=0.0
    )
    woke_up_away: float = param(-30.0, "bw: reinforcement for E_bw woke-up-away-from-home (< 0).", low=-1e6, high=0.0)

    def validate(self, prefix: str) -> None:
        for name in ("grasped_puck", "dropped_puck_at_home", "woke_up_at_home"):
            if not getattr(self, name) > 0:
                raise ConfigError(f"{prefix}{name}: must be > 0 (a positive event, thesis section 8.3)")
        for name in ("dropped_puck_away", "woke_up_away"):
            if not getattr(self, name) < 0:
                raise ConfigError(f"{prefix}{name}: must be < 0 (a negative event, thesis section 8.3)")


@dataclass
class ProgressParams:
    """The progress estimators R_I (intruder) and R_H (homing) of section 8.3."""

    period: float = param(
        1.0,
        "Seconds between progress evaluations; each compares the distance now with the one a period ago "
        "(1 s matches the 1 Hz radio that supplies positions and neighbours).",
        low=0.01,
        high=600.0,
    )
    min_change: float = param(
        0.03,
        "Distance changes smaller than this (metres) count as status quo, filtering position noise.",
        low=0.0,
        high=100.0,
    )
    intruder_progress: float = param(
        3.0, "m: R_I reinforcement when the distance to the intruder increased (> 0).", low=0.0, high=1e6
    )
    intruder_no_progress: float = param(-3.0, "n: R_I reinforcement when it did not (< 0).", low=-1e6, high=0.0)
    intruder_patience: float = param(
        5.0,
        "Seconds without progress away from the intruder after which the behavior is terminated "
        "(the thesis's intruder-threshold, as a time).",
        low=0.0,
        high=3600.0,
    )
    homing_nearer: float = param(
        3.0, "n (of R_H): reinforcement when nearer to home while carrying a puck (> 0).", low=0.0, high=1e6
    )
    homing_farther: float = param(
        -3.0, "f: R_H reinforcement when farther from home (< 0); status quo gives 0.", low=-1e6, high=0.0
    )
    homing_patience: float = param(
        5.0,
        "Seconds without getting nearer home after which the behavior is terminated "
        "(the thesis's homing-threshold, as a time).",
        low=0.0,
        high=3600.0,
    )

    def validate(self, prefix: str) -> None:
        for name in ("intruder_progress", "homing_nearer"):
            if not getattr(self, name) > 0:
                raise ConfigError(f"{prefix}{name}: must be > 0 (thesis section 8.3)")
        for name in ("intruder_no_progress", "homing_farther"):
            if not getattr(self, name) < 0:
                raise ConfigError(f"{prefix}{name}: must be < 0 (thesis section 8.3)")
        for name in ("intruder_patience", "homing_patience"):
            if getattr(self, name) < self.period:
                raise ConfigError(f"{prefix}{name}: must be at least one evaluation period ({self.period} s)")


@dataclass
class QLearningParams:
    """The one-step Q-learning baseline (Appendix A, section 8.5 strategy 1)."""

    learning_rate: float = param(
        0.2, "beta: Q-learning rate; 1 forgets all history and oscillates (Appendix A).", low=0.0, high=1.0
    )
    discount: float = param(0.9, "gamma: discount of the next condition's value per behavior step.", low=0.0, high=1.0)
    reward: float = param(
        1.0,
        "Impulse reward for dropping a puck at home, the only reinforcement Q-learning gets (> 0).",
        low=0.0,
        high=1e6,
    )
    initial_value: float = param(0.0, "Initial Q(c, b) for every pair.", low=-1e6, high=1e6)
    epsilon: float = param(
        0.1,
        "Epsilon-greedy exploration: probability of a uniformly random behavior once every behavior of the "
        "condition has been tried (Appendix A: random actions must be added when Q starts at 0).",
        low=0.0,
        high=1.0,
    )
    untried_first: bool = param(
        True, "Try every behavior of a condition once before exploiting (the same rule the other strategies use)."
    )

    def validate(self, prefix: str) -> None:
        if not self.reward > 0:
            raise ConfigError(f"{prefix}reward: must be > 0")
        if not self.learning_rate > 0:
            raise ConfigError(f"{prefix}learning_rate: must be > 0 (0 never learns)")


@dataclass
class LearnerParams:
    """Everything that configures :class:`nerd_herd_ros.learning.Learner`."""

    strategy: str = param(
        "progress",
        "Reinforcement strategy: q_learning (impulse reward at home, Appendix A), heterogeneous (R_E summed "
        "into A) or progress (R_E plus the progress estimators R_I and R_H).",
        choices=STRATEGIES,
    )
    reward_values: str = param(
        "real",
        "real: R_E, R_I and R_H deliver their configured magnitudes; binary: only their signs "
        "(+1 or -1), the thesis's 'binary-valued' variant (Q-learning's impulse is q_learning.reward either way).",
        choices=("real", "binary"),
    )
    weight_events: float = param(1.0 / 3.0, "u: weight of R_E; u + v + w must be 1.", low=0.0, high=1.0)
    weight_intruder: float = param(1.0 / 3.0, "v: weight of the intruder estimator R_I.", low=0.0, high=1.0)
    weight_homing: float = param(1.0 / 3.0, "w: weight of the homing estimator R_H.", low=0.0, high=1.0)
    value_min: float = param(
        0.0, "Lower bound of A(c, b) (Table 8.2: initial value = mean of the bounds).", low=-1e6, high=1e6
    )
    value_max: float = param(100.0, "Upper bound of A(c, b) (Table 8.4 rows peak at 100).", low=-1e6, high=1e6)
    clip_values: bool = param(True, "Keep A(c, b) within [value_min, value_max] while summing.")
    credit: str = param(
        "pair",
        "Which pairs an event's reinforcement (R_E) is delivered to in the summation strategies. pair: only "
        "the condition the running behavior was last selected in. run: every condition the running behavior "
        "has executed in since it was started (a condition change that selects the same behavior again "
        "continues it) within the last credit_window seconds; a switch to another behavior, a progress "
        "estimator's termination or a day/night change of the clock starts a new run. Q-learning always credits "
        "the pair (its update bootstraps).",
        choices=("pair", "run"),
    )
    credit_window: float = param(
        60.0,
        "Seconds back over which run credit reaches (credit=run): a condition the run left longer ago than "
        "this gets nothing.",
        low=0.0,
        high=1e6,
    )
    home_changes: str = param(
        "arrival",
        "Which at-home? changes are events. arrival: a carrying robot reaching home is not an event by "
        "itself -- the drop reflex that follows it is, so E_gd/E_bd reach the pair that carried the puck home "
        "(section 8.2: 'as soon as a robot reaches the home region, it drops the puck'; section 7.2.2's "
        "fortuitous reward). event: every at-home? change ends the running behavior. never (ablation): an "
        "at-home? change alone never ends a behavior; its reinforcement goes to the condition it was selected in.",
        choices=("event", "arrival", "never"),
    )
    intruder_changes: str = param(
        "event",
        "Ablation: event: a near-intruder? change ends the running behavior (section 8.4's example of an "
        "external event, 'a robot gets in the way of another'); never: it does not, and R_I follows the "
        "current condition.",
        choices=("event", "never"),
    )
    final_evaluation: bool = param(
        False,
        "Ablation: when an event ends a behavior, the progress estimators also evaluate the partial period "
        "since their last evaluation (status-quo band scaled by the elapsed share of a period) and deliver it "
        "with the event's R_E; otherwise the partial period is dropped.",
    )
    events: EventRewardParams = field(default_factory=EventRewardParams)
    progress: ProgressParams = field(default_factory=ProgressParams)
    q_learning: QLearningParams = field(default_factory=QLearningParams)

    @property
    def initial_value(self) -> float:
        """Table 8.2: every A(c, b) starts at the average of its minimum and maximum."""
        return 0.5 * (self.value_min + self.value_max)

    def validate(self, prefix: str) -> None:
        total = self.weight_events + self.weight_intruder + self.weight_homing
        if abs(total - 1.0) > 1e-6:
            raise ConfigError(f"{prefix}weight_events: u + v + w must be 1 (thesis section 8.3), got {total:.6g}")
        if not self.value_min < self.value_max:
            raise ConfigError(f"{prefix}value_min: must be below value_max")
        self.events.validate(prefix + "events.")
        self.progress.validate(prefix + "progress.")
        self.q_learning.validate(prefix + "q_learning.")
