"""Unit tests of the behavior layer on hand-made observations (no simulator).

Covers the robot-side state (fix filtering, dead reckoning, broadcast
schedule, bad input counters, clock), the operators N / C / C_g, the common
converter, the memory of Avoid-Everything-Else, the direction of every basic
behavior, the combination operators and the definition loader's errors.
"""

from __future__ import annotations

import dataclasses
import math
from importlib import resources
from pathlib import Path

import numpy as np
import pytest
import yaml

from nerd_herd_ros.behaviors import (
    BEHAVIORS,
    CONDITIONS,
    EVENTS,
    TASKS,
    BehaviorParams,
    DefinitionError,
    RobotState,
    compile_definition,
    global_centroid,
    load_definition,
    local_centroid,
    make_controller,
    nearest,
    neighborhood,
    shipped_names,
    to_command,
)
from nerd_herd_ros.behaviors.base import Context
from nerd_herd_ros.behaviors.clock import CircadianClock
from nerd_herd_ros.behaviors.conditions import evaluate
from nerd_herd_ros.behaviors.motion import GRIP_CLOSE, GRIP_RELEASE
from nerd_herd_ros.behaviors.operators import STATE_MOVING
from nerd_herd_ros.behaviors.params import ClockParams, MotionParams
from nerd_herd_ros.behaviors.wander import BACKUP, FREE, TURN, WAIT, AvoidEverythingElse, AvoidOtherAgents
from nerd_herd_ros.contract import Observation
from nerd_herd_ros.params import ConfigError, build, leaf_specs
from nerd_herd_ros.radio import PACKET_LEN, STATE_HAS_PUCK, decode, encode

REPO = Path(__file__).resolve().parent.parent


# -- helpers ------------------------------------------------------------------------------------------------
def observation(n: int, t: float = 0.0, pose: np.ndarray | None = None, new: bool | np.ndarray = True,
                ir: np.ndarray | None = None, bump: np.ndarray | None = None, tips: np.ndarray | None = None,
                beam: np.ndarray | None = None, ground: np.ndarray | None = None,
                holding: np.ndarray | None = None, heard: list[tuple[int, int, float, float, int]] | None = None
                ) -> Observation:
    """An observation of ``n`` robots; ``heard`` lists (receiver row, sender id, x, y, state) packets."""
    pose = np.zeros((n, 3)) if pose is None else np.asarray(pose, dtype=float).reshape(n, 3)
    heard = heard or []
    rx = np.array([h[0] for h in heard], dtype=np.int64)
    packets = (encode(np.array([h[1] for h in heard]), np.array([[h[2], h[3]] for h in heard]),
                      np.array([h[4] for h in heard])) if heard else np.zeros((0, PACKET_LEN), dtype=np.uint8))
    return Observation(
        t=t,
        ir=np.full((n, 2), np.inf) if ir is None else np.asarray(ir, dtype=float).reshape(n, 2),
        bump=np.zeros((n, 4), dtype=bool) if bump is None else np.asarray(bump, dtype=bool).reshape(n, 4),
        fork_tip=np.zeros((n, 2), dtype=bool) if tips is None else np.asarray(tips, dtype=bool).reshape(n, 2),
        beam=np.zeros((n, 2), dtype=bool) if beam is None else np.asarray(beam, dtype=bool).reshape(n, 2),
        ground=np.ones((n, 2), dtype=bool) if ground is None else np.asarray(ground, dtype=bool).reshape(n, 2),
        holding=np.zeros(n, dtype=bool) if holding is None else np.asarray(holding, dtype=bool).reshape(n),
        pose=pose,
        pose_t=np.full(n, t),
        pose_new=np.broadcast_to(np.asarray(new, dtype=bool), (n,)).copy(),
        rx_robot=rx,
        rx_packets=packets,
    )


def context(state: RobotState, params: BehaviorParams, seed: int = 0) -> Context:
    assert state.sensors is not None
    return Context(state=state, sensors=state.sensors, nb=state.neighbors, conditions=evaluate(state, params),
                   rng=np.random.default_rng(seed), v_last=np.zeros(state.n))


def fresh_state(n: int, params: BehaviorParams | None = None, ids: np.ndarray | None = None) -> RobotState:
    params = BehaviorParams() if params is None else params
    return RobotState(np.arange(n) if ids is None else ids, params, np.random.default_rng(1))


# -- parameters -------------------------------------------------------------------------------------------------
def test_every_parameter_is_documented_and_defaults_validate() -> None:
    specs = leaf_specs(BehaviorParams)
    assert len(specs) > 60
    for spec in specs:
        assert len(spec.description) > 10, spec.name
    build(BehaviorParams, {})


def test_parameter_errors_name_the_field() -> None:
    with pytest.raises(ConfigError, match=r"disperse\.delta"):
        build(BehaviorParams, {"disperse": {"delta": -1.0}})
    with pytest.raises(ConfigError, match=r"follow\.variant"):
        build(BehaviorParams, {"follow": {"variant": "telepathy"}})
    with pytest.raises(ConfigError, match=r"avoid\.delta_avod: unknown"):
        build(BehaviorParams, {"avoid": {"delta_avod": 0.3}})
    with pytest.raises(ConfigError, match="δ_disperse must exceed"):
        build(BehaviorParams, {"disperse": {"delta": 0.4}, "avoid": {"delta_avoid": 0.5}})
    with pytest.raises(ConfigError, match=r"home\.region"):
        build(BehaviorParams, {"home": {"region": [1.0, 1.0, 0.0, 2.0]}})
    with pytest.raises(ConfigError, match=r"home\.margin: .* leaves no at-home area"):
        build(BehaviorParams, {"home": {"region": [0.0, 0.0, 0.5, 2.0]}})  # the default margin 0.3 m
    with pytest.raises(ConfigError, match=r"home\.margin"):
        build(BehaviorParams, {"home": {"margin": 0.6}})  # half the default 1.2 m region
    assert build(BehaviorParams, {"home": {"margin": 0.59}}).home.margin == 0.59
    with pytest.raises(ConfigError, match=r"clock\.night_length: the thesis's nights are shorter"):
        build(BehaviorParams, {"clock": {"day_length": 30.0, "night_length": 30.0}})
    assert build(BehaviorParams, {"clock": {"night_length": 0.0}}).clock.night_length == 0.0  # no night


