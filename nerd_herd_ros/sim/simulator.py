"""The simulator (the thesis's Interaction Modeler, section 4.2.2).

``Simulator`` loops between the sensor/actuator emulation and the physics
modeler at a fixed control tick ``dt = 1 / sensors.rate`` with
``physics_substeps`` physics steps per tick.  Its interface follows Gymnasium /
PettingZoo: ``reset(seed)`` then ``step(command)`` returning the next
observation, on arrays with one row per robot (``step_dict`` takes and returns
dicts keyed by agent name for per-agent code).

Controllers only ever see :class:`~nerd_herd_ros.contract.Observation`;
:meth:`Simulator.ground_truth` is for evaluation and recording.
"""

from __future__ import annotations

import math
import operator
from dataclasses import dataclass, field

import numpy as np
from scipy.spatial import cKDTree

from nerd_herd_ros import rng as rngmod
from nerd_herd_ros.contract import Command, Observation
from nerd_herd_ros.params import build, to_mapping
from nerd_herd_ros.radio import PACKET_LEN
from nerd_herd_ros.sim.body import BodyGeometry, Hardware
from nerd_herd_ros.sim.config import SimConfig
from nerd_herd_ros.sim.geometry import boxes_array, points_in_boxes, rotate
from nerd_herd_ros.sim.medium import BroadcastMedium, PositionFixes
from nerd_herd_ros.sim.physics import Physics
from nerd_herd_ros.sim.placement import place
from nerd_herd_ros.sim.sensors import SensorModel

#: Longest distance (m) a robot at full speed may move in one physics step (see Simulator.substeps).
MAX_SUBSTEP_TRAVEL = 0.0125
#: Above these sizes neighbour searches use k-d trees; below, all-pairs distances are cheaper.
_TREE_ROBOTS = 64
_TREE_PAIRS = 20000


def agent_name(i: int) -> str:
    """The agent / namespace name of robot ``i`` (``robot_<i>``)."""
    return f"robot_{i}"


@dataclass
class GroundTruth:
    """The true state of the world: for evaluation and recording only."""

    t: float
    tick: int
    poses: np.ndarray  # (n, 3)
    velocities: np.ndarray  # (n, 3) vx, vy, omega
    puck_xy: np.ndarray  # (p, 2)
    puck_carrier: np.ndarray  # (p,) robot index or -1
    puck_in_home: np.ndarray  # (p,) bool
    delivered: np.ndarray  # (n,) pucks each robot dropped inside home, cumulative
    grasps: np.ndarray  # (n,) cumulative
    robot_collisions: int  # robot pairs that came into contact, cumulative
    wall_contacts: int  # robots that came into contact with a wall or obstacle, cumulative
    fallen: np.ndarray  # (n,) bool: robot drove off a drop-off edge


@dataclass
class CommandStats:
    """Command values the simulator rejected or clamped (cumulative)."""

    non_finite: int = 0
    clamped: int = 0
    per_robot_non_finite: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=np.int64))


