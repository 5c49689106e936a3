"""Analysis of the learning experiment: Figure 8-10, Tables 8.3 and 8.4, sections 8.5.2 and 8.5.3.

Kept apart from :mod:`.learning` so the worker processes that run trials do
not import matplotlib.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from . import stats
from .base import DIFFERS, FIGDIR, PARTLY, REPRODUCED, Analysis, Experiment, Protocol
from .runner import CPU, WALL

BEHAVIOR_NAMES = ("safe-wandering", "homing", "dispersion", "resting")
SHORT = ("S", "H", "D", "R")

#: Condition groups of section 8.5.2 (labels near-intruder? have-puck? at-home? night-time?).
GROUPS: dict[str, tuple[int, ...]] = {
    "carrying a puck, away from home (R_H; R_I too with an intruder)": (0b0100, 0b0101, 0b1100, 0b1101),
    "near an intruder, no puck (R_I)": (0b1000, 0b1001, 0b1010, 0b1011),
    "finding pucks: day, no puck, no intruder (no estimator)": (0b0000, 0b0010),
    "night, no puck, no intruder (clock events only)": (0b0001, 0b0011),
    "carrying a puck at home (the drop reflex fires at once)": (0b0110, 0b0111, 0b1110, 0b1111),
}


def _label(c: int) -> str:
    return format(c, "04b")


def _arr(rows: Sequence[dict[str, Any]], key: str) -> np.ndarray:
    """Stack a per-robot detail over trials: ``(trials * robots, ...)``, ``None`` -> nan."""
    parts = []
    for r in rows:
        a = np.array(r[key], dtype=object)
        a = np.where(a == None, np.nan, a).astype(float)  # noqa: E711 (elementwise)
        parts.append(a)
    return np.concatenate(parts, axis=0) if parts else np.zeros((0, 16))


def _fmt(x: float, spec: str = ".1f") -> str:
    return "–" if x is None or not math.isfinite(x) else format(x, spec)


def strategy_summary(rows: Sequence[dict[str, Any]]) -> dict[str, Any]:
    """Trial-level and robot-level figures of one (strategy, robots) group."""
    pc = [r["percent_correct"] for r in rows]
    robot = np.concatenate([np.asarray(r["robot_percent"], dtype=float) for r in rows]) if rows else np.zeros(0)
    s = stats.summarize(pc)
    return {
        "n_trials": s.n,
        "mean": s.mean,
        "std": s.std,
        "ci95": [s.ci_low, s.ci_high],
        "best": s.max,
        "worst": s.min,
        "best_robot": float(robot.max()) if robot.size else math.nan,
        "worst_robot": float(robot.min()) if robot.size else math.nan,
        "visited_mean": stats.mean([r["percent_correct_visited"] for r in rows]),
        "delivered_mean": stats.mean([r["delivered"] for r in rows]),
        "grasps_mean": stats.mean([r["grasps"] for r in rows]),
        "pucks_home_mean": stats.mean([r["pucks_home"] for r in rows]),
        "collisions_mean": stats.mean([r["robot_collisions"] for r in rows]),
        "near_intruder_share": stats.mean([r["near_intruder_share"] for r in rows]),
        "condition_accuracy": stats.mean([r["condition_accuracy"] for r in rows]),
    }


def per_condition(rows: Sequence[dict[str, Any]], duration: float) -> list[dict[str, Any]]:
    """Section 8.5.2's three criteria per condition over every robot of the group."""
    if not rows:
        return []
    correct = _arr(rows, "correct")
    visits = _arr(rows, "visits")
    top = _arr(rows, "top").astype(int)
    settle_t = _arr(rows, "settle_time")
    settle_n = _arr(rows, "settle_trials")
    changes = _arr(rows, "changes")
    sels = _arr(rows, "selections")
    tables = np.concatenate([np.asarray(r["tables"], dtype=float) for r in rows], axis=0)
    optimal = np.asarray(rows[0]["optimal"], dtype=int)
    out = []
    for c in range(16):
        ordered = top[:, c] >= 0
        counts = np.bincount(top[ordered, c], minlength=4)
        untouched = np.all(np.abs(tables[:, c] - tables[:, c, :1]) < 1e-9, axis=1)
        seen = visits[:, c] > 0
        stable = ordered & (settle_t[:, c] <= duration * 2.0 / 3.0)
        out.append({
            "condition": _label(c),
            "optimal": BEHAVIOR_NAMES[optimal[c]],
            "time_s": float(visits[:, c].mean()),
            "visited": float((visits[:, c] > 0).mean()),
            "selections": float(sels[:, c].mean()),
            "correct": float(correct[:, c].mean()),
            "ordered": float(ordered.mean()),
            "no_signal": float(untouched[seen].mean()) if seen.any() else math.nan,
            "learned": {BEHAVIOR_NAMES[b]: float(counts[b] / len(top)) for b in range(4)},
            "mode": BEHAVIOR_NAMES[int(np.argmax(counts))] if counts.sum() else "tie",
            "trials_to_stable": float(np.nanmedian(settle_n[ordered, c])) if ordered.any() else math.nan,
            "time_to_stable_s": float(np.nanmedian(settle_t[ordered, c])) if ordered.any() else math.nan,
            "changes": float(changes[:, c].mean()),
            "stable_last_third": float(stable.mean()),
        })
    return out


