"""What every behavior sees each tick, and the interface basic behaviors implement."""

from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from nerd_herd_ros.behaviors.motion import Motion
from nerd_herd_ros.behaviors.operators import Neighbors
from nerd_herd_ros.behaviors.params import BehaviorParams
from nerd_herd_ros.behaviors.state import RobotState, SensorView


@dataclass
class Context:
    """One tick's robot-side inputs (nothing here is ground truth).

    Attributes:
        state: the robot-side state (estimates, neighbour table, clock, counters).
        sensors: validated sensor readings of this tick.
        nb: fresh radio neighbours relative to the own estimates.
        conditions: condition predicates of this tick by name, ``(n,)`` bool each.
        rng: the injected generator every random choice draws from.
        v_last: forward speed commanded in the previous tick ``(n,)``.
    """

    state: RobotState
    sensors: SensorView
    nb: Neighbors
    conditions: dict[str, np.ndarray]
    rng: np.random.Generator
    v_last: np.ndarray

    @property
    def n(self) -> int:
        return self.state.n

    @property
    def t(self) -> float:
        return self.state.t

    @property
    def dt(self) -> float:
        return self.state.dt

    @property
    def xy(self) -> np.ndarray:
        return self.state.xy

    @property
    def heading(self) -> np.ndarray:
        return self.state.heading

    @property
    def known(self) -> np.ndarray:
        return self.state.position_known


class Behavior(ABC):
    """A basic behavior: per-robot memory arrays and a vectorised :meth:`step`.

    ``sections`` names the :class:`BehaviorParams` sections the behavior reads;
    a compound-behavior node may override exactly those.  ``step`` computes the
    output for every robot but commits memory (timers, counters) only for the
    ``rows`` whose output will be used this tick, so a behavior that is not
    selected for a robot does not age its motor programs.
    """

    name: ClassVar[str] = ""
    sections: ClassVar[tuple[str, ...]] = ()
    description: ClassVar[str] = ""

    def __init__(self, n: int, params: BehaviorParams, source: int = -1) -> None:
        self.n = n
        self.params = params
        self.source = source

    @abstractmethod
    def step(self, ctx: Context, rows: np.ndarray) -> Motion:
        """This tick's output for every robot; memory is committed for ``rows`` only."""

    @staticmethod
    def commit(rows: np.ndarray, new: np.ndarray, old: np.ndarray) -> np.ndarray:
        """``new`` where ``rows`` else ``old`` (memory update restricted to the used rows).

        Where every row is used this is ``new`` itself, not a copy: pass an array the caller owns.
        """
        if np.count_nonzero(rows) == rows.size and new.dtype == old.dtype and new.shape == old.shape:
            return new
        return np.where(rows.reshape(rows.shape + (1,) * (new.ndim - 1)), new, old)
