"""The simulator core: physics, sensors, gripper, determinism and bad input."""

from __future__ import annotations

import math

import numpy as np
import pytest

from nerd_herd_ros.contract import BEAM_JAW, BEAM_THROAT, BUMP_LEFT, BUMP_RIGHT, IR_LEFT, IR_RIGHT, Command
from nerd_herd_ros.params import ConfigError, build
from nerd_herd_ros.radio import PACKET_LEN, encode
from nerd_herd_ros.sim.config import SimConfig
from nerd_herd_ros.sim.simulator import Simulator

#: A world without noise or hardware spread, for exact sensor checks.
EXACT = {
    "sensors": {"ir_noise": 0.0, "ir_sensitivity_spread": 0.0, "ir_dropout": 0.0},
    "actuation": {"steering_gain_spread": 0.0, "drift": 0.0, "turn_noise": 0.0, "speed_bias_spread": 0.0,
                  "speed_noise": 0.0},
    "radio": {"position_noise": 0.0, "heading_noise": 0.0, "jump_probability": 0.0},
}


def make(overrides: dict | None = None, exact: bool = False, seed: int = 0) -> tuple[Simulator, object]:
    data: dict = {}
    if exact:
        data = {k: dict(v) for k, v in EXACT.items()}
    for key, value in (overrides or {}).items():
        data.setdefault(key, {}).update(value) if isinstance(value, dict) else data.__setitem__(key, value)
    sim = Simulator(build(SimConfig, data))
    return sim, sim.reset(seed)


def drive(sim: Simulator, v: float | np.ndarray, w: float | np.ndarray = 0.0, steps: int = 1, grip=False):
    cmd = Command.zeros(sim.n, PACKET_LEN)
    cmd.v[:] = v
    cmd.w[:] = w
    cmd.grip[:] = grip
    obs = None
    for _ in range(steps):
        obs = sim.step(cmd)
    return obs


# -- physics --------------------------------------------------------------------------------------
def test_robots_stay_inside_the_arena() -> None:
    sim, _ = make({"robots": {"count": 12}, "pucks": {"count": 10}})
    rng = np.random.default_rng(3)
    cmd = Command.zeros(sim.n, PACKET_LEN)
    for k in range(1500):
        if k % 20 == 0:
            cmd.v[:] = rng.uniform(-0.15, 0.15, sim.n)
            cmd.w[:] = rng.uniform(-1.2, 1.2, sim.n)
        sim.step(cmd)
        gt = sim.ground_truth()
        assert np.all((gt.poses[:, 0] > 0) & (gt.poses[:, 0] < 5.0) & (gt.poses[:, 1] > 0) & (gt.poses[:, 1] < 5.0))
        assert np.all((gt.puck_xy >= 0) & (gt.puck_xy <= 5.0))
    assert sim.ground_truth().wall_contacts > 0


def test_head_on_robots_collide_and_bump() -> None:
    sim, _ = make({"robots": {"count": 2}, "pucks": {"count": 0}}, exact=True)
    sim.place_robot(0, 2.0, 2.5, 0.0)
    sim.place_robot(1, 3.0, 2.5, math.pi)
    seen_bump = np.zeros(2, dtype=bool)
    seen_ir = np.zeros(2, dtype=bool)
    for _ in range(60):
        obs = drive(sim, 0.1)
        seen_ir |= np.isfinite(obs.ir).all(axis=1)
        seen_bump |= obs.bump[:, BUMP_LEFT] | obs.bump[:, BUMP_RIGHT] | obs.fork_tip.any(axis=1)
    gt = sim.ground_truth()
    assert gt.robot_collisions >= 1
    assert seen_ir.all() and seen_bump.all()
    # They block each other: neither passed through the other.
    assert gt.poses[0, 0] < gt.poses[1, 0]


