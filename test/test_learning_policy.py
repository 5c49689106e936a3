"""Table 8.1 and the percent of the correct policy (section 8.5)."""

from __future__ import annotations

import os
import re
from pathlib import Path

import numpy as np
import pytest

from nerd_herd_ros.learning.policy import (
    OPTIMAL_MASK,
    OPTIMAL_POLICY,
    TABLE_8_1,
    TRANSIENT_CONDITIONS,
    correct_conditions,
    percent_correct,
    policy_names,
    top_ranked,
)
from nerd_herd_ros.learning.space import BEHAVIORS, DISPERSION, HOMING, RESTING, SAFE_WANDERING, parse_condition

THESIS = Path(os.environ.get("NERD_HERD_THESIS", "/work/shared/seed/000_ee1d4eb5c65b8e2f.txt"))

# Table 8.4: the policy one robot learned with heterogeneous rewards and progress estimators.
TABLE_8_4 = np.array(
    [
        [100, 45, 40, 35],
        [45, 100, 35, 45],
        [100, 40, 45, 30],
        [30, 45, 40, 100],
        [55, 100, 40, 35],
        [65, 100, 35, 40],
        [100, 45, 65, 30],
        [30, 40, 30, 100],
        [100, 40, 75, 35],
        [100, 80, 60, 45],
        [85, 30, 100, 45],
        [40, 45, 30, 100],
        [100, 95, 45, 40],
        [45, 100, 60, 40],
        [100, 45, 90, 30],
        [65, 30, 45, 100],
    ],
    dtype=float,
)


@pytest.mark.parametrize(
    ("label", "behavior"),
    [
        ("0000", SAFE_WANDERING),
        ("0001", HOMING),  # night away from home: go home
        ("0011", RESTING),
        ("0100", HOMING),
        ("1010", DISPERSION),  # intruder at home: disperse
        ("1100", HOMING),
        ("1111", RESTING),
    ],
)
def test_table_8_1_spot_checks(label: str, behavior: int) -> None:
    assert OPTIMAL_POLICY[parse_condition(label)] == behavior


def test_table_8_1_matches_the_thesis_text() -> None:
    if not THESIS.exists():
        pytest.skip(f"thesis text not found at {THESIS}")
    lines = THESIS.read_text(encoding="utf-8").splitlines()
    end = next(k for k, line in enumerate(lines) if line.startswith("Table 8.1:"))
    start = max(k for k in range(end) if lines[k].startswith("near-intruder?"))
    body = [line.strip() for line in lines[start + 1 : end] if line.strip()]
    rows = [re.fullmatch(r"([01])\t([01])\t([01])\t([01])\t(\S+)", line) for line in body]
    assert len(rows) == 16 and all(rows), "Table 8.1 has 16 rows of four bits and a behavior"
    from_text = tuple(("".join(m.group(1, 2, 3, 4)), m.group(5)) for m in rows if m)
    assert from_text == TABLE_8_1


def test_resting_is_optimal_exactly_at_home_at_night() -> None:
    at_home_night = [c for c in range(16) if c & 0b0011 == 0b0011]
    assert np.flatnonzero(OPTIMAL_POLICY == RESTING).tolist() == at_home_night
    assert np.flatnonzero(TRANSIENT_CONDITIONS).tolist() == [6, 7, 14, 15]
    assert OPTIMAL_MASK.sum(axis=1).tolist() == [1] * 16


def optimal_table(winner: float = 100.0, rest: float = 50.0) -> np.ndarray:
    table = np.full((16, 4), rest)
    table[np.arange(16), OPTIMAL_POLICY] = winner
    return table


def test_the_optimal_policy_scores_100_percent() -> None:
    assert percent_correct(optimal_table()).tolist() == [100.0]
    assert percent_correct(optimal_table(51.0, 50.0)).tolist() == [100.0]  # any strict order will do


def test_the_all_equal_initial_table_scores_zero() -> None:
    """Table 8.2: no ordering yet, so no condition has a top-ranked behavior."""
    flat = np.full((16, 4), 50.0)
    assert top_ranked(flat).tolist() == [[-1] * 16]
    assert percent_correct(flat).tolist() == [0.0]


def test_table_8_4_scores_fifteen_of_sixteen() -> None:
    """The thesis's example learned policy differs from Table 8.1 only in 1100 (safe-wandering 100, homing 95)."""
    correct = correct_conditions(TABLE_8_4)[0]
    assert np.flatnonzero(~correct).tolist() == [parse_condition("1100")]
    assert percent_correct(TABLE_8_4).tolist() == [100.0 * 15 / 16]


@pytest.mark.parametrize(
    ("row", "counts"),
    [
        ([60, 50, 50, 50], True),
        ([60, 60, 50, 50], False),  # tied at the top: no ordering
        ([50, 60, 50, 50], False),
        ([0, -1, -2, -3], True),
    ],
)
def test_a_row_counts_only_with_the_optimal_behavior_strictly_on_top(row: list[float], counts: bool) -> None:
    table = optimal_table()
    table[0] = row  # condition 0000: safe-wandering is optimal
    assert correct_conditions(table)[0, 0] == counts


def test_percent_over_visited_conditions_and_batches() -> None:
    good, flat = optimal_table(), np.full((16, 4), 50.0)
    mixed = flat.copy()
    mixed[:4] = good[:4]
    batch = np.stack([good, flat, mixed])
    assert percent_correct(batch).tolist() == [100.0, 0.0, 25.0]
    visited = np.zeros((3, 16), dtype=bool)
    visited[:, :8] = True
    assert percent_correct(batch, visited).tolist() == [100.0, 0.0, 50.0]
    visited[1] = False
    got = percent_correct(batch, visited)
    assert np.isnan(got[1]) and got[0] == 100.0  # nothing visited: undefined, not 0


def test_acceptable_mask_generalises_the_score() -> None:
    lenient = OPTIMAL_MASK.copy()
    lenient[parse_condition("1100"), SAFE_WANDERING] = True
    assert percent_correct(TABLE_8_4, acceptable=lenient).tolist() == [100.0]


@pytest.mark.parametrize(
    ("table", "message"),
    [(np.zeros((16, 3)), "shape"), (np.zeros((2, 15, 4)), "shape"), (np.full((16, 4), np.nan), "nan")],
)
def test_bad_tables_are_rejected(table: np.ndarray, message: str) -> None:
    with pytest.raises(ValueError, match=message):
        percent_correct(table)


def test_policy_names() -> None:
    names = policy_names(top_ranked(TABLE_8_4)[0])
    assert names[0] == "safe-wandering" and names[10] == "dispersion"
    assert set(names) <= set(BEHAVIORS)
    assert policy_names(np.array([-1, 3])) == ["-", "resting"]
