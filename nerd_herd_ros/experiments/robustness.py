"""Robustness and the evaluation criteria of section 4.1.1: noise sweeps and repeatability, stability, scalability.

Sweeps
    Radio packet loss (0-75 %; the thesis: "as much as half of the
    transmitted data were lost or incorrect"), radio position-fix noise and
    forward-IR noise, one at a time from the simulator's defaults, for four
    tasks, each with one headline measure from ground truth:

    * ``following`` -- the following experiment's own trial
      (:meth:`.following.FollowingExperiment.trial`: three robots start in a
      queue and run ``follow``) with the world overridden; measure: mean
      uninterrupted following duration of the pairs (s, censored at the cap);
    * ``flocking`` -- five robots flock home in the corridor of the flocking
      experiment (:func:`.flocking.run_flock_trial`); measure: time until all
      are home (s, lower is better), also flock stability;
    * ``foraging`` -- five robots forage in the foraging experiment's world
      (:func:`.foraging.run_forage_trial`); measure: pucks in home;
    * ``learning`` -- the learning experiment's trial
      (:meth:`.learning.LearningExperiment.trial`, progress estimators, four
      robots) with the world overridden; measure: percent of the correct
      policy.

Criteria of section 4.1.1, each with numbers
    * *repeatability* -- the same initial conditions repeated (robots placed
      at one fixed layout, every other random stream varying): flocking and
      docking, against random initial conditions;
    * *stability* -- "not sensitive to perturbations in external conditions":
      one robot of a five-robot flock fails (stands still) 20 s in (Figure
      5-10); do the others still flock home?
    * *robustness* -- no significant degradation within the thesis's bounds
      of sensor and radio error (the sweeps; bounds: up to half the packets
      lost, the middle noise levels);
    * *scalability* -- the same measures for smaller and larger groups.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np

from . import chapter5_common as c5
from . import stats
from .base import (
    DIFFERS,
    FIGDIR,
    PARTLY,
    REPRODUCED,
    Analysis,
    Experiment,
    OptionRange,
    Protocol,
    at_least,
    between,
    positive,
)

TASKS: tuple[str, ...] = ("following", "flocking", "foraging", "learning")
#: Headline measure per task and whether larger is better.
MEASURE: dict[str, tuple[str, bool, str]] = {
    "following": ("mean_pair_duration_s", True, "mean uninterrupted following (s)"),
    "flocking": ("flock_time_s", False, "time until all are home (s)"),
    "foraging": ("pucks_home", True, "pucks in home"),
    "learning": ("percent_correct", True, "percent of the correct policy"),
}
PARAMS: tuple[str, ...] = ("radio_loss", "position_noise", "ir_noise")
PARAM_LABELS = {"radio_loss": "radio packet loss", "position_noise": "position-fix noise (m)",
                "ir_noise": "IR range noise (m)"}

DEFAULT_OPTIONS: dict[str, Any] = {
    "radio_loss": [0.0, 0.5, 0.75],  # non-default levels (default: the simulator's 0.25)
    "position_noise": [0.15, 0.3],  # m (default 0.05)
    "ir_noise": [0.03, 0.06],  # m (default 0.01)
    "bounds": {"radio_loss": 0.5, "position_noise": 0.15, "ir_noise": 0.03},  # the "specified bounds"
    # a mean this much worse than the default counts as degraded even when the test is not significant
    # (with few trials "not significant" is no evidence of robustness)
    "margin": 0.25,
    "trials_slow": 2,  # trials per point of foraging and learning (at most --trials); following, flocking: --trials
    "trials_criteria": 10,  # trials of the repeatability and stability cells (at most 2 x --trials)
    "follow_robots": 3,
    "follow_duration": 240.0,  # cap of a following trial (it stops when every pair has failed)
    "flock_robots": 5,
    "flock_cap": 300.0,
    "forage_robots": 5,
    "learn_robots": 4,  # foraging and learning run the protocol's duration
    "fail_at": 20.0,  # s, stability: robot 0 of the flock fails
    "scaling": {"following": [2, 5], "flocking": [3, 10], "foraging": [2, 10]},
}

#: The allowed values of every option (the runner refuses others before any trial; ``experiment list`` shows them).
#: Noise and loss levels within the simulator's limits (radio.loss, radio.position_noise, sensors.ir_noise).
OPTION_RANGES: dict[str, OptionRange] = {
    "radio_loss": between(0.0, 1.0),
    "position_noise": between(0.0, 5.0, "m"),
    "ir_noise": between(0.0, 1.0, "m"),
    "bounds": {"radio_loss": between(0.0, 1.0), "position_noise": between(0.0, 5.0, "m"),
               "ir_noise": between(0.0, 1.0, "m")},
    "margin": at_least(0.0),
    "trials_slow": at_least(0),  # 0: no foraging and learning sweeps
    "trials_criteria": at_least(0),  # 0: no repeatability and stability cells
    "follow_robots": at_least(2),
    "follow_duration": positive("s"),
    "flock_robots": at_least(2),  # stability: one fails, the others go on
    "flock_cap": positive("s"),
    "forage_robots": at_least(1),
    "learn_robots": at_least(1),
    "fail_at": at_least(0.0, "s"),
    "scaling": {"following": at_least(2), "flocking": at_least(1), "foraging": at_least(1), "learning": at_least(1)},
}


def trial_counts(protocol: Protocol) -> dict[str, int]:
    """Trials per sweep point and task: --trials for following and flocking, fewer for the slow two."""
    slow = min(int(protocol.options["trials_slow"]), int(protocol.trials))
    return {"following": int(protocol.trials), "flocking": int(protocol.trials), "foraging": slow, "learning": slow}


def sim_defaults() -> dict[str, float]:
    from nerd_herd_ros.sim.config import SimConfig

    c = SimConfig()
    return {"radio_loss": c.radio.loss, "position_noise": c.radio.position_noise, "ir_noise": c.sensors.ir_noise}


# ------------------------------------------------------------------------------------------------ trials


def run_following_trial(config: dict[str, Any], seed: int) -> dict[str, Any]:
    """The following experiment's own trial with the robustness keys of ``config`` applied to its world."""
    from . import chapter4_common, following

    base = chapter4_common.world
    extra = c5.noise_overrides(config)

    def world(arena: float, n: int, start: str = "random", **sections: Any) -> Any:
        merged = dict(sections)
        for key, value in extra.items():
            merged[key] = {**dict(merged.get(key, {})), **value}
        return base(arena, n, start, **merged)

    chapter4_common.world = world  # the chapter 4 worlds have no hook for sensor and radio overrides
    try:
        return following.FollowingExperiment().trial(dict(config), seed)
    finally:
        chapter4_common.world = base


