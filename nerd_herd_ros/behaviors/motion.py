"""Behavior outputs and the common converter to (v, w) for a non-holonomic robot.

All basic behaviors are expressed, as in section 4.4, as velocity commands
``command(v)``: a desired world-frame velocity vector per robot.  Egocentric
rules ("turn left by u") are written as the vector ``v (cos(θ+u), sin(θ+u))``
with θ the robot's own heading estimate; the converter subtracts the same θ,
so they act exactly egocentrically whatever the error of θ.

Two kinds of output cannot be vectors: the timed motor programs of
Avoid-Everything-Else ("back up and turn", "stop and wait") and of the
utility behaviors.  They are *direct* (v, w) commands, which override vectors
wherever they are combined.  A behavior may also state an opinion about the
gripper and ask to *hold* the selection of a temporal combination until its
motor program is finished.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from nerd_herd_ros.behaviors.operators import wrap
from nerd_herd_ros.behaviors.params import MotionParams

#: Gripper opinions.
GRIP_NONE, GRIP_RELEASE, GRIP_CLOSE = -1, 0, 1


@dataclass
class Motion:
    """One behavior's output for every robot (one row each).

    Attributes:
        vec: desired world-frame velocity ``(n, 2)``, m/s.
        active: ``(n,)`` the behavior has an opinion (its trigger holds).
        direct: ``(n,)`` a motor program (``v``, ``w``) overrides vectors.
        v, w: that program's forward speed and turn rate ``(n,)``.
        grip: ``(n,)`` int8 gripper opinion (:data:`GRIP_NONE`, ``GRIP_RELEASE``, ``GRIP_CLOSE``).
        hold: ``(n,)`` a motor program is under way; keep this behavior selected.
        source: ``(n,)`` index of the graph node that produced each row (introspection).
    """

    vec: np.ndarray
    active: np.ndarray
    direct: np.ndarray
    v: np.ndarray
    w: np.ndarray
    grip: np.ndarray
    hold: np.ndarray
    source: np.ndarray

    @classmethod
    def idle(cls, n: int, source: int = -1) -> Motion:
        """No opinion for any robot."""
        grip, src = _templates(n, source)
        # Two allocations for the five scalar rows (each row its own contiguous view); no dataclass __init__ call.
        f = np.zeros((3, n), dtype=bool)
        vw = np.zeros((2, n))
        m = object.__new__(cls)
        m.__dict__.update(vec=np.zeros((n, 2)), active=f[0], direct=f[1], v=vw[0], w=vw[1], grip=grip.copy(),
                          hold=f[2], source=src.copy())
        return m

    @classmethod
    def idle_shared(cls, n: int, source: int = -1) -> Motion:
        """A cached, read-only :meth:`idle` (for outputs that are only read, such as unused graph nodes).

        Never modify it, not even by rebinding its attributes (:meth:`replace`, :meth:`set_direct`).
        """
        key = (n, source)
        m = _IDLE.get(key)
        if m is None:
            m = cls.idle(n, source)
            for a in (m.vec, m.active, m.direct, m.v, m.w, m.grip, m.hold, m.source):
                a.flags.writeable = False
            if len(_IDLE) > 4096:
                _IDLE.clear()
            _IDLE[key] = m
        return m

    @classmethod
    def vector(cls, vec: np.ndarray, active: np.ndarray, source: int = -1) -> Motion:
        """A vector output, zero where not active."""
        n = vec.shape[0]
        act = np.array(active, dtype=bool)
        grip, src = _templates(n, source)
        f = np.zeros((2, n), dtype=bool)
        vw = np.zeros((2, n))
        m = object.__new__(cls)
        m.__dict__.update(vec=np.where(act[:, None] & np.isfinite(vec), vec, 0.0), active=act, direct=f[0],
                          v=vw[0], w=vw[1], grip=grip.copy(), hold=f[1], source=src.copy())
        return m

    @property
    def n(self) -> int:
        return int(self.active.shape[0])

    def copy(self) -> Motion:
        return Motion(vec=self.vec.copy(), active=self.active.copy(), direct=self.direct.copy(), v=self.v.copy(),
                      w=self.w.copy(), grip=self.grip.copy(), hold=self.hold.copy(), source=self.source.copy())

    def set_direct(self, rows: np.ndarray, v: np.ndarray | float, w: np.ndarray | float) -> None:
        """Make ``rows`` (bool mask) direct (v, w) commands."""
        if not np.count_nonzero(rows):
            return
        self.direct = self.direct | rows
        self.active = self.active | rows
        self.v = np.where(rows, v, self.v)
        self.w = np.where(rows, w, self.w)
        self.vec = np.where(rows[:, None], 0.0, self.vec)

    def replace(self, rows: np.ndarray, other: Motion, keep_grip: bool = False, keep_hold: bool = False) -> None:
        """Take ``other``'s rows where ``rows`` (bool mask)."""
        k = np.count_nonzero(rows)
        if not k:
            return
        if k == rows.shape[0]:  # every row: plain copies (what np.where would give)
            self.vec = other.vec.copy()
            self.active = other.active.copy()
            self.direct = other.direct.copy()
            self.v = other.v.copy()
            self.w = other.w.copy()
            self.source = other.source.copy()
            if not keep_grip:
                self.grip = other.grip.astype(np.int8)
            if not keep_hold:
                self.hold = other.hold.copy()
            return
        self.vec = np.where(rows[:, None], other.vec, self.vec)
        self.active = np.where(rows, other.active, self.active)
        self.direct = np.where(rows, other.direct, self.direct)
        self.v = np.where(rows, other.v, self.v)
        self.w = np.where(rows, other.w, self.w)
        self.source = np.where(rows, other.source, self.source)
        if not keep_grip:
            self.grip = np.where(rows, other.grip, self.grip).astype(np.int8)
        if not keep_hold:
            self.hold = np.where(rows, other.hold, self.hold)


