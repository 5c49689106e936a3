"""The combination operators of section 5.1 and the behavior DAG they form.

* :class:`SumNode` is direct combination ⊕: the weighted vector sum of its
  children's outputs ("appropriately weighted sums of such vectors directly
  produce coherent higher-level behaviors").  A child's motor program
  (direct command) overrides the sum; the first child in order wins.
* :class:`SwitchNode` is temporal combination ⊗: exactly one child per robot,
  chosen by a table over mutually exclusive condition combinations; its
  ``override`` children (avoidance) replace the choice wherever they are
  active (but not a motor program under way); an ``initial`` child may run for the first seconds; a child that
  reports ``hold`` (a motor program under way) stays selected until done.
* :class:`ExternalNode` is a switch whose choice comes from outside (the
  learner of chapter 8).
* :class:`BehaviorNode` wraps one basic or utility behavior.

A :class:`Graph` evaluates the DAG once per tick in two passes: top-down it
works out, per node, the robots whose output will be used (so memory of
unselected behaviors is not aged); bottom-up it computes every used node
exactly once, so a node shared by two parents (aggregation in flocking and
surrounding, Figure 5-5) runs once.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Sequence

import numpy as np

from nerd_herd_ros.behaviors.base import Behavior, Context
from nerd_herd_ros.behaviors.motion import GRIP_NONE, Motion, select


class Node(ABC):
    """One vertex of the behavior DAG."""

    kind: str = ""

    def __init__(self, name: str, index: int, children: Sequence[int]) -> None:
        self.name = name
        self.index = index
        self.children = list(children)

    def route(self, ctx: Context, mask: np.ndarray, masks: list[np.ndarray]) -> None:
        """Top-down pass: OR the rows each child's output is used for into ``masks``."""
        for c in self.children:
            masks[c] |= mask

    @abstractmethod
    def evaluate(self, ctx: Context, mask: np.ndarray, outputs: list[Motion | None]) -> Motion:
        """Bottom-up pass: this node's output from its children's."""


class BehaviorNode(Node):
    kind = "behavior"

    def __init__(self, name: str, index: int, behavior: Behavior) -> None:
        super().__init__(name, index, [])
        self.behavior = behavior

    def evaluate(self, ctx: Context, mask: np.ndarray, outputs: list[Motion | None]) -> Motion:
        return self.behavior.step(ctx, mask)


class SumNode(Node):
    kind = "sum"

    def __init__(self, name: str, index: int, children: Sequence[int], weights: Sequence[float]) -> None:
        super().__init__(name, index, children)
        self.weights = np.asarray(weights, dtype=float)

    def evaluate(self, ctx: Context, mask: np.ndarray, outputs: list[Motion | None]) -> Motion:
        n = ctx.n
        out = Motion.idle(n, self.index)
        parts = [outputs[c] for c in self.children]
        for w, m in zip(self.weights, parts, strict=True):
            assert m is not None
            out.vec += w * m.vec  # out owns its arrays (a fresh idle): in place, the same sums
            out.active |= m.active
            out.hold |= m.hold
            has = m.grip != GRIP_NONE
            if np.count_nonzero(has):  # else the grip stays as it is
                out.grip = np.where((out.grip == GRIP_NONE) & has, m.grip, out.grip).astype(np.int8)
        for m in parts:
            assert m is not None
            if np.count_nonzero(m.direct):
                out.replace(m.direct & ~out.direct, m, keep_grip=True, keep_hold=True)
        return out


class _ChoiceNode(Node):
    """Shared machinery of switch and external nodes: one option per robot, overrides, hold."""

    def __init__(self, name: str, index: int, options: Sequence[int], overrides: Sequence[int], n: int) -> None:
        super().__init__(name, index, list(dict.fromkeys([*options, *overrides])))
        self.options = list(options)
        self.overrides = list(overrides)
        self.choice = np.zeros(n, dtype=np.int64)
        self._held = np.zeros(n, dtype=bool)
        self._held_choice = np.zeros(n, dtype=np.int64)

    @abstractmethod
    def choose(self, ctx: Context) -> np.ndarray:
        """Option index per robot ``(n,)`` before hold is applied."""

    def route(self, ctx: Context, mask: np.ndarray, masks: list[np.ndarray]) -> None:
        choice = self.choose(ctx)
        self.choice = np.where(self._held, self._held_choice, choice)
        for k, c in enumerate(self.options):
            np.logical_or(masks[c], mask & (self.choice == k), out=masks[c])
        for c in self.overrides:
            masks[c] |= mask

    def evaluate(self, ctx: Context, mask: np.ndarray, outputs: list[Motion | None]) -> Motion:
        opts = [outputs[c] for c in self.options]
        out = select(opts, self.choice, ctx.n, self.index)  # type: ignore[arg-type]
        self._held = mask & out.hold
        self._held_choice = self.choice.copy()
        for c in self.overrides:
            o = outputs[c]
            assert o is not None
            # Avoidance overrides the choice, except a motor program under way (drop-puck backing off).
            if np.count_nonzero(o.active):
                out.replace(o.active & ~out.hold, o, keep_grip=True, keep_hold=True)
        return out


