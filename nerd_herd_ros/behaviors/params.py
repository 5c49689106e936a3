"""Parameters of the behavior layer: every threshold, speed and timer, with its thesis meaning.

The thesis (sections 4.3-4.5, 5.1-5.2, 8.2) names the thresholds (δ_avoid,
δ_follow, δ_disperse, δ_aggregate, δ_flock, θ) but gives almost no magnitudes;
the defaults below are a reproducer's choice for 0.30 m robots moving at up
to 0.15 m/s with 0.30 m IRs and a 1 Hz radio, and each description says so
where the thesis is silent.

Distances between robots are centre to centre (the thesis's ``d_ij``),
except IR thresholds, which are ranges from the fork tip as the IR reports
them.  Every section is a dataclass so a compound-behavior YAML node can
override one section for one node (``params: {aggregate: {delta: 0.9}}``)
and :func:`nerd_herd_ros.params.build` validates it with the field's dotted
name in every error.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from nerd_herd_ros.params import ConfigError, param

_BIG = 1.0e6


@dataclass
class MotionParams:
    """The common converter from a desired velocity vector to (v, w) (non-holonomic base)."""

    max_speed: float = param(0.15, "Forward speed limit the controller commands, m/s (simulator limit 0.15).",
                             low=0.0, high=5.0)
    max_turn_rate: float = param(1.2, "Turn-rate limit the controller commands, rad/s.", low=0.0, high=20.0)
    turn_gain: float = param(
        2.0, "Proportional gain from heading error (rad) to turn rate (rad/s) when tracking a desired vector.",
        low=0.0, high=100.0,
    )
    min_speed: float = param(
        0.005, "Desired vectors shorter than this (m/s) mean 'stop' (no heading to track).", low=0.0, high=1.0
    )
    reverse_angle: float = param(
        math.pi / 2,
        "Heading errors beyond this (rad) are turned in place (no forward motion); below it forward speed is "
        "scaled by cos(error).",
        low=0.0, high=math.pi,
    )
    control_period: float = param(
        0.1, "Nominal control tick, s (used for the first tick and when the clock misbehaves).", low=1e-3, high=10.0
    )
    max_tick: float = param(
        1.0, "Longest time step the robot-side state integrates in one tick, s (clock jumps are clipped).",
        low=1e-3, high=60.0,
    )


@dataclass
class RadioParams:
    """Broadcasting own position and state, and remembering what was heard (sections 4.2.3, 8.1)."""

    period: float = param(1.0, "Seconds between a robot's broadcasts (thesis: 1 Hz).", low=0.05, high=600.0)
    stagger: bool = param(
        True, "Draw each robot's first broadcast uniformly within one period so robots do not transmit in lockstep."
    )
    neighbor_timeout: float = param(
        3.0,
        "A neighbour not heard for this long is forgotten, s (with a quarter of the packets lost and a tenth "
        "corrupted, three periods keep a neighbour in range known with about 96 percent probability).",
        low=0.0, high=3600.0,
    )
    max_robot_id: int = param(
        255, "Largest robot id the neighbour table stores (packets from larger ids are rejected).", low=0, high=65535
    )


@dataclass
class PositionParams:
    """The robot's own position estimate from radio fixes (section 4.2.3, Figure 4-9)."""

    dead_reckoning: bool = param(
        True,
        "Between fixes, advance the estimate with the robot's own commanded (v, w) (fixes arrive at 1 Hz; "
        "a robot moving 0.15 m/s would otherwise act on a position up to 0.15 m old).",
    )
    position_gain: float = param(
        0.7, "Fraction of a fix's position innovation taken into the estimate (1 = replace by the fix).",
        low=0.01, high=1.0,
    )
    heading_gain: float = param(
        0.5, "Fraction of a fix's heading innovation taken into the estimate (1 = replace).", low=0.01, high=1.0
    )
    gate: float = param(
        0.45,
        "Fixes farther than this from the estimate are rejected as position jumps (Figure 4-9), m; 0 disables.",
        low=0.0, high=_BIG,
    )
    gate_max_rejects: int = param(
        2, "After this many consecutive gated fixes the next one is accepted (re-lock after being pushed).",
        low=0, high=1000,
    )
    timeout: float = param(
        5.0, "Without an accepted fix for this long the position counts as unknown, s.", low=0.0, high=3600.0
    )


