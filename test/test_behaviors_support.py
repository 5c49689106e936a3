"""Shared helpers of the behavior tests: run a controller in the simulator, measure with ground truth.

The controller only ever sees observations; everything measured here comes
from ``Simulator.ground_truth()`` (evaluation only).  The few tests at the end
check the metrics themselves on hand-made configurations.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from scipy.sparse.csgraph import connected_components

from nerd_herd_ros.behaviors import Controller, make_controller
from nerd_herd_ros.params import build
from nerd_herd_ros.sim.config import SimConfig
from nerd_herd_ros.sim.simulator import GroundTruth, Simulator

NO_PUCKS: dict[str, Any] = {"pucks": {"count": 0}}


@dataclass
class Run:
    sim: Simulator
    ctl: Controller
    samples: list[GroundTruth] = field(default_factory=list)
    stopped_at: float | None = None


def world(**overrides: Any) -> SimConfig:
    return build(SimConfig, overrides)


def run(task: str, cfg: SimConfig, seed: int, duration: float, params: Mapping[str, Any] | None = None,
        every: float = 1.0, stop: Callable[[GroundTruth], bool] | None = None,
        on_tick: Callable[[Simulator, Controller], None] | None = None) -> Run:
    """Run ``task`` on every robot of ``cfg`` for ``duration`` s; sample ground truth every ``every`` s.

    ``stop`` ends the run early when it returns True on a sample.
    """
    sim = Simulator(cfg)
    obs = sim.reset(seed)
    ctl = make_controller(task, cfg.robots.count, params=params, rng=np.random.default_rng(10_000 + seed))
    out = Run(sim, ctl)
    stride = max(1, int(round(every / sim.dt)))
    for k in range(int(round(duration / sim.dt))):
        obs = sim.step(ctl.step(obs))
        if on_tick is not None:
            on_tick(sim, ctl)
        if (k + 1) % stride == 0:
            g = sim.ground_truth()
            out.samples.append(g)
            if stop is not None and stop(g):
                out.stopped_at = g.t
                break
    return out


def pair_distances(poses: np.ndarray) -> np.ndarray:
    """All pairwise centre distances (condensed, ``n (n-1) / 2``)."""
    xy = poses[:, :2]
    d = np.hypot(xy[:, None, 0] - xy[None, :, 0], xy[:, None, 1] - xy[None, :, 1])
    return d[np.triu_indices(xy.shape[0], 1)]


def groups(poses: np.ndarray, link: float) -> np.ndarray:
    """Sizes of the groups of robots connected by distances below ``link``."""
    xy = poses[:, :2]
    d = np.hypot(xy[:, None, 0] - xy[None, :, 0], xy[:, None, 1] - xy[None, :, 1])
    _, labels = connected_components((d < link) & ~np.eye(xy.shape[0], dtype=bool), directed=False)
    return np.bincount(labels)


def in_box(xy: np.ndarray, box: list[float]) -> np.ndarray:
    x0, y0, x1, y1 = box
    return (xy[:, 0] >= x0) & (xy[:, 0] <= x1) & (xy[:, 1] >= y0) & (xy[:, 1] <= y1)


def following_pairs(poses: np.ndarray, distance: float, theta: float) -> np.ndarray:
    """``(n, n)``: robot j (row) keeps robot i (column) within ``distance`` and ±``theta`` of its heading."""
    rel = poses[None, :, :2] - poses[:, None, :2]
    d = np.hypot(rel[..., 0], rel[..., 1])
    bearing = (np.arctan2(rel[..., 1], rel[..., 0]) - poses[:, None, 2] + np.pi) % (2 * np.pi) - np.pi
    ok = (d <= distance) & (np.abs(bearing) <= theta)
    np.fill_diagonal(ok, False)
    return ok


def longest_streak(flags: np.ndarray) -> int:
    """Longest run of consecutive True in ``(T, ...)`` flags for any one element."""
    cur = np.zeros(flags.shape[1:], dtype=np.int64)
    best = 0
    for f in flags:
        cur = np.where(f, cur + 1, 0)
        best = max(best, int(cur.max()) if cur.size else 0)
    return best


# -- the metrics themselves ---------------------------------------------------------------------------------
def test_groups_and_pair_distances_on_known_layouts() -> None:
    poses = np.array([[0.0, 0.0, 0.0], [0.5, 0.0, 0.0], [3.0, 0.0, 0.0], [3.4, 0.0, 0.0], [9.0, 9.0, 0.0]])
    assert sorted(groups(poses, 0.6).tolist()) == [1, 2, 2]
    assert sorted(groups(poses, 3.0).tolist()) == [1, 4]
    d = pair_distances(poses[:3])
    np.testing.assert_allclose(sorted(d), [0.5, 2.5, 3.0])


def test_following_pairs_and_streaks() -> None:
    # Robot 1 at the origin facing +x; robot 0 half a metre ahead; robot 2 behind robot 1.
    poses = np.array([[0.5, 0.0, 0.0], [0.0, 0.0, 0.0], [-0.5, 0.0, np.pi]])
    ok = following_pairs(poses, 0.9, 0.5)
    assert ok[1, 0] and not ok[0, 1] and not ok[1, 2] and not ok[2, 1]
    flags = np.array([[True, False], [True, True], [False, True], [True, True], [True, True], [True, True]])
    assert longest_streak(flags) == 5
