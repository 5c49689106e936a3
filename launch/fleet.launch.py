"""A simulated fleet for ros2 launch: sim_node plus behavior_node (and learner_node) in /robot_<i>.

The same nodes, parameters and namespaces as ``nerd_herd fleet --processes multi``:

    ros2 launch nerd_herd_ros fleet.launch.py robots:=7 task:=forage
    ros2 launch nerd_herd_ros fleet.launch.py robots:=5 task:=learned learners:=true params_file:=my_world.yaml

Every node gets ``params_file`` (a ``/**:`` section serves every node: world parameters for sim_node,
``seed`` for all, and any behavior or learner parameter you add); the robot nodes run on simulation time.
The launch ends when sim_node does (after ``duration`` simulated seconds; 0 = until Ctrl-C).
"""

from __future__ import annotations

import math
import os

from launch.actions import DeclareLaunchArgument, EmitEvent, OpaqueFunction, RegisterEventHandler
from launch.event_handlers import OnProcessExit
from launch.events import Shutdown
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node

from launch import LaunchDescription

PACKAGE = "nerd_herd_ros"
#: Allowed values of the checked launch arguments: robots as ``nerd_herd fleet --robots`` (FleetConfig.robots),
#: duration as sim_node's ``duration`` parameter, mode as sim_node's ``mode``.
ROBOTS_RANGE = (1, 500)
DURATION_RANGE = (0.0, 1e9)
MODES = ("lockstep", "free")


def default_params_file() -> str:
    """The installed config/world.yaml (the source tree's when the package is not installed)."""
    try:
        from ament_index_python.packages import PackageNotFoundError, get_package_share_directory

        try:
            return os.path.join(get_package_share_directory(PACKAGE), "config", "world.yaml")
        except (PackageNotFoundError, OSError):  # not installed, or no ROS environment sourced
            pass
    except ImportError:
        pass
    return os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))), "config", "world.yaml")


def parse_int(name: str, value: str, low: int, high: int) -> int:
    """Launch argument ``name`` as a whole number in ``[low, high]``; a ValueError naming it otherwise."""
    try:
        n = int(value.strip())
    except ValueError:
        raise ValueError(f"{name}:={value!r} is not a whole number (allowed: {low} to {high})") from None
    if not low <= n <= high:
        raise ValueError(f"{name}:={value!r} is out of range (allowed: {low} to {high})")
    return n


def parse_float(name: str, value: str, low: float, high: float) -> float:
    """Launch argument ``name`` as a finite number in ``[low, high]``; a ValueError naming it otherwise."""
    try:
        x = float(value.strip())
    except ValueError:
        raise ValueError(f"{name}:={value!r} is not a number (allowed: {low:g} to {high:g})") from None
    if not (math.isfinite(x) and low <= x <= high):
        raise ValueError(f"{name}:={value!r} is out of range (allowed: {low:g} to {high:g})")
    return x


def parse_choice(name: str, value: str, choices: tuple[str, ...]) -> str:
    """Launch argument ``name`` as one of ``choices``; a ValueError naming it otherwise."""
    v = value.strip()
    if v not in choices:
        raise ValueError(f"{name}:={value!r} is not one of {', '.join(choices)}")
    return v


def _flag(value: str, task: str, name: str = "learners") -> bool:
    v = value.strip().lower()
    if v == "auto":
        return task == "learned"
    if v in ("true", "yes", "1"):
        return True
    if v in ("false", "no", "0"):
        return False
    raise ValueError(f"{name}:={value!r} is not one of true, false, auto")


def fleet_actions(robots: int, params_file: str, task: str = "forage", learners: bool = False,
                  duration: float = 180.0, mode: str = "lockstep", start_fresh: bool = True) -> list:
    """The node actions of one fleet, and the handler that ends the launch with sim_node."""
    low, high = ROBOTS_RANGE
    if not low <= robots <= high:
        raise ValueError(f"robots: {robots} is out of range (allowed: {low} to {high})")
    sim = Node(package=PACKAGE, executable="sim_node", name="sim_node", output="screen",
               parameters=[params_file, {"robots.count": robots, "mode": mode, "duration": duration,
                                         "lockstep_timeout": 2.0}])
    actions: list = [sim]
    for i in range(robots):
        ns = f"robot_{i}"
        actions.append(Node(package=PACKAGE, executable="behavior_node", name="behavior_node", namespace=ns,
                            output="screen",
                            parameters=[params_file, {"task": task, "robot_id": i, "use_sim_time": True}]))
        if learners:
            actions.append(Node(package=PACKAGE, executable="learner_node", name="learner_node", namespace=ns,
                                output="screen",
                                parameters=[params_file, {"robot_id": i, "use_sim_time": True,
                                                          "start_fresh": start_fresh}]))
    actions.append(RegisterEventHandler(OnProcessExit(
        target_action=sim, on_exit=[EmitEvent(event=Shutdown(reason="sim_node finished"))])))
    return actions


def _launch_fleet(context) -> list:
    def arg(name: str) -> str:
        return LaunchConfiguration(name).perform(context)

    task = arg("task")
    # Each argument is checked here so that a bad one is reported by name, not as a bare int()/float() error.
    return fleet_actions(parse_int("robots", arg("robots"), *ROBOTS_RANGE), arg("params_file"), task,
                         _flag(arg("learners"), task), parse_float("duration", arg("duration"), *DURATION_RANGE),
                         parse_choice("mode", arg("mode"), MODES), _flag(arg("start_fresh"), "", "start_fresh"))


def generate_launch_description() -> LaunchDescription:
    return LaunchDescription([
        DeclareLaunchArgument("robots", default_value="5",
                              description=f"Number of robots (namespaces robot_<i>), {ROBOTS_RANGE[0]} to "
                              f"{ROBOTS_RANGE[1]}."),
        DeclareLaunchArgument("params_file", default_value=default_params_file(),
                              description="ROS params file given to every node (default: the installed world.yaml)."),
        DeclareLaunchArgument("task", default_value="forage", description="The task every behavior_node runs."),
        DeclareLaunchArgument("learners", default_value="auto",
                              description="Start a learner_node per robot: true, false, auto (only for task learned)."),
        DeclareLaunchArgument("duration", default_value="180.0",
                              description="Simulated seconds before sim_node (and the launch) ends; 0 = until Ctrl-C."),
        DeclareLaunchArgument("mode", default_value="lockstep", description="sim_node mode: lockstep or free."),
        DeclareLaunchArgument("start_fresh", default_value="true",
                              description="Learners start from the initial table (an existing table file is moved "
                              "aside), as nerd_herd fleet does."),
        OpaqueFunction(function=_launch_fleet),
    ])