@dataclass
class ClockParams:
    """The internal circadian clock of section 8.2 (day-time, and shorter night-time)."""

    day_length: float = param(
        120.0, "Length of day-time, s (thesis: longer than night; magnitude ours, as in the learning experiment).",
        low=0.0, high=1e7,
    )
    night_length: float = param(30.0, "Length of night-time, s (shorter than the day; 0: no night).", low=0.0,
                                high=1e7)
    start_phase: float = param(0.0, "Seconds into the day-night cycle at which the clock starts.", low=0.0, high=1e7)
    phase_spread: float = param(
        0.0, "Each robot's clock is offset by a uniform draw from [0, spread) seconds (0: all in phase).",
        low=0.0, high=1e7,
    )


@dataclass
class HomeParams:
    """What robots know about home (sections 4.3, 4.4.5); must match the world they run in."""

    region: list[float] = param([0.0, 0.0, 1.2, 1.2], "Home region rectangle x0, y0, x1, y1, metres.",
                                length_multiple=4)
    point: list[float] = param(
        [], "p_home for homing, x, y in metres; empty: the centre of the home region.", length_multiple=2
    )
    margin: float = param(
        0.3,
        "at-home? holds when the position estimate is this far inside the home region, m.  Pucks are then "
        "dropped well inside home despite position noise, and a puck lying in the outer ring of home is picked "
        "up again and carried in rather than pushed out by robots leaving (foraging, 5 robots, 8 seeds: 7.6 "
        "pucks home in 270 s with 0.3 against 6.8 with 0.15).",
        low=0.0, high=100.0,
    )

    def validate(self, prefix: str) -> None:
        if len(self.region) != 4:
            raise ConfigError(f"{prefix}region: expected exactly one rectangle x0, y0, x1, y1")
        x0, y0, x1, y1 = self.region
        if not (x0 < x1 and y0 < y1):
            raise ConfigError(f"{prefix}region: need x0 < x1 and y0 < y1, got {self.region}")
        if 2 * self.margin >= min(x1 - x0, y1 - y0):
            raise ConfigError(f"{prefix}margin: {self.margin} m in from every edge of region {self.region} leaves "
                              "no at-home area (at-home? would never hold)")
        if len(self.point) not in (0, 2):
            raise ConfigError(f"{prefix}point: expected [] or [x, y], got {self.point}")


@dataclass
class ConditionParams:
    """Thresholds of the condition predicates (Table 5.1 and section 8.2)."""

    crowded_radius: float = param(
        0.75, "crowded?: count known robots within this distance, m (default: the dispersion threshold).",
        low=0.0, high=_BIG,
    )
    crowded_count: int = param(2, "crowded?: at least this many robots within crowded_radius.", low=1, high=100000)
    behind_kin_range: float = param(
        0.9, "behind-kin?: a kin robot ahead within this distance, m (δ_follow for the radio).", low=0.0, high=_BIG
    )
    behind_kin_angle: float = param(
        0.8, "behind-kin?: the kin's bearing from the robot's heading is within ±this, rad.", low=0.0, high=math.pi
    )
    intruder_radius: float = param(
        0.9, "near-intruder?: another robot (any puck state) within this distance, m (section 8.2).",
        low=0.0, high=_BIG,
    )
    intruder_hysteresis: float = param(
        0.0,
        "near-intruder? stays true until no robot is within intruder_radius + this, m: a 1 Hz radio position "
        "with centimetre noise otherwise toggles the predicate, and with it the learner's condition, every "
        "few tenths of a second while another robot hovers at the radius (0: no hysteresis).",
        low=0.0, high=_BIG,
    )


