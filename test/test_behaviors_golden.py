"""Regression: every task's controller output is bit-for-bit what it was when the golden data were made.

The golden data (test/data/behaviors_golden.npz) come from
benchmarks/make_behaviors_golden.py: seeded simulator + controller runs of every
task for 1, 5 and 20 robots, with the physics build they were made with.  Performance work on the behavior layer and the
simulator must not change a single bit of them; regenerate the data (in a
commit of its own that says why) only when a change of behavior is intended.
"""

from __future__ import annotations

import importlib.util
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[1]
DATA = ROOT / "test/data/behaviors_golden.npz"


def _maker():
    spec = importlib.util.spec_from_file_location("make_behaviors_golden", ROOT / "benchmarks/make_behaviors_golden.py")
    assert spec is not None and spec.loader is not None
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


MAKER = _maker()


@pytest.fixture(scope="module")
def golden() -> dict[str, np.ndarray]:
    with np.load(DATA) as d:
        return {k: d[k] for k in d.files}


def _same_build(golden: dict[str, np.ndarray]) -> bool:
    return bytes(golden["meta/physics_build"]).decode() == MAKER.physics_build()


@pytest.mark.parametrize(("task", "n"), MAKER.cases())
def test_controller_output_is_bit_for_bit_golden(golden: dict[str, np.ndarray], task: str, n: int) -> None:
    rec = MAKER.run(task, n)
    if not _same_build(golden):
        _compare_until_the_physics_differs(golden, rec, task, n)
        return
    for f in MAKER.FIELDS:
        key = f"{task}/{n}/{f}"
        if key in golden:
            want, got = golden[key], rec[f]
            assert got.dtype == want.dtype and got.shape == want.shape, f"{key}: {got.dtype}{got.shape}"
            if not np.array_equal(got, want, equal_nan=want.dtype.kind == "f"):
                tick = int(np.flatnonzero([not np.array_equal(a, b, equal_nan=want.dtype.kind == "f")
                                           for a, b in zip(got, want, strict=True)])[0])
                pytest.fail(f"{key} differs first at tick {tick}: got {got[tick]!r}, golden {want[tick]!r}")
        digests = MAKER.block_digests(rec[f])
        want_d = golden[f"{key}@digest"]
        bad = np.flatnonzero((digests != want_d).any(axis=1))
        assert bad.size == 0, f"{key}: bytes differ from the golden data from tick {int(bad[0]) * MAKER.BLOCK} on"
    obs_ok = np.array_equal(rec["obs_sha256"], golden[f"{task}/{n}/obs_sha256"])
    assert obs_ok, f"{task}/{n}: observation stream differs"
    for f in ("obs", *MAKER.TICK_FIELDS):
        assert np.array_equal(rec[f"{f}@ticks"], golden[f"{task}/{n}/{f}@ticks"]), f"{task}/{n}/{f}@ticks"


def _compare_until_the_physics_differs(golden: dict[str, np.ndarray], rec: dict[str, np.ndarray], task: str,
                                       n: int) -> None:
    """Another physics build (pymunk's wheel for another Python rounds differently in the last bits of its
    contact solver, and the runs drift apart): the controller is a deterministic function of what it observes,
    so its output must still be the golden one on every tick until the observations first differ."""
    obs_same = (rec["obs@ticks"] == golden[f"{task}/{n}/obs@ticks"]).all(axis=1)
    until = int(np.argmin(obs_same)) if not obs_same.all() else obs_same.size
    if until == 0:
        pytest.skip(f"{task}/{n}: another physics build ({MAKER.physics_build()}): the first observation differs")
    for f in MAKER.TICK_FIELDS:
        got, want = rec[f"{f}@ticks"][:until], golden[f"{task}/{n}/{f}@ticks"][:until]
        bad = np.flatnonzero((got != want).any(axis=1))
        assert bad.size == 0, f"{task}/{n}/{f} differs at tick {int(bad[0])} (observations equal until {until})"
    for f in MAKER.FIELDS:
        key = f"{task}/{n}/{f}"
        if key in golden:
            assert np.array_equal(rec[f][:until], golden[key][:until], equal_nan=golden[key].dtype.kind == "f"), key
        blocks = until // MAKER.BLOCK
        got_d, want_d = MAKER.block_digests(rec[f])[:blocks], golden[f"{key}@digest"][:blocks]
        assert (got_d == want_d).all(), f"{key}: bytes differ before the observations do"
