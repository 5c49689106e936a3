"""The event-driven learning controller of thesis section 8.4, for ``n`` robots at once.

Per tick the behavior layer calls :meth:`Learner.observe` with every robot's
condition, the events of this tick and two distances, and executes the
behavior it returns.  One :class:`Learner` holds one independent table per
robot (the thesis's robots "are learning independently"), so the same class
serves one robot in the learner ROS node (``n == 1``) and a whole batch.

The control algorithm, per robot:

1. An *event* is any of: a change of the condition (section 7.1.2: "the only
   events relevant to the agent are those that change the truth value of the
   predicates ... Those events are used to trigger and terminate behaviors";
   the footnote in 7.2.1 defines an event as "a change in the conditions"),
   a reported learning event (grasp, drop, waking up, falling asleep), or a
   progress estimator's termination (``progress`` strategy only).
2. On an event the reinforcement due is delivered to the pair that was
   running -- the condition the behavior was selected in and that behavior,
   i.e. the pair whose execution led to the event (a grasp credits
   ``(0000, safe-wandering)``, not the new have-puck condition) -- the behavior
   is terminated, and one is selected for the *new* condition: an untried
   one if any, otherwise the best (see :mod:`.strategies`).

   With ``credit="run"`` (an option of the summation strategies) the
   reinforcement of an event (R_E) reaches every condition the running
   behavior has executed in since it started, not only the last one.  The
   thesis's robots execute one behavior until another is selected: when a
   condition change selects the same behavior again, it has in fact kept
   running, and the event it finally brings about (a puck found after
   wandering out of home and past another robot) is the outcome of all of
   that execution.  Crediting only the last condition leaves the conditions
   that a behavior merely passes through -- at home by day, carrying a puck
   into home, homing by night before resting -- without any reinforcement at
   all, their rows tied at the initial value for ever.  A run ends when a
   different behavior is selected, a progress estimator terminates it, or
   the clock changes between day and night (a new phase of the task), and
   reaches back at most
   ``credit_window`` seconds.  This is a reproducer's reading of "the
   current condition-behavior pair" (section 8.4), which the thesis does not
   define for a behavior that spans several conditions.
   A carrying robot's arrival at home is not an event by itself
   (``home_changes="arrival"``, the default): the drop reflex fires on the
   next tick and its E_gd (or E_bd) is credited to the pair that carried the
   puck home (section 8.2: "as soon as a robot reaches the home region, it
   drops the puck"; the fortuitous reward of section 7.2.2 goes to the
   behavior that was carrying).  ``"event"`` makes the arrival an event too
   (the drop then rewards whatever was selected for that one tick); the
   ablations ``home_changes="never"`` (no at-home? change alone ends a
   behavior; reinforcement goes to the condition it was selected in),
   ``intruder_changes="never"`` and ``final_evaluation`` (the estimators
   also evaluate the partial period an event cuts short) are off by
   default: none reaches Table 8.3's 2/3 in the learning experiment (see the
   README's readings table).
3. Between events, the progress estimators deliver their reinforcement to
   the running pair every evaluation period without terminating it, until
   their patience runs out ("updated asynchronously by any received learning
   signal").  On a tick with an event the partial period is dropped: the
   estimators restart with the new behavior.

"Tried" means selected at least once in that condition, however briefly it
then ran.  Events reported on a robot's first tick (nothing running yet)
credit nothing.  ``visits`` counts ticks spent in each condition.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np

from nerd_herd_ros.params import build, to_mapping

from .config import LearnerParams
from .policy import percent_correct, top_ranked
from .progress import ProgressEstimators
from .space import (
    AT_HOME,
    E_BW,
    E_GW,
    E_SLEEP,
    HAVE_PUCK,
    N_BEHAVIORS,
    N_CONDITIONS,
    NEAR_INTRUDER,
    check_conditions,
    check_events,
)
from .strategies import Strategy, make_strategy


@dataclass
class StepReport:
    """What happened in the last :meth:`Learner.observe` (``(n,)`` arrays)."""

    reward: np.ndarray  #: total reinforcement delivered this tick (events + progress), weighted
    terminated: np.ndarray  #: an event ended the running behavior
    by_estimator: np.ndarray  #: ... and a progress estimator raised it
    started: np.ndarray  #: a behavior was selected (after an event, or on the first tick)


@dataclass
class RobotSnapshot:
    """One robot's learned state: enough to continue learning after a restart."""

    strategy: str
    table: np.ndarray  #: (16, 4) float, A(c, b) or Q(c, b)
    selections: np.ndarray  #: (16, 4) int, times each behavior was selected per condition
    visits: np.ndarray  #: (16,) int, ticks spent in each condition

    @property
    def tried(self) -> np.ndarray:
        return self.selections > 0


