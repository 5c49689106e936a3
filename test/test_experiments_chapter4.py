"""The chapter 4 experiments (following, dispersion, aggregation, homing) on tiny protocols.

Each experiment runs through the runner with 2 trials per cell, short caps and
few robots; the checks are on the shape and sanity of the outputs (files,
CSV columns, summary keys, values in range), not on the thesis's numbers.
A few direct tests cover the helpers the measures rest on.
"""

from __future__ import annotations

import csv
import io
import json
import math
from pathlib import Path

import numpy as np
import pytest

from nerd_herd_ros.experiments import chapter4_common as c4
from nerd_herd_ros.experiments import registry, run
from nerd_herd_ros.experiments.dispersion import DEFAULT_OPTIONS as DISPERSION_OPTIONS
from nerd_herd_ros.experiments.dispersion import OuterLayerFirst, packed_poses, start_world
from nerd_herd_ros.experiments.following import following_now, queue_poses
from nerd_herd_ros.experiments.homing import entry_distance
from nerd_herd_ros.params import ConfigError

# tiny samples can be nearly constant: scipy's t-test warns about the precision of their variance
pytestmark = pytest.mark.filterwarnings("ignore:Precision loss occurred:RuntimeWarning")

VERDICTS = ("reproduced", "partly reproduced", "differs")
TINY: dict[str, dict] = {
    "following": dict(trials=2, robots=3, duration=20.0),
    "dispersion": dict(trials=2, robots=5, duration=30.0),
    "aggregation": dict(trials=2, robots=5, duration=30.0),
    "homing": dict(trials=2, robots=3, duration=30.0),
}
FIGURES = {
    "following": ["figure_4_16_17.png"],
    "dispersion": ["figure_4_19.png", "algorithms.png", "figure_4_20.png", "figure_4_21.png"],
    "aggregation": ["figure_4_18.png", "aggregation_time.png"],
    "homing": ["homing_interference.png", "figure_4_10_11.png"],
}


@pytest.fixture(scope="module")
def runs(tmp_path_factory: pytest.TempPathFactory) -> dict:
    out = tmp_path_factory.mktemp("chapter4")
    return {name: run(registry.get(name), out=out, seed=3, jobs=2, progress=False, echo=False, **kw)
            for name, kw in TINY.items()}


def _csv(path: Path) -> list[dict[str, str]]:
    return list(csv.DictReader(io.StringIO(path.read_text())))


def _f(text: str) -> float:
    return math.nan if text == "" else float(text)


@pytest.mark.parametrize("name", list(TINY))
def test_registered_and_files(runs: dict, name: str) -> None:
    assert name in registry.names()
    d = runs[name].out_dir
    for f in ("results.csv", "trials.jsonl", "config.json", "section.md", "summary.json", *FIGURES[name]):
        assert (d / f).is_file(), f
    for f in FIGURES[name]:
        data = (d / f).read_bytes()
        assert data[:8] == b"\x89PNG\r\n\x1a\n" and len(data) < 300_000, f
    s = json.loads((d / "summary.json").read_text())
    assert s["experiment"] == name and s["verdict"] in VERDICTS
    assert s["protocol"]["trials"] == 2 and "timing" in s
    section = (d / "section.md").read_text()
    assert section.startswith(f"## {name}:") and "**Verdict:" in section and "{figdir}" not in section
    for f in FIGURES[name]:
        assert f"]({f})" in section, f
    rows = _csv(d / "results.csv")
    lines = (d / "trials.jsonl").read_text().splitlines()
    assert len(rows) == len(lines) == len(runs[name].rows)
    assert all(int(r["trial"]) in (0, 1) for r in rows)


def test_following_outputs(runs: dict) -> None:
    r = runs["following"]
    rows = _csv(r.out_dir / "results.csv")
    assert sorted({int(x["robots"]) for x in rows}) == [2, 3] and len(rows) == 4
    for x in rows:
        n = int(x["robots"])
        assert int(x["pairs"]) == n - 1
        assert 0.0 <= float(x["queue_intact_s"]) <= float(x["mean_pair_duration_s"]) <= 20.0 + 1e-9
        assert 0 <= int(x["censored_pairs"]) <= n - 1
        assert float(x["trial_end_s"]) <= 20.0 + 1e-9
    for row in r.rows:
        assert len(row["pair_duration_s"]) == len(row["pair_censored"]) == row["robots"] - 1
    h = json.loads((r.out_dir / "summary.json").read_text())["headline"]
    assert set(h["per_size"]) == {"2", "3"}
    assert {"welch_trial_means", "logrank_pairs", "relative_difference", "ratio"} <= set(h["tests"])
    assert 0.0 <= h["per_size"]["2"]["censored_share"] <= 1.0


