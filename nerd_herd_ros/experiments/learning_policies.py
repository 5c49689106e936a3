"""Section 8.4's test of the desired policy: Table 8.1 and alternatives run as fixed policies.

"The performance of the desired policy was tested independently and compared
to alternative solutions in order to establish its superiority relative to the
imposed evaluation criteria" (section 8.4).  With ``--set 'policies=[...]'``
the learning experiment adds one cell whose trials run, on the trial's world
(same seed, same start), each named policy in turn: the ``learned`` task with
the behavior for each condition fixed, no learner.  The criterion is foraging's
(pucks delivered home, ground truth), and the alternatives are the choices the
learners make instead of Table 8.1's, so the comparison says whether this
world rewards the thesis's policy at all.

Every alternative changes Table 8.1 in one group of rows (:data:`POLICIES`).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np

from . import stats

_S, _H, _D, _R = range(4)  # safe-wandering, homing, dispersion, resting (Tables 8.1, 8.2, 8.4)
_I, _P, _A, _N = 8, 4, 2, 1  # near-intruder?, have-puck?, at-home?, night-time? (condition bits)


def _table_8_1(c: int, best: int) -> int:
    return best


def _disperse(c: int, best: int) -> int:
    return _D if c & _I and not c & _P else best


def _wander_carrying(c: int, best: int) -> int:
    return _S if c & _P and not c & _A else best


def _no_night_homing(c: int, best: int) -> int:
    return _S if (c & ~_I) == _N else best


def _no_resting(c: int, best: int) -> int:
    return _H if best == _R else best


#: name -> (what it changes, rule (condition, Table 8.1's behavior) -> behavior)
POLICIES: dict[str, tuple[str, Callable[[int, int], int]]] = {
    "table_8_1": ("Table 8.1 itself", _table_8_1),
    "disperse_near_intruder": ("dispersion in every near-intruder row without a puck (1000, 1001, 1011; "
                               "1010 has it already): what R_I rewards", _disperse),
    "wander_when_carrying": ("safe-wandering instead of homing while carrying a puck away from home "
                             "(0100, 0101, 1100, 1101)", _wander_carrying),
    "no_night_homing": ("safe-wandering instead of homing at night away from home (0001)", _no_night_homing),
    "no_resting": ("homing instead of resting at home at night (0011, 0111, 1011, 1111)", _no_resting),
}


def policy_table(name: str) -> np.ndarray:
    """``(16,)`` behavior index per condition of the named policy."""
    from nerd_herd_ros.learning.policy import OPTIMAL_POLICY

    try:
        rule = POLICIES[name][1]
    except KeyError:
        raise ValueError(f"unknown policy {name!r} (known: {', '.join(POLICIES)})") from None
    return np.array([rule(c, int(OPTIMAL_POLICY[c])) for c in range(16)], dtype=np.int64)


def check_names(names: Sequence[Any]) -> list[str]:
    """The option ``policies`` checked: known names, no repeats (ValueError otherwise)."""
    out: list[str] = []
    for name in names:
        if not isinstance(name, str):
            raise ValueError(f"option policies: expected policy names, got {name!r} (known: {', '.join(POLICIES)})")
        policy_table(name)
        if name in out:
            raise ValueError(f"option policies: {name!r} is listed twice")
        out.append(name)
    return out


def run_policy(sim: Any, ctl: Any, obs: Any, table: np.ndarray, ticks: int, sample_every: int,
               home: float, margin: float, radius: float) -> dict[str, Any]:
    """Run ``ticks`` control ticks with the behavior fixed per condition; ground-truth metrics."""
    from nerd_herd_ros.behaviors.events import WOKE_AWAY, WOKE_HOME

    from .learning import true_conditions

    n = ctl.n
    near = samples = woke = woke_home = 0
    for k in range(ticks):
        cmd = ctl.step(obs)
        c = ctl.learning_condition
        ctl.select(table[c])
        ev = ctl.events
        waking = ev[:, WOKE_HOME] | ev[:, WOKE_AWAY]
        if k % sample_every == 0 or waking.any():
            truth = true_conditions(sim.ground_truth(), ctl.state.night, home, margin, radius)
            if k % sample_every == 0:
                near += int((truth >= 8).sum())
                samples += n
            woke += int(waking.sum())
            woke_home += int((waking & ((truth & 2) != 0)).sum())
        obs = sim.step(cmd)
    gt = sim.ground_truth()
    return {
        "delivered": int(gt.delivered.sum()),
        "grasps": int(gt.grasps.sum()),
        "near_intruder_share": near / max(samples, 1),
        "woke_at_home_share": woke_home / woke if woke else math.nan,
    }


def policies_text(rows: Sequence[dict[str, Any]], learned: dict[str, list[dict[str, Any]]],
                  labels: dict[str, str]) -> tuple[dict[str, Any], list[str]]:
    """Headline figures and markdown for the fixed-policy cell (``rows``), against the learners' deliveries."""
    names = [p for p in POLICIES if rows and f"{p}_delivered" in rows[0]]
    if not names:
        return {}, []
    base = np.array([r["table_8_1_delivered"] for r in rows], dtype=float) if "table_8_1" in names else None
    head: dict[str, Any] = {"trials": len(rows)}
    out = [
        "### Table 8.1 as a fixed policy (section 8.4)",
        "",
        "Section 8.4: the desired policy \"was tested independently and compared to alternative solutions\". "
        f"Each of {len(rows)} trials runs every policy below on its own world (same seed, same start) with the "
        "behavior fixed per condition and no learner; pucks delivered and the rest are ground truth. Differences "
        "to Table 8.1 are paired over the trials (paired t-test).",
        "",
        "| policy | changes | pucks delivered | vs Table 8.1 | woke up at home | truly near another robot |",
        "|---|---|---|---|---|---|",
    ]
    for p in names:
        d = np.array([r[f"{p}_delivered"] for r in rows], dtype=float)
        s = stats.summarize(d)
        vs = "–"
        entry: dict[str, Any] = {"delivered": s.as_dict()}
        if base is not None and p != "table_8_1" and len(d) >= 2:
            cmp = stats.paired(base, d)
            entry["difference"] = cmp.difference
            entry["paired_p"] = cmp.p_value
            vs = f"{cmp.difference:+.1f} (p {stats.fmt_p(cmp.p_value)})"
        woke = stats.mean([r[f"{p}_woke_at_home_share"] for r in rows])
        near = stats.mean([r[f"{p}_near_intruder_share"] for r in rows])
        entry.update(woke_at_home_share=woke, near_intruder_share=near)
        head[p] = entry
        out.append(f"| `{p}` | {POLICIES[p][0]} | {s.mean:.1f} ± {stats.fmt(s.std)} | {vs} | "
                   f"{stats.fmt(100 * woke, '.0f')} % | {stats.fmt(100 * near, '.0f')} % |")
    if learned and base is not None:
        out += ["", "The learners of the main comparison (other seeds; Welch t-test against Table 8.1 fixed):", ""]
        for s_name, srows in learned.items():
            cmp = stats.compare(base, [r["delivered"] for r in srows])
            head.setdefault("learners", {})[s_name] = {"delivered": cmp.mean_b, "p": cmp.p_value}
            out.append(f"- {labels.get(s_name, s_name)}: {cmp.mean_b:.1f} pucks delivered per trial "
                       f"({cmp.text()}).")
    return head, out


__all__ = ["POLICIES", "check_names", "policies_text", "policy_table", "run_policy"]