@dataclass
class AvoidParams:
    """Avoid-Other-Agents (Algorithm 4.1) and Avoid-Everything-Else (Algorithm 4.2)."""

    delta_avoid: float = param(
        0.5, "δ_avoid: another robot (radio) closer than this, centre to centre, is avoided, m.", low=0.0, high=_BIG
    )
    agents: str = param(
        "all",
        "Which radio neighbours Avoid-Other-Agents avoids: all, or non_kin (foraging: robots with the other puck "
        "state; kin are followed instead, section 5.1.2).",
        choices=("all", "non_kin"),
    )
    field_of_view: float = param(
        math.pi / 2,
        "Only agents within ±this bearing of the heading are avoided, rad (π: all around, the literal "
        "Algorithm 4.1; turning away from an agent behind does not prevent a collision).",
        low=0.0, high=math.pi,
    )
    agent_turn: float = param(
        0.6, "u: the incremental turning angle away from the nearest agent, rad (section 4.4.1).", low=0.0,
        high=math.pi,
    )
    agent_speed: float = param(0.06, "Speed while turning away from an agent, m/s.", low=0.0, high=5.0)
    ir_threshold: float = param(
        0.18, "An IR reading closer than this counts as an obstacle within δ_avoid, m from the fork tip.",
        low=0.0, high=10.0,
    )
    turn_angle: float = param(
        0.6, "u for obstacles: each avoidance turn turns this far away from the obstacle, rad.", low=0.0,
        high=2 * math.pi,
    )
    turn_rate: float = param(1.0, "Turn rate of avoidance turns and back-up turns, rad/s.", low=0.01, high=20.0)
    turn_speed: float = param(0.02, "Forward speed during an avoidance turn, m/s.", low=0.0, high=5.0)
    streak: int = param(
        3, "After this many consecutive identical turns, back up and turn (Algorithm 4.2: 3).", low=1, high=1000
    )
    streak_reset: float = param(
        3.0, "Consecutive turns: a streak is broken by this long free of obstacles, s.", low=0.0, high=1e6
    )
    backup_time: float = param(1.5, "Duration of backing up, s.", low=0.0, high=60.0)
    backup_speed: float = param(0.08, "Speed when backing up, m/s.", low=0.0, high=5.0)
    backup_turn_angle: float = param(
        1.6, "After backing up from a streak, turn this far (same direction), rad.", low=0.0, high=2 * math.pi
    )
    wait_time: float = param(
        2.0, "Obstacle on both sides: stop and wait this long before turning randomly and backing up, s.",
        low=0.0, high=600.0,
    )
    random_turn_min: float = param(
        1.2, "Turning randomly (after waiting in vain): the angle is uniform in [min, max], random sign, rad.",
        low=0.0, high=2 * math.pi,
    )
    random_turn_max: float = param(3.1, "Upper end of the random turn angle, rad.", low=0.0, high=2 * math.pi)


@dataclass
class WanderParams:
    """The default rule of safe-wandering (Algorithm 4.3): move forward, turn randomly now and then."""

    speed: float = param(0.10, "Wandering speed v_0, m/s.", low=0.0, high=5.0)
    d_forward: float = param(
        0.6, "d_forward: distance travelled between random heading changes, m (thesis: unspecified).", low=0.01,
        high=_BIG,
    )
    max_turn: float = param(
        math.pi / 2, "Random heading changes are uniform in ±this, rad.", low=0.0, high=math.pi
    )
    turn_tolerance: float = param(
        0.05, "A random turn is complete when the heading estimate is this close to its target, rad.", low=0.0,
        high=math.pi,
    )
    turn_timeout: float = param(
        1.0, "...or this long after it should have been completed at motion.max_turn_rate, s.", low=0.0, high=60.0
    )


