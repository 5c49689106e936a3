"""The physics modeler: a pymunk world of walls, obstacles, robots and pucks.

Robots are dynamic bodies (a chassis box and two prong boxes) whose velocity is
set from the actuated command before every physics step, so contacts with walls,
other robots and pucks are resolved by pymunk's solver.  Loose pucks are light
dynamic discs whose velocities the tick scales down by their ground damping
(top-down ground friction); the space itself has no damping, so a robot moves
exactly as commanded between the control ticks that set its velocity.  A
carried puck is kept in the space with its shape switched to a sensor and is
moved with its carrier, so the body order never changes and the batch API can
read and write all bodies in one call.
"""

from __future__ import annotations

import numpy as np
import pymunk
import pymunk.batch as batch

from nerd_herd_ros.sim import kernels
from nerd_herd_ros.sim.body import BodyGeometry
from nerd_herd_ros.sim.config import SimConfig
from nerd_herd_ros.sim.geometry import WALL_RADIUS, boxes_array

ROBOT_CT = 1
PUCK_CT = 2
WALL_CT = 3
#: Overlap (m) the contact solver allows between shapes before it pushes them apart.
COLLISION_SLOP = 0.002

_BF = batch.BodyFields
_READ = _BF.POSITION | _BF.ANGLE | _BF.VELOCITY | _BF.ANGULAR_VELOCITY
_WRITE = _BF.VELOCITY | _BF.ANGULAR_VELOCITY
_AF = batch.ArbiterFields
_ARB = _AF.BODY_A_ID | _AF.BODY_B_ID | _AF.POINT_A_1 | _AF.POINT_B_1


