"""Small helpers every experiment module shares: row selection, placement, its own generator, matplotlib."""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np


def select(rows: Sequence[Mapping[str, Any]], **where: Any) -> list[Mapping[str, Any]]:
    """The rows whose columns equal every ``where`` value."""
    return [r for r in rows if all(r.get(k) == v for k, v in where.items())]


def column(rows: Sequence[Mapping[str, Any]], key: str) -> list[float]:
    """``key`` of every row as floats (missing / ``None`` -> nan)."""
    out = []
    for r in rows:
        v = r.get(key)
        out.append(math.nan if v is None else float(v))
    return out


def own_rng(seed: int, key: int) -> np.random.Generator:
    """A generator for an experiment's own draws (placement, headings), independent of the simulator's streams.

    (Until 2026-12-13 this was ``spawn_key=(key,)``, the very key of ``rng.streams(seed)``'s
    stream number ``key``: the dispersion headings replayed the simulator's hardware stream, the
    homing starts its actuation stream and the following heading its sensor stream.)
    """
    from nerd_herd_ros.rng import experiment_stream

    return experiment_stream(seed, key)


def place(sim: Any, poses: np.ndarray) -> Any:
    """Put every robot at ``poses`` ``(n, 3)`` (before the first step) and return the new observation.

    The poses come from the experiment's options (a spacing, a margin), so a pose outside the arena is a
    :class:`~nerd_herd_ros.params.ConfigError` (exit 2, "check the --set options"), not a crash.
    """
    from nerd_herd_ros.params import ConfigError

    for i, (x, y, th) in enumerate(np.asarray(poses, dtype=float)):
        try:
            sim.place_robot(i, float(x), float(y), float(th))
        except ValueError as exc:
            raise ConfigError(f"the options put robot {i} where it cannot start: {exc}") from exc
    return sim.observe()


def distances(xy: np.ndarray) -> np.ndarray:
    """``(n, n)`` true centre distances, ``inf`` on the diagonal."""
    xy = np.asarray(xy, dtype=float)[:, :2]
    d = np.hypot(xy[:, None, 0] - xy[None, :, 0], xy[:, None, 1] - xy[None, :, 1])
    np.fill_diagonal(d, np.inf)
    return d


def group_count(xy: np.ndarray, link: float) -> int:
    """Number of groups of robots connected by true centre distances below ``link``.

    The connected components of the graph whose edges join robots closer than
    ``link`` (a chain of close neighbours is one group).  A depth-first
    search in numpy: for the few to few dozen robots of an experiment it is
    several times cheaper than scipy's ``connected_components``, and the
    aggregation trial calls it every tick.
    """
    n = np.asarray(xy).shape[0]
    if n <= 1:
        return n
    adj = distances(xy) < link
    seen = np.zeros(n, dtype=bool)
    groups = 0
    for s in range(n):
        if seen[s]:
            continue
        groups += 1
        stack = [s]
        seen[s] = True
        while stack:
            nxt = np.flatnonzero(adj[stack.pop()] & ~seen)
            seen[nxt] = True
            stack.extend(nxt.tolist())
    return groups


def plt() -> Any:
    """matplotlib.pyplot on the non-interactive Agg backend (figures are written to files)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as pyplot

    return pyplot
