"""Every experiment option has a declared range: a value outside it exits 2 with one line naming the experiment,
the option, the value and the allowed range, before any trial runs; every default (and the edge values the
ranges allow) passes."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import pytest

from nerd_herd_ros.experiments import registry, runner
from nerd_herd_ros.experiments.base import ARENA_SIDE, Range, check_ranges, describe_range

#: (experiment, --set value, the message after "nerd_herd experiment: EXPERIMENT: option ") -- at least one per
#: checked option.
BAD = [
    ("following", "arena=0.5", "arena: 0.5 is outside the allowed range (in [1, 500] m)"),
    ("following", "sizes=[1]", "sizes[0]: 1 is outside the allowed range (>= 2)"),
    ("following", "spacing=0", "spacing: 0.0 is outside the allowed range (> 0 m)"),
    ("following", "delta_follow=-1", "delta_follow: -1.0 is outside the allowed range (> 0 m)"),
    ("following", "theta=4", "theta: 4.0 is outside the allowed range (in (0, 3.14159] rad)"),
    ("following", "grace=-1", "grace: -1.0 is outside the allowed range (>= 0 s)"),
    ("following", "nearly_identical=-0.1", "nearly_identical: -0.1 is outside the allowed range (>= 0)"),
    ("dispersion", "arena=-1", "arena: -1.0 is outside the allowed range (in [1, 500] m)"),
    ("dispersion", "delta=0", "delta: 0.0 is outside the allowed range (> 0 m)"),
    ("dispersion", "sizes=[0]", "sizes[0]: 0 is outside the allowed range (>= 1)"),
    ("dispersion", "spacing=-1", "spacing: -1.0 is outside the allowed range (> 0 m)"),
    ("dispersion", "margin=-0.1", "margin: -0.1 is outside the allowed range (>= 0 m)"),
    ("aggregation", "arena=501", "arena: 501.0 is outside the allowed range (in [1, 500] m)"),
    ("aggregation", "delta=-0.6", "delta: -0.6 is outside the allowed range (> 0 m)"),
    ("aggregation", "sizes=[0, 3]", "sizes[0]: 0 is outside the allowed range (>= 1)"),
    ("aggregation", "algorithm=neighbor",
     "algorithm: 'neighbor' is not allowed (allowed: one of centroid, two_nearest, potential)"),
    ("aggregation", "stop_when=sometimes",
     "stop_when: 'sometimes' is not allowed (allowed: one of centroid, nearest, never)"),
    ("homing", "arena=0", "arena: 0.0 is outside the allowed range (in [1, 500] m)"),
    ("homing", "home=0", "home: 0.0 is outside the allowed range (> 0 m)"),
    ("homing", "sizes=[-3]", "sizes[0]: -3 is outside the allowed range (>= 1)"),
    ("homing", "start_clearance=-0.5", "start_clearance: -0.5 is outside the allowed range (>= 0 m)"),
    ("homing", "start_margin=-1", "start_margin: -1.0 is outside the allowed range (>= 0 m)"),
    ("homing", "trail_every=0", "trail_every: 0.0 is outside the allowed range (> 0 s)"),
    ("flocking", "length=0", "length: 0.0 is outside the allowed range (in [1, 500] m)"),
    ("flocking", "width=-6", "width: -6.0 is outside the allowed range (in [1, 500] m)"),
    ("flocking", "home_side=0", "home_side: 0.0 is outside the allowed range (> 0 m)"),
    ("flocking", "race_sizes=[0]", "race_sizes[0]: 0 is outside the allowed range (>= 1)"),
    ("flocking", "stability_sizes=[1]", "stability_sizes[0]: 1 is outside the allowed range (>= 2)"),
    ("flocking", "barrier_robots=1", "barrier_robots: 1 is outside the allowed range (>= 2)"),
    ("flocking", "barrier_trials=-1", "barrier_trials: -1 is outside the allowed range (>= 0)"),
    ("flocking", "sample=-1", "sample: -1.0 is outside the allowed range (> 0 s)"),
    ("foraging", "sizes=[0]", "sizes[0]: 0 is outside the allowed range (>= 1)"),
    ("foraging", "arena=0.9", "arena: 0.9 is outside the allowed range (in [1, 500] m)"),
    ("foraging", "home=-1", "home: -1.0 is outside the allowed range (> 0 m)"),
    ("foraging", "pucks=0", "pucks: 0 is outside the allowed range (>= 1)"),
    ("foraging", "pile=[2.6]", "pile: [2.6] has 1 item (allowed: 2 items, each >= 0 m)"),
    ("foraging", "pile=[-1, 2]", "pile[0]: -1.0 is outside the allowed range (>= 0 m)"),
    ("foraging", "pile_radius=0", "pile_radius: 0.0 is outside the allowed range (> 0 m)"),
    ("foraging", "start_side=0", "start_side: 0.0 is outside the allowed range (> 0 m)"),
    ("foraging", "sample=0", "sample: 0.0 is outside the allowed range (> 0 s)"),
    ("docking", "sizes=[0]", "sizes[0]: 0 is outside the allowed range (>= 1)"),
    ("docking", "width=0", "width: 0.0 is outside the allowed range (in [1, 500] m)"),
    ("docking", "height=-2", "height: -2.0 is outside the allowed range (in [1, 500] m)"),
    ("docking", "edge_y=0", "edge_y: 0.0 is outside the allowed range (> 0 m)"),
    ("docking", "parked_band=-0.3", "parked_band: -0.3 is outside the allowed range (> 0 m)"),
    ("docking", "hold=-1", "hold: -1.0 is outside the allowed range (> 0 s)"),
    ("docking", "sample=0", "sample: 0.0 is outside the allowed range (> 0 s)"),
    ("docking", "avoid_variants=[-0.35]", "avoid_variants[0]: -0.35 is outside the allowed range (> 0 m)"),
    ("docking", "variant_trials=-1", "variant_trials: -1 is outside the allowed range (>= 0)"),
    ("learning", "arena=0", "arena: 0.0 is outside the allowed range (in [1, 500] m)"),
    ("learning", "home=0", "home: 0.0 is outside the allowed range (> 0 m)"),
    ("learning", "pucks=0", "pucks: 0 is outside the allowed range (>= 1)"),
    ("learning", "pile_radius=-0.3", "pile_radius: -0.3 is outside the allowed range (> 0 m)"),
    ("learning", "start=sideways", "start: 'sideways' is not allowed (allowed: one of home, random, either)"),
    ("learning", "day=0", "day: 0.0 is outside the allowed range (> 0 s)"),
    ("learning", "night=-1", "night: -1.0 is outside the allowed range (>= 0 s)"),
    ("learning", "rate=0.5", "rate: 0.5 is outside the allowed range (in [1, 100] Hz)"),
    ("learning", "intruder_radius=-1", "intruder_radius: -1.0 is outside the allowed range (>= 0 m)"),
    ("learning", "scaling=-1", "scaling: -1 is outside the allowed range (>= 0)"),
    ("learning", "sample=-1", "sample: -1.0 is outside the allowed range (> 0 s)"),
    ("density", "sizes=[1]", "sizes[0]: 1 is outside the allowed range (>= 2)"),
    ("density", "arena=0", "arena: 0.0 is outside the allowed range (in [1, 500] m)"),
    ("robustness", "radio_loss=[1.5]", "radio_loss[0]: 1.5 is outside the allowed range (in [0, 1])"),
    ("robustness", "position_noise=[-0.1]", "position_noise[0]: -0.1 is outside the allowed range (in [0, 5] m)"),
    ("robustness", "ir_noise=[2]", "ir_noise[0]: 2.0 is outside the allowed range (in [0, 1] m)"),
    ("robustness", "bounds={radio_loss: -1}", "bounds.radio_loss: -1.0 is outside the allowed range (in [0, 1])"),
    ("robustness", "bounds={nope: 1}", "bounds.nope: unknown key (known: radio_loss, position_noise, ir_noise)"),
    ("robustness", "margin=-0.25", "margin: -0.25 is outside the allowed range (>= 0)"),
    ("robustness", "trials_slow=-1", "trials_slow: -1 is outside the allowed range (>= 0)"),
    ("robustness", "trials_criteria=-1", "trials_criteria: -1 is outside the allowed range (>= 0)"),
    ("robustness", "follow_robots=1", "follow_robots: 1 is outside the allowed range (>= 2)"),
    ("robustness", "follow_duration=0", "follow_duration: 0.0 is outside the allowed range (> 0 s)"),
    ("robustness", "flock_robots=1", "flock_robots: 1 is outside the allowed range (>= 2)"),
    ("robustness", "flock_cap=-1", "flock_cap: -1.0 is outside the allowed range (> 0 s)"),
    ("robustness", "forage_robots=0", "forage_robots: 0 is outside the allowed range (>= 1)"),
    ("robustness", "learn_robots=0", "learn_robots: 0 is outside the allowed range (>= 1)"),
    ("robustness", "fail_at=-1", "fail_at: -1.0 is outside the allowed range (>= 0 s)"),
    ("robustness", "scaling={learning: [0]}", "scaling.learning[0]: 0 is outside the allowed range (>= 1)"),
    ("robustness", "scaling={walking: [3]}",
     "scaling.walking: unknown key (known: following, flocking, foraging, learning)"),
    ("robustness", "scaling={following: [1]}", "scaling.following[0]: 1 is outside the allowed range (>= 2)"),
]


@pytest.mark.parametrize(("name", "setting", "message"), BAD, ids=[f"{b[0]} {b[1]}" for b in BAD])
def test_a_value_outside_the_range_exits_2_with_one_line(tmp_path: Path, capsys: pytest.CaptureFixture[str],
                                                         name: str, setting: str, message: str) -> None:
    from nerd_herd_ros.cli import main

    out = tmp_path / "out"
    code = main(["experiment", name, "--out", str(out), "--trials", "1", "--duration", "5", "--quiet",
                 "--set", setting])
    err = capsys.readouterr().err
    assert code == 2, err
    assert err == f"nerd_herd experiment: {name}: option {message}\n"
    assert not out.exists()  # refused before any trial ran or anything was written


def test_experiment_all_refuses_an_out_of_range_option_of_one_of_them(tmp_path: Path,
                                                                      capsys: pytest.CaptureFixture[str]) -> None:
    from nerd_herd_ros.cli import main

    out = tmp_path / "out"
    assert main(["experiment", "all", "--out", str(out), "--quiet", "--set", "hold=-1"]) == 2
    assert capsys.readouterr().err == ("nerd_herd experiment: docking: option hold: -1.0 is outside the allowed "
                                       "range (> 0 s)\n")
    assert not out.exists()


def _checked(spec: object) -> bool:
    return isinstance(spec, Range) and (spec.low is not None or spec.high is not None or bool(spec.choices))


def test_every_option_declares_a_range_and_every_checked_one_has_a_bad_case() -> None:
    covered = {(name, setting.partition("=")[0]) for name, setting, _ in BAD}
    for name in registry.names():
        exp = registry.get(name)
        assert set(exp.option_ranges) == set(exp.protocol.options), name
        for key, spec in exp.option_ranges.items():
            if _checked(spec) or isinstance(spec, dict):
                assert (name, key) in covered, f"{name}: no bad value of option {key} in BAD"


@pytest.mark.parametrize("name", registry.names())
def test_every_default_is_within_its_range(name: str) -> None:
    exp = registry.get(name)
    check_ranges(exp.protocol.options, exp.option_ranges)
    protocol, tasks = runner.check(exp, options=dict(exp.protocol.options))  # the defaults given explicitly
    assert protocol == exp.protocol and tasks
    for key, value in exp.protocol.options.items():  # each is described, in the words `experiment list` shows
        assert describe_range(exp.option_ranges[key], value)


#: Edge values the ranges allow (0 where none makes sense) and values the README and report use.
GOOD = [
    ("following", {"grace": 0, "nearly_identical": 0, "theta": 3.141592653589793, "sizes": [2]}),
    ("dispersion", {"margin": 0, "arena": 1, "variants": False, "optimal": False}),
    ("aggregation", {"arena": 500, "algorithm": "potential", "stop_when": "never"}),
    ("aggregation", {"algorithm": "two_nearest", "stop_when": "nearest"}),
    ("homing", {"start_clearance": 0, "start_margin": 0, "sizes": [1]}),
    ("flocking", {"barrier_trials": 0, "race_sizes": [1], "stability_sizes": [2]}),
    ("foraging", {"pile": [0, 0], "sample": 10.0}),
    ("docking", {"variant_trials": 0, "avoid_variants": [], "sizes": [1]}),
    ("learning", {"scaling": 0, "night": 0, "intruder_radius": 0, "rate": 1, "start": "home"}),
    ("learning", {"rate": 100, "start": "random", "policies": ["table_8_1"], "learner": {"credit": "run"},
                  "world": {"radio.position_noise": 0.0}}),
    ("density", {"sizes": [2]}),
    ("robustness", {"radio_loss": [0, 1], "position_noise": [], "ir_noise": [0, 1], "trials_slow": 0,
                    "trials_criteria": 0, "margin": 0, "fail_at": 0, "bounds": {"radio_loss": 1},
                    "scaling": {"following": [2], "flocking": [1], "foraging": [1], "learning": [2]}}),
]


@pytest.mark.parametrize(("name", "options"), GOOD, ids=[f"{g[0]} {sorted(g[1])}" for g in GOOD])
def test_values_at_the_edge_of_the_ranges_pass(name: str, options: dict[str, object]) -> None:
    exp = registry.get(name)
    protocol, _ = runner.check(exp, options=options)
    assert all(protocol.options[k] == v for k, v in options.items())


def test_the_arena_and_noise_ranges_are_the_simulators() -> None:
    from nerd_herd_ros.sim.config import ArenaConfig, RadioConfig, SensorConfig

    def limits(cls: type, name: str) -> tuple[float, float]:
        md = next(f for f in dataclasses.fields(cls) if f.name == name).metadata
        return md["low"], md["high"]

    assert (ARENA_SIDE.low, ARENA_SIDE.high) == limits(ArenaConfig, "width") == limits(ArenaConfig, "height")
    rb = registry.get("robustness").option_ranges
    learning = registry.get("learning").option_ranges
    for spec, (cls, field) in ((rb["radio_loss"], (RadioConfig, "loss")),
                               (rb["position_noise"], (RadioConfig, "position_noise")),
                               (rb["ir_noise"], (SensorConfig, "ir_noise")),
                               (learning["rate"], (SensorConfig, "rate"))):
        assert isinstance(spec, Range) and (spec.low, spec.high) == limits(cls, field), field


@pytest.mark.parametrize(("spec", "text"), [
    (Range(low=0.0, low_open=True, unit="s"), "> 0 s"),
    (Range(low=1), ">= 1"),
    (Range(high=2.5, high_open=True), "< 2.5"),
    (Range(low=0, high=1), "in [0, 1]"),
    (Range(low=0, high=1, low_open=True, high_open=True), "in (0, 1)"),
    (Range(choices=("a", "b")), "one of a, b"),
    (Range(low=0, length=2, unit="m"), "2 items, each >= 0 m"),
    (Range(note="checked elsewhere"), "checked elsewhere"),
])
def test_range_text(spec: Range, text: str) -> None:
    assert str(spec) == text


@pytest.mark.parametrize(("spec", "value", "ok"), [
    (Range(low=0.0, low_open=True), 0.0, False),
    (Range(low=0.0, low_open=True), 1e-9, True),
    (Range(low=0.0), 0.0, True),
    (Range(high=1.0, high_open=True), 1.0, False),
    (Range(high=1.0), 1.0, True),
    (Range(low=1), [1, 2, 0], False),
    (Range(low=1), {"a": [3], "b": [0]}, False),
    (Range(low=1), {"a": [3]}, True),
    (Range(low=0, length=2), [1, 2, 3], False),
    (Range(choices=("a",)), "b", False),
    (Range(note="x"), {"anything": -1}, True),
])
def test_range_check(spec: Range, value: object, ok: bool) -> None:
    if ok:
        spec.check("option x", value)
    else:
        with pytest.raises(ValueError, match="option x"):
            spec.check("option x", value)


@pytest.mark.parametrize(("setting", "message"), [
    ("world={radio.loss: 2}", "radio.loss: 2.0 is outside the allowed range [0.0, 1.0]"),
    ("behavior={clock.night_length: -1}", "clock.night_length: -1.0 is outside the allowed range"),
    ("learner={nope: 1}", "nope: unknown parameter"),
])
def test_a_nested_config_option_is_left_to_its_config_and_exits_2(tmp_path: Path,
                                                                  capsys: pytest.CaptureFixture[str],
                                                                  setting: str, message: str) -> None:
    from nerd_herd_ros.cli import main

    out = tmp_path / "out"
    code = main(["experiment", "learning", "--out", str(out), "--trials", "1", "--duration", "5", "--jobs", "1",
                 "--quiet", "--set", "scaling=0", "--set", setting])
    err = capsys.readouterr().err
    assert code == 2, err
    assert err.startswith("nerd_herd experiment: invalid configuration: learning: trial 0 of cell 0 refused")
    assert message in err and "Traceback" not in err and err.count("\n") == 1
    assert not (out / "learning").exists()


def test_a_dispersion_pitch_below_the_robots_footprint_exits_2(tmp_path: Path,
                                                                capsys: pytest.CaptureFixture[str]) -> None:
    from nerd_herd_ros.cli import main

    out = tmp_path / "out"
    code = main(["experiment", "dispersion", "--out", str(out), "--trials", "1", "--duration", "5", "--jobs", "1",
                 "--quiet", "--set", "spacing=0.3", "--set", "sizes=[3]", "--set", "variants=false",
                 "--set", "optimal=false"])
    err = capsys.readouterr().err
    assert code == 2, err
    assert "refused" in err and "spacing: 0.3 m is less than the 0.3606 m" in err
    assert "Traceback" not in err and err.count("\n") == 1
    assert not (out / "dispersion").exists()
