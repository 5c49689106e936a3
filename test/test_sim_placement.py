"""The simulator's initial placement: nothing starts touching anything else.

The check is independent of the placement code: after ``reset`` every robot
and puck shape of the built pymunk space is queried with ``space.shape_query``
against everything else (walls, obstacles, robots, pucks), so each shape is
taken with its true geometry (a wall segment with its radius, a robot's chassis and
fork prongs, a puck's disc).
"""

from __future__ import annotations

import math

import numpy as np
import pymunk
import pytest

from nerd_herd_ros.params import ConfigError, build
from nerd_herd_ros.sim.body import BodyGeometry
from nerd_herd_ros.sim.config import SimConfig
from nerd_herd_ros.sim.simulator import Simulator


def _kind(sim: Simulator, shape: pymunk.Shape) -> str:
    assert sim.physics is not None
    if shape.body is sim.physics.space.static_body:
        return "wall" if isinstance(shape, pymunk.Segment) else "obstacle"
    return "robot" if shape.body in sim.physics.robots else "puck"


def overlaps(sim: Simulator) -> list[tuple[str, str, float]]:
    """Every pair (robot or puck, anything) whose shapes overlap, with the deepest penetration, metres."""
    ph = sim.physics
    assert ph is not None
    found: dict[frozenset[int], tuple[str, str, float]] = {}
    for body in ph.robots + ph.pucks:
        me = _kind(sim, next(iter(body.shapes)))
        for shape in body.shapes:
            for hit in ph.space.shape_query(shape):
                if hit.shape.body is body:
                    continue
                other = _kind(sim, hit.shape)
                key = frozenset((id(body), id(hit.shape.body) if other in ("robot", "puck") else id(hit.shape)))
                depth = max((abs(p.distance) for p in hit.contact_point_set.points), default=0.0)
                old = found.get(key)
                found[key] = (me, other, max(depth, old[2] if old else 0.0))
    return sorted(found.values())


#: (start mode, config, seeds): each mode, crowded enough that a wrong footprint shows within the seeds.
CASES = [
    ("random", {}, 200),
    ("random", {"robots": {"count": 60}}, 20),
    ("random", {"robots": {"count": 20}, "arena": {"obstacles": [2.0, 1.0, 2.4, 3.0, 0.5, 4.0, 1.5, 4.4]}}, 40),
    ("random", {"robots": {"count": 30}, "pucks": {"count": 200, "pile": [2.5, 2.5, 1.0]}}, 20),
    ("random", {"robots": {"count": 40}, "pucks": {"count": 8, "pile": [2.5, 2.5, 0.15]}}, 40),
    ("random", {"pucks": {"pile": [0.3, 0.3, 0.3]}}, 20),  # the pile in a corner: pucks against the walls
    ("random", {"arena": {"edge": [0.0, 4.0, 5.0, 5.0]}, "robots": {"count": 20}}, 40),
    ("home", {"robots": {"count": 4}}, 100),
    ("home", {"robots": {"count": 8}, "arena": {"home": [3.0, 0.0, 5.0, 2.0]}}, 60),
    ("region", {"robots": {"count": 10, "start_region": [0.0, 0.0, 2.5, 2.5]}}, 60),
    ("region", {"robots": {"count": 12, "start_region": [2.0, 2.0, 5.0, 5.0]}}, 60),
    ("packed", {"robots": {"count": 5}}, 30),
    ("packed", {"robots": {"count": 20}}, 30),
    ("packed", {"robots": {"count": 9, "start_region": [0.0, 0.0, 1.15, 1.15]}}, 30),  # 2.5 cm from two walls
]


@pytest.mark.parametrize(("start", "data", "seeds"), CASES, ids=[f"{c[0]}-{i}" for i, c in enumerate(CASES)])
def test_nothing_overlaps_at_the_start(start: str, data: dict, seeds: int) -> None:
    data = {k: dict(v) for k, v in data.items()}
    data.setdefault("robots", {})["start"] = start
    sim = Simulator(build(SimConfig, data))
    bad = {}
    for seed in range(seeds):
        sim.reset(seed)
        if found := overlaps(sim):
            bad[seed] = found
    assert not bad, f"{sum(map(len, bad.values()))} overlapping pairs in {len(bad)} of {seeds} seeds: " \
                    f"{dict(list(bad.items())[:3])}"


@pytest.mark.parametrize("start", ["random", "home", "region", "packed"])
def test_robots_start_inside_the_walls_faces(start: str) -> None:
    """The walls' inner faces are the arena's boundary, and every vertex of every robot shape lies inside them."""
    region = {"region": [0.0, 0.0, 1.5, 1.5], "packed": [0.0, 0.0, 1.1, 1.1]}.get(start, [])
    sim = Simulator(build(SimConfig, {"robots": {"count": 4, "start": start, "start_region": region}}))
    w, h = sim.cfg.arena.width, sim.cfg.arena.height
    for seed in range(50):
        sim.reset(seed)
        assert sim.physics is not None
        walls = [s for s in sim.physics.space.static_body.shapes if isinstance(s, pymunk.Segment)]
        assert len(walls) == 4
        west = [s for s in walls if s.a.x == s.b.x and s.a.x < w / 2]
        east = [s for s in walls if s.a.x == s.b.x and s.a.x > w / 2]
        south = [s for s in walls if s.a.y == s.b.y and s.a.y < h / 2]
        north = [s for s in walls if s.a.y == s.b.y and s.a.y > h / 2]
        faces = (west[0].a.x + west[0].radius, east[0].a.x - east[0].radius,
                 south[0].a.y + south[0].radius, north[0].a.y - north[0].radius)
        assert faces == pytest.approx((0.0, w, 0.0, h))
        for body in sim.physics.robots:
            for shape in body.shapes:
                for v in shape.get_vertices():
                    x, y = body.local_to_world(v)
                    assert 0.0 <= x <= w and 0.0 <= y <= h, (seed, x, y)