def test_robot_pushes_a_puck() -> None:
    sim, _ = make({"robots": {"count": 1}, "pucks": {"count": 1, "pile": [4.0, 4.0, 0.1]}}, exact=True)
    sim.place_robot(0, 1.0, 2.5, 0.0)
    sim.place_puck(0, 1.4, 2.5)
    drive(sim, 0.15, steps=40)
    gt = sim.ground_truth()
    assert gt.puck_xy[0, 0] > 1.6  # pushed forward by the fork/throat
    assert abs(gt.puck_xy[0, 1] - 2.5) < 0.1


# -- sensors --------------------------------------------------------------------------------------
@pytest.mark.parametrize("gap", [0.0, 0.05, 0.12, 0.2, 0.28])
def test_ir_reads_wall_at_known_distance(gap: float) -> None:
    """Fork tips ``gap`` from the east wall's face read ``gap``; the face is the arena's boundary, x = 5."""
    sim, _ = make({"robots": {"count": 1}, "pucks": {"count": 0}}, exact=True)
    tip = sim.geom.tip
    sim.place_robot(0, 5.0 - tip - gap, 2.5, 0.0)
    assert sim.physics is not None
    east = [s for s in sim.physics.space.static_body.shapes if s.bb.left > 2.5]
    assert len(east) == 1 and east[0].bb.left == pytest.approx(5.0)  # the wall's face
    # The tips are exactly gap from the wall's shape (no contact at gap 0, the shapes just meet).
    assert east[0].point_query((5.0 - gap, 2.5)).distance == pytest.approx(gap, abs=1e-9)
    obs = sim.observe()
    assert obs.ir[0, IR_LEFT] == pytest.approx(gap, abs=1e-6)
    assert obs.ir[0, IR_RIGHT] == pytest.approx(gap, abs=1e-6)


def _physical_ir(sim: Simulator, pose: np.ndarray) -> np.ndarray:
    """Per forward IR, the nearest wall or obstacle shape of the pymunk space along its rays (inf: none)."""
    assert sim.physics is not None
    static = list(sim.physics.space.static_body.shapes)
    c, s = math.cos(pose[2]), math.sin(pose[2])
    out = np.full(2, np.inf)
    for k, (bx, by) in enumerate(sim.geom.ir_origins):
        o = (pose[0] + c * bx - s * by, pose[1] + s * bx + c * by)
        for a in sim.sensors.ray_angles:
            far = (o[0] + 20.0 * math.cos(pose[2] + a), o[1] + 20.0 * math.sin(pose[2] + a))
            for shape in static:
                hit = shape.segment_query(o, far, 0.0)
                if hit is not None:
                    out[k] = min(out[k], 20.0 * hit.alpha)
    return out


def test_ir_measures_to_the_faces_the_robots_touch() -> None:
    """Sensing and physics agree: each forward IR reads the distance along its rays to the nearest wall or
    obstacle shape of the physics space (pymunk's own ray cast), so an IR reading 0 means touching."""
    sim, _ = make({"robots": {"count": 1}, "pucks": {"count": 0}, "sensors": {"ir_range": 5.0},
                   "arena": {"obstacles": [2.0, 1.0, 2.4, 3.0, 0.5, 4.0, 1.5, 4.4]}}, exact=True)
    assert sim.physics is not None
    body = sim.physics.robots[0]
    rng = np.random.default_rng(5)
    checked = 0
    while checked < 300:
        pose = np.array([rng.uniform(0.0, 5.0), rng.uniform(0.0, 5.0), rng.uniform(-math.pi, math.pi)])
        sim.place_robot(0, *pose)
        if any(sim.physics.space.shape_query(shape) for shape in body.shapes):
            continue  # the robot would overlap a wall or an obstacle
        expect = _physical_ir(sim, pose)
        got = sim.observe().ir[0]
        expect = np.where(expect <= sim.hw.ir_range[0], expect, np.inf)
        np.testing.assert_allclose(got, expect, atol=1e-6, err_msg=str(pose))
        checked += 1


