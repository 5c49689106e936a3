"""Shared pieces of the chapter 5 experiments (flocking, foraging, docking) and of density and robustness.

Everything measured here comes from :meth:`Simulator.ground_truth`; the
controllers only ever see observations.  What the framework's :mod:`.stats`
does not have lives here too:

* worlds: :func:`sim_config` (a nested mapping with overrides merged in),
  :func:`noise_overrides` (the robustness sweep's radio / position / IR
  settings as a nested mapping), :func:`start` (simulator, controller and
  first observation of a seeded trial);
* ground-truth predicates: :func:`in_box`, :func:`components` (groups of
  robots linked by true distances below a threshold), :func:`pairwise`;
* :func:`trend` (Spearman's rank correlation, two-sided), :func:`holm`
  (Holm's step-down adjustment), :func:`summary` (plain dict for
  ``summary.json``), :func:`cell` (``mean ± sd (CI)`` table cells);
* small matplotlib (Agg) figure helpers.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from . import stats
from .common import column, own_rng, place, plt, select  # noqa: F401 (re-exported)
from .common import distances as pairwise  # noqa: F401 (re-exported)
from .common import group_count as components  # noqa: F401 (re-exported)
from .stats import cell_text as cell  # noqa: F401 (re-exported)
from .stats import finite, fmt, fmt_p, holm, trend  # noqa: F401 (re-exported)
from .stats import summary_dict as summary  # noqa: F401 (re-exported)

# ------------------------------------------------------------------------------------------------ worlds


def merge(base: Mapping[str, Any], extra: Mapping[str, Any] | None) -> dict[str, Any]:
    """Nested merge of two mappings (``extra`` wins; sub-mappings are merged, not replaced)."""
    out: dict[str, Any] = {k: (merge(v, {}) if isinstance(v, Mapping) else v) for k, v in base.items()}
    for key, value in (extra or {}).items():
        if isinstance(value, Mapping) and isinstance(out.get(key), Mapping):
            out[key] = merge(out[key], value)
        else:
            out[key] = merge(value, {}) if isinstance(value, Mapping) else value
    return out


#: Robustness sweep keys a trial config may carry -> (SimConfig section, field).
NOISE_KEYS: dict[str, tuple[str, str]] = {
    "radio_loss": ("radio", "loss"),
    "position_noise": ("radio", "position_noise"),
    "ir_noise": ("sensors", "ir_noise"),
}


def noise_overrides(config: Mapping[str, Any]) -> dict[str, Any]:
    """The SimConfig overrides of the robustness keys present (and not None) in ``config``."""
    out: dict[str, Any] = {}
    for key, (section, name) in NOISE_KEYS.items():
        value = config.get(key)
        if value is not None:
            out.setdefault(section, {})[name] = float(value)
    return out


def sim_config(data: Mapping[str, Any], config: Mapping[str, Any] | None = None) -> Any:
    """A validated :class:`SimConfig` from ``data`` with the robustness overrides of ``config``."""
    from nerd_herd_ros.params import build
    from nerd_herd_ros.sim.config import SimConfig

    return build(SimConfig, merge(data, noise_overrides(config or {})))


def start(task: str, cfg: Any, seed: int, params: Mapping[str, Any] | None = None,
          definition: str | None = None) -> tuple[Any, Any, Any]:
    """Simulator (reset with ``seed``), controller (rng from the ``controllers`` stream) and first observation."""
    from nerd_herd_ros import rng as rngmod
    from nerd_herd_ros.behaviors.controller import make_controller
    from nerd_herd_ros.sim.simulator import Simulator

    sim = Simulator(cfg)
    obs = sim.reset(int(seed))
    ctl = make_controller(task, cfg.robots.count, params=dict(params or {}),
                          rng=rngmod.streams(int(seed))["controllers"], definition=definition)
    return sim, ctl, obs


# ------------------------------------------------------------------------------------------------ measures


def in_box(xy: np.ndarray, box: Sequence[float]) -> np.ndarray:
    """``(n,)``: the points lie in the rectangle x0, y0, x1, y1 (inclusive)."""
    x0, y0, x1, y1 = box
    return (xy[:, 0] >= x0) & (xy[:, 0] <= x1) & (xy[:, 1] >= y0) & (xy[:, 1] <= y1)


def streaks(flags: Sequence[bool], dt: float) -> list[float]:
    """Durations (s) of the runs of consecutive True in ``flags`` sampled every ``dt``."""
    out, run = [], 0
    for f in flags:
        if f:
            run += 1
        elif run:
            out.append(run * dt)
            run = 0
    if run:
        out.append(run * dt)
    return out


# ------------------------------------------------------------------------------------------------ statistics


def trend_text(t: Mapping[str, Any]) -> str:
    sig = "significant" if t["significant"] else "not significant"
    return f"Spearman ρ = {fmt(t['rho'], '+.2f')}, p = {fmt_p(t['p_value'])} (n {t['n']}), {sig} at α = 0.05"


def proportion_ci(k: int, n: int, z: float = 1.959964) -> tuple[float, float]:
    """Wilson score 95 % interval of a proportion ``k / n``."""
    if n <= 0:
        return (math.nan, math.nan)
    p = k / n
    den = 1 + z * z / n
    mid = (p + z * z / (2 * n)) / den
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / den
    return (max(0.0, mid - half), min(1.0, mid + half))


def fisher(k1: int, n1: int, k2: int, n2: int, alpha: float = stats.ALPHA) -> dict[str, Any]:
    """Fisher's exact test (two-sided) that two success proportions differ."""
    from scipy import stats as st

    if min(n1, n2) <= 0:
        return {"test": "fisher", "p_value": math.nan, "significant": False}
    p = float(st.fisher_exact([[k1, n1 - k1], [k2, n2 - k2]]).pvalue)
    return {"test": "fisher", "p_value": p, "significant": bool(p < alpha)}


# ------------------------------------------------------------------------------------------------ figures


def errorbars(ax: Any, xs: Sequence[float], samples: Sequence[Sequence[float]], label: str, **style: Any) -> None:
    """Means with 95 % CI error bars at ``xs`` (``samples[k]`` are the values at ``xs[k]``)."""
    m, lo, hi, keep = [], [], [], []
    for x, vals in zip(xs, samples, strict=True):
        s = stats.summarize(finite(vals))
        if s.n == 0:
            continue
        keep.append(x)
        m.append(s.mean)
        lo.append(s.mean - (s.ci_low if s.n > 1 else s.mean))
        hi.append((s.ci_high if s.n > 1 else s.mean) - s.mean)
    if keep:
        ax.errorbar(keep, m, yerr=[lo, hi], capsize=3, marker="o", ms=4, lw=1.2, label=label, **style)


def save(fig: Any, path: Any) -> None:
    fig.tight_layout()
    fig.savefig(path)
    plt().close(fig)