def run_learning_trial(config: dict[str, Any], seed: int) -> dict[str, Any]:
    """The learning experiment's own trial with the robustness keys of ``config`` applied to its world."""
    from . import learning

    world = c5.merge(config.get("world") or {}, c5.noise_overrides(config))
    return learning.LearningExperiment().trial({**config, "world": world}, seed)


def _flock_config(config: dict[str, Any]) -> dict[str, Any]:
    from .flocking import DEFAULT_OPTIONS as F

    return {**F, **{k: v for k, v in config.items() if k in c5.NOISE_KEYS}, "robots": int(config["robots"]),
            "duration": float(config["flock_cap"]), "part": "race", "task": "flock"}


def _fixed_layout(cfg_mapping: dict[str, Any], layout_seed: int) -> np.ndarray:
    """Collision-free initial poses drawn once, with the simulator's own placement, from ``layout_seed``."""
    from nerd_herd_ros.sim.body import BodyGeometry
    from nerd_herd_ros.sim.placement import place

    cfg = c5.sim_config(cfg_mapping)
    poses, _ = place(cfg, BodyGeometry.from_config(cfg), np.random.default_rng(int(layout_seed)))
    return poses


def _flock_metrics(r: dict[str, Any], cap: float) -> dict[str, Any]:
    t = r["all_home_s"]
    return {"flock_time_s": cap if not math.isfinite(t) else t, "flock_reached": r["reached"],
            "flock_stability": r["stability"], "flock_splits": r["splits"],
            "robot_collisions": r["robot_collisions"]}


