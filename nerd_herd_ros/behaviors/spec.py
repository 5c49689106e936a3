"""Compound-behavior definitions: YAML files of nodes combined with ⊕ and ⊗, loaded and validated.

A definition names a root node and a mapping of nodes.  Each node is one of::

    name: {behavior: dispersion, params: {disperse: {variant: neighbor}}}     # a basic/utility behavior
    name: {sum: [{node: a, weight: 1.0}, {node: b, weight: $flock.w_home}]}  # ⊕ direct combination
    name: {switch: {conditions: [at-home?, have-puck?],                      # ⊗ temporal combination
                    table: [[0, 0, a], [0, 1, b], [1, "*", c]],
                    override: [avoidance],
                    initial: {node: a, duration: 10}}}
    name: {external: [a, b, c]}                                              # chosen from outside
    name: {compound: flock}                                                  # another definition's graph

A node name that is not defined but is a behavior name (``safe_wandering``)
stands for that behavior with the fleet's parameters.  ``params`` overrides
only the parameter sections the behavior reads.  A string ``$section.field``
anywhere a number or parameter value is expected refers to the fleet's
:class:`~nerd_herd_ros.behaviors.params.BehaviorParams`, so shipped
definitions use the documented parameters instead of literals.

Switch tables must be complete and mutually exclusive: every combination of
the conditions is covered by exactly one row (``"*"`` matches both values).
Every problem is a :class:`DefinitionError` naming the file and the node.
The graph must be acyclic and every node reachable from the root.
"""

from __future__ import annotations

import dataclasses
import itertools
from collections.abc import Mapping
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from nerd_herd_ros.behaviors.combine import BehaviorNode, ExternalNode, Graph, Node, SumNode, SwitchNode
from nerd_herd_ros.behaviors.conditions import CONDITIONS
from nerd_herd_ros.behaviors.params import BehaviorParams
from nerd_herd_ros.behaviors.registry import BEHAVIORS
from nerd_herd_ros.params import ConfigError, build, load_yaml, safe_load, to_mapping, yaml_error_text

KINDS = ("behavior", "sum", "switch", "external", "compound")


class DefinitionError(ConfigError):
    """A compound-behavior definition is malformed."""


@dataclass
class NodeSpec:
    """One validated node (names are final, included definitions already inlined)."""

    name: str
    kind: str
    behavior: str = ""
    params: BehaviorParams | None = None
    children: list[str] = field(default_factory=list)
    weights: list[float] = field(default_factory=list)
    conditions: list[str] = field(default_factory=list)
    table: list[int] = field(default_factory=list)
    options: list[str] = field(default_factory=list)
    overrides: list[str] = field(default_factory=list)
    initial: str | None = None
    initial_duration: float = 0.0


@dataclass
class Definition:
    """A validated definition: nodes in topological order, root last."""

    name: str
    description: str
    root: str
    nodes: list[NodeSpec]

    def node(self, name: str) -> NodeSpec:
        for spec in self.nodes:
            if spec.name == name:
                return spec
        raise KeyError(name)


# -- locating files ---------------------------------------------------------------------------------------
def shipped_dir() -> Any:
    """The package-data folder of the shipped definitions (a Traversable)."""
    return resources.files("nerd_herd_ros") / "config" / "behaviors"


def shipped_names() -> list[str]:
    """Names of the shipped definitions (file stems)."""
    return sorted(p.name[: -len(".yaml")] for p in shipped_dir().iterdir() if p.name.endswith(".yaml"))


