"""The experiment runner and the learning experiment on a tiny protocol: files, shapes, sanity, determinism.

These check the machinery, not the thesis's numbers (2 trials of 30 simulated
seconds with 2 robots learn next to nothing).
"""

from __future__ import annotations

import csv
import io
import json
from pathlib import Path

import pytest

from nerd_herd_ros.experiments import Protocol, registry, run, trial_seed
from nerd_herd_ros.experiments.learning import STRATEGIES, LearningExperiment
from nerd_herd_ros.experiments.progress import ProgressBar, clock
from nerd_herd_ros.experiments.runner import report_markdown

TINY = dict(trials=2, duration=30.0, robots=2, options={"scaling": 1}, progress=False, echo=False)


@pytest.fixture(scope="module")
def tiny_run(tmp_path_factory: pytest.TempPathFactory):
    out = tmp_path_factory.mktemp("exp")
    return run(LearningExperiment(), out=out, seed=5, jobs=2, **TINY)


def _csv(path: Path) -> list[dict[str, str]]:
    return list(csv.DictReader(io.StringIO(path.read_text())))


def test_files_exist(tiny_run) -> None:
    d = tiny_run.out_dir
    for name in ("results.csv", "trials.jsonl", "config.json", "section.md", "summary.json", "figure_8_10.png",
                 "learning_curves.png", "per_condition.png", "table_8_4.md", "per_condition.md"):
        assert (d / name).is_file(), name
    for png in d.glob("*.png"):
        assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_results_csv_rows_and_columns(tiny_run) -> None:
    rows = _csv(tiny_run.out_dir / "results.csv")
    # 3 strategies x 2 trials at 2 robots, and the same at the scaling size (1 robot)
    assert len(rows) == 12
    for col in ("cell", "trial", "seed", "robots", "duration", "strategy", "arena", "home", "pucks", "day", "night",
                "percent_correct", "percent_correct_min", "percent_correct_max", "percent_correct_visited",
                "delivered", "grasps", "pucks_home", "robot_collisions", "near_intruder_share",
                "condition_accuracy", "start_mode"):
        assert col in rows[0], col
    assert {r["strategy"] for r in rows} == set(STRATEGIES)
    assert sorted({int(r["robots"]) for r in rows}) == [1, 2]
    for r in rows:
        for col in ("percent_correct", "percent_correct_min", "percent_correct_max"):
            assert 0.0 <= float(r[col]) <= 100.0
        assert float(r["percent_correct_min"]) <= float(r["percent_correct"]) <= float(r["percent_correct_max"])
        assert 0.0 <= float(r["condition_accuracy"]) <= 1.0
        assert 0 <= int(r["delivered"]) <= int(r["grasps"])
        assert r["start_mode"] in ("home", "random")
        assert float(r["duration"]) == 30.0
    assert "_wall_s" not in rows[0] and "_cpu_s" not in rows[0]


def test_trials_jsonl_detail(tiny_run) -> None:
    lines = (tiny_run.out_dir / "trials.jsonl").read_text().splitlines()
    assert len(lines) == 12
    row = json.loads(lines[0])
    n = row["robots"]
    assert len(row["tables"]) == n and len(row["tables"][0]) == 16 and len(row["tables"][0][0]) == 4
    for key in ("correct", "visits", "selections", "settle_time", "settle_trials", "changes", "top"):
        assert len(row[key]) == n and len(row[key][0]) == 16, key
    assert len(row["optimal"]) == 16
    assert row["curve_t"][-1] == pytest.approx(30.0)