def run_robustness_trial(config: dict[str, Any], seed: int) -> dict[str, Any]:
    task = str(config["task"])
    crit = str(config["criterion"])
    if task == "following":
        from .following import DEFAULT_OPTIONS as FO

        fc = {**FO, **{k: v for k, v in config.items() if k in c5.NOISE_KEYS}, "robots": int(config["robots"]),
              "duration": float(config["follow_duration"])}
        r = run_following_trial(fc, seed)
        return {"mean_pair_duration_s": r["mean_pair_duration_s"], "queue_intact_s": r["queue_intact_s"],
                "censored_pairs": r["censored_pairs"], "robot_collisions": r["robot_collisions"]}
    if task == "flocking":
        from .flocking import run_flock_trial

        fc = _flock_config(config)
        if crit == "repeatability" and config.get("fixed"):
            from .flocking import world

            poses = _fixed_layout(world(fc, False), 777)
            r = run_flock_trial(fc, seed, poses=poses)
        else:
            fail = float(config["fail_at"]) if crit == "stability" else None
            r = run_flock_trial(fc, seed, stop_perturbed=fail)
        return _flock_metrics(r, float(config["flock_cap"]))
    if task == "foraging":
        from .foraging import DEFAULT_OPTIONS as FO
        from .foraging import run_forage_trial

        fc = {**FO, **{k: v for k, v in config.items() if k in c5.NOISE_KEYS}, "robots": int(config["robots"]),
              "duration": float(config["duration"])}
        r = run_forage_trial(fc, seed)
        return {"pucks_home": r["pucks_home"], "delivered": r["delivered"],
                "per_robot_delivered": r["per_robot_delivered"], "robot_collisions": r["robot_collisions"]}
    if task == "learning":
        from .learning import DEFAULT_OPTIONS as LO

        lc = {**LO, **{k: v for k, v in config.items() if k in c5.NOISE_KEYS}, "robots": int(config["robots"]),
              "duration": float(config["duration"]), "strategy": "progress", "scaling": 0}
        r = run_learning_trial(lc, seed)
        return {"percent_correct": r["percent_correct"], "delivered": r["delivered"],
                "robot_collisions": r["robot_collisions"], "condition_accuracy": r["condition_accuracy"]}
    if task == "docking":
        from .docking import DEFAULT_OPTIONS as DO
        from .docking import run_dock_trial, world

        dc = {**DO, "robots": int(config["robots"]), "duration": 300.0, "delta_avoid": None}
        poses = _fixed_layout(world(dc), 778) if config.get("fixed") else None
        r = run_dock_trial(dc, seed, poses=poses)
        return {"dock_s": r["dock_s"], "docked": r["docked"], "fallen": r["fallen"],
                "robot_collisions": r["robot_collisions"]}
    raise ValueError(f"unknown robustness task {task!r}")


# ------------------------------------------------------------------------------------------------ experiment


class RobustnessExperiment(Experiment):
    name = "robustness"
    title = "robustness to radio loss, position and IR noise; repeatability, stability, scalability (section 4.1.1)"
    claim = (
        "Basic behaviors and their combinations should meet the criteria of section 4.1.1: *repeatability* (\"perform "
        "according to specification in each trial under reasonable conditions and error margins\"), *stability* "
        "(\"not sensitive to perturbations in external conditions\"), *robustness* (\"should not degrade "
        "significantly in the presence of specified bounds of sensory and effector error and noise\") and "
        "*scalability* (\"scale well with increased and decreased group size\"); the real robots worked with "
        "position errors and \"as much as half of the transmitted data\" lost or incorrect (sections 4.1.1, 4.2.4, "
        "4.5)."
    )
    #: trials: per sweep point of following and flocking; duration: simulated s of the foraging and learning
    #: trials; robots: unused (each task has its own group size option).
    protocol = Protocol(trials=5, robots=5, duration=600.0, options=dict(DEFAULT_OPTIONS))
    option_ranges = OPTION_RANGES

    def cells(self, protocol: Protocol) -> list[dict[str, Any]]:
        o = protocol.options
        d = sim_defaults()
        robots = {"following": int(o["follow_robots"]), "flocking": int(o["flock_robots"]),
                  "foraging": int(o["forage_robots"]), "learning": int(o["learn_robots"])}
        trials = trial_counts(protocol)
        out: list[dict[str, Any]] = []
        base = {"radio_loss": None, "position_noise": None, "ir_noise": None, "fixed": False}
        for task in TASKS:
            if trials[task] <= 0:
                continue
            out.append({**base, "criterion": "sweep", "task": task, "param": "default", "level": None,
                        "robots": robots[task], "trials": trials[task]})
            for p in PARAMS:
                for level in o[p]:
                    if math.isclose(float(level), d[p]):
                        continue
                    out.append({**base, "criterion": "sweep", "task": task, "param": p, "level": float(level),
                                p: float(level), "robots": robots[task], "trials": trials[task]})
        k = min(int(o["trials_criteria"]), 2 * int(protocol.trials))
        if k > 0:
            out.append({**base, "criterion": "repeatability", "task": "flocking", "param": "fixed", "level": None,
                        "fixed": True, "robots": robots["flocking"], "trials": k})
            out.append({**base, "criterion": "repeatability", "task": "docking", "param": "fixed", "level": None,
                        "fixed": True, "robots": 3, "trials": k})
            out.append({**base, "criterion": "repeatability", "task": "docking", "param": "random", "level": None,
                        "robots": 3, "trials": k})
            out.append({**base, "criterion": "stability", "task": "flocking", "param": "failure", "level": None,
                        "robots": robots["flocking"], "trials": k})
        for task, sizes in (o.get("scaling") or {}).items():
            if task not in robots or trials.get(task, 0) <= 0:
                continue
            for n in sizes:
                if int(n) != robots[task]:
                    out.append({**base, "criterion": "scalability", "task": task, "param": "robots", "level": None,
                                "robots": int(n), "trials": trials[task]})
        # the slow tasks' cells first: the longest trials start first and the workers finish together
        slow = {"learning": 0, "foraging": 1}
        return sorted(out, key=lambda c: (slow.get(c["task"], 2), -int(c["robots"])))

    def trial(self, config: dict[str, Any], seed: int) -> dict[str, Any]:
        return run_robustness_trial(config, seed)

    def analyse(self, rows: list[dict[str, Any]], protocol: Protocol, out_dir: Path) -> Analysis:
        import warnings

        with warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)
            return analyse(self, rows, protocol, out_dir)


