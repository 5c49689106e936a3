"""Declare a config dataclass as ROS parameters and read it back, validated.

Each leaf field becomes one parameter (dotted name, e.g. ``robots.count``) with
the field's default and a ``ParameterDescriptor`` carrying its description and
range.  Parameters are declared with dynamic typing so a params file may write
``width: 5`` for a float; the values are then validated by
:func:`nerd_herd_ros.params.build`, whose errors name the field.  Node-level
parameters (:func:`declare_value`) are checked by :func:`check_value`.

Every parameter is declared read-only: the nodes read their parameters once,
at start-up, so a later ``ros2 param set`` is refused (with the reason)
instead of reported as a success that changes nothing.

ROS ignores a parameter given to a node that the node never declares (a
misspelt ``-p tsak:=forage`` or params-file key); every node ends its start-up
with :func:`warn_undeclared`, which logs those names once, with the nearest
declared name, and returns them (the node keeps them as
``ignored_parameters``).  Another node's parameter is reported too when the
command line's ``-p`` gave it to this node (``-p robots:=2`` to sim_node,
whose count is ``robots.count``), but not from a params file, which one
``/**:`` section may share between every node.
"""

from __future__ import annotations

import difflib
import sys
from collections.abc import Iterable, Mapping, Sequence
from typing import Any, TypeVar

from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor
from rclpy.node import Node

from nerd_herd_ros.params import ConfigError, LeafSpec, build, convert_value, leaf_specs, unflatten

T = TypeVar("T")

_INT64 = (-(2**63), 2**63 - 1)


def descriptor(spec: LeafSpec) -> ParameterDescriptor:
    text = spec.description
    if spec.choices:
        text += f" One of: {', '.join(spec.choices)}."
    d = ParameterDescriptor(description=text, dynamic_typing=True, read_only=True)
    if spec.kind is float and spec.low is not None and spec.high is not None:
        d.floating_point_range = [FloatingPointRange(from_value=float(spec.low), to_value=float(spec.high), step=0.0)]
    elif spec.kind is int and spec.low is not None and spec.high is not None:
        lo = max(int(spec.low), _INT64[0])
        hi = min(int(spec.high), _INT64[1])
        d.integer_range = [IntegerRange(from_value=lo, to_value=hi, step=1)]
    return d


def declare(node: Node, cls: type, prefix: str = "") -> list[LeafSpec]:
    """Declare every leaf of ``cls`` on ``node`` under ``prefix``; returns the specs."""
    specs = leaf_specs(cls)
    for spec in specs:
        try:
            node.declare_parameter(prefix + spec.name, spec.default, descriptor(spec))
        except Exception as exc:  # rclpy raises several exception types for bad overrides
            raise ConfigError(f"{prefix}{spec.name}: {exc}") from exc
    return specs


def read(node: Node, cls: type[T], prefix: str = "") -> T:
    """Build ``cls`` from the node's current parameter values (raises ConfigError)."""
    flat: dict[str, Any] = {}
    for spec in leaf_specs(cls):
        value = node.get_parameter(prefix + spec.name).value
        if value is None:
            # rcl's YAML parser turns an empty sequence ("obstacles: []") into an unset parameter.
            value = [] if isinstance(spec.default, list) else spec.default
        flat[spec.name] = list(value) if isinstance(value, (list, tuple)) or hasattr(value, "tolist") else value
    return build(cls, unflatten(flat))


def check_value(name: str, value: Any, default: Any, low: float | None = None, high: float | None = None,
                choices: tuple[str, ...] | None = None) -> Any:
    """``value`` checked against the type of ``default``, the range and the choices; raises ConfigError.

    The rules of every config file (:func:`nerd_herd_ros.params.convert_value`):
    an integer may stand for a float (a params file's ``rate: 5``), a float
    with an integral value for an integer.  Range checks
    apply whatever type rclpy stored (it checks a float parameter's range only
    when the value is a float).
    """
    return convert_value(name, value, type(default), {"low": low, "high": high, "choices": choices})


def declare_value(node: Node, name: str, default: Any, description: str, *,
                  low: float | None = None, high: float | None = None,
                  choices: tuple[str, ...] | None = None) -> Any:
    """Declare one node-level parameter (read-only, with a descriptor) and return its checked value.

    Raises ConfigError naming the parameter for a value of the wrong type, out
    of range or not among ``choices``.
    """
    spec = LeafSpec(name, type(default), default, description, low, high, choices)
    try:
        value = node.declare_parameter(name, default, descriptor(spec)).value
    except Exception as exc:  # rclpy raises several exception types for bad overrides
        raise ConfigError(f"{name}: {exc}") from exc
    return check_value(name, value, default, low, high, choices)


