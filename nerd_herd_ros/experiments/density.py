"""Group density and the mean-free-path estimate of interference (thesis section 2.4.8) vs safe-wandering.

Section 2.4.8 proposes *group density* -- the sum of the agents' footprints
over the area of the interaction space -- as the key parameter for
estimating interference, and the *mean free path* computed from the number
and size of the agents to estimate "how many collisions are expected between
agents executing random walks".  This experiment computes both for groups of
``sizes`` robots in a walled ``arena`` m square and compares them with what
safe-wandering robots (Algorithm 4.3, the ``safe_wander`` task) actually do.

Estimate (2-D kinetic theory, written down before any trial)
    * footprint: a disc of diameter δ_avoid (two robots interact when their
      centres come within δ_avoid, the distance of Avoid-Other-Agents);
      group density ρ = N · π (δ_avoid / 2)² / A, A the area the centres can
      reach ((side − 2 · 0.15 m)²);
    * number density of the others n = (N − 1) / A; a disc of diameter d
      moving among others sweeps a strip 2d wide; with equal speeds v in
      random directions the mean relative speed is (4/π) v, so the encounter
      rate per robot is r = n · 2d · (4/π) · v and the mean free path
      λ = v / r = π / (8 n d);
    * expected *encounters* (centres coming within δ_avoid) with d = δ_avoid
      and expected *collisions* (bodies touching) with d = the robot's mean
      width, perimeter / π (Cauchy's formula for a 0.30 × 0.20 m rectangle:
      0.32 m), over the trial, using the robots' true mean speed.

Measured (ground truth every tick)
    encounters (pairs whose centre distance drops below δ_avoid), robot-robot
    collisions (the simulator's contact count), true mean speed and path,
    the measured mean free path (path per encounter), and the share of
    robot-time spent avoiding other robots (Algorithm 4.1, radio) and avoiding
    anything else (Algorithm 4.2, IR and contact) -- read from the
    controller's safe-wandering behavior, which is what the robot did.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np

from . import chapter5_common as c5
from .base import ARENA_SIDE, DIFFERS, FIGDIR, PARTLY, REPRODUCED, Analysis, Experiment, OptionRange, Protocol, at_least

DEFAULT_OPTIONS: dict[str, Any] = {
    "sizes": [2, 5, 10, 15, 20],  # group sizes (densities) in the same arena
    "arena": 5.0,  # square arena side, m
}

#: The allowed values of every option (the runner refuses others before any trial; ``experiment list`` shows them).
OPTION_RANGES: dict[str, OptionRange] = {
    "sizes": at_least(2),  # the estimate needs another robot to meet
    "arena": ARENA_SIDE,
}
#: How near a wall's face the robots' centres come, m: the interaction space is the arena less this
#: band.  Not half the body width (0.10 m): safe-wandering turns away before the body touches, and
#: the fork keeps a robot facing a wall farther off; a review measured centres no nearer than 0.144 m
#: (2026-12-13, with the walls' faces on the arena boundary).
WALL_MARGIN = 0.15


def body_width() -> float:
    """Mean width of the robot's body (perimeter / π, Cauchy), m."""
    from nerd_herd_ros.sim.config import RobotConfig

    r = RobotConfig()
    return 2.0 * (r.length + r.width) / math.pi


def estimate(n: int, side: float, delta: float, speed: float, duration: float) -> dict[str, float]:
    """Section 2.4.8's density and mean-free-path estimates for ``n`` robots at mean speed ``speed``."""
    area = (side - 2 * WALL_MARGIN) ** 2
    others = max(n - 1, 0) / area
    out = {"area": area, "density": n * math.pi * (delta / 2) ** 2 / area,
           "body_density": n * math.pi * (body_width() / 2) ** 2 / area}
    for key, d in (("encounter", delta), ("collision", body_width())):
        rate = others * 2.0 * d * (4.0 / math.pi) * speed  # per robot per second
        out[f"{key}_rate"] = rate
        out[f"{key}_free_path"] = math.pi / (8.0 * others * d) if others > 0 else math.inf
        out[f"{key}s"] = 0.5 * n * rate * duration  # pair events in the trial
    return out


