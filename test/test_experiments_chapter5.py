"""The chapter 5 experiments (flocking, foraging, docking), density and robustness on tiny protocols.

These run each experiment through the runner with two trials per cell, short
durations and few robots, and check the files, the shapes and the sanity of
the outputs -- not the thesis's numbers.
"""

from __future__ import annotations

import csv
import io
import json
import math
from pathlib import Path

import numpy as np
import pytest

from nerd_herd_ros.experiments import registry, run
from nerd_herd_ros.experiments.density import estimate
from nerd_herd_ros.experiments.docking import DockingExperiment
from nerd_herd_ros.experiments.flocking import FlockingExperiment
from nerd_herd_ros.experiments.foraging import ForagingExperiment
from nerd_herd_ros.experiments.robustness import RobustnessExperiment

NAMES = ("flocking", "foraging", "docking", "density", "robustness")
VERDICTS = ("reproduced", "partly reproduced", "differs")
QUIET = dict(progress=False, echo=False, jobs=2, seed=3)

TINY: dict[str, dict] = {
    "flocking": dict(trials=2, robots=3, duration=60.0,
                     options={"length": 6.0, "width": 4.0, "home_side": 1.5, "race_sizes": [3],
                              "stability_sizes": [2], "barrier_robots": 3, "barrier_trials": 2}),
    "foraging": dict(trials=2, robots=2, duration=40.0, options={"sample": 10.0}),
    "docking": dict(trials=2, robots=2, duration=40.0, options={"variant_trials": 2, "avoid_variants": [0.35]}),
    "density": dict(trials=2, robots=5, duration=20.0, options={"sizes": [2, 5]}),
    "robustness": dict(trials=2, duration=20.0,
                       options={"radio_loss": [0.5], "position_noise": [], "ir_noise": [], "trials_criteria": 2,
                                "follow_duration": 15.0, "flock_cap": 20.0,
                                "scaling": {"following": [2], "flocking": [3], "foraging": [2]}}),
}


@pytest.fixture(scope="module")
def runs(tmp_path_factory: pytest.TempPathFactory):
    out = tmp_path_factory.mktemp("ch5")
    return {name: run(registry.get(name), out=out, **QUIET, **TINY[name]) for name in NAMES}


def _csv(path: Path) -> list[dict[str, str]]:
    return list(csv.DictReader(io.StringIO(path.read_text())))


def _jsonl(path: Path) -> list[dict]:
    return [json.loads(line) for line in path.read_text().splitlines()]


def _f(value: str) -> float:
    return math.nan if value in ("", None) else float(value)


def test_registered() -> None:
    names = registry.names()
    for name in NAMES:
        assert name in names
        assert registry.get(name).name == name
    # thesis order: chapter 5 before learning (chapter 8)
    assert names.index("docking") < names.index("learning")


@pytest.mark.parametrize("name", NAMES)
def test_files_and_summary(runs, name: str) -> None:
    r = runs[name]
    d = r.out_dir
    for f in ("results.csv", "trials.jsonl", "config.json", "section.md", "summary.json", *r.analysis.figures):
        assert (d / f).is_file(), f
    assert r.analysis.figures, "no figure"
    for png in r.analysis.figures:
        data = (d / png).read_bytes()
        assert data[:8] == b"\x89PNG\r\n\x1a\n" and len(data) < 400_000
    s = json.loads((d / "summary.json").read_text())
    assert s["experiment"] == name and s["verdict"] in VERDICTS
    assert s["headline"]
    cells = json.loads((d / "config.json").read_text())["cells"]
    expected = sum(int(c.get("trials", r.protocol.trials)) for c in cells)
    assert len(_csv(d / "results.csv")) == len(_jsonl(d / "trials.jsonl")) == len(r.rows) == expected
    section = (d / "section.md").read_text()
    assert section.startswith(f"## {name}:") and "**Verdict:" in section and "{figdir}" not in section


