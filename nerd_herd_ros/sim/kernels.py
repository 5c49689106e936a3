"""Compiled inner loops of the sensor emulation (numba), one robot (or pair, or contact) per iteration.

A tick of the headless simulator is a few hundred small array operations;
with 50 robots most of them touch a few hundred numbers, so their cost is
the call, not the arithmetic.  These kernels do the per-element work of the
forward IR, the break-beams and the contact switches in one compiled loop
each, with exactly the arithmetic of the array expressions they replace
(same operations in the same order, no fast-math, so the same bits: the
golden and seeded-determinism tests hold them to that).  Random draws stay
with the callers' ``numpy.random.Generator`` streams.

Compiled once per machine and cached next to this file (``cache=True``);
the first import after installation compiles them (a few seconds).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

_JIT = {"cache": True, "nogil": True, "error_model": "numpy"}  # numpy's division: x / 0 is inf, not an error


@njit(inline="always", **_JIT)
def _fmax(a: float, b: float) -> float:
    """``np.fmax``: the larger, ignoring a nan."""
    if a != a:
        return b
    if b != b:
        return a
    return a if a >= b else b


@njit(inline="always", **_JIT)
def _fmin(a: float, b: float) -> float:
    """``np.fmin``: the smaller, ignoring a nan."""
    if a != a:
        return b
    if b != b:
        return a
    return a if a <= b else b


@njit(**_JIT)
def ir_rays(x, y, c, s, b0, b1, ca, sa, width, height, z, dist):  # noqa: ANN001, ANN201
    """Ray origins and directions ``z`` ``(4, h, n)`` and their exit distance from the arena ``dist`` ``(h, n)``.

    Channel ``k`` is a ray from the body-frame point ``(b0[k], b1[k])`` at the
    angle with cosine ``ca[k]`` and sine ``sa[k]``; the arena is the walled box
    ``[0, width] x [0, height]`` (the walls' faces, see ``geometry.WALL_RADIUS``).
    """
    h = b0.shape[0]
    n = x.shape[0]
    for k in range(h):
        for i in range(n):
            ox = (x[i] + c[i] * b0[k]) - s[i] * b1[k]
            oy = (y[i] + s[i] * b0[k]) + c[i] * b1[k]
            dx = c[i] * ca[k] - s[i] * sa[k]
            dy = s[i] * ca[k] + c[i] * sa[k]
            z[0, k, i] = ox
            z[1, k, i] = oy
            z[2, k, i] = dx
            z[3, k, i] = dy
            ix = 1.0 / dx
            iy = 1.0 / dy
            tx = _fmax(-ox * ix, (width - ox) * ix)
            ty = _fmax(-oy * iy, (height - oy) * iy)
            d = _fmin(tx, ty)
            dist[k, i] = d if d >= 0.0 or d != d else 0.0


@njit(**_JIT)
def within_skin(x, y, x0, y0, half_skin2):  # noqa: ANN001, ANN201
    """True while no robot has moved more than the half skin from ``(x0, y0)`` (a nan fails)."""
    for i in range(x.shape[0]):
        mx = x[i] - x0[i]
        my = y[i] - y0[i]
        if not mx * mx + my * my <= half_skin2:
            return False
    return True


@njit(**_JIT)
def ir_robot_ranges(x, y, c, s, ci, cj, reach2, fdx, r2, rays, z, dist, ranges):  # noqa: ANN001, ANN201
    """Lower ``dist`` by the footprint circles of other robots, then the nearest ray per sensor into ``ranges``.

    Candidate pairs ``(ci[p], cj[p])`` closer than ``sqrt(reach2)`` count: the
    rays of robot ``ci`` against the circle of radius ``sqrt(r2)`` at ``fdx``
    ahead of robot ``cj``.  ``ranges`` ``(n, 2)`` gets, per sensor, the minimum
    over its ``rays`` channels.
    """
    h = dist.shape[0]
    for p in range(ci.shape[0]):
        a = ci[p]
        b = cj[p]
        ddx = x[a] - x[b]
        ddy = y[a] - y[b]
        if not ddx * ddx + ddy * ddy <= reach2:
            continue
        cx = x[b] + fdx * c[b]
        cy = y[b] + fdx * s[b]
        for k in range(h):
            ocx = cx - z[0, k, a]
            ocy = cy - z[1, k, a]
            t_ca = ocx * z[2, k, a] + ocy * z[3, k, a]
            d2 = ocx * ocx + ocy * ocy - t_ca * t_ca
            if d2 <= r2:
                half = math.sqrt(r2 - d2)
                if t_ca + half >= 0.0:
                    hit = t_ca - half
                    if hit < 0.0:
                        hit = 0.0
                    if hit < dist[k, a]:
                        dist[k, a] = hit
    n = dist.shape[1]
    for sensor in range(2):
        for i in range(n):
            m = dist[sensor * rays, i]
            for j in range(1, rays):
                v = dist[sensor * rays + j, i]
                if v < m or v != v:
                    m = v
            ranges[i, sensor] = m


@njit(inline="always", **_JIT)
def _beam_pair(i, j, x, y, c, s, px, py, beam_half, jaw_x, radius, throat_hi, throat_lo,  # noqa: ANN001, ANN202
               beams, in_throat, best, jaw_col, throat_col):
    """The beams loose puck ``j`` breaks on robot ``i``; keeps the deepest puck in the throat."""
    dxp = px[j] - x[i]
    dyp = py[j] - y[i]
    lx = c[i] * dxp + s[i] * dyp
    ly = -s[i] * dxp + c[i] * dyp
    if not abs(ly) < beam_half:
        return
    if abs(lx - jaw_x) < radius:
        beams[i, jaw_col] = True
    if lx < throat_hi and lx > throat_lo:
        beams[i, throat_col] = True
        if lx < best[i]:  # strict: the lowest puck index on a tie
            best[i] = lx
            in_throat[i] = j


@njit(**_JIT)
def beams_all(x, y, c, s, px, py, loose, mid, reach2, beam_half, jaw_x, radius, throat_hi, throat_lo,  # noqa: ANN001, ANN201
              beams, in_throat, jaw_col, throat_col):
    """OR the beams loose pucks break into ``beams`` ``(n, 2)`` and set the deepest puck of each throat.

    Every robot against every puck (few robots and pucks); a puck counts when
    its centre is within ``sqrt(reach2)`` of the fork's middle ``mid`` ahead of
    the robot.  ``in_throat[i]`` becomes the puck with the smallest body-frame
    ``x`` in robot ``i``'s throat (the lowest index on a tie), else stays.
    """
    n = x.shape[0]
    best = np.full(n, np.inf)
    for i in range(n):
        fx = x[i] + mid * c[i]
        fy = y[i] + mid * s[i]
        for j in range(px.shape[0]):
            if not loose[j]:
                continue
            ddx = fx - px[j]
            ddy = fy - py[j]
            if ddx * ddx + ddy * ddy <= reach2:
                _beam_pair(i, j, x, y, c, s, px, py, beam_half, jaw_x, radius, throat_hi, throat_lo,
                           beams, in_throat, best, jaw_col, throat_col)


@njit(**_JIT)
def beams_pairs(robot, puck, x, y, c, s, px, py, loose, beam_half, jaw_x, radius, throat_hi, throat_lo,  # noqa: ANN001, ANN201
                beams, in_throat, jaw_col, throat_col):
    """:func:`beams_all` over candidate pairs ``(robot[k], puck[k])`` already within the reach, by robot."""
    best = np.full(x.shape[0], np.inf)
    for k in range(robot.shape[0]):
        j = puck[k]
        if loose[j]:
            _beam_pair(robot[k], j, x, y, c, s, px, py, beam_half, jaw_x, radius, throat_hi, throat_lo,
                       beams, in_throat, best, jaw_col, throat_col)


@njit(**_JIT)
def press_switches(c, s, px, py, robot_idx, points, tip_x, rear_x, bump_left, bump_rear_left, pressed):  # noqa: ANN001, ANN201
    """Set the switch each contact presses in ``pressed`` ``(n, 6)``: bumps as ``BUMP_*``, fork tips 4 and 5.

    Contact ``k`` of robot ``robot_idx[k]`` at world point ``points[k]``; a
    robot at ``(px, py)`` with heading cosine ``c`` and sine ``s``.
    """
    for k in range(robot_idx.shape[0]):
        i = robot_idx[k]
        dx = points[k, 0] - px[i]
        dy = points[k, 1] - py[i]
        bx = c[i] * dx + s[i] * dy
        by = -s[i] * dx + c[i] * dy
        right = 1 if by < 0.0 else 0
        if bx > tip_x:
            col = 4 + right
        elif bx < rear_x:
            col = bump_rear_left + right
        else:
            col = bump_left + right
        pressed[i, col] = True


@njit(**_JIT)
def reach_pairs(x, y, senders, range2):  # noqa: ANN001, ANN201
    """Every (sender row, receiver) pair within ``sqrt(range2)``, sender-major, receivers ascending.

    ``senders`` are robot indices; a sender does not receive itself.  Returns
    ``(src, rx)``: ``src[k]`` indexes ``senders``.
    """
    k = senders.shape[0]
    n = x.shape[0]
    src = np.empty(k * n, dtype=np.int64)
    rx = np.empty(k * n, dtype=np.int64)
    m = 0
    for a in range(k):
        i = senders[a]
        xi = x[i]
        yi = y[i]
        for j in range(n):
            dx = xi - x[j]
            dy = yi - y[j]
            if dx * dx + dy * dy <= range2 and j != i:
                src[m] = a
                rx[m] = j
                m += 1
    return src[:m], rx[:m]


@njit(**_JIT)
def kinds_of(ids, keys, kinds, out):  # noqa: ANN001, ANN201
    """``out[k]`` = ``kinds[p]`` where ``keys[p] == ids[k]`` (``keys`` sorted), else -1."""
    last = keys.shape[0] - 1
    for k in range(ids.shape[0]):
        p = np.searchsorted(keys, ids[k])
        if p > last:
            p = last
        out[k] = kinds[p] if keys[p] == ids[k] else -1


@njit(**_JIT)
def apply_fixes(rows, true_pose, noise_xy, jump_xy, noise_heading, pose, t_fix, next_fix, t, period):  # noqa: ANN001, ANN201
    """Store the fixes of robots ``rows``: true pose plus the drawn noise and jumps, heading wrapped to [-pi, pi).

    ``next_fix`` of each advances by whole periods past ``t``.
    """
    two_pi = 2.0 * np.pi
    for k in range(rows.shape[0]):
        i = rows[k]
        pose[i, 0] = (true_pose[i, 0] + noise_xy[k, 0]) + jump_xy[k, 0]
        pose[i, 1] = (true_pose[i, 1] + noise_xy[k, 1]) + jump_xy[k, 1]
        pose[i, 2] = (true_pose[i, 2] + noise_heading[k] + np.pi) % two_pi - np.pi
        t_fix[i] = t
        last = next_fix[i]
        next_fix[i] = last + period * np.ceil((t + 1e-9 - last) / period + 1e-12)


@njit(**_JIT)
def radio_copies(src, rx, arrived, bad, u, packets, n):  # noqa: ANN001, ANN201
    """The delivered copies: ``(rx, packets)`` ordered by receiver (stable), garbled where ``bad``.

    Copy ``k`` goes from sender row ``src[k]`` to receiver ``rx[k]`` and
    arrives where ``arrived[k]``; ``bad`` flags the arrived copies (in order)
    that are corrupted, and row ``r`` of ``u`` ``(count(bad), 2)`` picks the
    byte (``u[r, 0]``) and the non-zero XOR mask (``u[r, 1]``) of the ``r``-th
    corrupted one.
    """
    length = packets.shape[1]
    kept = np.flatnonzero(arrived)
    m = kept.shape[0]
    counts = np.zeros(n + 1, dtype=np.int64)
    for q in range(m):
        counts[rx[kept[q]] + 1] += 1
    for i in range(n):
        counts[i + 1] += counts[i]
    out_rx = np.empty(m, dtype=np.int64)
    out = np.empty((m, length), dtype=np.uint8)
    r = 0
    for q in range(m):
        k = kept[q]
        j = rx[k]
        slot = counts[j]
        counts[j] += 1
        out_rx[slot] = j
        for b in range(length):
            out[slot, b] = packets[src[k], b]
        if bad[q]:
            col = int(u[r, 0] * length)
            out[slot, col] ^= np.uint8(1 + u[r, 1] * 255)
            r += 1
    return out_rx, out