@pytest.mark.parametrize(("section", "name", "value"), [
    ("radio", "period", 0.0), ("avoid", "turn_rate", 0.0), ("motion", "max_speed", math.nan),
    ("motion", "control_period", 0.0), ("home", "margin", 1.0), ("wander", "speed", "fast"),
])
def test_parameters_changed_in_code_are_checked_by_make_controller(section: str, name: str, value: object) -> None:
    params = BehaviorParams()
    setattr(getattr(params, section), name, value)
    with pytest.raises(ConfigError) as err:
        make_controller("safe_wander", 2, params=params, rng=np.random.default_rng(0))
    assert str(err.value).startswith(f"{section}.{name}"), str(err.value)


# -- robot-side state -----------------------------------------------------------------------------------------
def test_fixes_nan_dropped_and_counted_jumps_gated_then_relocked() -> None:
    p = build(BehaviorParams, {"position": {"dead_reckoning": False, "position_gain": 1.0, "gate": 0.45,
                                            "gate_max_rejects": 2}})
    st = fresh_state(2, p)
    zero = np.zeros(2)
    st.update(observation(2, 0.0, pose=[[1.0, 1.0, 0.0], [np.nan, 2.0, 0.0]]), zero, zero)
    assert st.counters.nonfinite_fixes == 1
    np.testing.assert_allclose(st.xy[0], [1.0, 1.0])
    assert np.isnan(st.xy[1]).all() and not st.position_known[1]
    # A jump of 1 m is rejected twice, then accepted as a re-lock.
    for k, t in enumerate((1.0, 2.0, 3.0)):
        st.update(observation(2, t, pose=[[2.0, 1.0, 0.0], [2.0, 2.0, 0.0]]), zero, zero)
        if k < 2:
            np.testing.assert_allclose(st.xy[0], [1.0, 1.0])
    assert st.counters.gated_fixes == 2
    np.testing.assert_allclose(st.xy[0], [2.0, 1.0])
    np.testing.assert_allclose(st.xy[1], [2.0, 2.0])  # its first fix: taken whole


def test_dead_reckoning_between_fixes_and_position_timeout() -> None:
    p = build(BehaviorParams, {"position": {"timeout": 2.0}})
    st = fresh_state(1, p)
    st.update(observation(1, 0.0, pose=[[1.0, 1.0, 0.0]]), np.zeros(1), np.zeros(1))
    for k in range(10):
        st.update(observation(1, 0.1 * (k + 1), new=False), np.array([0.1]), np.zeros(1))
    np.testing.assert_allclose(st.xy[0], [1.1, 1.0], atol=1e-9)
    st.update(observation(1, 1.4, new=False), np.zeros(1), np.array([1.0]))
    assert st.heading[0] == pytest.approx(0.4)
    assert st.position_known[0]
    st.update(observation(1, 2.5, new=False), np.zeros(1), np.zeros(1))
    assert not st.position_known[0]  # 2.5 s without a fix


def test_bad_ir_and_clock_faults_counted() -> None:
    st = fresh_state(1)
    st.update(observation(1, 1.0, ir=[[np.nan, -0.1]]), np.zeros(1), np.zeros(1))
    assert st.counters.nonfinite_ir == 2
    assert np.isinf(st.sensors.ir).all()
    st.update(observation(1, 0.5), np.zeros(1), np.zeros(1))
    assert st.counters.clock_faults == 1
    assert st.t > 1.0


def test_backward_clock_jump_is_one_fault_and_the_state_time_runs_on() -> None:
    p = build(BehaviorParams, {"radio": {"neighbor_timeout": 2.0}})
    st = fresh_state(1, p)
    period = p.motion.control_period
    zero = np.zeros(1)
    for k in range(101):  # 0 .. 10 s
        st.update(observation(1, 0.1 * k, new=k % 10 == 0), zero, zero)
    assert st.counters.clock_faults == 0 and st.t == pytest.approx(10.0)
    # The source restarts at 2 s (a bag replay looping) and ticks on at the control period.
    ts = []
    for k in range(50):
        st.update(observation(1, 2.0 + 0.1 * k, new=k % 10 == 0), zero, zero)
        ts.append(st.t)
    assert st.counters.clock_faults == 1  # once for the jump, not on every tick until the source catches up
    assert ts[0] == pytest.approx(10.0 + period)
    np.testing.assert_allclose(np.diff(ts), 0.1, atol=1e-9)  # the state's time goes on without a step
    assert st.time_offset == pytest.approx(10.0 + period - 2.0)
    assert st.dt == pytest.approx(0.1)
    assert st.position_known[0] and st.fix_age[0] < 1.0 + 1e-9  # fixes after the jump keep the position known
    # A repeated stamp and a second jump are one fault each.
    st.update(observation(1, 2.0 + 0.1 * 49), zero, zero)
    assert st.counters.clock_faults == 2
    for k in range(5):
        st.update(observation(1, 0.1 * k), zero, zero)
    assert st.counters.clock_faults == 3
    # A non-finite time is a fault on each tick it occurs, and the source is then followed again.
    t_before = st.t
    st.update(observation(1, math.nan), zero, zero)
    st.update(observation(1, math.inf), zero, zero)
    assert st.counters.clock_faults == 5 and st.t == pytest.approx(t_before + 2 * period)
    st.update(observation(1, 0.7), zero, zero)
    assert st.counters.clock_faults == 5 and st.t == pytest.approx(t_before + 0.3)


@pytest.mark.parametrize("first", [math.nan, math.inf, -math.inf])
def test_non_finite_first_time_is_a_clock_fault_not_a_poisoned_clock(first: float) -> None:
    p = build(BehaviorParams, {"clock": {"day_length": 1.0, "night_length": 0.5, "phase_spread": 0.0}})
    st = fresh_state(1, p)
    st.update(observation(1, first), np.zeros(1), np.zeros(1))
    assert st.counters.clock_faults == 1
    assert math.isfinite(st.t) and math.isfinite(st.clock.t0)
    nights = []
    for k in range(1, 31):
        st.update(observation(1, 0.1 * k), np.zeros(1), np.zeros(1))
        nights.append(bool(st.night[0]))
    assert st.counters.clock_faults == 1
    assert st.t == pytest.approx(3.0)
    assert any(nights) and not all(nights)  # the clock runs: day and night alternate
    assert st.position_known[0]
    assert st.broadcast()[0].shape == (1,)