@dataclass
class FollowParams:
    """Following (Algorithm 4.4, IR tropotaxis, and the steer-to-leader law, section 4.4.2)."""

    variant: str = param(
        "combined",
        "ir: Algorithm 4.4 on the two forward IRs; steer: v_0 toward the radio position of the leader; combined: "
        "IR when it sees the leader, else steer.",
        choices=("ir", "steer", "combined"),
    )
    delta_follow_ir: float = param(
        0.30, "d_follow for the IRs: something seen closer than this is followed, m from the fork tip.",
        low=0.0, high=10.0,
    )
    delta_follow: float = param(
        0.9, "d_follow for the radio: the leader is a kin robot ahead within this distance, m.", low=0.0, high=_BIG
    )
    leader_angle: float = param(
        0.8, "The leader's bearing from the follower's heading is within ±this, rad.", low=0.0, high=math.pi
    )
    theta: float = param(
        0.5,
        "θ of the following specification: the follower keeps the leader within ±θ of its direction of motion "
        "(section 4.3), rad; used for evaluation.",
        low=0.0, high=math.pi,
    )
    turn: float = param(0.5, "IR tropotaxis: turn toward the side that sees the leader by this angle, rad.",
                        low=0.0, high=math.pi)
    speed: float = param(0.12, "Following speed v_0, m/s (above the wandering speed, to keep up).", low=0.0,
                         high=5.0)
    gap: float = param(
        0.21,
        "IR following slows down linearly from v_0 at delta_follow_ir to a crawl at this IR range, m, so a "
        "faster follower keeps the leader in IR range instead of running into it (just beyond "
        "avoid.ir_threshold, where avoidance would turn it away); 0 disables.",
        low=0.0, high=10.0,
    )


@dataclass
class DisperseParams:
    """Dispersion (Algorithms 4.5 Centroid-Disperse, 4.6 Neighbor-Disperse, potential field)."""

    delta: float = param(
        0.75, "δ_disperse: robots closer than this are dispersed from, m (Figure 4-6: two diameters = 0.6 m).",
        low=0.0, high=_BIG,
    )
    variant: str = param(
        "centroid",
        "centroid: away from C(i, δ_disperse) (Alg 4.5); neighbor: the negative bisector of the two nearest "
        "(Alg 4.6); potential: the resultant of repulsive vectors, stronger when nearer.",
        choices=("centroid", "neighbor", "potential"),
    )
    speed: float = param(0.12, "Dispersion speed v_0, m/s.", low=0.0, high=5.0)
    hierarchical: bool = param(
        False, "Section 4.5.2: within hierarchy_radius only the highest-id moving robot moves, the others wait."
    )
    hierarchy_radius: float = param(1.0, "The 'small radius' of the pecking order, m.", low=0.0, high=_BIG)


@dataclass
class AggregateParams:
    """Aggregation (Algorithm 4.7; two-nearest and potential-field variants)."""

    delta: float = param(
        0.6, "δ_aggregate: a robot whose nearest neighbour is closer than this stops, m.", low=0.0, high=_BIG
    )
    sense_range: float = param(
        100.0,
        "The centroid aggregated toward is over the known robots within this distance, m (Algorithm 4.7's "
        "C(i, δ_aggregate) would be empty when the nearest robot is outside δ_aggregate; we read it as the "
        "robots the robot can sense; the radio range limits it in practice).",
        low=0.0, high=_BIG,
    )
    variant: str = param(
        "centroid",
        "centroid: toward the local centroid (Alg 4.7); two_nearest: toward the midpoint of the two nearest; "
        "potential: the resultant of attractive vectors proportional to distance.",
        choices=("centroid", "two_nearest", "potential"),
    )
    stop_when: str = param(
        "nearest",
        "When the robot stops closing in: nearest (Algorithm 4.7: the nearest robot is within δ_aggregate), "
        "centroid (the centroid aggregated toward is within δ_aggregate; used by flocking, where every robot "
        "has a near neighbour but the group must still hold together), or never.",
        choices=("nearest", "centroid", "never"),
    )
    speed: float = param(0.10, "Aggregation speed v_0, m/s.", low=0.0, high=5.0)
    hierarchical: bool = param(
        False, "Section 4.5.2: within hierarchy_radius only the highest-id moving robot moves, the others wait."
    )
    hierarchy_radius: float = param(1.0, "The 'small radius' of the pecking order, m.", low=0.0, high=_BIG)