class Physics:
    """Owns the pymunk space and exposes robot/puck state as arrays."""

    def __init__(self, cfg: SimConfig, geom: BodyGeometry, robot_poses: np.ndarray, puck_xy: np.ndarray) -> None:
        self.cfg = cfg
        self.geom = geom
        space = pymunk.Space()
        space.gravity = (0.0, 0.0)
        space.damping = 1.0  # none: the space's damping would also slow the robots between substeps
        self._puck_damping = float(cfg.pucks.ground_damping)
        space.sleep_time_threshold = float("inf")
        space.iterations = cfg.physics_iterations
        # pymunk's default allowed overlap (0.1) is meant for pixel units; in metres it let a robot's fork sink
        # 0.14 m into a wall and robots pass through one another.  A few millimetres keeps contacts stable.
        space.collision_slop = COLLISION_SLOP
        self.space = space
        self._add_walls()
        self.robots = [self._add_robot(pose) for pose in robot_poses]
        self.pucks = [self._add_puck(xy) for xy in puck_xy]
        self.n = len(self.robots)
        self.p = len(self.pucks)
        self._read_layout = batch.get_body_layout(_READ)
        self._write_layout = batch.get_body_layout(_WRITE)
        self._buf = batch.Buffer()
        self._wbuf = batch.Buffer()
        self._abuf = batch.Buffer()
        self._arb_layout = batch.get_arbiter_layout(_ARB)
        # Map the space's native body order to robot / puck indices (stable: no body is added later).
        batch.get_space_bodies(space, _BF.BODY_ID, self._buf)
        ids = np.frombuffer(self._buf.int_buf(), dtype=np.uintp).copy()
        self._buf.clear()
        id_to_row = {int(b): k for k, b in enumerate(ids)}
        self.robot_rows = np.array([id_to_row[b.id] for b in self.robots], dtype=np.int64)
        self.puck_rows = np.array([id_to_row[b.id] for b in self.pucks], dtype=np.int64)
        self._loose = np.ones(self.p, dtype=bool)  # pucks not carried: ground friction acts on them
        self._loose_rows = self.puck_rows  # their native rows (updated when a puck is grasped or dropped)
        self.n_bodies = ids.shape[0]
        self._body_kind = np.full(self.n_bodies, -1, dtype=np.int64)  # index into robots or -2-puck index
        self._body_kind[self.robot_rows] = np.arange(self.n)
        self._body_kind[self.puck_rows] = -2 - np.arange(self.p)
        order = np.argsort(ids)
        self._id_keys = ids[order]
        self._kind_sorted = self._body_kind[order]
        self._write = np.zeros((self.n_bodies, self._write_layout.float_stride))
        self.state = np.zeros((self.n_bodies, self._read_layout.float_stride))
        # Column offsets, looked up once (the layouts' properties and enum lookups are slow per call).
        rl, wl = self._read_layout, self._write_layout
        self._stride = rl.float_stride
        self._c_pos, self._c_ang = rl[_BF.POSITION][0], rl[_BF.ANGLE][0]
        self._c_vel, self._c_avel = rl[_BF.VELOCITY][0], rl[_BF.ANGULAR_VELOCITY][0]
        self._w_vel, self._w_avel = wl[_BF.VELOCITY][0], wl[_BF.ANGULAR_VELOCITY][0]
        # The write record (velocity, angular velocity) is one contiguous run of the read record.
        self._w_from_state = (self._c_avel == self._c_vel + 2 and self._w_vel == 0 and self._w_avel == 2
                              and wl.float_stride == 3)
        # Flat indices into ``state`` of every robot's x, y, angle (one gather instead of three slices).
        self._pose_idx = (self.robot_rows[:, None] * self._stride
                          + np.array([self._c_pos, self._c_pos + 1, self._c_ang])).ravel()
        al = self._arb_layout
        self._a_int_stride, self._a_float_stride = al.int_stride, al.float_stride
        self._a_ids = [al[_AF.BODY_A_ID][0], al[_AF.BODY_B_ID][0]]
        self._a_pa, self._a_pb = al[_AF.POINT_A_1][0], al[_AF.POINT_B_1][0]
        self._poses: np.ndarray | None = None
        self.read()

    # -- construction -------------------------------------------------------------------------------
    def _add_walls(self) -> None:
        a = self.cfg.arena
        static = self.space.static_body
        w, h = a.width, a.height
        # Centre lines WALL_RADIUS outside the arena: the walls' faces are the boundary [0, w] x [0, h].
        r = WALL_RADIUS
        lo_x, lo_y, hi_x, hi_y = -r, -r, w + r, h + r
        segments = [((lo_x, lo_y), (hi_x, lo_y)), ((hi_x, lo_y), (hi_x, hi_y)), ((hi_x, hi_y), (lo_x, hi_y)),
                    ((lo_x, hi_y), (lo_x, lo_y))]
        for p0, p1 in segments:
            s = pymunk.Segment(static, p0, p1, WALL_RADIUS)
            s.friction = 0.6
            s.collision_type = WALL_CT
            self.space.add(s)
        for x0, y0, x1, y1 in boxes_array(a.obstacles):
            verts = [(x0, y0), (x1, y0), (x1, y1), (x0, y1)]
            s = pymunk.Poly(static, verts)
            s.friction = 0.6
            s.collision_type = WALL_CT
            self.space.add(s)

    def _add_robot(self, pose: np.ndarray) -> pymunk.Body:
        g = self.geom
        body = pymunk.Body()
        hl, hw = g.chassis_length / 2, g.width / 2
        chassis = pymunk.Poly(body, [(-hl, -hw), (hl, -hw), (hl, hw), (-hl, hw)])
        shapes = [chassis]
        for sign in (1.0, -1.0):
            y_in, y_out = sign * g.fork_gap / 2, sign * hw
            ylo, yhi = min(y_in, y_out), max(y_in, y_out)
            shapes.append(pymunk.Poly(body, [(hl, ylo), (g.tip, ylo), (g.tip, yhi), (hl, yhi)]))
        area = sum(s.area for s in shapes)
        for s in shapes:
            s.mass = self.cfg.robots.mass * s.area / area
            s.friction = 0.4
            s.elasticity = 0.0
            s.collision_type = ROBOT_CT
        # Angle first: chipmunk rotates about the centre of gravity, which the prongs move off the origin.
        body.angle = float(pose[2])
        body.position = (float(pose[0]), float(pose[1]))
        self.space.add(body, *shapes)
        return body

    def _add_puck(self, xy: np.ndarray) -> pymunk.Body:
        r = self.cfg.pucks.radius
        body = pymunk.Body()
        shape = pymunk.Circle(body, r)
        shape.mass = self.cfg.pucks.mass
        shape.friction = 0.3
        shape.elasticity = 0.1
        shape.collision_type = PUCK_CT
        body.position = (float(xy[0]), float(xy[1]))
        self.space.add(body, shape)
        return body

    # -- state ----------------------------------------------------------------------------------------
    def read(self) -> None:
        """Refresh :attr:`state` (rows in native body order) from the space."""
        self._buf.clear()
        batch.get_space_bodies(self.space, _READ, self._buf)
        self.state[:] = np.frombuffer(self._buf.float_buf()).reshape(self.n_bodies, -1)
        self._poses = None

    @property
    def poses(self) -> np.ndarray:
        """The robot poses ``(n, 3)`` as of the last :meth:`read`, computed once (shared: do not modify)."""
        p = self._poses
        if p is None:
            p = self.state.take(self._pose_idx).reshape(self.n, 3)
            p[:, 2] = (p[:, 2] + np.pi) % (2.0 * np.pi) - np.pi
            self._poses = p
        return p

    def robot_poses(self) -> np.ndarray:
        return self.poses.copy()

    def robot_velocities(self) -> np.ndarray:
        rows = self.state[self.robot_rows]
        v, a = self._c_vel, self._c_avel
        if a == v + 2:
            return rows[:, v : v + 3]
        return np.column_stack([rows[:, v : v + 2], rows[:, a : a + 1]])

    def puck_positions(self) -> np.ndarray:
        return self.state[self.puck_rows, self._c_pos : self._c_pos + 2]

    def puck_velocities(self) -> np.ndarray:
        return self.state[self.puck_rows, self._c_vel : self._c_vel + 2]

    def step(self, v_world: np.ndarray, w: np.ndarray, puck_v: np.ndarray | None, dt: float,
             substeps: int) -> np.ndarray:
        """Set robot velocities ``(n, 2)``/``(n,)`` and carried-puck velocities, then advance ``dt``.

        The motors set the velocities once per control tick; the ``substeps``
        physics steps in between let contacts act on them.  Returns the
        contacts at the end of the tick as ``(k, 7)`` rows ``body_a_row,
        body_b_row, first_contact, ax, ay, bx, by`` (native rows; -1 for static).
        """
        wr, st = self._write, self.state
        cv, ca, wv, wa = self._c_vel, self._c_avel, self._w_vel, self._w_avel
        if self._w_from_state:
            wr[:] = st[:, cv : cv + 3]
        else:
            wr[:, wv : wv + 2] = st[:, cv : cv + 2]
            wr[:, wa] = st[:, ca]
        rr = self.robot_rows
        wr[rr, wv : wv + 2] = v_world
        wr[rr, wa] = w
        if puck_v is not None:
            wr[self.puck_rows, wv : wv + 2] = puck_v
        if self._puck_damping < 1.0 and self.p:  # ground friction of the loose pucks, once per tick
            decay = self._puck_damping ** dt
            loose = self._loose_rows
            wr[loose, wv : wv + 2] *= decay
            wr[loose, wa] *= decay
        self._wbuf.set_float_buf(self._write)
        batch.set_space_bodies(self.space, _WRITE, self._wbuf)
        h = dt / substeps
        for _ in range(substeps):
            self.space.step(h)
        self.read()
        return self.contacts()

    def contacts(self) -> np.ndarray:
        self._abuf.clear()
        batch.get_space_arbiters(self.space, _ARB, self._abuf)
        ints = np.frombuffer(self._abuf.int_buf(), dtype=np.uintp)
        k = ints.shape[0] // self._a_int_stride
        if k == 0:
            return np.empty((0, 6))
        ints = ints.reshape(k, self._a_int_stride)
        floats = np.frombuffer(self._abuf.float_buf()).reshape(k, self._a_float_stride)
        ab = ints[:, self._a_ids]
        kinds = np.empty(2 * k, dtype=np.int64)
        kernels.kinds_of(ab.ravel(), self._id_keys, self._kind_sorted, kinds)
        kinds = kinds.reshape(k, 2)
        pa, pb = self._a_pa, self._a_pb
        out = np.empty((k, 6))
        out[:, 0:2] = kinds
        out[:, 2:4] = floats[:, pa : pa + 2]
        out[:, 4:6] = floats[:, pb : pb + 2]
        return out

    def set_puck_carried(self, j: int, carried: bool) -> None:
        for shape in self.pucks[j].shapes:
            shape.sensor = carried
        self._loose[j] = not carried
        self._loose_rows = self.puck_rows[self._loose]

    def place_robot(self, i: int, pose: np.ndarray) -> None:
        body = self.robots[i]
        body.angle = float(pose[2])
        body.position = (float(pose[0]), float(pose[1]))
        body.velocity = (0.0, 0.0)
        body.angular_velocity = 0.0
        self.space.reindex_shapes_for_body(body)
        self.read()

    def place_puck(self, j: int, xy: np.ndarray, v: np.ndarray) -> None:
        body = self.pucks[j]
        body.position = (float(xy[0]), float(xy[1]))
        body.velocity = (float(v[0]), float(v[1]))
        row = self.puck_rows[j]
        self.state[row, self._c_pos : self._c_pos + 2] = xy
        self.state[row, self._c_vel : self._c_vel + 2] = v