def test_dispersion_outputs(runs: dict) -> None:
    r = runs["dispersion"]
    rows = _csv(r.out_dir / "results.csv")
    cells = {(x["start"], int(x["robots"]), x["algorithm"], x["mode"]) for x in rows}
    # 2 starts x 2 sizes x (hom, hier, two-nearest, potential) + 2 total-knowledge cells
    assert len(cells) == 18 and len(rows) == 36
    assert {c[2] for c in cells} == {"centroid", "neighbor", "potential", "optimal"}
    assert all(c[0] == "packed" for c in cells if c[2] == "optimal")
    for x in rows:
        assert x["dispersed"] in ("true", "false")
        assert float(x["moves_per_agent"]) >= 0.0 and float(x["moves_max"]) >= float(x["moves_per_agent"]) - 1e-9
        assert float(x["active_s_per_agent"]) <= 30.0 + 1e-9
        t = _f(x["time_s"])
        assert (x["dispersed"] == "true") == math.isfinite(t)
        if x["dispersed"] == "true":
            assert 0.0 <= t <= 30.0 and float(x["final_min_distance"]) > 0.75
        if x["start"] == "packed":
            # the footprint centres sit on the 0.37 m lattice, the chassis centres 0.04 m behind them (random
            # headings), so the closest chassis centres are within 2 x 0.04 m of one pitch
            assert 0.37 - 0.08 - 1e-9 <= float(x["initial_min_distance"]) <= 0.37 + 0.08 + 1e-9
    h = json.loads((r.out_dir / "summary.json").read_text())["headline"]
    for key in ("moves_per_agent", "homogeneous_vs_hierarchical", "random_vs_packed", "algorithms",
                "total_knowledge", "constant_factor", "claims"):
        assert key in h, key
    assert len(h["homogeneous_vs_hierarchical"]) == 4
    for c in h["homogeneous_vs_hierarchical"]:
        assert c["p_holm"] is None or c["p_holm"] >= (c["p_value"] or 0.0) - 1e-12


def test_aggregation_outputs(runs: dict) -> None:
    r = runs["aggregation"]
    rows = _csv(r.out_dir / "results.csv")
    assert {(int(x["robots"]), x["mode"]) for x in rows} == {
        (n, m) for n in (3, 5) for m in ("homogeneous", "hierarchical")}
    assert len(rows) == 8
    for x in rows:
        n = int(x["robots"])
        assert 1 <= int(x["groups_end"]) <= n and 1 <= int(x["groups_start"]) <= n
        for term in ("few", "single"):
            assert (x[f"{term}_reached"] == "true") == math.isfinite(_f(x[f"{term}_time_s"]))
            assert float(x[f"{term}_moves_per_agent"]) >= 0.0
        if x["single_reached"] == "true":
            # a single aggregate is a state of few groups: reached no later, with no more moves
            assert int(x["groups_end"]) == 1 and x["few_reached"] == "true"
            assert float(x["few_time_s"]) <= float(x["single_time_s"])
            assert float(x["few_moves_per_agent"]) <= float(x["single_moves_per_agent"]) + 1e-9
    h = json.loads((r.out_dir / "summary.json").read_text())["headline"]
    assert {"moves_per_agent", "homogeneous_vs_hierarchical", "single_vs_few", "growth_with_size", "claims",
            "start_nearest_m"} <= set(h)
    assert len(h["homogeneous_vs_hierarchical"]) == 4


def test_homing_outputs(runs: dict) -> None:
    r = runs["homing"]
    rows = _csv(r.out_dir / "results.csv")
    assert sorted({int(x["robots"]) for x in rows}) == [1, 3]
    for x in rows:
        assert 0.0 <= float(x["arrived_share"]) <= 1.0 and 0.0 <= float(x["home_share_end"]) <= 1.0
        pr = _f(x["path_ratio_mean"])
        assert math.isnan(pr) or pr > 0.5  # near 1 for a direct path (it can dip below 1: next loop)
        assert float(x["blocked_s_per_robot"]) <= 30.0 + 1e-9
        assert (x["all_home"] == "true") == math.isfinite(_f(x["time_all_home_s"]))
    for row in r.rows:
        assert len(row["arrival"]) == len(row["path_ratio"]) == row["robots"]
        assert len(row["trail"][0]) == row["robots"]
        # The ratio's denominator is the distance to home along the line to p_home; a robot can enter
        # home nearer than that (it starts on a random heading and turns while it drives), but its path
        # is never shorter than the straight distance from its start to the home region itself.
        h = float(row["home"])
        start = np.array(row["trail"][0], dtype=float)  # rounded to 1 cm
        along = entry_distance(start, (h / 2.0, h / 2.0), (0.0, 0.0, h, h))
        nearest = np.hypot(np.clip(start[:, 0] - h, 0.0, None), np.clip(start[:, 1] - h, 0.0, None))
        for ratio, a, d in zip(row["path_ratio"], along, nearest, strict=True):
            if ratio is not None:
                assert ratio * a >= d - 0.02, (ratio, a, d)
    h = json.loads((r.out_dir / "summary.json").read_text())["headline"]
    assert {"per_size", "trend", "smallest_vs_largest", "claims", "all_home_share"} <= set(h)


