"""Initial placement of robots and pucks; failures name the field to change."""

from __future__ import annotations

import math

import numpy as np

from nerd_herd_ros.params import ConfigError
from nerd_herd_ros.sim.config import SimConfig
from nerd_herd_ros.sim.geometry import boxes_array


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


def _sample(
    count: int,
    region: tuple[float, float, float, float],
    radius: float,
    blocked: np.ndarray,
    grid: _Grid,
    rng: np.random.Generator,
    field: str,
    where: str,
    disc: tuple[float, float, float] | None = None,
) -> np.ndarray:
    x0, y0, x1, y1 = region
    area = math.pi * disc[2] ** 2 if disc is not None else (x1 - x0) * (y1 - y0)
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
        else:
            cx, cy, cr = disc
            rho = cr * math.sqrt(rng.uniform())
            phi = rng.uniform(0, 2 * math.pi)
            x, y = cx + rho * math.cos(phi), cy + rho * math.sin(phi)
        if math.isnan(x) or math.isnan(y):
            raise ConfigError(f"{field}: the region {where} is smaller than one footprint")
        if not _disc_clear_of_boxes(x, y, radius, blocked):
            continue
        if not grid.free(x, y, radius, radius + grid.cell):
            continue
        grid.add(x, y, radius)
        out[placed] = (x, y)
        placed += 1
    return out


def place(cfg: SimConfig, robot_radius: float, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """Robot poses ``(n, 3)`` and puck positions ``(p, 2)`` for a new run."""
    a = cfg.arena
    obstacles = boxes_array(a.obstacles)
    edges = boxes_array(a.edge)
    blocked = np.concatenate([obstacles, edges]) if edges.size else obstacles
    grid = _Grid(cell=max(2 * robot_radius, 0.1))
    # Pucks first: robots must not start on top of the pile.
    px, py, pr = cfg.pucks.pile
    pucks = _sample(
        cfg.pucks.count, (0.0, 0.0, a.width, a.height), cfg.pucks.radius + 0.002, blocked, grid, rng,
        "pucks.count", "in pucks.pile", disc=(px, py, pr),
    ) if cfg.pucks.count else np.empty((0, 2))
    # Keep robots clear of the pile as a whole.
    pile_guard = np.array([[px - pr, py - pr, px + pr, py + pr]]) if cfg.pucks.count else np.empty((0, 4))
    robot_blocked = np.concatenate([blocked, pile_guard])
    n = cfg.robots.count
    start = cfg.robots.start
    region = tuple(cfg.robots.start_region) if cfg.robots.start_region else None
    if start == "packed":
        xy = _packed(cfg, n, region)
        if not all(_disc_clear_of_boxes(x, y, robot_radius, robot_blocked) for x, y in xy):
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
        xy = _sample(n, reg, robot_radius, robot_blocked, grid, rng, "robots.count", where)  # type: ignore[arg-type]
    heading = rng.uniform(-math.pi, math.pi, size=n)
    return np.column_stack([xy, heading]), pucks


def _packed(cfg: SimConfig, n: int, region: tuple[float, ...] | None) -> np.ndarray:
    s = cfg.robots.packed_spacing
    side = int(math.ceil(math.sqrt(max(n, 1))))
    if region is None:
        cx, cy = cfg.arena.width / 2, cfg.arena.height / 2
    else:
        cx, cy = (region[0] + region[2]) / 2, (region[1] + region[3]) / 2
    k = np.arange(n)
    x = cx + (k % side - (side - 1) / 2) * s
    y = cy + (k // side - (side - 1) / 2) * s
    xy = np.column_stack([x, y])
    margin = s / 2
    if np.any(xy[:, 0] < margin) or np.any(xy[:, 1] < margin) or np.any(xy[:, 0] > cfg.arena.width - margin) \
            or np.any(xy[:, 1] > cfg.arena.height - margin):
        raise ConfigError(f"robots.count: a packed block of {n} robots at spacing {s} m does not fit in the arena")
    return xy
