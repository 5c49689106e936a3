"""The five basic behaviors in the simulator, measured with ground truth (thesis sections 4.3-4.5).

Every controller sees only observations; the measurements come from
``Simulator.ground_truth()``.  Runs are seeded; each test runs several trials
and stops a trial as soon as its goal state is reached.
"""

from __future__ import annotations

import numpy as np
import pytest
from test_behaviors_support import (
    NO_PUCKS,
    following_pairs,
    groups,
    in_box,
    longest_streak,
    pair_distances,
    run,
    world,
)

from nerd_herd_ros.behaviors import BehaviorParams
from nerd_herd_ros.sim.config import SimConfig
from nerd_herd_ros.sim.simulator import Simulator


def test_safe_wandering_keeps_every_robot_moving_with_few_collisions() -> None:
    for seed in (1, 2):
        r = run("safe_wander", world(robots={"count": 10}, **NO_PUCKS), seed, 90.0)
        poses = np.array([g.poses[:, :2] for g in r.samples])  # one sample per second
        steps = np.linalg.norm(np.diff(poses, axis=0), axis=2)
        moving = (steps > 0.02).mean(axis=0)  # fraction of seconds each robot moved
        assert moving.min() > 0.7, moving
        assert steps.sum(axis=0).min() > 4.0  # metres per robot in 90 s
        g = r.samples[-1]
        robot_minutes = 10 * 1.5
        assert g.robot_collisions / robot_minutes < 1.0, g.robot_collisions
        # the specification: d_ij > δ_avoid most of the time (IRs see robots only at close range)
        close = np.array([(pair_distances(s.poses) < 0.3).mean() for s in r.samples])
        assert close.mean() < 0.01


@pytest.mark.parametrize("n", [3, 5, 10, 15, 20])
def test_dispersion_from_packed_reaches_delta_disperse_for_all_pairs(n: int) -> None:
    delta = BehaviorParams().disperse.delta
    cfg = world(robots={"count": n, "start": "packed"}, **NO_PUCKS)
    assert pair_distances(_packed_poses(cfg, n)).min() < delta  # starts packed closer than δ_disperse
    r = run("disperse", cfg, n, 120.0, every=0.5, stop=lambda g: pair_distances(g.poses).min() > delta)
    assert r.stopped_at is not None, f"{n} robots did not disperse in 120 s"
    assert r.stopped_at < 10.0 + 3.0 * n  # measured: ~5 s for 3 robots, 30-50 s for 20


def _packed_poses(cfg: SimConfig, seed: int) -> np.ndarray:
    sim = Simulator(cfg)
    sim.reset(seed)
    return sim.ground_truth().poses


@pytest.mark.parametrize(("variant", "hierarchical"), [("neighbor", False), ("potential", False), ("centroid", True)])
def test_dispersion_variants_and_pecking_order_converge(variant: str, hierarchical: bool) -> None:
    delta = BehaviorParams().disperse.delta
    cfg = world(robots={"count": 10, "start": "packed"}, **NO_PUCKS)
    params = {"disperse": {"variant": variant, "hierarchical": hierarchical}}
    r = run("disperse", cfg, 3, 150.0, params=params, every=0.5, stop=lambda g: pair_distances(g.poses).min() > delta)
    assert r.stopped_at is not None


@pytest.mark.parametrize(("n", "seed"), [(3, 0), (3, 1), (5, 1), (5, 2)])
def test_aggregation_reaches_a_single_aggregate(n: int, seed: int) -> None:
    link = BehaviorParams().aggregate.delta
    cfg = world(robots={"count": n}, arena={"width": 3.5, "height": 3.5, "home": [0.0, 0.0, 1.0, 1.0]}, **NO_PUCKS)
    r = run("aggregate", cfg, seed, 150.0, stop=lambda g: groups(g.poses, link).size == 1)
    assert r.stopped_at is not None, "no single aggregate in 150 s"


@pytest.mark.parametrize(("n", "variant"), [(10, "centroid"), (20, "centroid"), (10, "two_nearest"),
                                            (10, "potential")])