def test_neighbor_table_counts_corrupted_packets_and_forgets_stale() -> None:
    p = build(BehaviorParams, {"radio": {"neighbor_timeout": 2.0}})
    st = fresh_state(1, p)
    obs = observation(1, 0.0, pose=[[0.0, 0.0, 0.0]], heard=[(0, 5, 1.0, 0.0, 0), (0, 6, 0.0, 1.0, 0)])
    obs.rx_packets[1, 4] ^= 0x55  # garble the second packet
    st.update(obs, np.zeros(1), np.zeros(1))
    assert st.rejected_packets == 1 and st.accepted_packets == 1
    assert st.neighbors.ids.tolist() == [5]
    np.testing.assert_allclose(st.neighbors.dist[0], [1.0])
    st.update(observation(1, 3.0, new=False), np.zeros(1), np.zeros(1))
    st.update(observation(1, 3.1, pose=[[0.0, 0.0, 0.0]]), np.zeros(1), np.zeros(1))
    assert st.neighbors.ids.size == 0


def test_broadcast_once_per_period_staggered_with_state_byte() -> None:
    st = fresh_state(3)
    zero = np.zeros(3)
    times: list[list[float]] = [[], [], []]
    for k in range(100):
        t = 0.1 * k
        st.update(observation(3, t, pose=np.tile([1.0, 2.0, 0.0], (3, 1)), holding=[True, False, False]), zero,
                  zero)
        st.moving = np.array([False, True, False])
        tx, packets = st.broadcast()
        for i in np.flatnonzero(tx):
            times[i].append(t)
        if tx.any():
            dec = decode(packets[tx])
            assert dec.valid.all()
            np.testing.assert_allclose(dec.xy, [[1.0, 2.0]] * int(tx.sum()))
            for i, s in zip(np.flatnonzero(tx).tolist(), dec.state.tolist(), strict=True):
                assert bool(s & STATE_HAS_PUCK) == (i == 0)
                assert bool(s & STATE_MOVING) == (i == 1)
    for ts in times:
        assert len(ts) >= 9  # 10 s at 1 Hz
        assert np.all(np.abs(np.diff(ts) - 1.0) <= 0.1 + 1e-9)
    assert len({round(ts[0], 1) for ts in times}) > 1  # staggered


def test_no_broadcast_without_a_position() -> None:
    st = fresh_state(1)
    for k in range(20):
        st.update(observation(1, 0.1 * k, new=False), np.zeros(1), np.zeros(1))
        tx, _ = st.broadcast()
        assert not tx.any()
    assert st.counters.untransmitted >= 1


def test_circadian_clock_days_nights_and_transitions() -> None:
    clock = CircadianClock(2, ClockParams(day_length=10.0, night_length=5.0, start_phase=0.0, phase_spread=0.0),
                           np.random.default_rng(0))
    night, asleep, woke = [], [], []
    for k in range(31):
        clock.update(100.0 + k)
        night.append(bool(clock.night[0]))
        asleep.append(bool(clock.fell_asleep[0]))
        woke.append(bool(clock.woke_up[0]))
    assert night[:10] == [False] * 10 and night[10:15] == [True] * 5 and night[15:25] == [False] * 10
    assert [k for k, a in enumerate(asleep) if a] == [10, 25]
    assert [k for k, w in enumerate(woke) if w] == [15, 30]


# -- operators -------------------------------------------------------------------------------------------------
def _state_with_neighbors() -> RobotState:
    st = fresh_state(2, ids=np.array([0, 1]))
    heard = [(0, 7, 1.0, 0.0, 0), (0, 8, 0.0, 2.0, STATE_HAS_PUCK), (0, 9, 4.0, 4.0, 0), (1, 7, 1.0, 0.0, 0)]
    st.update(observation(2, 0.0, pose=[[0.0, 0.0, 0.0], [np.nan, np.nan, 0.0]], heard=heard), np.zeros(2),
              np.zeros(2))
    return st


def test_neighborhood_centroids_and_nearest() -> None:
    st = _state_with_neighbors()
    nb = st.neighbors
    assert nb.ids.tolist() == [7, 8, 9]
    assert neighborhood(nb, 2.0)[0].tolist() == [True, True, False]
    assert not neighborhood(nb, 100.0)[1].any()  # row 1 has no own position
    c, count = local_centroid(nb, 2.5)
    np.testing.assert_allclose(c[0], [0.5, 1.0])
    assert count.tolist() == [2, 0] and np.isnan(c[1]).all()
    cg = global_centroid(st.xy, st.position_known, nb)
    np.testing.assert_allclose(cg[0], [(1 + 0 + 4 + 0) / 4, (0 + 2 + 4 + 0) / 4])
    idx, dist = nearest(nb, 2, 3.0)
    assert idx[0].tolist() == [0, 1] and dist[0].tolist() == [1.0, 2.0]
    assert idx[1].tolist() == [-1, -1]
    kin = nb.kin(np.array([False, False]))
    assert kin[0].tolist() == [True, False, True]


# -- converter -------------------------------------------------------------------------------------------------
def test_converter_turns_toward_and_slows_for_large_errors() -> None:
    m = MotionParams()
    vec = np.array([[0.1, 0.0], [0.0, 0.1], [-0.1, 0.0], [0.0, 0.0], [np.nan, 0.0]])
    v, w = to_command(vec, np.zeros(5), m)
    assert v[0] == pytest.approx(0.1) and w[0] == 0.0
    assert v[1] == pytest.approx(0.0, abs=1e-9) and w[1] == pytest.approx(m.max_turn_rate)
    assert v[2] == 0.0 and abs(w[2]) == pytest.approx(m.max_turn_rate)
    assert v[3] == 0.0 and w[3] == 0.0 and v[4] == 0.0 and w[4] == 0.0
    v, w = to_command(np.array([[0.1, 0.03]]), np.zeros(1), m)
    assert v[0] == pytest.approx(0.1) and 0 < w[0] < m.max_turn_rate  # forward speed: the vector's projection


