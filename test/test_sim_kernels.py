"""The compiled sensor kernels reproduce the array expressions they replace, bit for bit.

Each reference below is the straightforward numpy formulation (the one the
simulator used before the kernels); the kernels must give identical arrays,
including the edge cases: rays along an axis (a zero direction component),
origins on a wall, robots overlapping, pucks exactly on a boundary.
"""

from __future__ import annotations

import numpy as np
import pytest

from nerd_herd_ros.sim import kernels

# ------------------------------------------------------------------ references


def ref_ir_rays(x, y, c, s, b0, b1, ca, sa, w, h):  # noqa: ANN001, ANN201
    b0, b1, ca, sa = b0[:, None], b1[:, None], ca[:, None], sa[:, None]
    z = np.empty((4, b0.shape[0], x.shape[0]))
    np.subtract(x + c * b0, s * b1, out=z[0])
    np.add(y + s * b0, c * b1, out=z[1])
    np.subtract(c * ca, s * sa, out=z[2])
    np.add(s * ca, c * sa, out=z[3])
    o = z[:2]
    hi = np.array([w, h])[:, None, None]
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        inv = 1.0 / z[2:]
        t = np.fmax(-o * inv, (hi - o) * inv)
    return z, np.maximum(np.fmin(t[0], t[1]), 0.0)


def ref_ir_robot_ranges(x, y, c, s, ci, cj, reach2, fdx, r2, rays, z, dist):  # noqa: ANN001, ANN201
    dist = dist.copy()
    dx, dy = x[ci] - x[cj], y[ci] - y[cj]
    keep = dx * dx + dy * dy <= reach2
    src, dst = ci[keep], cj[keep]
    if src.shape[0]:
        zs = z[:, :, src]
        ocx = (x + fdx * c)[dst] - zs[0]
        ocy = (y + fdx * s)[dst] - zs[1]
        t_ca = ocx * zs[2] + ocy * zs[3]
        d2 = ocx * ocx + ocy * ocy - t_ca * t_ca
        half = np.sqrt(np.maximum(r2 - d2, 0.0))
        hit = np.where((d2 <= r2) & (t_ca + half >= 0.0), np.maximum(t_ca - half, 0.0), np.inf)
        rows = np.arange(dist.shape[0])[:, None]
        np.minimum.at(dist.ravel(), (rows * x.shape[0] + src).ravel(), hit.ravel())
    return dist.reshape(2, rays, -1).min(axis=1).T


def ref_beams(x, y, c, s, px, py, loose, mid, reach2, beam_half, jaw_x, radius, hi, lo):  # noqa: ANN001, ANN201
    n = x.shape[0]
    beams = np.zeros((n, 2), dtype=bool)
    in_throat = np.full(n, -1, dtype=np.int64)
    ddx = (x + mid * c)[:, None] - px
    ddy = (y + mid * s)[:, None] - py
    close = (ddx * ddx + ddy * ddy <= reach2) & loose
    robot, puck = close.nonzero()
    dxp, dyp = px[puck] - x[robot], py[puck] - y[robot]
    lx = c[robot] * dxp + s[robot] * dyp
    ly = -s[robot] * dxp + c[robot] * dyp
    between = np.abs(ly) < beam_half
    jaw = between & (np.abs(lx - jaw_x) < radius)
    throat = between & (lx < hi) & (lx > lo)
    beams[robot[jaw], 0] = True
    beams[robot[throat], 1] = True
    tr, tp, tx = robot[throat], puck[throat], lx[throat]
    order = np.lexsort((tx, tr))
    tr, tp = tr[order], tp[order]
    first = np.ones(tr.shape[0], dtype=bool)
    first[1:] = tr[1:] != tr[:-1]
    in_throat[tr[first]] = tp[first]
    return beams, in_throat


def ref_press(c, s, px, py, robot_idx, points, tip_x, rear_x, n):  # noqa: ANN001, ANN201
    d = points - np.column_stack([px, py])[robot_idx]
    cc, ss = c[robot_idx], s[robot_idx]
    bx = cc * d[:, 0] + ss * d[:, 1]
    by = -ss * d[:, 0] + cc * d[:, 1]
    right = (by < 0.0).astype(np.int64)
    col = np.where(bx > tip_x, 4 + right, np.where(bx < rear_x, 2 + right, 0 + right))
    pressed = np.zeros((n, 6), dtype=bool)
    pressed[robot_idx, col] = True
    return pressed


def ref_reach(x, y, senders, range2):  # noqa: ANN001, ANN201
    dx = x[senders][:, None] - x
    dy = y[senders][:, None] - y
    reach = dx * dx + dy * dy <= range2
    reach[np.arange(senders.shape[0]), senders] = False
    return reach.nonzero()


# ------------------------------------------------------------------ cases

# Headings that make a ray direction component exactly zero, plus random ones.
AXIS_HEADINGS = np.array([0.0, np.pi / 2, np.pi, -np.pi / 2])