def test_summary_json(tiny_run) -> None:
    s = json.loads((tiny_run.out_dir / "summary.json").read_text())
    assert s["experiment"] == "learning"
    assert s["verdict"] in ("reproduced", "partly reproduced", "differs")
    h = s["headline"]
    assert set(h["percent_correct"]) == set(STRATEGIES)
    for fig in h["percent_correct"].values():
        for key in ("mean", "std", "ci95", "best", "worst", "best_robot", "worst_robot", "n_trials"):
            assert key in fig
        assert 0.0 <= fig["worst"] <= fig["mean"] <= fig["best"] <= 100.0
        assert fig["n_trials"] == 2
    for key in ("ordering_q_lt_het_lt_progress", "progress_at_least_two_thirds", "tests", "scaling",
                "per_condition_correct", "example_table", "timing"):
        assert key in h
    assert set(h["scaling"]) == set(STRATEGIES)
    assert s["protocol"]["trials"] == 2 and s["protocol"]["robots"] == 2
    assert s["timing"]["trials_s"] > 0


def test_section_and_table(tiny_run) -> None:
    text = (tiny_run.out_dir / "section.md").read_text()
    assert text.startswith("## learning:")
    assert "**Thesis.**" in text and "**Verdict:" in text and "{figdir}" not in text
    assert "](figure_8_10.png)" in text
    table = (tiny_run.out_dir / "table_8_4.md").read_text()
    assert sum(1 for line in table.splitlines() if line.startswith("| 0") or line.startswith("| 1")) == 16
    report = report_markdown([tiny_run], 1.0)
    assert "](learning/figure_8_10.png)" in report and "| [learning](#learning) |" in report


def test_same_seed_same_results_whatever_the_workers(tiny_run, tmp_path: Path) -> None:
    again = run(LearningExperiment(), out=tmp_path, seed=5, jobs=1, **TINY)
    assert (again.out_dir / "results.csv").read_text() == (tiny_run.out_dir / "results.csv").read_text()
    assert (again.out_dir / "trials.jsonl").read_text() == (tiny_run.out_dir / "trials.jsonl").read_text()


def test_seeds_per_trial_are_distinct_and_stable() -> None:
    seeds = {trial_seed(0, c, k) for c in range(6) for k in range(20)}
    assert len(seeds) == 120
    assert trial_seed(0, 1, 2) == trial_seed(0, 1, 2) != trial_seed(1, 1, 2)
    assert all(0 <= s < 2**63 for s in seeds)


def test_protocol_overrides_and_registry() -> None:
    exp = registry.get("learning")
    assert "learning" in registry.names()
    p = exp.protocol
    assert (p.trials, p.robots, p.duration) == (20, 4, 900.0)
    q = p.replaced(trials=3, duration=60, options={"arena": 4.0})
    assert (q.trials, q.robots, q.duration, q.options["arena"]) == (3, 4, 60.0, 4.0)
    assert p.options["arena"] != 4.0  # the default is untouched
    with pytest.raises(ValueError, match="unknown option"):
        p.replaced(options={"nope": 1})
    with pytest.raises(ValueError, match="trials"):
        p.replaced(trials=0)
    with pytest.raises(ValueError, match="unknown experiment"):
        registry.get("nope")
    cells = exp.cells(Protocol(2, 4, 10.0, {"scaling": 3}))
    assert len(cells) == 6 and cells[3] == {"strategy": "q_learning", "robots": 3}
    assert len(exp.cells(Protocol(2, 4, 10.0, {"scaling": 0}))) == 3


def test_progress_bar_lines() -> None:
    buf = io.StringIO()
    bar = ProgressBar(4, label="x", stream=buf)
    for _ in range(4):
        bar.advance()
    bar.close()
    lines = buf.getvalue().splitlines()
    assert lines[0].startswith("[") and "0/4 trials" in lines[0]
    assert "4/4 trials" in lines[-1]
    assert clock(83.2) == "1:23" and clock(3725) == "1:02:05"


def test_cli_list_and_bad_option(capsys: pytest.CaptureFixture[str]) -> None:
    from nerd_herd_ros.cli import main

    assert main(["experiment", "list"]) == 0
    assert "learning:" in capsys.readouterr().out
    assert main(["experiment", "learning", "--set", "nope=1", "--quiet"]) == 2
    assert "unknown option" in capsys.readouterr().err
    assert main(["experiment", "nope"]) == 2


