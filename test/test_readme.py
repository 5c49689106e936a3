"""The README keeps its promises: two quick-start commands, the current topic table, the CI command."""

from __future__ import annotations

import re
from pathlib import Path

from nerd_herd_ros.topics import markdown_table

REPO = Path(__file__).resolve().parent.parent
README = (REPO / "README.md").read_text(encoding="utf-8")


def _quick_start_commands() -> list[str]:
    section = README.split("## quick start", 1)[1].split("\n## ", 1)[0]
    blocks = re.findall(r"```[a-z]*\n(.*?)```", section, flags=re.S)
    return [line for block in blocks for line in block.splitlines() if line.strip() and not line.startswith("#")]


def test_quick_start_has_exactly_two_commands() -> None:
    assert _quick_start_commands() == ["bash scripts/demo.sh", "bash scripts/test.sh"]


def test_ci_runs_the_readme_test_command() -> None:
    ci = (REPO / ".ci" / "run").read_text()
    assert "bash scripts/test.sh" in ci
    test_sh = (REPO / "scripts" / "test.sh").read_text()
    assert ".venv/bin/ruff check ." in test_sh and ".venv/bin/python -m pytest" in test_sh


def test_topic_table_is_current() -> None:
    assert markdown_table() in README, "regenerate the README table with `nerd_herd topics`"
