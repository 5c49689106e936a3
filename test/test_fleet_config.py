"""Fleet files: defaults, overrides, and errors that name the field."""

from __future__ import annotations

from pathlib import Path

import pytest
import yaml

from nerd_herd_ros.fleet import FleetConfig, load_fleet
from nerd_herd_ros.params import ConfigError, flatten

REPO = Path(__file__).resolve().parent.parent


def test_shipped_fleet_file_is_the_default() -> None:
    ff = load_fleet(REPO / "config" / "fleet.yaml")
    assert flatten(ff.fleet) == flatten(FleetConfig())
    # `nerd_herd fleet --help`: the built-in defaults are written out in config/fleet.yaml, every field.
    written = yaml.safe_load((REPO / "config" / "fleet.yaml").read_text())["fleet"]
    assert set(written) == set(flatten(FleetConfig()))


def test_flags_override_the_file(tmp_path: Path) -> None:
    f = tmp_path / "f.yaml"
    f.write_text(yaml.safe_dump({"fleet": {"robots": 3, "task": "flock"}, "world": {"arena": {"width": 6.0}}}))
    ff = load_fleet(f, {"robots": 9, "task": None})
    assert ff.fleet.robots == 9 and ff.fleet.task == "flock"
    w = ff.world_config()
    assert w.robots.count == 9 and w.arena.width == 6.0


def test_learners_follow_the_task() -> None:
    assert load_fleet(None, {"task": "learned"}).with_learners
    assert not load_fleet(None, {"task": "forage"}).with_learners
    assert load_fleet(None, {"task": "forage", "learners": "yes"}).with_learners


@pytest.mark.parametrize(
    ("doc", "field"),
    [
        ({"fleet": {"robots": 0}}, "fleet.robots"),
        ({"fleet": {"task": "dance"}}, "fleet.task"),
        ({"fleet": {"mode": "sometimes"}}, "fleet.mode"),
        ({"fleet": {"picture": "x.png"}}, "fleet.picture"),
        ({"world": {"radio": {"loss": 2.0}}}, "radio.loss"),
        ({"behavior": {"avoid": {"nonsense": 1}}}, "behavior.avoid.nonsense"),
        ({"learner": {"strategy": "guessing"}}, "learner.strategy"),
        ({"fleets": {}}, "fleets"),
        ({"world": [1, 2]}, "world"),
    ],
)
def test_bad_fleet_files_name_the_field(tmp_path: Path, doc: dict, field: str) -> None:
    f = tmp_path / "f.yaml"
    f.write_text(yaml.safe_dump(doc))
    with pytest.raises(ConfigError) as err:
        load_fleet(f)
    assert str(err.value).startswith(field), str(err.value)
