"""Following (thesis sections 4.3, 4.4.2 and 4.5.1; Figures 4-12 to 4-17).

Set-up
    A walled square arena (``arena`` m, default 6 m) without pucks.  Two or
    three robots start in a queue at the arena centre, one behind the other
    ``spacing`` m apart (centre to centre; with 0.30 m robots the follower's
    fork tip is 0.25 m behind its leader, inside the IR following range),
    all facing the same random direction.  Every robot runs the ``follow``
    task: a robot with a kin robot ahead (behind-kin?, from the radio)
    follows it (IR tropotaxis, Algorithm 4.4, and the steer-to-leader law),
    the robot with nobody ahead leads by safe-wandering, so the leader "moves
    about randomly" as in Figure 4-13.

Following, from ground truth (section 4.3)
    Follower j follows its leader i (the robot ahead of it in the initial
    queue) at a tick when

    * ``d_ij <= delta_follow`` (default: the behavior's δ_follow, 0.9 m), and
    * the leader lies within ±θ of the follower's direction of motion:
      ``dp_j/dt · (p_i - p_j) >= ||dp_j/dt|| ||p_i - p_j|| cos θ`` with θ =
      ``theta`` (default: the behavior's evaluation θ, 0.5 rad).  The
      direction of motion is the true velocity's direction when the robot
      moves faster than 1 cm/s, else its true heading (a follower waiting
      behind a stopped leader keeps following).

    The pair's uninterrupted following duration is the time from the start
    until the condition first fails for longer than ``grace`` s (a
    follower's oscillation to keep the leader in IR range, Figure 4-12, is no
    failure); the duration is counted up to the start of that failing spell.
    A pair still following at the cap (``duration``) is right-censored.  A
    trial ends when every pair has failed or at the cap.

Measures: the duration per pair (trials.jsonl), per trial the mean over its
pairs and, for three robots, the time the whole queue stayed intact (until
the first pair failed).
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np

from . import chapter4_common as c4
from . import stats
from .base import (
    ARENA_SIDE,
    DIFFERS,
    FIGDIR,
    PARTLY,
    REPRODUCED,
    Analysis,
    Experiment,
    OptionRange,
    Protocol,
    Range,
    at_least,
    positive,
)

DEFAULT_OPTIONS: dict[str, Any] = {
    "arena": 6.0,  # square arena side, m
    "sizes": [2, 3],  # queue lengths (capped by --robots)
    "spacing": 0.55,  # initial centre-to-centre distance in the queue, m
    "delta_follow": 0.9,  # δ_follow of the ground-truth test, m (behavior default follow.delta_follow)
    "theta": 0.5,  # θ of the ground-truth test, rad (behavior default follow.theta)
    "grace": 1.0,  # a pair fails when the test is false for longer than this, s
    "nearly_identical": 0.25,  # |mean3 - mean2| / mean2 below this counts as nearly identical
}

#: The allowed values of every option (the runner refuses others before any trial; ``experiment list`` shows them).
OPTION_RANGES: dict[str, OptionRange] = {
    "arena": ARENA_SIDE,
    "sizes": at_least(2),  # a queue has a leader and at least one follower
    "spacing": positive("m"),
    "delta_follow": positive("m"),
    "theta": Range(low=0.0, low_open=True, high=math.pi, unit="rad"),
    "grace": at_least(0.0, "s"),  # 0: a pair fails the first tick its test is false
    "nearly_identical": at_least(0.0),
}

_MOVING = 0.01  # m/s


def following_now(poses: np.ndarray, velocities: np.ndarray, follower: np.ndarray, leader: np.ndarray,
                  delta: float, theta: float) -> np.ndarray:
    """Section 4.3's following test for each (follower, leader) pair on true poses and velocities."""
    rel = poses[leader, :2] - poses[follower, :2]
    d = np.hypot(rel[:, 0], rel[:, 1])
    v = velocities[follower, :2]
    speed = np.hypot(v[:, 0], v[:, 1])
    heading = np.column_stack([np.cos(poses[follower, 2]), np.sin(poses[follower, 2])])
    direction = np.where((speed > _MOVING)[:, None], v / np.maximum(speed, 1e-12)[:, None], heading)
    along = (direction * rel).sum(axis=1)
    return (d <= delta) & (along >= d * math.cos(theta))


