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
"""

from __future__ import annotations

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
