"""launch/fleet.launch.py: always parsed and checked; built and inspected only where ROS launch is importable."""

from __future__ import annotations

import ast
import importlib.util
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parent.parent
LAUNCH_FILE = REPO / "launch" / "fleet.launch.py"
EXECUTABLES = ("sim_node", "behavior_node", "learner_node")


def _strings(tree: ast.AST) -> set[str]:
    return {n.value for n in ast.walk(tree) if isinstance(n, ast.Constant) and isinstance(n.value, str)}


def test_launch_file_parses_and_names_the_nodes_and_params_file() -> None:
    tree = ast.parse(LAUNCH_FILE.read_text(encoding="utf-8"), filename=str(LAUNCH_FILE))
    functions = {n.name for n in ast.walk(tree) if isinstance(n, ast.FunctionDef)}
    assert "generate_launch_description" in functions
    strings = _strings(tree)
    for exe in EXECUTABLES:
        assert exe in strings, f"{exe} is not started by the launch file"
    for arg in ("robots", "params_file", "learners", "use_sim_time", "nerd_herd_ros", "world.yaml", "config"):
        assert arg in strings, f"{arg!r} missing from the launch file"
    # The default params file is the installed one, found through the ament index.
    assert "get_package_share_directory" in {n.name for n in ast.walk(tree) if isinstance(n, ast.alias)}
    # setup.py installs it where `ros2 launch nerd_herd_ros fleet.launch.py` looks.
    assert '"launch/*.py"' in (REPO / "setup.py").read_text()


def _load():
    # launch_ros first: this repository's launch/ folder alone imports as an empty namespace package "launch".
    pytest.importorskip("launch_ros")
    launch = pytest.importorskip("launch")
    if not hasattr(launch, "LaunchDescription"):
        pytest.skip("ROS launch is not installed (only this repository's launch/ folder is importable)")
    spec = importlib.util.spec_from_file_location("nerd_herd_fleet_launch", LAUNCH_FILE)
    assert spec is not None and spec.loader is not None
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def _namespace(node) -> str:
    for attr in ("expanded_node_namespace", "_Node__node_namespace"):
        value = getattr(node, attr, None)
        if isinstance(value, str):
            return value
    return ""


def test_launch_description_for_three_robots() -> None:
    mod = _load()
    from launch.actions import DeclareLaunchArgument, OpaqueFunction
    from launch_ros.actions import Node

    from launch import LaunchContext, LaunchDescription

    ld = mod.generate_launch_description()
    assert isinstance(ld, LaunchDescription)
    declared = {a.name: a for a in ld.entities if isinstance(a, DeclareLaunchArgument)}
    assert {"robots", "params_file", "learners", "task"} <= set(declared)
    opaque = [a for a in ld.entities if isinstance(a, OpaqueFunction)]
    assert len(opaque) == 1

    context = LaunchContext()
    params = str(REPO / "config" / "world.yaml")
    context.launch_configurations.update({"robots": "3", "params_file": params, "task": "learned",
                                          "learners": "true", "duration": "60", "mode": "lockstep",
                                          "start_fresh": "true"})
    actions = opaque[0].execute(context) or []
    nodes = [a for a in actions if isinstance(a, Node)]
    exes = [n.node_executable for n in nodes]
    assert exes.count("sim_node") == 1
    assert exes.count("behavior_node") == 3
    assert exes.count("learner_node") == 3
    assert all(n.node_package == "nerd_herd_ros" for n in nodes)
    namespaces = sorted(_namespace(n).strip("/") for n in nodes if n.node_executable != "sim_node")
    if all(namespaces):
        assert namespaces == ["robot_0", "robot_0", "robot_1", "robot_1", "robot_2", "robot_2"]

    without = mod.fleet_actions(2, params, task="forage", learners=False)
    assert [n.node_executable for n in without if isinstance(n, Node)] == ["sim_node", "behavior_node",
                                                                             "behavior_node"]


def test_learners_flag() -> None:
    mod = _load()
    assert mod._flag("true", "forage") and mod._flag("auto", "learned") and not mod._flag("auto", "forage")
    with pytest.raises(ValueError):
        mod._flag("maybe", "forage")


