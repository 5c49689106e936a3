"""CommandWatchdog: feeding one robot never touches another."""

from __future__ import annotations

import numpy as np
import pytest

from nerd_herd_ros.sim.watchdog import CommandWatchdog


def test_feed_marks_only_that_robot_live() -> None:
    wd = CommandWatchdog(3, timeout=1.0)
    wd.feed(np.int64(1), 5.0)
    assert wd.expired(5.5).tolist() == [True, False, True]
    assert wd.expired(6.5).tolist() == [True, True, True]


@pytest.mark.parametrize("bad", [-1, -3, 3, 10])
def test_out_of_range_index_is_rejected_and_feeds_nobody(bad: int) -> None:
    wd = CommandWatchdog(3, timeout=1.0)
    with pytest.raises(IndexError, match="out of range"):
        wd.feed(bad, 5.0)
    assert wd.expired(5.0).all()


@pytest.mark.parametrize("bad", [True, np.bool_(False)])
def test_bool_index_is_rejected(bad: bool) -> None:
    wd = CommandWatchdog(3, timeout=1.0)
    with pytest.raises(IndexError, match="integer"):
        wd.feed(bad, 5.0)
    assert wd.expired(5.0).all()


def test_float_index_is_rejected() -> None:
    wd = CommandWatchdog(3, timeout=1.0)
    with pytest.raises(TypeError):
        wd.feed(1.0, 5.0)  # type: ignore[arg-type]