class Simulator:
    def __init__(self, cfg: SimConfig) -> None:
        build(SimConfig, to_mapping(cfg))  # a config made or changed in code gets the checks a file gets
        self.cfg = cfg
        self.dt = cfg.dt
        self.geom = BodyGeometry.from_config(cfg)
        #: physics steps per tick: ``physics_substeps``, more if a robot at full speed would otherwise move
        #: more than MAX_SUBSTEP_TRAVEL in one (a slow control rate or a fast robot tunnels through contacts)
        self.substeps = max(int(cfg.physics_substeps),
                            math.ceil(cfg.robots.max_speed * cfg.dt / MAX_SUBSTEP_TRAVEL - 1e-9))
        self.obstacles = boxes_array(cfg.arena.obstacles)
        self.edges = boxes_array(cfg.arena.edge)
        self.home = boxes_array(cfg.arena.home)
        self.n = cfg.robots.count
        self.p = cfg.pucks.count
        self.agents = [agent_name(i) for i in range(self.n)]
        self.physics: Physics | None = None

    # -- episode ------------------------------------------------------------------------------------
    def reset(self, seed: int | None = None) -> Observation:
        seed = self.cfg.seed if seed is None else seed
        self.seed = int(seed)
        self.rngs = rngmod.streams(self.seed)
        poses, pucks = place(self.cfg, self.geom, self.rngs["placement"])
        self.hw = Hardware.draw(self.cfg, self.n, self.rngs["hardware"])
        self.physics = Physics(self.cfg, self.geom, poses, pucks)
        self.sensors = SensorModel(self.cfg, self.geom, self.hw, self.obstacles, self.edges)
        self.fixes = PositionFixes(self.cfg.radio, self.hw.fix_phase)
        self.medium = BroadcastMedium(self.cfg.radio, self.dt, PACKET_LEN)
        self.tick = 0
        self.t = 0.0
        self.carried_by = np.full(self.p, -1, dtype=np.int64)  # per puck
        self.carrying = np.full(self.n, -1, dtype=np.int64)  # per robot
        self._n_carried = 0  # pucks carried (the count of carrying >= 0)
        self.delivered = np.zeros(self.n, dtype=np.int64)
        self.grasps = np.zeros(self.n, dtype=np.int64)
        self.robot_collisions = 0
        self.wall_contacts = 0
        self.fallen = np.zeros(self.n, dtype=bool)
        self.command_stats = CommandStats(per_robot_non_finite=np.zeros(self.n, dtype=np.int64))
        self._in_throat = np.full(self.n, -1, dtype=np.int64)
        self._touching_pairs, self._touching_walls = set(), set()
        self._cs_cache: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None
        return self._observe(np.empty((0, 6)))

    def step(self, cmd: Command) -> Observation:
        if self.physics is None:
            raise RuntimeError("Simulator.step() called before reset()")
        if cmd.n != self.n:
            raise ValueError(f"command has {cmd.n} rows, the world has {self.n} robots")
        self._check_shapes(cmd)
        v, w = self._validated(cmd)
        poses = self.physics.poses
        self._radio_out(cmd, poses)
        self._gripper(np.asarray(cmd.grip, dtype=bool), poses)
        v_act, w_act = self._actuate(v, w)
        c, s = self._cos_sin(poses)
        v_world = np.empty((self.n, 2))
        np.multiply(c, v_act, out=v_world[:, 0])
        np.multiply(s, v_act, out=v_world[:, 1])
        contacts = self.physics.step(v_world, w_act, self._carried_velocity(poses, v_world, w_act), self.dt,
                                     self.substeps)
        self.tick += 1
        self.t = self.tick * self.dt
        self._snap_carried()
        return self._observe(contacts)

    def _cos_sin(self, poses: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """cos and sin of the headings of ``poses`` (the physics' current poses: computed once per state)."""
        cache = self._cs_cache
        if cache is None or cache[0] is not poses:
            cache = (poses, np.cos(poses[:, 2]), np.sin(poses[:, 2]))
            self._cs_cache = cache
        return cache[1], cache[2]

    def step_dict(self, actions: dict[str, dict[str, object]]) -> dict[str, Observation]:
        """PettingZoo-style step: ``{agent: {"v":..., "w":..., "grip":..., "tx": bytes|None}}``.

        Agents missing from ``actions`` stand still.  Returns one observation per agent.
        """
        cmd = Command.zeros(self.n, PACKET_LEN)
        index = {name: i for i, name in enumerate(self.agents)}
        for name, act in actions.items():
            i = index.get(name)
            if i is None:
                raise ValueError(f"step_dict: unknown agent {name!r} (the agents are robot_0 .. robot_{self.n - 1})")
            try:
                cmd.v[i] = float(act.get("v", 0.0))  # type: ignore[arg-type]
                cmd.w[i] = float(act.get("w", 0.0))  # type: ignore[arg-type]
            except (TypeError, ValueError) as exc:
                raise ValueError(f"step_dict: {name}: v and w must be numbers ({exc})") from exc
            cmd.grip[i] = bool(act.get("grip", False))
            tx = act.get("tx")
            if tx is not None:
                packet = bytes(tx)  # type: ignore[arg-type]
                if len(packet) != PACKET_LEN:
                    raise ValueError(f"step_dict: {name}.tx: expected {PACKET_LEN} bytes, got {len(packet)}")
                cmd.tx[i] = True
                cmd.tx_packets[i] = np.frombuffer(packet, dtype=np.uint8)
        obs = self.step(cmd)
        return {name: obs.row(i) for i, name in enumerate(self.agents)}

    def place_robot(self, i: int, x: float, y: float, theta: float) -> None:
        """Move robot ``i`` to a pose (scenario set-up: experiments with given initial conditions, tests)."""
        i = self._check_placement("robot", i, self.n, (x, y, theta))
        self.physics.place_robot(i, np.array([x, y, theta], dtype=float))  # type: ignore[union-attr]
        if self.n > _TREE_ROBOTS:
            self._tree = cKDTree(self.physics.poses[:, :2])  # type: ignore[union-attr]
        self._refresh_throats()

    def place_puck(self, j: int, x: float, y: float) -> None:
        """Move loose puck ``j`` to a position (scenario set-up)."""
        j = self._check_placement("puck", j, self.p, (x, y))
        if self.carried_by[j] >= 0:
            raise ValueError(f"puck {j} is carried by robot {self.carried_by[j]}")
        self.physics.place_puck(j, np.array([x, y], dtype=float), np.zeros(2))  # type: ignore[union-attr]
        self._refresh_throats()

    def _refresh_throats(self) -> None:
        """The loose puck in each robot's throat after a placement (the gripper closes on it, not a stale one)."""
        ph = self.physics
        assert ph is not None
        poses = ph.poses
        _, self._in_throat = self.sensors.beams(poses, ph.puck_positions(), self.carried_by < 0, self.carried_by,
                                                None, self._cos_sin(poses))

    def _check_placement(self, what: str, i: int, count: int, values: tuple[float, ...]) -> int:
        """Index ``i`` of a robot or puck and its finite pose inside the arena, else an error naming them."""
        if self.physics is None:
            raise RuntimeError(f"Simulator.place_{what}() called before reset()")
        k = operator.index(i)
        if not 0 <= k < count:
            raise IndexError(f"place_{what}: no {what} {i} (the world has {count})")
        if not all(math.isfinite(float(v)) for v in values):
            raise ValueError(f"place_{what}({i}): the pose must be finite, got {tuple(float(v) for v in values)}")
        x, y = float(values[0]), float(values[1])
        w, h = self.cfg.arena.width, self.cfg.arena.height
        if not (0.0 <= x <= w and 0.0 <= y <= h):
            raise ValueError(f"place_{what}({i}): ({x}, {y}) lies outside the arena [0, {w}] x [0, {h}]")
        return k

    def observe(self) -> Observation:
        """Sense the current state again without stepping (after placing robots or pucks)."""
        return self._observe(np.empty((0, 6)))

    # -- command handling ---------------------------------------------------------------------------
    def _check_shapes(self, cmd: Command) -> None:
        n = self.n
        for name, shape in (("v", (n,)), ("w", (n,)), ("grip", (n,)), ("tx", (n,)),
                            ("tx_packets", (n, PACKET_LEN))):
            got = np.shape(getattr(cmd, name))
            if got != shape:
                raise ValueError(f"command.{name}: expected shape {shape}, got {got}")

    def _validated(self, cmd: Command) -> tuple[np.ndarray, np.ndarray]:
        r = self.cfg.robots
        v = np.asarray(cmd.v, dtype=float)
        w = np.asarray(cmd.w, dtype=float)
        with np.errstate(over="ignore", invalid="ignore"):  # huge finite values may overflow: checked row by row
            total = np.add.reduce(v) + np.add.reduce(w)
        if not np.isfinite(total):  # a nan or inf (or an overflowing sum)
            bad = ~(np.isfinite(v) & np.isfinite(w))
            self.command_stats.non_finite += int(bad.sum())
            self.command_stats.per_robot_non_finite += bad
            v = np.where(bad, 0.0, v)
            w = np.where(bad, 0.0, w)
        # np.minimum(np.maximum(...)) is np.clip on finite values without its Python overhead.
        vc = np.minimum(np.maximum(v, -r.max_speed), r.max_speed)
        wc = np.minimum(np.maximum(w, -r.max_turn_rate), r.max_turn_rate)
        self.command_stats.clamped += int(np.count_nonzero((vc != v) | (wc != w)))
        return vc, wc

    def _actuate(self, v: np.ndarray, w: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        a = self.cfg.actuation
        g = self.rngs["actuation"]
        moving = (v != 0.0) | (w != 0.0)
        v_act = v * self.hw.speed_gain * (1.0 + g.normal(0.0, a.speed_noise, size=self.n))
        w_act = w * self.hw.steer_gain + self.hw.drift * v_act + g.normal(0.0, a.turn_noise, size=self.n)
        stop = ~moving | self.fallen
        if not stop.any():
            return v_act, w_act
        return np.where(stop, 0.0, v_act), np.where(stop, 0.0, w_act)

    def _radio_out(self, cmd: Command, poses: np.ndarray) -> None:
        tx = np.asarray(cmd.tx, dtype=bool)
        if not np.count_nonzero(tx):
            return
        senders = (tx & ~self.fallen).nonzero()[0]
        packets = np.asarray(cmd.tx_packets, dtype=np.uint8)[senders]
        self.medium.transmit(self.tick, senders, packets, poses[:, :2], self._tree, self.rngs["radio"])

    # -- gripper ------------------------------------------------------------------------------------
    def _gripper(self, grip: np.ndarray, poses: np.ndarray) -> None:
        if not (self._n_carried or np.count_nonzero(grip)):
            return
        holding = self.carrying >= 0
        drop = (~grip) & holding
        for i in np.flatnonzero(drop):
            j = int(self.carrying[i])
            xy = poses[i, :2] + rotate(self.geom.carry_offset, poses[i, 2])
            self.physics.set_puck_carried(j, False)  # type: ignore[union-attr]
            self.physics.place_puck(j, xy, np.zeros(2))  # type: ignore[union-attr]
            self.carried_by[j] = -1
            self.carrying[i] = -1
            self._n_carried -= 1
            if points_in_boxes(xy[None, :], self.home)[0]:
                self.delivered[i] += 1
        take = grip & (self.carrying < 0) & (self._in_throat >= 0)
        for i in np.flatnonzero(take):
            j = int(self._in_throat[i])
            if self.carried_by[j] >= 0:
                continue
            self.carried_by[j] = i
            self.carrying[i] = j
            self._n_carried += 1
            self.grasps[i] += 1
            self.physics.set_puck_carried(j, True)  # type: ignore[union-attr]

    def _carried_velocity(self, poses: np.ndarray, v_world: np.ndarray, w: np.ndarray) -> np.ndarray | None:
        if self.p == 0:
            return None
        loose_v = self.physics.puck_velocities()  # type: ignore[union-attr]
        if self._n_carried:
            held = self.carried_by >= 0
            i = self.carried_by[held]
            arm = rotate(self.geom.carry_offset, poses[i, 2])
            loose_v[held] = v_world[i] + w[i, None] * np.column_stack([-arm[:, 1], arm[:, 0]])
        return loose_v

    def _snap_carried(self) -> None:
        if not self._n_carried:
            return
        held = np.flatnonzero(self.carried_by >= 0)
        poses = self.physics.poses  # type: ignore[union-attr]
        vel = self.physics.robot_velocities()  # type: ignore[union-attr]
        for j in held:
            i = int(self.carried_by[j])
            xy = poses[i, :2] + rotate(self.geom.carry_offset, poses[i, 2])
            self.physics.place_puck(int(j), xy, vel[i, :2])  # type: ignore[union-attr]

    # -- sensing ------------------------------------------------------------------------------------
    def _observe(self, contacts: np.ndarray) -> Observation:
        ph = self.physics
        assert ph is not None
        poses = ph.poses
        n = self.n
        tree = cKDTree(poses[:, :2]) if n > _TREE_ROBOTS else None
        self._tree = tree  # poses do not change until the next step: the radio reuses it
        g = self.rngs["sensors"]
        if self.edges.size:
            self.fallen |= points_in_boxes(poses[:, :2], self.edges)
        cs = self._cos_sin(poses)
        ir = self.sensors.ir(poses, tree, g, cs) if n else np.empty((0, 2))
        puck_xy = ph.puck_positions()
        loose = self.carried_by < 0
        puck_tree = cKDTree(puck_xy) if self.p and self.p * n > _TREE_PAIRS else None
        beam, self._in_throat = self.sensors.beams(poses, puck_xy, loose, self.carried_by, puck_tree, cs)
        ground = self.sensors.ground(poses)
        bump = np.zeros((n, 4), dtype=bool)
        tips = np.zeros((n, 2), dtype=bool)
        self._contacts(contacts, poses, bump, tips, cs)
        new_fix = self.fixes.update(self.t, poses, self.rngs["position"])
        rx_robot, rx_packets = self.medium.deliver(self.tick)
        return Observation(
            t=self.t,
            ir=ir,
            bump=bump,
            fork_tip=tips,
            beam=beam,
            ground=ground,
            holding=self.carrying >= 0,
            pose=self.fixes.pose.copy(),
            pose_t=self.fixes.t.copy(),
            pose_new=new_fix,
            rx_robot=rx_robot,
            rx_packets=rx_packets,
        )

    def _contacts(self, contacts: np.ndarray, poses: np.ndarray, bump: np.ndarray, tips: np.ndarray,
                  cs: tuple[np.ndarray, np.ndarray] | None = None) -> None:
        if contacts.shape[0] == 0:
            self._touching_pairs, self._touching_walls = set(), set()
            return
        kab = contacts[:, :2].astype(np.int64)
        ka, kb = kab[:, 0], kab[:, 1]
        lo, hi = np.minimum(ka, kb), np.maximum(ka, kb)
        # Robot-robot: both >= 0; robot-wall: one >= 0 and the other -1 (static); pucks are <= -2.
        rr = lo >= 0
        rw = (lo == -1) & (hi >= 0)
        # A collision is a touching pair that was not touching at the end of the previous tick.
        pairs = set((lo[rr] * self.n + hi[rr]).tolist())
        walls = set(hi[rw].tolist())
        self.robot_collisions += len(pairs - self._touching_pairs)
        self.wall_contacts += len(walls - self._touching_walls)
        self._touching_pairs, self._touching_walls = pairs, walls
        # Contacts of a robot with anything but a puck press its switches (robot-robot pairs: both sides).
        # Sides interleaved: body a of contact 0, body b of contact 0, ... with their points (the order of
        # the presses does not matter, they are OR-ed).
        body = kab.ravel()
        other = kab[:, ::-1].ravel()
        side = (body >= 0) & (other >= -1)
        self.sensors.switches_from_contacts(poses, body[side], contacts[:, 2:6].reshape(-1, 2)[side], bump, tips, cs)

    def ground_truth(self) -> GroundTruth:
        ph = self.physics
        assert ph is not None
        puck_xy = ph.puck_positions()
        return GroundTruth(
            t=self.t,
            tick=self.tick,
            poses=ph.robot_poses(),
            velocities=ph.robot_velocities().copy(),
            puck_xy=puck_xy,
            puck_carrier=self.carried_by.copy(),
            puck_in_home=points_in_boxes(puck_xy, self.home) & (self.carried_by < 0),
            delivered=self.delivered.copy(),
            grasps=self.grasps.copy(),
            robot_collisions=self.robot_collisions,
            wall_contacts=self.wall_contacts,
            fallen=self.fallen.copy(),
        )
