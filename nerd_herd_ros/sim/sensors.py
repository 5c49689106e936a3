"""Sensor emulation: forward IR, break-beams, down-pointing IR and contact switches.

Model choices (the thesis describes the hardware, not its physics):

* Forward IRs (thesis 4.2.3) at the prong tips look forward within a cone of
  ``ir_half_angle``, sampled by three rays.  They see walls, static obstacles
  and robots (another robot is a circle around its footprint for this purpose)
  and cannot tell them apart.  They are mounted above puck height and do not
  see pucks: pucks are sensed when they enter the jaw (break-beam), which is
  how a forklift with a jaw finds them.
* Break-beams: a puck whose disc crosses the beam line between the prongs.
* Down-pointing IRs on the prongs: ``False`` over a drop-off edge region.
* Bump switches and fork-tip contacts: contacts reported by the physics
  engine, classified by where on the body they touch; pucks are too light to
  trigger the piezo bumpers and are ignored.
"""

from __future__ import annotations

import numpy as np
from scipy.spatial import cKDTree

from nerd_herd_ros.contract import (
    BEAM_JAW,
    BEAM_THROAT,
    BUMP_LEFT,
    BUMP_REAR_LEFT,
    TIP_LEFT,
    TIP_RIGHT,
)
from nerd_herd_ros.sim.body import BodyGeometry, Hardware
from nerd_herd_ros.sim.config import SimConfig
from nerd_herd_ros.sim.geometry import points_in_boxes, ray_boxes, rotate, to_body_frame

#: Margin of the IR pair candidates (Verlet list) beyond the pair reach, metres.
_PAIR_SKIN = 0.2


