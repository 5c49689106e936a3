"""Named random streams: the same seed gives the same streams, whatever its type."""

from __future__ import annotations

import numpy as np
import pytest

from nerd_herd_ros import rng as rngmod


def _draws(gens: dict[str, np.random.Generator]) -> dict[str, np.ndarray]:
    return {name: g.integers(0, 2**62, size=4) for name, g in gens.items()}


def _spawned(ss: np.random.SeedSequence) -> dict[str, np.ndarray]:
    """What the streams were before the fix: ``ss.spawn`` on a fresh sequence."""
    children = ss.spawn(len(rngmod.STREAMS))
    return _draws({name: np.random.default_rng(c) for name, c in zip(rngmod.STREAMS, children, strict=True)})


def _same(a: dict[str, np.ndarray], b: dict[str, np.ndarray]) -> bool:
    return a.keys() == b.keys() and all(np.array_equal(a[k], b[k]) for k in a)


def test_same_seed_sequence_object_twice_gives_same_streams() -> None:
    ss = np.random.SeedSequence(1234)
    first = _draws(rngmod.streams(ss))
    second = _draws(rngmod.streams(ss))
    assert _same(first, second)
    assert ss.n_children_spawned == 0  # the caller's sequence is not mutated


@pytest.mark.parametrize(
    "make",
    [
        lambda: np.random.SeedSequence(0),
        lambda: np.random.SeedSequence(2**63 - 1),
        lambda: np.random.SeedSequence(7, spawn_key=(3, 5)),
        lambda: np.random.SeedSequence(11, pool_size=8),
    ],
)
def test_streams_equal_spawn_on_a_fresh_sequence(make) -> None:
    assert _same(_draws(rngmod.streams(make())), _spawned(make()))


@pytest.mark.parametrize("seed", [0, 1, 42, 2**40 + 3])
def test_int_seed_streams_unchanged(seed: int) -> None:
    assert _same(_draws(rngmod.streams(seed)), _spawned(np.random.SeedSequence(seed)))
    assert _same(_draws(rngmod.streams(seed)), _draws(rngmod.streams(np.random.SeedSequence(seed))))


def test_streams_are_distinct() -> None:
    draws = _draws(rngmod.streams(5))
    assert len({tuple(v) for v in draws.values()}) == len(rngmod.STREAMS)


@pytest.mark.parametrize("key", [0, 1, 2, 3, 7])
def test_an_experiments_own_stream_is_none_of_the_runs_streams(key: int) -> None:
    from nerd_herd_ros.experiments.common import own_rng

    seed = 12345
    own = own_rng(seed, key).integers(0, 2**62, size=8).tolist()
    run = [g.integers(0, 2**62, size=8).tolist() for g in rngmod.streams(seed).values()]
    robots = [rngmod.robot_stream(seed, name, r).integers(0, 2**62, size=8).tolist()
              for name in rngmod.STREAMS for r in range(4)]
    assert own not in run and own not in robots
    assert own == own_rng(seed, key).integers(0, 2**62, size=8).tolist()  # and it is seeded
    assert own != own_rng(seed, key + 1).integers(0, 2**62, size=8).tolist()
