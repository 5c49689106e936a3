"""The headless runner: the simulator and one controller in a plain loop."""

from __future__ import annotations

import math

import numpy as np
import pytest

from nerd_herd_ros.headless import run_headless
from nerd_herd_ros.params import build
from nerd_herd_ros.sim.config import SimConfig


def test_same_seed_same_headless_run() -> None:
    world = build(SimConfig, {"robots": {"count": 3}, "seed": 4})
    a, b = (run_headless(world, "forage", 5.0, record_every=1.0) for _ in range(2))
    assert a.sim_time == pytest.approx(5.0) and len(a.trajectory) == 6
    assert all(np.array_equal(x.poses, y.poses) for x, y in zip(a.trajectory, b.trajectory, strict=True))
    assert a.behavior_time == b.behavior_time


@pytest.mark.parametrize("duration", [-5.0, math.nan, math.inf, "10"])
def test_bad_duration_is_an_error(duration: object) -> None:
    with pytest.raises(ValueError, match="duration must be a finite number"):
        run_headless(SimConfig(), "safe_wander", duration)  # type: ignore[arg-type]


@pytest.mark.parametrize("every", [-1.0, math.nan, math.inf])
def test_bad_record_period_is_an_error(every: float) -> None:
    with pytest.raises(ValueError, match="record_every must be a finite number"):
        run_headless(SimConfig(), "safe_wander", 1.0, record_every=every)