# -- without ROS launch: the file's own logic against recording stand-ins of the launch API ---------------
class _Recorded:
    def __init__(self, *args, **kwargs) -> None:
        self.args, self.kwargs = args, kwargs


class _LaunchConfiguration:
    def __init__(self, name: str) -> None:
        self.name = name

    def perform(self, context: dict[str, str]) -> str:
        return context[self.name]


def _load_with_stand_ins(monkeypatch: pytest.MonkeyPatch):
    import sys
    import types

    names = {
        "launch": {"LaunchDescription": _Recorded},
        "launch.actions": {n: type(n, (_Recorded,), {}) for n in ("DeclareLaunchArgument", "EmitEvent",
                                                                   "OpaqueFunction", "RegisterEventHandler")},
        "launch.event_handlers": {"OnProcessExit": type("OnProcessExit", (_Recorded,), {})},
        "launch.events": {"Shutdown": type("Shutdown", (_Recorded,), {})},
        "launch.substitutions": {"LaunchConfiguration": _LaunchConfiguration},
        "launch_ros": {},
        "launch_ros.actions": {"Node": type("Node", (_Recorded,), {})},
    }
    for name, attrs in names.items():
        mod = types.ModuleType(name)
        mod.__dict__.update(attrs)
        monkeypatch.setitem(sys.modules, name, mod)
    spec = importlib.util.spec_from_file_location("nerd_herd_fleet_launch_stubbed", LAUNCH_FILE)
    assert spec is not None and spec.loader is not None
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod, names


def test_launch_logic_with_stand_ins(monkeypatch: pytest.MonkeyPatch) -> None:
    mod, names = _load_with_stand_ins(monkeypatch)
    node_cls = names["launch_ros.actions"]["Node"]
    ld = mod.generate_launch_description()
    entities = ld.args[0]
    declared = {e.args[0] if e.args else e.kwargs.get("name"): e.kwargs.get("default_value") for e in entities
                if type(e).__name__ == "DeclareLaunchArgument"}
    assert declared["robots"] == "5"
    assert declared["params_file"].endswith(str(Path("config") / "world.yaml"))
    assert Path(declared["params_file"]).is_file()  # installed share dir, or this source tree's config
    opaque = [e for e in entities if type(e).__name__ == "OpaqueFunction"]
    assert len(opaque) == 1

    context = {"robots": "3", "params_file": "/tmp/w.yaml", "task": "learned", "learners": "true",
               "duration": "60", "mode": "lockstep", "start_fresh": "true"}
    actions = opaque[0].kwargs["function"](context)
    nodes = [a for a in actions if isinstance(a, node_cls)]
    by_exe: dict[str, list] = {}
    for n in nodes:
        assert n.kwargs["package"] == "nerd_herd_ros"
        assert n.kwargs["parameters"][0] == "/tmp/w.yaml"  # the one params file, overridden per node
        by_exe.setdefault(n.kwargs["executable"], []).append(n)
    assert {k: len(v) for k, v in by_exe.items()} == {"sim_node": 1, "behavior_node": 3, "learner_node": 3}
    sim = by_exe["sim_node"][0]
    assert "namespace" not in sim.kwargs
    assert sim.kwargs["parameters"][1] == {"robots.count": 3, "mode": "lockstep", "duration": 60.0,
                                           "lockstep_timeout": 2.0}
    for exe in ("behavior_node", "learner_node"):
        assert [n.kwargs["namespace"] for n in by_exe[exe]] == ["robot_0", "robot_1", "robot_2"]
        for i, n in enumerate(by_exe[exe]):
            over = n.kwargs["parameters"][1]
            assert over["use_sim_time"] is True and over["robot_id"] == i
    assert all(n.kwargs["parameters"][1]["task"] == "learned" for n in by_exe["behavior_node"])
    # The launch ends with sim_node.
    handlers = [a for a in actions if type(a).__name__ == "RegisterEventHandler"]
    assert len(handlers) == 1 and handlers[0].args[0].kwargs["target_action"] is sim

    forage = opaque[0].kwargs["function"](dict(context, task="forage", learners="auto"))
    assert sorted(a.kwargs["executable"] for a in forage if isinstance(a, node_cls)) == [
        "behavior_node", "behavior_node", "behavior_node", "sim_node"]
    assert mod._flag("true", "forage") and mod._flag("auto", "learned") and not mod._flag("no", "learned")
    with pytest.raises(ValueError):
        mod._flag("maybe", "forage")
    with pytest.raises(ValueError):
        mod.fleet_actions(0, "/tmp/w.yaml")


