"""Typed parameters: YAML envelopes, overrides, the shipped default world, the radio codec."""

from __future__ import annotations

import os
import time
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import yaml

from nerd_herd_ros.params import (
    MAX_YAML_BYTES,
    ConfigError,
    build,
    flatten,
    leaf_specs,
    load_yaml,
    merge_overrides,
    ros_parameters,
)
from nerd_herd_ros.radio import PACKET_LEN, NeighborTable, decode, encode, split_payload
from nerd_herd_ros.sim.config import SimConfig
from nerd_herd_ros.worldfile import default_world_yaml, load_world

REPO = Path(__file__).resolve().parent.parent


def test_shipped_world_file_is_the_default_world() -> None:
    shipped = (REPO / "config" / "world.yaml").read_text()
    assert shipped == default_world_yaml(), "regenerate with: nerd_herd config > config/world.yaml"
    assert flatten(load_world(REPO / "config" / "world.yaml")) == flatten(SimConfig())


def test_every_parameter_is_documented() -> None:
    for spec in leaf_specs(SimConfig):
        assert len(spec.description) > 15, spec.name


@pytest.mark.parametrize(
    "document",
    [
        {"/**": {"ros__parameters": {"robots": {"count": 7}}}},
        {"/**": {"ros__parameters": {"robots.count": 7}}},
        {"sim_node": {"ros__parameters": {"robots": {"count": 7}}}},
        {"/nh/sim_node": {"ros__parameters": {"robots": {"count": 7}}}},
        {"robots": {"count": 7}},
    ],
)
def test_params_envelopes(document: dict) -> None:
    assert build(SimConfig, ros_parameters(document, "sim_node")).robots.count == 7


def test_other_nodes_sections_are_ignored() -> None:
    doc = {"/**": {"ros__parameters": {"robots": {"count": 3}}},
           "behavior_node": {"ros__parameters": {"robots": {"count": 9}}}}
    assert build(SimConfig, ros_parameters(doc, "sim_node")).robots.count == 3


def test_overrides_and_node_params_in_world_file(tmp_path: Path) -> None:
    f = tmp_path / "w.yaml"
    f.write_text(yaml.safe_dump({"/**": {"ros__parameters": {"mode": "free", "arena": {"width": 6}}}}))
    cfg = load_world(f, {"robots.count": 11})
    assert cfg.arena.width == 6.0 and isinstance(cfg.arena.width, float) and cfg.robots.count == 11


@pytest.mark.parametrize("text", ["robots: [unclosed", "- a\n- b\n"])
def test_broken_world_files(tmp_path: Path, text: str) -> None:
    f = tmp_path / "w.yaml"
    f.write_text(text)
    with pytest.raises(ConfigError):
        load_world(f)


def test_missing_world_file() -> None:
    with pytest.raises(ConfigError, match="cannot read"):
        load_world("/nonexistent/world.yaml")


# A params file with a misspelt or misplaced key must not validate: ROS ignores undeclared parameters.
BAD_WORLD_FILES = [
    ("robts:\n  count: 3\n", "robts: neither a world field"),
    ("/**:\n  ros__parameters:\n    robts:\n      count: 3\n", "robts: neither a world field"),
    ("sim_nod:\n  ros__parameters:\n    robots:\n      count: 3\n", "no section applies to sim_node"),
    ("/**:\n  ros__parameters:\n    seed: 1\nrobots:\n  count: 99\n", "robots: a plain key beside node sections"),
    ("/**:\n  ros__parameters:\n    seed: 1\n  extra: 2\n", "only ros__parameters"),
    ("/**:\n  ros__parameters: 3\n", "ros__parameters: expected a mapping"),
    ("{robots.count: 3, robots: {count: 4}}\n", "robots.count: given twice"),
    ("robots.count: 3\nrobots: 4\n", "robots: given twice"),
    ("/**:\n  ros__parameters:\n    moed: free\n", "moed: neither"),
    ("robots:\n  1: 2\n", r"robots\.1: a key must be a string"),
    ("robots:\n  count: 3\n  1: 2\n", r"robots\.1: a key must be a string"),
    ("1: 2\n", "1: a key must be a string"),
    ("[" * 5000 + "]" * 5000 + "\n", "nested too deeply"),
    ("a: &x {b: *x}\n", "nested too deeply"),
    (b"56\xad\xcfh1\x00robots: 5", "not UTF-8"),
    ("arena:\n  width: 1" + "0" * 400 + "\n", r"arena\.width: expected a finite number"),
]