def test_robots_caps_the_group_sizes() -> None:
    exp = registry.get("dispersion")
    cells = exp.cells(exp.protocol.replaced(robots=10))
    assert sorted({c["robots"] for c in cells}) == [3, 5, 10]
    with pytest.raises(ValueError):
        exp.cells(exp.protocol.replaced(robots=2))


def test_same_seed_same_results(tmp_path: Path) -> None:
    kw = dict(trials=1, robots=2, duration=10.0, progress=False, echo=False, seed=11)
    a = run(registry.get("following"), out=tmp_path / "a", jobs=1, **kw)
    b = run(registry.get("following"), out=tmp_path / "b", jobs=2, **kw)
    assert (a.out_dir / "results.csv").read_text() == (b.out_dir / "results.csv").read_text()


# -- the helpers the measures rest on ----------------------------------------------------------------------
@pytest.mark.parametrize("n", [3, 5, 10, 15, 20])
def test_hex_cluster_is_packed(n: int) -> None:
    xy = c4.hex_cluster(n, 0.36)
    assert xy.shape == (n, 2)
    d = c4.distances(xy)
    assert d.min() == pytest.approx(0.36)
    assert np.allclose(xy.mean(axis=0), 0.0)
    # every robot touches at least two others (no stragglers)
    assert ((d < 0.36 + 1e-6).sum(axis=1) >= 2).all()


@pytest.mark.parametrize("n", DISPERSION_OPTIONS["sizes"])
def test_dispersion_packed_start_has_no_overlapping_robots(n: int) -> None:
    """The packed configurations put the robots' footprints on the lattice: nothing touches at t = 0.

    Checked on the trial's own pymunk space with ``shape_query`` (every chassis and prong shape against
    everything else), as the simulator's placement is in ``test_sim_placement``.
    """
    from test_sim_placement import overlaps

    config = {**DISPERSION_OPTIONS, "robots": n, "start": "packed"}
    bad = {}
    for seed in range(20):
        sim, _ = start_world(config, seed)
        if found := overlaps(sim):
            bad[seed] = found
    assert not bad, f"{sum(map(len, bad.values()))} overlapping pairs in {len(bad)} of 20 seeds: {bad}"
    # still the tight packing of section 4.5.3: footprint centres one pitch apart, about a centimetre apart
    dx, r = sim.geom.footprint
    poses = sim.ground_truth().poses
    centres = poses[:, :2] + dx * np.column_stack([np.cos(poses[:, 2]), np.sin(poses[:, 2])])
    assert c4.distances(centres).min() == pytest.approx(config["spacing"])
    assert 2 * r <= config["spacing"] < 2 * r + 0.015


def test_packed_poses_below_the_footprint_is_an_error() -> None:
    with pytest.raises(ConfigError, match=r"^spacing: 0\.36 m is less than the 0\.3606 m"):
        packed_poses(5, 5.0, 0.36, np.random.default_rng(0), (0.04, math.hypot(0.15, 0.1)))


def test_state_predicates() -> None:
    xy = np.array([[0.0, 0.0], [0.5, 0.0], [3.0, 0.0], [3.4, 0.0]])
    assert c4.few_groups(xy, 0.6) and not c4.single_aggregate(xy, 0.6)
    assert c4.group_count(xy, 0.6) == 2 and c4.group_count(xy, 3.0) == 1
    assert not c4.dispersed(xy, 0.45) and c4.dispersed(xy[[0, 2]], 0.45)
    assert not c4.few_groups(np.vstack([xy, [[9.0, 9.0]]]), 0.6)