# ------------------------------------------------------------------------------------------------ analysis


def _values(rows: list[dict[str, Any]], task: str) -> list[float]:
    return c5.column(rows, MEASURE[task][0])


def analyse(exp: Experiment, rows: list[dict[str, Any]], protocol: Protocol, out_dir: Path) -> Analysis:
    o = protocol.options
    d = sim_defaults()
    bounds = {p: float(o["bounds"].get(p, d[p])) for p in PARAMS}
    sweep = [r for r in rows if r["criterion"] == "sweep"]
    tasks = [t for t in TASKS if any(r["task"] == t for r in sweep)]
    base = {t: [r for r in sweep if r["task"] == t and r["param"] == "default"] for t in tasks}
    table: dict[str, dict[str, list[dict[str, Any]]]] = {}
    degraded_in_bounds: list[str] = []
    degraded_beyond: list[str] = []
    large_in_bounds: list[str] = []
    margin = float(o["margin"])
    for p in PARAMS:
        table[p] = {}
        for t in tasks:
            key, higher, _ = MEASURE[t]
            b = _values(base[t], t)
            levels = sorted({float(r["level"]) for r in sweep if r["task"] == t and r["param"] == p} | {d[p]})
            entries = []
            for lv in levels:
                sub = base[t] if math.isclose(lv, d[p]) else [
                    r for r in sweep if r["task"] == t and r["param"] == p and math.isclose(float(r["level"]), lv)]
                v = _values(sub, t)
                cmp = stats.compare(b, v)
                worse = (cmp.difference < 0) if higher else (cmp.difference > 0)
                rel = cmp.difference / abs(cmp.mean_a) if cmp.mean_a and math.isfinite(cmp.mean_a) else math.nan
                entry = {"level": lv, "default": math.isclose(lv, d[p]), "summary": c5.summary(v), "values": v,
                         "test": cmp, "relative_change": rel,
                         "degraded": bool(not math.isclose(lv, d[p]) and cmp.significant and worse),
                         "large_drop": bool(not math.isclose(lv, d[p]) and math.isfinite(rel)
                                            and (-rel if higher else rel) > margin)}
                entries.append(entry)
                name = f"{t} at {PARAM_LABELS[p]} {lv:g}"
                inside = lv <= bounds[p] + 1e-12
                if entry["degraded"]:
                    (degraded_in_bounds if inside else degraded_beyond).append(name)
                elif entry["large_drop"] and inside:
                    large_in_bounds.append(f"{name} ({100 * rel:+.0f} %)")
            table[p][t] = entries
    robust_ok = not degraded_in_bounds and not large_in_bounds

    # ---- repeatability
    rep: dict[str, Any] = {}
    crit = [r for r in rows if r["criterion"] == "repeatability"]
    fixed_flock = [r for r in crit if r["task"] == "flocking"]
    if fixed_flock:
        times = c5.column(fixed_flock, "flock_time_s")
        rand = c5.column(base.get("flocking", []), "flock_time_s")
        rep["flocking"] = {"trials": len(fixed_flock), "met_spec": sum(bool(r["flock_reached"]) for r in fixed_flock),
                           "time": c5.summary(times), "cv": _cv(times), "random_cv": _cv(rand),
                           "random_time": c5.summary(rand),
                           "stability": c5.summary(c5.column(fixed_flock, "flock_stability")),
                           "spread_test": _levene(times, rand)}
    for kind in ("fixed", "random"):
        sub = [r for r in crit if r["task"] == "docking" and r["param"] == kind]
        if sub:
            t = c5.finite(r["dock_s"] for r in sub)
            rep[f"docking_{kind}"] = {"trials": len(sub), "met_spec": sum(bool(r["docked"]) for r in sub),
                                      "time": c5.summary(t), "cv": _cv(t), "values": t}
    if "docking_fixed" in rep and "docking_random" in rep:
        rep["docking_spread_test"] = _levene(rep["docking_fixed"]["values"], rep["docking_random"]["values"])
    met = [v for k, v in rep.items() if isinstance(v, dict) and "met_spec" in v and not k.endswith("random")]
    repeat_ok = bool(met) and all(v["met_spec"] == v["trials"] for v in met)

    # ---- stability
    stab: dict[str, Any] = {}
    pert = [r for r in rows if r["criterion"] == "stability"]
    if pert and base.get("flocking"):
        bt, pt = c5.column(base["flocking"], "flock_time_s"), c5.column(pert, "flock_time_s")
        bs, ps = c5.column(base["flocking"], "flock_stability"), c5.column(pert, "flock_stability")
        stab = {"trials": len(pert), "reached": sum(bool(r["flock_reached"]) for r in pert),
                "time": c5.summary(pt), "time_unperturbed": c5.summary(bt), "time_test": stats.compare(bt, pt),
                "stability": c5.summary(ps), "stability_unperturbed": c5.summary(bs),
                "stability_test": stats.compare(bs, ps)}
        stable_ok = (stab["reached"] == stab["trials"] and not (stab["stability_test"].significant
                                                                 and stab["stability_test"].difference < 0))
    else:
        stable_ok = False

    # ---- scalability
    scal: dict[str, Any] = {}
    for t in tasks:
        sub = [r for r in rows if r["criterion"] == "scalability" and r["task"] == t]
        if not sub:
            continue
        groups = {int(base[t][0]["robots"]): base[t]} if base[t] else {}
        for r in sub:
            groups.setdefault(int(r["robots"]), []).append(r)
        key = "per_robot_delivered" if t == "foraging" else MEASURE[t][0]
        sizes = sorted(groups)
        entries = [{"robots": n, "summary": c5.summary(c5.column(groups[n], key)),
                    "total": c5.summary(_values(groups[n], t)),
                    "stability": c5.summary(c5.column(groups[n], "flock_stability")) if t == "flocking" else None}
                   for n in sizes]
        scal[t] = {"measure": key, "sizes": sizes, "entries": entries,
                   "trend": c5.trend([float(n) for n in sizes for _ in groups[n]],
                                     [v for n in sizes for v in c5.column(groups[n], key)]),
                   "smallest_vs_largest": stats.compare(c5.column(groups[sizes[0]], key),
                                                        c5.column(groups[sizes[-1]], key))}
    scal_ok = _scales_well(scal)

    criteria = {"repeatability": repeat_ok, "stability": stable_ok, "robustness": robust_ok, "scalability": scal_ok}
    n_ok = sum(criteria.values())
    verdict = REPRODUCED if n_ok == 4 else (PARTLY if n_ok >= 2 else DIFFERS)
    figures = _figures(table, tasks, d, out_dir)
    headline = {
        "defaults": d,
        "bounds": bounds,
        "sweeps": {p: {t: [{"level": e["level"], "mean": e["summary"]["mean"], "std": e["summary"]["std"],
                            "ci95": e["summary"]["ci95"], "n": e["summary"]["n"],
                            "relative_change": e["relative_change"],
                            "p": e["test"].p_value, "degraded": e["degraded"]} for e in table[p][t]]
                       for t in tasks} for p in PARAMS},
        "degraded_within_bounds": degraded_in_bounds,
        "large_drop_within_bounds": large_in_bounds,
        "degraded_beyond_bounds": degraded_beyond,
        "repeatability": {k: ({kk: vv for kk, vv in v.items() if kk != "values"} if isinstance(v, dict) else v)
                          for k, v in rep.items()},
        "stability": {k: (v.as_dict() if isinstance(v, stats.Comparison) else v) for k, v in stab.items()},
        "scalability": {t: {"measure": s["measure"], "sizes": s["sizes"],
                            "means": [e["summary"]["mean"] for e in s["entries"]], "trend": s["trend"],
                            "smallest_vs_largest_p": s["smallest_vs_largest"].p_value} for t, s in scal.items()},
        "criteria": criteria,
    }
    section = _section(table, tasks, d, bounds, degraded_in_bounds, degraded_beyond, large_in_bounds, rep, stab, scal,
                       criteria, o,
                       protocol)
    lines = ["Sweeps (headline measure, mean; * = significantly worse than the default, Welch α 0.05)"]
    for p in PARAMS:
        for t in tasks:
            cells = ", ".join(f"{e['level']:g}: {c5.fmt(e['summary']['mean'])}{'*' if e['degraded'] else ''}"
                              for e in table[p][t])
            lines.append(f"  {p:<15} {t:<10} {cells}")
    lines.append("Criteria: " + ", ".join(f"{k} {'met' if v else 'not met'}" for k, v in criteria.items()))
    return Analysis(headline=headline, verdict=verdict, section=section, figures=figures, printed="\n".join(lines))


