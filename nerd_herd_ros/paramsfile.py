"""A params YAML checked against every node of the package (``nerd_herd config FILE``).

One file with a ``/**:`` section may configure the simulator, the behavior
nodes and the learners at once (ROS gives each node the names it declares
and ignores the rest).  So a name is accepted if *some* node of the package
declares it, a section for one node (``/**/behavior_node:``,
``/robot_0/learner_node:``) only holds names that node declares, and the
values of the world, the behaviors and the learner are checked as each node
checks them at start-up.  A misspelt name or node would otherwise configure
nothing, silently.
"""

from __future__ import annotations

import difflib
import re
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from nerd_herd_ros.behaviors.params import BehaviorParams
from nerd_herd_ros.learning import LearnerParams
from nerd_herd_ros.params import (
    ConfigError,
    _nested,
    build,
    leaf_specs,
    load_yaml,
    node_sections,
    unflatten,
)
from nerd_herd_ros.sim.config import SimConfig
from nerd_herd_ros.worldfile import NODE_PARAMETERS as SIM_NODE_PARAMETERS

#: The configuration each node builds from its parameters (the values checked here).
CHECKED: dict[str, type] = {"sim_node": SimConfig, "behavior_node": BehaviorParams, "learner_node": LearnerParams}


def parameter_owners(groups: Iterable[tuple[str, Iterable[str]]]) -> dict[str, tuple[str, ...]]:
    """``(node, parameter names)`` groups -> each name with the nodes declaring it, in first-seen order."""
    owners: dict[str, list[str]] = {}
    for node, names in groups:
        for name in names:
            owners.setdefault(name, [])
            if node not in owners[name]:
                owners[name].append(node)
    return {name: tuple(nodes) for name, nodes in owners.items()}


def core_parameters() -> dict[str, tuple[str, ...]]:
    """The parameters known without ROS: the world's, sim_node's, the behaviors' and the learner's."""
    return parameter_owners([("sim_node", SIM_NODE_PARAMETERS)] + [
        (node, [spec.name for spec in leaf_specs(cls)]) for node, cls in CHECKED.items()])


@dataclass
class FileCheck:
    world: SimConfig
    #: node -> the names the file gives it, for every node it configures.
    names: dict[str, list[str]] = field(default_factory=dict)


def _leaves(params: Mapping[str, Any], prefix: str = "") -> dict[str, Any]:
    """``{"robots": {"count": 3}}`` -> ``{"robots.count": 3}`` (lists are values)."""
    out: dict[str, Any] = {}
    for key, value in params.items():
        if isinstance(value, Mapping) and value:
            out.update(_leaves(value, f"{prefix}{key}."))
        else:
            out[f"{prefix}{key}"] = value
    return out


def _sections(document: Any) -> list[tuple[str, Mapping[str, Any]]]:
    sections = node_sections(document)
    if sections is None:
        return [("/**", document)]  # a bare mapping of parameters
    return [(str(key), params) for key, params in sections]


def check_params_file(path: str | Path, owners: Mapping[str, Sequence[str]]) -> FileCheck:
    """Check the params file ``path`` against ``owners`` (parameter name -> the nodes declaring it).

    Raises :class:`~nerd_herd_ros.params.ConfigError` naming the file, the section and the name.
    """
    try:
        document = load_yaml(path)
        return _check(document, owners)
    except ConfigError as exc:
        text = str(exc)
        raise ConfigError(text if text.startswith(f"{path}:") else f"{path}: {text}") from exc


def _pattern(key: str) -> re.Pattern[str]:
    """Section ``key`` as rcl matches it against a node's full name: a leading ``/`` is implied, ``*``
    matches within one name component and ``**`` any number of components (``/**`` matches every node)."""
    rx = ""
    for part in key.strip("/").split("/"):
        if part == "**":
            rx += "(?:/[^/]+)*"
        else:
            rx += "/" + re.escape(part).replace(r"\*", "[^/]*")
    return re.compile(rx)


def _every_instance(pattern: re.Pattern[str], node: str) -> bool:
    """Whether a section's ``pattern`` configures ``node`` in every namespace (``/**``, ``/**/node``)."""
    return all(pattern.fullmatch(name) for name in (f"/{node}", f"/_a/{node}", f"/_a/_b/{node}"))


def _check(document: Any, owners: Mapping[str, Sequence[str]]) -> FileCheck:
    nodes = sorted({n for ns in owners.values() for n in ns})
    sections: list[tuple[re.Pattern[str], str, dict[str, Any]]] = []
    names: dict[str, set[str]] = {}
    for key, params in _sections(document):
        node = key.strip("/").split("/")[-1]
        wildcard = "*" in node  # /**, /nh/*: any node's names
        if not wildcard and node not in nodes:
            close = difflib.get_close_matches(node, nodes, n=1)
            raise ConfigError(f"{key}: configures no node of this package (its nodes: {', '.join(nodes)})"
                              + (f"; did you mean {close[0]}?" if close else ""))
        leaves = _leaves(_nested(params))
        for name in leaves:
            declared_by = owners.get(name)
            where = f"{key}: {name}"
            if not declared_by:
                close = difflib.get_close_matches(name, list(owners), n=1)
                raise ConfigError(f"{where}: no node of this package declares it"
                                  + (f"; did you mean {close[0]}?" if close else ""))
            if not wildcard and node not in declared_by:
                raise ConfigError(f"{where}: a parameter of {', '.join(declared_by)}, not of {node}")
            for owner in (declared_by if wildcard else (node,)):
                names.setdefault(owner, set()).add(name)
        sections.append((_pattern(key), key, leaves))
    # Each instance of a node gets every section whose key matches its full name, merged in file order
    # (later over earlier, as rcl does): check each instance the file names (sim_node: and /sim_node: are one)
    # and, as every other instance, the sections that match the node in any namespace.
    checked = {}
    for node, cls in CHECKED.items():
        known = {spec.name for spec in leaf_specs(cls)}
        named = list(dict.fromkeys("/" + key.strip("/") for _, key, _ in sections
                                   if "*" not in key and key.strip("/").split("/")[-1] == node))
        for instance in [None, *named]:
            given: dict[str, Any] = {}
            for pattern, _key, leaves in sections:
                if pattern.fullmatch(instance) if instance is not None else _every_instance(pattern, node):
                    given.update({k: v for k, v in leaves.items() if k in known})
            try:
                config = build(cls, unflatten(given))
            except ConfigError as exc:
                who = instance or (f"{node} (every instance without a section of its own)" if named else node)
                raise ConfigError(f"{who}: {exc}") from exc
            if instance is None or (len(named) == 1 and instance == named[0]):  # the one the file names
                checked[node] = config
    return FileCheck(world=checked["sim_node"], names={n: sorted(v) for n, v in sorted(names.items())})