def test_ir_of_a_robot_pushed_against_the_wall_reads_contact() -> None:
    sim, _ = make({"robots": {"count": 1}, "pucks": {"count": 0}}, exact=True)
    sim.place_robot(0, 4.5, 2.5, 0.0)
    obs = drive(sim, 0.15, steps=60)  # 0.9 m: well into the east wall
    tip_x = sim.ground_truth().poses[0, 0] + sim.geom.tip
    # Stopped at the wall's face, the arena boundary (the contact solver lets a fork pushed at full speed
    # sink about a centimetre and a half at 10 Hz).
    assert 5.0 <= tip_x <= 5.0 + 0.02
    assert obs.fork_tip.all()
    assert np.all(obs.ir[0] <= 0.005)  # touching reads touching (it read 0.036 m when the IR saw the centre line)


@pytest.mark.parametrize("gap", [0.31, 0.5, 1.5])
def test_ir_sees_nothing_beyond_range(gap: float) -> None:
    sim, _ = make({"robots": {"count": 1}, "pucks": {"count": 0}}, exact=True)
    sim.place_robot(0, 5.0 - sim.geom.tip - gap, 2.5, 0.0)
    assert np.all(np.isinf(sim.observe().ir))


def test_ir_sees_a_robot_and_an_obstacle() -> None:
    sim, _ = make({"robots": {"count": 2}, "pucks": {"count": 0},
                   "arena": {"obstacles": [3.0, 1.0, 3.2, 2.0]}}, exact=True)
    sim.place_robot(0, 2.0, 4.0, 0.0)
    sim.place_robot(1, 2.0 + sim.geom.tip + 0.1 + sim.geom.ir_footprint[1], 4.0, math.pi / 2)
    assert np.all(np.isfinite(sim.observe().ir[0]))
    sim.place_robot(0, 3.0 - sim.geom.tip - 0.15, 1.5, 0.0)
    sim.place_robot(1, 1.0, 4.0, 0.0)
    assert sim.observe().ir[0] == pytest.approx([0.15, 0.15], abs=1e-6)


def test_ir_sensitivity_differs_between_robots_and_sides() -> None:
    sim, _ = make({"robots": {"count": 8}})
    r = sim.hw.ir_range
    assert r.min() >= 0.3 * 0.8 - 1e-9 and r.max() <= 0.3 * 1.2 + 1e-9
    assert np.ptp(r[:, 0]) > 0.01 and np.any(np.abs(r[:, 0] - r[:, 1]) > 0.005)


def test_ground_sensors_over_an_edge() -> None:
    sim, _ = make({"robots": {"count": 1}, "pucks": {"count": 0}, "arena": {"edge": [4.0, 0.0, 5.0, 5.0]}},
                  exact=True)
    sim.place_robot(0, 3.0, 2.5, 0.0)
    assert sim.observe().ground.all()
    front = sim.geom.front + sim.cfg.sensors.ground_probe_offset
    sim.place_robot(0, 4.0 - front + 0.01, 2.5, 0.0)
    assert not sim.observe().ground.any()
    sim.place_robot(0, 4.3, 2.5, 0.0)
    sim.observe()
    assert sim.ground_truth().fallen[0]


# -- gripper --------------------------------------------------------------------------------------
def test_grasp_carry_and_deliver() -> None:
    sim, _ = make({"robots": {"count": 1}, "pucks": {"count": 1, "pile": [4.0, 4.0, 0.1]}}, exact=True)
    sim.place_robot(0, 2.0, 0.6, math.pi)
    sim.place_puck(0, 2.0 - sim.geom.tip - 0.03, 0.6)
    saw_jaw = False
    obs = sim.observe()
    for _ in range(30):
        obs = drive(sim, 0.05, grip=bool(obs.beam[0, BEAM_THROAT]))
        saw_jaw |= bool(obs.beam[0, BEAM_JAW])
        if obs.holding[0]:
            break
    assert saw_jaw and obs.holding[0] and obs.beam[0, BEAM_THROAT]
    start = sim.ground_truth().puck_xy[0].copy()
    obs = drive(sim, 0.15, grip=True, steps=60)  # carry it toward home at x < 1.2
    gt = sim.ground_truth()
    assert gt.puck_carrier[0] == 0
    assert np.linalg.norm(gt.puck_xy[0] - start) > 0.4
    assert gt.puck_xy[0, 0] < 1.2
    obs = drive(sim, 0.0, grip=False)
    gt = sim.ground_truth()
    assert not obs.holding[0] and gt.puck_carrier[0] == -1
    assert gt.delivered[0] == 1 and gt.puck_in_home[0]


