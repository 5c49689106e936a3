"""Robot-side state: what a batch of robots' controllers know, built from observations only.

:class:`RobotState` holds, per robot (one row each):

* the own position estimate: the latest accepted radio fix, dead-reckoned
  between fixes from the robot's own commanded (v, w) (see
  :class:`~nerd_herd_ros.behaviors.params.PositionParams`).  Fixes that are
  not finite are dropped and counted; fixes that jump farther than ``gate``
  from the estimate are dropped and counted as position jumps (thesis Figure
  4-9) unless ``gate_max_rejects`` in a row were already dropped, when the
  estimate re-locks onto the fixes;
* the heading estimate (finite from the start: before the first fix it is
  dead-reckoned from 0, which is enough for egocentric behaviors);
* the neighbour table fed from the delivered radio packets (packets that fail
  their checks are counted by the table; deliveries addressed to a row this
  controller does not run, or of the wrong shape, in ``malformed_rx``);
* the puck state (the gripper's ``holding`` switch);
* the circadian clock (night-time?);
* the state's own time ``t``, which only increases: a non-finite observation
  time is a clock fault on each tick it occurs, and the state steps one
  control period; an observation time at or before the last one (the source
  stepped back, e.g. a bag replay restarting, or repeated a stamp) is one
  clock fault per step, after which the source's times are followed shifted
  by ``time_offset`` so that ``t`` goes on without a step;
* sensor staleness (age of the position fix, age of every neighbour entry)
  and counters of bad input (:class:`Counters`);
* the broadcast schedule: each robot transmits its position estimate and a
  state byte (bit 0: has puck, bit 1: moving) every ``radio.period``,
  staggered per robot.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from nerd_herd_ros.behaviors.clock import CircadianClock
from nerd_herd_ros.behaviors.operators import STATE_MOVING, Neighbors, wrap
from nerd_herd_ros.behaviors.params import BehaviorParams
from nerd_herd_ros.contract import Observation
from nerd_herd_ros.radio import PACKET_LEN, STATE_HAS_PUCK, NeighborTable, encode


@dataclass
class Counters:
    """Bad or missing input, dropped and counted (cumulative over the batch)."""

    nonfinite_fixes: int = 0
    gated_fixes: int = 0
    nonfinite_ir: int = 0
    clock_faults: int = 0
    untransmitted: int = 0
    transmitted: int = 0
    malformed_rx: int = 0


@dataclass
class SensorView:
    """This tick's sensor readings after validation (``(n, ...)`` arrays)."""

    ir: np.ndarray
    bump: np.ndarray
    fork_tip: np.ndarray
    beam: np.ndarray
    ground: np.ndarray
    holding: np.ndarray
    memo: dict = field(default_factory=dict, repr=False, compare=False)  # per-tick results shared by behaviors