def group_rows(cond: list[dict[str, Any]]) -> list[dict[str, Any]]:
    out = []
    for name, members in GROUPS.items():
        sub = [cond[c] for c in members]
        out.append({
            "group": name,
            "conditions": [s["condition"] for s in sub],
            "correct": float(np.mean([s["correct"] for s in sub])),
            "time_s": float(np.mean([s["time_s"] for s in sub])),
            "trials_to_stable": float(np.nanmedian([s["trials_to_stable"] for s in sub]))
            if any(math.isfinite(s["trials_to_stable"]) for s in sub) else math.nan,
            "changes": float(np.mean([s["changes"] for s in sub])),
            "no_signal": stats.mean([s["no_signal"] for s in sub]),
        })
    return out


def condition_table_md(cond: list[dict[str, Any]]) -> str:
    lines = [
        "| condition | Table 8.1 | time in it (s/robot) | selections | no signal | correct | learned S/H/D/R "
        "| trials to stable (median) | time to stable (s) | top changes | stable in last third |",
        "|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for s in cond:
        learned = "/".join(f"{100 * s['learned'][b]:.0f}" for b in BEHAVIOR_NAMES)
        lines.append(
            f"| {s['condition']} | {s['optimal']} | {s['time_s']:.1f} | {s['selections']:.1f} | "
            f"{_fmt(100 * s['no_signal'], '.0f')} % | {100 * s['correct']:.0f} % | {learned} | "
            f"{_fmt(s['trials_to_stable'], '.0f')} | {_fmt(s['time_to_stable_s'], '.0f')} | {s['changes']:.1f} | "
            f"{100 * s['stable_last_third']:.0f} % |")
    return "\n".join(lines)


def group_table_md(groups: list[dict[str, Any]], strategies: Sequence[str],
                   per_strategy: dict[str, list[dict[str, Any]]]) -> str:
    head = "| condition group | conditions | time in them (s/robot) | " + " | ".join(
        f"correct, {s}" for s in strategies) + " | trials to stable (progress) | top changes (progress) |"
    lines = [head, "|" + "---|" * (5 + len(strategies))]
    for k, g in enumerate(groups):
        cells = " | ".join(f"{100 * per_strategy[s][k]['correct']:.0f} %" for s in strategies)
        lines.append(f"| {g['group']} | {', '.join(g['conditions'])} | {g['time_s']:.1f} | {cells} | "
                     f"{_fmt(g['trials_to_stable'], '.0f')} | {g['changes']:.1f} |")
    return "\n".join(lines)


def example_table(rows: Sequence[dict[str, Any]]) -> tuple[str, dict[str, Any]]:
    """Table 8.4's layout for the robot whose percent correct is nearest its strategy's robot mean."""
    allp = [p for r in rows for p in r["robot_percent"]]
    target = float(np.mean(allp))
    robots = sorted((abs(p - target), t, i) for t, r in enumerate(rows) for i, p in enumerate(r["robot_percent"]))
    _, t, i = robots[0]
    r = rows[t]
    table = np.asarray(r["tables"][i], dtype=float)
    top = np.asarray(r["top"][i], dtype=int)
    optimal = np.asarray(r["optimal"], dtype=int)
    visits = np.asarray(r["visits"][i], dtype=float)
    lines = [
        "| condition | safe-wandering | homing | dispersion | resting | top-ranked | Table 8.1 | correct | "
        "time in it (s) |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for c in range(16):
        vals = " | ".join(f"{v:.0f}" for v in table[c])
        tb = BEHAVIOR_NAMES[top[c]] if top[c] >= 0 else "(tie)"
        ok = "yes" if top[c] == optimal[c] else "no"
        lines.append(f"| {_label(c)} | {vals} | {tb} | {BEHAVIOR_NAMES[optimal[c]]} | {ok} | {visits[c]:.0f} |")
    info = {"trial": int(r["trial"]), "seed": int(r["seed"]), "robot": int(i),
            "percent_correct": float(r["robot_percent"][i]), "strategy": r["strategy"], "robots": int(r["robots"])}
    return "\n".join(lines), info


# ------------------------------------------------------------------------------------------------- figures


def _plt():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def figure_8_10(summ: dict[str, dict[str, Any]], strategies: Sequence[str], labels: dict[str, str], robots: int,
                trials: int, duration: float, path: Path) -> None:
    plt = _plt()
    fig, ax = plt.subplots(figsize=(5.2, 3.6), dpi=100)
    x = np.arange(len(strategies))
    means = np.array([summ[s]["mean"] for s in strategies])
    lo = means - np.array([summ[s]["worst"] for s in strategies])
    hi = np.array([summ[s]["best"] for s in strategies]) - means
    ax.bar(x, means, width=0.55, color=["#999999", "#5b8fc9", "#2d5f9a"][: len(strategies)], edgecolor="black")
    ax.errorbar(x, means, yerr=[lo, hi], fmt="none", ecolor="black", capsize=6, lw=1.2)
    for xi, m in zip(x, means, strict=True):
        inside = m >= 8
        ax.text(xi + (0 if inside else 0.12), 2 if inside else m + 1, f"{m:.0f} %", ha="center" if inside else "left",
                va="bottom", color="white" if inside else "black", fontsize=9, fontweight="bold")
    ax.axhline(100 * 2 / 3, color="#c0392b", ls="--", lw=1)
    ax.text(len(strategies) - 0.5, 100 * 2 / 3 + 1.5, "thesis: progress ≥ 2/3", ha="right", color="#c0392b",
            fontsize=8)
    ax.set_xticks(x, [labels[s].replace(" (", "\n(").replace(" + ", " +\n") for s in strategies], fontsize=8)
    ax.set_ylim(0, 100)
    ax.set_ylabel("percent of the correct policy")
    ax.set_title(f"Learning to forage ({robots} robots, {duration / 60:g} min, {trials} trials each)\n"
                 "bars: mean; error bars: best and worst trial", fontsize=9)
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)


def figure_curves(groups: dict[str, list[dict[str, Any]]], strategies: Sequence[str], labels: dict[str, str],
                  path: Path) -> None:
    plt = _plt()
    fig, ax = plt.subplots(figsize=(5.2, 3.4), dpi=100)
    colors = {"q_learning": "#777777", "heterogeneous": "#5b8fc9", "progress": "#1d3f6e"}
    for s in strategies:
        rows = groups.get(s, [])
        if not rows:
            continue
        t = np.asarray(rows[0]["curve_t"], dtype=float) / 60.0
        curves = np.array([r["curve"] for r in rows], dtype=float)
        m = curves.mean(axis=0)
        ax.plot(t, m, label=labels[s], color=colors.get(s))
        if len(rows) >= 2:
            half = np.array([stats.ci95(curves[:, k]) for k in range(curves.shape[1])])
            ax.fill_between(t, half[:, 0], half[:, 1], color=colors.get(s), alpha=0.2, lw=0)
    ax.set_xlabel("time, simulated minutes (tables sampled twice per minute)")
    ax.set_ylabel("percent of the correct policy")
    ax.set_ylim(0, 100)
    ax.legend(fontsize=8, loc="upper left")
    ax.set_title("Learning curves (mean and 95 % CI over trials)", fontsize=9)
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)


