"""The neighbour table's live index and the per-row (compact) neighbour view of large fleets.

The compact layout must carry exactly the entries, values and meaning of the
shared-column layout; a controller must produce the same commands with
either.
"""

from __future__ import annotations

import numpy as np
import pytest

from nerd_herd_ros import rng as rngmod
from nerd_herd_ros.behaviors import operators
from nerd_herd_ros.behaviors.controller import make_controller
from nerd_herd_ros.behaviors.operators import Neighbors
from nerd_herd_ros.params import build
from nerd_herd_ros.radio import NeighborTable, encode
from nerd_herd_ros.sim.config import SimConfig
from nerd_herd_ros.sim.simulator import Simulator


def _random_table(g: np.random.Generator, n: int = 12, max_id: int = 30, ticks: int = 40):
    table = NeighborTable(np.arange(n), max_id, stale_after=1.5)
    times = []
    for k in range(ticks):
        t = 0.1 * k
        m = int(g.integers(0, 25))
        senders = g.integers(0, max_id + 1, m)
        rx = g.integers(0, n, m)
        packets = encode(senders, g.uniform(0.0, 5.0, (m, 2)), g.integers(0, 4, m))
        table.update(t, rx, packets)
        times.append(t)
    return table, times


def test_fresh_entries_match_the_dense_table() -> None:
    g = np.random.default_rng(3)
    table = NeighborTable(np.arange(12), 30, stale_after=1.5)
    for k in range(60):
        t = 0.1 * k
        m = int(g.integers(0, 25))
        table.update(t, g.integers(0, 12, m), encode(g.integers(0, 31, m), g.uniform(0, 5, (m, 2)), np.zeros(m)))
        rows, cols = table.fresh_entries(t + 0.05)
        want_rows, want_cols = np.nonzero(table.fresh(t + 0.05))
        assert rows.tolist() == want_rows.tolist() and cols.tolist() == want_cols.tolist()
    # Back in time: the index is rebuilt, entries dropped as stale are fresh again.
    for t in (2.0, 0.5, 5.9):
        rows, cols = table.fresh_entries(t)
        want_rows, want_cols = np.nonzero(table.fresh(t))
        assert rows.tolist() == want_rows.tolist() and cols.tolist() == want_cols.tolist()


def test_compact_view_holds_the_same_entries() -> None:
    g = np.random.default_rng(5)
    table, times = _random_table(g)
    t = times[-1]
    own_xy = g.uniform(0.0, 5.0, (12, 2))
    own_known = g.uniform(size=12) < 0.8
    dense = Neighbors.from_table(table, t, own_xy, own_known, compact=False)
    compact = Neighbors.from_table(table, t, own_xy, own_known, compact=True)
    for i in range(12):
        cols = compact.col_ids[i] >= 0
        ids = compact.col_ids[i, cols]
        assert np.all(np.diff(ids) > 0)  # ascending sender ids
        assert cols.tolist() == sorted(cols.tolist(), reverse=True)  # entries first, then padding
        fresh_ids = dense.ids[(t - table.t_rx[i, dense.ids]) <= table.stale_after]
        assert ids.tolist() == fresh_ids.tolist()
        j = np.searchsorted(dense.ids, ids)
        for name in ("known", "dist", "state", "age"):
            np.testing.assert_array_equal(getattr(compact, name)[i, cols], getattr(dense, name)[i, j])
        np.testing.assert_array_equal(compact.rel[i, cols], dense.rel[i, j])
        np.testing.assert_array_equal(compact.xy[i, cols], dense.xy[i, j])
        assert not compact.known[i, ~cols].any()
        heading = g.uniform(-np.pi, np.pi, 12)
        np.testing.assert_array_equal(compact.bearing(heading)[i, cols], dense.bearing(heading)[i, j])
    np.testing.assert_array_equal(dense.col_ids, np.broadcast_to(dense.ids, dense.known.shape))


@pytest.mark.parametrize("task", ["safe_wander", "disperse", "flock", "forage"])
def test_controller_output_is_the_same_in_both_layouts(task: str, monkeypatch: pytest.MonkeyPatch) -> None:
    n = 30
    cfg = build(SimConfig, {"robots": {"count": n}, "arena": {"width": 6.0, "height": 6.0}})

    def run(threshold: int) -> list[np.ndarray]:
        monkeypatch.setattr(operators, "COMPACT_COLUMNS", threshold)
        sim = Simulator(cfg)
        obs = sim.reset(2)
        ctrl = make_controller(task, n, rng=rngmod.streams(2)["controllers"])
        out = []
        for _ in range(80):
            cmd = ctrl.step(obs)
            out += [cmd.v, cmd.w, cmd.grip, cmd.tx, cmd.tx_packets, ctrl.conditions.copy(), ctrl.active_index]
            obs = sim.step(cmd)
        return out

    shared, compact = run(10**9), run(0)
    for a, b in zip(shared, compact, strict=True):
        assert a.tobytes() == b.tobytes()
