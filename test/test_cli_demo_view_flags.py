"""``nerd_herd demo --headless`` checks its flags as the ROS path does (FleetConfig); ``nerd_herd view``'s
numeric flags must be finite and positive.  Bad values exit 2 with the flag named, never a traceback."""

from __future__ import annotations

from pathlib import Path

import pytest

DEMO_BAD = [
    (["--duration", "-5"], "fleet.duration: -5.0 is outside"),
    (["--duration", "0"], "fleet.duration: 0.0 is outside"),
    (["--duration", "nan"], "fleet.duration: expected a finite number"),
    (["--duration", "inf"], "fleet.duration: expected a finite number"),
    (["--task", "bogus"], "fleet.task: 'bogus' is not one of"),
    (["--robots", "0"], "fleet.robots: 0 is outside"),
    (["--seed", "-1"], "fleet.seed: -1 is outside"),
]


def _main(argv: list[str]) -> int:
    from nerd_herd_ros.cli import main

    try:
        return main(argv)
    except SystemExit as exc:  # argparse's errors
        return int(exc.code)


@pytest.mark.parametrize(("extra", "message"), DEMO_BAD, ids=[" ".join(b[0]) for b in DEMO_BAD])
def test_headless_demo_rejects_bad_flags(tmp_path: Path, capsys: pytest.CaptureFixture[str], extra: list[str],
                                         message: str) -> None:
    code = _main(["demo", "--headless", "--quiet", "--out", str(tmp_path / "demo"), *extra])
    err = capsys.readouterr().err
    assert code == 2, err
    assert message in err and "Traceback" not in err


def test_headless_demo_runs_with_good_flags(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    code = _main(["demo", "--headless", "--quiet", "--robots", "2", "--duration", "1", "--task", "safe_wander",
                  "--out", str(tmp_path / "demo")])
    out = capsys.readouterr().out
    assert code == 0
    assert "2 robots, task safe_wander, 1 s simulated, headless" in out
    # --out was silently ignored: now the run says it writes nothing there
    assert f"no bag or picture is written (nothing goes to {tmp_path / 'demo'}" in out
    assert not (tmp_path / "demo").exists()


VIEW_BAD = [
    ("--dpi", "0"), ("--dpi", "-1"), ("--dpi", "nan"), ("--dpi", "inf"), ("--dpi", "x"),
    ("--width", "-1"), ("--width", "0"), ("--width", "nan"),
    ("--trail", "-5"), ("--trail", "0"), ("--trail", "nan"),
    ("--fps", "0"), ("--fps", "nan"), ("--fps", "inf"),
    ("--max-frames", "0"), ("--start", "nan"), ("--end", "inf"),
]


@pytest.mark.parametrize(("flag", "value"), VIEW_BAD)
def test_view_rejects_bad_numbers_naming_the_flag(tmp_path: Path, capsys: pytest.CaptureFixture[str], flag: str,
                                                  value: str) -> None:
    code = _main(["view", str(tmp_path / "no_such_bag"), flag, value])
    err = capsys.readouterr().err
    assert code == 2, err
    assert f"argument {flag}" in err and "Traceback" not in err


@pytest.mark.parametrize("extra", [["--width", "1e6"], ["--dpi", "100000"], ["--width", "100", "--dpi", "200"]])
def test_view_refuses_a_picture_too_large_to_draw(tmp_path: Path, capsys: pytest.CaptureFixture[str],
                                                  extra: list[str]) -> None:
    """matplotlib's ValueError (image too large) or a MemoryError traceback before."""
    code = _main(["view", str(tmp_path / "no_such_bag"), *extra])
    err = capsys.readouterr().err
    assert code == 2, err
    assert "px wide; at most 16384 px" in err and "Traceback" not in err


@pytest.mark.parametrize(("flag", "value"), [("--delay", "-1"), ("--delay", "nan"), ("--rate", "0"),
                                             ("--rate", "-2"), ("--rate", "inf")])
def test_play_rejects_bad_numbers_naming_the_flag(tmp_path: Path, capsys: pytest.CaptureFixture[str], flag: str,
                                                  value: str) -> None:
    """A negative or NaN --delay was accepted (and quietly read as no delay)."""
    code = _main(["play", str(tmp_path / "no_such_bag"), flag, value])
    err = capsys.readouterr().err
    assert code == 2, err
    assert f"{flag}: expected" in err and "Traceback" not in err
