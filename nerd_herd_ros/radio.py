"""Radio packets: the bytes robots broadcast, and what a receiver learns from them.

The R2 learning robots broadcast 6-byte messages at 1 Hz (thesis section 8.1);
the Nerd Herd one byte per second (section 4.2.3).  Robots use the broadcasts
to tell kin from other obstacles and to know where their neighbours are.  Our
packet keeps the R2's six payload bytes (16-bit id, x and y in centimetres,
one state byte) and adds one framing byte in front and a CRC-8 behind, because
the thesis reports that up to half of the data were lost *or incorrect*: a
receiver must be able to reject a garbled packet rather than act on it.

Layout (little endian, 9 bytes)::

    0      magic 0xA5
    1..2   sender id, uint16
    3..4   x, int16, centimetres in the arena frame
    5..6   y, int16, centimetres
    7      state byte (bit 0: carrying a puck; bits 1-7 free for behaviors)
    8      CRC-8 (polynomial 0x07) over bytes 0..7

Everything here works on arrays of packets ``(m, PACKET_LEN)``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit

PACKET_LEN = 9
MAGIC = 0xA5
STATE_HAS_PUCK = 0x01


def _crc8_table() -> np.ndarray:
    table = np.zeros(256, dtype=np.uint8)
    for byte in range(256):
        crc = byte
        for _ in range(8):
            crc = ((crc << 1) ^ 0x07) if crc & 0x80 else (crc << 1)
            crc &= 0xFF
        table[byte] = crc
    return table


_CRC_TABLE = _crc8_table()


def _crc8_serial(data: np.ndarray) -> np.ndarray:
    """CRC-8 byte by byte (the reference the position tables are built from)."""
    crc = np.zeros(data.shape[0], dtype=np.uint8)
    for col in range(data.shape[1]):
        crc = _CRC_TABLE[crc ^ data[:, col]]
    return crc


_CRC_POS_TABLES: dict[int, tuple[np.ndarray, np.ndarray]] = {}


def _crc8_pos_table(k: int) -> tuple[np.ndarray, np.ndarray]:
    """For ``k``-byte messages: the flat ``(k * 256,)`` table of the CRC of one byte value at one position
    with zeros elsewhere, and the ``(k,)`` offsets of each position's 256 entries."""
    entry = _CRC_POS_TABLES.get(k)
    if entry is None:
        msgs = np.zeros((k, 256, k), dtype=np.uint8)
        msgs[np.arange(k), :, np.arange(k)] = np.arange(256, dtype=np.uint8)
        entry = (_crc8_serial(msgs.reshape(k * 256, k)), np.arange(k, dtype=np.intp) * 256)
        _CRC_POS_TABLES[k] = entry
    return entry


def crc8(data: np.ndarray) -> np.ndarray:
    """CRC-8 of every row of ``data`` ``(m, k)`` uint8 -> ``(m,)`` uint8.

    A CRC with zero initial value and no final XOR is linear over GF(2): the
    CRC of a message is the XOR of the CRCs of its bytes, each in its place
    with zeros elsewhere.  One table look-up per byte and one XOR reduction
    replace the byte-serial loop (the same values).
    """
    k = data.shape[1]
    if k == 0:
        return np.zeros(data.shape[0], dtype=np.uint8)
    table, offsets = _crc8_pos_table(k)
    return np.bitwise_xor.reduce(table.take(offsets + data), axis=1)


@njit(cache=True, nogil=True)
def _pack(ids, xy, state, table, out):  # noqa: ANN001, ANN202
    """Write packets into ``out`` ``(m, PACKET_LEN)``; 0, or 1 for a non-finite position, 2 for an id not in 16 bits.

    Byte for byte the layout of the module docstring: ``rint`` centimetres
    clipped to int16, little endian, and the byte-serial CRC-8.
    """
    for r in range(ids.shape[0]):
        if not (math.isfinite(xy[r, 0]) and math.isfinite(xy[r, 1])):
            return 1
        if ids[r] < 0 or ids[r] > 0xFFFF:
            return 2
    for r in range(ids.shape[0]):
        out[r, 0] = MAGIC
        out[r, 1] = ids[r] & 0xFF
        out[r, 2] = ids[r] >> 8
        for k in range(2):
            cm = min(max(np.rint(xy[r, k] * 100.0), -32768.0), 32767.0)
            word = int(cm) & 0xFFFF
            out[r, 3 + 2 * k] = word & 0xFF
            out[r, 4 + 2 * k] = word >> 8
        out[r, 7] = state[r] & 0xFF
        crc = 0
        for col in range(8):
            crc = table[crc ^ out[r, col]]
        out[r, 8] = crc
    return 0


