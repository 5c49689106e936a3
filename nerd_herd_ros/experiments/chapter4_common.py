"""Shared pieces of the chapter 4 experiments (following, dispersion, aggregation, homing).

Everything here measures the world from :meth:`Simulator.ground_truth`; the
controllers only ever see observations.

* worlds: :func:`world` (a :class:`SimConfig` without pucks), :func:`place`
  (given initial poses via :meth:`Simulator.place_robot`), :func:`own_rng`
  (the experiment's own placement draws, apart from the simulator's streams);
* the packed configurations of Figure 4-20 (:func:`hex_cluster`) and random
  starts clear of a region (:func:`sample_starts`);
* :class:`Odometer`: true path length and true moving time per robot, the
  basis of "moves per agent" (see :data:`MOVES_DOC`);
* state predicates on true positions: :func:`dispersed`, :func:`few_groups`,
  :func:`single_aggregate`, :func:`group_count`;
* :func:`run_controller`: step a controller until a ground-truth termination
  condition holds (checked every tick, from t = 0) or the cap;
* statistics the framework's :mod:`.stats` does not have: Holm's step-down
  adjustment (:func:`holm`), the Kruskal-Wallis test over several samples
  (:func:`kruskal`), Spearman's trend test (:func:`trend`), a log-rank test on
  right-censored durations (:func:`logrank`) and a bootstrap CI of a ratio of
  means (:func:`ratio_ci`);
* small matplotlib (Agg) figure and markdown helpers.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterable, Mapping, Sequence
from typing import Any

import numpy as np

from nerd_herd_ros.params import ConfigError

from . import stats
from .common import column, distances, group_count, own_rng, place, plt, select  # noqa: F401 (re-exported)
from .stats import cell_text, fmt, fmt_p, holm, trend  # noqa: F401 (re-exported)
from .stats import summary_dict as summary  # noqa: F401 (re-exported)

#: How "moves per agent" is measured (thesis Figures 4-18, 4-19, 4-21 count moves in the discrete
#: Interaction Modeler; the simulator here is continuous).
MOVES_DOC = (
    "*Moves per agent* is the true path length a robot travelled until the termination condition held, in "
    "robot lengths (one move = travelling one 0.30 m body length; ground-truth positions every 0.1 s tick, "
    "being pushed counts), averaged over the robots of the trial. The thesis's Interaction Modeler moved agents "
    "in discrete steps; in this continuous simulator a body length is the nearest analogue of one step. Also "
    "reported: the time to the termination condition and the true *active time* per agent (seconds in which "
    "the robot translated more than 2 mm or turned more than 0.01 rad in a tick)."
)

_EPS_XY = 0.002  # m per tick: a robot translating less than this did not move
_EPS_TH = 0.01  # rad per tick


# ------------------------------------------------------------------------------------------------ worlds


def world(side: float, n: int, start: str = "random", **sections: Mapping[str, Any]) -> Any:
    """A square ``side`` m world with ``n`` robots and no pucks (nested overrides per section, e.g. ``arena=``)."""
    from nerd_herd_ros.params import build
    from nerd_herd_ros.sim.config import SimConfig

    data: dict[str, Any] = {
        "arena": {"width": float(side), "height": float(side)},
        "robots": {"count": int(n), "start": start},
        "pucks": {"count": 0},
    }
    for key, value in sections.items():
        data[key] = {**data.get(key, {}), **dict(value)}
    return build(SimConfig, data)


def hex_cluster(n: int, spacing: float) -> np.ndarray:
    """The ``n`` points of a hexagonal lattice nearest its most compact centre, centred on 0 ``(n, 2)``.

    The maximally packed configurations of Figure 4-20: discs of diameter
    ``spacing`` in the densest packing, the group as round as the lattice
    allows.  Three centres are tried (a lattice point, an edge midpoint, a
    triangle's centroid) and the one with the least second moment kept.
    """
    if n <= 0:
        return np.zeros((0, 2))
    k = int(math.ceil(math.sqrt(n))) + 3
    i, j = np.meshgrid(np.arange(-k, k + 1), np.arange(-k, k + 1))
    pts = np.column_stack([(i + 0.5 * j).ravel(), (j * math.sqrt(3) / 2).ravel()])
    best: np.ndarray | None = None
    best_m = math.inf
    for c in ((0.0, 0.0), (0.5, 0.0), (0.5, math.sqrt(3) / 6)):
        rel = pts - np.asarray(c)
        d = np.round(np.hypot(rel[:, 0], rel[:, 1]), 9)
        ang = np.round(np.arctan2(rel[:, 1], rel[:, 0]), 9)
        order = np.lexsort((ang, d))[:n]
        sel = pts[order]
        sel = sel - sel.mean(axis=0)
        m = float((sel ** 2).sum())
        if m < best_m - 1e-9:
            best, best_m = sel, m
    assert best is not None
    return best * float(spacing)


def sample_starts(rng: np.random.Generator, n: int, arena: float, clearance: float, wall: float,
                  exclude: Sequence[float] | None = None, exclude_margin: float = 0.0) -> np.ndarray:
    """Random poses ``(n, 3)``: centres ``clearance`` apart, ``wall`` from the walls, outside ``exclude``.

    ``exclude`` is a rectangle x0, y0, x1, y1 (e.g. the home region) that no
    centre may lie within ``exclude_margin`` of.
    """
    out = np.empty((n, 3))
    placed = 0
    tries = 0
    while placed < n:
        tries += 1
        if tries > 20000 * max(n, 1):
            raise ConfigError(f"cannot place {n} robots {clearance} m apart, {wall} m from the walls, in a "
                              f"{arena} m arena" + (f" outside the excluded region (margin {exclude_margin} m)"
                                                    if exclude is not None else ""))
        x, y = rng.uniform(wall, arena - wall, size=2)
        if exclude is not None:
            x0, y0, x1, y1 = exclude
            dx = max(x0 - x, 0.0, x - x1)
            dy = max(y0 - y, 0.0, y - y1)
            if math.hypot(dx, dy) < exclude_margin:
                continue
        if placed and np.min(np.hypot(out[:placed, 0] - x, out[:placed, 1] - y)) < clearance:
            continue
        out[placed] = (x, y, rng.uniform(-math.pi, math.pi))
        placed += 1
    return out


# ------------------------------------------------------------------------------------------------ measures


class Odometer:
    """True path length (m) and true moving time (s) per robot from consecutive ground-truth poses."""

    def __init__(self, poses: np.ndarray) -> None:
        self.last = np.asarray(poses, dtype=float).copy()
        n = self.last.shape[0]
        self.path = np.zeros(n)
        self.active = np.zeros(n)

    def update(self, poses: np.ndarray, dt: float, rows: np.ndarray | None = None) -> np.ndarray:
        """Fold in the next poses; returns this tick's translation per robot."""
        poses = np.asarray(poses, dtype=float)
        step = np.hypot(poses[:, 0] - self.last[:, 0], poses[:, 1] - self.last[:, 1])
        turn = np.abs((poses[:, 2] - self.last[:, 2] + math.pi) % (2 * math.pi) - math.pi)
        if rows is not None:
            step = np.where(rows, step, 0.0)
            turn = np.where(rows, turn, 0.0)
        self.path += step
        self.active += dt * ((step > _EPS_XY) | (turn > _EPS_TH))
        self.last = poses.copy()
        return step


def dispersed(xy: np.ndarray, delta: float) -> bool:
    """Section 4.3: every pair farther apart than δ_disperse."""
    return xy.shape[0] < 2 or bool(distances(xy).min() > delta)


def few_groups(xy: np.ndarray, delta: float) -> bool:
    """The easier aggregation termination: every robot's nearest neighbour within δ_aggregate.

    "One or more groups in which all agents are within a fixed distance from
    their neighbors" (section 4.4.4), i.e. nobody is left alone; this is the
    state in which Algorithm 4.7 stops every robot.
    """
    return xy.shape[0] < 2 or bool(distances(xy).min(axis=1).max() < delta)


def single_aggregate(xy: np.ndarray, delta: float) -> bool:
    """The harder aggregation termination: one group containing all robots (links below δ_aggregate)."""
    return group_count(xy, delta) <= 1


def run_controller(sim: Any, ctl: Any, obs: Any, ticks: int, done: Callable[[Any], bool],
                   on_tick: Callable[[Any, Odometer], None] | None = None) -> tuple[float | None, Odometer, Any]:
    """Step ``ctl`` in ``sim`` until ``done(ground_truth)`` holds (checked from t = 0) or ``ticks`` ticks.

    Returns the simulated time at which ``done`` first held (``None``: not
    within the cap), the odometer (true path and active time up to then) and
    the last ground truth.  ``on_tick(gt, odometer)`` sees every tick (after the odometer's update).
    """
    gt = sim.ground_truth()
    odo = Odometer(gt.poses)
    if done(gt):
        return float(gt.t), odo, gt
    dt = float(sim.dt)
    for _ in range(int(ticks)):
        cmd = ctl.step(obs)
        obs = sim.step(cmd)
        gt = sim.ground_truth()
        odo.update(gt.poses, dt)
        if on_tick is not None:
            on_tick(gt, odo)
        if done(gt):
            return float(gt.t), odo, gt
    return None, odo, gt


# ------------------------------------------------------------------------------------------------ statistics


def text(values: Iterable[float], spec: str = ".1f", unit: str = "") -> str:
    return stats.summarize(list(values)).text(spec, unit)


def kruskal(samples: Sequence[Iterable[float]], alpha: float = stats.ALPHA) -> dict[str, Any]:
    """Kruskal-Wallis H test that several samples come from one distribution (two-sided)."""
    from scipy import stats as st

    clean = [np.asarray([v for v in s if v is not None and math.isfinite(v)], dtype=float) for s in samples]
    clean = [c for c in clean if c.size]
    if len(clean) < 2 or sum(c.size for c in clean) <= len(clean):
        return {"test": "kruskal", "statistic": math.nan, "p_value": math.nan, "significant": False}
    if np.ptp(np.concatenate(clean)) == 0:
        return {"test": "kruskal", "statistic": 0.0, "p_value": 1.0, "significant": False}
    r = st.kruskal(*clean)
    p = float(r.pvalue)
    return {"test": "kruskal", "statistic": float(r.statistic), "p_value": p, "significant": bool(p < alpha)}


def logrank(a: Sequence[float], a_censored: Sequence[bool], b: Sequence[float], b_censored: Sequence[bool],
            alpha: float = stats.ALPHA) -> dict[str, Any]:
    """Log-rank test of two samples of durations, some right-censored (the trial ended first)."""
    from scipy import stats as st

    def data(v: Sequence[float], c: Sequence[bool]) -> Any:
        v = np.asarray(v, dtype=float)
        c = np.asarray(c, dtype=bool)
        return st.CensoredData(uncensored=v[~c], right=v[c])

    if len(a) < 2 or len(b) < 2:
        return {"test": "logrank", "statistic": math.nan, "p_value": math.nan, "significant": False}
    if all(a_censored) and all(b_censored):
        return {"test": "logrank", "statistic": 0.0, "p_value": 1.0, "significant": False}
    r = st.logrank(data(a, a_censored), data(b, b_censored))
    p = float(r.pvalue)
    return {"test": "logrank", "statistic": float(r.statistic), "p_value": p, "significant": bool(p < alpha)}


def ratio_ci(num: Sequence[float], den: Sequence[float], seed: int = 0, draws: int = 2000) -> dict[str, float]:
    """Ratio of means ``mean(num) / mean(den)`` with a percentile-bootstrap 95 % CI (fixed seed).

    With fewer than two values on a side there is no interval (``nan``): resampling one value would
    give a zero-width one.
    """
    a = np.asarray([v for v in num if math.isfinite(v)], dtype=float)
    b = np.asarray([v for v in den if math.isfinite(v)], dtype=float)
    if a.size == 0 or b.size == 0 or b.mean() <= 0:
        return {"ratio": math.nan, "ci_low": math.nan, "ci_high": math.nan}
    if a.size < 2 or b.size < 2:
        return {"ratio": float(a.mean() / b.mean()), "ci_low": math.nan, "ci_high": math.nan}
    g = np.random.default_rng(seed)
    ra = a[g.integers(0, a.size, size=(draws, a.size))].mean(axis=1)
    rb = b[g.integers(0, b.size, size=(draws, b.size))].mean(axis=1)
    with np.errstate(divide="ignore", invalid="ignore"):
        r = ra / rb
    r = r[np.isfinite(r)]
    lo, hi = (np.percentile(r, [2.5, 97.5]) if r.size else (math.nan, math.nan))
    return {"ratio": float(a.mean() / b.mean()), "ci_low": float(lo), "ci_high": float(hi)}


def capped(values: Iterable[float], cap: float) -> list[float]:
    """Times with "not reached" (nan) counted at the cap (a lower bound of the true time)."""
    return [float(cap) if not math.isfinite(v) else float(v) for v in values]


def sizes_up_to(sizes: Sequence[int], robots: int) -> list[int]:
    """The group sizes of the protocol: those of ``sizes`` not above ``robots`` (``--robots`` caps them)."""
    out = sorted({int(s) for s in sizes if 1 <= int(s) <= int(robots)})
    if not out:
        raise ValueError(f"no group size of {list(sizes)} is at most --robots {robots}")
    return out


# ------------------------------------------------------------------------------------------------ figures


def lines_figure(path: Any, xs: Sequence[float], series: Mapping[str, Sequence[Sequence[float]]], xlabel: str,
                 ylabel: str, title: str, styles: Mapping[str, Mapping[str, Any]] | None = None,
                 logy: bool = False) -> None:
    """Means with 95 % CI error bars per x for each named series (``series[label][k]`` = samples at ``xs[k]``)."""
    pyplot = plt()
    fig, ax = pyplot.subplots(figsize=(5.2, 3.5), dpi=100)
    for label, samples in series.items():
        m, lo, hi = [], [], []
        for s in samples:
            summ = stats.summarize(list(s))
            m.append(summ.mean)
            lo.append(summ.mean - summ.ci_low if summ.n >= 2 else 0.0)
            hi.append(summ.ci_high - summ.mean if summ.n >= 2 else 0.0)
        style = dict((styles or {}).get(label, {}))
        ax.errorbar(xs, m, yerr=[np.nan_to_num(lo), np.nan_to_num(hi)], capsize=3, lw=1.2, ms=5, label=label,
                    **style)
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    if logy:
        ax.set_yscale("log")
    ax.set_xticks(list(xs))
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7)
    ax.set_title(title, fontsize=9)
    fig.tight_layout()
    fig.savefig(path)
    pyplot.close(fig)


def md_table(header: Sequence[str], rows: Iterable[Sequence[Any]]) -> str:
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    for r in rows:
        lines.append("| " + " | ".join(str(c) for c in r) + " |")
    return "\n".join(lines)