def read_definition(name_or_path: str | Path) -> tuple[str, Any]:
    """``(label, parsed YAML)`` of a shipped definition name or a file path.

    Read as parameter files are (:func:`nerd_herd_ros.params.load_yaml`): ``1e-3`` is a number, a key
    given twice is refused, and a syntax error is one line with its line and column.
    """
    candidate = shipped_dir() / f"{name_or_path}.yaml"
    if isinstance(name_or_path, str) and "/" not in name_or_path and candidate.is_file():
        label = f"{name_or_path}.yaml"
        try:
            return label, safe_load(candidate.read_text(encoding="utf-8"))
        except yaml.YAMLError as exc:
            raise DefinitionError(f"{label}: {yaml_error_text(exc)}") from exc
    path = Path(name_or_path)
    if not path.is_file():
        known = ", ".join(shipped_names())
        raise DefinitionError(f"{name_or_path}: no such definition file or shipped definition (shipped: {known})")
    try:
        return str(path), load_yaml(path)
    except ConfigError as exc:  # names the path
        raise DefinitionError(str(exc)) from exc


# -- references -------------------------------------------------------------------------------------------
def resolve(value: Any, params: BehaviorParams, where: str) -> Any:
    """``$section.field`` -> that parameter's value; other values unchanged (recursively in containers)."""
    if isinstance(value, str) and value.startswith("$"):
        node: Any = params
        for part in value[1:].split("."):
            if not dataclasses.is_dataclass(node) or part not in {f.name for f in dataclasses.fields(node)}:
                raise DefinitionError(f"{where}: {value!r} does not name a behavior parameter")
            node = getattr(node, part)
        if dataclasses.is_dataclass(node):
            raise DefinitionError(f"{where}: {value!r} names a parameter section, not a value")
        return node
    if isinstance(value, Mapping):
        return {k: resolve(v, params, f"{where}.{k}") for k, v in value.items()}
    if isinstance(value, list):
        return [resolve(v, params, f"{where}[{i}]") for i, v in enumerate(value)]
    return value


def _number(value: Any, params: BehaviorParams, where: str, low: float = 0.0) -> float:
    value = resolve(value, params, where)
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not np.isfinite(value) or value < low:
        raise DefinitionError(f"{where}: expected a finite number >= {low}, got {value!r}")
    return float(value)


def _names(value: Any, where: str) -> list[str]:
    if isinstance(value, str):
        value = [value]
    if not isinstance(value, list) or not all(isinstance(v, str) for v in value):
        raise DefinitionError(f"{where}: expected a node name or a list of node names, got {value!r}")
    return list(value)


# -- loading ----------------------------------------------------------------------------------------------
def load(name_or_path: str | Path, params: BehaviorParams | None = None) -> Definition:
    """Load and validate a definition (shipped name such as ``"forage"``, or a path)."""
    params = BehaviorParams() if params is None else params
    label, raw = read_definition(name_or_path)
    return compile_definition(raw, params, label, stack=(str(name_or_path),))


def compile_definition(raw: Any, params: BehaviorParams, label: str = "<definition>",
                       stack: tuple[str, ...] = ()) -> Definition:
    """Validate a parsed definition mapping; included definitions are inlined with ``name/`` prefixes."""
    if not isinstance(raw, Mapping):
        raise DefinitionError(f"{label}: expected a mapping with name, root and nodes")
    unknown = sorted(set(raw) - {"name", "description", "root", "nodes"})
    if unknown:
        raise DefinitionError(f"{label}: unknown key {unknown[0]!r} (known: name, description, root, nodes)")
    name = raw.get("name")
    root = raw.get("root")
    nodes = raw.get("nodes")
    if not isinstance(name, str) or not name:
        raise DefinitionError(f"{label}: name: expected a non-empty string")
    if not isinstance(root, str):
        raise DefinitionError(f"{label}: root: expected a node name")
    if not isinstance(nodes, Mapping) or not nodes:
        raise DefinitionError(f"{label}: nodes: expected a mapping of node name -> node")
    description = raw.get("description", "")
    if not isinstance(description, str):
        raise DefinitionError(f"{label}: description: expected a string")
    specs: dict[str, NodeSpec] = {}
    compiler = _Compiler(label, params, nodes, specs, stack)
    compiler.need(root, f"{label}: root")
    order = compiler.order(root)
    unused = sorted(set(nodes) - set(compiler.reached))
    if unused:
        raise DefinitionError(f"{label}: nodes.{unused[0]}: defined but not reachable from root {root!r}")
    return Definition(name=name, description=description.strip(), root=root, nodes=[specs[k] for k in order])


