"""Messages between behavior_node and learner_node, and the learner's table.

The learning core (:mod:`nerd_herd_ros.learning.space`) names conditions,
behaviors and events with the thesis's hyphenated words; on the wire they are
snake_case, derived here from the core's constants so the two cannot drift
apart.  Every ``*_from_msg`` function raises :class:`MalformedMessage` (a
``ValueError``) on anything it does not accept; the learner drops and counts
such messages.

=====================  ==================================  ==============================================
topic                  type                                layout
=====================  ==================================  ==============================================
``conditions``         std_msgs/UInt8MultiArray            4 elements, 0/1, order :data:`CONDITION_LABELS`
                                                           (near_intruder, have_puck, at_home, night_time);
                                                           ``layout.dim[0].label`` = the names joined by
                                                           commas, size 4, stride 4
``events``             std_msgs/String                     one of :data:`EVENT_NAMES`
``progress``           std_msgs/Float32MultiArray          ``[home_distance, intruder_distance]`` metres,
                                                           ``inf`` = none / unknown; dim[0] label
                                                           ``home_distance,intruder_distance``
``selected_behavior``  std_msgs/String                     one of :data:`BEHAVIOR_NAMES`
``learner/table``      std_msgs/Float32MultiArray          A(c, b) row-major 16 x 4: dim[0] label
                                                           :data:`TABLE_CONDITION_LABEL` size 16 stride 64,
                                                           dim[1] label :data:`TABLE_BEHAVIOR_LABEL` size 4
                                                           stride 4, data_offset 0
=====================  ==================================  ==============================================

Condition ``k`` (row ``k`` of the table) is the 4-bit number whose bits, most
significant first, are the predicates in :data:`CONDITION_LABELS` order, i.e.
the row order of the thesis's Tables 8.1, 8.2 and 8.4 (``0110`` = carrying a
puck at home by day = row 6).
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
from std_msgs.msg import Float32MultiArray, MultiArrayDimension, String, UInt8MultiArray

from nerd_herd_ros.learning.space import (
    BEHAVIORS,
    CONDITION_PREDICATES,
    EVENTS,
    N_BEHAVIORS,
    N_CONDITIONS,
    N_EVENTS,
    condition_bits,
    condition_index,
)


class MalformedMessage(ValueError):
    """A message that does not follow the learning topics' contract."""


def _snake(name: str) -> str:
    return name.rstrip("?").replace("-", "_")


#: Condition predicates on the wire, most significant bit first ("near-intruder?" -> "near_intruder").
CONDITION_LABELS: tuple[str, ...] = tuple(_snake(p) for p in CONDITION_PREDICATES)
CONDITIONS_LAYOUT_LABEL = ",".join(CONDITION_LABELS)

#: Behaviors on the wire, in the core's index order ("safe-wandering" -> "safe_wandering").
BEHAVIOR_NAMES: tuple[str, ...] = tuple(_snake(b) for b in BEHAVIORS)

#: Events on the wire, in the core's column order; "...-away-from-home" is shortened to "..._away".
EVENT_NAMES: tuple[str, ...] = tuple(_snake(e).removesuffix("_from_home") for e in EVENTS)

PROGRESS_LABELS: tuple[str, ...] = ("home_distance", "intruder_distance")
PROGRESS_LAYOUT_LABEL = ",".join(PROGRESS_LABELS)

TABLE_CONDITION_LABEL = "condition:" + CONDITIONS_LAYOUT_LABEL
TABLE_BEHAVIOR_LABEL = "behavior:" + ",".join(BEHAVIOR_NAMES)

assert len(CONDITION_LABELS) == 4 and 2 ** len(CONDITION_LABELS) == N_CONDITIONS
assert len(BEHAVIOR_NAMES) == N_BEHAVIORS and len(set(BEHAVIOR_NAMES)) == N_BEHAVIORS
assert len(EVENT_NAMES) == N_EVENTS and len(set(EVENT_NAMES)) == N_EVENTS


# -- conditions -------------------------------------------------------------------------------------

def conditions_msg(near_intruder: bool, have_puck: bool, at_home: bool, night_time: bool) -> UInt8MultiArray:
    """The ``conditions`` message of one robot's four predicates."""
    msg = UInt8MultiArray()
    k = len(CONDITION_LABELS)
    msg.layout.dim = [MultiArrayDimension(label=CONDITIONS_LAYOUT_LABEL, size=k, stride=k)]
    msg.data = [int(bool(v)) for v in (near_intruder, have_puck, at_home, night_time)]
    return msg