def _cv(values: list[float]) -> float:
    v = c5.finite(values)
    if len(v) < 2 or np.mean(v) == 0:
        return math.nan
    return float(np.std(v, ddof=1) / np.mean(v))


def _levene(a: list[float], b: list[float]) -> dict[str, Any]:
    """Brown-Forsythe (median-centred Levene) test that two samples' spreads differ."""
    from scipy import stats as st

    x, y = c5.finite(a), c5.finite(b)
    if len(x) < 2 or len(y) < 2 or (np.ptp(x) == 0 and np.ptp(y) == 0):
        return {"test": "brown-forsythe", "p_value": math.nan, "significant": False}
    p = float(st.levene(x, y, center="median").pvalue)
    return {"test": "brown-forsythe", "p_value": p, "significant": bool(p < stats.ALPHA)}


def _scales_well(scal: dict[str, Any]) -> bool:
    """Following: duration independent of size; flocking: stability not lower for the larger flock;
    foraging: more robots collect more in total."""
    ok = bool(scal)
    if "following" in scal:
        ok &= not scal["following"]["smallest_vs_largest"].significant
    if "flocking" in scal:
        e = scal["flocking"]["entries"]
        a, b = e[0]["stability"], e[-1]["stability"]
        ok &= bool(a and b and (not math.isfinite(a["mean"]) or b["mean"] >= a["mean"] - 0.05))
    if "foraging" in scal:
        e = scal["foraging"]["entries"]
        ok &= bool(e[-1]["total"]["mean"] > e[0]["total"]["mean"])
    return bool(ok)