def encode(ids: np.ndarray, xy: np.ndarray, state: np.ndarray) -> np.ndarray:
    """Packets for robots ``ids`` at positions ``xy`` (m) with ``state`` bytes.

    Positions are clipped to the int16 centimetre range; ``nan`` positions are
    not encodable and raise ``ValueError`` (a robot without a position fix
    must not transmit one).
    """
    ids = np.ascontiguousarray(ids, dtype=np.int64).reshape(-1)
    xy = np.ascontiguousarray(xy, dtype=np.float64).reshape(-1, 2)
    state = np.ascontiguousarray(state, dtype=np.int64).reshape(-1)
    if state.shape[0] != ids.shape[0] or xy.shape[0] != ids.shape[0]:
        raise ValueError(f"radio.encode: {ids.shape[0]} ids, {xy.shape[0]} positions, {state.shape[0]} states")
    out = np.empty((ids.shape[0], PACKET_LEN), dtype=np.uint8)
    err = _pack(ids, xy, state, _CRC_TABLE, out)
    if err == 1:
        raise ValueError("radio.encode: position must be finite")
    if err == 2:
        raise ValueError("radio.encode: robot id must fit in 16 bits")
    return out


@dataclass
class Decoded:
    """Decoded packets; ``valid`` marks the rows that passed every check."""

    valid: np.ndarray
    ids: np.ndarray
    xy: np.ndarray
    state: np.ndarray


def decode(packets: np.ndarray) -> Decoded:
    """Decode ``(m, PACKET_LEN)`` raw packets (or a flat buffer of whole packets); invalid rows are flagged,
    not raised.  An array of another shape is a ``ValueError`` (its rows are not packets)."""
    packets = np.asarray(packets, dtype=np.uint8)
    if packets.ndim == 1 and packets.shape[0] % PACKET_LEN == 0:
        packets = packets.reshape(-1, PACKET_LEN)
    if packets.ndim != 2 or packets.shape[1] != PACKET_LEN:
        raise ValueError(f"radio.decode: expected (m, {PACKET_LEN}) packets, got an array of shape {packets.shape}")
    m = packets.shape[0]
    valid = (packets[:, 0] == MAGIC) & (crc8(packets[:, :8]) == packets[:, 8])
    ids = np.ascontiguousarray(packets[:, 1:3]).view("<u2").reshape(m).astype(np.int64)
    cm = np.ascontiguousarray(packets[:, 3:7]).view("<i2").reshape(m, 2)
    return Decoded(
        valid=valid,
        ids=ids,
        xy=cm.astype(float) / 100.0,
        state=packets[:, 7].astype(np.int64),
    )


def split_payload(payload: bytes | bytearray | memoryview) -> tuple[np.ndarray, int]:
    """Split a radio receive buffer into whole packets.

    Returns the ``(m, PACKET_LEN)`` packets and the number of trailing bytes
    that did not form a whole packet (a truncated transmission, to be counted
    as rejected by the caller).
    """
    raw = np.frombuffer(bytes(payload), dtype=np.uint8)
    m = raw.shape[0] // PACKET_LEN
    return raw[: m * PACKET_LEN].reshape(m, PACKET_LEN), int(raw.shape[0] - m * PACKET_LEN)


