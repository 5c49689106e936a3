"""Golden data for test/test_behaviors_golden.py: seeded simulator + controller runs of every task.

For every task in ``TASKS`` and robot counts 1, 5 and 20 this runs a seeded
world built to exercise every branch within a short run (a wide puck pile
among the robots, a drop-off edge, a short day-night cycle) with the task's controller for ``TICKS`` control ticks and
stores, per tick, the commands (v, w, grip, tx, tx_packets), the active
behavior indices, the condition matrix, the events and the progress distances,
plus a SHA-256 digest of the whole observation stream.  To keep the file small
(< 400 KB), every field is stored as BLAKE2b digests of its raw bytes per block
of ``BLOCK`` ticks (bit-for-bit, so -0.0 and 0.0 differ), and in full only the
discrete fields and, for up to ``FULL_FLOAT_MAX_N`` robots, v and w (so a
failure shows the numbers).  The ``learned`` task is
driven by a fixed scripted selection sequence (its own generator, not the
controller's).  The file also records the physics build it was made with
(:func:`physics_build`) and short digests per tick of the observations and of
v and w: under another build the test compares the controller's output over
the ticks whose observations are still bit-for-bit the golden ones.  Regenerate only when
a change of the numbers is intended:

    PYTHONPATH=. python benchmarks/make_behaviors_golden.py [--out test/data/behaviors_golden.npz]
"""

from __future__ import annotations

import argparse
import hashlib
from pathlib import Path

import numpy as np

from nerd_herd_ros import rng as rngmod
from nerd_herd_ros.behaviors.controller import LEARNED_BEHAVIORS, TASKS, make_controller
from nerd_herd_ros.params import build
from nerd_herd_ros.sim.config import SimConfig
from nerd_herd_ros.sim.simulator import Simulator

COUNTS = (1, 5, 20)
TICKS = 200
SEED = 7
SELECT_EVERY = 15  # learned: a new scripted selection every 1.5 s
BLOCK = 20
FULL_FLOAT_MAX_N = 1
DISCRETE = ("grip", "tx", "tx_packets", "active", "conditions", "events")

FIELDS = ("v", "w", "grip", "tx", "tx_packets", "active", "conditions", "events", "home_distance",
          "intruder_distance")
#: Fields (and the observation) also stored as a short digest per tick, for comparisons under another build.
TICK_FIELDS = ("v", "w")
TICK_DIGEST = 4


def _digest_obs(h: hashlib._Hash, obs) -> None:  # type: ignore[name-defined]
    for name in ("ir", "bump", "fork_tip", "beam", "ground", "holding", "pose", "pose_t", "pose_new", "rx_robot",
                 "rx_packets"):
        a = np.ascontiguousarray(getattr(obs, name))
        h.update(name.encode())
        h.update(str(a.dtype).encode() + str(a.shape).encode())
        h.update(a.tobytes())
    h.update(np.float64(obs.t).tobytes())


WORLD = {
    "arena": {"width": 5.0, "height": 5.0, "home": [0.0, 0.0, 1.5, 1.5], "edge": [4.3, 0.0, 5.0, 1.2]},
    "pucks": {"count": 40, "pile": [2.5, 2.5, 1.4]},
}
PARAMS = {"clock": {"day_length": 6.0, "night_length": 3.0, "phase_spread": 4.0}}