def test_aggregation_reaches_a_few_stable_groups(n: int, variant: str) -> None:
    link = BehaviorParams().aggregate.delta
    cfg = world(robots={"count": n}, **NO_PUCKS)
    params = {"aggregate": {"variant": variant}}
    r = run("aggregate", cfg, 1, 120.0, params=params, stop=lambda g: groups(g.poses, link).min() >= 2)
    assert r.stopped_at is not None, "isolated robots remain after 120 s"
    assert groups(r.samples[-1].poses, link).size <= n // 2


@pytest.mark.parametrize(("n", "seed"), [(3, 0), (5, 1), (5, 2)])
def test_homing_brings_every_robot_home(n: int, seed: int) -> None:
    home = BehaviorParams().home.region
    cfg = world(robots={"count": n}, **NO_PUCKS)
    r = run("home", cfg, seed, 200.0, stop=lambda g: bool(in_box(g.poses, home).all()))
    assert r.stopped_at is not None, "not every robot home after 200 s"
    # Greedy pursuit: the distance to home fell for every robot.
    start = np.linalg.norm(r.samples[0].poses[:, :2] - 0.6, axis=1)
    end = np.linalg.norm(r.samples[-1].poses[:, :2] - 0.6, axis=1)
    assert np.all(end < start + 0.05)


def test_following_keeps_the_leader_within_theta() -> None:
    """Judged over ten seeds, not a hand-picked few: over seeds 0-39 about one in twenty has a longest
    streak under 15 s (seeds 3 and 24 at the time of writing), so a fixed short list needs re-picking
    whenever any start changes."""
    p = BehaviorParams()
    theta, distance = p.follow.theta, p.follow.delta_follow
    durations, shares = [], []
    for seed in range(10):
        cfg = world(robots={"count": 3}, arena={"width": 3.0, "height": 3.0, "home": [0.0, 0.0, 1.0, 1.0]}, **NO_PUCKS)
        r = run("follow", cfg, seed, 150.0, every=0.2)
        flags = np.array([following_pairs(g.poses, distance, theta) for g in r.samples])
        durations.append(longest_streak(flags) * 0.2)
        shares.append(flags.any(axis=(1, 2)).mean())
    durations_arr, shares_arr = np.array(durations), np.array(shares)
    assert (shares_arr > 0.2).all(), shares  # someone follows a fifth of the time in every run (0.64 mean)
    assert (durations_arr > 15.0).sum() >= 8, durations  # uninterrupted for over 15 s in most runs
    assert np.median(durations_arr) > 30.0, durations  # measured median 44 s over seeds 0-39


def test_one_robot_controllers_match_the_batch_controller() -> None:
    """The same code runs n robots in a batch and one robot per ROS node (n == 1)."""
    from nerd_herd_ros.behaviors import make_controller
    from nerd_herd_ros.contract import Command

    params = {"radio": {"stagger": False}, "avoid": {"wait_time": 600.0}}  # no random draws in this run
    cfg = world(robots={"count": 5}, **NO_PUCKS)
    sim = Simulator(cfg)
    obs = sim.reset(4)
    batch = make_controller("home", 5, params=params, rng=np.random.default_rng(0))
    singles = [make_controller("home", 1, robot_ids=[i], params=params, rng=np.random.default_rng(i))
               for i in range(5)]
    for _ in range(300):
        cmd = batch.step(obs)
        parts = [c.step(obs.row(i)) for i, c in enumerate(singles)]
        for name in ("v", "w", "grip", "tx"):
            np.testing.assert_array_equal(getattr(cmd, name), np.concatenate([getattr(p, name) for p in parts]))
        np.testing.assert_array_equal(cmd.tx_packets[cmd.tx], np.concatenate([p.tx_packets[p.tx] for p in parts]))
        assert isinstance(cmd, Command)
        obs = sim.step(cmd)
    assert batch.state.accepted_packets == sum(c.state.accepted_packets for c in singles) > 0