class _Recorder:
    """Wraps one behavior's ``step`` to record the rows it was active for (this trial's controller only)."""

    def __init__(self, behavior: Any) -> None:
        self.inner = behavior.step
        self.active = None
        behavior.step = self

    def __call__(self, ctx: Any, rows: np.ndarray) -> Any:
        out = self.inner(ctx, rows)
        self.active = out.active & rows
        return out


def run_density_trial(config: dict[str, Any], seed: int) -> dict[str, Any]:
    from nerd_herd_ros.behaviors.params import BehaviorParams
    from nerd_herd_ros.behaviors.wander import SafeWandering

    n = int(config["robots"])
    side = float(config["arena"])
    cfg = c5.sim_config({"arena": {"width": side, "height": side}, "robots": {"count": n, "start": "random"},
                         "pucks": {"count": 0}}, config)
    delta = BehaviorParams().avoid.delta_avoid
    sim, ctl, obs = c5.start("safe_wander", cfg, seed)
    sw = next(nd.behavior for nd in ctl.graph.nodes if isinstance(getattr(nd, "behavior", None), SafeWandering))
    rec_obst = _Recorder(sw.avoid.obstacles)
    rec_agent = _Recorder(sw.avoid.agents)
    dt = cfg.dt
    ticks = int(round(float(config["duration"]) / dt))
    gt = sim.ground_truth()
    last = gt.poses[:, :2].copy()
    inside = c5.pairwise(last) < delta
    path = np.zeros(n)
    encounters = 0
    obst_ticks = agent_ticks = 0
    vrel_sum, vrel_k = 0.0, 0
    iu = np.triu_indices(n, 1)
    for k in range(ticks):
        obs = sim.step(ctl.step(obs))
        if rec_obst.active is not None:
            obst_ticks += int(rec_obst.active.sum())
            a = rec_agent.active & ~rec_obst.active if rec_agent.active is not None else np.zeros(n, dtype=bool)
            agent_ticks += int(a.sum())
        gt = sim.ground_truth()
        xy = gt.poses[:, :2]
        path += np.hypot(*(xy - last).T)
        last = xy.copy()
        now = c5.pairwise(xy) < delta
        encounters += int((now & ~inside)[iu].sum())
        inside = now
        if n >= 2 and k % 10 == 0:
            v = gt.velocities[:, :2]
            dv = np.hypot(v[:, None, 0] - v[None, :, 0], v[:, None, 1] - v[None, :, 1])[iu]
            vrel_sum += float(dv.sum())
            vrel_k += int(dv.size)
    t = float(gt.t)
    speed = float(path.mean() / max(t, 1e-9))
    est = estimate(n, side, delta, speed, t)
    return {
        "density": est["density"],
        "body_density": est["body_density"],
        "mean_speed": speed,
        "mean_relative_speed": vrel_sum / vrel_k if vrel_k else math.nan,
        "encounters": encounters,
        "encounters_expected": est["encounters"],
        "encounter_rate": 2.0 * encounters / max(n * t, 1e-9),
        "encounter_rate_expected": est["encounter_rate"],
        "free_path": float(path.sum() / (2.0 * encounters)) if encounters else math.nan,
        "free_path_expected": est["encounter_free_path"],
        "collisions": int(gt.robot_collisions),
        "collisions_expected": est["collisions"],
        "collision_rate": 2.0 * gt.robot_collisions / max(n * t, 1e-9),
        "collision_rate_expected": est["collision_rate"],
        "wall_contacts": int(gt.wall_contacts),
        "avoid_agents_share": agent_ticks / max(n * ticks, 1),
        "avoid_obstacles_share": obst_ticks / max(n * ticks, 1),
        "avoid_share": (agent_ticks + obst_ticks) / max(n * ticks, 1),
    }