def run(task: str, n: int, ticks: int = TICKS, seed: int = SEED) -> dict[str, np.ndarray]:
    """One seeded run; per-tick records stacked along axis 0, plus ``obs_sha256``."""
    sim = Simulator(build(SimConfig, {**WORLD, "robots": {"count": n}}))
    obs = sim.reset(seed)
    ctrl = make_controller(task, n, params=PARAMS, rng=rngmod.streams(seed)["controllers"])
    script = np.random.default_rng(1000 + n)
    rec: dict[str, list[np.ndarray]] = {f: [] for f in FIELDS}
    h = hashlib.sha256()
    per_tick: list[np.ndarray] = []  # digest of each tick's observation (for obs_blocks)
    for k in range(ticks):
        if task == "learned" and k % SELECT_EVERY == 0:
            ctrl.select(script.integers(0, len(LEARNED_BEHAVIORS), size=n))
        _digest_obs(h, obs)
        tick_h = hashlib.blake2b(digest_size=TICK_DIGEST)
        _digest_obs(tick_h, obs)
        per_tick.append(np.frombuffer(tick_h.digest(), dtype=np.uint8))
        cmd = ctrl.step(obs)
        rec["v"].append(cmd.v.copy())
        rec["w"].append(cmd.w.copy())
        rec["grip"].append(np.asarray(cmd.grip, dtype=bool).copy())
        rec["tx"].append(np.asarray(cmd.tx, dtype=bool).copy())
        rec["tx_packets"].append(np.asarray(cmd.tx_packets, dtype=np.uint8).copy())
        rec["active"].append(ctrl.active_index.astype(np.int16))
        rec["conditions"].append(ctrl.conditions.copy())
        rec["events"].append(ctrl.events.copy())
        rec["home_distance"].append(ctrl.home_distance.copy())
        rec["intruder_distance"].append(ctrl.intruder_distance.copy())
        obs = sim.step(cmd)
    _digest_obs(h, obs)
    out = {f: np.stack(v) for f, v in rec.items()}
    out["obs_sha256"] = np.frombuffer(h.digest(), dtype=np.uint8).copy()
    out["obs@ticks"] = np.stack(per_tick)
    for f in TICK_FIELDS:
        out[f"{f}@ticks"] = tick_digests(out[f])
    return out


def tick_digests(a: np.ndarray) -> np.ndarray:
    """``(ticks, TICK_DIGEST)`` uint8: a short BLAKE2b of each tick's raw bytes."""
    return np.stack([np.frombuffer(hashlib.blake2b(np.ascontiguousarray(row).tobytes(), digest_size=TICK_DIGEST)
                                   .digest(), dtype=np.uint8) for row in a])


def physics_build() -> str:
    """The build the golden data depend on in their last bits: pymunk's wheel (per Python version) and machine.

    The same pymunk version compiled for another Python can round differently in its contact solver, and the
    runs then drift apart by a few ULPs within a hundred ticks.
    """
    import platform
    import sys

    import pymunk

    return (f"pymunk {pymunk.version} chipmunk {pymunk.chipmunk_version} python {sys.version_info[0]}."
            f"{sys.version_info[1]} {platform.machine()}")


def block_digests(a: np.ndarray, block: int = BLOCK) -> np.ndarray:
    """``(ceil(ticks / block), 16)`` uint8: BLAKE2b-128 of each block of ticks' raw bytes (dtype and shape included)."""
    a = np.ascontiguousarray(a)
    out = []
    for k in range(0, a.shape[0], block):
        part = np.ascontiguousarray(a[k:k + block])
        h = hashlib.blake2b(digest_size=16)
        h.update(str(part.dtype).encode() + str(part.shape).encode())
        h.update(part.tobytes())
        out.append(np.frombuffer(h.digest(), dtype=np.uint8))
    return np.stack(out)


def pack(task: str, n: int, rec: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
    """The stored form of one run: digests of every field, full arrays of some."""
    data = {f"{task}/{n}/obs_sha256": rec["obs_sha256"]}
    for f in ("obs", *TICK_FIELDS):
        data[f"{task}/{n}/{f}@ticks"] = rec[f"{f}@ticks"]
    for f in FIELDS:
        data[f"{task}/{n}/{f}@digest"] = block_digests(rec[f])
        if f in DISCRETE or (f in ("v", "w") and n <= FULL_FLOAT_MAX_N):
            data[f"{task}/{n}/{f}"] = rec[f]
    return data


def cases() -> list[tuple[str, int]]:
    return [(task, n) for task in TASKS for n in COUNTS]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--out", type=Path, default=Path(__file__).resolve().parents[1] / "test/data/behaviors_golden.npz")
    args = ap.parse_args()
    data: dict[str, np.ndarray] = {"meta/physics_build": np.frombuffer(physics_build().encode(), dtype=np.uint8)}
    for task, n in cases():
        data.update(pack(task, n, run(task, n)))
    args.out.parent.mkdir(parents=True, exist_ok=True)
    np.savez_compressed(args.out, **data)
    print(f"wrote {args.out} ({args.out.stat().st_size / 1024:.0f} KB, {len(cases())} cases)")


if __name__ == "__main__":
    main()
