"""Vectorised 2-D geometry for sensor emulation: rays against circles and boxes."""

from __future__ import annotations

import numpy as np

#: Radius (m) of the arena walls' segments.  The arena's stated size is its free interior: each segment's
#: centre line lies this far outside the boundary, so its face is exactly on the boundary, where the
#: sensors (the forward IRs' exit box ``[0, width] x [0, height]``) and the start placement see it.
WALL_RADIUS = 0.05


def wrap_angle(a: np.ndarray | float) -> np.ndarray:
    """Angles wrapped to [-pi, pi)."""
    return (np.asarray(a) + np.pi) % (2.0 * np.pi) - np.pi


def rotate(xy: np.ndarray, theta: np.ndarray) -> np.ndarray:
    """Rotate body-frame offsets ``xy`` ``(..., 2)`` by headings ``theta`` ``(...)``."""
    c, s = np.cos(theta), np.sin(theta)
    x, y = xy[..., 0], xy[..., 1]
    return np.stack([c * x - s * y, s * x + c * y], axis=-1)


def to_body_frame(points: np.ndarray, pose: np.ndarray) -> np.ndarray:
    """World points ``(m, 2)`` in the frame of poses ``(m, 3)`` (row by row)."""
    d = points - pose[:, :2]
    c, s = np.cos(pose[:, 2]), np.sin(pose[:, 2])
    return np.stack([c * d[:, 0] + s * d[:, 1], -s * d[:, 0] + c * d[:, 1]], axis=-1)


def ray_circle(origin: np.ndarray, direction: np.ndarray, center: np.ndarray, radius: float | np.ndarray) -> np.ndarray:
    """Distance along unit rays to circles, row by row; ``inf`` on a miss, 0 from inside."""
    oc = center - origin
    t_ca = np.einsum("ij,ij->i", oc, direction)
    d2 = np.einsum("ij,ij->i", oc, oc) - t_ca * t_ca
    r2 = np.asarray(radius) ** 2
    half = np.sqrt(np.maximum(r2 - d2, 0.0))
    t_hit = t_ca - half
    hit = (d2 <= r2) & (t_ca + half >= 0.0)
    return np.where(hit, np.maximum(t_hit, 0.0), np.inf)


def ray_exit_box(origin: np.ndarray, direction: np.ndarray, width: float, height: float) -> np.ndarray:
    """Distance along rays from inside ``[0, width] x [0, height]`` to its boundary."""
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        tx = np.where(direction[:, 0] > 0, (width - origin[:, 0]) / direction[:, 0],
                      np.where(direction[:, 0] < 0, -origin[:, 0] / direction[:, 0], np.inf))
        ty = np.where(direction[:, 1] > 0, (height - origin[:, 1]) / direction[:, 1],
                      np.where(direction[:, 1] < 0, -origin[:, 1] / direction[:, 1], np.inf))
    return np.maximum(np.minimum(tx, ty), 0.0)


def ray_boxes(origin: np.ndarray, direction: np.ndarray, boxes: np.ndarray) -> np.ndarray:
    """Nearest distance along each ray ``(m,)`` to any axis-aligned box ``(k, 4)``; ``inf`` on a miss."""
    if boxes.shape[0] == 0:
        return np.full(origin.shape[0], np.inf)
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        inv = 1.0 / direction  # (m, 2), inf where a component is 0
        o = origin[:, None, :]
        lo = boxes[None, :, 0:2]
        hi = boxes[None, :, 2:4]
        t1 = (lo - o) * inv[:, None, :]
        t2 = (hi - o) * inv[:, None, :]
        # A zero direction component gives nan when the origin lies on a slab plane; treat as inside.
        t1 = np.where(np.isnan(t1), -np.inf, t1)
        t2 = np.where(np.isnan(t2), np.inf, t2)
    tmin = np.minimum(t1, t2).max(axis=2)
    tmax = np.maximum(t1, t2).min(axis=2)
    hit = (tmax >= np.maximum(tmin, 0.0))
    t = np.where(hit, np.maximum(tmin, 0.0), np.inf)
    return t.min(axis=1)


def points_in_boxes(points: np.ndarray, boxes: np.ndarray) -> np.ndarray:
    """``(m,)`` bool: which points lie inside any box ``(k, 4)``."""
    if boxes.shape[0] == 0:
        return np.zeros(points.shape[0], dtype=bool)
    x, y = points[:, 0:1], points[:, 1:2]
    inside = (x >= boxes[None, :, 0]) & (x <= boxes[None, :, 2]) & (y >= boxes[None, :, 1]) & (y <= boxes[None, :, 3])
    return inside.any(axis=1)


def boxes_array(flat: list[float]) -> np.ndarray:
    """A flat x0, y0, x1, y1, ... list as a ``(k, 4)`` array."""
    return np.asarray(flat, dtype=float).reshape(-1, 4)
