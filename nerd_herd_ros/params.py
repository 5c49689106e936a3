"""Typed, validated parameters shared by the headless core and the ROS nodes.

A configuration is a tree of dataclasses whose fields are declared with
:func:`param` (default, description, range).  The same declarations serve

* the headless runner (:func:`from_mapping` on a parsed YAML file), and
* the ROS nodes, which declare one ROS parameter per leaf field with a
  ``ParameterDescriptor`` built from the same description and range
  (:func:`flatten` / :func:`leaf_specs`).

Files use the ROS 2 params layout, so one YAML serves ``ros2 run --params-file``
and ``nerd_herd``: ``{"/**": {"ros__parameters": {...nested fields...}}}``.
A bare nested mapping is accepted too.

Every error names the offending field with its dotted path.
"""

from __future__ import annotations

import dataclasses
import math
import re
import typing
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any, TypeVar

import yaml

from nerd_herd_ros.files import FileRefused, read_small_file


class ConfigError(ValueError):
    """A configuration value is missing, of the wrong type or out of range."""


T = TypeVar("T")


def param(
    default: Any,
    description: str,
    *,
    low: float | None = None,
    high: float | None = None,
    choices: tuple[str, ...] | None = None,
    length_multiple: int | None = None,
) -> Any:
    """Declare a configuration field with its documentation and range."""
    meta = {
        "description": description,
        "low": low,
        "high": high,
        "choices": choices,
        "length_multiple": length_multiple,
    }
    if isinstance(default, list):
        return dataclasses.field(default_factory=lambda d=default: list(d), metadata=meta)
    return dataclasses.field(default=default, metadata=meta)


@dataclass(frozen=True)
class LeafSpec:
    """One leaf parameter: dotted name, python type, default and its documentation."""

    name: str
    kind: type
    default: Any
    description: str
    low: float | None
    high: float | None
    choices: tuple[str, ...] | None


def _hints(cls: type) -> dict[str, Any]:
    return typing.get_type_hints(cls)


def leaf_specs(cls: type, prefix: str = "") -> list[LeafSpec]:
    """All leaf parameters of config dataclass ``cls``, depth first."""
    out: list[LeafSpec] = []
    hints = _hints(cls)
    for f in dataclasses.fields(cls):
        name = f"{prefix}{f.name}"
        tp = hints[f.name]
        if dataclasses.is_dataclass(tp):
            out.extend(leaf_specs(tp, name + "."))
            continue
        default = f.default if f.default is not dataclasses.MISSING else f.default_factory()  # type: ignore[misc]
        md = f.metadata
        out.append(
            LeafSpec(
                name=name,
                kind=_leaf_kind(tp),
                default=default,
                description=md.get("description", ""),
                low=md.get("low"),
                high=md.get("high"),
                choices=md.get("choices"),
            )
        )
    return out


def _leaf_kind(tp: Any) -> type:
    origin = typing.get_origin(tp)
    if origin is list:
        (inner,) = typing.get_args(tp)
        return list[inner]  # type: ignore[valid-type]
    return tp


def check_number(path: str, value: Any, kind: type, md: Mapping[str, Any]) -> Any:
    """``value`` as an ``int`` or ``float`` (``kind``) within ``md``'s ``low``/``high``; raises ConfigError.

    An integer may stand for a float, a float with an integral value for an
    integer; a bool never stands for a number, and a float must be finite.
    """
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ConfigError(f"{path}: expected {kind.__name__}, got {type(value).__name__} {value!r}")
    if kind is int:
        if isinstance(value, float):
            if not value.is_integer():
                raise ConfigError(f"{path}: expected an integer, got {value!r}")
            value = int(value)
    else:
        try:
            value = float(value)
        except OverflowError:  # an integer beyond the float range
            value = math.inf
        if not math.isfinite(value):
            raise ConfigError(f"{path}: expected a finite number, got {value!r}")
    low, high = md.get("low"), md.get("high")
    if (low is not None and value < low) or (high is not None and value > high):
        raise ConfigError(f"{path}: {value!r} is outside the allowed range [{low}, {high}]")
    return value