# -- radio ----------------------------------------------------------------------------------------
def _broadcast(sim: Simulator, ticks: int) -> tuple[int, int]:
    ids = np.arange(sim.n)
    cmd = Command.zeros(sim.n, PACKET_LEN)
    received = 0
    sent = 0
    for _ in range(ticks):
        cmd.tx[:] = True
        cmd.tx_packets[:] = encode(ids, np.ones((sim.n, 2)), np.zeros(sim.n))
        obs = sim.step(cmd)
        received += obs.rx_robot.shape[0]
        sent += sim.n
    return sent, received


@pytest.mark.parametrize("move", ["puck", "robot"])
def test_gripper_does_not_close_on_a_puck_moved_away_before_the_step(move: str) -> None:
    sim, _ = make({"robots": {"count": 2}, "pucks": {"count": 1}}, exact=True)
    sim.place_robot(0, 2.0, 2.5, 0.0)
    sim.place_robot(1, 1.0, 1.0, 0.0)
    sim.place_puck(0, 2.0 + sim.geom.throat_x, 2.5)
    assert sim.observe().beam[0, BEAM_THROAT]
    if move == "puck":
        sim.place_puck(0, 4.0, 4.0)
    else:
        sim.place_robot(0, 4.0, 1.0, 0.0)
    obs = drive(sim, 0.0, grip=np.array([True, False]))
    assert not obs.holding.any() and sim.grasps.sum() == 0
    # the puck stays where it was put (it was not pulled into a throat)
    where = [4.0, 4.0] if move == "puck" else [2.0 + sim.geom.throat_x, 2.5]
    np.testing.assert_allclose(sim.ground_truth().puck_xy[0], where, atol=0.02)


def test_gripper_closes_on_a_puck_placed_into_the_throat_before_the_step() -> None:
    sim, _ = make({"robots": {"count": 1}, "pucks": {"count": 1}}, exact=True)
    sim.place_robot(0, 2.0, 2.5, 0.0)
    sim.place_puck(0, 2.0 + sim.geom.throat_x, 2.5)
    assert drive(sim, 0.0, grip=True).holding[0]


@pytest.mark.parametrize("loss", [0.0, 0.25, 0.5])
def test_radio_loss_rate_matches_config(loss: float) -> None:
    sim, _ = make({"robots": {"count": 4, "start": "region", "start_region": [1.5, 1.5, 3.5, 3.5]},
                   "pucks": {"count": 0}, "radio": {"loss": loss, "range": 10.0, "delay": 0.0}})
    sent, received = _broadcast(sim, 500)
    copies = sent * (sim.n - 1)
    expected = copies * (1 - loss)
    sd = math.sqrt(copies * loss * (1 - loss)) + 1e-9
    assert abs(received - expected) <= 4 * sd + 1
    assert sim.medium.sent == copies


def test_radio_does_not_reach_beyond_range() -> None:
    sim, _ = make({"robots": {"count": 2}, "pucks": {"count": 0}, "radio": {"loss": 0.0, "range": 1.0}})
    sim.place_robot(0, 1.0, 2.5, 0.0)
    sim.place_robot(1, 2.5, 2.5, 0.0)
    _, received = _broadcast(sim, 50)
    assert received == 0
    sim.place_robot(1, 1.8, 2.5, 0.0)
    _, received = _broadcast(sim, 50)
    assert received > 0


