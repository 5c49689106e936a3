"""``nerd_herd experiment``: bad overrides are refused before any trial runs, with the option named (exit 2)."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import pytest

from nerd_herd_ros.experiments import Protocol
from nerd_herd_ros.experiments.base import Analysis, Experiment

BAD_OVERRIDES = [
    (["--set", "arena=[1,"], r"arena: the value '\[1,' is not valid YAML"),
    (["--set", "arena=foo"], "option arena: expected float"),
    (["--set", "arena=.nan"], "option arena: expected a finite number"),
    (["--set", "arena=.inf"], "option arena: expected a finite number"),
    (["--set", "variants=1"], "option variants: expected true or false"),
    (["--set", "sizes=3"], "option sizes: expected a list"),
    (["--set", "sizes=[2.5]"], r"option sizes\[0\]: expected an integer"),
    (["--set", "sizes=[]"], r"options sizes=\[\]\): no group size"),
    (["--set", "sizes=[-1]"], r"dispersion: option sizes\[0\]: -1 is outside the allowed range \(>= 1\)"),
    (["--duration", "inf"], "duration must be finite positive"),
    (["--duration", "nan"], "duration must be finite positive"),
    (["--duration", "0"], "duration must be finite positive"),
    (["--seed", "-1"], "seed must be a non-negative integer"),
    # options outside the experiment's declared ranges (before any trial), not only inside a trial or its analysis
    # (every option of every experiment: test_experiments_option_ranges.py)
    (["foraging", "--set", "sample=0"], r"foraging: option sample: 0.0 is outside the allowed range \(> 0 s\)"),
    (["foraging", "--set", "sample=-30"], r"option sample: -30.0 is outside the allowed range \(> 0 s\)"),
    (["learning", "--set", "start=sideways"],
     r"learning: option start: 'sideways' is not allowed \(allowed: one of home, random, either\)"),
]


@pytest.mark.parametrize(("extra", "message"), BAD_OVERRIDES, ids=[" ".join(b[0]) for b in BAD_OVERRIDES])
def test_bad_overrides_exit_2_naming_the_option(tmp_path: Path, capsys: pytest.CaptureFixture[str],
                                                extra: list[str], message: str) -> None:
    import re

    from nerd_herd_ros.cli import main

    out = tmp_path / "out"
    name = "dispersion"
    if extra[0] in ("foraging", "learning"):
        name, extra = extra[0], extra[1:]
    try:
        code = main(["experiment", name, "--out", str(out), "--trials", "1", "--duration", "5", "--quiet",
                     *extra])
    except SystemExit as exc:  # argparse's own errors
        code = exc.code
    err = capsys.readouterr().err
    assert code == 2, err
    assert re.search(message, err), err
    assert "Traceback" not in err
    assert not out.exists()  # refused before anything was written


P = Protocol(trials=2, robots=3, duration=10.0,
             options={"arena": 5.0, "n": 3, "flag": True, "name": "x", "sizes": [1, 2], "pile": [1.0],
                      "d": {"a": 0.5, "b": [1, 2]}, "free": {}, "anything": None})

GOOD_OPTIONS = [
    ("arena", 4, 4.0),
    ("n", 4.0, 4),
    ("sizes", [3], [3]),
    ("sizes", [], []),
    ("d", {"a": 1}, {"a": 1.0}),
    ("free", {"world": {"arena": {"width": 3}}}, {"world": {"arena": {"width": 3}}}),
    ("anything", "whatever", "whatever"),
]


@pytest.mark.parametrize(("key", "value", "expected"), GOOD_OPTIONS)
def test_good_options_are_converted_to_the_default_kind(key: str, value: object, expected: object) -> None:
    got = P.replaced(options={key: value}).options[key]
    assert got == expected and type(got) is type(expected)


BAD_OPTIONS = [
    ("arena", "foo", "option arena: expected float"),
    ("arena", float("nan"), "finite"),
    ("arena", True, "expected float"),
    ("n", 2.5, "expected an integer"),
    ("flag", "yes", "expected true or false"),
    ("name", 3, "expected a string"),
    ("sizes", {"a": 1}, "expected a list"),
    ("pile", [float("inf")], r"pile\[0\]: expected a finite number"),
    ("d", [1], "expected a mapping"),
    ("d", {"b": [1.5]}, r"d\.b\[0\]: expected an integer"),
    ("free", {"x": float("nan")}, r"free\.x: expected a finite number"),
    ("anything", [float("-inf")], "finite"),
]


@pytest.mark.parametrize(("key", "value", "message"), BAD_OPTIONS)
def test_bad_options_name_the_option(key: str, value: object, message: str) -> None:
    with pytest.raises(ValueError, match=message):
        P.replaced(options={key: value})


def test_checked_option_leaves_the_default_alone() -> None:
    from nerd_herd_ros.experiments.base import checked_option

    default = [1, 2]
    assert checked_option("x", [3], default) == [3] and default == [1, 2]


@pytest.mark.parametrize("duration", [float("inf"), float("nan"), 0.0, -1.0])
def test_protocol_duration_must_be_finite_and_positive(duration: float) -> None:
    with pytest.raises(ValueError, match="duration"):
        P.replaced(duration=duration)


class _RefusingWorld(Experiment):
    """A trial that builds its world from an option, as the real experiments do (``SimConfig`` refuses it)."""

    name = "refusing"
    title = "a trial whose world refuses an option"
    claim = "nothing"
    protocol = Protocol(trials=2, robots=1, duration=1.0, options={"arena": 5.0})

    def trial(self, config: dict[str, Any], seed: int) -> dict[str, Any]:
        from nerd_herd_ros.params import build
        from nerd_herd_ros.sim.config import SimConfig

        build(SimConfig, {"arena": {"width": config["arena"], "height": config["arena"]}})
        return {"metric": 1.0}

    def analyse(self, rows: list[dict[str, Any]], protocol: Protocol, out_dir: Path) -> Analysis:
        return Analysis(headline={}, verdict="reproduced", section="body")


@pytest.mark.parametrize("jobs", ["1", "2"])
def test_an_option_a_trial_refuses_exits_2_without_a_traceback(tmp_path: Path, monkeypatch: pytest.MonkeyPatch,
                                                             capsys: pytest.CaptureFixture[str], jobs: str) -> None:
    import re

    from nerd_herd_ros.cli import main
    from nerd_herd_ros.experiments import registry

    monkeypatch.setattr(registry, "get", lambda name: _RefusingWorld())
    out = tmp_path / "out"
    code = main(["experiment", "refusing", "--out", str(out), "--jobs", jobs, "--quiet", "--set", "arena=-1"])
    err = capsys.readouterr().err
    assert code == 2, err
    assert "invalid configuration" in err and "arena.width: -1.0 is outside the allowed range" in err, err
    assert re.search(r"trial [01] of cell 0 refused", err) and "Traceback" not in err  # either may fail first
    assert not (out / "refusing").exists() and list(out.iterdir()) == []  # nothing half written


IMPOSSIBLE_STARTS = [
    (["following", "--set", "spacing=400"], "the options put robot 0 where it cannot start"),
    (["dispersion", "--set", "sizes=[3]", "--set", "spacing=400"], "the options put robot 0 where it cannot start"),
    (["homing", "--set", "sizes=[1]", "--set", "start_margin=100"], "cannot place 1 robots"),
    (["homing", "--set", "sizes=[3]", "--set", "start_clearance=100"], "cannot place 3 robots 100.0 m apart"),
]


@pytest.mark.parametrize(("args", "message"), IMPOSSIBLE_STARTS, ids=[" ".join(a[0]) for a in IMPOSSIBLE_STARTS])
def test_options_in_range_that_leave_no_start_exit_2(tmp_path: Path, capsys: pytest.CaptureFixture[str],
                                                     args: list[str], message: str) -> None:
    """Each value is within its own range, but together they put a robot outside the arena: a traceback
    (RuntimeError, exit 1) before, now the trial's configuration is refused like any other."""
    from nerd_herd_ros.cli import main

    out = tmp_path / "out"
    code = main(["experiment", args[0], "--out", str(out), "--trials", "1", "--duration", "5", "--jobs", "1",
                 "--quiet", *args[1:]])
    err = capsys.readouterr().err
    assert code == 2, err
    assert "refused its configuration" in err and message in err and "Traceback" not in err, err
    assert not out.exists() or list(out.iterdir()) == []