def _groups_by_union_find(xy: np.ndarray, link: float) -> int:
    """Reference: merge every pair closer than ``link`` (O(n^2) loops)."""
    parent = list(range(len(xy)))

    def root(i: int) -> int:
        while parent[i] != i:
            i = parent[i]
        return i

    for i in range(len(xy)):
        for j in range(i + 1, len(xy)):
            if math.dist(xy[i], xy[j]) < link:
                parent[root(i)] = root(j)
    return len({root(i) for i in range(len(xy))})


@pytest.mark.parametrize("n", [0, 1, 2, 7, 30])
def test_group_count_is_the_connected_components_and_serves_both_chapters(n: int) -> None:
    from nerd_herd_ros.experiments import chapter5_common as c5

    rng = np.random.default_rng(n)
    for link in (0.3, 0.8, 2.0):
        xy = rng.uniform(0.0, 4.0, size=(n, 2))
        poses = np.column_stack([xy, rng.uniform(-3.0, 3.0, n)])  # a pose's heading is ignored
        expected = _groups_by_union_find(xy, link)
        assert c4.group_count(xy, link) == c4.group_count(poses, link) == c5.components(xy, link) == expected


def test_holm_and_tests() -> None:
    adj = c4.holm([0.01, 0.04, 0.03, math.nan])
    assert adj[0] == pytest.approx(0.03) and adj[2] == pytest.approx(0.06) and adj[1] == pytest.approx(0.06)
    assert math.isnan(adj[3])
    t = c4.trend([1, 2, 3, 4, 5, 6], [1.0, 2.0, 2.5, 4.0, 5.0, 7.0])
    assert t["rho"] == pytest.approx(1.0) and t["significant"]
    k = c4.kruskal([[1.0, 2.0, 3.0], [1.5, 2.5, 3.5], [1.2, 2.2, 3.2]])
    assert not k["significant"]
    lr = c4.logrank([10.0, 20.0, 30.0], [False, False, True], [11.0, 19.0, 30.0], [False, False, True])
    assert 0.0 <= lr["p_value"] <= 1.0 and not lr["significant"]
    ratio = c4.ratio_ci([2.0, 2.2, 1.8], [1.0, 1.1, 0.9])
    assert ratio["ratio"] == pytest.approx(2.0) and ratio["ci_low"] <= 2.0 <= ratio["ci_high"]


def test_entry_distance() -> None:
    box = (0.0, 0.0, 2.0, 2.0)
    starts = np.array([[4.0, 1.0], [4.0, 4.0], [1.0, 1.5]])
    d = entry_distance(starts, (1.0, 1.0), box)
    assert d[0] == pytest.approx(2.0) and d[1] == pytest.approx(2 * math.sqrt(2)) and d[2] == 0.0


def test_following_test_on_true_poses() -> None:
    poses = queue_poses(3, 6.0, 0.55, 0.0)
    assert poses[0, 0] > poses[1, 0] > poses[2, 0]
    still = np.zeros((3, 3))
    f, lead = np.array([1, 2]), np.array([0, 1])
    assert following_now(poses, still, f, lead, 0.9, 0.5).all()
    # the follower moving sideways no longer has its leader ahead of its motion
    sideways = np.array([[0.0, 0.0, 0.0], [0.0, 0.1, 0.0], [0.1, 0.0, 0.0]])
    assert following_now(poses, sideways, f, lead, 0.9, 0.5).tolist() == [False, True]
    far = poses.copy()
    far[0, 0] += 1.0
    assert following_now(far, still, f, lead, 0.9, 0.5).tolist() == [False, True]


def test_total_knowledge_planner_disperses_a_packed_group() -> None:
    from nerd_herd_ros.contract import Command
    from nerd_herd_ros.radio import PACKET_LEN
    from nerd_herd_ros.sim.simulator import Simulator

    n = 5
    sim = Simulator(c4.world(5.0, n))
    sim.reset(0)
    c4.place(sim, packed_poses(n, 5.0, 0.37, np.random.default_rng(0), sim.geom.footprint))
    poses = sim.ground_truth().poses
    planner = OuterLayerFirst(poses, 0.75, 0.1, 0.37, footprint_dx=sim.geom.footprint[0])
    assert planner.scale == pytest.approx(0.85 / 0.37)  # the lattice's pitch, not the chassis centres' closest pair
    # the layers are the lattice's rings (footprint centres), whatever the headings
    lattice = c4.hex_cluster(n, 0.37)
    assert planner.layer.tolist() == np.rint(np.hypot(lattice[:, 0], lattice[:, 1]) / 0.37).astype(int).tolist()
    for _ in range(400):
        cmd = Command.zeros(n, PACKET_LEN)
        cmd.v, cmd.w = planner.command(sim.ground_truth().poses, sim.dt)
        sim.step(cmd)
        if c4.dispersed(sim.ground_truth().poses, 0.75):
            break
    assert c4.dispersed(sim.ground_truth().poses, 0.75)


