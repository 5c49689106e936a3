"""Initial placement of robots and pucks; failures name the field to change.

Every shape is placed with its true extent: a robot as the circle that
contains its chassis and fork (:attr:`BodyGeometry.footprint`, centred ahead of
the body origin), a puck as its disc, and the arena walls as their faces, which
lie on the arena's boundary (the walls' segments are
:data:`~nerd_herd_ros.sim.geometry.WALL_RADIUS` outside it), so nothing starts
touching a wall, an obstacle or another body.
"""

from __future__ import annotations

import math

import numpy as np

from nerd_herd_ros.params import ConfigError
from nerd_herd_ros.sim.body import BodyGeometry
from nerd_herd_ros.sim.config import SimConfig
from nerd_herd_ros.sim.geometry import boxes_array

#: Clearance (m) kept between a puck and anything else at the start.
PUCK_CLEARANCE = 0.002

Rect = tuple[float, float, float, float]


class _Grid:
    """A spatial hash of placed discs for rejection sampling."""

    def __init__(self, cell: float) -> None:
        self.cell = cell
        self.cells: dict[tuple[int, int], list[tuple[float, float, float]]] = {}

    def free(self, x: float, y: float, r: float, reach: float) -> bool:
        cx, cy = int(x // self.cell), int(y // self.cell)
        span = int(math.ceil(reach / self.cell))
        for i in range(cx - span, cx + span + 1):
            for j in range(cy - span, cy + span + 1):
                for (px, py, pr) in self.cells.get((i, j), ()):
                    if (px - x) ** 2 + (py - y) ** 2 < (pr + r) ** 2:
                        return False
        return True

    def add(self, x: float, y: float, r: float) -> None:
        self.cells.setdefault((int(x // self.cell), int(y // self.cell)), []).append((x, y, r))


def _disc_clear_of_boxes(x: float, y: float, r: float, boxes: np.ndarray) -> bool:
    for x0, y0, x1, y1 in boxes:
        dx = max(x0 - x, 0.0, x - x1)
        dy = max(y0 - y, 0.0, y - y1)
        if dx * dx + dy * dy < r * r:
            return False
    return True


def _inside_walls(cfg: SimConfig, region: Rect) -> Rect:
    """``region`` cut to the part of the arena the walls leave free: the walls' faces are its boundary."""
    x0, y0, x1, y1 = region
    return (max(x0, 0.0), max(y0, 0.0), min(x1, cfg.arena.width), min(y1, cfg.arena.height))


def _sample(
    count: int,
    region: Rect,
    radius: float,
    blocked: np.ndarray,
    grid: _Grid,
    rng: np.random.Generator,
    field: str,
    where: str,
    disc: tuple[float, float, float] | None = None,
) -> np.ndarray:
    """Centres of ``count`` discs of ``radius`` lying inside ``region`` (and within ``disc`` if given)."""
    x0, y0, x1, y1 = region
    area = math.pi * disc[2] ** 2 if disc is not None else max(x1 - x0, 0.0) * max(y1 - y0, 0.0)
    # Random sequential packing of discs jams near 55 % cover: fail at once beyond that.
    if count * math.pi * radius**2 > 0.55 * area:
        raise ConfigError(f"{field}: {count} footprints of radius {radius:.2f} m cannot fit {where} "
                          f"(they would cover {100 * count * math.pi * radius**2 / max(area, 1e-12):.0f} % of it); "
                          "use fewer, or a larger region")
    out = np.empty((count, 2))
    attempts = 0
    placed = 0
    limit = 200 * count + 1000
    while placed < count:
        attempts += 1
        if attempts > limit:
            raise ConfigError(f"{field}: cannot place {count} without overlap {where} (placed {placed}); "
                              "use fewer, or a larger region")
        if disc is None:
            x = rng.uniform(x0 + radius, x1 - radius) if x1 - x0 > 2 * radius else math.nan
            y = rng.uniform(y0 + radius, y1 - radius) if y1 - y0 > 2 * radius else math.nan
            if math.isnan(x) or math.isnan(y):
                raise ConfigError(f"{field}: the region {where} (inside the walls) is smaller than one footprint")
        else:
            cx, cy, cr = disc
            rho = cr * math.sqrt(rng.uniform())
            phi = rng.uniform(0, 2 * math.pi)
            x, y = cx + rho * math.cos(phi), cy + rho * math.sin(phi)
            if not (x0 + radius <= x <= x1 - radius and y0 + radius <= y <= y1 - radius):
                continue
        if not _disc_clear_of_boxes(x, y, radius, blocked):
            continue
        if not grid.free(x, y, radius, radius + grid.cell):
            continue
        grid.add(x, y, radius)
        out[placed] = (x, y)
        placed += 1
    return out


def place(cfg: SimConfig, geom: BodyGeometry, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """Robot poses ``(n, 3)`` and puck positions ``(p, 2)`` for a new run.

    The robots' footprint circles (``geom.footprint``) and the pucks are kept
    clear of the walls, the obstacles, the drop-off edges and one another; the
    poses are those of the body origins (the chassis centres).
    """
    a = cfg.arena
    dx, robot_r = geom.footprint
    puck_r = cfg.pucks.radius + PUCK_CLEARANCE
    obstacles = boxes_array(a.obstacles)
    edges = boxes_array(a.edge)
    blocked = np.concatenate([obstacles, edges]) if edges.size else obstacles
    arena = _inside_walls(cfg, (0.0, 0.0, a.width, a.height))
    # Every disc's radius is at most half a cell, so a reach of radius + cell covers every neighbour.
    grid = _Grid(cell=max(2 * robot_r, 2 * puck_r, 0.1))
    # Pucks first: robots must not start on top of the pile.
    px, py, pr = cfg.pucks.pile
    pucks = _sample(
        cfg.pucks.count, arena, puck_r, blocked, grid, rng, "pucks.count", "in pucks.pile", disc=(px, py, pr),
    ) if cfg.pucks.count else np.empty((0, 2))
    # Keep robots clear of the pile as a whole (and, through the grid, of every puck).
    pile_guard = np.array([[px - pr, py - pr, px + pr, py + pr]]) if cfg.pucks.count else np.empty((0, 4))
    robot_blocked = np.concatenate([blocked, pile_guard])
    n = cfg.robots.count
    start = cfg.robots.start
    region = tuple(cfg.robots.start_region) if cfg.robots.start_region else None
    if start == "packed":
        centres = _packed(cfg, n, region, robot_r, arena)
        if not all(_disc_clear_of_boxes(x, y, robot_r, robot_blocked) and grid.free(x, y, robot_r, robot_r + grid.cell)
                   for x, y in centres):
            raise ConfigError("robots.start_region: the packed block overlaps an obstacle, edge or the puck pile")
    else:
        if start == "home":
            where, reg = "in arena.home", tuple(a.home)
        elif start == "region":
            if region is None:
                raise ConfigError("robots.start_region: start=region needs a rectangle x0, y0, x1, y1")
            where, reg = "in robots.start_region", region
        else:
            where, reg = "in the arena", (0.0, 0.0, a.width, a.height)
        centres = _sample(n, _inside_walls(cfg, reg), robot_r, robot_blocked, grid, rng,  # type: ignore[arg-type]
                          "robots.count", where)
    heading = rng.uniform(-math.pi, math.pi, size=n)
    # The footprint's centre lies dx ahead of the body origin.
    xy = centres - dx * np.column_stack([np.cos(heading), np.sin(heading)])
    return np.column_stack([xy, heading]), pucks


def _packed(cfg: SimConfig, n: int, region: tuple[float, ...] | None, robot_r: float, arena: Rect) -> np.ndarray:
    """Footprint centres of a square block at ``robots.packed_spacing``: footprints at most touch."""
    s = cfg.robots.packed_spacing
    if s < 2 * robot_r:
        raise ConfigError(f"robots.packed_spacing: {s:g} m is less than the {2 * robot_r:.4f} m a robot needs "
                          "(the diameter of the circle containing its body and fork, whatever its heading); "
                          "use a larger spacing")
    side = int(math.ceil(math.sqrt(max(n, 1))))
    if region is None:
        cx, cy = cfg.arena.width / 2, cfg.arena.height / 2
    else:
        cx, cy = (region[0] + region[2]) / 2, (region[1] + region[3]) / 2
    k = np.arange(n)
    x = cx + (k % side - (side - 1) / 2) * s
    y = cy + (k // side - (side - 1) / 2) * s
    xy = np.column_stack([x, y])
    x0, y0, x1, y1 = arena
    if np.any(xy[:, 0] < x0 + robot_r) or np.any(xy[:, 1] < y0 + robot_r) or np.any(xy[:, 0] > x1 - robot_r) \
            or np.any(xy[:, 1] > y1 - robot_r):
        raise ConfigError(f"robots.count: a packed block of {n} robots at spacing {s} m does not fit in the arena "
                          "inside its walls")
    return xy