def convert_value(path: str, value: Any, tp: Any, md: Mapping[str, Any]) -> Any:
    """``value`` checked as a field of type ``tp`` (bool, int, float, str or ``list[...]``) with the
    field metadata ``md`` (``low``, ``high``, ``choices``, ``length_multiple``); raises ConfigError."""
    if tp is bool:
        if not isinstance(value, bool):
            raise ConfigError(f"{path}: expected true or false, got {value!r}")
        return value
    if tp in (int, float):
        return check_number(path, value, tp, md)
    if tp is str:
        if not isinstance(value, str):
            raise ConfigError(f"{path}: expected a string, got {value!r}")
        choices = md.get("choices")
        if choices and value not in choices:
            raise ConfigError(f"{path}: {value!r} is not one of {', '.join(choices)}")
        return value
    if typing.get_origin(tp) is list:
        (inner,) = typing.get_args(tp)
        if not isinstance(value, (list, tuple)):
            raise ConfigError(f"{path}: expected a list, got {value!r}")
        items = [convert_value(f"{path}[{k}]", v, inner, md) for k, v in enumerate(value)]
        multiple = md.get("length_multiple")
        if multiple and len(items) % multiple:
            raise ConfigError(f"{path}: length {len(items)} is not a multiple of {multiple}")
        return items
    raise ConfigError(f"{path}: unsupported field type {tp!r}")


def build(cls: type[T], data: Mapping[str, Any] | None, prefix: str = "") -> T:
    """Build config dataclass ``cls`` from a nested mapping, validating every field.

    Unknown keys are errors (a misspelt parameter must not be ignored).
    """
    data = {} if data is None else data
    if not isinstance(data, Mapping):
        raise ConfigError(f"{prefix.rstrip('.') or '<root>'}: expected a mapping, got {data!r}")
    hints = _hints(cls)
    names = {f.name for f in dataclasses.fields(cls)}
    unknown = sorted(set(data) - names)
    if unknown:
        raise ConfigError(f"{prefix}{unknown[0]}: unknown parameter (known: {', '.join(sorted(names))})")
    kwargs: dict[str, Any] = {}
    for f in dataclasses.fields(cls):
        path = f"{prefix}{f.name}"
        tp = hints[f.name]
        if dataclasses.is_dataclass(tp):
            kwargs[f.name] = build(tp, data.get(f.name), path + ".")
        elif f.name in data:
            kwargs[f.name] = convert_value(path, data[f.name], tp, f.metadata)
    obj = cls(**kwargs)
    check = getattr(obj, "validate", None)
    if check is not None:
        check(prefix)
    return obj


def unflatten(flat: Mapping[str, Any]) -> dict[str, Any]:
    """``{"a.b": 1}`` -> ``{"a": {"b": 1}}`` (ROS parameters are flat and dotted)."""
    out: dict[str, Any] = {}
    for key, value in flat.items():
        node = out
        parts = key.split(".")
        for part in parts[:-1]:
            node = node.setdefault(part, {})
        node[parts[-1]] = value
    return out


def flatten(obj: Any, prefix: str = "") -> dict[str, Any]:
    """A config dataclass as flat dotted names -> values."""
    out: dict[str, Any] = {}
    for f in dataclasses.fields(obj):
        value = getattr(obj, f.name)
        if dataclasses.is_dataclass(value):
            out.update(flatten(value, f"{prefix}{f.name}."))
        else:
            out[f"{prefix}{f.name}"] = value
    return out


def to_mapping(obj: Any) -> dict[str, Any]:
    """A config dataclass as a nested plain mapping (for YAML and JSON)."""
    return dataclasses.asdict(obj)


#: Section names that apply to every node (ROS 2 params files' wildcards).
WILDCARDS = ("/**", "**")


def _is_section(value: Any) -> bool:
    return isinstance(value, Mapping) and "ros__parameters" in value


def section_applies(key: Any, node_name: str | None) -> bool:
    """Whether params-file section ``key`` configures node ``node_name`` (``None``: wildcards only)."""
    if not isinstance(key, str):
        return False
    return key in WILDCARDS or (node_name is not None and key.strip("/").split("/")[-1] == node_name)


