"""package.xml declares every ROS message package the installed code imports (what rosdep installs)."""

from __future__ import annotations

import ast
import xml.etree.ElementTree as ET
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent
SHIPPED = ("nerd_herd_ros", "sim_node", "behavior_node", "learner_node", "adapter_node")


def _imported_msg_packages() -> set[str]:
    found: set[str] = set()
    for top in SHIPPED:
        for path in (REPO / top).rglob("*.py"):
            for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"), filename=str(path))):
                names = [a.name for a in node.names] if isinstance(node, ast.Import) else \
                    [node.module] if isinstance(node, ast.ImportFrom) and node.level == 0 and node.module else []
                for name in names:
                    pkg = name.split(".", 1)[0]
                    if pkg.endswith("_msgs"):
                        found.add(pkg)
    return found


def test_every_imported_message_package_is_an_exec_depend() -> None:
    root = ET.parse(REPO / "package.xml").getroot()
    declared = {e.text.strip() for e in root.iter("exec_depend") if e.text}
    missing = sorted(_imported_msg_packages() - declared)
    assert not missing, f"imported but not declared in package.xml: {missing}"