def _figures(table: dict[str, Any], tasks: list[str], d: dict[str, float], out_dir: Path) -> list[str]:
    plt = c5.plt()
    fig, axes = plt.subplots(len(PARAMS), max(len(tasks), 1), figsize=(2.2 * max(len(tasks), 1), 1.9 * len(PARAMS)),
                             dpi=100, squeeze=False)
    for i, p in enumerate(PARAMS):
        for j, t in enumerate(tasks):
            ax = axes[i][j]
            e = table[p][t]
            c5.errorbars(ax, [x["level"] for x in e], [x["values"] for x in e], "", color="#1f4e89")
            for x in e:
                if x["degraded"]:
                    ax.plot([x["level"]], [x["summary"]["mean"]], "o", color="#c0392b", ms=7, mfc="none")
            ax.axvline(d[p], color="#999999", lw=0.8, ls=":")
            ax.tick_params(labelsize=6)
            if i == 0:
                ax.set_title(f"{t}\n{MEASURE[t][2]}", fontsize=7)
            if j == 0:
                ax.set_ylabel(PARAM_LABELS[p], fontsize=7)
    fig.suptitle("Robustness sweeps (mean, 95 % CI; dotted: default; red ring: significantly worse)", fontsize=8)
    c5.save(fig, out_dir / "robustness_sweeps.png")
    return ["robustness_sweeps.png"]


