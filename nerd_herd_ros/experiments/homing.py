"""Homing (thesis section 4.4.5; Figures 4-8 to 4-11): interference grows with the group size.

Set-up
    A walled square arena (``arena`` m, default 5 m) without pucks and a square
    home region of side ``home`` m in the corner at the origin (Figure 4-11:
    "home is located in the region (x, y) = (0..50, 0..50)").  ``n`` in
    ``sizes`` (1, 3, 5, 10, 15, 20) robots start at random poses outside home
    (centres at least ``start_clearance`` apart and ``start_margin`` from the
    home region) and run the ``home`` task: Algorithm 4.8's greedy pursuit of
    p_home (the centre of the home region) on the robot's own radio position
    estimate, IR/contact avoidance overriding; at home a robot creeps on
    toward p_home until blocked (the behavior's settling rule).

Termination
    Every robot's true centre inside the home region at the same time
    (checked every 0.1 s tick), or the cap (``duration``).

Measures (ground truth)
    * time until all are home (not reached within the cap: counted at the
      cap in the trend test, reported as a share);
    * per robot, the time of its first arrival in the home region and its
      path ratio: true path length until that arrival over the straight-line
      distance from its start to the home region along the line to p_home
      (1 = a perfectly direct path; Figures 4-8 to 4-11 show how far from it
      the trails are);
    * blocked time: seconds a robot not yet home moved slower than 1 cm/s;
    * robot-robot collisions per robot.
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
    at_least,
    positive,
)

DEFAULT_OPTIONS: dict[str, Any] = {
    "arena": 5.0,  # square arena side, m
    "home": 2.0,  # side of the square home region in the corner at the origin, m
    "sizes": [1, 3, 5, 10, 15, 20],  # group sizes (capped by --robots)
    "start_clearance": 0.5,  # start centres at least this far apart, m
    "start_margin": 0.3,  # start centres at least this far outside the home region, m
    "trail_every": 2.0,  # seconds between the trail samples kept in trials.jsonl (figure)
}

#: The allowed values of every option (the runner refuses others before any trial; ``experiment list`` shows them).
OPTION_RANGES: dict[str, OptionRange] = {
    "arena": ARENA_SIDE,
    "home": positive("m"),
    "sizes": at_least(1),
    "start_clearance": at_least(0.0, "m"),
    "start_margin": at_least(0.0, "m"),
    "trail_every": positive("s"),
}

_BLOCKED_SPEED = 0.01  # m/s


def entry_distance(start: np.ndarray, goal: tuple[float, float], box: tuple[float, float, float, float]) -> np.ndarray:
    """Straight-line distance from each start ``(n, 2)`` to where the segment to ``goal`` enters ``box``."""
    s = np.asarray(start, dtype=float)[:, :2]
    g = np.asarray(goal, dtype=float)
    x0, y0, x1, y1 = box
    d = g - s
    t = np.zeros(s.shape[0])
    for k, (lo, hi) in enumerate(((x0, x1), (y0, y1))):
        with np.errstate(divide="ignore", invalid="ignore"):
            tk = np.where(s[:, k] < lo, (lo - s[:, k]) / d[:, k], np.where(s[:, k] > hi, (hi - s[:, k]) / d[:, k], 0.0))
        t = np.maximum(t, np.nan_to_num(tk))
    return t * np.hypot(d[:, 0], d[:, 1])


def in_box(xy: np.ndarray, box: tuple[float, float, float, float]) -> np.ndarray:
    x0, y0, x1, y1 = box
    return (xy[:, 0] >= x0) & (xy[:, 0] <= x1) & (xy[:, 1] >= y0) & (xy[:, 1] <= y1)


class HomingExperiment(Experiment):
    name = "homing"
    title = "homing: interference grows with the group size (Figs. 4-10, 4-11)"
    claim = (
        "Greedy homing (Algorithm 4.8) is effective while the density of agents is low; when many agents home "
        "within confined space they interfere, competing for space around the goal region, and their paths "
        "become circuitous: interference grows with proximity and group size and slows individual performance "
        "(section 4.4.5, Figures 4-10 and 4-11; the thesis gives trails, no numbers)."
    )
    protocol = Protocol(trials=20, robots=20, duration=200.0, options=dict(DEFAULT_OPTIONS))
    option_ranges = OPTION_RANGES

    def cells(self, protocol: Protocol) -> list[dict[str, Any]]:
        return [{"robots": n} for n in c4.sizes_up_to(protocol.options["sizes"], protocol.robots)]

    # ------------------------------------------------------------------ trial
    def trial(self, config: dict[str, Any], seed: int) -> dict[str, Any]:
        from nerd_herd_ros import rng as rngmod
        from nerd_herd_ros.behaviors.controller import make_controller
        from nerd_herd_ros.sim.simulator import Simulator

        n = int(config["robots"])
        arena = float(config["arena"])
        h = float(config["home"])
        box = (0.0, 0.0, h, h)
        goal = (h / 2.0, h / 2.0)
        cfg = c4.world(arena, n, "random", arena={"home": list(box)})
        sim = Simulator(cfg)
        sim.reset(seed)
        starts = c4.sample_starts(c4.own_rng(seed, 2), n, arena, float(config["start_clearance"]),
                                  wall=0.25, exclude=box, exclude_margin=float(config["start_margin"]))
        obs = c4.place(sim, starts)
        ctl = make_controller("home", n, params={"home": {"region": list(box)}},
                              rng=rngmod.streams(seed)["controllers"])
        straight = entry_distance(starts, goal, box)
        arrival = np.full(n, np.nan)
        path_at = np.full(n, np.nan)
        blocked = np.zeros(n)
        dt = float(sim.dt)
        every = max(1, int(round(float(config["trail_every"]) / dt)))
        trail: list[list[list[float]]] = [np.round(starts[:, :2], 2).tolist()]

        def on_tick(gt: Any, odo: Any) -> None:
            xy = gt.poses[:, :2]
            speed = np.hypot(gt.velocities[:, 0], gt.velocities[:, 1])
            waiting = np.isnan(arrival)
            blocked[waiting & (speed < _BLOCKED_SPEED)] += dt
            new = waiting & in_box(xy, box)
            if new.any():
                arrival[new] = gt.t
                path_at[new] = odo.path[new]
            if gt.tick % every == 0:
                trail.append(np.round(xy, 2).tolist())

        ticks = int(round(float(config["duration"]) / dt))
        t_done, odo, gt = c4.run_controller(sim, ctl, obs, ticks, lambda g: bool(in_box(g.poses[:, :2], box).all()),
                                            on_tick)
        ratio = np.where(np.isfinite(path_at) & (straight > 0), path_at / np.maximum(straight, 1e-9), np.nan)
        arrived = np.isfinite(arrival)
        if gt.tick % every:
            trail.append(np.round(gt.poses[:, :2], 2).tolist())
        return {
            "all_home": t_done is not None,
            "time_all_home_s": math.nan if t_done is None else t_done,
            "arrived_share": float(arrived.mean()),
            "home_share_end": float(in_box(gt.poses[:, :2], box).mean()),
            "arrival_mean_s": float(np.nanmean(arrival)) if arrived.any() else math.nan,
            "time_90_s": _quantile_arrival(arrival, 0.9),
            "last_arrival_s": float(np.nanmax(arrival)) if arrived.all() else math.nan,
            "path_ratio_mean": float(np.nanmean(ratio)) if np.isfinite(ratio).any() else math.nan,
            "path_ratio_max": float(np.nanmax(ratio)) if np.isfinite(ratio).any() else math.nan,
            "straight_m_mean": float(straight.mean()),
            "path_m_per_robot": float(odo.path.mean()),
            "blocked_s_per_robot": float(blocked.mean()),
            "collisions_per_robot": float(gt.robot_collisions) / n,
            "arrival": [None if not math.isfinite(a) else round(float(a), 1) for a in arrival],
            "path_ratio": [None if not math.isfinite(r) else round(float(r), 3) for r in ratio],
            "trail": trail,
        }

    # ---------------------------------------------------------------- analyse
    def analyse(self, rows: list[dict[str, Any]], protocol: Protocol, out_dir: Path) -> Analysis:
        o = protocol.options
        cap = protocol.duration
        sizes = sorted({int(r["robots"]) for r in rows})

        def col(n: int, key: str) -> list[float]:
            return c4.column(c4.select(rows, robots=n), key)

        def capped(n: int, key: str = "time_all_home_s") -> list[float]:
            return [cap if not math.isfinite(v) else v for v in col(n, key)]

        metrics = {
            "time_all_home_s": ("time until all home, s (not home: the cap)", capped),
            "time_90_s": ("time until 90 % have arrived, s (not: the cap)", lambda n: capped(n, "time_90_s")),
            "arrival_mean_s": ("mean arrival time, s", lambda n: col(n, "arrival_mean_s")),
            "path_ratio_mean": ("path ratio (path / straight line)", lambda n: col(n, "path_ratio_mean")),
            "blocked_s_per_robot": ("blocked time per robot, s", lambda n: col(n, "blocked_s_per_robot")),
            "collisions_per_robot": ("collisions per robot", lambda n: col(n, "collisions_per_robot")),
        }
        per_size = {key: {str(n): c4.summary(fn(n)) for n in sizes} for key, (_, fn) in metrics.items()}
        trends = {key: c4.trend([n for n in sizes for _ in fn(n)], [v for n in sizes for v in fn(n)])
                  for key, (_, fn) in metrics.items()}
        ends = {}
        if len(sizes) >= 2:
            for key, (_, fn) in metrics.items():
                cmp = stats.compare(fn(sizes[0]), fn(sizes[-1]))
                ends[key] = {"small": sizes[0], "large": sizes[-1], "mean_small": cmp.mean_a,
                             "mean_large": cmp.mean_b, "p_value": cmp.p_value, "significant": cmp.significant}
        all_home = {str(n): stats.mean(col(n, "all_home")) for n in sizes}

        pyplot = c4.plt()
        fig, axes = pyplot.subplots(1, 3, figsize=(9.0, 3.0), dpi=100)
        for ax, key in zip(axes, ("time_all_home_s", "path_ratio_mean", "blocked_s_per_robot"), strict=True):
            label, fn = metrics[key]
            ss = [stats.summarize(fn(n)) for n in sizes]
            m = np.array([s.mean for s in ss])
            lo = np.nan_to_num(np.array([s.mean - s.ci_low if s.n > 1 else 0.0 for s in ss]))
            hi = np.nan_to_num(np.array([s.ci_high - s.mean if s.n > 1 else 0.0 for s in ss]))
            ax.errorbar(sizes, m, yerr=[lo, hi], fmt="o-", capsize=3, color="#1f4e99")
            ax.set_xlabel("group size")
            ax.set_title(label, fontsize=8)
            ax.set_xticks(sizes)
            ax.grid(alpha=0.3)
        axes[0].axhline(cap, color="#b03a2e", ls="--", lw=0.8)
        fig.suptitle("Homing: mean and 95 % CI over trials", fontsize=9)
        fig.tight_layout()
        fig.savefig(out_dir / "homing_interference.png")
        pyplot.close(fig)
        _trails(out_dir / "figure_4_10_11.png", rows, sizes, float(o["arena"]), float(o["home"]))

        growing = [k for k in ("time_all_home_s", "path_ratio_mean", "blocked_s_per_robot")
                   if trends[k]["significant"] and trends[k]["rho"] > 0]
        claims = {
            "time_grows": "time_all_home_s" in growing,
            "paths_more_circuitous": "path_ratio_mean" in growing,
            "more_blocking": "blocked_s_per_robot" in growing,
        }
        verdict = REPRODUCED if all(claims.values()) else (PARTLY if any(claims.values()) else DIFFERS)
        headline = {"sizes": sizes, "cap_s": cap, "per_size": per_size, "all_home_share": all_home,
                    "trend": trends, "smallest_vs_largest": ends, "claims": claims}

        table = []
        for n in sizes:
            table.append([n, c4.cell_text(capped(n)), f"{100 * all_home[str(n)]:.0f} %",
                          c4.cell_text(capped(n, "time_90_s")),
                          c4.cell_text(col(n, "arrival_mean_s")), c4.cell_text(col(n, "path_ratio_mean"), ".2f"),
                          c4.cell_text(col(n, "blocked_s_per_robot")),
                          c4.cell_text(col(n, "collisions_per_robot"), ".2f")])
        trend_lines = [f"- {metrics[k][0]}: Spearman ρ {c4.fmt(t['rho'], '.2f')} with n, p {c4.fmt_p(t['p_value'])}"
                       + (f"; n {ends[k]['small']} vs {ends[k]['large']}: {c4.fmt(ends[k]['mean_small'], '.2f')} → "
                          f"{c4.fmt(ends[k]['mean_large'], '.2f')} (Welch p {c4.fmt_p(ends[k]['p_value'])})"
                          if k in ends else "") for k, t in trends.items()]
        names = {"time_grows": "the time until all are home grows with the group size",
                 "paths_more_circuitous": "paths become more circuitous (path ratio grows with the group size)",
                 "more_blocking": "robots spend more time blocked before reaching home"}
        section = "\n".join([
            f"Set-up: a {o['arena']:g} m × {o['arena']:g} m walled arena, a {o['home']:g} m × {o['home']:g} m home "
            f"region in the corner at the origin, group sizes {', '.join(map(str, sizes))}, random starts outside "
            f"home (centres ≥ {o['start_clearance']:g} m apart, ≥ {o['start_margin']:g} m from home), the `home` "
            f"task (greedy pursuit of the home centre on the robot's own radio position estimate, IR/contact "
            f"avoidance overriding, settling toward the centre once home). A trial ends when every robot's true "
            f"centre is inside the home region, or at {cap:g} s. Path ratio: true path until a robot first enters "
            f"home over the straight-line distance from its start to the home region along the line to the home "
            f"centre (robots that never arrive are left out of it). Blocked: a robot not yet home moving slower "
            f"than 1 cm/s.",
            "",
            f"![interference]({FIGDIR}homing_interference.png)",
            "",
            f"![trails]({FIGDIR}figure_4_10_11.png)",
            "",
            c4.md_table(["n", "time until all home, s, mean ± sd (95 % CI)", "all home within the cap",
                         "time until 90 % arrived, s",
                         "mean arrival time, s", "path ratio", "blocked time per robot, s", "collisions per robot"],
                        table),
            "",
            *trend_lines,
            "",
            "### Verdict per claim",
            "",
            *[f"- {names[k]}: " + ("**holds**" if v else "**does not hold**") for k, v in claims.items()],
            "",
            "### Departures from the thesis and choices where it is silent",
            "",
            "- The thesis shows homing interference with trails (Figures 4-8 to 4-11) and gives no numbers; the "
            "measures above are this project's.",
            f"- Arena, home size and start rules are this project's choices (`--set home=...`). A trial that has not "
            f"got everyone home at {cap:g} s counts at the cap in the trend test of the time until all are home, "
            "which understates the growth.",
            "- At home the robots creep toward the home centre until blocked (the behavior's settling rule); the "
            "literal Algorithm 4.8 stops at the region's edge and keeps the later robots out even sooner.",
            "",
        ])
        lines = ["Homing: mean ± sd per group size",
                 f"{'n':>3} {'all home (s)':>16} {'share':>6} {'path ratio':>12} {'blocked s':>12}"]
        for n in sizes:
            t = per_size["time_all_home_s"][str(n)]
            p = per_size["path_ratio_mean"][str(n)]
            b = per_size["blocked_s_per_robot"][str(n)]
            lines.append(f"{n:>3} {c4.fmt(t['mean']):>8} ± {c4.fmt(t['std']):<6} {100 * all_home[str(n)]:>5.0f}% "
                         f"{c4.fmt(p['mean'], '.2f'):>6} ± {c4.fmt(p['std'], '.2f'):<4} "
                         f"{c4.fmt(b['mean']):>6} ± {c4.fmt(b['std']):<5}")
        for k, t in trends.items():
            lines.append(f"  {k}: Spearman rho {c4.fmt(t['rho'], '.2f')}, p {c4.fmt_p(t['p_value'])}")
        return Analysis(headline=headline, verdict=verdict, section=section,
                        figures=["homing_interference.png", "figure_4_10_11.png"], printed="\n".join(lines))


def _quantile_arrival(arrival: np.ndarray, share: float) -> float:
    """Time by which ``ceil(share * n)`` robots had first arrived (``nan`` if fewer ever did)."""
    k = int(math.ceil(share * arrival.shape[0] - 1e-9))
    done = np.sort(arrival[np.isfinite(arrival)])
    return float(done[k - 1]) if k >= 1 and done.shape[0] >= k else math.nan


def _trails(path: Path, rows: list[dict[str, Any]], sizes: list[int], arena: float, home: float) -> None:
    """Trails of the first trial of a small and of the largest group (the look of Figures 4-11 and 4-10)."""
    pyplot = c4.plt()
    picks = [n for n in (min(sizes, key=lambda s: abs(s - 4)), sizes[-1])]
    picks = sorted(set(picks))
    fig, axes = pyplot.subplots(1, len(picks), figsize=(3.2 * len(picks), 3.2), dpi=100)
    axes = np.atleast_1d(axes)
    for ax, n in zip(axes, picks, strict=True):
        sub = c4.select(rows, robots=n)
        if not sub or not sub[0].get("trail"):
            continue
        tr = np.asarray(sub[0]["trail"], dtype=float)  # (k, n, 2)
        ax.add_patch(pyplot.Rectangle((0, 0), home, home, fc="#dddddd", ec="none"))
        for i in range(tr.shape[1]):
            ax.plot(tr[:, i, 0], tr[:, i, 1], lw=0.7)
            ax.plot(tr[0, i, 0], tr[0, i, 1], "k.", ms=3)
        ax.set_xlim(0, arena)
        ax.set_ylim(0, arena)
        ax.set_aspect("equal")
        ax.set_title(f"{n} robots, trial 0 (home shaded)", fontsize=8)
        ax.tick_params(labelsize=6)
    fig.tight_layout()
    fig.savefig(path)
    pyplot.close(fig)


__all__ = ["DEFAULT_OPTIONS", "OPTION_RANGES", "HomingExperiment", "entry_distance"]