@pytest.mark.parametrize(("text", "message"), BAD_WORLD_FILES, ids=[f"bad{k}" for k in range(len(BAD_WORLD_FILES))])
def test_bad_world_files_are_config_errors_naming_file_and_key(tmp_path: Path, text: str | bytes,
                                                                 message: str) -> None:
    f = tmp_path / "w.yaml"
    f.write_bytes(text if isinstance(text, bytes) else text.encode())
    with pytest.raises(ConfigError, match=message) as info:
        load_world(f)
    assert str(info.value).startswith(f"{f}: ")


GOOD_WORLD_FILES = [
    ("robots.count: 3\n", 3),
    ("/**:\n  ros__parameters:\n    robots: {count: 4}\n    mode: free\n    use_sim_time: true\n", 4),
    ("/**:\n  ros__parameters:\n    robots: {count: 4}\nsim_node:\n  ros__parameters:\n    robots.count: 6\n", 6),
    ("/**:\n  ros__parameters:\n    robots: {count: 4}\nbehavior_node:\n  ros__parameters:\n    task: x\n", 4),
    ("/nh/sim_node:\n  ros__parameters:\n    duration: 10.0\n    robots: {count: 2}\n", 2),
    ("/**:\n  ros__parameters:\n", 5),
]


@pytest.mark.parametrize(("text", "robots"), GOOD_WORLD_FILES, ids=[f"good{k}" for k in range(len(GOOD_WORLD_FILES))])
def test_good_world_files(tmp_path: Path, text: str, robots: int) -> None:
    f = tmp_path / "w.yaml"
    f.write_text(text)
    assert load_world(f).robots.count == robots


def test_exponent_notation_is_a_number_as_in_ros_params_files(tmp_path: Path) -> None:
    # ROS 2's params-file parser reads these as doubles; PyYAML's YAML 1.1 reads them as strings
    f = tmp_path / "w.yaml"
    f.write_text("/**:\n  ros__parameters:\n    arena: {width: 5e0, height: 5.5E+0}\n    pucks: {radius: 19e-3}\n"
                 "    robots: {max_speed: .15e0}\n")
    cfg = load_world(f)
    assert (cfg.arena.width, cfg.arena.height, cfg.pucks.radius, cfg.robots.max_speed) == (5.0, 5.5, 0.019, 0.15)
    f.write_text("pucks: {radius: 1e400}\n")
    with pytest.raises(ConfigError, match="pucks.radius: expected a finite number"):
        load_world(f)
    from nerd_herd_ros.params import safe_load

    assert safe_load("[1e3, 12, 0x1F, 1e3a, 1_0e1, e3, '1e3']") == [1000.0, 12, 31, "1e3a", "1_0e1", "e3", "1e3"]
    assert yaml.safe_load("1e3") == "1e3"  # PyYAML's own loader is left alone


def test_experiment_set_reads_exponent_notation_as_a_number() -> None:
    from nerd_herd_ros.commands.experiment import _option

    assert _option("theta=5e-1") == ("theta", 0.5) and _option("pile=[2.6e0, 26E-1]") == ("pile", [2.6, 2.6])


def test_bad_fleet_files_are_config_errors(tmp_path: Path) -> None:
    from nerd_herd_ros.fleet import load_fleet

    for text, message in [("world:\n  robots:\n    1: 2\n", r"world\.robots\.1: a key must be a string"),
                          ("{1: 2, fleet: {}}\n", "1: a key must be a string"),
                          ("[" * 5000 + "\n", "nested too deeply|not valid YAML")]:
        f = tmp_path / "f.yaml"
        f.write_text(text)
        with pytest.raises(ConfigError, match=message):
            load_fleet(f)


def _declared_in_sim_node() -> set[str]:
    """The names sim_node/node.py passes to declare_value (read from the source: no rclpy needed)."""
    import ast

    tree = ast.parse((REPO / "sim_node" / "node.py").read_text())
    return {call.args[1].value for call in ast.walk(tree)
            if isinstance(call, ast.Call) and getattr(call.func, "id", None) == "declare_value"
            and isinstance(call.args[1], ast.Constant)}


