"""Named random streams derived from one seed.

Every source of randomness in a run draws from its own ``numpy.random.Generator``
spawned from a single ``SeedSequence``, so the same seed gives the same run and
adding draws to one stream never shifts another.
"""

from __future__ import annotations

import numpy as np

#: Stream names in spawn order. Append new names at the end only.
STREAMS: tuple[str, ...] = (
    "placement",
    "hardware",
    "actuation",
    "sensors",
    "radio",
    "position",
    "controllers",
    "learners",
)


def streams(seed: int | np.random.SeedSequence) -> dict[str, np.random.Generator]:
    """One generator per name in :data:`STREAMS`, all derived from ``seed``.

    The children are the ones ``seed.spawn(len(STREAMS))`` gives on a fresh
    sequence, but made directly (``spawn_key + (k,)``) so that ``seed`` is not
    mutated: ``SeedSequence.spawn`` advances the sequence's child counter, which
    would make a second call with the same object give different streams.
    """
    ss = seed if isinstance(seed, np.random.SeedSequence) else np.random.SeedSequence(int(seed))
    return {
        name: np.random.default_rng(
            np.random.SeedSequence(ss.entropy, spawn_key=tuple(ss.spawn_key) + (k,), pool_size=ss.pool_size)
        )
        for k, name in enumerate(STREAMS)
    }


def robot_stream(seed: int, name: str, robot: int) -> np.random.Generator:
    """The generator of stream ``name`` for robot ``robot`` alone (used by per-robot nodes)."""
    index = STREAMS.index(name)
    return np.random.default_rng(np.random.SeedSequence(int(seed), spawn_key=(index, 1_000_000 + int(robot))))


#: First element of the spawn key of :func:`experiment_stream` (no stream of :func:`streams`, whose keys
#: are ``(k,)``, or of :func:`robot_stream`, ``(k, 1_000_000 + robot)``, starts with it).
EXPERIMENT_KEY = 2_000_000


def experiment_stream(seed: int, key: int) -> np.random.Generator:
    """A generator for an experiment's own draws (start poses, headings) with the trial's ``seed``.

    Independent of every simulator and controller stream of the same seed: an experiment that
    places robots itself must not replay, say, the simulator's hardware draws as its headings.
    """
    return np.random.default_rng(np.random.SeedSequence(int(seed), spawn_key=(EXPERIMENT_KEY, int(key))))

