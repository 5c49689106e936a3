"""Utility behaviors: pickup-puck, drop-puck, resting, avoiding-drops (sections 5.1.2, 5.2.3, 8.2).

* :class:`PickupPuck`: with a puck between the prongs, creep straight on
  until it breaks the throat beam, then close the gripper.
* :class:`DropPuck`: open the gripper, back up so the fork clears the puck,
  then turn away, so the robot does not push the puck it just delivered; the
  program holds its selection until it is finished.
* :class:`Resting`: stand still (section 8.2; the internal clock's
  night-time is when resting pays off).
* :class:`AvoidDrops`: stop while a down-pointing IR does not see the floor
  (Algorithm 5.2, "if ground cannot be sensed, stop").
"""

from __future__ import annotations

import numpy as np

from nerd_herd_ros.behaviors.base import Behavior, Context
from nerd_herd_ros.behaviors.motion import GRIP_CLOSE, GRIP_NONE, GRIP_RELEASE, Motion, heading_vector
from nerd_herd_ros.behaviors.params import BehaviorParams
from nerd_herd_ros.contract import BEAM_THROAT

IDLE, BACKING, TURNING = 0, 1, 2


class PickupPuck(Behavior):
    name = "pickup_puck"
    sections = ("puck",)
    description = "Creep forward until the puck is in the throat, then grasp it."

    def step(self, ctx: Context, rows: np.ndarray) -> Motion:
        s = ctx.sensors
        out = Motion.vector(heading_vector(ctx.heading, self.params.puck.pickup_speed), np.ones(ctx.n, dtype=bool),
                            self.source)
        out.grip = np.where(s.beam[:, BEAM_THROAT] | s.holding, GRIP_CLOSE, GRIP_NONE).astype(np.int8)
        return out


class DropPuck(Behavior):
    name = "drop_puck"
    sections = ("puck",)
    description = "Release the puck, back up and turn away from it."

    def __init__(self, n: int, params: BehaviorParams, source: int = -1) -> None:
        super().__init__(n, params, source)
        self.phase = np.zeros(n, dtype=np.int64)
        self.timer = np.zeros(n)
        self.sign = np.ones(n)

    def step(self, ctx: Context, rows: np.ndarray) -> Motion:
        p = self.params.puck
        phase, timer, sign = self.phase.copy(), self.timer - ctx.dt, self.sign.copy()
        done_back = (phase == BACKING) & (timer <= 0)
        phase = np.where(done_back, TURNING, phase)
        timer = np.where(done_back, p.drop_turn_angle / p.drop_turn_rate, timer)
        phase = np.where((phase == TURNING) & (timer <= 0), IDLE, phase)
        release = (phase == IDLE) & ctx.sensors.holding
        if release.any():
            sign = np.where(release, ctx.rng.choice([-1.0, 1.0], size=ctx.n), sign)
        out = Motion.idle(ctx.n, self.source)
        out.set_direct(release, 0.0, 0.0)
        out.set_direct(phase == BACKING, -p.drop_backup_speed, 0.0)
        out.set_direct(phase == TURNING, 0.0, sign * p.drop_turn_rate)
        out.grip = np.full(ctx.n, GRIP_RELEASE, dtype=np.int8)
        phase = np.where(release, BACKING, phase)
        timer = np.where(release, p.drop_backup_time, timer)
        out.hold = phase != IDLE
        self.phase = self.commit(rows, phase, self.phase)
        self.timer = self.commit(rows, timer, self.timer)
        self.sign = self.commit(rows, sign, self.sign)
        return out


class Resting(Behavior):
    name = "resting"
    sections = ()
    description = "Stand still (section 8.2)."

    def step(self, ctx: Context, rows: np.ndarray) -> Motion:
        out = Motion.idle(ctx.n, self.source)
        out.set_direct(np.ones(ctx.n, dtype=bool), 0.0, 0.0)
        return out


class AvoidDrops(Behavior):
    name = "avoid_drops"
    sections = ()
    description = "Algorithm 5.2: stop while the ground cannot be sensed."

    def step(self, ctx: Context, rows: np.ndarray) -> Motion:
        out = Motion.idle(ctx.n, self.source)
        out.set_direct(~ctx.sensors.ground.all(axis=1), 0.0, 0.0)
        return out
