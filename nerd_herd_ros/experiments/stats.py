"""Statistics helpers for the experiments: summaries with confidence intervals and significance tests.

Issue 6 asks for "mean, standard deviation and a confidence interval per
point; a difference called significant only with a test that says so".

* :func:`summarize` -- n, mean, sample standard deviation (ddof 1), the
  95 % confidence interval of the mean from the t distribution, min, max.
* :func:`compare` -- Welch's unequal-variance t-test (default) or the
  Mann-Whitney U test, two-sided, at ``alpha`` (0.05): ``significant`` is
  ``True`` only when the test's p-value is below ``alpha``.

Samples may contain ``nan`` (e.g. "no visited condition"); they are dropped
and the remaining count is reported.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np
from scipy import stats as _st

ALPHA = 0.05


def _clean(values: Iterable[float]) -> np.ndarray:
    arr = np.asarray(list(values) if not isinstance(values, np.ndarray) else values, dtype=np.float64).ravel()
    return arr[np.isfinite(arr)]


def mean(values: Iterable[float]) -> float:
    """Mean of the finite values (``nan`` if there are none)."""
    a = _clean(values)
    return float(a.mean()) if a.size else math.nan


def std(values: Iterable[float]) -> float:
    """Sample standard deviation (ddof 1) of the finite values (``nan`` for fewer than two)."""
    a = _clean(values)
    return float(a.std(ddof=1)) if a.size >= 2 else math.nan


def ci95(values: Iterable[float], confidence: float = 0.95) -> tuple[float, float]:
    """Confidence interval of the mean, ``mean ± t_{(1+c)/2, n-1} · s / √n`` (``nan`` for n < 2).

    A sample with zero spread gives the degenerate interval ``(mean, mean)``; a single value gives no
    interval at all (not the zero-width ``(value, value)``, which would claim certainty).
    """
    a = _clean(values)
    if a.size < 2:
        return (math.nan, math.nan)
    m = float(a.mean())
    s = float(a.std(ddof=1))
    half = float(_st.t.ppf(0.5 + confidence / 2.0, a.size - 1)) * s / math.sqrt(a.size)
    return (m - half, m + half)


@dataclass
class Summary:
    """Spread of one sample."""

    n: int
    mean: float
    std: float
    ci_low: float
    ci_high: float
    min: float
    max: float

    def as_dict(self) -> dict[str, float]:
        return asdict(self)

    def text(self, fmt: str = ".1f", unit: str = "") -> str:
        """``"62.3 % ± 8.1 (95 % CI 58.5-66.1, n 20)"``-style text."""
        if self.n == 0:
            return "no data"
        u = f" {unit}" if unit else ""
        if self.n < 2:
            return f"{self.mean:{fmt}}{u} (n 1)"
        return (f"{self.mean:{fmt}}{u} ± {self.std:{fmt}} (95 % CI {self.ci_low:{fmt}}–{self.ci_high:{fmt}}, "
                f"n {self.n})")


def summarize(values: Iterable[float]) -> Summary:
    """n, mean, std, 95 % CI, min and max of the finite values."""
    a = _clean(values)
    if a.size == 0:
        nan = math.nan
        return Summary(0, nan, nan, nan, nan, nan, nan)
    lo, hi = ci95(a)
    return Summary(int(a.size), float(a.mean()), std(a), lo, hi, float(a.min()), float(a.max()))


@dataclass
class Comparison:
    """A two-sided test of ``a`` against ``b``."""

    test: str  #: "welch" or "mannwhitney"
    n_a: int
    n_b: int
    mean_a: float
    mean_b: float
    difference: float  #: mean_b - mean_a
    statistic: float
    p_value: float
    alpha: float
    significant: bool

    def as_dict(self) -> dict[str, float | str | bool]:
        return asdict(self)

    def text(self) -> str:
        name = {"welch": "Welch t-test", "paired": "paired t-test"}.get(self.test, "Mann-Whitney U")
        verdict = "significant" if self.significant else "not significant"
        if not math.isfinite(self.p_value):
            p = "p n/a"
        else:
            p = f"p = {self.p_value:.2g}" if self.p_value >= 1e-4 else "p < 1e-4"
        return f"{name} {p}, {verdict} at α = {self.alpha:g}"


def compare(a: Iterable[float], b: Iterable[float], test: str = "welch", alpha: float = ALPHA) -> Comparison:
    """Two-sided test of whether samples ``a`` and ``b`` differ.

    ``test`` is ``"welch"`` (Welch's t-test, scipy ``ttest_ind(equal_var=False)``)
    or ``"mannwhitney"`` (scipy ``mannwhitneyu``, two-sided).  With fewer than
    two values on a side, or two constant samples (t undefined), the p-value is
    ``nan`` -- or 0 for two constant samples that differ -- and the difference
    is called significant only when ``p < alpha``.
    """
    x, y = _clean(a), _clean(b)
    ma = float(x.mean()) if x.size else math.nan
    mb = float(y.mean()) if y.size else math.nan
    stat, p = math.nan, math.nan
    if x.size >= 2 and y.size >= 2:
        if test == "welch":
            if np.ptp(x) == 0 and np.ptp(y) == 0:
                p = 1.0 if ma == mb else 0.0  # no spread at all: the samples are equal or certainly differ
            else:
                r = _st.ttest_ind(x, y, equal_var=False)
                stat, p = float(r.statistic), float(r.pvalue)
        elif test == "mannwhitney":
            if np.ptp(np.concatenate([x, y])) == 0:
                p = 1.0
            else:
                r = _st.mannwhitneyu(x, y, alternative="two-sided")
                stat, p = float(r.statistic), float(r.pvalue)
        else:
            raise ValueError(f"unknown test {test!r} (known: welch, mannwhitney)")
    elif test not in ("welch", "mannwhitney"):
        raise ValueError(f"unknown test {test!r} (known: welch, mannwhitney)")
    significant = bool(math.isfinite(p) and p < alpha)
    return Comparison(test, int(x.size), int(y.size), ma, mb, mb - ma, stat, p, alpha, significant)


def paired(a: Sequence[float], b: Sequence[float], alpha: float = ALPHA) -> Comparison:
    """Two-sided paired t-test of ``b`` against ``a`` (same length; pairs with a non-finite value are dropped).

    A constant difference gives ``p`` 1 when it is zero and 0 otherwise (t undefined).
    """
    x, y = np.asarray(a, dtype=np.float64), np.asarray(b, dtype=np.float64)
    if x.shape != y.shape or x.ndim != 1:
        raise ValueError(f"paired samples must be two 1-D arrays of one length, got {x.shape} and {y.shape}")
    keep = np.isfinite(x) & np.isfinite(y)
    x, y = x[keep], y[keep]
    ma = float(x.mean()) if x.size else math.nan
    mb = float(y.mean()) if y.size else math.nan
    stat, p = math.nan, math.nan
    if x.size >= 2:
        d = y - x
        if np.ptp(d) == 0:
            p = 1.0 if d[0] == 0 else 0.0
        else:
            r = _st.ttest_rel(y, x)
            stat, p = float(r.statistic), float(r.pvalue)
    return Comparison("paired", int(x.size), int(y.size), ma, mb, mb - ma, stat, p, alpha,
                      bool(math.isfinite(p) and p < alpha))


def finite(values: Iterable[Any]) -> list[float]:
    """The finite values as floats (``None``, ``nan`` and infinities dropped)."""
    out = []
    for v in values:
        if v is None:
            continue
        f = float(v)
        if math.isfinite(f):
            out.append(f)
    return out


def summary_dict(values: Iterable[Any]) -> dict[str, Any]:
    """n, mean, std, 95 % CI, min and max of the finite values (plain dict for summary.json)."""
    s = summarize(finite(values))
    return {"n": s.n, "mean": s.mean, "std": s.std, "ci95": [s.ci_low, s.ci_high], "min": s.min, "max": s.max}


def holm(pvalues: Sequence[float]) -> list[float]:
    """Holm's step-down adjusted p-values (family-wise error rate); ``nan`` stays ``nan``."""
    p = np.asarray(pvalues, dtype=float)
    out = np.full(p.shape, np.nan)
    ok = np.flatnonzero(np.isfinite(p))
    if ok.size == 0:
        return out.tolist()
    order = ok[np.argsort(p[ok])]
    m = ok.size
    running = 0.0
    for rank, idx in enumerate(order):
        running = max(running, min(1.0, (m - rank) * p[idx]))
        out[idx] = running
    return out.tolist()


def trend(x: Sequence[float], y: Sequence[float], alpha: float = ALPHA) -> dict[str, Any]:
    """Spearman's rank correlation of ``y`` with ``x``, two-sided (does ``y`` change with ``x``?)."""
    xa = np.asarray(x, dtype=float)
    ya = np.asarray(y, dtype=float)
    ok = np.isfinite(xa) & np.isfinite(ya)
    if ok.sum() < 3 or np.ptp(xa[ok]) == 0 or np.ptp(ya[ok]) == 0:
        return {"test": "spearman", "rho": math.nan, "p_value": math.nan, "significant": False, "n": int(ok.sum())}
    r = _st.spearmanr(xa[ok], ya[ok])
    p = float(r.pvalue)
    return {"test": "spearman", "rho": float(r.statistic), "p_value": p, "significant": bool(p < alpha),
            "n": int(ok.sum())}


def fmt(x: Any, spec: str = ".1f") -> str:
    """A number, or an en dash for missing / non-finite."""
    if x is None:
        return "–"
    try:
        f = float(x)
    except (TypeError, ValueError):
        return str(x)
    return format(f, spec) if math.isfinite(f) else "–"


def fmt_p(p: Any) -> str:
    """A p-value for a table: two significant digits, ``< 1e-4``, or ``n/a``."""
    if p is None or not math.isfinite(float(p)):
        return "n/a"
    return "< 1e-4" if p < 1e-4 else f"{p:.2g}"


def cell_text(values: Iterable[Any], spec: str = ".1f") -> str:
    """``mean ± sd (lo–hi)`` of the finite values for a markdown table cell (95 % CI of the mean)."""
    s = summarize(finite(values))
    if s.n == 0:
        return "–"
    if s.n < 2:
        return f"{s.mean:{spec}} (n 1)"
    return f"{s.mean:{spec}} ± {s.std:{spec}} ({s.ci_low:{spec}}–{s.ci_high:{spec}})"