class _Compiler:
    def __init__(self, label: str, params: BehaviorParams, raw: Mapping[str, Any], specs: dict[str, NodeSpec],
                 stack: tuple[str, ...]) -> None:
        self.label = label
        self.params = params
        self.raw = raw
        self.specs = specs
        self.stack = stack
        self.reached: list[str] = []

    def need(self, name: str, where: str) -> None:
        """Compile node ``name`` (and, recursively, what it uses) if not done yet."""
        if name in self.specs:
            return
        if name in self.raw:
            self.reached.append(name)
            self._compile(name, self.raw[name])
        elif name in BEHAVIORS:
            self.specs[name] = NodeSpec(name=name, kind="behavior", behavior=name, params=self.params)
        else:
            known = ", ".join(sorted(self.raw))
            raise DefinitionError(
                f"{where}: unknown node {name!r} (nodes: {known}; behaviors: {', '.join(sorted(BEHAVIORS))})"
            )

    def _compile(self, name: str, node: Any) -> None:
        where = f"{self.label}: nodes.{name}"
        if not isinstance(node, Mapping):
            raise DefinitionError(f"{where}: expected a mapping with one of {', '.join(KINDS)}")
        kinds = [k for k in KINDS if k in node]
        if len(kinds) != 1:
            raise DefinitionError(f"{where}: expected exactly one of {', '.join(KINDS)}, got {sorted(node)}")
        kind = kinds[0]
        extra = sorted(set(node) - {kind, "params"} if kind == "behavior" else set(node) - {kind})
        if extra:
            raise DefinitionError(f"{where}: unknown key {extra[0]!r}")
        self.specs[name] = NodeSpec(name=name, kind="pending")  # cycle guard
        spec = getattr(self, f"_{kind}")(name, node[kind], node, where)
        self.specs[name] = spec

    def _child(self, name: str, where: str) -> str:
        if name in self.specs and self.specs[name].kind == "pending":
            raise DefinitionError(f"{where}: {name!r} is part of a cycle (compound behaviors form a DAG)")
        self.need(name, where)
        return name

    def _behavior(self, name: str, value: Any, node: Mapping[str, Any], where: str) -> NodeSpec:
        if not isinstance(value, str) or value not in BEHAVIORS:
            known = ", ".join(sorted(BEHAVIORS))
            raise DefinitionError(f"{where}.behavior: unknown behavior {value!r} (known: {known})")
        cls = BEHAVIORS[value]
        overrides = node.get("params", {}) or {}
        if not isinstance(overrides, Mapping):
            raise DefinitionError(f"{where}.params: expected a mapping of parameter section -> values")
        for section in overrides:
            if section not in cls.sections:
                reads = ", ".join(cls.sections) or "none"
                raise DefinitionError(f"{where}.params.{section}: behavior {value} does not read this section "
                                      f"(it reads: {reads})")
        params = self.params
        if overrides:
            data = to_mapping(self.params)
            for section, values in resolve(dict(overrides), self.params, f"{where}.params").items():
                if not isinstance(values, Mapping):
                    raise DefinitionError(f"{where}.params.{section}: expected a mapping of field -> value")
                data[section] = {**data[section], **values}
            try:
                params = build(BehaviorParams, data, prefix=f"{where}.params.")
            except ConfigError as exc:
                raise DefinitionError(str(exc)) from exc
        return NodeSpec(name=name, kind="behavior", behavior=value, params=params)

    def _sum(self, name: str, value: Any, node: Mapping[str, Any], where: str) -> NodeSpec:
        if not isinstance(value, list) or not value:
            raise DefinitionError(f"{where}.sum: expected a non-empty list of {{node, weight}}")
        children, weights = [], []
        for k, item in enumerate(value):
            w = f"{where}.sum[{k}]"
            if isinstance(item, str):
                item = {"node": item}
            if not isinstance(item, Mapping) or "node" not in item or set(item) - {"node", "weight"}:
                raise DefinitionError(f"{w}: expected {{node: <name>, weight: <number>}}, got {item!r}")
            children.append(self._child(str(item["node"]), w))
            weights.append(_number(item.get("weight", 1.0), self.params, f"{w}.weight"))
        if len(set(children)) != len(children):
            raise DefinitionError(f"{where}.sum: a node appears twice")
        return NodeSpec(name=name, kind="sum", children=children, weights=weights)

    def _switch(self, name: str, value: Any, node: Mapping[str, Any], where: str) -> NodeSpec:
        w = f"{where}.switch"
        if not isinstance(value, Mapping):
            raise DefinitionError(f"{w}: expected a mapping with conditions and table")
        extra = sorted(set(value) - {"conditions", "table", "override", "initial"})
        if extra:
            raise DefinitionError(f"{w}: unknown key {extra[0]!r} (known: conditions, table, override, initial)")
        conditions = value.get("conditions", [])
        if not isinstance(conditions, list) or not all(isinstance(c, str) for c in conditions):
            raise DefinitionError(f"{w}.conditions: expected a list of condition names")
        for c in conditions:
            if c not in CONDITIONS:
                raise DefinitionError(f"{w}.conditions: unknown condition {c!r} (known: {', '.join(CONDITIONS)})")
        if len(set(conditions)) != len(conditions):
            raise DefinitionError(f"{w}.conditions: a condition appears twice")
        table, options = self._table(value.get("table"), conditions, f"{w}.table")
        overrides = [self._child(c, f"{w}.override") for c in _names(value.get("override", []), f"{w}.override")]
        initial, duration = None, 0.0
        if "initial" in value:
            ini = value["initial"]
            if not isinstance(ini, Mapping) or set(ini) != {"node", "duration"}:
                raise DefinitionError(f"{w}.initial: expected {{node: <name>, duration: <seconds>}}")
            initial = self._child(str(ini["node"]), f"{w}.initial")
            duration = _number(ini["duration"], self.params, f"{w}.initial.duration")
            if initial not in options:
                options.append(initial)
        return NodeSpec(name=name, kind="switch", conditions=list(conditions), table=table, options=options,
                        overrides=overrides, initial=initial, initial_duration=duration,
                        children=list(dict.fromkeys([*options, *overrides])))

    def _table(self, rows: Any, conditions: list[str], where: str) -> tuple[list[int], list[str]]:
        k = len(conditions)
        if not isinstance(rows, list) or not rows:
            raise DefinitionError(f"{where}: expected a list of rows [value per condition..., node]")
        owner = [-1] * (1 << k)
        options: list[str] = []
        table = [0] * (1 << k)
        for r, row in enumerate(rows):
            w = f"{where}[{r}]"
            if not isinstance(row, list) or len(row) != k + 1:
                raise DefinitionError(f"{w}: expected {k} condition values and a node name, got {row!r}")
            *values, target = row
            choices = []
            for c, v in zip(conditions, values, strict=True):
                if v in ("*", "-"):
                    choices.append((0, 1))
                elif v in (0, 1) and not isinstance(v, (bool, float)):
                    choices.append((int(v),))
                else:
                    raise DefinitionError(f"{w}: value for {c} must be 0, 1 or '*', got {v!r}")
            if not isinstance(target, str):
                raise DefinitionError(f"{w}: the last entry must be a node name, got {target!r}")
            self._child(target, w)
            if target not in options:
                options.append(target)
            for combo in itertools.product(*choices):
                code = int("".join(map(str, combo)), 2) if combo else 0
                if owner[code] >= 0:
                    raise DefinitionError(f"{w}: overlaps row {owner[code]} at {_describe(conditions, combo)} "
                                          "(conditions must be mutually exclusive)")
                owner[code] = r
                table[code] = options.index(target)
        missing = [code for code, o in enumerate(owner) if o < 0]
        if missing:
            combo = tuple(int(b) for b in format(missing[0], f"0{k}b")) if k else ()
            raise DefinitionError(f"{where}: no row for {_describe(conditions, combo)} "
                                  f"({len(missing)} combinations uncovered)")
        return table, options

    def _external(self, name: str, value: Any, node: Mapping[str, Any], where: str) -> NodeSpec:
        names = _names(value, f"{where}.external")
        if not names:
            raise DefinitionError(f"{where}.external: expected at least one node")
        options = [self._child(c, f"{where}.external") for c in names]
        if len(set(options)) != len(options):
            raise DefinitionError(f"{where}.external: a node appears twice")
        return NodeSpec(name=name, kind="external", options=options, children=list(options))

    def _compound(self, name: str, value: Any, node: Mapping[str, Any], where: str) -> NodeSpec:
        if not isinstance(value, str):
            raise DefinitionError(f"{where}.compound: expected the name of another definition")
        if value in self.stack:
            raise DefinitionError(f"{where}.compound: {value!r} includes itself ({' -> '.join(self.stack)})")
        try:
            label, raw = read_definition(value)
        except DefinitionError as exc:
            raise DefinitionError(f"{where}.compound: {exc}") from exc
        inner = compile_definition(raw, self.params, label, stack=(*self.stack, value))
        rename = {spec.name: (name if spec.name == inner.root else f"{name}/{spec.name}") for spec in inner.nodes}
        for spec in inner.nodes[:-1]:
            self.specs[rename[spec.name]] = _renamed(spec, rename)
            self.reached.append(rename[spec.name])
        return _renamed(inner.nodes[-1], rename)

    def order(self, root: str) -> list[str]:
        """Topological order of the nodes reachable from ``root`` (children first)."""
        out: list[str] = []
        seen: set[str] = set()

        def visit(n: str) -> None:
            if n in seen:
                return
            seen.add(n)
            for c in self.specs[n].children:
                visit(c)
            out.append(n)

        visit(root)
        return out