def test_node_parameter_list_matches_sim_node_source() -> None:
    from nerd_herd_ros.worldfile import NODE_PARAMETERS, RCLPY_PARAMETERS

    assert _declared_in_sim_node() | set(RCLPY_PARAMETERS) == set(NODE_PARAMETERS)


def test_node_parameter_list_matches_what_sim_node_declares(ros) -> None:
    from nerd_herd_ros.worldfile import NODE_PARAMETERS, world_fields
    from sim_node.node import SimNode

    node = SimNode()
    try:
        declared = {name.split(".")[0] for name in node._parameters}
    finally:
        node.destroy_node()
    assert declared - set(world_fields()) == set(NODE_PARAMETERS)


def test_config_command_without_file_prints_the_default(capsys: pytest.CaptureFixture[str]) -> None:
    from nerd_herd_ros.cli import main

    assert main(["config"]) == 0
    assert capsys.readouterr().out == default_world_yaml()
    assert main(["config", str(REPO / "config" / "world.yaml")]) == 0
    assert "valid: 5 robots" in capsys.readouterr().out


def test_merge_overrides_nested() -> None:
    assert merge_overrides({"a": {"b": 1, "c": 2}}, {"a.c": 3}) == {"a": {"b": 1, "c": 3}}


# -- radio packets --------------------------------------------------------------------------------
def test_packet_round_trip() -> None:
    ids = np.array([0, 7, 300])
    xy = np.array([[0.0, 0.0], [1.23, 4.56], [-2.5, 10.0]])
    pk = encode(ids, xy, np.array([0, 1, 255]))
    assert pk.shape == (3, PACKET_LEN)
    d = decode(pk)
    assert d.valid.all() and d.ids.tolist() == [0, 7, 300] and d.state.tolist() == [0, 1, 255]
    assert np.allclose(d.xy, xy, atol=0.005)


def test_every_single_byte_corruption_is_detected() -> None:
    pk = encode(np.array([5]), np.array([[1.0, 2.0]]), np.array([1]))[0]
    bad = []
    for col in range(PACKET_LEN):
        for flip in range(1, 256):
            p = pk.copy()
            p[col] ^= flip
            bad.append(p)
    assert not decode(np.array(bad)).valid.any()


@pytest.mark.parametrize("shape", [(9, 10), (2, 8), (10,), (1, 2, 9)])
def test_decode_refuses_arrays_that_are_not_packets(shape: tuple[int, ...]) -> None:
    """Rows of the wrong width are not re-cut into 9-byte packets ((9, 10) used to decode as 10 packets)."""
    with pytest.raises(ValueError, match="radio.decode"):
        decode(np.zeros(shape, dtype=np.uint8))


def test_decode_accepts_a_flat_buffer_of_whole_packets() -> None:
    pk = encode(np.array([1, 2]), np.ones((2, 2)), np.zeros(2))
    assert decode(pk.ravel()).ids.tolist() == [1, 2]


def test_encode_rejects_nan_positions() -> None:
    with pytest.raises(ValueError):
        encode(np.array([1]), np.array([[np.nan, 0.0]]), np.array([0]))


def test_split_payload_counts_trailing_bytes() -> None:
    pk = encode(np.array([1, 2]), np.zeros((2, 2)), np.zeros(2)).tobytes()
    packets, extra = split_payload(pk + b"\x01\x02")
    assert packets.shape == (2, PACKET_LEN) and extra == 2


def test_neighbor_table_rejects_and_forgets() -> None:
    table = NeighborTable(own_ids=np.array([0]), max_id=4, stale_after=2.0)
    good = encode(np.array([1, 2]), np.array([[1.0, 1.0], [2.0, 2.0]]), np.array([0, 1]))
    spoof = encode(np.array([0]), np.array([[3.0, 3.0]]), np.array([0]))  # claims the receiver's own id
    unknown = encode(np.array([9]), np.array([[3.0, 3.0]]), np.array([0]))
    garbled = good[:1].copy()
    garbled[0, 4] ^= 0x10
    table.update(0.0, np.zeros(5, dtype=np.int64), np.concatenate([good, spoof, unknown, garbled]))
    assert table.accepted == 2 and table.rejected == 3
    assert table.fresh(1.0)[0].tolist() == [False, True, True, False, False]
    assert table.fresh(3.0)[0].tolist() == [False] * 5
    assert np.allclose(table.xy[0, 2], [2.0, 2.0])


