"""Safe-wandering (section 4.4.1): Algorithms 4.1, 4.2 and 4.3.

* :class:`AvoidOtherAgents` (Alg 4.1) uses the radio: if a robot is within
  δ_avoid, turn away from the nearest one by the incremental angle u
  (``command(v (cos(θ+u), sin(θ+u)))``).  It is a vector behavior.
* :class:`AvoidEverythingElse` (Alg 4.2) uses the forward IRs, bumpers and
  fork-tip switches, which cannot tell robots from walls: an obstacle on one
  side only turns the robot away; after ``streak`` consecutive identical
  turns it backs up and turns; an obstacle on both sides stops it to wait,
  and if the obstacle persists for ``wait_time`` it backs up and turns by a
  random angle.  These are timed motor programs (direct commands).
* :class:`Wander` is Alg 4.3's default: move forward, turning by a random
  angle every ``d_forward`` metres.
* :class:`SafeWandering` (Alg 4.3) puts them in order of precedence:
  IR/contact avoidance (the imminent obstacle), then agent avoidance, then
  wandering.  The thesis lists the agent rule first; we let the IR rule win
  because radio positions are up to a few seconds old while an IR reading is
  current.
* :class:`Avoidance` is the avoidance part alone (Alg 4.1 + 4.2), the
  override of every temporal combination ("whenever one is sensed, the agent
  executes the avoidance rules of safe-wandering", Table 5.1).
"""

from __future__ import annotations

import numpy as np

from nerd_herd_ros.behaviors.base import Behavior, Context
from nerd_herd_ros.behaviors.motion import Motion, heading_vector
from nerd_herd_ros.behaviors.operators import nearest, wrap
from nerd_herd_ros.behaviors.params import BehaviorParams
from nerd_herd_ros.behaviors.state import SensorView
from nerd_herd_ros.contract import BUMP_LEFT, BUMP_REAR_LEFT, BUMP_REAR_RIGHT, BUMP_RIGHT, TIP_LEFT, TIP_RIGHT

FREE, TURN, BACKUP, WAIT = 0, 1, 2, 3
MODE_NAMES = ("free", "turn", "backup", "wait")