# -- Avoid-Everything-Else memory -------------------------------------------------------------------------------
def _step_aee(aee: AvoidEverythingElse, st: RobotState, p: BehaviorParams, t: float, ir: list[float],
              rng_seed: int = 0):
    st.update(observation(1, t, new=False, ir=[ir]), np.zeros(1), np.zeros(1))
    return aee.step(context(st, p, rng_seed), np.ones(1, dtype=bool))


def test_avoid_everything_else_turns_away_then_backs_up_after_three_identical_turns() -> None:
    p = BehaviorParams()
    st = fresh_state(1, p)
    aee = AvoidEverythingElse(1, p)
    t = 0.0
    out = _step_aee(aee, st, p, t, [np.inf, 0.1])  # obstacle on the right only
    assert out.direct[0] and out.w[0] > 0 and aee.mode[0] == TURN  # turn left
    most = 0
    while aee.mode[0] != BACKUP and t < 20.0:
        most = max(most, int(aee.streak_count[0]))
        assert out.w[0] > 0
        t += 0.1
        out = _step_aee(aee, st, p, t, [np.inf, 0.1])
    assert aee.mode[0] == BACKUP and most == p.avoid.streak  # three turns, then back up
    assert out.v[0] < 0 and out.w[0] == 0.0
    # After backing up it turns the same way, then is free again once nothing is sensed.
    while aee.mode[0] == BACKUP:
        t += 0.1
        out = _step_aee(aee, st, p, t, [np.inf, np.inf])
    assert aee.mode[0] == TURN and out.w[0] > 0
    while aee.mode[0] != FREE:
        t += 0.1
        out = _step_aee(aee, st, p, t, [np.inf, np.inf])
    assert not out.active[0]


def test_avoid_everything_else_waits_then_random_backup_when_blocked_on_both_sides() -> None:
    p = BehaviorParams()
    st = fresh_state(1, p)
    aee = AvoidEverythingElse(1, p)
    t, waited = 0.0, 0
    out = _step_aee(aee, st, p, t, [0.1, 0.1])
    while aee.mode[0] == WAIT:
        assert out.direct[0] and out.v[0] == 0.0 and out.w[0] == 0.0
        waited += 1
        t += 0.1
        out = _step_aee(aee, st, p, t, [0.1, 0.1])
    assert aee.mode[0] == BACKUP and out.v[0] < 0
    assert waited * 0.1 == pytest.approx(p.avoid.wait_time, abs=0.15)
    assert p.avoid.random_turn_min <= aee.after[0] <= p.avoid.random_turn_max
    while aee.mode[0] == BACKUP:
        t += 0.1
        out = _step_aee(aee, st, p, t, [0.1, 0.1])
    assert aee.mode[0] == TURN and abs(out.w[0]) == p.avoid.turn_rate  # then the random turn


def test_avoid_other_agents_turns_away_from_the_nearest_agent() -> None:
    p = BehaviorParams()
    st = fresh_state(2, p)
    heard = [(0, 5, 0.3, 0.2, 0), (1, 5, 0.3, 0.2, 0)]
    st.update(observation(2, 0.0, pose=[[0.0, 0.0, 0.0], [0.0, 0.4, 0.0]], heard=heard), np.zeros(2), np.zeros(2))
    out = AvoidOtherAgents(2, p).step(context(st, p), np.ones(2, dtype=bool))
    assert out.active.all()
    v, w = to_command(out.vec, st.heading, p.motion)
    assert w[0] < 0  # agent ahead-left: turn right
    assert w[1] > 0  # agent ahead-right: turn left


# -- basic behaviors' directions ---------------------------------------------------------------------------------
@pytest.mark.parametrize("variant", ["centroid", "neighbor", "potential"])
def test_dispersion_moves_away_and_is_silent_when_dispersed(variant: str) -> None:
    p = build(BehaviorParams, {"disperse": {"variant": variant}})
    st = fresh_state(2, p)
    heard = [(0, 5, 0.4, 0.1, 0), (0, 6, 0.4, -0.1, 0), (1, 5, 0.4, 0.1, 0)]
    st.update(observation(2, 0.0, pose=[[0.0, 0.0, 0.0], [-3.0, 0.0, 0.0]], heard=heard), np.zeros(2), np.zeros(2))
    out = BEHAVIORS["dispersion"](2, p).step(context(st, p), np.ones(2, dtype=bool))
    assert out.active.tolist() == [True, False]
    assert out.vec[0, 0] < 0 and abs(out.vec[0, 1]) < 1e-6
    assert np.hypot(*out.vec[0]) == pytest.approx(p.disperse.speed)


@pytest.mark.parametrize("variant", ["centroid", "two_nearest", "potential"])
def test_aggregation_moves_toward_and_stops_near(variant: str) -> None:
    p = build(BehaviorParams, {"aggregate": {"variant": variant}})
    st = fresh_state(2, p)
    heard = [(0, 5, 3.0, 1.0, 0), (0, 6, 3.0, -1.0, 0), (1, 5, 3.0, 1.0, 0)]
    st.update(observation(2, 0.0, pose=[[0.0, 0.0, 0.0], [2.7, 1.2, 0.0]], heard=heard), np.zeros(2), np.zeros(2))
    out = BEHAVIORS["aggregation"](2, p).step(context(st, p), np.ones(2, dtype=bool))
    assert out.active.all()
    assert out.vec[0, 0] > 0 and abs(out.vec[0, 1]) < 1e-6
    assert np.allclose(out.vec[1], 0.0)  # nearest within δ_aggregate: stop


