"""Dispersion (thesis sections 4.4.3, 4.5.2, 4.5.3; Figures 4-19, 4-20, 4-21).

Set-up
    A walled square arena (``arena`` m, default 5 m, the simulator's default
    world) without pucks; ``n`` in ``sizes`` (3, 5, 10, 15, 20) robots run the
    ``disperse`` task (IR/contact avoidance overriding dispersion, which acts
    on radio positions: 1 Hz, noisy, lossy) with δ_disperse = ``delta``.

    Two initial conditions, as in Figure 4-19: *random* (the simulator's
    random start, anywhere free in the arena) and *packed*: the maximally
    packed configurations of Figure 4-20, built by :func:`hex_cluster` (the
    ``n`` points of a hexagonal lattice of pitch ``spacing`` nearest a centre,
    at the arena centre, random headings).  The lattice points are the centres
    of the robots' footprints (``BodyGeometry.footprint``, the smallest circle
    containing chassis and fork, half the fork length ahead of the chassis
    centre), so a pitch of at least the footprint's diameter (0.3606 m) packs
    the robots as tightly as any headings allow without overlap.  The thesis's Figure 4-19 packed
    start ("all of the agents start out in one half of the available space")
    and Figure 4-20's maximally packed states are both covered by this one,
    harder, configuration; the same configurations serve Figure 4-21.

Conditions (cells)
    * homogeneous vs hierarchical (pecking order by id, section 4.5.2) with
      the centroid algorithm (Algorithm 4.5), for every size and start;
    * the two other algorithms of section 4.4.3, two-nearest (Algorithm 4.6,
      ``neighbor``) and potential field, homogeneous, every size and start
      (option ``variants``);
    * the total-knowledge strategy (option ``optimal``) on the packed
      configurations: :class:`OuterLayerFirst`, a centralized planner using
      the true poses.  Every robot gets the target ``c + k (p - c)`` (the
      configuration scaled about its centroid so the closest pair ends
      ``delta + margin`` apart, a dispersed state reached with straight
      radial moves only); the robots are taken in layers by distance from the
      centroid and the outer layer moves first, each next layer once the
      layers outside it have arrived ("moving the outer agents first until
      enough space is cleared for the next layer to move", section 4.5.3).
      It drives the same simulated robots (same speed, actuation noise) with
      a proportional controller on the true pose.

Termination
    The dispersed state of section 4.3 on true positions: every pair farther
    apart than δ_disperse, checked every 0.1 s tick from t = 0; otherwise the
    trial ends at the cap (``duration``) and counts as not dispersed.

Measures (ground truth)
    moves per agent (see :data:`~.chapter4_common.MOVES_DOC`), time to the
    dispersed state, active time per agent, collisions.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np

from nerd_herd_ros.params import ConfigError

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
    unchecked,
)

DEFAULT_OPTIONS: dict[str, Any] = {
    "arena": 5.0,  # square arena side, m
    "delta": 0.75,  # δ_disperse, m (the behavior default; also the termination threshold)
    "sizes": [3, 5, 10, 15, 20],  # group sizes (capped by --robots)
    "spacing": 0.37,  # pitch of the packed configurations' footprint centres, m (>= the footprint diameter)
    "variants": True,  # also run the two-nearest and potential-field algorithms (homogeneous)
    "optimal": True,  # also run the total-knowledge outer-layer-first planner on the packed starts
    "margin": 0.1,  # the planner's targets are delta + margin apart, m
}

#: The allowed values of every option (the runner refuses others before any trial; ``experiment list`` shows them).
OPTION_RANGES: dict[str, OptionRange] = {
    "arena": ARENA_SIDE,
    "delta": positive("m"),
    "sizes": at_least(1),
    "spacing": positive("m"),
    "variants": unchecked("true or false"),
    "optimal": unchecked("true or false"),
    "margin": at_least(0.0, "m"),
}

ALGORITHMS = ("centroid", "neighbor", "potential")
ALGO_LABEL = {"centroid": "centroid (Alg. 4.5)", "neighbor": "two-nearest (Alg. 4.6)",
              "potential": "potential field", "optimal": "total knowledge (outer layer first)"}


class OuterLayerFirst:
    """The total-knowledge dispersion baseline: a centralized planner on the true poses.

    ``poses`` ``(n, 3)`` is the packed start.  Both targets and layers are
    taken from the footprint centres (``footprint_dx`` ahead of the chassis
    centres: the lattice points of a packed start), not from the chassis
    centres, which random headings put up to ``2 * footprint_dx`` off the
    lattice.  Targets (for the chassis centres): the footprint configuration
    scaled about its centroid by ``k = (delta + margin) / d_min``, ``d_min``
    its closest pair (the lattice pitch).  Layers: ``round(r / spacing)`` of
    each footprint centre's distance ``r`` from the centroid;
    the outermost moves first, a layer starts when every robot of the layers
    outside it is within ``tol`` of its target (or has made no progress for
    ``patience`` s).  Each moving robot turns toward its target and drives
    straight at it.
    """

    def __init__(self, poses: np.ndarray, delta: float, margin: float, spacing: float, speed: float = 0.12,
                 max_turn: float = 1.2, tol: float = 0.03, patience: float = 5.0, footprint_dx: float = 0.0) -> None:
        poses = np.asarray(poses, dtype=float)
        xy = poses[:, :2]
        self.n = xy.shape[0]
        # The lattice the packed start was built on: scaling the chassis centres instead would take their
        # heading-dependent closest pair (down to pitch - 2 * footprint_dx) for d_min, spread the targets
        # up to a quarter wider than needed and put the outer ring of 20 robots outside a 5 m arena.
        fp = xy + footprint_dx * np.column_stack([np.cos(poses[:, 2]), np.sin(poses[:, 2])])
        centre = fp.mean(axis=0) if self.n else np.zeros(2)
        fp_rel = fp - centre
        dmin = float(c4.distances(fp).min()) if self.n > 1 else 1.0
        self.scale = max(1.0, (delta + margin) / max(dmin, 1e-6))
        self.target = centre + self.scale * fp_rel
        r = np.hypot(fp_rel[:, 0], fp_rel[:, 1])
        self.layer = np.rint(r / max(spacing, 1e-6)).astype(int)
        self.layers = sorted(set(self.layer.tolist()), reverse=True)
        self.current = 0  # index into self.layers of the innermost layer allowed to move
        self.arrived = np.zeros(self.n, dtype=bool)
        self.speed, self.max_turn, self.tol, self.patience = speed, max_turn, tol, patience
        self.best = np.hypot(*(self.target - xy).T) if self.n else np.zeros(0)
        self.stall = np.zeros(self.n)

    def command(self, poses: np.ndarray, dt: float) -> tuple[np.ndarray, np.ndarray]:
        xy = poses[:, :2]
        th = poses[:, 2]
        rel = self.target - xy
        dist = np.hypot(rel[:, 0], rel[:, 1])
        self.arrived |= dist < self.tol
        improved = dist < self.best - 1e-3
        self.best = np.minimum(self.best, dist)
        self.stall = np.where(improved, 0.0, self.stall + dt)
        allowed = np.isin(self.layer, self.layers[: self.current + 1])
        done_outer = self.arrived | (self.stall > self.patience)
        while self.current < len(self.layers) - 1 and bool(np.all(done_outer[allowed])):
            self.current += 1
            allowed = np.isin(self.layer, self.layers[: self.current + 1])
            self.stall[allowed & ~self.arrived] = 0.0
        go = allowed & ~self.arrived
        err = (np.arctan2(rel[:, 1], rel[:, 0]) - th + math.pi) % (2 * math.pi) - math.pi
        w = np.clip(2.5 * err, -self.max_turn, self.max_turn)
        v = np.where(np.abs(err) < 0.35, np.minimum(self.speed, dist) * np.cos(err), 0.0)
        return np.where(go, v, 0.0), np.where(go, w, 0.0)


def packed_poses(n: int, arena: float, spacing: float, rng: np.random.Generator,
                 footprint: tuple[float, float]) -> np.ndarray:
    """Figure 4-20's maximally packed configuration of ``n`` robots at the arena centre, random headings.

    ``footprint`` is ``BodyGeometry.footprint`` (x offset ahead of the chassis centre, radius): the
    footprint centres are the lattice points, so no two robots overlap whatever their headings; the poses
    returned are those of the chassis centres.
    """
    dx, r = footprint
    if spacing < 2.0 * r:
        raise ConfigError(f"spacing: {spacing:g} m is less than the {2 * r:.4f} m a robot needs (the diameter of "
                         "the circle containing its body and fork); robots would overlap at the start")
    centres = c4.hex_cluster(n, spacing) + arena / 2.0
    heading = rng.uniform(-math.pi, math.pi, size=n)
    xy = centres - dx * np.column_stack([np.cos(heading), np.sin(heading)])
    return np.column_stack([xy, heading])


def start_world(config: dict[str, Any], seed: int) -> tuple[Any, Any]:
    """A trial's simulator, reset with ``seed`` and its robots at the ``start`` of ``config``, and the observation.

    ``random``: the simulator's own random placement; ``packed``: :func:`packed_poses` at ``spacing``.
    """
    from nerd_herd_ros.sim.simulator import Simulator

    n = int(config["robots"])
    arena = float(config["arena"])
    start = str(config["start"])
    if start not in ("random", "packed"):
        raise ValueError(f"start: expected random or packed, got {start!r}")
    sim = Simulator(c4.world(arena, n, "random"))
    obs = sim.reset(seed)
    if start == "packed":
        obs = c4.place(sim, packed_poses(n, arena, float(config["spacing"]), c4.own_rng(seed, 1), sim.geom.footprint))
    return sim, obs


class DispersionExperiment(Experiment):
    name = "dispersion"
    title = "dispersion: moves per agent, homogeneous vs hierarchical, algorithms, total knowledge (Figs. 4-19, 4-21)"
    claim = (
        "20 trials per group size (3, 5, 10, 15, 20) and algorithm in the Interaction Modeler (section 4.5.2, "
        "Figure 4-19): moves per agent to the static dispersed state (every pair farther than δ_disperse) grow "
        "with the group; a random start converges faster than a packed one for all algorithms; homogeneous "
        "agents did slightly better than hierarchical (pecking-order) ones, but the difference barely surpassed "
        "the trial-to-trial standard deviation and was not statistically significant; the centroid, two-nearest "
        "and potential-field algorithms did not differ significantly (section 4.4.3). On the packed "
        "configurations of Figure 4-20 the total-knowledge strategy (outer layer first) needs the fewest moves, "
        "and the distributed algorithms are slower only by a constant factor (section 4.5.3, Figure 4-21)."
    )
    protocol = Protocol(trials=20, robots=20, duration=240.0, options=dict(DEFAULT_OPTIONS))
    option_ranges = OPTION_RANGES

    def cells(self, protocol: Protocol) -> list[dict[str, Any]]:
        o = protocol.options
        sizes = c4.sizes_up_to(o["sizes"], protocol.robots)
        cells: list[dict[str, Any]] = []
        for start in ("random", "packed"):
            for n in sizes:
                for mode in ("homogeneous", "hierarchical"):
                    cells.append({"start": start, "robots": n, "algorithm": "centroid", "mode": mode})
                if o["variants"]:
                    for algo in ALGORITHMS[1:]:
                        cells.append({"start": start, "robots": n, "algorithm": algo, "mode": "homogeneous"})
        if o["optimal"]:
            for n in sizes:
                cells.append({"start": "packed", "robots": n, "algorithm": "optimal", "mode": "centralized"})
        return cells

    # ------------------------------------------------------------------ trial
    def trial(self, config: dict[str, Any], seed: int) -> dict[str, Any]:
        from nerd_herd_ros import rng as rngmod
        from nerd_herd_ros.behaviors.controller import make_controller
        from nerd_herd_ros.contract import Command
        from nerd_herd_ros.radio import PACKET_LEN

        n = int(config["robots"])
        delta = float(config["delta"])
        algo = str(config["algorithm"])
        sim, obs = start_world(config, seed)
        cfg = sim.cfg
        footprint = sim.geom.footprint
        gt0 = sim.ground_truth()
        ticks = int(round(float(config["duration"]) / sim.dt))

        def done(gt: Any) -> bool:
            return c4.dispersed(gt.poses, delta)

        if algo == "optimal":
            planner = OuterLayerFirst(gt0.poses, delta, float(config["margin"]), float(config["spacing"]),
                                      footprint_dx=footprint[0])

            class _Planner:  # the centralized "controller": reads the true poses, not observations
                def step(self, _obs: Any) -> Any:
                    cmd = Command.zeros(n, PACKET_LEN)
                    cmd.v, cmd.w = planner.command(sim.ground_truth().poses, sim.dt)
                    return cmd

            ctl: Any = _Planner()
        else:
            params = {"disperse": {"variant": algo, "hierarchical": config["mode"] == "hierarchical",
                                   "delta": delta}}
            ctl = make_controller("disperse", n, params=params, rng=rngmod.streams(seed)["controllers"])
        t_done, odo, gt = c4.run_controller(sim, ctl, obs, ticks, done)
        length = float(cfg.robots.length)
        moves = odo.path / length
        d_end = c4.distances(gt.poses)
        return {
            "dispersed": t_done is not None,
            "time_s": math.nan if t_done is None else t_done,
            "moves_per_agent": float(moves.mean()),
            "moves_max": float(moves.max()),
            "path_m_per_agent": float(odo.path.mean()),
            "active_s_per_agent": float(odo.active.mean()),
            "initial_min_distance": float(c4.distances(gt0.poses).min()) if n > 1 else math.nan,
            "final_min_distance": float(d_end.min()) if n > 1 else math.nan,
            "robot_collisions": int(gt.robot_collisions),
            "moves": np.round(moves, 3).tolist(),
        }

    # ---------------------------------------------------------------- analyse
    def analyse(self, rows: list[dict[str, Any]], protocol: Protocol, out_dir: Path) -> Analysis:
        o = protocol.options
        cap = protocol.duration
        sizes = sorted({int(r["robots"]) for r in rows})
        have_variants = any(r["algorithm"] in ("neighbor", "potential") for r in rows)
        have_optimal = any(r["algorithm"] == "optimal" for r in rows)

        def moves(start: str, n: int, algo: str, mode: str, key: str = "moves_per_agent") -> list[float]:
            return c4.column(c4.select(rows, start=start, robots=n, algorithm=algo, mode=mode), key)

        # -- homogeneous vs hierarchical (Figure 4-19)
        hh = []
        for start in ("random", "packed"):
            for n in sizes:
                a = moves(start, n, "centroid", "homogeneous")
                b = moves(start, n, "centroid", "hierarchical")
                cmp = stats.compare(a, b)
                tcmp = stats.compare(c4.capped(moves(start, n, "centroid", "homogeneous", "time_s"), cap),
                                     c4.capped(moves(start, n, "centroid", "hierarchical", "time_s"), cap))
                hh.append({"start": start, "robots": n, "homogeneous": c4.summary(a), "hierarchical": c4.summary(b),
                           "difference": cmp.difference, "p_value": cmp.p_value, "significant": cmp.significant,
                           "time_homogeneous": tcmp.mean_a, "time_hierarchical": tcmp.mean_b,
                           "time_p_value": tcmp.p_value})
        for r, p, tp in zip(hh, c4.holm([r["p_value"] for r in hh]), c4.holm([r["time_p_value"] for r in hh]),
                            strict=True):
            r["p_holm"] = p
            r["significant_holm"] = bool(math.isfinite(p) and p < stats.ALPHA)
            r["time_p_holm"] = tp
            r["time_significant_holm"] = bool(math.isfinite(tp) and tp < stats.ALPHA)
        hier_worse = sum(1 for r in hh if r["difference"] > 0)
        hier_slower = sum(1 for r in hh if r["time_hierarchical"] > r["time_homogeneous"])
        hier_slower_sig = [r for r in hh if r["time_hierarchical"] > r["time_homogeneous"]
                           and r["time_significant_holm"]]
        hh_sig = [r for r in hh if r["significant"]]
        hh_sig_holm = [r for r in hh if r["significant_holm"]]

        # -- random vs packed
        rp = []
        for n in sizes:
            for mode in ("homogeneous", "hierarchical"):
                cmp = stats.compare(moves("random", n, "centroid", mode), moves("packed", n, "centroid", mode))
                rp.append({"robots": n, "mode": mode, "random": cmp.mean_a, "packed": cmp.mean_b,
                           "p_value": cmp.p_value, "significant": cmp.significant})
        packed_harder = sum(1 for r in rp if r["packed"] > r["random"])
        packed_harder_sig = sum(1 for r in rp if r["packed"] > r["random"] and r["significant"])

        # -- growth with group size
        growth = {}
        for start in ("random", "packed"):
            sub = c4.select(rows, start=start, algorithm="centroid", mode="homogeneous")
            growth[start] = c4.trend(c4.column(sub, "robots"), c4.column(sub, "moves_per_agent"))

        # -- algorithms (section 4.4.3)
        var = []
        if have_variants:
            for start in ("random", "packed"):
                for n in sizes:
                    samples = [moves(start, n, a, "homogeneous") for a in ALGORITHMS]
                    k = c4.kruskal(samples)
                    var.append({"start": start, "robots": n,
                                "means": {a: stats.mean(s) for a, s in zip(ALGORITHMS, samples, strict=True)},
                                "p_value": k["p_value"], "significant": k["significant"]})
            for r, p in zip(var, c4.holm([r["p_value"] for r in var]), strict=True):
                r["p_holm"] = p
                r["significant_holm"] = bool(math.isfinite(p) and p < stats.ALPHA)
        var_sig = [r for r in var if r["significant"]]
        var_sig_holm = [r for r in var if r["significant_holm"]]

        # -- total knowledge (Figure 4-21)
        opt = []
        const: dict[str, Any] = {}
        if have_optimal:
            logr_x, logr_y = [], []
            for n in sizes:
                o_m = moves("packed", n, "optimal", "centralized")
                h_m = moves("packed", n, "centroid", "homogeneous")
                hi_m = moves("packed", n, "centroid", "hierarchical")
                cmp = stats.compare(o_m, h_m)
                ratio = c4.ratio_ci(h_m, o_m, seed=n)
                opt.append({"robots": n, "optimal": c4.summary(o_m), "homogeneous": c4.summary(h_m),
                            "hierarchical": c4.summary(hi_m), "ratio": ratio, "p_value": cmp.p_value,
                            "distributed_more": bool(cmp.significant and cmp.difference > 0),
                            "optimal_dispersed": stats.mean(c4.column(
                                c4.select(rows, start="packed", robots=n, algorithm="optimal"), "dispersed"))})
                om = stats.mean(o_m)
                if math.isfinite(om) and om > 0:
                    for v in h_m:
                        if math.isfinite(v) and v > 0:
                            logr_x.append(n)
                            logr_y.append(math.log(v / om))
            ratios = [r["ratio"]["ratio"] for r in opt if math.isfinite(r["ratio"]["ratio"])]
            const = {"ratio_min": min(ratios) if ratios else math.nan, "ratio_max": max(ratios) if ratios else math.nan,
                     "trend": c4.trend(logr_x, logr_y)}
            if len(set(logr_x)) >= 2:
                from scipy import stats as st

                lr = st.linregress(logr_x, logr_y)
                const["slope_log_ratio_per_robot"] = float(lr.slope)
                const["slope_p"] = float(lr.pvalue)
                # the ratio's change from the smallest to the largest group implied by the fit
                const["fitted_ratio"] = [float(math.exp(lr.intercept + lr.slope * n)) for n in (sizes[0], sizes[-1])]
        all_more = bool(opt) and all(r["distributed_more"] for r in opt)
        # constant factor: the per-trial log ratio does not change significantly with the group size
        const_ok = bool(opt) and "slope_p" in const and not const["slope_p"] < stats.ALPHA

        # -- success
        success = {f"{start}/{n}/{algo}/{mode}": stats.mean(c4.column(
            c4.select(rows, start=start, robots=n, algorithm=algo, mode=mode), "dispersed"))
            for start in ("random", "packed") for n in sizes for algo in ALGORITHMS + ("optimal",)
            for mode in ("homogeneous", "hierarchical", "centralized")
            if c4.select(rows, start=start, robots=n, algorithm=algo, mode=mode)}
        never = {k: v for k, v in success.items() if v < 1.0}

        # -- figures
        figures = ["figure_4_19.png"]
        styles = {"homogeneous, random": {"fmt": "*:", "color": "#1f4e99"},
                  "hierarchical, random": {"fmt": "*-", "color": "#1f4e99"},
                  "homogeneous, packed": {"fmt": "x:", "color": "#b03a2e"},
                  "hierarchical, packed": {"fmt": "x-", "color": "#b03a2e"}}
        series = {f"{mode}, {start}": [moves(start, n, "centroid", mode) for n in sizes]
                  for start in ("random", "packed") for mode in ("homogeneous", "hierarchical")}
        c4.lines_figure(out_dir / "figure_4_19.png", sizes, series, "group size", "moves per agent (body lengths)",
                        "Dispersion (centroid): homogeneous dotted, hierarchical solid\nmean and 95 % CI over trials",
                        styles)
        if have_variants:
            figures.append("algorithms.png")
            vseries = {f"{ALGO_LABEL[a]}, {start}": [moves(start, n, a, "homogeneous") for n in sizes]
                       for start in ("random", "packed") for a in ALGORITHMS}
            vstyles = {f"{ALGO_LABEL[a]}, {start}": {"fmt": m + ("-" if start == "packed" else ":"), "color": col}
                       for start in ("random", "packed")
                       for a, m, col in zip(ALGORITHMS, "os^", ("#1f4e99", "#2e8b57", "#b8860b"), strict=True)}
            c4.lines_figure(out_dir / "algorithms.png", sizes, vseries, "group size", "moves per agent (body lengths)",
                            "Dispersion algorithms, homogeneous (random dotted, packed solid)", vstyles)
        if have_optimal:
            figures.append("figure_4_21.png")
            oseries = {"total knowledge": [moves("packed", n, "optimal", "centralized") for n in sizes],
                       "hierarchical": [moves("packed", n, "centroid", "hierarchical") for n in sizes],
                       "homogeneous": [moves("packed", n, "centroid", "homogeneous") for n in sizes]}
            ostyles = {"total knowledge": {"fmt": "D-", "color": "black"},
                       "hierarchical": {"fmt": "s-", "color": "#b03a2e"},
                       "homogeneous": {"fmt": "x:", "color": "#1f4e99"}}
            c4.lines_figure(out_dir / "figure_4_21.png", sizes, oseries, "group size",
                            "moves per agent (body lengths)", "Dispersion from the packed configurations of Fig. 4-20",
                            ostyles)
            _figure_4_20(out_dir / "figure_4_20.png", sizes, float(o["spacing"]))
            figures.append("figure_4_20.png")

        # -- verdict
        claims = {
            "grows_with_size": all(g["significant"] and g["rho"] > 0 for g in growth.values()),
            "packed_harder": packed_harder_sig >= max(1, len(rp) // 2) and packed_harder == len(rp),
            "hierarchy_not_significant": not hh_sig_holm,
            "algorithms_not_significant": (not var_sig_holm) if have_variants else None,
            "total_knowledge_best": all_more if have_optimal else None,
            "constant_factor": const_ok if have_optimal else None,
        }
        checked = [v for v in claims.values() if v is not None]
        verdict = REPRODUCED if all(checked) else (PARTLY if any(checked) else DIFFERS)

        headline = {
            "sizes": sizes,
            "moves_per_agent": {f"{start}/{mode}": {str(n): c4.summary(moves(start, n, "centroid", mode))
                                                     for n in sizes}
                                for start in ("random", "packed") for mode in ("homogeneous", "hierarchical")},
            "time_s": {f"{start}/{mode}": {str(n): c4.summary(moves(start, n, "centroid", mode, "time_s"))
                                            for n in sizes}
                       for start in ("random", "packed") for mode in ("homogeneous", "hierarchical")},
            "homogeneous_vs_hierarchical": hh,
            "hierarchical_more_moves_cells": hier_worse,
            "random_vs_packed": rp,
            "growth_with_size": growth,
            "algorithms": var,
            "total_knowledge": opt,
            "constant_factor": const,
            "dispersed_share_below_1": never,
            "claims": claims,
        }
        section = _section(o, sizes, rows, hh, hier_worse, hier_slower, hier_slower_sig, hh_sig, hh_sig_holm, rp,
                           packed_harder, packed_harder_sig, growth, var, var_sig, var_sig_holm, opt, const,
                           all_more, const_ok, never, claims, protocol)
        printed = _printed(sizes, rows, hh, var, opt, const)
        return Analysis(headline=headline, verdict=verdict, section=section, figures=figures, printed=printed)


def _figure_4_20(path: Path, sizes: list[int], spacing: float) -> None:
    pyplot = c4.plt()
    fig, axes = pyplot.subplots(1, len(sizes), figsize=(1.3 * len(sizes) + 0.4, 1.7), dpi=100)
    axes = np.atleast_1d(axes)
    r = max(float(np.abs(c4.hex_cluster(n, spacing)).max()) for n in sizes) + spacing  # one scale for all
    for ax, n in zip(axes, sizes, strict=True):
        xy = c4.hex_cluster(n, spacing)
        for x, y in xy:
            ax.add_patch(pyplot.Circle((x, y), spacing / 2, fc="#444444", ec="white", lw=0.5))
        ax.set_xlim(-r, r)
        ax.set_ylim(-r, r)
        ax.set_aspect("equal")
        ax.axis("off")
        ax.set_title(str(n), fontsize=8)
    fig.suptitle(f"Packed starts (hexagonal, pitch {spacing:g} m)", fontsize=8)
    fig.tight_layout()
    fig.savefig(path)
    pyplot.close(fig)


def _printed(sizes: list[int], rows: list[dict[str, Any]], hh: list[dict[str, Any]], var: list[dict[str, Any]],
             opt: list[dict[str, Any]], const: dict[str, Any]) -> str:
    lines = ["Dispersion: moves per agent (body lengths), mean ± sd; Welch p homogeneous vs hierarchical"]
    lines.append(f"{'start':<7} {'n':>3} {'homogeneous':>15} {'hierarchical':>15} {'p':>7} {'p_holm':>7}")
    for r in hh:
        h, k = r["homogeneous"], r["hierarchical"]
        lines.append(f"{r['start']:<7} {r['robots']:>3} {c4.fmt(h['mean']):>8} ± {c4.fmt(h['std']):<4} "
                     f"{c4.fmt(k['mean']):>8} ± {c4.fmt(k['std']):<4} {c4.fmt_p(r['p_value']):>7} "
                     f"{c4.fmt_p(r['p_holm']):>7}")
    if var:
        lines.append("Algorithms (homogeneous): centroid / two-nearest / potential, Kruskal-Wallis p")
        for r in var:
            m = r["means"]
            lines.append(f"{r['start']:<7} {r['robots']:>3} {c4.fmt(m['centroid']):>6} / {c4.fmt(m['neighbor']):>6} / "
                         f"{c4.fmt(m['potential']):>6}  p {c4.fmt_p(r['p_value'])} (Holm {c4.fmt_p(r['p_holm'])})")
    if opt:
        lines.append("Packed: total knowledge vs homogeneous (ratio of means, 95 % bootstrap CI)")
        for r in opt:
            lines.append(f"  n {r['robots']:>2}: optimal {c4.fmt(r['optimal']['mean'], '.2f')}, homogeneous "
                         f"{c4.fmt(r['homogeneous']['mean'], '.2f')}, ratio {c4.fmt(r['ratio']['ratio'], '.2f')} "
                         f"({c4.fmt(r['ratio']['ci_low'], '.2f')}-{c4.fmt(r['ratio']['ci_high'], '.2f')})")
        if "slope_p" in const:
            lines.append(f"  log-ratio vs n slope {const['slope_log_ratio_per_robot']:+.3f} per robot, "
                         f"p {c4.fmt_p(const['slope_p'])}")
    return "\n".join(lines)


def _section(o: dict[str, Any], sizes: list[int], rows: list[dict[str, Any]], hh: list[dict[str, Any]],
             hier_worse: int, hier_slower: int, hier_slower_sig: list[dict[str, Any]], hh_sig: list[dict[str, Any]],
             hh_sig_holm: list[dict[str, Any]],
             rp: list[dict[str, Any]], packed_harder: int, packed_harder_sig: int, growth: dict[str, Any],
             var: list[dict[str, Any]], var_sig: list[dict[str, Any]], var_sig_holm: list[dict[str, Any]],
             opt: list[dict[str, Any]], const: dict[str, Any], all_more: bool, const_ok: bool,
             never: dict[str, float], claims: dict[str, Any], protocol: Protocol) -> str:
    out = [
        f"Set-up: a {o['arena']:g} m × {o['arena']:g} m walled arena, no pucks, the `disperse` task (IR/contact "
        f"avoidance overrides dispersion on radio positions) with δ_disperse = {o['delta']:g} m, group sizes "
        f"{', '.join(map(str, sizes))}. Random start: the simulator's random placement. Packed start: the "
        f"maximally packed hexagonal configurations of Figure 4-20 (the robots' footprint circles, which contain "
        f"body and fork, at pitch {o['spacing']:g} m, at the arena centre, random headings; "
        f"![packed]({FIGDIR}figure_4_20.png)). A trial ends when every pair is truly farther "
        f"apart than δ_disperse (checked every 0.1 s) or at {protocol.duration:g} s.",
        "",
        c4.MOVES_DOC,
        "",
        "### Homogeneous vs hierarchical (Figure 4-19)",
        "",
        f"![Figure 4-19]({FIGDIR}figure_4_19.png)",
        "",
    ]
    table = []
    for r in hh:
        sub_h = c4.select(rows, start=r["start"], robots=r["robots"], algorithm="centroid", mode="homogeneous")
        sub_k = c4.select(rows, start=r["start"], robots=r["robots"], algorithm="centroid", mode="hierarchical")
        table.append([r["start"], r["robots"], c4.cell_text(c4.column(sub_h, "moves_per_agent")),
                      c4.cell_text(c4.column(sub_k, "moves_per_agent")),
                      f"{c4.fmt(r['time_homogeneous'])} / {c4.fmt(r['time_hierarchical'])} "
                      f"(Holm p {c4.fmt_p(r['time_p_holm'])})",
                      f"{100 * stats.mean(c4.column(sub_h, 'dispersed')):.0f} / "
                      f"{100 * stats.mean(c4.column(sub_k, 'dispersed')):.0f} %",
                      c4.fmt_p(r["p_value"]), c4.fmt_p(r["p_holm"])])
    out += [c4.md_table(["start", "n", "homogeneous moves/agent, mean ± sd (95 % CI)", "hierarchical",
                         "time to dispersed, s (hom / hier; not reached: the cap)", "dispersed (hom / hier)",
                         "moves Welch p", "moves Holm p"], table),
            ""]
    out.append(
        f"Hierarchical agents needed more moves than homogeneous ones in {hier_worse} of {len(hh)} cells; the "
        f"difference is significant (Welch, α 0.05) in {len(hh_sig)} cell(s) before and {len(hh_sig_holm)} after "
        f"Holm's correction for the {len(hh)} comparisons"
        + (": " + ", ".join(f"{r['start']} n {r['robots']}" for r in hh_sig_holm) if hh_sig_holm else "")
        + f". In time to the dispersed state, hierarchical agents were slower in {hier_slower} of {len(hh)} cells, "
        f"significantly (Welch, Holm) in {len(hier_slower_sig)}: waiting robots do not move, so the pecking "
        "order costs time more than moves. The thesis: homogeneous slightly better, not significantly.")
    out += ["", "Random vs packed (centroid): the packed start needed more moves in "
            f"{packed_harder} of {len(rp)} (size, mode) cells, significantly so (Welch) in {packed_harder_sig}. "
            "Moves per agent vs group size (homogeneous, Spearman): "
            + "; ".join(f"{s}: ρ {c4.fmt(g['rho'], '.2f')}, p {c4.fmt_p(g['p_value'])}" for s, g in growth.items())
            + ".", ""]
    if var:
        out += ["### Algorithms: centroid, two-nearest, potential field (section 4.4.3)", "",
                f"![algorithms]({FIGDIR}algorithms.png)", ""]
        vt = []
        for r in var:
            cells = []
            for a in ALGORITHMS:
                sub = c4.select(rows, start=r["start"], robots=r["robots"], algorithm=a, mode="homogeneous")
                cells.append(c4.cell_text(c4.column(sub, "moves_per_agent")))
            vt.append([r["start"], r["robots"], *cells, c4.fmt_p(r["p_value"]), c4.fmt_p(r["p_holm"])])
        out += [c4.md_table(["start", "n", *[ALGO_LABEL[a] for a in ALGORITHMS], "Kruskal-Wallis p", "Holm p"], vt),
                "",
                f"The three algorithms differ significantly (Kruskal-Wallis, α 0.05) in {len(var_sig)} of {len(var)} "
                f"cells, {len(var_sig_holm)} after Holm's correction"
                + (": " + ", ".join(f"{r['start']} n {r['robots']}" for r in var_sig_holm) if var_sig_holm else "")
                + ". The thesis found no statistically significant difference between them.", ""]
    if opt:
        out += ["### Total knowledge vs distributed on the packed configurations (Figure 4-21)", "",
                f"![Figure 4-21]({FIGDIR}figure_4_21.png)", ""]
        ot = []
        for r in opt:
            ot.append([r["robots"], f"{c4.fmt(r['optimal']['mean'], '.2f')} ± {c4.fmt(r['optimal']['std'], '.2f')}",
                       f"{c4.fmt(r['homogeneous']['mean'], '.2f')} ± {c4.fmt(r['homogeneous']['std'], '.2f')}",
                       f"{c4.fmt(r['hierarchical']['mean'], '.2f')} ± {c4.fmt(r['hierarchical']['std'], '.2f')}",
                       f"{c4.fmt(r['ratio']['ratio'], '.2f')} ({c4.fmt(r['ratio']['ci_low'], '.2f')}–"
                       f"{c4.fmt(r['ratio']['ci_high'], '.2f')})", c4.fmt_p(r["p_value"]),
                       f"{100 * r['optimal_dispersed']:.0f} %"])
        out += [c4.md_table(["n", "total knowledge moves/agent", "homogeneous", "hierarchical",
                             "homogeneous / total knowledge (95 % bootstrap CI)", "Welch p (hom vs optimal)",
                             "planner reached dispersed"], ot), ""]
        slope = (f" A least-squares fit of the per-trial log ratio on the group size has slope "
                 f"{const['slope_log_ratio_per_robot']:+.3f} per robot (p {c4.fmt_p(const['slope_p'])}), i.e. the "
                 f"fitted ratio goes from {const['fitted_ratio'][0]:.2f} at n {sizes[0]} to "
                 f"{const['fitted_ratio'][1]:.2f} at n {sizes[-1]}.") if "slope_p" in const else ""
        out += [f"The distributed (homogeneous) algorithm needs significantly more moves than the total-knowledge "
                f"planner at {'every' if all_more else 'not every'} group size; the ratio lies between "
                f"{c4.fmt(const.get('ratio_min'), '.2f')} and {c4.fmt(const.get('ratio_max'), '.2f')}." + slope
                + " The thesis judged the factor constant from Figure 4-21 (and also says the total-knowledge "
                "performance \"declines slower\"); we call it constant when that slope is not significant: "
                + ("it is not significant." if const_ok else "the slope is significant, so the factor grows with "
                   "the group size here."), ""]
    if never:
        out += ["Cells in which not every trial reached the dispersed state within the cap (share reached): "
                + ", ".join(f"{k} {100 * v:.0f} %" for k, v in never.items())
                + "; their moves are counted up to the cap.", ""]
    out += ["### Verdict per claim", ""]
    names = {"grows_with_size": "moves per agent grow with the group size (Spearman, both starts)",
             "packed_harder": "a packed start needs more moves than a random one",
             "hierarchy_not_significant": "homogeneous vs hierarchical: no significant difference (Holm)",
             "algorithms_not_significant": "centroid / two-nearest / potential field: no significant difference "
                                           "(Holm)",
             "total_knowledge_best": "total knowledge needs significantly fewer moves at every size",
             "constant_factor": "distributed / total knowledge is a constant factor (no significant trend of the "
                                "log ratio with n)"}
    for k, v in claims.items():
        out.append(f"- {names[k]}: " + ("not run" if v is None else ("**holds**" if v else "**does not hold**")))
    out += ["", "### Departures from the thesis and choices where it is silent", "",
            "- The Interaction Modeler counted discrete moves; here a move is one body length of true travel "
            "(see above). Times are also reported.",
            "- The robots sense each other only through the 1 Hz, lossy, noisy radio (the thesis's modeler used "
            "exact positions), so a robot may still move after the true state is dispersed, or stop short of it; "
            "the trial ends on the true state.",
            "- One packed configuration (Figure 4-20's maximal hexagonal packing) serves both Figure 4-19's packed "
            "start and Figure 4-21; the thesis's Figure 4-19 packs the group into one half of the space.",
            f"- The total-knowledge strategy is this project's planner (uniform radial scaling of the packed "
            f"configuration to targets δ + {o['margin']:g} m apart, outer layer first, straight moves on the true "
            "pose); the thesis computed its optimum from the symmetry of the configurations and gives no algorithm.",
            "- Multiple comparisons are corrected with Holm's method (the thesis reports no correction).",
            ""]
    return "\n".join(out)


__all__ = ["DEFAULT_OPTIONS", "OPTION_RANGES", "DispersionExperiment", "OuterLayerFirst", "packed_poses", "start_world"]
