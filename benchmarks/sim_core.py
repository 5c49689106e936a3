"""Headless core speed: the simulator plus the safe-wandering controller, full sensing.

Prints one row per robot count: robots, steps per second, real-time factor.
The arena grows with the fleet so that the density stays that of 20 robots in
the default 5 m x 5 m arena (about 1.25 m^2 per robot); 20 pucks in a pile.

    python benchmarks/sim_core.py [--counts 5 20 50 200 1000] [--seconds 30] [--repeats 3]

Each row is the median over --repeats runs of --seconds simulated seconds
(after a 2 s warm-up); the machine is shared, so compare rows of one run.
"""

from __future__ import annotations

import argparse
import math
import statistics
import time

from nerd_herd_ros import rng as rngmod
from nerd_herd_ros.behaviors.controller import make_controller
from nerd_herd_ros.params import build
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


def run(n: int, seconds: float, seed: int) -> tuple[float, float]:
    cfg = world(n)
    sim = Simulator(cfg)
    obs = sim.reset(seed)
    ctrl = make_controller("safe_wander", n, rng=rngmod.streams(seed)["controllers"])
    warm = int(round(2.0 / sim.dt))
    steps = int(round(seconds / sim.dt))
    for _ in range(warm):
        obs = sim.step(ctrl.step(obs))
    t0 = time.perf_counter()
    for _ in range(steps):
        obs = sim.step(ctrl.step(obs))
    wall = time.perf_counter() - t0
    sps = steps / wall
    return sps, sps * sim.dt


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--counts", type=int, nargs="+", default=[5, 20, 50, 200, 1000])
    ap.add_argument("--seconds", type=float, default=30.0, help="simulated seconds per run (default 30)")
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--seed", type=int, default=1)
    args = ap.parse_args()
    print(f"{'robots':>7} {'steps/s':>10} {'real-time':>10}")
    for n in args.counts:
        runs = [run(n, args.seconds if n <= 200 else args.seconds / 3, args.seed + r) for r in range(args.repeats)]
        sps = statistics.median(r[0] for r in runs)
        rtf = statistics.median(r[1] for r in runs)
        print(f"{n:>7} {sps:>10.1f} {rtf:>9.1f}x", flush=True)


if __name__ == "__main__":
    main()