class NeighborTable:
    """What each receiving robot last heard from each sender (robot-side state).

    Rows are receivers (the robots this controller runs), columns are sender
    ids ``0 .. max_id``.  Entries older than ``stale_after`` seconds are
    treated as unknown, so a neighbour that went silent is forgotten.

    Rejected packets (bad magic, CRC, unknown sender id, a sender claiming a
    receiver's own id) are counted in :attr:`rejected` and never stored.

    Besides the dense arrays the table keeps a sorted index of the entries
    that may still be fresh, so that :meth:`fresh_entries` costs in proportion
    to what the robots hear rather than to ``n * (max_id + 1)`` (large fleets).
    """

    def __init__(self, own_ids: np.ndarray, max_id: int, stale_after: float) -> None:
        self.own_ids = np.asarray(own_ids, dtype=np.int64).reshape(-1)
        self.max_id = int(max_id)
        self.stale_after = float(stale_after)
        n = self.own_ids.shape[0]
        k = self.max_id + 1
        self.xy = np.full((n, k, 2), np.nan)
        self.state = np.zeros((n, k), dtype=np.int64)
        self.t_rx = np.full((n, k), -np.inf)
        self.rejected = 0
        self.accepted = 0
        self._live = np.zeros(0, dtype=np.int64)  # sorted flat keys row * k + col, a superset of the fresh ones
        self._is_live = np.zeros(n * k, dtype=bool)
        self._live_t = -np.inf  # the latest t the index was pruned at

    def update(self, t: float, rx_robot: np.ndarray, rx_packets: np.ndarray) -> None:
        """Store the packets delivered at time ``t`` to receiver rows ``rx_robot``."""
        if rx_packets.shape[0] == 0:
            return
        dec = decode(rx_packets)
        rx_robot = np.asarray(rx_robot, dtype=np.int64)
        n = self.own_ids.shape[0]
        # A delivery to a receiver row this table does not hold is as bad as a garbled packet.
        ok = dec.valid & (dec.ids <= self.max_id) & (rx_robot >= 0) & (rx_robot < n)
        ok &= dec.ids != self.own_ids[np.clip(rx_robot, 0, max(n - 1, 0))]
        self.rejected += int((~ok).sum())
        self.accepted += int(ok.sum())
        r, s = rx_robot[ok], dec.ids[ok]
        self.xy[r, s] = dec.xy[ok]
        self.state[r, s] = dec.state[ok]
        self.t_rx[r, s] = t
        if r.shape[0]:
            keys = r * (self.max_id + 1) + s
            new = keys[~self._is_live[keys]]
            if new.shape[0]:
                new = np.unique(new)
                self._is_live[new] = True
                self._live = np.insert(self._live, np.searchsorted(self._live, new), new)

    def fresh(self, t: float) -> np.ndarray:
        """``(n, max_id+1)`` bool: entries heard within ``stale_after`` of ``t``."""
        return (t - self.t_rx) <= self.stale_after

    def fresh_entries(self, t: float) -> tuple[np.ndarray, np.ndarray]:
        """Rows and sender ids of the fresh entries at ``t``, sorted by row then id (``np.nonzero(fresh(t))``)."""
        keys = self.fresh_keys(t)
        rows = keys // (self.max_id + 1)
        return rows, keys - rows * (self.max_id + 1)

    def fresh_keys(self, t: float) -> np.ndarray:
        """Flat indices ``row * (max_id + 1) + sender`` of the fresh entries at ``t``, ascending
        (``np.flatnonzero(fresh(t))``).

        An entry that is stale at ``t`` stays stale at any later time until it is
        heard again, so the index drops it; a call with an earlier ``t`` than
        before rebuilds the index from the dense table.
        """
        if not np.isfinite(t):
            return np.flatnonzero(self.fresh(t))
        if t < self._live_t:
            self._live = np.flatnonzero(np.isfinite(self.t_rx.ravel()))
            self._is_live[:] = False
            self._is_live[self._live] = True
        live = self._live
        fresh = (t - self.t_rx.ravel()[live]) <= self.stale_after
        if not fresh.all():
            self._is_live[live[~fresh]] = False
            live = live[fresh]
            self._live = live
        self._live_t = t
        return live