class DensityExperiment(Experiment):
    name = "density"
    title = "group density and the mean-free-path estimate of interference vs safe-wandering (section 2.4.8)"
    claim = (
        "\"Agent density is a key parameter for estimating interference\": group density is the sum of the agents' "
        "footprints over the interaction space, and \"using the number and size of the agents is enough to compute "
        "the mean free path of an agent and use it to estimate how many collisions are expected between agents "
        "executing random walks\" -- a rough approximation that still provides useful metrics of the group's "
        "dynamics (section 2.4.8)."
    )
    protocol = Protocol(trials=6, robots=20, duration=240.0, options=dict(DEFAULT_OPTIONS))
    option_ranges = OPTION_RANGES

    def cells(self, protocol: Protocol) -> list[dict[str, Any]]:
        sizes = sorted({int(n) for n in protocol.options["sizes"] if 2 <= int(n) <= int(protocol.robots)})
        if not sizes:
            raise ValueError(f"no group size (>= 2) of {protocol.options['sizes']} is at most --robots "
                             f"{protocol.robots}")
        return [{"robots": n} for n in reversed(sizes)]  # largest first: the longest trials start first

    def trial(self, config: dict[str, Any], seed: int) -> dict[str, Any]:
        return run_density_trial(config, seed)

    def analyse(self, rows: list[dict[str, Any]], protocol: Protocol, out_dir: Path) -> Analysis:
        import warnings

        with warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)
            return analyse(self, rows, protocol, out_dir)


def _ratio(rows: list[dict[str, Any]], key: str) -> list[float]:
    out = []
    for r in rows:
        e = float(r[f"{key}_expected"])
        out.append(float(r[key]) / e if e > 0 else math.nan)
    return out


