"""Headless core speed: the simulator with full sensing, with and without the behavior controller.

Prints one row per robot count: robots, steps per second and real-time factor
of

* ``sim``: the simulator (physics, forward IRs, break-beams, down IRs, bump
  and fork switches, position fixes, radio broadcast of every robot at 1 Hz)
  driven by a minimal reactive wanderer (forward; turn while an IR sees
  something), i.e. the cost of the world; and
* ``sim+ctrl``: the same world driven by the thesis's safe-wandering
  controller (Algorithms 4.1-4.3, with radio kin recognition, the neighbour
  table and dead reckoning), i.e. a complete headless run.

The arena grows with the fleet so that the density stays that of 20 robots in
the default 5 m x 5 m arena (1.25 m^2 per robot); 20 pucks in a pile.

    python benchmarks/sim_core.py [--counts 5 20 50 200 1000] [--seconds 20] [--repeats 3]

Each figure is the median over --repeats runs of --seconds simulated seconds
(a third of that above 200 robots) after a 2 s warm-up; the machine is shared,
so compare rows of one run.
"""

from __future__ import annotations

import argparse
import math
import statistics
import time

import numpy as np

from nerd_herd_ros import rng as rngmod
from nerd_herd_ros.behaviors.controller import make_controller
from nerd_herd_ros.contract import Command
from nerd_herd_ros.params import build
from nerd_herd_ros.radio import PACKET_LEN, encode
from nerd_herd_ros.sim.config import SimConfig
from nerd_herd_ros.sim.simulator import Simulator

AREA_PER_ROBOT = 25.0 / 20.0


def world(n: int) -> SimConfig:
    side = max(5.0, math.sqrt(n * AREA_PER_ROBOT))
    return build(SimConfig, {
        "robots": {"count": n},
        "arena": {"width": side, "height": side, "home": [0.0, 0.0, 1.2, 1.2]},
        "pucks": {"count": 20, "pile": [side - 1.1, side - 1.1, 0.35]},
    })


class ReactiveWanderer:
    """Forward at 0.15 m/s, turn left while either IR sees something; broadcast at 1 Hz, staggered."""

    def __init__(self, n: int, dt: float) -> None:
        self.ids = np.arange(n)
        self.cmd = Command.zeros(n, PACKET_LEN)
        self.cmd.v[:] = 0.15
        self.every = int(round(1.0 / dt))
        self.slot = self.ids % self.every
        self.k = 0

    def step(self, obs) -> Command:  # noqa: ANN001 - an Observation
        c = self.cmd
        ir = obs.ir
        c.w[:] = np.isfinite(ir[:, 0]) | np.isfinite(ir[:, 1])
        np.logical_and(self.slot == self.k % self.every, np.isfinite(obs.pose[:, 0]), out=c.tx)
        rows = c.tx.nonzero()[0]
        if rows.shape[0]:
            c.tx_packets[rows] = encode(self.ids[rows], obs.pose[rows, :2], np.zeros(rows.shape[0]))
        self.k += 1
        return c


def run(n: int, seconds: float, seed: int, with_controller: bool) -> float:
    """Steps per second of one run."""
    sim = Simulator(world(n))
    obs = sim.reset(seed)
    if with_controller:
        # Radio ids are 16 bit; the robots' neighbour table must hold every id of a large fleet.
        params = {"radio": {"max_robot_id": max(255, n - 1)}}
        ctrl = make_controller("safe_wander", n, params=params, rng=rngmod.streams(seed)["controllers"])
    else:
        ctrl = ReactiveWanderer(n, sim.dt)
    for _ in range(int(round(2.0 / sim.dt))):
        obs = sim.step(ctrl.step(obs))
    steps = int(round(seconds / sim.dt))
    t0 = time.perf_counter()
    for _ in range(steps):
        obs = sim.step(ctrl.step(obs))
    return steps / (time.perf_counter() - t0)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--counts", type=int, nargs="+", default=[5, 20, 50, 200, 1000])
    ap.add_argument("--seconds", type=float, default=20.0, help="simulated seconds per run (default 20)")
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--no-controller", action="store_true", help="skip the sim+ctrl columns")
    args = ap.parse_args()
    dt = world(5).dt
    print(f"{'robots':>7} {'sim steps/s':>12} {'sim':>9} {'sim+ctrl steps/s':>17} {'sim+ctrl':>9}")
    for n in args.counts:
        secs = args.seconds if n <= 200 else args.seconds / 3
        sim_sps = statistics.median(run(n, secs, args.seed + r, False) for r in range(args.repeats))
        line = f"{n:>7} {sim_sps:>12.1f} {sim_sps * dt:>8.1f}x"
        if not args.no_controller:
            ctl_sps = statistics.median(run(n, secs, args.seed + r, True) for r in range(args.repeats))
            line += f" {ctl_sps:>17.1f} {ctl_sps * dt:>8.1f}x"
        print(line, flush=True)


if __name__ == "__main__":
    main()