@dataclass
class HomingParams:
    """Homing (Algorithm 4.8): greedy pursuit of p_home."""

    speed: float = param(0.12, "Homing speed v_0, m/s.", low=0.0, high=5.0)
    settle_speed: float = param(
        0.05,
        "At home, creep on toward p_home at this speed until blocked or arrived, m/s; 0: stop as soon as at "
        "home (Algorithm 4.8 literally).  Robots that stop at the edge of a small home region keep later ones "
        "out (the interference of Figure 4-11); settling in leaves room.",
        low=0.0, high=5.0,
    )
    arrive_radius: float = param(0.25, "At home and this close to p_home, stop, m.", low=0.0, high=_BIG)
    block_range: float = param(
        0.28, "At home, an IR reading closer than this (or a contact) stops the robot, m from the fork tip.",
        low=0.0, high=10.0,
    )


@dataclass
class FlockParams:
    """Flocking = ⊕(safe-wandering, aggregation, dispersion, homing) (Algorithm 5.1)."""

    delta_flock: float = param(
        1.6, "δ_flock: robots stay within this of each other (specification, section 5.1.1); also the "
        "neighbourhood whose centroid flocking aggregates toward, m.", low=0.0, high=_BIG,
    )
    delta_aggregate: float = param(
        0.45,
        "δ_aggregate inside flocking: a robot farther than this from the centroid of its flock neighbours "
        "closes in, m (every robot of a flock has a near neighbour, so Algorithm 4.7's nearest-robot rule would "
        "never pull the group together).",
        low=0.0, high=_BIG,
    )
    delta_disperse: float = param(
        0.6, "δ_disperse inside flocking: robots closer than this push apart, m (> δ_avoid).", low=0.0, high=_BIG
    )
    w_wander: float = param(0.6, "Weight of safe-wandering in the flocking sum.", low=0.0, high=100.0)
    w_aggregate: float = param(0.7, "Weight of aggregation in the flocking sum.", low=0.0, high=100.0)
    w_disperse: float = param(1.0, "Weight of dispersion in the flocking sum.", low=0.0, high=100.0)
    w_home: float = param(0.7, "Weight of homing in the flocking sum (gives the flock its direction).", low=0.0,
                          high=100.0)


@dataclass
class SurroundParams:
    """Surrounding = ⊕(aggregation, following) and herding = ⊕(surrounding, flocking) (section 5.1.1)."""

    w_aggregate: float = param(1.0, "Weight of aggregation in surrounding.", low=0.0, high=100.0)
    w_follow: float = param(1.0, "Weight of following in surrounding.", low=0.0, high=100.0)
    w_surround: float = param(0.5, "Weight of surrounding in herding.", low=0.0, high=100.0)
    w_flock: float = param(1.0, "Weight of flocking in herding.", low=0.0, high=100.0)


@dataclass
class PuckParams:
    """The utility behaviors pickup-puck and drop-puck (section 5.1.2)."""

    pickup_speed: float = param(
        0.05, "pickup-puck: creep forward at this speed until the puck breaks the throat beam, m/s.", low=0.0,
        high=5.0,
    )
    drop_backup_time: float = param(
        1.5, "drop-puck: after releasing, back up this long so the fork clears the puck, s.", low=0.0, high=60.0
    )
    drop_backup_speed: float = param(0.08, "drop-puck: backing-up speed, m/s.", low=0.0, high=5.0)
    drop_turn_angle: float = param(
        1.6, "drop-puck: then turn this far (random sign) so the robot does not push the puck on, rad.", low=0.0,
        high=2 * math.pi,
    )
    drop_turn_rate: float = param(1.0, "drop-puck: turn rate of that turn, rad/s.", low=0.01, high=20.0)