def test_hierarchical_variant_waits_for_a_moving_higher_id() -> None:
    p = build(BehaviorParams, {"disperse": {"hierarchical": True, "hierarchy_radius": 1.0}})
    st = fresh_state(2, p, ids=np.array([3, 10]))
    heard = [(0, 10, 0.3, 0.0, STATE_MOVING), (1, 3, 0.0, 0.0, STATE_MOVING)]
    st.update(observation(2, 0.0, pose=[[0.0, 0.0, 0.0], [0.3, 0.0, 0.0]], heard=heard), np.zeros(2), np.zeros(2))
    out = BEHAVIORS["dispersion"](2, p).step(context(st, p), np.ones(2, dtype=bool))
    assert np.allclose(out.vec[0], 0.0)  # id 3 waits for id 10
    assert np.hypot(*out.vec[1]) == pytest.approx(p.disperse.speed)  # id 10 moves


def test_homing_points_home_and_stops_there() -> None:
    p = build(BehaviorParams, {"homing": {"settle_speed": 0.0}})
    st = fresh_state(2, p)
    st.update(observation(2, 0.0, pose=[[3.0, 0.6, 0.0], [0.6, 0.6, 0.0]]), np.zeros(2), np.zeros(2))
    out = BEHAVIORS["homing"](2, p).step(context(st, p), np.ones(2, dtype=bool))
    assert out.vec[0, 0] < 0 and abs(out.vec[0, 1]) < 1e-9
    assert np.allclose(out.vec[1], 0.0)


def test_following_ir_tropotaxis_turns_toward_the_seen_side() -> None:
    p = build(BehaviorParams, {"follow": {"variant": "ir"}})
    st = fresh_state(3, p)
    st.update(observation(3, 0.0, pose=np.zeros((3, 3)), ir=[[0.25, np.inf], [np.inf, 0.25], [0.28, 0.28]]),
              np.zeros(3), np.zeros(3))
    out = BEHAVIORS["following"](3, p).step(context(st, p), np.ones(3, dtype=bool))
    _, w = to_command(out.vec, st.heading, p.motion)
    assert w[0] > 0 and w[1] < 0 and w[2] == pytest.approx(0.0)


# -- conditions ------------------------------------------------------------------------------------------------
def test_condition_predicates_from_sensors_and_radio() -> None:
    p = BehaviorParams()
    st = fresh_state(3, p)
    heard = [(1, 9, 3.7, 3.0, 0), (1, 10, 2.4, 3.1, 0), (2, 9, 0.7, 0.6, STATE_HAS_PUCK)]
    st.update(observation(3, 0.0, pose=[[0.6, 0.6, 0.0], [3.0, 3.0, 0.0], [0.1, 0.6, 0.0]], heard=heard,
                          beam=[[False, True], [True, False], [False, False]], holding=[True, False, False],
                          ground=[[True, True], [True, False], [True, True]], ir=[[0.1, np.inf], [np.inf] * 2,
                                                                                  [np.inf] * 2]),
              np.zeros(3), np.zeros(3))
    c = evaluate(st, p)
    assert set(c) == set(CONDITIONS)
    assert c["at-home?"].tolist() == [True, False, False]  # row 2 is within the margin of the edge
    assert c["have-puck?"].tolist() == [True, False, False]
    assert c["sense-puck?"].tolist() == [False, True, False]
    assert c["crowded?"].tolist() == [False, True, False]
    assert c["behind-kin?"].tolist() == [False, True, False]  # row 2's neighbour carries a puck: not kin
    assert c["near-intruder?"].tolist() == [False, True, True]
    assert c["ground-lost?"].tolist() == [False, True, False]
    assert c["obstacle-near?"].tolist() == [True, False, False]
    assert c["alone?"].tolist() == [True, False, False]


# -- combination operators and definitions ---------------------------------------------------------------------
def test_shipped_definitions_load_and_cover_every_task() -> None:
    names = shipped_names()
    assert set(TASKS.values()) <= set(names)
    for name in names:
        d = load_definition(name)
        assert d.nodes[-1].name == d.root
        assert d.description


def test_top_level_config_copies_are_identical_to_package_data() -> None:
    pkg = resources.files("nerd_herd_ros") / "config" / "behaviors"
    shipped = sorted(p.name for p in pkg.iterdir() if p.name.endswith(".yaml"))
    top = sorted(p.name for p in (REPO / "config" / "behaviors").glob("*.yaml"))
    assert shipped == top and shipped
    for name in shipped:
        assert (pkg / name).read_bytes() == (REPO / "config" / "behaviors" / name).read_bytes(), name


def _compile(nodes: dict, root: str = "top", params: BehaviorParams | None = None):
    return compile_definition({"name": "t", "root": root, "nodes": nodes}, params or BehaviorParams(), "t.yaml")


@pytest.mark.parametrize(
    ("nodes", "message"),
    [
        ({"top": {"switch": {"conditions": ["at-home?"], "table": [[0, "homing"]]}}}, "no row for at-home\\?=1"),
        ({"top": {"switch": {"conditions": ["at-home?"], "table": [[0, "homing"], ["*", "resting"]]}}},
         "overlaps row 0"),
        ({"top": {"switch": {"conditions": ["hungry?"], "table": [["*", "homing"]]}}}, "unknown condition"),
        ({"top": {"sum": [{"node": "a"}]}, "a": {"sum": [{"node": "top"}]}}, "cycle"),
        ({"top": {"sum": [{"node": "nowhere"}]}}, "unknown node 'nowhere'"),
        ({"top": {"behavior": "homing", "params": {"disperse": {"delta": 1.0}}}}, "does not read this section"),
        ({"top": {"behavior": "dispersion", "params": {"disperse": {"delta": -1.0}}}},
         r"nodes\.top\.params\.disperse\.delta"),
        ({"top": {"sum": [{"node": "homing", "weight": "$flock.nope"}]}}, "does not name a behavior parameter"),
        ({"top": {"sum": [{"node": "homing", "weight": -1}]}}, "finite number >= 0"),
        ({"top": {"behavior": "homing"}, "spare": {"behavior": "resting"}}, "not reachable"),
        ({"top": {"behavior": "teleport"}}, "unknown behavior"),
        ({"top": {"external": ["homing", "homing"]}}, "appears twice"),
        ({"top": {"compound": "nope"}}, r"nodes\.top\.compound: nope: no such definition"),
        ({"top": {"switch": {"conditions": ["at-home?"], "table": [[2, "homing"], [1, "homing"]]}}},
         "must be 0, 1 or"),
    ],
)
def test_definition_errors_are_clear(nodes: dict, message: str) -> None:
    with pytest.raises(DefinitionError, match=message):
        _compile(nodes)