class SwitchNode(_ChoiceNode):
    kind = "switch"

    def __init__(self, name: str, index: int, conditions: Sequence[str], table: Sequence[int], options: Sequence[int],
                 overrides: Sequence[int], initial: int | None, initial_duration: float, n: int) -> None:
        super().__init__(name, index, options, overrides, n)
        self.conditions = list(conditions)
        self.table = np.asarray(table, dtype=np.int64)
        self.initial = initial
        self.initial_duration = float(initial_duration)
        self._t0: float | None = None
        self._bits = (1 << np.arange(len(self.conditions) - 1, -1, -1)).astype(np.int64)

    def code(self, conditions: dict[str, np.ndarray], n: int) -> np.ndarray:
        """Row of the table per robot: the conditions as binary digits, first condition most significant."""
        code = np.zeros(n, dtype=np.int64)
        for c, b in zip(self.conditions, self._bits.tolist(), strict=True):
            code[conditions[c]] += b  # distinct powers of two: the same integers as bits @ self._bits
        return code

    def choose(self, ctx: Context) -> np.ndarray:
        if self._t0 is None:
            self._t0 = ctx.t
        choice = self.table[self.code(ctx.conditions, ctx.n)]
        if self.initial is not None and ctx.t - self._t0 < self.initial_duration:
            choice = np.full(ctx.n, self.initial, dtype=np.int64)
        return choice


class ExternalNode(_ChoiceNode):
    kind = "external"

    def __init__(self, name: str, index: int, options: Sequence[int], n: int) -> None:
        super().__init__(name, index, options, [], n)
        self.selected = np.zeros(n, dtype=np.int64)

    def set_choice(self, choice: np.ndarray) -> None:
        c = np.asarray(choice)
        if c.shape != self.selected.shape or not np.issubdtype(c.dtype, np.integer):
            raise ValueError(f"{self.name}: expected {self.selected.shape[0]} integer behavior indices, got {c!r}")
        if c.size and (c.min() < 0 or c.max() >= len(self.options)):
            raise ValueError(f"{self.name}: behavior indices must lie in 0..{len(self.options) - 1}, got {c}")
        self.selected = c.astype(np.int64)

    def choose(self, ctx: Context) -> np.ndarray:
        return self.selected


class Graph:
    """A behavior DAG: nodes in topological order (children first), evaluated once per tick."""

    def __init__(self, nodes: Sequence[Node], root: int) -> None:
        self.nodes = list(nodes)
        self.root = root
        self.names = [node.name for node in self.nodes]
        for node in self.nodes:
            if any(c >= node.index for c in node.children):
                raise ValueError(f"graph node {node.name}: children must come before their parents")
        if root != len(self.nodes) - 1:
            raise ValueError("graph: the root must be the last node")
        self.outputs: list[Motion | None] = [None] * len(self.nodes)

    def node(self, name: str) -> Node:
        return self.nodes[self.names.index(name)]

    def step(self, ctx: Context) -> Motion:
        n = ctx.n
        masks = list(np.zeros((len(self.nodes), n), dtype=bool))  # one buffer, a contiguous row per node
        masks[self.root][:] = True
        used = [False] * len(self.nodes)
        for node in reversed(self.nodes):
            if np.count_nonzero(masks[node.index]):
                used[node.index] = True
                node.route(ctx, masks[node.index], masks)
        outputs: list[Motion | None] = [None] * len(self.nodes)
        for node in self.nodes:
            mask = masks[node.index]
            # An unused node's output is only read (a switch option no robot chose): a shared read-only idle.
            outputs[node.index] = (node.evaluate(ctx, mask, outputs) if used[node.index]
                                   else Motion.idle_shared(n, node.index))
        self.outputs = outputs
        out = outputs[self.root]
        assert out is not None
        return out