def _robots(seed: int, n: int, side: float) -> tuple[np.ndarray, ...]:
    rng = np.random.default_rng(seed)
    x = rng.uniform(0.0, side, n)
    y = rng.uniform(0.0, side, n)
    th = rng.uniform(-np.pi, np.pi, n)
    th[: min(n, 4)] = AXIS_HEADINGS[: min(n, 4)]
    if n > 5:
        x[5], y[5] = 0.0, side / 2  # on the wall
        x[4], y[4] = x[3] + 0.01, y[3]  # overlapping another robot
    return x, y, np.cos(th), np.sin(th)


CASES = [(seed, n, side) for seed, (n, side) in enumerate([(1, 2.0), (2, 1.0), (8, 2.0), (50, 8.0), (120, 5.0)])]


@pytest.mark.parametrize(("seed", "n", "side"), CASES)
def test_ir_kernels_match_the_array_expressions(seed: int, n: int, side: float) -> None:
    x, y, c, s = _robots(seed, n, side)
    a = 0.35
    b0 = np.repeat([0.2, 0.2], 3)
    b1 = np.repeat([0.05, -0.05], 3)
    ca, sa = np.tile(np.cos([-a, 0.0, a]), 2), np.tile(np.sin([-a, 0.0, a]), 2)
    z = np.empty((4, 6, n))
    dist = np.empty((6, n))
    kernels.ir_rays(x, y, c, s, b0, b1, ca, sa, side, side, z, dist)
    z_ref, dist_ref = ref_ir_rays(x, y, c, s, b0, b1, ca, sa, side, side)
    np.testing.assert_array_equal(z, z_ref)
    np.testing.assert_array_equal(dist, dist_ref)
    ci, cj = np.nonzero(~np.eye(n, dtype=bool))
    ranges = np.empty((n, 2))
    reach2, fdx, r2 = 0.8**2, 0.02, 0.14**2
    kernels.ir_robot_ranges(x, y, c, s, ci, cj, reach2, fdx, r2, 3, z, dist.copy(), ranges)
    np.testing.assert_array_equal(ranges, ref_ir_robot_ranges(x, y, c, s, ci, cj, reach2, fdx, r2, 3, z_ref, dist_ref))
    if n > 2:  # some rays do hit a robot, or the comparison says little
        assert (ranges < dist_ref.reshape(2, 3, n).min(axis=1).T).any()


@pytest.mark.parametrize(("x0", "moved", "expected"), [
    (0.0, 0.0, True), (0.0, 0.09, True), (0.0, 0.11, False), (0.0, np.nan, False),
])
def test_within_skin(x0: float, moved: float, expected: bool) -> None:
    x = np.array([1.0, 2.0 + moved])
    y = np.array([1.0, 1.0])
    base = np.array([1.0, 2.0 + x0])
    assert kernels.within_skin(x, y, base, y.copy(), 0.1**2) is expected


@pytest.mark.parametrize(("seed", "n", "side"), CASES)
def test_beam_kernels_match_the_array_expressions(seed: int, n: int, side: float) -> None:
    x, y, c, s = _robots(seed, n, side)
    rng = np.random.default_rng(100 + seed)
    # Pucks just ahead of some robots (in the jaw or throat) and scattered ones; two at the same spot.
    ahead = rng.uniform(0.1, 0.3, n)
    px = np.concatenate([x + ahead * c, rng.uniform(0, side, 10)])
    py = np.concatenate([y + ahead * s + rng.normal(0, 0.02, n), rng.uniform(0, side, 10)])
    px[0], py[0] = x[0] + 0.16 * c[0], y[0] + 0.16 * s[0]  # in robot 0's throat
    px, py = np.append(px, px[0]), np.append(py, py[0])  # a tie: the lower index is the one in the throat
    loose = rng.uniform(size=px.shape[0]) < 0.8
    loose[0] = loose[-1] = True
    args = (0.22, 0.12**2, 0.045, 0.26, 0.03, 0.2, 0.12)
    beams = np.zeros((n, 2), dtype=bool)
    in_throat = np.full(n, -1, dtype=np.int64)
    kernels.beams_all(x, y, c, s, px, py, loose, *args, beams, in_throat, 0, 1)
    ref_b, ref_t = ref_beams(x, y, c, s, px, py, loose, *args)
    np.testing.assert_array_equal(beams, ref_b)
    np.testing.assert_array_equal(in_throat, ref_t)
    assert beams.any() and (in_throat >= 0).any()
    # The candidate-pair form (the k-d tree path) over the same close pairs gives the same.
    ddx = (x + args[0] * c)[:, None] - px
    ddy = (y + args[0] * s)[:, None] - py
    robot, puck = np.nonzero(ddx * ddx + ddy * ddy <= args[1])
    beams2 = np.zeros((n, 2), dtype=bool)
    in_throat2 = np.full(n, -1, dtype=np.int64)
    kernels.beams_pairs(robot, puck, x, y, c, s, px, py, loose, *args[2:], beams2, in_throat2, 0, 1)
    np.testing.assert_array_equal(beams2, ref_b)
    np.testing.assert_array_equal(in_throat2, ref_t)