_TWO_SUMMED = "name: t\nroot: top\nnodes:\n  top:\n    sum:\n      - {node: homing, weight: WEIGHT}\n" \
    "      - {node: resting, weight: 1}\n"


@pytest.mark.parametrize(("text", "message"), [
    (_TWO_SUMMED.replace("WEIGHT", "1") + "root: homing\n", r"line 8, column 1: not valid YAML \(found the key "
     r"'root' twice \(first on line 2\)"),  # was: the second root, silently
    (_TWO_SUMMED.replace("WEIGHT", "[1,"), r"t\.yaml: line \d+, column \d+: not valid YAML \([^\n]*\)$"),
])
def test_a_definition_file_is_read_as_a_parameter_file_is(tmp_path: Path, text: str, message: str) -> None:
    """A definition file was read by plain yaml.safe_load: a key given twice kept the last silently, and a
    syntax error was several lines long."""
    path = tmp_path / "t.yaml"
    path.write_text(text)
    with pytest.raises(DefinitionError, match=message):
        load_definition(str(path), BehaviorParams())


def test_exponent_notation_in_a_definition_file_is_a_number(tmp_path: Path) -> None:
    """yaml.safe_load read 5e-1 as the string '5e-1' (YAML 1.1): 'expected a finite number'."""
    path = tmp_path / "t.yaml"
    path.write_text(_TWO_SUMMED.replace("WEIGHT", "5e-1"))
    top = load_definition(str(path), BehaviorParams()).node("top")
    assert top.weights[top.children.index("homing")] == 0.5


def test_references_resolve_to_behavior_parameters() -> None:
    p = build(BehaviorParams, {"flock": {"w_home": 0.25, "delta_aggregate": 0.8}})
    d = load_definition("flock", p)
    flock = d.node("flock")
    assert flock.weights[flock.children.index("homing")] == 0.25
    assert d.node("flock_aggregation").params.aggregate.delta == 0.8
    herd = load_definition("herd", p)
    assert herd.node("flocking/flock_aggregation").params.aggregate.delta == 0.8


def test_direct_sum_weights_vectors_and_direct_commands_override() -> None:
    nodes = {"top": {"sum": [{"node": "homing", "weight": 0.5}, {"node": "avoid_drops", "weight": 1.0}]}}
    d = _compile(nodes)
    p = BehaviorParams()
    from nerd_herd_ros.behaviors.controller import Controller

    ctl = Controller("t", d, np.arange(2), p, np.random.default_rng(0))
    obs = observation(2, 0.0, pose=[[3.0, 0.6, np.pi], [3.0, 0.6, np.pi]], ground=[[True, True], [False, True]])
    cmd = ctl.step(obs)
    out = ctl.output
    np.testing.assert_allclose(out.vec[0], [-0.5 * p.homing.speed, 0.0], atol=1e-9)
    assert cmd.v[0] > 0
    assert out.direct[1] and cmd.v[1] == 0.0 and cmd.w[1] == 0.0
    assert ctl.active_behavior == ["top", "avoid_drops"]


def test_switch_selects_by_conditions_override_and_hold() -> None:
    nodes = {"top": {"switch": {"conditions": ["have-puck?"], "override": ["avoid_everything_else"],
                                "table": [[0, "homing"], [1, "drop_puck"]]}}}
    ctl = make_controller("t", 3, rng=np.random.default_rng(0), definition=_write(nodes))
    obs = observation(3, 0.0, pose=[[3.0, 3.0, 0.0]] * 3, holding=[False, True, False],
                      ir=[[np.inf] * 2, [np.inf] * 2, [np.inf, 0.1]])
    cmd = ctl.step(obs)
    assert ctl.active_behavior == ["homing", "drop_puck", "avoid_everything_else"]
    assert not cmd.grip[1]  # drop-puck releases
    # The puck is gone, but drop-puck holds the selection while it backs off.
    obs = observation(3, 0.1, new=False, holding=[False, False, False])
    cmd = ctl.step(obs)
    assert ctl.active_behavior[1] == "drop_puck" and cmd.v[1] < 0
    assert ctl.events[1, EVENTS.index("dropped-puck-away-from-home")]


def test_external_choice_for_the_learned_task() -> None:
    ctl = make_controller("learned", 4, rng=np.random.default_rng(0))
    ctl.select(np.array([0, 1, 2, 3]))
    obs = observation(4, 0.0, pose=[[3.0, 3.0, 0.0], [3.0, 3.0, 0.0], [3.0, 3.0, 0.0], [3.0, 3.0, 0.0]],
                      heard=[(2, 9, 3.3, 3.0, 0)])
    cmd = ctl.step(obs)
    assert ctl.active_behavior == ["safe_wandering", "homing", "dispersion", "resting"]
    assert cmd.v[3] == 0.0 and cmd.w[3] == 0.0
    with pytest.raises(ValueError, match="0..3"):
        ctl.select(np.array([0, 1, 2, 4]))
    with pytest.raises(ValueError, match="only 'learned'"):
        make_controller("home", 1, rng=np.random.default_rng(0)).select(np.zeros(1, dtype=int))


@pytest.mark.parametrize(
    ("x", "grasps"),
    [
        (0.1, False),  # the outer ring of home (inside the region, outside at-home?'s margin)
        (0.25, False),
        (0.6, False),  # at home proper
        (1.3, True),  # just outside the home region [0, 1.2]^2
        (3.0, True),
    ],
)
def test_learned_task_never_grasps_a_puck_inside_the_home_region(x: float, grasps: bool) -> None:
    p = build(BehaviorParams, {"position": {"gate": 0.0, "position_gain": 1.0}})
    assert p.home.margin > 0.25  # the ring cases lie outside at-home?
    ctl = make_controller("learned", 1, params=p, rng=np.random.default_rng(0))
    ctl.select(np.array([3]))  # resting: only the reflexes act
    cmd = ctl.step(observation(1, 0.0, pose=[[x, 0.6, 0.0]], beam=[[True, True]]))
    assert ctl.conditions[0, CONDITIONS.index("at-home?")] == (x == 0.6)
    assert bool(cmd.grip[0]) is grasps
    assert ctl.active_behavior == (["pickup_puck"] if grasps else ["resting"])


