"""Regression: every task's controller output is bit-for-bit what it was when the golden data were made.

The golden data (test/data/behaviors_golden.npz) come from
benchmarks/make_behaviors_golden.py: seeded simulator + controller runs of every
task for 1, 5 and 20 robots.  Performance work on the behavior layer and the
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


@pytest.mark.parametrize(("task", "n"), MAKER.cases())
def test_controller_output_is_bit_for_bit_golden(golden: dict[str, np.ndarray], task: str, n: int) -> None:
    rec = MAKER.run(task, n)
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