def condition_msg(condition: int) -> UInt8MultiArray:
    """The ``conditions`` message of condition index ``condition`` (0..15)."""
    return conditions_msg(*condition_flags(condition))


def condition_flags(condition: int) -> tuple[bool, bool, bool, bool]:
    """The four predicates (:data:`CONDITION_LABELS` order) of a condition index."""
    if isinstance(condition, bool) or not isinstance(condition, (int, np.integer)):
        raise ValueError(f"condition must be an integer, got {condition!r}")
    c = int(condition)
    if not 0 <= c < N_CONDITIONS:
        raise ValueError(f"condition must lie in 0..{N_CONDITIONS - 1}, got {c}")
    ni, hp, ah, nt = (bool(b) for b in condition_bits(np.array([c]))[0])
    return ni, hp, ah, nt


def condition_from_msg(msg: UInt8MultiArray) -> int:
    """Condition index 0..15 of a ``conditions`` message.

    The layout may be left empty (e.g. ``ros2 topic pub``); if present, its
    first label must be :data:`CONDITIONS_LAYOUT_LABEL`.
    """
    data = bytes(msg.data)
    if len(data) != len(CONDITION_LABELS):
        raise MalformedMessage(f"conditions: expected {len(CONDITION_LABELS)} elements "
                               f"({CONDITIONS_LAYOUT_LABEL}), got {len(data)}")
    if msg.layout.dim and msg.layout.dim[0].label != CONDITIONS_LAYOUT_LABEL:
        raise MalformedMessage(f"conditions: layout label {msg.layout.dim[0].label!r}, "
                               f"expected {CONDITIONS_LAYOUT_LABEL!r}")
    flags = np.frombuffer(data, dtype=np.uint8)
    if flags.max() > 1:
        raise MalformedMessage(f"conditions: elements must be 0 or 1, got {list(flags)}")
    return int(condition_index(*(flags[k : k + 1] for k in range(len(CONDITION_LABELS))))[0])


# -- events -----------------------------------------------------------------------------------------

def event_index(name: str) -> int:
    """Core event column of a wire event name (``"grasped_puck" -> 0``)."""
    try:
        return EVENT_NAMES.index(name)
    except ValueError:
        raise MalformedMessage(f"events: unknown event {name!r} (known: {', '.join(EVENT_NAMES)})") from None


def event_msg(event: int | str) -> String:
    """The ``events`` message of an event column index or wire name."""
    if isinstance(event, str):
        event_index(event)
        return String(data=event)
    if isinstance(event, bool) or not isinstance(event, (int, np.integer)) or not 0 <= int(event) < N_EVENTS:
        raise ValueError(f"event must be a name or an index in 0..{N_EVENTS - 1}, got {event!r}")
    return String(data=EVENT_NAMES[int(event)])


def event_from_msg(msg: String) -> int:
    """Core event column of an ``events`` message."""
    return event_index(msg.data)


def event_row(event: int) -> np.ndarray:
    """``(1, N_EVENTS)`` bool row with column ``event`` set, as ``Learner.observe`` takes it (n = 1)."""
    row = np.zeros((1, N_EVENTS), dtype=bool)
    row[0, event] = True
    return row


# -- progress ---------------------------------------------------------------------------------------

def progress_msg(home_distance: float, intruder_distance: float) -> Float32MultiArray:
    """The ``progress`` message; ``nan`` or ``inf`` (unknown / none) are sent as ``inf``."""
    values = []
    for name, v in zip(PROGRESS_LABELS, (home_distance, intruder_distance), strict=True):
        v = float(v)
        if math.isnan(v) or math.isinf(v):
            v = math.inf
        elif v < 0:
            raise ValueError(f"{name}: distances must be >= 0, got {v}")
        values.append(v)
    msg = Float32MultiArray()
    msg.layout.dim = [MultiArrayDimension(label=PROGRESS_LAYOUT_LABEL, size=2, stride=2)]
    msg.data = values
    return msg


