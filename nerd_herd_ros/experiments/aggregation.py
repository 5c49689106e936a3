"""Aggregation (thesis sections 4.4.4 and 4.5.2; Figure 4-18).

Set-up
    A walled square arena (``arena`` m, default 5 m) without pucks; ``n`` in
    ``sizes`` (3, 5, 10, 15, 20) robots start at random (the simulator's
    random placement) and run the ``aggregate`` task: Algorithm 4.7 toward the
    centroid of the robots known from the radio (1 Hz, noisy, lossy), robots
    that know nobody safe-wander, IR/contact avoidance overrides.

Terminations (section 4.4.4: "two different terminating conditions"), both
measured on every run on the true positions, checked every 0.1 s tick from t = 0:

    * *few stable groups*: every robot's true nearest neighbour is within
      δ_aggregate ("one or more groups in which all agents are within a fixed
      distance from their neighbors"; nobody is left alone);
    * *single aggregate*: the robots form one group when robots closer than
      δ_aggregate are linked.

    A single aggregate is also a state of few groups, so in every run the
    first comes no earlier than the second (the thesis: "as expected, the
    former terminating condition required more time").  The robots use the
    behavior's ``stop_when: centroid`` rule (option ``stop_when``): a robot
    closes in until the centroid of the robots it knows is within
    δ_aggregate.  Algorithm 4.7's literal rule (``nearest``: stop when the
    nearest robot is within δ_aggregate) parks pairs and triples for good, so
    a single aggregate of ten or more is rarely reached with it.  A trial
    ends at the single aggregate or at the cap (``duration``).

Conditions (cells): size × homogeneous / hierarchical (pecking order by id
within ``hierarchy_radius``, section 4.5.2); the centroid algorithm (option
``algorithm``: centroid, two_nearest, potential).

Measures (ground truth): moves per agent (see
:data:`~.chapter4_common.MOVES_DOC`), time to the termination, active time,
the number of groups at the end, collisions.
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
    one_of,
    positive,
)

DEFAULT_OPTIONS: dict[str, Any] = {
    "arena": 5.0,  # square arena side, m
    "delta": 0.6,  # δ_aggregate, m (the behavior default; also the link distance of the terminations)
    "sizes": [3, 5, 10, 15, 20],  # group sizes (capped by --robots)
    "algorithm": "centroid",  # centroid, two_nearest or potential
    "stop_when": "centroid",  # the behavior's stopping rule: centroid, nearest (Algorithm 4.7) or never
}

#: The allowed values of every option (the runner refuses others before any trial; ``experiment list`` shows them).
OPTION_RANGES: dict[str, OptionRange] = {
    "arena": ARENA_SIDE,
    "delta": positive("m"),
    "sizes": at_least(1),
    "algorithm": one_of("centroid", "two_nearest", "potential"),  # AggregateParams.variant
    "stop_when": one_of("centroid", "nearest", "never"),  # AggregateParams.stop_when
}

TERMINATIONS = ("few", "single")
TERM_LABEL = {"few": "few stable groups", "single": "single aggregate"}
MODES = ("homogeneous", "hierarchical")


class AggregationExperiment(Experiment):
    name = "aggregation"
    title = "aggregation: moves per agent, single aggregate vs few groups, homogeneous vs hierarchical (Fig. 4-18)"
    claim = (
        "20 trials per group size (3, 5, 10, 15, 20) in the Interaction Modeler (section 4.5.2, Figure 4-18): "
        "the average number of moves an agent takes to the static aggregated state grows with the group size; "
        "a single aggregate of all agents takes more than a few stable groups; hierarchical (pecking-order) "
        "agents performed somewhat better than homogeneous ones, but the difference barely surpassed the "
        "trial-to-trial standard deviation and was not statistically significant."
    )
    protocol = Protocol(trials=20, robots=20, duration=240.0, options=dict(DEFAULT_OPTIONS))
    option_ranges = OPTION_RANGES

    def cells(self, protocol: Protocol) -> list[dict[str, Any]]:
        sizes = c4.sizes_up_to(protocol.options["sizes"], protocol.robots)
        return [{"robots": n, "mode": mode} for n in sizes for mode in MODES]

    # ------------------------------------------------------------------ trial
    def trial(self, config: dict[str, Any], seed: int) -> dict[str, Any]:
        from nerd_herd_ros import rng as rngmod
        from nerd_herd_ros.behaviors.controller import make_controller
        from nerd_herd_ros.sim.simulator import Simulator

        n = int(config["robots"])
        delta = float(config["delta"])
        cfg = c4.world(float(config["arena"]), n, "random")
        sim = Simulator(cfg)
        obs = sim.reset(seed)
        gt0 = sim.ground_truth()
        params = {"aggregate": {"variant": str(config["algorithm"]), "delta": delta,
                                "hierarchical": config["mode"] == "hierarchical",
                                "stop_when": str(config["stop_when"])}}
        ctl = make_controller("aggregate", n, params=params, rng=rngmod.streams(seed)["controllers"])
        length = float(cfg.robots.length)
        few: dict[str, Any] = {}

        def check(gt: Any, odo: Any) -> None:
            if not few and c4.few_groups(gt.poses, delta):
                few.update(t=float(gt.t), moves=float(odo.path.mean()) / length, active=float(odo.active.mean()))

        check(gt0, c4.Odometer(gt0.poses))
        ticks = int(round(float(config["duration"]) / sim.dt))
        t_done, odo, gt = c4.run_controller(sim, ctl, obs, ticks, lambda g: c4.single_aggregate(g.poses, delta),
                                            check)
        moves = odo.path / length
        return {
            "few_reached": bool(few),
            "few_time_s": few.get("t", math.nan),
            # not reached: counted up to the cap, like the single aggregate
            "few_moves_per_agent": few.get("moves", float(moves.mean())),
            "few_active_s_per_agent": few.get("active", float(odo.active.mean())),
            "single_reached": t_done is not None,
            "single_time_s": math.nan if t_done is None else t_done,
            "single_moves_per_agent": float(moves.mean()),
            "single_active_s_per_agent": float(odo.active.mean()),
            "moves_max": float(moves.max()),
            "start_nearest_m": float(c4.distances(gt0.poses).min(axis=1).mean()) if n > 1 else math.nan,
            "groups_start": c4.group_count(gt0.poses, delta),
            "groups_end": c4.group_count(gt.poses, delta),
            "robot_collisions": int(gt.robot_collisions),
            "moves": np.round(moves, 3).tolist(),
        }

    # ---------------------------------------------------------------- analyse
    def analyse(self, rows: list[dict[str, Any]], protocol: Protocol, out_dir: Path) -> Analysis:
        o = protocol.options
        sizes = sorted({int(r["robots"]) for r in rows})

        def col(term: str, n: int, mode: str, key: str = "moves_per_agent") -> list[float]:
            return c4.column(c4.select(rows, robots=n, mode=mode), f"{term}_{key}")

        hh = []
        for term in TERMINATIONS:
            for n in sizes:
                a, b = col(term, n, "homogeneous"), col(term, n, "hierarchical")
                cmp = stats.compare(a, b)
                hh.append({"termination": term, "robots": n, "homogeneous": c4.summary(a),
                           "hierarchical": c4.summary(b), "difference": cmp.difference, "p_value": cmp.p_value,
                           "significant": cmp.significant})
        for r, p in zip(hh, c4.holm([r["p_value"] for r in hh]), strict=True):
            r["p_holm"] = p
            r["significant_holm"] = bool(math.isfinite(p) and p < stats.ALPHA)
        hier_better = sum(1 for r in hh if r["difference"] < 0)
        hh_sig = [r for r in hh if r["significant"]]
        hh_sig_holm = [r for r in hh if r["significant_holm"]]

        fs = []  # single vs few
        for n in sizes:
            for mode in MODES:
                cmp = stats.compare(col("few", n, mode), col("single", n, mode))
                fs.append({"robots": n, "mode": mode, "few": cmp.mean_a, "single": cmp.mean_b,
                           "p_value": cmp.p_value, "significant": cmp.significant})
        single_harder = sum(1 for r in fs if r["single"] > r["few"])
        single_harder_sig = sum(1 for r in fs if r["single"] > r["few"] and r["significant"])
        comparable = [r for r in fs if r["robots"] > 3]  # with 3 robots the two terminations coincide
        start_nn = {str(n): stats.mean(c4.column(c4.select(rows, robots=n), "start_nearest_m")) for n in sizes}

        growth = {}
        for term in TERMINATIONS:
            for mode in MODES:
                sub = c4.select(rows, mode=mode)
                growth[f"{term}/{mode}"] = c4.trend(c4.column(sub, "robots"), c4.column(sub, f"{term}_moves_per_agent"))
        grows = [k for k, g in growth.items() if g["significant"] and g["rho"] > 0]

        success = {f"{term}/{n}/{mode}": stats.mean(col(term, n, mode, "reached"))
                   for term in TERMINATIONS for n in sizes for mode in MODES}
        never = {k: v for k, v in success.items() if v < 1.0}

        series = {f"{mode}, {TERM_LABEL[term]}": [col(term, n, mode) for n in sizes]
                  for term in TERMINATIONS for mode in MODES}
        styles = {f"{mode}, {TERM_LABEL[term]}": {"fmt": ("s" if term == "single" else "o")
                                                  + ("-" if mode == "hierarchical" else ":"),
                                                  "color": "#1f4e99" if term == "single" else "#b03a2e"}
                  for term in TERMINATIONS for mode in MODES}
        c4.lines_figure(out_dir / "figure_4_18.png", sizes, series, "group size", "moves per agent (body lengths)",
                        f"Aggregation ({o['algorithm']}): hierarchical solid, homogeneous dotted\n"
                        "mean and 95 % CI over trials", styles)
        tseries = {k.replace("moves", "time"): [col(term, n, mode, "time_s") for n in sizes]
                   for k, (term, mode) in zip(series, [(t, m) for t in TERMINATIONS for m in MODES], strict=True)}
        c4.lines_figure(out_dir / "aggregation_time.png", sizes, tseries, "group size", "time to termination (s)",
                        "Aggregation: time to the termination condition", styles)

        claims = {
            "grows_with_size": len(grows) >= 2,
            "single_harder_than_few": bool(comparable) and all(r["single"] > r["few"] for r in comparable)
            and all(r["significant"] for r in comparable),
            "hierarchy_not_significant": not hh_sig_holm,
        }
        verdict = REPRODUCED if all(claims.values()) else (PARTLY if any(claims.values()) else DIFFERS)
        headline = {
            "sizes": sizes,
            "algorithm": o["algorithm"],
            "moves_per_agent": {f"{term}/{mode}": {str(n): c4.summary(col(term, n, mode)) for n in sizes}
                                for term in TERMINATIONS for mode in MODES},
            "time_s": {f"{term}/{mode}": {str(n): c4.summary(col(term, n, mode, "time_s")) for n in sizes}
                       for term in TERMINATIONS for mode in MODES},
            "homogeneous_vs_hierarchical": hh,
            "hierarchical_fewer_moves_cells": hier_better,
            "single_vs_few": fs,
            "growth_with_size": growth,
            "aggregated_share_below_1": never,
            "start_nearest_m": start_nn,
            "claims": claims,
        }

        table = []
        for r in hh:
            t_h = stats.mean(col(r["termination"], r["robots"], "homogeneous", "time_s"))
            t_k = stats.mean(col(r["termination"], r["robots"], "hierarchical", "time_s"))
            s_h = stats.mean(col(r["termination"], r["robots"], "homogeneous", "reached"))
            s_k = stats.mean(col(r["termination"], r["robots"], "hierarchical", "reached"))
            table.append([TERM_LABEL[r["termination"]], r["robots"],
                          c4.cell_text(col(r["termination"], r["robots"], "homogeneous")),
                          c4.cell_text(col(r["termination"], r["robots"], "hierarchical")),
                          f"{c4.fmt(t_h)} / {c4.fmt(t_k)}", f"{100 * s_h:.0f} / {100 * s_k:.0f} %",
                          c4.fmt_p(r["p_value"]), c4.fmt_p(r["p_holm"])])
        names = {"grows_with_size": "moves per agent grow with the group size (Spearman, significant in at "
                                    "least two of the four series)",
                 "single_harder_than_few": "a single aggregate takes significantly more moves than a few groups "
                                           "(every n > 3; with 3 robots the two states coincide)",
                 "hierarchy_not_significant": "homogeneous vs hierarchical: no significant difference (Holm)"}
        section = "\n".join([
            f"Set-up: a {o['arena']:g} m × {o['arena']:g} m walled arena, no pucks, random starts, the `aggregate` "
            f"task ({o['algorithm']} algorithm on radio positions; robots that know nobody safe-wander; IR/contact "
            f"avoidance overrides) with δ_aggregate = {o['delta']:g} m, group sizes {', '.join(map(str, sizes))}. "
            f"Both terminations are measured on every run (true positions, every 0.1 s): *few stable groups* -- "
            f"every robot's true nearest neighbour within δ_aggregate (nobody alone); *single aggregate* -- one "
            f"group when robots closer than δ_aggregate are linked. A single aggregate is also a state of few "
            f"groups, so in each run it comes no earlier. The robots' stopping rule is `{o['stop_when']}`"
            + (" (close in until the centroid of the robots a robot knows is within δ_aggregate; Algorithm 4.7's "
               "literal nearest-robot rule parks pairs and triples for good, so a single aggregate of ten or more "
               "is rarely reached with it: `--set stop_when=nearest`)" if o["stop_when"] == "centroid" else "")
            + f". A trial ends at the single aggregate or at {protocol.duration:g} s.",
            "",
            c4.MOVES_DOC,
            "",
            f"![Figure 4-18]({FIGDIR}figure_4_18.png) ![time]({FIGDIR}aggregation_time.png)",
            "",
            c4.md_table(["termination", "n", "homogeneous moves/agent, mean ± sd (95 % CI)", "hierarchical",
                         "time, s (hom / hier)", "reached (hom / hier)", "Welch p", "Holm p"], table),
            "",
            f"Hierarchical agents needed fewer moves in {hier_better} of {len(hh)} cells; the difference is "
            f"significant (Welch, α 0.05) in {len(hh_sig)} cell(s) before and {len(hh_sig_holm)} after Holm's "
            f"correction" + (": " + ", ".join(f"{TERM_LABEL[r['termination']]} n {r['robots']}" for r in hh_sig_holm)
                             if hh_sig_holm else "")
            + ". The thesis: hierarchical somewhat better, not significantly.",
            "",
            f"Single aggregate vs few groups: more moves for the single aggregate in {single_harder} of {len(fs)} "
            f"(size, mode) cells, significantly (Welch) in {single_harder_sig}. Growth with the group size "
            "(Spearman ρ of moves per agent with n): "
            + "; ".join(f"{k}: ρ {c4.fmt(g['rho'], '.2f')}, p {c4.fmt_p(g['p_value'])}" for k, g in growth.items())
            + ". In the fixed arena a larger group starts denser: the mean true distance from a robot to its "
            "nearest neighbour at the start is "
            + ", ".join(f"{c4.fmt(v, '.2f')} m (n {k})" for k, v in start_nn.items())
            + "; so fewer moves per agent with more robots means closer neighbours, not better aggregation.",
            "",
            ("Cells in which not every trial reached its termination within the cap (share reached): "
             + ", ".join(f"{k} {100 * v:.0f} %" for k, v in never.items())
             + "; their moves are counted up to the cap.") if never else "Every trial reached its termination.",
            "",
            "### Verdict per claim",
            "",
            *[f"- {names[k]}: " + ("**holds**" if v else "**does not hold**") for k, v in claims.items()],
            "",
            "### Departures from the thesis and choices where it is silent",
            "",
            "- Moves are body lengths of true travel (the Interaction Modeler counted discrete steps).",
            "- Both terminations come from one run with the centroid stopping rule (above); the thesis does not say "
            "how its agents kept going to a single aggregate.",
            "- The arena is fixed for every group size (the thesis does not give its modeler's space or initial "
            "distribution); the density, and with it the distance to the nearest neighbour, changes with n.",
            "- Robots know each other only from the radio (range 3 m, 1 Hz, lossy): a robot out of everyone's range "
            "safe-wanders until it hears someone.",
            "- The thesis also compared centroid, two-nearest and potential-field aggregation (no significant "
            "difference); here one algorithm per run (`--set algorithm=two_nearest`).",
            "- Multiple comparisons are corrected with Holm's method (the thesis reports no correction).",
            "",
        ])
        lines = ["Aggregation: moves per agent (body lengths), mean ± sd; Welch p homogeneous vs hierarchical",
                 f"{'termination':<18} {'n':>3} {'homogeneous':>15} {'hierarchical':>15} {'p':>7} {'p_holm':>7}"]
        for r in hh:
            h, k = r["homogeneous"], r["hierarchical"]
            lines.append(f"{TERM_LABEL[r['termination']]:<18} {r['robots']:>3} {c4.fmt(h['mean']):>8} ± "
                         f"{c4.fmt(h['std']):<4} {c4.fmt(k['mean']):>8} ± {c4.fmt(k['std']):<4} "
                         f"{c4.fmt_p(r['p_value']):>7} {c4.fmt_p(r['p_holm']):>7}")
        return Analysis(headline=headline, verdict=verdict, section=section,
                        figures=["figure_4_18.png", "aggregation_time.png"], printed="\n".join(lines))


__all__ = ["AggregationExperiment", "DEFAULT_OPTIONS", "OPTION_RANGES"]