class RobotState:
    """What ``n`` robots with ids ``robot_ids`` know; :meth:`update` once per tick."""

    def __init__(self, robot_ids: np.ndarray, params: BehaviorParams, rng: np.random.Generator) -> None:
        self.ids = np.asarray(robot_ids, dtype=np.int64).reshape(-1)
        n = self.ids.shape[0]
        if n and (self.ids.min() < 0 or self.ids.max() > params.radio.max_robot_id):
            raise ValueError(f"robot ids must lie in 0..radio.max_robot_id={params.radio.max_robot_id}")
        if np.unique(self.ids).shape[0] != n:
            raise ValueError("robot ids must be unique")
        self.n = n
        self.params = params
        self.table = NeighborTable(self.ids, params.radio.max_robot_id, params.radio.neighbor_timeout)
        # Sender ids any delivered packet claimed (a superset of the table's stored columns; the others
        # were never heard, so never fresh): Neighbors.from_table looks at these columns only.
        self._claimed = np.zeros(params.radio.max_robot_id + 1, dtype=bool)
        self._candidates = np.zeros(0, dtype=np.int64)
        self.clock = CircadianClock(n, params.clock, rng)
        self.xy = np.full((n, 2), np.nan)
        self.heading = np.zeros(n)
        self.heading_known = np.zeros(n, dtype=bool)
        self.fix_t = np.full(n, -np.inf)
        self._gated_run = np.zeros(n, dtype=np.int64)
        self.t = np.nan
        #: Seconds added to the observations' time (``t = obs.t + time_offset``): 0 until the source's time
        #: steps back or repeats, then what keeps :attr:`t` increasing (see :meth:`update`).
        self.time_offset = 0.0
        self.dt = params.motion.control_period
        self.counters = Counters()
        period = params.radio.period
        self._next_tx_offset = rng.uniform(0.0, period, size=n) if params.radio.stagger else np.zeros(n)
        self._next_tx = np.full(n, np.nan)
        self.moving = np.zeros(n, dtype=bool)
        self.sensors: SensorView | None = None
        self.neighbors = Neighbors.empty(n)
        self.holding = np.zeros(n, dtype=bool)
        self._known = np.zeros(n, dtype=bool)

    # -- per tick -------------------------------------------------------------------------------------
    def update(self, obs: Observation, v_cmd: np.ndarray, w_cmd: np.ndarray) -> None:
        """Fold in the observation of this tick; ``v_cmd``/``w_cmd`` are the commands of the last tick."""
        if obs.n != self.n:
            raise ValueError(f"observation has {obs.n} rows, the controller runs {self.n} robots")
        t_source = float(obs.t)
        p = self.params
        period = p.motion.control_period
        if np.isnan(self.t):
            dt = 0.0
            t = t_source + self.time_offset
            if not np.isfinite(t):  # a first time that is not finite would stay in the clock: start at 0
                self.counters.clock_faults += 1
                t = 0.0
        elif not np.isfinite(t_source):  # one fault per such tick: step one control period
            self.counters.clock_faults += 1
            t = self.t + period
            dt = period
        else:
            t = t_source + self.time_offset
            if t <= self.t:
                # The source stepped back (a bag replay restarting) or repeated a time: one fault, and the
                # source is followed from here, shifted so that the state's time goes on one control period
                # later (ages, the neighbour table, the broadcast schedule and the day/night clock run on
                # without a step).  Not shifting would count a fault on every tick until the source caught up,
                # and a source ticking at the control period never would.
                self.counters.clock_faults += 1
                self.time_offset = self.t + period - t_source
                t = self.t + period
                dt = period
            else:
                dt = min(t - self.t, p.motion.max_tick)
        self.dt = dt if dt > 0 else p.motion.control_period
        self.t = t
        if p.position.dead_reckoning and dt > 0:
            self._dead_reckon(np.asarray(v_cmd, dtype=float), np.asarray(w_cmd, dtype=float), dt)
        self._fold_fixes(obs, t)
        self.sensors = self._validated_sensors(obs)
        self.holding = self.sensors.holding
        self._receive(t, obs)
        self.clock.update(t)
        self._known = np.logical_and.reduce(np.isfinite(self.xy), axis=1) & (self.fix_age <= p.position.timeout)
        self.neighbors = Neighbors.from_table(self.table, t, self.xy, self._known, self._candidates)

    def _receive(self, t: float, obs: Observation) -> None:
        rx = np.asarray(obs.rx_robot, dtype=np.int64).reshape(-1)
        packets = np.asarray(obs.rx_packets, dtype=np.uint8)
        if packets.size == 0 and rx.size == 0:
            return
        if packets.ndim != 2 or packets.shape[1] != PACKET_LEN or packets.shape[0] != rx.shape[0]:
            self.counters.malformed_rx += max(int(rx.shape[0]), 1)
            return
        ok = (rx >= 0) & (rx < self.n)
        if np.count_nonzero(ok) != ok.shape[0]:
            self.counters.malformed_rx += int((~ok).sum())
            rx, packets = rx[ok], packets[ok]
        self.table.update(t, rx, packets)
        claimed = packets[:, 1].astype(np.int64) | (packets[:, 2].astype(np.int64) << 8)  # sender id, uint16 LE
        claimed = claimed[claimed < self._claimed.shape[0]]
        if np.count_nonzero(self._claimed[claimed]) != claimed.shape[0]:
            self._claimed[claimed] = True
            self._candidates = np.flatnonzero(self._claimed).astype(np.int64)

    def _dead_reckon(self, v: np.ndarray, w: np.ndarray, dt: float) -> None:
        mid = self.heading + 0.5 * w * dt
        step = v * dt
        d = np.empty((mid.shape[0], 2))  # = np.column_stack([step * cos, step * sin]) without its overhead
        np.multiply(step, np.cos(mid), out=d[:, 0])
        np.multiply(step, np.sin(mid), out=d[:, 1])
        self.xy = self.xy + d
        self.heading = wrap(self.heading + w * dt)

    def _fold_fixes(self, obs: Observation, t: float) -> None:
        new = np.asarray(obs.pose_new, dtype=bool)
        if not np.count_nonzero(new):
            return
        pose = np.asarray(obs.pose, dtype=float)
        rows = np.flatnonzero(new)
        fix = pose[rows]
        finite = np.isfinite(fix).all(axis=1)
        self.counters.nonfinite_fixes += int((~finite).sum())
        rows, fix = rows[finite], fix[finite]
        if rows.size == 0:
            return
        pp = self.params.position
        first = ~np.isfinite(self.xy[rows]).all(axis=1)
        innov = fix[:, :2] - np.where(first[:, None], fix[:, :2], self.xy[rows])
        jump = np.hypot(innov[:, 0], innov[:, 1]) > pp.gate if pp.gate > 0 else np.zeros(rows.size, dtype=bool)
        gated = jump & ~first & (self._gated_run[rows] < pp.gate_max_rejects)
        self.counters.gated_fixes += int(gated.sum())
        self._gated_run[rows[gated]] += 1
        acc = rows[~gated]
        fa, fi, jumped = fix[~gated], first[~gated], jump[~gated]
        # A first fix, or a re-lock after a run of jumps, is taken whole.
        whole = fi | jumped
        gain_p = np.where(whole, 1.0, pp.position_gain)
        gain_h = np.where(whole | ~self.heading_known[acc], 1.0, pp.heading_gain)
        base = np.where(fi[:, None], fa[:, :2], self.xy[acc])
        self.xy[acc] = base + gain_p[:, None] * (fa[:, :2] - base)
        self.heading[acc] = wrap(self.heading[acc] + gain_h * wrap(fa[:, 2] - self.heading[acc]))
        self.heading_known[acc] = True
        self.fix_t[acc] = t
        self._gated_run[acc] = 0

    def _validated_sensors(self, obs: Observation) -> SensorView:
        ir = np.asarray(obs.ir, dtype=float).reshape(self.n, 2)
        bad = np.isnan(ir) | (ir < 0)
        if np.count_nonzero(bad):
            self.counters.nonfinite_ir += int(bad.sum())
            ir = np.where(bad, np.inf, ir)
        return SensorView(
            ir=ir,
            bump=np.asarray(obs.bump, dtype=bool).reshape(self.n, 4),
            fork_tip=np.asarray(obs.fork_tip, dtype=bool).reshape(self.n, 2),
            beam=np.asarray(obs.beam, dtype=bool).reshape(self.n, 2),
            ground=np.asarray(obs.ground, dtype=bool).reshape(self.n, 2),
            holding=np.asarray(obs.holding, dtype=bool).reshape(self.n),
        )

    # -- derived --------------------------------------------------------------------------------------
    @property
    def fix_age(self) -> np.ndarray:
        """Seconds since each robot's last accepted position fix (``inf`` before the first)."""
        return self.t - self.fix_t

    @property
    def position_known(self) -> np.ndarray:
        """``(n,)``: an accepted fix within ``position.timeout`` (as of the last :meth:`update`)."""
        return self._known

    @property
    def night(self) -> np.ndarray:
        return self.clock.night

    @property
    def rejected_packets(self) -> int:
        return self.table.rejected

    @property
    def accepted_packets(self) -> int:
        return self.table.accepted

    def state_byte(self) -> np.ndarray:
        """The state byte each robot broadcasts ``(n,)``."""
        return np.where(self.holding, STATE_HAS_PUCK, 0) | np.where(self.moving, STATE_MOVING, 0)

    # -- broadcasting ---------------------------------------------------------------------------------
    def broadcast(self) -> tuple[np.ndarray, np.ndarray]:
        """Which robots transmit this tick ``(n,)`` and their packets ``(n, PACKET_LEN)``.

        A robot is due once per ``radio.period``; one without a known position
        skips its turn (counted in :attr:`Counters.untransmitted`).
        """
        n = self.n
        packets = np.zeros((n, PACKET_LEN), dtype=np.uint8)
        period = self.params.radio.period
        if np.count_nonzero(np.isnan(self._next_tx)):
            self._next_tx = np.where(np.isnan(self._next_tx), self.t + self._next_tx_offset, self._next_tx)
        due = self._next_tx <= self.t + 1e-9
        if np.count_nonzero(due):
            late = self.t - self._next_tx[due]
            self._next_tx[due] += period * (np.floor(late / period + 1e-9) + 1.0)
        ok = due & self.position_known
        self.counters.untransmitted += int(np.count_nonzero(due & ~ok))
        self.counters.transmitted += int(np.count_nonzero(ok))
        if np.count_nonzero(ok):
            packets[ok] = encode(self.ids[ok], self.xy[ok], self.state_byte()[ok])
        return ok, packets
