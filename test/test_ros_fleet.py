"""The fleet runner in one process: a short recorded lockstep run, timed from the first to the last tick."""

from __future__ import annotations

from pathlib import Path

import pytest


@pytest.mark.parametrize("executor", ["events", "single_threaded"])
def test_one_process_fleet_records_every_tick(ros, tmp_path: Path, executor: str) -> None:
    from nerd_herd_ros.bag.reader import iter_messages
    from nerd_herd_ros.fleet import load_fleet
    from nerd_herd_ros.ros.fleet import Fleet

    n, duration = 2, 2.0
    bag = tmp_path / "bag"
    ff = load_fleet(None, {"robots": n, "task": "learned", "duration": duration, "processes": "one",
                           "executor": executor, "record": str(bag), "learners": "yes", "lockstep_timeout": 5.0})
    result = Fleet(ff, progress=False, table_dir=str(tmp_path / "tables")).run()

    assert not result.failures and not result.interrupted
    assert result.sim_time == pytest.approx(duration)
    # Timed from the first simulated tick (t = dt) to the last (t = duration), inside the whole wall time.
    dt = 1.0 / ff.world_config().sensors.rate
    assert result.timed_sim == pytest.approx(duration - dt)
    assert 0.0 < result.timed_wall <= result.wall_time
    assert result.real_time_factor == pytest.approx(result.timed_sim / result.timed_wall)
    assert result.timed_cpu > 0.0
    # Every robot's IR of every tick 1..duration/dt is in the bag, once.
    ticks = round(duration / dt)
    names = {f"/robot_{i}/ir" for i in range(n)}
    seen: dict[str, set[int]] = {name: set() for name in names}
    for msg in iter_messages(bag, topics=names):
        if msg.publish_time > 0:
            seen[msg.topic].add(msg.publish_time)
    for name in names:
        assert len(seen[name]) == ticks, name
