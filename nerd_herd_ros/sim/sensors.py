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
from nerd_herd_ros.sim import kernels
from nerd_herd_ros.sim.body import BodyGeometry, Hardware
from nerd_herd_ros.sim.config import SimConfig
from nerd_herd_ros.sim.geometry import points_in_boxes, ray_boxes, rotate

#: Margin of the IR pair candidates (Verlet list) beyond the pair reach, metres.
_PAIR_SKIN = 0.2
_NO_PAIRS = np.empty(0, dtype=np.int64)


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
        # Per ray channel (sensor-major: h = sensor * k + ray): its sensor's body-frame origin and its angle.
        k = self.ray_angles.shape[0]
        self._n_ch = 2 * k
        self._ch_b0 = np.repeat(self._ob0, k)
        self._ch_b1 = np.repeat(self._ob1, k)
        self._ch_ca = np.tile(self._ray_c, 2)
        self._ch_sa = np.tile(self._ray_s, 2)
        self._arena_w, self._arena_h = float(cfg.arena.width), float(cfg.arena.height)
        self._footprint_r2 = self.footprint_r ** 2
        self._tip_x = g.front + 0.6 * g.fork_length
        self._rear_x = -g.chassis_length / 4.0

    # -- forward IR ---------------------------------------------------------------------------------
    def ir(self, poses: np.ndarray, tree: cKDTree | None, rng: np.random.Generator,
           cs: tuple[np.ndarray, np.ndarray] | None = None) -> np.ndarray:
        """Forward IR ranges ``(n, 2)``; ``cs`` may pass the cosines and sines of the headings."""
        n = poses.shape[0]
        c, s = (np.cos(poses[:, 2]), np.sin(poses[:, 2])) if cs is None else cs
        x, y = np.ascontiguousarray(poses[:, 0]), np.ascontiguousarray(poses[:, 1])
        # Every ray is a channel h = sensor * k + ray of every robot; z stacks the ray origins' x, y and
        # directions' x, y as (4, h, n), dist is each ray's exit distance from the walled box.
        z = np.empty((4, self._n_ch, n))
        dist = np.empty((self._n_ch, n))
        kernels.ir_rays(x, y, c, s, self._ch_b0, self._ch_b1, self._ch_ca, self._ch_sa,
                        self._arena_w, self._arena_h, z, dist)
        if self.obstacles.shape[0]:
            rays = z.reshape(4, -1)
            dist = np.minimum(dist, ray_boxes(rays[:2].T, rays[2:].T, self.obstacles).reshape(dist.shape))
        ci, cj = self._pair_candidates_for(x, y, tree) if n > 1 else (_NO_PAIRS, _NO_PAIRS)
        ranges = np.empty((n, 2))
        kernels.ir_robot_ranges(x, y, c, s, ci, cj, self._pair_reach2, self.footprint_dx, self._footprint_r2,
                                self.ray_angles.shape[0], z, dist, ranges)
        sc = self.cfg.sensors
        if sc.ir_noise > 0:
            ranges = np.maximum(ranges + rng.normal(0.0, sc.ir_noise, size=ranges.shape), 0.0)
        if sc.ir_dropout > 0:
            ranges = np.where(rng.uniform(size=ranges.shape) < sc.ir_dropout, np.inf, ranges)
        return np.where(ranges <= self.hw.ir_range, ranges, np.inf)

    def _pair_candidates_for(self, x: np.ndarray, y: np.ndarray,
                             tree: cKDTree | None) -> tuple[np.ndarray, np.ndarray]:
        """Candidate ordered pairs (src, dst) of distinct robots that may be within the IR reach.

        A Verlet list: the pairs within the reach plus a skin, found again only
        once some robot has moved more than half the skin since they were; the
        IR kernel filters them by their exact distance every tick.
        """
        cand = self._pair_candidates
        if cand is not None and not kernels.within_skin(x, y, cand[0], cand[1], self._half_skin2):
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
            cand = self._pair_candidates = (x.copy(), y.copy(), ci.astype(np.int64), cj.astype(np.int64))
        return cand[2], cand[3]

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
        x, y = np.ascontiguousarray(poses[:, 0]), np.ascontiguousarray(poses[:, 1])
        px, py = np.ascontiguousarray(puck_xy[:, 0]), np.ascontiguousarray(puck_xy[:, 1])
        g = self.geom
        reach = self._fork_reach
        if puck_tree is None:
            kernels.beams_all(x, y, c, s, px, py, loose, self._fork_mid, reach * reach, self._beam_half, self._jaw_x,
                              g.puck_radius, self._throat_hi, self._throat_lo, beams, in_throat, BEAM_JAW, BEAM_THROAT)
            return beams, in_throat
        lists = puck_tree.query_ball_point(poses[:, :2] + self._fork_mid * np.column_stack([c, s]), reach)
        lengths = np.fromiter((len(x) for x in lists), dtype=np.int64, count=n)
        if lengths.sum() == 0:
            return beams, in_throat
        robot = np.repeat(np.arange(n), lengths)
        puck = np.concatenate([np.asarray(x, dtype=np.int64) for x in lists if x])
        order = np.lexsort((puck, robot))  # each robot's candidates by puck index, as the brute-force loop
        kernels.beams_pairs(robot[order], puck[order], x, y, c, s, px, py, loose, self._beam_half, self._jaw_x,
                            g.puck_radius, self._throat_hi, self._throat_lo, beams, in_throat, BEAM_JAW, BEAM_THROAT)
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

        ``cs`` may pass the cosines and sines of all robots' headings.  A contact
        ahead of the fork tips presses the tip switch of its side, one behind the
        rear quarter a rear bump, any other a side bump.
        """
        if robot_idx.shape[0] == 0:
            return
        c, s = (np.cos(poses[:, 2]), np.sin(poses[:, 2])) if cs is None else cs
        pressed = np.zeros((bump.shape[0], 6), dtype=bool)
        kernels.press_switches(c, s, np.ascontiguousarray(poses[:, 0]), np.ascontiguousarray(poses[:, 1]),
                               robot_idx.astype(np.int64, copy=False), np.ascontiguousarray(points, dtype=np.float64),
                               self._tip_x, self._rear_x, BUMP_LEFT, BUMP_REAR_LEFT, pressed)
        bump |= pressed[:, :4]
        tips[:, TIP_LEFT] |= pressed[:, 4]
        tips[:, TIP_RIGHT] |= pressed[:, 5]