def queue_poses(n: int, arena: float, spacing: float, heading: float) -> np.ndarray:
    """``n`` robots one behind the other along ``heading`` centred on the arena; robot 0 leads."""
    u = np.array([math.cos(heading), math.sin(heading)])
    offs = ((n - 1) / 2.0 - np.arange(n))[:, None] * spacing * u
    xy = arena / 2.0 + offs
    return np.column_stack([xy, np.full(n, heading)])


def _finding(welch: dict[str, Any], logrank: dict[str, Any]) -> str:
    """What the two tests say about the difference, for the section."""
    if welch["significant"] or logrank["significant"]:
        return "a significant difference"
    if not (math.isfinite(welch["p_value"]) or math.isfinite(float(logrank["p_value"]))):
        return "too few trials to test the difference (at least 2 per size needed)"
    return "no significant difference"


class FollowingExperiment(Experiment):
    name = "following"
    title = "following: mean uninterrupted following duration, 2 vs 3 robots (Figs. 4-16, 4-17)"
    claim = (
        "A robot follows while it keeps its leader within an angle θ ahead (section 4.3); repeatability and "
        "robustness were measured as the average uninterrupted following duration, i.e. the average time to "
        "failure (section 4.5.1). The mean following time for two robots (Figure 4-16) is nearly identical to "
        "that for three (Figure 4-17), as expected, since following is a completely local behavior between two "
        "agents: pairs fail independently, and agents can be added to the ends of the queue without affecting "
        "the rest."
    )
    protocol = Protocol(trials=20, robots=3, duration=300.0, options=dict(DEFAULT_OPTIONS))
    option_ranges = OPTION_RANGES

    def cells(self, protocol: Protocol) -> list[dict[str, Any]]:
        sizes = [n for n in c4.sizes_up_to(protocol.options["sizes"], protocol.robots) if n >= 2]
        if not sizes:
            raise ValueError("following needs queues of at least 2 robots")
        return [{"robots": n} for n in sizes]

    # ------------------------------------------------------------------ trial
    def trial(self, config: dict[str, Any], seed: int) -> dict[str, Any]:
        from nerd_herd_ros import rng as rngmod
        from nerd_herd_ros.behaviors.controller import make_controller
        from nerd_herd_ros.sim.simulator import Simulator

        n = int(config["robots"])
        arena = float(config["arena"])
        delta = float(config["delta_follow"])
        theta = float(config["theta"])
        grace = float(config["grace"])
        cfg = c4.world(arena, n, "random")
        sim = Simulator(cfg)
        sim.reset(seed)
        heading = float(c4.own_rng(seed, 3).uniform(-math.pi, math.pi))
        obs = c4.place(sim, queue_poses(n, arena, float(config["spacing"]), heading))
        ctl = make_controller("follow", n, rng=rngmod.streams(seed)["controllers"])
        follower = np.arange(1, n)
        leader = np.arange(0, n - 1)
        dt = float(sim.dt)
        bad = np.zeros(n - 1)  # seconds the test has been false in a row
        failed_at = np.full(n - 1, np.nan)

        def on_tick(gt: Any, _odo: Any) -> None:
            ok = following_now(gt.poses, gt.velocities, follower, leader, delta, theta)
            live = np.isnan(failed_at)
            bad[:] = np.where(ok, 0.0, bad + dt)
            fail = live & (bad > grace + 1e-9)
            failed_at[fail] = gt.t - bad[fail]

        ticks = int(round(float(config["duration"]) / dt))
        t_end, _odo, gt = c4.run_controller(sim, ctl, obs, ticks, lambda g: bool(np.isfinite(failed_at).all()),
                                            on_tick)
        cap = float(ticks * dt)
        censored = np.isnan(failed_at)
        durations = np.where(censored, cap, np.maximum(failed_at, 0.0))
        return {
            "pairs": n - 1,
            "mean_pair_duration_s": float(durations.mean()),
            "queue_intact_s": float(durations.min()),
            "censored_pairs": int(censored.sum()),
            "trial_end_s": float(gt.t),
            "robot_collisions": int(gt.robot_collisions),
            "pair_duration_s": np.round(durations, 1).tolist(),
            "pair_censored": censored.tolist(),
        }

    # ---------------------------------------------------------------- analyse
    def analyse(self, rows: list[dict[str, Any]], protocol: Protocol, out_dir: Path) -> Analysis:
        o = protocol.options
        cap = protocol.duration
        sizes = sorted({int(r["robots"]) for r in rows})
        by = {n: c4.select(rows, robots=n) for n in sizes}
        pair = {n: [d for r in by[n] for d in r["pair_duration_s"]] for n in sizes}
        cens = {n: [bool(c) for r in by[n] for c in r["pair_censored"]] for n in sizes}
        trial_mean = {n: c4.column(by[n], "mean_pair_duration_s") for n in sizes}
        per_size = {str(n): {"pairs": c4.summary(pair[n]), "trial_mean": c4.summary(trial_mean[n]),
                             "queue_intact": c4.summary(c4.column(by[n], "queue_intact_s")),
                             "censored_share": stats.mean([float(c) for c in cens[n]])} for n in sizes}

        tests: dict[str, Any] = {}
        close = None
        all_censored = bool(rows) and all(all(cens[n]) for n in sizes)
        if 2 in sizes and 3 in sizes:
            w = stats.compare(trial_mean[2], trial_mean[3])
            lr = c4.logrank(pair[2], cens[2], pair[3], cens[3])
            rel = w.difference / w.mean_a if w.mean_a else math.nan
            tests = {"welch_trial_means": w.as_dict(), "logrank_pairs": lr, "relative_difference": rel,
                     "ratio": c4.ratio_ci(trial_mean[3], trial_mean[2], seed=3)}
            close = bool(math.isfinite(rel) and abs(rel) <= float(o["nearly_identical"]))
            significant = bool(w.significant or lr["significant"])
            # "no significant difference" counts only if a test could be run (fewer than two trials or pairs
            # per size: both p-values n/a, no evidence either way)
            tested = math.isfinite(w.p_value) or math.isfinite(float(lr["p_value"]))
            if not tested or all_censored:  # every pair still following at the cap: the durations are the cap
                verdict = PARTLY
            elif not significant and close:
                verdict = REPRODUCED
            elif not significant or close:
                verdict = PARTLY
            else:
                verdict = DIFFERS
        else:
            verdict = PARTLY

        pyplot = c4.plt()
        fig, axes = pyplot.subplots(1, len(sizes), figsize=(3.3 * len(sizes), 2.8), dpi=100, sharey=True)
        axes = np.atleast_1d(axes)
        for ax, n in zip(axes, sizes, strict=True):
            vals = trial_mean[n]
            x = np.arange(1, len(vals) + 1)
            ax.bar(x, vals, color="#5b8fc9", edgecolor="black", lw=0.4)
            m = stats.mean(vals)
            ax.axhline(m, color="black", ls="--", lw=1)
            ax.axhline(cap, color="#b03a2e", ls=":", lw=0.8)
            ax.set_xlabel("trial")
            ax.set_title(f"{n} robots: mean {m:.0f} s (dashed)", fontsize=8)
            ax.tick_params(labelsize=7)
        axes[0].set_ylabel("uninterrupted following, s")
        fig.suptitle("Following (Figs. 4-16, 4-17): per trial, mean over its pairs; cap dotted", fontsize=8)
        fig.tight_layout()
        fig.savefig(out_dir / "figure_4_16_17.png")
        pyplot.close(fig)

        table = [[n, len(by[n]), len(pair[n]), c4.cell_text(pair[n]), c4.cell_text(trial_mean[n]),
                  f"{100 * per_size[str(n)]['censored_share']:.0f} %",
                  c4.cell_text(c4.column(by[n], "queue_intact_s")) if n > 2 else "= pair"] for n in sizes]
        out = [
            f"Set-up: a {o['arena']:g} m × {o['arena']:g} m walled arena, no pucks; queues of "
            f"{' and '.join(map(str, sizes))} robots start one behind the other {o['spacing']:g} m apart at the "
            f"arena centre facing a random direction; every robot runs the `follow` task (the front robot "
            f"safe-wanders, the others follow by IR and radio). Following is tested on ground truth every 0.1 s "
            f"(section 4.3): the leader within δ_follow = {o['delta_follow']:g} m and within ±θ = {o['theta']:g} rad "
            f"of the follower's direction of motion (its true velocity, or its heading when slower than 1 cm/s). "
            f"A pair's uninterrupted duration ends when the test has been false for more than {o['grace']:g} s; "
            f"pairs still following at {cap:g} s are censored there.",
            "",
            f"![Figures 4-16 and 4-17]({FIGDIR}figure_4_16_17.png)",
            "",
            c4.md_table(["robots", "trials", "pairs", "duration per pair, s, mean ± sd (95 % CI)",
                         "per-trial mean over pairs, s", "pairs censored at the cap", "whole queue intact, s"], table),
            "",
        ]
        if tests:
            w = tests["welch_trial_means"]
            lr = tests["logrank_pairs"]
            ratio = tests["ratio"]
            out += [
                f"Three vs two robots: per-trial mean {w['mean_b']:.1f} vs {w['mean_a']:.1f} s "
                f"({100 * tests['relative_difference']:+.0f} %, ratio {ratio['ratio']:.2f}, 95 % bootstrap CI "
                f"{c4.fmt(ratio['ci_low'], '.2f')}–{c4.fmt(ratio['ci_high'], '.2f')}); Welch t-test on the trial "
                f"means p "
                f"{c4.fmt_p(w['p_value'])}, log-rank test on the censored pair durations p {c4.fmt_p(lr['p_value'])}"
                f" — {_finding(w, lr)}. "
                f"We call the means nearly identical when they differ by at most "
                f"{100 * float(o['nearly_identical']):.0f} % of the two-robot mean: "
                + ("they do." if close else "they do not.")
                + (f" The 95 % interval of the ratio is wide ({c4.fmt(ratio['ci_low'], '.2f')}–"
                   f"{c4.fmt(ratio['ci_high'], '.2f')}): with "
                   f"{len(trial_mean[2])} trials per size the data cannot exclude differences of that size either "
                   "way. " if _wide(ratio, float(o["nearly_identical"])) else " ")
                + (f"Every pair was still following at the {cap:g}-s cap, so every duration is the cap and the "
                   "comparison says nothing about how long following lasts: run longer trials (--duration). "
                   if all_censored else "")
                + "By position in the queue of three: "
                + ", ".join(f"pair {k + 1} (robot {k + 1} behind robot {k}) {stats.mean(v):.1f} s"
                            for k, v in enumerate(zip(*[r["pair_duration_s"] for r in by[3]], strict=True)))
                + ". The queue of three as a whole stays intact only until its first pair fails, which is shorter "
                "than one pair's duration: the pairs fail separately.",
                "",
            ]
        out += [
            "### Departures from the thesis and choices where it is silent",
            "",
            "- The thesis's durations were measured on the real robots; here in the simulator, with its IR, radio "
            "and steering error models. The thesis gives neither θ nor δ_follow nor how a momentary loss was "
            f"scored; this project uses the behavior's own θ and δ_follow and a {o['grace']:g} s grace period.",
            "- How the thesis's trials started and ended is not given; here every trial starts with a formed queue "
            f"and is capped at {cap:g} s (Figures 4-12 and 4-13 show runs of 4 to 5 minutes).",
            "",
        ]
        lines = ["Following: uninterrupted duration (s)",
                 *[f"  {n} robots: per pair {c4.text(pair[n])}; per trial {c4.text(trial_mean[n])}; censored "
                   f"{100 * per_size[str(n)]['censored_share']:.0f} %" for n in sizes]]
        if tests:
            lines.append(f"  3 vs 2: Welch p {c4.fmt_p(tests['welch_trial_means']['p_value'])}, log-rank p "
                         f"{c4.fmt_p(tests['logrank_pairs']['p_value'])}, relative difference "
                         f"{100 * tests['relative_difference']:+.0f} %")
        headline = {"sizes": sizes, "cap_s": cap, "per_size": per_size, "tests": tests, "nearly_identical": close}
        return Analysis(headline=headline, verdict=verdict, section="\n".join(out), figures=["figure_4_16_17.png"],
                        printed="\n".join(lines))


__all__ = ["DEFAULT_OPTIONS", "OPTION_RANGES", "FollowingExperiment", "following_now", "queue_poses"]


def _wide(ratio: dict[str, Any], tolerance: float) -> bool:
    """Whether the ratio's 95 % interval is wider than the "nearly identical" tolerance (or unknown)."""
    low, high = float(ratio["ci_low"]), float(ratio["ci_high"])
    return not (math.isfinite(low) and math.isfinite(high)) or high - low > tolerance
