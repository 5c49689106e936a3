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

    # -- forward IR ---------------------------------------------------------------------------------
    def ir(self, poses: np.ndarray, tree: cKDTree | None, rng: np.random.Generator) -> np.ndarray:
        n = poses.shape[0]
        c, s = np.cos(poses[:, 2]), np.sin(poses[:, 2])
        ob = self._ir_origins  # (2, 2) body frame
        ox = poses[:, 0, None] + c[:, None] * ob[None, :, 0] - s[:, None] * ob[None, :, 1]  # (n, 2)
        oy = poses[:, 1, None] + s[:, None] * ob[None, :, 0] + c[:, None] * ob[None, :, 1]
        ca, sa = np.cos(self.ray_angles), np.sin(self.ray_angles)
        dx = (c[:, None] * ca - s[:, None] * sa)[:, None, :]  # (n, 1, k): both sensors point forward
        dy = (s[:, None] * ca + c[:, None] * sa)[:, None, :]
        ox3, oy3 = ox[:, :, None], oy[:, :, None]  # (n, 2, 1)
        with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
            ix, iy = 1.0 / dx, 1.0 / dy  # +-inf along an axis the ray does not move on
            # Exit distance from the walled box [0, W] x [0, H]: the larger slab distance on each axis.
            tx = np.fmax(-ox3 * ix, (self.cfg.arena.width - ox3) * ix)
            ty = np.fmax(-oy3 * iy, (self.cfg.arena.height - oy3) * iy)
        dist = np.maximum(np.fmin(tx, ty), 0.0)  # (n, 2, k)
        if self.obstacles.shape[0]:
            o = np.stack([np.broadcast_to(ox3, dist.shape), np.broadcast_to(oy3, dist.shape)], axis=-1).reshape(-1, 2)
            d = np.stack([np.broadcast_to(dx, dist.shape), np.broadcast_to(dy, dist.shape)], axis=-1).reshape(-1, 2)
            dist = np.minimum(dist, ray_boxes(o, d, self.obstacles).reshape(dist.shape))
        if n > 1:
            src, dst = self._robot_pairs(poses, tree)
            if src.shape[0]:
                cx = poses[dst, 0] + self.footprint_dx * c[dst]
                cy = poses[dst, 1] + self.footprint_dx * s[dst]
                # Rays of robot src (2 sensors x k rays) against the footprint circle of robot dst.
                dxs, dys = dx[src], dy[src]
                ocx = cx[:, None, None] - ox3[src]
                ocy = cy[:, None, None] - oy3[src]
                t_ca = ocx * dxs + ocy * dys
                d2 = ocx * ocx + ocy * ocy - t_ca * t_ca
                r2 = self.footprint_r ** 2
                half = np.sqrt(np.maximum(r2 - d2, 0.0))
                hit = np.where((d2 <= r2) & (t_ca + half >= 0.0), np.maximum(t_ca - half, 0.0), np.inf)
                # src is sorted: reduce each robot's run of pairs to its nearest hit per ray.
                starts = np.flatnonzero(np.concatenate([[True], src[1:] != src[:-1]]))
                rows = src[starts]
                dist[rows] = np.minimum(dist[rows], np.minimum.reduceat(hit, starts, axis=0))
        ranges = dist.min(axis=2)
        sc = self.cfg.sensors
        if sc.ir_noise > 0:
            ranges = np.maximum(ranges + rng.normal(0.0, sc.ir_noise, size=ranges.shape), 0.0)
        if sc.ir_dropout > 0:
            ranges = np.where(rng.uniform(size=ranges.shape) < sc.ir_dropout, np.inf, ranges)
        return np.where(ranges <= self.hw.ir_range, ranges, np.inf)

    def _robot_pairs(self, poses: np.ndarray, tree: cKDTree | None) -> tuple[np.ndarray, np.ndarray]:
        """Ordered pairs (src, dst) of distinct robots closer than the IR reach, sorted by src."""
        if tree is None:
            x, y = poses[:, 0], poses[:, 1]
            d2 = (x[:, None] - x[None, :]) ** 2 + (y[:, None] - y[None, :]) ** 2
            close = d2 <= self.pair_reach**2
            np.fill_diagonal(close, False)
            return np.nonzero(close)
        pairs = tree.query_pairs(self.pair_reach, output_type="ndarray")
        src = np.concatenate([pairs[:, 0], pairs[:, 1]])
        dst = np.concatenate([pairs[:, 1], pairs[:, 0]])
        order = np.argsort(src, kind="stable")
        return src[order], dst[order]

    # -- break-beams ----------------------------------------------------------------------------------
    def beams(self, poses: np.ndarray, puck_xy: np.ndarray, loose: np.ndarray, carried_by: np.ndarray,
              puck_tree: cKDTree | None) -> tuple[np.ndarray, np.ndarray]:
        """Beam states ``(n, 2)`` and, per robot, the loose puck in its throat (-1 if none)."""
        n = poses.shape[0]
        beams = np.zeros((n, 2), dtype=bool)
        in_throat = np.full(n, -1, dtype=np.int64)
        carrier = carried_by[carried_by >= 0]
        beams[carrier, BEAM_THROAT] = True
        beams[carrier, BEAM_JAW] = False
        if n == 0 or puck_xy.shape[0] == 0:
            return beams, in_throat
        g = self.geom
        c, s = np.cos(poses[:, 2]), np.sin(poses[:, 2])
        mid = (g.front + g.tip) / 2.0
        reach = g.fork_length / 2.0 + g.fork_gap / 2.0 + g.puck_radius
        if puck_tree is None:
            fx = poses[:, 0] + mid * c
            fy = poses[:, 1] + mid * s
            d2 = (fx[:, None] - puck_xy[None, :, 0]) ** 2 + (fy[:, None] - puck_xy[None, :, 1]) ** 2
            robot, puck = np.nonzero((d2 <= reach * reach) & loose[None, :])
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
        lx = c[robot] * dxp + s[robot] * dyp
        ly = -s[robot] * dxp + c[robot] * dyp
        r = g.puck_radius
        between = np.abs(ly) < g.fork_gap / 2.0 + 0.5 * r
        jaw = between & (np.abs(lx - g.jaw_x) < r)
        throat = between & (lx < g.throat_x + r) & (lx > g.front - r)
        beams[robot[jaw], BEAM_JAW] = True
        beams[robot[throat], BEAM_THROAT] = True
        # The puck deepest in the throat is the one a grasp takes.
        if throat.any():
            tr, tp, tx = robot[throat], puck[throat], lx[throat]
            order = np.lexsort((tx, tr))
            tr, tp = tr[order], tp[order]
            first = np.concatenate([[True], tr[1:] != tr[:-1]])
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
                               bump: np.ndarray, tips: np.ndarray) -> None:
        """OR the contacts of robots ``robot_idx`` at world ``points`` into ``bump``/``tips``."""
        if robot_idx.shape[0] == 0:
            return
        local = to_body_frame(points, poses[robot_idx])
        g = self.geom
        x, y = local[:, 0], local[:, 1]
        tip = x > g.front + 0.6 * g.fork_length
        rear = x < -g.chassis_length / 4.0
        right = (y < 0.0).astype(np.int64)
        # Column of the switch each contact presses: bumps 0-3 as BUMP_*, then fork tips 4-5.
        col = np.where(tip, 4 + right, np.where(rear, BUMP_REAR_LEFT + right, BUMP_LEFT + right))
        pressed = np.zeros((bump.shape[0], 6), dtype=bool)
        pressed[robot_idx, col] = True
        bump |= pressed[:, :4]
        tips[:, TIP_LEFT] |= pressed[:, 4]
        tips[:, TIP_RIGHT] |= pressed[:, 5]
