"""Messages between behavior_node and learner_node: names, layouts, round trips and rejection of bad input.

Pure conversions (std_msgs objects, no DDS).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

pytest.importorskip("std_msgs.msg", reason="std_msgs (ROS message package) not importable")

from std_msgs.msg import Float32MultiArray, MultiArrayDimension, String, UInt8MultiArray  # noqa: E402

from nerd_herd_ros.learning.space import (  # noqa: E402
    BEHAVIORS,
    E_BD,
    E_BW,
    E_GD,
    E_GW,
    E_P,
    E_SLEEP,
    EVENTS,
    N_EVENTS,
    condition_index,
    parse_condition,
)
from nerd_herd_ros.ros import learning_convert as lc  # noqa: E402


def test_wire_names_follow_the_core() -> None:
    assert lc.CONDITION_LABELS == ("near_intruder", "have_puck", "at_home", "night_time")
    assert lc.CONDITIONS_LAYOUT_LABEL == "near_intruder,have_puck,at_home,night_time"
    assert lc.BEHAVIOR_NAMES == ("safe_wandering", "homing", "dispersion", "resting")
    assert [lc.BEHAVIOR_NAMES[i].replace("_", "-") for i in range(4)] == list(BEHAVIORS)
    # Event wire names, indexed by the core's event columns.
    expected = {E_P: "grasped_puck", E_GD: "dropped_puck_at_home", E_GW: "woke_up_at_home",
                E_BD: "dropped_puck_away", E_BW: "woke_up_away", E_SLEEP: "fell_asleep"}
    assert len(lc.EVENT_NAMES) == N_EVENTS == len(EVENTS)
    for col, name in expected.items():
        assert lc.EVENT_NAMES[col] == name
        assert lc.event_index(name) == col
    assert lc.TABLE_CONDITION_LABEL == "condition:near_intruder,have_puck,at_home,night_time"
    assert lc.TABLE_BEHAVIOR_LABEL == "behavior:safe_wandering,homing,dispersion,resting"


@pytest.mark.parametrize("condition", range(16))
def test_condition_round_trip(condition: int) -> None:
    msg = lc.condition_msg(condition)
    assert msg.layout.dim[0].label == lc.CONDITIONS_LAYOUT_LABEL
    assert (msg.layout.dim[0].size, msg.layout.dim[0].stride) == (4, 4)
    assert lc.condition_from_msg(msg) == condition
    flags = lc.condition_flags(condition)
    assert int(condition_index(*([f] for f in flags))[0]) == condition
    assert lc.conditions_msg(*flags).data == msg.data


def test_condition_bits_are_the_thesis_row_labels() -> None:
    # "0110" = no intruder, have puck, at home, day = row 6 of Tables 8.1, 8.2, 8.4.
    msg = lc.conditions_msg(near_intruder=False, have_puck=True, at_home=True, night_time=False)
    assert list(msg.data) == [0, 1, 1, 0]
    assert lc.condition_from_msg(msg) == parse_condition("0110") == 6
    assert lc.condition_from_msg(lc.conditions_msg(True, False, False, True)) == parse_condition("1001")


def test_condition_without_layout_is_accepted() -> None:
    msg = UInt8MultiArray()
    msg.data = [1, 0, 0, 0]
    assert lc.condition_from_msg(msg) == 8


def _conditions(data: list[int], label: str | None = lc.CONDITIONS_LAYOUT_LABEL) -> UInt8MultiArray:
    msg = UInt8MultiArray()
    if label is not None:
        msg.layout.dim = [MultiArrayDimension(label=label, size=len(data), stride=len(data))]
    msg.data = data
    return msg


@pytest.mark.parametrize(
    "msg",
    [
        _conditions([0, 1, 0]),
        _conditions([0, 1, 0, 0, 1]),
        _conditions([]),
        _conditions([0, 2, 0, 0]),
        _conditions([0, 1, 0, 0], label="have_puck,near_intruder,at_home,night_time"),
    ],
    ids=["short", "long", "empty", "not-binary", "wrong-label"],
)
def test_malformed_conditions_are_rejected(msg: UInt8MultiArray) -> None:
    with pytest.raises(lc.MalformedMessage):
        lc.condition_from_msg(msg)


def test_condition_index_out_of_range() -> None:
    for bad in (-1, 16, True, 1.0):
        with pytest.raises(ValueError):
            lc.condition_msg(bad)  # type: ignore[arg-type]


@pytest.mark.parametrize("column", range(N_EVENTS))
def test_event_round_trip(column: int) -> None:
    msg = lc.event_msg(column)
    assert isinstance(msg, String)
    assert lc.event_from_msg(msg) == column
    assert lc.event_from_msg(lc.event_msg(lc.EVENT_NAMES[column])) == column
    row = lc.event_row(column)
    assert row.shape == (1, N_EVENTS) and row.dtype == bool and row.sum() == 1 and row[0, column]


@pytest.mark.parametrize("name", ["", "grasped-puck", "Grasped_Puck", "dropped_puck_away_from_home", "bump"])
def test_unknown_events_are_rejected(name: str) -> None:
    with pytest.raises(lc.MalformedMessage, match="unknown event"):
        lc.event_from_msg(String(data=name))
    with pytest.raises(ValueError):
        lc.event_msg(name)


def test_progress_round_trip() -> None:
    msg = lc.progress_msg(1.25, 0.5)
    assert msg.layout.dim[0].label == "home_distance,intruder_distance"
    assert lc.progress_from_msg(msg) == pytest.approx((1.25, 0.5))
    # Unknown / none: inf on the wire; the sender may pass nan (the behaviors core's "unknown").
    home, intruder = lc.progress_from_msg(lc.progress_msg(math.nan, math.inf))
    assert math.isinf(home) and math.isinf(intruder)
    with pytest.raises(ValueError):
        lc.progress_msg(-1.0, 1.0)


def _progress(data: list[float], label: str = lc.PROGRESS_LAYOUT_LABEL) -> Float32MultiArray:
    msg = Float32MultiArray()
    msg.layout.dim = [MultiArrayDimension(label=label, size=len(data), stride=len(data))]
    msg.data = data
    return msg


@pytest.mark.parametrize(
    "msg",
    [_progress([1.0]), _progress([1.0, 2.0, 3.0]), _progress([math.nan, 1.0]), _progress([1.0, math.nan]),
     _progress([-0.5, 1.0]), _progress([1.0, 2.0], label="intruder_distance,home_distance")],
    ids=["short", "long", "nan-home", "nan-intruder", "negative", "wrong-label"],
)
def test_malformed_progress_is_rejected(msg: Float32MultiArray) -> None:
    with pytest.raises(lc.MalformedMessage):
        lc.progress_from_msg(msg)


@pytest.mark.parametrize("behavior", range(4))
def test_behavior_round_trip(behavior: int) -> None:
    assert lc.behavior_from_msg(lc.behavior_msg(behavior)) == behavior
    assert lc.behavior_msg(behavior).data == BEHAVIORS[behavior].replace("-", "_")


def test_bad_behaviors() -> None:
    with pytest.raises(lc.MalformedMessage):
        lc.behavior_from_msg(String(data="safe-wandering"))
    for bad in (-1, 4, True):
        with pytest.raises(ValueError):
            lc.behavior_msg(bad)  # type: ignore[arg-type]


def test_table_layout_and_round_trip() -> None:
    table = np.random.default_rng(1).uniform(0.0, 100.0, size=(16, 4))
    msg = lc.table_msg(table)
    dims = [(d.label, d.size, d.stride) for d in msg.layout.dim]
    assert dims == [
        ("condition:near_intruder,have_puck,at_home,night_time", 16, 64),
        ("behavior:safe_wandering,homing,dispersion,resting", 4, 4),
    ]
    assert msg.layout.data_offset == 0
    assert len(msg.data) == 64
    # Row-major: element [c, b] is data[c * dim[1].stride + b].
    assert msg.data[6 * 4 + 1] == pytest.approx(table[6, 1], rel=1e-6)
    back = lc.table_from_msg(msg)
    assert back.shape == (16, 4)
    np.testing.assert_allclose(back, table, rtol=1e-6)  # float32 on the wire


def test_bad_tables() -> None:
    with pytest.raises(ValueError):
        lc.table_msg(np.zeros((4, 16)))
    msg = lc.table_msg(np.zeros((16, 4)))
    msg.data = [0.0] * 63
    with pytest.raises(lc.MalformedMessage):
        lc.table_from_msg(msg)
    msg = lc.table_msg(np.zeros((16, 4)))
    msg.layout.dim[1].label = "behavior"
    with pytest.raises(lc.MalformedMessage):
        lc.table_from_msg(msg)
