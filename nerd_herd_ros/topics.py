"""The topic contract: every topic of the fleet, in one table.

This is the hardware interface a real robot's driver must provide.  Names are
relative to the robot's namespace ``robot_<i>`` (or to the root for the
simulator's own topics); types are standard ``common_interfaces`` messages,
named here as strings so this module stays ROS-free.  The README's topic table
is generated from :data:`TOPICS` (``nerd_herd topics``) and a test keeps them equal.
"""

from __future__ import annotations

import re
from dataclasses import dataclass

_NAME = re.compile(r"^[a-z][a-z0-9_]*(/[a-z][a-z0-9_]*)*$")


@dataclass(frozen=True)
class Topic:
    name: str  # relative name
    msg_type: str  # ROS interface, e.g. "sensor_msgs/msg/LaserScan"
    direction: str  # "robot->controller", "controller->robot", "sim->tools", ...
    qos: str
    rate: str
    frame: str
    description: str
    per_robot: bool = True


#: frame_id of every arena-frame message: origin at the arena's lower-left corner, x right, y up, metres.
ARENA_FRAME = "arena"
IR = "ir"
SWITCHES = "switches"
POSITION = "position"
RADIO_RX = "radio/rx"
RADIO_TX = "radio/tx"
CMD_VEL = "cmd_vel"
GRIPPER = "gripper"
BEHAVIOR = "behavior"
CONDITIONS = "conditions"
EVENTS = "events"
PROGRESS = "progress"
SELECTED_BEHAVIOR = "selected_behavior"
LEARNER_TABLE = "learner/table"
CLOCK = "/clock"
GT_POSES = "/ground_truth/poses"
GT_PUCKS = "/ground_truth/pucks"
GT_STATUS = "/ground_truth/status"
GT_MARKERS = "/ground_truth/markers"

SENSOR_QOS = "publisher reliable depth 10; subscribers best effort depth 5 (qos_profile_sensor_data)"
COMMAND_QOS = "reliable, depth 10"
LATCHED_QOS = "reliable, transient local, depth 1"

