"""Foraging (thesis sections 5.1.2 and 5.2.2, Table 5.1): pucks delivered over time vs group size, puck spread.

World
    The foraging world of ``test/test_behaviors_compound.py``: a walled
    ``arena`` × ``arena`` m square (3.5 m), the 1.2 m × 1.2 m home region in
    the corner at the origin, ``pucks`` pucks (20) clustered in a pile of
    radius ``pile_radius`` (0.5 m) centred ``pile`` (2.6, 2.6).  The robots
    start in and around home (Figure 5-14: "initiated in the home region"), in
    the square ``[0, s] × [0, s]`` with ``s = max(start_side, sqrt(N · 0.32))``
    so that 20 robots fit.

One trial
    ``N`` robots run the ``forage`` task (Table 5.1 with avoidance overriding,
    initiated by dispersion) for ``duration`` s (thesis: 15 minutes); the trial
    stops early once every puck lies in home.

Measures (ground truth, every ``sample`` s)
    * pucks lying in the home region (the pucks *collected*), pucks dropped in
      home (deliveries, cumulative -- more than the pucks collected when robots
      push delivered pucks back out), grasps;
    * the spread of the pucks: the radius of gyration of the loose pucks
      outside home (RMS distance from their own centroid) and their mean
      distance from the pile's initial centre;
    * interference: robot-robot collisions, the share of robot-time spent in
      the avoidance override (``controller.active_behavior``) and following.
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
    Range,
    at_least,
    positive,
)

DEFAULT_OPTIONS: dict[str, Any] = {
    "sizes": [1, 2, 3, 4, 5, 6, 7, 20],  # group sizes
    "arena": 3.5,  # square arena side, m
    "home": 1.2,  # side of the square home region in the corner at the origin, m
    "pucks": 20,
    "pile": [2.6, 2.6],  # pile centre, m
    "pile_radius": 0.5,  # m
    "start_side": 1.8,  # robots start in [0, s] x [0, s], s = max(start_side, sqrt(N * 0.32)), m
    "sample": 30.0,  # s between samples of the delivery curve
}

#: The allowed values of every option (the runner refuses others before any trial; ``experiment list`` shows them).
OPTION_RANGES: dict[str, OptionRange] = {
    "sizes": at_least(1),
    "arena": ARENA_SIDE,
    "home": positive("m"),
    "pucks": at_least(1),
    "pile": Range(low=0.0, length=2, unit="m"),  # x, y
    "pile_radius": positive("m"),
    "start_side": positive("m"),
    "sample": positive("s"),  # the analysis divides the duration by it
}
THESIS_SHARE = 2.0 / 3.0  # "about two thirds of the pucks were collected" in 15 minutes
THESIS_SIZES = (6, 7)  # the group sizes of Figures 5-14 to 5-16


def start_side(config: dict[str, Any]) -> float:
    return max(float(config["start_side"]), math.sqrt(int(config["robots"]) * 0.32))


def world(config: dict[str, Any]) -> dict[str, Any]:
    side, home = float(config["arena"]), float(config["home"])
    s = min(start_side(config), side)
    px, py = (float(v) for v in config["pile"])
    return {
        "arena": {"width": side, "height": side, "home": [0.0, 0.0, home, home]},
        "robots": {"count": int(config["robots"]), "start": "region", "start_region": [0.0, 0.0, s, s]},
        "pucks": {"count": int(config["pucks"]), "pile": [px, py, float(config["pile_radius"])]},
    }


def puck_spread(gt: Any, centre: np.ndarray) -> tuple[float, float, int]:
    """Radius of gyration of the loose pucks outside home, their mean distance from ``centre``, their count."""
    loose = (gt.puck_carrier < 0) & ~gt.puck_in_home
    xy = gt.puck_xy[loose]
    if xy.shape[0] == 0:
        return math.nan, math.nan, 0
    rg = float(np.sqrt(((xy - xy.mean(axis=0)) ** 2).sum(axis=1).mean())) if xy.shape[0] >= 2 else math.nan
    return rg, float(np.hypot(*(xy - centre).T).mean()), int(xy.shape[0])


def run_forage_trial(config: dict[str, Any], seed: int) -> dict[str, Any]:
    """One seeded foraging trial of ``config["robots"]`` robots (the robustness sweep reuses it)."""
    n = int(config["robots"])
    home = float(config["home"])
    cfg = c5.sim_config(world(config), config)
    sim, ctl, obs = c5.start("forage", cfg, seed, {"home": {"region": [0.0, 0.0, home, home]}})
    dt = cfg.dt
    ticks = int(round(float(config["duration"]) / dt))
    every = max(1, int(round(float(config["sample"]) / dt)))
    total = int(config["pucks"])
    centre = np.asarray(config["pile"], dtype=float)
    gt = sim.ground_truth()
    rg, md, _ = puck_spread(gt, centre)
    curve_t, at_home, deliv, spread, dist = [0.0], [int(gt.puck_in_home.sum())], [0], [rg], [md]
    avoid = follow = 0
    two_thirds = math.nan
    names = None
    for k in range(ticks):
        obs = sim.step(ctl.step(obs))
        if names is None:
            names = ctl.node_names
            i_avoid = names.index("avoidance") if "avoidance" in names else -2
            i_follow = names.index("following") if "following" in names else -2
        avoid += int((ctl.active_index == i_avoid).sum())
        follow += int((ctl.active_index == i_follow).sum())
        last = k == ticks - 1
        if (k + 1) % every == 0 or last:
            gt = sim.ground_truth()
            home_now = int(gt.puck_in_home.sum())
            rg, md, _ = puck_spread(gt, centre)
            curve_t.append(float(gt.t))
            at_home.append(home_now)
            deliv.append(int(gt.delivered.sum()))
            spread.append(rg)
            dist.append(md)
            if math.isnan(two_thirds) and home_now >= THESIS_SHARE * total:
                two_thirds = float(gt.t)
            if home_now == total:
                break
    gt = sim.ground_truth()
    home_now = int(gt.puck_in_home.sum())
    robot_ticks = max(1, n * (k + 1))
    return {
        "pucks_home": home_now,
        "share_home": home_now / max(total, 1),
        "per_robot_home": home_now / max(n, 1),
        "delivered": int(gt.delivered.sum()),
        "per_robot_delivered": int(gt.delivered.sum()) / max(n, 1),
        "grasps": int(gt.grasps.sum()),
        "two_thirds_s": two_thirds,
        "all_home_s": float(gt.t) if home_now == total else math.nan,
        "robot_collisions": int(gt.robot_collisions),
        "collisions_per_robot_min": gt.robot_collisions / max(n, 1) / max(gt.t / 60.0, 1e-9),
        "avoid_share": avoid / robot_ticks,
        "follow_share": follow / robot_ticks,
        "spread_start": spread[0],
        "spread_end": spread[-1],
        "fallen": int(gt.fallen.sum()),
        "sim_s": float(gt.t),
        # detail (trials.jsonl)
        "curve_t": curve_t,
        "curve_home": at_home,
        "curve_delivered": deliv,
        "curve_spread": spread,
        "curve_pile_distance": dist,
        "delivered_by_robot": gt.delivered.tolist(),
    }


class ForagingExperiment(Experiment):
    name = "foraging"
    title = "pucks delivered over time for 1-7 and 20 robots, and the spread of the pucks (section 5.2.2)"
    claim = (
        "Foraging (Table 5.1) by 6-7 robots: \"most foraging runs were terminated after 15 minutes, at which time "
        "about two thirds of the pucks were collected\"; more robots transport more pucks (Figure 5-15), \"the "
        "collective solutions proposed here always outperformed a single agent, but as the group size grew, so did "
        "the importance of behaviors that minimized interference\" (higher-density groups interfere); the pucks "
        "outside home \"were pushed around and gradually dispersed over an expanding area\" (section 5.2.2)."
    )
    protocol = Protocol(trials=4, robots=20, duration=900.0, options=dict(DEFAULT_OPTIONS))
    option_ranges = OPTION_RANGES

    def cells(self, protocol: Protocol) -> list[dict[str, Any]]:
        sizes = sorted({int(n) for n in protocol.options["sizes"] if 1 <= int(n) <= int(protocol.robots)})
        if not sizes:
            raise ValueError(f"no group size of {protocol.options['sizes']} is at most --robots {protocol.robots}")
        return [{"robots": n} for n in reversed(sizes)]  # largest first: the longest trials start first

    def trial(self, config: dict[str, Any], seed: int) -> dict[str, Any]:
        return run_forage_trial(config, seed)

    def analyse(self, rows: list[dict[str, Any]], protocol: Protocol, out_dir: Path) -> Analysis:
        import warnings

        with warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)
            return analyse(self, rows, protocol, out_dir)


# ------------------------------------------------------------------------------------------------ analysis


def _padded(rows: list[dict[str, Any]], key: str, length: int) -> np.ndarray:
    """Curves of all rows, trials that stopped early held at their last value, ``(trials, length)``."""
    out = np.full((len(rows), length), np.nan)
    for i, r in enumerate(rows):
        v = np.asarray([np.nan if x is None else x for x in r[key]], dtype=float)
        out[i, : min(length, v.size)] = v[:length]
        if v.size < length and v.size:
            out[i, v.size:] = v[-1] if key != "curve_spread" else np.nan
    return out


def analyse(exp: Experiment, rows: list[dict[str, Any]], protocol: Protocol, out_dir: Path) -> Analysis:
    o = protocol.options
    total = int(o["pucks"])
    sizes = sorted({int(r["robots"]) for r in rows})
    by = {n: [r for r in rows if int(r["robots"]) == n] for n in sizes}
    per: list[dict[str, Any]] = []
    for n in sizes:
        sub = by[n]
        per.append({
            "robots": n,
            "pucks_home": c5.summary(c5.column(sub, "pucks_home")),
            "share_home": c5.summary(c5.column(sub, "share_home")),
            "per_robot_home": c5.summary(c5.column(sub, "per_robot_home")),
            "delivered": c5.summary(c5.column(sub, "delivered")),
            "per_robot_delivered": c5.summary(c5.column(sub, "per_robot_delivered")),
            "two_thirds_reached": sum(1 for r in sub if r["two_thirds_s"] is not None
                                      and math.isfinite(float(r["two_thirds_s"]))),
            "two_thirds_s": c5.summary(c5.column(sub, "two_thirds_s")),
            "collisions": c5.summary(c5.column(sub, "robot_collisions")),
            "avoid_share": c5.summary(c5.column(sub, "avoid_share")),
            "follow_share": c5.summary(c5.column(sub, "follow_share")),
            "spread_start": c5.summary(c5.column(sub, "spread_start")),
            "spread_end": c5.summary(c5.column(sub, "spread_end")),
        })
    small = [n for n in sizes if n <= 7]
    x_small = [float(r["robots"]) for n in small for r in by[n]]
    more_trend = c5.trend(x_small, [float(r["pucks_home"]) for n in small for r in by[n]])
    deliv_trend = c5.trend(x_small, [float(r["delivered"]) for n in small for r in by[n]])
    x_all = [float(r["robots"]) for r in rows]
    per_robot_trend = c5.trend(x_all, [float(r["per_robot_delivered"]) for r in rows])
    avoid_trend = c5.trend(x_all, c5.column(rows, "avoid_share"))
    # more robots than one always better?
    vs_single = []
    if 1 in by:
        one = c5.column(by[1], "pucks_home")
        for n in sizes:
            if n == 1:
                continue
            vs_single.append({"robots": n, "test": stats.compare(one, c5.column(by[n], "pucks_home"))})
        adj = c5.holm([v["test"].p_value for v in vs_single])
        for v, p in zip(vs_single, adj, strict=True):
            v["p_holm"] = p
            v["better"] = bool(v["test"].difference > 0 and math.isfinite(p) and p < stats.ALPHA)
    big_vs_7 = None
    if 7 in by and 20 in by:
        big_vs_7 = {"pucks_home": stats.compare(c5.column(by[7], "pucks_home"), c5.column(by[20], "pucks_home")),
                    "per_robot": stats.compare(c5.column(by[7], "per_robot_delivered"),
                                               c5.column(by[20], "per_robot_delivered"))}
    # the two-thirds figure
    thesis_rows = [r for n in THESIS_SIZES if n in by for r in by[n]]
    share = c5.summary(c5.column(thesis_rows, "share_home"))
    about = bool(share["n"] and abs(share["mean"] - THESIS_SHARE) <= 0.15)
    # spread over time: start vs end (trials with >= 2 loose pucks left outside home at the end)
    left = [r for r in rows if r["spread_end"] is not None and math.isfinite(float(r["spread_end"]))]
    s0 = [float(r["spread_start"]) for r in left]
    s1 = [float(r["spread_end"]) for r in left]
    spread_cmp = stats.compare(s0, s1)
    spread_paired = _paired(s0, s1)
    dispersed = bool(spread_paired["significant"] and spread_cmp.difference > 0)

    more_ok = bool(more_trend["significant"] and more_trend["rho"] > 0)
    interference = bool(per_robot_trend["significant"] and per_robot_trend["rho"] < 0)
    parts = {
        "more_robots_more_pucks": more_ok,
        "per_robot_throughput_falls": interference,
        "about_two_thirds_in_15_min": about,
        "pucks_disperse": dispersed,
        "groups_beat_a_single_robot": bool(vs_single) and all(v["better"] for v in vs_single if v["robots"] <= 7),
    }
    n_ok = sum(parts.values())
    verdict = REPRODUCED if n_ok == len(parts) else (PARTLY if n_ok >= 2 else DIFFERS)
    figures = _figures(by, sizes, total, float(protocol.duration), float(o["sample"]), out_dir)
    headline = {
        "per_size": [{k: v for k, v in p.items()} for p in per],
        "thesis_share_6_7_robots": THESIS_SHARE,
        "measured_share_6_7_robots": share,
        "more_robots_more_pucks_trend": more_trend,
        "deliveries_trend_1_7": deliv_trend,
        "per_robot_deliveries_trend": per_robot_trend,
        "avoid_share_trend": avoid_trend,
        "vs_single": [{"robots": v["robots"], "difference": v["test"].difference, "p": v["test"].p_value,
                       "p_holm": v["p_holm"], "better": v["better"]} for v in vs_single],
        "seven_vs_twenty": {k: v.as_dict() for k, v in big_vs_7.items()} if big_vs_7 else None,
        "spread_start_vs_end": spread_cmp.as_dict(),
        "spread_paired": spread_paired,
        "parts": parts,
    }
    section = _section(per, parts, share, more_trend, deliv_trend, per_robot_trend, avoid_trend, vs_single,
                       big_vs_7, spread_cmp, spread_paired, o, protocol)
    lines = [f"Pucks in home at the end (of {total}), mean ± sd; per robot deliveries"]
    for p in per:
        lines.append(f"  N {p['robots']:>2}: {p['pucks_home']['mean']:5.1f} ± {c5.fmt(p['pucks_home']['std'])}"
                     f"  share {100 * p['share_home']['mean']:5.1f} %  per robot delivered "
                     f"{p['per_robot_delivered']['mean']:.2f}  avoiding {100 * p['avoid_share']['mean']:.0f} %")
    lines.append(f"  6-7 robots: {100 * share['mean']:.1f} % (thesis about 67 %)")
    return Analysis(headline=headline, verdict=verdict, section=section, figures=figures, printed="\n".join(lines))


def _paired(a: list[float], b: list[float]) -> dict[str, Any]:
    """Wilcoxon signed-rank test of paired samples (two-sided)."""
    from scipy import stats as st

    x, y = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    if x.size < 3 or np.allclose(x, y):
        return {"test": "wilcoxon", "n": int(x.size), "p_value": math.nan, "significant": False}
    r = st.wilcoxon(x, y)
    p = float(r.pvalue)
    return {"test": "wilcoxon", "n": int(x.size), "p_value": p, "significant": bool(p < stats.ALPHA),
            "median_change": float(np.median(y - x))}


def _figures(by: dict[int, list[dict[str, Any]]], sizes: list[int], total: int, duration: float, sample: float,
             out_dir: Path) -> list[str]:
    plt = c5.plt()
    length = int(round(duration / sample)) + 1
    t = np.arange(length) * sample / 60.0
    cmap = plt.get_cmap("viridis")
    fig, ax = plt.subplots(figsize=(5.4, 3.6), dpi=100)
    for k, n in enumerate(sizes):
        curves = _padded(by[n], "curve_home", length)
        ax.plot(t, np.nanmean(curves, axis=0), color=cmap(k / max(len(sizes) - 1, 1)), label=f"{n}")
    ax.axhline(THESIS_SHARE * total, color="#c0392b", ls="--", lw=1)
    ax.text(t[-1], THESIS_SHARE * total + 0.3, "thesis: ~2/3 in 15 min", ha="right", fontsize=7, color="#c0392b")
    ax.set_xlabel("time (min)")
    ax.set_ylabel(f"pucks in home (of {total})")
    ax.legend(title="robots", fontsize=7, title_fontsize=7, ncol=2)
    ax.set_title("Pucks collected over time (mean over trials)", fontsize=9)
    c5.save(fig, out_dir / "foraging_curves.png")
    fig, axes = plt.subplots(1, 2, figsize=(7.4, 3.2), dpi=100)
    c5.errorbars(axes[0], sizes, [c5.column(by[n], "pucks_home") for n in sizes], "pucks in home", color="#1f4e89")
    c5.errorbars(axes[0], sizes, [c5.column(by[n], "delivered") for n in sizes], "deliveries", color="#888888")
    axes[0].set_xlabel("robots")
    axes[0].set_ylabel("pucks at the end")
    axes[0].legend(fontsize=7)
    c5.errorbars(axes[1], sizes, [c5.column(by[n], "per_robot_delivered") for n in sizes], "per robot",
                 color="#b03a2e")
    axes[1].set_xlabel("robots")
    axes[1].set_ylabel("deliveries per robot")
    for ax in axes:
        ax.set_xscale("log")
        ax.set_xticks(sizes, [str(n) for n in sizes], fontsize=7)
        ax.minorticks_off()
    fig.suptitle("Group size: total and per-robot throughput (mean, 95 % CI)", fontsize=9)
    c5.save(fig, out_dir / "foraging_throughput.png")
    fig, ax = plt.subplots(figsize=(5.0, 3.3), dpi=100)
    for k, n in enumerate(sizes):
        curves = _padded(by[n], "curve_spread", length)
        with np.errstate(all="ignore"):
            m = np.nanmean(curves, axis=0)
        ax.plot(t, m, color=cmap(k / max(len(sizes) - 1, 1)), label=f"{n}")
    ax.set_xlabel("time (min)")
    ax.set_ylabel("radius of gyration of loose pucks (m)")
    ax.legend(title="robots", fontsize=7, title_fontsize=7, ncol=2)
    ax.set_title("Spread of the pucks outside home", fontsize=9)
    c5.save(fig, out_dir / "puck_spread.png")
    return ["foraging_curves.png", "foraging_throughput.png", "puck_spread.png"]


def _section(per: list[dict[str, Any]], parts: dict[str, bool], share: dict[str, Any], more_trend: dict[str, Any],
             deliv_trend: dict[str, Any], per_robot_trend: dict[str, Any], avoid_trend: dict[str, Any],
             vs_single: list[dict[str, Any]], big_vs_7: dict[str, stats.Comparison] | None,
             spread_cmp: stats.Comparison, spread_paired: dict[str, Any], o: dict[str, Any],
             protocol: Protocol) -> str:
    total = int(o["pucks"])
    yes = {True: "yes", False: "no"}
    out = [
        f"Set-up: a walled {o['arena']:g} m square, home {o['home']:g} m × {o['home']:g} m in the corner at the origin "
        f"(the robots' home parameter is the same), {total} pucks piled within {o['pile_radius']:g} m of "
        f"({o['pile'][0]:g}, {o['pile'][1]:g}), robots starting in and around home; the `forage` task (Table 5.1, "
        f"avoidance overriding, initiated by dispersion) for {protocol.duration:g} s, stopping early when every puck "
        "is home. *Pucks in home* counts the pucks lying in the home region at the end (the thesis's \"collected\"); "
        "*deliveries* counts every drop inside home, including pucks pushed out again later.",
        "",
        f"![pucks over time]({FIGDIR}foraging_curves.png)",
        "",
        f"![throughput]({FIGDIR}foraging_throughput.png)",
        "",
        "| robots | pucks in home | share | deliveries | deliveries per robot | reached 2/3 (trials) | time to 2/3 (s) "
        "| collisions | avoiding | following |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    for p in per:
        out.append(
            f"| {p['robots']} | {p['pucks_home']['mean']:.1f} ± {c5.fmt(p['pucks_home']['std'])} "
            f"({c5.fmt(p['pucks_home']['ci95'][0])}–{c5.fmt(p['pucks_home']['ci95'][1])}) | "
            f"{100 * p['share_home']['mean']:.0f} % | {p['delivered']['mean']:.1f} ± {c5.fmt(p['delivered']['std'])} | "
            f"{p['per_robot_delivered']['mean']:.2f} ± {c5.fmt(p['per_robot_delivered']['std'], '.2f')} | "
            f"{p['two_thirds_reached']}/{p['pucks_home']['n']} | {c5.fmt(p['two_thirds_s']['mean'], '.0f')} | "
            f"{p['collisions']['mean']:.0f} | {100 * p['avoid_share']['mean']:.0f} % | "
            f"{100 * p['follow_share']['mean']:.0f} % |")
    out += [
        "",
        f"- **About two thirds in 15 minutes** (6-7 robots, the thesis's group sizes): {100 * share['mean']:.1f} %"
        + (f" ± {100 * share['std']:.1f} (95 % CI {100 * share['ci95'][0]:.1f}–{100 * share['ci95'][1]:.1f} %, "
           if math.isfinite(share["std"]) and all(math.isfinite(v) for v in share["ci95"])
           else " (one trial: no spread or CI, ")
        + f"n {share['n']}) of the pucks in home after "
        f"{protocol.duration:g} s vs about 67 %: {yes[parts['about_two_thirds_in_15_min']]} (criterion: within 15 "
        "points).",
        f"- **More robots deliver more** (1-7 robots): pucks in home vs N {c5.trend_text(more_trend)}; deliveries vs N "
        f"{c5.trend_text(deliv_trend)}.",
    ]
    if vs_single:
        better = [v["robots"] for v in vs_single if v["better"]]
        out.append(f"- **Groups vs a single robot**: significantly more pucks in home than one robot (Welch, Holm) for "
                   f"N = {', '.join(map(str, better)) or 'none'} of {', '.join(str(v['robots']) for v in vs_single)} "
                   "(the criterion asks it of every group of 2-7, the sizes the thesis ran; 20 robots in this arena "
                   "are a density test beyond them).")
    peak = max(per, key=lambda p: p["per_robot_delivered"]["mean"])
    after = [f"{p['per_robot_delivered']['mean']:.2f} at N = {p['robots']}"
             for p in per if p["robots"] > peak["robots"]]
    out.append(f"- **Interference**: deliveries per robot vs N {c5.trend_text(per_robot_trend)}; share of time "
               f"avoiding vs N {c5.trend_text(avoid_trend)}. Deliveries per robot peak at N = {peak['robots']} "
               f"({peak['per_robot_delivered']['mean']:.2f})"
               + (f" and fall to {', '.join(after)}" if after else "")
               + " (the verdict's criterion is the rank test over all sizes).")
    if big_vs_7:
        a, b = big_vs_7["pucks_home"], big_vs_7["per_robot"]
        out.append(f"- 7 vs 20 robots: pucks in home {a.mean_a:.1f} → {a.mean_b:.1f} ({a.text()}); deliveries per "
                   f"robot {b.mean_a:.2f} → {b.mean_b:.2f} ({b.text()}).")
    out += [
        "",
        "### The spread of the pucks",
        "",
        f"![puck spread]({FIGDIR}puck_spread.png)",
        "",
        f"Radius of gyration of the loose pucks outside home, at the start vs at the end (trials with at least two "
        f"left): {spread_cmp.mean_a:.2f} → {spread_cmp.mean_b:.2f} m (Wilcoxon signed-rank p = "
        f"{c5.fmt_p(spread_paired['p_value'])}, n {spread_paired['n']}; Welch {c5.fmt_p(spread_cmp.p_value)}). "
        f"Pucks dispersed over an expanding area: {yes[parts['pucks_disperse']]}.",
        "",
        "| robots | spread at start (m) | spread at the end (m) |",
        "|---|---|---|",
    ]
    for p in per:
        out.append(f"| {p['robots']} | {c5.fmt(p['spread_start']['mean'], '.2f')} | "
                   f"{c5.fmt(p['spread_end']['mean'], '.2f')} (n {p['spread_end']['n']}) |")
    out += [
        "",
        "Criteria: " + "; ".join(f"{k.replace('_', ' ')}: {yes[v]}" for k, v in parts.items())
        + " (reproduced = all; partly = at least two).",
        "",
        "### Departures from the thesis",
        "",
        "- The thesis gives no arena size or puck count; the world is that of the behavior tests. The 2/3 figure "
        "depends on both (and on the search being random: the robots do not remember where pucks are, as in the "
        "thesis).",
        f"- {protocol.trials} trials per group size (the thesis reports typical runs, not a trial count); the "
        "20-robot group is far denser in this arena than the thesis's physical runs of 6-7 robots.",
        "- Pucks are detected only by the break-beams between the fork prongs (the forward IRs are above puck "
        "height), so a robot finds a puck by driving onto it.",
    ]
    return "\n".join(out)


__all__ = ["DEFAULT_OPTIONS", "OPTION_RANGES", "ForagingExperiment", "run_forage_trial", "world"]
