"""``nerd_herd experiment``: bad overrides are refused before any trial runs, with the option named (exit 2)."""

from __future__ import annotations

from pathlib import Path

import pytest

from nerd_herd_ros.experiments import Protocol

BAD_OVERRIDES = [
    (["--set", "arena=[1,"], r"arena: the value '\[1,' is not valid YAML"),
    (["--set", "arena=foo"], "option arena: expected float"),
    (["--set", "arena=.nan"], "option arena: expected a finite number"),
    (["--set", "arena=.inf"], "option arena: expected a finite number"),
    (["--set", "variants=1"], "option variants: expected true or false"),
    (["--set", "sizes=3"], "option sizes: expected a list"),
    (["--set", "sizes=[2.5]"], r"option sizes\[0\]: expected an integer"),
    (["--set", "sizes=[]"], r"options sizes=\[\]\): no group size"),
    (["--set", "sizes=[-1]"], r"options sizes=\[-1\]\): no group size"),
    (["--duration", "inf"], "duration must be finite positive"),
    (["--duration", "nan"], "duration must be finite positive"),
    (["--duration", "0"], "duration must be finite positive"),
    (["--seed", "-1"], "seed must be a non-negative integer"),
]


@pytest.mark.parametrize(("extra", "message"), BAD_OVERRIDES, ids=[" ".join(b[0]) for b in BAD_OVERRIDES])
def test_bad_overrides_exit_2_naming_the_option(tmp_path: Path, capsys: pytest.CaptureFixture[str],
                                                extra: list[str], message: str) -> None:
    import re

    from nerd_herd_ros.cli import main

    out = tmp_path / "out"
    try:
        code = main(["experiment", "dispersion", "--out", str(out), "--trials", "1", "--duration", "5", "--quiet",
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