def test_radio_delay_and_corruption() -> None:
    from nerd_herd_ros.radio import decode

    sim, _ = make({"robots": {"count": 2}, "pucks": {"count": 0},
                   "radio": {"loss": 0.0, "range": 10.0, "delay": 0.3, "corruption": 0.5}})
    cmd = Command.zeros(2, PACKET_LEN)
    cmd.tx[:] = True
    cmd.tx_packets[:] = encode(np.arange(2), np.ones((2, 2)), np.zeros(2))
    obs = sim.step(cmd)
    cmd.tx[:] = False
    arrivals = [obs.rx_robot.shape[0]]
    packets = []
    for _ in range(5):
        obs = sim.step(cmd)
        arrivals.append(obs.rx_robot.shape[0])
        packets.append(obs.rx_packets)
    # Sent with the command at t = 0, received in the observation at t = 0.3 (3 ticks later).
    assert arrivals == [0, 0, 2, 0, 0, 0]
    # A lot of traffic: about half of the delivered copies are garbled and decode flags them.
    _broadcast(sim, 200)
    assert sim.medium.corrupted == pytest.approx(0.5 * sim.medium.delivered, rel=0.2)
    assert decode(np.concatenate(packets)).valid.sum() <= 2


def test_position_fixes_rate_noise_and_jumps() -> None:
    sim, _ = make({"robots": {"count": 20}, "pucks": {"count": 0},
                   "radio": {"position_rate": 2.0, "position_noise": 0.05, "jump_probability": 0.05}})
    errors = []
    fixes = 0
    for _ in range(200):
        obs = drive(sim, 0.0)
        gt = sim.ground_truth()
        fixes += int(obs.pose_new.sum())
        errors.append(np.linalg.norm(obs.pose[obs.pose_new, :2] - gt.poses[obs.pose_new, :2], axis=1))
    err = np.concatenate(errors)
    assert fixes == pytest.approx(20 * 2.0 * 20.0, rel=0.05)
    assert np.median(err) == pytest.approx(0.05 * math.sqrt(2 * math.log(2)), rel=0.2)  # Rayleigh median
    jumps = (err > 0.3).mean()
    assert 0.02 < jumps < 0.09


# -- determinism ----------------------------------------------------------------------------------
def _run(seed: int) -> np.ndarray:
    sim, obs = make({"robots": {"count": 6}}, seed=seed)
    rng = np.random.default_rng(0)
    ids = np.arange(6)
    cmd = Command.zeros(6, PACKET_LEN)
    out = []
    for k in range(150):
        cmd.v[:] = rng.uniform(0, 0.15, 6)
        cmd.w[:] = np.where(np.isfinite(obs.ir).any(axis=1), 1.0, rng.uniform(-0.3, 0.3, 6))
        cmd.tx[:] = ids % 10 == k % 10
        cmd.tx_packets[:] = encode(ids, np.nan_to_num(obs.pose[:, :2]), np.zeros(6))
        obs = sim.step(cmd)
        out.append(np.concatenate([sim.ground_truth().poses.ravel(), np.nan_to_num(obs.ir).ravel(),
                                   obs.pose.ravel(), [obs.rx_robot.shape[0]]]))
    return np.array(out)


def test_same_seed_same_run_bit_for_bit() -> None:
    a, b = _run(7), _run(7)
    assert np.array_equal(a, b, equal_nan=True)
    assert not np.array_equal(a, _run(8), equal_nan=True)


def test_step_dict_matches_agents() -> None:
    sim, _ = make({"robots": {"count": 3}})
    out = sim.step_dict({"robot_0": {"v": 0.1}, "robot_2": {"w": 0.5, "tx": bytes(PACKET_LEN)}})
    assert sorted(out) == ["robot_0", "robot_1", "robot_2"]
    assert out["robot_1"].n == 1