def _renamed(spec: NodeSpec, rename: Mapping[str, str]) -> NodeSpec:
    def r(names: list[str]) -> list[str]:
        return [rename.get(x, x) for x in names]

    return dataclasses.replace(
        spec, name=rename.get(spec.name, spec.name), children=r(spec.children), options=r(spec.options),
        overrides=r(spec.overrides), initial=None if spec.initial is None else rename.get(spec.initial, spec.initial),
    )


def _describe(conditions: list[str], combo: tuple[int, ...]) -> str:
    return ", ".join(f"{c}={v}" for c, v in zip(conditions, combo, strict=True)) or "the only row"


# -- building ---------------------------------------------------------------------------------------------
def build_graph(definition: Definition, n: int) -> Graph:
    """Instantiate a definition for ``n`` robots (fresh behavior memory)."""
    index = {spec.name: k for k, spec in enumerate(definition.nodes)}
    nodes: list[Node] = []
    for k, spec in enumerate(definition.nodes):
        if spec.kind == "behavior":
            assert spec.params is not None
            nodes.append(BehaviorNode(spec.name, k, BEHAVIORS[spec.behavior](n, spec.params, k)))
        elif spec.kind == "sum":
            nodes.append(SumNode(spec.name, k, [index[c] for c in spec.children], spec.weights))
        elif spec.kind == "switch":
            options = [index[c] for c in spec.options]
            initial = None if spec.initial is None else spec.options.index(spec.initial)
            nodes.append(SwitchNode(spec.name, k, spec.conditions, spec.table, options,
                                    [index[c] for c in spec.overrides], initial, spec.initial_duration, n))
        else:
            nodes.append(ExternalNode(spec.name, k, [index[c] for c in spec.options], n))
    return Graph(nodes, len(nodes) - 1)
