"""The experiment runner's results directory: replaced only by a run that succeeded, and reanalysed only
when its files are whole and consistent (a tiny fake experiment, no simulation)."""

from __future__ import annotations

import json
import shutil
from pathlib import Path
from typing import Any

import pytest

from nerd_herd_ros.experiments import runner
from nerd_herd_ros.experiments.base import Analysis, Experiment, Protocol


class FakeExperiment(Experiment):
    name = "fake"
    title = "a fake experiment"
    claim = "nothing"
    protocol = Protocol(trials=2, robots=1, duration=1.0,
                        options={"fail": "", "value": 1.0})  # fail: '', 'trial', 'interrupt' or 'analysis'

    def cells(self, protocol: Protocol) -> list[dict[str, Any]]:
        return [{"cell_value": 1}, {"cell_value": 2}]

    def trial(self, config: dict[str, Any], seed: int) -> dict[str, Any]:
        if config["fail"] == "trial" and config["cell_value"] == 2:
            raise RuntimeError("boom")
        if config["fail"] == "interrupt" and config["cell_value"] == 2:
            raise KeyboardInterrupt
        return {"metric": config["value"] * config["cell_value"], "detail": [seed % 7, 1]}

    def analyse(self, rows: list[dict[str, Any]], protocol: Protocol, out_dir: Path) -> Analysis:
        (out_dir / "figure.txt").write_text(f"{len(rows)} rows\n")
        if protocol.options["fail"] == "analysis":
            raise ValueError("analysis failed")
        return Analysis(headline={"n": len(rows), "sum": sum(r["metric"] for r in rows)}, verdict="reproduced",
                        section="body", figures=["figure.txt"])


def _run(out: Path, **kw: Any) -> runner.RunResult:
    return runner.run(FakeExperiment(), out=out, seed=3, jobs=1, progress=False, echo=False, **kw)


def _snapshot(d: Path) -> dict[str, bytes]:
    return {p.name: p.read_bytes() for p in sorted(d.iterdir())}


@pytest.fixture()
def finished(tmp_path: Path) -> Path:
    """OUT with a finished fake run (4 rows), a REPORT.md and another experiment's directory."""
    out = tmp_path / "out"
    _run(out)
    (out / "REPORT.md").write_text("report\n")
    (out / "other").mkdir()
    (out / "other" / "section.md").write_text("other\n")
    return out


@pytest.mark.parametrize(("failure", "error"), [("trial", RuntimeError), ("interrupt", KeyboardInterrupt),
                                                ("analysis", ValueError)])
def test_a_failing_rerun_leaves_the_finished_results_untouched(finished: Path, failure: str,
                                                                error: type[BaseException]) -> None:
    before = _snapshot(finished / "fake")
    with pytest.raises(error):
        _run(finished, trials=3, options={"fail": failure, "value": 5.0})
    assert _snapshot(finished / "fake") == before
    kept = ["fake.unanalysed"] if failure == "analysis" else []  # finished trials are kept (next test)
    assert sorted(p.name for p in finished.iterdir()) == sorted(["REPORT.md", "fake", "other", *kept])  # no partial
    again = runner.reanalyse(FakeExperiment(), out=finished, echo=False)
    assert len(again.rows) == 4


def test_a_failed_analysis_keeps_the_finished_trials_for_reanalyse(finished: Path,
                                                                   capsys: pytest.CaptureFixture[str]) -> None:
    for k in (1, 2):  # a second failure does not overwrite the first one's trials
        with pytest.raises(ValueError, match="analysis failed"):
            _run(finished, trials=3, options={"fail": "analysis", "value": 5.0 + k})
        kept = finished / ("fake.unanalysed" if k == 1 else "fake.unanalysed-2")
        assert str(kept) in capsys.readouterr().err
        assert len((kept / "trials.jsonl").read_text().splitlines()) == 6
        assert {"config.json", "results.csv", "timing.csv"} <= {p.name for p in kept.iterdir()}
    assert json.loads((finished / "fake.unanalysed" / "trials.jsonl").read_text().splitlines()[0])["metric"] == 6.0
    # once the analysis is fixed, the kept trials are reanalysed in place of the old run
    shutil.rmtree(finished / "fake")
    (finished / "fake.unanalysed").rename(finished / "fake")
    config = json.loads((finished / "fake" / "config.json").read_text())
    config["protocol"]["options"]["fail"] = ""
    (finished / "fake" / "config.json").write_text(json.dumps(config))
    again = runner.reanalyse(FakeExperiment(), out=finished, echo=False)
    assert again.analysis.headline == {"n": 6, "sum": 6.0 * 3 + 12.0 * 3}


