"""Compound behaviors in the simulator (thesis chapter 5), measured with ground truth.

Flocking (Algorithm 5.1) holds together while its centroid moves home, and
splits around a barrier and rejoins; foraging (Table 5.1) delivers pucks,
more over time; docking (Algorithm 5.2) parks 1-5 robots along an edge in at
least 19 of 20 seeded trials; surrounding and herding behave as their sums.
"""

from __future__ import annotations

import numpy as np
from test_behaviors_support import NO_PUCKS, groups, pair_distances, run, world

from nerd_herd_ros.behaviors import BehaviorParams


def test_flocking_stays_within_delta_flock_while_its_centroid_moves_home() -> None:
    p = BehaviorParams()
    hx, hy = p.home_point()
    for seed in (0, 1):
        cfg = world(robots={"count": 5, "start": "region", "start_region": [3.2, 3.2, 4.6, 4.6]}, **NO_PUCKS)
        r = run("flock", cfg, seed, 130.0, stop=lambda g: np.hypot(*(g.poses[:, :2].mean(0) - (hx, hy))) < 0.6)
        assert r.stopped_at is not None, "the flock did not bring its centroid home"
        assert r.stopped_at < 100.0  # measured 56-71 s for 4.5 m
        formed = r.samples[15:]  # from 15 s on, once the flock has formed from the random start
        spread = np.array([pair_distances(g.poses).max() for g in formed])
        assert (spread < p.flock.delta_flock).mean() > 0.9, spread.max()
        centroid = np.array([np.hypot(*(g.poses[:, :2].mean(0) - (hx, hy))) for g in r.samples])
        # dC_g/dt . (C_g - p_home) < 0: the centroid approaches home, second by second, on the whole.
        assert (np.diff(centroid) < 0).mean() > 0.8


def test_flock_splits_around_a_barrier_and_rejoins() -> None:
    home = [0.0, 1.9, 1.0, 3.1]
    barrier = [2.3, 2.2, 2.5, 2.8]  # about two robots wide, across the flock's path
    delta_flock = BehaviorParams().flock.delta_flock
    for seed in (0, 1):
        cfg = world(robots={"count": 5, "start": "region", "start_region": [3.4, 1.7, 4.8, 3.3]}, **NO_PUCKS,
                    arena={"home": home, "obstacles": barrier})
        side = np.zeros(5)
        last_x: list[np.ndarray] = []

        def watch(sim, ctl, side=side, last_x=last_x) -> None:
            poses = sim.ground_truth().poses
            if last_x:
                crossed = (last_x[0] >= 2.4) & (poses[:, 0] < 2.4) & (side == 0)
                side[crossed] = np.sign(poses[crossed, 1] - 2.5)
                last_x[0] = poses[:, 0].copy()
            else:
                last_x.append(poses[:, 0].copy())

        r = run("flock", cfg, seed, 140.0, params={"home": {"region": home}}, on_tick=watch,
                stop=lambda g: bool((g.poses[:, 0] < 1.8).all()))
        assert r.stopped_at is not None, "the flock did not get past the barrier"
        assert (side > 0).any() and (side < 0).any(), f"no split: sides {side}"
        # Rejoined on the far side: one group again, all within δ_flock.
        assert pair_distances(r.samples[-1].poses).max() < delta_flock
        assert groups(r.samples[-1].poses, delta_flock).size == 1


def test_foraging_delivers_pucks_home_more_over_time() -> None:
    home = BehaviorParams().home.region
    middle, end = [], []
    for seed in range(4):
        cfg = world(robots={"count": 5, "start": "region", "start_region": [0.0, 0.0, 1.8, 1.8]},
                    arena={"width": 3.5, "height": 3.5}, pucks={"pile": [2.6, 2.6, 0.5]})
        r = run("forage", cfg, seed, 240.0, every=10.0)
        at_home = np.array([int(g.puck_in_home.sum()) for g in r.samples])  # distinct pucks lying in home
        middle.append(at_home[len(at_home) // 2])
        end.append(at_home[-1])
        last = r.samples[-1]
        assert last.grasps.sum() >= 2 and last.delivered.sum() >= 1
        assert not last.fallen.any()
        xy = last.puck_xy[last.puck_in_home]
        assert ((xy >= home[:2]) & (xy <= home[2:])).all()
    # measured at 240 s over seeds 0-7: 2-11 pucks at home (mean 6.9); seeds 0-3: 7, 2, 8, 4 (2, 1, 3, 3 at 120 s)
    assert np.mean(end) >= 3, end
    assert sum(end) > sum(middle), (middle, end)  # more over time


def test_docking_parks_one_to_five_robots_along_the_edge() -> None:
    width, height, edge_y = 4.0, 2.0, 1.6
    parked_trials = 0
    for trial in range(20):
        n = 1 + trial % 5
        cfg = world(robots={"count": n}, arena={"width": width, "height": height, "home": [0.0, 0.0, 1.0, 1.0],
                                                 "edge": [0.0, edge_y, width, height]}, **NO_PUCKS)
        still = [0]

        def parked(g, still=still) -> bool:
            ok = (~g.fallen) & (g.poses[:, 1] > edge_y - 0.3) & (np.hypot(*g.velocities[:, :2].T) < 0.01)
            still[0] = still[0] + 1 if ok.all() else 0
            return still[0] >= 5  # all parked and still for 5 s

        r = run("dock", cfg, trial, 150.0, stop=parked)
        assert not r.samples[-1].fallen.any(), f"trial {trial}: a robot fell off the edge"
        parked_trials += r.stopped_at is not None
    assert parked_trials >= 19, parked_trials


def test_surrounding_closes_in_and_herding_moves_the_group_home() -> None:
    p = BehaviorParams()
    hx, hy = p.home_point()
    cfg = world(robots={"count": 5, "start": "region", "start_region": [2.5, 2.5, 4.8, 4.8]}, **NO_PUCKS)
    r = run("surround", cfg, 0, 90.0)
    first, last = r.samples[0].poses, r.samples[-1].poses
    assert pair_distances(last).mean() < 0.7 * pair_distances(first).mean()
    assert groups(last, p.aggregate.delta + 0.2).size == 1
    r = run("herd", cfg, 1, 120.0)
    last = r.samples[-1].poses
    assert np.hypot(*(last[:, :2].mean(0) - (hx, hy))) < 1.0
    assert pair_distances(last).max() < p.flock.delta_flock
