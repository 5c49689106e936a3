"""Flocking (thesis section 5.2.1, Algorithm 5.1): flocking vs individual homing, stability vs size, a barrier.

World
    A walled corridor ``length`` × ``width`` m (default 10 × 6) with a square
    home region (``home_side``, 3 m) at its left end, centred across it; the
    robots start at random in a ``home_side``-tall region at the right end.
    The robots' knowledge of home (``BehaviorParams.home.region``) is the
    world's home region.  The barrier of the split experiment is 0.2 × 0.6 m
    -- "roughly the size of two robots" -- across the corridor's middle, as in
    ``test/test_behaviors_compound.py``.

Parts (cells)
    * ``race``: ``home`` (Algorithm 4.8, every robot greedily homing) and
      ``flock`` (Algorithm 5.1) for each group size of ``race_sizes``;
    * ``stability``: more flock sizes (``stability_sizes`` not in the race);
    * ``barrier``: ``barrier_robots`` flocking robots with the barrier in
      their way, ``barrier_trials`` trials.

Measures (ground truth, sampled every ``sample`` s)
    * time until every robot's centre is inside the home region (the trial
      stops then; at the cap it is censored), first and mean arrival times,
      path length until arrival over the straight-line distance to home,
      robot-robot collisions;
    * flock stability: the group *is a flock* when the robots form one group
      under links shorter than δ_flock (the thesis's "all of the agents within
      sensing range of each other must stay within a flocking range from their
      neighbors", section 5.1.1).  From the moment it first is one (formation)
      until the first robot reaches home (transit), *stability* is the share
      of samples in which it is one flock; also the number of splits, the
      uninterrupted flocking duration after formation, and -- the criterion
      suggested in the issue -- the share of samples in which every robot is
      within δ_flock of the flock's centroid;
    * barrier: which side of the barrier each robot passed (split = both
      sides used), and whether and how soon after the last robot passed the
      group was one flock again (rejoined).
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np

from . import chapter5_common as c5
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
    at_least,
    positive,
)

DEFAULT_OPTIONS: dict[str, Any] = {
    "length": 10.0,  # corridor length (x), m
    "width": 6.0,  # corridor width (y), m
    "home_side": 3.0,  # side of the square home region at the left end, m
    "race_sizes": [3, 5, 10, 15, 20],  # group sizes of flocking vs homing
    "stability_sizes": [2, 3, 4, 5, 6, 8],  # flock sizes of the stability comparison (race sizes join them)
    "barrier_robots": 5,  # flock size of the barrier experiment (Figures 5-10, 5-11: five robots)
    "barrier_trials": 20,  # trials of the barrier experiment
    "sample": 0.5,  # s between ground-truth samples
}

#: The allowed values of every option (the runner refuses others before any trial; ``experiment list`` shows them).
OPTION_RANGES: dict[str, OptionRange] = {
    "length": ARENA_SIDE,
    "width": ARENA_SIDE,
    "home_side": positive("m"),
    "race_sizes": at_least(1),
    "stability_sizes": at_least(2),  # a flock of one has no stability to compare
    "barrier_robots": at_least(2),
    "barrier_trials": at_least(0),  # 0: no barrier experiment
    "sample": positive("s"),
}
SMALL_FLOCK = 4  # thesis: "flocks of four or fewer agents were less stable"


def geometry(config: dict[str, Any]) -> dict[str, list[float]]:
    """Home, start region and barrier rectangles of a trial."""
    length, width, side = float(config["length"]), float(config["width"]), float(config["home_side"])
    mid = width / 2.0
    return {
        "home": [0.0, mid - side / 2, side, mid + side / 2],
        "start": [length - side, mid - side / 2, length - 0.3, mid + side / 2],
        "barrier": [length / 2 - 0.1, mid - 0.3, length / 2 + 0.1, mid + 0.3],
    }


def world(config: dict[str, Any], barrier: bool) -> dict[str, Any]:
    g = geometry(config)
    return {
        "arena": {"width": float(config["length"]), "height": float(config["width"]), "home": g["home"],
                  "obstacles": g["barrier"] if barrier else []},
        "robots": {"count": int(config["robots"]), "start": "region", "start_region": g["start"]},
        "pucks": {"count": 0},
    }


def box_distance(xy: np.ndarray, box: list[float]) -> np.ndarray:
    x0, y0, x1, y1 = box
    dx = np.maximum(np.maximum(x0 - xy[:, 0], 0.0), xy[:, 0] - x1)
    dy = np.maximum(np.maximum(y0 - xy[:, 1], 0.0), xy[:, 1] - y1)
    return np.hypot(dx, dy)


def run_flock_trial(config: dict[str, Any], seed: int, stop_perturbed: float | None = None,
                    poses: np.ndarray | None = None) -> dict[str, Any]:
    """One seeded trial of ``config["task"]`` (``home`` or ``flock``) in the corridor world.

    ``poses``: given initial poses ``(n, 3)`` instead of the seeded random start (repeatability).

    ``stop_perturbed``: if given, robot 0 fails (stands still) from that simulated time on, the
    perturbation of the stability criterion (section 4.1.1, Figure 5-10); it is then left out of the
    measures of the others (arrival, flock).
    """
    from nerd_herd_ros.behaviors.params import BehaviorParams

    n = int(config["robots"])
    task = str(config.get("task", "flock"))
    part = str(config.get("part", "race"))
    g = geometry(config)
    barrier = part == "barrier"
    cfg = c5.sim_config(world(config, barrier), config)
    params = {"home": {"region": g["home"]}}
    delta = BehaviorParams().flock.delta_flock
    sim, ctl, obs = c5.start(task, cfg, seed, params)
    if poses is not None:
        obs = c5.place(sim, poses)
    dt = cfg.dt
    every = max(1, int(round(float(config["sample"]) / dt)))
    ticks = int(round(float(config["duration"]) / dt))
    live = np.ones(n, dtype=bool)
    fail_tick = None if stop_perturbed is None else int(round(stop_perturbed / dt))

    gt = sim.ground_truth()
    xy0 = gt.poses[:, :2].copy()
    last = xy0.copy()
    path = np.zeros(n)
    arrive = np.full(n, np.nan)
    path_at = np.full(n, np.nan)
    straight = box_distance(xy0, g["home"])
    formed = math.nan
    flags: list[bool] = []  # one flock, transit samples after formation
    centroid_ok: list[bool] = []
    bx, mid = 0.5 * (g["barrier"][0] + g["barrier"][2]), float(config["width"]) / 2
    side = np.zeros(n)
    crossed_at = math.nan
    rejoin = math.nan
    max_groups = 1
    track: list[list[list[float]]] = []
    prev_x = xy0[:, 0].copy()
    all_home = math.nan
    for k in range(ticks):
        cmd = ctl.step(obs)
        if fail_tick is not None and k >= fail_tick:
            live[0] = False
            cmd.v[0] = 0.0
            cmd.w[0] = 0.0
        obs = sim.step(cmd)
        if (k + 1) % every:
            continue
        gt = sim.ground_truth()
        t = float(gt.t)
        xy = gt.poses[:, :2]
        path += np.hypot(*(xy - last).T)
        last = xy.copy()
        home = c5.in_box(xy, g["home"])
        new = home & np.isnan(arrive)
        arrive[new] = t
        path_at[new] = path[new]
        sub = xy[live]
        groups = c5.components(sub, delta)
        one = groups == 1
        if math.isnan(formed) and one:
            formed = t
        if not math.isnan(formed) and not home[live].any():
            flags.append(one)
            cen = sub.mean(axis=0)
            centroid_ok.append(bool((np.hypot(*(sub - cen).T) < delta).all()))
        if barrier:
            if len(track) < 400 and (k + 1) % (4 * every) == 0:
                track.append(np.round(xy, 2).tolist())
            cross = (prev_x >= bx) & (xy[:, 0] < bx) & (side == 0)
            side[cross] = np.where(xy[cross, 1] >= mid, 1.0, -1.0)
            prev_x = xy[:, 0].copy()
            if math.isnan(crossed_at):
                max_groups = max(max_groups, groups)
                if (side != 0).all():
                    crossed_at = t
            if not math.isnan(crossed_at) and math.isnan(rejoin) and one:
                rejoin = t - crossed_at
        if home[live].all():
            all_home = t
            break
    gt = sim.ground_truth()
    arr = arrive[live]
    intact = c5.streaks(flags, every * dt)
    first_split = math.nan
    if flags:
        first_split = (flags.index(False) if False in flags else len(flags)) * every * dt
    ratio = path_at[live] / np.maximum(straight[live], 1e-6)
    out: dict[str, Any] = {
        "all_home_s": all_home,
        "reached": bool(np.isfinite(all_home)),
        "arrived": int(np.isfinite(arr).sum()),
        "first_arrival_s": float(np.nanmin(arr)) if np.isfinite(arr).any() else math.nan,
        "mean_arrival_s": float(np.nanmean(arr)) if np.isfinite(arr).any() else math.nan,
        "path_ratio": float(np.nanmean(ratio)) if np.isfinite(ratio).any() else math.nan,
        "robot_collisions": int(gt.robot_collisions),
        "wall_contacts": int(gt.wall_contacts),
        "formed_s": formed,
        "transit_samples": len(flags),
        "stability": float(np.mean(flags)) if flags else math.nan,
        "centroid_stability": float(np.mean(centroid_ok)) if centroid_ok else math.nan,
        "splits": int(sum(1 for a, b in zip(flags, flags[1:], strict=False) if a and not b)),
        "intact_s": first_split,
        "intact_censored": bool(flags and False not in flags),
        "longest_intact_s": max(intact) if intact else 0.0,
        "sim_s": float(gt.t),
    }
    if barrier:
        out.update({
            "passed": bool((side != 0).all()),
            "split": bool((side > 0).any() and (side < 0).any()),
            "rejoined": bool(np.isfinite(rejoin)),
            "rejoin_s": rejoin,
            "groups_passing": int(max_groups),
            "sides": side.astype(int).tolist(),
            "track": track,
        })
    return out


class FlockingExperiment(Experiment):
    name = "flocking"
    title = "flocking vs individual homing, flock stability vs size, splitting around a barrier (section 5.2.1)"
    claim = (
        "Flocking (Algorithm 5.1) is \"much more efficient than individualistic homing as the number of homing agents "
        "increases\": all of the agents get to the destination faster than with greedy homing. \"Small flocks, "
        "consisting of four or fewer agents, were less stable, while larger flocks remained stable\". A barrier "
        "roughly the size of two robots in front of the moving flock: \"the flock split into two groups around the "
        "obstacle and rejoined on the other side\" (section 5.2.1, Figures 5-10 to 5-13)."
    )
    protocol = Protocol(trials=8, robots=20, duration=600.0, options=dict(DEFAULT_OPTIONS))
    option_ranges = OPTION_RANGES

    def cells(self, protocol: Protocol) -> list[dict[str, Any]]:
        o = protocol.options
        cap = int(protocol.robots)
        race = sorted({int(n) for n in o["race_sizes"] if 1 <= int(n) <= cap})
        out: list[dict[str, Any]] = []
        # largest groups first: the longest trials start first and the workers finish together
        for n in reversed(race):
            out.append({"part": "race", "task": "home", "robots": n})
            out.append({"part": "race", "task": "flock", "robots": n})
        b = int(o["barrier_robots"])
        if 2 <= b <= cap and int(o["barrier_trials"]) > 0:
            out.append({"part": "barrier", "task": "flock", "robots": b, "trials": int(o["barrier_trials"])})
        for n in sorted({int(n) for n in o["stability_sizes"] if 2 <= int(n) <= cap} - set(race), reverse=True):
            out.append({"part": "stability", "task": "flock", "robots": n})
        return out

    def trial(self, config: dict[str, Any], seed: int) -> dict[str, Any]:
        return run_flock_trial(config, seed)

    def analyse(self, rows: list[dict[str, Any]], protocol: Protocol, out_dir: Path) -> Analysis:
        import warnings

        with warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)
            return analyse(self, rows, protocol, out_dir)


# ------------------------------------------------------------------------------------------------ analysis


def _censored_times(rows: list[dict[str, Any]], cap: float) -> list[float]:
    """Time until all are home; trials that did not finish count at the cap (a lower bound)."""
    return [cap if r["all_home_s"] is None or not math.isfinite(float(r["all_home_s"])) else float(r["all_home_s"])
            for r in rows]


def analyse(exp: Experiment, rows: list[dict[str, Any]], protocol: Protocol, out_dir: Path) -> Analysis:
    cap = float(protocol.duration)
    o = protocol.options
    race_n = sorted({int(r["robots"]) for r in rows if r["part"] == "race"})
    # ---- race
    race: list[dict[str, Any]] = []
    for n in race_n:
        h = [r for r in rows if r["part"] == "race" and r["task"] == "home" and int(r["robots"]) == n]
        f = [r for r in rows if r["part"] == "race" and r["task"] == "flock" and int(r["robots"]) == n]
        th, tf = _censored_times(h, cap), _censored_times(f, cap)
        cmp = stats.compare(th, tf)
        race.append({"robots": n, "home": c5.summary(th), "flock": c5.summary(tf), "test": cmp,
                     "home_unfinished": sum(not r["reached"] for r in h),
                     "flock_unfinished": sum(not r["reached"] for r in f),
                     "home_mean_arrival": c5.summary(c5.column(h, "mean_arrival_s")),
                     "flock_mean_arrival": c5.summary(c5.column(f, "mean_arrival_s")),
                     "home_path_ratio": c5.summary(c5.column(h, "path_ratio")),
                     "flock_path_ratio": c5.summary(c5.column(f, "path_ratio")),
                     "home_collisions": c5.summary(c5.column(h, "robot_collisions")),
                     "flock_collisions": c5.summary(c5.column(f, "robot_collisions")),
                     "th": th, "tf": tf})
    adj = c5.holm([x["test"].p_value for x in race])
    for x, p in zip(race, adj, strict=True):
        x["p_holm"] = p
        x["flock_faster"] = bool(x["test"].difference < 0 and math.isfinite(p) and p < stats.ALPHA)
        x["home_faster"] = bool(x["test"].difference > 0 and math.isfinite(p) and p < stats.ALPHA)
    # advantage (home - flock mean time) grows with N?
    ratio_trend = c5.trend([x["robots"] for x in race for _ in x["tf"]],
                           [t / max(x["home"]["mean"], 1e-9) for x in race for t in x["tf"]]) if race else None
    # ---- stability
    flock_rows = [r for r in rows if r["task"] == "flock" and r["part"] in ("race", "stability")]
    sizes = sorted({int(r["robots"]) for r in flock_rows})
    stab = []
    for n in sizes:
        sub = [r for r in flock_rows if int(r["robots"]) == n]
        stab.append({"robots": n, "stability": c5.summary(c5.column(sub, "stability")),
                     "centroid": c5.summary(c5.column(sub, "centroid_stability")),
                     "splits": c5.summary(c5.column(sub, "splits")),
                     "intact": c5.summary(c5.column(sub, "intact_s")),
                     "formed": c5.summary(c5.column(sub, "formed_s")),
                     "never_formed": sum(1 for r in sub if r["formed_s"] is None or not math.isfinite(
                         float(r["formed_s"]))),
                     "values": c5.column(sub, "stability")})
    small = [v for s in stab if s["robots"] <= SMALL_FLOCK for v in s["values"]]
    large = [v for s in stab if s["robots"] > SMALL_FLOCK for v in s["values"]]
    small_vs_large = stats.compare(small, large)
    small_splits = [float(r["splits"]) for r in flock_rows if int(r["robots"]) <= SMALL_FLOCK]
    large_splits = [float(r["splits"]) for r in flock_rows if int(r["robots"]) > SMALL_FLOCK]
    splits_cmp = stats.compare(small_splits, large_splits)
    stab_trend = c5.trend([float(r["robots"]) for r in flock_rows], c5.column(flock_rows, "stability"))
    small_less_stable = bool(small_vs_large.significant and small_vs_large.difference > 0)
    # ---- barrier
    bar = [r for r in rows if r["part"] == "barrier"]
    nb = len(bar)
    k_split = sum(bool(r["split"]) for r in bar)
    k_rejoin = sum(bool(r["rejoined"]) for r in bar)
    k_both = sum(bool(r["split"]) and bool(r["rejoined"]) for r in bar)
    k_passed = sum(bool(r["passed"]) for r in bar)
    barrier = {
        "trials": nb, "passed": k_passed, "split": k_split, "rejoined": k_rejoin, "split_and_rejoined": k_both,
        "split_and_rejoined_ci": list(c5.proportion_ci(k_both, nb)) if nb else [math.nan, math.nan],
        "rejoin_s": c5.summary(c5.column(bar, "rejoin_s")),
        "all_home_s": c5.summary(_censored_times(bar, cap)) if bar else c5.summary([]),
        "groups_passing": c5.summary(c5.column(bar, "groups_passing")),
    }
    # ---- verdicts per part
    big = [x for x in race if x["robots"] >= 10]
    smallr = [x for x in race if x["robots"] <= 5]
    race_ok = bool(big) and all(x["flock_faster"] for x in big[-1:]) and not any(x["flock_faster"] for x in smallr)
    race_part = bool(big) and any(x["flock_faster"] for x in race)
    barrier_ok = nb > 0 and k_both >= 0.75 * nb
    barrier_part = nb > 0 and k_both >= 0.25 * nb
    parts = {"race": REPRODUCED if race_ok else (PARTLY if race_part else DIFFERS),
             "stability": REPRODUCED if small_less_stable else DIFFERS,
             "barrier": REPRODUCED if barrier_ok else (PARTLY if barrier_part else DIFFERS)}
    n_ok = sum(v == REPRODUCED for v in parts.values())
    verdict = REPRODUCED if n_ok == len(parts) else (PARTLY if n_ok or PARTLY in parts.values() else DIFFERS)

    figures = _figures(race, stab, bar, o, out_dir)
    headline = {
        "race": [{"robots": x["robots"], "home_all_home_s": x["home"], "flock_all_home_s": x["flock"],
                  "difference_s": x["test"].difference, "p": x["test"].p_value, "p_holm": x["p_holm"],
                  "flock_faster": x["flock_faster"], "home_faster": x["home_faster"],
                  "unfinished": {"home": x["home_unfinished"], "flock": x["flock_unfinished"]}} for x in race],
        "flock_time_over_home_trend": ratio_trend,
        "stability": [{"robots": s["robots"], "stability": s["stability"], "centroid_stability": s["centroid"],
                       "splits": s["splits"], "never_formed": s["never_formed"]} for s in stab],
        "small_vs_large_stability": small_vs_large.as_dict(),
        "small_vs_large_splits": splits_cmp.as_dict(),
        "stability_trend": stab_trend,
        "barrier": barrier,
        "parts": parts,
    }
    section = _section(race, stab, barrier, small, large, small_vs_large, splits_cmp, stab_trend, ratio_trend,
                       parts, o, cap)
    printed = _printed(race, stab, barrier, small_vs_large)
    return Analysis(headline=headline, verdict=verdict, section=section, figures=figures, printed=printed)


def _figures(race: list[dict[str, Any]], stab: list[dict[str, Any]], bar: list[dict[str, Any]],
             o: dict[str, Any], out_dir: Path) -> list[str]:
    plt = c5.plt()
    out = []
    if race:
        fig, ax = plt.subplots(figsize=(5.0, 3.4), dpi=100)
        xs = [x["robots"] for x in race]
        c5.errorbars(ax, xs, [x["th"] for x in race], "individual homing", color="#b03a2e")
        c5.errorbars(ax, xs, [x["tf"] for x in race], "flocking", color="#1f4e89")
        ax.set_xlabel("robots")
        ax.set_ylabel("time until all are home (s)")
        ax.set_title("Flocking vs homing (mean, 95 % CI)", fontsize=9)
        ax.legend(fontsize=8)
        c5.save(fig, out_dir / "flocking_vs_homing.png")
        out.append("flocking_vs_homing.png")
    if stab:
        fig, ax = plt.subplots(figsize=(5.0, 3.4), dpi=100)
        xs = [s["robots"] for s in stab]
        c5.errorbars(ax, xs, [s["values"] for s in stab], "one flock (δ_flock links)", color="#1f4e89")
        ax.axvspan(min(xs) - 0.5, SMALL_FLOCK + 0.5, color="#dddddd", alpha=0.6, lw=0)
        ax.set_ylim(0, 1.05)
        ax.set_xlabel("flock size")
        ax.set_ylabel("share of transit time as one flock")
        ax.set_title("Flock stability vs size (grey: thesis's ≤ 4)", fontsize=9)
        c5.save(fig, out_dir / "flock_stability.png")
        out.append("flock_stability.png")
    if bar and bar[0].get("track"):
        g = geometry({**o, "robots": len(bar[0]["sides"])})
        fig, ax = plt.subplots(figsize=(5.6, 3.4), dpi=100)
        tr = np.asarray(bar[0]["track"], dtype=float)
        for i in range(tr.shape[1]):
            ax.plot(tr[:, i, 0], tr[:, i, 1], lw=1)
        for key, color in (("home", "#cfe2cf"), ("barrier", "#333333")):
            x0, y0, x1, y1 = g[key]
            ax.add_patch(plt.Rectangle((x0, y0), x1 - x0, y1 - y0, color=color, alpha=0.8 if key == "barrier" else 0.5))
        ax.set_xlim(0, float(o["length"]))
        ax.set_ylim(0, float(o["width"]))
        ax.set_aspect("equal")
        ax.set_title(f"Barrier trial 0: sides {bar[0]['sides']}, rejoined {bar[0]['rejoined']}", fontsize=8)
        c5.save(fig, out_dir / "flock_barrier.png")
        out.append("flock_barrier.png")
    return out


def _printed(race: list[dict[str, Any]], stab: list[dict[str, Any]], barrier: dict[str, Any],
             sl: stats.Comparison) -> str:
    lines = ["Time until all robots are home (s), mean ± sd; Welch test, Holm-adjusted"]
    for x in race:
        lines.append(f"  N {x['robots']:>2}: homing {x['home']['mean']:6.1f} ± {c5.fmt(x['home']['std'])}, "
                     f"flocking {x['flock']['mean']:6.1f} ± {c5.fmt(x['flock']['std'])}, "
                     f"p_holm {c5.fmt_p(x['p_holm'])}")
    lines.append("Flock stability (share of transit as one flock)")
    for s in stab:
        lines.append(f"  N {s['robots']:>2}: {c5.fmt(s['stability']['mean'], '.3f')} ± "
                     f"{c5.fmt(s['stability']['std'], '.3f')} (n {s['stability']['n']})")
    lines.append(f"  N <= {SMALL_FLOCK} vs larger: {sl.mean_a:.3f} vs {sl.mean_b:.3f}, {sl.text()}")
    lines.append(f"Barrier: {barrier['split_and_rejoined']}/{barrier['trials']} split and rejoined "
                 f"(split {barrier['split']}, rejoined {barrier['rejoined']})")
    return "\n".join(lines)


def _section(race: list[dict[str, Any]], stab: list[dict[str, Any]], barrier: dict[str, Any], small: list[float],
             large: list[float], sl: stats.Comparison, splits_cmp: stats.Comparison, stab_trend: dict[str, Any],
             ratio_trend: dict[str, Any] | None, parts: dict[str, str], o: dict[str, Any], cap: float) -> str:
    from nerd_herd_ros.behaviors.params import BehaviorParams

    fp = BehaviorParams().flock
    g = geometry({**o, "robots": 1})
    out = [
        f"Set-up: a walled {o['length']:g} m × {o['width']:g} m corridor, home region {g['home']} (the robots' "
        f"home parameter is the same rectangle), robots starting at random in {g['start']}, ~"
        f"{g['start'][0] - g['home'][2]:.1f} m from home. Homing is Algorithm 4.8 (`home` task), flocking "
        f"Algorithm 5.1 (`flock` task: safe-wandering {fp.w_wander:g} + aggregation {fp.w_aggregate:g} + dispersion "
        f"{fp.w_disperse:g} + homing {fp.w_home:g}; δ_flock {fp.delta_flock:g} m, δ_aggregate "
        f"{fp.delta_aggregate:g} m, δ_disperse {fp.delta_disperse:g} m). Trials stop when every robot's centre is "
        f"inside the home region, or at the {cap:g} s cap. Ground truth is sampled every {o['sample']:g} s.",
        "",
        "### Flocking vs individual homing: time until the whole group is home",
        "",
        f"![flocking vs homing]({FIGDIR}flocking_vs_homing.png)",
        "",
        "| robots | homing: all home (s) | flocking: all home (s) | flocking − homing | Welch p (Holm) | "
        "mean arrival homing / flocking (s) | path / straight line homing / flocking | collisions homing / flocking |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for x in race:
        unf = ""
        if x["home_unfinished"] or x["flock_unfinished"]:
            unf = f" ({x['home_unfinished']} / {x['flock_unfinished']} not home by the cap, counted at {cap:g} s)"
        out.append(
            f"| {x['robots']} | {c5.cell(x['th'])} | {c5.cell(x['tf'])} | {x['test'].difference:+.1f} s{unf} | "
            f"{c5.fmt_p(x['test'].p_value)} ({c5.fmt_p(x['p_holm'])}) | {c5.fmt(x['home_mean_arrival']['mean'])} / "
            f"{c5.fmt(x['flock_mean_arrival']['mean'])} | {c5.fmt(x['home_path_ratio']['mean'], '.2f')} / "
            f"{c5.fmt(x['flock_path_ratio']['mean'], '.2f')} | {c5.fmt(x['home_collisions']['mean'])} / "
            f"{c5.fmt(x['flock_collisions']['mean'])} |")
    faster = [x["robots"] for x in race if x["flock_faster"]]
    slower = [x["robots"] for x in race if x["home_faster"]]
    out += [
        "",
        f"Flocking is significantly faster (Holm-adjusted Welch test, α = 0.05) at N = "
        f"{', '.join(map(str, faster)) or 'none'}; homing is significantly faster at N = "
        f"{', '.join(map(str, slower)) or 'none'}; elsewhere the difference is within the trial-to-trial spread."
        + (f" Flocking time relative to the mean homing time at the same N, against N: "
           f"{c5.trend_text(ratio_trend)}." if ratio_trend else ""),
        f"**Part verdict: {parts['race']}** (reproduced = flocking significantly faster at the largest size and not "
        "at 3-5 robots, i.e. the advantage appears as the group grows).",
        "",
        "### Flock stability vs flock size",
        "",
        f"![flock stability]({FIGDIR}flock_stability.png)",
        "",
        "Stability = share of the transit (from the first moment the group is one flock until the first robot reaches "
        "home) during which the robots form one group under δ_flock links. Also: every robot within δ_flock of the "
        "centroid (the criterion suggested in issue 6), splits per trial, uninterrupted flocking after formation.",
        "",
        "| flock size | stability | within δ_flock of centroid | splits | uninterrupted (s) | formed after (s) | "
        "never formed |",
        "|---|---|---|---|---|---|---|",
    ]
    for s in stab:
        out.append(f"| {s['robots']} | {c5.cell(s['values'], '.3f')} | {c5.fmt(s['centroid']['mean'], '.3f')} | "
                   f"{c5.fmt(s['splits']['mean'], '.2f')} | {c5.fmt(s['intact']['mean'])} | "
                   f"{c5.fmt(s['formed']['mean'])} | {s['never_formed']} |")
    out += [
        "",
        f"Flocks of {SMALL_FLOCK} or fewer vs larger: stability {c5.fmt(sl.mean_a, '.3f')} vs "
        f"{c5.fmt(sl.mean_b, '.3f')} ({sl.text()}); splits per trial {c5.fmt(splits_cmp.mean_a, '.2f')} vs "
        f"{c5.fmt(splits_cmp.mean_b, '.2f')} ({splits_cmp.text()}). Stability against size: "
        f"{c5.trend_text(stab_trend)}.",
        f"**Part verdict: {parts['stability']}** (reproduced = small flocks significantly less stable).",
        "",
        "### Splitting around a barrier",
        "",
    ]
    if barrier["trials"]:
        lo, hi = barrier["split_and_rejoined_ci"]
        out += [
            f"![barrier trial]({FIGDIR}flock_barrier.png)",
            "",
            f"{barrier['trials']} trials, {o['barrier_robots']} robots, a 0.2 × 0.6 m barrier {g['barrier']} across "
            f"the path. All robots passed it in {barrier['passed']}; robots passed it on both sides (split) in "
            f"{barrier['split']}; the group was one flock again after the last robot passed (rejoined) in "
            f"{barrier['rejoined']}; split *and* rejoined in {barrier['split_and_rejoined']} "
            f"({100 * barrier['split_and_rejoined'] / barrier['trials']:.0f} %, Wilson 95 % CI "
            f"{100 * lo:.0f}–{100 * hi:.0f} %). Time from the last robot passing to one flock again: "
            f"{c5.fmt(barrier['rejoin_s']['mean'])} ± {c5.fmt(barrier['rejoin_s']['std'])} s; most groups while "
            f"passing: {c5.fmt(barrier['groups_passing']['mean'], '.2f')}.",
            f"**Part verdict: {parts['barrier']}** (reproduced = split and rejoined in at least 75 % of trials).",
        ]
    else:
        out.append("Not run.")
    out += [
        "",
        "### Departures from the thesis",
        "",
        "- The thesis reports flocking on the robots qualitatively (\"empirical data ... on video tape\"); it gives "
        "no arena, distances, trial counts or stability numbers. The corridor, home size, start region, trial counts "
        "and the stability measure are this project's choices (options of the experiment).",
        "- The thesis's robots flocked with safe-wandering + aggregation only; here flocking is the full Algorithm "
        "5.1 sum (with dispersion and homing) of the behavior layer.",
        "- Group sizes above the thesis's physical robots (up to 20) run in simulation, as in the thesis's own "
        "simulation studies.",
    ]
    return "\n".join(out)


__all__ = ["DEFAULT_OPTIONS", "OPTION_RANGES", "FlockingExperiment", "geometry", "run_flock_trial"]
