"""The operators of section 4.4 on what each robot knows, vectorised over robots.

Knowledge of other robots comes only from the radio: :class:`Neighbors` is a
per-tick view of the fresh entries of the :class:`~nerd_herd_ros.radio.NeighborTable`
relative to each robot's own position estimate.  Rows are the robots this
controller runs, columns the other robots it has heard of (only columns
heard by some row are kept, so the arrays stay small).  Columns are shared
by all rows (column j is sender ``ids[j]``) until more than
:data:`COMPACT_COLUMNS` senders have been heard; then every row keeps only
its own fresh entries (column j of row i is sender ``col_ids[i, j]``, ascending,
padded with unknown entries), so that a large fleet, where each robot hears
a few dozen of hundreds, does not work on ``n x n`` arrays.  Use
:attr:`Neighbors.col_ids` for per-entry sender ids: it holds in both layouts.

* :func:`neighborhood` is N(i, δ): the other robots within δ of robot i;
* :func:`local_centroid` is C(i, δ): the mean position of N(i, δ);
* :func:`global_centroid` is C_g over everything robot i knows (its fresh
  neighbours and itself);
* :func:`nearest` returns the k nearest members of a neighbourhood.

Rows whose own position is unknown have empty neighbourhoods.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from nerd_herd_ros.radio import STATE_HAS_PUCK, NeighborTable

#: Above this many candidate sender columns the per-tick view is per row (compact) rather than shared.
COMPACT_COLUMNS = 64

#: State-byte bit 1: the sender is moving (commanded a non-zero motion), used by
#: the hierarchical variant of section 4.5.2 (only the highest-id moving robot moves).
STATE_MOVING = 0x02


def wrap(a: np.ndarray) -> np.ndarray:
    """Angles wrapped to [-pi, pi)."""
    return (np.asarray(a) + np.pi) % (2.0 * np.pi) - np.pi


@dataclass
class Neighbors:
    """Fresh radio knowledge of other robots, relative to each row's own estimate.

    Attributes:
        ids: sender id of each column ``(k,)`` in the shared layout; in the compact layout the same as
            ``col_ids``.
        col_ids: ``(n, k)`` sender id of each entry (-1 for padding in the compact layout).
        xy: their last broadcast positions ``(n, k, 2)`` (``nan`` where unknown).
        known: ``(n, k)`` the entry is fresh and the row's own position is known.
        state: their last state bytes ``(n, k)``.
        rel: ``xy - own`` ``(n, k, 2)`` (``nan`` where not known).
        dist: ``(n, k)`` distances, ``inf`` where not known.
        age: ``(n, k)`` seconds since each entry was heard.
    """

    ids: np.ndarray
    xy: np.ndarray
    known: np.ndarray
    state: np.ndarray
    rel: np.ndarray
    dist: np.ndarray
    age: np.ndarray
    col_ids: np.ndarray = None  # type: ignore[assignment]  # set in __post_init__ when not given
    _bearing: tuple[np.ndarray, np.ndarray] | None = field(default=None, init=False, repr=False)
    _known_at: np.ndarray | None = field(default=None, init=False, repr=False)  # flat index of the known entries
    memo: dict = field(default_factory=dict, init=False, repr=False)  # per-tick results shared by behaviors

    def __post_init__(self) -> None:
        if self.col_ids is None:
            self.col_ids = np.broadcast_to(self.ids, self.known.shape)

    @classmethod
    def from_table(cls, table: NeighborTable, t: float, own_xy: np.ndarray, own_known: np.ndarray,
                   candidates: np.ndarray | None = None, compact: bool | None = None) -> Neighbors:
        """The fresh entries of ``table``; ``candidates`` (sorted sender ids) may list every column that was
        ever stored, so the rest of the dense table need not be looked at (the result is the same).

        ``compact`` chooses the per-row layout (default: when more than :data:`COMPACT_COLUMNS`
        candidates, or table columns without ``candidates``).
        """
        if compact is None:
            width = table.max_id + 1 if candidates is None else candidates.shape[0]
            compact = width > COMPACT_COLUMNS
        if compact:
            return cls._compact(table, t, own_xy, own_known)
        if candidates is None:
            fresh = table.fresh(t)
            cols = np.flatnonzero(fresh.any(axis=0))
            fresh = fresh[:, cols]
        else:
            fresh = (t - table.t_rx[:, candidates]) <= table.stale_after  # == table.fresh(t)[:, candidates]
            sel = fresh.any(axis=0)
            cols = candidates[sel]
            fresh = fresh[:, sel]
        xy = table.xy[:, cols]
        known = fresh & own_known[:, None]
        rel = np.where(known[:, :, None], xy - own_xy[:, None, :], np.nan)
        dist = np.where(known, np.hypot(rel[..., 0], rel[..., 1]), np.inf)
        return cls(
            ids=cols.astype(np.int64),
            xy=xy,
            known=known,
            state=table.state[:, cols],
            rel=rel,
            dist=dist,
            age=t - table.t_rx[:, cols],
        )

    @classmethod
    def _compact(cls, table: NeighborTable, t: float, own_xy: np.ndarray, own_known: np.ndarray) -> Neighbors:
        """The per-row layout: row i holds its own fresh entries in ascending sender id, then padding."""
        n = own_xy.shape[0]
        keys = table.fresh_keys(t)  # flat row * (max_id + 1) + sender, ascending
        rows = keys // (table.max_id + 1)
        ids = keys - rows * (table.max_id + 1)
        counts = np.bincount(rows, minlength=n)
        k = int(counts.max()) if n else 0
        # The slots in use: row i's first counts[i] columns, filled in row-major order, i.e. in key order.
        used = np.arange(k) < counts[:, None]
        at = used.ravel().nonzero()[0]  # flat (n * k) index of every entry
        col_ids = np.full((n, k), -1, dtype=np.int64)
        col_ids.ravel()[at] = ids
        # (x, y) pairs are moved as one complex128 each (the same bytes; complex subtraction is per component).
        xy_e = table.xy.reshape(-1, 2).view(np.complex128).ravel().take(keys)
        xy = np.full((n, k, 2), np.nan)
        xy.view(np.complex128).ravel()[at] = xy_e
        state = np.zeros((n, k), dtype=np.int64)
        state.ravel()[at] = table.state.ravel().take(keys)
        age = np.full((n, k), np.inf)
        age.ravel()[at] = t - table.t_rx.ravel().take(keys)
        # The same values as the shared layout's where(known, ...) expressions, computed for known entries only.
        known_e = own_known[rows]
        if not known_e.all():
            at, xy_e, rows = at[known_e], xy_e[known_e], rows[known_e]
        known = np.zeros((n, k), dtype=bool)
        known.ravel()[at] = True
        own = np.ascontiguousarray(own_xy, dtype=float).view(np.complex128).ravel()
        rel_e = xy_e - own.take(rows)
        rel = np.full((n, k, 2), np.nan)
        rel.view(np.complex128).ravel()[at] = rel_e
        dist = np.full((n, k), np.inf)
        dist.ravel()[at] = np.hypot(rel_e.real, rel_e.imag)
        nb = cls(ids=col_ids, xy=xy, known=known, state=state, rel=rel, dist=dist, age=age, col_ids=col_ids)
        nb._known_at = at
        return nb

    @classmethod
    def empty(cls, n: int) -> Neighbors:
        return cls(
            ids=np.zeros(0, dtype=np.int64),
            xy=np.zeros((n, 0, 2)),
            known=np.zeros((n, 0), dtype=bool),
            state=np.zeros((n, 0), dtype=np.int64),
            rel=np.zeros((n, 0, 2)),
            dist=np.zeros((n, 0)),
            age=np.zeros((n, 0)),
        )

    @property
    def n(self) -> int:
        return int(self.known.shape[0])

    @property
    def has_puck(self) -> np.ndarray:
        """``(n, k)`` the neighbour's broadcast says it carries a puck."""
        return (self.state & STATE_HAS_PUCK) != 0

    @property
    def moving(self) -> np.ndarray:
        """``(n, k)`` the neighbour's broadcast says it is moving."""
        return (self.state & STATE_MOVING) != 0

    def kin(self, own_has_puck: np.ndarray) -> np.ndarray:
        """``(n, k)`` known neighbours with the same puck state (section 5.1.2's kinship)."""
        return self.known & (self.has_puck == np.asarray(own_has_puck, dtype=bool)[:, None])

    def bearing(self, heading: np.ndarray) -> np.ndarray:
        """``(n, k)`` bearing of each neighbour from the row's heading, rad (``nan`` where unknown)."""
        if self._bearing is not None and np.array_equal(self._bearing[0], heading):
            return self._bearing[1]
        at = self._known_at
        if at is not None:
            # Only the known entries (rel is nan elsewhere, so is the bearing): the same values, fewer arctan2s.
            b = np.full(self.known.shape, np.nan)
            rel = self.rel.reshape(-1, 2)[at]
            own = heading.take(at // max(self.known.shape[1], 1))
            b.ravel()[at] = wrap(np.arctan2(rel[:, 1], rel[:, 0]) - own)
        else:
            b = wrap(np.arctan2(self.rel[..., 1], self.rel[..., 0]) - heading[:, None])
        self._bearing = (heading.copy(), b)
        return b


def neighborhood(nb: Neighbors, delta: float | np.ndarray, among: np.ndarray | None = None) -> np.ndarray:
    """N(i, δ): ``(n, k)`` mask of the known robots within ``delta`` (optionally only ``among``)."""
    mask = nb.known & (nb.dist <= np.asarray(delta)[..., None] if np.ndim(delta) else nb.dist <= delta)
    return mask if among is None else mask & among


def local_centroid(nb: Neighbors, delta: float | np.ndarray,
                   among: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    """C(i, δ): centroid ``(n, 2)`` of N(i, δ) and its size ``(n,)``; ``nan`` where N is empty."""
    return centroid_of(nb, neighborhood(nb, delta, among))


def centroid_of(nb: Neighbors, mask: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Centroid ``(n, 2)`` of the neighbours selected by ``mask`` ``(n, k)`` and their count ``(n,)``."""
    count = np.add.reduce(mask, axis=1)  # = mask.sum(axis=1) without the method wrapper
    total = np.add.reduce(np.where(mask[:, :, None], nb.xy, 0.0), axis=1)
    with np.errstate(invalid="ignore", divide="ignore"):
        c = total / count[:, None]
    return np.where(count[:, None] > 0, c, np.nan), count


def global_centroid(own_xy: np.ndarray, own_known: np.ndarray, nb: Neighbors,
                    among: np.ndarray | None = None) -> np.ndarray:
    """C_g as robot i knows it: the mean of its own estimate and every known robot ``(n, 2)``.

    ``nan`` for rows whose own position is unknown.
    """
    mask = nb.known if among is None else nb.known & among
    count = mask.sum(axis=1) + 1
    total = np.where(mask[:, :, None], nb.xy, 0.0).sum(axis=1) + np.where(own_known[:, None], own_xy, 0.0)
    return np.where(own_known[:, None], total / count[:, None], np.nan)


def nearest(nb: Neighbors, count: int, delta: float = np.inf,
            among: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    """The ``count`` nearest members of N(i, δ): column indices ``(n, count)`` (-1: none) and distances.

    Distances are ``inf`` where there is no such neighbour.
    """
    mask = neighborhood(nb, delta, among)
    d = np.where(mask, nb.dist, np.inf)
    n, k = d.shape
    if k == 0:
        return np.full((n, count), -1, dtype=np.int64), np.full((n, count), np.inf)
    if count == 1:
        j = np.argmin(d, axis=1)
        dist = d[np.arange(n), j]
        return np.where(np.isfinite(dist), j, -1)[:, None], dist[:, None]
    take = min(count, k)
    order = np.argsort(d, axis=1, kind="stable")[:, :take]
    dist = np.take_along_axis(d, order, axis=1)
    idx = np.where(np.isfinite(dist), order, -1)
    if take < count:
        idx = np.concatenate([idx, np.full((n, count - take), -1, dtype=np.int64)], axis=1)
        dist = np.concatenate([dist, np.full((n, count - take), np.inf)], axis=1)
    return idx, dist


def gather(values: np.ndarray, idx: np.ndarray) -> np.ndarray:
    """``values[i, idx[i, j]]`` for ``(n, k, ...)`` values and ``(n, m)`` indices (``nan`` where idx < 0)."""
    n = values.shape[0]
    if values.shape[1] == 0:
        return np.full(idx.shape + values.shape[2:], np.nan)
    safe = np.maximum(idx, 0)
    out = values[np.arange(n)[:, None], safe].astype(float)
    bad = idx < 0
    out[bad] = np.nan
    return out