def node_sections(document: Any) -> list[tuple[str, Mapping[str, Any]]] | None:
    """A params document's ``(section key, ros__parameters)`` pairs in file order; None for a bare mapping.

    A mixture of plain keys and node sections is an error (ROS would ignore the plain keys), and so is a
    section holding anything but ``ros__parameters``, or one that is not a mapping (an empty one is ``{}``).
    """
    if not isinstance(document, Mapping):
        raise ConfigError(f"<root>: expected a mapping, got {type(document).__name__}")
    sections = [k for k in document if _is_section(document[k])]
    if not sections:
        return None
    plain = [k for k in document if k not in sections]
    if plain:
        raise ConfigError(f"{plain[0]}: a plain key beside node sections ({', '.join(map(str, sections))}); "
                          "ROS reads only a section's ros__parameters, so put it under one")
    out = []
    for key in sections:
        extra = sorted(map(str, set(document[key]) - {"ros__parameters"}))
        if extra:
            raise ConfigError(f"{key}.{extra[0]}: a node section holds only ros__parameters")
        params = document[key]["ros__parameters"]
        if params is None:
            params = {}
        if not isinstance(params, Mapping):
            raise ConfigError(f"{key}.ros__parameters: expected a mapping, got {type(params).__name__}")
        out.append((key, params))
    return out


def ros_parameters(document: Any, node_name: str | None = None) -> dict[str, Any]:
    """The ``ros__parameters`` mapping of a params document (``/**`` then the node's).

    A document either is a bare mapping of parameters or consists of node sections
    (``<node>: {ros__parameters: {...}}``) only (see :func:`node_sections`), and one
    none of whose sections applies to ``node_name`` is an error (a misspelt node name
    would otherwise configure nothing).
    """
    sections = node_sections(document)
    if sections is None:
        return _nested(document)
    applying = [(k, params) for k, params in sections if section_applies(k, node_name)]
    if not applying:
        wanted = "/**" + (f" or {node_name}" if node_name else "")
        raise ConfigError(f"no section applies to {node_name or 'every node'} (sections: "
                          f"{', '.join(str(k) for k, _ in sections)}; expected {wanted})")
    merged: dict[str, Any] = {}
    for _key, params in applying:
        _deep_merge(merged, _nested(params))
    return merged


def _nested(params: Mapping[str, Any], prefix: str = "") -> dict[str, Any]:
    out: dict[str, Any] = {}
    for key, value in params.items():
        if not isinstance(key, str):
            raise ConfigError(f"{prefix}{key!r}: a parameter name must be a string, got {type(key).__name__}")
        if isinstance(value, Mapping):
            value = _nested(value, f"{prefix}{key}.")
        # a dotted name and a nested mapping may spell the same parameter: given twice is an error
        _deep_merge(out, unflatten({key: value}) if "." in key else {key: value}, strict=prefix)
    return out


def _deep_merge(dst: dict[str, Any], src: Mapping[str, Any], strict: str | None = None) -> None:
    """Merge ``src`` into ``dst``; ``strict`` (a path prefix): a key set in both is an error, not an override."""
    for key, value in src.items():
        if isinstance(value, Mapping) and isinstance(dst.get(key), dict):
            _deep_merge(dst[key], value, None if strict is None else f"{strict}{key}.")
        elif strict is not None and key in dst:
            raise ConfigError(f"{strict}{key}: given twice (as a dotted name and nested, or as both a value "
                              "and a group)")
        else:
            dst[key] = dict(value) if isinstance(value, Mapping) else value


class RosYamlLoader(yaml.SafeLoader):
    """PyYAML's safe loader, reading numbers in exponent notation as ROS 2 does.

    YAML 1.1 (PyYAML) takes ``1e-3``, ``1.5e3`` and ``.5e1`` for strings -- its floats need a dot and a
    signed exponent -- while ROS 2's params-file parser reads them as doubles; without this a params file
    that ``ros2 run --params-file`` accepts would be refused here ("expected float, got str").

    A key given twice in one mapping is an error: PyYAML keeps the last of two equal keys without a word,
    so ``seed: 1`` then ``seed: 2`` lost the first (a ``<<`` merge may still be overridden).  A node
    section (a key starting with ``/``, such as two ``/**:`` of params files put together) may repeat:
    its mappings are merged, the later winning, as ROS 2 reads such a file.
    """

    def construct_mapping(self, node: yaml.MappingNode, deep: bool = False) -> dict[Any, Any]:
        seen: dict[Any, yaml.Node] = {}
        sections: dict[str, list[yaml.Node]] = {}  # node sections given more than once: their value nodes
        for key_node, value_node in node.value:
            if key_node.tag == "tag:yaml.org,2002:merge":
                continue
            key = self.construct_object(key_node, deep=deep)
            try:
                first = seen.setdefault(key, key_node)
            except TypeError:  # an unhashable key: the base class names it
                break
            if first is key_node:
                continue
            if isinstance(key, str) and key.startswith("/") and isinstance(value_node, yaml.MappingNode):
                sections.setdefault(key, []).append(value_node)
                continue
            raise yaml.constructor.ConstructorError(
                "while constructing a mapping", node.start_mark,
                f"found the key {key!r} twice (first on line {first.start_mark.line + 1})", key_node.start_mark)
        if not sections:
            return super().construct_mapping(node, deep)
        out = super().construct_mapping(node, deep=True)
        for key, later in sections.items():
            first_value = next(v for k, v in node.value if k is seen[key])
            merged: dict[Any, Any] = {}
            for value_node in (first_value, *later):
                _deep_merge(merged, self.construct_object(value_node, deep=True))
            out[key] = merged
        return out


