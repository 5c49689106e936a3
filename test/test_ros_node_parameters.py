"""Node-level parameters of every node: a wrong type, range or choice is a ConfigError naming it, and a
parameter changed after start-up is refused (the nodes read their parameters once)."""

from __future__ import annotations

from typing import Any

import pytest

from nerd_herd_ros.params import ConfigError


def _node(ros, kind: str, overrides: dict[str, Any]):
    from rclpy.parameter import Parameter

    params = [Parameter(k, value=v) for k, v in overrides.items()]
    if kind == "sim":
        from sim_node.node import SimNode

        return SimNode(parameter_overrides=params)
    if kind == "behavior":
        from behavior_node.node import BehaviorNode

        return BehaviorNode(parameter_overrides=[Parameter("robot_id", value=0), *params])
    from learner_node.node import LearnerNode

    return LearnerNode(parameter_overrides=[Parameter("table_file", value=""), *params])


BAD = [
    ("sim", "real_time_factor", 0, r"real_time_factor: 0\.0 is outside"),  # an int skips rclpy's float range
    ("sim", "ground_truth_rate", 0, "ground_truth_rate"),
    ("sim", "duration", -1, "duration"),
    ("sim", "startup_timeout", -5.0, "startup_timeout"),
    ("sim", "lockstep_timeout", 0, "lockstep_timeout"),
    ("sim", "real_time_factor", "fast", "real_time_factor: expected float"),
    ("sim", "mode", "sideways", "mode: 'sideways' is not one of lockstep, free"),
    ("behavior", "robot_id", 1.7, "robot_id: expected an integer"),
    ("behavior", "robot_id", "abc", "robot_id: expected int"),
    ("behavior", "robot_id", -5, "robot_id"),
    ("behavior", "sensor_timeout", 0, "sensor_timeout: 0.0 is outside"),
    ("behavior", "progress_period", True, "progress_period: expected float"),
    ("behavior", "task", "no_such_task", "task: 'no_such_task' is not one of"),
    ("learner", "control_rate", "fast", "control_rate"),
    ("learner", "save_period", -1.0, "save_period"),
]


@pytest.mark.parametrize(("kind", "name", "value", "message"), BAD, ids=[f"{b[0]}-{b[1]}-{b[2]!r}" for b in BAD])
def test_bad_node_parameters_name_the_parameter(ros, kind: str, name: str, value: Any, message: str) -> None:
    with pytest.raises(ConfigError, match=message):
        _node(ros, kind, {name: value})


@pytest.mark.parametrize(
    ("kind", "name", "value"),
    [("sim", "real_time_factor", 3.0), ("sim", "arena.width", 9.0), ("behavior", "task", "forage"),
     ("behavior", "wander.speed", 0.05), ("learner", "control_rate", 2.0), ("learner", "strategy", "q_learning")],
)
def test_parameters_are_read_only_after_start_up(ros, kind: str, name: str, value: Any) -> None:
    from rclpy.parameter import Parameter

    node = _node(ros, kind, {})
    try:
        before = node.get_parameter(name).value
        (result,) = node.set_parameters([Parameter(name, value=value)])
        assert not result.successful and "read-only" in result.reason
        assert node.get_parameter(name).value == before
    finally:
        node.destroy_node()


def test_an_integer_may_stand_for_a_float_and_an_integral_float_for_an_integer(ros) -> None:
    node = _node(ros, "behavior", {"sensor_timeout": 2, "seed": 4.0})
    try:
        assert node.sensor_timeout == 2.0 and isinstance(node.sensor_timeout, float)
        assert node.get_parameter("seed").value == 4.0  # stored as given, used as the integer 4
    finally:
        node.destroy_node()


@pytest.mark.parametrize(("kind", "given", "ignored"), [
    ("sim", {"arena.widht": 9.0, "mode": "free"}, ["arena.widht"]),
    ("behavior", {"tsak": "forage", "wander.speed": 0.05}, ["tsak"]),
    ("learner", {"control_rat": 2.0}, ["control_rat"]),
    ("behavior", {"task": "forage"}, []),
    # One /**: file serves every node: another node's parameter (a world field, a learner's) is not reported.
    ("behavior", {"arena.width": 9.0, "strategy": "q_learning", "mode": "free", "tsak": "forage"}, ["tsak"]),
    ("sim", {"task": "forage", "wander.speed": 0.05, "table_file": ""}, []),
])
def test_a_parameter_the_node_does_not_declare_is_logged_and_kept(ros, kind: str, given: dict[str, Any],
                                                                  ignored: list[str]) -> None:
    """ROS ignores undeclared parameters; the node names them (a misspelt -p used to vanish without a word)."""
    node = _node(ros, kind, given)
    try:
        assert node.ignored_parameters == ignored
        for name in set(given) - set(ignored):
            if node.has_parameter(name):  # its own: taken; another node's: neither taken nor reported
                assert node.get_parameter(name).value == given[name]
    finally:
        node.destroy_node()