def test_learned_reflexes_grasp_away_and_drop_at_home_with_events() -> None:
    p = build(BehaviorParams, {"position": {"gate": 0.0, "position_gain": 1.0}})  # let the test teleport
    ctl = make_controller("learned", 2, params=p, rng=np.random.default_rng(0))
    ctl.select(np.array([3, 3]))  # resting: only the reflexes move anything
    obs = observation(2, 0.0, pose=[[3.0, 3.0, 0.0], [0.6, 0.6, 0.0]], beam=[[True, True], [True, True]])
    cmd = ctl.step(obs)
    assert ctl.active_behavior == ["pickup_puck", "resting"]  # no pickup at home
    assert cmd.grip.tolist() == [True, False]
    obs = observation(2, 0.1, new=False, holding=[True, False], beam=[[False, True], [True, True]])
    ctl.step(obs)
    assert ctl.events[0, EVENTS.index("grasped-puck")] and not ctl.events[1].any()
    # Carry it home: a new fix at home triggers the drop reflex.
    obs = observation(2, 0.2, pose=[[0.6, 0.6, 0.0], [0.6, 0.6, 0.0]], new=[True, False], holding=[True, False],
                      beam=[[False, True], [True, True]])
    cmd = ctl.step(obs)
    assert ctl.active_behavior[0] == "drop_puck" and not cmd.grip[0]
    obs = observation(2, 0.3, new=False, holding=[False, False], beam=[[True, True], [True, True]])
    ctl.step(obs)
    assert ctl.events[0, EVENTS.index("dropped-puck-at-home")]
    assert ctl.home_distance[0] == pytest.approx(0.0, abs=0.05)


def _write(nodes: dict) -> str:
    import tempfile

    fh = tempfile.NamedTemporaryFile("w", suffix=".yaml", delete=False)
    yaml.safe_dump({"name": "t", "root": "top", "nodes": nodes}, fh)
    fh.close()
    return fh.name


# -- Table 5.1 ----------------------------------------------------------------------------------------------------
#: Table 5.1 of the thesis, row by row: at-home?, have-puck?, crowded?, behind-kin?, sense-puck? -> behavior.
TABLE_5_1 = """
0 0 0 0 0 safe_wandering
0 0 0 1 0 following
0 0 1 0 0 dispersion
0 0 1 1 0 dispersion
0 1 0 0 0 homing
0 1 0 1 0 following
0 1 1 0 0 dispersion
0 1 1 1 0 dispersion
1 0 0 0 0 safe_wandering
1 0 0 1 0 following
1 0 1 0 0 dispersion
1 0 1 1 0 dispersion
1 1 0 0 0 drop_puck
1 1 0 1 0 drop_puck
1 1 1 0 0 drop_puck
1 1 1 1 0 drop_puck
0 0 0 0 1 pickup_puck
0 0 0 1 1 pickup_puck
0 0 1 0 1 pickup_puck
0 0 1 1 1 pickup_puck
0 1 0 0 1 homing
0 1 0 1 1 following
0 1 1 0 1 dispersion
0 1 1 1 1 dispersion
1 0 0 0 1 safe_wandering
1 0 0 1 1 following
1 0 1 0 1 dispersion
1 0 1 1 1 dispersion
1 1 0 0 1 drop_puck
1 1 0 1 1 drop_puck
1 1 1 0 1 drop_puck
1 1 1 1 1 drop_puck
"""
ROWS = [tuple(line.split()) for line in TABLE_5_1.strip().splitlines()]


def test_table_5_1_is_the_shipped_switch_table() -> None:
    assert len(ROWS) == 32 and len({r[:5] for r in ROWS}) == 32
    spec = load_definition("forage").node("foraging")
    assert spec.conditions == ["at-home?", "have-puck?", "crowded?", "behind-kin?", "sense-puck?"]
    assert spec.overrides == ["avoidance"]
    for row in ROWS:
        code = int("".join(row[:5]), 2)
        assert spec.options[spec.table[code]] == row[5], row


@pytest.mark.parametrize("row", ROWS, ids=["".join(r[:5]) for r in ROWS])
def test_table_5_1_row_end_to_end(row: tuple[str, ...]) -> None:
    """Build the sensed situation of one row, run one tick of the forage controller, check the behavior."""
    home, puck, crowded, behind, sense = (v == "1" for v in row[:5])
    x, y = (0.6, 0.6) if home else (3.0, 3.0)
    state = STATE_HAS_PUCK if puck else 0  # kin share the puck state
    heard = []
    if crowded:  # two robots behind, inside crowded_radius and outside δ_avoid
        heard += [(0, 1, x - 0.65, y + 0.2, state), (0, 2, x - 0.65, y - 0.2, state)]
    if behind:  # a kin robot straight ahead within behind_kin_range
        heard += [(0, 3, x + 0.8, y, state)]
    beam = [[sense, puck]]
    p = build(BehaviorParams, {"forage": {"initial_dispersion": 0.0}})
    ctl = make_controller("forage", 1, robot_ids=[0], params=p, rng=np.random.default_rng(0))
    cmd = ctl.step(observation(1, 0.0, pose=[[x, y, 0.0]], heard=heard, beam=beam, holding=[puck]))
    values = ctl.condition_values
    got = tuple(bool(values[c][0]) for c in ("at-home?", "have-puck?", "crowded?", "behind-kin?", "sense-puck?"))
    assert got == (home, puck, crowded, behind, sense)
    assert ctl.active_behavior == [row[5]]
    if row[5] == "drop_puck":
        assert not cmd.grip[0]
    if row[5] == "pickup_puck":
        assert ctl.output.grip[0] in (GRIP_CLOSE, -1) and cmd.v[0] > 0
    if puck and row[5] != "drop_puck":
        assert cmd.grip[0]  # keeps holding it
    assert ctl.output.grip[0] != GRIP_RELEASE or row[5] == "drop_puck"