def test_neighbor_table_rejects_unknown_receivers() -> None:
    table = NeighborTable(own_ids=np.array([0, 1]), max_id=4, stale_after=2.0)
    pk = encode(np.array([2, 3]), np.ones((2, 2)), np.zeros(2))
    table.update(0.0, np.array([5, -1]), pk)
    assert table.rejected == 2 and table.accepted == 0


@pytest.mark.parametrize(("make", "message"), [
    (lambda p: p.symlink_to("/dev/zero"), f"more than the {MAX_YAML_BYTES} bytes"),  # read until memory ran out
    (lambda p: p.mkdir(), "a directory, not a file"),
    (lambda p: p.write_bytes(b"#" * (MAX_YAML_BYTES + 1)), "bytes, more than the"),
], ids=["dev-zero", "directory", "too-large"])
def test_load_yaml_refuses_what_is_no_yaml_file_unread(tmp_path: Path, make: Any, message: str) -> None:
    path = tmp_path / "world.yaml"
    make(path)
    with pytest.raises(ConfigError, match=message):
        load_yaml(path)


@pytest.mark.parametrize(("text", "message"), [
    ("seed: 1\nseed: 2\n", r"line 2, column 1: not valid YAML \(found the key 'seed' twice \(first on line 1\)"),
    ("/**:\n  ros__parameters:\n    arena:\n      width: 4.0\n      width: 5.0\n",
     r"line 5, column 7: not valid YAML \(found the key 'width' twice"),
    ("a: [1,\n", r"line 2, column 1: not valid YAML \(expected the node content"),
    ("arena: {width: 4, width: 5}\n", r"line 1, column 19: not valid YAML \(found the key 'width' twice"),
    ("seed: 1\nname: a\x07b\n", r"character 16: not valid YAML \(special characters are not allowed #x0007\)"),
])
def test_load_yaml_errors_are_one_line_with_the_place(tmp_path: Path, text: str, message: str) -> None:
    """A duplicate key silently kept the last value; YAML errors took several lines."""
    path = tmp_path / "w.yaml"
    path.write_text(text)
    with pytest.raises(ConfigError, match=message) as info:
        load_yaml(path)
    assert "\n" not in str(info.value) and str(path) in str(info.value)


def test_merge_keys_may_still_be_overridden() -> None:
    from nerd_herd_ros.params import safe_load

    assert safe_load("base: &b {x: 1, y: 2}\nd:\n  <<: *b\n  x: 5\n")["d"] == {"x": 5, "y": 2}


def test_node_sections_given_twice_are_merged_as_ros_reads_them(tmp_path: Path) -> None:
    """Two params files put together: rcl merges their /**: sections, and so does load_yaml (it refused the
    file for its duplicate key, and before that kept only the second section)."""
    path = tmp_path / "both.yaml"
    path.write_text("/**:\n  ros__parameters:\n    seed: 1\n    arena:\n      width: 3.0\n"
                    "/robot_0/behavior_node:\n  ros__parameters:\n    task: forage\n"
                    "/**:\n  ros__parameters:\n    seed: 2\n    arena:\n      height: 4.0\n")
    assert load_yaml(path) == {"/**": {"ros__parameters": {"seed": 2, "arena": {"width": 3.0, "height": 4.0}}},
                               "/robot_0/behavior_node": {"ros__parameters": {"task": "forage"}}}


def test_load_yaml_reads_a_pipe_as_a_stream(tmp_path: Path) -> None:
    """`nerd_herd config <(command)` reads a named pipe; one without a writer no longer blocks open() (a node
    hung on it, deaf to SIGTERM), and one whose writer never finishes is refused after the timeout."""
    import threading

    from nerd_herd_ros.files import FileRefused, read_small_file

    fifo = tmp_path / "w.yaml"
    os.mkfifo(fifo)
    assert load_yaml(fifo) is None  # no writer: an empty document, at once

    def write() -> None:
        with open(fifo, "w") as fh:
            fh.write("seed: 3\n")

    writer = threading.Thread(target=write)
    writer.start()
    try:
        deadline = time.monotonic() + 5.0
        data = None
        while data is None and time.monotonic() < deadline:  # until the writer has opened its end
            got = read_small_file(fifo, 100, timeout=2.0)
            data = got or None
        assert data == b"seed: 3\n"
    finally:
        writer.join(5.0)

    silent_open = os.open(fifo, os.O_RDWR)  # a writer that never writes nor closes
    try:
        with pytest.raises(FileRefused, match="a named pipe that has not ended within 0.3 s"):
            read_small_file(fifo, 100, timeout=0.3)
    finally:
        os.close(silent_open)