def progress_from_msg(msg: Float32MultiArray) -> tuple[float, float]:
    """``(home_distance, intruder_distance)`` in metres (``inf`` = none / unknown).

    NaN and negative distances are malformed (the contract sends unknown as ``inf``).
    """
    data = [float(v) for v in msg.data]
    if len(data) != len(PROGRESS_LABELS):
        raise MalformedMessage(f"progress: expected 2 elements ({PROGRESS_LAYOUT_LABEL}), got {len(data)}")
    if msg.layout.dim and msg.layout.dim[0].label != PROGRESS_LAYOUT_LABEL:
        raise MalformedMessage(f"progress: layout label {msg.layout.dim[0].label!r}, "
                               f"expected {PROGRESS_LAYOUT_LABEL!r}")
    for name, v in zip(PROGRESS_LABELS, data, strict=True):
        if math.isnan(v) or v < 0:
            raise MalformedMessage(f"progress: {name} must be a distance >= 0 or inf, got {v}")
    return data[0], data[1]


# -- selected behavior ------------------------------------------------------------------------------

def behavior_msg(behavior: int) -> String:
    """The ``selected_behavior`` message of a behavior index."""
    if isinstance(behavior, bool) or not isinstance(behavior, (int, np.integer)) or not 0 <= behavior < N_BEHAVIORS:
        raise ValueError(f"behavior must be an index in 0..{N_BEHAVIORS - 1}, got {behavior!r}")
    return String(data=BEHAVIOR_NAMES[int(behavior)])


def behavior_index(name: str) -> int:
    """Core behavior index of a wire behavior name (``"homing" -> 1``)."""
    try:
        return BEHAVIOR_NAMES.index(name)
    except ValueError:
        raise MalformedMessage(f"selected_behavior: unknown behavior {name!r} "
                               f"(known: {', '.join(BEHAVIOR_NAMES)})") from None


def behavior_from_msg(msg: String) -> int:
    """Core behavior index of a ``selected_behavior`` message."""
    return behavior_index(msg.data)


# -- table ------------------------------------------------------------------------------------------

def table_msg(table: np.ndarray | Sequence[Sequence[float]]) -> Float32MultiArray:
    """``learner/table`` message of one robot's ``(16, 4)`` A(c, b) (float32, row-major)."""
    arr = np.asarray(table, dtype=np.float64)
    if arr.shape != (N_CONDITIONS, N_BEHAVIORS):
        raise ValueError(f"table must be ({N_CONDITIONS}, {N_BEHAVIORS}), got {arr.shape}")
    msg = Float32MultiArray()
    msg.layout.dim = [
        MultiArrayDimension(label=TABLE_CONDITION_LABEL, size=N_CONDITIONS, stride=N_CONDITIONS * N_BEHAVIORS),
        MultiArrayDimension(label=TABLE_BEHAVIOR_LABEL, size=N_BEHAVIORS, stride=N_BEHAVIORS),
    ]
    msg.layout.data_offset = 0
    msg.data = arr.astype(np.float32).ravel().tolist()
    return msg


def table_from_msg(msg: Float32MultiArray) -> np.ndarray:
    """``(16, 4)`` float64 table of a ``learner/table`` message (layout checked)."""
    want = [
        (TABLE_CONDITION_LABEL, N_CONDITIONS, N_CONDITIONS * N_BEHAVIORS),
        (TABLE_BEHAVIOR_LABEL, N_BEHAVIORS, N_BEHAVIORS),
    ]
    got = [(d.label, d.size, d.stride) for d in msg.layout.dim]
    if got != want:
        raise MalformedMessage(f"learner/table: layout {got}, expected {want}")
    data = np.asarray(msg.data, dtype=np.float64)
    off = msg.layout.data_offset
    if data.shape[0] != off + N_CONDITIONS * N_BEHAVIORS:
        raise MalformedMessage(f"learner/table: expected {N_CONDITIONS * N_BEHAVIORS} values after offset {off}, "
                               f"got {data.shape[0] - off}")
    return data[off:].reshape(N_CONDITIONS, N_BEHAVIORS)


__all__ = [
    "BEHAVIOR_NAMES",
    "CONDITIONS_LAYOUT_LABEL",
    "CONDITION_LABELS",
    "EVENT_NAMES",
    "PROGRESS_LABELS",
    "PROGRESS_LAYOUT_LABEL",
    "TABLE_BEHAVIOR_LABEL",
    "TABLE_CONDITION_LABEL",
    "MalformedMessage",
    "behavior_from_msg",
    "behavior_index",
    "behavior_msg",
    "condition_flags",
    "condition_from_msg",
    "condition_msg",
    "conditions_msg",
    "event_from_msg",
    "event_index",
    "event_msg",
    "event_row",
    "progress_from_msg",
    "progress_msg",
    "table_from_msg",
    "table_msg",
]
