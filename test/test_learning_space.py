"""The learning space: condition bit order, behaviors, event columns."""

from __future__ import annotations

import numpy as np
import pytest

from nerd_herd_ros.learning.space import (
    BEHAVIORS,
    CONDITION_PREDICATES,
    E_BD,
    E_BW,
    E_GD,
    E_GW,
    E_P,
    E_SLEEP,
    EVENTS,
    N_CONDITIONS,
    N_EVENTS,
    behavior_index,
    check_conditions,
    check_events,
    condition_bits,
    condition_index,
    condition_label,
    make_events,
    parse_condition,
)

# (near-intruder?, have-puck?, at-home?, night-time?) -> index, label (Table 8.1 row order)
CONDITIONS = [
    ((0, 0, 0, 0), 0, "0000"),
    ((0, 0, 0, 1), 1, "0001"),
    ((0, 0, 1, 0), 2, "0010"),
    ((0, 1, 0, 0), 4, "0100"),
    ((0, 1, 1, 0), 6, "0110"),
    ((1, 0, 0, 0), 8, "1000"),
    ((1, 0, 1, 0), 10, "1010"),
    ((1, 1, 0, 1), 13, "1101"),
    ((1, 1, 1, 1), 15, "1111"),
]


@pytest.mark.parametrize(("bits", "index", "label"), CONDITIONS)
def test_condition_index_follows_table_8_1_columns(bits: tuple[int, ...], index: int, label: str) -> None:
    args = [np.array([bool(b)]) for b in bits]
    assert condition_index(*args).tolist() == [index]
    assert condition_label(index) == label
    assert parse_condition(label) == index
    assert condition_bits(np.array([index])).tolist() == [[bool(b) for b in bits]]


def test_condition_index_is_vectorised_over_robots() -> None:
    bits = np.array([b for b, _, _ in CONDITIONS], dtype=bool)
    got = condition_index(bits[:, 0], bits[:, 1], bits[:, 2], bits[:, 3])
    assert got.dtype == np.int64
    assert got.tolist() == [i for _, i, _ in CONDITIONS]
    # 0/1 integers are accepted as flags
    assert condition_index(*(bits.astype(np.int8).T)).tolist() == got.tolist()
    # every index decodes and re-encodes to itself
    all_c = np.arange(N_CONDITIONS)
    assert condition_index(*condition_bits(all_c).T).tolist() == all_c.tolist()


def test_names_and_orders_are_stable() -> None:
    assert CONDITION_PREDICATES == ("near-intruder?", "have-puck?", "at-home?", "night-time?")
    assert BEHAVIORS == ("safe-wandering", "homing", "dispersion", "resting")  # Table 8.2's columns
    assert [behavior_index(b) for b in BEHAVIORS] == [0, 1, 2, 3]
    assert N_EVENTS == len(EVENTS) == 6
    assert (E_P, E_GD, E_GW, E_BD, E_BW, E_SLEEP) == (0, 1, 2, 3, 4, 5)


@pytest.mark.parametrize(
    ("args", "message"),
    [
        ((np.array([True]), np.array([True, False]), np.array([True]), np.array([True])), "different shapes"),
        ((np.array([0.5]), np.array([True]), np.array([True]), np.array([True])), "booleans"),
        ((np.array([np.nan]), np.array([True]), np.array([True]), np.array([True])), "booleans"),
        ((np.array([2]), np.array([1]), np.array([1]), np.array([1])), "0 or 1"),
        ((np.array([[True]]), np.array([True]), np.array([True]), np.array([True])), "1-D"),
    ],
)
def test_condition_index_rejects_bad_input(args: tuple[np.ndarray, ...], message: str) -> None:
    with pytest.raises(ValueError, match=message):
        condition_index(*args)


@pytest.mark.parametrize(
    ("value", "message"),
    [
        (np.array([0, 16]), "0..15"),
        (np.array([-1]), "0..15"),
        (np.array([1.0, 2.0]), "integer"),
        (np.array([True]), "integer"),
        (np.zeros((2, 1), dtype=int), "shape"),
    ],
)
def test_check_conditions_rejects_bad_input(value: np.ndarray, message: str) -> None:
    with pytest.raises(ValueError, match=message):
        check_conditions(value)


@pytest.mark.parametrize("bad", ["012", "00100", "abcd", 6])
def test_parse_condition_rejects_bad_labels(bad: object) -> None:
    with pytest.raises(ValueError):
        parse_condition(bad)  # type: ignore[arg-type]


def test_unknown_behavior_name_is_an_error() -> None:
    with pytest.raises(ValueError, match="known: safe-wandering"):
        behavior_index("grasping")  # a reflex, not a learned behavior


# grasped, dropped, woke_up, fell_asleep, at_home -> the event column set
EVENT_CASES = [
    ((1, 0, 0, 0, 0), {E_P}),
    ((0, 1, 0, 0, 1), {E_GD}),
    ((0, 1, 0, 0, 0), {E_BD}),
    ((0, 0, 1, 0, 1), {E_GW}),
    ((0, 0, 1, 0, 0), {E_BW}),
    ((0, 0, 0, 1, 0), {E_SLEEP}),
    ((1, 0, 1, 0, 0), {E_P, E_BW}),
    ((0, 0, 0, 0, 1), set()),
]


@pytest.mark.parametrize(("flags", "expected"), EVENT_CASES)
def test_make_events_classifies_by_location(flags: tuple[int, ...], expected: set[int]) -> None:
    ev = make_events(*[np.array([bool(f)]) for f in flags])
    assert ev.shape == (1, N_EVENTS)
    assert set(np.flatnonzero(ev[0]).tolist()) == expected


def test_make_events_rejects_waking_and_sleeping_at_once() -> None:
    one = np.array([True])
    with pytest.raises(ValueError, match="wake up and fall asleep"):
        make_events(~one, ~one, one, one, one)


def test_check_events_rejects_wrong_shape_and_contradictions() -> None:
    with pytest.raises(ValueError, match=r"shape \(2, 6\)"):
        check_events(np.zeros((2, 5), dtype=bool), 2)
    with pytest.raises(ValueError, match="booleans"):
        check_events(np.full((1, 6), 0.5), 1)
    both = np.zeros((1, 6), dtype=bool)
    both[0, [E_GD, E_BD]] = True
    with pytest.raises(ValueError, match="both dropped-puck-at-home and dropped-puck-away-from-home"):
        check_events(both, 1)
    ints = np.zeros((1, 6), dtype=np.int64)
    ints[0, E_P] = 1
    assert check_events(ints, 1).dtype == np.bool_