def test_total_knowledge_targets_scale_the_lattice_and_stay_inside_the_arena() -> None:
    """The planner scales the packed start's lattice (footprint centres), whatever the headings: its targets are
    delta + margin apart and, for the default protocol's 20 robots in 5 m, inside the walls (scaling the chassis
    centres, up to 2 * footprint_dx off the lattice, put the outer ring beyond them)."""
    from nerd_herd_ros.sim.body import BodyGeometry
    from nerd_herd_ros.sim.config import SimConfig

    footprint = BodyGeometry.from_config(SimConfig()).footprint
    half_width = SimConfig().robots.width / 2
    for seed in range(20):
        poses = packed_poses(20, 5.0, 0.37, np.random.default_rng(seed), footprint)
        planner = OuterLayerFirst(poses, 0.75, 0.1, 0.37, footprint_dx=footprint[0])
        assert planner.scale == pytest.approx(0.85 / 0.37), seed
        assert c4.distances(planner.target).min() == pytest.approx(0.85), seed
        assert planner.target.min() > half_width and planner.target.max() < 5.0 - half_width, seed


def _following_rows(durations: dict[int, list[float]]) -> list[dict]:
    """Synthetic following rows: per size, one trial per duration (every pair of the trial lasting it)."""
    rows = []
    for n, ds in durations.items():
        for k, d in enumerate(ds):
            rows.append({"cell": n - 2, "trial": k, "robots": n, "pair_duration_s": [d] * (n - 1),
                         "pair_censored": [False] * (n - 1), "mean_pair_duration_s": d, "queue_intact_s": d})
    return rows


def test_following_verdict_needs_a_test_it_could_run(tmp_path: Path) -> None:
    exp = registry.get("following")
    protocol = exp.protocol.replaced(trials=1, duration=300.0)
    one = exp.analyse(_following_rows({2: [100.0], 3: [101.0]}), protocol, tmp_path)
    tests = one.headline["tests"]
    assert math.isnan(tests["welch_trial_means"]["p_value"]) and math.isnan(tests["logrank_pairs"]["p_value"])
    assert one.verdict == "partly reproduced"  # close means, but no test: not "reproduced"
    assert "too few trials to test the difference" in one.section and "no significant difference" not in one.section
    few = exp.analyse(_following_rows({2: [100.0, 110.0, 90.0], 3: [101.0, 95.0, 108.0]}),
                      exp.protocol.replaced(trials=3, duration=300.0), tmp_path)
    assert few.verdict == "reproduced" and "no significant difference" in few.section


def test_one_trial_gives_no_confidence_interval(tmp_path: Path) -> None:
    r = c4.ratio_ci([2.0], [1.0, 1.2])
    assert r["ratio"] == pytest.approx(2.0 / 1.1) and math.isnan(r["ci_low"]) and math.isnan(r["ci_high"])
    assert c4.ratio_ci([2.0, 2.2], [1.0, 1.2])["ci_low"] < c4.ratio_ci([2.0, 2.2], [1.0, 1.2])["ci_high"]
    exp = registry.get("following")
    one = exp.analyse(_following_rows({2: [100.0], 3: [101.0]}), exp.protocol.replaced(trials=1), tmp_path)
    assert "95 % bootstrap CI –" in one.section and "1.01–1.01" not in one.section and "nan" not in one.section


def test_following_with_every_pair_censored_is_not_reproduced(tmp_path: Path) -> None:
    """Trials so short that every pair was still following at the cap were 'reproduced' (the means equal the
    cap) with 'the 95 % interval of the ratio is wide (1.00-1.00)'."""
    exp = registry.get("following")
    protocol = exp.protocol.replaced(2, None, 30.0, {})
    rows = [{"cell": c, "trial": k, "seed": 10 * c + k, "robots": n, "pair_duration_s": [30.0] * (n - 1),
             "pair_censored": [True] * (n - 1), "mean_pair_duration_s": 30.0, "queue_intact_s": 30.0}
            for c, n in enumerate((2, 3)) for k in range(4)]
    analysis = exp.analyse(rows, protocol, tmp_path)
    assert analysis.verdict == "partly reproduced"
    assert "Every pair was still following at the 30-s cap" in analysis.section
    assert "interval of the ratio is wide" not in analysis.section
