"""The hardware contract between a fleet of robots and their controllers.

Everything a controller may know about the world arrives in an
:class:`Observation`; everything it may do leaves in a :class:`Command`.
Both hold arrays with one row per robot so the same controller code serves one
robot inside a ROS node (``n == 1``) and a thousand robots in a headless batch.

The ROS topics documented in the README carry exactly these fields; the
adapters in ``sim_node``/``behavior_node`` convert messages to and from these
arrays and nothing else.  Ground truth never appears here (see
:class:`nerd_herd_ros.sim.simulator.GroundTruth`).

Conventions: SI units, arena frame with the origin in the arena's lower-left
corner, x to the right, y up, headings in radians counter-clockwise from +x.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

# Column order of the sensor arrays.  Left/right are seen from the robot.
IR_LEFT, IR_RIGHT = 0, 1
BUMP_LEFT, BUMP_RIGHT, BUMP_REAR_LEFT, BUMP_REAR_RIGHT = 0, 1, 2, 3
TIP_LEFT, TIP_RIGHT = 0, 1
BEAM_JAW, BEAM_THROAT = 0, 1
GROUND_LEFT, GROUND_RIGHT = 0, 1

#: Names of the binary switches in the order of :data:`SWITCH_NAMES`, as they
#: are packed into the ``switches`` topic.
SWITCH_NAMES: tuple[str, ...] = (
    "bump_left",
    "bump_right",
    "bump_rear_left",
    "bump_rear_right",
    "fork_tip_left",
    "fork_tip_right",
    "beam_jaw",
    "beam_throat",
    "ground_left",
    "ground_right",
)


@dataclass
class Observation:
    """What every robot senses during one control tick (one row per robot).

    Attributes:
        t: simulation (or robot clock) time of this tick, seconds.
        ir: forward IR ranges ``(n, 2)`` [left, right] in metres; ``inf`` when
            nothing is within the sensor's range.  IR cannot tell a robot from
            a wall: only the radio identifies kin.
        bump: piezo bump switches ``(n, 4)`` [left, right, rear-left, rear-right].
        fork_tip: contact switches on the fork tips ``(n, 2)`` [left, right].
        beam: break-beam IRs ``(n, 2)`` [jaw, throat]; a carried puck keeps the
            throat beam broken.
        ground: down-pointing IRs ``(n, 2)`` [left, right]; ``True`` while the
            floor is sensed, ``False`` over a drop-off edge.
        holding: the gripper reports a puck held by the magnet ``(n,)``.
        pose: latest radio-triangulated pose estimate ``(n, 3)`` x, y, heading.
        pose_t: time of that estimate ``(n,)``; ``nan`` before the first fix.
        pose_new: ``True`` where a new estimate arrived during this tick.
        rx_robot: receiving robot index of each radio packet delivered this
            tick ``(m,)``.
        rx_packets: the delivered packets ``(m, PACKET_LEN)`` as raw bytes
            (possibly corrupted: decode with :mod:`nerd_herd_ros.radio`).
    """

    t: float
    ir: np.ndarray
    bump: np.ndarray
    fork_tip: np.ndarray
    beam: np.ndarray
    ground: np.ndarray
    holding: np.ndarray
    pose: np.ndarray
    pose_t: np.ndarray
    pose_new: np.ndarray
    rx_robot: np.ndarray
    rx_packets: np.ndarray

    @property
    def n(self) -> int:
        return int(self.ir.shape[0])

    def switches(self) -> np.ndarray:
        """All binary switches as ``(n, 10)`` uint8 in :data:`SWITCH_NAMES` order."""
        return np.concatenate(
            [self.bump, self.fork_tip, self.beam, self.ground], axis=1
        ).astype(np.uint8)

    def row(self, i: int) -> Observation:
        """The observation of robot ``i`` alone, as an ``n == 1`` observation."""
        sel = self.rx_robot == i
        return Observation(
            t=self.t,
            ir=self.ir[i : i + 1].copy(),
            bump=self.bump[i : i + 1].copy(),
            fork_tip=self.fork_tip[i : i + 1].copy(),
            beam=self.beam[i : i + 1].copy(),
            ground=self.ground[i : i + 1].copy(),
            holding=self.holding[i : i + 1].copy(),
            pose=self.pose[i : i + 1].copy(),
            pose_t=self.pose_t[i : i + 1].copy(),
            pose_new=self.pose_new[i : i + 1].copy(),
            rx_robot=np.zeros(int(sel.sum()), dtype=np.int64),
            rx_packets=self.rx_packets[sel].copy(),
        )


@dataclass
class Command:
    """What every robot commands for the next tick (one row per robot).

    Attributes:
        v: forward speed ``(n,)`` m/s (negative backs up).
        w: turn rate ``(n,)`` rad/s, counter-clockwise positive.
        grip: ``True`` to energise the fork magnet / close the gripper ``(n,)``.
        tx: ``True`` where the robot transmits a radio packet this tick ``(n,)``.
        tx_packets: the packet each robot transmits ``(n, PACKET_LEN)`` uint8;
            rows where ``tx`` is ``False`` are ignored.
    """

    v: np.ndarray
    w: np.ndarray
    grip: np.ndarray
    tx: np.ndarray
    tx_packets: np.ndarray

    @classmethod
    def zeros(cls, n: int, packet_len: int) -> Command:
        return cls(
            v=np.zeros(n),
            w=np.zeros(n),
            grip=np.zeros(n, dtype=bool),
            tx=np.zeros(n, dtype=bool),
            tx_packets=np.zeros((n, packet_len), dtype=np.uint8),
        )

    @property
    def n(self) -> int:
        return int(self.v.shape[0])


@dataclass
class CommandValidation:
    """Counts of command values the simulator had to reject or clamp."""

    non_finite: int = 0
    clamped: int = 0
    rejected_rows: list[int] = field(default_factory=list)
