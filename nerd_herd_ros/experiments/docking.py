"""Docking (thesis section 5.2.3, Algorithm 5.2): 1-5 robots park along an edge; success rate and time.

World
    The docking world of ``test/test_behaviors_compound.py``: a walled
    ``width`` × ``height`` m box (4 × 2) whose top strip ``y > edge_y``
    (``edge_y`` 1.6 m) has no floor -- the "step" the down-pointing IRs detect.
    Robots start at random on the floor (never over the edge).

One trial
    ``N`` robots run the ``dock`` task (if the ground cannot be sensed, stop;
    if another robot is near, avoid; otherwise go forward) until all are
    parked or ``duration`` s.  A robot is *parked* when (ground truth) it has
    not fallen, its centre is within ``parked_band`` of the edge and it is
    still (speed below 1 cm/s); the group is *docked* when every robot has
    been parked for ``hold`` s without interruption -- the trial stops then.
    Docking time is the moment that uninterrupted period began; it must begin
    by ``duration`` (the cap), so a trial runs on for up to ``hold`` s past the
    cap to see out a period that began just before it.

Also (section 5.2.3: "insensitive ... to the number of robots, and to their
avoidance strategies"): the largest group with other robot-avoidance
distances δ_avoid (``avoid_variants``, ``variant_trials`` trials each).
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
    "sizes": [1, 2, 3, 4, 5],
    "width": 4.0,  # m, along the edge
    "height": 2.0,  # m
    "edge_y": 1.6,  # the floor ends here; y > edge_y is the drop-off
    "parked_band": 0.3,  # parked: centre within this of the edge, m
    "hold": 5.0,  # all parked this long without interruption = docked, s
    "sample": 0.5,  # s between ground-truth checks
    "avoid_variants": [0.35, 0.65],  # δ_avoid values tried with the largest group (default 0.5)
    "variant_trials": 10,
}

#: The allowed values of every option (the runner refuses others before any trial; ``experiment list`` shows them).
OPTION_RANGES: dict[str, OptionRange] = {
    "sizes": at_least(1),
    "width": ARENA_SIDE,
    "height": ARENA_SIDE,
    "edge_y": positive("m"),
    "parked_band": positive("m"),
    "hold": positive("s"),
    "sample": positive("s"),
    "avoid_variants": positive("m"),
    "variant_trials": at_least(0),  # 0: no δ_avoid variants
}


def world(config: dict[str, Any]) -> dict[str, Any]:
    w, h, e = float(config["width"]), float(config["height"]), float(config["edge_y"])
    return {
        "arena": {"width": w, "height": h, "home": [0.0, 0.0, 1.0, 1.0], "edge": [0.0, e, w, h]},
        "robots": {"count": int(config["robots"]), "start": "random"},
        "pucks": {"count": 0},
    }


def run_dock_trial(config: dict[str, Any], seed: int, poses: np.ndarray | None = None) -> dict[str, Any]:
    """One seeded docking trial (``poses``: given initial poses, for the repeatability criterion)."""
    n = int(config["robots"])
    cfg = c5.sim_config(world(config), config)
    params: dict[str, Any] = {}
    if config.get("delta_avoid") is not None:
        params["avoid"] = {"delta_avoid": float(config["delta_avoid"])}
    sim, ctl, obs = c5.start("dock", cfg, seed, params)
    if poses is not None:
        obs = c5.place(sim, poses)
    dt = cfg.dt
    every = max(1, int(round(float(config["sample"]) / dt)))
    cap = float(config["duration"])
    # A period that begins by the cap may end up to ``hold`` s after it (else a group docked at cap - 1 s
    # would count as failed): run on that long, but only while such a period is under way.
    ticks = int(round((cap + float(config["hold"])) / dt))
    edge = float(config["edge_y"])
    band = float(config["parked_band"])
    need = max(1, int(round(float(config["hold"]) / (every * dt))))
    streak = 0
    docked = math.nan
    first_parked = np.full(n, np.nan)
    for k in range(ticks):
        obs = sim.step(ctl.step(obs))
        if (k + 1) % every:
            continue
        gt = sim.ground_truth()
        speed = np.hypot(gt.velocities[:, 0], gt.velocities[:, 1])
        parked = (~gt.fallen) & (gt.poses[:, 1] > edge - band) & (speed < 0.01)
        first_parked[parked & np.isnan(first_parked)] = gt.t
        if parked.all():
            streak += 1
            began = float(gt.t) - (streak - 1) * every * dt
            if began > cap + 1e-9:
                break  # a period that began after the cap does not count
            if streak >= need:
                docked = began
                break
        else:
            streak = 0
            if gt.t >= cap - 1e-9:
                break  # past the cap, and no period under way that began by it
    gt = sim.ground_truth()
    speed = np.hypot(gt.velocities[:, 0], gt.velocities[:, 1])
    parked = (~gt.fallen) & (gt.poses[:, 1] > edge - band) & (speed < 0.01)
    xs = np.sort(gt.poses[parked, 0])
    gaps = np.diff(xs)
    return {
        "docked": bool(math.isfinite(docked)),
        "dock_s": docked,
        "parked_end": int(parked.sum()),
        "fallen": int(gt.fallen.sum()),
        "robot_collisions": int(gt.robot_collisions),
        "wall_contacts": int(gt.wall_contacts),
        "min_gap": float(gaps.min()) if gaps.size else math.nan,
        "mean_gap": float(gaps.mean()) if gaps.size else math.nan,
        "edge_distance": float(np.mean(edge - gt.poses[parked, 1])) if parked.any() else math.nan,
        "last_parked_s": float(np.nanmax(first_parked)) if np.isfinite(first_parked).all() else math.nan,
        "sim_s": float(gt.t),
        "final_xy": np.round(gt.poses[:, :2], 3).tolist(),
    }


class DockingExperiment(Experiment):
    name = "docking"
    title = "1-5 robots park along an edge: success rate and time (section 5.2.3, Algorithm 5.2)"
    claim = (
        "Docking (Algorithm 5.2: stop if the ground cannot be sensed, avoid nearby robots, otherwise go forward) "
        "\"was tested ... in over 20 trials on groups from one to five robots. In all cases, it quickly resulted in "
        "all of the robots lined up along the edge\" (Figures 5-18, 5-19); the algorithm \"is insensitive to initial "
        "conditions, to the number of robots, and to their avoidance strategies\" (section 5.2.3)."
    )
    protocol = Protocol(trials=20, robots=5, duration=300.0, options=dict(DEFAULT_OPTIONS))
    option_ranges = OPTION_RANGES

    def cells(self, protocol: Protocol) -> list[dict[str, Any]]:
        o = protocol.options
        sizes = sorted({int(n) for n in o["sizes"] if 1 <= int(n) <= int(protocol.robots)})
        if not sizes:
            raise ValueError(f"no group size of {o['sizes']} is at most --robots {protocol.robots}")
        out: list[dict[str, Any]] = []
        if int(o["variant_trials"]) > 0 and max(sizes) >= 2:
            for d in o["avoid_variants"]:
                out.append({"robots": max(sizes), "delta_avoid": float(d), "trials": int(o["variant_trials"])})
        # largest groups first: the longest trials start first and the workers finish together
        return out + [{"robots": n, "delta_avoid": None} for n in reversed(sizes)]

    def trial(self, config: dict[str, Any], seed: int) -> dict[str, Any]:
        return run_dock_trial(config, seed)

    def analyse(self, rows: list[dict[str, Any]], protocol: Protocol, out_dir: Path) -> Analysis:
        import warnings

        with warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)
            return analyse(self, rows, protocol, out_dir)


def _times(rows: list[dict[str, Any]]) -> list[float]:
    return c5.finite(r["dock_s"] for r in rows)


def analyse(exp: Experiment, rows: list[dict[str, Any]], protocol: Protocol, out_dir: Path) -> Analysis:
    from nerd_herd_ros.behaviors.params import BehaviorParams

    default_avoid = BehaviorParams().avoid.delta_avoid
    cap = float(protocol.duration)
    main = [r for r in rows if r.get("delta_avoid") is None]
    sizes = sorted({int(r["robots"]) for r in main})
    per = []
    for n in sizes:
        sub = [r for r in main if int(r["robots"]) == n]
        k = sum(bool(r["docked"]) for r in sub)
        per.append({"robots": n, "trials": len(sub), "docked": k, "rate": k / max(len(sub), 1),
                    "rate_ci": list(c5.proportion_ci(k, len(sub))), "time": c5.summary(_times(sub)),
                    "times": _times(sub), "fallen": sum(int(r["fallen"]) for r in sub),
                    "collisions": c5.summary(c5.column(sub, "robot_collisions")),
                    "min_gap": c5.summary(c5.column(sub, "min_gap")),
                    "edge_distance": c5.summary(c5.column(sub, "edge_distance"))})
    total_k = sum(p["docked"] for p in per)
    total_n = sum(p["trials"] for p in per)
    time_trend = c5.trend([float(p["robots"]) for p in per for _ in p["times"]], [t for p in per for t in p["times"]])
    rate_test = c5.fisher(per[0]["docked"], per[0]["trials"], per[-1]["docked"], per[-1]["trials"]) if per else None
    variants = []
    big = [r for r in main if int(r["robots"]) == (sizes[-1] if sizes else 0)]
    for d in sorted({float(r["delta_avoid"]) for r in rows if r.get("delta_avoid") is not None}):
        sub = [r for r in rows if r.get("delta_avoid") is not None and float(r["delta_avoid"]) == d]
        k = sum(bool(r["docked"]) for r in sub)
        variants.append({"delta_avoid": d, "robots": int(sub[0]["robots"]), "trials": len(sub), "docked": k,
                         "rate": k / len(sub), "time": c5.summary(_times(sub)),
                         "rate_test": c5.fisher(k, len(sub), sum(bool(r["docked"]) for r in big), len(big)),
                         "time_test": stats.compare(_times(big), _times(sub))})
    all_docked = total_n > 0 and total_k == total_n
    no_falls = all(p["fallen"] == 0 for p in per)
    variants_ok = all(v["rate"] >= 0.9 for v in variants)
    if all_docked and no_falls:
        verdict = REPRODUCED
    elif total_n and total_k >= 0.9 * total_n and no_falls:
        verdict = PARTLY
    else:
        verdict = DIFFERS
    figures = _figures(per, variants, rows, protocol, out_dir)
    headline = {
        "per_size": [{k: v for k, v in p.items() if k != "times"} for p in per],
        "docked_trials": total_k, "trials": total_n, "all_docked": all_docked, "no_falls": no_falls,
        "time_vs_size": time_trend,
        "rate_1_vs_max": rate_test,
        "avoid_variants": [{"delta_avoid": v["delta_avoid"], "trials": v["trials"], "docked": v["docked"],
                            "time": v["time"], "rate_p": v["rate_test"]["p_value"], "time_p": v["time_test"].p_value}
                           for v in variants],
        "variants_dock_90pct": variants_ok,
    }
    o = protocol.options
    out = [
        f"Set-up: a walled {o['width']:g} m × {o['height']:g} m box; the floor ends at y = {o['edge_y']:g} m "
        f"(the strip beyond is a drop-off the down-pointing IRs detect); robots start at random on the floor and "
        f"run the `dock` task. *Docked*: every robot, by ground truth, not fallen, centre within "
        f"{o['parked_band']:g} m of the edge and still (< 1 cm/s), for {o['hold']:g} s without interruption; the "
        f"time is when that period began, which must be by the cap of {cap:g} s (a trial runs on up to "
        f"{o['hold']:g} s past the cap to see such a period out).",
        "",
        f"![docking]({FIGDIR}docking.png)",
        "",
        "| robots | docked | rate (Wilson 95 % CI) | time to dock (s) | fell off | collisions | smallest gap between "
        "parked robots (m) | distance of parked centres from the edge (m) |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for p in per:
        out.append(f"| {p['robots']} | {p['docked']}/{p['trials']} | {100 * p['rate']:.0f} % "
                   f"({100 * p['rate_ci'][0]:.0f}–{100 * p['rate_ci'][1]:.0f} %) | {c5.cell(p['times'])} | "
                   f"{p['fallen']} | {c5.fmt(p['collisions']['mean'])} | {c5.fmt(p['min_gap']['mean'], '.2f')} | "
                   f"{c5.fmt(p['edge_distance']['mean'], '.2f')} |")
    out += [
        "",
        f"All robots lined up along the edge in {total_k} of {total_n} trials"
        + (f" ({100 * total_k / total_n:.0f} %)" if total_n else "") + f"; robots fell off in "
        f"{sum(1 for r in main if int(r['fallen']))} trials. Time to dock against group size: "
        f"{c5.trend_text(time_trend)}"
        + (f"; success rate 1 vs {sizes[-1]} robots: Fisher p = {c5.fmt_p(rate_test['p_value'])}."
           if rate_test else "."),
    ]
    if variants:
        out += ["", f"Other avoidance distances ({sizes[-1]} robots; default δ_avoid {default_avoid:g} m):", "",
                "| δ_avoid (m) | docked | time to dock (s) | vs default: success (Fisher) | vs default: time (Welch) |",
                "|---|---|---|---|---|"]
        for v in variants:
            out.append(f"| {v['delta_avoid']:g} | {v['docked']}/{v['trials']} | "
                       f"{c5.fmt(v['time']['mean'])} ± {c5.fmt(v['time']['std'])} | p = "
                       f"{c5.fmt_p(v['rate_test']['p_value'])} | {v['time_test'].text()} |")
    out += [
        "",
        "### Departures from the thesis",
        "",
        "- The thesis gives no arena or edge dimensions and no time; \"quickly\" is not quantified. The box and the "
        "parked criterion are this project's (those of the behavior tests).",
        "- The `dock` task's *go forward* is safe-wandering with rare random turns (the behavior layer's documented "
        "choice: a robot that only goes straight can bounce between two walls forever).",
        f"- {protocol.trials} trials per group size (issue 6 asks for 20 each); the thesis ran \"over 20 trials\" in "
        "all, on groups of one to five.",
    ]
    printed = "Docking success and time\n" + "\n".join(
        f"  N {p['robots']}: {p['docked']}/{p['trials']} docked, time {c5.fmt(p['time']['mean'])} ± "
        f"{c5.fmt(p['time']['std'])} s" for p in per)
    return Analysis(headline=headline, verdict=verdict, section="\n".join(out), figures=figures, printed=printed)


def _figures(per: list[dict[str, Any]], variants: list[dict[str, Any]], rows: list[dict[str, Any]],
             protocol: Protocol, out_dir: Path) -> list[str]:
    plt = c5.plt()
    o = protocol.options
    fig, axes = plt.subplots(1, 2, figsize=(7.6, 3.0), dpi=100, gridspec_kw={"width_ratios": [1, 1.3]})
    xs = [p["robots"] for p in per]
    ax = axes[0]
    ax.bar(xs, [100 * p["rate"] for p in per], color="#9ab7d9", edgecolor="black", width=0.6)
    ax.set_ylim(0, 105)
    ax.set_ylabel("trials docked (%)", color="#1f4e89")
    ax.set_xlabel("robots")
    ax2 = ax.twinx()
    c5.errorbars(ax2, xs, [p["times"] for p in per], "time", color="#b03a2e")
    ax2.set_ylabel("time to dock (s)", color="#b03a2e")
    ax2.set_ylim(bottom=0)
    ax.set_title("Success and time (mean, 95 % CI)", fontsize=9)
    ax = axes[1]
    big = [r for r in rows if r.get("delta_avoid") is None and int(r["robots"]) == (xs[-1] if xs else 0)]
    if big:
        xy = np.asarray(big[0]["final_xy"], dtype=float)
        ax.add_patch(plt.Rectangle((0, float(o["edge_y"])), float(o["width"]), float(o["height"]) - float(o["edge_y"]),
                                   color="#333333", alpha=0.5))
        ax.scatter(xy[:, 0], xy[:, 1], s=60, marker="s", color="#1f4e89")
        ax.set_xlim(0, float(o["width"]))
        ax.set_ylim(0, float(o["height"]))
        ax.set_aspect("equal")
        ax.set_title(f"End of trial 0, {xs[-1]} robots (grey: no floor)", fontsize=9)
    c5.save(fig, out_dir / "docking.png")
    return ["docking.png"]


__all__ = ["DEFAULT_OPTIONS", "OPTION_RANGES", "DockingExperiment", "run_dock_trial", "world"]