def obstacle_sides(s: SensorView, ir_threshold: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Obstacle on the left, on the right, and behind ``(n,)`` from IRs, bumpers and fork tips.

    Computed once per tick and threshold (kept on the sensor view); the arrays are shared, do not modify them.
    """
    key = ("sides", float(ir_threshold))
    hit = s.memo.get(key)
    if hit is not None:
        return hit
    left = (s.ir[:, 0] < ir_threshold) | s.bump[:, BUMP_LEFT] | s.fork_tip[:, TIP_LEFT]
    right = (s.ir[:, 1] < ir_threshold) | s.bump[:, BUMP_RIGHT] | s.fork_tip[:, TIP_RIGHT]
    rear = s.bump[:, BUMP_REAR_LEFT] | s.bump[:, BUMP_REAR_RIGHT]
    s.memo[key] = (left, right, rear)
    return left, right, rear


class AvoidOtherAgents(Behavior):
    """Algorithm 4.1: turn away from the nearest robot within δ_avoid (kin recognised by radio)."""

    name = "avoid_other_agents"
    sections = ("avoid",)
    description = "Algorithm 4.1: if an agent is within δ_avoid, turn away from the nearest one."

    def step(self, ctx: Context, rows: np.ndarray) -> Motion:
        a = self.params.avoid
        nb = ctx.nb
        if not np.count_nonzero(nb.known & (nb.dist < a.delta_avoid)):
            return Motion.idle(ctx.n, self.source)
        bearings = nb.bearing(ctx.heading)
        with np.errstate(invalid="ignore"):
            among = nb.known & (np.abs(bearings) <= a.field_of_view)
        if a.agents == "non_kin":
            among &= ~nb.kin(ctx.state.holding)
        idx, dist = nearest(nb, 1, a.delta_avoid, among)
        active = idx[:, 0] >= 0
        if not np.count_nonzero(active):
            return Motion.idle(ctx.n, self.source)
        bearing = bearings[np.arange(ctx.n), np.maximum(idx[:, 0], 0)]
        turn = np.where(bearing > 0, -a.agent_turn, a.agent_turn)  # agent on the left: turn right
        return Motion.vector(heading_vector(ctx.heading, a.agent_speed, turn), active, self.source)


class AvoidEverythingElse(Behavior):
    """Algorithm 4.2 on IRs and contact switches, with per-robot motor-program memory.

    Modes: ``FREE`` (nothing to avoid), ``TURN`` (a timed turn away), ``BACKUP``
    (backing up, followed by a turn of a stored angle and direction) and
    ``WAIT`` (stopped, obstacle on both sides).  "Turn randomly and back up"
    is a back-up followed by a turn of random direction and a random angle in
    [random_turn_min, random_turn_max]: backing up first frees the fork, so
    the turn is possible even in a corner.
    """

    name = "avoid_everything_else"
    sections = ("avoid",)
    description = ("Algorithm 4.2: turn away from a one-sided obstacle; after 3 identical turns back up and turn; "
                   "both sides: stop and wait, then turn randomly and back up.")

    def __init__(self, n: int, params: BehaviorParams, source: int = -1) -> None:
        super().__init__(n, params, source)
        self.mode = np.zeros(n, dtype=np.int64)
        self.timer = np.zeros(n)
        self.sign = np.zeros(n)
        self.after = np.zeros(n)  # angle of the turn that follows a back-up
        self.streak_sign = np.zeros(n)
        self.streak_count = np.zeros(n, dtype=np.int64)
        self.clear_time = np.zeros(n)
        self.waited = np.zeros(n)

    def step(self, ctx: Context, rows: np.ndarray) -> Motion:
        a = self.params.avoid
        dt = ctx.dt
        left, right, rear = obstacle_sides(ctx.sensors, a.ir_threshold)
        if not (np.count_nonzero(left) or np.count_nonzero(right) or np.count_nonzero(self.mode)):  # FREE == 0
            # Nothing sensed and no program under way: only the clear-time bookkeeping.
            self.clear_time = np.where(rows, self.clear_time + dt, self.clear_time)
            self.streak_count = np.where(rows & (self.clear_time > a.streak_reset), 0, self.streak_count)
            return Motion.idle(ctx.n, self.source)
        # The memory arrays are only ever rebound (np.where), never written: no copies needed.
        mode, timer, sign, after = self.mode, self.timer, self.sign, self.after
        streak_sign, streak_count = self.streak_sign, self.streak_count
        clear_time, waited = self.clear_time, self.waited

        # 1. Motor programs under way count down; a rear contact ends backing up.
        program = (mode == TURN) | (mode == BACKUP)
        if np.count_nonzero(program):  # else nothing below changes
            timer = np.where(program, timer - dt, timer)
            backed = (mode == BACKUP) & ((timer <= 0) | rear)
            mode = np.where(backed, TURN, mode)
            timer = np.where(backed, after / a.turn_rate, timer)
            mode = np.where((mode == TURN) & (timer <= 0), FREE, mode)

        # 2. Robots not in a program react to what they sense now.
        deciding = (mode == FREE) | (mode == WAIT)
        both = deciding & left & right
        waited = np.where(both, np.where(mode == WAIT, waited + dt, 0.0), 0.0)
        mode = np.where(both, WAIT, mode)
        give_up = both & (waited >= a.wait_time)
        if np.count_nonzero(give_up):
            turn = ctx.rng.uniform(a.random_turn_min, a.random_turn_max, size=ctx.n)
            side = ctx.rng.choice([-1.0, 1.0], size=ctx.n)
            after = np.where(give_up, turn, after)
            sign = np.where(give_up, side, sign)
            mode = np.where(give_up, BACKUP, mode)
            timer = np.where(give_up, a.backup_time, timer)
            waited = np.where(give_up, 0.0, waited)

        one = deciding & (left ^ right)
        if np.count_nonzero(one):  # else nothing below changes
            turn_sign = np.where(right, 1.0, -1.0)  # obstacle on the right only: turn left (+)
            streak_count = np.where(one, np.where(streak_sign == turn_sign, streak_count + 1, 1), streak_count)
            streak_sign = np.where(one, turn_sign, streak_sign)
            big = one & (streak_count > a.streak)  # this would be one turn more than `streak` in a row
            mode = np.where(big, BACKUP, np.where(one, TURN, mode))
            timer = np.where(big, a.backup_time, np.where(one, a.turn_angle / a.turn_rate, timer))
            after = np.where(big, a.backup_turn_angle, after)
            sign = np.where(one, turn_sign, sign)
            streak_count = np.where(big, 0, streak_count)

        clear = deciding & ~left & ~right
        mode = np.where(clear, FREE, mode)
        clear_time = np.where(left | right, 0.0, clear_time + dt)
        streak_count = np.where(clear_time > a.streak_reset, 0, streak_count)

        # 3. Output.
        turning = mode == TURN
        v = np.where(turning, a.turn_speed, np.where(mode == BACKUP, -a.backup_speed, 0.0))  # = np.select
        w = np.where(turning, sign * a.turn_rate, 0.0)
        out = Motion.idle(ctx.n, self.source)
        out.set_direct(mode != FREE, v, w)

        c = self.commit
        self.mode, self.timer = c(rows, mode, self.mode), c(rows, timer, self.timer)
        self.sign, self.after = c(rows, sign, self.sign), c(rows, after, self.after)
        self.streak_sign = c(rows, streak_sign, self.streak_sign)
        self.streak_count = c(rows, streak_count, self.streak_count)
        self.clear_time, self.waited = c(rows, clear_time, self.clear_time), c(rows, waited, self.waited)
        return out


class Wander(Behavior):
    """Algorithm 4.3's default rule: move forward; every d_forward metres turn by a random angle.

    "Forward" is egocentric (along the current heading), so in a direct
    combination wandering adds speed, not a direction of its own; only during
    a random turn does it pull toward the heading the turn aims at.  A turn
    ends when the heading estimate is within ``turn_tolerance`` of its target,
    or ``turn_timeout`` after the time it should take at ``motion.max_turn_rate``.
    """

    name = "wander"
    sections = ("wander",)
    description = "Move forward by d_forward, turn randomly (the default rule of Algorithm 4.3)."

    def __init__(self, n: int, params: BehaviorParams, source: int = -1) -> None:
        super().__init__(n, params, source)
        self.target = np.full(n, np.nan)
        self.turn_time = np.zeros(n)
        self.left = np.full(n, params.wander.d_forward)

    def cancel_turn(self, rows: np.ndarray) -> None:
        """Abandon the random turn of ``rows`` (after avoiding, carry on from the current heading)."""
        if np.count_nonzero(rows):
            self.target = np.where(rows, np.nan, self.target)

    def step(self, ctx: Context, rows: np.ndarray) -> Motion:
        p = self.params.wander
        left = self.left - np.abs(ctx.v_last) * ctx.dt
        target, turn_time = self.target, self.turn_time - ctx.dt  # target is rebound below, never written
        start = left <= 0
        if np.count_nonzero(start):
            u = ctx.rng.uniform(-p.max_turn, p.max_turn, size=ctx.n)
            target = np.where(start, wrap(ctx.heading + u), target)
            rate = max(self.params.motion.max_turn_rate, 1e-9)
            turn_time = np.where(start, np.abs(u) / rate + p.turn_timeout, turn_time)
            left = np.where(start, p.d_forward, left)
        turning = np.isfinite(target)
        if np.count_nonzero(turning):
            err = np.where(turning, wrap(target - ctx.heading), 0.0)
            done = turning & ((np.abs(err) < p.turn_tolerance) | (turn_time <= 0))
            target = np.where(done, np.nan, target)
            err = np.where(done, 0.0, err)
            self.target = self.commit(rows, target, self.target)
        else:  # no turn under way: zero error, the target (all nan) unchanged
            err = np.zeros(ctx.n)
        vec = heading_vector(ctx.heading, p.speed, err)
        self.turn_time = self.commit(rows, turn_time, self.turn_time)
        self.left = self.commit(rows, left, self.left)
        return Motion.vector(vec, np.ones(ctx.n, dtype=bool), self.source)


class Avoidance(Behavior):
    """Avoid-Everything-Else, then Avoid-Other-Agents; no opinion when nothing is to be avoided."""

    name = "avoidance"
    sections = ("avoid",)
    description = "The avoidance rules of safe-wandering (Algorithms 4.1 and 4.2), the override of ⊗."

    def __init__(self, n: int, params: BehaviorParams, source: int = -1) -> None:
        super().__init__(n, params, source)
        self.obstacles = AvoidEverythingElse(n, params, source)
        self.agents = AvoidOtherAgents(n, params, source)

    def step(self, ctx: Context, rows: np.ndarray) -> Motion:
        out = self.obstacles.step(ctx, rows)
        agents = self.agents.step(ctx, rows)
        out.replace(agents.active & ~out.active, agents)
        return out


class SafeWandering(Behavior):
    """Algorithm 4.3: avoidance (IR/contact first, then agents), otherwise wander."""

    name = "safe_wandering"
    sections = ("avoid", "wander")
    description = "Algorithm 4.3: Avoid-Other-Agents + Avoid-Everything-Else, otherwise move forward, turn randomly."

    def __init__(self, n: int, params: BehaviorParams, source: int = -1) -> None:
        super().__init__(n, params, source)
        self.avoid = Avoidance(n, params, source)
        self.wander = Wander(n, params, source)

    def step(self, ctx: Context, rows: np.ndarray) -> Motion:
        out = self.avoid.step(ctx, rows)
        if not np.count_nonzero(out.active):
            # Nothing to avoid: wandering's own (fresh) output, what replacing every row of ``out`` would copy.
            return self.wander.step(ctx, rows)
        self.wander.cancel_turn(rows & out.active)
        wander = self.wander.step(ctx, rows & ~out.active)
        out.replace(~out.active, wander)
        return out