def figure_conditions(per: dict[str, list[dict[str, Any]]], strategies: Sequence[str], labels: dict[str, str],
                      path: Path) -> None:
    plt = _plt()
    data = np.array([[100 * c["correct"] for c in per[s]] for s in strategies])
    fig, ax = plt.subplots(figsize=(7.0, 2.2), dpi=100)
    im = ax.imshow(data, vmin=0, vmax=100, cmap="Blues", aspect="auto")
    ax.set_yticks(range(len(strategies)), [labels[s] for s in strategies], fontsize=7)
    ax.set_xticks(range(16), [_label(c) for c in range(16)], rotation=90, fontsize=7)
    for i in range(data.shape[0]):
        for j in range(16):
            ax.text(j, i, f"{data[i, j]:.0f}", ha="center", va="center", fontsize=6,
                    color="white" if data[i, j] > 55 else "black")
    ax.set_xlabel("condition (near-intruder? have-puck? at-home? night-time?)", fontsize=7)
    ax.set_title("Share of robots whose top-ranked behavior is Table 8.1's, per condition (%)", fontsize=8)
    fig.colorbar(im, ax=ax, fraction=0.02)
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)


# ------------------------------------------------------------------------------------------------ analysis


def _timing(by: dict[tuple[str, int], list[dict[str, Any]]], main_n: int) -> dict[str, Any]:
    """CPU and wall seconds of the trials, per group and for the main (Figure 8-10) protocol."""
    groups = {f"{s}/{n} robots": {"trials": len(v), "cpu_s": round(sum(r.get(CPU, 0.0) for r in v), 1),
                                  "wall_s": round(sum(r.get(WALL, 0.0) for r in v), 1)} for (s, n), v in by.items()}
    main = [r for (s, n), v in by.items() if n == main_n for r in v]
    cpu = sum(r.get(CPU, 0.0) for r in main)
    ticks = sum(float(r["duration"]) * float(r["rate"]) for r in main)
    return {"groups": groups, "main_trials": len(main), "main_cpu_s": round(cpu, 1),
            "main_ticks_per_cpu_s": round(ticks / cpu, 1) if cpu > 0 else None}


def _settle_mean(rows: Sequence[dict[str, Any]]) -> list[float]:
    """Per trial: mean over robots and ordered conditions of the time to a stable ordering (s)."""
    out = []
    for r in rows:
        st = np.array([[np.nan if v is None else v for v in robot] for robot in r["settle_time"]], dtype=float)
        out.append(float(np.nanmean(st)) if np.isfinite(st).any() else math.nan)
    return out