@dataclass
class ForageParams:
    """Foraging (Table 5.1)."""

    initial_dispersion: float = param(
        10.0, "Foraging is initiated by dispersion: the first this-many seconds run dispersion, s.", low=0.0,
        high=1e6,
    )


@dataclass
class DockParams:
    """Docking (Algorithm 5.2): how the robots wander while no edge is sensed."""

    speed: float = param(0.15, "Forward speed while docking, m/s (the edge stops a robot within a tick).",
                         low=0.0, high=5.0)
    d_forward: float = param(1.5, "Distance between random heading changes while docking, m.", low=0.01, high=_BIG)
    delta_avoid: float = param(
        0.0,
        "δ_avoid of Avoid-Other-Agents (radio) while docking, m; 0: nearby robots are avoided by the IRs like "
        "any obstacle.  A radio δ_avoid keeps the next robots that far from every parked one, closing the gaps "
        "along the edge (measured: 0.35 m parks 20/20 trials but the last robot takes up to 136 s, 0 at most 86 s).",
        low=0.0, high=_BIG,
    )
    max_turn: float = param(
        1.0,
        "Random heading changes while docking are uniform in ±this, rad (Algorithm 5.2 says only 'go forward'; "
        "a robot that never turns can bounce between two walls forever).",
        low=0.0, high=math.pi,
    )


@dataclass
class BehaviorParams:
    """Everything the behavior layer of one fleet (or one robot) is configured with."""

    motion: MotionParams = field(default_factory=MotionParams)
    radio: RadioParams = field(default_factory=RadioParams)
    position: PositionParams = field(default_factory=PositionParams)
    clock: ClockParams = field(default_factory=ClockParams)
    home: HomeParams = field(default_factory=HomeParams)
    conditions: ConditionParams = field(default_factory=ConditionParams)
    avoid: AvoidParams = field(default_factory=AvoidParams)
    wander: WanderParams = field(default_factory=WanderParams)
    follow: FollowParams = field(default_factory=FollowParams)
    disperse: DisperseParams = field(default_factory=DisperseParams)
    aggregate: AggregateParams = field(default_factory=AggregateParams)
    homing: HomingParams = field(default_factory=HomingParams)
    flock: FlockParams = field(default_factory=FlockParams)
    surround: SurroundParams = field(default_factory=SurroundParams)
    puck: PuckParams = field(default_factory=PuckParams)
    forage: ForageParams = field(default_factory=ForageParams)
    dock: DockParams = field(default_factory=DockParams)

    def validate(self, prefix: str) -> None:
        if self.avoid.random_turn_min > self.avoid.random_turn_max:
            raise ConfigError(f"{prefix}avoid.random_turn_min: must not exceed avoid.random_turn_max")
        if self.clock.day_length + self.clock.night_length <= 0:
            raise ConfigError(f"{prefix}clock.day_length: day_length + night_length must be > 0")
        if 0 < self.clock.day_length <= self.clock.night_length:
            raise ConfigError(
                f"{prefix}clock.night_length: the thesis's nights are shorter than its days, got night "
                f"{self.clock.night_length} s >= day {self.clock.day_length} s"
            )
        if self.disperse.delta <= self.avoid.delta_avoid:
            raise ConfigError(
                f"{prefix}disperse.delta: δ_disperse must exceed avoid.delta_avoid (section 4.3), got "
                f"{self.disperse.delta} <= {self.avoid.delta_avoid}"
            )

    def home_point(self) -> tuple[float, float]:
        """p_home: the configured point, or the centre of the home region."""
        if self.home.point:
            return float(self.home.point[0]), float(self.home.point[1])
        x0, y0, x1, y1 = self.home.region
        return 0.5 * (x0 + x1), 0.5 * (y0 + y1)
