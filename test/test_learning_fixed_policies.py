"""Section 8.4's fixed-policy comparison in the learning experiment (``--set 'policies=[...]'``)."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from nerd_herd_ros.experiments import run
from nerd_herd_ros.experiments.learning import DEFAULT_OPTIONS, LearningExperiment
from nerd_herd_ros.experiments.learning_policies import POLICIES, check_names, policies_text, policy_table
from nerd_herd_ros.learning.policy import OPTIMAL_POLICY

S, H, D, R = range(4)


@pytest.mark.parametrize(("name", "changed"), [
    ("table_8_1", {}),
    ("disperse_near_intruder", {0b1000: D, 0b1001: D, 0b1011: D}),  # 1010 has it already
    ("wander_when_carrying", {0b0100: S, 0b0101: S, 0b1100: S, 0b1101: S}),
    ("no_night_homing", {0b0001: S}),
    ("no_resting", {0b0011: H, 0b0111: H, 0b1011: H, 0b1111: H}),
])
def test_each_policy_changes_table_8_1_in_its_rows_only(name: str, changed: dict[int, int]) -> None:
    expected = np.array(OPTIMAL_POLICY)
    for c, b in changed.items():
        assert expected[c] != b  # a real change of Table 8.1
        expected[c] = b
    np.testing.assert_array_equal(policy_table(name), expected)


@pytest.mark.parametrize(("names", "message"), [
    (["table_8_2"], "unknown policy 'table_8_2'"),
    ([3], "expected policy names"),
    (["no_resting", "no_resting"], "listed twice"),
])
def test_bad_policy_lists_are_errors_before_any_trial(names: list, message: str) -> None:
    with pytest.raises(ValueError, match=message):
        check_names(names)
    protocol = LearningExperiment.protocol.replaced(options={"policies": names})
    with pytest.raises(ValueError, match=message):
        LearningExperiment().cells(protocol)


def test_the_fixed_cell_exists_only_when_asked_for() -> None:
    exp = LearningExperiment()
    assert all(c["strategy"] != "fixed" for c in exp.cells(exp.protocol))
    cells = exp.cells(exp.protocol.replaced(options={"policies": ["table_8_1"], "scaling": 0}))
    assert cells[-1] == {"strategy": "fixed"} and len(cells) == 4


def test_a_fixed_trial_runs_every_policy_on_the_same_world() -> None:
    cfg = {**DEFAULT_OPTIONS, "robots": 3, "duration": 60.0, "strategy": "fixed",
           "policies": ["table_8_1", "wander_when_carrying"]}
    a = LearningExperiment().trial(dict(cfg), 17)
    assert a == LearningExperiment().trial(dict(cfg), 17)  # seeded
    for p in cfg["policies"]:
        assert 0 <= a[f"{p}_delivered"] <= a[f"{p}_grasps"]
        assert 0.0 <= a[f"{p}_near_intruder_share"] <= 1.0
        w = a[f"{p}_woke_at_home_share"]
        assert math.isnan(w) or 0.0 <= w <= 1.0
    # the same policy twice on the same seed is the same run: the world is the trial's, not the policy's
    again = LearningExperiment().trial({**cfg, "policies": ["wander_when_carrying"]}, 17)
    same = [k for k in again if k.startswith("wander_when_carrying_")]
    assert len(same) == 4
    np.testing.assert_array_equal([again[k] for k in same], [a[k] for k in same])  # nan equals nan here


def test_the_comparison_is_paired_and_against_table_8_1() -> None:
    rows = [{"table_8_1_delivered": d1, "no_resting_delivered": d2,
             "table_8_1_woke_at_home_share": 1.0, "no_resting_woke_at_home_share": 0.5,
             "table_8_1_near_intruder_share": 0.5, "no_resting_near_intruder_share": 0.25}
            for d1, d2 in ((30, 20), (10, 1), (50, 41), (20, 12))]
    learned = {"progress": [{"delivered": 9}, {"delivered": 11}]}
    head, md = policies_text(rows, learned, {"progress": "R_E + progress estimators"})
    assert head["trials"] == 4
    assert head["no_resting"]["difference"] == pytest.approx(-9.0)
    from scipy import stats as st

    assert head["no_resting"]["paired_p"] == pytest.approx(st.ttest_rel([20, 1, 41, 12], [30, 10, 50, 20]).pvalue)
    assert head["learners"]["progress"]["delivered"] == pytest.approx(10.0)
    text = "\n".join(md)
    assert "| `no_resting` |" in text and "-9.0 (p" in text and "50 %" in text
    assert policies_text([], learned, {}) == ({}, [])


def test_the_section_reports_the_fixed_policies(tmp_path) -> None:
    result = run(LearningExperiment(), out=tmp_path, seed=2, jobs=1, trials=2, duration=20.0, robots=2,
                 options={"scaling": 0, "policies": list(POLICIES)}, progress=False, echo=False)
    summary = json.loads((result.out_dir / "summary.json").read_text())["headline"]
    assert set(summary["fixed_policies"]) == {"trials", "learners", *POLICIES}
    section = (result.out_dir / "section.md").read_text()
    assert "### Table 8.1 as a fixed policy (section 8.4)" in section
    for name in POLICIES:
        assert f"| `{name}` |" in section
    # the learning comparison itself ignores the fixed cell
    assert set(summary["percent_correct"]) == {"q_learning", "heterogeneous", "progress"}