@pytest.mark.parametrize(("seed", "n", "k"), [(0, 1, 1), (1, 5, 12), (2, 50, 80), (3, 3, 0)])
def test_switch_kernel_matches_the_array_expressions(seed: int, n: int, k: int) -> None:
    x, y, c, s = _robots(seed, n, 3.0)
    rng = np.random.default_rng(seed)
    robot_idx = rng.integers(0, n, k)
    points = np.column_stack([x[robot_idx], y[robot_idx]]) + rng.uniform(-0.25, 0.25, (k, 2))
    pressed = np.zeros((n, 6), dtype=bool)
    kernels.press_switches(c, s, x, y, robot_idx, points, 0.18, -0.075, 0, 2, pressed)
    np.testing.assert_array_equal(pressed, ref_press(c, s, x, y, robot_idx, points, 0.18, -0.075, n))
    assert pressed.sum() <= k and (k == 0 or pressed.any())


@pytest.mark.parametrize(("seed", "n", "senders"), [(0, 50, [3, 9, 17, 30, 44]), (1, 2, [0, 1]), (2, 10, []),
                                                   (3, 20, [5, 5])])
def test_reach_kernel_matches_the_array_expressions(seed: int, n: int, senders: list[int]) -> None:
    x, y, _, _ = _robots(seed, n, 6.0)
    snd = np.array(senders, dtype=np.int64)
    src, rx = kernels.reach_pairs(x, y, snd, 2.5**2)
    ref_src, ref_rx = ref_reach(x, y, snd, 2.5**2)
    np.testing.assert_array_equal(src, ref_src)
    np.testing.assert_array_equal(rx, ref_rx)
    assert not np.any(snd[src] == rx)


def ref_encode(ids, xy, state):  # noqa: ANN001, ANN201
    """The packet as a numpy record (the layout of nerd_herd_ros.radio's docstring)."""
    from nerd_herd_ros.radio import MAGIC, _crc8_serial

    dtype = np.dtype([("magic", "u1"), ("id", "<u2"), ("xy", "<i2", (2,)), ("state", "u1"), ("crc", "u1")])
    out = np.empty((ids.shape[0], 9), dtype=np.uint8)
    rec = out.view(dtype)[:, 0]
    rec["magic"] = MAGIC
    rec["id"] = ids
    rec["xy"] = np.clip(np.rint(xy * 100.0), -32768, 32767)
    rec["state"] = state & 0xFF
    out[:, 8] = _crc8_serial(out[:, :8])
    return out


@pytest.mark.parametrize("seed", range(4))
def test_encode_matches_the_record_layout(seed: int) -> None:
    from nerd_herd_ros.radio import decode, encode

    rng = np.random.default_rng(seed)
    m = 40
    ids = rng.integers(0, 0x10000, m)
    xy = rng.uniform(-400.0, 400.0, (m, 2))  # beyond the int16 centimetre range both ways
    xy[:4] = [[0.005, -0.005], [0.015, -0.015], [327.67, -327.68], [-0.0, 1e-9]]  # rint halves, the limits
    state = rng.integers(-300, 600, m)
    pk = encode(ids, xy, state)
    np.testing.assert_array_equal(pk, ref_encode(ids, xy, state))
    dec = decode(pk)
    assert dec.valid.all() and np.array_equal(dec.ids, ids)


def ref_copies(src, rx, arrived, bad, u, packets):  # noqa: ANN001, ANN201
    src, rx = src[arrived], rx[arrived]
    out = packets[src]
    rows = bad.nonzero()[0]
    cols = (u[:, 0] * packets.shape[1]).astype(np.int64)
    out[rows, cols] ^= (1 + u[:, 1] * 255).astype(np.uint8)
    order = np.argsort(rx, kind="stable")
    return rx[order], out[order]


@pytest.mark.parametrize(("seed", "n", "m", "loss", "corruption"), [
    (0, 50, 200, 0.3, 0.1), (1, 5, 12, 0.0, 0.0), (2, 5, 12, 1.0, 0.5), (3, 20, 60, 0.5, 1.0), (4, 3, 0, 0.5, 0.5),
])
def test_radio_copies_match_the_array_expressions(seed: int, n: int, m: int, loss: float, corruption: float) -> None:
    rng = np.random.default_rng(seed)
    packets = rng.integers(0, 256, (7, 9), dtype=np.uint8)
    src = rng.integers(0, 7, m)
    rx = rng.integers(0, n, m)
    arrived = rng.uniform(size=m) >= loss
    bad = rng.uniform(size=int(arrived.sum())) < corruption
    u = rng.random((int(bad.sum()), 2))
    got_rx, got = kernels.radio_copies(src, rx, arrived, bad, u, packets, n)
    want_rx, want = ref_copies(src, rx, arrived, bad, u, packets)
    np.testing.assert_array_equal(got_rx, want_rx)
    np.testing.assert_array_equal(got, want)
    # A corrupted copy differs from what its sender sent (the XOR mask is never zero).
    assert (got != packets[src[arrived]][np.argsort(rx[arrived], kind="stable")]).any(axis=1).sum() == bad.sum()