class SensorModel:
    def __init__(self, cfg: SimConfig, geom: BodyGeometry, hw: Hardware, obstacles: np.ndarray, edges: np.ndarray):
        self.cfg = cfg
        self.geom = geom
        self.hw = hw
        self.obstacles = obstacles
        self.edges = edges
        a = cfg.sensors.ir_half_angle
        self.ray_angles = np.array([-a, 0.0, a]) if a > 0 else np.array([0.0])
        self.footprint_dx, self.footprint_r = geom.ir_footprint
        self._ir_origins = geom.ir_origins
        max_ir = float(hw.ir_range.max()) if hw.ir_range.size else cfg.sensors.ir_range
        self.pair_reach = geom.tip + max_ir + self.footprint_dx + self.footprint_r + 0.05
        self._pair_reach2 = self.pair_reach**2
        self._half_skin2 = (_PAIR_SKIN / 2.0) ** 2
        self._pair_candidates: tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray] | None = None
        # Per-run constants of the hot paths.
        self._ob0, self._ob1 = self._ir_origins[:, 0].copy(), self._ir_origins[:, 1].copy()
        self._ray_c, self._ray_s = np.cos(self.ray_angles), np.sin(self.ray_angles)
        g = geom
        self._fork_mid = (g.front + g.tip) / 2.0
        self._fork_reach = g.fork_length / 2.0 + g.fork_gap / 2.0 + g.puck_radius
        self._beam_half = g.fork_gap / 2.0 + 0.5 * g.puck_radius
        self._jaw_x, self._throat_hi, self._throat_lo = g.jaw_x, g.throat_x + g.puck_radius, g.front - g.puck_radius
        self._arena_hi = np.array([cfg.arena.width, cfg.arena.height])[:, None, None]
        # Per ray channel (sensor-major: h = sensor * k + ray): its sensor's body-frame origin and its angle.
        k = self.ray_angles.shape[0]
        self._n_ch = 2 * k
        self._ch_b0 = np.repeat(self._ob0, k)[:, None]
        self._ch_b1 = np.repeat(self._ob1, k)[:, None]
        self._ch_ca = np.tile(self._ray_c, 2)[:, None]
        self._ch_sa = np.tile(self._ray_s, 2)[:, None]
        self._ch_rows = np.arange(self._n_ch)[:, None]
        self._footprint_r2 = self.footprint_r ** 2
        self._tip_x = g.front + 0.6 * g.fork_length
        self._rear_x = -g.chassis_length / 4.0

    # -- forward IR ---------------------------------------------------------------------------------
    def ir(self, poses: np.ndarray, tree: cKDTree | None, rng: np.random.Generator,
           cs: tuple[np.ndarray, np.ndarray] | None = None) -> np.ndarray:
        """Forward IR ranges ``(n, 2)``; ``cs`` may pass the cosines and sines of the headings."""
        n = poses.shape[0]
        c, s = (np.cos(poses[:, 2]), np.sin(poses[:, 2])) if cs is None else cs
        x, y = poses[:, 0], poses[:, 1]
        # Every ray is a channel h = sensor * k + ray (rows) of every robot (columns), and z stacks the
        # ray origins' x, y and directions' x, y: the arithmetic is elementwise on equal shapes (cheap).
        b0, b1, ca, sa = self._ch_b0, self._ch_b1, self._ch_ca, self._ch_sa  # (h, 1)
        z = np.empty((4, self._n_ch, n))
        np.subtract(x + c * b0, s * b1, out=z[0])  # origins in the world frame
        np.add(y + s * b0, c * b1, out=z[1])
        np.subtract(c * ca, s * sa, out=z[2])  # both sensors point forward
        np.add(s * ca, c * sa, out=z[3])
        o = z[:2]
        with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
            inv = 1.0 / z[2:]  # +-inf along an axis the ray does not move on
            # Exit distance from the walled box [0, W] x [0, H]: the larger slab distance on each axis.
            t = np.fmax(-o * inv, (self._arena_hi - o) * inv)
        dist = np.maximum(np.fmin(t[0], t[1]), 0.0)  # (h, n)
        if self.obstacles.shape[0]:
            rays = z.reshape(4, -1)
            dist = np.minimum(dist, ray_boxes(rays[:2].T, rays[2:].T, self.obstacles).reshape(dist.shape))
        if n > 1:
            src, dst = self._robot_pairs(poses, tree)
            if src.shape[0]:
                # Rays of robot src against the footprint circle of robot dst (pairs in columns).
                fdx = self.footprint_dx
                zs = z[:, :, src]  # (4, h, m)
                ocx = (x + fdx * c)[dst] - zs[0]
                ocy = (y + fdx * s)[dst] - zs[1]
                t_ca = ocx * zs[2] + ocy * zs[3]
                d2 = ocx * ocx + ocy * ocy - t_ca * t_ca
                r2 = self._footprint_r2
                half = np.sqrt(np.maximum(r2 - d2, 0.0))
                hit = np.where((d2 <= r2) & (t_ca + half >= 0.0), np.maximum(t_ca - half, 0.0), np.inf)
                # Each robot's nearest hit per ray (dist is (h, n) C-ordered: flat index h * n + robot).
                np.minimum.at(dist.ravel(), (self._ch_rows * n + src).ravel(), hit.ravel())
        # The nearest of each sensor's rays, as (n, 2) (written through the transpose).
        per_ray = dist.reshape(2, -1, n)
        ranges = np.empty((n, 2))
        if per_ray.shape[1] == 1:
            ranges.T[:] = per_ray[:, 0]
        else:
            np.minimum(per_ray[:, 0], per_ray[:, 1], out=ranges.T)
            for j in range(2, per_ray.shape[1]):
                np.minimum(ranges.T, per_ray[:, j], out=ranges.T)
        sc = self.cfg.sensors
        if sc.ir_noise > 0:
            ranges = np.maximum(ranges + rng.normal(0.0, sc.ir_noise, size=ranges.shape), 0.0)
        if sc.ir_dropout > 0:
            ranges = np.where(rng.uniform(size=ranges.shape) < sc.ir_dropout, np.inf, ranges)
        return np.where(ranges <= self.hw.ir_range, ranges, np.inf)

    def _robot_pairs(self, poses: np.ndarray, tree: cKDTree | None) -> tuple[np.ndarray, np.ndarray]:
        """Ordered pairs (src, dst) of distinct robots closer than the IR reach, sorted by src.

        A Verlet list: the candidate pairs within the reach plus a skin are found
        again only once some robot has moved more than half the skin since they
        were; every tick the candidates are filtered by their exact distance.
        """
        x, y = poses[:, 0], poses[:, 1]
        cand = self._pair_candidates
        if cand is not None:
            mx = x - cand[0]
            my = y - cand[1]
            if not np.maximum.reduce(mx * mx + my * my, initial=0.0) <= self._half_skin2:  # also catches nan
                cand = None
        if cand is None:
            wide = self.pair_reach + _PAIR_SKIN
            if tree is None:
                dx = x[:, None] - x
                dy = y[:, None] - y
                close = dx * dx + dy * dy <= wide * wide
                close.ravel()[:: x.shape[0] + 1] = False  # no robot pairs with itself
                ci, cj = close.nonzero()
            else:
                pairs = tree.query_pairs(wide, output_type="ndarray")
                ci = np.concatenate([pairs[:, 0], pairs[:, 1]])
                cj = np.concatenate([pairs[:, 1], pairs[:, 0]])
                order = np.lexsort((cj, ci))
                ci, cj = ci[order], cj[order]
            cand = self._pair_candidates = (x.copy(), y.copy(), ci, cj)
        ci, cj = cand[2], cand[3]
        dx = x[ci] - x[cj]
        dy = y[ci] - y[cj]
        keep = dx * dx + dy * dy <= self._pair_reach2
        return ci[keep], cj[keep]

    # -- break-beams ----------------------------------------------------------------------------------
    def beams(self, poses: np.ndarray, puck_xy: np.ndarray, loose: np.ndarray, carried_by: np.ndarray,
              puck_tree: cKDTree | None,
              cs: tuple[np.ndarray, np.ndarray] | None = None) -> tuple[np.ndarray, np.ndarray]:
        """Beam states ``(n, 2)`` and, per robot, the loose puck in its throat (-1 if none)."""
        n = poses.shape[0]
        beams = np.zeros((n, 2), dtype=bool)
        in_throat = np.empty(n, dtype=np.int64)
        in_throat.fill(-1)
        carrier = carried_by[carried_by >= 0]
        if carrier.shape[0]:
            beams[carrier, BEAM_THROAT] = True
            beams[carrier, BEAM_JAW] = False
        if n == 0 or puck_xy.shape[0] == 0:
            return beams, in_throat
        c, s = (np.cos(poses[:, 2]), np.sin(poses[:, 2])) if cs is None else cs
        mid = self._fork_mid
        reach = self._fork_reach
        if puck_tree is None:
            fx = poses[:, 0] + mid * c
            fy = poses[:, 1] + mid * s
            ddx = fx[:, None] - puck_xy[:, 0]
            ddy = fy[:, None] - puck_xy[:, 1]
            close = ddx * ddx + ddy * ddy <= reach * reach
            close &= loose
            robot, puck = close.nonzero()
        else:
            fork_center = poses[:, :2] + mid * np.column_stack([c, s])
            lists = puck_tree.query_ball_point(fork_center, reach)
            lengths = np.fromiter((len(x) for x in lists), dtype=np.int64, count=n)
            if lengths.sum() == 0:
                return beams, in_throat
            robot = np.repeat(np.arange(n), lengths)
            puck = np.concatenate([np.asarray(x, dtype=np.int64) for x in lists if x])
            ok = loose[puck]
            robot, puck = robot[ok], puck[ok]
        if robot.shape[0] == 0:
            return beams, in_throat
        dxp = puck_xy[puck, 0] - poses[robot, 0]
        dyp = puck_xy[puck, 1] - poses[robot, 1]
        cr, sr = c[robot], s[robot]
        lx = cr * dxp + sr * dyp
        ly = -sr * dxp + cr * dyp
        r = self.geom.puck_radius
        between = np.abs(ly) < self._beam_half
        jaw = between & (np.abs(lx - self._jaw_x) < r)
        throat = between & (lx < self._throat_hi) & (lx > self._throat_lo)
        beams[robot[jaw], BEAM_JAW] = True
        beams[robot[throat], BEAM_THROAT] = True
        # The puck deepest in the throat is the one a grasp takes.
        if np.count_nonzero(throat):
            tr, tp, tx = robot[throat], puck[throat], lx[throat]
            order = np.lexsort((tx, tr))
            tr, tp = tr[order], tp[order]
            first = np.empty(tr.shape[0], dtype=bool)
            first[0] = True
            np.not_equal(tr[1:], tr[:-1], out=first[1:])
            in_throat[tr[first]] = tp[first]
        return beams, in_throat

    # -- down-pointing IR -----------------------------------------------------------------------------
    def ground(self, poses: np.ndarray) -> np.ndarray:
        n = poses.shape[0]
        if self.edges.shape[0] == 0:
            return np.ones((n, 2), dtype=bool)
        g = self.geom
        x = g.front + self.cfg.sensors.ground_probe_offset
        probes = np.array([[x, g.prong_y], [x, -g.prong_y]])
        pts = poses[:, None, :2] + rotate(probes[None, :, :], poses[:, 2, None])
        return ~points_in_boxes(pts.reshape(-1, 2), self.edges).reshape(n, 2)

    # -- contacts -------------------------------------------------------------------------------------
    def switches_from_contacts(self, poses: np.ndarray, robot_idx: np.ndarray, points: np.ndarray,
                               bump: np.ndarray, tips: np.ndarray,
                               cs: tuple[np.ndarray, np.ndarray] | None = None) -> None:
        """OR the contacts of robots ``robot_idx`` at world ``points`` into ``bump``/``tips``.

        ``cs`` may pass the cosines and sines of all robots' headings.
        """
        if robot_idx.shape[0] == 0:
            return
        if cs is None:
            local = to_body_frame(points, poses[robot_idx])
            x, y = local[:, 0], local[:, 1]
        else:  # to_body_frame with the shared cos/sin (the same arithmetic)
            c, s = cs[0][robot_idx], cs[1][robot_idx]
            d = points - poses[robot_idx, :2]
            dx, dy = d[:, 0], d[:, 1]
            x = c * dx + s * dy
            y = -s * dx + c * dy
        tip = x > self._tip_x
        rear = x < self._rear_x
        right = (y < 0.0).astype(np.int64)
        # Column of the switch each contact presses: bumps 0-3 as BUMP_*, then fork tips 4-5.
        col = np.where(tip, 4 + right, np.where(rear, BUMP_REAR_LEFT + right, BUMP_LEFT + right))
        pressed = np.zeros((bump.shape[0], 6), dtype=bool)
        pressed[robot_idx, col] = True
        bump |= pressed[:, :4]
        if (TIP_LEFT, TIP_RIGHT) == (0, 1):
            tips |= pressed[:, 4:6]
        else:
            tips[:, TIP_LEFT] |= pressed[:, 4]
            tips[:, TIP_RIGHT] |= pressed[:, 5]
