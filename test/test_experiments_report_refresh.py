"""REPORT.md follows an experiment that is run (or reanalysed) again on its own into the report's directory:
its section and verdict are replaced, the other experiments' sections are kept as they were."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import pytest

from nerd_herd_ros.experiments import runner
from nerd_herd_ros.experiments.base import FIGDIR, Analysis, Experiment, Protocol


class Scored(Experiment):
    """A tiny experiment whose verdict and figure follow the ``value`` option."""

    name = "scored"
    title = "a scored fake"
    claim = "value above 1 reproduces"
    protocol = Protocol(trials=2, robots=1, duration=1.0, options={"value": 1.0})

    def cells(self, protocol: Protocol) -> list[dict[str, Any]]:
        return [{"cell": 0}]

    def trial(self, config: dict[str, Any], seed: int) -> dict[str, Any]:
        return {"metric": float(config["value"])}

    def analyse(self, rows: list[dict[str, Any]], protocol: Protocol, out_dir: Path) -> Analysis:
        value = rows[0]["metric"]
        (out_dir / "figure.png").write_bytes(b"png")
        (out_dir / "table.md").write_text("| a |\n")
        verdict = "reproduced" if value > 1 else "differs"
        return Analysis(headline={"value": value}, verdict=verdict,
                        section=f"measured {value:g}. ![fig]({FIGDIR}figure.png) [table]({FIGDIR}table.md) "
                                "[thesis](https://example.org/x.pdf) [up](#scored)",
                        figures=["figure.png", "table.md"])


class Second(Scored):
    name = "second"
    title = "another fake"


def _all(out: Path, **kw: Any) -> list[runner.RunResult]:
    return runner.run_many([Scored(), Second()], out=out, seed=1, jobs=1, progress=False, echo=False, **kw)


def _section(report: str, name: str) -> str:
    start = report.index(f'<a id="{name}"></a>')
    nxt = report.find('<a id="', start + 1)
    return report[start:] if nxt < 0 else report[start:nxt]


def test_rebuilding_without_changes_gives_the_same_sections(tmp_path: Path) -> None:
    out = tmp_path / "out"
    results = _all(out)
    before = (out / "REPORT.md").read_text()
    assert runner.refresh_report(out, "scored") == out / "REPORT.md"
    after = (out / "REPORT.md").read_text()
    assert after == runner.report_markdown(results, sum(r.trials_elapsed for r in results), rebuilt=True)
    for name in ("scored", "second"):  # the links to the experiment's own files get its directory back
        assert _section(after, name) == _section(before, name)
        assert "](https://example.org/x.pdf)" in _section(after, name) and f"]({name}/figure.png)" in after
    assert before.split("Total wall-clock")[0] == after.split("Total wall-clock")[0]  # the same index
    assert "rebuilt from their directories" in after and not (out / "REPORT.md.tmp").exists()


def test_one_experiment_rerun_alone_replaces_its_section_and_verdict(tmp_path: Path) -> None:
    out = tmp_path / "out"
    _all(out)
    before = (out / "REPORT.md").read_text()
    assert "| [scored](#scored) | differs | 2 |" in before
    runner.run(Scored(), out=out, seed=1, jobs=1, trials=3, options={"value": 2.0}, progress=False, echo=False)
    runner.refresh_report(out, "scored")
    after = (out / "REPORT.md").read_text()
    assert "| [scored](#scored) | reproduced | 3 |" in after and "| [second](#second) | differs | 2 |" in after
    assert "measured 2." in _section(after, "scored") and "measured 1." not in _section(after, "scored")
    assert _section(after, "second") == _section(before, "second")
    assert after.index("[scored](#scored)") < after.index("[second](#second)")  # the report's order is kept


def test_an_experiment_the_report_did_not_list_is_added(tmp_path: Path) -> None:
    out = tmp_path / "out"
    runner.run_many([Scored()], out=out, seed=1, jobs=1, progress=False, echo=False)
    runner.run(Second(), out=out, seed=1, jobs=1, progress=False, echo=False)
    runner.refresh_report(out, "second")
    report = (out / "REPORT.md").read_text()
    assert report.index("[scored](#scored)") < report.index("[second](#second)")
    assert "](second/figure.png)" in report


def test_no_report_no_new_report(tmp_path: Path) -> None:
    out = tmp_path / "out"
    runner.run(Scored(), out=out, seed=1, jobs=1, progress=False, echo=False)
    assert runner.refresh_report(out, "scored") is None
    assert not (out / "REPORT.md").exists()


def test_a_report_this_tool_did_not_write_is_left_alone(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "out"
    runner.run(Scored(), out=out, seed=1, jobs=1, progress=False, echo=False)
    (out / "REPORT.md").write_text("my own notes\n")
    assert runner.refresh_report(out, "scored") is None
    assert (out / "REPORT.md").read_text() == "my own notes\n"
    assert "has no experiment index" in capsys.readouterr().err


@pytest.mark.parametrize(("damage", "message"), [
    (lambda d: (d / "summary.json").unlink(), "summary.json: missing"),
    (lambda d: (d / "section.md").unlink(), "section.md: missing"),
    (lambda d: (d / "summary.json").write_text("{"), "not valid JSON"),
    (lambda d: (d / "summary.json").write_text(json.dumps({"verdict": "x"})), "not a finished run's"),
    (lambda d: (d / "summary.json").write_text(json.dumps(
        {**json.loads((d / "summary.json").read_text()), "experiment": "scored"})), "a run of 'scored'"),
], ids=["no-summary", "no-section", "bad-json", "no-timing", "other-experiment"])
def test_an_unreadable_directory_keeps_the_section_the_report_had(tmp_path: Path,
                                                                   capsys: pytest.CaptureFixture[str],
                                                                   damage: Any, message: str) -> None:
    """It used to be dropped from the report, and a later rebuild (its directory back) no longer listed it."""
    out = tmp_path / "out"
    _all(out)
    before = (out / "REPORT.md").read_text()
    capsys.readouterr()
    damage(out / "second")
    runner.run(Scored(), out=out, seed=1, jobs=1, options={"value": 2.0}, progress=False, echo=False)
    runner.refresh_report(out, "scored")
    report = (out / "REPORT.md").read_text()
    err = capsys.readouterr().err
    assert "keeps its earlier second section" in err and message in err, err
    assert _section(report, "second") == _section(before, "second")  # links and all, as it was
    row = next(line for line in before.splitlines() if line.startswith("| [second]"))
    assert row in report and "| [scored](#scored) | reproduced |" in report


def test_the_updated_experiment_unreadable_is_left_out(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "out"
    _all(out)
    capsys.readouterr()
    (out / "scored" / "summary.json").unlink()
    runner.refresh_report(out, "scored")
    report = (out / "REPORT.md").read_text()
    assert "scored left out of" in capsys.readouterr().err  # its old section would no longer be true
    assert "[scored](#scored)" not in report and "[second](#second)" in report


def test_cli_single_run_and_reanalyse_update_the_report(tmp_path: Path, monkeypatch: pytest.MonkeyPatch,
                                                       capsys: pytest.CaptureFixture[str]) -> None:
    from nerd_herd_ros.cli import main
    from nerd_herd_ros.experiments import registry

    fakes = {"scored": Scored, "second": Second}
    monkeypatch.setattr(registry, "names", lambda: list(fakes))
    monkeypatch.setattr(registry, "get", lambda name: fakes[name]())
    out = tmp_path / "out"
    assert main(["experiment", "all", "--out", str(out), "--jobs", "1", "--quiet"]) == 0
    assert "| [second](#second) | differs |" in (out / "REPORT.md").read_text()
    capsys.readouterr()
    assert main(["experiment", "second", "--out", str(out), "--jobs", "1", "--quiet", "--set", "value=3"]) == 0
    assert f"{out / 'REPORT.md'} updated" in capsys.readouterr().out
    report = (out / "REPORT.md").read_text()
    assert "| [second](#second) | reproduced |" in report and "measured 3." in report
    (out / "second" / "section.md").write_text("edited\n")  # --reanalyse rewrites it, and the report follows
    assert main(["experiment", "second", "--reanalyse", "--out", str(out)]) == 0
    assert "measured 3." in (out / "REPORT.md").read_text() and "edited" not in (out / "REPORT.md").read_text()
