"""The headless fleet runs the ``learned`` task with a learner per robot, as the DDS fleet's learner nodes do."""

from __future__ import annotations

import numpy as np
import pytest

from nerd_herd_ros.headless import behavior_time_lines, run_headless
from nerd_herd_ros.learning import LearnerParams
from nerd_herd_ros.params import build
from nerd_herd_ros.sim.config import SimConfig


def _world(n: int = 3) -> SimConfig:
    return build(SimConfig, {"robots": {"count": n, "start": "random"}, "seed": 4})


def test_the_learned_task_learns_and_selects_every_behavior() -> None:
    r = run_headless(_world(), "learned", 60.0, learner=LearnerParams(strategy="progress"))
    assert r.learner is not None and r.learner.n == 3 and r.learner.strategy == "progress"
    assert r.learner.visits().sum() == 3 * 600  # one observation per robot and tick
    sel = r.learner.selections().sum(axis=(0, 1))
    assert (sel > 0).all()  # untried-first: every behavior was selected somewhere
    for name in ("safe_wandering", "homing", "dispersion", "resting"):
        assert r.behavior_time.get(name, 0.0) > 0, name  # before, the learned task only ever wandered
    assert "% of Table 8.1 on average" in r.text()
    again = run_headless(_world(), "learned", 60.0, learner=LearnerParams(strategy="progress"))
    np.testing.assert_array_equal(again.learner.table(), r.learner.table())  # seeded


def test_other_tasks_have_no_learner() -> None:
    r = run_headless(_world(2), "safe_wander", 5.0)
    assert r.learner is None and "Table 8.1" not in r.text()


@pytest.mark.parametrize("name", ["avoid_everything_else", "x" * 40])
def test_the_behavior_table_fits_long_names(name: str) -> None:
    lines = behavior_time_lines({name: 3.0, "homing": 1.0})
    assert lines[0] == "time per behavior (robot-seconds):"
    assert lines[1].index(" s ") == lines[2].index(" s ")  # columns aligned
    assert behavior_time_lines({}) == []