def test_a_successful_rerun_replaces_only_its_own_directory(finished: Path) -> None:
    (finished / "fake" / "stale.png").write_text("from an older run")
    result = _run(finished, trials=3, options={"value": 2.0})
    d = finished / "fake"
    assert result.out_dir == d
    assert json.loads((d / "config.json").read_text())["trials"] == 6
    assert len((d / "trials.jsonl").read_text().splitlines()) == 6
    assert not (d / "stale.png").exists()
    assert sorted(p.name for p in finished.iterdir()) == ["REPORT.md", "fake", "other"]
    assert (finished / "other" / "section.md").read_text() == "other\n"
    assert runner.reanalyse(FakeExperiment(), out=finished, echo=False).analysis.headline["n"] == 6


def test_run_many_writes_the_report_beside_the_directories(tmp_path: Path, capsys) -> None:
    out = tmp_path / "out"
    results = runner.run_many([FakeExperiment()], out=out, seed=1, jobs=1, progress=False, echo=False)
    assert (out / "REPORT.md").read_text().count("## fake") == 1
    assert results[0].out_dir == out / "fake" and (out / "fake" / "summary.json").is_file()
    assert sorted(p.name for p in out.iterdir()) == ["REPORT.md", "fake"]


class OtherFake(FakeExperiment):
    name = "other"

    def trial(self, config: dict[str, Any], seed: int) -> dict[str, Any]:
        raise RuntimeError("boom")


def test_run_many_stopped_midway_does_not_leave_an_older_report_as_current(
        finished: Path, capsys: pytest.CaptureFixture[str]) -> None:
    (finished / "REPORT.md").write_text("report of an earlier run\n")
    with pytest.raises(RuntimeError, match="boom"):  # fake runs anew, other's trial fails
        runner.run_many([FakeExperiment(), OtherFake()], out=finished, seed=9, jobs=1, progress=False, echo=False)
    assert not (finished / "REPORT.md").exists()
    assert (finished / "REPORT.md.stale").read_text() == "report of an earlier run\n"
    assert "REPORT.md.stale" in capsys.readouterr().err
    assert json.loads((finished / "fake" / "config.json").read_text())["seed"] == 9  # the new run of fake
    (finished / "REPORT.md").write_text("a newer report\n")  # a second stopped run keeps the first's stale one
    with pytest.raises(RuntimeError, match="boom"):
        runner.run_many([FakeExperiment(), OtherFake()], out=finished, seed=9, jobs=1, progress=False, echo=False)
    assert (finished / "REPORT.md.stale").read_text() == "report of an earlier run\n"
    assert (finished / "REPORT.md.stale-2").read_text() == "a newer report\n"


def test_run_many_failing_at_the_first_experiment_keeps_the_report(finished: Path) -> None:
    with pytest.raises(RuntimeError, match="boom"):  # nothing replaced: the report still matches
        runner.run_many([OtherFake()], out=finished, seed=9, jobs=1, progress=False, echo=False)
    assert (finished / "REPORT.md").read_text() == "report\n" and not (finished / "REPORT.md.stale").exists()


def _truncate(d: Path) -> None:
    text = (d / "trials.jsonl").read_text()
    (d / "trials.jsonl").write_text(text[: len(text.splitlines()[0]) + 10])


def _drop_row(d: Path) -> None:
    lines = (d / "trials.jsonl").read_text().splitlines(keepends=True)
    (d / "trials.jsonl").write_text("".join(lines[:1] + lines[2:]))


def _duplicate_row(d: Path) -> None:
    lines = (d / "trials.jsonl").read_text().splitlines(keepends=True)
    (d / "trials.jsonl").write_text("".join(lines[:1] + lines[:1] + lines[2:]))


def _edit_rows(d: Path, edit: Any) -> None:
    rows = [json.loads(line) for line in (d / "trials.jsonl").read_text().splitlines()]
    for row in rows:
        edit(row)
    (d / "trials.jsonl").write_text("".join(json.dumps(r) + "\n" for r in rows))


def _edit_config(d: Path, edit: Any) -> None:
    config = json.loads((d / "config.json").read_text())
    edit(config)
    (d / "config.json").write_text(json.dumps(config))