def _section(table: dict[str, Any], tasks: list[str], d: dict[str, float], bounds: dict[str, float],
             in_bounds: list[str], beyond: list[str], large: list[str], rep: dict[str, Any], stab: dict[str, Any],
             scal: dict[str, Any],
             criteria: dict[str, bool], o: dict[str, Any], protocol: Protocol) -> str:
    yes = {True: "met", False: "not met"}
    trials = trial_counts(protocol)
    out = [
        "Tasks and headline measures (ground truth): "
        + "; ".join(f"**{t}** -- {MEASURE[t][2]} ({'higher' if MEASURE[t][1] else 'lower'} is better)" for t in tasks)
        + f". Group sizes: following {o['follow_robots']} robots for {o['follow_duration']:g} s, flocking "
        f"{o['flock_robots']} (cap {o['flock_cap']:g} s), foraging {o['forage_robots']} for {protocol.duration:g} s, "
        f"learning {o['learn_robots']} (progress estimators) for {protocol.duration:g} s. Trials per point: "
        + ", ".join(f"{t} {trials[t]}" for t in tasks)
        + f". Simulator defaults: radio loss {d['radio_loss']:g}, position noise {d['position_noise']:g} m, IR noise "
        f"{d['ir_noise']:g} m; one parameter is changed at a time.",
        "",
        f"![sweeps]({FIGDIR}robustness_sweeps.png)",
        "",
    ]
    for p in PARAMS:
        levels = sorted({e["level"] for t in tasks for e in table[p][t]})
        out += [f"### {PARAM_LABELS[p]} (bound {bounds[p]:g})", "",
                "| task | " + " | ".join(f"{lv:g}{' (default)' if math.isclose(lv, d[p]) else ''}" for lv in levels)
                + " |", "|---|" + "---|" * len(levels)]
        for t in tasks:
            cells = []
            for lv in levels:
                e = next((x for x in table[p][t] if math.isclose(x["level"], lv)), None)
                if e is None:
                    cells.append("–")
                    continue
                s = e["summary"]
                txt = f"{c5.fmt(s['mean'])} ± {c5.fmt(s['std'])}"
                if not e["default"]:
                    txt += f" ({100 * e['relative_change']:+.0f} %, p {c5.fmt_p(e['test'].p_value)})" \
                        if math.isfinite(e["relative_change"]) else f" (p {c5.fmt_p(e['test'].p_value)})"
                if e["degraded"]:
                    txt = f"**{txt}** ↓"
                elif e["large_drop"]:
                    txt = f"*{txt}* ↘"
                cells.append(txt)
            out.append(f"| {t} | " + " | ".join(cells) + " |")
        out.append("")
    out += [
        "Cells: mean ± sd over the trials; in brackets the change relative to the default and the Welch p-value "
        "against the default; **bold ↓** = significantly worse (α = 0.05, unadjusted -- a conservative choice for a "
        f"robustness claim); *italic ↘* = more than {100 * float(o['margin']):.0f} % worse without a significant "
        "test.",
        "",
        "### The criteria of section 4.1.1",
        "",
        f"- **Robustness: {yes[criteria['robustness']]}.** Significant degradation within the bounds (radio loss ≤ "
        f"{bounds['radio_loss']:g}, position noise ≤ {bounds['position_noise']:g} m, IR noise ≤ {bounds['ir_noise']:g} "
        f"m): {', '.join(in_bounds) or 'none'}; beyond them (stress levels): {', '.join(beyond) or 'none'}. "
        f"Within the bounds, means more than {100 * float(o['margin']):.0f} % worse than the default without a "
        f"significant test (also counted as degraded: with {trials['foraging']} foraging and {trials['learning']} "
        f"learning trials per point, no significance is no evidence of robustness): {', '.join(large) or 'none'}.",
    ]
    if "flocking" in rep:
        r = rep["flocking"]
        out.append(
            f"- **Repeatability: {yes[criteria['repeatability']]}.** Flocking from one fixed initial layout "
            f"({r['trials']} trials, every other random stream varying): {r['met_spec']}/{r['trials']} reached "
            f"home within the cap, time {c5.fmt(r['time']['mean'])} ± {c5.fmt(r['time']['std'])} s (coefficient "
            f"of variation {c5.fmt(100 * r['cv'], '.1f')} %; random layouts: {c5.fmt(100 * r['random_cv'], '.1f')} %, "
            f"Brown-Forsythe p = {c5.fmt_p(r['spread_test']['p_value'])}), stability "
            f"{c5.fmt(r['stability']['mean'], '.3f')}.")
    if "docking_fixed" in rep:
        f, rr = rep["docking_fixed"], rep.get("docking_random", {})
        out.append(
            f"  Docking, 3 robots, one fixed layout: {f['met_spec']}/{f['trials']} docked, time "
            f"{c5.fmt(f['time']['mean'])} ± {c5.fmt(f['time']['std'])} s (CV {c5.fmt(100 * f['cv'], '.0f')} %); random "
            f"layouts: {rr.get('met_spec', 0)}/{rr.get('trials', 0)} docked, CV "
            f"{c5.fmt(100 * rr.get('cv', math.nan), '.0f')} %"
            + (f" (Brown-Forsythe p = {c5.fmt_p(rep['docking_spread_test']['p_value'])})."
               if "docking_spread_test" in rep else "."))
    if stab:
        out.append(
            f"- **Stability: {yes[criteria['stability']]}.** One robot of a {o['flock_robots']}-robot flock fails "
            f"(stands still) {o['fail_at']:g} s in: the other {o['flock_robots'] - 1} reached home in "
            f"{stab['reached']}/{stab['trials']} trials, in {c5.fmt(stab['time']['mean'])} ± "
            f"{c5.fmt(stab['time']['std'])} s vs {c5.fmt(stab['time_unperturbed']['mean'])} s unperturbed "
            f"({stab['time_test'].text()}); their stability {c5.fmt(stab['stability']['mean'], '.3f')} vs "
            f"{c5.fmt(stab['stability_unperturbed']['mean'], '.3f')} ({stab['stability_test'].text()}).")
    if scal:
        parts = []
        for t, s in scal.items():
            means = ", ".join(f"{e['robots']}: {c5.fmt(e['summary']['mean'], '.2f')}" for e in s["entries"])
            parts.append(f"{t} ({s['measure'].replace('_', ' ')}) {means} -- {c5.trend_text(s['trend'])}")
            if t == "flocking":
                parts[-1] += "; stability " + ", ".join(
                    f"{e['robots']}: {c5.fmt(e['stability']['mean'], '.3f')}" for e in s["entries"])
        out.append(f"- **Scalability: {yes[criteria['scalability']]}.** " + "; ".join(parts)
                   + ". Criterion: following duration not significantly different between the sizes (thesis Figures "
                   "4-16, 4-17), the larger flock at least as stable, foraging collecting more in total with more "
                   "robots (see the foraging and flocking experiments for the full size ranges).")
    if any(x.startswith("following") for x in in_bounds + beyond + large):
        from nerd_herd_ros.behaviors.params import BehaviorParams

        bp = BehaviorParams()
        out.append(
            "- Why following is the fragile one: in this behavior layer a robot switches into following only while "
            "*behind-kin?* holds, a condition on the radio (a kin robot's broadcast position ahead within δ_follow), "
            "so lost packets and position errors end following episodes; the IR tropotaxis itself keeps the leader "
            f"within a few centimetres of its thresholds (δ_follow_ir {bp.follow.delta_follow_ir:g} m, slow-down gap "
            f"{bp.follow.gap:g} m, obstacle avoidance {bp.avoid.ir_threshold:g} m), which IR noise of a few "
            "centimetres blurs. The thesis's following was IR-only (Algorithm 4.4).")
    out += [
        "",
        "Verdict rule: reproduced = all four criteria met; partly = two or three.",
        "",
        "### Departures from the thesis",
        "",
        "- The thesis states the criteria and reports them qualitatively; the sweep levels, bounds, tasks, sizes and "
        "trial counts here are this project's. Foraging and learning points have few trials (and learning runs "
        f"{protocol.duration:g} s, not 15 minutes) to keep `experiment all` within its time budget.",
        "- Repeated initial conditions fix the robots' initial poses; the per-robot hardware draws (IR sensitivity, "
        "steering gain, drift) come from the trial's seed and vary, like the noise.",
        "- The learning trial is the learning experiment's own; its world is overridden by wrapping "
        "`learning.world_config` for the duration of the trial (the module has no option for it).",
        "- The following trial is the following experiment's own, its world overridden the same way (wrapping "
        "`chapter4_common.world`); durations are censored at the robustness cap of "
        f"{o['follow_duration']:g} s.",
    ]
    return "\n".join(out)


__all__ = ["DEFAULT_OPTIONS", "OPTION_RANGES", "RobustnessExperiment", "run_following_trial", "run_learning_trial",
           "run_robustness_trial"]