TOPICS: tuple[Topic, ...] = (
    Topic(IR, "sensor_msgs/msg/LaserScan", "robot->controller", SENSOR_QOS, "sensors.rate (10 Hz)",
          "robot_<i>/base_link from sim_node (adapter_node: its ir_frame, base_link)",
          "The two forward IRs at the fork tips as a 2-beam scan: ranges[0] = right, ranges[1] = left (angle_min "
          "-angle_max, increment 2*angle_max), metres, +inf = nothing within range_max; -inf or a return below "
          "range_min = too close (read as an obstacle at range_min); a NaN or negative range, or range limits not "
          "0 <= range_min <= range_max, drop the scan (counted). IR cannot tell robots from walls."),
    Topic(SWITCHES, "std_msgs/msg/UInt8MultiArray", "robot->controller", SENSOR_QOS, "sensors.rate (10 Hz)", "-",
          "The ten binary sensors, 0/1, one per element, order given by layout.dim[0].label: bump_left, bump_right, "
          "bump_rear_left, bump_rear_right, fork_tip_left, fork_tip_right, beam_jaw, beam_throat, ground_left, "
          "ground_right (ground = 1 while the down-pointing IR sees the floor), plus element 10 = holding "
          "(gripper/magnet reports a puck). No stamp: a driver publishes each tick's switches right after its ir, "
          "which they pair with (a scan behavior_node drops takes its switches with it)."),
    Topic(POSITION, "geometry_msgs/msg/PoseWithCovarianceStamped", "robot->controller", SENSOR_QOS,
          "radio.position_rate (1 Hz)", ARENA_FRAME,
          "Radio-triangulated position estimate with heading; noisy, with occasional large jumps."),
    Topic(RADIO_RX, "std_msgs/msg/UInt8MultiArray", "robot->controller", SENSOR_QOS, "when packets arrive",
          "-", "Radio packets received this tick, concatenated 9-byte packets (see nerd_herd_ros/radio.py)."),
    Topic(RADIO_TX, "std_msgs/msg/UInt8MultiArray", "controller->robot", COMMAND_QOS, "radio period (1 Hz)", "-",
          "One 9-byte packet to broadcast: magic, id, x, y (cm), state byte, CRC-8."),
    Topic(CMD_VEL, "geometry_msgs/msg/TwistStamped", "controller->robot", COMMAND_QOS, "sensors.rate (10 Hz)",
          "base_link", "linear.x m/s, angular.z rad/s; header.stamp = stamp of the sensor data it answers "
          "(lockstep uses it)."),
    Topic(GRIPPER, "std_msgs/msg/Bool", "controller->robot", COMMAND_QOS,
          "on change and every 10th control tick (1 Hz)", "-",
          "true = energise the fork magnet / close the gripper."),
    Topic(BEHAVIOR, "std_msgs/msg/String", "controller->tools", LATCHED_QOS, "on change", "-",
          "The active behavior of the robot's controller."),
    Topic(CONDITIONS, "std_msgs/msg/UInt8MultiArray", "controller->learner", COMMAND_QOS,
          "on change, and repeated every progress_period (0.5 s) for a late-starting learner", "-",
          "The learning conditions of thesis section 8.2, 4 elements 0/1 in the order near_intruder, have_puck, "
          "at_home, night_time; layout.dim[0].label = those names joined by commas (size 4, stride 4). Read as "
          "bits, most significant first, they are the condition index 0..15 = the row of Tables 8.1/8.2/8.4 "
          "(nerd_herd_ros/ros/learning_convert.py)."),
    Topic(EVENTS, "std_msgs/msg/String", "controller->learner", COMMAND_QOS, "on event", "-",
          "Learning events: grasped_puck, dropped_puck_at_home, dropped_puck_away, woke_up_at_home, woke_up_away, "
          "fell_asleep. Publish an event with the conditions message of the predicate change it causes; the "
          "learner pairs the two if they arrive within its event_window (0.1 s) in either order, so the "
          "reinforcement goes to the condition-behavior pair that was running."),
    Topic(PROGRESS, "std_msgs/msg/Float32MultiArray", "controller->learner", COMMAND_QOS,
          "behavior_node progress_period (0.5 s, 2 Hz)", "-",
          "What the progress estimators need: [home_distance, intruder_distance] (m; inf = none or unknown, NaN "
          "and negative values are dropped as malformed); layout.dim[0].label = 'home_distance,intruder_distance'. "
          "Values older than the learner's progress_timeout (2 s) count as unknown."),
    Topic(SELECTED_BEHAVIOR, "std_msgs/msg/String", "learner->controller", LATCHED_QOS,
          "on every (re)selection and every behavior_period (1 s)", "-",
          "The behavior the learner selects for the current condition: safe_wandering, homing, dispersion or "
          "resting. A repeated name just means keep running it."),
    Topic(LEARNER_TABLE, "std_msgs/msg/Float32MultiArray", "learner->tools", LATCHED_QOS,
          "on change and every publish_period (10 s, at most 30 s)", "-",
          "A(c, b) (Q(c, b) for q_learning), row-major 16 x 4: layout.dim[0] label "
          "'condition:near_intruder,have_puck,at_home,night_time' size 16 stride 64, dim[1] label "
          "'behavior:safe_wandering,homing,dispersion,resting' size 4 stride 4, data_offset 0; row k = condition "
          "index k (bits as in conditions)."),
    Topic(CLOCK, "rosgraph_msgs/msg/Clock", "sim->all", "reliable, depth 1", "every tick", "-",
          "Simulation time (use_sim_time)", per_robot=False),
    Topic(GT_POSES, "geometry_msgs/msg/PoseArray", "sim->tools", "reliable, depth 10", "ground_truth_rate", "arena",
          "True robot poses, index = robot id. Evaluation and recording only: controllers never read it.",
          per_robot=False),
    Topic(GT_PUCKS, "geometry_msgs/msg/PoseArray", "sim->tools", "reliable, depth 10", "ground_truth_rate", "arena",
          "True puck positions; position.z = 1 + carrier id while carried, 0 when loose.", per_robot=False),
    Topic(GT_STATUS, "diagnostic_msgs/msg/DiagnosticArray", "sim->tools", "reliable, depth 10", "1 Hz", "-",
          "Counters: pucks delivered per robot, collisions, rejected commands and packets, radio statistics.",
          per_robot=False),
    Topic(GT_MARKERS, "visualization_msgs/msg/MarkerArray", "sim->tools", LATCHED_QOS,
          "ground_truth_rate", "arena", "Arena, home, obstacles, robots and pucks for RViz / Foxglove.",
          per_robot=False),
)


def robot_namespace(i: int) -> str:
    """The namespace of robot ``i``: ``robot_<i>``."""
    if i < 0:
        raise ValueError(f"robot index must be >= 0, got {i}")
    return f"robot_{int(i)}"


def robot_topic(i: int, topic: str, absolute: bool = False) -> str:
    """The name of per-robot ``topic`` for robot ``i`` as seen from the root namespace.

    Used by the simulator, the one node that serves every robot; a robot's own
    nodes live in its namespace and use the relative names directly.
    ``absolute`` gives the fully qualified name (``/robot_0/ir``), as the ROS
    graph lists it.
    """
    if not _NAME.match(topic):
        raise ValueError(f"not a relative topic name of the contract: {topic!r}")
    return f"{'/' if absolute else ''}{robot_namespace(i)}/{topic}"


def markdown_table() -> str:
    """The topic contract as the README's markdown table."""
    rows = ["| topic | type | direction | QoS | rate | frame | meaning |", "|---|---|---|---|---|---|---|"]
    for t in TOPICS:
        name = f"`/robot_<i>/{t.name}`" if t.per_robot else f"`{t.name}`"
        rows.append(f"| {name} | `{t.msg_type}` | {t.direction} | {t.qos} | {t.rate} | {t.frame} | {t.description} |")
    return "\n".join(rows)