def analyse(exp: Experiment, rows: list[dict[str, Any]], protocol: Protocol, out_dir: Path) -> Analysis:
    from nerd_herd_ros.learning import LearnerParams

    from .learning import STRATEGIES, STRATEGY_LABELS, TARGET_PROGRESS, THESIS_FIGURES
    from .learning_policies import policies_text

    main_n = protocol.robots
    scale_n = int(protocol.options.get("scaling", 0) or 0)
    duration = protocol.duration
    strategies = [s for s in STRATEGIES if any(r["strategy"] == s for r in rows)]
    by = {(s, n): [r for r in rows if r["strategy"] == s and int(r["robots"]) == n]
          for s in strategies for n in {main_n, scale_n} if n}
    main = {s: by[(s, main_n)] for s in strategies}
    summ = {s: strategy_summary(main[s]) for s in strategies}
    per = {s: per_condition(main[s], duration) for s in strategies}
    groups = {s: group_rows(per[s]) for s in strategies}

    # ---- ordering and the 2/3 target
    tests = {}
    for a, b in zip(strategies, strategies[1:], strict=False):
        tests[f"{a}<{b}"] = stats.compare([r["percent_correct"] for r in main[a]],
                                          [r["percent_correct"] for r in main[b]])
    if "q_learning" in strategies and "progress" in strategies:
        tests["q_learning<progress"] = stats.compare([r["percent_correct"] for r in main["q_learning"]],
                                                     [r["percent_correct"] for r in main["progress"]])
    chain = [tests[f"{a}<{b}"] for a, b in zip(strategies, strategies[1:], strict=False)]
    ordered = bool(chain) and all(t.difference > 0 for t in chain)
    ordered_sig = ordered and all(t.significant for t in chain)
    progress_mean = summ["progress"]["mean"] if "progress" in summ else math.nan
    target_met = bool(math.isfinite(progress_mean) and progress_mean >= TARGET_PROGRESS - 1e-9)

    # ---- scaling
    scaling: dict[str, Any] = {}
    if scale_n and scale_n != main_n:
        for s in strategies:
            a, b = by.get((s, scale_n), []), by.get((s, main_n), [])
            if not a or not b:
                continue
            cmp_pc = stats.compare([r["percent_correct"] for r in a], [r["percent_correct"] for r in b])
            cmp_t = stats.compare(_settle_mean(a), _settle_mean(b))
            scaling[s] = {
                "robots": [scale_n, main_n],
                "percent_correct": [cmp_pc.mean_a, cmp_pc.mean_b],
                "percent_test": cmp_pc,
                "time_to_stable_s": [cmp_t.mean_a, cmp_t.mean_b],
                "time_test": cmp_t,
                "near_intruder_share": [stats.mean([r["near_intruder_share"] for r in a]),
                                        stats.mean([r["near_intruder_share"] for r in b])],
                "delivered_per_robot": [stats.mean([r["delivered"] / scale_n for r in a]),
                                        stats.mean([r["delivered"] / main_n for r in b])],
            }

    # ---- files
    figures = []
    if strategies:
        figure_8_10(summ, strategies, STRATEGY_LABELS, main_n, len(main[strategies[0]]), duration,
                    out_dir / "figure_8_10.png")
        figure_curves(main, strategies, STRATEGY_LABELS, out_dir / "learning_curves.png")
        figure_conditions(per, strategies, STRATEGY_LABELS, out_dir / "per_condition.png")
        figures = ["figure_8_10.png", "learning_curves.png", "per_condition.png"]
    ex_strategy = "progress" if "progress" in main else strategies[-1]
    ex_md, ex_info = example_table(main[ex_strategy])
    (out_dir / "table_8_4.md").write_text(
        f"# Example learned table (layout of Table 8.4)\n\nStrategy {ex_strategy}, trial {ex_info['trial']}, "
        f"robot {ex_info['robot']} ({ex_info['percent_correct']:.1f} % correct, the robot nearest the strategy's "
        f"mean).\n\n{ex_md}\n")
    cond_md = []
    for s in strategies:
        cond_md += [f"## {STRATEGY_LABELS[s]} ({main_n} robots)", "", condition_table_md(per[s]), ""]
    (out_dir / "per_condition.md").write_text(
        "# Per-condition analysis (section 8.5.2)\n\n" + COLUMN_NOTES + "\n\n" + "\n".join(cond_md))

    # ---- printed table
    head = (f"Percent of the correct policy (Table 8.1) after {duration:g} s, {main_n} robots, "
            f"{len(main[strategies[0]]) if strategies else 0} trials per strategy")
    lines = [head, f"{'strategy':<28} {'mean':>6} {'sd':>5} {'95% CI':>13} {'best':>6} {'worst':>6} "
             f"{'visited':>8}  thesis (Table 8.3)"]
    for s in strategies:
        m = summ[s]
        ci = f"[{_fmt(m['ci95'][0])}, {_fmt(m['ci95'][1])}]"
        lines.append(f"{STRATEGY_LABELS[s]:<28} {m['mean']:6.1f} {_fmt(m['std'], '5.1f')} "
                     f"{ci:>13} {m['best']:6.1f} "
                     f"{m['worst']:6.1f} {_fmt(m['visited_mean'], '8.1f')}  {THESIS_FIGURES[s]}")
    for name, t in tests.items():
        lines.append(f"  {name}: difference {t.difference:+.1f} points, {t.text()}")
    for s, sc in scaling.items():
        lines.append(f"  scaling {s}: {sc['robots'][0]} robots {sc['percent_correct'][0]:.1f} %, "
                     f"{sc['robots'][1]} robots {sc['percent_correct'][1]:.1f} % ({sc['percent_test'].text()})")
    printed = "\n".join(lines)

    # ---- verdict and text
    if target_met and ordered_sig:
        verdict = REPRODUCED
    elif ordered_sig or target_met:
        verdict = PARTLY
    else:
        verdict = DIFFERS
    qp = LearnerParams().q_learning
    timing = _timing(by, main_n)
    body = _section(exp, protocol, strategies, summ, tests, ordered, ordered_sig, target_met, per, groups,
                    scaling, ex_md, ex_info, ex_strategy, rows, qp)
    fixed_head, fixed_md = policies_text([r for r in rows if r["strategy"] == "fixed"], main, STRATEGY_LABELS)
    if fixed_md:
        body += "\n" + "\n".join(fixed_md) + "\n"
    body += "\n" + timing_text(timing) + "\n"
    headline = {
        "robots": main_n,
        "duration_s": duration,
        "percent_correct": {s: {k: summ[s][k] for k in ("n_trials", "mean", "std", "ci95", "best", "worst",
                                                         "best_robot", "worst_robot", "visited_mean")}
                            for s in strategies},
        "thesis": {s: THESIS_FIGURES[s] for s in strategies},
        "ordering_q_lt_het_lt_progress": ordered,
        "ordering_significant": ordered_sig,
        "progress_at_least_two_thirds": target_met,
        "tests": {k: v.as_dict() for k, v in tests.items()},
        "scaling": {s: {"robots": v["robots"], "percent_correct": v["percent_correct"],
                        "percent_p": v["percent_test"].p_value, "percent_significant": v["percent_test"].significant,
                        "time_to_stable_s": v["time_to_stable_s"], "time_p": v["time_test"].p_value,
                        "time_significant": v["time_test"].significant,
                        "near_intruder_share": v["near_intruder_share"],
                        "delivered_per_robot": v["delivered_per_robot"]} for s, v in scaling.items()},
        "per_condition_correct": {s: {c["condition"]: c["correct"] for c in per[s]} for s in strategies},
        "example_table": ex_info,
        "timing": timing,
    }
    if fixed_head:
        headline["fixed_policies"] = fixed_head
    return Analysis(headline=headline, verdict=verdict, section=body, figures=figures, printed=printed,
                    files=["table_8_4.md", "per_condition.md"])


