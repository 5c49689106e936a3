"""The core package ``nerd_herd_ros`` must not depend on ROS.

Every ``.py`` file under ``nerd_herd_ros/`` is parsed (not imported) and any
import of rclpy, a rosidl module, a message/service package (top-level name
ending in ``_msgs`` or ``_srvs``) or launch/launch_ros is reported with file and
line.  Only the adapters (sim_node, behavior_node, learner_node) and the
shared adapter glue in ``nerd_herd_ros/ros/`` (parameter declaration, time and
message conversion, the fleet runner and recorder) may use ROS; everything
else under ``nerd_herd_ros/`` -- the algorithms and the simulator core -- may not.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

CORE = Path(__file__).resolve().parent.parent / "nerd_herd_ros"
#: The one subpackage of nerd_herd_ros that is ROS glue, not core.
GLUE = CORE / "ros"

FORBIDDEN_EXACT = frozenset({"rclpy", "launch", "launch_ros"})


def is_ros_module(name: str) -> bool:
    """True if importing ``name`` (dotted) pulls in ROS."""
    top = name.split(".", 1)[0]
    return top in FORBIDDEN_EXACT or top.startswith("rosidl") or top.endswith("_msgs") or top.endswith("_srvs")


def ros_imports(source: str, filename: str = "<string>") -> list[tuple[int, str]]:
    """(line, module) of every ROS import in ``source``.

    Covers ``import x``, ``from x import y`` and imports nested in functions,
    classes or ``try`` blocks; relative imports (``from . import x``) are
    inside the core and therefore fine.  Dynamic imports via ``importlib`` are
    also caught when the module name is a string literal.
    """
    found: list[tuple[int, str]] = []
    for node in ast.walk(ast.parse(source, filename=filename)):
        if isinstance(node, ast.Import):
            found += [(node.lineno, alias.name) for alias in node.names if is_ros_module(alias.name)]
        elif isinstance(node, ast.ImportFrom):
            if node.level == 0 and node.module and is_ros_module(node.module):
                found.append((node.lineno, node.module))
        elif isinstance(node, ast.Call):
            func = node.func
            fname = func.attr if isinstance(func, ast.Attribute) else getattr(func, "id", None)
            if (
                fname in ("import_module", "__import__")
                and node.args
                and isinstance(node.args[0], ast.Constant)
                and isinstance(node.args[0].value, str)
                and is_ros_module(node.args[0].value)
            ):
                found.append((node.lineno, node.args[0].value))
    return sorted(found)


CASES = [
    # (source, expected modules)
    ("import rclpy", ["rclpy"]),
    ("import rclpy.node", ["rclpy.node"]),
    ("from rclpy.node import Node", ["rclpy.node"]),
    ("from sensor_msgs.msg import Range", ["sensor_msgs.msg"]),
    ("import std_msgs.msg as m", ["std_msgs.msg"]),
    ("from std_srvs.srv import Trigger", ["std_srvs.srv"]),
    ("import rosidl_runtime_py", ["rosidl_runtime_py"]),
    ("from rosidl_parser import definition", ["rosidl_parser"]),
    ("import launch", ["launch"]),
    ("from launch_ros.actions import Node", ["launch_ros.actions"]),
    ("import os, rclpy", ["rclpy"]),
    ("def f():\n    import rclpy\n", ["rclpy"]),
    ("try:\n    import rclpy\nexcept ImportError:\n    rclpy = None\n", ["rclpy"]),
    ("import importlib\nimportlib.import_module('geometry_msgs.msg')", ["geometry_msgs.msg"]),
    ("__import__('rclpy')", ["rclpy"]),
    # negatives
    ("import numpy as np", []),
    ("from nerd_herd_ros.contract import Observation", []),
    ("from . import msgs", []),
    ("from .sensor_msgs import x", []),
    ("import msgs_tools", []),
    ("import rclpyish", []),
    ("import launcher", []),
    ("import ros_math", []),
    ("x = 'import rclpy'", []),
    ("# import rclpy", []),
]


@pytest.mark.parametrize(("source", "expected"), CASES)
def test_checker(source: str, expected: list[str]) -> None:
    assert [module for _, module in ros_imports(source)] == expected


def test_checker_reports_line_numbers() -> None:
    assert ros_imports("import os\n\nfrom nav_msgs.msg import Odometry\n") == [(3, "nav_msgs.msg")]


def test_core_exists() -> None:
    assert (CORE / "__init__.py").is_file(), CORE
    assert list(CORE.rglob("*.py")), "no Python files found in the core"


def test_core_is_ros_free() -> None:
    offenders = []
    for path in sorted(CORE.rglob("*.py")):
        if GLUE in path.parents:
            continue
        rel = path.relative_to(CORE.parent)
        for line, module in ros_imports(path.read_text(encoding="utf-8"), str(path)):
            offenders.append(f"{rel}:{line}: imports {module}")
    assert not offenders, "the core must not import ROS:\n" + "\n".join(offenders)


def test_glue_is_only_the_ros_subpackage() -> None:
    """The exemption covers nerd_herd_ros/ros/ and nothing else (e.g. not nerd_herd_ros/ros_core.py)."""
    exempt = [p for p in CORE.rglob("*.py") if GLUE in p.parents]
    assert all(p.is_relative_to(GLUE) for p in exempt)
    assert not any(p.is_relative_to(GLUE) for p in (CORE / "sim").rglob("*.py"))
