"""Message conversions of the topic contract (nerd_herd_ros.ros.convert), without DDS."""

from __future__ import annotations

import numpy as np
import pytest

convert = pytest.importorskip("nerd_herd_ros.ros.convert")


def _switches(data: list[int], label: str | None = None):
    from std_msgs.msg import MultiArrayDimension, UInt8MultiArray

    msg = UInt8MultiArray()
    if label is not None:
        msg.layout.dim = [MultiArrayDimension(label=label, size=len(data), stride=len(data))]
    msg.data = bytes(data)
    return msg


def test_switches_round_trip() -> None:
    row = np.array([1, 0, 0, 1, 0, 0, 1, 0, 1, 1, 0], dtype=bool)
    assert convert.switches_from_msg(convert.switches_msg(row)).tolist() == row.tolist()


@pytest.mark.parametrize(
    ("data", "label", "message"),
    [
        ([0] * 10, None, "must have 11 elements"),
        ([0] * 11, "left,right", "layout label"),
        ([7, 0, 0, 0, 0, 0, 255, 0, 1, 1, 9], None, r"element 0 \(.*\) is 7: each must be 0 or 1"),
        ([0] * 10 + [2], convert.SWITCH_LAYOUT_LABEL, r"element 10 \(holding\) is 2"),
    ],
)
def test_malformed_switches_are_rejected(data: list[int], label: str | None, message: str) -> None:
    with pytest.raises(ValueError, match=message):
        convert.switches_from_msg(_switches(data, label))


@pytest.mark.parametrize("field", ["range_min", "range_max"])
def test_an_ir_scan_with_a_nan_range_limit_is_rejected(field: str) -> None:
    """Every reading would compare false against a NaN limit and read as 'nothing' (free space)."""
    from builtin_interfaces.msg import Time

    msg = convert.ir_scan(Time(sec=1), "base_link", np.array([0.05, 0.05]), 0.3, 0.3)
    assert convert.ir_from_scan(msg) == pytest.approx([0.05, 0.05])  # float32 fields
    setattr(msg, field, float("nan"))
    with pytest.raises(ValueError, match=field):
        convert.ir_from_scan(msg)


def _ir(right: float, left: float, lo: float = 0.0, hi: float = 0.3):
    from builtin_interfaces.msg import Time

    msg = convert.ir_scan(Time(sec=1), "base_link", np.array([0.1, 0.1]), 0.3, hi)
    msg.range_min, msg.range_max = lo, hi
    msg.ranges = [right, left]
    return msg


INF = float("inf")


@pytest.mark.parametrize(("right", "left", "lo", "expected"), [
    (0.05, 0.2, 0.0, [0.2, 0.05]),  # [left, right]
    (INF, INF, 0.0, [INF, INF]),  # nothing within range
    (0.31, 0.5, 0.0, [INF, INF]),  # beyond range_max: nothing
    (-INF, 0.1, 0.02, [0.1, 0.02]),  # REP 117 too close: an obstacle at range_min, not free space
    (0.01, 0.1, 0.02, [0.1, 0.02]),  # nearer than the sensor measures: an obstacle at range_min
    (0.0, 0.1, 0.0, [0.1, 0.0]),  # touching
], ids=["plain", "inf", "beyond", "too-close", "below-min", "zero"])
def test_ir_ranges_read_as_rep_117_leaning_to_safety(right: float, left: float, lo: float,
                                                     expected: list[float]) -> None:
    assert convert.ir_from_scan(_ir(right, left, lo)) == pytest.approx(expected)


@pytest.mark.parametrize(("right", "left", "lo", "hi", "message"), [
    (float("nan"), 0.1, 0.0, 0.3, "right range nan"),  # an erroneous measurement read as free space before
    (0.1, -0.05, 0.0, 0.3, "left range -0.05"),
    (0.05, 0.05, 0.5, 0.3, "need 0 <= range_min <= range_max"),  # inverted limits: every return read as nothing
    (0.05, 0.05, -0.1, 0.3, "need 0 <= range_min"),
], ids=["nan-range", "negative-range", "inverted-limits", "negative-min"])
def test_an_ir_scan_that_would_read_as_free_space_is_rejected(right: float, left: float, lo: float, hi: float,
                                                              message: str) -> None:
    with pytest.raises(ValueError, match=message):
        convert.ir_from_scan(_ir(right, left, lo, hi))