def analyse(exp: Experiment, rows: list[dict[str, Any]], protocol: Protocol, out_dir: Path) -> Analysis:
    from nerd_herd_ros.behaviors.params import BehaviorParams

    delta = BehaviorParams().avoid.delta_avoid
    sizes = sorted({int(r["robots"]) for r in rows})
    by = {n: [r for r in rows if int(r["robots"]) == n] for n in sizes}
    per = []
    for n in sizes:
        sub = by[n]
        per.append({
            "robots": n,
            "density": float(sub[0]["density"]),
            "body_density": float(sub[0]["body_density"]),
            "speed": c5.summary(c5.column(sub, "mean_speed")),
            "encounter_rate": c5.summary(c5.column(sub, "encounter_rate")),
            "encounter_rate_expected": c5.summary(c5.column(sub, "encounter_rate_expected")),
            "encounter_ratio": c5.summary(_ratio(sub, "encounters")),
            "free_path": c5.summary(c5.column(sub, "free_path")),
            "free_path_expected": c5.summary(c5.column(sub, "free_path_expected")),
            "collisions": c5.summary(c5.column(sub, "collisions")),
            "collisions_expected": c5.summary(c5.column(sub, "collisions_expected")),
            "collision_ratio": c5.summary(_ratio(sub, "collisions")),
            "avoid_agents": c5.summary(c5.column(sub, "avoid_agents_share")),
            "avoid_obstacles": c5.summary(c5.column(sub, "avoid_obstacles_share")),
            "avoid": c5.summary(c5.column(sub, "avoid_share")),
        })
    dens = c5.column(rows, "density")
    enc_trend = c5.trend(dens, c5.column(rows, "encounter_rate"))
    pred_vs_meas = c5.trend(c5.column(rows, "encounter_rate_expected"), c5.column(rows, "encounter_rate"))
    coll_trend = c5.trend(dens, c5.column(rows, "collision_rate"))
    avoid_trend = c5.trend(dens, c5.column(rows, "avoid_agents_share"))
    ratio_trend = c5.trend(dens, _ratio(rows, "encounters"))
    # proportionality: least-squares slope through the origin of measured vs predicted encounter rate
    x = np.asarray(c5.column(rows, "encounter_rate_expected"))
    y = np.asarray(c5.column(rows, "encounter_rate"))
    ok = np.isfinite(x) & np.isfinite(y)
    slope = float((x[ok] * y[ok]).sum() / (x[ok] ** 2).sum()) if ok.any() and (x[ok] ** 2).sum() > 0 else math.nan
    r2 = (1.0 - float(((y[ok] - slope * x[ok]) ** 2).sum() / ((y[ok] - y[ok].mean()) ** 2).sum())
          if ok.sum() > 2 and np.ptp(y[ok]) > 0 else math.nan)
    within = [p for p in per if p["encounter_ratio"]["n"] and 0.5 <= p["encounter_ratio"]["mean"] <= 2.0]
    tracks = bool(enc_trend["significant"] and enc_trend["rho"] > 0 and pred_vs_meas["significant"])
    if tracks and len(within) == len(per):
        verdict = REPRODUCED
    elif tracks:
        verdict = PARTLY
    else:
        verdict = DIFFERS
    figures = _figures(per, out_dir)
    headline = {
        "delta_avoid_m": delta,
        "body_width_m": body_width(),
        "per_size": per,
        "encounter_rate_vs_density": enc_trend,
        "measured_vs_predicted_encounter_rate": pred_vs_meas,
        "proportional_fit": {"slope": slope, "r2": r2},
        "encounter_ratio_vs_density": ratio_trend,
        "collision_rate_vs_density": coll_trend,
        "agent_avoidance_vs_density": avoid_trend,
        "ratios_within_factor_2": len(within),
    }
    o = protocol.options
    out = [
        f"Set-up: {', '.join(map(str, sizes))} robots safe-wandering (Algorithm 4.3) in a walled {o['arena']:g} m "
        f"square for {protocol.duration:g} s, random starts. Footprint: a disc of diameter δ_avoid = {delta:g} m; "
        f"interaction space: the {(float(o['arena']) - 2 * WALL_MARGIN):g} m square the centres can reach; "
        f"collision width: the body's mean width {body_width():.3f} m. Estimates from the robots' true mean speed "
        "(see the module docstring for the formulas: λ = π / (8 n d), rate = n · 2d · (4/π) · v).",
        "",
        f"![density]({FIGDIR}density.png)",
        "",
        "| robots | group density ρ | body density | mean speed (m/s) | encounters / robot / min, measured | "
        "estimated | measured / estimated | mean free path measured / estimated (m) | collisions measured | "
        "estimated (random walk) | time avoiding robots | avoiding anything else |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for p in per:
        out.append(
            f"| {p['robots']} | {p['density']:.3f} | {p['body_density']:.3f} | {p['speed']['mean']:.3f} | "
            f"{60 * p['encounter_rate']['mean']:.2f} ± {60 * p['encounter_rate']['std']:.2f} | "
            f"{60 * p['encounter_rate_expected']['mean']:.2f} | {c5.fmt(p['encounter_ratio']['mean'], '.2f')} "
            f"({c5.fmt(p['encounter_ratio']['ci95'][0], '.2f')}–{c5.fmt(p['encounter_ratio']['ci95'][1], '.2f')}) | "
            f"{c5.fmt(p['free_path']['mean'], '.1f')} / {c5.fmt(p['free_path_expected']['mean'], '.1f')} | "
            f"{c5.fmt(p['collisions']['mean'])} ± {c5.fmt(p['collisions']['std'])} | "
            f"{c5.fmt(p['collisions_expected']['mean'])} | {100 * p['avoid_agents']['mean']:.1f} % | "
            f"{100 * p['avoid_obstacles']['mean']:.1f} % |")
    out += [
        "",
        f"- Measured encounter rate against group density: {c5.trend_text(enc_trend)}; against the estimate: "
        f"{c5.trend_text(pred_vs_meas)}; a line through the origin gives measured ≈ {c5.fmt(slope, '.2f')} × "
        f"estimated (R² {c5.fmt(r2, '.2f')}).",
        f"- Measured / estimated encounters against density: {c5.trend_text(ratio_trend)}; within a factor of two "
        f"of the estimate at {len(within)} of {len(per)} densities.",
        f"- Collisions (bodies touching) against density: {c5.trend_text(coll_trend)}. They stay far below the "
        "random-walk estimate: safe-wandering turns away from robots within δ_avoid before their bodies meet -- the "
        "estimate counts what would happen without avoidance, i.e. how much avoiding (social rules) the density calls "
        "for.",
        f"- Share of time spent avoiding other robots against density: {c5.trend_text(avoid_trend)}.",
        "",
        "Verdict rule: reproduced = the measured encounter rate grows significantly with density and with the "
        "estimate, and stays within a factor of two of it at every density; partly = the first two only.",
        "",
        "### Departures from the thesis",
        "",
        "- Section 2.4.8 is a proposal without numbers or a formula; the footprint (δ_avoid disc), the wall "
        "margin and the 2-D kinetic-theory formula are this project's reading of it.",
        "- Safe-wandering is not a random walk: robots move straight for d_forward between random turns and avoid "
        "each other, so encounters are counted as centres coming within δ_avoid (the estimate's event), and "
        "body collisions are reported against the random-walk estimate separately.",
    ]
    printed = "Encounters per robot per minute, measured vs estimated\n" + "\n".join(
        f"  N {p['robots']:>2} (ρ {p['density']:.3f}): {60 * p['encounter_rate']['mean']:.2f} vs "
        f"{60 * p['encounter_rate_expected']['mean']:.2f}; collisions {c5.fmt(p['collisions']['mean'])} vs "
        f"{c5.fmt(p['collisions_expected']['mean'])}; avoiding robots {100 * p['avoid_agents']['mean']:.1f} %"
        for p in per)
    return Analysis(headline=headline, verdict=verdict, section="\n".join(out), figures=figures, printed=printed)


def _figures(per: list[dict[str, Any]], out_dir: Path) -> list[str]:
    plt = c5.plt()
    fig, axes = plt.subplots(1, 2, figsize=(7.6, 3.2), dpi=100)
    d = [p["density"] for p in per]
    ax = axes[0]
    err = [60 * (p["encounter_rate"]["mean"] - p["encounter_rate"]["ci95"][0]) if p["encounter_rate"]["n"] > 1
           else 0.0 for p in per]
    ax.errorbar(d, [60 * p["encounter_rate"]["mean"] for p in per], yerr=err, marker="o", capsize=3,
                label="measured encounters", color="#1f4e89")
    ax.plot(d, [60 * p["encounter_rate_expected"]["mean"] for p in per], "--", color="#1f4e89", label="estimated")
    ax.set_xlabel("group density ρ")
    ax.set_ylabel("encounters per robot per minute")
    ax.legend(fontsize=7)
    ax.set_title("Encounters within δ_avoid", fontsize=9)
    ax = axes[1]
    ax.plot(d, [p["collisions"]["mean"] for p in per], "o-", color="#b03a2e", label="collisions measured")
    ax.plot(d, [p["collisions_expected"]["mean"] for p in per], "--", color="#b03a2e", label="random-walk estimate")
    ax.set_yscale("log")
    ax2 = ax.twinx()
    ax2.plot(d, [100 * p["avoid_agents"]["mean"] for p in per], "s-", color="#555555", label="time avoiding robots")
    ax2.set_ylabel("time avoiding robots (%)")
    ax.set_xlabel("group density ρ")
    ax.set_ylabel("collisions per trial")
    h1, l1 = ax.get_legend_handles_labels()
    h2, l2 = ax2.get_legend_handles_labels()
    ax.legend(h1 + h2, l1 + l2, fontsize=7, loc="upper left")
    ax.set_title("Collisions and avoidance", fontsize=9)
    c5.save(fig, out_dir / "density.png")
    return ["density.png"]


__all__ = ["DEFAULT_OPTIONS", "OPTION_RANGES", "DensityExperiment", "estimate", "run_density_trial"]
