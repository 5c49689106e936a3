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