def test_flocking_rows(runs) -> None:
    rows = _csv(runs["flocking"].out_dir / "results.csv")
    parts = {(r["part"], r["task"], int(r["robots"])) for r in rows}
    assert parts == {("race", "home", 3), ("race", "flock", 3), ("stability", "flock", 2), ("barrier", "flock", 3)}
    for r in rows:
        t = _f(r["all_home_s"])
        assert math.isnan(t) or 0.0 < t <= 60.0
        assert (r["reached"] == "true") == math.isfinite(t)
        assert 0 <= int(r["arrived"]) <= int(r["robots"])
        for key in ("stability", "centroid_stability"):
            v = _f(r[key])
            assert math.isnan(v) or 0.0 <= v <= 1.0
        assert int(r["splits"]) >= 0 and int(r["robot_collisions"]) >= 0
    bar = [row for row in _jsonl(runs["flocking"].out_dir / "trials.jsonl") if row["part"] == "barrier"]
    assert bar and all(len(b["sides"]) == 3 and set(b["sides"]) <= {-1, 0, 1} for b in bar)
    assert all(isinstance(b["split"], bool) and isinstance(b["rejoined"], bool) for b in bar)


def test_foraging_rows(runs) -> None:
    rows = _jsonl(runs["foraging"].out_dir / "trials.jsonl")
    assert sorted({r["robots"] for r in rows}) == [1, 2]
    for r in rows:
        assert 0 <= r["pucks_home"] <= r["pucks"]
        assert r["share_home"] == pytest.approx(r["pucks_home"] / r["pucks"])
        assert 0 <= r["delivered"] <= r["grasps"]
        assert len(r["curve_t"]) == len(r["curve_home"]) == len(r["curve_delivered"]) == len(r["curve_spread"])
        assert r["curve_t"][0] == 0.0 and r["curve_t"][-1] == pytest.approx(r["sim_s"])
        assert np.all(np.diff(r["curve_delivered"]) >= 0)
        assert 0.0 <= r["avoid_share"] <= 1.0 and 0.0 <= r["follow_share"] <= 1.0
        assert r["spread_start"] > 0.0
        assert len(r["delivered_by_robot"]) == r["robots"]


def test_docking_rows(runs) -> None:
    rows = _jsonl(runs["docking"].out_dir / "trials.jsonl")
    assert sorted({(r["robots"], r["delta_avoid"]) for r in rows}, key=str) == sorted(
        {(1, None), (2, None), (2, 0.35)}, key=str)
    for r in rows:
        assert r["docked"] == (r["dock_s"] is not None)
        if r["docked"]:
            assert 0.0 <= r["dock_s"] <= 40.0 and r["parked_end"] == r["robots"]
        assert 0 <= r["fallen"] <= r["robots"] and len(r["final_xy"]) == r["robots"]
    h = json.loads((runs["docking"].out_dir / "summary.json").read_text())["headline"]
    assert h["trials"] == 4 and 0 <= h["docked_trials"] <= 4


def test_density_rows_and_estimate(runs) -> None:
    rows = _jsonl(runs["density"].out_dir / "trials.jsonl")
    assert sorted({r["robots"] for r in rows}) == [2, 5]
    for r in rows:
        assert r["encounters"] >= 0 and r["collisions"] >= 0
        assert r["encounters_expected"] > 0 and r["collisions_expected"] > 0
        assert 0.0 < r["mean_speed"] < 0.2
        assert 0.0 <= r["avoid_agents_share"] <= 1.0 and 0.0 <= r["avoid_obstacles_share"] <= 1.0
    dens = {r["robots"]: r["density"] for r in rows}
    assert dens[5] == pytest.approx(2.5 * dens[2])
    # the estimate: rate ∝ (N - 1), λ = π / (8 n d)
    e2, e5 = estimate(2, 5.0, 0.5, 0.1, 60.0), estimate(5, 5.0, 0.5, 0.1, 60.0)
    assert e5["encounter_rate"] == pytest.approx(4 * e2["encounter_rate"])
    n = 1 / e2["area"]
    assert e2["encounter_free_path"] == pytest.approx(math.pi / (8 * n * 0.5))
    assert e2["encounter_rate"] == pytest.approx(0.1 / e2["encounter_free_path"])