COLUMN_NOTES = (
    "Columns: *time in it* -- seconds per robot the robot believed itself in the condition; *selections* -- "
    "behaviors selected there (the learning trials of section 8.5.2); *no signal* -- share of the robots that were "
    "in the condition whose row never received any reinforcement (still all equal to the initial value); "
    "*correct* -- share of robots whose "
    "strict top-ranked behavior is Table 8.1's (a tie is no ordering and counts as wrong); *learned S/H/D/R* -- "
    "share of robots whose top-ranked behavior is safe-wandering / homing / dispersion / resting, in %; *trials to "
    "stable* -- median number of selections in the condition up to the last change of its top-ranked behavior "
    "(robots with an ordering at the end); *time to stable* -- the same as simulated seconds; *top changes* -- mean "
    "number of times the top-ranked behavior changed (tables sampled every second); *stable in last third* -- "
    "share of robots whose ordering existed and did not change in the last third of the trial."
)


def _section(exp: Experiment, protocol: Protocol, strategies: Sequence[str], summ: dict[str, dict[str, Any]],
             tests: dict[str, stats.Comparison], ordered: bool, ordered_sig: bool, target_met: bool,
             per: dict[str, list[dict[str, Any]]], groups: dict[str, list[dict[str, Any]]],
             scaling: dict[str, Any], ex_md: str, ex_info: dict[str, Any], ex_strategy: str,
             rows: Sequence[dict[str, Any]], qp: Any) -> str:
    from .learning import STRATEGY_LABELS, TARGET_PROGRESS, THESIS_FIGURES

    main = {s: [r for r in rows if r["strategy"] == s and int(r["robots"]) == protocol.robots] for s in strategies}
    o = protocol.options
    n = protocol.robots
    start = ("in the home region or at random (drawn per trial, Figure 8-6)" if o["start"] == "either"
             else str(o["start"]))
    out: list[str] = []
    out += [
        f"Set-up: a {o['arena']:g} m × {o['arena']:g} m walled arena, a {o['home']:g} m × {o['home']:g} m home "
        f"region in one corner, {o['pucks']} pucks piled (radius {o['pile_radius']:g} m) in the opposite corner, "
        f"{n} robots starting {start}, "
        f"day {o['day']:g} s / night {o['night']:g} s, near-intruder? within {o['intruder_radius']:g} m, control "
        f"rate {o['rate']:g} Hz. The thesis gives no dimensions; the arena is small enough that the robots truly "
        f"spend {100 * np.mean([summ[s]['near_intruder_share'] for s in strategies]):.0f} % of the time within "
        f"{o['intruder_radius']:g} m of another robot (ground truth).",
        "",
        "### Percent of the correct policy (Figure 8-10, Table 8.3)",
        "",
        "| strategy | mean ± sd | 95 % CI | best trial | worst trial | best / worst robot | over visited "
        "conditions | pucks delivered | thesis |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for s in strategies:
        m = summ[s]
        out.append(f"| {STRATEGY_LABELS[s]} | {m['mean']:.1f} ± {_fmt(m['std'])} % | {_fmt(m['ci95'][0])}–"
                   f"{_fmt(m['ci95'][1])} | {m['best']:.1f} | {m['worst']:.1f} | {m['best_robot']:.1f} / "
                   f"{m['worst_robot']:.1f} | {_fmt(m['visited_mean'])} % | {m['delivered_mean']:.1f} | "
                   f"{THESIS_FIGURES[s]} |")
    out += ["", _measured(strategies, summ, ordered, ordered_sig, target_met), "",
            f"![Figure 8-10]({FIGDIR}figure_8_10.png) ![learning curves]({FIGDIR}learning_curves.png)", ""]
    for name, t in tests.items():
        a, b = name.split("<")
        out.append(f"- {STRATEGY_LABELS[a]} vs {STRATEGY_LABELS[b]}: {t.mean_a:.1f} → {t.mean_b:.1f} % "
                   f"({t.difference:+.1f} points), {t.text()}.")
    out += [
        "",
        f"Ordering Q-learning < heterogeneous < progress estimators: **{'holds' if ordered else 'does not hold'}**"
        + (" (each step significant)" if ordered_sig else (" (not every step significant)" if ordered else ""))
        + f". Progress estimators ≥ 2/3 of the policy on average: **{'yes' if target_met else 'no'}** "
        f"({summ['progress']['mean']:.1f} % vs {TARGET_PROGRESS:.1f} %)." if "progress" in summ else "",
        "",
        "### Per condition (section 8.5.2)",
        "",
        f"![per condition]({FIGDIR}per_condition.png)",
        "",
        group_table_md(groups[strategies[-1]], strategies, groups),
        "",
        f"Full tables with the three criteria of section 8.5.2 for every condition and strategy: "
        f"[per_condition.md]({FIGDIR}per_condition.md). For {STRATEGY_LABELS[strategies[-1]]}:",
        "",
        condition_table_md(per[strategies[-1]]),
        "",
        COLUMN_NOTES,
        "",
    ]
    out += _observations(strategies, main, per)
    out += _why(strategies, per, summ, target_met)
    out += [
        "",
        f"### Example learned table (Table 8.4 layout; {STRATEGY_LABELS[ex_strategy]}, trial {ex_info['trial']}, "
        f"robot {ex_info['robot']}, {ex_info['percent_correct']:.1f} % correct)",
        "",
        ex_md,
        "",
    ]
    out += ["### Scaling: " + (f"{list(scaling.values())[0]['robots'][0]} vs {n} robots (section 8.5.3)"
                               if scaling else "not run"), ""]
    if scaling:
        out += ["| strategy | percent correct | difference test | time to a stable ordering (s) | difference test "
                "| truly near another robot | pucks delivered per robot |", "|---|---|---|---|---|---|---|"]
        for s, v in scaling.items():
            k3, k4 = v["robots"]
            pc3, pc4 = v["percent_correct"]
            out.append(
                f"| {STRATEGY_LABELS[s]} | {k3}: {pc3:.1f} %, {k4}: {pc4:.1f} % | {v['percent_test'].text()} | "
                f"{k3}: {_fmt(v['time_to_stable_s'][0], '.0f')}, {k4}: {_fmt(v['time_to_stable_s'][1], '.0f')} | "
                f"{v['time_test'].text()} | "
                f"{100 * v['near_intruder_share'][0]:.0f} % → {100 * v['near_intruder_share'][1]:.0f} % | "
                f"{v['delivered_per_robot'][0]:.1f} → {v['delivered_per_robot'][1]:.1f} |")
        out += ["", _scaling_text(scaling), ""]
    out += _departures(protocol, qp)
    return "\n".join(out)


def _scaling_text(scaling: dict[str, Any]) -> str:
    from .learning import STRATEGY_LABELS

    k3, k4 = next(iter(scaling.values()))["robots"]
    names = {s: STRATEGY_LABELS[s] for s in scaling}
    worse = [s for s, v in scaling.items() if v["percent_test"].significant and v["percent_test"].difference < 0]
    better = [s for s, v in scaling.items() if v["percent_test"].significant and v["percent_test"].difference > 0]
    slower = [s for s, v in scaling.items() if v["time_test"].significant and v["time_test"].difference > 0]
    faster = [s for s, v in scaling.items() if v["time_test"].significant and v["time_test"].difference < 0]
    crowd = ", ".join(f"{100 * v['near_intruder_share'][0]:.0f} → {100 * v['near_intruder_share'][1]:.0f} %"
                      for v in scaling.values())
    parts = []
    for label, group in (("significantly lower percent correct", worse), ("significantly higher percent correct",
                                                                          better),
                         ("a significantly longer time to a stable ordering", slower),
                         ("a significantly shorter time to a stable ordering", faster)):
        if group:
            parts.append(f"{label} for {', '.join(names[s] for s in group)}")
    found = ("; ".join(parts) if parts else
             f"no strategy's percent correct or time to a stable ordering differs significantly between {k3} and "
             f"{k4} robots (Welch, α = 0.05)")
    reproduced = len(worse) == len(scaling) or len(slower) == len(scaling)
    return (f"With {k4} rather than {k3} robots: {found}, although the robots truly spend more time near another "
            f"robot ({crowd} for the strategies in table order). The thesis found interference a detriment to all "
            "three strategies (more robots learning at once, slower convergence; Q-learning declining most): "
            + ("reproduced." if reproduced else
               "not reproduced at this sample size; the difference one more robot makes in this arena is within "
               "the trial-to-trial spread."))


def _measured(strategies: Sequence[str], summ: dict[str, dict[str, Any]], ordered: bool, ordered_sig: bool,
              target_met: bool) -> str:
    from .learning import STRATEGY_LABELS, TARGET_PROGRESS

    figures = "; ".join(f"{STRATEGY_LABELS[s]} {summ[s]['mean']:.1f} % (95 % CI {_fmt(summ[s]['ci95'][0])}–"
                        f"{_fmt(summ[s]['ci95'][1])}, trials {summ[s]['worst']:.0f}–{summ[s]['best']:.0f} %)"
                        for s in strategies)
    if "progress" not in summ:
        return f"**Measured.** {figures}."
    order = ("the ordering of Table 8.3 is reproduced with every step significant" if ordered_sig else
             "the means follow Table 8.3's order but not every step is significant" if ordered else
             "the means do not follow Table 8.3's order")
    level = ("and the progress estimators reach the thesis's 2/3" if target_met else
             f"{'but' if ordered else 'and'} the progress estimators stay below the thesis's 2/3 "
             f"({summ['progress']['mean']:.1f} % against "
             f"{TARGET_PROGRESS:.1f} %): this differs from the thesis, for the reasons the per-condition analysis "
             "below gives")
    return f"**Measured.** {figures}: {order}, {level}."


def _group_correct(rows: Sequence[dict[str, Any]], members: Sequence[int]) -> list[float]:
    """Per trial: the share of (robot, condition) pairs of the group that are correct."""
    return [float(np.asarray(r["correct"], dtype=float)[:, list(members)].mean()) for r in rows]


def _pooled(rows: Sequence[dict[str, Any]], key: str, members: Sequence[int]) -> np.ndarray:
    a = _arr(rows, key)[:, list(members)].ravel()
    return a[np.isfinite(a)]


def _observations(strategies: Sequence[str], main: dict[str, list[dict[str, Any]]],
                  per: dict[str, list[dict[str, Any]]]) -> list[str]:
    """Section 8.5.2's statements, each checked against the data (progress strategy unless said)."""
    if "progress" not in main or "heterogeneous" not in main:
        return []
    carry, intruder, find, _night, _trans = GROUPS.values()
    prog, het = main["progress"], main["heterogeneous"]
    out = ["#### Section 8.5.2's observations against the data", ""]
    c = stats.compare(_group_correct(het, carry), _group_correct(prog, carry))
    out.append(f"- *\"All condition-behavior pairs that involved carrying a puck converged quickly ... When the two "
               f"[estimators] are removed ... the performance declines\"*: carrying a puck away from home is correct "
               f"for {100 * c.mean_b:.0f} % of the (robot, condition) pairs with the progress estimators and "
               f"{100 * c.mean_a:.0f} % without ({c.text()}): "
               + ("reproduced." if c.significant and c.difference > 0 else "not reproduced."))
    t_find, t_carry = _pooled(prog, "settle_trials", find), _pooled(prog, "settle_trials", carry)
    m = stats.compare(t_carry, t_find, test="mannwhitney")

    def med(a: np.ndarray) -> float:
        return float(np.median(a)) if a.size else math.nan

    out.append(f"- *\"The set of conditions associated with finding pucks uniformly took longer to learn\"*: median "
               f"{_fmt(med(t_find), '.0f')} selections to a stable ordering for finding pucks (0000, 0010) against "
               f"{_fmt(med(t_carry), '.0f')} for carrying one ({m.text()}): "
               + ("reproduced." if m.significant and med(t_find) > med(t_carry) else "not reproduced."))
    changes = {name: float(np.mean([per["progress"][k]["changes"] for k in members]))
               for name, members in GROUPS.items()}
    most = max(changes, key=changes.get)
    out.append(f"- *\"Two of the conditions oscillated ... when the robot is not carrying a puck and encounters an "
               f"intruder\"*: the top-ranked behavior changed most often in \"{most}\" ({changes[most]:.1f} times "
               f"per robot and condition, against {min(changes.values()):.1f} for the steadiest group): "
               + ("reproduced." if most == list(GROUPS)[1] else "not reproduced."))
    times = np.array([c["time_s"] for c in per["progress"]])
    rare = per["progress"][0b1101]
    out.append(f"- *\"The onset of night-time while a robot is carrying a puck and avoiding another robot rarely "
               f"occurred\"* (1101): {rare['time_s']:.1f} s per robot against a median of {np.median(times):.1f} s "
               f"over the 16 conditions, correct for {100 * rare['correct']:.0f} % of the robots.")
    out.append("")
    return out


def _why(strategies: Sequence[str], per: dict[str, list[dict[str, Any]]], summ: dict[str, dict[str, Any]],
         target_met: bool) -> list[str]:
    """Data-driven reasons for the conditions the best strategy did not learn."""
    s = "progress" if "progress" in per else strategies[-1]
    cond = per[s]
    out = ["#### What limits the learned share (" + s + ")", ""]
    silent = [c for c in cond if math.isfinite(c["no_signal"]) and c["no_signal"] >= 0.5 and c["time_s"] >= 2.0]
    rare = [c for c in cond if c["time_s"] < 2.0]
    wrong = [c for c in cond if c["mode"] not in (c["optimal"], "tie") and c["correct"] < 0.5
             and c not in silent and c not in rare]
    if silent:
        out.append("- **No learning signal.** " + ", ".join(
            f"{c['condition']} ({100 * c['no_signal']:.0f} % of the robots, {c['time_s']:.0f} s each)" for c in silent)
            + ": these rows never received any reinforcement, so all four behaviors stay tied and the condition "
            "counts as wrong. In the learning core a change of a condition predicate is an event that ends the "
            "running behavior with the reinforcement due to *that* condition-behavior pair (thesis section 7.1.2); "
            "a pair like (at home, day, no puck → safe-wandering) is ended by leaving home, before any puck can "
            "reward it, and no estimator covers it.")
    if rare:
        out.append("- **Rare or transient.** " + ", ".join(
            f"{c['condition']} ({c['time_s']:.1f} s per robot)" for c in rare)
            + ": robots are in these conditions for a tick or two (a puck carried at home is dropped at once by "
            "the reflex, and with the arrival reading no behavior is selected for that tick), so few behaviors "
            "or none are ever tried there (section 8.5.2: rare conditions stay unlearned).")
    if wrong:
        text = "; ".join(f"{c['condition']}: Table 8.1 says {c['optimal']}, most robots learned {c['mode']} "
                         f"({100 * c['learned'][c['mode']]:.0f} %)" for c in wrong)
        why = []
        if any(int(c["condition"], 2) & 8 for c in wrong):
            why.append("with an intruder, R_I rewards whatever increases the distance first; section 8.5.2 reports "
                       "the same (\"homing and safe-wandering are often as effective as dispersion\")")
        if any(not int(c["condition"], 2) & 8 and int(c["condition"], 2) & 1 for c in wrong):
            why.append("at night without an intruder or a puck no estimator runs and only the wake-up event "
                       "reinforces, once per night and robot, so a few chance outcomes decide the ordering")
        reason = "; ".join(why)
        out.append(f"- **A different behavior wins.** {text}." + (f" {reason[:1].upper()}{reason[1:]}." if why else ""))
    ceiling = 100.0 * (16 - len(silent) - len(rare)) / 16
    out.append(f"- Counting the silent and the rare conditions as lost, at most {16 - len(silent) - len(rare)} of 16 "
               f"conditions remain to be learned: roughly a ceiling of {ceiling:.0f} % for this learning core in "
               f"this world, against the thesis's 2/3" + (" (met)." if target_met else "."))
    return out


def _departures(protocol: Protocol, qp: Any) -> list[str]:
    from nerd_herd_ros.learning import LearnerParams
    from nerd_herd_ros.params import build

    from .learning import learner_config

    # The reading the trials ran with: the protocol's learner overrides merged as the trials merge them.
    home_changes = build(LearnerParams, learner_config({**protocol.options, "strategy": "progress"})).home_changes
    if home_changes == "arrival":
        arrival = ("A carrying robot's arrival at home is not an event by itself: the drop reflex fires on the next "
                   "tick, and its reinforcement goes to the pair that carried the puck home (section 8.2: \"as "
                   "soon as a robot reaches the home region, it drops the puck\"; section 7.2.2's fortuitous "
                   "reward is credited to the behavior that was carrying). ")
    else:
        arrival = f"This run used `home_changes: {home_changes}` (see `nerd_herd_ros/learning/README.md`). "
    return [
        "### Departures from the thesis and choices where it is silent",
        "",
        "- Arena, home, pile, puck count, clock lengths and the intruder radius are this project's choices "
        "(the thesis gives none); they are options of the experiment (`--set arena=4.5` etc.).",
        "- The percent correct is read from the learners' tables (the quantity the thesis measured); every world "
        "measure (pucks, collisions, time near another robot, the accuracy of the robots' own condition "
        "estimates) comes from the simulator's ground truth.",
        "- Scoring is strict: a condition counts only if Table 8.1's behavior is the unique maximum of its row, "
        "so the all-equal initial table (Table 8.2) scores 0 %, and all 16 conditions count, including the four "
        "transient have-puck ∧ at-home ones.",
        f"- Q-learning (Appendix A) is a fair baseline, not a weakened one: one Q step per behavior (selection to "
        f"next event), β = {qp.learning_rate:g}, γ = {qp.discount:g}, Q₀ = {qp.initial_value:g}, impulse reward "
        f"{qp.reward:g} for a puck dropped at home, every behavior of a condition tried once first, then "
        f"ε-greedy with ε = {qp.epsilon:g} and random tie-breaking (`nerd_herd_ros/learning/config.py`).",
        "- The reinforcement magnitudes, estimator period and patience are the learning core's documented defaults "
        "(`nerd_herd_ros/learning/README.md`); this experiment does not tune them.",
        "- The learning core ends the running behavior on every change of a condition predicate (section 7.1.2) "
        "and credits the pair the behavior was selected in. " + arrival + "Reinforcement that arrives later "
        "(a puck found after leaving home, waking up at home after homing there at night) therefore never "
        "reaches the pair that led to it. The thesis's Table 8.4 shows ordered values in every row, including "
        "rows this reading cannot reinforce; the thesis does not say how. Alternatives are options for "
        "ablation, off by default and not part of this run, measured in `nerd_herd_ros/learning/README.md` "
        "(none raises the share): `--set 'learner={credit: run}'` delivers an event's reinforcement to every "
        "condition the running behavior has executed in during the last minute; `learner={home_changes: "
        "never}` and `learner={intruder_changes: never}` keep a behavior running across at-home? or "
        "near-intruder? changes; `learner={final_evaluation: true}` lets the estimators score the partial "
        "period an event cuts short; `--set 'behavior={conditions.intruder_hysteresis: 0.2}'` keeps "
        "near-intruder? from toggling while another robot hovers at the radius.",
        "- One clock drives night-time: the behavior layer's (set here to the learner's day and night lengths). The "
        "two layers' own defaults differ (behaviors 240 s / 60 s, learner 120 s / 30 s); the learner's clock "
        "parameters are not used when it runs behind the behavior layer.",
        "",
    ]


def timing_text(timing: dict[str, Any]) -> str:
    """The time the Figure 8-10 protocol took, for the section."""
    cpu = float(timing.get("main_cpu_s") or 0.0)
    if cpu <= 0:
        return ""
    return (f"**Time.** The {timing['main_trials']} trials at the Figure 8-10 group size took {cpu:.0f} CPU-seconds "
            f"({timing['main_ticks_per_cpu_s']:.0f} control ticks per CPU-second, simulator + behaviors + learner), "
            f"i.e. about {cpu / 2:.0f} s on two idle cores against the 300 s budget of issue 4.")