@pytest.mark.parametrize("data", [{}, {"robots": {"length": 0.5, "width": 0.2, "fork_length": 0.1}},
                                  {"robots": {"length": 0.12, "width": 0.3, "fork_length": 0.05, "fork_gap": 0.1}}])
def test_footprint_is_the_smallest_circle_containing_the_robot_shapes(data: dict) -> None:
    sim = Simulator(build(SimConfig, {"robots": {"count": 1}, **data}))
    sim.reset(0)
    assert sim.physics is not None
    dx, r = sim.geom.footprint
    body = sim.physics.robots[0]
    verts = np.array([tuple(v) for s in body.shapes for v in s.get_vertices()])  # body frame
    dist = np.hypot(verts[:, 0] - dx, verts[:, 1])
    assert dist.max() == pytest.approx(r)  # contains all, touches the corners
    assert r == pytest.approx(math.hypot(sim.cfg.robots.length / 2, sim.cfg.robots.width / 2))
    assert r < sim.geom.reach  # tighter than a circle about the body origin


@pytest.mark.parametrize("n", [4, 9, 10, 20])
def test_packed_start_is_a_tight_square_block_of_footprints(n: int) -> None:
    """start=packed stays a tight square block: footprint centres on a grid of pitch packed_spacing."""
    cfg = build(SimConfig, {"robots": {"count": n, "start": "packed"}, "pucks": {"count": 0}})
    sim = Simulator(cfg)
    sim.reset(3)
    poses = sim.ground_truth().poses
    dx, r = BodyGeometry.from_config(cfg).footprint
    centres = poses[:, :2] + dx * np.column_stack([np.cos(poses[:, 2]), np.sin(poses[:, 2])])
    s = cfg.robots.packed_spacing
    side = math.ceil(math.sqrt(n))
    grid = (centres - centres.min(axis=0)) / s
    np.testing.assert_allclose(grid, np.round(grid), atol=1e-9)
    assert np.round(grid).max() == side - 1
    np.testing.assert_allclose(centres.mean(axis=0) if n == side * side else centres.min(axis=0) + (side - 1) * s / 2,
                               [cfg.arena.width / 2, cfg.arena.height / 2], atol=1e-9)
    assert 2 * r <= s < 2 * r + 0.015  # tight: about a centimetre between footprints


@pytest.mark.parametrize(("spacing", "ok"), [(0.30, False), (0.36, False), (2 * math.hypot(0.15, 0.10), True),
                                             (0.37, True)])
def test_packed_spacing_below_the_footprint_is_an_error(spacing: float, ok: bool) -> None:
    sim = Simulator(build(SimConfig, {"robots": {"count": 9, "start": "packed", "packed_spacing": spacing}}))
    if ok:
        for seed in range(20):
            sim.reset(seed)
            assert not overlaps(sim), seed
        return
    with pytest.raises(ConfigError, match=r"^robots\.packed_spacing: .*0\.3606 m"):
        sim.reset(0)


@pytest.mark.parametrize(
    ("data", "field"),
    [
        # 0.36 m wide, against the west wall: less than a footprint (0.3606 m)
        ({"robots": {"count": 3, "start": "region", "start_region": [0.0, 0.0, 0.36, 4.0]}}, "robots.count"),
        ({"robots": {"count": 16, "start": "packed", "start_region": [0.0, 0.0, 1.0, 1.0]}}, "robots.count"),
        ({"pucks": {"count": 20, "pile": [0.1, 0.1, 0.1]}}, "pucks.count"),  # a pile in a corner, too small
    ],
)
def test_starts_the_walls_leave_no_room_for_fail_naming_the_field(data: dict, field: str) -> None:
    sim = Simulator(build(SimConfig, data))
    with pytest.raises(ConfigError) as err:
        sim.reset(0)
    assert str(err.value).startswith(field), str(err.value)


def test_home_start_keeps_whole_robots_in_the_home_region() -> None:
    sim = Simulator(build(SimConfig, {"robots": {"count": 4, "start": "home"}}))
    x0, y0, x1, y1 = sim.cfg.arena.home
    for seed in range(50):
        sim.reset(seed)
        assert sim.physics is not None
        for body in sim.physics.robots:
            for shape in body.shapes:
                bb = shape.cache_bb()
                assert x0 <= bb.left and bb.right <= x1 and y0 <= bb.bottom and bb.top <= y1, (seed, bb)