@pytest.mark.parametrize(("actions", "match"), [
    ({"robot_9": {"v": 0.1}}, "unknown agent 'robot_9'"),
    ({"robot_0": {"tx": b"abc"}}, f"robot_0.tx: expected {PACKET_LEN} bytes, got 3"),
    ({"robot_1": {"v": "fast"}}, "robot_1: v and w must be numbers"),
    ({"robot_1": {"w": None}}, "robot_1: v and w must be numbers"),
])
def test_step_dict_bad_actions_name_the_agent(actions: dict, match: str) -> None:
    sim, _ = make({"robots": {"count": 3}})
    with pytest.raises(ValueError, match=match):
        sim.step_dict(actions)


# -- bad input ------------------------------------------------------------------------------------
@pytest.mark.parametrize("v, w", [(math.nan, 0.0), (0.1, math.inf), (-math.inf, math.nan)])
def test_non_finite_commands_are_dropped_and_counted(v: float, w: float) -> None:
    sim, _ = make({"robots": {"count": 2}})
    cmd = Command.zeros(2, PACKET_LEN)
    cmd.v[:] = [v, 0.1]
    cmd.w[:] = [w, 0.0]
    for _ in range(5):
        sim.step(cmd)
    assert sim.command_stats.non_finite == 5
    assert sim.command_stats.per_robot_non_finite.tolist() == [5, 0]
    gt = sim.ground_truth()
    assert np.all(np.isfinite(gt.poses))
    assert np.linalg.norm(gt.velocities[0, :2]) < 1e-9


@pytest.mark.parametrize(("field", "value"), [
    ("w", np.zeros(3)), ("v", np.zeros((5, 2))), ("grip", np.zeros(3, dtype=bool)), ("tx", np.ones(4, dtype=bool)),
    ("tx_packets", np.zeros((5, 3), dtype=np.uint8)),
])
def test_commands_of_the_wrong_shape_are_an_error(field: str, value: np.ndarray) -> None:
    sim, _ = make({"robots": {"count": 5}})
    cmd = Command.zeros(5, PACKET_LEN)
    cmd.tx[:] = True
    setattr(cmd, field, value)
    with pytest.raises(ValueError, match=f"command.{field}: expected shape"):
        sim.step(cmd)


@pytest.mark.parametrize(("call", "args", "error", "match"), [
    ("place_robot", (0, math.nan, 1.0, 0.0), ValueError, "finite"),
    ("place_robot", (0, 1.0, 1.0, math.inf), ValueError, "finite"),
    ("place_robot", (0, -3.0, 1.0, 0.0), ValueError, "outside the arena"),
    ("place_robot", (0, 1.0, 5.5, 0.0), ValueError, "outside the arena"),
    ("place_robot", (-1, 1.0, 1.0, 0.0), IndexError, "no robot -1"),
    ("place_robot", (2, 1.0, 1.0, 0.0), IndexError, "no robot 2"),
    ("place_puck", (0, 1.0, math.nan), ValueError, "finite"),
    ("place_puck", (0, 6.0, 1.0), ValueError, "outside the arena"),
    ("place_puck", (-1, 1.0, 1.0), IndexError, "no puck -1"),
])
def test_bad_placements_are_an_error(call: str, args: tuple, error: type, match: str) -> None:
    sim, _ = make({"robots": {"count": 2}, "pucks": {"count": 3}})
    before = sim.ground_truth()
    with pytest.raises(error, match=match):
        getattr(sim, call)(*args)
    after = sim.ground_truth()
    assert np.array_equal(before.poses, after.poses) and np.array_equal(before.puck_xy, after.puck_xy)


def test_out_of_range_commands_are_clamped() -> None:
    sim, _ = make({"robots": {"count": 1}, "pucks": {"count": 0}}, exact=True)
    sim.place_robot(0, 2.0, 2.5, 0.0)
    drive(sim, 5.0, 50.0, steps=3)
    assert sim.command_stats.clamped == 3
    assert np.linalg.norm(sim.ground_truth().velocities[0, :2]) <= 0.15 + 1e-6