_TEMPLATES: dict[tuple[int, int], tuple[np.ndarray, np.ndarray]] = {}
_IDLE: dict[tuple[int, int], Motion] = {}


def _templates(n: int, source: int) -> tuple[np.ndarray, np.ndarray]:
    """Read-only ``grip`` (all GRIP_NONE) and ``source`` rows for :meth:`Motion.idle` (copied, never shared)."""
    key = (n, source)
    t = _TEMPLATES.get(key)
    if t is None:
        grip = np.full(n, GRIP_NONE, dtype=np.int8)
        src = np.full(n, source, dtype=np.int64)
        grip.flags.writeable = False
        src.flags.writeable = False
        if len(_TEMPLATES) > 4096:
            _TEMPLATES.clear()
        t = _TEMPLATES[key] = (grip, src)
    return t


def select(outputs: Sequence[Motion], choice: np.ndarray, n: int, source: int = -1) -> Motion:
    """Row ``i`` of ``outputs[choice[i]]`` (rows with ``choice < 0`` idle)."""
    if n and outputs:
        lo, hi = int(choice.min()), int(choice.max())
        if 0 <= lo and hi < len(outputs):
            if lo == hi:  # one option for every row: plain copies (what replace gives)
                out = outputs[lo].copy()
                out.grip = out.grip.astype(np.int8, copy=False)
                return out
            if hi - lo < 32:  # ndarray.choose takes at most 32 choices
                # Every row takes some option: gather each field row by row (the values replace would give).
                opts = outputs[lo:hi + 1]
                idx = choice - lo if lo else choice
                out = object.__new__(Motion)
                out.__dict__.update(
                    vec=idx[:, None].choose([m.vec for m in opts]),
                    active=idx.choose([m.active for m in opts]),
                    direct=idx.choose([m.direct for m in opts]),
                    v=idx.choose([m.v for m in opts]),
                    w=idx.choose([m.w for m in opts]),
                    grip=idx.choose([m.grip for m in opts]).astype(np.int8, copy=False),
                    hold=idx.choose([m.hold for m in opts]),
                    source=idx.choose([m.source for m in opts]),
                )
                return out
    out = Motion.idle(n, source)
    for k, m in enumerate(outputs):
        out.replace(choice == k, m)
    return out


def heading_vector(heading: np.ndarray, speed: np.ndarray | float, turn: np.ndarray | float = 0.0) -> np.ndarray:
    """``speed (cos(θ+u), sin(θ+u))`` ``(n, 2)``: an egocentric rule as a world vector."""
    a = np.asarray(heading + turn)
    s = np.asarray(speed, dtype=float)
    out = np.empty((a.shape[0], 2))
    if s.ndim:
        out[:, 0] = s * np.cos(a)
        out[:, 1] = s * np.sin(a)
        return out
    np.cos(a, out=out[:, 0])
    np.sin(a, out=out[:, 1])
    return s * out


def toward(rel: np.ndarray, speed: float | np.ndarray) -> np.ndarray:
    """``v_0 / ||rel|| · rel`` ``(n, 2)`` (zero where ``rel`` is zero or not finite)."""
    norm = np.hypot(rel[:, 0], rel[:, 1])
    ok = np.isfinite(norm) & (norm > 1e-9)
    with np.errstate(invalid="ignore", divide="ignore"):
        unit = np.where(ok[:, None], rel / norm[:, None], 0.0)
    return unit * np.asarray(speed, dtype=float).reshape(-1, 1) if np.ndim(speed) else unit * speed


def to_command(vec: np.ndarray, heading: np.ndarray, params: MotionParams) -> tuple[np.ndarray, np.ndarray]:
    """The converter: desired world-frame velocities ``(n, 2)`` -> forward speed and turn rate ``(n,)``.

    The robot turns toward the vector's direction at ``turn_gain`` times the
    heading error (clipped to ``max_turn_rate``) and moves forward at the
    vector's length scaled by ``cos(error)``; errors beyond ``reverse_angle``
    are turned in place.  Vectors shorter than ``min_speed`` stop the robot.
    """
    vec = np.asarray(vec, dtype=float)
    vec = np.where(np.isfinite(vec), vec, 0.0)
    speed = np.hypot(vec[:, 0], vec[:, 1])
    err = wrap(np.arctan2(vec[:, 1], vec[:, 0]) - heading)
    moving = speed >= params.min_speed
    w = np.minimum(np.maximum(params.turn_gain * err, -params.max_turn_rate), params.max_turn_rate)  # = np.clip
    v = np.where(np.abs(err) < params.reverse_angle, np.minimum(speed, params.max_speed) * np.cos(err), 0.0)
    v = np.maximum(v, 0.0)
    return np.where(moving, v, 0.0), np.where(moving, w, 0.0)