def test_robustness_rows(runs) -> None:
    rows = _jsonl(runs["robustness"].out_dir / "trials.jsonl")
    crit = {r["criterion"] for r in rows}
    assert crit == {"sweep", "repeatability", "stability", "scalability"}
    sweep = [r for r in rows if r["criterion"] == "sweep"]
    assert {(r["task"], r["param"]) for r in sweep} == {
        (t, p) for t in ("following", "flocking", "foraging", "learning") for p in ("default", "radio_loss")}
    for r in sweep:
        if r["param"] == "radio_loss":
            assert r["radio_loss"] == 0.5 and r["level"] == 0.5
    for r in rows:
        if r["task"] == "learning":
            assert 0.0 <= r["percent_correct"] <= 100.0
        if r["task"] == "flocking":
            assert 0.0 < r["flock_time_s"] <= 20.0
        if r["task"] == "following":
            assert 0.0 <= r["mean_pair_duration_s"] <= 15.0 + 1e-6
    h = json.loads((runs["robustness"].out_dir / "summary.json").read_text())["headline"]
    assert set(h["criteria"]) == {"repeatability", "stability", "robustness", "scalability"}
    assert h["defaults"]["radio_loss"] == 0.25


def test_noise_overrides_reach_the_simulator() -> None:
    from nerd_herd_ros.experiments import chapter5_common as c5

    cfg = c5.sim_config({"robots": {"count": 2}}, {"radio_loss": 0.75, "position_noise": 0.2, "ir_noise": None})
    assert cfg.radio.loss == 0.75 and cfg.radio.position_noise == 0.2 and cfg.sensors.ir_noise == 0.01
    assert c5.components(np.array([[0.0, 0.0], [1.0, 0.0], [5.0, 0.0]]), 1.6) == 2
    assert c5.streaks([True, True, False, True], 0.5) == [1.0, 0.5]


def test_trials_depend_only_on_the_seed() -> None:
    cfg = {**DockingExperiment.protocol.options, "robots": 2, "duration": 20.0, "delta_avoid": None}
    a, b = DockingExperiment().trial(dict(cfg), 11), DockingExperiment().trial(dict(cfg), 11)
    assert a == b
    f = {**FlockingExperiment.protocol.options, "robots": 2, "duration": 10.0, "part": "race", "task": "flock"}
    assert FlockingExperiment().trial(dict(f), 4) == FlockingExperiment().trial(dict(f), 4)


def test_protocol_overrides_cap_the_sizes() -> None:
    cells = ForagingExperiment().cells(ForagingExperiment.protocol.replaced(robots=3))
    assert sorted(c["robots"] for c in cells) == [1, 2, 3]
    cells = FlockingExperiment().cells(FlockingExperiment.protocol.replaced(robots=5))
    assert max(c["robots"] for c in cells) == 5 and any(c["part"] == "barrier" for c in cells)
    with pytest.raises(ValueError):
        RobustnessExperiment.protocol.replaced(options={"no_such_option": 1})


def test_foraging_section_with_one_trial_at_the_thesis_sizes_prints_no_nan(tmp_path: Path) -> None:
    r = run(registry.get("foraging"), out=tmp_path, progress=False, echo=False, jobs=1, seed=3, trials=1,
            robots=6, duration=20.0, options={"sizes": [6], "sample": 10.0})
    text = (r.out_dir / "section.md").read_text()
    assert "**About two thirds in 15 minutes**" in text
    assert "nan" not in text and "one trial: no spread or CI" in text


@pytest.mark.parametrize(("duration", "docked"), [(2.0, True), (0.2, False)])
def test_a_group_docked_just_before_the_cap_counts(duration: float, docked: bool) -> None:
    """Robots parked from the start with a cap shorter than the hold: their docked period began by the cap,
    so the trial runs on to see it out (it used to need the whole hold inside the cap); a period that begins
    after the cap does not count."""
    from nerd_herd_ros.experiments.docking import DEFAULT_OPTIONS, run_dock_trial

    config = {**DEFAULT_OPTIONS, "robots": 2, "duration": duration, "hold": 5.0, "sample": 0.5}
    edge = float(config["edge_y"])
    poses = np.array([[1.0, edge - 0.17, math.pi / 2], [3.0, edge - 0.17, math.pi / 2]])
    row = run_dock_trial(config, seed=1, poses=poses)
    assert row["docked"] is docked
    if docked:
        assert 0.0 < row["dock_s"] <= duration
        assert row["sim_s"] <= duration + 5.0 + 1e-9
    else:
        assert row["sim_s"] <= duration + 0.5 + 1e-9