DAMAGE = [
    ("missing directory", lambda d: shutil.rmtree(d), r"fake: no results directory"),
    ("empty directory", lambda d: [p.unlink() for p in d.iterdir()], r"config\.json: missing"),
    ("no config.json", lambda d: (d / "config.json").unlink(), r"config\.json: missing"),
    ("broken config.json", lambda d: (d / "config.json").write_text('{"seed": 1,\n'), r"config\.json:2: not valid"),
    ("config.json without protocol", lambda d: (d / "config.json").write_text("{}"), r"config\.json: not a run"),
    ("no trials.jsonl", lambda d: (d / "trials.jsonl").unlink(), r"trials\.jsonl: missing"),
    ("trials.jsonl cut mid-line", _truncate, r"trials\.jsonl:2: not a JSON row"),
    ("empty trials.jsonl", lambda d: (d / "trials.jsonl").write_text(""), r"0 trial rows but config\.json says 4"),
    ("a row deleted", _drop_row, r"trials\.jsonl: 3 trial rows but config\.json says 4"),
    ("a row twice", _duplicate_row, r"trials\.jsonl:2: trial 0 of cell 0 appears twice"),
    ("a row not an object", lambda d: (d / "trials.jsonl").write_text("[1]\n"), r"trials\.jsonl:1: not a trial"),
    ("damaged timing.csv", lambda d: (d / "timing.csv").write_text("cell,trial,wall_s,cpu_s\n0,0,1,1\n0x,1,2,2\n"),
     r"timing\.csv:3: not a timing row"),
    ("timing.csv short row", lambda d: (d / "timing.csv").write_text("cell,trial,wall_s,cpu_s\n0\n"),
     r"timing\.csv:2: not a timing row"),
    ("broken summary.json", lambda d: (d / "summary.json").write_text("{"), r"summary\.json:1: not valid JSON"),
    # whole rows and files, but not what the analysis reads: a KeyError traceback before
    ("a metric gone from every row", lambda d: _edit_rows(d, lambda r: r.pop("metric")),
     r"do not fit the fake analysis \(KeyError: 'metric'\)"),
    ("config.json options emptied", lambda d: _edit_config(d, lambda c: c["protocol"].update(options={})),
     r"do not fit the fake analysis \(KeyError: 'fail'\)"),
]


@pytest.mark.parametrize(("damage", "message"), [d[1:] for d in DAMAGE], ids=[d[0] for d in DAMAGE])
def test_reanalyse_refuses_damaged_results_naming_file_and_line(finished: Path, damage, message: str) -> None:
    d = finished / "fake"
    damage(d)
    before = _snapshot(d) if d.is_dir() else None
    with pytest.raises(runner.ResultsError, match=message):
        runner.reanalyse(FakeExperiment(), out=finished, echo=False)
    if before is not None:
        assert _snapshot(d) == before  # summary.json and section.md not overwritten


def test_cli_reanalyse_of_damaged_results_exits_2(finished: Path, monkeypatch: pytest.MonkeyPatch,
                                                 capsys: pytest.CaptureFixture[str]) -> None:
    from nerd_herd_ros.cli import main
    from nerd_herd_ros.experiments import registry

    monkeypatch.setattr(registry, "get", lambda name: FakeExperiment())
    _drop_row(finished / "fake")
    assert main(["experiment", "fake", "--reanalyse", "--out", str(finished)]) == 2
    err = capsys.readouterr().err
    assert "cannot reanalyse" in err and "3 trial rows but config.json says 4" in err and "Traceback" not in err
    assert main(["experiment", "fake", "--reanalyse", "--out", str(finished / "nowhere")]) == 2
    assert "no results directory" in capsys.readouterr().err


@pytest.mark.parametrize("extra", [["--trials", "3"], ["--robots", "2"], ["--duration", "5"], ["--seed", "0"],
                                   ["--set", "value=2"]])
def test_cli_reanalyse_refuses_protocol_flags_it_would_ignore(finished: Path, monkeypatch: pytest.MonkeyPatch,
                                                              capsys: pytest.CaptureFixture[str],
                                                              extra: list[str]) -> None:
    from nerd_herd_ros.cli import main
    from nerd_herd_ros.experiments import registry

    monkeypatch.setattr(registry, "get", lambda name: FakeExperiment())
    before = _snapshot(finished / "fake")
    assert main(["experiment", "fake", "--reanalyse", "--out", str(finished), *extra]) == 2
    err = capsys.readouterr().err
    assert f"{extra[0]} would have no effect" in err and "Traceback" not in err
    assert _snapshot(finished / "fake") == before
    assert main(["experiment", "fake", "--reanalyse", "--out", str(finished), "--quiet"]) == 0


@pytest.mark.parametrize(("sizes", "text"), [
    ([], "5 robots"),
    ([3, 3], "3 robots"),
    ([2, 3, 2], "2 or 3 robots (by cell; at most 5)"),  # was "5 robots" for `following --robots 5`
    ([1, 2, 4], "1, 2 or 4 robots (by cell; at most 5)"),
])
def test_the_protocol_line_names_the_group_sizes_run(sizes: list[int], text: str) -> None:
    protocol = Protocol(trials=1, robots=5, duration=1.0, options={})
    analysis = Analysis(headline={}, verdict="reproduced", section="body", figures=[])
    rows = [{"cell": k, "trial": 0, "robots": n} for k, n in enumerate(sizes)]
    md = runner.section_markdown(FakeExperiment(), protocol, analysis, 0, 1.0, 1, len(rows), rows)
    assert f"per cell), {text}, 1 simulated s per trial" in md