def test_reanalyse_reproduces_the_summary(tiny_run) -> None:
    from nerd_herd_ros.experiments.runner import reanalyse

    before = json.loads((tiny_run.out_dir / "summary.json").read_text())
    again = reanalyse(LearningExperiment(), out=tiny_run.out_dir.parent, echo=False)
    after = json.loads((tiny_run.out_dir / "summary.json").read_text())
    assert after["headline"]["percent_correct"] == before["headline"]["percent_correct"]
    assert after["timing"]["trials_s"] == before["timing"]["trials_s"]
    assert again.analysis.verdict == before["verdict"]


def test_learner_and_behavior_hooks_merge_over_the_trial_config() -> None:
    from nerd_herd_ros.experiments.learning import DEFAULT_OPTIONS, behavior_config, learner_config

    cfg = dict(DEFAULT_OPTIONS, strategy="progress", learner={"credit": "run", "progress.period": 2.0},
               behavior={"conditions.intruder_hysteresis": 0.2})
    lc = learner_config(cfg)
    assert lc["strategy"] == "progress" and lc["credit"] == "run" and lc["progress"]["period"] == 2.0
    assert "clock" not in lc  # one clock, in the behavior layer
    bc = behavior_config(cfg)
    assert bc["clock"] == {"day_length": DEFAULT_OPTIONS["day"], "night_length": DEFAULT_OPTIONS["night"]}
    assert bc["conditions"] == {"intruder_radius": DEFAULT_OPTIONS["intruder_radius"], "intruder_hysteresis": 0.2}
    assert "credit" not in learner_config(dict(DEFAULT_OPTIONS, strategy="progress"))


@pytest.mark.parametrize(
    ("learner", "expected"),
    [
        ({}, "arrival at home is not an event by itself"),
        ({"home_changes": "event"}, "This run used `home_changes: event`"),
        ({"home_changes": "never"}, "This run used `home_changes: never`"),
    ],
)
def test_departures_name_the_arrival_reading_the_trials_ran_with(learner: dict, expected: str) -> None:
    from nerd_herd_ros.experiments.learning import DEFAULT_OPTIONS
    from nerd_herd_ros.experiments.learning_report import _departures
    from nerd_herd_ros.learning import LearnerParams

    protocol = Protocol(trials=1, robots=4, duration=900.0, options={**DEFAULT_OPTIONS, "learner": learner})
    text = "\n".join(_departures(protocol, LearnerParams().q_learning))
    assert expected in text


def test_world_overrides_reach_the_trial_and_robustness_adds_its_noise(monkeypatch: pytest.MonkeyPatch) -> None:
    from nerd_herd_ros.experiments import learning
    from nerd_herd_ros.experiments.robustness import run_learning_trial

    built: list[dict] = []
    original = learning.world_config

    def spy(config: dict, start: str) -> dict:
        built.append(original(config, start))
        return built[-1]

    monkeypatch.setattr(learning, "world_config", spy)
    cfg = dict(learning.DEFAULT_OPTIONS, robots=2, duration=1.0, strategy="progress", sample=1.0,
               world={"sensors.ir_noise": 0.02, "radio": {"heading_noise": 0.3}})
    run_learning_trial({**cfg, "radio_loss": 0.75, "position_noise": 0.2}, 0)
    learning.LearningExperiment().trial(cfg, 0)
    robust, plain = built
    assert robust["radio"] == {"loss": 0.75, "position_noise": 0.2, "heading_noise": 0.3}
    assert plain["radio"] == {"heading_noise": 0.3}
    assert robust["sensors"]["ir_noise"] == plain["sensors"]["ir_noise"] == 0.02
    assert robust["arena"] == plain["arena"] and robust["arena"]["width"] == learning.DEFAULT_OPTIONS["arena"]