_GOOD = {"robots": "3", "params_file": "/tmp/w.yaml", "task": "forage", "learners": "auto",
         "duration": "60", "mode": "lockstep", "start_fresh": "true"}


@pytest.mark.parametrize(("name", "value", "message"), [
    ("robots", "five", r"robots:='five' is not a whole number \(allowed: 1 to 500\)"),
    ("robots", "2.5", r"robots:='2.5' is not a whole number"),
    ("robots", "", r"robots:='' is not a whole number"),
    ("robots", "0", r"robots:='0' is out of range \(allowed: 1 to 500\)"),
    ("robots", "-3", r"robots:='-3' is out of range"),
    ("robots", "501", r"robots:='501' is out of range"),
    ("duration", "soon", r"duration:='soon' is not a number \(allowed: 0 to 1e\+09\)"),
    ("duration", "nan", r"duration:='nan' is out of range"),
    ("duration", "-1", r"duration:='-1' is out of range"),
    ("mode", "fast", r"mode:='fast' is not one of lockstep, free"),
    ("learners", "maybe", r"learners:='maybe' is not one of true, false, auto"),
    ("start_fresh", "maybe", r"start_fresh:='maybe' is not one of true, false, auto"),
])
def test_bad_launch_argument_is_named_with_its_allowed_values(monkeypatch: pytest.MonkeyPatch, name: str,
                                                              value: str, message: str) -> None:
    mod, _ = _load_with_stand_ins(monkeypatch)
    opaque = [e for e in mod.generate_launch_description().args[0] if type(e).__name__ == "OpaqueFunction"][0]
    with pytest.raises(ValueError, match=message):
        opaque.kwargs["function"](dict(_GOOD, **{name: value}))


def test_launch_argument_edges_are_accepted(monkeypatch: pytest.MonkeyPatch) -> None:
    mod, names = _load_with_stand_ins(monkeypatch)
    node_cls = names["launch_ros.actions"]["Node"]
    assert mod.parse_int("robots", " 500 ", *mod.ROBOTS_RANGE) == 500
    assert mod.parse_int("robots", "1", *mod.ROBOTS_RANGE) == 1
    assert mod.parse_float("duration", "0", *mod.DURATION_RANGE) == 0.0
    assert mod.parse_choice("mode", "free", mod.MODES) == "free"
    opaque = [e for e in mod.generate_launch_description().args[0] if type(e).__name__ == "OpaqueFunction"][0]
    actions = opaque.kwargs["function"](dict(_GOOD, robots="1", duration="0", mode="free"))
    sim = [a for a in actions if isinstance(a, node_cls) and a.kwargs["executable"] == "sim_node"][0]
    assert sim.kwargs["parameters"][1] == {"robots.count": 1, "mode": "free", "duration": 0.0,
                                           "lockstep_timeout": 2.0}


def test_launch_ranges_match_the_fleet_and_sim_node_declarations(monkeypatch: pytest.MonkeyPatch) -> None:
    import dataclasses
    import re

    from nerd_herd_ros.fleet import FleetConfig

    mod, _ = _load_with_stand_ins(monkeypatch)
    fields = {f.name: f.metadata for f in dataclasses.fields(FleetConfig)}
    assert mod.ROBOTS_RANGE == (fields["robots"]["low"], fields["robots"]["high"])
    assert tuple(fields["mode"]["choices"]) == mod.MODES
    # sim_node declares duration with low=0.0, high=1e9.
    node_src = (REPO / "sim_node" / "node.py").read_text()
    assert re.search(r'"duration", 0\.0, "[^"]*",\s*low=0\.0, high=1e9\)', node_src)