@pytest.mark.parametrize("kind", ["adapter", "radio_relay"])
def test_the_adapter_and_the_relay_name_undeclared_parameters_too(ros, kind: str) -> None:
    from rclpy.parameter import Parameter

    from adapter_node.node import AdapterNode
    from adapter_node.radio_relay import RadioRelay

    make = AdapterNode if kind == "adapter" else RadioRelay
    # A behavior node's parameter and the relay's own are not reported by the other (one /**: file).
    node = make(parameter_overrides=[Parameter("comand_timeout", value=1.0), Parameter("task", value="forage"),
                                     Parameter("position_timeout", value=5.0)])
    try:
        assert node.ignored_parameters == ["comand_timeout"]
    finally:
        node.destroy_node()


@pytest.mark.parametrize(("argv", "names"), [
    (["sim_node", "--ros-args", "-p", "robots:=2", "--param", "arena.width:=4"], {"robots", "arena.width"}),
    (["sim_node", "-p", "robots:=2"], set()),  # not a ROS argument
    (["sim_node", "--ros-args", "-p", "sim_node:robots:=2", "-p", "behavior_node:task:=forage"], {"robots"}),
    (["sim_node", "--ros-args", "-p", "/robot_0/sim_node:seed:=3"], {"seed"}),
    (["sim_node", "--ros-args", "--params-file", "w.yaml", "-r", "__ns:=/x", "--", "-p", "a:=1"], set()),
    (["sim_node", "--ros-args", "-p"], set()),
])
def test_the_command_line_parameters_given_to_a_node(argv: list[str], names: set[str], ros) -> None:
    from nerd_herd_ros.ros.params import command_line_parameters

    assert command_line_parameters(argv, "sim_node") == names


@pytest.mark.parametrize(("kind", "argv", "given", "ignored", "owner"), [
    # -p robots:=2 to sim_node: robots is the radio relay's parameter; sim_node's robot count is robots.count
    ("sim", ["sim_node", "--ros-args", "-p", "robots:=2"], {"robots": 2}, ["robots"],
     "radio_relay; did you mean robots.count?"),
    ("behavior", ["behavior_node", "--ros-args", "-p", "max_speed:=0.05"], {"max_speed": 0.05}, ["max_speed"],
     "adapter_node; did you mean motion.max_speed?"),
    ("behavior", ["behavior_node", "--ros-args", "--params-file", "all.yaml"], {"max_speed": 0.05}, [], ""),
])
def test_another_nodes_parameter_given_with_p_is_reported(ros, kind: str, argv: list[str], given: dict[str, Any],
                                                          ignored: list[str], owner: str) -> None:
    from nerd_herd_ros.ros.params import warn_undeclared

    node = _node(ros, kind, given)
    warnings: list[str] = []

    class Log:
        def warning(self, text: str) -> None:
            warnings.append(text)

    try:
        node.get_logger = lambda: Log()  # type: ignore[method-assign]
        assert warn_undeclared(node, argv) == ignored
        if ignored:
            assert len(warnings) == 1 and f"{ignored[0]} (a parameter of {owner})" in warnings[0]
        else:
            assert warnings == []
    finally:
        node.destroy_node()


@pytest.mark.parametrize(("unknown", "declared", "text"), [
    (["tsak"], ["task", "seed"], "tsak (did you mean task?)"),
    (["arena.widht"], ["arena.width", "arena.height"], "arena.widht (did you mean arena.width?)"),
    (["zzz"], ["task", "seed"], "zzz"),
    (["tsak", "sed"], ["task", "seed"], "tsak (did you mean task?), sed (did you mean seed?)"),
    (["robots"], ["seed", "robots.count", "robots.mass"], "robots (did you mean robots.count?)"),  # declared first
    (["max_speed"], ["motion.max_speed", "max_sped"], "max_speed (did you mean motion.max_speed?)"),
])
def test_the_ignored_parameters_line_suggests_the_nearest_declared_name(unknown: list[str], declared: list[str],
                                                                      text: str, ros) -> None:
    from nerd_herd_ros.ros.params import undeclared_text

    assert undeclared_text(unknown, declared) == text


def test_the_behavior_node_parameter_list_is_what_it_declares(ros) -> None:
    from behavior_node.node import NODE_PARAMETERS
    from nerd_herd_ros.behaviors.params import BehaviorParams
    from nerd_herd_ros.params import leaf_specs
    from nerd_herd_ros.worldfile import RCLPY_PARAMETERS

    node = _node(ros, "behavior", {})
    try:
        declared = set(node._parameters)
    finally:
        node.destroy_node()
    assert declared - {s.name for s in leaf_specs(BehaviorParams)} - set(RCLPY_PARAMETERS) == set(NODE_PARAMETERS)