def test_make_controller_validates_its_arguments() -> None:
    with pytest.raises(ValueError, match="rng"):
        make_controller("home", 1)
    with pytest.raises(ValueError, match="unknown task"):
        make_controller("juggle", 1, rng=np.random.default_rng(0))
    with pytest.raises(ValueError, match="robot ids"):
        make_controller("home", 2, robot_ids=[1], rng=np.random.default_rng(0))
    with pytest.raises(ConfigError, match="homing.speed"):
        make_controller("home", 1, params={"homing": {"speed": -1}}, rng=np.random.default_rng(0))
    ctl = make_controller("home", 1, params={"homing": {"speed": 0.1}}, rng=np.random.default_rng(0))
    assert ctl.params.homing.speed == 0.1
    assert dataclasses.is_dataclass(ctl.params)
    assert math.isnan(ctl.home_distance[0])


def test_event_and_behavior_order_match_the_learning_space() -> None:
    space = pytest.importorskip("nerd_herd_ros.learning.space")
    from nerd_herd_ros.behaviors import LEARNED_BEHAVIORS

    assert EVENTS == space.EVENTS
    assert LEARNED_BEHAVIORS == space.BEHAVIORS
    chosen = load_definition("learned").node("chosen")
    assert [name.replace("_", "-") for name in chosen.options] == list(space.BEHAVIORS)


def test_malformed_radio_deliveries_are_dropped_and_counted() -> None:
    st = fresh_state(1)
    obs = observation(1, 0.0, pose=[[0.0, 0.0, 0.0]], heard=[(0, 5, 1.0, 0.0, 0), (0, 6, 0.0, 1.0, 0)])
    obs.rx_robot = np.array([0, 3])  # the second names a receiver this controller does not run
    st.update(obs, np.zeros(1), np.zeros(1))
    assert st.counters.malformed_rx == 1 and st.neighbors.ids.tolist() == [5]
    obs = observation(1, 0.1, new=False)
    obs.rx_robot, obs.rx_packets = np.array([0]), np.zeros((1, 4), dtype=np.uint8)
    st.update(obs, np.zeros(1), np.zeros(1))
    assert st.counters.malformed_rx == 2


def test_night_time_condition_and_clock_events_per_robot() -> None:
    p = build(BehaviorParams, {"clock": {"day_length": 1.0, "night_length": 0.5}})
    ctl = make_controller("learned", 2, params=p, rng=np.random.default_rng(0))
    ctl.select(np.array([3, 3]))
    night, asleep, woke_home, woke_away = [], [], [], []
    for k in range(16):
        ctl.step(observation(2, 0.1 * k, pose=[[0.6, 0.6, 0.0], [3.0, 3.0, 0.0]], new=k == 0))
        night.append(bool(ctl.condition_values["night-time?"][0]))
        asleep.append(bool(ctl.events[0, EVENTS.index("fell-asleep")]))
        woke_home.append(bool(ctl.events[0, EVENTS.index("woke-up-at-home")]))
        woke_away.append(bool(ctl.events[1, EVENTS.index("woke-up-away-from-home")]))
    assert night == [False] * 10 + [True] * 5 + [False]
    assert asleep.index(True) == 10 and sum(asleep) == 1
    assert woke_home.index(True) == 15 and woke_away.index(True) == 15


@pytest.mark.parametrize(
    ("hysteresis", "expected"),
    [(0.0, [False, True, False, False]), (0.2, [False, True, True, False])],
)
def test_near_intruder_hysteresis(hysteresis: float, expected: list[bool]) -> None:
    """On at intruder_radius (0.9 m), off only beyond intruder_radius + intruder_hysteresis."""
    p = build(BehaviorParams, {"conditions": {"intruder_radius": 0.9, "intruder_hysteresis": hysteresis}})
    st = fresh_state(1, p)
    near = None
    seen = []
    for k, d in enumerate([1.0, 0.85, 1.0, 1.15]):
        st.update(observation(1, float(k), pose=[[1.0, 1.0, 0.0]], heard=[(0, 9, 1.0 + d, 1.0, 0)]),
                  np.zeros(1), np.zeros(1))
        c = evaluate(st, p, near)
        near = c["near-intruder?"]
        seen.append(bool(near[0]))
    assert seen == expected


def test_controller_carries_the_near_intruder_hysteresis_between_ticks() -> None:
    p = build(BehaviorParams, {"conditions": {"intruder_radius": 0.9, "intruder_hysteresis": 0.2}})
    ctl = make_controller("learned", 1, params=p, rng=np.random.default_rng(0))
    seen = []
    for k, d in enumerate([1.0, 0.85, 1.0, 1.15]):
        ctl.step(observation(1, 0.1 * k, pose=[[1.0, 1.0, 0.0]], heard=[(0, 9, 1.0 + d, 1.0, 0)]))
        seen.append(bool(ctl.condition_values["near-intruder?"][0]))
    assert seen == [False, True, True, False]


def test_drop_is_judged_where_the_release_was_commanded() -> None:
    # The drop reflex opens the gripper on a tick the robot believes it is at home; the drop is seen one tick
    # later (the puck is gone).  A noisy fix on that tick that moves the estimate out of the at-home area must
    # not turn the reflex's drop at home into dropped-puck-away-from-home.
    ctl = make_controller("learned", 1, rng=np.random.default_rng(0))
    ctl.select(np.array([3]))  # resting: the robot does not move by itself
    cmd = ctl.step(observation(1, 0.0, pose=[[0.85, 0.6, 0.0]], holding=[True]))
    assert ctl.conditions[0, CONDITIONS.index("at-home?")]
    assert ctl.active_behavior == ["drop_puck"] and not cmd.grip[0]
    ctl.step(observation(1, 0.1, pose=[[1.0, 0.6, 0.0]], holding=[False]))
    assert not ctl.conditions[0, CONDITIONS.index("at-home?")]  # the new fix puts it outside the at-home area
    assert ctl.events[0, EVENTS.index("dropped-puck-at-home")]
    assert not ctl.events[0, EVENTS.index("dropped-puck-away-from-home")]