@pytest.mark.filterwarnings("error")
def test_huge_finite_commands_are_clamped_without_overflow_warnings() -> None:
    sim, _ = make({"robots": {"count": 3}, "pucks": {"count": 0}}, exact=True)
    drive(sim, 1e308, -1e308, steps=2)
    assert sim.command_stats.clamped == 6 and sim.command_stats.non_finite == 0
    assert np.all(np.isfinite(sim.ground_truth().poses))


@pytest.mark.parametrize(
    ("data", "field"),
    [
        ({"robots": {"count": "many"}}, "robots.count"),
        ({"robots": {"count": 2.5}}, "robots.count"),
        ({"robots": {"count": -1}}, "robots.count"),
        ({"arena": {"width": "wide"}}, "arena.width"),
        ({"arena": {"width": math.nan}}, "arena.width"),
        ({"radio": {"loss": 1.2}}, "radio.loss"),
        ({"radio": {"looss": 0.1}}, "radio.looss"),
        ({"arena": {"home": [0, 0, 1]}}, "arena.home"),
        ({"arena": {"obstacles": [2, 2, 1, 3]}}, "arena.obstacles"),
        ({"arena": {"home": [0, 0, 9, 1]}}, "arena.home"),
        ({"robots": {"start": "upside_down"}}, "robots.start"),
        ({"pucks": {"pile": [9.0, 9.0, 0.3]}}, "pucks.pile"),
        ({"pucks": {"count": 1, "pile": [2.0, 2.0, 0.0]}}, "pucks.pile"),
        ({"sensors": {"rate": True}}, "sensors.rate"),
        ({"robots": []}, "robots"),
        ({"robots": {"start": "region", "start_region": [6.0, 6.0, 8.0, 8.0]}}, "robots.start_region"),
        ({"robots": {"start": "region", "start_region": [4.0, 1.0, 8.0, 3.0]}}, "robots.start_region"),
        ({"robots": {"start": "packed", "start_region": [-1.0, 1.0, 2.0, 3.0]}}, "robots.start_region"),
        ({"robots": {"start": "region", "start_region": [3.0, 3.0, 1.0, 1.0]}}, "robots.start_region"),
        ({"robots": {"start": "region", "start_region": [0, 0, 1, 1, 2, 2, 3, 3]}}, "robots.start_region"),
    ],
)
def test_bad_config_names_the_field(data: dict, field: str) -> None:
    with pytest.raises(ConfigError) as err:
        build(SimConfig, data)
    assert str(err.value).startswith(field), str(err.value)


@pytest.mark.parametrize(("section", "name", "value"), [
    ("arena", "width", 0.0), ("arena", "width", math.nan), ("sensors", "rate", 0.0), ("robots", "count", -1),
    ("robots", "count", 2.5), ("robots", "max_speed", math.nan), ("robots", "mass", 0.0), (None, "physics_substeps", 0),
    ("radio", "loss", math.nan), ("radio", "position_rate", 0.0), ("arena", "home", [0.0, 0.0, 9.0, 1.0]),
])
def test_a_config_changed_in_code_is_checked_by_the_simulator(section: str | None, name: str, value: object) -> None:
    cfg = SimConfig()
    setattr(cfg if section is None else getattr(cfg, section), name, value)
    with pytest.raises(ConfigError) as err:
        Simulator(cfg)
    assert str(err.value).startswith(name if section is None else f"{section}.{name}"), str(err.value)


