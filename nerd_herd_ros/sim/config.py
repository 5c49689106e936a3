"""The world configuration: arena, robots, pucks, sensors, radio, actuation.

Defaults follow the thesis where it gives numbers (0.30 m robots, 0.30 m IR
range, 30 degree steering error, 1 Hz radio, up to half the packets lost or
wrong, 1.5 inch pucks) and are a reproducer's choice where it does not
(arena size, speeds, noise magnitudes); ``docs/architecture.md`` lists which.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from nerd_herd_ros.params import ConfigError, param


@dataclass
class ArenaConfig:
    width: float = param(5.0, "Arena width along x, metres (the walled workspace).", low=1.0, high=500.0)
    height: float = param(5.0, "Arena height along y, metres.", low=1.0, high=500.0)
    obstacles: list[float] = param(
        [],
        "Static rectangular obstacles as a flat list x0, y0, x1, y1, ... in metres "
        "(e.g. a barrier about two robots wide for the flocking split experiment).",
        length_multiple=4,
    )
    home: list[float] = param(
        [0.0, 0.0, 1.2, 1.2], "Home region rectangle x0, y0, x1, y1 in metres.", length_multiple=4
    )
    edge: list[float] = param(
        [],
        "Drop-off regions without floor (docking): flat list x0, y0, x1, y1, ... in metres. "
        "Down-pointing IRs over these read no ground; a robot whose centre enters one has fallen.",
        length_multiple=4,
    )

    def validate(self, prefix: str) -> None:
        for name in ("obstacles", "home", "edge"):
            values = getattr(self, name)
            for k in range(0, len(values), 4):
                x0, y0, x1, y1 = values[k : k + 4]
                if not (x0 < x1 and y0 < y1):
                    raise ConfigError(f"{prefix}{name}[{k}:{k + 4}]: need x0 < x1 and y0 < y1, got {values[k:k + 4]}")
                if x0 < 0 or y0 < 0 or x1 > self.width or y1 > self.height:
                    raise ConfigError(f"{prefix}{name}[{k}:{k + 4}]: rectangle lies outside the arena")
        if len(self.home) != 4:
            raise ConfigError(f"{prefix}home: expected exactly one rectangle x0, y0, x1, y1")


@dataclass
class RobotConfig:
    count: int = param(5, "Number of robots.", low=0, high=5000)
    length: float = param(0.30, "Robot length including the fork, metres (thesis: 12 inch).", low=0.05, high=2.0)
    width: float = param(0.20, "Robot chassis width, metres.", low=0.05, high=2.0)
    fork_length: float = param(0.08, "Length of the fork prongs in front of the chassis, metres.", low=0.02, high=0.5)
    fork_gap: float = param(0.08, "Clear gap between the fork prongs (the jaw), metres.", low=0.03, high=0.5)
    mass: float = param(3.0, "Robot mass, kg (sets how hard robots push each other).", low=0.1, high=100.0)
    max_speed: float = param(0.15, "Speed limit, m/s (the thesis's robots moved slowly).", low=0.01, high=5.0)
    max_turn_rate: float = param(1.2, "Turn-rate limit, rad/s.", low=0.05, high=20.0)
    start: str = param(
        "random",
        "Initial placement: random (anywhere free), home (in the home region), packed (a tight square "
        "block in the start region), region (random in start_region).",
        choices=("random", "home", "packed", "region"),
    )
    start_region: list[float] = param(
        [],
        "Rectangle x0, y0, x1, y1 used by start=region and start=packed (empty: arena centre).",
        length_multiple=4,
    )
    packed_spacing: float = param(
        0.37,
        "Centre spacing of a packed start, metres: the block's grid holds the circles that contain each robot's "
        "body and fork (diameter hypot(length, width), 0.36 m for the default robots; a smaller spacing is an "
        "error), so 0.37 leaves about 1 cm between them.",
        low=0.2,
        high=5.0,
    )


@dataclass
class PuckConfig:
    count: int = param(20, "Number of pucks.", low=0, high=10000)
    radius: float = param(0.019, "Puck radius, metres (thesis: 1.5 inch diameter).", low=0.005, high=0.2)
    mass: float = param(0.05, "Puck mass, kg (light: robots push them around).", low=0.001, high=10.0)
    pile: list[float] = param(
        [3.9, 3.9, 0.35], "Puck pile centre x, y and radius, metres (pucks start clustered).", length_multiple=3
    )
    ground_damping: float = param(
        0.05, "Fraction of a loose puck's velocity kept per second (top-down ground friction).", low=0.0, high=1.0
    )

    def validate(self, prefix: str) -> None:
        if len(self.pile) != 3 or self.pile[2] < 0:
            raise ConfigError(f"{prefix}pile: expected x, y, radius with radius >= 0")
        if self.count and self.pile[2] == 0:
            raise ConfigError(f"{prefix}pile: a pile of radius 0 has no room for {self.count} pucks")


@dataclass
class SensorConfig:
    rate: float = param(10.0, "Control tick and sensor rate, Hz (IR, switches).", low=1.0, high=100.0)
    ir_range: float = param(0.30, "Nominal forward IR range, metres (thesis: about 12 inch).", low=0.02, high=5.0)
    ir_sensitivity_spread: float = param(
        0.2,
        "Per-robot, per-side IR range factor drawn uniformly from [1-s, 1+s] (sensitivity varies between "
        "robots and between the two sides of one fork).",
        low=0.0,
        high=0.9,
    )
    ir_half_angle: float = param(0.26, "Half-angle of each forward IR's cone, radians.", low=0.0, high=1.5)
    ir_noise: float = param(0.01, "Standard deviation of IR range noise, metres.", low=0.0, high=1.0)
    ir_dropout: float = param(0.0, "Probability that an IR misses an object in a tick.", low=0.0, high=1.0)
    ground_probe_offset: float = param(
        0.06, "Down-pointing IRs sit this far ahead of the chassis front, metres.", low=0.0, high=0.5
    )


@dataclass
class RadioConfig:
    position_rate: float = param(1.0, "Rate of position fixes from the base stations, Hz.", low=0.05, high=50.0)
    position_noise: float = param(0.05, "Standard deviation of a position fix, metres.", low=0.0, high=5.0)
    heading_noise: float = param(0.15, "Standard deviation of the heading estimate, radians.", low=0.0, high=3.2)
    jump_probability: float = param(
        0.03, "Probability that a fix is a large jump (thesis Figure 4-9).", low=0.0, high=1.0
    )
    jump_size: float = param(0.8, "Mean size of a position jump, metres.", low=0.0, high=50.0)
    range: float = param(3.0, "Radio range: packets reach only robots this close, metres.", low=0.0, high=1000.0)
    loss: float = param(
        0.25, "Probability that a packet is lost on its way to one receiver.", low=0.0, high=1.0
    )
    corruption: float = param(
        0.1, "Probability that a delivered packet has a corrupted byte (thesis: lost or incorrect).", low=0.0, high=1.0
    )
    delay: float = param(0.1, "Delivery delay, seconds (rounded to control ticks).", low=0.0, high=10.0)


@dataclass
class ActuationConfig:
    steering_gain_spread: float = param(
        0.25,
        "Per-robot turn-rate gain drawn from [1-s, 1+s]: with 0.25 a commanded 120 degree turn lands within 30 "
        "degrees (thesis: steering inaccurate to within 30 degrees).",
        low=0.0,
        high=0.9,
    )
    drift: float = param(
        0.3, "Per-robot straight-line drift drawn from [-d, d], radians per metre travelled.", low=0.0, high=10.0
    )
    turn_noise: float = param(0.1, "Per-tick turn-rate noise, rad/s standard deviation.", low=0.0, high=10.0)
    speed_bias_spread: float = param(0.1, "Per-robot speed gain drawn from [1-s, 1+s].", low=0.0, high=0.9)
    speed_noise: float = param(0.05, "Per-tick relative speed noise, standard deviation.", low=0.0, high=1.0)
    command_timeout: float = param(
        0.5, "Watchdog: a robot whose commands stop arriving for this long is stopped, seconds.", low=0.0, high=60.0
    )


@dataclass
class SimConfig:
    seed: int = param(0, "Seed of the run's SeedSequence.", low=0, high=2**63 - 1)
    physics_substeps: int = param(2, "Physics steps per control tick.", low=1, high=50)
    physics_iterations: int = param(6, "Constraint-solver iterations per physics step (pymunk).", low=1, high=100)
    arena: ArenaConfig = field(default_factory=ArenaConfig)
    robots: RobotConfig = field(default_factory=RobotConfig)
    pucks: PuckConfig = field(default_factory=PuckConfig)
    sensors: SensorConfig = field(default_factory=SensorConfig)
    radio: RadioConfig = field(default_factory=RadioConfig)
    actuation: ActuationConfig = field(default_factory=ActuationConfig)

    @property
    def dt(self) -> float:
        """Control tick length, seconds."""
        return 1.0 / self.sensors.rate

    def validate(self, prefix: str) -> None:
        x, y, r = self.pucks.pile
        inside = 0 <= x - r and x + r <= self.arena.width and 0 <= y - r and y + r <= self.arena.height
        if self.pucks.count and not inside:
            raise ConfigError(f"{prefix}pucks.pile: pile lies outside the arena")
        region = self.robots.start_region
        if region:
            if len(region) != 4:
                raise ConfigError(f"{prefix}robots.start_region: expected one rectangle x0, y0, x1, y1 (or none)")
            x0, y0, x1, y1 = region
            if not (x0 < x1 and y0 < y1):
                raise ConfigError(f"{prefix}robots.start_region: need x0 < x1 and y0 < y1, got {region}")
            if x0 < 0 or y0 < 0 or x1 > self.arena.width or y1 > self.arena.height:
                raise ConfigError(f"{prefix}robots.start_region: rectangle lies outside the arena")
        if self.robots.fork_length >= self.robots.length:
            raise ConfigError(f"{prefix}robots.fork_length: must be shorter than robots.length")
        if self.robots.fork_gap >= self.robots.width:
            raise ConfigError(f"{prefix}robots.fork_gap: must be narrower than robots.width")