RosYamlLoader.add_implicit_resolver(  # copies SafeLoader's resolvers: yaml.safe_load is unchanged
    "tag:yaml.org,2002:float", re.compile(r"^[-+]?(?:[0-9]+(?:\.[0-9]*)?|\.[0-9]+)[eE][-+]?[0-9]+$"),
    list("-+0123456789."))


def safe_load(stream: Any) -> Any:
    """``yaml.safe_load`` with :class:`RosYamlLoader` (exponent-notation numbers are floats)."""
    return yaml.load(stream, Loader=RosYamlLoader)  # a SafeLoader subclass: safe


#: A parameter or world file is a few kB; a YAML file larger than this is refused unread.
MAX_YAML_BYTES = 16 << 20


def load_yaml(path: str | Path) -> Any:
    """Parse a YAML file, turning I/O, encoding and syntax errors into :class:`ConfigError`.

    Every mapping key must be a string (``1: 2`` is not a parameter name).
    """
    try:
        data = safe_load(read_small_file(path, MAX_YAML_BYTES).decode("utf-8"))
        check_keys(data)
    except FileRefused as exc:
        raise ConfigError(f"{path}: {exc}") from exc
    except OSError as exc:
        raise ConfigError(f"{path}: cannot read ({exc.strerror})") from exc
    except UnicodeDecodeError as exc:
        raise ConfigError(f"{path}: not UTF-8 text (byte {exc.start}: {exc.reason})") from exc
    except yaml.YAMLError as exc:
        raise ConfigError(f"{path}: {yaml_error_text(exc)}") from exc
    except RecursionError as exc:
        raise ConfigError(f"{path}: nested too deeply (or a self-referencing alias)") from exc
    except ConfigError as exc:
        raise ConfigError(f"{path}: {exc}") from exc
    return data


def yaml_error_text(exc: yaml.YAMLError) -> str:
    """One line for a YAML error: ``line 5, column 7: not valid YAML (found the key 'width' twice ...)``."""
    mark = getattr(exc, "problem_mark", None)
    problem = getattr(exc, "problem", None)
    if isinstance(exc, yaml.reader.ReaderError):  # a character YAML does not allow: no line, a position
        code = f" #x{exc.character:04x}" if isinstance(exc.character, int) else ""
        return f"character {exc.position + 1}: not valid YAML ({exc.reason}{code})"
    if mark is None or not problem:
        first = str(exc).strip().splitlines()
        return f"not valid YAML ({first[0] if first else type(exc).__name__})"
    context = getattr(exc, "context", None)
    return f"line {mark.line + 1}, column {mark.column + 1}: not valid YAML ({problem}" + (
        f", {context})" if context else ")")


def check_keys(data: Any, prefix: str = "") -> None:
    """Raise :class:`ConfigError` naming the first mapping key in ``data`` that is not a string."""
    if isinstance(data, Mapping):
        for key, value in data.items():
            if not isinstance(key, str):
                raise ConfigError(f"{prefix}{key!r}: a key must be a string, got {type(key).__name__} "
                                  "(quote it)")
            check_keys(value, f"{prefix}{key}.")
    elif isinstance(data, list):
        for k, value in enumerate(data):
            check_keys(value, f"{prefix.rstrip('.')}[{k}].")


def merge_overrides(base: Mapping[str, Any], overrides: Mapping[str, Any]) -> dict[str, Any]:
    """``base`` with dotted-name ``overrides`` applied (for command-line ``--set``)."""
    out = _nested(dict(base))
    _deep_merge(out, _nested(dict(overrides)))
    return out