def suggestion(name: str, declared: Iterable[str]) -> str | None:
    """The declared name ``name`` most likely meant: one it is a dotted part of (``robots`` -> the first
    declared ``robots.*``, ``max_speed`` -> ``motion.max_speed``), else the closest spelling, else None."""
    known = list(declared)
    part = [k for k in known if k.startswith(f"{name}.") or k.endswith(f".{name}")]
    if part:
        return part[0]
    close = difflib.get_close_matches(name, sorted(known), n=1, cutoff=0.6)
    return close[0] if close else None


def undeclared_text(unknown: Iterable[str], declared: Iterable[str],
                    owners: Mapping[str, Sequence[str]] | None = None) -> str:
    """One line naming the ignored parameters, each with the nearest declared name if one is close and the
    nodes that declare it if ``owners`` (name -> node names) has it."""
    known = list(declared)
    parts = []
    for name in unknown:
        close = suggestion(name, known)
        notes = [f"a parameter of {' and '.join(owners[name])}"] if owners and name in owners else []
        notes += [f"did you mean {close}?"] if close else []
        parts.append(f"{name} ({'; '.join(notes)})" if notes else name)
    return ", ".join(parts)


def package_parameters() -> dict[str, tuple[str, ...]]:
    """Every parameter some node of this package declares, with the nodes that declare it.

    One ``/**:`` params file may serve them all.
    """
    from adapter_node.node import PARAMETERS as ADAPTER
    from adapter_node.radio_relay import PARAMETERS as RELAY
    from behavior_node.node import NODE_PARAMETERS as BEHAVIOR
    from learner_node.node import NODE_PARAMETERS as LEARNER
    from nerd_herd_ros.behaviors.params import BehaviorParams
    from nerd_herd_ros.learning import LearnerParams
    from nerd_herd_ros.paramsfile import parameter_owners
    from nerd_herd_ros.sim.config import SimConfig
    from nerd_herd_ros.worldfile import NODE_PARAMETERS as SIM

    groups = (("adapter_node", ADAPTER), ("radio_relay", RELAY), ("behavior_node", BEHAVIOR),
              ("learner_node", LEARNER), ("sim_node", SIM),
              ("sim_node", [spec.name for spec in leaf_specs(SimConfig)]),
              ("behavior_node", [spec.name for spec in leaf_specs(BehaviorParams)]),
              ("learner_node", [spec.name for spec in leaf_specs(LearnerParams)]))
    return parameter_owners(groups)


def command_line_parameters(argv: Sequence[str], node_name: str) -> set[str]:
    """The names that ``-p`` / ``--param`` rules in ``argv``'s ROS arguments give the node ``node_name``.

    A rule ``name:=value`` applies to every node of the process, ``node:name:=value`` only to ``node``.
    """
    names: set[str] = set()
    ros_args = False
    args = list(argv)
    for k, arg in enumerate(args):
        if arg == "--ros-args":
            ros_args = True
        elif arg == "--":
            ros_args = False
        elif ros_args and arg in ("-p", "--param") and k + 1 < len(args):
            rule, sep, _ = args[k + 1].partition(":=")
            if not sep:
                continue
            target, colon, name = rule.rpartition(":")
            if not colon or target.strip("/").split("/")[-1] == node_name:
                names.add(name)
    return names


def warn_undeclared(node: Node, argv: Sequence[str] | None = None) -> list[str]:
    """Log (once, as a warning) the parameters given to ``node`` that it ignores, and return their names.

    Call it after the node has declared every parameter.  The overrides are
    what rclpy collected from ``--params-file``, ``-p`` and
    ``parameter_overrides``.  A name another node of the package declares (a
    world parameter in the ``/**:`` file a launch gives every node) is not
    reported unless a ``-p`` of the command line (``argv``, default
    ``sys.argv``) gave it to this node.
    """
    overrides = getattr(node, "_parameter_overrides", {})
    undeclared = [name for name in overrides if not node.has_parameter(name)]
    if not undeclared:
        return []
    owners = package_parameters()
    targeted = command_line_parameters(sys.argv if argv is None else argv, node.get_name())
    unknown = sorted(name for name in undeclared if name not in owners or name in targeted)
    if unknown:
        declared = node.get_parameters_by_prefix("").keys()
        node.get_logger().warning(f"ignoring {len(unknown)} parameter(s) this node does not declare: "
                                  f"{undeclared_text(unknown, declared, owners)}")
    return unknown