_WORLD = (REPO / "config" / "world.yaml").read_text()


@pytest.mark.parametrize(("text", "code", "message"), [
    # one /** file for every node, as the README and launch/fleet.launch.py suggest (was refused: "task: neither
    # a world field nor a sim_node parameter")
    (_WORLD.replace("  ros__parameters:\n", "  ros__parameters:\n    task: forage\n    sensor_timeout: 0.5\n"
                    "    home: {margin: 0.2}\n    table_file: ''\n", 1), 0,
     r"valid: 5 robots.*behavior_node: home\.margin, seed, sensor_timeout, task; learner_node: seed, table_file"),
    # node sections were never read: a typo in one validated
    (_WORLD + "/**/behavior_node:\n  ros__parameters:\n    tsak: forage\n", 2,
     r"/\*\*/behavior_node: tsak: no node of this package declares it; did you mean task\?"),
    (_WORLD + "/**/behaviour_node:\n  ros__parameters:\n    task: forage\n", 2,
     r"/\*\*/behaviour_node: configures no node of this package .*did you mean behavior_node\?"),
    (_WORLD + "/robot_0/learner_node:\n  ros__parameters:\n    task: forage\n", 2,
     r"task: a parameter of behavior_node, not of learner_node"),
    (_WORLD + "/**/learner_node:\n  ros__parameters:\n    use_sim_time: true\n", 0, r"valid: 5 robots"),
    ("/**:\n  ros__parameters:\n    home: {margin: -3}\n", 2, r"behavior_node: home\.margin: -3.0 is outside"),
    ("/**:\n  ros__parameters:\n    robots: {count: two}\n", 2, r"sim_node: robots\.count"),
    ("/**:\n  ros__parameters:\n    robts: {count: 3}\n", 2, r"robts\.count: no node of this package declares it"),
    # one merge per node name hid a value some instance gets: it then refused to start
    ("/**:\n  ros__parameters: {motion: {max_speed: 99.0}}\n/robot_0/behavior_node:\n  ros__parameters: "
     "{motion: {max_speed: 0.1}}\n", 2, r"behavior_node \(every instance without a section of its own\): "
     r"motion\.max_speed: 99\.0 is outside"),
    ("/robot_0/behavior_node:\n  ros__parameters: {motion: {max_speed: 99.0}}\n/robot_1/behavior_node:\n  "
     "ros__parameters: {motion: {max_speed: 0.1}}\n", 2, r"/robot_0/behavior_node: motion\.max_speed: 99\.0"),
    ("/**:\n  ros__parameters: {motion: {max_speed: 0.2}}\n/robot_0/behavior_node:\n  ros__parameters: "
     "{motion: {max_speed: 0.1}}\n", 0, r"valid: 5 robots"),
    # rcl's matching: sim_node: and /sim_node: are one node, /*/sim_node also configures /nh/sim_node
    ("sim_node:\n  ros__parameters: {robots: {fork_length: 0.35}}\n/sim_node:\n  ros__parameters: "
     "{robots: {length: 0.5}}\n", 0, r"valid: 5 robots"),
    ("/*/sim_node:\n  ros__parameters: {robots: {fork_length: 0.35}}\n/nh/sim_node:\n  ros__parameters: "
     "{robots: {length: 0.5, count: 2}}\n", 0, r"valid: 2 robots"),
    ("/**: {ros__parameters: {robots: {length: 0.5}}}\nsim_node: {ros__parameters: {robots: {fork_length: 0.35}}}"
     "\n/sim_node: {ros__parameters: {robots: {length: 0.3}}}\n", 2, r"/sim_node: robots\.fork_length: must be"),
])
def test_config_command_checks_a_file_against_every_node(tmp_path: Path, capsys: pytest.CaptureFixture[str],
                                                          text: str, code: int, message: str) -> None:
    import re

    from nerd_herd_ros.cli import main

    f = tmp_path / "params.yaml"
    f.write_text(text)
    assert main(["config", str(f)]) == code
    captured = capsys.readouterr()
    out = captured.out if code == 0 else captured.err
    assert re.search(message, out), out
    if code:
        assert out.startswith(f"nerd_herd config: invalid configuration: {f}: ") and out.count("\n") == 1
