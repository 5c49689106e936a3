"""Statistics helpers of the experiment runner: summaries, confidence intervals, significance tests."""

from __future__ import annotations

import math

import numpy as np
import pytest

from nerd_herd_ros.experiments import stats


def test_ci95_of_a_known_sample() -> None:
    # mean 3, s = sqrt(2.5), t(0.975, 4) = 2.7764451 -> half-width 1.96324
    lo, hi = stats.ci95([1, 2, 3, 4, 5])
    assert lo == pytest.approx(3 - 1.963243, abs=1e-5)
    assert hi == pytest.approx(3 + 1.963243, abs=1e-5)


def test_summarize_mean_std_min_max_and_nan_dropping() -> None:
    s = stats.summarize([2.0, 4.0, float("nan"), 6.0])
    assert s.n == 3
    assert s.mean == pytest.approx(4.0)
    assert s.std == pytest.approx(2.0)
    assert (s.min, s.max) == (2.0, 6.0)
    assert s.ci_low < s.mean < s.ci_high
    assert "n 3" in s.text()


def test_degenerate_samples() -> None:
    assert stats.summarize([]).n == 0
    assert math.isnan(stats.mean([]))
    one = stats.summarize([7.0])
    assert one.mean == 7.0 and math.isnan(one.std) and math.isnan(one.ci_low) and math.isnan(one.ci_high)
    assert one.text() == "7.0 (n 1)" and all(math.isnan(v) for v in stats.ci95([7.0]))
    ci = stats.summary_dict([7.0, math.nan])["ci95"]  # one finite value: no interval in summary.json either
    assert len(ci) == 2 and all(math.isnan(v) for v in ci)
    assert stats.ci95([5.0, 5.0, 5.0]) == (5.0, 5.0)


@pytest.mark.parametrize("test", ["welch", "mannwhitney"])
def test_clearly_different_samples_are_significant(test: str) -> None:
    g = np.random.default_rng(0)
    a = g.normal(0.0, 1.0, 20)
    b = g.normal(5.0, 1.0, 20)
    c = stats.compare(a, b, test=test)
    assert c.significant and c.p_value < 1e-4
    assert c.difference == pytest.approx(b.mean() - a.mean())
    assert "significant" in c.text()


@pytest.mark.parametrize("test", ["welch", "mannwhitney"])
def test_identical_samples_are_not_significant(test: str) -> None:
    a = [1.0, 2.0, 3.0, 4.0, 5.0]
    c = stats.compare(a, list(a), test=test)
    assert not c.significant
    assert c.p_value == pytest.approx(1.0)


def test_overlapping_samples_from_one_distribution_are_not_significant() -> None:
    g = np.random.default_rng(1)
    c = stats.compare(g.normal(0, 1, 20), g.normal(0, 1, 20))
    assert not c.significant and c.p_value > 0.05


def test_constant_samples_and_too_few_values() -> None:
    assert stats.compare([0.0, 0.0, 0.0], [0.0, 0.0]).p_value == 1.0
    differ = stats.compare([0.0, 0.0, 0.0], [10.0, 10.0, 10.0])
    assert differ.significant
    few = stats.compare([1.0], [2.0, 3.0])
    assert math.isnan(few.p_value) and not few.significant
    with pytest.raises(ValueError, match="unknown test"):
        stats.compare([1, 2], [3, 4], test="ks")


@pytest.mark.parametrize(("a", "b", "diff", "p"), [
    ([30, 10, 50, 20], [20, 1, 41, 12], -9.0, "scipy"),  # ttest_rel
    ([1, 2, 3], [2, 3, 4], 1.0, 0.0),  # a constant, non-zero difference: certainly differs
    ([1, 2, 3], [1, 2, 3], 0.0, 1.0),
    ([1, float("nan"), 3, 4], [2, 5, 1, 6], None, "scipy"),  # the pair with nan is dropped
])
def test_paired_t_test(a: list[float], b: list[float], diff: float | None, p: object) -> None:
    from scipy import stats as st

    from nerd_herd_ros.experiments.stats import paired

    c = paired(a, b)
    keep = [i for i in range(len(a)) if a[i] == a[i] and b[i] == b[i]]
    x, y = [a[i] for i in keep], [b[i] for i in keep]
    assert c.test == "paired" and c.n_a == c.n_b == len(keep)
    assert c.difference == pytest.approx(sum(y) / len(y) - sum(x) / len(x))
    if diff is not None:
        assert c.difference == pytest.approx(diff)
    want = st.ttest_rel(y, x).pvalue if p == "scipy" else p
    assert c.p_value == pytest.approx(want)
    assert c.significant == (want < 0.05) and c.text().startswith("paired t-test")


def test_paired_samples_must_pair() -> None:
    from nerd_herd_ros.experiments.stats import paired

    with pytest.raises(ValueError, match="one length"):
        paired([1, 2, 3], [1, 2])