@pytest.mark.parametrize(
    ("data", "field"),
    [
        ({"robots": {"count": 300}, "arena": {"width": 3.0, "height": 3.0}, "pucks": {"pile": [2.0, 2.0, 0.3]}},
         "robots.count"),
        ({"robots": {"count": 30, "start": "home"}}, "robots.count"),
        ({"robots": {"count": 5, "start": "region"}}, "robots.start_region"),
        ({"robots": {"count": 400, "start": "packed"}}, "robots.count"),
        ({"robots": {"count": 25, "start": "packed", "start_region": [3.0, 3.0, 5.0, 5.0]}}, "robots.start_region"),
        ({"pucks": {"count": 500, "pile": [2.5, 2.5, 0.2]}}, "pucks.count"),
    ],
)
def test_unplaceable_worlds_fail_naming_the_field(data: dict, field: str) -> None:
    sim = Simulator(build(SimConfig, data))
    with pytest.raises(ConfigError) as err:
        sim.reset(0)
    assert str(err.value).startswith(field), str(err.value)


@pytest.mark.parametrize("rate", [10.0, 2.0, 1.0])
def test_contacts_do_not_let_robots_sink_into_walls_or_through_each_other(rate: float) -> None:
    """pymunk's default collision slop (0.1, meant for pixels) let a fork sink 0.14 m into a wall and two
    robots driving head-on pass through each other; in metres the allowed overlap is millimetres.  At a slow
    control rate the simulator takes more physics steps per tick, so a step never moves a robot far."""
    cfg = build(SimConfig, {"robots": {"count": 3}, "pucks": {"count": 0}, "sensors": {"rate": rate},
                            "arena": {"width": 4.0, "height": 4.0}})
    sim = Simulator(cfg)
    sim.reset(1)
    sim.place_robot(0, 3.5, 1.0, 0.0)  # drives into the east wall
    sim.place_robot(1, 1.0, 3.0, 0.0)  # 1 and 2 drive at each other
    sim.place_robot(2, 1.6, 3.0, math.pi)
    closest = math.inf
    for _ in range(int(15 * rate)):
        sim.step_dict({f"robot_{i}": {"v": 0.15} for i in range(3)})
        poses = sim.ground_truth().poses
        closest = min(closest, float(np.hypot(*(poses[1, :2] - poses[2, :2]))))
        # The fork tips stay at the wall's face, the arena boundary x = 4: pushed at full speed the contact solver
        # lets them sink 1.5 cm at 10 Hz, 3 mm at 2 Hz (the same before the walls' faces moved to the boundary,
        # when this bound was 1 cm beyond the walls' centre line, i.e. 6 cm beyond their faces).
        assert poses[0, 0] + sim.geom.tip <= 4.0 + 0.02
    # pushing, they may turn and slide around each other, but a fork reaches at most into the other's jaw
    assert closest >= sim.geom.tip + sim.geom.front - 0.01


def test_robots_move_as_commanded_and_only_loose_pucks_feel_ground_friction() -> None:
    """The ground friction of pucks used to be the space's damping, which also slowed the robots between the
    physics steps of a tick (7 % of the distance at the defaults)."""
    cfg = build(SimConfig, {"robots": {"count": 1}, "pucks": {"count": 1, "pile": [3.0, 3.0, 0.1]},
                            "arena": {"width": 8.0, "height": 8.0}, "actuation": {"speed_noise": 0.0}})
    sim = Simulator(cfg)
    sim.reset(0)
    sim.place_robot(0, 1.0, 1.0, 0.0)
    sim.place_puck(0, 6.0, 6.0)
    for _ in range(100):
        sim.step_dict({"robot_0": {"v": 0.15}})
    moved = sim.ground_truth().poses[0, 0] - 1.0
    assert moved == pytest.approx(0.15 * 10.0 * float(sim.hw.speed_gain[0]), rel=0.01)
    body = sim.physics.pucks[0]
    body.velocity = (0.2, 0.0)
    sim.physics.read()  # the simulator writes the velocities it last read back every tick
    for _ in range(10):  # one second
        sim.step_dict({})
    assert float(body.velocity.x) == pytest.approx(0.2 * cfg.pucks.ground_damping, rel=0.05)
