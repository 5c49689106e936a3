"""The radio: position fixes from two base stations, and the broadcast medium.

Position (thesis 4.2.3, 8.1, Figure 4-9): each robot receives a fix at
``position_rate`` with Gaussian noise and, now and then, a large jump.  The
heading estimate is noisy too (the thesis does not say how its robots knew
their heading; we assume a coarse estimate comes with each fix).

Broadcast (4.2.3-4.2.4): a packet a robot transmits reaches every other robot
within ``range``, each copy independently lost with probability ``loss`` or,
if delivered, corrupted (one byte garbled) with probability ``corruption``,
after ``delay`` seconds.
"""

from __future__ import annotations

from collections import deque

import numpy as np
from scipy.spatial import cKDTree

from nerd_herd_ros.sim import kernels
from nerd_herd_ros.sim.config import RadioConfig

#: Below this many sender-receiver pairs, brute force beats a k-d tree query.
_BRUTE_FORCE_PAIRS = 50000


class PositionFixes:
    def __init__(self, cfg: RadioConfig, phase: np.ndarray) -> None:
        self.cfg = cfg
        self.period = 1.0 / cfg.position_rate
        self.next_fix = phase.copy()
        n = phase.shape[0]
        self.pose = np.full((n, 3), np.nan)
        self.t = np.full(n, np.nan)

    def update(self, t: float, true_pose: np.ndarray, rng: np.random.Generator) -> np.ndarray:
        """Draw the fixes due at ``t``; returns the ``(n,)`` mask of robots that got one."""
        due = self.next_fix <= t + 1e-9
        rows = due.nonzero()[0]
        k = rows.shape[0]
        if k == 0:
            return due
        c = self.cfg
        noise = rng.normal(0.0, c.position_noise, size=(k, 2))
        jump_xy = np.zeros((k, 2))
        jump = rng.uniform(size=k) < c.jump_probability
        m = np.count_nonzero(jump)
        if m:
            size = rng.exponential(c.jump_size, size=m)
            phi = rng.uniform(-np.pi, np.pi, size=m)
            jump_xy[jump] = np.column_stack([size * np.cos(phi), size * np.sin(phi)])
        heading_noise = rng.normal(0.0, c.heading_noise, size=k)
        kernels.apply_fixes(rows, true_pose, noise, jump_xy, heading_noise, self.pose, self.t, self.next_fix,
                            float(t), self.period)
        return due


class BroadcastMedium:
    """Delivers transmitted packets to receivers in range, with loss, corruption and delay."""

    def __init__(self, cfg: RadioConfig, dt: float, packet_len: int) -> None:
        self.cfg = cfg
        self.delay_ticks = int(round(cfg.delay / dt))
        self.packet_len = packet_len
        self.queue: deque[tuple[int, np.ndarray, np.ndarray]] = deque()
        self.sent = 0  # copies offered to receivers in range
        self.lost = 0
        self.corrupted = 0
        self.delivered = 0

    def transmit(self, tick: int, senders: np.ndarray, packets: np.ndarray, true_xy: np.ndarray,
                 tree: cKDTree | None, rng: np.random.Generator) -> None:
        if senders.shape[0] == 0:
            return
        n = true_xy.shape[0]
        if tree is None or senders.shape[0] * n <= _BRUTE_FORCE_PAIRS:
            src, rx = kernels.reach_pairs(np.ascontiguousarray(true_xy[:, 0]), np.ascontiguousarray(true_xy[:, 1]),
                                          senders.astype(np.int64, copy=False), self.cfg.range ** 2)
        else:
            lists = tree.query_ball_point(true_xy[senders], self.cfg.range)
            lengths = np.fromiter((len(x) for x in lists), dtype=np.int64, count=senders.shape[0])
            if lengths.sum() == 0:
                return
            src = np.repeat(np.arange(senders.shape[0]), lengths)
            rx = np.concatenate([np.asarray(x, dtype=np.int64) for x in lists if x])
            keep = rx != senders[src]
            src, rx = src[keep], rx[keep]
        m = rx.shape[0]
        self.sent += m
        arrived = rng.uniform(size=m) >= self.cfg.loss
        k = int(np.count_nonzero(arrived))
        self.lost += m - k
        bad = rng.uniform(size=k) < self.cfg.corruption
        n_bad = int(np.count_nonzero(bad))
        u = rng.random((n_bad, 2)) if n_bad else np.empty((0, 2))  # the byte and a non-zero XOR mask per copy
        self.corrupted += n_bad
        rx, out = kernels.radio_copies(src, rx, arrived, bad, u, np.ascontiguousarray(packets, dtype=np.uint8), n)
        self.queue.append((tick + self.delay_ticks, rx, out))

    def deliver(self, tick: int) -> tuple[np.ndarray, np.ndarray]:
        """Packets due at ``tick``: receiver indices ``(m,)`` and packets ``(m, L)``."""
        rx_parts, pk_parts = [], []
        while self.queue and self.queue[0][0] <= tick:
            _, rx, pk = self.queue.popleft()
            rx_parts.append(rx)
            pk_parts.append(pk)
        if not rx_parts:
            return np.empty(0, dtype=np.int64), np.empty((0, self.packet_len), dtype=np.uint8)
        rx = np.concatenate(rx_parts)
        self.delivered += int(rx.shape[0])
        return rx, np.concatenate(pk_parts)