def _distances(name: str, value: object, n: int) -> np.ndarray:
    try:
        arr = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{name}: expected numbers, got {value!r}") from exc
    if arr.shape != (n,):
        raise ValueError(f"{name}: expected shape ({n},), got {arr.shape}")
    bad = np.flatnonzero(arr < 0)
    if bad.size:
        raise ValueError(f"{name}: robot {int(bad[0])} has a negative distance {arr[bad[0]]}")
    return arr


class Learner:
    """Behavior-selection learner for ``n_robots`` robots.

    Args:
        n_robots: number of robots (rows of every array).
        params: configuration; defaults to :class:`LearnerParams` ``()``.  It is
            re-validated (types, ranges, thesis sign constraints).
        rng: the generator Q-learning explores with; the summation strategies
            use no randomness and accept ``None``.
        strategy: if given, overrides ``params.strategy``.
    """

    def __init__(
        self,
        n_robots: int,
        params: LearnerParams | None = None,
        rng: np.random.Generator | None = None,
        *,
        strategy: str | None = None,
    ) -> None:
        if isinstance(n_robots, bool) or not isinstance(n_robots, (int, np.integer)) or n_robots < 0:
            raise ValueError(f"n_robots: expected a non-negative integer, got {n_robots!r}")
        params = LearnerParams() if params is None else params
        if strategy is not None:
            params = dataclasses.replace(params, strategy=strategy)
        self._params: LearnerParams = build(LearnerParams, to_mapping(params))
        self._strategy: Strategy = make_strategy(self._params, rng)
        n = int(n_robots)
        self._n = n
        self._table = self._strategy.initial_table(n)
        self._selections = np.zeros((n, N_CONDITIONS, N_BEHAVIORS), dtype=np.int64)
        self._visits = np.zeros((n, N_CONDITIONS), dtype=np.int64)
        self._behavior = np.full(n, -1, dtype=np.int64)
        self._condition = np.full(n, -1, dtype=np.int64)
        self._progress = ProgressEstimators(n, self._params.progress, self._params.reward_values)
        # credit="run": when the running behavior last executed in each condition (nan: not in this run)
        self._run_credit = self._params.credit == "run" and not self._strategy.bootstraps
        self._run_seen = np.full((n, N_CONDITIONS), np.nan)
        self._t: float | None = None
        zeros = np.zeros(n, dtype=bool)
        self.last = StepReport(np.zeros(n), zeros.copy(), zeros.copy(), zeros.copy())

    # ------------------------------------------------------------------ state

    @property
    def n(self) -> int:
        return self._n

    @property
    def params(self) -> LearnerParams:
        return self._params

    @property
    def strategy(self) -> str:
        return self._strategy.name

    @property
    def behaviors(self) -> np.ndarray:
        """``(n,)`` the running behavior per robot (-1 before the first tick)."""
        return self._behavior.copy()

    @property
    def active_conditions(self) -> np.ndarray:
        """``(n,)`` the condition each running behavior was selected in (-1 before the first tick)."""
        return self._condition.copy()

    def table(self) -> np.ndarray:
        """``(n, 16, 4)`` copy of A(c, b) (or Q(c, b) for q_learning)."""
        return self._table.copy()

    def selections(self) -> np.ndarray:
        """``(n, 16, 4)`` times each behavior has been selected in each condition."""
        return self._selections.copy()

    def tried(self) -> np.ndarray:
        """``(n, 16, 4)`` bool: the behavior has been tried in the condition."""
        return self._selections > 0

    def visits(self) -> np.ndarray:
        """``(n, 16)`` ticks spent in each condition."""
        return self._visits.copy()

    def policy(self) -> np.ndarray:
        """``(n, 16)`` strict top-ranked behavior per condition, -1 where tied."""
        return top_ranked(self._table)

    def percent_correct(self, visited_only: bool = False) -> np.ndarray:
        """``(n,)`` percent of Table 8.1 learned, over all 16 conditions or the visited ones."""
        return percent_correct(self._table, self._visits > 0 if visited_only else None)

    # ------------------------------------------------------------------- step

    def observe(
        self,
        t: float,
        conditions: np.ndarray,
        events: np.ndarray,
        intruder_distance: np.ndarray,
        home_distance: np.ndarray,
    ) -> np.ndarray:
        """Process one tick and return the behavior ``(n,)`` int each robot is to execute.

        Args:
            t: time of this tick in seconds; never decreasing between calls.
            conditions: ``(n,)`` condition indices (:func:`.space.condition_index`).
            events: ``(n, N_EVENTS)`` bool, what happened since the previous
                tick (:data:`.space.EVENTS`, :func:`.space.make_events`).
            intruder_distance: ``(n,)`` metres to the nearest intruder as the
                robot estimates it; ``nan`` or ``inf`` when there is none or no
                estimate.
            home_distance: ``(n,)`` metres to home as the robot estimates it;
                ``nan`` without a position estimate.
        """
        if isinstance(t, bool) or not isinstance(t, (int, float, np.integer, np.floating)) or not math.isfinite(t):
            raise ValueError(f"t: expected a finite time in seconds, got {t!r}")
        t = float(t)
        if self._t is not None and t < self._t:
            raise ValueError(f"t: time went backwards ({t} after {self._t})")
        n = self._n
        c = check_conditions(conditions, n)
        ev = check_events(events, n)
        d_i = _distances("intruder_distance", intruder_distance, n)
        d_h = _distances("home_distance", home_distance, n)

        reward = np.zeros(n)
        running = self._behavior >= 0
        changed = self._condition_events(running, c)
        happened = running & ev.any(axis=1)

        by_estimator = np.zeros(n, dtype=bool)
        if self._strategy.uses_progress:
            steady = running & ~changed & ~happened
            # steady: no event; c differs from the running condition only in bits that are not events
            step = self._progress.step(t, steady, c, d_i, d_h)
            p = self._params
            r_progress = p.weight_intruder * step.intruder + p.weight_homing * step.homing
            signal = np.flatnonzero(steady & ((step.intruder != 0) | (step.homing != 0)))
            if signal.size:
                self._strategy.reinforce(
                    self._table, signal, self._condition[signal], self._behavior[signal], r_progress[signal],
                    c[signal]
                )
                reward[signal] += r_progress[signal]
            by_estimator = steady & step.terminate
            if p.final_evaluation:
                fi, fh = self._progress.final(t, running & (changed | happened), self._condition, d_i, d_h)
                r_final = p.weight_intruder * fi + p.weight_homing * fh

        terminated = changed | happened | by_estimator
        rows = np.flatnonzero(terminated)
        if rows.size:
            r_event = self._strategy.event_reward(ev[rows])
            if self._strategy.uses_progress and self._params.final_evaluation:
                r_event = r_event + r_final[rows]
            if self._run_credit:
                self._credit_run(t, rows, r_event, c)
            else:
                self._strategy.reinforce(
                    self._table, rows, self._condition[rows], self._behavior[rows], r_event, c[rows]
                )
            reward[rows] += r_event

        started = terminated | ~running
        sel = np.flatnonzero(started)
        if sel.size:
            previous = self._behavior[sel]
            choice = self._strategy.select(self._table, self._selections, sel, c[sel])
            self._behavior[sel] = choice
            self._condition[sel] = c[sel]
            self._selections[sel, c[sel], choice] += 1
            self._progress.restart(started, t, d_i, d_h)
            if self._run_credit:
                clock = ev[sel][:, [E_GW, E_BW, E_SLEEP]].any(axis=1)
                new_run = sel[(choice != previous) | clock | by_estimator[sel]]
                self._run_seen[new_run] = np.nan
                self._run_seen[sel, c[sel]] = t

        self._visits[np.arange(n), c] += 1
        self._t = t
        self.last = StepReport(reward=reward, terminated=terminated, by_estimator=by_estimator, started=started)
        return self._behavior.copy()

    def _condition_events(self, running: np.ndarray, c: np.ndarray) -> np.ndarray:
        """``(n,)`` bool: a condition change ends the running behavior (``home_changes``, ``intruder_changes``)."""
        p = self._params
        diff = np.where(running, c ^ self._condition, 0)
        if p.home_changes == "event" and p.intruder_changes == "event":
            return diff != 0
        mask = N_CONDITIONS - 1
        if p.home_changes == "never":
            mask &= ~AT_HOME
        if p.intruder_changes == "never":
            mask &= ~NEAR_INTRUDER
        changed = (diff & mask) != 0
        if p.home_changes == "arrival":  # carrying into home: the drop reflex one tick later is the event
            carrying_home = AT_HOME | HAVE_PUCK
            changed &= ~((diff == AT_HOME) & ((c & carrying_home) == carrying_home))
        return changed

    def _credit_run(self, t: float, rows: np.ndarray, reward: np.ndarray, conditions: np.ndarray) -> None:
        """Deliver ``reward`` ``(k,)`` to every recent condition of each robot's running behavior."""
        self._run_seen[rows, self._condition[rows]] = t  # the condition it ran in until now
        k, cond = np.nonzero(t - self._run_seen[rows] <= self._params.credit_window)
        robots = rows[k]
        self._strategy.reinforce(
            self._table, robots, cond, self._behavior[robots], reward[k], conditions[robots]
        )

    # ------------------------------------------------------------ persistence

    def _check_robot(self, robot: int) -> int:
        if isinstance(robot, bool) or not isinstance(robot, (int, np.integer)) or not 0 <= robot < self._n:
            raise ValueError(f"robot: expected an index in 0..{self._n - 1}, got {robot!r}")
        return int(robot)

    def snapshot(self, robot: int) -> RobotSnapshot:
        """Copy of one robot's learned state."""
        i = self._check_robot(robot)
        return RobotSnapshot(
            strategy=self.strategy,
            table=self._table[i].copy(),
            selections=self._selections[i].copy(),
            visits=self._visits[i].copy(),
        )

    def restore(self, robot: int, snap: RobotSnapshot) -> None:
        """Replace one robot's learned state; its next tick selects a behavior afresh.

        Raises ``ValueError`` if the snapshot belongs to another strategy, has
        the wrong shapes or holds values this learner's configuration forbids.
        """
        i = self._check_robot(robot)
        if snap.strategy != self.strategy:
            raise ValueError(f"snapshot is for strategy {snap.strategy!r}, this learner runs {self.strategy!r}")
        table = np.asarray(snap.table, dtype=np.float64)
        selections = np.asarray(snap.selections)
        visits = np.asarray(snap.visits)
        if table.shape != (N_CONDITIONS, N_BEHAVIORS) or selections.shape != table.shape:
            raise ValueError(f"snapshot table/selections must be ({N_CONDITIONS}, {N_BEHAVIORS})")
        if visits.shape != (N_CONDITIONS,):
            raise ValueError(f"snapshot visits must be ({N_CONDITIONS},), got {visits.shape}")
        if not np.isfinite(table).all():
            raise ValueError("snapshot table contains nan or infinite values")
        for name, arr in (("selections", selections), ("visits", visits)):
            if not np.issubdtype(arr.dtype, np.integer) or (arr < 0).any():
                raise ValueError(f"snapshot {name} must be non-negative integers")
        p = self._params
        if self.strategy != "q_learning" and p.clip_values:
            if table.min() < p.value_min or table.max() > p.value_max:
                raise ValueError(f"snapshot values lie outside this learner's range [{p.value_min}, {p.value_max}]")
        self._table[i] = table
        self._selections[i] = selections
        self._visits[i] = visits
        self._behavior[i] = -1
        self._condition[i] = -1
        self._run_seen[i] = np.nan
